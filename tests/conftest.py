"""Shared fixtures of the Python tests: paths of the repository, its binaries and the shared data."""
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
RELEASE = ROOT / "target" / "release"
SHARED_CYCLES = ROOT.parent / "shared" / "cycles"


def binary(name: str) -> pathlib.Path:
    """A release binary of the workspace, built by scripts/setup."""
    path = RELEASE / name
    if not path.exists():
        subprocess.run(["cargo", "build", "--release", "-p", name], cwd=ROOT, check=True)
    return path


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def shared_cycles() -> pathlib.Path:
    if not SHARED_CYCLES.is_dir():
        pytest.skip(f"{SHARED_CYCLES} is not present on this machine")
    return SHARED_CYCLES


def run_json(cmd, **kw):
    """Runs a command that prints exactly one JSON object and returns it."""
    import json

    out = subprocess.run([str(c) for c in cmd], cwd=ROOT, check=True, capture_output=True, text=True, **kw)
    lines = [l for l in out.stdout.splitlines() if l.strip()]
    assert len(lines) == 1, f"expected one JSON line, got: {out.stdout!r}"
    return json.loads(lines[0])


os.environ.setdefault("PYTHONHASHSEED", "0")


# --- FMUs ---------------------------------------------------------------------------------------
DIST = pathlib.Path(os.environ.get("DIST_DIR", ROOT / "dist"))


@pytest.fixture(scope="session")
def plant_fmu() -> pathlib.Path:
    """dist/HevPlant.fmu, built once per session by scripts/build-fmus (which honours
    CARGO_TARGET_DIR and DIST_DIR), so the tests always see the current sources."""
    subprocess.run([str(ROOT / "scripts" / "build-fmus"), "HevPlant"], cwd=ROOT, check=True)
    path = DIST / "HevPlant.fmu"
    assert path.is_file(), f"scripts/build-fmus did not write {path}"
    return path


@pytest.fixture(scope="session")
def plant_dir(plant_fmu, tmp_path_factory) -> pathlib.Path:
    """The plant FMU extracted once, for tests that drive it through fmpy's FMU2Slave."""
    import fmpy

    directory = tmp_path_factory.mktemp("HevPlant")
    fmpy.extract(str(plant_fmu), str(directory))
    return directory
