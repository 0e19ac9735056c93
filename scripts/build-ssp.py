#!/usr/bin/env python3
"""Builds dist/HevSystem.ssp (SSP 1.0) from the two FMUs: the plant and the controller, coupled.

The archive holds

    SystemStructure.ssd          the system: both components, their connectors (typed, with the
                                 FMUs' units), the connections plant -> controller and
                                 controller -> plant, default parameter values bound on each
                                 component (a set named "defaults") and the default experiment
                                 (the plant's: 0 to 1874 s, the FTP-75's duration, step
                                 0.01 s in libcosim's annotation); see docs/fmu-interface.md
    resources/HevController.fmu  copied unchanged
    resources/HevPlant.fmu       copied unchanged

The connectors and units come from each FMU's modelDescription.xml, so the .ssd follows the FMUs.
The archive is deterministic: sorted entries, fixed timestamps and permissions, no generation
date, so the same FMUs give a byte-identical SSP. The .ssd is checked against the SSP 1.0 schema
that fmpy ships, when lxml and fmpy are importable.

    scripts/build-ssp.py                                  # dist/HevPlant.fmu + dist/HevController.fmu
    scripts/build-ssp.py --plant P.fmu --controller C.fmu --out X.ssp
    scripts/build-ssp.py --strategy 0 --cycle udds        # other defaults in the parameter set
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import xml.etree.ElementTree as ET
import zipfile
from typing import Sequence
from xml.sax.saxutils import quoteattr

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIST = ROOT / "dist"
#: The controller's strategy names by code, generated from the controller library (as
#: hevtools/cosim.py reads them).
STRATEGIES: tuple[str, ...] = tuple(
    json.loads((ROOT / "data" / "cosim" / "constants.json").read_text())["strategies"])

#: Parameters exposed as connectors with a default value in the system's parameter set.
PLANT_PARAMETERS = ("cycle", "mu", "soc_init")
CONTROLLER_PARAMETERS = ("strategy",)
#: Name of every component's parameter set (ecos applies a set only when asked for it by name).
PARAMETER_SET = "defaults"
FIXED_DATE = (1980, 1, 1, 0, 0, 0)
BASE_UNIT_ATTRIBUTES = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")


class Fmu:
    """What the .ssd needs from one FMU's modelDescription.xml."""

    def __init__(self, path: pathlib.Path):
        if not path.is_file():
            sys.exit(f"build-ssp.py: error: {path} does not exist (run scripts/build-fmus first)")
        self.path = path
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        cs = root.find("CoSimulation")
        if cs is None:
            sys.exit(f"build-ssp.py: error: {path} is not a Co-Simulation FMU")
        self.model_identifier = cs.get("modelIdentifier")
        self.description = root.get("description", "")
        self.variables: dict[str, tuple[str, str, str | None, str | None]] = {}
        for sv in root.find("ModelVariables"):
            typed = next(iter(sv))
            self.variables[sv.get("name")] = (sv.get("causality", "local"), typed.tag,
                                              typed.get("unit"), typed.get("start"))
        self.units: dict[str, dict[str, str]] = {}
        for unit in root.findall("UnitDefinitions/Unit"):
            base = unit.find("BaseUnit")
            self.units[unit.get("name")] = dict(base.attrib) if base is not None else {}
        experiment = root.find("DefaultExperiment")
        self.experiment = dict(experiment.attrib) if experiment is not None else {}

    def check(self, name: str, causality: str) -> None:
        if name not in self.variables:
            sys.exit(f"build-ssp.py: error: {self.path.name} has no variable {name!r}")
        if self.variables[name][0] != causality:
            sys.exit(f"build-ssp.py: error: {self.path.name}: {name} is a "
                     f"{self.variables[name][0]}, expected {causality}")


def driven_inputs(fmu: Fmu, driver: Fmu) -> list[str]:
    """The inputs of `fmu`, in its model description's order, each driven by the output of the
    same name and type of `driver`: the system's one coupling rule (scripts/hevtools/cosim.py and
    hevcosim apply the same)."""
    names = []
    for name, (causality, kind, _unit, _start) in fmu.variables.items():
        if causality != "input":
            continue
        other = driver.variables.get(name)
        if other is None or other[0] != "output" or other[1] != kind:
            sys.exit(f"build-ssp.py: error: {fmu.path.name} input {name!r} has no "
                     f"{driver.path.name} output of the same name and type to drive it")
        names.append(name)
    return names


def _connector(fmu: Fmu, name: str, indent: str) -> str:
    causality, kind, unit, _ = fmu.variables[name]
    unit_attr = f" unit={quoteattr(unit)}" if kind == "Real" and unit else ""
    return (f'{indent}<ssd:Connector name={quoteattr(name)} kind="{causality}">'
            f'<ssc:{kind}{unit_attr}/></ssd:Connector>\n')


def _parameter(name: str, kind: str, value: str, indent: str) -> str:
    return (f'{indent}<ssv:Parameter name={quoteattr(name)}><ssv:{kind} value={quoteattr(value)}/>'
            f'</ssv:Parameter>\n')


def system_structure(plant: Fmu, controller: Fmu, plant_source: str, controller_source: str,
                     defaults: dict[str, str]) -> str:
    """The text of SystemStructure.ssd."""
    plant_to_controller = driven_inputs(controller, plant)
    controller_to_plant = driven_inputs(plant, controller)
    for name in PLANT_PARAMETERS:
        plant.check(name, "parameter")
    for name in CONTROLLER_PARAMETERS:
        controller.check(name, "parameter")

    def connector_names(fmu: Fmu, parameters: Sequence[str]) -> list[str]:
        return list(parameters) + [n for n, v in fmu.variables.items() if v[0] == "input"] + [
            n for n, v in fmu.variables.items() if v[0] == "output"]

    def connectors(fmu: Fmu, parameters: Sequence[str]) -> str:
        return "".join(_connector(fmu, n, "          ") for n in connector_names(fmu, parameters))

    used_units = sorted({f.variables[n][2] for f, params in ((plant, PLANT_PARAMETERS),
                                                             (controller, CONTROLLER_PARAMETERS))
                         for n in connector_names(f, params)
                         if f.variables[n][1] == "Real" and f.variables[n][2]})
    units = []
    for name in used_units:
        base = plant.units.get(name, controller.units.get(name, {}))
        if name in plant.units and name in controller.units and plant.units[name] != controller.units[name]:
            sys.exit(f"build-ssp.py: error: unit {name!r} differs between the FMUs")
        attrs = "".join(f" {a}={quoteattr(base[a])}" for a in BASE_UNIT_ATTRIBUTES if a in base)
        units.append(f'    <ssc:Unit name={quoteattr(name)}><ssc:BaseUnit{attrs}/></ssc:Unit>\n')

    def bindings(element: str, fmu: Fmu) -> str:
        """The component's own ParameterBindings: the values of `defaults` for it, named as
        the FMU's variables (fmpy's driver, libcosim and ecos apply bindings of a component,
        and ignore a system-level set)."""
        parameters = "".join(
            _parameter(name, fmu.variables[name][1], value, "                  ")
            for qualified, value in defaults.items()
            for owner, name in [qualified.split(".", 1)] if owner == element)
        if not parameters:
            return ""
        return f"""        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="{PARAMETER_SET}">
                <ssv:Parameters>
{parameters}                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
"""

    connections = [(("plant", n), ("controller", n)) for n in plant_to_controller] + [
        (("controller", n), ("plant", n)) for n in controller_to_plant]
    connection_text = "".join(
        f'      <ssd:Connection startElement="{a}" startConnector="{ac}" endElement="{b}" '
        f'endConnector="{bc}"/>\n' for (a, ac), (b, bc) in connections)

    start = plant.experiment.get("startTime", "0.0")
    step = float(plant.experiment.get("stepSize", "0.01"))
    stop = plant.experiment.get("stopTime")
    # The cycle's end exactly: a master that sums t += h (1.6e-9 s short after FTP-75) steps
    # once more, past the end, where the plant holds the cycle's last sample.
    stop_attr = f' stopTime="{float(stop)!r}"' if stop else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="HevSystem" generationTool="scripts/build-ssp.py">
  <ssd:System name="HevSystem" description="Parallel hybrid vehicle (HevPlant) under its supervisory controller (HevController): the plant's torque demand, SOC, speeds and slips feed the controller, whose TSR, TSF, regeneration enable and torque reduction drive the plant. Intended master: fixed communication step 0.01 s; the reference co-simulation (scripts/cosim.py) steps the controller, then the plant, at each communication point (Gauss-Seidel).">
    <ssd:Elements>
      <ssd:Component name="plant" type="application/x-fmu-sharedlibrary" source="{plant_source}" implementation="CoSimulation" description={quoteattr(plant.description)}>
        <ssd:Connectors>
{connectors(plant, PLANT_PARAMETERS)}        </ssd:Connectors>
{bindings("plant", plant)}      </ssd:Component>
      <ssd:Component name="controller" type="application/x-fmu-sharedlibrary" source="{controller_source}" implementation="CoSimulation" description={quoteattr(controller.description)}>
        <ssd:Connectors>
{connectors(controller, CONTROLLER_PARAMETERS)}        </ssd:Connectors>
{bindings("controller", controller)}      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
{connection_text}    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
{"".join(units)}  </ssd:Units>
  <ssd:DefaultExperiment startTime="{start}"{stop_attr}>
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step!r}"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def validate(ssd_text: str) -> None:
    """Checks the .ssd against fmpy's copy of the SSP 1.0 schema (skipped without lxml/fmpy)."""
    try:
        import fmpy
        from lxml import etree
    except ImportError:
        print("build-ssp.py: notice: lxml or fmpy missing, the .ssd is not schema-checked",
              file=sys.stderr)
        return
    xsd = pathlib.Path(fmpy.__file__).parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    doc = etree.fromstring(ssd_text.encode("utf-8"))
    if not schema.validate(doc):
        sys.exit("build-ssp.py: error: SystemStructure.ssd is not valid SSP 1.0: "
                 + "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log))


def write_archive(out: pathlib.Path, entries: dict[str, bytes]) -> None:
    """A deterministic zip: sorted names, fixed date and permissions; the FMUs (already
    compressed) are stored, the .ssd deflated."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    with zipfile.ZipFile(tmp, "w") as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=FIXED_DATE)
            info.compress_type = zipfile.ZIP_STORED if name.endswith(".fmu") else zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = (0o100644) << 16
            z.writestr(info, entries[name], compresslevel=9 if name.endswith(".ssd") else None)
    tmp.replace(out)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="build-ssp.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--plant", type=pathlib.Path, default=DIST / "HevPlant.fmu")
    p.add_argument("--controller", type=pathlib.Path, default=DIST / "HevController.fmu")
    p.add_argument("--out", type=pathlib.Path, default=DIST / "HevSystem.ssp")
    p.add_argument("--strategy", default="3", help="default controller strategy: "
                   + ", ".join(f"{code} {name}" for code, name in enumerate(STRATEGIES)))
    p.add_argument("--cycle", default=None, help="default plant cycle (default: the plant's start value)")
    p.add_argument("--mu", default=None, help="default road friction (default: the plant's start value)")
    p.add_argument("--soc-init", default=None, help="default initial SOC (default: the plant's start value)")
    args = p.parse_args(argv)

    plant, controller = Fmu(args.plant), Fmu(args.controller)
    codes = [str(code) for code in range(len(STRATEGIES))]
    if args.strategy not in codes:
        p.error(f"--strategy {args.strategy!r}: must be one of {', '.join(codes)}")
    for option, value in (("--mu", args.mu), ("--soc-init", args.soc_init)):
        if value is not None:
            try:
                float(value)
            except ValueError:
                p.error(f"{option} {value!r} is not a number")
    defaults = {
        "plant.cycle": args.cycle or plant.variables["cycle"][3] or "ftp75",
        "plant.mu": args.mu or plant.variables["mu"][3],
        "plant.soc_init": args.soc_init or plant.variables["soc_init"][3],
        "controller.strategy": args.strategy,
    }
    plant_source = f"resources/{plant.model_identifier}.fmu"
    controller_source = f"resources/{controller.model_identifier}.fmu"
    ssd = system_structure(plant, controller, plant_source, controller_source, defaults)
    validate(ssd)
    write_archive(args.out, {
        "SystemStructure.ssd": ssd.encode("utf-8"),
        plant_source: args.plant.read_bytes(),
        controller_source: args.controller.read_bytes(),
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
