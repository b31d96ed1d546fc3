"""Clutch.fmu (stick-slip between two inertias) against an independent integration with events.

The reference is scipy's DOP853 with event location on the slip speed and on the margins of the
static limit, the modes switched at each event as the Modelica Standard Library's Clutch does:
slipping with the kinetic torque against the slip speed, stuck while the torque needed to keep
both speeds equal stays within muStatic*normalForce*radius. The scenario has all three modes: an
engagement (slipping forward, locked), a break-away when the driving torque steps up (slipping
forward again), and a reversal (slipping back) when it reverses. Co-Simulation (its located lock)
and Model Exchange (fmpy's CVode with the FMU's event indicators) must both follow it; the
closed-form engagement (lock time, common speed, dissipated energy) is checked too.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from drivetrain.system import fmu_path  # noqa: E402

J1, J2, RADIUS, MU_K, MU_S, FORCE = 0.05, 0.1, 0.1, 0.3, 0.35, 100.0
KINETIC, STATIC = MU_K * FORCE * RADIUS, MU_S * FORCE * RADIUS
#: driving torque T1 by time: 0 (engagement), 10 N.m from 1.5 s (break-away), -12 from 3 s
T1_STEPS = ((0.0, 0.0), (1.5, 10.0), (3.0, -12.0))
STOP = 4.0


def torque(t: float) -> float:
    value = 0.0
    for start, t1 in T1_STEPS:
        if t >= start:
            value = t1
    return value


def holding(t1: float, t2: float) -> float:
    """The friction torque that keeps w1 = w2."""
    return (J2 * t1 + J1 * t2) / (J1 + J2)


Changes = list[tuple[float, str]]


def reference(w1: float, w2: float, t_end: float) -> tuple[np.ndarray, np.ndarray, Changes]:
    """DOP853 with events: (times, states [w1, w2, E]) on a fine grid, and the mode changes."""
    grid = np.linspace(0.0, t_end, 4001)
    times, states, changes = [], [], []
    t, y = 0.0, np.array([w1, w2, 0.0])

    def mode_at(t: float, y: np.ndarray) -> str:
        slip = y[0] - y[1]
        if abs(slip) > 1e-12:
            return "forward" if slip > 0 else "back"
        h = holding(torque(t), 0.0)
        return "forward" if h > STATIC else "back" if h < -STATIC else "stuck"

    mode = mode_at(t, y)
    bounds = [s for s, _ in T1_STEPS if s > 0] + [t_end]
    while t < t_end - 1e-12:
        segment_end = min(b for b in bounds if b > t + 1e-12)
        t1 = torque(t)

        def rhs(_t: float, z: np.ndarray, mode: str = mode, t1: float = t1) -> list[float]:
            if mode == "stuck":
                a = t1 / (J1 + J2)
                return [a, a, 0.0]
            tf = KINETIC if mode == "forward" else -KINETIC
            return [(t1 - tf) / J1, tf / J2, tf * (z[0] - z[1])]

        def slip_zero(_t: float, z: np.ndarray) -> float:
            return z[0] - z[1]

        slip_zero.terminal = mode != "stuck"  # type: ignore[attr-defined]
        # Slipping starts from zero slip after a break-away: only the return to zero counts.
        slip_zero.direction = -1.0 if mode == "forward" else 1.0  # type: ignore[attr-defined]
        sol = solve_ivp(rhs, (t, segment_end), y, method="DOP853", rtol=1e-12, atol=1e-12,
                        events=[slip_zero], dense_output=True)
        t_stop = sol.t[-1]
        keep = grid[(grid >= t) & (grid <= t_stop)]
        times.extend(keep)
        states.extend(sol.sol(keep).T)
        y = sol.y[:, -1].copy()
        t = t_stop
        if sol.status == 1:  # the slip speed reached 0: lock (momentum kept) or reverse
            h = holding(torque(t), 0.0)
            if abs(h) <= STATIC:
                w = (J1 * y[0] + J2 * y[1]) / (J1 + J2)
                y[0] = y[1] = w
                mode = "stuck"
            else:
                mode = "forward" if h > 0 else "back"
            changes.append((t, mode))
        else:  # a torque step: break away if the stuck clutch cannot hold it
            new = mode_at(t + 1e-12, y) if mode == "stuck" else mode
            if new != mode:
                changes.append((t, new))
            mode = new
    return np.array(times), np.array(states), changes


def fmu_run(fmi_type: str, **kwargs: object) -> np.ndarray:
    # Step inputs: duplicate each change time so fmpy's interpolation holds the value.
    held = []
    for k, (s, t1) in enumerate(T1_STEPS):
        if k > 0:
            held.append((s, T1_STEPS[k - 1][1]))
        held.append((s, t1))
    held.append((STOP, T1_STEPS[-1][1]))
    signals = np.array(held, dtype=[("time", np.float64), ("T1", np.float64)])
    return simulate_fmu(str(fmu_path("Clutch")), fmi_type=fmi_type, stop_time=STOP,
                        output_interval=1e-3, input=signals,
                        start_values={"J1": J1, "J2": J2, "radius": RADIUS, "muKinetic": MU_K,
                                      "muStatic": MU_S, "normalForce": FORCE, "w1": 100.0,
                                      "w2": 0.0},
                        output=["w1", "w2", "dissipatedEnergy", "locked", "frictionTorque"],
                        **kwargs)


@pytest.fixture(scope="module")
def expected() -> tuple[np.ndarray, np.ndarray, list[tuple[float, str]]]:
    return reference(100.0, 0.0, STOP)


def test_the_reference_has_every_mode_and_the_closed_form_lock(expected) -> None:
    _, _, changes = expected
    # Locked at 1.11 s; broken away forward by 10 N.m at 1.5 s; at 3 s the torque reverses and
    # the slip speed falls through zero at 3.5 s into slipping back (-12 N.m needs 8 N.m held).
    assert [m for _, m in changes] == ["stuck", "forward", "back"], changes
    lock_time = 100.0 / (KINETIC * (1 / J1 + 1 / J2))
    assert changes[0][0] == pytest.approx(lock_time, abs=1e-9)


@pytest.mark.parametrize("fmi_type,kwargs", [
    ("CoSimulation", {}),
    ("ModelExchange", {"solver": "CVode", "relative_tolerance": 1e-10}),
])
def test_the_fmu_follows_the_reference_through_every_mode(expected, fmi_type, kwargs) -> None:
    ref_t, ref_y, changes = expected
    result = fmu_run(fmi_type, **kwargs)
    t = result["time"]
    for k, name in enumerate(("w1", "w2", "dissipatedEnergy")):
        reference_on_grid = np.interp(t, ref_t, ref_y[:, k])
        # Away from the mode changes (a sample straddling one differs by its sampling).
        away = np.all([np.abs(t - c) > 2e-3 for c, _ in changes], axis=0)
        error = np.max(np.abs(result[name][away] - reference_on_grid[away]))
        scale = np.max(np.abs(ref_y[:, k]))
        print(f"{fmi_type} {name}: largest difference {error:.2e} (scale {scale:.3g})")
        assert error <= 1e-6 * scale, (name, error)
    # The lock and the break-away at the reference's instants (to the output grid).
    locked = result["locked"].astype(int)
    edges = t[1:][np.diff(locked) != 0]
    assert len(edges) == 2, edges
    for edge, (instant, _) in zip(edges, changes[:2]):
        assert abs(edge - instant) <= 1.5e-3, (edge, instant)
    # Slipping back from 3.5 s on: the friction torque is the kinetic one, against the slip.
    back = t > changes[2][0] + 2e-3
    assert np.allclose(result["frictionTorque"][back], -KINETIC, rtol=1e-12)


def test_the_closed_form_engagement_energy() -> None:
    result = fmu_run("CoSimulation")
    lock = np.argmax(result["locked"] == 1)
    w = result["w1"][lock + 5]
    assert w == pytest.approx(J1 * 100.0 / (J1 + J2), rel=1e-12)
    assert result["w2"][lock + 5] == w
    dissipated = 0.5 * J1 * J2 / (J1 + J2) * 100.0**2
    assert result["dissipatedEnergy"][lock + 5] == pytest.approx(dissipated, rel=1e-11)
