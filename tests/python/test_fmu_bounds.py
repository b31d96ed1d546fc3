"""Bounded cost, resolution where the model goes, and outputs inside their declared ranges,
through fmpy on the packaged FMI 2.0 FMUs (issue 21's holes 1 and 4).

Before the fixes: GearPairTorsional with T1 = 10 N.m spun up and one step of 100 s did not
return within 240 s (every sub-step held a contact change at high speed); Shaft with stiffness
0, damping 1e12 and speeds at their limits returned twist 2e12 (declared max 1e12) with fmi2OK.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from conftest import ROOT, LogRecord, capture_callbacks

FMU_DIR = ROOT / "target" / "fmu"


class Component:
    """A Co-Simulation instance of one of the FMI 2.0 FMUs, with its log and values by name."""

    def __init__(self, model: str, tmp_path: Path, **values: float | int) -> None:
        path = FMU_DIR / f"{model}.fmu"
        if not path.is_file():
            pytest.fail(f"{path} does not exist; build it with ./scripts/build-fmu",
                        pytrace=False)
        md = read_model_description(str(path))
        self.vars = {v.name: v for v in md.modelVariables}
        self.log = LogRecord()
        self._callbacks = capture_callbacks(self.log)
        self.slave = FMU2Slave(guid=md.guid,
                               unzipDirectory=extract(str(path), unzipdir=str(tmp_path / model)),
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=model)
        self.slave.instantiate(callbacks=self._callbacks)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.set(**values)
        self.slave.exitInitializationMode()

    def set(self, **values: float | int) -> None:
        """Set Real and Integer variables by name."""
        for name, value in values.items():
            var = self.vars[name]
            if var.type == "Integer":
                self.slave.setInteger([var.valueReference], [int(value)])
            else:
                self.slave.setReal([var.valueReference], [float(value)])

    def get(self, name: str) -> float:
        """A Real variable by name."""
        return float(self.slave.getReal([self.vars[name].valueReference])[0])

    def xv(self) -> tuple[float, float]:
        """GearPair's state."""
        return self.get("x"), self.get("v")

    def free(self) -> None:
        """Terminate and free the instance."""
        self.slave.terminate()
        self.slave.freeInstance()


def refused(fmu: Component, t: float, step: float) -> str:
    """The message of a refused step (it must be refused)."""
    with pytest.raises(FMICallException):
        fmu.slave.doStep(currentCommunicationPoint=t, communicationStepSize=step)
    return fmu.log[-1][2]


def test_the_torsional_spin_up_ends_where_the_mesh_period_is_no_longer_resolved(
        tmp_path: Path) -> None:
    """T1 = 10 N.m against nothing spins the pinion up without bound; one step of 10 s (the
    longest the work budget allows at stepSize 2e-6 s: 100 s is refused before it starts) is
    undone where a mesh period spans fewer than 20 sub-steps, naming a stepSize that resolves
    it, and the instance keeps its state; the step it can make is then taken."""
    fmu = Component("GearPairTorsional", tmp_path, T1=10.0)
    assert "take steps of at most 1e1" in refused(fmu, 0.0, 100.0)
    message = refused(fmu, 0.0, 10.0)
    assert "fewer than the 20 that resolve the mesh excitation" in message, message
    assert "the step was undone" in message
    assert fmu.get("omega1") == 0.0 and fmu.get("theta1") == 0.0
    fmu.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
    assert fmu.get("omega1") > 0.0
    fmu.free()


def test_a_step_that_runs_out_of_work_inside_is_undone_with_a_shorter_step(
        tmp_path: Path) -> None:
    """GearPair at 8 sub-steps per period under light load has a contact change in most
    sub-steps, each with a crossing search: the longest step the sub-step count allows runs out
    of the call's work budget (2e7 RK4 evaluations) inside; it is undone, x and v are those
    before it, and the shorter step it names is taken."""
    fmu = Component("GearPair", tmp_path, xi=0.05, Fh=0.3, stepsPerPeriod=8)
    before = fmu.xv()
    longest = 2e7 * (2 * math.pi / 8)
    message = refused(fmu, 0.0, longest)
    assert "RK4 evaluations" in message and "take steps of at most" in message, message
    assert fmu.xv() == before
    advised = float(re.search(r"take steps of at most ([-+.\deE]+)", message).group(1))
    assert 0.0 < advised < longest
    fmu.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=advised)
    assert fmu.xv() != before
    fmu.free()


def test_shaft_twist_stays_inside_its_declared_range(tmp_path: Path) -> None:
    """Stiffness 0, damping 1e12, speeds +-1e12 (their declared limits): a 1 s step would give
    twist 2e12, beyond its declared max 1e12; it is undone and the twist stays 0; a step whose
    twist stays inside (0.4 s: 8e11) is taken."""
    fmu = Component("Shaft", tmp_path, stiffness=0.0, damping=1e12)
    fmu.set(speedA=1e12, speedB=-1e12)
    message = refused(fmu, 0.0, 1.0)
    assert "twist left its declared range" in message, message
    assert fmu.get("twist") == 0.0
    fmu.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.4)
    assert fmu.get("twist") == pytest.approx(8e11, rel=1e-12)
    fmu.free()
