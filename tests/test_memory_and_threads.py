"""Memory safety, leaks and thread independence of both FMUs (issue "Robustness", items 3-4).

- valgrind memcheck (`--error-exitcode=1`, definite and indirect leaks are errors) over a short
  coupled co-simulation driven by the native master `hevcosim`, not by the Python interpreter
  (whose allocator floods memcheck): both FMUs unzipped, loaded, instantiated, initialized,
  stepped through 40 s of FTP-75 (standstill, pull-away, the first hill), terminated, freed and
  unloaded;
- soak: 50 back-to-back FTP-75 co-simulations in one `hevcosim` process (each: load, instantiate,
  run, free, unload), resident memory growth below 5 MB from the end of the first run to the end
  of the last, and every run's summary identical;
- threads: 8 instances of each FMU, each with its own parameter value, loaded once (one shared
  library per FMU, as an importer does) and stepped concurrently from 8 threads (ctypes releases
  the GIL inside each FMI call, so the calls do overlap), record for record bit-identical to the
  same instances run one after the other.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import threading

import pytest

from test_determinism import Sim, digest, first_difference

SOAK_RUNS = 50
SOAK_GROWTH_LIMIT_KIB = 5 * 1024
THREADS = 8
THREAD_STEPS = 2000  # 20 s at 10 ms


def test_valgrind_memcheck_of_a_short_coupled_run(hevcosim_bin, dist_fmus, tmp_path):
    valgrind = shutil.which("valgrind")
    assert valgrind, "valgrind is missing (scripts/setup installs it)"
    plant, controller = dist_fmus
    for strategy in ("concurrent", "sdp"):
        proc = subprocess.run(
            [valgrind, "--error-exitcode=1", "--leak-check=full",
             "--errors-for-leak-kinds=definite,indirect", "--show-leak-kinds=definite,indirect",
             str(hevcosim_bin), "--plant", str(plant), "--controller", str(controller),
             "--strategy", strategy, "--stop-time", "40", "--quiet", "--out",
             str(tmp_path / strategy)],
            capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-4000:]
        assert "ERROR SUMMARY: 0 errors" in proc.stderr, proc.stderr[-2000:]
        summary = json.loads((tmp_path / strategy / "summary.json").read_text())
        assert summary["distance_km"] > 0.05, "the run did drive"


def test_fifty_ftp75_cosimulations_in_one_process_do_not_grow(hevcosim_bin, dist_fmus):
    plant, controller = dist_fmus
    proc = subprocess.run(
        [str(hevcosim_bin), "soak", "--runs", str(SOAK_RUNS), "--strategy", "concurrent",
         "--plant", str(plant), "--controller", str(controller), "--quiet"],
        capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-4000:]
    report = json.loads(proc.stdout)
    assert report["runs"] == SOAK_RUNS and len(report["rss_kib"]) == SOAK_RUNS
    assert report["identical"], "a later run's summary differs from the first"
    assert 4.0 < report["fuel_l_per_100km"][0] < 7.0
    assert report["growth_kib"] < SOAK_GROWTH_LIMIT_KIB, report["rss_kib"]


def _thread_case(key, directory, i):
    """Instance i of `key`: its own parameter value, so that cross-talk would show."""
    if key == "plant":
        parameters = {"soc_init": 0.45 + 0.02 * i}
    else:
        parameters = {"strategy": i % 6, "static_tsf": 0.55 + 0.01 * i}
    return Sim(directory, key, parameters=parameters)


@pytest.mark.parametrize("key", ["plant", "controller"])
def test_eight_instances_in_eight_threads_equal_sequential_runs(key, fmu_dirs):
    directory = fmu_dirs[key]
    sequential = []
    for i in range(THREADS):
        sim = _thread_case(key, directory, i)
        sequential.append(sim.run(0, THREAD_STEPS))
        sim.free()
    assert len({digest(r) for r in sequential}) == THREADS, "the parameters change the runs"

    sims = [_thread_case(key, directory, i) for i in range(THREADS)]
    concurrent: list[list[bytes] | None] = [None] * THREADS
    errors: list[BaseException] = []
    start = threading.Barrier(THREADS)

    def work(i):
        try:
            start.wait()
            concurrent[i] = sims[i].run(0, THREAD_STEPS)
        except BaseException as e:  # reported below, in the test's thread
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    for sim in sims:
        sim.free()
    assert not errors, errors
    for i in range(THREADS):
        assert concurrent[i] == sequential[i], f"instance {i}: {first_difference(concurrent[i], sequential[i])}"
