"""One FMI logger callback for the whole process, for the masters and tests that drive FMUs
through fmpy.

fmpy formats an FMU's variadic log message in a native proxy, which forwards it to a single
global Python callback: the one registered last in the process, whichever instance logs
(fmpy/logging/logging.c, ``addLoggerProxy``). A callback freed while it is registered leaves
that global dangling, and the next message of any FMU in the process jumps into freed memory:
a crash, long after the run that registered it, in code that never saw it. So the callback here
is created once and lives as long as the process; each caller gets its own callback table, whose
``componentEnvironment`` says which sink a message goes to. Messages of instances made without
one of these tables (fmpy's default callbacks) are printed as fmpy prints them."""
import ctypes
import itertools
import threading
from typing import Callable

from fmpy import calloc, free
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy

#: A sink takes (instance name, status, category, message), the texts decoded.
Sink = Callable[[str, int, str, str], None]

_sinks: dict[int, Sink] = {}
_lock = threading.Lock()
_keys = itertools.count(1)


def _text(raw: bytes | None) -> str:
    return raw.decode("utf-8", "replace") if raw else ""


def _dispatch(env, instance, status, category, message) -> None:
    with _lock:
        sink = _sinks.get(env) if env else None
    if sink is None:
        printLogMessage(env, instance, status, category, message)
    else:
        sink(_text(instance), status, _text(category), _text(message))


# Module globals: never freed while the process runs (see the module's docstring).
#: The one logger callback. A table of another ctypes declaration of the FMI types takes it as
#: ``ctypes.cast(LOGGER, ThatLoggerType)`` and then goes through ``addLoggerProxy`` as well.
LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def add_sink(sink: Sink) -> int:
    """Routes the messages of instances whose componentEnvironment is the returned key to
    `sink`, until ``drop_sink(key)``."""
    key = next(_keys)
    with _lock:
        _sinks[key] = sink
    return key


def drop_sink(key: int) -> None:
    with _lock:
        _sinks.pop(key, None)


class Callbacks:
    """An fmi2CallbackFunctions table whose messages go to `sink`. Pass ``table`` to
    ``FMU2Slave.instantiate(callbacks=...)`` and keep this object until the instances made
    with it are freed; ``close()`` (or the end of a ``with`` block) then drops the sink."""

    def __init__(self, sink: Sink):
        self.key = add_sink(sink)
        self.table = fmi2CallbackFunctions()
        self.table.logger = LOGGER
        self.table.allocateMemory = _ALLOCATE
        self.table.freeMemory = _FREE
        self.table.componentEnvironment = ctypes.c_void_p(self.key)
        # Registers LOGGER (the same object every time) and puts fmpy's formatting proxy in
        # the table.
        addLoggerProxy(ctypes.byref(self.table))

    def close(self) -> None:
        drop_sink(self.key)

    def __enter__(self) -> "Callbacks":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()
