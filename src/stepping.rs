//! Pieces shared by the fixed-step solvers: placing a time on the sub-step grid, and finding
//! where inside a sub-step the mesh coordinate reaches a backlash boundary.

/// A communication point this close (relative, at least absolute 1e-9) to the instance time is that
/// time: masters compute communication points in floating point.
pub const TIME_TOLERANCE: f64 = 1e-9;
/// A time within this many sub-steps (plus a few ulps of t) of a grid point is that grid point,
/// but never farther than half TIME_TOLERANCE: a step that snaps back to where it started must
/// be too short for the master's next communication point to be refused.
const GRID_SNAP_STEPS: f64 = 1e-9;
/// Iteration cap of the crossing-time search (bisection alone needs ~55 for full precision).
const MAX_CROSSING_ITERATIONS: usize = 64;

/// Where a time lies on the grid: whole sub-steps since t_start plus a remainder in [0, h).
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct GridPoint {
    pub steps: u64,
    pub offset: f64,
}

/// The grid position of time `t` on the grid t_start + k·h: within rounding of a grid point it is
/// that grid point (true), otherwise the whole sub-steps before it (false); the caller computes
/// the offset with its own exact time arithmetic.
pub fn grid_steps(t: f64, t_start: f64, h: f64) -> (u64, bool) {
    let steps_real = ((t - t_start) / h).max(0.0);
    let nearest = steps_real.round();
    let snap = GRID_SNAP_STEPS.min(0.5 * TIME_TOLERANCE * t.abs().max(1.0) / h);
    let tolerance = snap + 64.0 * f64::EPSILON * steps_real;
    if (steps_real - nearest).abs() <= tolerance {
        (nearest as u64, true)
    } else {
        (steps_real.floor() as u64, false)
    }
}

/// The step length τ in [0, dt] at which a sub-step on one smooth branch reaches a boundary,
/// and the state there. `gap` is the signed distance of a state from the boundary, `rate` its
/// time derivative, `step_to(τ)` the sub-step of length τ from `start`; `end = step_to(dt)` is
/// already known to lie past the boundary. Newton's method with the step's own rate as slope,
/// kept inside a shrinking bracket (bisection when Newton leaves it).
pub fn locate_crossing<S: Copy>(
    start: S,
    end: S,
    dt: f64,
    gap: impl Fn(&S) -> f64,
    rate: impl Fn(&S) -> f64,
    step_to: impl Fn(f64) -> S,
    scale: f64,
) -> (f64, S) {
    let gap_start = gap(&start);
    let gap_end = gap(&end);
    if gap_start == 0.0 || (gap_start > 0.0) == (gap_end > 0.0) {
        // Already on the boundary (within rounding of an earlier switch): switch at once.
        return (0.0, start);
    }
    // Bracket [lo, hi] with the sign change; the sign at lo is that of gap_start.
    let (mut lo, mut hi) = (0.0, dt);
    let (mut best_tau, mut best) = (dt, end);
    let mut tau = dt * gap_start / (gap_start - gap_end);
    let tolerance = 4.0 * f64::EPSILON * scale;
    for _ in 0..MAX_CROSSING_ITERATIONS {
        if !(tau > lo && tau < hi) {
            tau = 0.5 * (lo + hi);
        }
        let at = step_to(tau);
        let distance = gap(&at);
        best_tau = tau;
        best = at;
        if distance.abs() <= tolerance || hi - lo <= 4.0 * f64::EPSILON * dt {
            break;
        }
        if (distance > 0.0) == (gap_start > 0.0) {
            lo = tau;
        } else {
            hi = tau;
        }
        tau -= distance / rate(&at);
    }
    (best_tau, best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapping() {
        assert_eq!(grid_steps(3.0, 0.0, 1.0), (3, true));
        assert_eq!(
            grid_steps(2.0e8 * (1.0 + 4.0 * f64::EPSILON), 0.0, 1.0),
            (200_000_000, true)
        );
        assert_eq!(grid_steps(3.5, 0.0, 1.0), (3, false));
        assert_eq!(grid_steps(-1e-3, 0.0, 1.0), (0, true));
        // A long sub-step: a time 6e-9 past the start is not snapped back to it, because the
        // master's next communication point would then be refused.
        assert_eq!(grid_steps(6e-9, 0.0, std::f64::consts::TAU), (0, false));
    }

    #[test]
    fn crossing_of_a_parabola() {
        // x(τ) = 1 − τ² from x = 1: reaches 0.5 at τ = √0.5.
        let step_to = |tau: f64| (1.0 - tau * tau, -2.0 * tau);
        let (tau, at) = locate_crossing(
            step_to(0.0),
            step_to(1.0),
            1.0,
            |s| s.0 - 0.5,
            |s| s.1,
            step_to,
            1.0,
        );
        assert!((tau - 0.5f64.sqrt()).abs() < 1e-15);
        assert!((at.0 - 0.5).abs() < 1e-15);
    }
}
