"""hevcosim, the native co-simulation master, against the Python reference (scripts/cosim.py)
and against fmpy.

- both masters take their constants from the one file, data/cosim/constants.json, and the fuel
  density from the plant (its vehicle file's, also when that is not the default vehicle);
- the coupled run equals cosim.py's on every column of result.csv and every numeric key of
  summary.json (60 s of FTP-75, two strategies), to 1e-9 relative (the numbers are compared, not
  the text: each master writes its numbers its own way);
- `hevcosim run X.fmu` equals fmpy.simulate_fmu on each of our FMUs, also past the end of the
  plant's cycle (where the plant holds the last sample and steps on);
- bad input exits 2, an FMU error exits 1 with the FMU, the function, the time and its log;
  no temporary folder is left behind."""
import json
import os
import subprocess
import sys
import tomllib

import numpy as np
import pandas as pd
import pytest

from conftest import BAD_COSIM_ARGS, ROOT, _import_script

#: Summary keys that measure the machine, not the run.
TIMING_KEYS = {"wall_s", "realtime_factor", "loop_wall_s"}
REL = 1e-9


def run_hevcosim(binary, args, tmp_path, check=True):
    """Runs hevcosim with TMPDIR in a fresh folder (to see what it leaves behind)."""
    tmp = tmp_path / "tmpdir"
    tmp.mkdir(exist_ok=True)
    env = {**os.environ, "TMPDIR": str(tmp)}
    proc = subprocess.run([str(binary), *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr
    assert list(tmp.iterdir()) == [], f"hevcosim left {list(tmp.iterdir())} in its TMPDIR"
    return proc


def max_rel_diff(x: np.ndarray, y: np.ndarray) -> tuple[float, bool]:
    """(largest relative difference, within tolerance): |x - y| <= 1e-9 max(|x|, |y|) + atol,
    atol = 1e-12 times the signal's largest magnitude, so that values at the noise floor of a
    signal (e.g. -1.7e-15 N.m against 0) compare on the signal's scale, not on their own."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    both_nan = np.isnan(x) & np.isnan(y)
    x, y = x[~both_nan], y[~both_nan]
    if x.size == 0:
        return 0.0, True
    scale = float(max(np.abs(x).max(), np.abs(y).max()))
    atol = 1e-12 * scale
    diff = np.abs(x - y)
    ok = bool(np.all(diff <= REL * np.maximum(np.abs(x), np.abs(y)) + atol))
    big = np.maximum(np.abs(x), np.abs(y)) > atol
    rel = float((diff[big] / np.maximum(np.abs(x[big]), np.abs(y[big]))).max()) if big.any() else 0.0
    return rel, ok


#: Nested summary keys joined with '.', as the sweep table has them.
flatten = _import_script("sweep").flatten


def test_both_masters_read_the_one_constants_file(hevcosim_bin, cosim, dist_fmus, tmp_path):
    """data/cosim/constants.json is the constants' one source: hevtools/cosim.py loads it, hevcosim has it
    compiled in (its unit test keeps the generated strategy names current). A short run of each
    shows the file's entries in what it writes: the summary line's keys, the mode names, the SOC
    correction, the regulated slip, the strategy's name; and both divide by the plant's fuel
    density (the default vehicle's here)."""
    constants = json.loads((ROOT / "data" / "cosim" / "constants.json").read_text())
    assert cosim.CONSTANTS == constants
    density = tomllib.loads((ROOT / "data" / "vehicle" / "default.toml").read_text())[
        "engine"]["fuel_density_kg_per_l"]
    plant, controller = dist_fmus
    argv = ["--strategy", "3", "--cycle", "udds", "--stop-time", "40", "--quiet", "--plant",
            str(plant), "--controller", str(controller)]
    py_out, rs_out = tmp_path / "cosim", tmp_path / "hevcosim"
    assert cosim.main(argv + ["--out", str(py_out)]) == 0
    proc = run_hevcosim(hevcosim_bin, argv + ["--out", rs_out], tmp_path)
    assert list(json.loads(proc.stdout)) == constants["summary_keys"]
    for out in (py_out, rs_out):
        s = json.loads((out / "summary.json").read_text())
        assert list(s["controller_mode_time_s"]) == constants["controller_modes"], out
        assert list(s["em_mode_time_s"]) == constants["em_modes"], out
        assert s["soc_correction_kg_per_j"] == constants["soc_correction_kg_per_j"], out
        assert s["regulated_slip"] == constants["regulated_slip"], out
        assert s["strategy"] == constants["strategies"][3] == "concurrent", out
        assert s["distance_km"] > 0.1
        assert s["fuel_l_per_100km_raw"] == pytest.approx(
            s["fuel_kg"] / density * 100.0 / s["distance_km"], rel=1e-15), out



def test_both_masters_convert_fuel_with_the_density_of_the_plants_vehicle_file(
        hevcosim_bin, cosim, dist_fmus, tmp_path):
    """A run whose plant reads another vehicle file, with another fuel density, reports the
    litres of that density in both masters (the plant's `fuel_density`, not the default's)."""
    text = (ROOT / "data" / "vehicle" / "default.toml").read_text()
    default_density = tomllib.loads(text)["engine"]["fuel_density_kg_per_l"]
    density = 0.82
    assert density != default_density
    line = f"fuel_density_kg_per_l = {default_density}"
    assert text.count(line) == 1
    vehicle = tmp_path / "dense_fuel.toml"
    vehicle.write_text(text.replace(line, f"fuel_density_kg_per_l = {density}"))
    plant, controller = dist_fmus
    argv = ["--strategy", "baseline", "--cycle", "udds", "--stop-time", "40", "--quiet",
            "--plant", str(plant), "--controller", str(controller),
            "--start-values", f"vehicle_file={vehicle}"]
    py_out, rs_out = tmp_path / "cosim", tmp_path / "hevcosim"
    assert cosim.main(argv + ["--out", str(py_out)]) == 0
    run_hevcosim(hevcosim_bin, argv + ["--out", rs_out], tmp_path)
    for out in (py_out, rs_out):
        s = json.loads((out / "summary.json").read_text())
        assert s["start_values"]["plant.vehicle_file"] == str(vehicle), out
        assert s["fuel_density_kg_per_l"] == density, out
        assert s["distance_km"] > 0.1 and s["fuel_kg"] > 0, out
        per_100km = 100.0 / s["distance_km"]
        assert s["fuel_l_per_100km_raw"] == pytest.approx(
            s["fuel_kg"] / density * per_100km, rel=1e-15), out
        assert s["fuel_l_per_100km"] == pytest.approx(
            s["fuel_kg_corrected"] / density * per_100km, rel=1e-15), out
        # the plant's own figure uses the same density
        assert s["fuel_l_per_100km_raw"] == pytest.approx(s["fuel_l_per_100km_raw_plant"],
                                                          rel=1e-9), out
        assert s["fuel_l_per_100km_raw"] != pytest.approx(
            s["fuel_kg"] / default_density * per_100km, rel=1e-3), out


CASES = {
    "em_only": ["--strategy", "em_only"],
    "concurrent-mu0.5": ["--strategy", "concurrent", "--mu", "0.5", "--start-values", "slip_cr=0.02"],
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_equals_cosim_py_on_every_signal(case, hevcosim_bin, cosim, dist_fmus, tmp_path):
    plant, controller = dist_fmus
    argv = CASES[case] + ["--stop-time", "60", "--plant", str(plant), "--controller", str(controller)]
    py_out, rs_out = tmp_path / "cosim", tmp_path / "hevcosim"
    assert cosim.main(argv + ["--quiet", "--out", str(py_out)]) == 0
    proc = run_hevcosim(hevcosim_bin, argv + ["--quiet", "--out", rs_out], tmp_path)
    printed = json.loads(proc.stdout)
    assert list(printed) == list(cosim.SUMMARY_KEYS)

    py = pd.read_csv(py_out / "result.csv")
    rs = pd.read_csv(rs_out / "result.csv")
    assert list(rs.columns) == list(py.columns), "same columns in the same order"
    assert len(rs) == len(py) == 601
    report = {}
    for column in py.columns:
        rel, ok = max_rel_diff(py[column].to_numpy(), rs[column].to_numpy())
        report[column] = rel
        assert ok, f"result.csv column {column}: max relative difference {rel:.3g}"

    py_s = flatten(json.loads((py_out / "summary.json").read_text()))
    rs_s = flatten(json.loads((rs_out / "summary.json").read_text()))
    assert list(rs_s) == list(py_s), "same summary keys in the same order"
    compared = 0
    for key, a in py_s.items():
        b = rs_s[key]
        if key in TIMING_KEYS:
            assert isinstance(b, float) and b > 0, key
            continue
        if isinstance(a, bool) or a is None or isinstance(a, str):
            assert a == b, f"summary {key}: {a!r} != {b!r}"
            continue
        assert type(a) is type(b), f"summary {key}: {type(a).__name__} != {type(b).__name__}"
        tol = REL * max(abs(a), abs(b)) + 1e-12
        assert abs(a - b) <= tol, f"summary {key}: {a!r} != {b!r}"
        rel = abs(a - b) / max(abs(a), abs(b)) if max(abs(a), abs(b)) > 0 else 0.0
        report[f"summary.{key}"] = rel
        compared += 1
    assert compared >= 40
    worst = max(report, key=report.get)
    print(f"\n[{case}] {len(py.columns)} columns x {len(py)} rows and {compared} summary numbers: "
          f"max relative difference {report[worst]:.3g} ({worst})", file=sys.stderr)


def test_summary_only_gives_the_same_summary(hevcosim_bin, dist_fmus, tmp_path):
    full, lean = tmp_path / "full", tmp_path / "lean"
    args = ["--strategy", "vsc_only", "--stop-time", "30", "--quiet", "--plant", dist_fmus[0],
            "--controller", dist_fmus[1]]
    run_hevcosim(hevcosim_bin, args + ["--out", full], tmp_path)
    run_hevcosim(hevcosim_bin, args + ["--out", lean], tmp_path)
    assert (lean / "result.csv").is_file()
    run_hevcosim(hevcosim_bin, args + ["--out", lean, "--summary-only"], tmp_path)
    assert not (lean / "result.csv").exists(), "no result.csv of an earlier run beside the summary"
    a = flatten(json.loads((full / "summary.json").read_text()))
    b = flatten(json.loads((lean / "summary.json").read_text()))
    for key in set(a) - TIMING_KEYS:
        assert a[key] == b[key], key


def test_a_scenario_runs_by_its_builtin_name_and_slips_more_on_ice(hevcosim_bin, dist_fmus,
                                                                   tmp_path):
    """launch_ice is one UDDS trip on ice (data/cycles/PROVENANCE.md): by its name the plant reads
    it from its resources; the baseline follows it, with more slip, more slip loss and less
    regeneration (limited by adhesion) than on the same trace dry."""
    trace = pd.read_csv(ROOT / "data" / "cycles" / "launch_ice.csv")
    assert (trace["mu"] == 0.15).all()
    dry_csv = tmp_path / "launch_dry.csv"
    trace[["time_s", "speed_mps"]].to_csv(dry_csv, index=False)
    fmus = ["--plant", dist_fmus[0], "--controller", dist_fmus[1]]
    runs = {}
    for label, cycle in (("ice", "launch_ice"), ("dry", dry_csv)):
        out = tmp_path / label
        run_hevcosim(hevcosim_bin, ["--cycle", cycle, "--strategy", "baseline", "--quiet",
                                    "--out", out] + fmus, tmp_path)
        runs[label] = json.loads((out / "summary.json").read_text())
    ice, dry = runs["ice"], runs["dry"]
    assert ice["cycle"] == "launch_ice" and ice["stop_time_s"] == 59.0
    assert ice["distance_km"] == pytest.approx(dry["distance_km"], rel=0.01)
    assert ice["speed_rms_error_kmh"] < 1.0
    assert ice["mean_slip_pct"] > 3.0 * dry["mean_slip_pct"]
    assert ice["mean_rrsr_slip_pct"] > 3.0 * dry["mean_rrsr_slip_pct"]
    assert ice["slip_power_loss_j"] > 2.0 * dry["slip_power_loss_j"]
    assert ice["regen_energy_j"] < dry["regen_energy_j"]


def test_concurrent_sdp_is_strategy_5(hevcosim_bin, cosim, dist_fmus, tmp_path):
    out = tmp_path / "o"
    run_hevcosim(hevcosim_bin, ["--strategy", "concurrent_sdp", "--stop-time", "1", "--quiet",
                                "--plant", dist_fmus[0], "--controller", dist_fmus[1], "--out", out],
                 tmp_path)
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["strategy"], summary["strategy_code"]) == ("concurrent_sdp", 5)
    assert cosim.strategy_code("concurrent_sdp") == 5


@pytest.mark.parametrize("argv, fragments", BAD_COSIM_ARGS)
def test_bad_input_exits_2_like_cosim_py(hevcosim_bin, dist_fmus, tmp_path, argv, fragments):
    stop = ["--stop-time", "1"] * ("--stop-time" not in argv)
    fmus = ["--controller", dist_fmus[1]] + ["--plant", dist_fmus[0]] * ("--plant" not in argv)
    proc = run_hevcosim(hevcosim_bin, argv + stop + fmus + ["--quiet", "--out", tmp_path / "o"],
                        tmp_path, check=False)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("hevcosim: error: "), proc.stderr
    for fragment in fragments:
        assert fragment in proc.stderr, proc.stderr
    assert not (tmp_path / "o" / "summary.json").exists()


def test_an_fmu_error_names_the_fmu_the_function_the_time_and_its_log(hevcosim_bin, dist_fmus,
                                                                      tmp_path):
    """From t = 1 s the plant is handed a wrong communication point (a hidden test switch): it
    returns fmi2Error with a log line, and the run ends with exit code 1 and all of it."""
    proc = run_hevcosim(hevcosim_bin, ["--strategy", "concurrent", "--stop-time", "5", "--quiet",
                                       "--plant", dist_fmus[0], "--controller", dist_fmus[1],
                                       "--out", tmp_path / "o", "--inject-plant-time-skew-from", "1"],
                        tmp_path, check=False)
    assert proc.returncode == 1, proc.stderr
    message = proc.stderr
    assert message.startswith("hevcosim: co-simulation failed: HevPlant: fmi2DoStep returned "
                              "status 3 in the step from t = 1 s (step 100): "), message
    assert "[error]" in message and "currentCommunicationPoint" in message, message


def test_bad_cycle_file_reports_the_plants_message(hevcosim_bin, dist_fmus, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_mps\n0,0\n1,x\n")
    proc = run_hevcosim(hevcosim_bin, ["--cycle", bad, "--quiet", "--out", tmp_path / "o", "--plant",
                                       dist_fmus[0], "--controller", dist_fmus[1]], tmp_path,
                        check=False)
    assert proc.returncode == 2
    assert "HevPlant" in proc.stderr and "initialization" in proc.stderr and "bad.csv" in proc.stderr


# --- one FMU alone ------------------------------------------------------------------------------


def compare_with_fmpy(fmu, csv_path, start_values, stop_time, step):
    from fmpy import simulate_fmu

    ref = simulate_fmu(str(fmu), stop_time=stop_time, output_interval=step,
                       start_values=start_values)
    ours = pd.read_csv(csv_path)
    names = [n for n in ref.dtype.names]
    assert sorted(ours.columns) == sorted(names), "time and every output"
    assert len(ours) == len(ref)
    exact = 0
    for name in names:
        x = np.asarray(ref[name], dtype=float)
        y = ours[name].to_numpy(dtype=float)
        rel, ok = max_rel_diff(x, y)
        assert ok, f"{fmu.name} {name}: max relative difference {rel:.3g}"
        exact += int(np.array_equal(x, y))
    return len(names), exact, len(ref)


@pytest.mark.parametrize("which", ["plant", "controller"])
def test_run_one_fmu_like_fmpy_simulate(which, hevcosim_bin, dist_fmus, tmp_path):
    plant, controller = dist_fmus
    if which == "plant":
        fmu, start_values, stop, step = plant, {"cycle": "udds", "mu": 0.6}, 30.0, 0.01
    else:
        fmu, start_values, stop, step = controller, {"strategy": 3, "soc": 0.5}, 10.0, 0.01
    out = tmp_path / "run"
    sv = [f"{k}={v}" for k, v in start_values.items()]
    proc = run_hevcosim(hevcosim_bin, ["run", fmu, "--stop-time", stop, "--step", step,
                                       "--start-values", *sv, "--out", out], tmp_path)
    summary = json.loads(proc.stdout)
    assert summary["stop_time_s"] == stop and summary["rows"] == round(stop / step) + 1
    columns, exact, rows = compare_with_fmpy(fmu, out / "result.csv", start_values, stop, step)
    print(f"\n[run {fmu.name}] {columns} columns x {rows} rows equal to fmpy.simulate_fmu "
          f"({exact} bit for bit)", file=sys.stderr)


def test_run_past_the_end_of_the_plants_cycle_steps_on_like_fmpy(hevcosim_bin, dist_fmus,
                                                                   tmp_path):
    """A 6 s cycle and a stop time of 10 s: the plant holds the cycle's last sample (3 m/s) from
    6 s on and every step completes; cycle_complete turns 1 at the end."""
    plant, _ = dist_fmus
    cycle = tmp_path / "short.csv"
    cycle.write_text("time_s,speed_mps\n0,0\n2,0\n4,3\n6,3\n")
    out = tmp_path / "run"
    proc = run_hevcosim(hevcosim_bin, ["run", plant, "--stop-time", 10, "--step", 0.1,
                                       "--start-values", f"cycle={cycle}", "--out", out], tmp_path)
    summary = json.loads(proc.stdout)
    assert summary["stop_time_s"] == 10.0
    assert "ended the simulation" not in proc.stderr, proc.stderr
    ours = pd.read_csv(out / "result.csv")
    assert len(ours) == 101 and ours["time"].iloc[-1] == pytest.approx(10.0)
    complete = ours["time"] >= 6.0 - 1e-9
    assert (ours["cycle_complete"] == complete.astype(int)).all()
    assert (ours.loc[complete, "reference_speed"] == 3.0).all()
    compare_with_fmpy(plant, out / "result.csv", {"cycle": str(cycle)}, 10.0, 0.1)


def test_run_rejects_unknown_start_values(hevcosim_bin, dist_fmus, tmp_path):
    plant, _ = dist_fmus
    proc = run_hevcosim(hevcosim_bin, ["run", plant, "--stop-time", 1, "--start-values", "nope=1",
                                       "--out", tmp_path / "o"], tmp_path, check=False)
    assert proc.returncode == 2 and "HevPlant has no variable 'nope'" in proc.stderr, proc.stderr
    proc = run_hevcosim(hevcosim_bin, ["run", ROOT / "no-such.fmu"], tmp_path, check=False)
    assert proc.returncode == 2 and "does not exist" in proc.stderr
