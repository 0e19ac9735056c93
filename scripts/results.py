#!/usr/bin/env python3
"""Regenerates the measured tables of docs/results.md (SPEC section 9) from the built tools.

1. The deterministic DP on FTP-75 (`hevdp compare`, thesis Table 3.3 analogue), at mu 0.9 and
   0.4, beside the thesis's numbers.
2. The coupled co-simulation of every controller strategy (`scripts/compare.py`) on FTP-75 (the
   main job) and on UDDS followed by the Indian highway sample (thesis Table 4.3 analogue), at
   mu 0.9 and 0.4, beside the thesis's numbers.

Each table replaces the block between `<!-- BEGIN results:NAME -->` and `<!-- END results:NAME
-->` in docs/results.md; the prose around the blocks is kept. The runs' files go to
out/results/. About 4 minutes on two cores.

    scripts/results.py                 # regenerate every block
    scripts/results.py --only dp       # only the DP tables (dp, cosim)
    scripts/results.py --check         # print the tables, leave the document alone
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import docblock  # noqa: E402  (the sibling module)

ROOT = pathlib.Path(__file__).resolve().parent.parent
RELEASE = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release"
SHARED = ROOT.parent / "shared" / "cycles"
DOC = ROOT / "docs" / "results.md"
OUT = ROOT / "out" / "results"
PYTHON = ROOT / ".venv" / "bin" / "python"

#: SPEC section 9: thesis Table 3.3 (DP, FTP-75) and Table 4.3 (rule-based, UDDS + Indian highway).
THESIS_DP = {"em_fuel": 8.3, "vsc_slip": 3.6, "conc_fuel": 7.5, "conc_slip": 3.4,
             "fuel_pct": -9.63, "slip_pct": -5.5}
THESIS_RULES = {"em_fuel": 8.5, "vsc_slip": 3.7, "conc_fuel": 7.1, "conc_slip": 3.25,
                "fuel_pct": -16.47, "slip_pct": -12.16}
STRATEGIES = ["baseline", "em_only", "vsc_only", "concurrent", "sdp"]
LABELS = {"baseline": "baseline", "em_only": "EM only", "vsc_only": "VSC only",
          "concurrent": "concurrent", "sdp": "SDP (strategy 4)"}
MUS = [0.9, 0.4]


def run(cmd: list[str], **kw) -> str:
    print(f"[results] {' '.join(str(c) for c in cmd)}", file=sys.stderr)
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed ({proc.returncode}): {proc.stderr[-3000:]}")
    return proc.stdout


def pct(new: float, old: float) -> float:
    return 100.0 * (new - old) / old


def dp_block() -> str:
    rows = []
    for mu in MUS:
        out = run([RELEASE / "hevdp", "compare", "--cycle", "ftp75", "--mu", str(mu), "--json",
                   "--quiet"])
        r = json.loads(out.strip().splitlines()[-1])
        rows.append((mu, r))
    t = THESIS_DP
    lines = ["| case (DP, FTP-75) | thesis fuel l/100 km | thesis slip % | ours, mu 0.9: fuel "
             "l/100 km | slip % | ours, mu 0.4: fuel l/100 km | slip % |",
             "|---|---|---|---|---|---|---|"]

    def cells(key_fuel, key_slip):
        out = []
        for _, r in rows:
            out.append(f"{r[key_fuel]:.3f}" if key_fuel else "-")
            out.append(f"{r[key_slip]:.3f}" if key_slip else "-")
        return " | ".join(out)

    lines.append(f"| EM only (line boundary, the best EM) | {t['em_fuel']} | - | "
                 f"{cells('em_fuel_l_per_100km', None)} |")
    lines.append(f"| EM only (level set, the concurrent problem's method) | - | - | "
                 f"{cells('em_same_method_fuel_l_per_100km', 'em_mean_slip_pct')} |")
    lines.append(f"| VSC only | - | {t['vsc_slip']} | {cells(None, 'vsc_mean_slip_pct')} |")
    lines.append(f"| concurrent | {t['conc_fuel']} | {t['conc_slip']} | "
                 f"{cells('concurrent_fuel_l_per_100km', 'concurrent_mean_slip_pct')} |")
    imp = []
    for _, r in rows:
        fuel = pct(r["concurrent_fuel_l_per_100km"], r["em_same_method_fuel_l_per_100km"])
        slip = pct(r["concurrent_mean_slip_pct"], r["vsc_mean_slip_pct"])
        imp += [f"{fuel:+.2f} %", f"{slip:+.2f} %"]
    lines.append(f"| concurrent against EM only (fuel, same method) and VSC only (slip) | "
                 f"{t['fuel_pct']:+.2f} % | {t['slip_pct']:+.2f} % | {' | '.join(imp)} |")
    solve = " / ".join(f"mu {mu}: " + ", ".join(f"{s:.1f}" for s in r["solve_s"])
                       for mu, r in rows)
    lines += ["", f"Slip weight of the concurrent cost {rows[0][1]['slip_weight_g_per_s']:g} g "
              f"per unit mean slip and second; SOC from 0.55 back into [0.55, 0.56]. Solve "
              f"times EM, VSC, concurrent in s ({solve}; two shared cores)."]
    return "\n".join(lines)


def cosim_runs(cycle: str, mu: float, out: pathlib.Path) -> dict:
    run([PYTHON, ROOT / "scripts" / "compare.py", "--cycle", cycle, "--mu", str(mu), "--jobs",
         str(min(os.cpu_count() or 1, 5)), "--no-plots", "--out", out])
    return next(iter(json.loads((out / "compare.json").read_text())["cycles"].values()))


def udds_then_india_hwy() -> pathlib.Path:
    """UDDS followed by the Indian highway sample, one cycle (time shifted, 1 s apart)."""
    OUT.mkdir(parents=True, exist_ok=True)
    target = OUT / "udds_india_hwy.csv"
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


def cosim_block(name: str, cycle: str, thesis: dict | None) -> str:
    results = {mu: cosim_runs(cycle, mu, OUT / f"{name}-mu{mu}") for mu in MUS}
    any_run = next(iter(results[MUS[0]].values()))
    head = "| strategy |"
    rule = "|---|"
    if thesis:
        head += " thesis fuel l/100 km | thesis slip % |"
        rule += "---|---|"
    for mu in MUS:
        head += (f" mu {mu}: fuel l/100 km (SOC-corr.) | raw | slip % | SOC end | "
                 f"fuel vs baseline |")
        rule += "---|---|---|---|---|"
    lines = [head, rule]
    thesis_cells = {"em_only": (thesis or {}).get("em_fuel"), "vsc_only": None,
                    "concurrent": (thesis or {}).get("conc_fuel")}
    thesis_slip = {"vsc_only": (thesis or {}).get("vsc_slip"),
                   "concurrent": (thesis or {}).get("conc_slip")}
    for s in STRATEGIES:
        row = f"| {LABELS[s]} |"
        if thesis:
            f, sl = thesis_cells.get(s), thesis_slip.get(s)
            row += f" {f if f is not None else '-'} | {sl if sl is not None else '-'} |"
        for mu in MUS:
            r, b = results[mu][s], results[mu]["baseline"]
            vs = "-" if s == "baseline" else f"{pct(r['fuel_l_per_100km'], b['fuel_l_per_100km']):+.2f} %"
            row += (f" {r['fuel_l_per_100km']:.3f} | {r['fuel_l_per_100km_raw']:.3f} | "
                    f"{r['mean_slip_pct']:.4f} | {r['soc_end']:.3f} | {vs} |")
        lines.append(row)
    row = "| concurrent against EM only (fuel) and VSC only (slip) |"
    if thesis:
        row += f" {thesis['fuel_pct']:+.2f} % | {thesis['slip_pct']:+.2f} % |"
    for mu in MUS:
        r = results[mu]
        fuel = pct(r["concurrent"]["fuel_l_per_100km"], r["em_only"]["fuel_l_per_100km"])
        slip = pct(r["concurrent"]["mean_slip_pct"], r["vsc_only"]["mean_slip_pct"])
        row += f" {fuel:+.2f} % | | {slip:+.2f} % | | |"
    lines.append(row)
    modes = results[MUS[0]]["concurrent"].get("em_mode_time_s", {})
    lines += ["", f"{any_run['distance_km']:.2f} km, "
              f"{any_run['stop_time_s'] - any_run['start_time_s']:g} s, SOC from "
              f"{any_run['soc_start']:.2f}, 10 ms communication step. Concurrent EM modes at mu "
              f"{MUS[0]}: " + ", ".join(f"{k} {v:.0f} s" for k, v in modes.items()) + "."]
    return "\n".join(lines)


def replace_block(text: str, name: str, body: str) -> str:
    return docblock.replace_block(text, f"<!-- BEGIN results:{name} -->",
                                  f"<!-- END results:{name} -->", body, str(DOC))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", choices=["dp", "cosim"], help="regenerate one kind of block")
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
        if args.only in (None, "cosim"):
            blocks["ftp75"] = cosim_block("ftp75", "ftp75", None)
            blocks["udds_india_hwy"] = cosim_block("udds_india_hwy", str(udds_then_india_hwy()),
                                                   THESIS_RULES)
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
