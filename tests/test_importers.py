"""The FMUs and the SSP in third-party importers (docs/fmu-interface.md, "HevSystem.ssp"):

- libcosim (PyPI libcosimpy, with FMI Library inside) runs each FMU alone and the SSP;
- ecos (PyPI ecospy) runs the SSP;
- fmi-sim (crates.io, installed by scripts/setup into .tools/) runs each FMU alone;
- fmpy's `simulate_ssp` runs the SSP to its default stop time.

Each runs past the end of the drive cycle too (1900 s on the FTP-75's 1874 s): the plant holds
the cycle's last sample and steps on, `cycle_complete` is true at the end and the energy books
close to rounding, in every importer the same way.

An FMU alone gives the same outputs in every importer as in `hevcosim run` to 1e-9 relative (same
step, same parameters). The SSP masters step both FMUs from the previous communication point's
values (Jacobi) while hevcosim steps the controller first (Gauss-Seidel), so the SSP runs are
compared with each other, and each must run with the SSP's own parameter set applied (strategy 3,
whose stability controller moves the front share; strategy 0 keeps it static).

Every run is in its own process (`python tests/test_importers.py KIND ARGS...` prints one JSON
line), so that an importer's crash fails a test instead of ending the session, and so that its log,
on stderr, can be checked: FMI Library logs no error for our model descriptions.
"""
from __future__ import annotations

import csv
import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PYTHON = ROOT / ".venv" / "bin" / "python"
FMI_SIM = ROOT / ".tools" / "fmi-sim" / "bin" / "fmi-sim"
STEP_S = 0.01
NS_PER_S = 1_000_000_000
#: Outputs compared between importers for an FMU alone.
PLANT_OUTPUTS = ("vehicle_speed", "soc", "fuel_mass", "distance", "split_front", "mean_slip",
                 "coolant_temperature", "battery_temperature", "energy_balance_error",
                 "cycle_complete")
CONTROLLER_OUTPUTS = ("tsr", "tsf", "torque_reduction", "soc_desired", "slip_desired")
#: What the SSP runs are compared on (plant outputs) and checked with (controller outputs).
SSP_PLANT = ("vehicle_speed", "soc", "fuel_mass", "distance", "split_front",
             "energy_balance_error")
SSP_PLANT_BOOLEAN = ("cycle_complete",)
SSP_CONTROLLER = ("tsf",)
REL = 1e-9
#: The FTP-75's end, and a stop time past it.
CYCLE_END_S = 1874.0
PAST_THE_END_S = 1900.0
#: The plant's energy_balance_error (a fraction) at rounding level: every flow is booked, so a
#: whole cycle leaves about 1e-12 (docs/model.md: 1e-10 %).
ROUNDING_LEVEL = 1e-9
#: Where ecos ends, to the cycle's end and past it: after the last whole step that fits.
ECOS_END_S = {False: 1874.0, True: 1900.0}


# --- the runners, each in a child process -------------------------------------------------------

def _libcosim_values(execution, observer, slave_index, names):
    from libcosimpy.CosimEnums import CosimVariableType

    found = {v.name.decode(): v for v in execution.slave_variables(slave_index)}
    values = {}
    for name in names:
        v = found[name]
        if v.type == CosimVariableType.REAL.value:
            values[name] = observer.last_real_values(slave_index, [v.reference])[0]
        elif v.type == CosimVariableType.INTEGER.value:
            values[name] = observer.last_integer_values(slave_index, [v.reference])[0]
        else:
            values[name] = bool(observer.last_boolean_values(slave_index, [v.reference])[0])
    return values


def _libcosim_setup():
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)  # FMI Library's errors and warnings reach stderr


def libcosim_fmu(fmu: str, stop_s: str, *names: str) -> dict:
    """One FMU alone under libcosim's fixed-step algorithm, every start value as it is."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    _libcosim_setup()
    execution = CosimExecution.from_step_size(round(STEP_S * NS_PER_S))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name="alone"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    assert execution.simulate_until(round(float(stop_s) * NS_PER_S)), "libcosim stopped early"
    return {"time": execution.status().current_time / NS_PER_S,
            **_libcosim_values(execution, observer, index, names)}


def libcosim_ssp(ssp: str, stop_s: str) -> dict:
    """The SSP under libcosim, its bindings and step as the .ssd gives them."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    _libcosim_setup()
    execution = CosimExecution.from_ssp_file(ssp)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    assert execution.simulate_until(round(float(stop_s) * NS_PER_S)), "libcosim stopped early"
    index = {i.name.decode(): i.index for i in execution.slave_infos()}
    return {"time": execution.status().current_time / NS_PER_S,
            "plant": _libcosim_values(execution, observer, index["plant"],
                                      SSP_PLANT + SSP_PLANT_BOOLEAN),
            "controller": _libcosim_values(execution, observer, index["controller"],
                                           SSP_CONTROLLER + ("strategy",))}


def ecos_ssp(ssp: str, stop_s: str) -> dict:
    """The SSP under ecos with its parameter set `defaults` (ecos applies a set by name)."""
    from ecospy import EcosSimulation

    with EcosSimulation(ssp_path=ssp, step_size=STEP_S) as sim:
        sim.init(parameter_set="defaults")
        sim.step_until(float(stop_s))
        result = {"time": sim.get_time(),
                  "plant": {**{n: sim.get_real(f"plant::{n}") for n in SSP_PLANT},
                            **{n: sim.get_bool(f"plant::{n}") for n in SSP_PLANT_BOOLEAN}},
                  "controller": {"tsf": sim.get_real("controller::tsf"),
                                 "strategy": sim.get_integer("controller::strategy")}}
        sim.terminate()
    return result


RUNNERS = {"libcosim-fmu": libcosim_fmu, "libcosim-ssp": libcosim_ssp, "ecos-ssp": ecos_ssp}


def run(kind: str, *args) -> tuple[dict, str]:
    """(result, stderr) of one runner in a child process."""
    done = subprocess.run([str(PYTHON), __file__, kind, *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{kind} failed ({done.returncode}):\n{done.stderr[-3000:]}"
    return json.loads(done.stdout.strip().splitlines()[-1]), done.stderr


def assert_close(actual: dict, expected: dict, names, what: str):
    for name in names:
        assert actual[name] == pytest.approx(expected[name], rel=REL, abs=1e-12), f"{what}: {name}"


def fmil_errors(log: str) -> list[str]:
    return [line for line in log.splitlines() if "[error]" in line or "[fatal]" in line]


def assert_at_the_cycle_end(plant: dict, what: str):
    """The plant's outputs at or past the end of the FTP-75: the end reached, the car standing
    (the cycle's last sample), the energy books closed to rounding."""
    assert plant["cycle_complete"] in (True, 1.0), f"{what}: cycle_complete"
    assert abs(plant["vehicle_speed"]) < 1e-6, f"{what}: the car stands"
    assert abs(plant["energy_balance_error"]) < ROUNDING_LEVEL, f"{what}: energy balance"


# --- references ------------------------------------------------------------------------------------

def hevcosim_last_row(fmu, out: pathlib.Path, *options) -> dict:
    """The last row of `hevcosim run FMU` at STEP_S (result.csv)."""
    from conftest import binary

    subprocess.run([str(binary("hevcosim")), "run", str(fmu), "--step", str(STEP_S),
                    "--out", str(out), *map(str, options)], cwd=ROOT, check=True,
                   capture_output=True)
    with (out / "result.csv").open() as f:
        rows = list(csv.DictReader(f))
    return {k: float(v) for k, v in rows[-1].items()}


@pytest.fixture(scope="module", params=[CYCLE_END_S, PAST_THE_END_S], ids=["to-end", "past-end"])
def plant_reference(request, plant_fmu, tmp_path_factory):
    """(stop time, the last row of hevcosim run): to the cycle's end, and past it."""
    stop_s = request.param
    return stop_s, hevcosim_last_row(plant_fmu, tmp_path_factory.mktemp("hevcosim-plant"),
                                     "--output-interval", 1.0, "--stop-time", stop_s)


@pytest.fixture(scope="module")
def controller_reference(controller_fmu, tmp_path_factory):
    return hevcosim_last_row(controller_fmu, tmp_path_factory.mktemp("hevcosim-controller"))


# --- the FMUs alone ---------------------------------------------------------------------------------

def test_libcosim_runs_the_plant_alone_like_hevcosim(plant_fmu, plant_reference):
    stop_s, reference = plant_reference
    result, log = run("libcosim-fmu", plant_fmu, stop_s, *PLANT_OUTPUTS)
    assert result["time"] == stop_s
    assert_close(result, reference, PLANT_OUTPUTS, "libcosim plant")
    assert result["fuel_mass"] > 0.5
    assert_at_the_cycle_end(result, "libcosim plant")
    assert fmil_errors(log) == []


def test_libcosim_runs_the_controller_alone_like_hevcosim(controller_fmu, controller_reference):
    result, log = run("libcosim-fmu", controller_fmu, 10.0, *CONTROLLER_OUTPUTS)
    assert result["time"] == 10.0
    assert_close(result, controller_reference, CONTROLLER_OUTPUTS, "libcosim controller")
    assert fmil_errors(log) == []


def fmi_sim(fmu, stop_s: float, out: pathlib.Path) -> dict:
    """The last row of fmi-sim's CSV for an FMU alone at STEP_S."""
    if not FMI_SIM.is_file():
        pytest.fail(f"{FMI_SIM} is missing: scripts/setup installs it (cargo install fmi-sim)")
    csv_path = out / "fmi-sim.csv"
    # (fmi-sim steps by its output interval and records every step)
    subprocess.run([str(FMI_SIM), "--model", str(fmu), "--output-file", str(csv_path), "cs",
                    "-f", str(stop_s), "--output-interval", str(STEP_S)],
                   cwd=out, check=True, capture_output=True, timeout=600)
    with csv_path.open() as f:
        rows = list(csv.DictReader(f))
    booleans = {"true": 1.0, "false": 0.0}
    return {k.strip(): booleans[v] if v in booleans else float(v)
            for k, v in rows[-1].items() if v not in ("", None)}


def test_fmi_sim_runs_the_plant_alone_like_hevcosim(plant_fmu, plant_reference, tmp_path):
    stop_s, reference = plant_reference
    result = fmi_sim(plant_fmu, stop_s, tmp_path)
    assert result["time"] == pytest.approx(stop_s, abs=1e-6)
    assert_close(result, reference, PLANT_OUTPUTS, "fmi-sim plant")
    assert_at_the_cycle_end(result, "fmi-sim plant")


def test_fmi_sim_runs_the_controller_alone_like_hevcosim(controller_fmu, controller_reference,
                                                         tmp_path):
    result = fmi_sim(controller_fmu, 10.0, tmp_path)
    assert result["time"] == pytest.approx(10.0, abs=1e-9)
    assert_close(result, controller_reference, CONTROLLER_OUTPUTS, "fmi-sim controller")


# --- the SSP ----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def ssp_stop_s(system_ssp):
    from test_ssp import default_experiment

    start, stop, step = default_experiment(system_ssp)
    assert (start, step) == (0.0, STEP_S)
    return stop


@pytest.fixture(scope="module")
def libcosim_ssp_run(system_ssp, ssp_stop_s):
    return run("libcosim-ssp", system_ssp, ssp_stop_s)


@pytest.fixture(scope="module")
def libcosim_ssp_past_the_end(system_ssp):
    return run("libcosim-ssp", system_ssp, PAST_THE_END_S)


def test_libcosim_runs_the_ssp_with_its_parameters_to_the_cycle_end(libcosim_ssp_run, ssp_stop_s):
    result, log = libcosim_ssp_run
    assert ssp_stop_s == CYCLE_END_S
    assert result["time"] == CYCLE_END_S, "the last whole step ends on the cycle's end"
    assert result["controller"]["strategy"] == 3
    assert result["plant"]["fuel_mass"] > 0.3 and result["plant"]["distance"] > 17e3
    assert_at_the_cycle_end(result["plant"], "libcosim SSP")
    assert fmil_errors(log) == []


def test_libcosim_runs_the_ssp_past_the_cycle_end(libcosim_ssp_past_the_end, libcosim_ssp_run):
    result, log = libcosim_ssp_past_the_end
    assert result["time"] == PAST_THE_END_S
    assert_at_the_cycle_end(result["plant"], "libcosim SSP past the end")
    # standing at the cycle's last sample: no distance, and the engine's idling fuel, if any
    at_end = libcosim_ssp_run[0]["plant"]
    assert result["plant"]["distance"] == pytest.approx(at_end["distance"], abs=1e-3)
    assert result["plant"]["fuel_mass"] >= at_end["fuel_mass"]
    assert fmil_errors(log) == []


@pytest.mark.parametrize("past_the_end", [False, True], ids=["to-end", "past-end"])
def test_ecos_runs_the_ssp_with_its_parameters_like_libcosim(system_ssp, ssp_stop_s,
                                                             past_the_end):
    stop_s = PAST_THE_END_S if past_the_end else ssp_stop_s
    ecos, _ = run("ecos-ssp", system_ssp, stop_s)
    # ecos stops after the last whole step that fits before the stop time; libcosim compared there
    assert ecos["time"] == pytest.approx(ECOS_END_S[past_the_end], abs=1e-6)
    assert ecos["controller"]["strategy"] == 3
    libcosim, _ = run("libcosim-ssp", system_ssp, round(ecos["time"], 6))
    assert_close(ecos["plant"], libcosim["plant"], SSP_PLANT, "ecos vs libcosim")
    assert ecos["plant"]["cycle_complete"] == libcosim["plant"]["cycle_complete"]
    assert_close(ecos["controller"], libcosim["controller"], SSP_CONTROLLER, "ecos vs libcosim")
    if ecos["time"] >= CYCLE_END_S:
        assert_at_the_cycle_end(ecos["plant"], "ecos SSP")


def fmpy_ssp(system_ssp, plant_fmu, stop_s):
    """fmpy's simulate_ssp at STEP_S to `stop_s`, with the .ssd's parameters (test_ssp.py)."""
    from fmpy.ssp.simulation import simulate_ssp
    from test_ssp import fmpy_parameter_set

    return simulate_ssp(str(system_ssp), stop_time=stop_s, step_size=STEP_S,
                        parameter_set=fmpy_parameter_set(system_ssp, plant_fmu))


def fmpy_steps(stop_s: float) -> int:
    """The steps simulate_ssp takes: `while time < stop_time: ...; time += step_size`."""
    n, t = 0, 0.0
    while t < stop_s:
        n, t = n + 1, t + STEP_S
    return n


def fmpy_plant(row) -> dict:
    return {n: row[f"plant.{n}"] for n in SSP_PLANT + SSP_PLANT_BOOLEAN}


def test_fmpy_runs_the_ssp_to_its_default_stop_time(system_ssp, plant_fmu, ssp_stop_s,
                                                    libcosim_ssp_run):
    import numpy as np

    r = fmpy_ssp(system_ssp, plant_fmu, ssp_stop_s)
    # t += h is 1.6e-9 s short of 1874 s after 187,400 steps: fmpy takes one step more, past
    # the cycle's end, which the plant completes. Row k is labelled t_k and holds t_k+1's values.
    assert ssp_stop_s == CYCLE_END_S and fmpy_steps(ssp_stop_s) == 187_401
    assert len(r) == 187_401 and r["time"][-1] == pytest.approx(CYCLE_END_S, abs=1e-6)
    assert np.ptp(r["controller.tsf"]) > 0.0, "strategy 3's stability control moved the split"
    # cycle_complete turns true on the cycle's end, 1874 s (row 187,399), not a step earlier
    assert not r["plant.cycle_complete"][187_398] and r["plant.cycle_complete"][187_399]
    assert_at_the_cycle_end(fmpy_plant(r[-1]), "fmpy SSP, one step past the end")
    # fmpy starts every connector at 0.0 where libcosim transfers the initial outputs first: the
    # runs part by that first step only (docs of tests/test_ssp.py for the one-step bounds)
    libcosim, at_end = libcosim_ssp_run[0]["plant"], r[187_399]
    assert at_end["plant.fuel_mass"] == pytest.approx(libcosim["fuel_mass"], rel=2e-3)
    assert at_end["plant.distance"] == pytest.approx(libcosim["distance"], rel=1e-4)


def test_fmpy_runs_the_ssp_past_the_cycle_end(system_ssp, plant_fmu, libcosim_ssp_past_the_end):
    r = fmpy_ssp(system_ssp, plant_fmu, PAST_THE_END_S)
    # 26 s past the end, and again one step more than i*h would take (t += h falls short)
    assert len(r) == fmpy_steps(PAST_THE_END_S) == 190_001
    assert r["time"][-1] == pytest.approx(PAST_THE_END_S, abs=1e-6)
    assert not r["plant.cycle_complete"][187_398] and r["plant.cycle_complete"][187_399:].all()
    assert_at_the_cycle_end(fmpy_plant(r[-1]), "fmpy SSP past the end")
    libcosim = libcosim_ssp_past_the_end[0]["plant"]
    assert r["plant.fuel_mass"][-1] == pytest.approx(libcosim["fuel_mass"], rel=2e-3)
    assert r["plant.distance"][-1] == pytest.approx(libcosim["distance"], rel=1e-4)


if __name__ == "__main__":
    print(json.dumps(RUNNERS[sys.argv[1]](*sys.argv[2:])))
