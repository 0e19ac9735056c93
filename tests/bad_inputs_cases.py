"""The cases of the bad-input matrix (tests/test_bad_inputs.py runs them): every FMI 2.0 function
called with a NULL instance, with a freed instance, in every state the Co-Simulation state
machine can be in, with unknown value references, oversized arrays, values that are not numbers
or absurd, wrong times and steps, broken instantiation arguments, broken resource files and
broken FMU states.

Each case has an id (`<fmu>.<category>.<name>`), an expected outcome and, for errors, a pattern
the logged message must match; CASES holds them in registration order, the order of
docs/reliability-cases.md. The state-machine cases are generated from a transcription of the
Co-Simulation table of FMI 2.0 section 4.2.4 (below), the value cases from the model descriptions
in modelDescription/. Importing this module only registers the cases: the FMUs are loaded when a
case runs (in the runner's child processes).

What is tested for freed handles: the glue guarantees (docs/fmi2-glue.md section 4) that a freed
instance or FMU-state handle is recognised as long as its memory has not been reused; it clears
the handle's tag when freeing. A dangling pointer can only be read safely while the memory is
still mapped, so the children run with glibc's trim threshold raised (freed heap memory is never
returned to the system) and call with the dangling handle right after freeing it, before any new
instance could take its place. Reusing a handle after its memory went to a new instance of the
same FMU cannot be detected (as for any C library) and is not tested.
"""
from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import json
import math
import os
import pathlib
import re
import shutil
import struct
from ctypes import POINTER, Structure, byref, c_double, c_size_t
from typing import Callable

from fmi2_ctypes import (DISCARD, DO_STEP_STATUS, ERROR, FATAL, INSTANCE_FUNCTIONS,
                         LAST_SUCCESSFUL_TIME, OK, PENDING_STATUS, STATUS_NAMES, TERMINATED_KIND,
                         WARNING, fmi2Boolean, fmi2Byte, fmi2CallbackFunctions, fmi2CallbackLogger,
                         fmi2FMUstate, fmi2Integer, fmi2Real, fmi2Status, fmi2String,
                         fmi2ValueReference, load_library)

ROOT = pathlib.Path(__file__).resolve().parent.parent

# =================================================================================================
# The Co-Simulation state machine of FMI 2.0 section 4.2.4, transcribed from the standard's table
# (columns: the states below; "x" = the function may be called in that state).
# =================================================================================================

STATES = ["instantiated", "initializationMode", "stepComplete", "stepInProgress", "stepFailed",
          "stepCanceled", "terminated", "error", "fatal"]
_TABLE = """
fmi2SetDebugLogging          x x x x x x x x .
fmi2FreeInstance             x x x . x x x x .
fmi2SetupExperiment          x . . . . . . . .
fmi2EnterInitializationMode  x . . . . . . . .
fmi2ExitInitializationMode   . x . . . . . . .
fmi2Terminate                . . x . x . . . .
fmi2Reset                    x x x . x x x x .
fmi2GetReal                  . x x . x x x x .
fmi2GetInteger               . x x . x x x x .
fmi2GetBoolean               . x x . x x x x .
fmi2GetString                . x x . x x x x .
fmi2SetReal                  x x x . . . . . .
fmi2SetInteger               x x x . . . . . .
fmi2SetBoolean               x x x . . . . . .
fmi2SetString                x x x . . . . . .
fmi2GetFMUstate              x x x . x x x x .
fmi2SetFMUstate              x x x . x x x x .
fmi2FreeFMUstate             x x x . x x x x .
fmi2SerializedFMUstateSize   x x x . x x x x .
fmi2SerializeFMUstate        x x x . x x x x .
fmi2DeSerializeFMUstate      x x x . x x x x .
fmi2GetDirectionalDerivative . x x . x x x x .
fmi2SetRealInputDerivatives  x x x . . . . . .
fmi2GetRealOutputDerivatives . . x . x x x x .
fmi2DoStep                   . . x . . . . . .
fmi2CancelStep               . . . x . . . . .
fmi2GetStatus                . . x x x . x . .
fmi2GetRealStatus            . . x x x . x . .
fmi2GetIntegerStatus         . . x x x . x . .
fmi2GetBooleanStatus         . . x x x . x . .
fmi2GetStringStatus          . . x x x . x . .
"""
ALLOWED: dict[str, set[str]] = {}
for _row in _TABLE.strip().splitlines():
    _name, *_marks = _row.split()
    ALLOWED[_name] = {s for s, m in zip(STATES, _marks) if m == "x"}
assert sorted(ALLOWED) == sorted(INSTANCE_FUNCTIONS)

#: The states an instance can be brought into from outside: steps are synchronous (no
#: stepInProgress, hence no stepCanceled), and fatal needs a model panic.
REACHABLE = ["instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated",
             "error"]
#: Index of each state in the serialized FMU state (docs/fmi2-glue.md section 8: the payload is
#: the postcard encoding of Snapshot { glue: GlueState { phase, .. }, model }, so its first byte
#: is the phase's variant index, in the order of the standard's columns).
PHASE_INDEX = {s: i for i, s in enumerate(STATES)}
STATE_HEADER = 64
#: The format version both FMUs write and accept (fmi2_export::STATE_FORMAT_VERSION).
STATE_FORMAT_VERSION = 2


# =================================================================================================
# Model descriptions (the committed ones, which scripts/build-fmus requires the FMUs to carry).
# =================================================================================================

@dataclasses.dataclass(frozen=True)
class Var:
    name: str
    type: str  # Real, Integer, Boolean, String
    vr: int
    causality: str
    variability: str
    initial: str | None
    start: object
    min: float | None
    max: float | None


FMU_KEYS = {"plant": "HevPlant", "controller": "HevController"}


def _effective_initial(causality, variability, initial):
    if initial:
        return initial
    # FMI 2.0 section 2.2.7, the default of `initial` per causality and variability.
    if causality in ("parameter",):
        return "exact"
    if causality == "calculatedParameter":
        return "calculated"
    if causality in ("output", "local"):
        return "exact" if variability == "constant" else "calculated"
    return None


def read_variables(identifier: str) -> tuple[str, list[Var]]:
    """GUID and variables of modelDescription/<identifier>.xml."""
    import xml.etree.ElementTree as ET

    root = ET.parse(ROOT / "modelDescription" / f"{identifier}.xml").getroot()
    out = []
    for sv in root.iter("ScalarVariable"):
        kind = next(iter(sv))
        typ = kind.tag
        start = kind.get("start")
        if start is not None:
            start = {"Real": float, "Integer": int, "Boolean": lambda s: s == "true",
                     "String": str}[typ](start)
        num = (lambda k: float(kind.get(k)) if kind.get(k) is not None else None)
        causality = sv.get("causality", "local")
        variability = sv.get("variability", "continuous" if typ == "Real" else "discrete")
        out.append(Var(sv.get("name"), typ, int(sv.get("valueReference")), causality, variability,
                       _effective_initial(causality, variability, sv.get("initial")), start,
                       num("min"), num("max")))
    return root.get("guid"), out


MODELS = {key: read_variables(ident) for key, ident in FMU_KEYS.items()}


# =================================================================================================
# Instances, logging, outcomes.
# =================================================================================================

class Recorder:
    """Receives the log lines of the instances made with its callback tables and files each under
    the componentEnvironment the instance was created with. The logger is the process's one
    (scripts/hevtools/fmi_logger.py): fmpy's proxy forwards every message to a single callback.
    It is imported at the first table, in the process that runs the cases: under pytest
    (pythonpath = scripts) or in a child of test_bad_inputs.py (scripts/ on its PYTHONPATH), so
    that `python tests/test_bad_inputs.py` itself needs no path to it."""

    def __init__(self):
        self.lines: list[tuple[int | None, int, str, str]] = []
        self.callback = None

    def callbacks(self, logger=True) -> fmi2CallbackFunctions:
        from fmpy.logging import addLoggerProxy

        from hevtools import fmi_logger

        if self.callback is None:
            self.callback = ctypes.cast(fmi_logger.LOGGER, fmi2CallbackLogger)
        cb = fmi2CallbackFunctions()
        env = fmi_logger.add_sink(
            lambda _instance, status, category, message: self.lines.append(
                (env, status, category, message)))
        cb.componentEnvironment = env
        if logger:
            cb.logger = self.callback
            addLoggerProxy(byref(cb))
        return cb


LOG = Recorder()


#: Passed for a string argument of fmi2Instantiate: a NULL pointer.
NULL = object()


class Fmu:
    """One extracted FMU: its binary (prototypes declared), GUID and variables."""

    def __init__(self, key: str, directory: pathlib.Path):
        self.key = key
        self.identifier = FMU_KEYS[key]
        self.directory = pathlib.Path(directory)
        self.lib = load_library(self.directory / "binaries" / "linux64" / f"{self.identifier}.so")
        self.guid, self.vars = MODELS[key]
        self.by_name = {v.name: v for v in self.vars}
        self.resources_uri = (self.directory / "resources").as_uri()

    def var(self, name) -> Var:
        return self.by_name[name]

    def instantiate(self, name=b"case", fmu_type=1, guid=None, resources=None, logger=True,
                    callbacks="default", visible=0, logging_on=1, quiet_calls=True):
        """An Inst (handle may be None) and the lines logged by fmi2Instantiate."""
        cb = LOG.callbacks(logger) if callbacks == "default" else callbacks
        guid = self.guid.encode() if guid is None else None if guid is NULL else guid
        resources = (self.resources_uri.encode() if resources is None else
                     None if resources is NULL else resources)
        if isinstance(resources, str):
            resources = resources.encode()
        mark = len(LOG.lines)
        handle = self.lib.fmi2Instantiate(name, fmu_type, guid, resources,
                                          byref(cb) if cb is not None else None, visible,
                                          logging_on)
        inst = Inst(self, handle, cb)
        inst.last_lines = LOG.lines[mark:]
        if handle and quiet_calls and logging_on:
            # Debug logging on, but without the per-call trace.
            names = [b"logEvents", b"logStatusWarning", b"logStatusDiscard", b"logStatusError",
                     b"logStatusFatal"]
            arr = (fmi2String * len(names))(*names)
            assert self.lib.fmi2SetDebugLogging(handle, 1, len(names), arr) == OK
        return inst


class Inst:
    """One instance handle with the calls the cases need."""

    def __init__(self, fmu: Fmu, handle, cb):
        self.fmu = fmu
        self.lib = fmu.lib
        self.handle = handle
        self.cb = cb  # kept alive as long as the instance
        self.time = 0.0
        self.last_lines: list = []
        self.last_status = None

    @property
    def env(self):
        return self.cb.componentEnvironment if self.cb is not None else None

    def call(self, name, *args):
        """Calls fmi2<name>(handle, *args); remembers the status and the lines it logged."""
        mark = len(LOG.lines)
        status = getattr(self.lib, name)(self.handle, *args)
        self.last_lines = LOG.lines[mark:]
        self.last_status = status
        return status

    def messages(self, status=None):
        return [m for _, s, _, m in self.last_lines if status is None or s == status]

    # -- life cycle
    def setup(self, start=0.0, stop=None, tolerance=None):
        return self.call("fmi2SetupExperiment", tolerance is not None, tolerance or 0.0, start,
                         stop is not None, stop or 0.0)

    def enter(self):
        return self.call("fmi2EnterInitializationMode")

    def exit(self):
        return self.call("fmi2ExitInitializationMode")

    def initialize(self, start=0.0):
        assert self.setup(start) == OK, self.last_lines
        assert self.enter() == OK, self.last_lines
        status = self.exit()
        self.time = start
        return status

    def step(self, h, t=None):
        t = self.time if t is None else t
        status = self.call("fmi2DoStep", t, h, 1)
        if status in (OK, WARNING):
            self.time = t + h
        elif status == DISCARD:
            value = c_double()
            mark = self.last_lines
            if self.lib.fmi2GetRealStatus(self.handle, LAST_SUCCESSFUL_TIME, byref(value)) == OK:
                self.time = value.value
            self.last_lines = mark
            self.last_status = status
        return status

    def free(self):
        if self.handle:
            self.lib.fmi2FreeInstance(self.handle)
            self.handle = None

    # -- values
    def set_value(self, var: Var, value):
        vr = (fmi2ValueReference * 1)(var.vr)
        if var.type == "Real":
            arr = (fmi2Real * 1)(value)
        elif var.type == "Integer":
            arr = (fmi2Integer * 1)(value)
        elif var.type == "Boolean":
            arr = (fmi2Boolean * 1)(1 if value else 0)
        else:
            arr = (fmi2String * 1)(value.encode() if isinstance(value, str) else value)
        return self.call(f"fmi2Set{var.type}", vr, 1, arr)

    def set(self, name, value):
        return self.set_value(self.fmu.var(name), value)

    def get_values(self, typ, vrs):
        n = len(vrs)
        vr = (fmi2ValueReference * max(n, 1))(*vrs)
        ctype = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean,
                 "String": fmi2String}[typ]
        out = (ctype * max(n, 1))()
        status = self.call(f"fmi2Get{typ}", vr, n, out)
        values = list(out)[:n]
        if typ == "String":
            values = [v.decode() if v is not None else None for v in values]
        return status, values

    def get(self, name):
        var = self.fmu.var(name)
        status, values = self.get_values(var.type, [var.vr])
        assert status == OK, f"get {name}: {STATUS_NAMES[status]} {self.last_lines}"
        return values[0]

    def outputs(self):
        """Every Real output (status, {name: value})."""
        names = [v for v in self.fmu.vars if v.type == "Real" and v.causality == "output"]
        status, values = self.get_values("Real", [v.vr for v in names])
        return status, dict(zip([v.name for v in names], values))

    # -- FMU state
    def get_state(self):
        state = fmi2FMUstate()
        assert self.call("fmi2GetFMUstate", byref(state)) == OK, self.last_lines
        return state

    def free_state(self, state):
        return self.call("fmi2FreeFMUstate", byref(state))

    def serialize(self, state=None):
        own = state is None
        if own:
            state = self.get_state()
        size = c_size_t()
        assert self.call("fmi2SerializedFMUstateSize", state, byref(size)) == OK, self.last_lines
        buf = (fmi2Byte * size.value)()
        assert self.call("fmi2SerializeFMUstate", state, buf, size.value) == OK, self.last_lines
        if own:
            self.free_state(state)
        return bytes(buf)

    def deserialize(self, blob: bytes):
        """(status, state handle) of fmi2DeSerializeFMUstate."""
        state = fmi2FMUstate()
        buf = (fmi2Byte * max(len(blob), 1)).from_buffer_copy(blob or b"\0")
        status = self.call("fmi2DeSerializeFMUstate", buf, len(blob), byref(state))
        return status, state

    def restore_blob(self, blob: bytes):
        status, state = self.deserialize(blob)
        if status != OK:
            return status
        status = self.call("fmi2SetFMUstate", state)
        lines = self.last_lines
        self.free_state(state)
        self.last_lines = lines
        return status

    def phase(self) -> str:
        """The state-machine state, read from a serialized FMU state (see PHASE_INDEX)."""
        saved = (self.last_lines, self.last_status)
        try:
            state = fmi2FMUstate()
            if self.lib.fmi2GetFMUstate(self.handle, byref(state)) != OK:
                return "unknown (fmi2GetFMUstate refused)"
            size = c_size_t()
            self.lib.fmi2SerializedFMUstateSize(self.handle, state, byref(size))
            buf = (fmi2Byte * size.value)()
            status = self.lib.fmi2SerializeFMUstate(self.handle, state, buf, size.value)
            self.lib.fmi2FreeFMUstate(self.handle, byref(state))
            if status != OK:
                return "unknown (fmi2SerializeFMUstate refused)"
            return STATES[bytes(buf)[STATE_HEADER]]
        finally:
            self.last_lines, self.last_status = saved


def make_blob(guid: str, payload: bytes, version=STATE_FORMAT_VERSION, magic=b"FMI2RSST",
              length=None, checksum=None) -> bytes:
    """A serialized FMU state in the format of docs/fmi2-glue.md section 8."""
    length = len(payload) if length is None else length
    checksum = hashlib.sha256(payload).digest()[:8] if checksum is None else checksum
    return (magic + struct.pack("<I", version) + guid.encode() + struct.pack("<Q", length)
            + checksum + payload)


def with_payload(blob: bytes, payload: bytes) -> bytes:
    """`blob` with another payload and a consistent header."""
    return make_blob(blob[12:48].decode(), payload)


@dataclasses.dataclass
class Outcome:
    """What a case observed: `status` is compared with the case's expectation; `messages` are the
    lines the case's decisive calls logged (the pattern must match one of them)."""
    status: str
    messages: list[str] = dataclasses.field(default_factory=list)
    checks: int = 1


def status_outcome(inst_or_status, messages=None, checks=1) -> Outcome:
    if isinstance(inst_or_status, Inst):
        return Outcome(STATUS_NAMES[inst_or_status.last_status], inst_or_status.messages(), checks)
    return Outcome(STATUS_NAMES[inst_or_status], list(messages or []), checks)


class Context:
    """What a case gets: the extracted FMUs of its child process and a scratch directory."""

    def __init__(self, dirs: dict[str, str], scratch: pathlib.Path):
        self.dirs = {k: pathlib.Path(v) for k, v in dirs.items()}
        self.scratch = scratch
        self._fmus: dict[str, Fmu] = {}
        self._counter = 0

    def fmu(self, key) -> Fmu:
        if key not in self._fmus:
            self._fmus[key] = Fmu(key, self.dirs[key])
        return self._fmus[key]

    def path(self, name) -> pathlib.Path:
        self._counter += 1
        d = self.scratch / f"{self._counter:04d}"
        d.mkdir(parents=True, exist_ok=True)
        return d / name

    def copy_fmu(self, key) -> pathlib.Path:
        """A modified copy of the extracted FMU can be made here."""
        self._counter += 1
        target = self.scratch / f"{self._counter:04d}-{key}"
        shutil.copytree(self.dirs[key], target)
        return target


# =================================================================================================
# The case registry.
# =================================================================================================

NO_LOG = "(nothing logged)"


@dataclasses.dataclass
class Case:
    id: str
    category: str
    expect: str
    pattern: str | None  # a regex one logged message must match, NO_LOG, or None (not checked)
    run: Callable[[Context], Outcome]
    timeout: float = 60.0
    defect: str | None = None  # a known defect: the test is xfail(strict) with this reason

    @property
    def fmu(self):
        return self.id.split(".")[0]


CASES: dict[str, Case] = {}
CATEGORIES = {
    "null": "NULL instance handle, every function",
    "freed": "freed instance handle, every function",
    "foreign": "handles of the other FMU or pointing to foreign memory",
    "sequence": "every function in every reachable state (FMI 2.0 CS state machine)",
    "vr": "unknown value references, wrong types, oversized and NULL arrays",
    "permission": "setting each variable in instantiated, initializationMode and stepComplete",
    "real": "NaN, +-inf, 1e300, -1e300, 1e-300 on every Real input and parameter",
    "time": "steps, communication points, setup experiment",
    "instantiate": "fmi2Instantiate arguments and resource locations",
    "files": "drive cycles, vehicle files and table files",
    "state": "FMU-state handles and serialized states",
    "misc": "logging, strings, status queries, unsupported functions, reset",
    "leak": "repeated error paths keep the memory bounded",
}


def case(id, category, expect, pattern=None, timeout=60.0, defect=None):
    def register(fn):
        assert id not in CASES, id
        assert category in CATEGORIES, category
        CASES[id] = Case(id, category, expect, pattern, fn, timeout, defect)
        return fn
    return register


# =================================================================================================
# Bringing an instance into a state, and a call of every function with valid arguments.
# =================================================================================================

def short_cycle(ctx: Context, seconds=1.0) -> str:
    path = ctx.path("short.csv")
    path.write_text(f"time_s,speed_mps\n0,0\n{seconds},0\n")
    return str(path)


def reach(ctx: Context, key: str, state: str) -> Inst:
    """A new instance brought into `state` through the functions an importer would call
    (stepFailed, which no call leads to since the plant steps on past the end of its cycle, from
    the serialized stepComplete state with the phase changed)."""
    inst = ctx.fmu(key).instantiate()
    assert inst.handle, inst.last_lines
    if key == "plant":
        # A 1-s cycle: small serialized states, and its end one step away.
        assert inst.set("cycle", short_cycle(ctx)) == OK
    if state == "instantiated":
        return inst
    if state == "error":
        if key == "plant":
            assert inst.set("cycle", str(ctx.scratch / "no-such-cycle.csv")) == OK
        else:
            assert inst.set("tables_file", str(ctx.scratch / "no-such-tables.json")) == OK
        assert inst.setup() == OK and inst.enter() == OK
        assert inst.exit() == ERROR, inst.last_lines
        return inst
    assert inst.setup() == OK and inst.enter() == OK, inst.last_lines
    if state == "initializationMode":
        return inst
    assert inst.exit() == OK, inst.last_lines
    if state == "stepComplete":
        return inst
    if state == "terminated":
        assert inst.call("fmi2Terminate") == OK
        return inst
    if state == "stepFailed":
        blob = inst.serialize()
        payload = bytearray(blob[STATE_HEADER:])
        payload[0] = PHASE_INDEX["stepFailed"]
        assert inst.restore_blob(with_payload(blob, bytes(payload))) == OK, inst.last_lines
        return inst
    raise ValueError(state)


def call_case(key, category, label, pattern, with_state=False):
    """An Error case `key.category.label`: the decorated call on an instance at stepComplete
    (given a state of it, freed after, if `with_state`), and the status and log of that call."""
    def register(call):
        @case(f"{key}.{category}.{label}", category, "Error", pattern)
        def run(ctx):
            inst = reach(ctx, key, "stepComplete")
            state = inst.get_state() if with_state else None
            call(inst, state)
            out = status_outcome(inst)
            if with_state:
                inst.free_state(state)
            return out
        return call
    return register


class Invoker:
    """Calls any instance function with valid arguments (buffers, a state handle of the same
    instance), on `handle` (which may be NULL or dangling: then nothing but the handle is used)."""

    def __init__(self, inst: Inst | None):
        self.inst = inst
        self.vr = (fmi2ValueReference * 4)(0, 0, 0, 0)
        self.reals = (fmi2Real * 4)()
        self.ints = (fmi2Integer * 4)()
        self.bools = (fmi2Boolean * 4)()
        self.strings = (fmi2String * 4)(b"", b"", b"", b"")
        self.status = fmi2Status()
        self.real = fmi2Real()
        self.int = fmi2Integer()
        self.bool = fmi2Boolean()
        self.string = fmi2String()
        self.size = c_size_t()
        self.state = fmi2FMUstate()
        self.blob = b""
        self.blob_buf = (fmi2Byte * 1)()
        if inst is not None and inst.handle:
            saved = inst.last_lines
            self.state = inst.get_state()
            self.blob = inst.serialize(self.state)
            self.blob_buf = (fmi2Byte * len(self.blob)).from_buffer_copy(self.blob)
            inst.last_lines = saved

    def cleanup(self):
        if self.inst is not None and self.inst.handle and self.state:
            self.inst.lib.fmi2FreeFMUstate(self.inst.handle, byref(self.state))

    def args(self, name, time_now=0.0):
        """The arguments after the instance handle."""
        new_state = fmi2FMUstate()
        self._new_state = new_state
        return {
            "fmi2SetDebugLogging": (1, 0, None),
            "fmi2FreeInstance": (),
            "fmi2SetupExperiment": (0, 0.0, 0.0, 0, 0.0),
            "fmi2EnterInitializationMode": (),
            "fmi2ExitInitializationMode": (),
            "fmi2Terminate": (),
            "fmi2Reset": (),
            "fmi2GetReal": (self.vr, 0, self.reals),
            "fmi2GetInteger": (self.vr, 0, self.ints),
            "fmi2GetBoolean": (self.vr, 0, self.bools),
            "fmi2GetString": (self.vr, 0, self.strings),
            "fmi2SetReal": (self.vr, 0, self.reals),
            "fmi2SetInteger": (self.vr, 0, self.ints),
            "fmi2SetBoolean": (self.vr, 0, self.bools),
            "fmi2SetString": (self.vr, 0, self.strings),
            "fmi2GetFMUstate": (byref(new_state),),
            "fmi2SetFMUstate": (self.state,),
            "fmi2FreeFMUstate": (byref(new_state),),
            "fmi2SerializedFMUstateSize": (self.state, byref(self.size)),
            "fmi2SerializeFMUstate": (self.state, self.blob_buf, len(self.blob)),
            "fmi2DeSerializeFMUstate": (self.blob_buf, len(self.blob), byref(new_state)),
            "fmi2GetDirectionalDerivative": (self.vr, 0, self.vr, 0, self.reals, self.reals),
            "fmi2SetRealInputDerivatives": (self.vr, 0, self.ints, self.reals),
            "fmi2GetRealOutputDerivatives": (self.vr, 0, self.ints, self.reals),
            "fmi2DoStep": (time_now, 0.01, 1),
            "fmi2CancelStep": (),
            "fmi2GetStatus": (DO_STEP_STATUS, byref(self.status)),
            "fmi2GetRealStatus": (LAST_SUCCESSFUL_TIME, byref(self.real)),
            "fmi2GetIntegerStatus": (LAST_SUCCESSFUL_TIME, byref(self.int)),
            "fmi2GetBooleanStatus": (TERMINATED_KIND, byref(self.bool)),
            "fmi2GetStringStatus": (PENDING_STATUS, byref(self.string)),
        }[name]

    def free_new_state(self):
        if self.inst is not None and self.inst.handle and self._new_state:
            self.inst.lib.fmi2FreeFMUstate(self.inst.handle, byref(self._new_state))


# =================================================================================================
# Cases: NULL, freed and foreign handles.
# =================================================================================================

def _call_on_handle(lib, name, handle, invoker: Invoker):
    mark = len(LOG.lines)
    result = getattr(lib, name)(handle, *invoker.args(name))
    lines = LOG.lines[mark:]
    if name == "fmi2FreeInstance":
        return "returned", lines
    return STATUS_NAMES[result], lines


def _no_log_outcome(status, lines):
    # NO_LOG: the handle is not an instance, so there is no logger to use; nothing may arrive.
    return Outcome(status, [m for _, _, _, m in lines] or [NO_LOG])


for _key in FMU_KEYS:
    for _name in INSTANCE_FUNCTIONS:
        _expect = "returned" if _name == "fmi2FreeInstance" else "Error"

        def _null(ctx, key=_key, name=_name):
            lib = ctx.fmu(key).lib
            return _no_log_outcome(*_call_on_handle(lib, name, None, Invoker(None)))

        case(f"{_key}.null.{_name}", "null", _expect, NO_LOG)(_null)

        def _freed(ctx, key=_key, name=_name):
            fmu = ctx.fmu(key)
            inst = fmu.instantiate()
            assert inst.handle
            handle = inst.handle
            inv = Invoker(inst)
            inv.cleanup()
            fmu.lib.fmi2FreeInstance(handle)
            return _no_log_outcome(*_call_on_handle(fmu.lib, name, handle, inv))

        case(f"{_key}.freed.{_name}", "freed", _expect, NO_LOG)(_freed)

        def _zeroed(ctx, key=_key, name=_name):
            # A handle to readable memory that is no instance (64 zero bytes, aligned).
            lib = ctx.fmu(key).lib
            fake = (ctypes.c_uint64 * 8)()
            return _no_log_outcome(*_call_on_handle(lib, name, ctypes.addressof(fake),
                                                    Invoker(None)))

        case(f"{_key}.foreign.zeroed-handle.{_name}", "foreign", _expect, NO_LOG)(_zeroed)


for _key in FMU_KEYS:
    @case(f"{_key}.freed.double-free-then-new-instance", "freed", "OK", None)
    def _double_free(ctx, key=_key):
        """Freeing twice is a no-op; a new instance afterwards works."""
        fmu = ctx.fmu(key)
        inst = fmu.instantiate()
        handle = inst.handle
        fmu.lib.fmi2FreeInstance(handle)
        fmu.lib.fmi2FreeInstance(handle)
        again = fmu.instantiate()
        assert again.handle
        status = again.initialize()
        again.free()
        return status_outcome(status)


for _name in INSTANCE_FUNCTIONS:
    _expect = "returned" if _name == "fmi2FreeInstance" else "Error"

    @case(f"both.foreign.controller-instance-to-plant.{_name}", "foreign", _expect, NO_LOG)
    def _cross(ctx, name=_name):
        plant, controller = ctx.fmu("plant"), ctx.fmu("controller")
        inst = controller.instantiate()
        assert inst.handle
        inv = Invoker(inst)
        result = _call_on_handle(plant.lib, name, inst.handle, inv)
        inv.cleanup()
        # The controller instance is untouched.
        assert inst.initialize() == OK and inst.step(0.01) == OK, inst.last_lines
        inst.free()
        return _no_log_outcome(*result)


@case("both.foreign.controller-state-to-plant", "foreign", "Error",
      r"fmi2SetFMUstate: FMUstate is NULL or not an FMU state of this FMU")
def _cross_state(ctx):
    plant, controller = ctx.fmu("plant").instantiate(), ctx.fmu("controller").instantiate()
    state = controller.get_state()
    plant.call("fmi2SetFMUstate", state)
    outcome = status_outcome(plant)
    controller.free_state(state)
    plant.free(), controller.free()
    return outcome


@case("both.foreign.controller-serialized-state-to-plant", "foreign", "Error",
      r"serialized state belongs to GUID [-0-9a-f]{36}, this FMU is [-0-9a-f]{36}")
def _cross_blob(ctx):
    plant, controller = ctx.fmu("plant").instantiate(), ctx.fmu("controller").instantiate()
    blob = controller.serialize()
    status, _ = plant.deserialize(blob)
    outcome = status_outcome(plant)
    plant.free(), controller.free()
    return outcome


@case("both.foreign.two-fmus-one-process", "foreign", "OK", None)
def _two_fmus(ctx):
    """Both FMUs alive in one process, stepped alternately, each unaffected by the other."""
    plant, controller = ctx.fmu("plant").instantiate(), ctx.fmu("controller").instantiate()
    assert plant.initialize() == OK and controller.initialize() == OK
    for _ in range(100):
        assert plant.step(0.01) == OK and controller.step(0.01) == OK
    assert plant.time == controller.time
    plant.free(), controller.free()
    return Outcome("OK", checks=200)


# =================================================================================================
# Cases: the state machine.
# =================================================================================================

def _sequence_token(ctx, key, name, state):
    """'illegal' if the call was refused as an illegal call sequence (fmi2Error, the standard's
    message, state unchanged); 'legal' if it was not refused for its state; else a description."""
    inst = reach(ctx, key, state)
    inv = Invoker(inst)
    time_now = inst.time
    mark = len(LOG.lines)
    result = getattr(inst.lib, name)(inst.handle, *inv.args(name, time_now))
    lines = LOG.lines[mark:]
    illegal_lines = [m for _, s, _, m in lines if "illegal call sequence" in m]
    if name == "fmi2FreeInstance":
        inst.handle = None
        return ("legal" if not illegal_lines else f"refused({illegal_lines[0]})"), illegal_lines
    expected = f"{name}: illegal call sequence: not allowed in state {state}"
    if illegal_lines:
        phase = inst.phase()
        ok = (result == ERROR and any(m.startswith(expected) for m in illegal_lines)
              and phase == state)
        token = "illegal" if ok else f"refused({STATUS_NAMES[result]}, now {phase})"
    elif result == FATAL:
        token = "fatal"
    else:
        token = "legal"
    inv.free_new_state()
    inv.cleanup()
    inst.free()
    return token, illegal_lines


for _key in FMU_KEYS:
    for _name in INSTANCE_FUNCTIONS:
        _expect = " ".join(f"{s}:{'legal' if s in ALLOWED[_name] else 'illegal'}"
                           for s in REACHABLE)

        def _sequence(ctx, key=_key, name=_name):
            tokens, messages = [], []
            for state in REACHABLE:
                token, lines = _sequence_token(ctx, key, name, state)
                tokens.append(f"{state}:{token}")
                messages += lines
            return Outcome(" ".join(tokens), messages or [NO_LOG], len(REACHABLE))

        _pattern = (rf"{_name}: illegal call sequence: not allowed in state \w+ \(allowed in: .*\)"
                    if set(REACHABLE) - ALLOWED[_name] else NO_LOG)
        case(f"{_key}.sequence.{_name}", "sequence", _expect, _pattern)(_sequence)


for _key in FMU_KEYS:
    @case(f"{_key}.sequence.recovery-after-illegal-calls", "sequence", "OK", None)
    def _recovery(ctx, key=_key):
        """A burst of illegal calls in each state leaves the instance usable: it still
        initializes, steps, terminates, resets and initializes again."""
        inst = ctx.fmu(key).instantiate()
        checks = 0
        for name in ("fmi2DoStep", "fmi2ExitInitializationMode", "fmi2Terminate"):
            assert inst.call(name, *Invoker(None).args(name)) == ERROR
            checks += 1
        assert inst.setup() == OK and inst.enter() == OK
        for name in ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2DoStep"):
            assert inst.call(name, *Invoker(None).args(name)) == ERROR
            checks += 1
        assert inst.exit() == OK
        for name in ("fmi2SetupExperiment", "fmi2EnterInitializationMode",
                     "fmi2ExitInitializationMode", "fmi2CancelStep"):
            assert inst.call(name, *Invoker(None).args(name)) == ERROR
            checks += 1
        assert inst.step(0.01) == OK
        assert inst.call("fmi2Terminate") == OK
        assert inst.call("fmi2DoStep", inst.time, 0.01, 1) == ERROR
        assert inst.call("fmi2Terminate") == ERROR
        assert inst.call("fmi2Reset") == OK and inst.phase() == "instantiated"
        status = inst.initialize()
        assert inst.step(0.01) == OK
        inst.free()
        return Outcome(STATUS_NAMES[status], checks=checks + 6)


# =================================================================================================
# Cases: value references and arrays.
# =================================================================================================

TYPES = ["Real", "Integer", "Boolean", "String"]


def _a_value(var: Var):
    if var.start is not None:
        return var.start
    return {"Real": 0.0, "Integer": 0, "Boolean": False, "String": "x"}[var.type]


def _vr_cases(key):
    fmu_vars = MODELS[key][1]
    by_type = {t: [v for v in fmu_vars if v.type == t] for t in TYPES}
    for typ in TYPES:
        vrs = {v.vr for v in by_type[typ]}
        unknown = 4_000_000_000
        other = sorted({v.vr for v in fmu_vars if v.type != typ} - vrs)

        @case(f"{key}.vr.get-unknown.{typ}", "vr", "Error",
              rf"fmi2Get{typ}: unknown {typ} value reference {unknown}")
        def _get_unknown(ctx, typ=typ):
            inst = reach(ctx, key, "stepComplete")
            inst.get_values(typ, [unknown])
            return status_outcome(inst)

        @case(f"{key}.vr.set-unknown.{typ}", "vr", "Error",
              rf"fmi2Set{typ}: unknown {typ} value reference {unknown}")
        def _set_unknown(ctx, typ=typ):
            inst = reach(ctx, key, "instantiated")
            inst.set_value(Var("?", typ, unknown, "input", "continuous", None, None, None, None),
                           {"Real": 1.0, "Integer": 1, "Boolean": True, "String": "x"}[typ])
            return status_outcome(inst)

        if other:
            wrong = other[0]

            @case(f"{key}.vr.get-wrong-type.{typ}", "vr", "Error",
                  rf"fmi2Get{typ}: unknown {typ} value reference {wrong} \(value reference "
                  rf"{wrong} is the \w+ variable '[^']+'.*: wrong type\)")
            def _wrong_type(ctx, typ=typ, wrong=wrong):
                inst = reach(ctx, key, "stepComplete")
                inst.get_values(typ, [wrong])
                return status_outcome(inst)

        if not by_type[typ]:
            continue

        @case(f"{key}.vr.get-1000-valid.{typ}", "vr", "OK", None)
        def _long_valid(ctx, typ=typ):
            """1000 entries, every declared variable of the type repeated: all answered, equal to
            single reads."""
            inst = reach(ctx, key, "stepComplete")
            assert inst.step(0.1) == OK
            names = by_type[typ]
            many = [names[i % len(names)] for i in range(1000)]
            status, values = inst.get_values(typ, [v.vr for v in many])
            single = {v.name: inst.get_values(typ, [v.vr])[1][0] for v in names}
            same = all(single[v.name] == x or (isinstance(x, float) and math.isnan(x)
                                               and math.isnan(single[v.name]))
                       for v, x in zip(many, values))
            assert same, "a long read differs from single reads"
            return Outcome(STATUS_NAMES[status], checks=1000)

        @case(f"{key}.vr.get-1000-mixed.{typ}", "vr", "Error",
              rf"fmi2Get{typ}: unknown {typ} value reference 77777")
        def _long_mixed(ctx, typ=typ):
            inst = reach(ctx, key, "stepComplete")
            names = by_type[typ]
            many = [names[i % len(names)].vr for i in range(1000)]
            many[700] = 77777
            inst.get_values(typ, many)
            return status_outcome(inst)

        settable = [v for v in by_type[typ] if v.causality in ("input", "parameter")
                    and v.initial != "calculated" and v.variability != "constant"]
        if settable:
            @case(f"{key}.vr.set-1000-mixed-sets-nothing.{typ}", "vr", "Error",
                  rf"fmi2Set{typ}: unknown {typ} value reference 77777")
            def _set_mixed(ctx, typ=typ, settable=settable):
                """999 valid entries and one unknown: refused as a whole, nothing set."""
                inst = ctx.fmu(key).instantiate()
                many = [settable[i % len(settable)] for i in range(1000)]
                vr = (fmi2ValueReference * 1000)(*[v.vr for v in many])
                vr[700] = 77777
                if typ == "Real":
                    # Values inside each range, different from the start.
                    vals = [(v.min if v.min is not None else 0.0) if v.start != v.min else
                            (v.max if v.max is not None else 1.0) for v in many]
                    arr = (fmi2Real * 1000)(*vals)
                elif typ == "Integer":
                    arr = (fmi2Integer * 1000)(*[1 if v.start != 1 else 2 for v in many])
                elif typ == "Boolean":
                    arr = (fmi2Boolean * 1000)(*[0 if v.start else 1 for v in many])
                else:
                    arr = (fmi2String * 1000)(*[b"other.csv"] * 1000)
                inst.call(f"fmi2Set{typ}", vr, 1000, arr)
                outcome = status_outcome(inst)
                assert inst.setup() == OK and inst.enter() == OK
                for v in settable:
                    got = inst.get(v.name)
                    assert got == v.start, f"{v.name} changed to {got} by a refused call"
                inst.free()
                outcome.checks = 1 + len(settable)
                return outcome

        @case(f"{key}.vr.set-1000-valid.{typ}", "vr", "OK" if settable else "Error",
              None if settable else rf"fmi2Set{typ}: variable '[^']+' .* cannot be set")
        def _set_valid(ctx, typ=typ, settable=settable):
            inst = reach(ctx, key, "instantiated")
            names = settable or by_type[typ]
            many = [names[i % len(names)] for i in range(1000)]
            vr = (fmi2ValueReference * 1000)(*[v.vr for v in many])
            ctype = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean,
                     "String": fmi2String}[typ]
            vals = [_a_value(v) for v in many]
            if typ == "String":
                vals = [s.encode() for s in vals]
            if typ == "Boolean":
                vals = [1 if b else 0 for b in vals]
            inst.call(f"fmi2Set{typ}", vr, 1000, (ctype * 1000)(*vals))
            return status_outcome(inst, checks=1000)

    for direction in ("Get", "Set"):
        @case(f"{key}.vr.{direction.lower()}-nvr0-null-arrays", "vr", "OK", None)
        def _nvr0(ctx, direction=direction):
            inst = reach(ctx, key, "stepComplete")
            statuses = {inst.call(f"fmi2{direction}{t}", None, 0, None) for t in TYPES}
            return Outcome("/".join(STATUS_NAMES[s] for s in sorted(statuses)), checks=4)

        @call_case(key, "vr", f"{direction.lower()}-null-vr-array",
                   rf"fmi2{direction}Real: argument vr\[\] is NULL or misaligned")
        def _null_vr(inst, _, direction=direction):
            inst.call(f"fmi2{direction}Real", None, 1, (fmi2Real * 1)())

        @call_case(key, "vr", f"{direction.lower()}-null-value-array",
                   rf"fmi2{direction}Real: argument value\[\] is NULL or misaligned")
        def _null_value(inst, _, direction=direction):
            inst.call(f"fmi2{direction}Real", (fmi2ValueReference * 1)(0), 1, None)

        @call_case(key, "vr", f"{direction.lower()}-misaligned-value-array",
                   rf"fmi2{direction}Real: argument value\[\] is NULL or misaligned")
        def _misaligned(inst, _, direction=direction):
            raw = (ctypes.c_uint8 * 32)()
            ptr = ctypes.cast(ctypes.addressof(raw) + (8 - ctypes.addressof(raw) % 8) + 1,
                              POINTER(fmi2Real))
            inst.call(f"fmi2{direction}Real", (fmi2ValueReference * 1)(0), 1, ptr)

        @call_case(key, "vr", f"{direction.lower()}-nvr-size-max",
                   rf"fmi2{direction}Real: argument vr\[\] is NULL or misaligned")
        def _nvr_max(inst, _, direction=direction):
            """nvr = SIZE_MAX: no buffer can hold it; refused before any element is read."""
            inst.call(f"fmi2{direction}Real", (fmi2ValueReference * 1)(0), 2 ** 64 - 1,
                      (fmi2Real * 1)())


for _key in FMU_KEYS:
    _vr_cases(_key)


# =================================================================================================
# Cases: set permissions (FMI 2.0 section 4.2.4, footnotes of the CS table).
# =================================================================================================

def may_set(var: Var, state: str) -> bool:
    """The standard's rule (inputs also before initialization: see docs/fmi2-glue.md 5)."""
    if var.variability == "constant" or var.causality == "independent":
        return False
    if state == "instantiated":
        return var.causality == "input" or var.initial in ("exact", "approx")
    if state == "initializationMode":
        return var.causality == "input" or var.initial == "exact"
    if state == "stepComplete":
        return var.causality == "input" or (var.causality == "parameter"
                                            and var.variability == "tunable")
    return False


PERMISSION_STATES = ["instantiated", "initializationMode", "stepComplete"]

for _key in FMU_KEYS:
    for _var in MODELS[_key][1]:
        _expect = " ".join(f"{s}:{'OK' if may_set(_var, s) else 'Error'}"
                           for s in PERMISSION_STATES)
        _pattern = (None if all(may_set(_var, s) for s in PERMISSION_STATES) else
                    rf"fmi2Set{_var.type}: variable '{re.escape(_var.name)}' \(causality=.*\) "
                    rf"(is (a constant|the independent variable) and can never be set|"
                    rf"cannot be set in state \w+: .*)")

        def _permission(ctx, key=_key, var=_var):
            tokens, messages = [], []
            for state in PERMISSION_STATES:
                inst = reach(ctx, key, state)
                before = None if state == "instantiated" else inst.get_values(var.type, [var.vr])[1]
                status = inst.set_value(var, _a_value(var))
                messages += inst.messages(ERROR)
                if status != OK and before is not None:
                    after = inst.get_values(var.type, [var.vr])[1]
                    same = (after == before or (var.type == "Real" and math.isnan(after[0])
                                                and math.isnan(before[0])))
                    assert same, f"{var.name}: refused set in {state} changed {before} to {after}"
                tokens.append(f"{state}:{STATUS_NAMES[status]}")
                inst.free()
            return Outcome(" ".join(tokens), messages, len(PERMISSION_STATES))

        case(f"{_key}.permission.{_var.name}", "permission", _expect, _pattern)(_permission)


# =================================================================================================
# Cases: NaN, infinities and absurd magnitudes on every Real input and parameter.
# =================================================================================================

ABSURD = [("nan", math.nan), ("+inf", math.inf), ("-inf", -math.inf), ("1e300", 1e300),
          ("-1e300", -1e300), ("1e-300", 1e-300)]

#: Values inside the declared range that the model refuses at fmi2ExitInitializationMode, with
#: the message (a regex) that must name the parameter: expected, not defects. A vehicle override
#: of 1e-300 is not 0 (0 keeps the vehicle file's value), so it replaces the field, whose own
#: bounds are narrower than the FMU parameter's range.
_VEHICLE_REFUSES = r"fmi2ExitInitializationMode: cannot initialize: parameter {name} = \S+ " \
                   r"is not a valid vehicle value: parameter [\w.]+: must be in \[.*\], is "
EXIT_REFUSES: dict[tuple[str, str, str], str] = {
    **{("plant", name, "1e-300"): _VEHICLE_REFUSES.format(name=name)
       for name in ("transfer_case_response_time", "coolant_temperature_init",
                    "battery_temperature_init", "ambient_temperature")},
}

#: Values inside the declared range that make the model fail later, where the right answer is
#: to refuse them when they are set (fmi2Error, value not stored, instance usable), as for values
#: outside the range: (fmu, variable, state, value label) -> the defect.
SET_SHOULD_REFUSE: dict[tuple[str, str, str, str], str] = {
}

#: The plant's inputs as the controller must produce them (its outputs feed them).
PLANT_INPUT_RANGES = {"tsr": (0.0, 2.0), "tsf": (0.0, 1.0), "torque_reduction": (0.0, 1.0)}


def _finite_outputs(inst: Inst) -> str | None:
    """None if every Real output is finite (and, for the controller, a valid plant input)."""
    status, values = inst.outputs()
    if status != OK:
        return f"outputs {STATUS_NAMES[status]}"
    bad = [n for n, x in values.items() if not math.isfinite(x)]
    if bad:
        return "non-finite " + ",".join(bad)
    if inst.fmu.key == "controller":
        for name, (lo, hi) in PLANT_INPUT_RANGES.items():
            if not lo <= values[name] <= hi:
                return f"{name}={values[name]} outside [{lo}, {hi}]"
    return None


def _run_a_second(inst: Inst) -> str:
    """Steps 1 s in 10-ms steps (the plant with its inputs as they are); 'run OK' or what failed."""
    for _ in range(100):
        status = inst.step(0.01)
        if status != OK:
            return f"step {STATUS_NAMES[status]}: {inst.messages()[:1]}"
    problem = _finite_outputs(inst)
    return problem or "run OK"


def _in_range(var: Var, x: float) -> bool:
    return (math.isfinite(x) and (var.min is None or x >= var.min)
            and (var.max is None or x <= var.max))


def _expected_real(key, var: Var, state: str) -> str:
    tokens = []
    for label, x in ABSURD:
        if not _in_range(var, x) or (key, var.name, state, label) in SET_SHOULD_REFUSE:
            tokens.append(f"{label}:Error")
        else:
            after = state == "instantiated" and EXIT_REFUSES.get((key, var.name, label))
            tokens.append(f"{label}:OK({'exit Error' if after else 'run OK'})")
    return " ".join(tokens)


def _real_case(key, var: Var, state: str):
    def run(ctx):
        tokens, messages = [], []
        for label, x in ABSURD:
            inst = reach(ctx, key, state)
            status = inst.set_value(var, x)
            messages += inst.messages(ERROR)
            if status == ERROR:
                if state == "instantiated":
                    assert inst.setup() == OK and inst.enter() == OK
                got = inst.get(var.name)
                assert got == var.start, f"refused {var.name}={x} changed it to {got}"
                tokens.append(f"{label}:Error")
            elif status == OK:
                if state == "instantiated":
                    assert inst.setup() == OK and inst.enter() == OK
                    if inst.exit() != OK:
                        refused = EXIT_REFUSES.get((key, var.name, label))
                        named = refused and any(re.search(refused, m) for m in inst.messages())
                        tokens.append(f"{label}:OK(exit {STATUS_NAMES[inst.last_status]}"
                                      f"{'' if named else ': ' + str(inst.messages()[:1])})")
                        inst.free()
                        continue
                tokens.append(f"{label}:OK({_run_a_second(inst)})")
            else:
                tokens.append(f"{label}:{STATUS_NAMES[status]}")
            inst.free()
        return Outcome(" ".join(tokens), messages, len(ABSURD))
    return run


for _key in FMU_KEYS:
    for _var in MODELS[_key][1]:
        if _var.type != "Real" or _var.causality not in ("input", "parameter"):
            continue
        _states = ["instantiated"]
        if _var.causality == "input" or _var.variability == "tunable":
            _states.append("stepComplete")
        for _state in _states:
            _pattern = (rf"fmi2SetReal: {re.escape(_var.name)} = \S+ rejected: "
                        rf"(the value must be finite|below min = \S+|above max = \S+)")
            _defect = next((d for (k, n, st, _), d in SET_SHOULD_REFUSE.items()
                            if (k, n, st) == (_key, _var.name, _state)), None)
            if _defect:
                _pattern = rf"fmi2SetReal: .*{re.escape(_var.name)}"
            case(f"{_key}.real.{_var.name}.{_state}", "real", _expected_real(_key, _var, _state),
                 _pattern, defect=_defect)(_real_case(_key, _var, _state))


@case("controller.real.engine-power-thresholds-crossed.stepComplete", "real", "OK then OK")
def _thresholds_crossed(ctx):
    """engine_off_power_w = 50 kW (inside [0, 1e6]) while engine_on_power_w is 10 kW: each value
    is legal on its own (an importer sets them one at a time, in any order), so the set is
    accepted, the stop threshold is clipped to the start threshold where it is used, and the
    instance keeps stepping with finite, in-range commands."""
    inst = reach(ctx, "controller", "stepComplete")
    status = inst.set("engine_off_power_w", 50000.0)
    outcome = status_outcome(inst)
    for _ in range(100):
        if (good := inst.step(0.01)) != OK:
            break
    problem = _finite_outputs(inst)
    assert problem is None, problem
    outcome.status = f"{STATUS_NAMES[status]} then {STATUS_NAMES[good]}"
    outcome.messages += inst.messages()
    inst.free()
    return outcome


# =================================================================================================
# Cases: steps, communication points, setup experiment.
# =================================================================================================

def _time_cases(key):
    def stepped(ctx):
        inst = reach(ctx, key, "stepComplete")
        assert inst.step(0.01) == OK
        return inst

    def bad_step(t_offset, h, pattern, label):
        @case(f"{key}.time.{label}", "time", "Error then OK", pattern)
        def run(ctx):
            inst = stepped(ctx)
            t = inst.time + t_offset if not isinstance(t_offset, str) else float(t_offset)
            status = inst.call("fmi2DoStep", t, h, 1)
            outcome = status_outcome(inst)
            # Rejected without effect: the next correct step works from where it was.
            assert inst.phase() == "stepComplete"
            good = inst.step(0.01)
            outcome.status = f"{STATUS_NAMES[status]} then {STATUS_NAMES[good]}"
            outcome.checks = 2
            inst.free()
            return outcome

    size = r"fmi2DoStep: communicationStepSize must be positive and finite, got "
    bad_step(0.0, 0.0, size + "0", "step-zero")
    bad_step(0.0, -0.01, size + "-0.01", "step-negative")
    bad_step(0.0, math.nan, size + "NaN", "step-nan")
    bad_step(0.0, math.inf, size + "inf", "step-inf")
    bad_step(0.0, -math.inf, size + "-inf", "step-minus-inf")
    # (Rust's Display of an f64 writes every digit: -1e300 as -1000…0.)
    bad_step(0.0, -1e300, size + "-1" + "0" * 300, "step-minus-1e300")
    point = r"fmi2DoStep: currentCommunicationPoint \S+ is not the end of the previous step \(0\.01\)"
    bad_step(0.01, 0.01, point, "point-skips-ahead")
    bad_step(-0.01, 0.01, point, "point-goes-back")
    bad_step(-0.005, 0.01, point, "point-goes-back-half-step")
    bad_step(1e-6, 0.01, point, "point-off-by-1e-6")
    bad_step("nan", 0.01, point.replace(r"\S+", "NaN"), "point-nan")
    bad_step("inf", 0.01, point.replace(r"\S+", "inf"), "point-inf")
    bad_step("-inf", 0.01, point.replace(r"\S+", "-inf"), "point-minus-inf")

    @case(f"{key}.time.point-within-tolerance", "time", "OK", None)
    def _tolerance(ctx):
        """A master that accumulates rounding errors (0.1 + 0.2 for 0.3) is accepted."""
        inst = ctx.fmu(key).instantiate()
        assert inst.initialize() == OK
        t = 0.0
        for _ in range(100):
            assert inst.call("fmi2DoStep", t, 0.1, 1) == OK, inst.last_lines
            t += 0.1  # accumulated: 9.99999999999998 after 100 steps
        return status_outcome(inst, checks=100)

    @case(f"{key}.time.step-1e-300", "time", "OK", None)
    def _tiny(ctx):
        inst = stepped(ctx)
        status = inst.step(1e-300)
        problem = _finite_outputs(inst)
        assert problem is None, problem
        assert inst.step(0.01) == OK
        return status_outcome(status, inst.messages())

    if key == "plant":
        @case(f"{key}.time.step-1e300-is-refused", "time", "Error",
              r"fmi2DoStep: a communication step of 10{300} s needs 1e303 internal steps of "
              r"0\.001 s; split it into steps of at most 100000 s")
        def _huge(ctx):
            """Past the end of the cycle the plant steps on, so a step of 1e300 s would take
            the host ages: the guard on the internal steps of one call refuses it (before or
            past the end alike), and the instance can be reset."""
            inst = ctx.fmu(key).instantiate()
            inst.set("cycle", short_cycle(ctx, 10.0))
            assert inst.initialize() == OK
            assert inst.step(1e300) == ERROR
            outcome = status_outcome(inst)
            assert inst.phase() == "error" and inst.call("fmi2Reset") == OK
            inst.free()
            return outcome
    else:
        @case(f"{key}.time.step-1e300", "time", "OK", None)
        def _huge(ctx):
            inst = stepped(ctx)
            for name, x in (("torque_demand", 200.0), ("soc", 0.3), ("vehicle_speed", 10.0),
                            ("slip_front", 0.2), ("slip_rear", 0.3)):
                assert inst.set(name, x) == OK
            status = inst.step(1e300)
            problem = _finite_outputs(inst)
            assert problem is None, problem
            return status_outcome(status, inst.messages())

    @case(f"{key}.time.step-past-stop-time", "time", "Error then OK",
          r"fmi2DoStep: the step to t = 1\.5 goes past stopTime = 1")
    def _past_stop(ctx):
        inst = ctx.fmu(key).instantiate()
        if key == "plant":
            inst.set("cycle", short_cycle(ctx, 10.0))
        assert inst.setup(0.0, 1.0) == OK and inst.enter() == OK and inst.exit() == OK
        assert inst.step(0.5) == OK
        status = inst.call("fmi2DoStep", 0.5, 1.0, 1)
        outcome = status_outcome(inst)
        good = inst.step(0.5)  # exactly to the stop time
        outcome.status = f"{STATUS_NAMES[status]} then {STATUS_NAMES[good]}"
        inst.free()
        return outcome

    def bad_setup(label, args, expect, pattern):
        @case(f"{key}.time.setup-{label}", "time", expect, pattern)
        def run(ctx):
            inst = ctx.fmu(key).instantiate()
            status = inst.call("fmi2SetupExperiment", *args)
            outcome = status_outcome(inst)
            if status == ERROR:
                # Nothing happened: a correct setup and initialization follow.
                assert inst.phase() == "instantiated"
                assert inst.initialize() == OK and inst.step(0.01) == OK
            inst.free()
            return outcome

    stop = r"fmi2SetupExperiment: stopTime \S+ must be finite and not before startTime \S+"
    bad_setup("stop-before-start", (0, 0.0, 10.0, 1, 5.0), "Error", stop)
    bad_setup("stop-nan", (0, 0.0, 0.0, 1, math.nan), "Error", stop)
    bad_setup("stop-inf", (0, 0.0, 0.0, 1, math.inf), "Error", stop)
    bad_setup("start-nan", (0, 0.0, math.nan, 0, 0.0), "Error",
              r"fmi2SetupExperiment: startTime must be finite, got NaN")
    bad_setup("start-inf", (0, 0.0, math.inf, 0, 0.0), "Error",
              r"fmi2SetupExperiment: startTime must be finite, got inf")
    bad_setup("start-minus-inf", (0, 0.0, -math.inf, 0, 0.0), "Error",
              r"fmi2SetupExperiment: startTime must be finite, got -inf")
    tol = r"fmi2SetupExperiment: tolerance must be positive and finite, got "
    bad_setup("tolerance-zero", (1, 0.0, 0.0, 0, 0.0), "Error", tol + "0")
    bad_setup("tolerance-negative", (1, -1e-6, 0.0, 0, 0.0), "Error", tol + "-0.000001")
    bad_setup("tolerance-nan", (1, math.nan, 0.0, 0, 0.0), "Error", tol + "NaN")
    bad_setup("undefined-stop-and-tolerance-ignored", (0, math.nan, 0.0, 0, math.nan), "OK", None)
    bad_setup("stop-equals-start", (0, 0.0, 3.0, 1, 3.0), "OK", None)

    @case(f"{key}.time.negative-start-time", "time", "OK", None)
    def _negative_start(ctx):
        """startTime -10: the cycle's t = 0 is the start time (plant); steps from -10 work."""
        inst = ctx.fmu(key).instantiate()
        status = inst.initialize(-10.0)
        assert status == OK
        for _ in range(50):
            assert inst.step(0.02) == OK, inst.last_lines
        assert _finite_outputs(inst) is None
        value = c_double()
        assert inst.call("fmi2GetRealStatus", LAST_SUCCESSFUL_TIME, byref(value)) == OK
        assert abs(value.value - -9.0) < 1e-9
        inst.free()
        return status_outcome(status)

    @case(f"{key}.time.no-setup-experiment", "time", "OK", None)
    def _no_setup(ctx):
        """fmi2SetupExperiment is optional: time starts at 0."""
        inst = ctx.fmu(key).instantiate()
        assert inst.enter() == OK and inst.exit() == OK
        status = inst.step(0.01)
        inst.free()
        return status_outcome(status)


for _key in FMU_KEYS:
    _time_cases(_key)


# =================================================================================================
# Cases: fmi2Instantiate.
# =================================================================================================

def _instantiate_cases(key):
    other = "controller" if key == "plant" else "plant"

    def inst_case(label, expect, pattern, **kwargs_factory):
        @case(f"{key}.instantiate.{label}", "instantiate", expect, pattern)
        def run(ctx):
            fmu = ctx.fmu(key)
            kwargs = {k: (v(ctx) if callable(v) and v is not NULL else v)
                      for k, v in kwargs_factory.items()}
            inst = fmu.instantiate(**kwargs)
            outcome = Outcome("instance" if inst.handle else "NULL",
                              [m for _, _, _, m in inst.last_lines] or [NO_LOG])
            if inst.handle:
                assert inst.initialize() == OK and inst.step(0.01) == OK, inst.last_lines
                inst.free()
            return outcome

    inst_case("null-callbacks", "NULL", NO_LOG, callbacks=None)
    inst_case("null-instance-name", "NULL",
              r"fmi2Instantiate: instanceName must be a non-empty string", name=None)
    inst_case("empty-instance-name", "NULL",
              r"fmi2Instantiate: instanceName must be a non-empty string", name=b"")
    inst_case("non-utf8-instance-name", "instance", None, name=b"\xff\xfe-name")
    inst_case("model-exchange", "NULL",
              rf"fmi2Instantiate: fmuType 0 requested, but {FMU_KEYS[key]} supports "
              r"Co-Simulation \(fmi2CoSimulation = 1\) only", fmu_type=0)
    inst_case("fmu-type-7", "NULL", r"fmi2Instantiate: fmuType 7 requested", fmu_type=7)
    inst_case("fmu-type-negative", "NULL", r"fmi2Instantiate: fmuType -1 requested", fmu_type=-1)
    inst_case("null-guid", "NULL", r"fmi2Instantiate: fmuGUID is NULL", guid=NULL)
    inst_case("wrong-guid", "NULL",
              r"fmi2Instantiate: GUID mismatch: the importer expects "
              r"00000000-0000-8000-8000-000000000000 but this binary implements",
              guid=b"00000000-0000-8000-8000-000000000000")
    inst_case("other-fmus-guid", "NULL", r"fmi2Instantiate: GUID mismatch",
              guid=MODELS[other][0].encode())
    inst_case("guid-with-trailing-space", "NULL", r"fmi2Instantiate: GUID mismatch",
              guid=(MODELS[key][0] + " ").encode())
    res = r"fmi2Instantiate: .*"
    inst_case("resources-null", "NULL",
              r"fmi2Instantiate: fmuResourceLocation is NULL, but this model reads its resources",
              resources=NULL)
    inst_case("resources-empty", "NULL", res + "''", resources=b"")
    inst_case("resources-http", "NULL", res + "http://example.invalid/resources",
              resources=b"http://example.invalid/resources")
    inst_case("resources-relative", "NULL", res + "resources", resources=b"resources")
    inst_case("resources-relative-file-uri", "NULL", res + "file:resources",
              resources=b"file:resources")
    inst_case("resources-plain-absolute-path", "NULL", res,
              resources=lambda ctx: str(ctx.dirs[key] / "resources").encode())
    inst_case("resources-garbage", "NULL", res, resources=b"\x01\x02 %zz ::: ")
    inst_case("resources-non-utf8", "NULL",
              r"fmi2Instantiate: fmuResourceLocation is not valid UTF-8",
              resources=b"file:///tmp/\xff\xfe")
    inst_case("resources-other-host", "NULL", res + "file://server/",
              resources=b"file://server/share/resources")
    inst_case("resources-percent-00", "NULL", res + "%00",
              resources=lambda ctx: (ctx.fmu(key).resources_uri + "%00").encode())
    inst_case("resources-bad-escape", "NULL", res + "%G",
              resources=lambda ctx: (ctx.fmu(key).resources_uri + "%G1").encode())
    inst_case("resources-query", "NULL", res,
              resources=lambda ctx: (ctx.fmu(key).resources_uri + "?x=1").encode())
    inst_case("resources-missing-directory", "NULL",
              r"fmi2Instantiate: resource directory /\S*no-such-dir does not exist",
              resources=lambda ctx: (ctx.scratch / "no-such-dir").as_uri().encode())
    inst_case("resources-a-file", "NULL",
              r"fmi2Instantiate: resource directory \S+modelDescription.xml does not exist",
              resources=lambda ctx: (ctx.dirs[key] / "modelDescription.xml").as_uri().encode())
    inst_case("resources-file-one-slash", "instance", None,
              resources=lambda ctx: ("file:" + str(ctx.dirs[key] / "resources")).encode())
    inst_case("resources-localhost", "instance", None,
              resources=lambda ctx: ("file://localhost" + str(ctx.dirs[key] / "resources"))
              .encode())
    inst_case("resources-trailing-slash", "instance", None,
              resources=lambda ctx: (ctx.fmu(key).resources_uri + "/").encode())

    @case(f"{key}.instantiate.resources-percent-encoded-space-and-umlaut", "instantiate",
          "instance", None)
    def _spaces(ctx):
        target = ctx.scratch / "dir with space ä" / key
        if not target.exists():
            shutil.copytree(ctx.dirs[key], target)
        inst = ctx.fmu(key).instantiate(resources=(target / "resources").as_uri().encode())
        outcome = Outcome("instance" if inst.handle else "NULL",
                          [m for _, _, _, m in inst.last_lines])
        if inst.handle:
            assert inst.initialize() == OK and inst.step(0.01) == OK, inst.last_lines
            inst.free()
        return outcome

    @case(f"{key}.instantiate.null-logger", "instantiate", "instance", NO_LOG)
    def _null_logger(ctx):
        """No logger: messages are dropped; errors still come back as statuses, nothing
        crashes."""
        fmu = ctx.fmu(key)
        inst = fmu.instantiate(logger=False)
        assert inst.handle
        assert inst.call("fmi2DoStep", 0.0, 0.01, 1) == ERROR  # illegal: would log
        assert inst.set_value(Var("?", "Real", 4_000_000, "input", "", None, None, None, None),
                              1.0) == ERROR
        assert inst.initialize() == OK
        assert inst.step(-1.0) == ERROR
        assert inst.step(0.01) == OK
        inst.free()
        return Outcome("instance", [m for e, _, _, m in LOG.lines if e == inst.env] or [NO_LOG],
                       checks=5)

    @case(f"{key}.instantiate.logging-off-still-logs-errors", "instantiate", "Error",
          r"fmi2DoStep: illegal call sequence")
    def _logging_off(ctx):
        inst = ctx.fmu(key).instantiate(logging_on=0)
        inst.call("fmi2DoStep", 0.0, 0.01, 1)
        outcome = status_outcome(inst)
        assert inst.initialize() == OK
        inst.free()
        return outcome

    @case(f"{key}.instantiate.hundred-instances", "instantiate", "OK", None)
    def _many(ctx):
        """100 instances alive at once, each initialized and stepped, then freed."""
        fmu = ctx.fmu(key)
        insts = [fmu.instantiate(name=f"i{i}".encode()) for i in range(100)]
        assert len({i.handle for i in insts}) == 100
        for i in insts:
            assert i.initialize() == OK and i.step(0.01) == OK
        for i in insts:
            i.free()
        return Outcome("OK", checks=300)


for _key in FMU_KEYS:
    _instantiate_cases(_key)


# =================================================================================================
# Cases: files (drive cycles, vehicle files, table files).
# =================================================================================================

def _plant_file_case(label, make, expect, pattern, param="cycle", timeout=60.0, defect=None,
                     step=None):
    @case(f"plant.files.{label}", "files", expect, pattern, timeout, defect)
    def run(ctx):
        inst = ctx.fmu("plant").instantiate()
        value = make(ctx)
        assert inst.set(param, value) == OK, inst.last_lines
        assert inst.setup() == OK and inst.enter() == OK
        status = inst.exit()
        outcome = status_outcome(inst)
        if status == OK and step is not None:
            status = inst.step(step)
            outcome = status_outcome(inst)
        if status == ERROR:
            # The instance is in state error; it can be reset and used with a good file.
            assert inst.phase() == "error"
            assert inst.call("fmi2Reset") == OK
            assert inst.set(param, "ftp75" if param == "cycle" else "") == OK
            assert inst.initialize() == OK and inst.step(0.01) == OK
        inst.free()
        return outcome


def _write(name, content):
    def make(ctx):
        path = ctx.path(name)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
        return str(path)
    return make


_GOOD = "time_s,speed_mps\n0,0\n1,1\n2,2\n3,3\n4,4\n"
_exit = r"fmi2ExitInitializationMode: cannot initialize: "
_plant_file_case("cycle-missing-file", lambda ctx: str(ctx.scratch / "nope.csv"), "Error",
                 _exit + r"cycle '\S+nope\.csv': .*no such file")
_plant_file_case("cycle-unknown-builtin-name", lambda ctx: "jc08", "Error",
                 _exit + r"cycle 'jc08'.*(udds|ftp75)")
_plant_file_case("cycle-directory", lambda ctx: str(ctx.scratch), "Error",
                 _exit + r"cycle '\S+': .*is a directory")
# Cycle files the plant refuses at initialization: (case, file name, content, what the message
# says after "cycle '<path of the file>': ").
_REFUSED_CYCLE_FILES = [
    ("binary-file", "bin.csv", bytes(range(256)) * 8, r".*NUL byte"),
    ("non-utf8", "latin1.csv", "time_s,speed_mps\n0,0\n1,\xe9\n".encode("latin-1"),
     r".*invalid UTF-8"),
    ("one-bad-line", "bad.csv", "time_s,speed_mps\n0,0\n1,1\n2,x\n3,3\n",
     r"\S+bad\.csv:4: speed field \"x\" is not a number"),
    ("empty-file", "empty.csv", "", r".*empty"),
    ("header-only", "header.csv", "time_s,speed_mps\n",
     r"\S+: 0 data row\(s\); a cycle needs at least 2"),
    ("one-sample", "one.csv", "time_s,speed_mps\n0,0\n",
     r"\S+: 1 data row\(s\); a cycle needs at least 2"),
    ("missing-speed-column", "nospeed.csv", "time_s,foo\n0,0\n1,1\n", r".*speed"),
    ("duplicate-time-column", "dup.csv", "time_s,t,speed_mps\n0,0,0\n1,1,1\n", r".*time"),
    ("nan-speed", "nan.csv", "time_s,speed_mps\n0,0\n1,NaN\n", r"\S+:3: speed .*NaN"),
    ("inf-time", "inf.csv", "time_s,speed_mps\n0,0\ninf,1\n", r"\S+:3: time .*inf"),
    ("negative-speed", "neg.csv", "time_s,speed_mps\n0,0\n1,-1\n", r"\S+:3: .*negative|speed"),
    ("time-not-starting-at-zero", "late.csv", "time_s,speed_mps\n5,0\n6,1\n", r"\S+:2: .*"),
    ("time-going-back", "back.csv", "time_s,speed_mps\n0,0\n2,1\n1,1\n", r"\S+:4: .*"),
    ("repeated-time", "rep.csv", "time_s,speed_mps\n0,0\n1,1\n1,1\n", r"\S+:4: .*"),
    ("wrong-field-count", "fields.csv", "time_s,speed_mps\n0,0\n1,1,1\n", r"\S+:3: .*"),
    ("mu-out-of-range", "mu.csv", "time_s,speed_mps,mu\n0,0,0.9\n1,1,7\n", r"\S+:3: .*mu"),
]
for _label, _name, _content, _message in _REFUSED_CYCLE_FILES:
    _plant_file_case(f"cycle-{_label}", _write(_name, _content), "Error",
                     _exit + rf"cycle '\S+{re.escape(_name)}': " + _message)
_plant_file_case("cycle-huge-speed", _write("fast.csv", "time_s,speed_mps\n0,0\n1,1e300\n"), "OK",
                 None, step=1.0)
_plant_file_case("cycle-very-long-line", _write("long.csv", "time_s,speed_mps\n0,0" + "0" * 100000
                                                + "1\n1,0\n"), "OK", None, step=0.5)
_plant_file_case("cycle-100000-digit-number", _write("digits.csv", "time_s,speed_mps\n0,0\n1,"
                                                     + "1" * 100000 + "\n"), "Error",
                 _exit + r"cycle '\S+digits\.csv': \S+:3: speed .*inf")
_plant_file_case("cycle-relative-to-resources", lambda ctx: "cycles/udds.csv", "OK", None,
                 step=0.01)
_plant_file_case("cycle-fifo", lambda ctx: _fifo(ctx), "Error",
                 _exit + r"cycle '\S+fifo': .*not a regular file", timeout=10.0)
_plant_file_case("cycle-dev-zero", lambda ctx: "/dev/zero", "Error",
                 _exit + r"cycle '/dev/zero': .*not a regular file", timeout=10.0)
_plant_file_case("cycle-name-1mb", lambda ctx: "x" * 1_000_000, "Error",
                 _exit + r"cycle 'x+")
_plant_file_case("cycle-huge-duration-one-big-step",
                 _write("eon.csv", "time_s,speed_mps\n0,0\n1e12,0\n"), "Error",
                 r"fmi2DoStep: a communication step of 1000000000000 s needs 1e15 internal steps",
                 step=1e12, timeout=5.0)
_plant_file_case("vehicle-file-missing", lambda ctx: str(ctx.scratch / "nope.toml"), "Error",
                 _exit + r".*nope\.toml", param="vehicle_file")
_plant_file_case("vehicle-file-directory", lambda ctx: str(ctx.scratch), "Error",
                 _exit + r".*", param="vehicle_file")
_plant_file_case("vehicle-file-garbage", _write("v.toml", "this is [not toml"), "Error",
                 _exit + r".*v\.toml", param="vehicle_file")
_plant_file_case("vehicle-file-binary", _write("v.toml", bytes(range(256))), "Error",
                 _exit + r".*v\.toml", param="vehicle_file")
_plant_file_case("vehicle-file-empty", _write("v.toml", ""), "Error", _exit + r".*v\.toml",
                 param="vehicle_file")


def _vehicle_with(ctx, old, new):
    text = (ctx.dirs["plant"] / "resources" / "vehicle" / "default.toml").read_text()
    assert old in text, old
    path = ctx.path("veh.toml")
    path.write_text(text.replace(old, new, 1))
    return str(path)


def _fifo(ctx):
    path = ctx.path("fifo")
    os.mkfifo(path)
    return str(path)


@case("plant.files.vehicle-file-nan-value", "files", "Error",
      _exit + r"vehicle_file: parameter chassis\.body_mass_kg: must be finite, is NaN")
def _vehicle_nan(ctx):
    inst = ctx.fmu("plant").instantiate()
    text = (ctx.dirs["plant"] / "resources" / "vehicle" / "default.toml").read_text()
    key_line = next(l for l in text.splitlines() if re.match(r"\s*body_mass_kg\s*=", l))
    path = _vehicle_with(ctx, key_line, "body_mass_kg = nan")
    assert inst.set("vehicle_file", path) == OK
    assert inst.setup() == OK and inst.enter() == OK
    inst.exit()
    outcome = status_outcome(inst)
    inst.free()
    return outcome


# --- controller tables ---------------------------------------------------------------------------

def _tables(ctx) -> dict:
    return json.loads((ctx.dirs["controller"] / "resources" / "tables.json").read_text())


def _first_table(doc):
    return next(iter(doc["tables"].values()))


SENTINEL = 123456.789


def _mutate_tables(kind, name="tables.json"):
    """Text of a broken copy of the controller's table file `name` (tables.json or
    sdp_policy.json, both in the hev-tables format)."""
    def make(ctx):
        text = (ctx.dirs["controller"] / "resources" / name).read_text()
        doc = json.loads(text)
        if kind == "truncated":
            # Cut after a complete value near the middle: a cut inside a number ("0." or "1e")
            # is an invalid number, not the truncation this case is about.
            return text[: text.rindex(",", 0, len(text) // 2) + 1]
        if kind == "empty":
            return ""
        if kind == "version-3":
            doc["version"] = 3
        elif kind == "version-string":
            doc["version"] = "1"
        elif kind == "format-tag":
            doc["format"] = "other-tables"
        elif kind == "nan-values":
            _first_table(doc)["values"][0] = SENTINEL
            return json.dumps(doc).replace(str(SENTINEL), "NaN", 1)
        elif kind == "null-value":
            _first_table(doc)["values"][0] = None
        elif kind == "huge-number":
            _first_table(doc)["values"][0] = SENTINEL
            return json.dumps(doc).replace(str(SENTINEL), "1e999", 1)
        elif kind == "non-monotonic-breakpoints":
            bp = _first_table(doc)["axes"][0]["breakpoints"]
            bp[1], bp[2] = bp[2], bp[1]
        elif kind == "repeated-breakpoint":
            bp = _first_table(doc)["axes"][0]["breakpoints"]
            bp[2] = bp[1]
        elif kind == "one-breakpoint":
            t = _first_table(doc)
            t["axes"][0]["breakpoints"] = t["axes"][0]["breakpoints"][:1]
        elif kind == "value-count":
            _first_table(doc)["values"].pop()
        elif kind == "missing-table":
            doc["tables"].pop(sorted(doc["tables"])[0])
        elif kind == "wrong-axis-name":
            _first_table(doc)["axes"][0]["name"] = "speed"
        elif kind == "unknown-field":
            doc["extra"] = 1
        elif kind == "deep-nesting":
            doc["provenance"]["grid"]["deep"] = "DEEP"
            return json.dumps(doc).replace('"DEEP"', "[" * 100000 + "]" * 100000, 1)
        elif kind == "binary":
            return bytes(range(256)) * 4
        elif kind == "non-utf8":
            doc["provenance"]["tool"] = "hevdp\xe9"
            return json.dumps(doc, ensure_ascii=False).encode("latin-1")
        elif kind == "dp-cost-inf":
            doc["provenance"]["dp_cost"] = SENTINEL
            return json.dumps(doc).replace(str(SENTINEL), "1e400", 1)
        else:
            raise ValueError(kind)
        return json.dumps(doc)
    return make


_TABLE_KINDS = {
    "truncated": r"EOF while parsing",
    "empty": r"EOF while parsing",
    "version-3": r"format version 3 is not supported; this build reads versions 1 to 2",
    "version-string": r"invalid type: string \"1\", expected u64",
    "format-tag": r"format is 'other-tables', expected 'hev-tables'",
    "nan-values": r"expected value",
    "null-value": r"invalid type: null, expected f64",
    "huge-number": r"number out of range",
    "non-monotonic-breakpoints": r"breakpoints must increase strictly",
    "repeated-breakpoint": r"breakpoints must increase strictly",
    "one-breakpoint": r"has 1 breakpoint\(s\); at least 2 are needed",
    "value-count": r"values, but the axes \(.*\) need \d+",
    "missing-table": r"no table '[\w.]+'; the file has: ",
    # the policy's axes are fixed; the controller's tables take any measured signal as an axis
    "wrong-axis-name": r"(has axes \[speed.*\], expected \[|axis 'speed' is not a signal the "
                       r"controller measures)",
    "unknown-field": r"unknown field `extra`",
    "deep-nesting": r"recursion limit exceeded",
    "binary": r"not UTF-8 text",
    "non-utf8": r"not UTF-8 text",
    "dp-cost-inf": r"number out of range",
}

#: The controller's table files in its resources: name -> (case-id part, what the message says).
TABLE_FILES = {"tables.json": ("tables-json", "the controller tables"),
               "sdp_policy.json": ("sdp-policy-json", "the stochastic-DP policy")}

for (_file, (_label, _what)), _kind in [(f, k) for f in TABLE_FILES.items() for k in _TABLE_KINDS]:
    _problem = _TABLE_KINDS[_kind]

    @case(f"controller.files.resources-{_label}-{_kind}", "files", "NULL",
          rf"fmi2Instantiate: cannot load {_what}: \S+{re.escape(_file)}.*" + _problem)
    def _resources_tables(ctx, kind=_kind, file=_file):
        """A modified copy of the extracted FMU whose resources/<file> is broken:
        fmi2Instantiate returns NULL naming the file and the problem."""
        copy = ctx.copy_fmu("controller")
        content = _mutate_tables(kind, file)(ctx)
        target = copy / "resources" / file
        if isinstance(content, bytes):
            target.write_bytes(content)
        else:
            target.write_text(content)
        inst = ctx.fmu("controller").instantiate(resources=(copy / "resources").as_uri())
        outcome = Outcome("instance" if inst.handle else "NULL",
                          [m for _, _, _, m in inst.last_lines])
        inst.free()
        return outcome


def _ctrl_resource_case(label, prepare, pattern, file="tables.json"):
    name, what = TABLE_FILES[file]

    @case(f"controller.files.resources-{name}-{label}", "files", "NULL",
          rf"fmi2Instantiate: cannot load {what}: " + pattern)
    def run(ctx):
        copy = ctx.copy_fmu("controller")
        prepare(copy / "resources" / file)
        inst = ctx.fmu("controller").instantiate(resources=(copy / "resources").as_uri())
        outcome = Outcome("instance" if inst.handle else "NULL",
                          [m for _, _, _, m in inst.last_lines])
        inst.free()
        return outcome


def _make_dir(p):
    p.unlink()
    p.mkdir()


for _file in TABLE_FILES:
    _ctrl_resource_case("missing", lambda p: p.unlink(), rf"\S+{re.escape(_file)}: no such file",
                        _file)
    _ctrl_resource_case("a-directory", _make_dir, rf"\S+{re.escape(_file)}: is a directory", _file)


def _ctrl_param_case(label, make, expect, pattern, param="tables_file"):
    @case(f"controller.files.{param.replace('_', '-')}-{label}", "files", expect, pattern)
    def run(ctx):
        inst = ctx.fmu("controller").instantiate()
        value = make(ctx)
        status = inst.set(param, value)
        if status != OK:
            outcome = status_outcome(inst)
            inst.free()
            return outcome
        assert inst.setup() == OK and inst.enter() == OK
        status = inst.exit()
        outcome = status_outcome(inst)
        if status == ERROR:
            assert inst.phase() == "error"
            assert inst.call("fmi2Reset") == OK and inst.initialize() == OK
            assert inst.step(0.01) == OK
        inst.free()
        return outcome


for _param, _file in (("tables_file", "tables.json"), ("sdp_policy_file", "sdp_policy.json")):
    _ctl_exit = rf"fmi2ExitInitializationMode: {_param} \"[^\"]*\": "
    _ctrl_param_case("missing", lambda ctx: str(ctx.scratch / "nope.json"), "Error",
                     _ctl_exit + r"\S+nope\.json: no such file", _param)
    _ctrl_param_case("directory", lambda ctx: str(ctx.scratch), "Error",
                     _ctl_exit + r"\S+: is a directory", _param)
    _ctrl_param_case("empty-string", lambda ctx: "", "Error",
                     rf"fmi2SetString: {_param} must not be empty", _param)
    _ctrl_param_case("blank-string", lambda ctx: "   ", "Error",
                     rf"fmi2SetString: {_param} must not be empty", _param)
    _ctrl_param_case("relative-missing", lambda ctx: "other/x.json", "Error",
                     _ctl_exit + r"\S+resources/other/x\.json: no such file", _param)
    _ctrl_param_case("fifo", _fifo, "Error", _ctl_exit + r"\S+: not a regular file", _param)
    _ctrl_param_case("dev-zero", lambda ctx: "/dev/zero", "Error",
                     _ctl_exit + r"/dev/zero: not a regular file", _param)
    for _kind in ("truncated", "version-3", "nan-values", "non-monotonic-breakpoints", "binary"):
        def _make_bad(ctx, kind=_kind, file=_file):
            content = _mutate_tables(kind, file)(ctx)
            path = ctx.path(f"{kind}.json")
            (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
            return str(path)

        _ctrl_param_case(_kind, _make_bad, "Error", _ctl_exit + r".*" + _TABLE_KINDS[_kind],
                         _param)

    def _valid_copy(ctx, file=_file):
        return _write(file, (ctx.dirs["controller"] / "resources" / file).read_text())(ctx)

    _ctrl_param_case("valid-copy", _valid_copy, "OK", None, _param)
    _ctrl_param_case("the-other-file", lambda ctx, file=_file: str(
        ctx.dirs["controller"] / "resources" /
        ("sdp_policy.json" if file == "tables.json" else "tables.json")), "Error",
        _ctl_exit + r".*no table '[\w.]+'; the file has: ", _param)


# =================================================================================================
# Cases: FMU states.
# =================================================================================================

def _state_cases(key):
    def sc(label, expect, pattern, defect=None, timeout=60.0):
        return case(f"{key}.state.{label}", "state", expect, pattern, timeout, defect)

    def serialized_size(inst, state) -> int:
        size = c_size_t()
        inst.call("fmi2SerializedFMUstateSize", state, byref(size))
        return size.value

    @call_case(key, "state", "set-null",
               r"fmi2SetFMUstate: FMUstate is NULL or not an FMU state of this FMU")
    def _set_null(inst, _):
        inst.call("fmi2SetFMUstate", None)

    @call_case(key, "state", "set-zeroed-memory",
               r"fmi2SetFMUstate: FMUstate is NULL or not an FMU state of this FMU")
    def _set_zeroed(inst, _):
        fake = (ctypes.c_uint64 * 64)()
        inst.call("fmi2SetFMUstate", ctypes.addressof(fake))

    @call_case(key, "state", "set-freed",
               r"fmi2SetFMUstate: FMUstate is NULL or not an FMU state of this FMU")
    def _set_freed(inst, _):
        state = inst.get_state()
        stale = state.value
        assert inst.free_state(state) == OK and not state.value
        inst.call("fmi2SetFMUstate", stale)

    @sc("free-twice", "OK", None)
    def _free_twice(ctx):
        """fmi2FreeFMUstate sets *FMUstate to NULL; freeing NULL again is a no-op."""
        inst = reach(ctx, key, "stepComplete")
        state = inst.get_state()
        assert inst.free_state(state) == OK
        return status_outcome(inst.free_state(state), inst.messages())

    @call_case(key, "state", "free-stale-copy",
               r"fmi2FreeFMUstate: \*FMUstate is not an FMU state of this FMU")
    def _free_stale(inst, _):
        state = inst.get_state()
        copy = fmi2FMUstate(state.value)
        assert inst.free_state(state) == OK
        inst.free_state(copy)

    @call_case(key, "state", "free-null-pointer",
               r"fmi2FreeFMUstate: argument FMUstate is NULL or misaligned")
    def _free_nullptr(inst, _):
        inst.call("fmi2FreeFMUstate", None)

    @call_case(key, "state", "get-null-pointer",
               r"fmi2GetFMUstate: argument FMUstate is NULL or misaligned")
    def _get_nullptr(inst, _):
        inst.call("fmi2GetFMUstate", None)

    @call_case(key, "state", "get-into-foreign-slot",
               r"fmi2GetFMUstate: \*FMUstate is neither NULL nor an FMU state of this FMU")
    def _get_foreign(inst, _):
        fake = (ctypes.c_uint64 * 64)()
        slot = fmi2FMUstate(ctypes.addressof(fake))
        inst.call("fmi2GetFMUstate", byref(slot))

    @sc("get-reuses-slot", "OK", None)
    def _get_reuse(ctx):
        """A non-NULL *FMUstate of this FMU is overwritten in place (same pointer)."""
        inst = reach(ctx, key, "stepComplete")
        state = inst.get_state()
        first = state.value
        assert inst.step(0.5) == OK
        status = inst.call("fmi2GetFMUstate", byref(state))
        assert state.value == first
        t_saved = inst.time
        assert inst.step(0.5) == OK
        assert inst.call("fmi2SetFMUstate", state) == OK
        value = c_double()
        inst.call("fmi2GetRealStatus", LAST_SUCCESSFUL_TIME, byref(value))
        assert value.value == t_saved
        inst.free_state(state)
        return status_outcome(status, checks=3)

    @call_case(key, "state", "size-null-pointer",
               r"fmi2SerializedFMUstateSize: argument size is NULL or misaligned",
               with_state=True)
    def _size_null(inst, state):
        inst.call("fmi2SerializedFMUstateSize", state, None)

    @call_case(key, "state", "size-null-state",
               r"fmi2SerializedFMUstateSize: FMUstate is NULL or not an FMU state of this FMU")
    def _size_null_state(inst, _):
        serialized_size(inst, None)

    for delta in (-1, 1):
        @call_case(
            key, "state", f"serialize-size{delta:+d}",
            r"fmi2SerializeFMUstate: size \d+ differs from fmi2SerializedFMUstateSize = \d+",
            with_state=True)
        def _wrong_size(inst, state, delta=delta):
            size = serialized_size(inst, state)
            buf = (fmi2Byte * (size + 1))()
            inst.call("fmi2SerializeFMUstate", state, buf, size + delta)

    @call_case(key, "state", "serialize-null-buffer",
               r"fmi2SerializeFMUstate: argument serializedState\[\] is NULL or misaligned",
               with_state=True)
    def _ser_null(inst, state):
        inst.call("fmi2SerializeFMUstate", state, None, serialized_size(inst, state))

    @call_case(key, "state", "deserialize-null-buffer",
               r"fmi2DeSerializeFMUstate: argument serializedState\[\] is NULL or misaligned")
    def _de_null(inst, _):
        state = fmi2FMUstate()
        inst.call("fmi2DeSerializeFMUstate", None, 100, byref(state))

    @call_case(key, "state", "deserialize-null-slot",
               r"fmi2DeSerializeFMUstate: argument FMUstate is NULL or misaligned")
    def _de_null_slot(inst, _):
        blob = inst.serialize()
        buf = (fmi2Byte * len(blob)).from_buffer_copy(blob)
        inst.call("fmi2DeSerializeFMUstate", buf, len(blob), None)

    def blob_case(label, mutate, pattern, defect=None, after=None, timeout=60.0, expect="Error"):
        @sc(f"deserialize-{label}", expect, pattern, defect, timeout)
        def run(ctx):
            inst = reach(ctx, key, "stepComplete")
            assert inst.step(0.5) == OK
            blob = mutate(ctx, inst.serialize())
            before = inst.phase()
            status, state = inst.deserialize(blob)
            outcome = status_outcome(inst)
            if status != OK:
                # Refused: the instance is as it was.
                assert inst.phase() == before and inst.step(0.01) == OK
            elif after is not None:
                outcome = after(inst, state)
            inst.free()
            return outcome

    blob_case("empty", lambda ctx, b: b"",
              r"serialized state of 0 bytes is shorter than the 64-byte header")
    blob_case("ten-bytes", lambda ctx, b: b[:10], r"serialized state of 10 bytes is shorter")
    blob_case("header-only", lambda ctx, b: b[:STATE_HEADER], r"does not match its header")
    blob_case("wrong-magic", lambda ctx, b: b"XMI2RSST" + b[8:], r"wrong magic bytes")
    blob_case("version-1", lambda ctx, b: b[:8] + struct.pack("<I", 1) + b[12:],
              r"serialized state has format version 1; this FMU reads version 2")
    blob_case("version-3", lambda ctx, b: b[:8] + struct.pack("<I", 3) + b[12:],
              r"serialized state has format version 3; this FMU reads version 2")
    blob_case("version-0", lambda ctx, b: b[:8] + struct.pack("<I", 0) + b[12:],
              r"format version 0")
    blob_case("other-guid", lambda ctx, b: b[:12] + b"00000000-0000-8000-8000-000000000000" + b[48:],
              r"serialized state belongs to GUID 00000000-0000-8000-8000-000000000000")
    blob_case("truncated-by-one", lambda ctx, b: b[:-1], r"does not match its header")
    blob_case("one-byte-appended", lambda ctx, b: b + b"\0", r"does not match its header")
    blob_case("length-field-huge", lambda ctx, b: b[:48] + struct.pack("<Q", 2 ** 64 - 1) + b[56:],
              r"does not match its header \(64 \+ 18446744073709551615 bytes\)")
    blob_case("payload-bit-flip", lambda ctx, b: b[:-3] + bytes([b[-3] ^ 0x10]) + b[-2:],
              r"serialized state is corrupted \(checksum mismatch\)")
    blob_case("payload-garbage", lambda ctx, b: with_payload(b, bytes(range(256)) * 4),
              r"serialized state (cannot be decoded|has impossible phase)")
    blob_case("payload-zeros", lambda ctx, b: with_payload(b, bytes(len(b) - STATE_HEADER)),
              r"serialized state (cannot be decoded|has \d+ undecoded trailing bytes)")
    blob_case("payload-truncated", lambda ctx, b: with_payload(b, b[STATE_HEADER:-20]),
              r"serialized state cannot be decoded")
    blob_case("payload-trailing-bytes", lambda ctx, b: with_payload(b, b[STATE_HEADER:] + b"\0\0"),
              r"serialized state has 2 undecoded trailing bytes")
    for phase in ("fatal", "stepInProgress", "stepCanceled"):
        blob_case(f"phase-{phase}",
                  lambda ctx, b, phase=phase: with_payload(
                      b, bytes([PHASE_INDEX[phase]]) + b[STATE_HEADER + 1:]),
                  rf"serialized state has impossible phase {phase}")
    blob_case("phase-99", lambda ctx, b: with_payload(b, bytes([99]) + b[STATE_HEADER + 1:]),
              r"serialized state cannot be decoded")
    if key == "plant":
        def _max_step(value):
            def mutate(ctx, blob):
                payload = blob[STATE_HEADER:]
                # Sim { .., default_mu, max_step_s, soc_start, .. }: the three f64s in a row.
                needle = struct.pack("<3d", 0.9, 1e-3, 0.55)
                at = payload.find(needle)
                assert at > 0 and payload.count(needle) == 1
                patched = payload[:at + 8] + struct.pack("<d", value) + payload[at + 16:]
                return with_payload(blob, patched)
            return mutate

        def _step_after(inst, state):
            status = inst.call("fmi2SetFMUstate", state)
            assert status == OK
            inst.free_state(state)
            inst.step(0.01)
            return status_outcome(inst)

        for label, value in (("zero", 0.0), ("1e-300", 1e-300)):
            blob_case(f"crafted-max-step-{label}-then-step", _max_step(value),
                      r"fmi2(DeSerializeFMUstate|SetFMUstate|DoStep): ", timeout=5.0,
                      after=_step_after)

    @sc("round-trip-into-fresh-instance", "OK", None)
    def _round_trip(ctx):
        inst = reach(ctx, key, "stepComplete")
        assert inst.step(0.5) == OK
        blob = inst.serialize()
        fresh = ctx.fmu(key).instantiate()
        status = fresh.restore_blob(blob)
        assert fresh.phase() == "stepComplete"
        assert fresh.serialize() == blob, "re-serialization differs"
        assert fresh.step(0.01, t=0.5) == OK and inst.step(0.01) == OK
        assert fresh.outputs() == inst.outputs()
        fresh.free(), inst.free()
        return status_outcome(status, checks=4)

    @sc("restore-instantiated-state-after-steps", "OK", None)
    def _restore_early(ctx):
        inst = ctx.fmu(key).instantiate()
        early = inst.get_state()
        assert inst.initialize() == OK and inst.step(0.1) == OK
        status = inst.call("fmi2SetFMUstate", early)
        assert inst.phase() == "instantiated"
        assert inst.initialize() == OK and inst.step(0.1) == OK
        inst.free_state(early)
        inst.free()
        return status_outcome(status, checks=3)

    @sc("restore-in-error-state", "OK", None)
    def _restore_error(ctx):
        inst = reach(ctx, key, "error")
        good = ctx.fmu(key).instantiate()
        assert good.initialize() == OK
        blob = good.serialize()
        status = inst.restore_blob(blob)
        assert inst.phase() == "stepComplete" and inst.step(0.01) == OK
        good.free(), inst.free()
        return status_outcome(status, checks=2)

    @sc("many-states-freed-by-free-instance", "OK", None)
    def _many_states(ctx):
        """1000 FMU states alive, then the instance is freed (the importer's job is to free
        them; the instance does not own them, so they leak only if the importer forgets)."""
        inst = reach(ctx, key, "stepComplete")
        states = [inst.get_state() for _ in range(1000)]
        assert len({s.value for s in states}) == 1000
        statuses = {inst.free_state(s) for s in states}
        inst.free()
        return Outcome("/".join(STATUS_NAMES[s] for s in sorted(statuses)), checks=1000)


for _key in FMU_KEYS:
    _state_cases(_key)


# =================================================================================================
# Cases: logging, strings, status queries, unsupported functions, reset.
# =================================================================================================

def _misc_cases(key):
    def mc(label, expect, pattern=None):
        return case(f"{key}.misc.{label}", "misc", expect, pattern)

    @mc("types-platform-and-version", "default 2.0")
    def _inquiries(ctx):
        lib = ctx.fmu(key).lib
        return Outcome(f"{lib.fmi2GetTypesPlatform().decode()} {lib.fmi2GetVersion().decode()}")

    def logging_case(label, n, arr, expect, pattern):
        @mc(f"debug-logging-{label}", expect, pattern)
        def run(ctx):
            inst = reach(ctx, key, "stepComplete")
            inst.call("fmi2SetDebugLogging", 1, n, arr() if callable(arr) else arr)
            return status_outcome(inst)

    logging_case("unknown-category", 1, lambda: (fmi2String * 1)(b"logNonsense"), "Error",
                 r"fmi2SetDebugLogging: unknown log category 'logNonsense'; declared categories: "
                 r"logEvents, ")
    logging_case("null-category", 2, lambda: (fmi2String * 2)(b"logEvents", None), "Error",
                 r"fmi2SetDebugLogging: categories\[1\] is NULL")
    logging_case("null-array", 3, None, "Error",
                 r"fmi2SetDebugLogging: argument categories\[\] is NULL or misaligned")
    logging_case("non-utf8-category", 1, lambda: (fmi2String * 1)(b"log\xff"), "Error",
                 r"fmi2SetDebugLogging: categories\[0\] is not valid UTF-8")
    logging_case("no-categories", 0, None, "OK", None)
    logging_case("log-all", 1, lambda: (fmi2String * 1)(b"logAll"), "OK", None)

    string_var = next(v for v in MODELS[key][1] if v.type == "String"
                      and v.causality == "parameter")

    @mc("set-string-null-element", "Error", r"fmi2SetString: value\[0\] is NULL")
    def _null_string(ctx):
        inst = reach(ctx, key, "instantiated")
        inst.call("fmi2SetString", (fmi2ValueReference * 1)(string_var.vr), 1,
                  (fmi2String * 1)(None))
        return status_outcome(inst)

    @mc("set-string-non-utf8", "Error", r"fmi2SetString: value\[0\] is not valid UTF-8")
    def _bad_string(ctx):
        inst = reach(ctx, key, "instantiated")
        inst.set_value(string_var, b"\xff\xfe")
        return status_outcome(inst)

    @mc("get-string-pointers", "OK", None)
    def _get_strings(ctx):
        """Returned strings are valid NUL-terminated UTF-8, and stay so until the next call."""
        inst = ctx.fmu(key).instantiate()
        assert inst.initialize() == OK
        strings = [v for v in MODELS[key][1] if v.type == "String"]
        vr = (fmi2ValueReference * len(strings))(*[v.vr for v in strings])
        out = (fmi2String * len(strings))()
        status = inst.call("fmi2GetString", vr, len(strings), out)
        values = [s.decode() for s in out]
        for v, s in zip(strings, values):
            if v.start is not None:
                assert s == v.start, (v.name, s)
        assert inst.step(0.01) == OK
        assert [s.decode() for s in out] == values
        return status_outcome(status, checks=len(strings))

    def status_case(label, fn, kind, expect, pattern, state="stepComplete", value=None):
        @mc(f"{label}", expect, pattern)
        def run(ctx):
            inst = reach(ctx, key, state)
            ctype = {"fmi2GetStatus": fmi2Status, "fmi2GetRealStatus": fmi2Real,
                     "fmi2GetIntegerStatus": fmi2Integer, "fmi2GetBooleanStatus": fmi2Boolean,
                     "fmi2GetStringStatus": fmi2String}[fn]
            out = ctype()
            inst.call(fn, kind, byref(out) if value != "null" else None)
            return status_outcome(inst)

    disc = r": status \S+ is not available: "
    status_case("status-do-step", "fmi2GetStatus", DO_STEP_STATUS, "Discard",
                r"fmi2GetStatus" + disc + "steps are synchronous")
    status_case("status-kind-42", "fmi2GetStatus", 42, "Discard",
                r"fmi2GetStatus: status fmi2StatusKind\(42\) is not available")
    status_case("status-kind-negative", "fmi2GetRealStatus", -5, "Discard",
                r"fmi2GetRealStatus: status fmi2StatusKind\(-5\) is not available")
    status_case("real-status-last-successful-time", "fmi2GetRealStatus", LAST_SUCCESSFUL_TIME,
                "OK", None)
    status_case("real-status-terminated", "fmi2GetRealStatus", TERMINATED_KIND, "Discard",
                r"fmi2GetRealStatus" + disc)
    status_case("integer-status", "fmi2GetIntegerStatus", LAST_SUCCESSFUL_TIME, "Discard",
                r"fmi2GetIntegerStatus" + disc + "FMI 2.0 defines no Integer status")
    status_case("boolean-status-terminated", "fmi2GetBooleanStatus", TERMINATED_KIND, "OK", None)
    status_case("boolean-status-pending", "fmi2GetBooleanStatus", PENDING_STATUS, "Discard",
                r"fmi2GetBooleanStatus" + disc)
    status_case("string-status-pending", "fmi2GetStringStatus", PENDING_STATUS, "Discard",
                r"fmi2GetStringStatus" + disc + "steps are synchronous")
    for fn in ("fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
               "fmi2GetBooleanStatus", "fmi2GetStringStatus"):
        status_case(f"{fn[4:]}-null-value", fn, LAST_SUCCESSFUL_TIME, "Error",
                    rf"{fn}: argument value is NULL or misaligned", value="null")

    for fn, cap in (("fmi2GetDirectionalDerivative", "providesDirectionalDerivative=false"),
                    ("fmi2SetRealInputDerivatives", "canInterpolateInputs=false"),
                    ("fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0")):
        @mc(f"unsupported-{fn[4:]}", "Error",
            rf"{fn}: not supported by this FMU \({re.escape(cap)}\)")
        def _unsupported(ctx, fn=fn):
            inst = reach(ctx, key, "stepComplete")
            inv = Invoker(None)
            real = next(v for v in MODELS[key][1] if v.type == "Real")
            inv.vr[0] = real.vr
            args = list(inv.args(fn))
            args[1] = 1  # one value reference
            if fn == "fmi2GetDirectionalDerivative":
                args[3] = 1
            inst.call(fn, *args)
            return status_outcome(inst)

    @mc("reset-restores-start-values", "OK", None)
    def _reset(ctx):
        inst = reach(ctx, key, "stepComplete")
        tunable = next(v for v in MODELS[key][1] if v.type == "Real" and may_set(v, "stepComplete"))
        new = tunable.max if tunable.max is not None and tunable.max != tunable.start else 0.5
        assert inst.set(tunable.name, new) == OK
        for _ in range(10):
            assert inst.step(0.05) == OK
        status = inst.call("fmi2Reset")
        assert inst.phase() == "instantiated"
        assert inst.initialize() == OK
        assert inst.get(tunable.name) == tunable.start
        value = c_double()
        assert inst.call("fmi2GetRealStatus", LAST_SUCCESSFUL_TIME, byref(value)) == OK
        assert value.value == 0.0
        inst.free()
        return status_outcome(status, checks=4)

    @mc("terminate-then-read-outputs", "OK", None)
    def _terminated_reads(ctx):
        inst = reach(ctx, key, "terminated")
        status, values = inst.outputs()
        assert all(math.isfinite(x) for x in values.values())
        inst.free()
        return status_outcome(status)


for _key in FMU_KEYS:
    _misc_cases(_key)


# =================================================================================================
# Cases: memory stays bounded over repeated error paths.
# =================================================================================================

def _rss_kib() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


class _Mallinfo2(Structure):
    _fields_ = [(name, c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                                              "usmblks", "fsmblks", "uordblks", "fordblks",
                                              "keepcost")]


def _malloc_in_use() -> int:
    """Bytes allocated with malloc (glibc's mallinfo2: in use in the arenas, plus mmapped)."""
    libc = ctypes.CDLL(None)
    libc.mallinfo2.restype = _Mallinfo2
    info = libc.mallinfo2()
    return info.uordblks + info.hblkhd


#: The malloc count may grow by a constant few KiB in a round (the interpreter's own lists and
#: caches), but not by 16 bytes per repetition; the resident size is the coarse second check.
LEAK_BYTES_PER_REPETITION = 16
LEAK_CONSTANT_BYTES = 8192
LEAK_LIMIT_KIB = 1024


def _leak_case(key, label, body, n=400):
    @case(f"{key}.leak.{label}", "leak", "bounded", None, timeout=120.0)
    def run(ctx):
        for _ in range(n // 4):  # warm up allocator and caches
            body(ctx)
        LOG.lines.clear()
        rounds = []
        for _ in range(2):  # a leak grows in both rounds, a one-off growth in one only
            rss, heap = _rss_kib(), _malloc_in_use()
            for _ in range(n // 2):
                body(ctx)
                LOG.lines.clear()
            rounds.append((_malloc_in_use() - heap, _rss_kib() - rss))
        heap, rss = min(rounds)
        ok = (heap < LEAK_CONSTANT_BYTES + LEAK_BYTES_PER_REPETITION * n // 2
              and rss < LEAK_LIMIT_KIB)
        return Outcome("bounded" if ok else f"grew ({heap} bytes allocated, {rss} KiB resident)",
                       [f"over {n // 2} repetitions: malloc'd bytes {heap:+d}, resident "
                        f"{rss:+d} KiB (the smaller of two rounds)"],
                       n)


def _leak_cases(key):
    def failed_instantiate(ctx):
        inst = ctx.fmu(key).instantiate(guid=b"00000000-0000-8000-8000-000000000000")
        assert not inst.handle

    def instantiate_free(ctx):
        inst = ctx.fmu(key).instantiate()
        assert inst.initialize() == OK
        inst.free()

    def state_churn(ctx):
        if key not in _LEAK_INST:
            _LEAK_INST[key] = reach(ctx, key, "stepComplete")
        inst = _LEAK_INST[key]
        state = inst.get_state()
        blob = inst.serialize(state)
        status, other = inst.deserialize(blob)
        assert status == OK
        inst.free_state(other)
        inst.free_state(state)

    def rejected_calls(ctx):
        if key + "-calls" not in _LEAK_INST:
            _LEAK_INST[key + "-calls"] = reach(ctx, key, "stepComplete")
        inst = _LEAK_INST[key + "-calls"]
        inst.call("fmi2EnterInitializationMode")
        inst.get_values("Real", [4_000_000])
        inst.call("fmi2DoStep", -1.0, 0.01, 1)
        inst.deserialize(b"garbage" * 20)

    def failed_init(ctx):
        inst = ctx.fmu(key).instantiate()
        if key == "plant":
            inst.set("cycle", str(ctx.scratch / "missing.csv"))
        else:
            inst.set("tables_file", str(ctx.scratch / "missing.json"))
        inst.setup(), inst.enter()
        assert inst.exit() == ERROR
        inst.free()

    # Repetitions: many of the cheap bodies, fewer of those that build a plant or load the
    # controller's policy (about 20 ms each) or copy its 1-MB state.
    _leak_case(key, "failed-instantiate", failed_instantiate, n=1000)
    _leak_case(key, "instantiate-initialize-free", instantiate_free, n=200)
    _leak_case(key, "fmu-state-get-serialize-deserialize-free", state_churn, n=200)
    _leak_case(key, "rejected-calls", rejected_calls, n=2000)
    _leak_case(key, "failed-initialization", failed_init, n=200)


_LEAK_INST: dict = {}
for _key in FMU_KEYS:
    _leak_cases(_key)
