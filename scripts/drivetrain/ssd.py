"""Read an SSP system: an ``.ssp`` archive, or a directory with ``SystemStructure.ssd``.

What is read (SSP 1.0, ``xml.etree``; elements are matched by namespace URI and local name, so the
prefixes a tool chose do not matter):

* the components of the top-level ``ssd:System``: name, ``source`` (the FMU inside the archive),
  their connectors (kind, type, unit) and their parameter bindings (inline ``ssv:ParameterSet``
  or an external ``.ssv`` file named by ``source``);
* the connections (``startElement.startConnector -> endElement.endConnector``);
* the default experiment: ``startTime``, ``stopTime`` and the OSP annotation
  ``osp:FixedStepAlgorithm baseStepSize`` that libcosim reads as its communication step.

An archive is unpacked once per process into a temporary directory (removed at exit).
:func:`check_against_fmus` checks the structure against the FMUs' own model descriptions: every
connection from an output to an input of the right type and the same unit, every connector and
parameter a variable of its FMU.

Example::

    system = load("target/fmu/ssp/Drivetrain.ssp")
    system.components["gear"].fmu          # .../resources/GearPairTorsional.fmu
    system.experiment.step_size            # 1e-4
    check_against_fmus(system)             # [] when consistent
"""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ModelVariable

from .master import Connection, Value

SSD_FILE = "SystemStructure.ssd"
NS_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
NS_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
NS_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NS_OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION = "com.opensimulationplatform"
#: the connector / parameter types of SSP 1.0 and the FMI 2.0 type each maps to
TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String",
         "Enumeration": "Enumeration"}

_UNPACKED: list[Path] = []


def _cleanup() -> None:
    for path in _UNPACKED:
        shutil.rmtree(path, ignore_errors=True)
    _UNPACKED.clear()


atexit.register(_cleanup)


class SspError(ValueError):
    """The file is not an SSP system this reader understands; the message says why."""


@dataclass(frozen=True)
class Connector:
    """One connector of a component: ``kind`` is input, output, parameter, ..."""

    name: str
    kind: str
    type: str | None
    unit: str | None


@dataclass(frozen=True)
class Component:
    """One FMU instance of the system."""

    name: str
    source: str
    fmu: Path
    connectors: tuple[Connector, ...]
    #: parameter name -> value, from the bound parameter sets in document order
    parameters: dict[str, Value]
    #: the names of the bound parameter sets (Ecos selects them by name)
    parameter_sets: tuple[str, ...]

    def connector(self, name: str) -> Connector | None:
        """The connector of that name, if declared."""
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class DefaultExperiment:
    """``ssd:DefaultExperiment``: the times and the fixed communication step (if annotated)."""

    start_time: float
    stop_time: float | None
    step_size: float | None


@dataclass(frozen=True)
class SystemStructure:
    """A parsed ``SystemStructure.ssd`` and where its files are."""

    name: str
    description: str
    #: the .ssp archive or the directory that was loaded
    path: Path
    #: the directory holding SystemStructure.ssd and resources/
    root: Path
    components: dict[str, Component]
    connections: tuple[Connection, ...]
    experiment: DefaultExperiment
    parameter_set_names: tuple[str, ...] = field(default=())

    def start_values(self) -> dict[str, dict[str, Value]]:
        """Instance -> {parameter: value}: what a master sets before initialisation."""
        return {name: dict(c.parameters) for name, c in self.components.items() if c.parameters}

    def models(self) -> dict[str, Path]:
        """Instance -> FMU file."""
        return {name: c.fmu for name, c in self.components.items()}

    def model_identifier(self, component: str) -> str:
        """The FMU's model identifier (its file name without extension)."""
        return self.components[component].fmu.stem


def _local(tag: str) -> tuple[str, str]:
    """(namespace URI, local name) of an ElementTree tag."""
    if tag.startswith("{"):
        uri, _, name = tag[1:].partition("}")
        return uri, name
    return "", tag


def _children(element: ET.Element, namespace: str, name: str) -> Iterator[ET.Element]:
    for child in element:
        if _local(child.tag) == (namespace, name):
            yield child


def _child(element: ET.Element, namespace: str, name: str) -> ET.Element | None:
    return next(_children(element, namespace, name), None)


def _value(kind: str, text: str | None, where: str) -> Value:
    if text is None:
        raise SspError(f"{where}: no value attribute")
    if kind == "Real":
        return float(text)
    if kind in ("Integer", "Enumeration"):
        return int(text)
    if kind == "Boolean":
        if text not in ("true", "false", "1", "0"):
            raise SspError(f"{where}: {text!r} is not a Boolean")
        return text in ("true", "1")
    raise SspError(f"{where}: parameters of type {kind} are not supported")


def _parameter_set(element: ET.Element, where: str) -> tuple[str, dict[str, Value]]:
    """(name, {parameter: value}) of an ``ssv:ParameterSet``."""
    values: dict[str, Value] = {}
    parameters = _child(element, NS_SSV, "Parameters")
    for parameter in ([] if parameters is None else _children(parameters, NS_SSV, "Parameter")):
        name = parameter.get("name")
        typed = [c for c in parameter if _local(c.tag)[0] == NS_SSV
                 and _local(c.tag)[1] in TYPES]
        if not name or len(typed) != 1:
            raise SspError(f"{where}: a parameter needs a name and exactly one typed value")
        kind = _local(typed[0].tag)[1]
        values[name] = _value(kind, typed[0].get("value"), f"{where}: parameter {name}")
    return element.get("name") or "", values


def _bindings(component: ET.Element, root: Path, where: str) -> tuple[list[str],
                                                                      dict[str, Value]]:
    names: list[str] = []
    values: dict[str, Value] = {}
    bindings = _child(component, NS_SSD, "ParameterBindings")
    for binding in ([] if bindings is None else _children(bindings, NS_SSD, "ParameterBinding")):
        prefix = binding.get("prefix") or ""
        if binding.get("source"):
            ssv = ET.parse(root / binding.get("source", "")).getroot()
            if _local(ssv.tag) != (NS_SSV, "ParameterSet"):
                raise SspError(f"{where}: {binding.get('source')} is not an ssv:ParameterSet")
            sets = [ssv]
        else:
            inline = _child(binding, NS_SSD, "ParameterValues")
            sets = [] if inline is None else list(_children(inline, NS_SSV, "ParameterSet"))
        for element in sets:
            name, set_values = _parameter_set(element, where)
            names.append(name)
            values.update({prefix + k: v for k, v in set_values.items()})
    return names, values


def _connectors(component: ET.Element) -> tuple[Connector, ...]:
    out = []
    connectors = _child(component, NS_SSD, "Connectors")
    for c in ([] if connectors is None else _children(connectors, NS_SSD, "Connector")):
        typed = [t for t in c if _local(t.tag)[0] == NS_SSC and _local(t.tag)[1] in TYPES]
        kind = _local(typed[0].tag)[1] if typed else None
        unit = typed[0].get("unit") if typed else None
        out.append(Connector(c.get("name", ""), c.get("kind", ""), kind, unit))
    return tuple(out)


def _experiment(document: ET.Element) -> DefaultExperiment:
    element = _child(document, NS_SSD, "DefaultExperiment")
    if element is None:
        return DefaultExperiment(0.0, None, None)
    step = None
    annotations = _child(element, NS_SSD, "Annotations")
    for annotation in ([] if annotations is None
                       else _children(annotations, NS_SSC, "Annotation")):
        if annotation.get("type") != OSP_ANNOTATION:
            continue
        for algorithm in _children(annotation, NS_OSP, "Algorithm"):
            fixed = _child(algorithm, NS_OSP, "FixedStepAlgorithm")
            if fixed is not None and fixed.get("baseStepSize"):
                step = float(fixed.get("baseStepSize", ""))
    stop = element.get("stopTime")
    return DefaultExperiment(float(element.get("startTime") or 0.0),
                             None if stop is None else float(stop), step)


def _root_of(path: Path) -> Path:
    """The directory holding SystemStructure.ssd: the directory itself, or the unpacked .ssp."""
    if path.is_dir():
        if not (path / SSD_FILE).is_file():
            raise SspError(f"{path} has no {SSD_FILE}")
        return path
    if not path.is_file():
        raise SspError(f"{path} does not exist (build the SSP files with ./scripts/build-fmu)")
    if not zipfile.is_zipfile(path):
        raise SspError(f"{path} is neither a directory nor an .ssp (zip) archive")
    target = Path(tempfile.mkdtemp(prefix=f"{path.stem}_ssp_"))
    _UNPACKED.append(target)
    with zipfile.ZipFile(path) as archive:
        if SSD_FILE not in archive.namelist():
            raise SspError(f"{path} has no {SSD_FILE} at its root")
        archive.extractall(target)
    return target


@functools.cache
def _load(path: Path, stamp: tuple[int, ...]) -> SystemStructure:
    root = _root_of(path)
    document = ET.parse(root / SSD_FILE).getroot()
    if _local(document.tag) != (NS_SSD, "SystemStructureDescription"):
        raise SspError(f"{path}: the root element is {document.tag}, not "
                       "ssd:SystemStructureDescription (SSP 1.0)")
    system = _child(document, NS_SSD, "System")
    if system is None:
        raise SspError(f"{path}: no ssd:System")
    components: dict[str, Component] = {}
    set_names: list[str] = []
    elements = _child(system, NS_SSD, "Elements")
    for element in ([] if elements is None else list(elements)):
        kind = _local(element.tag)
        if kind == (NS_SSD, "System"):
            raise SspError(f"{path}: nested systems are not supported")
        if kind != (NS_SSD, "Component"):
            continue
        name, source = element.get("name", ""), element.get("source", "")
        if not name or not source:
            raise SspError(f"{path}: a component needs a name and a source")
        fmu = (root / source).resolve()
        if not fmu.is_file():
            raise SspError(f"{path}: component {name}: {source} is not in the system")
        names, values = _bindings(element, root, f"{path}: component {name}")
        set_names += [n for n in names if n and n not in set_names]
        components[name] = Component(name, source, fmu, _connectors(element), values,
                                     tuple(names))
    connections = []
    wires = _child(system, NS_SSD, "Connections")
    for c in ([] if wires is None else _children(wires, NS_SSD, "Connection")):
        ends = [c.get(k) for k in ("startElement", "startConnector", "endElement",
                                   "endConnector")]
        if not all(ends):
            raise SspError(f"{path}: connections to the system's own connectors are not "
                           "supported")
        connections.append(Connection(f"{ends[0]}.{ends[1]}", f"{ends[2]}.{ends[3]}"))
    return SystemStructure(system.get("name") or document.get("name") or path.stem,
                           system.get("description") or document.get("description") or "",
                           path, root, components, tuple(connections), _experiment(document),
                           tuple(set_names))


def load(path: str | Path) -> SystemStructure:
    """The system of an ``.ssp`` archive or of a directory with ``SystemStructure.ssd``
    (parsed once per process and version of the files)."""
    resolved = Path(path).resolve()
    if not resolved.exists():
        raise SspError(f"{resolved} does not exist (build the SSP files with ./scripts/build-fmu)")
    return _load(resolved, _stamp(resolved))


def _stamp(path: Path) -> tuple[int, ...]:
    """Modification times that change when the system does (the archive; or the directory's
    SSD and resources)."""
    if not path.is_dir():
        return (path.stat().st_mtime_ns,)
    files = [path / SSD_FILE, path / "resources"]
    return tuple(f.stat().st_mtime_ns if f.exists() else 0 for f in files)


@functools.cache
def model_description(fmu: Path) -> ModelDescription:
    """The FMU's model description (read once)."""
    return read_model_description(str(fmu), validate=False)


def variable(system: SystemStructure, port: str) -> ModelVariable:
    """The FMU variable of ``"component.variable"``."""
    component, _, name = port.partition(".")
    md = model_description(system.components[component].fmu)
    found = next((v for v in md.modelVariables if v.name == name), None)
    if found is None:
        raise SspError(f"{port}: {system.components[component].source} has no variable {name}")
    return found


def unit_of(v: ModelVariable) -> str | None:
    """The unit of a variable, declared directly (FMI 2.0) or through its type (FMI 3.0)."""
    if v.unit:
        return str(v.unit)
    unit = v.declaredType.unit if v.declaredType is not None else None
    return None if unit is None else str(unit)


def outputs(system: SystemStructure) -> list[str]:
    """Every output of every component, ``"component.variable"``, in document order."""
    return [f"{name}.{v.name}" for name, c in system.components.items()
            for v in model_description(c.fmu).modelVariables if v.causality == "output"]


def check_against_fmus(system: SystemStructure) -> list[str]:
    """What does not match the FMUs' model descriptions (empty when all is consistent)."""
    problems: list[str] = []
    for name, component in system.components.items():
        md = model_description(component.fmu)
        variables = {v.name: v for v in md.modelVariables}
        if md.coSimulation is None:
            problems.append(f"{name}: {component.source} has no Co-Simulation interface")
        for connector in component.connectors:
            v = variables.get(connector.name)
            if v is None:
                problems.append(f"{name}.{connector.name}: no such variable in the FMU")
                continue
            if connector.kind in ("input", "output") and v.causality != connector.kind:
                problems.append(f"{name}.{connector.name}: connector kind {connector.kind}, "
                                f"FMU causality {v.causality}")
            if connector.type and TYPES[connector.type] != v.type:
                problems.append(f"{name}.{connector.name}: connector type {connector.type}, "
                                f"FMU type {v.type}")
            if connector.unit != unit_of(v):
                problems.append(f"{name}.{connector.name}: connector unit {connector.unit}, "
                                f"FMU unit {unit_of(v)}")
        for parameter in component.parameters:
            v = variables.get(parameter)
            if v is None:
                problems.append(f"{name}: parameter {parameter} is not a variable of the FMU")
            elif v.causality not in ("parameter", "input") and v.initial != "exact":
                problems.append(f"{name}: {parameter} ({v.causality}) cannot take a start "
                                "value")
    fed: set[str] = set()
    for c in system.connections:
        for port in (c.source, c.target):
            if port.partition(".")[0] not in system.components:
                problems.append(f"{c.source} -> {c.target}: no component {port.partition('.')[0]}")
        if any(p.partition(".")[0] not in system.components for p in (c.source, c.target)):
            continue
        try:
            start, end = variable(system, c.source), variable(system, c.target)
        except SspError as e:
            problems.append(f"{c.source} -> {c.target}: {e}".replace(f": {c.target}: ", ": "))
            continue
        if start.causality != "output" or end.causality != "input":
            problems.append(f"{c.source} -> {c.target}: from a {start.causality} to a "
                            f"{end.causality}, not from an output to an input")
        if start.type != end.type:
            problems.append(f"{c.source} -> {c.target}: type {start.type} to {end.type}")
        if unit_of(start) != unit_of(end):
            problems.append(f"{c.source} -> {c.target}: unit {unit_of(start)} to "
                            f"{unit_of(end)}")
        if c.target in fed:
            problems.append(f"{c.target} is fed by more than one connection")
        fed.add(c.target)
    return problems
