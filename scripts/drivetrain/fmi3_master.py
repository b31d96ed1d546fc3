"""A fixed-step Jacobi master over FMI 3.0 Co-Simulation FMUs that ends a communication step
early where a component returns early (fmi3DoStep's ``earlyReturn``).

Without early returns it is :class:`~drivetrain.master.JacobiMaster`'s scheme call for call
(both are a :class:`~drivetrain.master.CouplingMaster`: libcosim's initialisation, inputs of
step k+1 = outputs read right after step k, communication points from an integer count of
nanoseconds), so on the same FMUs it gives the FMI 2.0 master's numbers bit for bit.

With early returns (``early_return`` names the instances instantiated with
``earlyReturnAllowed``; GearPairTorsional returns at every located contact change inside a step):

1. from the communication point t towards the next grid point t_{k+1}, the early-returning
   instances step first, with the inputs of t (Jacobi); when one of them returns early at
   ``lastSuccessfulTime`` t_e < t_{k+1}, the step ends at t_e for everybody: an early-returning
   instance stepped before it that went further is set back with ``fmi3SetFMUState`` (saved
   before its step) and steps again to t_e;
2. the other instances step from t to the step's end;
3. an instance that asks for event handling (``eventModeUsed``) goes through event mode
   (``fmi3EnterEventMode``, ``fmi3UpdateDiscreteStates`` until no new discrete states are
   needed, ``fmi3EnterStepMode``);
4. outputs are read and the connections transferred, as after any step. t_e is a communication
   point; the next step goes from t_e to t_{k+1} (or to the next early return).

So every contact change of the gear pair is a communication point, at which the shafts get the
gear speeds and the gear gets the shaft torques of that instant.

Example::

    master = EarlyReturnMaster(models, 1e-4, start_values, connections, record,
                               early_return={"gear"}, event_mode=True)
    result = master.run(1000)          # 1000 grid steps; result.time has the early returns too
    master.early_returns               # [(time, "gear"), ...]
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fmpy.fmi3 import FMU3Slave

from .master import Connection, CouplingMaster, FMUCallError, LoggedInstance, Value, extracted

#: fmpy's FMI 3.0 getter / setter suffix for each variable type
_TYPES = ("Float64", "Int32", "Boolean", "UInt64")


class Fmi3CallError(FMUCallError):
    """An FMI 3.0 call failed; the message carries what the FMU logged."""


@dataclass(frozen=True)
class StepOutcome:
    """What fmi3DoStep reported."""

    event_handling_needed: bool
    early_return: bool
    last_successful_time: float


class Slave3(LoggedInstance):
    """One FMU3Slave instance with name-based, type-batched access and a recorded log."""

    error = Fmi3CallError

    def __init__(self, fmu: str | Path, name: str, event_mode: bool = False,
                 early_return: bool = False) -> None:
        super().__init__(name)
        self.unzipdir, self.md = extracted(fmu)
        if self.md.fmiVersion != "3.0" or self.md.coSimulation is None:
            raise ValueError(f"{fmu} is not an FMI 3.0 Co-Simulation FMU")
        self.event_mode = event_mode
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=str(self.unzipdir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self._freed = True
        self._call("fmi3InstantiateCoSimulation", self.fmu.instantiate,
                   eventModeUsed=event_mode, earlyReturnAllowed=early_return,
                   logMessage=self._logger)
        self._freed = False

    def _logger(self, _env: Any, status: int, category: bytes, message: bytes) -> None:
        self.log.append((int(status), (category or b"").decode("utf-8", "replace"),
                         (message or b"").decode("utf-8", "replace")))

    def _accessor(self, kind: str, verb: str) -> Any:
        if kind not in _TYPES:
            raise TypeError(f"{self.name}: variables of type {kind} are not supported")
        return getattr(self.fmu, f"{verb}{kind}")

    def set_values(self, values: Mapping[str, Value]) -> None:
        """Set variables by name, one call per type."""
        by_type: dict[str, tuple[list[int], list[Value]]] = {}
        for name, value in values.items():
            v = self.variables[name]
            refs, vals = by_type.setdefault(v.type, ([], []))
            refs.append(v.valueReference)
            vals.append(float(value) if v.type == "Float64" else
                        bool(value) if v.type == "Boolean" else int(value))
        for kind, (refs, vals) in by_type.items():
            self._call(f"fmi3Set{kind}", self._accessor(kind, "set"), refs, vals)

    def reader(self, names: Sequence[str]) -> Callable[[], list[Value]]:
        """A function returning the values of ``names`` (in that order), one call per type."""
        groups: dict[str, list[tuple[int, int]]] = {}
        for i, name in enumerate(names):
            v = self.variables[name]
            groups.setdefault(v.type, []).append((i, v.valueReference))
        plan = [(self._accessor(kind, "get"), [i for i, _ in items], [r for _, r in items])
                for kind, items in groups.items()]

        def read() -> list[Value]:
            out: list[Value] = [0.0] * len(names)
            for getter, slots, refs in plan:
                for slot, value in zip(slots, getter(refs)):
                    out[slot] = value
            return out

        return read

    def enter_initialization(self, start_time: float) -> None:
        """fmi3EnterInitializationMode(startTime), no tolerance, no stop time (as libcosim)."""
        self._call("fmi3EnterInitializationMode", self.fmu.enterInitializationMode,
                   startTime=start_time)

    def exit_initialization(self) -> None:
        """fmi3ExitInitializationMode; with event mode, the event iteration that follows."""
        self._call("fmi3ExitInitializationMode", self.fmu.exitInitializationMode)
        if self.event_mode:
            self._update_discrete_states()

    def _update_discrete_states(self) -> None:
        for _ in range(100):
            new_states_needed = self._call("fmi3UpdateDiscreteStates",
                                           self.fmu.updateDiscreteStates)[0]
            if not new_states_needed:
                break
        else:
            raise Fmi3CallError(f"{self.name}: the event iteration did not end")
        self._call("fmi3EnterStepMode", self.fmu.enterStepMode)

    def handle_event(self) -> None:
        """Event mode after a step that asked for it."""
        self._call("fmi3EnterEventMode", self.fmu.enterEventMode)
        self._update_discrete_states()

    def do_step(self, t: float, dt: float) -> StepOutcome:
        """fmi3DoStep(t, dt)."""
        event, terminate, early, last = self._call(f"fmi3DoStep({t}, {dt})", self.fmu.doStep,
                                                   t, dt)
        if terminate:
            raise Fmi3CallError(f"{self.name}: fmi3DoStep asked to terminate at {last}")
        return StepOutcome(bool(event), bool(early), float(last))

    def get_state(self) -> Any:
        """fmi3GetFMUState (a new state each call; free it with :meth:`free_state`)."""
        return self._call("fmi3GetFMUState", self.fmu.getFMUState)

    def set_state(self, state: Any) -> None:
        """fmi3SetFMUState."""
        self._call("fmi3SetFMUState", self.fmu.setFMUState, state)

    def free_state(self, state: Any) -> None:
        """fmi3FreeFMUState."""
        self._call("fmi3FreeFMUState", self.fmu.freeFMUState, state)

    def free(self) -> None:
        """Terminate (when possible) and free; safe to call twice."""
        if self._freed:
            return
        self._freed = True
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()


class EarlyReturnMaster(CouplingMaster[Slave3]):
    """The FMI 3.0 Jacobi master of the module docstring.

    Parameters are those of :class:`~drivetrain.master.CouplingMaster` (no functions), plus
    ``early_return``: the instances instantiated with earlyReturnAllowed, and ``event_mode``:
    instantiate those with eventModeUsed too.
    """

    def __init__(self, models: Mapping[str, str | Path], step_size: float,
                 start_values: Mapping[str, Mapping[str, Value]] | None = None,
                 connections: Iterable[Connection] = (), record: Sequence[str] = (),
                 early_return: Iterable[str] = (), event_mode: bool = False,
                 start_time: float = 0.0) -> None:
        super().__init__(models, step_size, start_values, connections, (), record, start_time)
        wanted = set(early_return)
        unknown = wanted - set(self.models)
        if unknown:
            raise ValueError(f"early_return names unknown instances {sorted(unknown)}")
        self.early_return = [n for n in self.models if n in wanted]
        self.event_mode = event_mode
        #: (time, instance) of every early return
        self.early_returns: list[tuple[float, str]] = []

    def _instantiate(self, name: str, path: Path) -> Slave3:
        allowed = name in self.early_return
        return Slave3(path, name, event_mode=self.event_mode and allowed, early_return=allowed)

    def _enter_initialization(self, slave: Slave3, start_time: float) -> None:
        slave.enter_initialization(start_time)

    def _step_early_returning(self, t: float, end: float) -> tuple[float, set[str]]:
        """Step the early-returning instances from t towards ``end``; (the step's end, the
        instances that returned early there or ask for event handling)."""
        saved: dict[str, Any] = {}
        reached: dict[str, float] = {}
        events: set[str] = set()
        try:
            for name in self.early_return:
                slave = self.slaves[name]
                self._set_pending(name)
                if len(self.early_return) > 1:
                    saved[name] = slave.get_state()
                outcome = slave.do_step(t, end - t)
                reached[name] = outcome.last_successful_time
                if outcome.event_handling_needed:
                    events.add(name)
                if outcome.early_return and outcome.last_successful_time < end:
                    end = outcome.last_successful_time
                    self.early_returns.append((end, name))
                    for other in [n for n, r in reached.items() if r > end]:
                        self.slaves[other].set_state(saved[other])
                        again = self.slaves[other].do_step(t, end - t)
                        reached[other] = again.last_successful_time
                        events.discard(other)
                        if again.event_handling_needed:
                            events.add(other)
        finally:
            for name, state in saved.items():
                self.slaves[name].free_state(state)
        return end, events

    def step(self) -> None:
        """From the current communication point to the next grid point or early return."""
        t = self.time
        target = self.time_at(self.grid_steps + 1)
        end, events = self._step_early_returning(t, target)
        for name, slave in self.slaves.items():
            if name in self.early_return:
                continue
            self._set_pending(name)
            slave.do_step(t, end - t)
        for name in events:
            self.slaves[name].handle_event()
        for name in self.slaves:
            self._read(name)
        if end == target:
            self.grid_steps += 1
        self.time = end
        self._transfer()


def fmi3_models(models: Mapping[str, Path], fmi3_dir: Path) -> dict[str, Path]:
    """The same instances with the FMI 3.0 FMU of each model (``fmi3_dir/<Model>.fmu``)."""
    out = {}
    for name, path in models.items():
        candidate = Path(fmi3_dir) / Path(path).name
        if not candidate.is_file():
            raise FileNotFoundError(f"{candidate} does not exist; build it with "
                                    "./scripts/build-fmu")
        out[name] = candidate
    return out
