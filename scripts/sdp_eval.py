#!/usr/bin/env python3
"""Evaluates the stochastic-DP policy (controller strategy 4) against the other strategies and
against the deterministic DP optimum, on the cycles it was trained on and on cycles it never saw.

Steps:

1. ``hevdp sdp --train ftp75,hwfet,us06`` once more (unless ``--no-solve``): the convergence
   report of policy iteration, value iteration and modified policy iteration
   (``OUT/solve_report.json``), the PNG slices of the policy (``OUT/policy/``), and a check that
   the committed policy file is what the solver produces.

For every cycle (training: FTP-75, HWFET, US06; test: UDDS, WLTC 3b, NEDC and the JN1015, Indian
highway and Indian urban CSVs of ../shared/cycles, passed by path):

2. the deterministic DP optimum of the EM-only problem, ``hevdp solve --problem em`` (the
   simplified model, from SOC 0.55 into [0.55, 0.56]): the lower bound;
3. ``hevdp sdp --policy ... --evaluate``: the same DP again (cross-checked against step 2), the
   DP's fuel for final SOCs 0.45-0.65 (for comparisons at equal battery energy change), and the
   policy run on the DP's own simplified model with the DP ending where the policy ended;
4. the coupled co-simulation (``hevtools.cosim``, HevPlant.fmu + HevController.fmu) of baseline (0),
   EM only (1), concurrent (3) and the SDP policy (4), started warm (coolant at the thermostat
   temperature, as the DP's hot-engine fuel map) and, with ``--cold``, also from the plant's
   default cold start.

5. The SAE J1711-style check of the SOC correction: baseline and SDP on FTP-75 (``--soc-fit``)
   from initial SOCs 0.45 to 0.65, warm; the slope of fuel against battery energy is the factor
   that is right for that strategy, and the fit's value at zero energy change its charge-neutral
   fuel.

Fuel is compared two ways:

- **SOC-corrected** with hevtools.cosim's equivalence factor (``SOC_CORRECTION_KG_PER_J``), the
  DP bound corrected by the same factor (its end SOC hardly differs from the start);
- **at equal battery energy change**: the run's fuel against the DP's fuel for the same net
  battery energy change, interpolated linearly in the DP's fuel-against-final-SOC curve. This
  needs no equivalence factor, and so cannot flatter a strategy that ends low.

Writes ``OUT/table.md`` and ``OUT/table.json`` (and the runs' summaries under ``OUT/cosim/``,
the DP summaries under ``OUT/dp/``); progress goes to stderr.

    scripts/sdp_eval.py                       # everything but the cold runs, about 5 minutes
    scripts/sdp_eval.py --cold --jobs 2       # also the cold-start runs (about 8 minutes)
    scripts/sdp_eval.py --cycles udds --stop-time 120 --soc-fit --out /tmp/sdp   # a quick look
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import os
import pathlib
import subprocess
import sys
import time

import numpy as np

from hevtools import cosim, summaries

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent

SHARED = ROOT.parent / "shared" / "cycles"
TRAIN = ["ftp75", "hwfet", "us06"]
TEST = ["udds", "wltc3b", "nedc", str(SHARED / "jn1015.csv"), str(SHARED / "india_hwy.csv"),
        str(SHARED / "india_urban.csv")]
#: Strategies compared: (controller code, label).
STRATEGIES = [(0, "baseline"), (1, "EM only"), (3, "concurrent"), (4, "SDP")]
#: Coolant temperature of a warm start: the thermostat temperature of the default vehicle, K.
WARM_COOLANT_K = 363.15
POLICY = ROOT / "fmu-controller" / "resources" / "sdp_policy.json"
HEVDP = ROOT / "target" / "release" / "hevdp"


def log(message: str) -> None:
    print(f"[sdp_eval] {message}", file=sys.stderr, flush=True)


def name_of(cycle: str) -> str:
    return cosim.cycle_name(cycle)


def run_json(cmd: list[str]) -> dict:
    out = subprocess.run([str(c) for c in cmd], cwd=ROOT, check=True, capture_output=True,
                         text=True)
    lines = [line for line in out.stdout.splitlines() if line.strip()]
    return json.loads(lines[-1])


def dp_solve(cycle: str, out: pathlib.Path) -> dict:
    """``hevdp solve --problem em`` on the cycle; its summary.json."""
    directory = out / "dp" / name_of(cycle)
    subprocess.run([str(HEVDP), "solve", "--problem", "em", "--cycle", cycle, "--out",
                    str(directory), "--no-plots", "--quiet"], cwd=ROOT, check=True,
                   capture_output=True, text=True)
    return json.loads((directory / "summary.json").read_text())


def cosim_one(cycle: str, code: int, warm: bool, stop_time: float | None,
              out_dir: str, soc_init: float | None = None) -> dict:
    """One co-simulation (runs in a worker process); writes its summary.json."""
    values: dict = {"controller.strategy": code}
    if warm:
        values["coolant_temperature_init"] = WARM_COOLANT_K
    config = cosim.RunConfig(cycle=cosim.resolve_cycle(cycle), start_values=values,
                             stop_time=stop_time, soc_init=soc_init)
    result = cosim.run(config)
    cosim.write_summary(result.summary, _mkdir(pathlib.Path(out_dir)) / "summary.json")
    return result.summary


def _mkdir(path: pathlib.Path) -> pathlib.Path:
    path.mkdir(parents=True, exist_ok=True)
    return path


def interp_dp_fuel_g(curve: list[dict], energy_j: float) -> float | None:
    """The DP's fuel for a net battery energy change, linear between the curve's points (None
    outside the curve)."""
    pts = sorted((c["battery_energy_change_j"], c["fuel_g"]) for c in curve)
    xs = [p[0] for p in pts]
    if len(pts) < 2 or not (xs[0] <= energy_j <= xs[-1]):
        return None
    return float(np.interp(energy_j, xs, [p[1] for p in pts]))


def pct(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or not b:
        return None
    return 100.0 * (a / b - 1.0)


def fmt(x: float | None, spec: str = ".3f") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def fmt_pct(x: float | None) -> str:
    return "-" if x is None else f"{x:+.1f} %"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=pathlib.Path, default=ROOT / "out" / "sdp")
    p.add_argument("--policy", type=pathlib.Path, default=POLICY)
    p.add_argument("--train", nargs="+", default=TRAIN, help="training cycles (reported as such)")
    p.add_argument("--cycles", nargs="+", default=TEST, help="test cycles (names or CSV paths)")
    p.add_argument("--cold", action="store_true", help="also run the co-simulations cold")
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    p.add_argument("--stop-time", type=float, default=None,
                   help="cut the co-simulations short (for a quick look; the DP runs the whole cycle)")
    p.add_argument("--no-build", action="store_true",
                   help="do not build hevdp and HevController.fmu (and a missing HevPlant.fmu) first")
    p.add_argument("--soc-fit", nargs="*", default=["ftp75"], metavar="CYCLE",
                   help="cycles for the SAE J1711-style check of the SOC correction (baseline and "
                   "SDP from initial SOCs 0.45-0.65, warm); none: skip")
    p.add_argument("--no-solve", action="store_true",
                   help="do not solve the SDP again for the convergence report and the plots")
    args = p.parse_args(argv)
    started = time.perf_counter()
    out = _mkdir(args.out)
    if not args.no_build:
        log("building hevdp and the FMUs")
        subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "hevdp"], cwd=ROOT,
                       check=True)
        # The controller is what this evaluates; the plant is built only when missing.
        wanted = ["HevController"] + ([] if cosim.DEFAULT_PLANT.is_file() else ["HevPlant"])
        subprocess.run([str(ROOT / "scripts" / "build-fmus"), *wanted], cwd=ROOT, check=True,
                       capture_output=True)
    for c in args.train + args.cycles:
        if ("/" in c or c.endswith(".csv")) and not pathlib.Path(c).is_file():
            log(f"error: cycle file {c} does not exist")
            return 2
    cycles = [(c, "train") for c in args.train] + [(c, "test") for c in args.cycles]
    k = cosim.SOC_CORRECTION_KG_PER_J

    # --- the solve: convergence figures, plots, and a check of the policy file ----------------
    if not args.no_solve:
        log("solving the stochastic DP again (convergence report, plots)")
        fresh = out / "sdp_policy_regenerated.json"
        run_json([HEVDP, "sdp", "--train", ",".join(TRAIN), "--out", fresh,
                  "--report", out / "solve_report.json", "--plots", out / "policy"])
        same = json.loads(fresh.read_text())["tables"] == json.loads(args.policy.read_text())["tables"]
        log("the regenerated policy equals " + str(args.policy) if same else
            f"warning: the regenerated policy differs from {args.policy}")

    # --- DP and the policy on the simplified model --------------------------------------------
    log("DP bounds and the policy on the simplified model")
    evaluation = run_json([HEVDP, "sdp", "--policy", args.policy, "--no-plots",
                           "--soc-correction-kg-per-j", repr(k), "--evaluate",
                           ",".join(c for c, _ in cycles)])["evaluation"]
    rows = []
    for (cycle, role), ev in zip(cycles, evaluation):
        solve = dp_solve(cycle, out)
        dp = ev["dp"]
        if abs(solve["fuel_g"] - dp["fuel_g"]) > 1e-6 * dp["fuel_g"]:
            raise SystemExit(f"{cycle}: hevdp solve ({solve['fuel_g']} g) and hevdp sdp "
                             f"--evaluate ({dp['fuel_g']} g) disagree on the DP optimum")
        rows.append({"cycle": name_of(cycle), "cycle_value": cycle, "role": role,
                     "distance_km": dp["distance_km"], "dp": dp, "dp_solve": solve,
                     "dp_curve": ev["dp_curve"], "sdp_simplified": ev["sdp_simplified"],
                     "dp_same_end_as_sdp": ev["dp_same_end_as_sdp"], "cosim": {}})

    # --- co-simulations ------------------------------------------------------------------------
    temps = [("warm", True)] + ([("cold", False)] if args.cold else [])
    jobs = [(row, code, label, temp, warm) for row in rows for temp, warm in temps
            for code, label in STRATEGIES]
    log(f"{len(jobs)} co-simulations on {args.jobs} worker(s)")
    with concurrent.futures.ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {
            pool.submit(cosim_one, row["cycle_value"], code, warm, args.stop_time,
                        str(out / "cosim" / temp / row["cycle"] / str(code))):
            (row, label, temp) for row, code, label, temp, warm in jobs}
        for n, future in enumerate(concurrent.futures.as_completed(futures), 1):
            row, label, temp = futures[future]
            s = future.result()
            row["cosim"].setdefault(temp, {})[label] = s
            log(f"{n}/{len(jobs)} {row['cycle']} {label} {temp}: "
                f"{s['fuel_l_per_100km']:.3f} l/100 km, SOC end {s['soc_end']:.3f}")

    # --- J1711-style check of the SOC correction: fuel against dE from several initial SOCs ---
    fits = []
    if args.soc_fit and args.stop_time is None:
        socs = [0.45, 0.5, 0.55, 0.6, 0.65]
        fit_jobs = [(c, code, label, soc) for c in args.soc_fit for code, label in
                    (STRATEGIES[0], STRATEGIES[-1]) for soc in socs]
        log(f"{len(fit_jobs)} co-simulations for the SOC-correction check")
        with concurrent.futures.ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            done = list(pool.map(cosim_one, *zip(*[
                (c, code, True, None, str(out / "soc_fit" / name_of(c) / str(code) / f"{soc:g}"), soc)
                for c, code, _, soc in fit_jobs])))
        for c in args.soc_fit:
            for code, label in (STRATEGIES[0], STRATEGIES[-1]):
                pts = [(soc, s) for (cc, co, _, soc), s in zip(fit_jobs, done)
                       if cc == c and co == code]
                de = np.array([s["battery_energy_change_j"] for _, s in pts])
                fuel = np.array([s["fuel_kg"] for _, s in pts])
                slope, intercept = np.polyfit(de, fuel, 1)
                km = pts[0][1]["distance_km"]
                nominal = next(s for soc, s in pts if abs(soc - 0.55) < 1e-9)
                fits.append({
                    "cycle": name_of(c), "strategy": label, "slope_g_per_mj": slope * 1e9,
                    "fuel_l_per_100km_at_zero_energy": intercept / summaries.fuel_density_of([s for _, s in pts]) / (km / 100),
                    "fuel_l_per_100km_corrected_from_055": nominal["fuel_l_per_100km"],
                    "points": [{"soc_init": soc, "soc_end": s["soc_end"],
                                "battery_energy_change_j": s["battery_energy_change_j"],
                                "fuel_kg": s["fuel_kg"]} for soc, s in pts]})
                log(f"SOC fit {name_of(c)} {label}: {slope * 1e9:.1f} g/MJ")

    # --- figures ------------------------------------------------------------------------------
    for row in rows:
        dp = row["dp"]
        row["gaps"] = {}
        for temp, runs in row["cosim"].items():
            for label, s in runs.items():
                dp_equal = interp_dp_fuel_g(row["dp_curve"], s["battery_energy_change_j"])
                full = args.stop_time is None
                row["gaps"].setdefault(temp, {})[label] = {
                    "fuel_l_per_100km": s["fuel_l_per_100km"],
                    "fuel_l_per_100km_raw": s["fuel_l_per_100km_raw"],
                    "soc_end": s["soc_end"],
                    "engine_starts": s["engine_starts"],
                    "gap_soc_corrected_pct": pct(s["fuel_l_per_100km"], dp["fuel_l_per_100km"]) if full else None,
                    "dp_fuel_g_at_equal_energy": dp_equal if full else None,
                    "gap_equal_energy_pct": pct(1000.0 * s["fuel_kg"], dp_equal) if full else None,
                }
        sim, same = row["sdp_simplified"], row["dp_same_end_as_sdp"]
        row["gaps"]["simplified"] = {"SDP": {
            "fuel_l_per_100km": sim["fuel_l_per_100km"],
            "fuel_l_per_100km_raw": sim["fuel_l_per_100km_raw"],
            "soc_end": sim["soc_end"], "engine_starts": sim["engine_starts"],
            "gap_soc_corrected_pct": pct(sim["fuel_l_per_100km"], dp["fuel_l_per_100km"]),
            "dp_fuel_g_at_equal_energy": same["fuel_g"],
            "gap_equal_energy_pct": pct(sim["fuel_g"], same["fuel_g"]),
        }}

    def mean(role: str, temp: str, label: str, key: str) -> float | None:
        v = [r["gaps"][temp][label][key] for r in rows
             if r["role"] == role and temp in r["gaps"] and label in r["gaps"][temp]
             and r["gaps"][temp][label][key] is not None]
        return sum(v) / len(v) if v else None

    labels = [label for _, label in STRATEGIES]
    means = {role: {temp: {label: {key: mean(role, temp, label, key) for key in
                                   ("gap_soc_corrected_pct", "gap_equal_energy_pct")}
                           for label in (labels if temp != "simplified" else ["SDP"])}
                    for temp in [t for t, _ in temps] + ["simplified"]}
             for role in ("train", "test")}
    report_path = out / "solve_report.json"
    solve_report = json.loads(report_path.read_text()) if report_path.is_file() else None
    policy_provenance = json.loads(args.policy.read_text())["provenance"]
    result = {"soc_correction_kg_per_j": k, "warm_coolant_k": WARM_COOLANT_K,
              "policy": str(args.policy), "policy_provenance": policy_provenance,
              "stop_time": args.stop_time, "cycles": rows, "mean_gaps_pct": means,
              "solve_report": solve_report, "soc_fits": fits,
              "wall_s": time.perf_counter() - started}
    (out / "table.json").write_text(json.dumps(cosim.json_safe(result), indent=1) + "\n")
    text = markdown(result, temps)
    (out / "table.md").write_text(text)
    print(text)
    log(f"done in {time.perf_counter() - started:.0f} s; {out / 'table.md'}, {out / 'table.json'}")
    return 0


def table_head(title: str, columns: list[str], labels: list[str]) -> list[str]:
    """A section's heading and the head of its table: `columns`, then one column per strategy
    label and one for the SDP on the DP's model."""
    names = columns + labels + ["SDP on the DP's model"]
    return ["", f"## {title}", "", "| " + " | ".join(names) + " |", "|" + "---|" * len(names)]


def mean_gap_rows(result: dict, temp: str, labels: list[str], key: str, dp_column: bool) -> list[str]:
    """The table rows of the mean gap `key` over the training and over the test cycles, at the
    `temp` start and of the SDP on the DP's model (the DP's own cell empty where the table has one)."""
    lead = "| " if dp_column else ""
    out = []
    for role in ("train", "test"):
        m = result["mean_gaps_pct"][role]
        cells = [fmt_pct(m[temp][lb][key]) for lb in labels]
        cells.append(fmt_pct(m["simplified"]["SDP"][key]))
        out.append(f"| mean gap | {role} | {lead}" + " | ".join(cells) + " |")
    return out


def markdown(result: dict, temps) -> str:
    rows = result["cycles"]
    labels = [label for _, label in STRATEGIES]
    lines = ["# Stochastic DP policy: evaluation", ""]
    prov = result["policy_provenance"]
    lines.append(f"Policy trained on {prov['cycle']} ({prov['tool']} {prov['tool_version']}); "
                 f"co-simulation fuel SOC-corrected with k = {result['soc_correction_kg_per_j']:.3g} "
                 f"kg/J (cosim.py); warm start = coolant at {result['warm_coolant_k']} K. "
                 "DP = deterministic EM-only optimum on the simplified model (`hevdp solve "
                 "--problem em`, SOC 0.55 -> [0.55, 0.56]). Gaps are to the DP, in percent.")
    if result["stop_time"] is not None:
        lines.append(f"\n**Co-simulations cut at {result['stop_time']} s: their gaps are not "
                     "computed.**")
    for temp, _ in temps:
        lines += table_head(f"Fuel, l/100 km, SOC-corrected ({temp} start), and gap to the DP",
                            ["cycle", "set", "DP"], labels)
        for r in rows:
            g = r["gaps"]
            cells = [f"{fmt(g[temp][lb]['fuel_l_per_100km'])} ({fmt_pct(g[temp][lb]['gap_soc_corrected_pct'])})"
                     for lb in labels]
            sim = g["simplified"]["SDP"]
            cells.append(f"{fmt(sim['fuel_l_per_100km'])} ({fmt_pct(sim['gap_soc_corrected_pct'])})")
            lines.append(f"| {r['cycle']} | {r['role']} | {fmt(r['dp']['fuel_l_per_100km'])} | "
                         + " | ".join(cells) + " |")
        lines += mean_gap_rows(result, temp, labels, "gap_soc_corrected_pct", dp_column=True)
        lines += table_head(f"Gap to the DP at equal battery energy change ({temp} start)",
                            ["cycle", "set"], labels)
        for r in rows:
            g = r["gaps"]
            cells = [fmt_pct(g[temp][lb]["gap_equal_energy_pct"]) for lb in labels]
            cells.append(fmt_pct(g["simplified"]["SDP"]["gap_equal_energy_pct"]))
            lines.append(f"| {r['cycle']} | {r['role']} | " + " | ".join(cells) + " |")
        lines += mean_gap_rows(result, temp, labels, "gap_equal_energy_pct", dp_column=False)
        lines += table_head(f"SOC at the end (from 0.55) and engine starts ({temp} start)",
                            ["cycle", "DP"], labels)
        for r in rows:
            g = r["gaps"]
            cells = [f"{fmt(g[temp][lb]['soc_end'])} / {g[temp][lb]['engine_starts']}" for lb in labels]
            sim = g["simplified"]["SDP"]
            cells.append(f"{fmt(sim['soc_end'])} / {sim['engine_starts']}")
            lines.append(f"| {r['cycle']} | {fmt(r['dp']['soc_end'])} | " + " | ".join(cells) + " |")
    if result.get("soc_fits"):
        lines += ["", "## SOC-correction check (warm start, initial SOC 0.45 to 0.65)", "",
                  "Slope of fuel against net battery energy change (SAE J1711-style fit) and "
                  "the fit's charge-neutral fuel, against the fixed-factor correction of the run "
                  "from 0.55.", "",
                  "| cycle | strategy | slope, g/MJ | fuel at dE = 0, l/100 km | corrected with k, from 0.55 | SOC end from 0.45 / 0.55 / 0.65 |",
                  "|---|---|---|---|---|---|"]
        for f in result["soc_fits"]:
            ends = {round(p["soc_init"], 2): p["soc_end"] for p in f["points"]}
            lines.append(f"| {f['cycle']} | {f['strategy']} | {f['slope_g_per_mj']:.1f} | "
                         f"{f['fuel_l_per_100km_at_zero_energy']:.3f} | "
                         f"{f['fuel_l_per_100km_corrected_from_055']:.3f} | "
                         f"{ends.get(0.45, math.nan):.3f} / {ends.get(0.55, math.nan):.3f} / "
                         f"{ends.get(0.65, math.nan):.3f} |")
    rep = result.get("solve_report")
    if rep:
        lines += ["", "## Solve", ""]
        g = rep["grids"]
        lines.append(
            f"{rep['states']} states (demand {g['wheel_power_demand']['points']} x speed "
            f"{g['vehicle_speed']['points']} x SOC {g['soc']['points']}), TSR "
            f"{g['tsr']['points']} points, discount {rep['discount']}, "
            f"{rep['transitions']} training transitions, {rep['saturated_points']} saturated "
            f"demand points, {rep['states_without_input']} states without a feasible input; "
            f"model tabulation {rep['tabulate_s']:.2f} s.")
        lines += ["", "| algorithm | iterations | evaluation sweeps | residual, g | error bound, g | time, s | policy differences |",
                  "|---|---|---|---|---|---|---|"]
        pi = rep["policy_iteration"]
        lines.append(f"| {pi['algorithm']} (exported) | {pi['iterations']} | {pi['evaluation_sweeps']} | "
                     f"{pi['residual_g']:.2e} | {pi['error_bound_g']:.2e} | {pi['solve_s']:.1f} | - |")
        for c in rep["comparisons"]:
            v = c["convergence"]
            lines.append(f"| {v['algorithm']} | {v['iterations']} | {v['evaluation_sweeps']} | "
                         f"{v['residual_g']:.2e} | {v['error_bound_g']:.2e} | {v['solve_s']:.1f} | "
                         f"{c['policy_differences']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
