import math, numpy as np
from fmpy import simulate_fmu
FMU = "target/fmu/GearPairTorsional.fmu"
def run(omega1, h, stop=0.004):
    r = simulate_fmu(FMU, start_values={"omega1": omega1, "omega2": omega1 / 2, "T1": 20.0, "T2": 40.0, "stepSize": h},
                     stop_time=stop, output_interval=2e-5, output=["dte", "omega1"])
    return r
for N in (20.5, 28, 40, 80, 160):
    omega1 = 2 * math.pi / (20 * N * 2e-6)
    a = run(omega1, 2e-6); b = run(omega1, 2e-6 / 8)
    err = np.max(np.abs(a["dte"] - b["dte"])); amp = np.ptp(b["dte"][len(b)//2:])
    periods = 0.004 * 20 * omega1 / (2 * math.pi)
    print(f"N={N:5.1f} omega1={omega1:8.1f} mesh periods={periods:6.0f} max|dte err|={err:.3e} m  dte swing={amp:.3e} m  rel={err/amp:.2e} per-period={err/amp/periods:.2e}")
