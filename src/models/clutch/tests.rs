//! The Clutch against the closed-form engagement: constant friction torques make every speed
//! linear in time, so RK4 is exact and the lock instant, the common speed (momentum) and the
//! dissipated energy are known in closed form.

use super::*;
use crate::core::model::Reached;
use crate::numerics::cosim::testing::{out, values_with};
use crate::numerics::cosim::Sim;
use crate::numerics::exchange::Exchange;
use crate::numerics::roles::{check_roles, roles};

/// Inertia 1 at 100 rad/s, inertia 2 at rest, no torques, 100 N on the default clutch.
fn engagement() -> Vec<f64> {
    values_with::<Clutch>(&[(W1, 100.0), (NORMAL_FORCE, 100.0)])
}

struct Closed {
    lock_time: f64,
    speed: f64,
    dissipated: f64,
}

fn closed_form(v: &[f64]) -> Closed {
    let (j1, j2) = (v[J1], v[J2]);
    let kinetic = v[MU_KINETIC] * v[NORMAL_FORCE] * v[RADIUS];
    let slip0 = v[W1] - v[W2];
    Closed {
        lock_time: slip0 / (kinetic * (1.0 / j1 + 1.0 / j2)),
        speed: (j1 * v[W1] + j2 * v[W2]) / (j1 + j2),
        dissipated: 0.5 * j1 * j2 / (j1 + j2) * slip0 * slip0,
    }
}

#[test]
fn the_declaration_and_its_table_agree() {
    check_roles::<Clutch>();
}

#[test]
fn an_engagement_locks_at_the_closed_form_instant_with_momentum_and_energy_kept() {
    let v = engagement();
    let expected = closed_form(&v);
    // Whole steps across the lock: the lock is located inside a sub-step.
    let mut sim = Sim::<Clutch>::start(&v, 0.0);
    sim.advance(2.0, false, u64::MAX).unwrap();
    assert_eq!(out(&sim, &v, LOCKED), 1.0);
    for row in [W1, W2] {
        let w = out(&sim, &v, row);
        assert!(
            (w - expected.speed).abs() < 1e-12 * expected.speed,
            "{w} vs {}",
            expected.speed
        );
    }
    let dissipated = out(&sim, &v, DISSIPATED_ENERGY);
    assert!(
        (dissipated - expected.dissipated).abs() < 1e-11 * expected.dissipated,
        "{dissipated}"
    );
    // Energy: what the speeds lost is what the slip dissipated.
    let kinetic = |w1: f64, w2: f64| 0.5 * (v[J1] * w1 * w1 + v[J2] * w2 * w2);
    let lost = kinetic(v[W1], v[W2]) - kinetic(out(&sim, &v, W1), out(&sim, &v, W2));
    assert!((lost - dissipated).abs() < 1e-10 * lost);
    // Stopping at the event: the instant itself.
    let mut early = Sim::<Clutch>::start(&v, 0.0);
    assert_eq!(early.advance(2.0, true, u64::MAX), Ok(Reached::Event));
    assert!(
        (early.time() - expected.lock_time).abs() < 1e-12,
        "{}",
        early.time()
    );
    assert_eq!(out(&early, &v, LOCKED), 1.0);
}

#[test]
fn a_stuck_clutch_breaks_away_when_the_torque_it_must_hold_exceeds_static_friction() {
    let mut v = values_with::<Clutch>(&[(NORMAL_FORCE, 100.0)]);
    let mut sim = Sim::<Clutch>::start(&v, 0.0);
    sim.advance(0.1, false, u64::MAX).unwrap();
    assert_eq!(out(&sim, &v, LOCKED), 1.0, "at rest and no torque: stuck");
    // 3 N.m through a clutch that holds 3.5: stays stuck, both accelerate together.
    v[T1] = 4.5;
    sim.update(&v);
    let holding = v[J2] * 4.5 / (v[J1] + v[J2]);
    assert!((out(&sim, &v, FRICTION_TORQUE) - holding).abs() < 1e-12);
    sim.advance(0.2, false, u64::MAX).unwrap();
    let together = 4.5 / (v[J1] + v[J2]) * 0.1;
    assert!((out(&sim, &v, W1) - together).abs() < 1e-12 && out(&sim, &v, W1) == out(&sim, &v, W2));
    // 10 N.m needs 6.67 held: it slips, with the kinetic torque.
    v[T1] = 10.0;
    sim.update(&v);
    assert_eq!(out(&sim, &v, LOCKED), 0.0);
    sim.advance(0.3, false, u64::MAX).unwrap();
    let kinetic = v[MU_KINETIC] * 100.0 * v[RADIUS];
    let w1 = together + (10.0 - kinetic) / v[J1] * 0.1;
    let w2 = together + kinetic / v[J2] * 0.1;
    assert!(
        (out(&sim, &v, W1) - w1).abs() < 1e-10,
        "{} vs {w1}",
        out(&sim, &v, W1)
    );
    assert!((out(&sim, &v, W2) - w2).abs() < 1e-10);
}

#[test]
fn a_static_coefficient_below_the_kinetic_one_is_refused() {
    let v = values_with::<Clutch>(&[(MU_STATIC, 0.2)]);
    let message = Clutch::check(&v, Interface::CoSimulation).unwrap_err();
    assert!(message.contains("set muStatic >= 0.3"), "{message}");
    assert!(Clutch::check(
        &values_with::<Clutch>(&[(MU_STATIC, 0.3)]),
        Interface::ModelExchange
    )
    .is_ok());
}

/// Model Exchange: at the lock the importer is told to restart (the field jumps from the slip
/// accelerations to the common one) and the speeds are set to the common speed.
#[test]
fn model_exchange_locks_at_an_event_and_tells_the_importer() {
    let v = engagement();
    let expected = closed_form(&v);
    let roles = roles::<Clutch>();
    let mut me = Exchange::<Clutch>::initial(&v, 0.0);
    assert_eq!(me.discrete.mode, Engagement::SlipForward);
    // The importer integrates the constant accelerations to its located crossing, a hair past.
    let t = expected.lock_time + 1e-12;
    let mut dx = [0.0; 3];
    me.derivatives(&v, &mut dx);
    me.x = vec![v[W1] + dx[0] * t, v[W2] + dx[1] * t, expected.dissipated];
    me.time = t;
    let mut z = [0.0; 3];
    me.event_indicators(&v, &mut z);
    assert!(z[0] < 0.0 && z[1] > 0.0 && z[2] > 0.0, "{z:?}");
    assert!(
        me.step_completed(&v),
        "the missed crossing asks for an event"
    );
    let update = me.event_update(&v, 0.0);
    assert!(update.states_changed);
    assert_eq!(me.discrete.mode, Engagement::Stuck);
    assert_eq!(me.x[0], me.x[1]);
    assert!((me.x[0] - expected.speed).abs() < 1e-9);
    assert_eq!(me.output(&v, 0.0, &roles, LOCKED), 1.0);
    assert!(!me.event_update(&v, 0.0).states_changed, "settled");
}
