"""The shipped shared libraries load on older Linux (docs/fmi2-glue.md, "Building for older
Linux"): scripts/build-fmus links them with cargo-zigbuild against glibc 2.28 (RHEL 8; Ubuntu
20.04 and Debian 11 have 2.31), so no symbol of a newer glibc may be needed. And the zig-linked
unwinder still catches a panic inside the glue: the FirstOrder test model of the glue, built the
same way, answers an injected panic with fmi2Fatal instead of taking the process down."""
import os
import re
import shutil
import subprocess
import zipfile

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from conftest import ROOT

OLDEST_GLIBC = (2, 28)
TARGET = "x86_64-unknown-linux-gnu"


def glibc_versions(library) -> set[tuple[int, ...]]:
    """The GLIBC_x.y symbol versions the library's dynamic symbol table refers to."""
    table = subprocess.run(["objdump", "-T", str(library)], check=True, capture_output=True,
                           text=True).stdout
    return {tuple(int(p) for p in v.split(".")) for v in re.findall(r"GLIBC_([0-9.]+)", table)}


def exported_functions(library) -> set[str]:
    table = subprocess.run(["nm", "-D", "--defined-only", str(library)], check=True,
                           capture_output=True, text=True).stdout
    return {line.split()[-1] for line in table.splitlines() if line.strip()}


@pytest.mark.parametrize("which", ["plant", "controller"])
def test_the_shipped_library_needs_no_glibc_newer_than_2_28(which, system_fmus, tmp_path):
    fmu = system_fmus[0 if which == "plant" else 1]
    identifier = fmu.stem
    with zipfile.ZipFile(fmu) as z:
        library = tmp_path / f"{identifier}.so"
        library.write_bytes(z.read(f"binaries/linux64/{identifier}.so"))
    versions = glibc_versions(library)
    assert versions, "the library links against glibc"
    newest = max(versions)
    assert newest <= OLDEST_GLIBC, f"{identifier}.so needs GLIBC_{'.'.join(map(str, newest))}"
    functions = exported_functions(library)
    assert len(functions) == 34 and all(f.startswith("fmi2") for f in functions)


def test_a_panic_in_a_zig_linked_library_is_caught(tmp_path):
    env = dict(os.environ, PATH=f"{ROOT / '.venv' / 'bin'}{os.pathsep}{os.environ['PATH']}")
    target_dir = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    subprocess.run(["cargo-zigbuild", "zigbuild", "--release", "--locked", "--quiet",
                    "--target", f"{TARGET}.2.28", "-p", "fmi2-export", "--example", "first_order"],
                   cwd=ROOT, env=env, check=True)
    library = f"{target_dir}/{TARGET}/release/examples/libfirst_order.so"
    assert max(glibc_versions(library)) <= OLDEST_GLIBC
    (tmp_path / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(library, tmp_path / "binaries" / "linux64" / "FirstOrder.so")
    description = ROOT / "crates" / "fmi2-export" / "tests" / "data" / "FirstOrder.xml"
    shutil.copy(description, tmp_path / "modelDescription.xml")
    guid = re.search(r'guid="([^"]+)"', description.read_text()).group(1)
    fault_vr = 1  # the Integer input `fault` of tests/support/first_order.rs; 1 = panic
    fmu = FMU2Slave(guid=guid, unzipDirectory=str(tmp_path), modelIdentifier="FirstOrder",
                    instanceName="panicking")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.1)
    fmu.setInteger([fault_vr], [1])
    with pytest.raises(FMICallException) as raised:
        fmu.doStep(0.1, 0.1)
    assert raised.value.status == 4, "fmi2Fatal, and the process lives on"
    fmu.freeInstance()
