"""HevPlant.fmu through fmpy as a user runs it: validation, the FTP-75 with default inputs, start
values and input signals honoured, and a golden output trace that guards against silent changes
of the model.

The golden trace tests/data/HevPlant_ftp75_out.csv is regenerated, after a deliberate model
change, with

    HEV_BLESS=1 .venv/bin/python -m pytest -q tests/test_plant_fmu.py -k golden

(review the diff before committing it).
"""
import csv
import math
import os
import pathlib
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from lxml import etree

from conftest import ROOT

GOLDEN = ROOT / "tests" / "data" / "HevPlant_ftp75_out.csv"
# Column -> absolute tolerance of the golden comparison (relative tolerance 1e-6 on top). Tight:
# the model is deterministic; these only absorb last-bit differences of libm across machines.
GOLDEN_COLUMNS = {
    "vehicle_speed": 1e-6,
    "soc": 1e-9,
    "fuel_mass": 1e-9,
    "gear": 0,
    "slip_front": 1e-7,
    "slip_rear": 1e-7,
}
KMH_PER_MPS = 3.6


@pytest.fixture(scope="session")
def ftp75(plant_fmu):
    """The FTP-75 with every input and parameter at its start value, sampled every second."""
    return simulate_fmu(str(plant_fmu), output_interval=1.0)


def test_fmpy_validate_finds_no_problems(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_model_description_is_valid_against_the_fmi2_xsd(plant_fmu):
    xsd = pathlib.Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    with zipfile.ZipFile(plant_fmu) as z:
        text = z.read("modelDescription.xml")
    assert schema.validate(etree.fromstring(text)), schema.error_log
    committed = (ROOT / "modelDescription" / "HevPlant.xml").read_bytes()
    assert text == committed, "the FMU carries the committed model description"


def test_archive_layout(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as z:
        names = set(z.namelist())
        page = z.read("documentation/index.html").decode()
    cycles = {f"resources/cycles/{p.name}" for p in (ROOT / "data" / "cycles").glob("*.csv")}
    assert {"modelDescription.xml", "binaries/linux64/HevPlant.so", "binaries/win64/HevPlant.dll",
            "resources/vehicle/default.toml", "documentation/index.html"} | cycles == names
    md = read_model_description(str(plant_fmu))
    for v in md.modelVariables:
        assert f"<code>{v.name}</code>" in page, f"{v.name} documented"
    assert "Equations in brief" in page


def test_every_real_has_a_unit(plant_fmu):
    md = read_model_description(str(plant_fmu))
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert reals and all(v.unit for v in reals), [v.name for v in reals if not v.unit]
    speed = next(v for v in reals if v.name == "vehicle_speed")
    assert speed.unit == "m/s" and speed.displayUnit == "km/h"


def test_ftp75_with_default_inputs_is_physical(ftp75):
    r = ftp75
    assert r["time"][0] == 0.0 and r["time"][-1] == pytest.approx(1874.0)
    assert np.all(np.diff(r["time"]) > 0)
    error_kmh = (r["reference_speed"] - r["vehicle_speed"]) * KMH_PER_MPS
    rms_kmh = math.sqrt(float(np.mean(error_kmh**2)))
    assert rms_kmh < 1.0, f"speed tracks the reference: RMS {rms_kmh:.3f} km/h"
    assert r["speed_rms_error"][-1] * KMH_PER_MPS < 1.0, "the FMU's own running RMS agrees"
    assert np.all((r["soc"] >= 0.0) & (r["soc"] <= 1.0))
    assert np.all(np.diff(r["fuel_mass"]) >= 0.0), "fuel mass never decreases"
    assert abs(r["energy_balance_error"][-1]) < 0.01, "energy balance closes within 1 %"
    assert r["distance"][-1] == pytest.approx(17.77e3, rel=0.01)
    assert 5.0 < r["fuel_consumption"][-1] < 12.0, "l/100 km of a 2.2 l mid-size sedan"
    assert r["fuel_consumption"][-1] == pytest.approx(
        r["fuel_mass"][-1] / 0.745 / (r["distance"][-1] / 1e5), rel=1e-6
    )
    assert 0.0 < r["mean_slip"][-1] < 0.02
    assert set(np.unique(r["gear"])) <= {0, 1, 2, 3, 4, 5} and r["gear"].max() == 5
    assert r["engine_on"].any(), "tsr = 1 drives with the engine"
    assert np.all((r["mode"] >= 0) & (r["mode"] <= 6))
    assert r["regen_energy"][-1] > 0.0, "regen_enable = true recovers braking energy"
    assert np.all(r["coolant_temperature"][1:] >= r["coolant_temperature"][0] - 1e-9)
    assert r["coolant_temperature"][-1] > 330.0, "the engine warms up over the cycle"


def test_fuel_consumption_is_finite_and_zero_over_the_first_100_m(ftp75):
    r = ftp75
    assert np.all(np.isfinite(r["fuel_consumption"]))
    first = r["distance"] < 100.0
    assert first.any() and np.all(r["fuel_consumption"][first] == 0.0)
    assert r["fuel_consumption"][~first].max() < 100.0, "no spike once it is defined"


def test_initial_outputs_are_at_rest(ftp75):
    first = ftp75[0]
    for name in ("vehicle_speed", "reference_speed", "fuel_mass", "distance", "torque_applied"):
        assert first[name] == 0.0, name
    assert first["soc"] == 0.55 and first["gear"] == 0 and first["rrsr"] == 0.5
    assert first["split_front"] == pytest.approx(1.6 / 2.7, abs=1e-15)
    assert first["coolant_temperature"] == pytest.approx(293.15)


def write_golden(result):
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    with GOLDEN.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["time"] + list(GOLDEN_COLUMNS))
        for row in result:
            w.writerow([repr(float(row["time"]))] +
                       [str(int(row[c])) if c == "gear" else repr(float(row[c])) for c in GOLDEN_COLUMNS])


def test_golden_ftp75_trace(ftp75):
    if os.environ.get("HEV_BLESS") == "1":
        write_golden(ftp75)
    assert GOLDEN.is_file(), f"{GOLDEN} missing: regenerate it with HEV_BLESS=1 (see the module docstring)"
    with GOLDEN.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(ftp75), f"{len(rows)} golden rows, {len(ftp75)} simulated"
    for column, atol in GOLDEN_COLUMNS.items():
        expected = np.array([float(r[column]) for r in rows])
        actual = np.asarray(ftp75[column], dtype=float)
        close = np.isclose(actual, expected, rtol=1e-6, atol=atol)
        if not close.all():
            i = int(np.argmin(close))
            pytest.fail(
                f"{column} differs from the golden trace first at t = {rows[i]['time']} s: "
                f"{actual[i]!r} vs {expected[i]!r}; if the model changed on purpose, regenerate "
                "with HEV_BLESS=1 (see the module docstring)"
            )
    np.testing.assert_allclose(ftp75["time"], [float(r["time"]) for r in rows], rtol=0, atol=1e-9)


def test_soc_init_and_mu_are_honoured(plant_fmu):
    opts = dict(stop_time=300.0, output_interval=1.0, output=["soc", "mean_slip", "vehicle_speed"])
    base = simulate_fmu(str(plant_fmu), **opts)
    charged = simulate_fmu(str(plant_fmu), start_values={"soc_init": 0.7}, **opts)
    slippery = simulate_fmu(str(plant_fmu), start_values={"mu": 0.3}, **opts)
    assert base["soc"][0] == 0.55 and charged["soc"][0] == 0.7
    assert charged["soc"][-1] > base["soc"][-1] + 0.1
    assert slippery["mean_slip"][-1] > 1.5 * base["mean_slip"][-1], "low friction slips more"


def test_builtin_cycle_by_name_and_by_path(plant_fmu):
    outputs = ["reference_speed", "vehicle_speed", "cycle_duration", "distance", "cycle_complete"]
    by_name = simulate_fmu(str(plant_fmu), start_values={"cycle": "udds"}, output_interval=1.0, output=outputs)
    by_path = simulate_fmu(str(plant_fmu), start_values={"cycle": "cycles/udds.csv"}, output_interval=1.0,
                           output=outputs)
    # The default stop time (1874 s) is past the UDDS's end (1369 s): the FMU holds the cycle's
    # last sample, standstill, and steps on to the stop time.
    assert by_name["cycle_duration"][-1] == 1369.0
    assert by_name["time"][-1] == pytest.approx(1874.0)
    within = by_name["time"] < 1369.0
    np.testing.assert_array_equal(by_name["cycle_complete"], ~within)
    assert (by_name["reference_speed"][~within] == 0.0).all()
    distance_at_end = by_name["distance"][np.searchsorted(by_name["time"], 1369.0)]
    assert distance_at_end == pytest.approx(11.99e3, rel=0.01)
    assert by_name["distance"][-1] == pytest.approx(distance_at_end, abs=0.01), "the car stands"
    np.testing.assert_array_equal(by_name["vehicle_speed"], by_path["vehicle_speed"])
    error_kmh = (by_name["reference_speed"] - by_name["vehicle_speed"])[within] * KMH_PER_MPS
    assert math.sqrt(float(np.mean(error_kmh**2))) < 1.0


def test_user_csv_with_mu_column(plant_fmu, tmp_path):
    # 10 s standstill, ramp to 15 m/s in 10 s, hold, brake to rest; road friction drops to 0.3
    # while holding speed.
    rows = ["time_s,speed_mps,mu", "0,0,0.9", "10,0,0.9", "20,15,0.9", "30,15,0.9", "31,15,0.3",
            "40,15,0.3", "41,15,0.9", "55,0,0.9", "60,0,0.9"]
    path = tmp_path / "ramp.csv"
    path.write_text("\n".join(rows) + "\n")
    r = simulate_fmu(str(plant_fmu), start_values={"cycle": str(path)}, stop_time=60.0, output_interval=0.5,
                     output=["vehicle_speed", "reference_speed", "cycle_duration", "slip_front", "slip_rear"])
    assert r["cycle_duration"][-1] == 60.0
    i = int(np.searchsorted(r["time"], 25.0))
    assert r["reference_speed"][i] == pytest.approx(15.0)
    assert abs(r["vehicle_speed"][i] - 15.0) < 0.3
    assert abs(r["vehicle_speed"][-1]) < 0.05, "back at rest"


def test_vehicle_overrides_and_vehicle_file(plant_fmu):
    opts = dict(stop_time=200.0, output_interval=1.0, output=["vehicle_mass", "fuel_mass", "coolant_temperature"])
    base = simulate_fmu(str(plant_fmu), **opts)
    heavy = simulate_fmu(str(plant_fmu), start_values={"body_mass": 1200.0, "coolant_temperature_init": 363.15},
                         **opts)
    from_file = simulate_fmu(str(plant_fmu), start_values={"vehicle_file": "vehicle/default.toml"}, **opts)
    assert base["vehicle_mass"][0] == pytest.approx(1547.84, abs=0.01)
    assert heavy["vehicle_mass"][0] == pytest.approx(1547.84 + 400.0, abs=0.01)
    assert heavy["coolant_temperature"][0] == pytest.approx(363.15)
    np.testing.assert_array_equal(base["fuel_mass"], from_file["fuel_mass"])


def test_tsr_input_signal_is_honoured(plant_fmu, ftp75):
    # Motor only (TSR 0) for the first 300 s, then engine only again.
    signal = np.array([(0.0, 0.0), (300.0, 0.0), (300.0, 1.0), (1874.0, 1.0)],
                      dtype=[("time", np.float64), ("tsr", np.float64)])
    r = simulate_fmu(str(plant_fmu), input=signal, stop_time=600.0, output_interval=1.0,
                     output=["soc", "fuel_mass", "engine_on", "motor_torque", "vehicle_speed", "reference_speed"])
    i300 = int(np.searchsorted(r["time"], 299.0))
    base300 = int(np.searchsorted(ftp75["time"], 299.0))
    assert r["soc"][i300] < ftp75["soc"][base300] - 0.02, "motor only drains the battery"
    assert r["fuel_mass"][i300] < 0.5 * ftp75["fuel_mass"][base300], "and burns (almost) no fuel"
    assert r["motor_torque"][:i300].max() > 50.0
    assert r["fuel_mass"][-1] > r["fuel_mass"][i300] + 0.05, "the engine takes over after 300 s"
    assert r["engine_on"][-10:].all()
    error_kmh = (r["reference_speed"] - r["vehicle_speed"]) * KMH_PER_MPS
    assert math.sqrt(float(np.mean(error_kmh**2))) < 1.0


def test_the_cycle_starts_at_the_experiment_start_time(plant_fmu, ftp75):
    r = simulate_fmu(str(plant_fmu), start_time=100.0, stop_time=160.0, output_interval=1.0,
                     output=["reference_speed", "vehicle_speed"])
    assert r["time"][0] == 100.0
    np.testing.assert_allclose(r["reference_speed"], ftp75["reference_speed"][:61], rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["vehicle_speed"], ftp75["vehicle_speed"][:61], rtol=0, atol=1e-9)
