"""Determinism and FMU-state save/restore of both FMUs, standalone, through fmpy's FMU2Slave.

Each FMU runs 60 s at 10 ms with a fixed input pattern (the plant on FTP-75 with tsr switching
between 0.0, 1.0 and 1.4 every 5 s; the controller, concurrent strategy, on synthetic signals).
Every output (Real, Integer, Boolean) is recorded bit for bit after every step, and:

- two runs in one process, and a run in another process, give identical records;
- fmi2GetFMUstate at t = 30 s, on to 60 s, fmi2SetFMUstate back, on to 60 s again: the second
  continuation equals the first and the uninterrupted run;
- the same through fmi2SerializeFMUstate / fmi2DeSerializeFMUstate into a fresh instance (never
  initialized), in this process and in another one;
- the same for a state saved off the 1-s grid of the controller's energy-management task
  (t = 30.37 s), so that a timer the state did not capture would show.

`python tests/test_determinism.py DIR KEY [STATE_FILE]` runs one record in a fresh process and
prints its digest (used by the tests for the cross-process comparisons).
"""
from __future__ import annotations

import hashlib
import math
import pathlib
import struct
import subprocess
import sys

H = 0.01  # communication step, s
T_END = 60.0
K_END = round(T_END / H)
IDENTIFIERS = {"plant": "HevPlant", "controller": "HevController"}
TSR_PATTERN = (0.0, 1.0, 1.4)


def plant_inputs(t: float) -> dict[str, float]:
    return {"tsr": TSR_PATTERN[int(t // 5.0) % 3]}


def controller_inputs(t: float) -> dict[str, float]:
    v = 15.0 + 10.0 * math.sin(2 * math.pi * t / 20.0)
    slip_f = 0.02 + 0.05 * max(0.0, math.sin(2 * math.pi * t / 3.0))
    slip_r = 0.02 + 0.08 * max(0.0, math.sin(2 * math.pi * t / 4.0 + 1.0))
    return {
        "torque_demand": 400.0 * math.sin(2 * math.pi * t / 7.0),
        "soc": 0.55 + 0.1 * math.sin(2 * math.pi * t / 30.0),
        "vehicle_speed": v,
        "wheel_speed_front": v / 0.3 * (1.0 + slip_f),
        "wheel_speed_rear": v / 0.3 * (1.0 + slip_r),
        "slip_front": slip_f,
        "slip_rear": slip_r,
    }


INPUTS = {"plant": plant_inputs, "controller": controller_inputs}
PARAMETERS = {"plant": {}, "controller": {"strategy": 3}}


class Sim:
    """One FMU2Slave instance with the outputs recorded as bytes after each step."""

    def __init__(self, directory, key, initialize=True, parameters=None):
        """`parameters` (name -> int or float; default PARAMETERS[key]) are set before
        initialization."""
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.key = key
        md = read_model_description(str(directory))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        self.out = {t: [v.valueReference for v in outputs if v.type == t]
                    for t in ("Real", "Integer", "Boolean")}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(directory),
                             modelIdentifier=IDENTIFIERS[key], instanceName=f"det-{key}")
        self.fmu.instantiate()
        if initialize:
            self.fmu.setupExperiment(startTime=0.0)
            for name, value in (PARAMETERS[key] if parameters is None else parameters).items():
                if isinstance(value, int):
                    self.fmu.setInteger([self.vr[name]], [value])
                else:
                    self.fmu.setReal([self.vr[name]], [value])
            self._set_inputs(0.0)
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()

    def _set_inputs(self, t):
        values = INPUTS[self.key](t)
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def record(self) -> bytes:
        reals = self.fmu.getReal(self.out["Real"])
        ints = self.fmu.getInteger(self.out["Integer"])
        bools = self.fmu.getBoolean(self.out["Boolean"])
        return (struct.pack(f"<{len(reals)}d", *reals) + struct.pack(f"<{len(ints)}i", *ints)
                + struct.pack(f"<{len(bools)}i", *bools))

    def run(self, k0: int, k1: int) -> list[bytes]:
        """Steps k0 -> k1 (times k * H, never accumulated), recording after each step."""
        records = []
        for k in range(k0, k1):
            t = k * H
            self._set_inputs(t)
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=(k + 1) * H - t)
            records.append(self.record())
        return records

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def digest(records: list[bytes]) -> str:
    h = hashlib.sha256()
    for r in records:
        h.update(r)
    return h.hexdigest()


def first_difference(a: list[bytes], b: list[bytes]) -> str:
    for k, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return f"record {k} differs"
    return "lengths differ" if len(a) != len(b) else "identical"


def _subprocess_digest(directory, key, state_file=None, k0=0) -> str:
    cmd = [sys.executable, __file__, str(directory), key, str(k0)]
    if state_file is not None:
        cmd.append(str(state_file))
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=300)
    return out.stdout.strip().splitlines()[-1]


# --- tests ---------------------------------------------------------------------------------------

try:
    import pytest
except ImportError:
    pytest = None

if pytest is not None:
    @pytest.fixture(scope="module", params=["plant", "controller"])
    def reference(request, fmu_dirs):
        """The uninterrupted 60-s run of one FMU: (key, directory, records)."""
        key = request.param
        sim = Sim(fmu_dirs[key], key)
        records = sim.run(0, K_END)
        sim.free()
        return key, fmu_dirs[key], records

    def test_the_run_is_not_trivial(reference):
        key, _, records = reference
        assert len(records) == K_END
        assert len(set(records)) > K_END // 2, "the outputs hardly change: the test shows nothing"

    def test_a_second_run_is_bit_identical(reference):
        key, directory, records = reference
        sim = Sim(directory, key)
        again = sim.run(0, K_END)
        sim.free()
        assert again == records, first_difference(again, records)

    def test_a_run_in_another_process_is_bit_identical(reference):
        key, directory, records = reference
        assert _subprocess_digest(directory, key) == digest(records)

    @pytest.mark.parametrize("t_save", [30.0, 30.37])
    def test_get_set_fmu_state_continues_bit_identically(reference, t_save):
        key, directory, records = reference
        k_save = round(t_save / H)
        sim = Sim(directory, key)
        assert sim.run(0, k_save) == records[:k_save]
        state = sim.fmu.getFMUstate()
        first = sim.run(k_save, K_END)
        sim.fmu.setFMUstate(state)
        second = sim.run(k_save, K_END)
        sim.fmu.freeFMUstate(state)
        sim.free()
        assert first == records[k_save:], first_difference(first, records[k_save:])
        assert second == records[k_save:], first_difference(second, records[k_save:])

    @pytest.mark.parametrize("t_save", [30.0, 30.37])
    def test_a_serialized_state_continues_bit_identically_in_a_fresh_instance(reference, t_save,
                                                                               tmp_path):
        key, directory, records = reference
        k_save = round(t_save / H)
        sim = Sim(directory, key)
        sim.run(0, k_save)
        state = sim.fmu.getFMUstate()
        blob = sim.fmu.serializeFMUstate(state)
        sim.fmu.freeFMUstate(state)
        sim.free()

        fresh = Sim(directory, key, initialize=False)
        restored = fresh.fmu.deSerializeFMUstate(blob)
        fresh.fmu.setFMUstate(restored)
        fresh.fmu.freeFMUstate(restored)
        continued = fresh.run(k_save, K_END)
        state = fresh.fmu.getFMUstate()
        final_blob = fresh.fmu.serializeFMUstate(state)
        fresh.fmu.freeFMUstate(state)
        fresh.free()
        assert continued == records[k_save:], first_difference(continued, records[k_save:])

        # Another process, restoring the same bytes, continues identically too.
        state_file = tmp_path / "state.bin"
        state_file.write_bytes(blob)
        assert _subprocess_digest(directory, key, state_file, k_save) == digest(records[k_save:])

        # The state at the end does not depend on the route (serialization is canonical).
        sim = Sim(directory, key)
        sim.run(0, K_END)
        state = sim.fmu.getFMUstate()
        assert sim.fmu.serializeFMUstate(state) == final_blob
        sim.fmu.freeFMUstate(state)
        sim.free()


if __name__ == "__main__":
    directory, key, k0 = sys.argv[1], sys.argv[2], int(sys.argv[3])
    if len(sys.argv) > 4:
        s = Sim(directory, key, initialize=False)
        st = s.fmu.deSerializeFMUstate(pathlib.Path(sys.argv[4]).read_bytes())
        s.fmu.setFMUstate(st)
        s.fmu.freeFMUstate(st)
    else:
        s = Sim(directory, key)
    print(digest(s.run(k0, K_END)))
    s.free()
