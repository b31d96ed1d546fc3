"""Record (or check) golden Co-Simulation trajectories of the FMUs, bit for bit.

The golden file was written by the FMUs of commit 539cebd (before the layered redesign) with
``python tests/python/golden/record.py --write``; the cases marked ``c1c9286`` (Load, Shaft, the
state-transition matrix, more off-grid and tuned sequences) were added by the FMUs of commit
c1c9286, before the one-declaration redesign (``--write --only-new`` keeps the older cases);
the test ``test_fmu_golden.py`` replays the same call sequences on today's FMUs and requires
every value to be identical to the last bit. It proves that a change of the code's structure left
the numbers alone (the physics tests prove they are right).
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
GOLDEN = HERE / "cosim.json"
TAU = 2 * math.pi

# (fmu, case name, start values, [(step size, count, changes before the step)], outputs)
GP_OUT = ["x", "v", "a", "meshForce", "contact", "lyapunov"]
TORSIONAL_OUT = ["theta1", "omega1", "theta2", "omega2", "meshForce", "dte", "meshDeflection",
                 "contact", "dissipatedEnergy", "inputWork", "kineticEnergy", "elasticEnergy"]
CASES = [
    ("GearPair", "light-chaotic", {"xi": 0.05, "Fh": 0.3}, [(TAU, 60, {})], GP_OUT),
    ("GearPair", "heavy-p1", {"xi": 0.16, "Fh": 0.1}, [(TAU, 60, {})], GP_OUT),
    ("GearPair", "plain-rk4", {"xi": 0.05, "Fh": 0.3, "locateContacts": False},
     [(TAU, 40, {})], GP_OUT),
    ("GearPair", "off-grid", {"xi": 0.11, "Fh": 0.3, "x": 0.7, "v": -0.2},
     [(TAU / 3.7, 80, {})], GP_OUT),
    ("GearPair", "omega-phi", {"xi": 0.03, "Fh": 0.1, "omega": 0.8, "phi": 0.4,
                               "stepsPerPeriod": 128}, [(TAU / 0.8 / 16, 300, {})], GP_OUT),
    ("GearPair", "tuned", {"xi": 0.12, "Fh": 0.3, "lyapunovStart": 20.0},
     [(TAU, 10, {}), (TAU, 10, {"xi": 0.08, "Fext": 0.05}), (TAU / 2, 10, {"b": 0.4, "eps": 0.2}),
      (TAU, 10, {"lyapunovStart": 150.0, "Fm": 0.15, "Fh": 0.25})], GP_OUT),
    ("GearPairTorsional", "default-drive", {"omega1": 100.0, "omega2": 50.0},
     [(1e-4, 100, {"T1": 20.0, "T2": 38.0}), (3.3e-5, 100, {"T1": -5.0})], TORSIONAL_OUT),
    ("GearPairTorsional", "plain", {"omega1": 100.0, "omega2": 50.0, "locateContacts": False},
     [(1e-4, 100, {"T1": 20.0, "T2": 38.0})], TORSIONAL_OUT),
    # Motor's defaults when the copy was recorded (they are 80 N.m and 1000 rad/s now).
    ("Motor", "ramp", {"stallTorque": 20.0, "noLoadSpeed": 300.0},
     [(1e-3, 20, {"speed": 10.0}), (1e-3, 20, {"speed": 250.0})], ["torque"]),
]
GP_STM = GP_OUT + ["stmXX", "stmXV", "stmVX", "stmVV", "stmExponent"]
LOAD_OUT = ["angle", "speed", "resistingTorque", "kineticEnergy", "dissipatedEnergy", "inputWork"]
SHAFT_OUT = ["twist", "torque", "elasticEnergy", "dissipatedEnergy"]
#: recorded by the FMUs of commit c1c9286 (before the one-declaration redesign)
NEW_CASES = [
    ("GearPair", "stm-periods", {"xi": 0.16, "Fh": 0.3, "x": 0.6, "v": -0.1},
     [(TAU, 8, {}), (3 * TAU, 4, {})], GP_STM),
    ("GearPair", "stm-chaotic-off-grid", {"xi": 0.05, "Fh": 0.3},
     [(TAU / 2.3, 30, {}), (TAU, 5, {"b": 0.45})], GP_STM),
    ("GearPair", "back-side", {"xi": 0.02, "Fh": 0.3, "Fm": -0.1, "x": -0.8},
     [(TAU / 7, 140, {})], GP_OUT),
    ("GearPair", "steps-per-period-37", {"xi": 0.07, "Fh": 0.25, "stepsPerPeriod": 37},
     [(TAU / 5, 100, {"Fext": -0.02})], GP_OUT),
    ("GearPairTorsional", "rattle-off-grid", {"omega1": 400.0, "omega2": 200.0, "ea": 2e-5},
     [(7.7e-6, 300, {"T1": 2.0, "T2": 4.0}), (2.5e-4, 20, {"T2": -1.0})], TORSIONAL_OUT),
    ("Load", "fan", {"speed": 10.0}, [(1e-4, 50, {"driveTorque": 40.0}),
                                       (3.3e-5, 60, {"driveTorque": 5.0, "takeOffTorque": 1.0})],
     LOAD_OUT),
    ("Load", "coulomb-viscous", {"coulombTorque": 2.0, "viscousCoefficient": 0.01,
                                 "quadraticCoefficient": 0.0, "stepSize": 1e-4, "speed": -3.0},
     [(2.5e-4, 40, {"driveTorque": 1.0}), (1e-3, 10, {"coulombTorque": 0.5})], LOAD_OUT),
    ("Shaft", "speeds", {"twist": 0.01}, [(1e-4, 30, {"speedA": 10.0, "speedB": 9.0}),
                                          (3e-5, 40, {"speedB": 12.0, "damping": 3.0})],
     SHAFT_OUT),
]
CASES = CASES + NEW_CASES


def bits(value: float) -> str:
    return struct.pack("<d", float(value)).hex()


def run_case(fmu_dir: Path, fmu_name: str, start: dict, steps: list, outputs: list) -> list:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = fmu_dir / f"{fmu_name}.fmu"
    md = read_model_description(str(path))
    variables = {v.name: v for v in md.modelVariables}
    unzip = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="golden")
    fmu.instantiate()

    def set_values(values: dict) -> None:
        for name, value in values.items():
            v = variables[name]
            if v.type == "Real":
                fmu.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                fmu.setInteger([v.valueReference], [int(value)])
            else:
                fmu.setBoolean([v.valueReference], [bool(value)])

    def read() -> list:
        row = []
        for name in outputs:
            v = variables[name]
            if v.type == "Real":
                row.append(bits(fmu.getReal([v.valueReference])[0]))
            else:
                row.append(int(fmu.getInteger([v.valueReference])[0]))
        return row

    fmu.setupExperiment(startTime=0.0)
    set_values(start)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    rows = [read()]
    k = 0
    t = 0.0
    for size, count, changes in steps:
        set_values(changes)
        for _ in range(count):
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=size)
            k += 1
            t = t + size
            rows.append(read())
    fmu.terminate()
    fmu.freeInstance()
    return rows


def record(fmu_dir: Path) -> dict:
    return {f"{fmu}/{name}": run_case(fmu_dir, fmu, start, steps, outputs)
            for fmu, name, start, steps, outputs in CASES}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fmu-dir", default=str(ROOT / "target" / "fmu"))
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--only-new", action="store_true",
                    help="with --write: record NEW_CASES only, keep the older cases as they are")
    args = ap.parse_args()
    data = record(Path(args.fmu_dir))
    if args.write:
        if args.only_new:
            old = json.loads(GOLDEN.read_text())
            new_keys = {f"{fmu}/{name}" for fmu, name, *_ in NEW_CASES}
            data = {**{k: v for k, v in old.items() if k not in new_keys},
                    **{k: v for k, v in data.items() if k in new_keys}}
        GOLDEN.write_text(json.dumps(data, indent=0) + "\n")
        print(f"wrote {GOLDEN}")
        return 0
    golden = json.loads(GOLDEN.read_text())
    bad = [key for key in golden if golden[key] != data.get(key)]
    print("differ:", bad or "none")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
