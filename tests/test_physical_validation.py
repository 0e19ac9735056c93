"""scripts/validate-physics.py: the engine-only plant within the EPA class of a 2.2 l mid-size
car, and on every cycle with every strategy the energy balance closed within 1 %, the
regenerated energy within the braking energy, the cycle followed; docs/reliability.md shows the
table of the same cases."""
import importlib.util
import pathlib

from conftest import ROOT

spec = importlib.util.spec_from_file_location("validate_physics",
                                              ROOT / "scripts" / "validate-physics.py")
vp = importlib.util.module_from_spec(spec)
spec.loader.exec_module(vp)


def test_every_cycle_and_strategy_passes_the_physical_checks(dist_fmus, hevcosim_bin, tmp_path):
    plant, controller = dist_fmus
    # The cycles of ../shared/cycles where that folder is present, the shipped ones always.
    cycles = [(label, c) for label, c in vp.CYCLES if "/" not in c or pathlib.Path(c).is_file()]
    assert len(cycles) >= 6
    result = vp.validate(tmp_path, 2, str(plant), str(controller), cycles=cycles)
    failed = [(r["cycle"], r["strategy"], r["checks"]) for r in result["coupled"] if not r["ok"]]
    assert not failed, failed
    assert len(result["coupled"]) == len(cycles) * len(vp.STRATEGIES)
    for cycle, r in result["engine_only"].items():
        assert r["ok"], (cycle, r["fuel_l_per_100km"], vp.EPA_CLASS[cycle])
    # Every run regenerated something and burnt fuel: the checks did not pass vacuously.
    assert all(r["regen_energy_j"] > 0 and r["fuel_kg"] > 0 for r in result["coupled"])
    # The documented table lists the same cycles.
    doc = vp.DOC.read_text()
    block = doc[doc.index(vp.DOC_BEGIN):doc.index(vp.DOC_END)]
    for label, _ in vp.CYCLES:
        assert f"| {label} | {len(vp.STRATEGIES)} |" in block, label


def test_each_check_fails_on_a_summary_that_breaks_it():
    good = {"energy_balance_error_pct": 1e-10, "regen_energy_j": 1.0, "braking_energy_j": 2.0,
            "speed_rms_error_kmh": 0.1}
    assert all(vp.checks(good).values())
    for key, value, check in (("energy_balance_error_pct", -1.5, "energy_balance"),
                              ("energy_balance_error_pct", float("nan"), "energy_balance"),
                              ("regen_energy_j", 3.0, "regen_within_braking"),
                              ("regen_energy_j", -1.0, "regen_within_braking"),
                              ("speed_rms_error_kmh", 2.5, "speed_tracking")):
        failed = [k for k, ok in vp.checks({**good, key: value}).items() if not ok]
        assert failed == [check], (key, value, failed)
