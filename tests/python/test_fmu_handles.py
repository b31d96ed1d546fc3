"""Handles belong to their library copy: two FMUs of this project in one process (issue 21).

Every FMU carries its own copy of the library. Loaded from two paths, GearPair's and Motor's
binaries are two copies in one process, and before handles were tagged both numbered their
instances 0x10, 0x20, ... and their FMU states 0x1, 0x2, ...: Motor's fmi2GetReal accepted
GearPair's instance handle and read Motor's own values, and Motor's fmi2FreeInstance of that
handle freed the live Motor instance. Here an importer's mix-up is made on purpose, through fmpy's
raw function tables, in FMI 2.0 and 3.0, for instance and FMU-state handles, and across the two
FMI versions of one copy. Every mixed-up call must be refused (status Error, which fmpy raises)
and leave both instances exactly as they were and usable.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from conftest import require_fmu

FMI2_DIR = require_fmu().parent
ERROR = 3


@dataclass
class Loaded:
    """One instantiated and initialised FMU: fmpy's slave and the value references it reads."""

    slave: Any
    version: int
    real_refs: list[int]

    def reals(self) -> list[float]:
        if self.version == 2:
            return list(self.slave.getReal(self.real_refs))
        return list(self.slave.getFloat64(self.real_refs))

    def step(self, t: float, h: float) -> None:
        self.slave.doStep(t, h)


def _open(fmu: Path, root: Path, name: str) -> Loaded:
    """Extract ``fmu`` into its own directory (so its binary is a copy of its own), instantiate
    and initialise it."""
    unzip = root / name
    extract(str(fmu), unzipdir=str(unzip))
    md = read_model_description(str(unzip), validate=False)
    refs = [v.valueReference for v in md.modelVariables
            if v.type in ("Real", "Float64") and not v.dimensions]
    kind = FMU2Slave if md.fmiVersion.startswith("2") else FMU3Slave
    guid = md.guid if md.fmiVersion.startswith("2") else md.instantiationToken
    slave = kind(guid=guid, unzipDirectory=str(unzip), instanceName=name,
                 modelIdentifier=md.coSimulation.modelIdentifier)
    slave.instantiate()
    version = 2 if kind is FMU2Slave else 3
    if version == 2:
        slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return Loaded(slave, version, refs)


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def pair(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[tuple[Loaded, Loaded]]:
    """GearPair and Motor of one FMI version, each from its own copy of the library."""
    folder = FMI2_DIR if request.param == 2 else FMI2_DIR / "fmi3"
    gear = _open(folder / "GearPair.fmu", tmp_path, "gear")
    motor = _open(folder / "Motor.fmu", tmp_path, "motor")
    assert gear.slave.dll._handle != motor.slave.dll._handle, "two copies of the library"
    yield gear, motor
    gear.slave.terminate()
    motor.slave.terminate()
    gear.slave.freeInstance()
    motor.slave.freeInstance()


def _fn(loaded: Loaded, name: str) -> Any:
    """The named function of ``loaded``'s copy (fmi2Name or fmi3Name), status-checked by fmpy."""
    return getattr(loaded.slave, f"fmi{loaded.version}{name}")


def _refused(call: Any, *args: Any) -> None:
    with pytest.raises(FMICallException) as info:
        call(*args)
    assert info.value.status == ERROR, info.value


def test_handles_of_two_copies_differ(pair: tuple[Loaded, Loaded]) -> None:
    gear, motor = pair
    assert gear.slave.component != motor.slave.component
    # A tag in the upper 24 bits: never a small number like the untagged 0x10 of old.
    assert gear.slave.component >= 1 << 40 and motor.slave.component >= 1 << 40
    assert gear.slave.component >> 40 != motor.slave.component >> 40


def test_another_copys_instance_handle_is_refused_and_touches_nothing(
        pair: tuple[Loaded, Loaded]) -> None:
    gear, motor = pair
    gear.step(0.0, 0.5)
    motor.step(0.0, 0.01)
    before = (gear.reals(), motor.reals())
    vrs = (ctypes.c_uint * 1)(motor.real_refs[0])
    out = (ctypes.c_double * 1)()
    getter = "GetReal" if motor.version == 2 else "GetFloat64"
    args = (vrs, 1, out) if motor.version == 2 else (vrs, 1, out, 1)
    _refused(_fn(motor, getter), gear.slave.component, *args)
    _refused(_fn(gear, getter), motor.slave.component, *args)
    # A step asked of Motor's library with GearPair's handle moves neither.
    do_step = _fn(motor, "DoStep")
    if motor.version == 2:
        _refused(do_step, gear.slave.component, 0.01, 0.01, 1)
    else:
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        _refused(do_step, gear.slave.component, 0.01, 0.01, True,
                 *[ctypes.byref(f) for f in flags], ctypes.byref(last))
    # Freeing GearPair's handle through Motor's library (returns nothing) frees neither.
    _fn(motor, "FreeInstance")(gear.slave.component)
    _fn(gear, "FreeInstance")(motor.slave.component)
    assert (gear.reals(), motor.reals()) == before
    gear.step(0.5, 0.5)
    motor.step(0.01, 0.01)


def test_another_copys_fmu_state_is_refused_and_touches_nothing(
        pair: tuple[Loaded, Loaded]) -> None:
    gear, motor = pair
    motor.step(0.0, 0.01)
    gear_state = gear.slave.getFMUState()
    motor_state = motor.slave.getFMUState()
    # Each copy's first state: numbered alike before tags, told apart now.
    assert gear_state.value != motor_state.value
    motor.step(0.01, 0.01)
    after = motor.reals()
    _refused(motor.slave.setFMUState, gear_state)
    _refused(motor.slave.freeFMUState, gear_state)
    _refused(motor.slave.serializeFMUState, gear_state)
    assert motor.reals() == after
    # Both states still work in their own copy.
    gear.slave.setFMUState(gear_state)
    motor.slave.setFMUState(motor_state)
    motor.step(0.01, 0.01)
    assert motor.reals() == after
    gear.slave.freeFMUState(gear_state)
    motor.slave.freeFMUState(motor_state)


def test_an_instance_handle_is_not_an_fmu_state(pair: tuple[Loaded, Loaded]) -> None:
    gear, _ = pair
    before = gear.reals()
    _refused(gear.slave.setFMUState, ctypes.c_void_p(gear.slave.component))
    assert gear.reals() == before


def test_one_copys_fmi2_handle_is_refused_by_its_fmi3_functions(tmp_path: Path) -> None:
    """The FMI 2.0 and 3.0 shells of one copy: a handle of one version is refused by the other."""
    fmi2 = _open(FMI2_DIR / "GearPair.fmu", tmp_path, "fmi2")
    # The FMI 3.0 GearPair, its binary replaced by the FMI 2.0 one's file: the same copy.
    unzip = tmp_path / "fmi3"
    extract(str(FMI2_DIR / "fmi3" / "GearPair.fmu"), unzipdir=str(unzip))
    binary = unzip / "binaries" / "x86_64-linux" / "GearPair.so"
    os.remove(binary)
    os.symlink(tmp_path / "fmi2" / "binaries" / "linux64" / "GearPair.so", binary)
    md = read_model_description(str(unzip), validate=False)
    shared = FMU3Slave(guid=md.instantiationToken, unzipDirectory=str(unzip),
                       modelIdentifier="GearPair", instanceName="shared")
    assert shared.dll._handle == fmi2.slave.dll._handle, "one copy, both versions"
    shared.instantiate()
    shared.enterInitializationMode()
    shared.exitInitializationMode()
    before = list(fmi2.slave.getReal(fmi2.real_refs))
    vrs = (ctypes.c_uint * 1)(fmi2.real_refs[0])
    out = (ctypes.c_double * 1)()
    _refused(shared.fmi3GetFloat64, fmi2.slave.component, vrs, 1, out, 1)
    _refused(fmi2.slave.fmi2GetReal, shared.component, vrs, 1, out)
    shared.fmi3FreeInstance(fmi2.slave.component)
    assert list(fmi2.slave.getReal(fmi2.real_refs)) == before
    fmi2.step(0.0, 0.5)
    shared.terminate()
    shared.freeInstance()
    fmi2.slave.terminate()
    fmi2.slave.freeInstance()
