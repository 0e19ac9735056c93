"""The FMI 2.0 C API for ctypes (fmi2TypesPlatform.h, fmi2FunctionTypes.h): the types, the status
and status-kind constants, the callback structure, the prototypes of the 34 Co-Simulation
functions, and a loader that declares them on an FMU binary.

Shared by the tests that call an FMU's binary directly rather than through fmpy
(tests/test_bad_inputs.py and its cases, tests/test_plant_fmu_calls.py).
"""
from __future__ import annotations

import ctypes
from ctypes import (CFUNCTYPE, POINTER, Structure, c_char, c_char_p, c_double, c_int, c_size_t,
                    c_uint, c_void_p)

fmi2Component = c_void_p
fmi2ComponentEnvironment = c_void_p
fmi2FMUstate = c_void_p
fmi2ValueReference = c_uint
fmi2Real = c_double
fmi2Integer = c_int
fmi2Boolean = c_int
fmi2Char = c_char
fmi2String = c_char_p
fmi2Byte = c_char
fmi2Status = c_int  # enum
fmi2Type = c_int  # enum
fmi2StatusKind = c_int  # enum

STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
DO_STEP_STATUS, PENDING_STATUS, LAST_SUCCESSFUL_TIME, TERMINATED_KIND = range(4)

# The logger is variadic in C; ctypes cannot receive variadic arguments, so the callback is
# declared with the fixed arguments only and fmpy's native proxy (fmpy.logging.addLoggerProxy)
# formats the message before calling it.
fmi2CallbackLogger = CFUNCTYPE(None, fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                               fmi2String)
fmi2CallbackAllocateMemory = CFUNCTYPE(c_void_p, c_size_t, c_size_t)
fmi2CallbackFreeMemory = CFUNCTYPE(None, c_void_p)
fmi2StepFinished = CFUNCTYPE(None, fmi2ComponentEnvironment, fmi2Status)


class fmi2CallbackFunctions(Structure):
    _fields_ = [("logger", fmi2CallbackLogger),
                ("allocateMemory", fmi2CallbackAllocateMemory),
                ("freeMemory", fmi2CallbackFreeMemory),
                ("stepFinished", fmi2StepFinished),
                ("componentEnvironment", fmi2ComponentEnvironment)]


_VR = POINTER(fmi2ValueReference)
#: name: (restype, argtypes), in the order of fmi2FunctionTypes.h (the 34 CS functions).
PROTOTYPES: dict[str, tuple] = {
    "fmi2GetTypesPlatform": (c_char_p, []),
    "fmi2GetVersion": (c_char_p, []),
    "fmi2SetDebugLogging": (fmi2Status, [fmi2Component, fmi2Boolean, c_size_t, POINTER(fmi2String)]),
    "fmi2Instantiate": (fmi2Component, [fmi2String, fmi2Type, fmi2String, fmi2String,
                                         POINTER(fmi2CallbackFunctions), fmi2Boolean, fmi2Boolean]),
    "fmi2FreeInstance": (None, [fmi2Component]),
    "fmi2SetupExperiment": (fmi2Status, [fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                         fmi2Boolean, fmi2Real]),
    "fmi2EnterInitializationMode": (fmi2Status, [fmi2Component]),
    "fmi2ExitInitializationMode": (fmi2Status, [fmi2Component]),
    "fmi2Terminate": (fmi2Status, [fmi2Component]),
    "fmi2Reset": (fmi2Status, [fmi2Component]),
    "fmi2GetReal": (fmi2Status, [fmi2Component, _VR, c_size_t, POINTER(fmi2Real)]),
    "fmi2GetInteger": (fmi2Status, [fmi2Component, _VR, c_size_t, POINTER(fmi2Integer)]),
    "fmi2GetBoolean": (fmi2Status, [fmi2Component, _VR, c_size_t, POINTER(fmi2Boolean)]),
    "fmi2GetString": (fmi2Status, [fmi2Component, _VR, c_size_t, POINTER(fmi2String)]),
    "fmi2SetReal": (fmi2Status, [fmi2Component, _VR, c_size_t, POINTER(fmi2Real)]),
    "fmi2SetInteger": (fmi2Status, [fmi2Component, _VR, c_size_t, POINTER(fmi2Integer)]),
    "fmi2SetBoolean": (fmi2Status, [fmi2Component, _VR, c_size_t, POINTER(fmi2Boolean)]),
    "fmi2SetString": (fmi2Status, [fmi2Component, _VR, c_size_t, POINTER(fmi2String)]),
    "fmi2GetFMUstate": (fmi2Status, [fmi2Component, POINTER(fmi2FMUstate)]),
    "fmi2SetFMUstate": (fmi2Status, [fmi2Component, fmi2FMUstate]),
    "fmi2FreeFMUstate": (fmi2Status, [fmi2Component, POINTER(fmi2FMUstate)]),
    "fmi2SerializedFMUstateSize": (fmi2Status, [fmi2Component, fmi2FMUstate, POINTER(c_size_t)]),
    "fmi2SerializeFMUstate": (fmi2Status, [fmi2Component, fmi2FMUstate, POINTER(fmi2Byte),
                                           c_size_t]),
    "fmi2DeSerializeFMUstate": (fmi2Status, [fmi2Component, POINTER(fmi2Byte), c_size_t,
                                             POINTER(fmi2FMUstate)]),
    "fmi2GetDirectionalDerivative": (fmi2Status, [fmi2Component, _VR, c_size_t, _VR, c_size_t,
                                                  POINTER(fmi2Real), POINTER(fmi2Real)]),
    "fmi2SetRealInputDerivatives": (fmi2Status, [fmi2Component, _VR, c_size_t,
                                                 POINTER(fmi2Integer), POINTER(fmi2Real)]),
    "fmi2GetRealOutputDerivatives": (fmi2Status, [fmi2Component, _VR, c_size_t,
                                                  POINTER(fmi2Integer), POINTER(fmi2Real)]),
    "fmi2DoStep": (fmi2Status, [fmi2Component, fmi2Real, fmi2Real, fmi2Boolean]),
    "fmi2CancelStep": (fmi2Status, [fmi2Component]),
    "fmi2GetStatus": (fmi2Status, [fmi2Component, fmi2StatusKind, POINTER(fmi2Status)]),
    "fmi2GetRealStatus": (fmi2Status, [fmi2Component, fmi2StatusKind, POINTER(fmi2Real)]),
    "fmi2GetIntegerStatus": (fmi2Status, [fmi2Component, fmi2StatusKind, POINTER(fmi2Integer)]),
    "fmi2GetBooleanStatus": (fmi2Status, [fmi2Component, fmi2StatusKind, POINTER(fmi2Boolean)]),
    "fmi2GetStringStatus": (fmi2Status, [fmi2Component, fmi2StatusKind, POINTER(fmi2String)]),
}
#: The functions that take an instance (all but the two inquiries and fmi2Instantiate).
INSTANCE_FUNCTIONS = [n for n in PROTOTYPES
                      if n not in ("fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate")]

_LIBRARIES: dict[str, ctypes.CDLL] = {}


def load_library(path) -> ctypes.CDLL:
    """The FMU binary with every function's prototype declared (loaded once per path)."""
    key = str(path)
    if key not in _LIBRARIES:
        lib = ctypes.CDLL(key)
        for name, (restype, argtypes) in PROTOTYPES.items():
            function = getattr(lib, name)
            function.restype = restype
            function.argtypes = argtypes
        _LIBRARIES[key] = lib
    return _LIBRARIES[key]
