#!/usr/bin/env python3
"""Tunes the controller's thresholds and gains for this plant on the training cycles.

The thesis says its critical values were "obtained by tuning the controller" (Table 4.2). Ours
are tuned the same way, by a documented procedure: a bounded Nelder-Mead search
(scipy.optimize) per rule family, each candidate evaluated by running the coupled
co-simulation (hevcosim, like scripts/sweep.py) on every training case, the cases of a
candidate in parallel on Dask. Only the training cases are run; the test cycles of
docs/results.md are never read here.

Families, each with its strategy, parameters and objective (mean over the training cases):

    em          em_only      soc_diff_cr, em_hysteresis
                SOC-corrected fuel relative to the baseline's, + a penalty per 0.01 of final SOC
                error beyond 0.05
    concurrent  concurrent   soc_diff_cr1, soc_diff_cr2 (with the VSC gains of the vsc family)
                as em
    vsc         vsc_only     vsc_kp, vsc_ki, slip_cr, torque_reduction_gain
                regulated slip relative to the baseline's, + a penalty per % of slip power loss
                above the baseline's + 1 % and per % of fuel above the baseline's + 0.3 %

    scripts/tune.py --out out/tune                # all three families, writes out/tune/tuned.json
    scripts/tune.py --family vsc --maxiter 20
    scripts/tune.py --write                       # also data/controller/tuned.json (frozen)

data/controller/tuned.json is what the controller's parameter start values are (a Rust test
checks `ControllerParams::DEFAULT` against it).
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

import sweep  # the case runner and the Dask client (scripts/sweep.py)

ROOT = pathlib.Path(__file__).resolve().parent.parent
FROZEN = ROOT / "data" / "controller" / "tuned.json"

TRAINING_SET = ROOT / "data" / "controller" / "training_set.json"


def training_cases(path: pathlib.Path = TRAINING_SET) -> tuple[tuple[str, float | None], ...]:
    """The training cases of hevdp tables (its default --training-set): (cycle, mu or None for
    a CSV's own mu column)."""
    cases = []
    for entry in json.loads(path.read_text())["cases"]:
        cycle, _, mu = entry.partition("@")
        if cycle.endswith(".csv"):
            cycle = str(ROOT / cycle)
        cases.append((cycle, float(mu) if mu else (None if cycle.endswith(".csv") else 0.9)))
    return tuple(cases)


#: The training cases: (cycle, mu or None for the cycle's own mu column).
TRAIN = training_cases()

#: family -> (strategy, [(parameter, lower, upper, start)], objective name)
FAMILIES = {
    "em": ("em_only", [("soc_diff_cr", 0.005, 0.15, 0.04), ("em_hysteresis", 0.0, 0.45, 0.1)],
           "fuel"),
    "vsc": ("vsc_only", [("vsc_kp", 1.0, 2000.0, 50.0), ("vsc_ki", 1.0, 20000.0, 400.0),
                         ("slip_cr", 0.002, 0.05, 0.02),
                         ("torque_reduction_gain", 0.5, 200.0, 10.0)], "slip"),
    "concurrent": ("concurrent", [("soc_diff_cr1", 0.005, 0.15, 0.05),
                                  ("soc_diff_cr2", 0.005, 0.15, 0.04)], "fuel"),
}
ORDER = ("em", "vsc", "concurrent")


def cases_for(strategy: str, values: dict[str, float]) -> list[dict[str, str]]:
    cases = []
    for cycle, mu in TRAIN:
        if not pathlib.Path(cycle).suffix or pathlib.Path(cycle).is_file():
            case = {"cycle": cycle, "strategy": strategy,
                    **{k: repr(float(v)) for k, v in values.items()}}
            if mu is not None:
                case["mu"] = repr(mu)
            cases.append(case)
    return cases


class Evaluator:
    """Runs candidates on the training cases through Dask, with a cache."""

    def __init__(self, client, hevcosim: str, plant: pathlib.Path, controller: pathlib.Path):
        self.client = client
        self.base = {"hevcosim": hevcosim, "plant": str(plant), "controller": str(controller),
                     "settings": {"step": 0.01, "stop_time": None}, "timeout": 600,
                     "fmus": {"plant": sweep.sha256_16(plant),
                              "controller": sweep.sha256_16(controller)}}
        self.cache: dict[str, list[dict]] = {}
        self.runs = 0

    def summaries(self, cases: list[dict[str, str]]) -> list[dict]:
        key = json.dumps(cases, sort_keys=True)
        if key not in self.cache:
            specs = [{**self.base, "case": c, "case_id": str(i)} for i, c in enumerate(cases)]
            records = self.client.gather(self.client.map(sweep.run_case, specs, pure=False))
            bad = [r for r in records if r["status"] != "ok"]
            if bad:
                raise RuntimeError(f"a training run failed: {bad[0]['parameters']}: {bad[0]['error']}")
            self.cache[key] = [r["summary"] for r in records]
            self.runs += len(records)
        return self.cache[key]


def soc_penalty(s: dict) -> float:
    return 10.0 * max(0.0, abs(s["soc_end"] - s["soc_start"]) - 0.05) / 0.01


def objective(kind: str, runs: list[dict], base: list[dict]) -> float:
    terms = []
    for s, b in zip(runs, base):
        if kind == "fuel":
            terms.append(s["fuel_l_per_100km"] / b["fuel_l_per_100km"] + 0.01 * soc_penalty(s))
        else:
            slip = s["regulated_slip_pct"] / max(b["regulated_slip_pct"], 1e-9)
            loss = 100.0 * (s["slip_power_loss_j"] / b["slip_power_loss_j"] - 1.0)
            fuel = 100.0 * (s["fuel_l_per_100km"] / b["fuel_l_per_100km"] - 1.0)
            terms.append(slip + 0.05 * max(0.0, loss - 1.0) + 0.05 * max(0.0, fuel - 0.3))
    return sum(terms) / len(terms)


def tune_family(name: str, ev: Evaluator, fixed: dict[str, float], maxiter: int) -> dict:
    from scipy.optimize import minimize

    strategy, params, kind = FAMILIES[name]
    base = ev.summaries(cases_for("baseline", {}))
    history = []
    lo = [p[1] for p in params]
    hi = [p[2] for p in params]

    # Search in log space: the gains and thresholds span decades.
    def values_of(z):
        return {p[0]: math.exp(min(max(zi, math.log(max(a, 1e-9))), math.log(b)))
                for p, zi, a, b in zip(params, z, lo, hi)}

    def f(z):
        values = values_of(z)
        runs = ev.summaries(cases_for(strategy, {**fixed, **values}))
        value = objective(kind, runs, base)
        history.append({"values": values, "objective": value})
        print(f"[tune] {name} {json.dumps({k: round(v, 5) for k, v in values.items()})} "
              f"-> {value:.5f}", file=sys.stderr, flush=True)
        return value

    z0 = [math.log(max(p[3], 1e-9)) for p in params]
    bounds = [(math.log(max(a, 1e-9)), math.log(b)) for a, b in zip(lo, hi)]
    res = minimize(f, z0, method="Nelder-Mead", bounds=bounds,
                   options={"maxfev": maxiter, "xatol": 0.05, "fatol": 1e-4})
    best = min(history, key=lambda h: h["objective"])
    return {"strategy": strategy, "objective_kind": kind, "best": best["values"],
            "objective": best["objective"], "start": history[0], "evaluations": len(history),
            "scipy_message": str(res.message), "history": history}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=ORDER, action="append",
                    help="families to tune (default all, in the order em, vsc, concurrent)")
    ap.add_argument("--maxiter", type=int, default=24, help="candidates per family")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None, help="an existing Dask scheduler")
    ap.add_argument("--out", type=pathlib.Path, default=ROOT / "out" / "tune")
    ap.add_argument("--write", action="store_true", help=f"also write {FROZEN.relative_to(ROOT)}")
    args = ap.parse_args(argv)
    plant, controller = sweep.DEFAULT_PLANT, sweep.DEFAULT_CONTROLLER
    for f in (plant, controller, sweep.DEFAULT_HEVCOSIM):
        if not f.exists():
            print(f"tune.py: {f} is missing (run scripts/build-fmus and cargo build --release)",
                  file=sys.stderr)
            return 2
    client, cluster = sweep.start_client(args.scheduler, args.workers)
    started = time.time()
    ev = Evaluator(client, str(sweep.DEFAULT_HEVCOSIM), plant, controller)
    tuned: dict[str, float] = {}
    report = {"train": [list(c) for c in TRAIN], "families": {}}
    try:
        for name in args.family or ORDER:
            # The concurrent family runs with the VSC gains tuned before it.
            r = tune_family(name, ev, tuned if name == "concurrent" else {}, args.maxiter)
            report["families"][name] = r
            tuned.update(r["best"])
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    report["tuned"] = tuned
    report["runs"] = ev.runs
    report["wall_s"] = time.time() - started
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "tuning.json").write_text(json.dumps(report, indent=2) + "\n")
    frozen = {k: float(f"{v:.4g}") for k, v in sorted(tuned.items())}
    (args.out / "tuned.json").write_text(json.dumps(frozen, indent=2) + "\n")
    if args.write:
        FROZEN.parent.mkdir(parents=True, exist_ok=True)
        old = json.loads(FROZEN.read_text()) if FROZEN.exists() else {}
        FROZEN.write_text(json.dumps({**old, **frozen}, indent=2, sort_keys=True) + "\n")
    print(json.dumps({"tuned": frozen, "runs": ev.runs, "wall_s": round(report["wall_s"], 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
