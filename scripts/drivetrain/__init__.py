"""Drivetrain co-simulations of the GearPairTorsional FMU with the Motor FMU.

The coupled system (one shared library serves both FMUs, ``target/fmu/*.fmu``)::

    Motor.torque  ->  GearPairTorsional.T1      (driving torque on the pinion, N.m)
    GearPairTorsional.omega1  ->  Motor.speed   (pinion speed, rad/s)
    load  ->  GearPairTorsional.T2              (resisting torque on the wheel, N.m)

Modules:

* :mod:`drivetrain.system` -- the case (parameters, connections, load law, analytic steady state)
  and where the FMUs are;
* :mod:`drivetrain.master` -- the coupling scheme both Python masters share
  (:class:`~drivetrain.master.CouplingMaster`) and its fixed-step Jacobi master over fmpy
  ``FMU2Slave`` instances, with libcosim's coupling semantics (see its docstring);
* :mod:`drivetrain.libcosim_run` -- the same system, and the SSP systems, under libcosim
  (libcosimpy);
* :mod:`drivetrain.ecos_run` -- the same system, and the SSP systems, under Ecos (ecospy);
* :mod:`drivetrain.example` -- a start-up under load, PNG, CSV and JSON
  (``gearpair drivetrain startup --help``).

The SSP systems (``target/fmu/ssp/*.ssp``: motor, rotor, shafts, gear stage(s), load):

* :mod:`drivetrain.ssd` -- read an ``.ssp`` or a directory with ``SystemStructure.ssd`` and check
  it against the FMUs' model descriptions;
* :mod:`drivetrain.ssp_masters` -- run it with the fmpy master, libcosim or Ecos (the latter two
  from the SSP file alone), one result type;
* :mod:`drivetrain.ssp_physics` -- the analytic steady state, start-up time constant and energy
  balance of such a chain;
* :mod:`drivetrain.fmi3_master` -- a Jacobi master over FMI 3.0 FMUs ending communication steps at
  early returns; :mod:`drivetrain.early_return` -- fixed step against early return;
* :mod:`drivetrain.ssp_example` -- the figure and summary of a system;
* :mod:`drivetrain.ssp` -- the command line (``gearpair drivetrain --help``, or
  ``python -m drivetrain.ssp --help``).
"""

from __future__ import annotations

from .master import Connection, Function, JacobiMaster, Result, Slave
from .system import DrivetrainCase, fmu_path

__all__ = ["Connection", "DrivetrainCase", "Function", "JacobiMaster", "Result", "Slave",
           "fmu_path"]
__version__ = "0.1.0"
