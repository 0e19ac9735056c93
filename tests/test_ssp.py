"""dist/HevSystem.ssp (SSP 1.0, written by scripts/build-fmus through scripts/build-ssp.py): its
layout, determinism and consistency with the FMUs, and a run with fmpy's SSP master
(`fmpy.ssp.simulation.simulate_ssp`) compared with scripts/cosim.py.

How fmpy's master couples, and what tolerance that allows
----------------------------------------------------------
`simulate_ssp` keeps one value per connector, all 0.0 at the start. Each step from t_k it sets
every component's inputs from the connectors, steps all components, reads their outputs, and
only then copies the connections: a Jacobi scheme in which each FMU sees the other's outputs of
the previous communication point. So the plant drives [t_k, t_k+1] with the commands the
controller computed from the plant at t_k-1, one step (h = 10 ms) later than in cosim.py's
Gauss-Seidel loop (commands from the plant at t_k); its first step even gets all inputs 0.0
(motor only, rear only, no regeneration) while the vehicle stands still. It records the row
labelled t_k after the step, so that row holds the values at t_k+1.

The difference is that of a 10 ms command delay. A continuous command (the VSC's TSF, the
load-point shift's TSR) changes by at most its rate times h; a discrete decision (engine start,
a mode switch) can fall one step later. Bounds used below, each with an order of magnitude of
margin over what the two masters show on the first 60 s of FTP-75:

- vehicle speed: one step of the largest wheel-force difference a late command can make (the
  motor's 248 N m through first gear, 3.45 x 3.9, at 0.31 m: 10.8 kN on 1548 kg, 7 m/s2) lasts
  10 ms: 0.07 m/s, after which the plant's driver closes the gap;
- SOC: a switch delayed by one step moves at most the pack's peak power (76.8 kW) for 10 ms,
  768 J of the 32.8 MJ (28 Ah x 325 V) that one unit of SOC holds: 2.3e-5 per late switch;
  a few switches in 60 s: 2e-4;
- fuel burnt: a late engine start or stop shifts at most the full-load fuel rate (about 6 g/s)
  by 10 ms: 0.06 g per switch; with about ten switches in 60 s: 0.6 g (about 3 % of the 60 s);
  compared at the end of the horizon;
- distance: follows from the speed bound over 60 s (relative 1e-3);
- mean slip (the plant's running figure): relative 2 %;
- engine on/off: the same state at 99 % of the points (switches one step apart).
"""
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

from conftest import ROOT

HORIZON_S = 60.0
STEP_S = 0.01


def inputs(fmu) -> set[str]:
    """The inputs of an FMU: the coupling rule drives each by the other FMU's output of the
    same name."""
    return {v.name for v in read_model_description(str(fmu)).modelVariables
            if v.causality == "input"}


@pytest.fixture(scope="module")
def coupled(system_fmus):
    """(plant outputs into the controller, controller outputs into the plant), by name."""
    plant, controller = system_fmus
    return inputs(controller), inputs(plant)


def test_archive_layout_and_determinism(system_ssp, system_fmus, tmp_path):
    plant, controller = system_fmus
    with zipfile.ZipFile(system_ssp) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", "resources/HevController.fmu",
                                        "resources/HevPlant.fmu"]
        assert z.read("resources/HevPlant.fmu") == plant.read_bytes()
        assert z.read("resources/HevController.fmu") == controller.read_bytes()
        assert {i.date_time for i in z.infolist()} == {(1980, 1, 1, 0, 0, 0)}
    # The same FMUs give the same bytes.
    import subprocess

    again = tmp_path / "again.ssp"
    subprocess.run([str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "scripts" / "build-ssp.py"),
                    "--plant", str(plant), "--controller", str(controller), "--out", str(again)],
                   check=True)
    assert again.read_bytes() == system_ssp.read_bytes()


def test_every_strategy_can_be_the_systems_default_and_no_other(system_fmus, tmp_path):
    import subprocess

    plant, controller = system_fmus
    build = [str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "scripts" / "build-ssp.py"),
             "--plant", str(plant), "--controller", str(controller)]
    sdp = subprocess.run(build + ["--out", str(tmp_path / "sdp.ssp"), "--strategy", "5"],
                         capture_output=True, text=True)
    assert sdp.returncode == 0, sdp.stderr
    ssd = read_ssd(str(tmp_path / "sdp.ssp"), validate=True)
    assert {p.name: p.value for p in component_parameters(ssd)}["controller.strategy"] == "5"
    unknown = subprocess.run(build + ["--out", str(tmp_path / "x.ssp"), "--strategy", "6"],
                             capture_output=True, text=True)
    assert unknown.returncode == 2 and "--strategy '6': must be one of 0, 1, 2, 3, 4, 5" in unknown.stderr
    assert not (tmp_path / "x.ssp").exists()


def test_system_structure_is_valid_and_matches_the_fmus(system_ssp, system_fmus, coupled):
    ssd = read_ssd(str(system_ssp), validate=True)  # against the SSP 1.0 schema fmpy ships
    assert ssd.version == "1.0" and ssd.system.name == "HevSystem"
    components = {c.name: c for c in ssd.system.elements}
    assert {n: c.source for n, c in components.items()} == {
        "plant": "resources/HevPlant.fmu", "controller": "resources/HevController.fmu"}
    for name, fmu in zip(("plant", "controller"), system_fmus):
        variables = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
        connectors = {c.name: c.kind for c in components[name].connectors}
        for connector, kind in connectors.items():
            assert connector in variables, f"{name}.{connector} is a variable of {fmu.name}"
            assert variables[connector].causality == kind
        assert {n for n, v in variables.items() if v.causality in ("input", "output")} <= set(connectors)
    connections = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
                   for c in ssd.system.connections}
    plant_to_controller, controller_to_plant = coupled
    assert len(plant_to_controller) == 8 and len(controller_to_plant) == 4
    assert connections == {("plant", n, "controller", n) for n in plant_to_controller} | {
        ("controller", n, "plant", n) for n in controller_to_plant}
    # The parameter values sit on each component (the importers ignore a system-level set).
    assert ssd.system.parameterBindings == []
    defaults = {p.name: (p.type, p.value) for p in component_parameters(ssd)}
    assert defaults == {"plant.cycle": ("String", "ftp75"), "plant.mu": ("Real", "0.9"),
                        "plant.soc_init": ("Real", "0.55"), "controller.strategy": ("Integer", "3")}
    for component in ssd.system.elements:
        assert [s.name for b in component.parameterBindings for s in b.parameterValues] == [
            "defaults"]
    # The plant's own default experiment: the FTP-75 to its end, exactly (a master summing
    # t += h steps past it, where the plant holds the last sample: tests/test_importers.py).
    assert default_experiment(system_ssp) == (0.0, 1874.0, STEP_S)


def default_experiment(ssp_path) -> tuple[float, float, float]:
    """(startTime, stopTime, step) of the .ssd's DefaultExperiment, the step from its
    libcosim (OSP) annotation; fmpy's read_ssd does not read the element."""
    import xml.etree.ElementTree as ET

    with zipfile.ZipFile(ssp_path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
    experiment = root.find("ssd:DefaultExperiment", ns)
    algorithm = experiment.find(".//osp:FixedStepAlgorithm", ns)
    return (float(experiment.get("startTime")), float(experiment.get("stopTime")),
            float(algorithm.get("baseStepSize")))


def component_parameters(ssd) -> list[Parameter]:
    """The parameter values bound on the .ssd's components, named `component.variable` as
    fmpy's simulate_ssp wants them in its parameter_set."""
    return [Parameter(name=f"{c.name}.{p.name}", type=p.type, value=p.value)
            for c in ssd.system.elements for b in c.parameterBindings
            for s in b.parameterValues for p in s.parameters]


def fmpy_parameter_set(ssp_path, plant_fmu) -> ParameterSet:
    """The .ssd's own parameter values as fmpy's simulate_ssp can apply them.

    simulate_ssp applies only the parameter set it is given (it ignores the .ssd's bindings)
    and sets Real, Integer and Boolean values only (a String raises 'Unsupported type: String'
    in fmpy.ssp.simulation.set_value), so the set leaves out the one String, plant.cycle,
    after checking that it equals the plant's start value."""
    parameters = component_parameters(read_ssd(str(ssp_path)))
    cycle_start = next(v.start for v in read_model_description(str(plant_fmu)).modelVariables
                       if v.name == "cycle")
    strings = [p for p in parameters if p.type == "String"]
    assert [(p.name, p.value) for p in strings] == [("plant.cycle", cycle_start)]
    return ParameterSet(name="defaults", parameters=[p for p in parameters if p.type != "String"])


@pytest.fixture(scope="module")
def ssp_run(system_ssp, system_fmus):
    """fmpy's SSP master over the first 60 s of FTP-75 with the .ssd's default parameters
    (see `fmpy_parameter_set`)."""
    return simulate_ssp(str(system_ssp), stop_time=HORIZON_S, step_size=STEP_S,
                        parameter_set=fmpy_parameter_set(system_ssp, system_fmus[0]))


@pytest.fixture(scope="module")
def cosim_run(cosim, system_fmus):
    return cosim.run(cosim.RunConfig(strategy="concurrent", stop_time=HORIZON_S, step=STEP_S,
                                     output_interval=STEP_S))


def test_ssp_master_wires_the_connections(ssp_run, coupled):
    names = set(ssp_run.dtype.names)
    plant_to_controller, controller_to_plant = coupled
    for n in plant_to_controller:
        np.testing.assert_array_equal(ssp_run[f"controller.{n}"], ssp_run[f"plant.{n}"])
    for n in controller_to_plant:
        np.testing.assert_array_equal(ssp_run[f"plant.{n}"], ssp_run[f"controller.{n}"])
    assert {"plant.vehicle_speed", "plant.fuel_mass", "controller.slip_desired"} <= names


def test_ssp_master_agrees_with_cosim_within_the_one_step_delay(ssp_run, cosim_run):
    # fmpy accumulates t += h, so it may take one step more than round(T / h); row k is t_k+1.
    n = int(round(HORIZON_S / STEP_S))
    assert len(ssp_run) in (n, n + 1)
    ssp = ssp_run[:n]
    np.testing.assert_allclose(ssp["time"], np.arange(n) * STEP_S, atol=1e-9)
    cos = {k: v[1:n + 1] for k, v in cosim_run.table.items()}

    def plant(name):
        return np.asarray(ssp[f"plant.{name}"], dtype=float)

    assert np.max(np.abs(plant("vehicle_speed") - cos["vehicle_speed"])) < 0.07
    assert np.max(np.abs(plant("soc") - cos["soc"])) < 2e-4
    assert abs(plant("fuel_mass")[-1] - cos["fuel_mass"][-1]) < 0.6e-3
    assert plant("distance")[-1] == pytest.approx(cos["distance"][-1], rel=1e-3)
    assert plant("mean_slip")[-1] == pytest.approx(cos["mean_slip"][-1], rel=0.02)
    assert np.mean(ssp["plant.engine_on"] == cos["engine_on"].astype(bool)) > 0.99
    # Both drove the concurrent strategy (the .ssd's default): the VSC moved the split.
    assert np.ptp(plant("tsf")) > 0.0 and np.ptp(cos["tsf"]) > 0.0
    # Away from the start, where fmpy's zero-initialised connectors act, the commands agree
    # to the same order: the TSF of both follows the same slip.
    late = slice(int(30.0 / STEP_S), n)
    assert np.max(np.abs(plant("split_front")[late] - cos["split_front"][late])) < 0.05
