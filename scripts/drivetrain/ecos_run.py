"""The drivetrain and the SSP systems under Ecos (ecospy), for comparison with
:mod:`drivetrain.master`: :func:`run` builds the system from FMUs and connections, :func:`run_ssp`
loads an SSP file; both step it one communication step at a time and read the ports after each.

What Ecos does (read from Ecos's ``simulation.cpp`` and ``fixed_step_algorithm.cpp``):

* ``init``: per instance ``fmi2SetupExperiment`` + ``fmi2EnterInitializationMode`` and the
  parameter set; N rounds (N = instances) of "apply sets, apply gets" per instance followed by
  the connection transfers; per instance ``fmi2ExitInitializationMode`` and "apply gets"; one
  more transfer; then "apply sets, apply gets" per instance. The inputs of the first step are the
  outputs at t_0 after initialisation -- as in libcosim.
* ``step``: per instance "apply sets, ``fmi2DoStep(t, H)``, apply gets"; then the connection
  transfers and once more "apply sets, apply gets" per instance. The transfers use the values
  read right after the step, so a direct-feedthrough output (``Motor.torque``) reaches its target
  computed with the input of before the step: the same coupling as libcosim and
  :class:`~drivetrain.master.JacobiMaster`.
* the difference: Ecos keeps time as a running floating-point sum ``t += H``, where libcosim and
  the fmpy master compute ``k * H`` from an integer count. The gear pair snaps communication
  points to its sub-step grid, so its state does not see this; the motor's ramp does, at the
  level of the last bits of ``t`` (relative differences ~1e-15).

A speed-dependent load is set with ``set_real`` between steps from the wheel speed read after
the step; Ecos applies it at the start of the next step.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from fmpy import read_model_description

from .master import Connection, MasterUnavailable, Result, Value

if TYPE_CHECKING:
    from .ssd import SystemStructure


class EcosUnavailable(MasterUnavailable):
    """ecospy or its native library cannot be loaded."""


def _ecospy() -> Any:
    """The ecospy module (EcosLib, EcosSimulation, EcosSimulationStructure), its log level set
    to warnings."""
    try:
        import ecospy
    except OSError as e:  # the native libecosc could not be loaded
        raise EcosUnavailable(
            f"ecospy cannot load its native library libecosc.so: {e}. It needs Intel TBB: on "
            "Debian/Ubuntu `apt-get install -y libtbb12`.") from e
    ecospy.EcosLib.set_log_level("warn")
    return ecospy


def _typed(fmu: str | Path, variable: str, value: Value) -> Value:
    """``value`` as the Python type Ecos's parameter set maps to the variable's FMI type."""
    md = read_model_description(str(fmu), validate=False)
    kind = next(v.type for v in md.modelVariables if v.name == variable)
    converted: Value = {"Real": float, "Integer": int, "Boolean": bool}[kind](value)
    return converted


def _ecos_name(port: str) -> str:
    instance, _, variable = port.partition(".")
    return f"{instance}::{variable}"


def _record(sim: Any, ports: Sequence[str], integer_ports: Sequence[str], n_steps: int,
            initial: bool, between_steps: Callable[[Callable[[str], float]], None] | None = None
            ) -> Result:
    """Step an initialised simulation ``n_steps`` times one communication step each, reading
    ``ports`` after every step (and before the first with ``initial``); ``between_steps(read)``
    runs before every step (it may set inputs from ``read(port)``). Terminates the simulation."""
    integer = set(integer_ports)

    def read(port: str) -> float:
        if port in integer:
            return float(sim.get_integer(_ecos_name(port)))
        return float(sim.get_real(_ecos_name(port)))

    times: list[float] = [sim.get_time()] if initial else []
    rows = [[read(p) for p in ports]] if initial else []
    for _ in range(n_steps):
        if between_steps is not None:
            between_steps(read)
        times.append(sim.step(1))
        rows.append([read(p) for p in ports])
    sim.terminate()
    data = np.asarray(rows, dtype=float).reshape(len(rows), len(ports))
    return Result(np.asarray(times), {p: data[:, i] for i, p in enumerate(ports)})


def run(models: Mapping[str, str | Path], step_size: float, n_steps: int,
        start_values: Mapping[str, Mapping[str, Value]] | None = None,
        connections: Sequence[Connection] = (), record: Sequence[str] = (),
        integer_ports: Sequence[str] = (),
        load: tuple[str, str, Callable[[float], float]] | None = None) -> Result:
    """Run the system ``n_steps`` communication steps under Ecos.

    ``integer_ports`` are the recorded ports of type Integer. ``load = (source port, target port,
    law)`` sets ``target = law(source)`` before every step. Returns the recorded ports after every
    step (first row t_1) with the times Ecos reports.
    """
    ecospy = _ecospy()
    structure = ecospy.EcosSimulationStructure()
    sim = None
    try:
        for name, path in models.items():
            structure.add_model(name, str(path))
        for c in connections:
            structure.make_real_connection(_ecos_name(c.source), _ecos_name(c.target))
        parameters = {f"{name}::{k}": _typed(models[name], k, v)
                      for name, values in (start_values or {}).items()
                      for k, v in values.items()}
        if parameters and not structure.add_parameter_set("init", parameters):
            raise RuntimeError(f"Ecos parameter set: {ecospy.EcosLib.get_last_error()}")
        sim = ecospy.EcosSimulation(structure=structure, step_size=step_size)
        if not sim.init(0.0, "init" if parameters else None):
            raise RuntimeError(f"Ecos init failed: {ecospy.EcosLib.get_last_error()}")

        def apply_load(read: Callable[[str], float]) -> None:
            assert load is not None
            sim.set_real(_ecos_name(load[1]), load[2](read(load[0])))

        return _record(sim, record, integer_ports, n_steps, initial=False,
                       between_steps=apply_load if load is not None else None)
    finally:
        if sim is not None:
            sim.free()
        structure.free()


def run_ssp(system: SystemStructure, step_size: float, n_steps: int) -> Result:
    """The SSP system under Ecos, loaded from the SSP file alone and initialised with its
    parameter set; every output of every component from t_0 on."""
    from . import ssd

    ecospy = _ecospy()
    ports = ssd.outputs(system)
    integer = [p for p in ports if ssd.variable(system, p).type == "Integer"]
    sim = ecospy.EcosSimulation(ssp_path=str(system.path), step_size=step_size)
    try:
        names = system.parameter_set_names
        if len(names) > 1:
            raise ValueError(f"{system.path}: Ecos applies one parameter set by name; this "
                             f"system has {names}")
        if not sim.init(system.experiment.start_time, names[0] if names else None):
            raise RuntimeError(f"Ecos init failed: {ecospy.EcosLib.get_last_error()}")
        return _record(sim, ports, integer, n_steps, initial=True)
    finally:
        sim.free()
