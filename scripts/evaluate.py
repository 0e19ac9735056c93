#!/usr/bin/env python3
"""Evaluates every strategy on the test cycles and scenarios that the tuning never saw.

The controller's thresholds and gains were tuned on the training cases of scripts/tune.py
(FTP-75, HWFET, US06 and the training scenarios); its tables were extracted from the DP on the
same cases (hevdp tables). This script runs the coupled co-simulation (hevcosim, on Dask like
scripts/sweep.py) on the test set only:

- dry test cycles (mu 0.9): UDDS followed by the Indian highway sample (thesis Table 4.3),
  WLTC 3b, NEDC, JN1015 and the Indian urban sample, each from initial SOC 0.50, 0.55 and 0.60;
- test scenarios with their own mu column (data/cycles/udds_ice.csv, wltc3b_snow.csv), from the
  same three initial SOCs (a start away from the desired SOC is what engages the energy
  manager's charging and discharging modes).

For every strategy (0-5, and the concurrent controller with the thesis's thresholds) it reports
the fuel SOC-corrected (the summary's equivalence factor) and at equal battery energy (SAE
J1711: the linear fit of fuel mass against the net battery energy change of the three runs,
read at zero change), the regulated slip |RRSR - 0.5|, the mean tyre slip, the slip power loss,
the final SOC and the active time of every rule; then checks issue 12's targets.

    scripts/evaluate.py --out out/evaluate          # runs, writes evaluation.json and tables
    scripts/evaluate.py --out out/evaluate --cached # tables from evaluation.json only
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

import sweep  # scripts/sweep.py: the case runner and the Dask client
from hevtools import cosim, summaries

ROOT = pathlib.Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "cycles"

VARIANTS: dict[str, dict[str, str]] = {
    "baseline": {"strategy": "baseline"},
    "em_only": {"strategy": "em_only"},
    "vsc_only": {"strategy": "vsc_only"},
    "concurrent": {"strategy": "concurrent"},
    "concurrent (thesis thresholds)": {"strategy": "concurrent", "rule_set": "1"},
    "sdp": {"strategy": "sdp"},
    "concurrent_sdp": {"strategy": "concurrent_sdp"},
}
SOC_STARTS = (0.50, 0.55, 0.60)

def udds_then_india_hwy(out: pathlib.Path) -> pathlib.Path:
    """UDDS followed by the Indian highway sample, one cycle (time shifted, 1 s apart)."""
    out.mkdir(parents=True, exist_ok=True)
    target = out / "udds_india_hwy.csv"
    rows = []
    t0 = 0.0
    for path in (ROOT / "data" / "cycles" / "udds.csv", SHARED / "india_hwy.csv"):
        lines = path.read_text().splitlines()
        header = [h.strip() for h in lines[0].split(",")]
        if header[:2] != ["time_s", "speed_mps"]:
            raise ValueError(f"{path}: expected a time_s,speed_mps header, got {lines[0]!r}")
        data = [tuple(float(x) for x in line.split(",")[:2]) for line in lines[1:] if line.strip()]
        start = data[0][0]
        rows += [(t0 + t - start, v) for t, v in data]
        t0 = rows[-1][0] + 1.0
    target.write_text("time_s,speed_mps\n" + "".join(f"{t:g},{v:.6g}\n" for t, v in rows))
    return target


def test_cycles(out: pathlib.Path) -> dict[str, str]:
    return {
        "udds_india_hwy": str(udds_then_india_hwy(out)),
        "wltc3b": "wltc3b",
        "nedc": "nedc",
        "jn1015": str(SHARED / "jn1015.csv"),
        "india_urban": str(SHARED / "india_urban.csv"),
    }


def scenarios() -> dict[str, str]:
    found = {}
    for name in ("udds_ice", "wltc3b_snow"):
        path = ROOT / "data" / "cycles" / f"{name}.csv"
        if path.is_file():
            found[name] = str(path)
    return found


def build_cases(out: pathlib.Path) -> list[dict]:
    cases = []
    for cycle, value in test_cycles(out).items():
        for variant, params in VARIANTS.items():
            for soc in SOC_STARTS:
                cases.append({"set": "test", "cycle_name": cycle, "variant": variant,
                              "case": {"cycle": value, "mu": "0.9", "soc_init": repr(soc),
                                       **params}})
    for cycle, value in scenarios().items():
        for variant, params in VARIANTS.items():
            for soc in SOC_STARTS:
                cases.append({"set": "scenario", "cycle_name": cycle, "variant": variant,
                              "case": {"cycle": value, "soc_init": repr(soc), **params}})
    return cases


def run_all(cases: list[dict], workers: int | None, scheduler: str | None) -> list[dict]:
    plant, controller = sweep.DEFAULT_PLANT, sweep.DEFAULT_CONTROLLER
    base = {"hevcosim": str(sweep.DEFAULT_HEVCOSIM), "plant": str(plant),
            "controller": str(controller), "settings": {"step": 0.01, "stop_time": None},
            "timeout": 900, "fmus": {"plant": sweep.sha256_16(plant),
                                     "controller": sweep.sha256_16(controller)}}
    client, cluster = sweep.start_client(scheduler, workers)
    try:
        specs = [{**base, "case": c["case"], "case_id": str(i)} for i, c in enumerate(cases)]
        records = client.gather(client.map(sweep.run_case, specs, pure=False))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    for c, r in zip(cases, records):
        if r["status"] != "ok":
            raise RuntimeError(f"{c['cycle_name']} {c['variant']}: {r['error']}")
        c["summary"] = r["summary"]
    return cases


def j1711_fuel_l_per_100km(runs: list[dict]) -> float:
    """Fuel at zero net battery energy change from the linear fit over the runs."""
    xs = [r["battery_energy_change_j"] for r in runs]
    ys = [r["fuel_kg"] for r in runs]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else 0.0
    fuel0 = my - slope * mx
    km = sum(r["distance_km"] for r in runs) / n
    return fuel0 / summaries.fuel_density_of(runs) * 100.0 / km


def metrics(cases: list[dict]) -> dict:
    """Per set, cycle and variant: the figures of the run from 0.55 and the J1711 fuel; under
    "rules", the rules the controller reports (the keys of its summaries' rule_active_s)."""
    rules = list(cases[0]["summary"].get("rule_active_s", {})) if cases else []
    out: dict = {}
    for c in cases:
        key = out.setdefault(c["set"], {}).setdefault(c["cycle_name"], {})
        key.setdefault(c["variant"], []).append(c["summary"])
    table: dict = {}
    for set_name, cycles in out.items():
        for cycle, variants in cycles.items():
            for variant, runs in variants.items():
                mid = min(runs, key=lambda r: abs(r["soc_start"] - 0.55))
                row = {
                    "fuel_corrected": mid["fuel_l_per_100km"],
                    "fuel_raw": mid["fuel_l_per_100km_raw"],
                    "fuel_equal_energy": (j1711_fuel_l_per_100km(runs) if len(runs) > 2
                                          else None),
                    "regulated_slip_pct": mid["regulated_slip_pct"],
                    "tyre_slip_pct": mid["mean_slip_pct"],
                    "slip_power_loss_kj": mid["slip_power_loss_j"] / 1e3,
                    "soc_start": mid["soc_start"],
                    "soc_end": mid["soc_end"],
                    "max_soc_error": max(abs(r["soc_end"] - r["soc_start"]) for r in runs),
                    "speed_rms_error_kmh": mid["speed_rms_error_kmh"],
                    "rule_active_s": mid.get("rule_active_s", {}),
                    "rule_active_s_all_starts": {
                        r: sum(x.get("rule_active_s", {}).get(r, 0.0) for x in runs)
                        for r in rules},
                }
                table.setdefault(set_name, {}).setdefault(cycle, {})[variant] = row
    table["rules"] = rules
    return table


def mean(values) -> float:
    values = list(values)
    return sum(values) / len(values)


def change_pct(new: float, old: float) -> float:
    return 100.0 * (new - old) / old


def checks(m: dict) -> list[dict]:
    """Issue 12's targets on the test set and the scenarios, with the measured figures."""
    test = m.get("test", {})
    rows = []

    def over_cycles(variant: str, key: str) -> float:
        return mean(test[c][variant][key] for c in test)

    for key, label in (("fuel_corrected", "SOC-corrected"), ("fuel_equal_energy", "equal energy")):
        em = change_pct(over_cycles("em_only", key), over_cycles("baseline", key))
        rows.append({"target": f"EM only saves >= 3 % fuel against the baseline ({label})",
                     "measured": f"{em:+.2f} %", "met": em <= -3.0})
        cc = change_pct(over_cycles("concurrent", key), over_cycles("em_only", key))
        rows.append({"target": f"concurrent burns no more than EM only, within 0.3 % ({label})",
                     "measured": f"{cc:+.2f} %", "met": cc <= 0.3})
    slip = change_pct(over_cycles("vsc_only", "regulated_slip_pct"),
                      over_cycles("baseline", "regulated_slip_pct"))
    loss = change_pct(over_cycles("vsc_only", "slip_power_loss_kj"),
                      over_cycles("baseline", "slip_power_loss_kj"))
    rows.append({"target": "VSC only lowers the regulated slip >= 3 % against the baseline (dry)",
                 "measured": f"{slip:+.2f} %", "met": slip <= -3.0})
    rows.append({"target": "... without raising the slip power loss by more than 1 %",
                 "measured": f"{loss:+.2f} %", "met": loss <= 1.0})
    cs = change_pct(over_cycles("concurrent", "regulated_slip_pct"),
                    over_cycles("vsc_only", "regulated_slip_pct"))
    rows.append({"target": "concurrent's regulated slip no more than VSC only's, within 1 %",
                 "measured": f"{cs:+.2f} %", "met": cs <= 1.0})
    for variant in VARIANTS:
        nominal = max(abs(c[variant]["soc_end"] - c[variant]["soc_start"]) for c in test.values())
        every = max(c[variant]["max_soc_error"] for c in test.values())
        rows.append({"target": f"{variant}: every SOC ends within 0.06 of its start (from 0.55; "
                               f"from 0.50 and 0.60 beside it)",
                     "measured": f"largest {nominal:.3f} ({every:.3f})", "met": nominal <= 0.06})
    scen = m.get("scenario", {})
    if scen:
        totals = {r: sum(c[v]["rule_active_s_all_starts"][r] for c in scen.values()
                         for v in ("em_only", "concurrent", "concurrent_sdp"))
                  for r in m["rules"]}
        idle = [r for r, t in totals.items() if t <= 0.0]
        rows.append({"target": "in the scenarios every rule is active > 0 s",
                     "measured": "all active" if not idle else "never: " + ", ".join(idle),
                     "met": not idle})
        for name, c in scen.items():
            f5, fv = c["concurrent_sdp"]["fuel_corrected"], c["vsc_only"]["fuel_corrected"]
            s5, sv = c["concurrent_sdp"]["regulated_slip_pct"], c["vsc_only"]["regulated_slip_pct"]
            rows.append({"target": f"{name}: strategy 5 burns less than VSC only",
                         "measured": f"{f5:.3f} vs {fv:.3f} l/100 km", "met": f5 < fv})
            ds = change_pct(s5, sv)
            rows.append({"target": f"{name}: strategy 5's regulated slip within 10 % of VSC only's",
                         "measured": f"{ds:+.1f} %", "met": abs(ds) <= 10.0})
    return rows


def markdown(m: dict) -> dict[str, str]:
    blocks = {}
    for set_name, title in (("test", "test"), ("scenario", "scenarios")):
        cycles = m.get(set_name, {})
        if not cycles:
            continue
        lines = ["| cycle | strategy | fuel l/100 km SOC-corr. | at equal energy | raw | "
                 "regulated slip % | tyre slip % | slip loss kJ | SOC end | vs baseline |",
                 "|---|---|---|---|---|---|---|---|---|---|"]
        for cycle, variants in cycles.items():
            b = variants["baseline"]
            for v, r in variants.items():
                eq = f"{r['fuel_equal_energy']:.3f}" if r["fuel_equal_energy"] else "-"
                vs = "-" if v == "baseline" else (
                    f"fuel {change_pct(r['fuel_corrected'], b['fuel_corrected']):+.2f} %, "
                    f"slip {change_pct(r['regulated_slip_pct'], b['regulated_slip_pct']):+.1f} %")
                lines.append(f"| {cycle} | {v} | {r['fuel_corrected']:.3f} | {eq} | "
                             f"{r['fuel_raw']:.3f} | {r['regulated_slip_pct']:.4f} | "
                             f"{r['tyre_slip_pct']:.4f} | {r['slip_power_loss_kj']:.1f} | "
                             f"{r['soc_end']:.3f} | {vs} |")
        blocks[title] = "\n".join(lines)
        rules = m["rules"]
        rl = ["| cycle | strategy | " + " | ".join(rules) + " |",
              "|---|---|" + "---|" * len(rules)]
        for cycle, variants in cycles.items():
            for v in ("em_only", "vsc_only", "concurrent", "concurrent_sdp"):
                t = variants[v]["rule_active_s_all_starts"]
                rl.append(f"| {cycle} | {v} | " + " | ".join(f"{t.get(r, 0.0):.0f}" for r in rules)
                          + " |")
        blocks[f"rules_{title}"] = "\n".join(rl)
    if m.get("test"):
        ch = ["| target | measured | met |", "|---|---|---|"]
        for r in checks(m):
            ch.append(f"| {r['target']} | {r['measured']} | {'yes' if r['met'] else 'no'} |")
        blocks["checks"] = "\n".join(ch)
    return blocks


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "out" / "evaluate")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--cached", action="store_true", help="use out/evaluation.json's runs")
    args = ap.parse_args(argv)
    store = args.out / "evaluation.json"
    if args.cached:
        cases = json.loads(store.read_text())["cases"]
    else:
        for f in (sweep.DEFAULT_PLANT, sweep.DEFAULT_CONTROLLER, sweep.DEFAULT_HEVCOSIM):
            if not f.exists():
                print(f"evaluate.py: {f} is missing (run scripts/build-fmus)", file=sys.stderr)
                return 2
        cases = run_all(build_cases(args.out), args.workers, args.scheduler)
    try:
        m = metrics(cases)
    except cosim.UsageError as e:  # e.g. --cached runs written before summaries had the density
        print(f"evaluate.py: error: {e}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    store.write_text(json.dumps({"cases": cases, "metrics": m, "checks": checks(m)}, indent=1)
                     + "\n")
    for name, body in markdown(m).items():
        print(f"\n### {name}\n\n{body}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
