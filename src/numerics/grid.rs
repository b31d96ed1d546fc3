//! Time on the sub-step grid t_start + k·h: whole cycles of sub-steps, the sub-step inside the
//! cycle and an offset, never a running sum, so that t = k·T stays exact after millions of
//! periods. Also the tolerances with which a master's communication points are matched to it.

/// Relative rounding of a master's own time arithmetic that is accepted (bounded below by the
/// time's resolution and above by a fraction of the sub-step, see `time_tolerance`).
const MASTER_ROUNDING: f64 = 1e-9;
/// A communication point never counts as the instance time when it is this fraction of a
/// sub-step away from it, however large the time.
const TOLERANCE_OF_SUB_STEP: f64 = 1e-3;
/// The time's own resolution: this many units of f64 rounding of |t|.
const RESOLUTION_ROUNDINGS: f64 = 256.0;
/// Iteration cap of the crossing-time search (bisection alone needs ~55 for full precision).
const MAX_CROSSING_ITERATIONS: usize = 64;
/// The time axis must resolve a sub-step to at least this fraction: beyond it time stops moving.
const MIN_SUB_STEP_RESOLUTION: f64 = 1.0 / 1024.0;

/// How far a master's time may be from the instance time `t` and still be the same instant, for
/// sub-step `h`: relative rounding 1e-9 of the time, at most a thousandth of a sub-step, at least
/// 256 roundings of t (its resolution).
pub fn time_tolerance(t: f64, h: f64) -> f64 {
    let rounding = MASTER_ROUNDING * t.abs().max(1.0);
    let resolution = RESOLUTION_ROUNDINGS * f64::EPSILON * t.abs();
    rounding.min(TOLERANCE_OF_SUB_STEP * h).max(resolution)
}

/// Does the time axis still resolve sub-steps of length `h` at time `t`? Far from zero, f64
/// cannot add a sub-step any more (at t = 1e300 a step of 2π does not move time).
pub fn resolves(t: f64, h: f64) -> bool {
    f64::EPSILON * t.abs() <= MIN_SUB_STEP_RESOLUTION * h
}

/// Where a time lies on the grid: whole sub-steps since t_start plus a remainder in [0, h).
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct GridPoint {
    pub steps: u64,
    pub offset: f64,
}

/// The grid position of time `t` on the grid t_start + k·h: within rounding of a grid point it is
/// that grid point (true), otherwise the whole sub-steps before it (false); the caller computes
/// the offset with its own exact time arithmetic. The snap never reaches half of
/// `time_tolerance`: a step that snaps back to where it started must be too short for the
/// master's next communication point to be refused.
pub fn grid_steps(t: f64, t_start: f64, h: f64) -> (u64, bool) {
    let steps_real = ((t - t_start) / h).max(0.0);
    let nearest = steps_real.round();
    if (steps_real - nearest).abs() <= snap_in_steps(t, steps_real, h) {
        (nearest as u64, true)
    } else {
        (steps_real.floor() as u64, false)
    }
}

/// The rounding of the time value `t` itself (256 units of f64 rounding, the resolution term of
/// `time_tolerance`): a master's sum of its steps is off k·T by about this much.
pub fn time_rounding(t: f64) -> f64 {
    RESOLUTION_ROUNDINGS * f64::EPSILON * t.abs()
}

/// How far (in sub-steps) from a grid point `grid_steps` snaps a time `t` that lies
/// `steps_real` sub-steps after the start: 1e-9 sub-steps (less for long sub-steps), plus the
/// rounding of the division over many sub-steps (which grows with t − t_start, so far from a
/// start time far below 0 it exceeds `time_tolerance` near t = 0).
fn snap_in_steps(t: f64, steps_real: f64, h: f64) -> f64 {
    let snap = 1e-9f64.min(0.5 * MASTER_ROUNDING * t.abs().max(1.0) / h);
    snap + 64.0 * f64::EPSILON * steps_real
}

/// The furthest a step's target can be from where the step ends, in time, at time `t` of a
/// grid started at `t_start`: what `grid_steps` snaps, or a rounding of the time (twice, for
/// the target's own rounding). A saved state's "last target past its time" is at most this.
pub fn snap_reach(t: f64, t_start: f64, h: f64) -> f64 {
    let steps_real = ((t - t_start) / h).max(0.0);
    2.0 * (snap_in_steps(t, steps_real, h) * h).max(time_tolerance(t, h))
}

/// A located crossing: the step length and the state there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing<S> {
    pub tau: f64,
    pub at: S,
}

/// The step length τ in the bracket (lo, hi] at which a sub-step on one smooth field reaches a
/// boundary, and the state there. `gap` is the signed distance of a state from the boundary,
/// `rate` its time derivative, `step_to(τ)` the sub-step of length τ from the piece's start;
/// the states at both ends of the bracket are known, the one at `hi` past the boundary. Newton's
/// method with the step's own rate as slope, kept inside a shrinking bracket (bisection when
/// Newton leaves it). A bracket without a sign change (the start on the boundary, within
/// rounding of an earlier switch) gives the crossing at `lo` at once.
pub fn locate_crossing<S: Copy>(
    (lo, at_lo): (f64, S),
    (hi, at_hi): (f64, S),
    gap: impl Fn(&S) -> f64,
    rate: impl Fn(&S) -> f64,
    step_to: impl Fn(f64) -> S,
    scale: f64,
) -> Crossing<S> {
    let gap_lo = gap(&at_lo);
    let gap_hi = gap(&at_hi);
    if gap_lo == 0.0 || (gap_lo > 0.0) == (gap_hi > 0.0) {
        return Crossing { tau: lo, at: at_lo };
    }
    let length = hi;
    // The sign at `lo` is that of gap_lo.
    let (mut lo, mut hi) = (lo, hi);
    let mut best = Crossing { tau: hi, at: at_hi };
    let mut tau = lo + (hi - lo) * gap_lo / (gap_lo - gap_hi);
    let tolerance = 4.0 * f64::EPSILON * scale;
    for _ in 0..MAX_CROSSING_ITERATIONS {
        if !(tau > lo && tau < hi) {
            tau = 0.5 * (lo + hi);
        }
        let at = step_to(tau);
        let distance = gap(&at);
        best = Crossing { tau, at };
        if distance.abs() <= tolerance || hi - lo <= 4.0 * f64::EPSILON * length {
            break;
        }
        if (distance > 0.0) == (gap_lo > 0.0) {
            lo = tau;
        } else {
            hi = tau;
        }
        tau -= distance / rate(&at);
    }
    best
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
    fn tolerances_follow_the_sub_step_and_the_resolution() {
        let h = std::f64::consts::TAU / 200.0;
        // Near zero: 1e-9 absolute.
        assert_eq!(time_tolerance(0.0, h), 1e-9);
        // Far out: a small fraction of a sub-step (0.5 off at t = 1e9 was accepted before).
        let far = time_tolerance(1e9, h);
        assert_eq!(far, (1e-3 * h).max(256.0 * f64::EPSILON * 1e9));
        assert!(far < 0.01 * h);
        // ... but at least the time's resolution.
        assert!(time_tolerance(1e15, h) >= 256.0 * f64::EPSILON * 1e15);
        // Snapping stays within half the tolerance.
        for t in [1.0, 1e3, 1e6, 1e9] {
            let steps = (t / h).round();
            let grid = steps * h;
            let snap = 0.5 * time_tolerance(grid, h);
            let (snapped, on_grid) = grid_steps(grid + 0.9 * snap, 0.0, h);
            assert!(
                !on_grid || ((snapped as f64) * h - grid).abs() <= snap,
                "t = {t}"
            );
        }
        assert!(resolves(1e6, h));
        assert!(!resolves(1e300, h));
    }

    #[test]
    fn crossing_of_a_parabola() {
        // x(τ) = 1 − τ² from x = 1: reaches 0.5 at τ = √0.5.
        let step_to = |tau: f64| (1.0 - tau * tau, -2.0 * tau);
        let Crossing { tau, at } = locate_crossing(
            (0.0, step_to(0.0)),
            (1.0, step_to(1.0)),
            |s| s.0 - 0.5,
            |s| s.1,
            step_to,
            1.0,
        );
        assert!((tau - 0.5f64.sqrt()).abs() < 1e-15);
        assert!((at.0 - 0.5).abs() < 1e-15);
    }
}
