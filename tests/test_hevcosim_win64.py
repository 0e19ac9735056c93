"""The native master built for Windows x64 runs the coupled co-simulation of the FMUs' win64
DLLs under wine and records what the Linux master records from their linux64 libraries: the same
result.csv and summary.json, bit for bit (timing keys aside), for every strategy over FTP-75
(docs/fmu-interface.md, "Platforms").

Bit for bit because the physics takes its transcendental functions from the `libm` crate rather
than from each platform's C library (crates/hev-physics/clippy.toml); with the platforms' own
libm the runs drift apart within the first seconds of the cycle."""
import json
import os
import subprocess

import pytest

from conftest import ROOT, WINE, binary, windows_path, wine_env

WIN64_RELEASE = ROOT / "target" / "win64" / "x86_64-pc-windows-gnu" / "release"
#: Summary keys that measure the machine, not the run.
TIMING_KEYS = {"wall_s", "realtime_factor", "loop_wall_s"}
STRATEGIES = json.loads((ROOT / "data" / "cosim" / "constants.json").read_text())["strategies"]


@pytest.fixture(scope="module")
def wine(wine_prefix) -> dict:
    """The environment of a run under Wine in the test prefix."""
    return wine_env(wine_prefix)


@pytest.fixture(scope="module")
def hevcosim_exe():
    """target/win64/.../hevcosim.exe, built with the Windows toolchain (scripts/cargo-win64)."""
    env = {k: v for k, v in os.environ.items() if k != "CARGO_TARGET_DIR"}
    subprocess.run([str(ROOT / "scripts" / "cargo-win64"), "build", "--release", "--quiet",
                    "-p", "hevcosim", "--bin", "hevcosim"], cwd=ROOT, check=True, env=env)
    path = WIN64_RELEASE / "hevcosim.exe"
    assert path.is_file(), f"scripts/cargo-win64 did not build {path}"
    return path


def read_run(folder) -> tuple[dict, str]:
    summary = json.loads((folder / "summary.json").read_text())
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}, \
        (folder / "result.csv").read_text()


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_win64_runs_record_the_same_bits_as_linux64(strategy, system_fmus, hevcosim_exe, wine,
                                                    tmp_path):
    plant, controller = system_fmus
    linux_out, wine_out = tmp_path / "linux64", tmp_path / "win64"
    subprocess.run([str(binary("hevcosim")), "--strategy", strategy, "--plant", str(plant),
                    "--controller", str(controller), "--out", str(linux_out), "--quiet"],
                   cwd=ROOT, check=True, capture_output=True, timeout=300)
    done = subprocess.run([str(WINE), str(hevcosim_exe), "--strategy", strategy,
                           "--plant", windows_path(plant), "--controller", windows_path(controller),
                           "--out", windows_path(wine_out), "--quiet"],
                          cwd=ROOT, env=wine, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"hevcosim.exe under wine failed: {done.stderr[-3000:]}"
    linux_summary, linux_rows = read_run(linux_out)
    wine_summary, wine_rows = read_run(wine_out)
    differing = {k: (linux_summary[k], wine_summary.get(k)) for k in linux_summary
                 if linux_summary[k] != wine_summary.get(k)}
    assert not differing, f"summary.json differs between linux64 and win64: {differing}"
    assert set(wine_summary) == set(linux_summary)
    assert linux_rows.count("\n") > 18_000, "result.csv has a row every 0.1 s of FTP-75"
    if linux_rows != wine_rows:
        first = next(i for i, (a, b) in enumerate(zip(linux_rows.splitlines(),
                                                      wine_rows.splitlines())) if a != b)
        pytest.fail(f"result.csv differs from row {first} on: {linux_rows.splitlines()[first]!r} "
                    f"on linux64, {wine_rows.splitlines()[first]!r} on win64")


def test_win64_master_reports_a_bad_fmu_path_as_linux_does(hevcosim_exe, wine, tmp_path):
    missing = tmp_path / "no such folder" / "HevPlant.fmu"
    linux = subprocess.run([str(binary("hevcosim")), "--plant", str(missing), "--quiet",
                            "--out", str(tmp_path / "l")], cwd=ROOT, capture_output=True,
                           text=True, timeout=120)
    windows = subprocess.run([str(WINE), str(hevcosim_exe), "--plant", windows_path(missing),
                              "--quiet", "--out", windows_path(tmp_path / "w")], cwd=ROOT, env=wine,
                             capture_output=True, text=True, timeout=120)
    assert linux.returncode == windows.returncode == 2, (linux.stderr, windows.stderr)
    normalise = lambda text, path: text.replace(path, "<plant>").strip()
    assert normalise(windows.stderr, windows_path(missing)) == \
        normalise(linux.stderr, str(missing)), (linux.stderr, windows.stderr)
