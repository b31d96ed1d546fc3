"""How well GearPairTorsional's RK4 sub-step resolves the mesh excitation at a given number of
sub-steps per mesh period 2*pi/(z1*omega1): the justification of MIN_STEPS_PER_MESH_PERIOD.

A loaded drive-flank contact (T1 = 20 N.m, T2 = 40 N.m) at a constant pinion speed chosen so
that the default stepSize 2e-6 s gives N sub-steps per mesh period, run 4 ms, against the same
run with stepSize / 8. Prints the largest dte error relative to the dte swing.

    .venv/bin/python scripts/bench/torsional_resolution.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

FMU = Path(__file__).resolve().parents[2] / "target" / "fmu" / "GearPairTorsional.fmu"
TEETH = 20  # z1 of the default parameters
STEP = 2e-6  # the default stepSize
DURATION = 4e-3


def run(omega1: float, step: float) -> np.ndarray:
    """dte every 20 microseconds from a pinion at omega1 (the wheel at omega1 * rb1/rb2)."""
    start = {"omega1": omega1, "omega2": omega1 / 2, "T1": 20.0, "T2": 40.0, "stepSize": step}
    result = simulate_fmu(str(FMU), start_values=start, stop_time=DURATION,
                          output_interval=2e-5, output=["dte"])
    return np.asarray(result["dte"])


def main() -> None:
    """One line per number of sub-steps per mesh period."""
    for per_period in (20.5, 28, 40, 80, 160):
        omega1 = 2 * math.pi / (TEETH * per_period * STEP)
        coarse, fine = run(omega1, STEP), run(omega1, STEP / 8)
        error = float(np.max(np.abs(coarse - fine)))
        swing = float(np.ptp(fine[len(fine) // 2:]))
        periods = DURATION * TEETH * omega1 / (2 * math.pi)
        print(f"{per_period:6.1f} sub-steps per mesh period (omega1 {omega1:7.1f} rad/s, "
              f"{periods:4.0f} mesh periods): dte error {error:.2e} m, "
              f"{error / swing:.2e} of its swing")


if __name__ == "__main__":
    main()
