"""The FMUs' Windows x64 binaries (binaries/win64/*.dll of dist/HevPlant.fmu and
dist/HevController.fmu) run under Wine and give the Linux results.

Both platforms are driven by the same small C importer, tests/c-importer/hev_import.c, built with
gcc for Linux (dlopen of the .so) and with mingw-w64 for Windows (LoadLibraryW of the .dll, run
by Debian's wine64 in the prefix of tests/wine/prefix), from the same plan file written here: the
same calls in the same order with the same values, the coupling of scripts/cosim.py (see the top
of hev_import.c). Each run records every Real, Integer and Boolean output every 1 s with %.17g,
which Python reads back exactly, and takes an FMU-state checkpoint mid-cycle (get, serialize,
deserialize, restore twice, replay, bit-identical or the importer fails).

Agreement, asserted for every recorded value: Integers and Booleans (gear, modes, engine on,
regeneration enabled, ...) equal, Reals within 1e-12 relative, |a - b| <= 1e-12 * max(|a|, |b|).
The one absolute floor: two values that are both at most ABS_FLOOR = 2**-1074 / 1e-12 (about
4.9e-312) in magnitude agree, because there the spacing of doubles (the smallest subnormal,
2**-1074) is itself more than 1e-12 of the value, so no two distinct doubles could meet the
relative bound; no physical quantity of the model is that small without being zero.

The two builds are expected to agree bit for bit, and do: both are compiled by the same LLVM
from the same sources, IEEE arithmetic without contraction, and the physics takes its
transcendental functions (the Magic Formula tyres' atan, sin, cos, tan; the battery's and the
driveline's exp, tanh) from the `libm` crate rather than from the platform's C library. That
is what makes the bound meaningful: while the DLLs imported atan, sin, cos, tan, tanh and exp
from msvcrt.dll (Wine's own under Wine, Microsoft's on Windows), the C libraries disagreed in the
last bit for 4 % (atan), 3 % (sin, cos), 10 % (tanh, up to 3 ulp) and 0.07 % (exp) of arguments
against Debian 12's glibc (measured over 10^6 arguments in [-20, 20]), and 1,460 (plant alone) to 20,458 (concurrent) of the 75,000 / 105,000 recorded
values differed, at rounding level but with values near a cancellation off by far more than
1e-12 relative (a PI driver output through zero 3e-10, a friction brake torque of 4e-15 N m
against -0): this test then fails, naming the values, as it should for a result that depends
on the platform.

Each comparison prints the number of values that differ at all (bit-wise), the largest relative
difference and the largest difference relative to the column's scale (its largest magnitude);
the figures are kept in target/c-importer/windows-report.json with the wall times.

The FMUs are built for the module (both platforms); a missing Wine or mingw-w64 is a failure
that points at ./scripts/setup.
"""
from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import json
import math
import os
import pathlib
import re
import shutil
import struct
import subprocess
import time
import urllib.parse
import xml.etree.ElementTree as ET
import zipfile

import pytest

from conftest import DIST, ROOT, WINE, windows_path, wine_env

MINGW_GCC = "x86_64-w64-mingw32-gcc"
IMPORTER_SOURCE = ROOT / "tests" / "c-importer" / "hev_import.c"
BUILD_DIR = ROOT / "target" / "c-importer"
REPORT = BUILD_DIR / "windows-report.json"
#: cargo's target directory, as scripts/cargo-win64 and cargo use it.
TARGET_DIR = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))

REL_TOL = 1e-12
#: Below this magnitude doubles cannot express a 1e-12 relative difference (module docstring).
ABS_FLOOR = 2.0**-1074 / REL_TOL
STEP_S = 0.01
RECORD_EVERY = 100  # steps: a row every 1 s
#: The FMU-state checkpoint of every run: saved at 900 s, replayed to 960 s.
CHECKPOINT = (900.0, 960.0)
RUN_TIMEOUT_S = 600

SSD_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
TYPES = {"Real": "real", "Integer": "int", "Enumeration": "int", "Boolean": "bool",
         "String": "string"}


# --- the FMUs, the SSP, the tools -----------------------------------------------------------------
@dataclasses.dataclass
class Variable:
    name: str
    vr: int
    causality: str
    kind: str  # real, int, bool, string


@dataclasses.dataclass
class Fmu:
    identifier: str
    directory: pathlib.Path
    guid: str
    variables: dict[str, Variable]
    default_stop: float | None

    @property
    def resources(self) -> pathlib.Path:
        return self.directory / "resources"

    def library(self, platform: str) -> pathlib.Path:
        if platform == "linux":
            return self.directory / "binaries" / "linux64" / f"{self.identifier}.so"
        return self.directory / "binaries" / "win64" / f"{self.identifier}.dll"

    def outputs(self) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == "output" and v.kind != "string"]


def read_fmu(identifier: str, directory: pathlib.Path) -> Fmu:
    root = ET.parse(directory / "modelDescription.xml").getroot()
    variables = {}
    for sv in root.find("ModelVariables"):
        typed = next(iter(sv))
        variables[sv.get("name")] = Variable(sv.get("name"), int(sv.get("valueReference")),
                                             sv.get("causality", "local"), TYPES[typed.tag])
    experiment = root.find("DefaultExperiment")
    stop = experiment.get("stopTime") if experiment is not None else None
    return Fmu(identifier, directory, root.get("guid"), variables,
               float(stop) if stop is not None else None)


def resource_uri(directory: pathlib.Path, platform: str) -> str:
    """The file URI of a folder: file:///abs/path on Linux, file:///Z:/abs/path under Wine."""
    quoted = urllib.parse.quote(str(directory))
    return f"file://{quoted}" if platform == "linux" else f"file:///Z:{quoted}"


def plan_path(path: pathlib.Path, platform: str) -> str:
    return str(path) if platform == "linux" else windows_path(path)


def quote_token(text: str) -> str:
    """A plan token: quoted when it has blanks or is empty (hev_import.c has no escapes)."""
    if '"' in text or "\n" in text:
        raise ValueError(f"{text!r} cannot be a plan token")
    return f'"{text}"' if (text == "" or any(c.isspace() for c in text) or text.startswith("#")) else text


def value_token(kind: str, value) -> str:
    if kind == "real":
        return repr(float(value))
    if kind == "int":
        return str(int(value))
    if kind == "bool":
        return "true" if str(value).strip().lower() in ("1", "true") else "false"
    return quote_token(str(value))


@dataclasses.dataclass
class Ssp:
    parameters: dict[str, dict[str, str]]  # component -> name -> value text
    connections: list[tuple[str, str, str, str]]  # (from comp, from var, to comp, to var)


def read_ssp(path: pathlib.Path) -> Ssp:
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    system = root.find("ssd:System", SSD_NS)
    parameters: dict[str, dict[str, str]] = {}
    for component in system.find("ssd:Elements", SSD_NS).findall("ssd:Component", SSD_NS):
        values = parameters.setdefault(component.get("name"), {})
        for p in component.iterfind(".//ssv:Parameter", SSD_NS):
            values[p.get("name")] = next(iter(p)).get("value")
    connections = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                    c.get("endConnector"))
                   for c in system.find("ssd:Connections", SSD_NS).findall("ssd:Connection", SSD_NS)]
    return Ssp(parameters, connections)


@dataclasses.dataclass
class Tools:
    tmp: pathlib.Path
    linux_importer: pathlib.Path
    windows_importer: pathlib.Path
    prefix: pathlib.Path


@dataclasses.dataclass
class Setup(Tools):
    fmus: dict[str, Fmu]  # "plant", "controller"
    ssp: Ssp


def build_importers() -> tuple[pathlib.Path, pathlib.Path]:
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    linux, windows = BUILD_DIR / "hev_import", BUILD_DIR / "hev_import.exe"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"]
    subprocess.run(["gcc", *flags, "-o", linux, IMPORTER_SOURCE, "-ldl", "-lm"], check=True)
    subprocess.run([MINGW_GCC, *flags, "-municode", "-o", windows, IMPORTER_SOURCE], check=True)
    return linux, windows


@pytest.fixture(scope="module")
def tools(tmp_path_factory, wine_prefix) -> Tools:
    """Both builds of the C importer (target/c-importer/) and the Wine prefix; mingw-w64 is
    required (./scripts/setup installs it)."""
    if shutil.which(MINGW_GCC) is None:
        pytest.fail(f"{MINGW_GCC} not found: run ./scripts/setup (it installs Debian's "
                    "gcc-mingw-w64-x86-64)")
    linux, windows = build_importers()
    return Tools(tmp_path_factory.mktemp("windows"), linux, windows, wine_prefix)


@pytest.fixture(scope="module")
def setup(system_fmus, system_ssp, tools) -> Setup:
    """The current FMUs and SSP (scripts/build-fmus, both platforms), extracted once, with the
    SSP's coupling and parameter values."""
    fmus = {}
    for key, path in zip(("plant", "controller"), system_fmus):
        identifier = path.stem
        with zipfile.ZipFile(path) as z:
            assert f"binaries/win64/{identifier}.dll" in z.namelist(), \
                f"scripts/build-fmus wrote {path} without binaries/win64/{identifier}.dll"
            directory = tools.tmp / identifier
            z.extractall(directory)
        (directory / "binaries" / "linux64" / f"{identifier}.so").chmod(0o755)
        fmus[key] = read_fmu(identifier, directory)
    return Setup(**dataclasses.asdict(tools), fmus=fmus, ssp=read_ssp(system_ssp))


# --- plans and runs -------------------------------------------------------------------------------
@dataclasses.dataclass
class Result:
    platform: str
    returncode: int
    stderr: str
    wall_s: float
    header: list[str] = dataclasses.field(default_factory=list)
    rows: list[list[str]] = dataclasses.field(default_factory=list)

    def log_lines(self) -> list[str]:
        """The FMUs' messages (the importer's logger lines)."""
        return [l for l in self.stderr.splitlines() if l.startswith("[")]


def run_plan(s: Tools, platform: str, plan: str, workdir: pathlib.Path) -> Result:
    """Writes `plan` and runs the importer of `platform` ("linux" or "wine") on it."""
    workdir.mkdir(parents=True, exist_ok=True)
    plan_file, out = workdir / f"{platform}.plan", workdir / f"{platform}.csv"
    plan_file.write_text(plan)
    if platform == "linux":
        cmd, env = [str(s.linux_importer), str(plan_file), str(out)], None
    else:
        cmd = [str(WINE), str(s.windows_importer), windows_path(plan_file), windows_path(out)]
        env = wine_env(s.prefix)
    # Output into files, not pipes: Wine's own processes (services.exe, explorer.exe, ...),
    # started with the first program of a session, inherit the standard handles and linger a
    # few seconds, so a pipe would reach end-of-file only then (2.6 s per run instead of 0.05).
    log = workdir / f"{platform}.stderr"
    start = time.perf_counter()
    with log.open("w") as err:
        done = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=err, stderr=subprocess.STDOUT,
                              env=env, timeout=RUN_TIMEOUT_S)
    result = Result(platform, done.returncode, log.read_text(errors="replace"),
                    time.perf_counter() - start)
    if out.is_file():
        with out.open(newline="") as f:
            table = list(csv.reader(f))
        if table:
            result.header, result.rows = table[0], table[1:]
    return result


def run_both(s: Tools, make_plan, workdir: pathlib.Path) -> dict[str, Result]:
    """The plan `make_plan(platform)` on Linux and under Wine, at the same time (2 cores)."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        futures = {p: pool.submit(run_plan, s, p, make_plan(p), workdir) for p in ("linux", "wine")}
        return {p: f.result() for p, f in futures.items()}


def load_lines(s: Setup, key: str, platform: str, name: str | None = None,
               resources: pathlib.Path | None = None) -> list[str]:
    fmu = s.fmus[key]
    return [f"load {name or key} {quote_token(plan_path(fmu.library(platform), platform))} "
            f"{fmu.guid} {quote_token(resource_uri(resources or fmu.resources, platform))}"]


def init_lines(s: Setup, key: str, values: dict[str, str], platform: str) -> list[str]:
    """setup, the start values (typed from the model description; a relative or built-in name for
    a String is passed as is, an absolute path in the platform's form), enter and exit."""
    fmu = s.fmus[key]
    lines = [f"setup {key} 0 -"]
    for name, value in values.items():
        v = fmu.variables[name]
        if v.kind == "string" and value.startswith("/"):
            value = plan_path(pathlib.Path(value), platform)
        lines.append(f"set {key} {v.kind} {v.vr} {value_token(v.kind, value)}")
    return lines + [f"enter-init {key}", f"exit-init {key}"]


def record_lines(s: Setup, keys) -> list[str]:
    return [f"record {key} {v.kind} {v.vr} {key}.{v.name}"
            for key in keys for v in s.fmus[key].outputs()]


def stop_time(s: Setup) -> float:
    """The end of the plant's default experiment, the FTP-75 (the SSP's cycle): 1874 s."""
    stop = s.fmus["plant"].default_stop
    assert stop is not None and stop > CHECKPOINT[1], stop
    return stop


def plant_alone_plan(s: Setup, platform: str) -> str:
    """The plant over its drive cycle with the SSP's plant parameters; its inputs (tsr, tsf,
    regen_enable, torque_reduction) keep their start values, the default run of
    docs/fmu-interface.md."""
    lines = ["# the plant alone over the FTP-75 (tests/test_windows.py)"]
    lines += load_lines(s, "plant", platform)
    lines += init_lines(s, "plant", s.ssp.parameters["plant"], platform)
    lines += record_lines(s, ["plant"])
    lines += [f"checkpoint {CHECKPOINT[0]!r} {CHECKPOINT[1]!r}",
              f"run 0.0 {stop_time(s)!r} {STEP_S!r} {RECORD_EVERY}",
              "terminate plant", "free plant"]
    return "\n".join(lines) + "\n"


def coupled_plan(s: Setup, platform: str, strategy: int, stop: float | None = None,
                 checkpoint: bool = True) -> str:
    """The pair as scripts/cosim.py runs it: both instantiated (plant first), each initialized
    with the SSP's parameter values (the controller's strategy replaced), the SSP's connections,
    the controller stepping first; to `stop` (default: the end of the cycle)."""
    lines = [f"# the coupled pair, strategy {strategy} (tests/test_windows.py)"]
    lines += load_lines(s, "plant", platform) + load_lines(s, "controller", platform)
    lines += init_lines(s, "plant", s.ssp.parameters["plant"], platform)
    lines += init_lines(s, "controller", {**s.ssp.parameters["controller"],
                                          "strategy": str(strategy)}, platform)
    for a, av, b, bv in s.ssp.connections:
        va, vb = s.fmus[a].variables[av], s.fmus[b].variables[bv]
        assert va.kind == vb.kind and va.causality == "output" and vb.causality == "input"
        lines.append(f"connect {a} {va.vr} {b} {vb.vr} {va.kind}")
    lines += record_lines(s, ["plant", "controller"])
    lines += ["order controller plant"]
    if checkpoint:
        lines.append(f"checkpoint {CHECKPOINT[0]!r} {CHECKPOINT[1]!r}")
    lines += [f"run 0.0 {stop if stop is not None else stop_time(s)!r} {STEP_S!r} {RECORD_EVERY}",
              "terminate controller", "terminate plant", "free controller", "free plant"]
    return "\n".join(lines) + "\n"


# --- comparison -----------------------------------------------------------------------------------
def bits(x: float) -> int:
    return struct.unpack("<q", struct.pack("<d", x))[0]


@dataclasses.dataclass
class Comparison:
    values: int = 0
    differing: int = 0  # bit-wise
    max_rel: float = 0.0
    worst: str = ""
    max_scaled: float = 0.0  # |a - b| / the column's scale
    failures: list[str] = dataclasses.field(default_factory=list)


def column_scales(results: list["Result"], header: list[str]) -> dict[str, float]:
    """The largest magnitude of each column over the runs."""
    scales = dict.fromkeys(header[1:], 0.0)
    for r in results:
        for row in r.rows:
            for column, text in zip(header[1:], row[1:]):
                scales[column] = max(scales[column], abs(float(text)))
    return scales


def compare_tables(linux: Result, wine: Result, kinds: dict[str, str]) -> Comparison:
    assert linux.header == wine.header, "the two runs recorded different columns"
    assert len(linux.rows) == len(wine.rows), (len(linux.rows), len(wine.rows))
    scales = column_scales([linux, wine], linux.header)
    c = Comparison()
    for a_row, b_row in zip(linux.rows, wine.rows):
        t = a_row[0]
        assert t == b_row[0], f"time {t} on Linux, {b_row[0]} under Wine"
        for column, a_text, b_text in zip(linux.header[1:], a_row[1:], b_row[1:]):
            c.values += 1
            if kinds[column] != "real":
                if a_text != b_text:
                    c.differing += 1
                    c.failures.append(f"{column} at t = {t}: {a_text} (Linux) != {b_text} (Wine)")
                continue
            a, b = float(a_text), float(b_text)
            if bits(a) == bits(b):
                continue
            c.differing += 1
            magnitude, diff = max(abs(a), abs(b)), abs(a - b)
            rel = diff / magnitude if magnitude > 0 else 0.0
            if math.isnan(a) or math.isnan(b):
                rel = diff = math.inf
            scale = scales[column]
            c.max_scaled = max(c.max_scaled, diff / scale if scale > 0 else math.inf)
            if rel > c.max_rel:
                c.max_rel, c.worst = rel, f"{column} at t = {t}: {a!r} (Linux), {b!r} (Wine)"
            if diff <= REL_TOL * magnitude or magnitude <= ABS_FLOOR:
                continue
            c.failures.append(f"{column} at t = {t}: {a!r} (Linux) vs {b!r} (Wine), relative "
                              f"{rel:.3g} ({diff / scale if scale else math.inf:.3g} of the "
                              f"column's largest magnitude {scale:.6g})")
    return c


def keep_report(name: str, entry: dict) -> None:
    report = {}
    if REPORT.is_file():
        try:
            report = json.loads(REPORT.read_text())
        except ValueError:
            report = {}
    report[name] = entry
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")


def check_runs(name: str, results: dict[str, Result], s: Setup, keys) -> Comparison:
    for platform, r in results.items():
        assert r.returncode == 0, (f"{name}: the importer failed on {platform} "
                                   f"({r.returncode}):\n{r.stderr[-3000:]}")
        assert "bit-identical" in r.stderr, f"{name}: no checkpoint replay on {platform}"
        assert r.rows, f"{name}: no rows on {platform}"
    kinds = {f"{key}.{v.name}": v.kind for key in keys for v in s.fmus[key].outputs()}
    c = compare_tables(results["linux"], results["wine"], kinds)
    loops = {p: re.findall(r"steps of .*, ([0-9.]+) s wall", r.stderr) for p, r in results.items()}
    entry = {"rows": len(results["linux"].rows), "values": c.values,
             "differing_bitwise": c.differing, "max_relative_difference": c.max_rel,
             "worst": c.worst, "max_difference_over_column_scale": c.max_scaled,
             "wall_s_linux": round(results["linux"].wall_s, 2),
             "wall_s_wine": round(results["wine"].wall_s, 2),
             "loop_wall_s_linux": float(loops["linux"][-1]), "loop_wall_s_wine": float(loops["wine"][-1])}
    keep_report(name, entry)
    print(f"\n{name}: {c.values} values in {entry['rows']} rows, {c.differing} differ bit-wise; "
          f"largest relative difference {c.max_rel:.3g}{' (' + c.worst + ')' if c.worst else ''}"
          f", largest over the column's scale {c.max_scaled:.3g}; wall {entry['wall_s_linux']} s "
          f"Linux, {entry['wall_s_wine']} s Wine (the loop: {entry['loop_wall_s_linux']} s, "
          f"{entry['loop_wall_s_wine']} s)")
    assert not c.failures, (f"{name}: {len(c.failures)} values disagree beyond {REL_TOL:g} "
                            "relative:\n" + "\n".join(c.failures[:20]))
    return c


def strategies(s: Setup) -> list[int]:
    """The controller's strategy codes, 0 up to the max its model description declares (as
    scripts/compare.py's runnable_strategies reads them)."""
    root = ET.parse(s.fmus["controller"].directory / "modelDescription.xml").getroot()
    sv = next(v for v in root.find("ModelVariables") if v.get("name") == "strategy")
    return list(range(int(next(iter(sv)).get("max")) + 1))


STRATEGY_NAMES = json.loads((ROOT / "data" / "cosim" / "constants.json").read_text())["strategies"]


# --- the tests ------------------------------------------------------------------------------------
def test_the_plant_alone_gives_the_linux_results_under_wine(setup):
    results = run_both(setup, lambda p: plant_alone_plan(setup, p), setup.tmp / "plant-alone")
    check_runs("plant alone, FTP-75", results, setup, ["plant"])


@pytest.mark.parametrize("strategy", range(len(STRATEGY_NAMES)),
                         ids=[f"{i}-{n}" for i, n in enumerate(STRATEGY_NAMES)])
def test_the_coupled_pair_gives_the_linux_results_under_wine(setup, strategy):
    assert strategies(setup) == list(range(len(STRATEGY_NAMES))), (
        "the controller's strategy codes and data/cosim/constants.json's names disagree")
    results = run_both(setup, lambda p: coupled_plan(setup, p, strategy),
                       setup.tmp / f"coupled-{strategy}")
    check_runs(f"coupled, FTP-75, strategy {strategy} {STRATEGY_NAMES[strategy]}", results, setup,
               ["plant", "controller"])


def test_the_c_importer_runs_the_co_simulation_of_cosim_py(setup, cosim):
    """The Linux importer's coupled run is scripts/cosim.py's, bit for bit (60 s, concurrent): so
    the runs compared above are the project's co-simulation, not another coupling."""
    horizon = 60.0
    plan = coupled_plan(setup, "linux", 3, stop=horizon, checkpoint=False)
    mine = run_plan(setup, "linux", plan, setup.tmp / "versus-cosim")
    assert mine.returncode == 0, mine.stderr[-3000:]
    parameters = {**setup.ssp.parameters["plant"], **setup.ssp.parameters["controller"],
                  "strategy": "3"}
    reference = cosim.run(cosim.RunConfig(
        plant=DIST / "HevPlant.fmu", controller=DIST / "HevController.fmu", step=STEP_S,
        output_interval=RECORD_EVERY * STEP_S, stop_time=horizon,
        start_values=parameters))
    table = reference.table
    assert len(mine.rows) == len(table["time"])
    plant_outputs = {v.name for v in setup.fmus["plant"].outputs()}
    compared = 0
    for i, column in enumerate(mine.header):
        if column == "time":
            name = "time"
        else:
            key, var = column.split(".", 1)
            # cosim.py's result table: the plant's outputs by name, then the controller's
            # (those it records), prefixed with controller_ where a plant output has the name.
            name = var if key == "plant" or var not in plant_outputs else f"controller_{var}"
        if name not in table:
            assert key == "controller", f"cosim.py's table lacks the plant output {var}"
            continue
        got = [float(row[i]) for row in mine.rows]
        assert [bits(float(x)) for x in table[name]] == [bits(x) for x in got], column
        compared += 1
    assert compared >= len(plant_outputs) + 1
    print(f"\nthe C importer (Linux) and cosim.py agree bit for bit on {compared} columns x "
          f"{len(mine.rows)} rows over {horizon:g} s")


def first_order_libraries() -> dict[str, pathlib.Path]:
    """The FirstOrder example of the glue as a cdylib for each platform, built (or found up to
    date) by cargo: scripts/cargo-win64 for Windows, cargo for Linux."""
    builds = {
        "wine": ([str(ROOT / "scripts" / "cargo-win64")],
                 TARGET_DIR / "win64" / "x86_64-pc-windows-gnu" / "release" / "examples" / "first_order.dll"),
        "linux": (["cargo"], TARGET_DIR / "release" / "examples" / "libfirst_order.so"),
    }
    libraries = {}
    for platform, (cargo, library) in builds.items():
        command = cargo + ["build", "--release", "--quiet", "-p", "fmi2-export", "--example",
                           "first_order"]
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
        assert done.returncode == 0 and library.is_file(), (
            f"no build of the FirstOrder example at {library}: {' '.join(command)} failed "
            f"(for Windows it needs the toolchain of ./scripts/setup):\n{done.stderr[-2000:]}")
        libraries[platform] = library
    return libraries


def test_an_injected_panic_is_fatal_under_wine_and_the_process_lives_on(setup):
    """FirstOrder, the glue's test model (tests/test_glibc.py injects the same panic on Linux):
    fault = 1 makes the next step panic; the DLL answers fmi2Fatal, and the importer, the host
    process, goes on to free the instance, load a second one and run it, as on Linux."""
    libraries = first_order_libraries()
    description = ROOT / "crates" / "fmi2-export" / "tests" / "data" / "FirstOrder.xml"
    guid = ET.parse(description).getroot().get("guid")
    workdir = setup.tmp / "first-order"
    resources = workdir / "resources"
    resources.mkdir(parents=True, exist_ok=True)
    fault_vr, y_vr, steps_vr = 1, 5, 0  # Integer input fault, Real output y, Integer output steps

    def plan(platform: str) -> str:
        lib = quote_token(plan_path(libraries[platform], platform))
        uri = quote_token(resource_uri(resources, platform))
        return "\n".join([
            f"load fo {lib} {guid} {uri}", "setup fo 0 -", "enter-init fo", "exit-init fo",
            "step fo 0 0.1", f"set fo int {fault_vr} 1", "expect fo fatal", "step fo 0.1 0.1",
            "free fo",
            f"load again {lib} {guid} {uri}", "setup again 0 -", "enter-init again",
            "exit-init again", f"record again real {y_vr} y", f"record again int {steps_vr} steps",
            "run 0 1 0.1 1", "terminate again", "free again"]) + "\n"

    results = run_both(setup, plan, workdir)
    fatal = {}
    for platform, r in results.items():
        assert r.returncode == 0, (f"{platform}: the importer died or failed ({r.returncode}):\n"
                                   f"{r.stderr[-3000:]}")
        assert "returned fmi2Fatal (4), as expected" in r.stderr, r.stderr
        lines = [l for l in r.log_lines() if l.startswith("[fo] fatal logStatusFatal:")]
        assert lines and "injected panic at t = 0.1" in lines[0], r.stderr
        assert [row[2] for row in r.rows] == [str(i) for i in range(11)], "the second instance ran"
        fatal[platform] = lines
    assert fatal["wine"] == fatal["linux"]
    assert results["wine"].rows == results["linux"].rows
    print(f"\nFirstOrder: {fatal['wine'][0]!r} under Wine as on Linux; the importer went on and "
          f"exited 0 ({results['wine'].wall_s:.2f} s under Wine)")


def normalized(lines: list[str], paths: dict[str, str]) -> list[str]:
    """Log lines with the given folders (Unix and Windows spellings) replaced by their labels
    and path separators made /, so that only the text is compared."""
    out = []
    for line in lines:
        for path, label in sorted(paths.items(), key=lambda p: -len(p[0])):
            windows = windows_path(pathlib.Path(path))
            # as written and with / for \, in both letter cases of Z:
            for form in (windows, windows.replace("\\", "/")):
                line = line.replace(form, label).replace("z" + form[1:], label)
            line = line.replace(path, label)
        out.append(line.replace("\\", "/"))
    return out


def error_case(s: Setup, case: str, platform: str, workdir: pathlib.Path) -> str:
    plant = s.fmus["plant"]
    if case == "missing-resource-directory":
        return "\n".join(["expect plant null"] + load_lines(
            s, "plant", platform, resources=workdir / "no-such-directory")) + "\n"
    if case in ("http-resource-uri", "relative-resource-uri"):
        uri = "http://example.org/resources" if case == "http-resource-uri" else "resources"
        return "\n".join(["expect plant null",
                          f"load plant {quote_token(plan_path(plant.library(platform), platform))} "
                          f"{plant.guid} {uri}"]) + "\n"
    cycle = {"missing-cycle-relative": "no_such_cycle.csv",
             "missing-cycle-absolute": str(workdir / "no_such_cycle.csv")}[case]
    v = plant.variables["cycle"]
    if cycle.startswith("/"):
        cycle = plan_path(pathlib.Path(cycle), platform)
    return "\n".join(load_lines(s, "plant", platform) + [
        "setup plant 0 -", f"set plant string {v.vr} {quote_token(cycle)}", "enter-init plant",
        "expect plant error", "exit-init plant", "free plant"]) + "\n"


ERROR_CASES = ["missing-resource-directory", "http-resource-uri", "relative-resource-uri",
               "missing-cycle-relative", "missing-cycle-absolute"]


@pytest.mark.parametrize("case", ERROR_CASES)
def test_bad_resources_and_missing_files_give_the_linux_errors_under_wine(setup, case):
    workdir = setup.tmp / f"error-{case}"
    results = run_both(setup, lambda p: error_case(setup, case, p, workdir), workdir)
    paths = {str(setup.fmus["plant"].resources): "<RESOURCES>", str(workdir): "<WORKDIR>"}
    logs = {}
    for platform, r in results.items():
        assert r.returncode == 0, f"{platform} ({r.returncode}):\n{r.stderr[-3000:]}"
        assert "as expected" in r.stderr, r.stderr
        logs[platform] = normalized(r.log_lines(), paths)
        assert any(" error " in l for l in logs[platform]), f"no error logged on {platform}: {r.stderr}"
    print(f"\n{case}: {logs['linux']}")
    assert logs["wine"] == logs["linux"], f"Linux: {logs['linux']}\nWine:  {logs['wine']}"


BAD_PLANS = [
    # (id, plan, exit status, what stderr says)
    ("unknown-command", "load a lib guid uri\nfly a\n", 2, ":2: unknown command 'fly'"),
    ("unclosed-quote", 'load a "lib guid uri\n', 2, ":1: a quoted token is not closed"),
    ("not-a-number", "load a lib guid uri\nsetup a zero -\n", 2,
     ":2: START 'zero' is not a finite number"),
    ("unknown-instance", "# first\nsetup b 0 -\n", 2, ":2: no instance 'b' is loaded before this line"),
    ("long-line", "# " + "x" * 5000 + "\n", 2, ":1: line longer than 4095 bytes"),
    ("missing-arguments", "load a lib guid\n", 2,
     ":1: load takes 4 arguments: load NAME LIBRARY GUID RESOURCE_URI"),
]


@pytest.mark.parametrize("plan, status, message", [p[1:] for p in BAD_PLANS],
                         ids=[p[0] for p in BAD_PLANS])
def test_the_importer_refuses_a_bad_plan_naming_the_line(tools, plan, status, message):
    """Nothing runs (the plan is checked whole first): one message with the line number, exit 2."""
    results = run_both(tools, lambda p: plan, tools.tmp / "bad-plans")
    for platform, r in results.items():
        assert r.returncode == status, f"{platform}: {r.returncode}: {r.stderr}"
        assert message in r.stderr and r.stderr.count("\n") == 1, f"{platform}: {r.stderr}"


def test_a_library_that_is_no_fmu_is_refused_naming_what_is_missing(tools):
    """A library without the FMI functions (libm; the Wine stand-in DLL), and one that does not
    exist, under both loaders."""
    libraries = {"linux": pathlib.Path("/lib/x86_64-linux-gnu/libm.so.6"),
                 "wine": ROOT / "target" / "wine" / "bcryptprimitives.dll"}
    for platform, library in libraries.items():
        assert library.is_file(), library
        r = run_plan(tools, platform, f"load a {plan_path(library, platform)} guid -\n",
                     tools.tmp / "not-an-fmu")
        assert r.returncode == 1, r.stderr
        assert "lacks 34 of the 34 FMI 2.0 functions: fmi2GetTypesPlatform fmi2GetVersion" in r.stderr, r.stderr
    r = run_plan(tools, "wine", f"load a {windows_path(tools.tmp / 'no-such.dll')} guid -\n",
                 tools.tmp / "no-library")
    assert r.returncode == 1 and "failed: GetLastError() = 126" in r.stderr, r.stderr
    r = run_plan(tools, "linux", f"load a {tools.tmp / 'no-such.so'} guid -\n",
                 tools.tmp / "no-library")
    assert r.returncode == 1 and "dlopen(" in r.stderr and "No such file" in r.stderr, r.stderr


def test_the_comparison_counts_every_bit_and_fails_beyond_the_bound():
    """The comparison itself, on made-up rows: a last-bit change is counted and passes, 1e-11
    relative fails, an Integer differing by one fails, two subnormals pass by the floor."""
    def table(*values) -> Result:
        return Result("x", 0, "", 0.0, ["time", "r", "i"], [["0", v, "3"] for v in values])

    kinds = {"r": "real", "i": "int"}
    one_ulp = repr(math.nextafter(1.0, 2.0))
    c = compare_tables(table("1.0", "5e-320"), table(one_ulp, "7e-320"), kinds)
    assert (c.values, c.differing, c.failures) == (4, 2, [])
    assert 0.2 < c.max_rel < 0.3, c.max_rel  # the subnormals', agreeing by the floor
    c = compare_tables(table("1.0"), table(repr(1.0 + 1e-11)), kinds)
    assert len(c.failures) == 1 and "relative 1e-11" in c.failures[0]
    other = table("1.0")
    other.rows[0][2] = "4"
    assert len(compare_tables(table("1.0"), other, kinds).failures) == 1
