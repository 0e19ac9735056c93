"""The native runner `hevsim` on the standard cycles: the dynamic plant with an engine-only split
tracks every cycle, closes its energy balance and burns what a 2.2 l mid-size sedan burns."""
import subprocess

import pytest

from conftest import binary, run_json

KEYS = {
    "distance_km",
    "fuel_l_per_100km",
    "soc_start",
    "soc_end",
    "speed_rms_error_kmh",
    "mean_slip_pct",
    "energy_balance_error_pct",
    "slip_power_loss_j",
    "sim_wall_s",
}


# Engine-only figures against the EPA class of a 2.2 l mid-size car (unadjusted dynamometer
# values): FTP-75 6-9 l/100 km, HWFET 4.5-7 l/100 km; UDDS (hot bags only) and US06 (aggressive)
# in the wider 6-11 band of such cars.
@pytest.mark.parametrize(
    "cycle, fuel_range, distance_km",
    [
        ("ftp75", (6.0, 9.0), 17.77),
        ("udds", (6.0, 11.0), 11.99),
        ("hwfet", (4.5, 7.0), 16.51),
        ("us06", (6.0, 11.0), 12.89),
    ],
)
def test_engine_only_run_is_physical(cycle, fuel_range, distance_km):
    r = run_json([binary("hevsim"), "--cycle", cycle, "--split", "engine-only", "--json"])
    assert KEYS <= set(r), f"missing keys {KEYS - set(r)}"
    assert r["speed_rms_error_kmh"] < 1.0
    assert abs(r["energy_balance_error_pct"]) < 1.0
    assert fuel_range[0] <= r["fuel_l_per_100km"] <= fuel_range[1]
    assert abs(r["distance_km"] - distance_km) / distance_km < 0.01
    assert 0.0 < r["mean_slip_pct"] < 2.0
    assert r["soc_start"] == 0.55
    # an engine-only car does not regenerate; its brakes take what the tyres take from the motion
    assert r["regen_energy_j"] == 0.0
    assert r["braking_energy_j"] > 0.0


def test_hybrid_split_charges_and_low_friction_slips_more():
    dry = run_json([binary("hevsim"), "--cycle", "udds", "--split", "fixed:1.3,0.6", "--json"])
    wet = run_json([binary("hevsim"), "--cycle", "udds", "--split", "fixed:1.3,0.6", "--mu", "0.4", "--json"])
    assert dry["soc_end"] > dry["soc_start"], "an engine that also charges must raise the SOC"
    assert wet["mean_slip_pct"] > dry["mean_slip_pct"]
    # the energy slip costs grows with the slip: the same forces at a larger slip
    assert wet["slip_power_loss_j"] > dry["slip_power_loss_j"] > 0.0
    for r in (dry, wet):
        assert r["speed_rms_error_kmh"] < 1.0
        assert abs(r["energy_balance_error_pct"]) < 1.0
        # regeneration never exceeds the braking energy the tyres took from the car's motion
        assert 0.0 < r["regen_energy_j"] < r["braking_energy_j"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--split", "fixed:3,0.5"], "TSR"),
        (["--split", "sideways"], "--split"),
        (["--mu", "0"], "--mu"),
        (["--cycle", "no-such-cycle"], "no-such-cycle"),
    ],
)
def test_bad_arguments_are_named(args, message):
    out = subprocess.run([str(binary("hevsim")), *args], capture_output=True, text=True)
    assert out.returncode != 0
    assert message in out.stderr


def test_shared_cycles_run(shared_cycles):
    for name in ("jn1015.csv", "india_hwy.csv"):
        r = run_json([binary("hevsim"), "--cycle", shared_cycles / name, "--json"])
        assert r["speed_rms_error_kmh"] < 1.0
        assert abs(r["energy_balance_error_pct"]) < 1.0
