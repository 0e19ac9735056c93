#!/usr/bin/env python3
"""Regenerates the measured tables of docs/results.md (SPEC section 9) from the built tools.

1. The deterministic DP (`hevdp compare`, thesis Table 3.3 analogue) on FTP-75 at mu 0.9 and
   0.4, and on the low-friction scenarios: EM only, the thesis's VSC only (engine-only vehicle),
   VSC only on the hybrid vehicle, concurrent, and what a free split is worth.
2. The main job: every strategy in the coupled co-simulation on FTP-75 (a training cycle).
3. The test set (scripts/evaluate.py): every strategy on the cycles and scenarios the tuning
   never saw, fuel SOC-corrected and at equal battery energy, the slips, every rule's active
   time, and issue 12's targets with the measured figures.
4. The committed tables' extraction report (which axes carry information) and the tuned
   parameters (data/controller/tuned.json, scripts/tune.py).

Each table replaces the block between `<!-- BEGIN results:NAME -->` and `<!-- END results:NAME
-->` in docs/results.md; the prose around the blocks is kept. The runs' files go to
out/results/. About 10 minutes on two cores.

    scripts/results.py                 # regenerate every block
    scripts/results.py --only dp       # only the DP tables
    scripts/results.py --check         # print the tables, leave the document alone
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys

import evaluate  # scripts/evaluate.py
from hevtools import cosim, docblock

ROOT = pathlib.Path(__file__).resolve().parent.parent
RELEASE = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release"
DOC = ROOT / "docs" / "results.md"
OUT = ROOT / "out" / "results"
PYTHON = ROOT / ".venv" / "bin" / "python"

#: SPEC section 9: thesis Table 3.3 (DP, FTP-75) and Table 4.3 (rule-based, UDDS + Indian highway).
THESIS_DP = {"em_fuel": 8.3, "vsc_slip": 3.6, "conc_fuel": 7.5, "conc_slip": 3.4,
             "fuel_pct": -9.63, "slip_pct": -5.5}
THESIS_RULES = {"em_fuel": 8.5, "vsc_slip": 3.7, "conc_fuel": 7.1, "conc_slip": 3.25,
                "fuel_pct": -16.47, "slip_pct": -12.16}
STRATEGIES = cosim.STRATEGIES
LABELS = {"baseline": "baseline", "em_only": "EM only", "vsc_only": "VSC only",
          "concurrent": "concurrent", "sdp": "SDP (strategy 4)",
          "concurrent_sdp": "concurrent + SDP (strategy 5)"}
MUS = [0.9, 0.4]
#: The scenarios of the DP table: (label, cycle file, set).
DP_SCENARIOS = [("us06_snow", "data/cycles/us06_snow.csv", "training"),
                ("wltc3b_snow", "data/cycles/wltc3b_snow.csv", "test"),
                ("ftp75_winter", "data/cycles/ftp75_winter.csv", "training"),
                ("udds_ice", "data/cycles/udds_ice.csv", "test")]


def run(cmd: list[str], **kw) -> str:
    print(f"[results] {' '.join(str(c) for c in cmd)}", file=sys.stderr)
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed ({proc.returncode}): {proc.stderr[-3000:]}")
    return proc.stdout


def dp_compare(cycle: str, mu: float | None, tsf_points: int | None = None) -> dict:
    cmd = [RELEASE / "hevdp", "compare", "--cycle", cycle, "--json", "--quiet"]
    if mu is not None:
        cmd += ["--mu", str(mu)]
    if tsf_points is not None:
        cmd += ["--tsf-points", str(tsf_points)]
    return json.loads(run(cmd, cwd=ROOT).strip().splitlines()[-1])


def dp_rows(cases: list[tuple[str, dict]]) -> list[str]:
    head = "| case | " + " | ".join(label for label, _ in cases) + " |"
    lines = [head, "|---|" + "---|" * len(cases)]

    def row(label, fmt):
        lines.append(f"| {label} | " + " | ".join(fmt(r) for _, r in cases) + " |")

    row("EM only, fuel l/100 km (boundary line)", lambda r: f"{r['em_fuel_l_per_100km']:.3f}")
    row("EM only, fuel (level set, as concurrent)",
        lambda r: f"{r['em_same_method_fuel_l_per_100km']:.3f}")
    row("EM only (static split), slip % / tyre slip %",
        lambda r: f"{r['em_rrsr_slip_pct']:.4f} / {r['em_tyre_slip_pct']:.3f}")
    row("VSC only, engine-only vehicle (thesis): slip % / tyre slip %",
        lambda r: f"{r['vsc_rrsr_slip_pct']:.4f} / {r['vsc_tyre_slip_pct']:.3f}")
    row("VSC only, hybrid (EM at its optimum): fuel / slip %",
        lambda r: f"{r['vsc_hybrid_fuel_l_per_100km']:.3f} / {r['vsc_hybrid_rrsr_slip_pct']:.4f}")
    row("concurrent: fuel / slip % / tyre slip %",
        lambda r: (f"{r['concurrent_fuel_l_per_100km']:.3f} / {r['concurrent_rrsr_slip_pct']:.4f}"
                   f" / {r['concurrent_tyre_slip_pct']:.3f}"))
    row("concurrent against EM only (fuel, same method)",
        lambda r: f"{-r['fuel_improvement_pct']:+.2f} %")
    row("concurrent against VSC only, engine-only (slip)",
        lambda r: f"{-r['slip_improvement_pct']:+.2f} %")
    row("concurrent against VSC only, hybrid (slip, one vehicle)",
        lambda r: f"{-r['slip_improvement_vs_hybrid_pct']:+.2f} %")
    row("value of a free split for fuel: EM (static split) - concurrent at slip weight 0",
        lambda r: f"{r['tsf_fuel_value_l_per_100km']:+.4f} l/100 km")
    row("solve s: EM, VSC, VSC hybrid, concurrent, concurrent fuel only",
        lambda r: ", ".join(f"{x:.1f}" for x in r["solve_s"]))
    return lines


def dp_block() -> str:
    cases = [(f"FTP-75, mu {mu}", dp_compare("ftp75", mu)) for mu in MUS]
    # The split grid the tables are extracted on (docs/tables.md): 41 TSF points.
    cases.append(("FTP-75, mu 0.9, TSF 41 points", dp_compare("ftp75", 0.9, 41)))
    t = THESIS_DP
    lines = dp_rows(cases)
    lines += ["", f"Thesis Table 3.3 (its own vehicle and model): EM only {t['em_fuel']} l/100 km, "
              f"VSC only {t['vsc_slip']} % slip, concurrent {t['conc_fuel']} l/100 km "
              f"({t['fuel_pct']:+.2f} %) and {t['conc_slip']} % ({t['slip_pct']:+.2f} %). Slip is "
              "the regulated slip |RRSR - 0.5| x 100 (the DP's cost), tyre slip SPEC 9's mean "
              f"tyre slip. Slip weight {cases[0][1]['slip_weight_g_per_s']:g} g per unit "
              "regulated slip and second; SOC from 0.55 back into [0.55, 0.56]; thesis grids "
              "(SOC 61 x RRSR 41, TSR 21 x TSF 11), the last column with TSF on 41 points."]
    return "\n".join(lines)


def dp_scenarios_block() -> str:
    cases, infeasible = [], []
    for name, path, kind in DP_SCENARIOS:
        try:
            cases.append((f"{name} ({kind})", dp_compare(str(ROOT / path), None, 41)))
        except RuntimeError as e:
            # The DP follows the trace exactly; a launch on ice beyond adhesion has no feasible
            # path (the plant's driver falls behind instead).
            reason = str(e).split("hevdp: ")[-1].strip().splitlines()[0]
            infeasible.append(f"{name} ({kind}): {reason}")
    lines = dp_rows(cases)
    lines += ["", "TSF on 41 points (the split grid of the tables), the other grids the thesis's."]
    if infeasible:
        lines += ["", "No feasible DP path: " + "; ".join(infeasible) + "."]
    return "\n".join(lines)


def cosim_runs(cycle: str, mu: float, out: pathlib.Path) -> dict:
    run([PYTHON, ROOT / "scripts" / "compare.py", "--cycle", cycle, "--mu", str(mu), "--jobs",
         str(min(os.cpu_count() or 1, 6)), "--no-plots", "--out", out])
    return next(iter(json.loads((out / "compare.json").read_text())["cycles"].values()))


def cosim_block(name: str, cycle: str) -> str:
    results = {mu: cosim_runs(cycle, mu, OUT / f"{name}-mu{mu}") for mu in MUS}
    any_run = next(iter(results[MUS[0]].values()))
    head, rule = "| strategy |", "|---|"
    for mu in MUS:
        head += (f" mu {mu}: fuel l/100 km (SOC-corr.) | raw | slip % | tyre slip % | SOC end | "
                 f"vs baseline |")
        rule += "---|---|---|---|---|---|"
    lines = [head, rule]
    for s in STRATEGIES:
        row = f"| {LABELS[s]} |"
        for mu in MUS:
            r, b = results[mu][s], results[mu]["baseline"]
            vs = "-" if s == "baseline" else (
                f"fuel {evaluate.change_pct(r['fuel_l_per_100km'], b['fuel_l_per_100km']):+.2f} %, slip "
                f"{evaluate.change_pct(r['regulated_slip_pct'], b['regulated_slip_pct']):+.1f} %")
            row += (f" {r['fuel_l_per_100km']:.3f} | {r['fuel_l_per_100km_raw']:.3f} | "
                    f"{r['regulated_slip_pct']:.4f} | {r['mean_slip_pct']:.4f} | "
                    f"{r['soc_end']:.3f} | {vs} |")
        lines.append(row)
    rules = results[MUS[0]]["concurrent"].get("rule_active_s", {})
    lines += ["", f"{any_run['distance_km']:.2f} km, "
              f"{any_run['stop_time_s'] - any_run['start_time_s']:g} s, SOC from "
              f"{any_run['soc_start']:.2f}, 10 ms communication step. Slip: the regulated slip "
              f"|RRSR - 0.5| x 100. Concurrent rule activity at mu {MUS[0]}: "
              + ", ".join(f"{k} {v:.0f} s" for k, v in rules.items()) + "."]
    return "\n".join(lines)


def evaluation_blocks() -> dict[str, str]:
    out = OUT / "evaluate"
    run([PYTHON, ROOT / "scripts" / "evaluate.py", "--out", out])
    data = json.loads((out / "evaluation.json").read_text())
    blocks = {f"eval_{k}": v for k, v in evaluate.markdown(data["metrics"]).items()}
    blocks["thesis43"] = thesis_43_block(data["metrics"]["test"]["udds_india_hwy"])
    return blocks


def thesis_43_block(r: dict) -> str:
    """Thesis Table 4.3 (rule-based, UDDS + Indian highway) beside ours on the same case."""
    t = THESIS_RULES
    change = evaluate.change_pct
    fuel = change(r["concurrent"]["fuel_corrected"], r["em_only"]["fuel_corrected"])
    slip = change(r["concurrent"]["regulated_slip_pct"], r["vsc_only"]["regulated_slip_pct"])
    return "\n".join([
        "| case (UDDS + Indian highway) | thesis fuel l/100 km | thesis slip % | ours: fuel "
        "l/100 km (SOC-corr.) | slip % |",
        "|---|---|---|---|---|",
        f"| EM only | {t['em_fuel']} | - | {r['em_only']['fuel_corrected']:.3f} | - |",
        f"| VSC only | - | {t['vsc_slip']} | - | {r['vsc_only']['regulated_slip_pct']:.4f} |",
        f"| concurrent | {t['conc_fuel']} | {t['conc_slip']} | "
        f"{r['concurrent']['fuel_corrected']:.3f} | {r['concurrent']['regulated_slip_pct']:.4f} |",
        f"| concurrent against EM only (fuel) and VSC only (slip) | {t['fuel_pct']:+.2f} % | "
        f"{t['slip_pct']:+.2f} % | {fuel:+.2f} % | {slip:+.2f} % |",
    ])


def tables_block() -> str:
    # Written beside the committed tables by `hevdp tables ... --report` (docs/tables.md).
    report = json.loads((ROOT / "data" / "controller" / "tables_report.json").read_text())
    lines = ["| table | axes kept (range along it) | axes dropped (range) | values | samples |",
             "|---|---|---|---|---|"]
    for t in report["tables"]:
        kept = ", ".join(f"{a['axis']} ({a['range']:.3g})" for a in t["axes"] if a["kept"]) or "-"
        dropped = ", ".join(f"{a['axis']} ({a['range']:.3g})" for a in t["axes"]
                            if not a["kept"]) or "-"
        lo, hi = t["value_range"]
        lines.append(f"| {t['name']} | {kept} | {dropped} | {lo:.4g} .. {hi:.4g} | "
                     f"{t['samples']} |")
    return "\n".join(lines)


def tuning_block() -> str:
    tuned = json.loads((ROOT / "data" / "controller" / "tuned.json").read_text())
    lines = ["| parameter | tuned | thesis (rule_set 1) |", "|---|---|---|"]
    thesis = {"soc_diff_cr": 0.15, "soc_diff_cr1": 0.15, "soc_diff_cr2": 0.13, "slip_cr": 0.03}
    for k, v in tuned.items():
        lines.append(f"| `{k}` | {v:g} | {thesis.get(k, '-')} |")
    return "\n".join(lines)


def replace_block(text: str, name: str, body: str) -> str:
    return docblock.replace_block(text, f"<!-- BEGIN results:{name} -->",
                                  f"<!-- END results:{name} -->", body, str(DOC))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", choices=["dp", "cosim", "tables"],
                   help="regenerate one kind of block")
    p.add_argument("--check", action="store_true", help="print the tables only")
    args = p.parse_args(argv)
    if not (RELEASE / "hevdp").is_file():
        print(f"results: error: {RELEASE / 'hevdp'} is missing (run scripts/setup)", file=sys.stderr)
        return 2
    for fmu in ("HevPlant", "HevController"):
        if not (ROOT / "dist" / f"{fmu}.fmu").is_file():
            print(f"results: error: dist/{fmu}.fmu is missing (run scripts/build-fmus)",
                  file=sys.stderr)
            return 2
    blocks = {}
    try:
        if args.only in (None, "dp"):
            blocks["dp"] = dp_block()
            blocks["dp_scenarios"] = dp_scenarios_block()
        if args.only in (None, "cosim"):
            blocks["ftp75"] = cosim_block("ftp75", "ftp75")
            blocks.update(evaluation_blocks())
        if args.only in (None, "tables"):
            blocks["tables"] = tables_block()
            blocks["tuning"] = tuning_block()
    except (RuntimeError, ValueError, FileNotFoundError) as e:
        print(f"results: error: {e}", file=sys.stderr)
        return 1
    text = DOC.read_text()
    for name, body in blocks.items():
        print(f"\n## {name}\n\n{body}")
        text = replace_block(text, name, body)
    if not args.check:
        DOC.write_text(text)
        print(f"\n[results] wrote {len(blocks)} blocks into {DOC}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
