"""HevController's strategy 4, the stochastic-DP policy: the packaged FMU with its policy file
passes fmpy's validation, declares the strategy and the file, fails instantiation with a clear
message when the file is missing or malformed, and drives the plant sensibly."""
import json
import pathlib
import shutil
import zipfile

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

POLICY = "resources/sdp_policy.json"


def test_fmpy_validate_finds_no_problems(controller_fmu):
    assert validate_fmu(str(controller_fmu)) == []


def test_archive_holds_the_policy_and_the_description_declares_it(controller_fmu, root):
    with zipfile.ZipFile(controller_fmu) as z:
        packaged = z.read(POLICY)
    assert packaged == (root / "fmu-controller" / "resources" / "sdp_policy.json").read_bytes()
    policy = json.loads(packaged)
    assert policy["provenance"]["problem"] == "sdp"
    table = policy["tables"]["tsr_policy_by_power_soc_speed"]
    assert [a["name"] for a in table["axes"]] == ["wheel_power_demand", "soc", "vehicle_speed"]
    md = read_model_description(str(controller_fmu))
    v = {x.name: x for x in md.modelVariables}
    assert v["strategy"].max == "5" and v["strategy"].min == "0"
    assert v["sdp_policy_file"].start == "sdp_policy.json"
    assert v["sdp_policy_file"].causality == "parameter"
    assert v["sdp_policy_provenance"].causality == "calculatedParameter"
    assert v["sdp_hysteresis"].start == "0.1"


def _with_policy(controller_fmu, tmp_path, content: bytes | None) -> pathlib.Path:
    """A copy of the controller FMU whose policy file is replaced (None: removed)."""
    out = tmp_path / "HevController.fmu"
    with zipfile.ZipFile(controller_fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            if item.filename == POLICY:
                if content is not None:
                    dst.writestr(item, content)
            else:
                dst.writestr(item, src.read(item.filename))
    return out


@pytest.mark.parametrize("content, expected", [
    (None, "no such file"),
    (b'{"format": "hev-tables", "version": 1', "sdp_policy.json"),
    (b'{"format": "hev-tables", "version": 1, "provenance": {"cycle": "x", "problem": "sdp", '
     b'"grid": {}, "dp_cost": 0, "dp_cost_unit": "g", "tool": "t", "tool_version": "0"}, '
     b'"tables": {}}', "no table 'tsr_policy_by_power_soc_speed'"),
])
def test_a_missing_or_malformed_policy_fails_instantiation(controller_fmu, tmp_path, content,
                                                           expected):
    fmu = _with_policy(controller_fmu, tmp_path, content)
    messages = []

    def logger(_env, _name, _status, _category, message):
        messages.append(message.decode())

    with pytest.raises(Exception):
        simulate_fmu(str(fmu), stop_time=0.1, logger=logger)
    text = " | ".join(messages)
    assert "cannot load the stochastic-DP policy" in text, text
    assert "sdp_policy.json" in text and expected in text, text


def test_another_policy_file_by_parameter(controller_fmu, root, tmp_path):
    good = root / "fmu-controller" / "resources" / "sdp_policy.json"
    copy = tmp_path / "mine.json"
    shutil.copy(good, copy)
    result = simulate_fmu(str(controller_fmu), stop_time=0.1, output_interval=0.01,
                          start_values={"strategy": 4, "sdp_policy_file": str(copy)})
    assert len(result) > 5
    messages = []
    with pytest.raises(Exception):
        simulate_fmu(str(controller_fmu), stop_time=0.1,
                     start_values={"strategy": 4, "sdp_policy_file": str(tmp_path / "none.json")},
                     logger=lambda _e, _n, _s, _c, m: messages.append(m.decode()))
    assert any("sdp_policy_file" in m and "none.json" in m for m in messages), messages


def test_strategy_4_drives_the_plant_sensibly(system_fmus, cosim):
    plant, controller = system_fmus
    result = cosim.run(cosim.RunConfig(plant=plant, controller=controller, cycle="ftp75",
                                       stop_time=300.0, start_values={"controller.strategy": 4}))
    s = result.summary
    assert s["strategy_code"] == 4
    assert s["speed_rms_error_kmh"] < 1.0
    assert 0.45 < s["soc_min"] and s["soc_max"] < 0.65, s
    modes = s["controller_mode_time_s"]
    # The policy drives electrically at low power and runs the engine (charging) at higher power.
    assert modes["motor_only"] > 30.0 and modes["charging"] + modes["engine_only"] > 10.0, modes
    # No start/stop chatter: far fewer engine starts than seconds of driving.
    assert s["engine_starts"] < 40, s["engine_starts"]
    assert abs(s["energy_balance_error_pct"]) < 1.0
