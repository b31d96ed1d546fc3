"""The drivetrain under Ecos (ecospy), for comparison with :mod:`drivetrain.master`.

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

from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
from fmpy import read_model_description

from .master import Connection, Result, Value


class EcosUnavailable(RuntimeError):
    """ecospy or its native library cannot be loaded."""


def _typed(fmu: str | Path, variable: str, value: Value) -> Value:
    """``value`` as the Python type Ecos's parameter set maps to the variable's FMI type."""
    md = read_model_description(str(fmu), validate=False)
    kind = next(v.type for v in md.modelVariables if v.name == variable)
    return {"Real": float, "Integer": int, "Boolean": bool}[kind](value)


def _ecos_name(port: str) -> str:
    instance, _, variable = port.partition(".")
    return f"{instance}::{variable}"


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
    try:
        from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
    except OSError as e:  # the native libecosc could not be loaded
        raise EcosUnavailable(
            f"ecospy cannot load its native library libecosc.so: {e}. It needs Intel TBB: on "
            "Debian/Ubuntu `apt-get install -y libtbb12`.") from e
    EcosLib.set_log_level("warn")
    structure = EcosSimulationStructure()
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
            raise RuntimeError(f"Ecos parameter set: {EcosLib.get_last_error()}")
        sim = EcosSimulation(structure=structure, step_size=step_size)
        if not sim.init(0.0, "init" if parameters else None):
            raise RuntimeError(f"Ecos init failed: {EcosLib.get_last_error()}")

        def read(port: str) -> float:
            if port in integer_ports:
                return float(sim.get_integer(_ecos_name(port)))
            return sim.get_real(_ecos_name(port))

        if load is not None:
            sim.set_real(_ecos_name(load[1]), load[2](read(load[0])))
        times, rows = [], []
        for _ in range(n_steps):
            times.append(sim.step(1))
            rows.append([read(p) for p in record])
            if load is not None:
                sim.set_real(_ecos_name(load[1]), load[2](read(load[0])))
        sim.terminate()
    finally:
        if sim is not None:
            sim.free()
        structure.free()
    data = np.asarray(rows, dtype=float).reshape(n_steps, len(record))
    return Result(np.asarray(times), {p: data[:, i] for i, p in enumerate(record)})
