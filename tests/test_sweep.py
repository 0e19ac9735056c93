"""scripts/sweep.py: cases from a grid or a CSV, run through hevcosim on Dask, one table.

A small sweep (4 cases of 30 s, one of them failing) on the default LocalCluster (worker
processes), then reruns on an existing cluster given by --scheduler: the finished cases are
skipped, a new case runs alone, --retry-failed reruns only the failed one. The plots are made
from the table."""
import json
import subprocess

import pandas as pd
import pytest

from conftest import ROOT, _import_script


@pytest.fixture(scope="module")
def sweep():
    return _import_script("sweep")


def test_grid_cases_and_stable_ids(sweep):
    grid = sweep.parse_grid(["strategy=0,3", "mu=0.9,0.5", "soc_diff_cr=0.1"])
    assert grid == {"strategy": ["0", "3"], "mu": ["0.9", "0.5"], "soc_diff_cr": ["0.1"]}
    cases = sweep.build_cases(grid)
    assert len(cases) == 4 and cases[0] == {"strategy": "0", "mu": "0.9", "soc_diff_cr": "0.1"}
    crossed = sweep.build_cases({"mu": ["0.9", "0.5"]}, [{"strategy": "1"}, {"cycle": "udds"}])
    assert crossed == [{"strategy": "1", "mu": "0.9"}, {"strategy": "1", "mu": "0.5"},
                       {"cycle": "udds", "mu": "0.9"}, {"cycle": "udds", "mu": "0.5"}]
    settings = {"stop_time": 30.0, "step": 0.01}
    same = [{"strategy": "concurrent", "mu": "0.5"}, {"mu": "0.50", "strategy": "3"},
            {"strategy": "Concurrent", "mu": "5e-1"}]
    assert len({sweep.case_id(c, settings) for c in same}) == 1
    assert sweep.case_id(same[0], settings) != sweep.case_id(same[0], {**settings, "stop_time": 60.0})
    assert sweep.case_id(same[0], settings) != sweep.case_id({"strategy": "3", "mu": "0.6"}, settings)
    for bad in (["mu"], ["mu="], ["mu=1,,2"], ["mu=1", "mu=2"]):
        with pytest.raises(sweep.UsageError):
            sweep.parse_grid(bad)
    with pytest.raises(sweep.UsageError, match="both --grid and --cases"):
        sweep.build_cases({"mu": ["1"]}, [{"mu": "2"}])


def test_unknown_parameter_is_a_usage_error(sweep, dist_fmus, hevcosim_bin, tmp_path, capsys):
    code = sweep.main(["--grid", "no_such_thing=1,2", "--out", str(tmp_path), "--hevcosim",
                       str(hevcosim_bin), "--quiet", "--plant", str(dist_fmus[0]), "--controller",
                       str(dist_fmus[1])])
    assert code == 2
    assert "'no_such_thing' is not a parameter or input" in capsys.readouterr().err
    assert not (tmp_path / "sweep.parquet").exists()


CASES = """strategy,mu,soc_diff_cr,slip_cr
baseline,0.9,,
concurrent,0.5,0.1,0.02
em_only,,0.05,
concurrent,5,,
"""


def records_mtimes(out):
    return {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")}


def test_small_sweep_failing_case_and_resumed_rerun(sweep, dist_fmus, hevcosim_bin, tmp_path):
    from distributed import LocalCluster

    cases = tmp_path / "cases.csv"
    cases.write_text(CASES)
    out = tmp_path / "sweep"
    plant, controller = dist_fmus
    common = ["--stop-time", "30", "--out", str(out), "--hevcosim", str(hevcosim_bin), "--quiet",
              "--plant", str(plant), "--controller", str(controller)]

    # 1. The default LocalCluster (two worker processes here): the bad case fails alone.
    assert sweep.main(["--cases", str(cases), "--workers", "2", *common]) == 1
    figures = json.loads((out / "sweep.json").read_text())
    assert figures["cases"] == 4 and figures["ran"] == 4 and figures["failed"] == 1
    assert figures["workers"] == 2 and figures["cases_per_s"] > 0
    table = pd.read_parquet(out / "sweep.parquet")
    assert len(table) == 4 and list(table.columns[:3]) == ["case_id", "status", "error"]
    assert list(table["status"]) == ["ok", "ok", "ok", "failed"]
    failed = table.iloc[3]
    assert "HevPlant rejected mu = 5.0" in failed["error"]
    assert pd.isna(failed["fuel_l_per_100km"])
    assert list(table["strategy"]) == ["baseline", "concurrent", "em_only", "concurrent"]
    assert table["mu"].tolist()[:3] == [0.9, 0.5, 0.9], "an unset mu shows the value the run used"
    ok = table[table["status"] == "ok"]
    assert (ok["stop_time_s"] == 30.0).all() and (ok["n_steps"] == 3000).all()
    assert ok["fuel_l_per_100km"].notna().all() and ok["mean_slip_pct"].notna().all()
    assert ok["worker"].nunique() >= 1 and ok["plant_sha256"].str.len().eq(16).all()
    from_csv = pd.read_csv(out / "sweep.csv")
    assert list(from_csv.columns) == list(table.columns) and len(from_csv) == 4
    assert from_csv["fuel_l_per_100km"].iloc[1] == pytest.approx(table["fuel_l_per_100km"].iloc[1],
                                                                 rel=1e-12)

    # The second case equals a direct run of hevcosim with the same settings.
    direct = tmp_path / "direct"
    subprocess.run([str(hevcosim_bin), "--strategy", "concurrent", "--mu", "0.5", "--stop-time",
                    "30", "--start-values", "soc_diff_cr=0.1", "slip_cr=0.02", "--quiet",
                    "--summary-only", "--out", str(direct), "--plant", str(plant), "--controller",
                    str(controller)], cwd=ROOT, check=True, capture_output=True)
    summary = json.loads((direct / "summary.json").read_text())
    for key in ("fuel_l_per_100km", "mean_slip_pct", "soc_end", "distance_km"):
        assert table[key].iloc[1] == summary[key], key
    before = records_mtimes(out)
    assert len(before) == 4

    # 2. Reruns on an existing cluster (--scheduler): nothing to do, then one new case, then
    # the failed case again.
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        address = ["--scheduler", cluster.scheduler_address]
        assert sweep.main(["--cases", str(cases), *address, *common]) == 1
        figures = json.loads((out / "sweep.json").read_text())
        assert figures["ran"] == 0 and figures["skipped"] == 4 and figures["failed"] == 1
        assert records_mtimes(out) == before, "finished cases are not run again"
        pd.testing.assert_frame_equal(pd.read_parquet(out / "sweep.parquet"), table)

        more = tmp_path / "more.csv"
        more.write_text(CASES + "vsc_only,0.7,,\n")
        assert sweep.main(["--cases", str(more), *address, *common]) == 1
        figures = json.loads((out / "sweep.json").read_text())
        assert figures["ran"] == 1 and figures["skipped"] == 4 and figures["cases"] == 5
        after = records_mtimes(out)
        assert {k: v for k, v in after.items() if k in before} == before and len(after) == 5

        assert sweep.main(["--cases", str(more), "--retry-failed", *address, *common]) == 1
        figures = json.loads((out / "sweep.json").read_text())
        assert figures["ran"] == 1 and figures["failed"] == 1
        changed = [k for k, v in records_mtimes(out).items() if after[k] != v]
        assert len(changed) == 1 and changed[0].startswith(failed["case_id"])

    # 3. The plots of the table.
    plot = _import_script("sweep_plot")
    assert plot.main([str(out)]) == 0
    for name in ("pareto.png", "fuel_by_cycle.png", "summary.md"):
        assert (out / name).stat().st_size > 0, name
    assert "5 cases, 4 ok, 1 failed" in (out / "summary.md").read_text()


def test_pareto_front():
    plot = _import_script("sweep_plot")
    points = [(1.0, 5.0), (2.0, 4.0), (2.5, 4.5), (3.0, 3.0), (0.5, 6.0), (3.0, 3.5)]
    assert plot.pareto_front(points) == [4, 0, 1, 3]
