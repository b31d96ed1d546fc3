"""The FMI Cross-Check tree: what an exporting tool submits to be listed as FMI compatible.

For every FMU built (``<fmu dir>/*.fmu``: FMI 2.0, ``<fmu dir>/fmi3/*.fmu``: FMI 3.0) and every
interface its model description declares (Co-Simulation ``cs``, Model Exchange ``me``), one
directory (the rules of github.com/modelica/fmi-cross-check, FMI-CROSS-CHECK-RULES.md, 9.1)::

    fmus/<2.0|3.0>/<cs|me>/linux64/<tool>/<version>/<Model>/
        <Model>.fmu        the FMU as built
        <Model>_ref.csv    the reference result: every scalar output over the default experiment
        <Model>_ref.opt    StartTime, StopTime, StepSize (0: variable step), RelTol, ...
        <Model>_in.csv     the input signals of the reference run (models with inputs)
        ReadMe.md          what the model is and how the reference was made

``<tool>`` and ``<version>`` come from the model description's ``generationTool``. The models
are not listed here: a new FMU in the build directory appears in the tree by itself. The
reference is computed with fmpy (Co-Simulation: the FMU's own solver at the communication step;
Model Exchange: CVode) from the FMU's start values, with its inputs held at their start values
except where :data:`INPUT_SIGNALS` gives a model's inputs a signal that exercises it.
:func:`validate` checks the tree with fmpy's ``validate_vendor_repo`` rules.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

PLATFORM = "linux64"
#: cross-check folder name -> the fmpy interface
INTERFACES = {"cs": "CoSimulation", "me": "ModelExchange"}
#: relative tolerance of the Model Exchange reference runs (CVode)
REL_TOL = 1e-8
#: output points per reference: at most MAX_ROWS (the rules cap a CSV at 1 MB), at least
#: MIN_ROWS (the default step is refined by an integer factor)
MAX_ROWS = 1000
MIN_ROWS = 200

#: input signals of the reference runs, model -> input -> [(time, value), ...], linear between
#: the points and held outside them; an input not listed keeps its start value
INPUT_SIGNALS: dict[str, dict[str, list[tuple[float, float]]]] = {
    # a driving torque rising to 30 N.m in 10 ms against 40 N.m on the wheel (20 N.m at the
    # pinion through rb2/rb1 = 2): the pair first rolls back, then accelerates in drive contact
    "GearPairTorsional": {"T1": [(0.0, 0.0), (0.01, 30.0)], "T2": [(0.0, 40.0)]},
    # the shaft speed run up to 500 rad/s: the torque-speed line and the start-up ramp
    "Motor": {"speed": [(0.0, 0.0), (0.1, 500.0)]},
    # flange A at 100 rad/s, flange B catching up: the twist grows, then stays
    "Shaft": {"speedA": [(0.0, 100.0)], "speedB": [(0.0, 0.0), (0.1, 100.0)]},
    # a drive torque rising to 10 N.m: the inertia speeds up against its resistance
    "Load": {"driveTorque": [(0.0, 0.0), (0.1, 10.0)]},
}


#: reference windows shorter than a model's default experiment, model -> stop time: GearPair's
#: default case (xi = 0.05, light load) is chaotic, so two correct solvers part: its
#: Co-Simulation and CVode results differ by 1e-6 after one period and 1e-2 after 25 (measured);
#: 15 periods keep them within the cross-check's band
STOP_TIMES: dict[str, float] = {"GearPair": 15 * 2 * math.pi}


@dataclass(frozen=True)
class Entry:
    """One FMU and interface of the tree."""

    fmu: Path
    fmi_version: str          # "2.0" or "3.0"
    interface: str            # "cs" or "me"
    model: str                # the FMU's file name without .fmu (= its model identifier)
    tool: str
    tool_version: str
    model_description: Any

    def directory(self, out: str | os.PathLike[str]) -> Path:
        """``out/fmus/<version>/<cs|me>/linux64/<tool>/<tool version>/<Model>``."""
        return Path(out, "fmus", self.fmi_version, self.interface, PLATFORM, self.tool,
                    self.tool_version, self.model)


def tool_of(generation_tool: str | None) -> tuple[str, str]:
    """(tool, version) of a ``generationTool`` such as "gearpair package-fmu 0.1.0"."""
    words = (generation_tool or "unknown").split()
    if len(words) > 1 and words[-1][:1].isdigit():
        return "-".join(words[:-1]), words[-1]
    return "-".join(words), "unknown"


def find_fmus(fmu_dir: str | os.PathLike[str]) -> list[Path]:
    """The FMI 2.0 FMUs ``fmu_dir/*.fmu`` and the FMI 3.0 ones ``fmu_dir/fmi3/*.fmu``."""
    base = Path(fmu_dir)
    return sorted(base.glob("*.fmu")) + sorted((base / "fmi3").glob("*.fmu"))


def entries(fmu_dir: str | os.PathLike[str]) -> list[Entry]:
    """One :class:`Entry` per FMU found and interface it declares."""
    from fmpy import read_model_description

    out = []
    for fmu in find_fmus(fmu_dir):
        md = read_model_description(str(fmu), validate=False)
        tool, version = tool_of(md.generationTool)
        for interface, attribute in (("cs", "coSimulation"), ("me", "modelExchange")):
            if getattr(md, attribute) is not None:
                out.append(Entry(fmu, md.fmiVersion, interface, fmu.stem, tool, version, md))
    return out


def experiment(md: Any) -> tuple[float, float, float]:
    """(start, stop, output interval): the default experiment (its stop time shortened by
    :data:`STOP_TIMES`), its step multiplied or divided by an integer so that there are
    :data:`MIN_ROWS` to :data:`MAX_ROWS` intervals."""
    de = md.defaultExperiment
    start = float(de.startTime) if de is not None and de.startTime is not None else 0.0
    stop = float(de.stopTime) if de is not None and de.stopTime is not None else start + 1.0
    stop = STOP_TIMES.get(md.modelName, stop)
    step = float(de.stepSize) if de is not None and de.stepSize is not None else 0.0
    if step <= 0.0:
        step = (stop - start) / 500
    intervals = (stop - start) / step
    if intervals > MAX_ROWS:
        step *= math.ceil(intervals / MAX_ROWS - 1e-9)
    elif intervals < MIN_ROWS:
        step /= math.ceil(MIN_ROWS / intervals - 1e-9)
    return start, stop, step


def inputs_of(md: Any) -> list[Any]:
    """The scalar Real/Float64 inputs of a model description."""
    return [v for v in md.modelVariables
            if v.causality == "input" and v.type in ("Real", "Float64") and not v.dimensions]


def outputs_of(md: Any) -> list[str]:
    """The names of the scalar outputs (what the reference records)."""
    return [v.name for v in md.modelVariables if v.causality == "output" and not v.dimensions]


def input_table(model: str, inputs: Sequence[Any], start: float, stop: float) -> np.ndarray:
    """The input signals as a structured array (time first): at the start and stop times and
    at every point of :data:`INPUT_SIGNALS` between them."""
    signals = INPUT_SIGNALS.get(model, {})
    times = {start, stop}
    for points in signals.values():
        times.update(t for t, _ in points if start < t < stop)
    t = np.array(sorted(times))
    table = np.zeros(len(t), dtype=[("time", np.float64)] + [(v.name, np.float64)
                                                            for v in inputs])
    table["time"] = t
    for v in inputs:
        points = signals.get(v.name) or [(start, float(v.start or 0.0))]
        table[v.name] = np.interp(t, [p[0] for p in points], [p[1] for p in points])
    return table


def reference(entry: Entry, inputs: np.ndarray | None) -> tuple[np.ndarray, dict[str, float]]:
    """The reference run of an entry and its options (the ``_ref.opt`` values)."""
    from fmpy import simulate_fmu

    start, stop, interval = experiment(entry.model_description)
    me = entry.interface == "me"
    result = simulate_fmu(str(entry.fmu), fmi_type=INTERFACES[entry.interface],
                          start_time=start, stop_time=stop, output_interval=interval,
                          solver="CVode", relative_tolerance=REL_TOL if me else None,
                          record_events=False, input=inputs,
                          output=outputs_of(entry.model_description))
    options = {"StartTime": start, "StopTime": stop, "StepSize": 0.0 if me else interval,
               "RelTol": REL_TOL if me else 0.0, "OutputIntervalLength": interval}
    return np.asarray(result), options


def _number(value: Any) -> str:
    """A C literal: integers (and booleans, as 0/1) without a decimal point."""
    if isinstance(value, (bool, int, np.integer, np.bool_)):
        return str(int(value))
    return repr(float(value))


def write_table(path: Path, table: np.ndarray) -> None:
    """A CSV by the rules' Appendix B: quoted names, time first, C float literals, 0/1."""
    names = list(table.dtype.names or ())
    lines = [",".join(f'"{n}"' for n in names)]
    for row in table:
        lines.append(",".join(_number(row[n]) for n in names))
    path.write_text("\n".join(lines) + "\n")


def write_options(path: Path, options: Mapping[str, float]) -> None:
    """The ``_ref.opt`` file: one ``name, value`` per line, numbers only (fmpy's reader takes
    every two-field line as a number, so the optional SolverType is left to the ReadMe)."""
    path.write_text("".join(f"{k}, {_number(v)}\n" for k, v in options.items()))


def readme(entry: Entry, options: Mapping[str, float], inputs: np.ndarray | None,
           solver: str) -> str:
    """The ``ReadMe.md`` of an entry."""
    import fmpy

    md = entry.model_description
    interface = "Co-Simulation" if entry.interface == "cs" else "Model Exchange"
    how = ("the FMU's own fixed-step solver (RK4 sub-steps), one communication step per "
           f"output point ({options['StepSize']:g} s)"
           if entry.interface == "cs" else f"CVode with relative tolerance {REL_TOL:g}, output "
           f"every {options['OutputIntervalLength']:g} s")
    if inputs is None:
        signal = "The model has no inputs."
    else:
        signal = (f"Inputs: `{entry.model}_in.csv`, linear between its rows: "
                  + "; ".join(_signal_text(entry.model, v) for v in inputs_of(md)) + ".")
    return "\n".join([
        f"# {entry.model} (FMI {entry.fmi_version} {interface}, {PLATFORM})", "",
        md.description or "", "",
        f"- Exporting tool: {md.generationTool} (the GearPair FMU project); model version "
        f"{md.version or 'unknown'}.",
        "- Platform: x86_64 Linux, glibc 2.17 or newer; the binary needs nothing but glibc's "
        "own libraries.",
        f"- Reference (`{entry.model}_ref.csv`): every scalar output from the start values, "
        f"{options['StartTime']:g} s to {options['StopTime']:g} s, computed with fmpy "
        f"{fmpy.__version__} using {how} ({solver}).",
        f"- {signal}",
        "- Checked with fmpy's cross-check validation (`validate_vendor_repo`).", ""])


def _signal_text(model: str, variable: Any) -> str:
    points = INPUT_SIGNALS.get(model, {}).get(variable.name)
    unit = f" {variable.unit}" if getattr(variable, "unit", None) else ""
    if not points:
        return f"{variable.name} held at its start value {float(variable.start or 0.0):g}{unit}"
    return f"{variable.name} " + ", ".join(f"{v:g}{unit} at {t:g} s" for t, v in points)


def write_entry(entry: Entry, out: str | os.PathLike[str]) -> Path:
    """The directory of one entry, with all its files; returns the directory."""
    d = entry.directory(out)
    d.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(entry.fmu, d / f"{entry.model}.fmu")
    start, stop, _ = experiment(entry.model_description)
    inputs = inputs_of(entry.model_description)
    table = input_table(entry.model, inputs, start, stop) if inputs else None
    if table is not None:
        write_table(d / f"{entry.model}_in.csv", table)
    result, options = reference(entry, table)
    solver = "FixedStep" if entry.interface == "cs" else "CVode"
    write_table(d / f"{entry.model}_ref.csv", result)
    write_options(d / f"{entry.model}_ref.opt", options)
    (d / "ReadMe.md").write_text(readme(entry, options, table, solver))
    return d


def build(fmu_dir: str | os.PathLike[str], out: str | os.PathLike[str],
          progress: bool = True) -> list[Path]:
    """The whole tree under ``out`` (its ``fmus/`` replaced); returns the model directories."""
    from tqdm import tqdm

    todo = entries(fmu_dir)
    if not todo:
        raise FileNotFoundError(f"no FMUs in {fmu_dir} or {Path(fmu_dir) / 'fmi3'} (build "
                                "them with ./scripts/build-fmu)")
    shutil.rmtree(Path(out, "fmus"), ignore_errors=True)
    return [write_entry(e, out) for e in tqdm(todo, desc="cross-check", unit="FMU",
                                               disable=not progress)]


def validate(out: str | os.PathLike[str]) -> tuple[int, list[str]]:
    """(model directories checked, problems) of the tree under ``out``: fmpy's
    ``validate_vendor_repo.validate_repo``, which checks FMI 1.0 and 2.0 directories only, and
    its per-directory check ``validate_test_fmu`` on every other (FMI 3.0) directory."""
    from fmpy.cross_check.validate_vendor_repo import validate_repo, validate_test_fmu

    count, _, problems = validate_repo(str(out))
    problems = list(problems)
    for d in sorted(Path(out, "fmus").glob(f"*/*/{PLATFORM}/*/*/*")):
        if d.parts[-6] not in ("1.0", "2.0"):
            problems += validate_test_fmu(str(d))
    return count, problems
