"""HevPlant's time axis (docs/fmu-interface.md, "Time"): the plant counts internal steps, so an
importer that sums its communication points (`t += h`, fmpy's SSP master, the FMU Compliance
Checker) and one that multiplies them (`t = i * h`, fmpy's simulate_fmu, libcosim, fmi-sim) get
the same run; `cycle_complete` turns true when the time reaches the cycle's end, and past the end
the plant holds the last sample and steps on, saying so once in the log; a non-zero startTime
moves the cycle's start and says so in the log."""
import pytest

from test_plant_fmu_calls import FMI2_OK, Plant

STEP_S = 0.01
FTP75_S = 1874.0


def ftp75_fuel_kg(plant_dir, summed: bool) -> tuple[float, float]:
    """(fuel mass, distance) after FTP-75 at STEP_S with default inputs, the communication
    point summed or multiplied."""
    plant = Plant(plant_dir, name="summed" if summed else "multiplied").instantiate()
    plant.initialize()
    steps = round(FTP75_S / STEP_S)
    t = 0.0
    for i in range(steps):
        plant.fmu.doStep(t if summed else i * STEP_S, STEP_S)
        t += STEP_S
    assert summed is False or t != FTP75_S, "the sum drifts from i*h, which is the point"
    fuel, distance = plant.real("fuel_mass"), plant.real("distance")
    plant.fmu.terminate()
    plant.free()
    return fuel, distance


def test_summed_and_multiplied_time_give_the_same_ftp75_fuel(plant_dir):
    fuel_multiplied, distance_multiplied = ftp75_fuel_kg(plant_dir, summed=False)
    fuel_summed, distance_summed = ftp75_fuel_kg(plant_dir, summed=True)
    assert fuel_multiplied > 0.5, "the engine ran"
    assert fuel_summed == pytest.approx(fuel_multiplied, rel=1e-12, abs=0)
    assert distance_summed == pytest.approx(distance_multiplied, rel=1e-12, abs=0)


def end_of_cycle_lines(plant) -> list[str]:
    return [m for s, c, m in plant.messages
            if s == FMI2_OK and c == "logPlant" and "end of the drive cycle" in m]


def test_past_the_cycle_end_the_plant_holds_the_last_sample_and_says_so_once(plant_dir):
    plant = Plant(plant_dir).instantiate()
    plant.initialize(strings={"cycle": "udds"})
    end = plant.real("cycle_duration")
    plant.fmu.doStep(0.0, end - 1.0)
    assert plant.fmu.getBoolean([plant.vr["cycle_complete"]]) == [False]
    assert end_of_cycle_lines(plant) == []
    # to 1e-9 relative past the end: the end is reached (the glue's time tolerance)
    plant.fmu.doStep(end - 1.0, 1.0 + 1e-9 * end)
    assert plant.fmu.getBoolean([plant.vr["cycle_complete"]]) == [True]
    # then well past it: every step completes (fmpy's FMU2Slave raises on any other status),
    # the car stands at the cycle's last sample, the books keep closing
    t = end + 1e-9 * end
    for _ in range(20):
        plant.fmu.doStep(t, 1.0)
        t += 1.0
        assert plant.fmu.getBoolean([plant.vr["cycle_complete"]]) == [True]
        assert plant.real("reference_speed") == 0.0
    assert plant.real("vehicle_speed") == pytest.approx(0.0, abs=1e-6)
    assert abs(plant.real("energy_balance_error")) < 1e-9
    lines = end_of_cycle_lines(plant)
    assert len(lines) == 1, lines
    assert "'udds': complete at 1369 s" in lines[0] and "holds its last sample" in lines[0], lines
    plant.fmu.terminate()
    plant.free()


def test_a_non_zero_start_time_is_logged_as_the_cycle_start(plant_dir):
    plant = Plant(plant_dir).instantiate()
    plant.fmu.setupExperiment(startTime=100.0)
    plant.fmu.enterInitializationMode()
    plant.fmu.exitInitializationMode()
    assert plant.logged(0, "startTime = 100 s", "drive cycle's t = 0 is at simulation time 100 s")
    plant.fmu.doStep(100.0, 1.0)
    plant.fmu.terminate()
    plant.free()


def test_the_controller_runs_the_same_for_summed_and_multiplied_time(controller_fmu, tmp_path):
    """The controller's law depends on the step sizes only, never on the communication point."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from test_determinism import controller_inputs

    directory = extract(str(controller_fmu), str(tmp_path / "controller"))
    md = read_model_description(str(directory))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [vr[n] for n in ("tsr", "tsf", "torque_reduction", "soc_desired", "slip_desired")]

    def run(summed: bool) -> list:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(directory),
                        modelIdentifier="HevController", instanceName="c")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.setInteger([vr["strategy"]], [3])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        t, record = 0.0, []
        for i in range(6000):
            now = t if summed else i * STEP_S
            for name, value in controller_inputs(i * STEP_S).items():
                fmu.setReal([vr[name]], [value])
            fmu.doStep(now, STEP_S)
            record.append(fmu.getReal(outputs) + fmu.getInteger([vr["mode"], vr["em_mode"]]))
            t += STEP_S
        fmu.terminate()
        fmu.freeInstance()
        return record

    multiplied = run(summed=False)
    assert run(summed=True) == multiplied
    assert len({r[1] for r in multiplied}) > 10, "the run covers a moving front share"
