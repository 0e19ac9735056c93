#!/usr/bin/env python3
"""Plots of a sweep's table (``scripts/sweep.py``'s ``sweep.parquet``).

    scripts/sweep_plot.py out/sweep                 # reads out/sweep/sweep.parquet, writes PNGs there
    scripts/sweep_plot.py out/sweep --out /tmp/p    # PNGs elsewhere

Writes

- ``pareto.png``: SOC-corrected fuel (l/100 km) against mean wheel slip (%), one panel per
  cycle x road friction, one colour and hollow marker per strategy (coinciding cases stay
  visible; the legend counts the cases, the distinct points and those on the front); each
  strategy's non-dominated cases (no other case of that strategy has both less fuel and less
  slip) are joined as its Pareto front, so the thresholds' trade-off shows as the front's shape;
- ``fuel_by_cycle.png``: fuel (left) and mean slip (right) by cycle (and road friction, when
  it varies) and strategy: the median over the other swept parameters as the bar, their range
  as the whisker;
- ``summary.md``: the same medians as a table, with the number of cases and failures.

Columns it needs: ``status``, ``cycle``, ``strategy``, ``fuel_l_per_100km``,
``mean_slip_pct``; ``mu`` splits the panels when it varies.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

STRATEGY_ORDER = ("baseline", "em_only", "vsc_only", "concurrent", "sdp")
COLORS = {"baseline": "#4d4d4d", "em_only": "#1f77b4", "vsc_only": "#2ca02c", "concurrent": "#d62728",
          "sdp": "#9467bd"}
#: Marker and size per strategy, hollow and of decreasing size, so that coinciding points of
#: several strategies stay visible.
MARKERS = {"baseline": ("o", 110), "em_only": ("s", 70), "vsc_only": ("^", 55), "concurrent": ("D", 30),
           "sdp": ("v", 22)}


def pareto_front(points):
    """Indices of the non-dominated points (minimising both coordinates), sorted by x."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best_y = [], float("inf")
    for i in order:
        if points[i][1] < best_y:
            front.append(i)
            best_y = points[i][1]
    return front


def strategy_order(values):
    known = [s for s in STRATEGY_ORDER if s in set(values)]
    return known + sorted(set(values) - set(known))


def load(directory: pathlib.Path):
    import pandas as pd

    path = directory / "sweep.parquet" if directory.is_dir() else directory
    if not path.is_file():
        raise SystemExit(f"sweep_plot.py: error: {path} does not exist (run scripts/sweep.py first)")
    frame = pd.read_parquet(path)
    for column in ("status", "cycle", "strategy", "fuel_l_per_100km", "mean_slip_pct"):
        if column not in frame.columns:
            raise SystemExit(f"sweep_plot.py: error: {path} has no column {column!r}")
    return frame


def plot_pareto(ok, out: pathlib.Path) -> pathlib.Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    has_mu = "mu" in ok.columns and ok["mu"].nunique() > 1
    cycles = sorted(ok["cycle"].unique())
    mus = sorted(ok["mu"].unique(), reverse=True) if has_mu else [None]
    fig, axes = plt.subplots(len(mus), len(cycles), figsize=(5.2 * len(cycles), 4.2 * len(mus)),
                             squeeze=False, constrained_layout=True)
    for r, mu in enumerate(mus):
        for c, cycle in enumerate(cycles):
            ax = axes[r][c]
            panel = ok[(ok["cycle"] == cycle) & ((ok["mu"] == mu) if has_mu else True)]
            for strategy in strategy_order(panel["strategy"]):
                part = panel[panel["strategy"] == strategy]
                xs = part["mean_slip_pct"].to_numpy()
                ys = part["fuel_l_per_100km"].to_numpy()
                color = COLORS.get(strategy, None)
                marker, size = MARKERS.get(strategy, ("o", 40))
                distinct = len({(round(x, 9), round(y, 9)) for x, y in zip(xs, ys)})
                front = pareto_front(list(zip(xs, ys)))
                ax.scatter(xs, ys, s=size, marker=marker, facecolors="none", edgecolors=color,
                           lw=1.3, label=f"{strategy}: {len(part)} cases, {distinct} distinct, "
                                         f"{len(front)} on the front")
                if len(front) > 1:
                    ax.plot(xs[front], ys[front], "-", color=color, lw=1.2, alpha=0.8)
            title = f"{cycle}" + (f", mu = {mu:g}" if has_mu else "")
            ax.set_title(title)
            ax.set_xlabel("mean wheel slip, %")
            ax.set_ylabel("fuel (SOC-corrected), l/100 km")
            ax.ticklabel_format(useOffset=False)
            # Few ticks: spreads in the 5th significant digit would otherwise overlap.
            ax.xaxis.set_major_locator(MaxNLocator(4))
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("Fuel against wheel slip across the swept parameters (lines: each strategy's "
                 "Pareto front, less fuel and less slip to the lower left)", fontsize=10)
    path = out / "pareto.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def group_columns(ok):
    """cycle (and mu, when it varies), strategy."""
    has_mu = "mu" in ok.columns and ok["mu"].nunique() > 1
    return (["cycle", "mu"] if has_mu else ["cycle"]), "strategy"


def medians(ok):
    keys, strategy = group_columns(ok)
    grouped = ok.groupby(keys + [strategy])
    return grouped.agg(cases=("fuel_l_per_100km", "size"),
                       fuel_median=("fuel_l_per_100km", "median"),
                       fuel_min=("fuel_l_per_100km", "min"),
                       fuel_max=("fuel_l_per_100km", "max"),
                       slip_median=("mean_slip_pct", "median"),
                       slip_min=("mean_slip_pct", "min"),
                       slip_max=("mean_slip_pct", "max")).reset_index()


def plot_by_cycle(ok, out: pathlib.Path) -> pathlib.Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    table = medians(ok)
    keys, _ = group_columns(ok)
    groups = sorted({tuple(r) for r in table[keys].itertuples(index=False)},
                    key=lambda g: (g[0],) + tuple(-x for x in g[1:]))
    labels = [g[0] if len(g) == 1 else f"{g[0]}\nmu {g[1]:g}" for g in groups]
    strategies = strategy_order(table["strategy"])
    width = 0.8 / len(strategies)
    fig, axes = plt.subplots(1, 2, figsize=(max(11, 2.8 * len(groups)), 4.4), constrained_layout=True)
    for ax, what, label in ((axes[0], "fuel", "fuel (SOC-corrected), l/100 km"),
                            (axes[1], "slip", "mean wheel slip, %")):
        for j, strategy in enumerate(strategies):
            rows = []
            for g in groups:
                mask = table["strategy"] == strategy
                for key, value in zip(keys, g):
                    mask &= table[key] == value
                rows.append(table[mask])
            med = np.array([r[f"{what}_median"].iloc[0] if len(r) else np.nan for r in rows])
            lo = np.array([r[f"{what}_min"].iloc[0] if len(r) else np.nan for r in rows])
            hi = np.array([r[f"{what}_max"].iloc[0] if len(r) else np.nan for r in rows])
            x = np.arange(len(groups)) + (j - (len(strategies) - 1) / 2) * width
            ax.bar(x, med, width * 0.92, color=COLORS.get(strategy), label=strategy)
            ax.errorbar(x, med, yerr=[med - lo, hi - med], fmt="none", ecolor="black", lw=0.9,
                        capsize=2)
        ax.set_xticks(np.arange(len(groups)), labels)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=len(names), fontsize=8)
    fig.suptitle(f"By {' and '.join(keys)} and strategy: median over the other swept parameters "
                 "(whiskers: their range)", fontsize=10)
    path = out / "fuel_by_cycle.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_summary(frame, ok, out: pathlib.Path) -> pathlib.Path:
    table = medians(ok)
    keys, _ = group_columns(ok)
    lines = [f"{len(frame)} cases, {len(ok)} ok, {len(frame) - len(ok)} failed", "",
             f"| {' | '.join(keys)} | strategy | cases | fuel l/100 km median [min, max] | "
             "mean slip % median [min, max] |",
             "|---" * (len(keys) + 4) + "|"]
    for _, r in table.iterrows():
        lines.append(f"| {' | '.join(f'{r[k]:g}' if k == 'mu' else str(r[k]) for k in keys)} | "
                     f"{r['strategy']} | {r['cases']} | {r['fuel_median']:.3f} "
                     f"[{r['fuel_min']:.3f}, {r['fuel_max']:.3f}] | {r['slip_median']:.3f} "
                     f"[{r['slip_min']:.3f}, {r['slip_max']:.3f}] |")
    path = out / "summary.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="sweep_plot.py", description="Plots of a sweep's table.")
    p.add_argument("sweep", type=pathlib.Path, help="the sweep folder (or its sweep.parquet)")
    p.add_argument("--out", type=pathlib.Path, help="folder for the PNGs (default: the sweep folder)")
    args = p.parse_args(argv)
    frame = load(args.sweep)
    ok = frame[frame["status"] == "ok"].copy()
    if ok.empty:
        print("sweep_plot.py: error: no successful case to plot", file=sys.stderr)
        return 1
    out = args.out or (args.sweep if args.sweep.is_dir() else args.sweep.parent)
    out.mkdir(parents=True, exist_ok=True)
    for path in (plot_pareto(ok, out), plot_by_cycle(ok, out), write_summary(frame, ok, out)):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
