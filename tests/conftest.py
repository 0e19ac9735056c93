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
