"""The shipped shared libraries load on older Linux (docs/fmi2-glue.md, "Building for older
Linux"): scripts/build-fmus links them with cargo-zigbuild against glibc 2.28 (RHEL 8; Ubuntu
20.04 and Debian 11 have 2.31), so no symbol of a newer glibc may be needed. And the zig-linked
unwinder still catches a panic inside the glue: the FirstOrder test model of the glue, built the
same way, answers an injected panic with fmi2Fatal instead of taking the process down."""
import os
import pathlib
import re
import shutil
import subprocess
import sys
import zipfile

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parent.parent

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


def panic_status(library: str, directory: str) -> int:
    """The status of an fmi2DoStep into which FirstOrder (the glue's test model, built as
    `library`) injects a panic."""
    root = pathlib.Path(directory)
    (root / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(library, root / "binaries" / "linux64" / "FirstOrder.so")
    description = ROOT / "crates" / "fmi2-export" / "tests" / "data" / "FirstOrder.xml"
    shutil.copy(description, root / "modelDescription.xml")
    guid = re.search(r'guid="([^"]+)"', description.read_text()).group(1)
    fault_vr = 1  # the Integer input `fault` of tests/support/first_order.rs; 1 = panic
    fmu = FMU2Slave(guid=guid, unzipDirectory=str(root), modelIdentifier="FirstOrder",
                    instanceName="panicking")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.1)
    fmu.setInteger([fault_vr], [1])
    try:
        fmu.doStep(0.1, 0.1)
    except FMICallException as e:
        return e.status
    finally:
        fmu.freeInstance()
    return 0


def test_a_panic_in_a_zig_linked_library_is_caught(tmp_path):
    env = dict(os.environ, PATH=f"{ROOT / '.venv' / 'bin'}{os.pathsep}{os.environ['PATH']}")
    target_dir = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    subprocess.run(["cargo-zigbuild", "zigbuild", "--release", "--locked", "--quiet",
                    "--target", f"{TARGET}.2.28", "-p", "fmi2-export", "--example", "first_order"],
                   cwd=ROOT, env=env, check=True)
    library = f"{target_dir}/{TARGET}/release/examples/libfirst_order.so"
    assert max(glibc_versions(library)) <= OLDEST_GLIBC
    # In a fresh process, so that an abort fails this test instead of ending the session.
    done = subprocess.run([sys.executable, __file__, library, str(tmp_path / "fmu")], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"the process died ({done.returncode}): {done.stderr[-2000:]}"
    assert done.stdout.split()[-1] == "4", "fmi2Fatal, and the process lives on"


if __name__ == "__main__":
    print(panic_status(sys.argv[1], sys.argv[2]))
