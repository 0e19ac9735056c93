"""Importer-side checks of the FirstOrder example FMU with fmpy (run by fmu_roundtrip.sh).

Usage: python fmu_roundtrip.py LIBRARY.so MODEL_DESCRIPTION.xml INDEX.html OUT_DIR

1. validates the model description against fmpy's copy of the FMI 2.0 XSD (lxml);
2. zips modelDescription.xml, binaries/linux64/FirstOrder.so and documentation/index.html into
   OUT_DIR/FirstOrder.fmu;
3. runs fmpy's validate_fmu (the same check as `fmpy validate`);
4. simulates with fmpy.simulate_fmu and compares with the exact solution;
5. drives the FMU through fmpy's FMU2Slave wrapper: real variadic logging through fmpy's C
   logger proxy, an illegal call, FMU state serialization round trip, reset, a wrong GUID.

Prints one line per check and a closing "N passed, M failed" line; exits non-zero on failure.
"""

import math
import pathlib
import shutil
import sys
import zipfile
from ctypes import byref

import fmpy
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2Terminated,
    fmi2LastSuccessfulTime,
)
from fmpy.fmi1 import FMICallException
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu
from lxml import etree

results = []


def check(name, condition, detail=""):
    results.append(bool(condition))
    print(("ok     " if condition else "FAILED ") + name + ("" if condition else f": {detail}"))


def main():
    library, xml_path, html_path, out_dir = (pathlib.Path(a) for a in sys.argv[1:5])
    out_dir.mkdir(parents=True, exist_ok=True)

    # 1. XSD
    xsd = pathlib.Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    document = etree.parse(str(xml_path))
    valid = schema.validate(document)
    check("model description is valid against the FMI 2.0 XSD", valid, schema.error_log)

    # 2. zip
    fmu_path = out_dir / "FirstOrder.fmu"
    with zipfile.ZipFile(fmu_path, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(xml_path, "modelDescription.xml")
        z.write(library, "binaries/linux64/FirstOrder.so")
        z.write(html_path, "documentation/index.html")
        z.writestr("resources/readme.txt", "resources of the FirstOrder test FMU\n")

    # 3. fmpy validate
    problems = validate_fmu(str(fmu_path))
    check("fmpy validate finds no problems", problems == [], problems)

    md = read_model_description(str(fmu_path))
    guid = md.guid
    vrs = {v.name: v.valueReference for v in md.modelVariables}

    # 4. simulate (default experiment: 0..5 s, step 0.01)
    result = simulate_fmu(str(fmu_path), start_values={"k": 3.0, "u": 2.0, "tau": 0.5}, output=["y", "steps"])
    y_end = result["y"][-1]
    expected = 6.0 * (1.0 - math.exp(-5.0 / 0.5))
    check("fmpy simulate matches the exact solution", abs(y_end - expected) < 1e-9, f"{y_end} vs {expected}")
    check("fmpy simulate made 500 steps", result["steps"][-1] == 500, result["steps"][-1])

    # 5. FMU2Slave with a logger through fmpy's C proxy (it formats the variadic arguments).
    unzip_dir = out_dir / "unzipped"
    shutil.rmtree(unzip_dir, ignore_errors=True)
    fmpy.extract(str(fmu_path), str(unzip_dir))
    messages = []

    def logger(env, instance, status, category, message):
        messages.append((instance.decode(), status, category.decode(), message.decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(lambda n, s: None)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(lambda p: None)
    addLoggerProxy(byref(callbacks))

    def slave(guid_to_use):
        return FMU2Slave(
            guid=guid_to_use, unzipDirectory=str(unzip_dir), modelIdentifier="FirstOrder", instanceName="py"
        )

    fmu = slave(guid)
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    check(
        "instantiate logged the resource path converted from the URI",
        any("resources at Some(" in m[3] and str(unzip_dir / "resources") in m[3] for m in messages),
        messages,
    )
    try:
        fmu.doStep(0.0, 0.1)
        check("doStep before initialization fails", False, "no exception")
    except FMICallException as e:
        check("doStep before initialization fails with fmi2Error", e.status == 3, e.status)
    check(
        "the illegal call was logged, formatted, through the proxy",
        any(m[1] == 3 and "fmi2DoStep: illegal call sequence" in m[3] and m[0] == "py" for m in messages),
        messages[-3:],
    )
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for n in range(20):
        fmu.doStep(n * 0.05, 0.05)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    check("serialized state starts with the magic", blob[:8] == b"FMI2RSST", blob[:8])
    after = []
    for n in range(20, 40):
        fmu.doStep(n * 0.05, 0.05)
        after.append(fmu.getReal([vrs["y"]])[0])
    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    again = []
    for n in range(20, 40):
        fmu.doStep(n * 0.05, 0.05)
        again.append(fmu.getReal([vrs["y"]])[0])
    check("deserialized state continues bit-identically", after == again, (after[:2], again[:2]))
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    check("terminated flag is false", not fmu.getBooleanStatus(fmi2Terminated))
    check("last successful time is 2.0", abs(fmu.getRealStatus(fmi2LastSuccessfulTime) - 2.0) < 1e-12)
    fmu.terminate()
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    check("reset restarts from the start values", fmu.getInteger([vrs["steps"]])[0] == 0)
    check("strings come back", fmu.getString([vrs["label"]])[0] == b"first order")
    fmu.terminate()
    fmu.freeInstance()

    messages.clear()
    wrong = slave("00000000-0000-8000-8000-000000000000")
    try:
        wrong.instantiate(callbacks=callbacks)
        check("a wrong GUID is refused", False, "instantiated")
    except Exception:
        check("a wrong GUID is refused", True)
    check("the GUID mismatch was logged", any("GUID mismatch" in m[3] for m in messages), messages)

    passed = sum(results)
    failed = len(results) - passed
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
