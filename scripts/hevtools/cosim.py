"""Coupled co-simulation of HevPlant.fmu and HevController.fmu (FMI 2.0 Co-Simulation).

Both FMUs are driven call by call through fmpy's ``FMU2Slave`` (fmpy raises on an error status),
each extracted once to a temporary folder that is removed at the end. The coupling is
Gauss-Seidel at every communication point t (step h, 10 ms by default)::

    plant outputs at t -> controller inputs -> controller doStep(t, h)
    -> controller outputs -> plant inputs (held over [t, t + h]) -> plant doStep(t, h)

so the controller sees the plant at t and the plant uses the commands computed from it, with no
delay of one step. The run writes

- ``result.csv``: ``time``, every plant output (the running figures such as ``mean_slip`` and
  ``fuel_consumption`` included) and every controller output, every ``--output-interval``
  seconds (a multiple of the step; 0.1 s by default). The controller's outputs in the row at
  time t are the commands applied by the plant from t on (in the last row: those held over the
  last step). The controller's ``mode`` (the commanded mode) is written as ``controller_mode``,
  next to the plant's ``mode`` (the realised one). Booleans are written as 0/1.
- ``summary.json``: the figures of the run (see :func:`summarize`), among them

  * ``mean_slip_pct``: SPEC 9, the time average over the communication points t_1 .. t_N with
    v > 1 m/s of (|s_front| + |s_rear|) / 2 x 100, from the 10 ms samples
    (``mean_slip_pct_plant`` is the plant's own running figure, integrated at its internal step);
  * ``mean_rrsr_slip_pct``: the time average over the same samples of |RRSR - 0.5| x 100, the
    wheel slip of thesis eq. 2.16 from the plant's ``rrsr`` output (eq. 2.15);
  * ``slip_power_loss_j``: the plant's ``slip_power_loss`` at the end, the integral of
    sum_axles F_x (w r - v) dt = F_x v s dt, the energy slip costs;
  * ``regulated_slip`` (:data:`REGULATED_SLIP`, "rrsr") and ``regulated_slip_pct``: the name and
    mean of the slip quantity the stability control regulates (here ``mean_rrsr_slip_pct``);
  * ``speed_rms_error_kmh``: RMS of reference_speed - vehicle_speed over t_1 .. t_N;
  * ``fuel_l_per_100km_raw``: fuel mass / density / distance;
  * ``fuel_l_per_100km``: the same, SOC-corrected (below);
  * ``wall_s``: wall time of the run (extraction, instantiation, initialization, the loop; not
    the writing of the files), ``realtime_factor`` = simulated time / ``wall_s``, and
    ``loop_wall_s`` for the stepping loop alone.

SOC correction
--------------
A run that ends with more (less) energy in the battery than it started with has burnt more
(less) fuel than a charge-neutral run would. The correction charges or credits the net battery
energy change dE (the plant's ``battery_energy_change``, J, stored energy at the end minus at the
start, from the battery's open-circuit-voltage curve) at one fixed equivalence factor k::

    fuel_kg_corrected  = fuel_kg - k * dE
    fuel_l_per_100km   = fuel_kg_corrected / fuel_density_kg_per_l / (distance_km / 100)

with the plant's fuel density (its ``fuel_density``, the vehicle file's).

k is the slope d(fuel_kg)/d(dE) of the SAE J1711-style linear fit of fuel mass against dE over
runs of the baseline controller on FTP-75 from several initial SOCs (the reference method; the
corrected figure is the fit's value at dE = 0). The same k serves every strategy and cycle so
that strategies compare on one scale. Its value, :data:`SOC_CORRECTION_KG_PER_J`, and how it was
obtained are recorded below and in docs/results.md; ``scripts/compare.py --soc-fit`` repeats the
fit per strategy and cycle as a cross-check.

Usage
-----
::

    scripts/cosim.py --strategy concurrent                      # FTP-75, results in out/cosim/
    scripts/cosim.py --cycle udds --strategy em_only --mu 0.5 --out /tmp/run
    scripts/cosim.py --stop-time 60 --start-values slip_cr=0.02 body_mass=900

As a module (``scripts/`` on the path: the scripts there and the tests have it)::

    from hevtools import cosim
    result = cosim.run(cosim.RunConfig(cycle="ftp75", strategy=3, stop_time=60.0))
    result.summary["fuel_l_per_100km"], result.table["vehicle_speed"]
"""
from __future__ import annotations

import argparse
import collections
import ctypes
import dataclasses
import json
import math
import os
import pathlib
import sys
import tempfile
import time
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

from . import fmi_logger

#: The repository (this file is scripts/hevtools/cosim.py).
ROOT = pathlib.Path(__file__).resolve().parents[2]
DIST = ROOT / "dist"
DEFAULT_PLANT = DIST / "HevPlant.fmu"
DEFAULT_CONTROLLER = DIST / "HevController.fmu"

#: The master's constants, one file for both masters (crates/hevcosim compiles it in):
#: data/cosim/constants.json. Its ``strategies`` entry is generated from the controller library's
#: declaration of the names (``hev_control::Strategy::NAMES``).
CONSTANTS_PATH = ROOT / "data" / "cosim" / "constants.json"
CONSTANTS: dict = json.loads(CONSTANTS_PATH.read_text())

#: Strategy names in the order of the controller's ``strategy`` parameter (0 .. 5).
STRATEGIES: tuple[str, ...] = tuple(CONSTANTS["strategies"])

#: Prefix of the controller's Real outputs that report a rule's active time, s (the summary's
#: ``rule_active_s`` has one entry per such output, named by the rest of its name).
RULE_ACTIVE_PREFIX: str = CONSTANTS["rule_active_prefix"]

#: Plant outputs sampled at every communication point besides the coupled ones (for the
#: summary's slips, speed error and SOC), in this order after the coupled outputs (a name that is
#: already coupled is not repeated). Which outputs are coupled the model descriptions say
#: (:func:`coupling`).
SAMPLED_PLANT_OUTPUTS: tuple[str, ...] = tuple(CONSTANTS["sampled_plant_outputs"])
#: Controller Real outputs recorded at every communication point (after the ones that drive the
#: plant, where those are not among them).
CONTROLLER_REAL_OUTPUTS: tuple[str, ...] = tuple(CONSTANTS["controller_real_outputs"])
#: Controller Integer outputs recorded at every communication point.
CONTROLLER_INTEGER_OUTPUTS: tuple[str, ...] = tuple(CONSTANTS["controller_integer_outputs"])

#: Speed above which a sample counts for the mean slip (SPEC 9), m/s.
SLIP_SPEED_MIN_M_PER_S: float = CONSTANTS["slip_speed_min_m_per_s"]
#: The slip quantity the stability control regulates: "rrsr", thesis eq. 2.16's wheel slip
#: RRSR - 0.5 (the summary's ``regulated_slip_pct`` is then ``mean_rrsr_slip_pct``; "tyre" would
#: be SPEC 9's mean tyre slip ``mean_slip_pct``).
REGULATED_SLIP: str = CONSTANTS["regulated_slip"]
KMH_PER_MPS: float = CONSTANTS["kmh_per_mps"]

#: SOC-correction equivalence factor k, kg of fuel per J of net battery energy change: the
#: least-squares slope of fuel_kg against battery_energy_change over the baseline on FTP-75
#: (10 ms step, mu 0.9) from soc_init 0.45, 0.50, 0.55, 0.60, 0.65
#: (``scripts/compare.py --cycle ftp75 --soc-fit 0.45 0.5 0.6 0.65``): 5.553e-8 kg/J, i.e. 55.5 g
#: of fuel (2.39 MJ at 43 MJ/kg) per MJ stored. EM only, VSC only and concurrent give the same
#: slope; the SDP policy's is 78.5 g/MJ. See docs/results.md, "SOC correction".
SOC_CORRECTION_KG_PER_J: float = CONSTANTS["soc_correction_kg_per_j"]

#: Names of the controller's ``mode`` and ``em_mode`` codes (for the time-in-mode figures).
CONTROLLER_MODES: tuple[str, ...] = tuple(CONSTANTS["controller_modes"])
EM_MODES: tuple[str, ...] = tuple(CONSTANTS["em_modes"])

#: The summary's keys that every run has, printed on stdout at the end of a run.
SUMMARY_KEYS: tuple[str, ...] = tuple(CONSTANTS["summary_keys"])


class UsageError(ValueError):
    """Bad input from the user (an option, a start value, a value an FMU rejects): exit code 2."""


class CosimError(RuntimeError):
    """An FMU failed during the run: names the FMU, the function, the time and its log."""


@dataclasses.dataclass(frozen=True)
class Coupling:
    """The connections of the plant and controller, in the model descriptions' order of the
    inputs: the system's one coupling rule is that every input of one FMU is driven by the
    output of the same name and type of the other (crates/hevcosim/src/coupling.rs and
    scripts/build-ssp.py apply the same rule)."""

    plant_to_controller: tuple[str, ...]
    controller_to_plant_real: tuple[str, ...]
    controller_to_plant_boolean: tuple[str, ...]


def coupling(plant_name: str, plant_md, controller_name: str, controller_md) -> Coupling:
    """The coupling of two model descriptions (fmpy's); an input without an output of the same
    name and type in the other FMU is an error naming it."""
    fmus = {plant_name: plant_md, controller_name: controller_md}
    variables = {name: {v.name: v for v in md.modelVariables} for name, md in fmus.items()}

    def driven(fmu: str, driver: str, kind: str) -> tuple[str, ...]:
        names = []
        for v in fmus[fmu].modelVariables:
            if v.causality != "input" or v.type != kind:
                continue
            o = variables[driver].get(v.name)
            if o is None or o.causality != "output" or o.type != kind:
                raise CosimError(f"{fmu} input {v.name!r} has no {driver} output of the same "
                                 "name and type to drive it")
            names.append(v.name)
        return tuple(names)

    for fmu, driver, kinds in ((controller_name, plant_name, ("Real",)),
                               (plant_name, controller_name, ("Real", "Boolean"))):
        for v in fmus[fmu].modelVariables:
            if v.causality == "input" and v.type not in kinds:
                raise CosimError(f"{fmu} input {v.name!r} is of a type the coupling with "
                                 f"{driver} does not carry")
    return Coupling(driven(controller_name, plant_name, "Real"),
                    driven(plant_name, controller_name, "Real"),
                    driven(plant_name, controller_name, "Boolean"))


@dataclasses.dataclass
class RunConfig:
    """What to simulate. ``start_values`` maps a variable name (optionally ``plant.NAME`` or
    ``controller.NAME``) to its value as text or number; it is applied after the dedicated
    fields (``cycle``, ``strategy``, ``mu``, ``soc_init``), which must not repeat it."""

    plant: pathlib.Path = DEFAULT_PLANT
    controller: pathlib.Path = DEFAULT_CONTROLLER
    cycle: str | None = None
    strategy: int | str | None = None
    mu: float | None = None
    soc_init: float | None = None
    step: float = 0.01
    output_interval: float = 0.1
    stop_time: float | None = None
    start_time: float = 0.0
    start_values: Mapping[str, object] = dataclasses.field(default_factory=dict)
    soc_correction_kg_per_j: float = SOC_CORRECTION_KG_PER_J


@dataclasses.dataclass
class RunResult:
    """A finished run: the summary, the recorded table (column -> array, every output interval)
    and the per-step samples (column -> array at t_0 .. t_N, every communication point)."""

    summary: dict
    table: dict[str, np.ndarray]
    samples: dict[str, np.ndarray]


def strategy_code(value: int | str) -> int:
    """The controller's ``strategy`` code of a name in ``STRATEGIES`` (hyphens and case are
    ignored) or of a number below ``len(STRATEGIES)``."""
    text = str(value).strip().lower().replace("-", "_")
    if text in STRATEGIES:
        return STRATEGIES.index(text)
    if text.isdigit() and int(text) < len(STRATEGIES):
        return int(text)
    raise UsageError(
        f"unknown strategy {value!r}: use one of {', '.join(STRATEGIES)} or 0-{len(STRATEGIES) - 1}")


def cycle_name(cycle: str) -> str:
    """A short name of a plant ``cycle`` value: the name itself, or a CSV path's stem."""
    return pathlib.Path(cycle).stem if ("/" in cycle or cycle.lower().endswith(".csv")) else cycle


def resolve_cycle(cycle: str) -> str:
    """A cycle given on the command line: a built-in name is passed on as is; a path (with a
    separator or a .csv suffix) is made absolute from the working directory and must exist,
    since the plant would otherwise read a relative path from its resources folder."""
    if "/" not in cycle and not cycle.lower().endswith(".csv"):
        return cycle
    path = pathlib.Path(cycle).expanduser()
    if not path.is_file():
        raise UsageError(f"cycle file {cycle!r} does not exist")
    return str(path.resolve())


# --- FMU access ---------------------------------------------------------------------------------


STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")


class _LogRouter:
    """The FMI log of one run's instances, filed under each instance's name. Its callback table
    (``fmi_logger.Callbacks``) routes the messages of this run's instances here alone, and must
    outlive them: the FMUs call it until they are freed."""

    def __init__(self) -> None:
        self.logs: dict[str, collections.deque[str]] = {}
        self.callbacks = fmi_logger.Callbacks(self._log)

    def log_of(self, instance: str) -> collections.deque[str]:
        return self.logs.setdefault(instance, collections.deque(maxlen=20))

    def _log(self, instance: str, status: int, category: str, text: str) -> None:
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        self.log_of(instance).append(f"[{label}] {category}: {text}")


class _Fmu:
    """One extracted, instantiated FMU with its model description and a log of its messages."""

    def __init__(self, label: str, fmu_path: pathlib.Path, workdir: pathlib.Path,
                 router: _LogRouter):
        if not fmu_path.is_file():
            raise UsageError(f"{label} FMU {fmu_path} does not exist (build it with scripts/build-fmus)")
        self.label = label
        self.path = fmu_path
        try:
            self.md = read_model_description(str(fmu_path))
        except Exception as e:  # noqa: BLE001 - fmpy raises several kinds
            raise UsageError(f"{label} FMU {fmu_path} cannot be read: {e}") from None
        if self.md.coSimulation is None:
            raise UsageError(f"{label} FMU {fmu_path} has no Co-Simulation interface")
        self.name = self.md.coSimulation.modelIdentifier
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.callbacks = router.callbacks.table
        self.log = router.log_of(label)
        self.instantiated = False
        self.initialized = False
        self.failed = False
        directory = workdir / self.name
        extract(str(fmu_path), str(directory))
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=str(directory),
                               modelIdentifier=self.name, instanceName=label)

    def instantiate(self) -> None:
        try:
            self.slave.instantiate(callbacks=self.callbacks, loggingOn=False)
        except Exception as e:  # noqa: BLE001 - fmpy raises a bare Exception on NULL
            raise CosimError(f"{self.name}: fmi2Instantiate failed ({e}): {self.last_log()}") from e
        self.instantiated = True

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def last_log(self) -> str:
        return "; ".join(self.log) if self.log else "(no log message)"

    def free(self) -> None:
        """Terminates (when initialized and healthy) and frees the instance, or only unloads the
        library when it was never instantiated; never raises."""
        if not self.instantiated:
            try:
                self.slave.freeLibrary()
            except Exception:  # noqa: BLE001
                pass
            return
        try:
            if self.initialized and not self.failed:
                self.slave.terminate()
        except Exception:  # noqa: BLE001 - freeing must go on
            pass
        try:
            self.slave.freeInstance()
        except Exception:  # noqa: BLE001
            pass
        self.instantiated = False


def _parse_value(variable, text: object, origin: str):
    """A start value as the variable's type (from the model description)."""
    kind = variable.type
    name = variable.name
    if kind == "String":
        return str(text)
    if kind == "Boolean":
        if isinstance(text, bool):
            return text
        t = str(text).strip().lower()
        if t in ("1", "true", "yes", "on"):
            return True
        if t in ("0", "false", "no", "off"):
            return False
        raise UsageError(f"{origin}: {name} is a Boolean; {text!r} is not true/false/1/0")
    if kind == "Integer" or kind == "Enumeration":
        try:
            value = float(text)
        except (TypeError, ValueError):
            raise UsageError(f"{origin}: {name} is an Integer; {text!r} is not a number") from None
        if not value.is_integer():
            raise UsageError(f"{origin}: {name} is an Integer; {text!r} is not a whole number")
        return int(value)
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise UsageError(f"{origin}: {name} is a Real; {text!r} is not a number") from None
    if not math.isfinite(value):
        raise UsageError(f"{origin}: {name} = {text!r} is not a finite number")
    return value


def _settable(variable) -> bool:
    return variable.causality in ("parameter", "input")


def route_start_values(values: Mapping[str, object], plant_vars: Mapping, controller_vars: Mapping,
                       origin: str = "start value") -> tuple[dict, dict]:
    """Splits ``values`` into (plant, controller) start values by the FMU that has each variable
    as a parameter or an input, converted to the variable's type. ``plant.NAME`` and
    ``controller.NAME`` pick the FMU explicitly. Unknown, ambiguous or non-settable names and
    malformed values raise :class:`UsageError` naming the variable."""
    plant: dict = {}
    controller: dict = {}
    for key, text in values.items():
        target = None
        name = key
        if key.startswith("plant."):
            target, name = "plant", key[len("plant."):]
        elif key.startswith("controller."):
            target, name = "controller", key[len("controller."):]
        in_plant = name in plant_vars and _settable(plant_vars[name])
        in_controller = name in controller_vars and _settable(controller_vars[name])
        if target == "plant" and not in_plant or target == "controller" and not in_controller:
            where = plant_vars if target == "plant" else controller_vars
            if name in where:
                raise UsageError(f"{origin} {key!r}: {name} is a {where[name].causality} of the "
                                 f"{target}, not a parameter or input")
            raise UsageError(f"{origin} {key!r}: the {target} has no variable {name!r}")
        if target is None:
            if in_plant and in_controller:
                raise UsageError(f"{origin} {key!r}: both FMUs have {name!r}; write plant.{name} or "
                                 f"controller.{name}")
            if not in_plant and not in_controller:
                for label, where in (("plant", plant_vars), ("controller", controller_vars)):
                    if name in where:
                        raise UsageError(f"{origin} {key!r}: {name} is a {where[name].causality} of "
                                         f"the {label}, not a parameter or input")
                raise UsageError(f"{origin} {key!r}: neither HevPlant nor HevController has a "
                                 f"variable {name!r}")
            target = "plant" if in_plant else "controller"
        variables = plant_vars if target == "plant" else controller_vars
        (plant if target == "plant" else controller)[name] = _parse_value(
            variables[name], text, f"{origin} {key!r}")
    return plant, controller


def _apply_start_values(fmu: _Fmu, values: Mapping[str, object]) -> None:
    """Sets start values by type, turning an FMU's rejection into a :class:`UsageError`."""
    for name, value in values.items():
        v = fmu.variables[name]
        try:
            if v.type == "Real":
                fmu.slave.setReal([v.valueReference], [float(value)])
            elif v.type in ("Integer", "Enumeration"):
                fmu.slave.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                fmu.slave.setBoolean([v.valueReference], [bool(value)])
            else:
                fmu.slave.setString([v.valueReference], [str(value)])
        except FMICallException as e:
            raise UsageError(f"{fmu.name} rejected {name} = {value!r}: {fmu.last_log()}") from e


def _initialize(fmu: _Fmu, start_time: float, values: Mapping[str, object]) -> None:
    fmu.slave.setupExperiment(startTime=start_time)
    _apply_start_values(fmu, values)
    try:
        fmu.slave.enterInitializationMode()
        fmu.slave.exitInitializationMode()
    except FMICallException as e:
        fmu.failed = True
        raise UsageError(f"{fmu.name}: {e.function} failed at initialization (status {e.status}): "
                         f"{fmu.last_log()}") from e
    fmu.initialized = True


def _steps(start: float, stop: float, step: float) -> int:
    """Number of communication steps from start to stop (the last one may be shorter)."""
    n = (stop - start) / step
    rounded = round(n)
    return rounded if abs(n - rounded) <= 1e-9 * max(1.0, n) else math.ceil(n)


# --- the run ------------------------------------------------------------------------------------


def run(config: RunConfig, progress: Callable[[float, float], None] | None = None) -> RunResult:
    """Runs the coupled co-simulation described by ``config``. ``progress(t, stop)`` is called
    about every 5 % of the horizon. Raises :class:`UsageError` for bad input and
    :class:`CosimError` when an FMU fails; both FMUs are freed and their folder removed."""
    wall_start = time.perf_counter()
    if not (config.step > 0 and math.isfinite(config.step)):
        raise UsageError(f"--step {config.step}: must be a positive number of seconds")
    if not (config.output_interval > 0 and math.isfinite(config.output_interval)):
        raise UsageError(f"--output-interval {config.output_interval}: must be positive")
    every = round(config.output_interval / config.step)
    if every < 1 or abs(every * config.step - config.output_interval) > 1e-9 * config.output_interval:
        raise UsageError(f"--output-interval {config.output_interval} must be a whole multiple of "
                         f"--step {config.step}")

    # The dedicated options become start values; --start-values must not repeat them.
    dedicated: dict[str, object] = {}
    if config.cycle is not None:
        dedicated["cycle"] = resolve_cycle(config.cycle)
    if config.strategy is not None:
        dedicated["strategy"] = strategy_code(config.strategy)
    if config.mu is not None:
        dedicated["mu"] = config.mu
    if config.soc_init is not None:
        dedicated["soc_init"] = config.soc_init
    for key in config.start_values:
        bare = key.split(".", 1)[1] if key.startswith(("plant.", "controller.")) else key
        if bare in dedicated:
            raise UsageError(f"{bare} is given twice: by its own option and by --start-values")
    # The controller's `strategy` also takes the names.
    values = dict(config.start_values)
    for key in ("strategy", "controller.strategy"):
        if key in values and not str(values[key]).strip().lstrip("+-").replace(".", "", 1).isdigit():
            values[key] = strategy_code(values[key])
    config = dataclasses.replace(config, start_values=values)

    with tempfile.TemporaryDirectory(prefix="hev-cosim-") as workdir:
        router = _LogRouter()
        fmus: list[_Fmu] = []
        try:
            plant = _Fmu("plant", pathlib.Path(config.plant), pathlib.Path(workdir), router)
            fmus.append(plant)
            controller = _Fmu("controller", pathlib.Path(config.controller), pathlib.Path(workdir),
                              router)
            fmus.append(controller)
            plant_values, controller_values = route_start_values(
                {**dedicated, **config.start_values}, plant.variables, controller.variables)
            links = coupling(plant.name, plant.md, controller.name, controller.md)
            coupled = [(plant.name, n, controller.name) for n in plant_values
                       if n in links.controller_to_plant_real + links.controller_to_plant_boolean]
            coupled += [(controller.name, n, plant.name) for n in controller_values
                        if n in links.plant_to_controller]
            if coupled:
                fmu, name, source = coupled[0]
                raise UsageError(f"start value {name!r}: {name} is an input of {fmu} driven by the "
                                 f"{source} output of the same name; it takes no start value here")
            return _run(config, plant, controller, links, plant_values, controller_values,
                        every, wall_start, progress)
        finally:
            for fmu in reversed(fmus):
                fmu.free()
            router.callbacks.close()


def _run(config: RunConfig, plant: _Fmu, controller: _Fmu, links: Coupling, plant_values: dict,
         controller_values: dict, every: int, wall_start: float,
         progress: Callable[[float, float], None] | None) -> RunResult:
    """Instantiates, initializes and steps the two FMUs (see :func:`run`)."""
    t0 = float(config.start_time)
    h = float(config.step)

    plant.instantiate()
    controller.instantiate()
    _initialize(plant, t0, plant_values)
    _initialize(controller, t0, controller_values)

    # --- value references, cached once, and preallocated ctypes buffers ----------------------
    pv = plant.variables
    # The sampled outputs (coupled, then the other sampled ones) lead plant_real_out.
    sampled = list(links.plant_to_controller) + [
        n for n in SAMPLED_PLANT_OUTPUTS if n not in links.plant_to_controller]
    for name in sampled:
        if name not in pv or pv[name].causality != "output":
            raise CosimError(f"{plant.name} has no output {name!r} to sample")
    plant_real_out = sampled + [
        v.name for v in plant.md.modelVariables
        if v.causality == "output" and v.type == "Real" and v.name not in sampled]
    plant_int_out = [v.name for v in plant.md.modelVariables
                     if v.causality == "output" and v.type in ("Integer", "Enumeration")]
    plant_bool_out = [v.name for v in plant.md.modelVariables
                      if v.causality == "output" and v.type == "Boolean"]

    def vrs(fmu: _Fmu, names: Sequence[str]):
        return (fmi2ValueReference * len(names))(*[fmu.vr(n) for n in names])

    n_pr = len(plant_real_out)
    n_in = len(links.plant_to_controller)
    # The controller's recorded Real outputs: those that drive the plant first.
    controller_real_out = list(links.controller_to_plant_real) + [
        n for n in CONTROLLER_REAL_OUTPUTS if n not in links.controller_to_plant_real]
    controller_bool_out = links.controller_to_plant_boolean
    p_r_vr = vrs(plant, plant_real_out)
    p_r = (fmi2Real * n_pr)()
    p_i_vr = vrs(plant, plant_int_out)
    p_i = (fmi2Integer * max(1, len(plant_int_out)))()
    p_b_vr = vrs(plant, plant_bool_out)
    p_b = (fmi2Boolean * max(1, len(plant_bool_out)))()
    c_in_vr = vrs(controller, links.plant_to_controller)
    c_r_vr = vrs(controller, controller_real_out)
    c_r = (fmi2Real * len(controller_real_out))()
    c_b_vr = vrs(controller, controller_bool_out)
    c_b = (fmi2Boolean * len(controller_bool_out))()
    c_i_vr = vrs(controller, CONTROLLER_INTEGER_OUTPUTS)
    c_i = (fmi2Integer * len(CONTROLLER_INTEGER_OUTPUTS))()
    p_in_r_vr = vrs(plant, links.controller_to_plant_real)
    p_in_b_vr = vrs(plant, controller_bool_out)
    n_c_to_p = len(links.controller_to_plant_real)
    n_c_r = len(controller_real_out)
    n_c_b = len(controller_bool_out)
    n_c_i = len(CONTROLLER_INTEGER_OUTPUTS)
    n_p_i, n_p_b = len(plant_int_out), len(plant_bool_out)
    p_r_np = np.ctypeslib.as_array(p_r)
    p_i_np = np.ctypeslib.as_array(p_i)
    p_b_np = np.ctypeslib.as_array(p_b)
    c_r_np = np.ctypeslib.as_array(c_r)
    c_b_np = np.ctypeslib.as_array(c_b)
    c_i_np = np.ctypeslib.as_array(c_i)

    duration = plant.slave.getReal([plant.vr("cycle_duration")])[0]
    stop = float(config.stop_time) if config.stop_time is not None else t0 + duration
    if not math.isfinite(stop) or stop <= t0:
        raise UsageError(f"--stop-time {config.stop_time}: must be after the start time {t0}")
    if stop > t0 + duration * (1 + 1e-12) + 1e-9:
        raise UsageError(f"--stop-time {stop:g} s is past the end of the cycle ({duration:g} s)")
    n_steps = _steps(t0, stop, h)
    n_rows = n_steps // every + 1 + (1 if n_steps % every else 0)

    # Per-step samples (t_0 .. t_N): the coupled plant outputs and reference speed, the commands.
    n_fine = len(sampled)
    fine = np.empty((n_steps + 1, n_fine))
    fine_c = np.empty((n_steps + 1, n_c_r))
    fine_ci = np.empty((n_steps + 1, n_c_i), dtype=np.int32)
    fine_cb = np.empty((n_steps + 1, n_c_b), dtype=np.int32)
    # Recorded table: plant Reals, Integers, Booleans, controller Reals, Booleans, Integers.
    rec_t = np.empty(n_rows)
    rec_pr = np.empty((n_rows, n_pr))
    rec_pi = np.empty((n_rows, max(1, n_p_i)), dtype=np.int64)
    rec_pb = np.empty((n_rows, max(1, n_p_b)), dtype=np.int64)
    rec_cr = np.empty((n_rows, n_c_r))
    rec_cb = np.empty((n_rows, n_c_b), dtype=np.int64)
    rec_ci = np.empty((n_rows, n_c_i), dtype=np.int64)

    def keep_sample(k: int) -> None:
        """The per-step samples at t_k from the output buffers."""
        fine[k] = p_r_np[:n_fine]
        fine_c[k] = c_r_np
        fine_ci[k] = c_i_np
        fine_cb[k] = c_b_np

    def record_row(row: int, t: float) -> None:
        """Row `row` of the recorded table, at time t, from the output buffers."""
        rec_t[row] = t
        rec_pr[row] = p_r_np
        rec_pi[row, :n_p_i] = p_i_np[:n_p_i]
        rec_pb[row, :n_p_b] = p_b_np[:n_p_b]
        rec_cr[row] = c_r_np
        rec_cb[row] = c_b_np
        rec_ci[row] = c_i_np

    # Bound methods of FMU2Slave's FMI functions (each checks the status and raises).
    pc, cc = plant.slave.component, controller.slave.component
    ps, cs = plant.slave, controller.slave
    p_get_r, p_get_i, p_get_b = ps.fmi2GetReal, ps.fmi2GetInteger, ps.fmi2GetBoolean
    p_set_r, p_set_b, p_step = ps.fmi2SetReal, ps.fmi2SetBoolean, ps.fmi2DoStep
    c_set_r, c_step = cs.fmi2SetReal, cs.fmi2DoStep
    c_get_r, c_get_b, c_get_i = cs.fmi2GetReal, cs.fmi2GetBoolean, cs.fmi2GetInteger

    progress_every = max(1, n_steps // 20)
    soc_start = None
    row = 0
    who = plant
    t = t0
    k = 0
    loop_start = time.perf_counter()
    try:
        p_get_r(pc, p_r_vr, n_pr, p_r)
        soc_start = float(p_r[sampled.index("soc")])
        for k in range(n_steps):
            t = t0 + k * h
            hk = h if k < n_steps - 1 else stop - t
            if k:
                who = plant
                p_get_r(pc, p_r_vr, n_pr, p_r)
            who = controller
            c_set_r(cc, c_in_vr, n_in, p_r)
            c_step(cc, t, hk, 1)
            c_get_r(cc, c_r_vr, n_c_r, c_r)
            c_get_b(cc, c_b_vr, n_c_b, c_b)
            c_get_i(cc, c_i_vr, n_c_i, c_i)
            who = plant
            keep_sample(k)
            if k % every == 0:
                if n_p_i:
                    p_get_i(pc, p_i_vr, n_p_i, p_i)
                if n_p_b:
                    p_get_b(pc, p_b_vr, n_p_b, p_b)
                record_row(row, t)
                row += 1
            p_set_r(pc, p_in_r_vr, n_c_to_p, c_r)
            p_set_b(pc, p_in_b_vr, n_c_b, c_b)
            p_step(pc, t, hk, 1)
            if progress is not None and k % progress_every == 0 and k:
                progress(t, stop)
        # The final point t_N.
        t = stop
        who = plant
        p_get_r(pc, p_r_vr, n_pr, p_r)
        if n_p_i:
            p_get_i(pc, p_i_vr, n_p_i, p_i)
        if n_p_b:
            p_get_b(pc, p_b_vr, n_p_b, p_b)
    except FMICallException as e:
        who.failed = True
        detail = ""
        if e.status == 2 and who is plant:
            detail = " (fmi2Discard: the plant stopped early)"
        raise CosimError(f"{who.name}: {e.function} returned status {e.status}{detail} in the "
                         f"step from t = {t:.6g} s (step {k}): {who.last_log()}") from e
    loop_wall = time.perf_counter() - loop_start
    keep_sample(n_steps)
    record_row(row, t)
    row += 1
    assert row == n_rows, (row, n_rows)
    if progress is not None:
        progress(stop, stop)

    # --- the table and the samples ------------------------------------------------------------
    table: dict[str, np.ndarray] = {"time": rec_t}
    plant_order = [v.name for v in plant.md.modelVariables if v.causality == "output"]
    for name in plant_order:
        if name in plant_real_out:
            table[name] = rec_pr[:, plant_real_out.index(name)].copy()
        elif name in plant_int_out:
            table[name] = rec_pi[:, plant_int_out.index(name)].copy()
        else:
            table[name] = rec_pb[:, plant_bool_out.index(name)].copy()
    for v in controller.md.modelVariables:
        if v.causality != "output":
            continue
        column = v.name if v.name not in table else f"controller_{v.name}"
        if v.name in controller_real_out:
            table[column] = rec_cr[:, controller_real_out.index(v.name)].copy()
        elif v.name in controller_bool_out:
            table[column] = rec_cb[:, controller_bool_out.index(v.name)].copy()
        elif v.name in CONTROLLER_INTEGER_OUTPUTS:
            table[column] = rec_ci[:, CONTROLLER_INTEGER_OUTPUTS.index(v.name)].copy()
    times = t0 + h * np.arange(n_steps + 1)
    times[-1] = stop
    samples: dict[str, np.ndarray] = {"time": times}
    for i, name in enumerate(sampled):
        samples[name] = fine[:, i]
    for i, name in enumerate(controller_real_out):
        samples[name] = fine_c[:, i]
    for i, name in enumerate(controller_bool_out):
        samples[name] = fine_cb[:, i]
    for i, name in enumerate(CONTROLLER_INTEGER_OUTPUTS):
        samples["controller_mode" if name == "mode" else name] = fine_ci[:, i]

    final = {name: float(p_r[i]) for i, name in enumerate(plant_real_out)}
    final.update({name: int(p_i[i]) for i, name in enumerate(plant_int_out)})
    strategy = int(controller_values.get("strategy", controller.variables["strategy"].start or 0))
    cycle = str(plant_values.get("cycle", plant.variables["cycle"].start))
    summary = summarize(samples, final, strategy=strategy, cycle=cycle, soc_start=soc_start,
                        step=h, start_time=t0, stop_time=stop,
                        fuel_density_kg_per_l=plant_fuel_density_kg_per_l(plant),
                        k=config.soc_correction_kg_per_j)
    summary.update({
        "mu": float(plant_values.get("mu", plant.variables["mu"].start)),
        "soc_init": float(plant_values.get("soc_init", plant.variables["soc_init"].start)),
        "cycle_duration_s": duration,
        "vehicle_mass_kg": plant.slave.getReal([plant.vr("vehicle_mass")])[0],
        "tables_provenance": controller.slave.getString([controller.vr("tables_provenance")])[0].decode(),
        "rule_active_s": rule_active_times(controller),
        "start_values": {**{f"plant.{k}": v for k, v in plant_values.items()},
                         **{f"controller.{k}": v for k, v in controller_values.items()}},
        "loop_wall_s": loop_wall,
    })
    wall = time.perf_counter() - wall_start
    summary["wall_s"] = wall
    summary["realtime_factor"] = (stop - t0) / wall if wall > 0 else math.inf
    return RunResult(summary=summary, table=table, samples=samples)


def rule_active_times(controller: _Fmu) -> dict[str, float]:
    """The controller's rule activity at the end: every Real output named ``rule_active_<rule>``
    (the controller declares its rules), as ``{rule: seconds}``."""
    rules = [(v.name[len(RULE_ACTIVE_PREFIX):], v.valueReference)
             for v in controller.md.modelVariables
             if v.causality == "output" and v.type == "Real"
             and v.name.startswith(RULE_ACTIVE_PREFIX)]
    values = controller.slave.getReal([vr for _, vr in rules]) if rules else []
    return {rule: float(x) for (rule, _), x in zip(rules, values)}


def plant_fuel_density_kg_per_l(plant: _Fmu) -> float:
    """The fuel density of the plant's vehicle, kg/l, from its ``fuel_density`` (kg/m3, set at
    initialisation from the vehicle file)."""
    return plant.slave.getReal([plant.vr("fuel_density")])[0] / 1e3


def summarize(samples: Mapping[str, np.ndarray], final: Mapping[str, float], *, strategy: int,
              cycle: str, soc_start: float, step: float, start_time: float, stop_time: float,
              fuel_density_kg_per_l: float, k: float = SOC_CORRECTION_KG_PER_J) -> dict:
    """The summary of a run from its per-step samples (t_0 .. t_N) and the plant's outputs at the
    end. The slip and speed figures are computed over t_1 .. t_N from the samples; the plant's own
    running figures are reported beside them (``*_plant``). The fuel mass is turned into litres
    with the plant's ``fuel_density_kg_per_l``."""
    v = samples["vehicle_speed"][1:]
    moving = v > SLIP_SPEED_MIN_M_PER_S
    slip = 0.5 * (np.abs(samples["slip_front"][1:]) + np.abs(samples["slip_rear"][1:]))
    mean_slip = float(slip[moving].mean()) if moving.any() else 0.0
    # Thesis eq. 2.16: the wheel slip of the stability control is RRSR - 0.5.
    rrsr_slip = np.abs(samples["rrsr"][1:] - 0.5)
    mean_rrsr_slip = float(rrsr_slip[moving].mean()) if moving.any() else 0.0
    slip_means_pct = {"rrsr": 100.0 * mean_rrsr_slip, "tyre": 100.0 * mean_slip}
    error = samples["reference_speed"][1:] - v
    rms = float(np.sqrt(np.mean(error**2))) if error.size else 0.0
    distance_km = final["distance"] / 1e3
    fuel_kg = final["fuel_mass"]
    d_energy = final["battery_energy_change"]
    fuel_corrected = fuel_kg - k * d_energy
    per_100km = 100.0 / distance_km if distance_km > 0 else math.nan
    durations = np.diff(samples["time"])
    modes = samples["controller_mode"][:-1]
    em_modes = samples["em_mode"][:-1]
    mode_time = {name: float(durations[modes == i].sum()) for i, name in enumerate(CONTROLLER_MODES)}
    em_time = {name: float(durations[em_modes == i].sum()) for i, name in enumerate(EM_MODES)}
    return {
        "cycle": cycle_name(cycle),
        "cycle_value": cycle,
        "strategy": STRATEGIES[strategy] if 0 <= strategy < len(STRATEGIES) else str(strategy),
        "strategy_code": strategy,
        "start_time_s": start_time,
        "stop_time_s": stop_time,
        "step_s": step,
        "n_steps": int(len(samples["time"]) - 1),
        "distance_km": distance_km,
        "fuel_kg": fuel_kg,
        "fuel_kg_corrected": fuel_corrected,
        "fuel_l_per_100km": fuel_corrected / fuel_density_kg_per_l * per_100km,
        "fuel_l_per_100km_raw": fuel_kg / fuel_density_kg_per_l * per_100km,
        "fuel_l_per_100km_raw_plant": final["fuel_consumption"],
        "fuel_density_kg_per_l": fuel_density_kg_per_l,
        "soc_correction_kg_per_j": k,
        "battery_energy_change_j": d_energy,
        "regen_energy_j": final["regen_energy"],
        "braking_energy_j": final["braking_energy"],
        "mean_slip_pct": 100.0 * mean_slip,
        "mean_slip_pct_plant": 100.0 * final["mean_slip"],
        "max_slip_pct": 100.0 * float(slip.max()) if slip.size else 0.0,
        "mean_rrsr_slip_pct": slip_means_pct["rrsr"],
        "slip_power_loss_j": final["slip_power_loss"],
        "regulated_slip": REGULATED_SLIP,
        "regulated_slip_pct": slip_means_pct[REGULATED_SLIP],
        "soc_start": soc_start,
        "soc_end": final["soc"],
        "soc_min": float(samples["soc"].min()),
        "soc_max": float(samples["soc"].max()),
        "speed_rms_error_kmh": KMH_PER_MPS * rms,
        "speed_rms_error_kmh_plant": KMH_PER_MPS * final["speed_rms_error"],
        "max_speed_error_kmh": KMH_PER_MPS * float(np.abs(error).max()) if error.size else 0.0,
        "energy_balance_error_pct": 100.0 * final["energy_balance_error"],
        "engine_starts": int(final["engine_starts"]),
        "controller_mode_time_s": mode_time,
        "em_mode_time_s": em_time,
        "torque_reduction_time_s": float(durations[samples["torque_reduction"][:-1] > 0].sum()),
        "coolant_temperature_end_k": final["coolant_temperature"],
        "battery_temperature_end_k": final["battery_temperature"],
    }


# --- output files -------------------------------------------------------------------------------


def write_result_csv(table: Mapping[str, np.ndarray], path: pathlib.Path) -> None:
    """Writes the recorded table as CSV (Reals with 10 significant digits, others as integers)."""
    import pandas as pd

    frame = pd.DataFrame({name: (col.astype(np.int64) if col.dtype == bool else col)
                          for name, col in table.items()})
    tmp = path.with_suffix(path.suffix + ".tmp")
    frame.to_csv(tmp, index=False, float_format="%.10g", lineterminator="\n")
    os.replace(tmp, path)


def json_safe(value):
    """``value`` with non-finite floats (e.g. l/100 km over no distance) as None, for strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_summary(summary: Mapping, path: pathlib.Path) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)


def write_outputs(result: RunResult, out_dir: pathlib.Path) -> None:
    """Writes result.csv and summary.json into ``out_dir`` (created)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_result_csv(result.table, out_dir / "result.csv")
    write_summary(result.summary, out_dir / "summary.json")


# --- command line -------------------------------------------------------------------------------


def parse_start_values(items: Iterable[str]) -> dict[str, str]:
    """NAME=VALUE items as a dict (the value is typed later, from the model description)."""
    values: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"--start-values {item!r}: expected NAME=VALUE")
        if name.strip() in values:
            raise UsageError(f"--start-values: {name.strip()} is given twice")
        values[name.strip()] = value
    return values


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _positive_float(text: str) -> float:
    value = _number(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return value


def _float(text: str) -> float:
    value = _number(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default only when it has one (not None, not empty)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default in (None, [], False) or action.default is argparse.SUPPRESS:
            return action.help or ""
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cosim.py",
        description="Co-simulate HevPlant.fmu with HevController.fmu (FMI 2.0 CS, Gauss-Seidel "
                    "coupling) and write result.csv and summary.json.",
        formatter_class=HelpFormatter)
    p.add_argument("--cycle", help="plant `cycle`: a built-in name (ftp75, udds, hwfet, us06, "
                   "wltc3b, nedc, or a low-friction scenario: ftp75_winter, us06_snow, udds_ice, "
                   "wltc3b_snow, launch_ice) or a CSV path (time_s,speed_mps[,mu]); default: the "
                   "plant's start value (ftp75)")
    p.add_argument("--strategy", help=f"controller strategy: {', '.join(STRATEGIES)} or "
                   f"0-{len(STRATEGIES) - 1} "
                   "(default: the controller's start value, 0 baseline)")
    p.add_argument("--mu", type=_float, help="road friction where the cycle has no mu column "
                   "(default: the plant's start value, 0.9)")
    p.add_argument("--soc-init", type=_float, help="initial battery SOC (default: the plant's "
                   "start value, 0.55)")
    p.add_argument("--step", type=_positive_float, default=0.01, help="communication step, s")
    p.add_argument("--output-interval", type=_positive_float, default=0.1,
                   help="interval of the rows of result.csv, s (a multiple of --step)")
    p.add_argument("--stop-time", type=_float,
                   help="end of the run, s (default: the cycle's duration, the plant's cycle_duration)")
    p.add_argument("--start-values", nargs="+", default=[], metavar="NAME=VALUE",
                   help="start values of parameters or inputs of either FMU (routed to the one that "
                   "has the variable; plant.NAME / controller.NAME to choose), typed from the model "
                   "description")
    p.add_argument("--out", type=pathlib.Path, default=ROOT / "out" / "cosim",
                   help="output folder for result.csv and summary.json")
    p.add_argument("--plant", type=pathlib.Path, default=DEFAULT_PLANT, help="plant FMU")
    p.add_argument("--controller", type=pathlib.Path, default=DEFAULT_CONTROLLER, help="controller FMU")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return p


def config_from_args(args: argparse.Namespace) -> RunConfig:
    return RunConfig(plant=args.plant, controller=args.controller, cycle=args.cycle,
                     strategy=None if args.strategy is None else strategy_code(args.strategy), mu=args.mu, soc_init=args.soc_init,
                     step=args.step, output_interval=args.output_interval,
                     stop_time=args.stop_time, start_values=parse_start_values(args.start_values))


def stderr_progress(label: str, interval_s: float = 5.0) -> Callable[[float, float], None]:
    """A progress callback printing ``label: t / stop s (x %), elapsed`` on stderr, at most every
    ``interval_s`` seconds of wall time and at the end."""
    start = time.perf_counter()
    last = [-math.inf]  # wall time of the last line (a closure cell, not module state)

    def report(t: float, stop: float) -> None:
        elapsed = time.perf_counter() - start
        if elapsed - last[0] < interval_s and t < stop:
            return
        last[0] = elapsed
        print(f"[cosim] {label}: {t:7.1f} / {stop:.0f} s ({100 * t / stop:3.0f} %), "
              f"{elapsed:5.1f} s elapsed", file=sys.stderr, flush=True)
    return report


def main(argv: Sequence[str] | None = None) -> int:
    """The command line of scripts/cosim.py (``argv`` without the program name; default
    ``sys.argv[1:]``): runs, writes the files, prints the summary line; the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args)
        label = f"{cycle_name(config.cycle or 'ftp75')} {STRATEGIES[strategy_code(config.strategy or 0)]}"
        result = run(config, progress=None if args.quiet else stderr_progress(label))
        write_outputs(result, args.out)
    except UsageError as e:
        print(f"cosim.py: error: {e}", file=sys.stderr)
        return 2
    except CosimError as e:
        print(f"cosim.py: co-simulation failed: {e}", file=sys.stderr)
        return 1
    s = result.summary
    print(json.dumps(json_safe({k: s[k] for k in SUMMARY_KEYS}), allow_nan=False))
    return 0

