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


# --- the coupled system: both FMUs, the SSP, the co-simulation scripts ---------------------------
# scripts/ is on sys.path (pytest.ini's pythonpath): the shared package hevtools (cosim,
# fmi_logger, summaries, docblock) and the scripts' own modules (compare, sweep, ...) import by name.


@pytest.fixture(scope="session")
def controller_fmu() -> pathlib.Path:
    """dist/HevController.fmu, built once per session by scripts/build-fmus."""
    subprocess.run([str(ROOT / "scripts" / "build-fmus"), "HevController"], cwd=ROOT, check=True)
    path = DIST / "HevController.fmu"
    assert path.is_file(), f"scripts/build-fmus did not write {path}"
    return path


@pytest.fixture(scope="session")
def system_fmus(plant_fmu, controller_fmu) -> tuple[pathlib.Path, pathlib.Path]:
    """(plant, controller) FMUs, both current."""
    return plant_fmu, controller_fmu


@pytest.fixture(scope="session")
def system_ssp(system_fmus) -> pathlib.Path:
    """dist/HevSystem.ssp, written by the SSP step of scripts/build-fmus from the current FMUs
    (the controller fixture's build ran last, with both FMUs in place)."""
    path = DIST / "HevSystem.ssp"
    assert path.is_file(), f"scripts/build-fmus did not write {path}"
    return path


def _import_script(name: str):
    import importlib

    return importlib.import_module(name)


#: Command lines that both co-simulation masters, scripts/cosim.py and hevcosim, refuse with exit
#: status 2, and the fragments that the message of each names.
BAD_COSIM_ARGS = [
    (["--strategy", "turbo"], ["unknown strategy 'turbo'", "baseline", "concurrent", "concurrent_sdp"]),
    (["--start-values", "no_such_variable=1"], ["no_such_variable", "neither HevPlant nor HevController"]),
    (["--start-values", "mu=abc"], ["mu", "is a Real", "'abc' is not a number"]),
    (["--start-values", "tsf=0.3"], ["tsf is an input of HevPlant driven by the HevController output"]),
    (["--start-values", "plant.soc=0.5"], ["soc", "output of the plant"]),
    (["--mu", "0.5", "--start-values", "mu=0.6"], ["mu is given twice"]),
    (["--mu", "5"], ["HevPlant rejected mu = 5.0"]),
    (["--stop-time", "5000"], ["past the end of the cycle (1874 s)"]),
    (["--output-interval", "0.015"], ["whole multiple of --step"]),
    (["--cycle", "no/such/cycle.csv"], ["cycle file 'no/such/cycle.csv' does not exist"]),
    (["--plant", "no-such.fmu"], ["no-such.fmu does not exist"]),
]


@pytest.fixture(scope="session")
def cosim():
    """The co-simulation master as a module: hevtools.cosim (scripts/hevtools/cosim.py)."""
    return _import_script("hevtools.cosim")


@pytest.fixture(scope="session")
def compare():
    """scripts/compare.py as a module."""
    return _import_script("compare")


@pytest.fixture(scope="session")
def fmu_dirs(tmp_path_factory) -> dict:
    """Both FMUs of dist/ extracted, {"plant": dir, "controller": dir}; scripts/build-fmus runs
    only when one is missing (the test step of scripts/test builds them before pytest)."""
    import zipfile

    dirs = {}
    for key, ident in (("plant", "HevPlant"), ("controller", "HevController")):
        fmu = DIST / f"{ident}.fmu"
        if not fmu.is_file():
            subprocess.run([str(ROOT / "scripts" / "build-fmus"), ident], cwd=ROOT, check=True)
        directory = tmp_path_factory.mktemp(ident)
        with zipfile.ZipFile(fmu) as z:
            z.extractall(directory)
        (directory / "binaries" / "linux64" / f"{ident}.so").chmod(0o755)
        dirs[key] = directory
    return dirs


# --- the native co-simulation master -------------------------------------------------------------
@pytest.fixture(scope="session")
def hevcosim_bin() -> pathlib.Path:
    """target/release/hevcosim, brought up to date once per session (a no-op after scripts/setup);
    always in the workspace's target/, whatever CARGO_TARGET_DIR says."""
    env = {k: v for k, v in os.environ.items() if k != "CARGO_TARGET_DIR"}
    subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "hevcosim"], cwd=ROOT, check=True,
                   env=env)
    path = RELEASE / "hevcosim"
    assert path.is_file(), f"cargo did not build {path}"
    return path


@pytest.fixture(scope="session")
def dist_fmus() -> tuple[pathlib.Path, pathlib.Path]:
    """(plant, controller) FMUs of dist/ as they are; scripts/build-fmus runs only when one is
    missing (the test step of scripts/test builds them before pytest). For tests that compare
    two masters on the same FMUs rather than test the FMUs' sources."""
    paths = []
    for ident in ("HevPlant", "HevController"):
        fmu = DIST / f"{ident}.fmu"
        if not fmu.is_file():
            subprocess.run([str(ROOT / "scripts" / "build-fmus"), ident], cwd=ROOT, check=True)
        paths.append(fmu)
    return paths[0], paths[1]


# --- Wine: the win64 binaries' tests (tests/test_windows.py, tests/test_hevcosim_win64.py) -------
WINE = pathlib.Path("/usr/lib/wine/wine64")


def windows_path(path) -> str:
    """The path as a Windows program under Wine sees it: Z: is the Unix root."""
    return "Z:" + str(path).replace("/", "\\")


def wine_env(prefix: pathlib.Path) -> dict:
    """The environment of a run under Wine in `prefix`: quiet, the test-only ProcessPrng stand-in
    of tests/wine/ taken over any builtin, and no offer to install Mono or Gecko."""
    return dict(os.environ, WINEPREFIX=str(prefix), WINEDEBUG="-all",
                WINEDLLOVERRIDES="bcryptprimitives=n,b;mscoree,mshtml=")


@pytest.fixture(scope="session")
def wine_prefix() -> pathlib.Path:
    """The Wine prefix of tests/wine/prefix (made once); Wine is required (./scripts/setup)."""
    if not WINE.is_file():
        pytest.fail(f"{WINE} not found: run ./scripts/setup (it installs Debian's wine64)")
    done = subprocess.run([str(ROOT / "tests" / "wine" / "prefix")], check=True,
                          capture_output=True, text=True)
    return pathlib.Path(done.stdout.strip())
