"""10^6 mesh periods in one instance (issue 4).

One GearPair instance (through fmpy's FMU2Slave) runs the heavy-load period-1 case Fh = 0.1,
xi = 0.1 for 10^6 mesh periods T = 2 pi / omega in fmi2DoStep calls of 1000 periods each, with the
master's communication points computed as k * step, the way fmpy's ``simulate_fmu`` does. Checked:

* time: after every call, fmi2GetRealStatus(fmi2LastSuccessfulTime) is exactly the FMU's grid time
  t_start + periods * T (src/solver.rs ``time_of`` with no sub-step and no offset), i.e. exactly
  1e6 * 2 pi at the end: no accumulated rounding;
* no drift: the Poincare point (x, v) at every 1000th period equals the fixed point found by a
  separate instance after 1000 periods of one doStep each, to 1e-12;
* the state stays finite and bounded, the Lyapunov estimate finite and in [-xi, 0) as a stable
  periodic orbit requires (the two exponents sum to -2 xi);
* memory is flat: VmRSS grows by less than 2 MiB over the run.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

from fmpy.model_description import ModelDescription

from conftest import BASE_PARAMS, GearPair

PARAMS: dict[str, float] = {**BASE_PARAMS, "xi": 0.1, "Fh": 0.1}
PERIODS = 1_000_000
PERIODS_PER_CALL = 1000
FIXED_POINT_PERIODS = 1000
FMI2_LAST_SUCCESSFUL_TIME = 2
MAX_RSS_GROWTH_KIB = 2048
NO_DRIFT = 1e-12
BOUND = 10.0


def vm_rss_kib() -> int:
    """Resident set size of this process (VmRSS in /proc/self/status), in KiB."""
    text = Path("/proc/self/status").read_text()
    match = re.search(r"^VmRSS:\s+(\d+) kB", text, re.MULTILINE)
    assert match, "no VmRSS line in /proc/self/status"
    return int(match.group(1))


def grid_time(t_start: float, periods: int, omega: float) -> float:
    """The FMU's time at a whole number of periods, computed as src/solver.rs `time_of` does:
    t_start + periods * T (+ 0 sub-steps * h + offset 0) with T = 2 pi / omega."""
    period = math.tau / omega
    return t_start + float(periods) * period + 0.0 + 0.0


def fixed_point(unzipdir: Path, md: ModelDescription) -> tuple[float, float]:
    """The period-1 Poincare point after FIXED_POINT_PERIODS periods of one doStep each; checks
    that it has converged (the last 20 points agree to NO_DRIFT)."""
    gp = GearPair(unzipdir, md, name="fixed-point")
    try:
        gp.initialize(**PARAMS)
        points = gp.step_periods(FIXED_POINT_PERIODS)
    finally:
        gp.free()
    last = points[-1]
    spread = max(max(abs(x - last[0]), abs(v - last[1])) for x, v in points[-20:])
    assert spread < NO_DRIFT, f"not converged to a period-1 point after 1000 periods: {spread}"
    return last


def test_a_million_periods_exact_time_no_drift_flat_memory(
        unzipdir: Path, model_description: ModelDescription) -> None:
    """10^6 periods: exact k*T times, the Poincare point stays on the fixed point, the state stays
    finite, RSS stays flat."""
    x_star, v_star = fixed_point(unzipdir, model_description)
    omega = PARAMS["omega"]
    period = math.tau / omega
    step = PERIODS_PER_CALL * period
    calls = PERIODS // PERIODS_PER_CALL

    gp = GearPair(unzipdir, model_description, name="long-run")
    try:
        gp.initialize(**PARAMS)
        slave = gp.slave
        vr_x, vr_v, vr_lyap = gp.vr("x"), gp.vr("v"), gp.vr("lyapunov")
        # one warm-up call so that first-call allocations are not counted as growth
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=step)
        rss_before = vm_rss_kib()
        cpu0, wall0 = time.process_time(), time.perf_counter()
        worst_drift, worst_time_error = 0.0, 0.0
        bad_times: list[tuple[int, float, float]] = []
        for k in range(1, calls):
            slave.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            x, v, lyap = slave.getReal([vr_x, vr_v, vr_lyap])
            t = slave.getRealStatus(FMI2_LAST_SUCCESSFUL_TIME)
            expected_t = grid_time(0.0, (k + 1) * PERIODS_PER_CALL, omega)
            if t != expected_t and len(bad_times) < 5:
                bad_times.append((k, t, expected_t))
            worst_time_error = max(worst_time_error, abs(t - expected_t))
            assert all(math.isfinite(value) for value in (x, v, lyap)), (k, x, v, lyap)
            assert abs(x) < BOUND and abs(v) < BOUND, f"state left the box at call {k}: {x}, {v}"
            worst_drift = max(worst_drift, abs(x - x_star), abs(v - v_star))
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        rss_after = vm_rss_kib()

        t_end = slave.getRealStatus(FMI2_LAST_SUCCESSFUL_TIME)
        x, v, lyap = slave.getReal([vr_x, vr_v, vr_lyap])
        print(f"\nlong run: {PERIODS} periods in {wall:.2f} s wall, {cpu:.2f} s CPU "
              f"({cpu / (PERIODS * 200) * 1e9:.1f} ns per sub-step incl. overhead); "
              f"VmRSS {rss_before} -> {rss_after} KiB; t_end = {t_end!r}; "
              f"(x, v) = ({x!r}, {v!r}) vs fixed point ({x_star!r}, {v_star!r}); "
              f"worst drift {worst_drift:.3g}; lyapunov {lyap!r}")
    finally:
        gp.free()

    assert not bad_times, f"communication times not exactly k*T (call, FMU, expected): {bad_times}"
    assert t_end == grid_time(0.0, PERIODS, omega) == 1e6 * math.tau, repr(t_end)
    assert worst_drift <= NO_DRIFT, f"the Poincare point drifted {worst_drift} from the fixed point"
    assert abs(x - x_star) <= NO_DRIFT and abs(v - v_star) <= NO_DRIFT
    xi = PARAMS["xi"]
    assert -xi - 1e-6 <= lyap < 0.0, f"largest Lyapunov exponent {lyap} not in [-xi, 0)"
    assert rss_after - rss_before < MAX_RSS_GROWTH_KIB, (
        f"memory grew by {rss_after - rss_before} KiB over {PERIODS} periods")
