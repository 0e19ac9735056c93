"""HevPlant.fmu driven call by call through fmpy's FMU2Slave (which raises on error statuses) and
raw ctypes: illegal use gives the expected status and a log line and never crashes; FMU state
round trips continue exactly."""
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from hevtools import fmi_logger

from fmi2_ctypes import fmi2Real, fmi2ValueReference, load_library

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = range(5)


class Plant:
    """One FMU2Slave instance with a logger that records (status, category, message)."""

    def __init__(self, directory, guid=None, name="plant"):
        md = read_model_description(str(directory))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.messages = []

        def sink(instance, status, category, message):
            self.messages.append((status, category, message))

        # Kept as long as the instance: the FMU logs through it until freed.
        self.callbacks = fmi_logger.Callbacks(sink)
        self.fmu = FMU2Slave(guid=guid or md.guid, unzipDirectory=str(directory),
                             modelIdentifier="HevPlant", instanceName=name)

    def instantiate(self):
        self.fmu.instantiate(callbacks=self.callbacks.table, loggingOn=True)
        return self

    def initialize(self, reals=None, strings=None):
        self.fmu.setupExperiment(startTime=0.0)
        for name, value in (reals or {}).items():
            self.fmu.setReal([self.vr[name]], [value])
        for name, value in (strings or {}).items():
            self.fmu.setString([self.vr[name]], [value])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def real(self, name):
        return self.fmu.getReal([self.vr[name]])[0]

    def logged(self, status, *fragments):
        """Whether a message with this status contains every fragment."""
        return any(s == status and all(f in m for f in fragments) for s, _, m in self.messages)

    def free(self):
        self.fmu.freeInstance()
        self.callbacks.close()


def expect_status(status, call, *args):
    with pytest.raises(FMICallException) as raised:
        call(*args)
    assert raised.value.status == status, f"{call.__name__}: status {raised.value.status}, expected {status}"


@pytest.fixture
def plant(plant_dir):
    p = Plant(plant_dir).instantiate()
    yield p
    p.free()


def test_do_step_before_initialization_is_an_illegal_call(plant):
    expect_status(FMI2_ERROR, plant.fmu.doStep, 0.0, 0.1)
    assert plant.logged(FMI2_ERROR, "fmi2DoStep", "illegal call sequence")
    plant.initialize()
    plant.fmu.doStep(0.0, 0.1)  # still usable


def test_setting_a_fixed_parameter_after_initialization_is_refused(plant):
    plant.initialize()
    expect_status(FMI2_ERROR, plant.fmu.setReal, [plant.vr["mu"]], [0.5])
    expect_status(FMI2_ERROR, plant.fmu.setString, [plant.vr["cycle"]], ["udds"])
    assert plant.logged(FMI2_ERROR, "mu")
    assert plant.real("mu") == 0.9
    plant.fmu.setReal([plant.vr["tsr"]], [0.5])  # inputs may change
    plant.fmu.doStep(0.0, 0.1)


def test_a_wrong_guid_is_refused(plant_dir):
    p = Plant(plant_dir, guid="00000000-0000-8000-8000-000000000000", name="wrong-guid")
    with pytest.raises(Exception):
        p.instantiate()
    assert p.logged(FMI2_ERROR, "GUID")


def test_an_unknown_value_reference_is_refused(plant):
    plant.initialize()
    expect_status(FMI2_ERROR, plant.fmu.getReal, [999])
    expect_status(FMI2_ERROR, plant.fmu.setReal, [999], [1.0])
    expect_status(FMI2_ERROR, plant.fmu.getInteger, [77])
    assert plant.logged(FMI2_ERROR, "999")
    plant.fmu.doStep(0.0, 0.1)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), 2.5, -0.1])
def test_nan_infinite_and_out_of_range_inputs_are_refused(plant, value):
    plant.initialize()
    expect_status(FMI2_ERROR, plant.fmu.setReal, [plant.vr["tsr"]], [value])
    assert plant.logged(FMI2_ERROR, "tsr")
    assert plant.real("tsr") == 1.0, "the previous value stays"
    plant.fmu.doStep(0.0, 0.5)
    assert plant.real("vehicle_speed") == 0.0


def test_a_null_instance_is_refused_without_a_crash(plant_dir):
    lib = load_library(plant_dir / "binaries" / "linux64" / "HevPlant.so")
    assert lib.fmi2DoStep(None, 0.0, 0.1, 1) == FMI2_ERROR
    vr = (fmi2ValueReference * 1)(20)
    value = (fmi2Real * 1)()
    assert lib.fmi2GetReal(None, vr, 1, value) == FMI2_ERROR
    assert lib.fmi2ExitInitializationMode(None) == FMI2_ERROR
    lib.fmi2FreeInstance(None)  # does nothing


def test_a_wrong_communication_point_is_refused(plant):
    plant.initialize()
    plant.fmu.doStep(0.0, 1.0)
    expect_status(FMI2_ERROR, plant.fmu.doStep, 5.0, 1.0)
    assert plant.logged(FMI2_ERROR, "fmi2DoStep", "5")
    expect_status(FMI2_ERROR, plant.fmu.doStep, 1.0, 0.0)  # step size must be > 0
    plant.fmu.doStep(1.0, 1.0)  # the instance is unharmed


def test_a_missing_cycle_file_fails_initialization(plant):
    plant.fmu.setupExperiment(startTime=0.0)
    plant.fmu.setString([plant.vr["cycle"]], ["/nonexistent/route.csv"])
    plant.fmu.enterInitializationMode()
    expect_status(FMI2_ERROR, plant.fmu.exitInitializationMode)
    assert plant.logged(FMI2_ERROR, "fmi2ExitInitializationMode", "/nonexistent/route.csv")


def test_an_unknown_cycle_name_lists_the_shipped_cycles(plant):
    plant.fmu.setString([plant.vr["cycle"]], ["jc08"])
    plant.fmu.enterInitializationMode()
    expect_status(FMI2_ERROR, plant.fmu.exitInitializationMode)
    assert plant.logged(FMI2_ERROR, "jc08", "ftp75", "udds")


def test_a_cycle_csv_with_one_bad_line_names_file_and_line(plant, tmp_path):
    path = tmp_path / "broken.csv"
    path.write_text("time_s,speed_mps\n0,0\n1,0.5\n2,fast\n3,1.5\n")
    plant.fmu.setString([plant.vr["cycle"]], [str(path)])
    plant.fmu.enterInitializationMode()
    expect_status(FMI2_ERROR, plant.fmu.exitInitializationMode)
    assert plant.logged(FMI2_ERROR, f"{path}:4", "fast")


def test_a_bad_vehicle_override_names_the_parameter_and_the_field(plant):
    plant.fmu.setReal([plant.vr["coolant_temperature_init"]], [100.0])
    plant.fmu.enterInitializationMode()
    expect_status(FMI2_ERROR, plant.fmu.exitInitializationMode)
    assert plant.logged(FMI2_ERROR, "coolant_temperature_init = 100",
                        "engine.thermal.initial_coolant_temperature_k")


def test_an_override_outside_its_range_is_refused_on_set(plant):
    expect_status(FMI2_ERROR, plant.fmu.setReal, [plant.vr["body_mass"]], [-5.0])
    assert plant.logged(FMI2_ERROR, "body_mass")


def test_a_broken_vehicle_file_names_file_and_line(plant, tmp_path):
    path = tmp_path / "car.toml"
    text = (plant_dir_resources(plant) / "vehicle" / "default.toml").read_text()
    path.write_text(text.replace("wheelbase_m = 2.70", "wheelbase_m = long"))
    plant.fmu.setString([plant.vr["vehicle_file"]], [str(path)])
    plant.fmu.enterInitializationMode()
    expect_status(FMI2_ERROR, plant.fmu.exitInitializationMode)
    assert plant.logged(FMI2_ERROR, str(path), "line")


def plant_dir_resources(plant):
    import pathlib

    return pathlib.Path(plant.fmu.unzipDirectory) / "resources"


def test_after_an_initialization_error_the_instance_can_be_reset(plant):
    plant.fmu.setString([plant.vr["cycle"]], ["/nonexistent/route.csv"])
    plant.fmu.enterInitializationMode()
    expect_status(FMI2_ERROR, plant.fmu.exitInitializationMode)
    expect_status(FMI2_ERROR, plant.fmu.doStep, 0.0, 0.1)  # error state
    plant.fmu.reset()
    plant.initialize()
    plant.fmu.doStep(0.0, 1.0)
    assert plant.real("cycle_duration") == 1874.0


def test_initial_unknowns_are_available_in_initialization_mode(plant):
    plant.fmu.setReal([plant.vr["soc_init"]], [0.6])
    plant.fmu.enterInitializationMode()
    plant.fmu.setReal([plant.vr["body_mass"]], [900.0])
    assert plant.real("soc") == 0.6
    assert plant.real("vehicle_mass") == pytest.approx(1647.84, abs=0.01)
    plant.fmu.exitInitializationMode()
    assert plant.real("vehicle_mass") == pytest.approx(1647.84, abs=0.01)


def test_serialized_state_continues_exactly(plant):
    plant.initialize()
    names = ["vehicle_speed", "soc", "fuel_mass", "slip_front", "battery_temperature"]
    vrs = [plant.vr[n] for n in names]
    t = 0.0
    while t < 40.0 - 1e-9:
        plant.fmu.doStep(t, 0.25)
        t += 0.25
    state = plant.fmu.getFMUstate()
    blob = plant.fmu.serializeFMUstate(state)
    first = []
    for k in range(40):
        plant.fmu.setReal([plant.vr["tsf"]], [0.3 if k > 20 else 0.6])
        plant.fmu.doStep(t + 0.25 * k, 0.25)
        first.append(plant.fmu.getReal(vrs))
    restored = plant.fmu.deSerializeFMUstate(blob)
    plant.fmu.setFMUstate(restored)
    again = []
    for k in range(40):
        plant.fmu.setReal([plant.vr["tsf"]], [0.3 if k > 20 else 0.6])
        plant.fmu.doStep(t + 0.25 * k, 0.25)
        again.append(plant.fmu.getReal(vrs))
    assert first == again
    assert first[-1][0] > 1.0, "the comparison covers driving"
    plant.fmu.freeFMUstate(state)
    plant.fmu.freeFMUstate(restored)


def test_a_step_past_the_cycle_end_completes(plant):
    """Past the end of its cycle the plant steps on (it holds the last sample): fmi2OK, no
    request to terminate, and the time goes on to the end of the step."""
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

    plant.initialize(strings={"cycle": "udds"})
    plant.fmu.doStep(0.0, 1368.5)
    assert plant.fmu.getBoolean([plant.vr["cycle_complete"]]) == [False]
    plant.fmu.doStep(1368.5, 1.0)  # FMU2Slave raises on any status but fmi2OK
    assert not plant.fmu.getBooleanStatus(fmi2Terminated)
    assert plant.fmu.getRealStatus(fmi2LastSuccessfulTime) == 1369.5
    assert plant.fmu.getBoolean([plant.vr["cycle_complete"]]) == [True]
    plant.fmu.doStep(1369.5, 30.0)
    assert plant.fmu.getRealStatus(fmi2LastSuccessfulTime) == 1399.5
    plant.fmu.terminate()
