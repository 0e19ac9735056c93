"""scripts/cosim.py and hevtools.cosim (scripts/hevtools/cosim.py): the coupled co-simulation of
HevPlant.fmu and HevController.fmu.

Short horizons (60 s of FTP-75: the 20 s idle, the first hill with a 1-2 shift) for every
strategy; the command line and its error messages; an FMU error during the run; one full FTP-75
of the concurrent strategy (about 10 s at 10 ms)."""
import csv
import functools
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile
import types

import numpy as np
import pytest

from conftest import BAD_COSIM_ARGS, ROOT

COSIM = ROOT / "scripts" / "cosim.py"
PYTHON = ROOT / ".venv" / "bin" / "python"
#: The strategies these tests run (concurrent_sdp, 5, is named but not run here).
STRATEGIES = ("baseline", "em_only", "vsc_only", "concurrent", "sdp")
KMH = 3.6


def rrsr_slip_pct(speed, rrsr):
    """Thesis eq. 2.16's wheel slip |RRSR - 0.5| x 100, averaged over the samples above 1 m/s."""
    moving = np.asarray(speed) > 1.0
    return 100.0 * float(np.abs(np.asarray(rrsr)[moving] - 0.5).mean())


def leftover_workdirs() -> set[str]:
    return {p.name for p in pathlib.Path(tempfile.gettempdir()).glob("hev-cosim-*")}


@pytest.fixture(scope="module")
def short_runs(cosim, system_fmus, tmp_path_factory):
    """Every strategy over the first 60 s of FTP-75, written to disk."""
    runs = {}
    for strategy in STRATEGIES:
        result = cosim.run(cosim.RunConfig(strategy=strategy, stop_time=60.0))
        out = tmp_path_factory.mktemp(strategy)
        cosim.write_outputs(result, out)
        runs[strategy] = (result, out)
    return runs


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_short_run_is_physical(short_runs, cosim, strategy):
    result, _ = short_runs[strategy]
    s = result.summary
    assert set(cosim.SUMMARY_KEYS) <= set(s), set(cosim.SUMMARY_KEYS) - set(s)
    assert s["strategy"] == strategy and s["strategy_code"] == STRATEGIES.index(strategy)
    assert s["cycle"] == "ftp75" and s["stop_time_s"] == 60.0 and s["n_steps"] == 6000
    assert s["speed_rms_error_kmh"] < 1.0
    assert s["speed_rms_error_kmh_plant"] == pytest.approx(s["speed_rms_error_kmh"], rel=0.02)
    assert 0.4 <= s["soc_min"] <= s["soc_max"] <= 0.7
    assert s["soc_start"] == pytest.approx(0.55) and 0.5 < s["soc_end"] < 0.6
    assert s["distance_km"] == pytest.approx(0.3186, rel=0.01), "first 60 s of FTP-75"
    assert 0.0 < s["mean_slip_pct"] < 3.0
    # SPEC 9 from the 10 ms samples against the plant's integral over its 1 ms steps.
    assert s["mean_slip_pct"] == pytest.approx(s["mean_slip_pct_plant"], rel=0.02)
    assert s["fuel_l_per_100km_raw"] == pytest.approx(s["fuel_l_per_100km_raw_plant"], rel=1e-9)
    assert s["fuel_kg_corrected"] == pytest.approx(
        s["fuel_kg"] - cosim.SOC_CORRECTION_KG_PER_J * s["battery_energy_change_j"])
    assert abs(s["energy_balance_error_pct"]) < 1.0
    assert s["realtime_factor"] > 0 and s["wall_s"] > 0
    assert sum(s["controller_mode_time_s"].values()) == pytest.approx(60.0)
    assert sum(s["em_mode_time_s"].values()) == pytest.approx(60.0)
    assert 0.0 <= s["regen_energy_j"] <= s["braking_energy_j"]
    # eq. 2.16's slip over the same 10 ms samples (t_1 .. t_N) as mean_slip_pct
    assert s["mean_rrsr_slip_pct"] == pytest.approx(
        rrsr_slip_pct(result.samples["vehicle_speed"][1:], result.samples["rrsr"][1:]), rel=1e-12)
    assert s["regulated_slip"] == cosim.REGULATED_SLIP == "rrsr"
    assert s["regulated_slip_pct"] == s["mean_rrsr_slip_pct"]
    # slip costs energy, a small share of what the tyres carry: of the braking energy plus what
    # drives the car (the fuel's energy at 43 MJ/kg and the battery's release)
    carried_j = (s["braking_energy_j"] + 43e6 * s["fuel_kg"]
                 + max(0.0, -s["battery_energy_change_j"]))
    assert 0.0 < s["slip_power_loss_j"] < 0.05 * carried_j
    if strategy in ("baseline", "em_only", "sdp"):
        assert np.all(result.table["tsf"] == result.table["tsf"][0]), "no stability control"
    else:
        assert np.ptp(result.table["tsf"]) > 0.0, "the stability controller moves the split"


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_result_csv_has_time_every_plant_output_and_controller_output(short_runs, strategy,
                                                                      system_fmus, cosim):
    from fmpy import read_model_description

    _, out = short_runs[strategy]
    with (out / "result.csv").open() as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    plant, controller = (read_model_description(str(p)) for p in system_fmus)
    plant_outputs = [v.name for v in plant.modelVariables if v.causality == "output"]
    # The rules' cumulative times are in summary.json's rule_active_s, not in result.csv.
    controller_outputs = [v.name if v.name not in plant_outputs else f"controller_{v.name}"
                          for v in controller.modelVariables if v.causality == "output"
                          and not v.name.startswith(cosim.RULE_ACTIVE_PREFIX)]
    assert header == ["time"] + plant_outputs + controller_outputs
    assert {"tsr", "tsf", "regen_enable", "torque_reduction", "soc_desired", "slip_desired",
            "controller_mode", "em_mode", "mode", "mean_slip", "fuel_consumption"} <= set(header)
    assert len(body) == 601, "0 .. 60 s every 0.1 s"
    times = [float(r[0]) for r in body]
    assert times[0] == 0.0 and times[-1] == pytest.approx(60.0)
    assert np.allclose(np.diff(times), 0.1)
    summary = json.loads((out / "summary.json").read_text())
    last = dict(zip(header, body[-1]))
    assert float(last["soc"]) == pytest.approx(summary["soc_end"], rel=1e-9)
    assert float(last["fuel_mass"]) == pytest.approx(summary["fuel_kg"], rel=1e-9)
    assert float(last["slip_power_loss"]) == pytest.approx(summary["slip_power_loss_j"], rel=1e-9)
    # the 0.1 s rows of result.csv give nearly the 10 ms figure
    speed = np.array([float(r[header.index("vehicle_speed")]) for r in body[1:]])
    rrsr = np.array([float(r[header.index("rrsr")]) for r in body[1:]])
    assert rrsr_slip_pct(speed, rrsr) == pytest.approx(summary["mean_rrsr_slip_pct"], rel=0.05)


def test_rrsr_slip_and_slip_loss_follow_the_split_and_the_road(cosim, system_fmus):
    """With the static split near the axle loads both axles slip alike and RRSR stays near 0.5;
    all traction on the rear axle makes it slip alone (a larger |RRSR - 0.5|) and, carrying the
    force on less load, costs more energy. A slippery road costs more too."""
    def run(**kw):
        return cosim.run(cosim.RunConfig(strategy="baseline", stop_time=60.0, **kw)).summary

    static = run()
    rear_only = run(start_values={"static_tsf": 0.0})
    wet = run(mu=0.4)
    assert rear_only["mean_rrsr_slip_pct"] > 2.0 * static["mean_rrsr_slip_pct"]
    assert rear_only["slip_power_loss_j"] > 1.5 * static["slip_power_loss_j"]
    assert wet["slip_power_loss_j"] > static["slip_power_loss_j"]
    assert wet["mean_rrsr_slip_pct"] > static["mean_rrsr_slip_pct"]


def test_strategies_are_consistent_with_each_other(short_runs):
    """Same cycle, same driver: the distance hardly depends on the strategy; the strategies
    without stability control command the static split."""
    distances = [short_runs[s][0].summary["distance_km"] for s in STRATEGIES]
    assert max(distances) - min(distances) < 1e-3 * distances[0]
    for s in ("baseline", "em_only", "sdp"):
        assert short_runs[s][0].summary["torque_reduction_time_s"] == 0.0


def test_output_interval_and_samples(cosim, system_fmus):
    result = cosim.run(cosim.RunConfig(strategy="concurrent", stop_time=5.0, step=0.01,
                                       output_interval=0.05))
    assert len(result.table["time"]) == 101
    assert len(result.samples["time"]) == 501
    # The rows are the samples at every fifth communication point.
    np.testing.assert_array_equal(result.table["vehicle_speed"], result.samples["vehicle_speed"][::5])
    np.testing.assert_array_equal(result.table["tsf"], result.samples["tsf"][::5])


def test_cli_writes_result_and_summary(system_fmus, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([str(PYTHON), str(COSIM), "--strategy", "3", "--stop-time", "30",
                           "--out", str(out), "--start-values", "slip_cr=0.02", "body_mass=820",
                           "--quiet"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    printed = json.loads(proc.stdout)
    summary = json.loads((out / "summary.json").read_text())
    assert printed["strategy"] == summary["strategy"] == "concurrent"
    assert summary["start_values"]["controller.slip_cr"] == 0.02
    assert summary["start_values"]["plant.body_mass"] == 820.0
    assert summary["vehicle_mass_kg"] == pytest.approx(1547.84 + 20.0, abs=0.1)
    assert (out / "result.csv").is_file()


@pytest.mark.parametrize("argv, fragments", BAD_COSIM_ARGS + [
    (["--strategy", "7"], ["unknown strategy '7'"]),
    (["--start-values", "strategy=2.5"], ["strategy", "Integer"]),
    (["--start-values", "regen_enable=maybe"], ["regen_enable", "Boolean"]),
    (["--start-values", "vehicle_speed=3"], ["vehicle_speed is an input of HevController driven by the HevPlant output"]),
    (["--start-values", "time=3"], ["time", "neither HevPlant nor HevController has"]),
    (["--start-values", "controller.cycle=udds"], ["controller has no variable 'cycle'"]),
    (["--start-values", "mu"], ["expected NAME=VALUE"]),
    (["--stop-time", "-1"], ["must be after the start time"]),
])
def test_bad_input_exits_2_with_a_clear_message(cosim, system_fmus, capsys, argv, fragments):
    before = leftover_workdirs()
    code = cosim.main(argv + ["--stop-time", "1"] * ("--stop-time" not in argv) + ["--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("cosim.py: error: ")
    for fragment in fragments:
        assert fragment in err, err
    assert leftover_workdirs() <= before, "the FMUs' temporary folder is removed"


@pytest.mark.parametrize("argv", [["--step", "0"], ["--step", "x"], ["--mu", "nan"], ["--bogus"]])
def test_malformed_options_are_argparse_errors(cosim, argv, capsys):
    with pytest.raises(SystemExit) as e:
        cosim.main(argv)
    assert e.value.code == 2
    assert "error:" in capsys.readouterr().err


def test_strategy_names_and_codes(cosim):
    assert [cosim.strategy_code(s) for s in STRATEGIES] == [0, 1, 2, 3, 4]
    assert cosim.strategy_code("EM-only") == 1 and cosim.strategy_code(3) == 3
    assert cosim.strategy_code("concurrent_sdp") == cosim.strategy_code("Concurrent-SDP") == 5
    assert cosim.strategy_code("5") == 5
    with pytest.raises(cosim.UsageError):
        cosim.strategy_code("6")


def test_start_values_are_routed_by_the_fmu_that_has_them(cosim, system_fmus):
    from fmpy import read_model_description

    plant, controller = ({v.name: v for v in read_model_description(str(p)).modelVariables}
                         for p in system_fmus)
    p, c = cosim.route_start_values(
        {"cycle": "udds", "mu": "0.5", "regen_enable": "false", "strategy": "2", "soc": "0.6",
         "controller.slip_cr": "0.02"}, plant, controller)
    assert p == {"cycle": "udds", "mu": 0.5, "regen_enable": False}
    assert c == {"strategy": 2, "soc": 0.6, "slip_cr": 0.02}
    # A name both FMUs accept must be qualified.
    both = types.SimpleNamespace(name="x", type="Real", causality="parameter")
    with pytest.raises(cosim.UsageError, match="both FMUs have 'x'"):
        cosim.route_start_values({"x": "1"}, {"x": both}, {"x": both})
    assert cosim.route_start_values({"plant.x": "1"}, {"x": both}, {"x": both}) == ({"x": 1.0}, {})


def test_bad_cycle_file_is_reported_with_the_plants_message(cosim, system_fmus, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_mps\n0,0\n1,x\n")
    code = cosim.main(["--cycle", str(bad), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "HevPlant" in err and "initialization" in err and "bad.csv" in err, err


def test_cycle_csv_path_runs(cosim, system_fmus, tmp_path):
    cycle = tmp_path / "ramp.csv"
    cycle.write_text("time_s,speed_mps\n" + "".join(f"{t},{min(t, 10) * 1.0}\n" for t in range(21)))
    result = cosim.run(cosim.RunConfig(cycle=str(cycle), strategy="concurrent"))
    assert result.summary["cycle"] == "ramp" and result.summary["stop_time_s"] == 20.0
    assert result.summary["speed_rms_error_kmh"] < 1.0


def test_an_fmu_error_during_the_run_names_the_fmu_the_time_and_the_function(
        cosim, system_fmus, monkeypatch):
    """The plant is handed a wrong communication point from t = 1 s on: it returns fmi2Error
    with a log line, fmpy raises, and the run ends with a message naming all of it."""
    from fmpy.fmi2 import FMU2Slave

    original = FMU2Slave.fmi2DoStep

    @functools.wraps(original)  # fmpy reads the ctypes argument types from the signature
    def do_step(self, component, t, h, flag):
        if self.modelIdentifier == "HevPlant" and t >= 1.0 - 1e-9:
            t += 0.5
        return original(self, component, t, h, flag)

    monkeypatch.setattr(FMU2Slave, "fmi2DoStep", do_step)
    before = leftover_workdirs()
    with pytest.raises(cosim.CosimError) as e:
        cosim.run(cosim.RunConfig(strategy="concurrent", stop_time=5.0))
    message = str(e.value)
    assert message.startswith("HevPlant: fmi2DoStep returned status 3"), message
    assert "t = 1 s" in message and "currentCommunicationPoint" in message, message
    assert leftover_workdirs() <= before
    monkeypatch.undo()
    # The process can run again afterwards: the instances were freed.
    again = cosim.run(cosim.RunConfig(strategy="concurrent", stop_time=2.0))
    assert again.summary["n_steps"] == 200


def test_full_ftp75_concurrent(cosim, system_fmus, tmp_path):
    """The whole FTP-75 at 10 ms with the concurrent controller: tracking, charge window, energy
    balance, the two slip figures, and the speed of the Python loop (>= 50x real time)."""
    result = cosim.run(cosim.RunConfig(strategy="concurrent"))
    cosim.write_outputs(result, tmp_path)
    s = result.summary
    assert s["stop_time_s"] == 1874.0 and s["n_steps"] == 187400
    assert s["distance_km"] == pytest.approx(17.77, rel=0.01)
    assert s["speed_rms_error_kmh"] < 1.0
    assert 0.4 <= s["soc_min"] and s["soc_max"] <= 0.7
    assert abs(s["soc_end"] - s["soc_start"]) < 0.05, "charge-sustaining"
    assert abs(s["energy_balance_error_pct"]) < 1.0
    assert 3.0 < s["fuel_l_per_100km_raw"] < 10.0 and 3.0 < s["fuel_l_per_100km"] < 10.0
    assert s["mean_slip_pct"] == pytest.approx(s["mean_slip_pct_plant"], rel=0.01)
    loop_factor = (s["stop_time_s"] - s["start_time_s"]) / s["loop_wall_s"]
    assert loop_factor >= 50.0, f"the coupled loop runs at {loop_factor:.0f}x real time"
    print(f"\nFTP-75 concurrent: {s['wall_s']:.1f} s wall, {s['realtime_factor']:.0f}x real time "
          f"(loop {loop_factor:.0f}x)", file=sys.stderr)
    assert math.isfinite(s["fuel_l_per_100km"])


def _md(*variables):
    """A stand-in model description: (name, causality, type) triples."""
    return types.SimpleNamespace(modelVariables=[
        types.SimpleNamespace(name=n, causality=c, type=t) for n, c, t in variables])


def test_coupling_follows_the_names_and_refuses_an_undriven_input(cosim):
    plant = _md(("v", "output", "Real"), ("tsr", "input", "Real"), ("regen", "input", "Boolean"))
    controller = _md(("v", "input", "Real"), ("tsr", "output", "Real"),
                     ("regen", "output", "Boolean"))
    links = cosim.coupling("P", plant, "C", controller)
    assert links == cosim.Coupling(("v",), ("tsr",), ("regen",))
    orphan = _md(("v", "input", "Real"), ("w", "input", "Real"), ("tsr", "output", "Real"),
                 ("regen", "output", "Boolean"))
    with pytest.raises(cosim.CosimError, match="C input 'w' has no P output of the same name"):
        cosim.coupling("P", plant, "C", orphan)
    wrong_type = _md(("v", "input", "Real"), ("tsr", "output", "Integer"),
                     ("regen", "output", "Boolean"))
    with pytest.raises(cosim.CosimError, match="P input 'tsr' has no C output"):
        cosim.coupling("P", plant, "C", wrong_type)


# Run in a fresh process (scripts/ on its PYTHONPATH): the failure it guards against is a crash,
# which would take pytest down.
AFTER_A_RUN = """
import gc
from hevtools import cosim
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
cosim.run(cosim.RunConfig(cycle="ftp75", stop_time=2.0))
gc.collect()
md = read_model_description({plant!r})
later = FMU2Slave(guid=md.guid, unzipDirectory=extract({plant!r}), instanceName="later",
                  modelIdentifier=md.coSimulation.modelIdentifier)
later.instantiate()
try:
    later.setReal([999999], [1.0])
except FMICallException as e:
    print("status", e.status)
later.freeInstance()
"""


def test_an_fmu_loaded_after_a_run_can_still_log(system_fmus):
    """After cosim.run returns, another FMU in the same process, made with fmpy's default
    callbacks, logs an error: fmpy routes every message through the logger registered last, which
    must not be one the run has freed (scripts/hevtools/fmi_logger.py)."""
    code = AFTER_A_RUN.format(plant=str(system_fmus[0]))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT / "scripts")] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))}
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, f"the process died ({done.returncode}): {done.stderr[-2000:]}"
    assert "unknown Real value reference 999999" in done.stdout
    assert done.stdout.split()[-1] == "3", "fmi2Error, and the process lives on"


def test_fits_over_runs_take_the_density_their_summaries_report(cosim):
    """compare.py's, evaluate.py's and sdp_eval.py's fits turn fuel mass into litres with the
    density the runs' plant reported (hevtools.summaries.fuel_density_of); runs without it, or of
    different fuels, are refused."""
    from hevtools import summaries

    runs = [{"cycle": "udds", "strategy": "baseline", "fuel_density_kg_per_l": 0.82}] * 3
    assert summaries.fuel_density_of(runs) == 0.82
    with pytest.raises(cosim.UsageError, match="udds baseline has no fuel_density_kg_per_l"):
        summaries.fuel_density_of(runs + [{"cycle": "udds", "strategy": "baseline"}])
    with pytest.raises(cosim.UsageError, match=r"different fuel densities: \[0.745, 0.82\]"):
        summaries.fuel_density_of(runs + [{"fuel_density_kg_per_l": 0.745}])
