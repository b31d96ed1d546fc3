//! Mode changes decided at one instant, not located inside a step: at a Model Exchange event
//! (the importer has located the crossing, to its own tolerance) and after a change of
//! parameters or inputs between Co-Simulation steps (a new half backlash, a clutch's normal
//! force dropping below what keeps it stuck).
//!
//! A state within `ON_BOUNDARY` (relative to the guard's scale) of a bound counts as on it and
//! belongs to the side it moves into: an importer's located crossing lands a rounding short of
//! the boundary or past it. Away from the boundary the side of the residual decides.

use crate::core::model::{Bound, Declaration, Jump};
use crate::core::vector::Vector;

/// The width, relative to the guard's scale, within which a state counts as on a boundary.
pub const ON_BOUNDARY: f64 = 1e-9;

/// Does the state with guard residual `g` and rate `rate` leave the mode across `bound`?
pub fn leaves(bound: &Bound, g: f64, rate: f64, scale: f64) -> bool {
    if g.abs() <= ON_BOUNDARY * scale {
        bound.inside.outward() * rate > 0.0
    } else {
        !bound.inside.holds(g)
    }
}

/// The first bound of `mode` that the state leaves across, if any.
pub fn leaving<D: Declaration>(
    p: &D::Params,
    mode: D::Mode,
    stage: D::Stage,
    y: &D::State,
) -> Option<usize> {
    let g = D::guards(p, y);
    let rates = D::guard_rates(p, mode, stage, y);
    D::domain(mode)
        .iter()
        .find(|b| {
            let i = b.guard;
            leaves(
                b,
                g.as_slice()[i],
                rates.as_slice()[i],
                D::guard_scale(p, i),
            )
        })
        .map(|b| b.guard)
}

/// Did the importer integrate past a crossing without an event: is the state outside a bound of
/// `mode`, and not on its boundary moving back in? (A state on the boundary, or a rounding
/// outside it moving back, is where it belongs: asking for an event there would chatter.)
pub fn missed<D: Declaration>(p: &D::Params, mode: D::Mode, stage: D::Stage, y: &D::State) -> bool {
    let g = D::guards(p, y);
    let rates = D::guard_rates(p, mode, stage, y);
    D::domain(mode).iter().any(|b| {
        let (value, rate) = (g.as_slice()[b.guard], rates.as_slice()[b.guard]);
        let on_boundary = value.abs() <= ON_BOUNDARY * D::guard_scale(p, b.guard);
        let moving_back = on_boundary && b.inside.outward() * rate <= 0.0;
        !(b.inside.holds(value) || moving_back)
    })
}

/// The first bound of `mode` that `y` lies outside of by more than the boundary's width: a mode
/// that no integration could have left the state in (a located crossing leaves it a rounding
/// outside the mode entered, at most).
pub fn outside<D: Declaration>(p: &D::Params, mode: D::Mode, y: &D::State) -> Option<usize> {
    let g = D::guards(p, y);
    D::domain(mode)
        .iter()
        .find(|b| {
            let value = g.as_slice()[b.guard];
            !b.inside.holds(value) && value.abs() > ON_BOUNDARY * D::guard_scale(p, b.guard)
        })
        .map(|b| b.guard)
}

/// The mode (and states) the state settles in from `mode`: guards crossed until none is left.
/// Each crossing is one transition of the declaration; a cycle of transitions (which a
/// consistent declaration cannot have at one state) ends after one visit of every mode.
pub fn settle<D: Declaration>(
    p: &D::Params,
    stage: D::Stage,
    y: &D::State,
    mode: D::Mode,
) -> Jump<D::Mode, D::State> {
    let mut jump = Jump { mode, reset: None };
    for _ in 0..=D::MODES.len() {
        let here = jump.reset.unwrap_or(*y);
        let Some(guard) = leaving::<D>(p, jump.mode, stage, &here) else {
            break;
        };
        let next = D::cross(p, stage, &here, jump.mode, guard);
        jump = Jump {
            mode: next.mode,
            reset: next.reset.or(jump.reset),
        };
    }
    jump
}
