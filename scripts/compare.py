#!/usr/bin/env python3
"""Compares the controller strategies on one or more drive cycles (thesis Table 4.3).

For every cycle, runs baseline, EM only, VSC only and concurrent through the coupled
co-simulation of ``hevtools.cosim`` (in this process, or in ``--jobs`` worker processes) and writes

    OUT/compare.json                  {"cycles": {CYCLE: {STRATEGY: summary, ...}, ...}}
    OUT/compare.md                    the comparison table (also printed)
    OUT/CYCLE/STRATEGY/result.csv     each run's recorded signals (cosim.py's result.csv)
    OUT/CYCLE/STRATEGY/summary.json   each run's summary (cosim.py's summary.json)
    OUT/CYCLE/speed.png, soc.png, slip.png, fuel.png
                                      speed tracking, SOC against desired SOC, wheel slip
                                      against desired slip, fuel rate, per strategy

CYCLE is the plant's ``cycle`` value for a built-in cycle, the file's stem for a CSV path.
``--soc-fit SOC ...`` adds, for every cycle and strategy, runs from those initial SOCs and the
SAE J1711-style linear fit of fuel mass against net battery energy change (keys ``j1711_*`` in
the summaries, ``hevtools.summaries.j1711_fit``): the reference for the SOC correction's
equivalence factor (see hevtools/cosim.py).

    scripts/compare.py --cycle ftp75 --out out/
    scripts/compare.py --cycle udds --cycle /work/shared/cycles/india_hwy.csv --out out/ --jobs 2
    scripts/compare.py --cycle ftp75 --stop-time 60 --out /tmp/cmp --no-plots
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import multiprocessing
import os
import pathlib
import sys
import time
from typing import Mapping, Sequence

import numpy as np

from hevtools import cosim, summaries

STRATEGY_LABELS = {
    "baseline": "baseline",
    "em_only": "EM only",
    "vsc_only": "VSC only",
    "concurrent": "concurrent",
    "sdp": "SDP",
    "concurrent_sdp": "concurrent + SDP",
}
STRATEGY_COLORS = {
    "baseline": "tab:gray",
    "em_only": "tab:blue",
    "vsc_only": "tab:orange",
    "concurrent": "tab:green",
    "sdp": "tab:purple",
    "concurrent_sdp": "tab:red",
}


def log(message: str) -> None:
    print(f"[compare] {message}", file=sys.stderr, flush=True)


def runnable_strategies(controller: pathlib.Path) -> tuple[str, ...]:
    """The strategies of cosim.STRATEGIES the controller FMU accepts: codes 0 up to the `max` its
    model description declares for `strategy` (a controller that predates a strategy is still
    compared on the ones it has)."""
    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(controller)).modelVariables}
    if "strategy" not in variables:
        raise cosim.UsageError(f"{controller} has no parameter 'strategy'")
    top = variables["strategy"].max
    last = len(cosim.STRATEGIES) - 1 if top is None else min(int(top), len(cosim.STRATEGIES) - 1)
    return cosim.STRATEGIES[:last + 1]


def run_one(cycle: str, strategy: str, options: Mapping, out_dir: str | None,
            soc_init: float | None = None, quiet: bool = False) -> dict:
    """One co-simulation; writes result.csv and summary.json into ``out_dir`` when given and
    returns the summary. Runs in a worker process with ``--jobs``."""
    config = cosim.RunConfig(
        plant=pathlib.Path(options["plant"]), controller=pathlib.Path(options["controller"]),
        cycle=cycle, strategy=strategy, mu=options.get("mu"),
        soc_init=soc_init if soc_init is not None else options.get("soc_init"),
        step=options["step"], output_interval=options["output_interval"],
        stop_time=options.get("stop_time"), start_values=dict(options.get("start_values", {})))
    label = f"{cosim.cycle_name(cycle)} {strategy}" + (f" soc_init {soc_init:g}" if soc_init is not None else "")
    progress = None if quiet else cosim.stderr_progress(label, interval_s=10.0)
    result = cosim.run(config, progress=progress)
    if out_dir is not None:
        cosim.write_outputs(result, pathlib.Path(out_dir))
    return result.summary


def change_pct(value: float, reference: float) -> float:
    """Relative change of ``value`` against ``reference`` in percent (negative: lower)."""
    return 100.0 * (value - reference) / reference if reference else math.nan


def markdown_table(cycles: Mapping[str, Mapping[str, dict]]) -> str:
    """The thesis-style comparison table, one block per cycle."""
    lines = [
        "# Strategy comparison",
        "",
        "Coupled co-simulation of HevPlant.fmu and HevController.fmu (scripts/cosim.py). Fuel in "
        "l/100 km, SOC-corrected with one equivalence factor for all runs (see "
        "scripts/hevtools/cosim.py and docs/results.md), raw beside it; regulated slip = time "
        "average over v > 1 m/s of |RRSR - 0.5| x 100 (thesis eq. 2.16, the slip the stability "
        "controller regulates), mean tyre slip = the same average of (|s_front| + |s_rear|)/2 x "
        "100 (SPEC 9), slip loss = the tyres' slip power loss. Changes are relative, in percent "
        "(negative: less fuel or less slip); as in thesis Table 4.3, the concurrent controller's "
        "fuel is compared with EM only and its slip with VSC only.",
        "",
    ]
    for cycle, runs in cycles.items():
        any_run = next(iter(runs.values()))
        lines += [
            f"## {cycle}",
            "",
            f"{any_run['distance_km']:.2f} km, {any_run['stop_time_s'] - any_run['start_time_s']:g} s, "
            f"mu {any_run['mu']:g}, SOC from {any_run['soc_start']:.3g}, step {any_run['step_s'] * 1e3:g} ms.",
            "",
            "| strategy | fuel l/100 km (SOC-corr.) | fuel l/100 km (raw) | regulated slip % "
            "| mean tyre slip % | slip loss kJ | SOC end | speed RMS error km/h "
            "| fuel vs baseline | slip vs baseline |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        base = runs.get("baseline")
        for name in cosim.STRATEGIES:
            if name not in runs:
                continue
            s = runs[name]
            fuel = f"{s['fuel_l_per_100km']:.3f}"
            slip = f"{s['regulated_slip_pct']:.4f}"
            if name == "concurrent" and "em_only" in runs:
                fuel += f" ({change_pct(s['fuel_l_per_100km'], runs['em_only']['fuel_l_per_100km']):+.2f} % vs EM only)"
            if name == "concurrent" and "vsc_only" in runs:
                slip += f" ({change_pct(s['regulated_slip_pct'], runs['vsc_only']['regulated_slip_pct']):+.2f} % vs VSC only)"
            vs_fuel = vs_slip = "-"
            if base is not None and name != "baseline":
                vs_fuel = f"{change_pct(s['fuel_l_per_100km'], base['fuel_l_per_100km']):+.2f} %"
                vs_slip = f"{change_pct(s['regulated_slip_pct'], base['regulated_slip_pct']):+.2f} %"
            lines.append(
                f"| {STRATEGY_LABELS[name]} | {fuel} | {s['fuel_l_per_100km_raw']:.3f} | {slip} | "
                f"{s['mean_slip_pct']:.4f} | {s['slip_power_loss_j'] / 1e3:.1f} | "
                f"{s['soc_end']:.4f} | {s['speed_rms_error_kmh']:.3f} | {vs_fuel} | {vs_slip} |")
        if any("fuel_l_per_100km_j1711" in s for s in runs.values()):
            lines += ["", "SAE J1711-style fit over initial SOCs (fuel at zero net battery energy):", "",
                      "| strategy | fuel l/100 km (fit) | slope g/MJ | largest residual g | initial SOCs |",
                      "|---|---|---|---|---|"]
            for name in cosim.STRATEGIES:
                s = runs.get(name, {})
                if "fuel_l_per_100km_j1711" in s:
                    lines.append(
                        f"| {STRATEGY_LABELS[name]} | {s['fuel_l_per_100km_j1711']:.3f} | "
                        f"{s['j1711_slope_kg_per_j'] * 1e9:.2f} | {s['j1711_max_residual_kg'] * 1e3:.2f} | "
                        f"{', '.join(f'{x:g}' for x in s['j1711_soc_init'])} |")
        lines.append("")
    return "\n".join(lines)


# --- plots ----------------------------------------------------------------------------------------


def plot_cycle(cycle: str, cycle_dir: pathlib.Path) -> list[pathlib.Path]:
    """The four figures of one cycle from the runs' result.csv files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    data = {}
    for name in cosim.STRATEGIES:
        path = cycle_dir / name / "result.csv"
        if path.is_file():
            data[name] = pd.read_csv(path)
    if not data:
        return []
    written = []

    def save(fig, filename: str) -> None:
        path = cycle_dir / filename
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    # Speed tracking: reference and vehicle speed, and the tracking error.
    fig, (ax, ax_err) = plt.subplots(2, 1, figsize=(12, 7), sharex=True,
                                     gridspec_kw={"height_ratios": [3, 1.3]})
    first = next(iter(data.values()))
    ax.plot(first["time"], first["reference_speed"] * 3.6, color="black", lw=1.6, label="reference")
    for name, d in data.items():
        ax.plot(d["time"], d["vehicle_speed"] * 3.6, color=STRATEGY_COLORS[name], lw=0.8,
                label=STRATEGY_LABELS[name])
        ax_err.plot(d["time"], (d["reference_speed"] - d["vehicle_speed"]) * 3.6,
                    color=STRATEGY_COLORS[name], lw=0.6, label=STRATEGY_LABELS[name])
    ax.set_title(f"{cycle}: speed tracking")
    ax.set_ylabel("speed (km/h)")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    ax_err.set_ylabel("reference - vehicle (km/h)")
    ax_err.set_xlabel("time (s)")
    ax_err.grid(alpha=0.3)
    save(fig, "speed.png")

    # SOC against the desired SOC, per strategy.
    fig, axes = plt.subplots(len(data), 1, figsize=(12, 2.4 * len(data) + 0.8), sharex=True,
                             squeeze=False)
    for ax, (name, d) in zip(axes[:, 0], data.items()):
        ax.plot(d["time"], d["soc"], color=STRATEGY_COLORS[name], lw=1.0, label="SOC")
        if name == "sdp":
            # The policy has no SOC target of its own: its SOC window comes from the DP's cost.
            label = "soc_target (not used by the policy)"
        elif name in ("em_only", "concurrent"):
            label = "desired SOC (DP table)"
        else:
            label = "SOC target (baseline rules)"
        ax.plot(d["time"], d["soc_desired"], color="black", lw=0.8, ls="--", label=label)
        ax.set_ylabel("SOC (-)")
        ax.set_title(f"{STRATEGY_LABELS[name]}", fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"{cycle}: battery SOC and desired SOC")
    save(fig, "soc.png")

    # Wheel slip against the desired slip, per strategy.
    fig, axes = plt.subplots(len(data), 1, figsize=(12, 2.4 * len(data) + 0.8), sharex=True,
                             squeeze=False)
    for ax, (name, d) in zip(axes[:, 0], data.items()):
        slip = (d["rrsr"] - 0.5).abs() * 100.0
        slip = slip.where(d["vehicle_speed"] > cosim.SLIP_SPEED_MIN_M_PER_S)
        ax.plot(d["time"], slip, color=STRATEGY_COLORS[name], lw=0.7,
                label="|RRSR - 0.5|, v > 1 m/s (regulated slip)")
        controlled = name in ("vsc_only", "concurrent", "concurrent_sdp")
        if controlled:
            ax.plot(d["time"], d["slip_desired"] * 100.0, color="black", lw=0.8, ls="--",
                    label="desired slip (DP table)")
        ax.set_ylabel("slip (%)")
        ax.set_title(f"{STRATEGY_LABELS[name]}" + ("" if controlled else " (no stability control)"),
                     fontsize=10)
        top = float(np.nanpercentile(slip, 99.5)) if slip.notna().any() else 1.0
        ax.set_ylim(0, max(top, float(d["slip_desired"].max() * 100.0)) * 1.2 + 1e-3)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"{cycle}: regulated slip and desired slip (axis clipped at the 99.5th percentile)")
    save(fig, "slip.png")

    # Fuel rate per strategy, and the fuel burnt.
    fig, axes = plt.subplots(len(data) + 1, 1, figsize=(12, 2.2 * (len(data) + 1) + 0.8),
                             sharex=True, squeeze=False)
    for ax, (name, d) in zip(axes[:-1, 0], data.items()):
        ax.plot(d["time"], d["fuel_rate"] * 1e3, color=STRATEGY_COLORS[name], lw=0.6)
        ax.set_ylabel("fuel rate (g/s)")
        ax.set_title(f"{STRATEGY_LABELS[name]}", fontsize=10)
        ax.grid(alpha=0.3)
    ax = axes[-1, 0]
    for name, d in data.items():
        ax.plot(d["time"], d["fuel_mass"] * 1e3, color=STRATEGY_COLORS[name], lw=1.0,
                label=STRATEGY_LABELS[name])
    ax.set_ylabel("fuel burnt (g)")
    ax.set_xlabel("time (s)")
    ax.set_title("fuel burnt since the start (raw)", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(f"{cycle}: engine fuel rate")
    save(fig, "fuel.png")
    return written


# --- command line -------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="compare.py",
        description="Run baseline, EM only, VSC only and concurrent through the co-simulation on "
                    "each cycle; write compare.json, compare.md and plots.",
        formatter_class=cosim.HelpFormatter)
    p.add_argument("--cycle", action="append", default=None,
                   help="plant cycle: a built-in name or a CSV path; repeat for several "
                   "(default: ftp75)")
    p.add_argument("--out", type=pathlib.Path, default=cosim.ROOT / "out", help="output folder")
    p.add_argument("--mu", type=cosim._float, help="road friction where the cycle has no mu column")
    p.add_argument("--soc-init", type=cosim._float, help="initial SOC (default: the plant's 0.55)")
    p.add_argument("--step", type=cosim._positive_float, default=0.01, help="communication step, s")
    p.add_argument("--output-interval", type=cosim._positive_float, default=0.1,
                   help="interval of the rows of each result.csv, s")
    p.add_argument("--stop-time", type=cosim._float,
                   help="end of every run, s (default: each cycle's duration)")
    p.add_argument("--start-values", nargs="+", default=[], metavar="NAME=VALUE",
                   help="start values for every run (as cosim.py --start-values)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (1: in this process)")
    p.add_argument("--soc-fit", type=cosim._float, nargs="+", metavar="SOC",
                   help="also run every strategy from these initial SOCs and fit fuel against "
                   "net battery energy (SAE J1711 style)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--plant", type=pathlib.Path, default=cosim.DEFAULT_PLANT, help="plant FMU")
    p.add_argument("--controller", type=pathlib.Path, default=cosim.DEFAULT_CONTROLLER,
                   help="controller FMU")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    started = time.perf_counter()
    try:
        if args.jobs < 1:
            raise cosim.UsageError(f"--jobs {args.jobs}: must be at least 1")
        cycles = args.cycle or ["ftp75"]
        resolved = [cosim.resolve_cycle(c) for c in cycles]
        names = [cosim.cycle_name(c) for c in cycles]
        if len(set(names)) != len(names):
            raise cosim.UsageError(f"--cycle: two cycles have the same name ({', '.join(names)})")
        options = {
            "plant": str(args.plant), "controller": str(args.controller), "mu": args.mu,
            "soc_init": args.soc_init, "step": args.step, "output_interval": args.output_interval,
            "stop_time": args.stop_time,
            "start_values": cosim.parse_start_values(args.start_values),
        }
        for path in (args.plant, args.controller):
            if not path.is_file():
                raise cosim.UsageError(f"{path} does not exist (build it with scripts/build-fmus)")
        for key in options["start_values"]:
            if key.split(".")[-1] in ("strategy", "cycle"):
                raise cosim.UsageError(f"--start-values {key}: compare.py sets the strategy and "
                                       "the cycle itself")
        strategies = runnable_strategies(args.controller)

        # The task list: the nominal runs, then the SOC-fit runs.
        tasks = []
        for cycle, name in zip(resolved, names):
            for strategy in strategies:
                tasks.append((name, cycle, strategy, None))
        nominal_soc = args.soc_init if args.soc_init is not None else 0.55
        fit_socs = sorted({soc for soc in args.soc_fit or [] if abs(soc - nominal_soc) > 1e-12})
        for soc in fit_socs:
            for cycle, name in zip(resolved, names):
                for strategy in strategies:
                    tasks.append((name, cycle, strategy, soc))
        log(f"{len(tasks)} co-simulations ({', '.join(names)} x {len(strategies)} strategies"
            f"{' x ' + str(1 + len(fit_socs)) + ' initial SOCs' if fit_socs else ''}), "
            f"{args.jobs} job(s), results under {args.out}")

        def out_dir(name: str, strategy: str, soc: float | None) -> str:
            base = args.out / name / strategy
            return str(base if soc is None else base / "soc_fit" / f"soc_init_{soc:g}")

        results: dict[tuple, dict] = {}

        def done(task, summary: dict, seconds: float) -> None:
            name, _, strategy, soc = task
            results[(name, strategy, soc)] = summary
            extra = f" soc_init {soc:g}" if soc is not None else ""
            log(f"{len(results)}/{len(tasks)} {name} {strategy}{extra}: {seconds:.1f} s "
                f"({summary['realtime_factor']:.0f}x real time), fuel "
                f"{summary['fuel_l_per_100km']:.3f} l/100 km (raw {summary['fuel_l_per_100km_raw']:.3f}), "
                f"slip {summary['mean_slip_pct']:.4f} %, SOC end {summary['soc_end']:.4f}; "
                f"{time.perf_counter() - started:.0f} s elapsed")

        if args.jobs == 1:
            for task in tasks:
                name, cycle, strategy, soc = task
                log(f"{name} {strategy}{f' soc_init {soc:g}' if soc is not None else ''}: started")
                t0 = time.perf_counter()
                summary = run_one(cycle, strategy, options, out_dir(name, strategy, soc), soc)
                done(task, summary, time.perf_counter() - t0)
        else:
            context = multiprocessing.get_context("spawn")
            with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs, mp_context=context) as pool:
                futures = {}
                for task in tasks:
                    name, cycle, strategy, soc = task
                    futures[pool.submit(run_one, cycle, strategy, options,
                                        out_dir(name, strategy, soc), soc)] = task
                for future in concurrent.futures.as_completed(futures):
                    task = futures[future]
                    summary = future.result()
                    done(task, summary, summary["wall_s"])
    except cosim.UsageError as e:
        print(f"compare.py: error: {e}", file=sys.stderr)
        return 2
    except cosim.CosimError as e:
        print(f"compare.py: co-simulation failed: {e}", file=sys.stderr)
        return 1

    # compare.json: {"cycles": {cycle: {strategy: summary}}}
    cycles_out: dict[str, dict[str, dict]] = {}
    for name in names:
        cycles_out[name] = {}
        for strategy in strategies:
            summary = dict(results[(name, strategy, None)])
            if args.soc_fit:
                points = [(summary["soc_init"], summary["battery_energy_change_j"], summary["fuel_kg"])]
                points += [(soc, results[(name, strategy, soc)]["battery_energy_change_j"],
                            results[(name, strategy, soc)]["fuel_kg"]) for soc in fit_socs]
                points.sort()
                summary.update(summaries.j1711_fit(points, summary["distance_km"],
                                         summary["fuel_density_kg_per_l"]))
            cycles_out[name][strategy] = summary
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "compare.json").write_text(
        json.dumps(cosim.json_safe({"cycles": cycles_out}), indent=2, allow_nan=False) + "\n")
    table = markdown_table(cycles_out)
    (args.out / "compare.md").write_text(table)
    if not args.no_plots:
        for name in names:
            written = plot_cycle(name, args.out / name)
            log(f"{name}: plots {', '.join(p.name for p in written)}")
    print(table)
    log(f"wrote {args.out / 'compare.json'} and {args.out / 'compare.md'} in "
        f"{time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
