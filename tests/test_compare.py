"""scripts/compare.py on short horizons: compare.json's exact structure, the table, the plots,
the per-strategy results, worker processes and the SAE J1711 fit."""
import json

import pytest

from hevtools import summaries

STRATEGIES = ["baseline", "em_only", "vsc_only", "concurrent", "sdp", "concurrent_sdp"]
PNG = b"\x89PNG\r\n\x1a\n"


def test_compare_writes_the_exact_structure(compare, cosim, system_fmus, tmp_path, capsys):
    out = tmp_path / "out"
    code = compare.main(["--cycle", "ftp75", "--stop-time", "30", "--out", str(out), "--no-plots"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    data = json.loads((out / "compare.json").read_text())
    assert list(data) == ["cycles"]
    assert list(data["cycles"]) == ["ftp75"]
    assert list(data["cycles"]["ftp75"]) == STRATEGIES
    for strategy, summary in data["cycles"]["ftp75"].items():
        assert set(cosim.SUMMARY_KEYS) <= set(summary)
        assert summary["strategy"] == strategy and summary["cycle"] == "ftp75"
        assert summary["stop_time_s"] == 30.0
        assert summary["speed_rms_error_kmh"] < 1.0
        on_disk = json.loads((out / "ftp75" / strategy / "summary.json").read_text())
        assert on_disk["fuel_kg"] == summary["fuel_kg"]
        assert (out / "ftp75" / strategy / "result.csv").is_file()
    table = (out / "compare.md").read_text()
    assert table in captured.out, "the table is printed"
    rows = [line for line in table.splitlines() if line.startswith("| ") and "strategy" not in line]
    assert [r.split("|")[1].strip() for r in rows] == ["baseline", "EM only", "VSC only", "concurrent", "SDP", "concurrent + SDP"]
    assert "% vs EM only" in rows[3] and "% vs VSC only" in rows[3]
    # Progress on stderr, per strategy, with the elapsed time.
    for strategy in STRATEGIES:
        assert f"ftp75 {strategy}: started" in captured.err
    assert "s elapsed" in captured.err


def test_compare_two_cycles_in_two_processes_with_plots(compare, system_fmus, tmp_path, capsys):
    out = tmp_path / "out"
    code = compare.main(["--cycle", "ftp75", "--cycle", "udds", "--stop-time", "25",
                         "--out", str(out), "--jobs", "2", "--mu", "0.6"])
    err = capsys.readouterr().err
    assert code == 0, err
    data = json.loads((out / "compare.json").read_text())
    assert list(data["cycles"]) == ["ftp75", "udds"]
    for cycle in ("ftp75", "udds"):
        assert list(data["cycles"][cycle]) == STRATEGIES
        assert all(s["mu"] == 0.6 for s in data["cycles"][cycle].values())
        for plot in ("speed.png", "soc.png", "slip.png", "fuel.png"):
            path = out / cycle / plot
            assert path.read_bytes()[:8] == PNG and path.stat().st_size > 20_000, path


def test_soc_fit_adds_the_j1711_figures(compare, system_fmus, tmp_path, capsys):
    out = tmp_path / "out"
    code = compare.main(["--cycle", "ftp75", "--stop-time", "60", "--out", str(out),
                         "--no-plots", "--soc-fit", "0.5", "0.6", "--jobs", "2"])
    assert code == 0, capsys.readouterr().err
    runs = json.loads((out / "compare.json").read_text())["cycles"]["ftp75"]
    for summary in runs.values():
        assert summary["j1711_soc_init"] == [0.5, 0.55, 0.6]
        assert summary["j1711_slope_kg_per_j"] > 0.0, "more energy stored costs more fuel"
        assert summary["fuel_l_per_100km_j1711"] > 0.0
    assert "SAE J1711" in (out / "compare.md").read_text()


def test_j1711_fit_recovers_a_line():
    fit = summaries.j1711_fit([(0.5, -1e6, 0.60), (0.55, 0.0, 0.65), (0.6, 1e6, 0.70)], 10.0, 0.745)
    assert fit["j1711_slope_kg_per_j"] == pytest.approx(5e-8)
    assert fit["j1711_fuel_kg_at_zero"] == pytest.approx(0.65)
    assert fit["fuel_l_per_100km_j1711"] == pytest.approx(0.65 / 0.745 / 0.1)


@pytest.mark.parametrize("argv, fragment", [
    (["--cycle", "no/such.csv"], "cycle file 'no/such.csv' does not exist"),
    (["--jobs", "0"], "--jobs 0"),
    (["--start-values", "strategy=1"], "sets the strategy and the cycle itself"),
    (["--cycle", "ftp75", "--cycle", "ftp75"], "same name"),
])
def test_bad_input_exits_2(compare, system_fmus, tmp_path, capsys, argv, fragment):
    code = compare.main(argv + ["--out", str(tmp_path), "--stop-time", "1", "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err, err


def test_compare_runs_the_strategies_the_controller_declares(compare, cosim, tmp_path):
    """compare.py runs the strategy codes 0 up to the controller's declared `strategy` max: all
    six names for the current controller, the first five for one that declares 4."""
    from conftest import ROOT

    xml = (ROOT / "modelDescription" / "HevController.xml").read_text()
    declared = compare.runnable_strategies(ROOT / "modelDescription" / "HevController.xml")
    assert declared == tuple(STRATEGIES) == cosim.STRATEGIES
    assert declared[5] == "concurrent_sdp"
    start = xml.index('name="strategy"')
    head, tail = xml[:start], xml[start:]
    top = tail[:tail.index("/>")]
    older = tmp_path / "modelDescription.xml"
    older.write_text(head + tail.replace(top, top.replace('max="5"', 'max="4"'), 1))
    assert compare.runnable_strategies(older) == cosim.STRATEGIES[:5]
