use super::*;
use crate::numerics::cosim::testing::{self, values_with};
use crate::numerics::cosim::{Shortfall, Sim};
use crate::numerics::exchange::Exchange;
use crate::numerics::roles::check_roles;

fn values(changes: &[(usize, f64)]) -> Vec<f64> {
    values_with::<Load>(changes)
}

fn run(v: &[f64], steps: &[f64]) -> Sim<Load> {
    testing::run::<Load>(v, 0.0, steps)
}

fn out(sim: &Sim<Load>, v: &[f64], row: usize) -> f64 {
    testing::out(sim, v, row)
}

#[test]
fn the_table_is_consistent() {
    check_roles::<Load>();
}

/// Viscous resistance only, constant torque from rest: speed = T/c (1 − exp(−c t/J)).
#[test]
fn viscous_spin_up_matches_the_closed_form() {
    let (torque, c, inertia) = (3.0, 0.5, 0.02);
    let v = values(&[
        (DRIVE_TORQUE, torque),
        (VISCOUS, c),
        (QUADRATIC, 0.0),
        (INERTIA, inertia),
    ]);
    let sim = run(&v, &[0.1]);
    let expected = torque / c * (1.0 - (-c * 0.1 / inertia).exp());
    let speed = out(&sim, &v, SPEED);
    assert!(
        (speed - expected).abs() < 1e-10 * expected,
        "{speed} vs {expected}"
    );
}

/// A quadratic load under a constant torque settles at sqrt(T/c2); the input work equals the
/// kinetic energy plus the dissipated energy.
#[test]
fn quadratic_load_settles_and_balances_energy() {
    let torque = 10.0;
    let v = values(&[(DRIVE_TORQUE, torque), (INERTIA, 0.002)]);
    let sim = run(&v, &[2.0]);
    let expected = (torque / DEFAULT_QUADRATIC).sqrt();
    let speed = out(&sim, &v, SPEED);
    assert!(
        (speed - expected).abs() < 1e-6 * expected,
        "{speed} vs {expected}"
    );
    let work = out(&sim, &v, INPUT_WORK);
    let stored = out(&sim, &v, KINETIC_ENERGY) + out(&sim, &v, DISSIPATED_ENERGY);
    assert!((work - stored).abs() < 1e-9 * work, "{work} vs {stored}");
}

/// One step or a thousand to the same grid time: the same bits.
#[test]
fn results_do_not_depend_on_the_communication_step() {
    let v = values(&[(DRIVE_TORQUE, 4.0), (COULOMB_TORQUE, 0.3), (VISCOUS, 0.01)]);
    let one = run(&v, &[0.05]);
    let steps: Vec<f64> = (1..=1000).map(|k| 0.05 * k as f64 / 1000.0).collect();
    let many = run(&v, &steps);
    for row in [ANGLE, SPEED, DISSIPATED_ENERGY, INPUT_WORK] {
        assert_eq!(
            out(&one, &v, row).to_bits(),
            out(&many, &v, row).to_bits(),
            "row {row}"
        );
    }
}

/// The smoothed Coulomb torque holds a small torque at nearly zero speed and resists motion in
/// both directions.
#[test]
fn coulomb_friction_resists_both_ways() {
    for torque in [-0.2, 0.2] {
        let v = values(&[
            (DRIVE_TORQUE, torque),
            (COULOMB_TORQUE, 1.0),
            (COULOMB_SPEED, 1e-3),
            (QUADRATIC, 0.0),
            (STEP_SIZE, 1e-6),
        ]);
        let sim = run(&v, &[0.05]);
        let speed = out(&sim, &v, SPEED);
        // tanh(w/ws) = T/Tc: w = ws atanh(0.2)
        let expected = 1e-3 * (0.2f64).atanh() * torque.signum();
        assert!((speed - expected).abs() < 1e-9, "{speed} vs {expected}");
        assert!(out(&sim, &v, RESISTING_TORQUE) * speed > 0.0);
    }
}

#[test]
fn an_unstable_step_size_is_refused_with_one_that_works() {
    let v = values(&[(VISCOUS, 1e4), (STEP_SIZE, 1e-5)]);
    let (p, y) = (Load::params(&v), Load::initial(&v));
    assert!(
        1e-5 > Load::step_limit(&p, &y),
        "RK4 is unstable at h λ = 5"
    );
    let message = Load::explain_step_limit(&p, &y, 1e-5);
    assert!(message.contains("use stepSize <="), "{message}");
    let limit: f64 = message.rsplit("<= ").next().unwrap().parse().unwrap();
    assert!(limit <= Load::step_limit(&p, &y) && limit * p.decay_rate(0.0) > 2.7);
}

/// Model Exchange: the same right-hand side as Co-Simulation's RK4 sees.
#[test]
fn model_exchange_derivatives_are_the_equations() {
    let v = values(&[(DRIVE_TORQUE, 5.0), (TAKE_OFF_TORQUE, 1.0), (VISCOUS, 0.1)]);
    let mut me = Exchange::<Load>::initial(&v, 0.0);
    me.x[1] = 20.0;
    let mut dx = [0.0; 4];
    me.derivatives(&v, &mut dx);
    let resisting = 0.1 * 20.0 + DEFAULT_QUADRATIC * 400.0;
    assert_eq!(dx[0], 20.0);
    assert!((dx[1] - (4.0 - resisting) / 0.02).abs() < 1e-12);
    assert!((dx[2] - resisting * 20.0).abs() < 1e-12);
    assert_eq!(dx[3], 4.0 * 20.0);
}

/// RK4 is stable at the start speed (0, where the quadratic rate 2·q·|w|/I is 0) but not at
/// the speed the drive torque spins the load up to: the step that gets there is refused, with
/// the stepSize stable there. (stepSize 0.3 s and 40 N.m settled at 141.05 rad/s instead of
/// 375 rad/s, with OK.)
#[test]
fn stability_is_checked_at_the_speeds_reached() {
    let v = values(&[(STEP_SIZE, 0.3), (DRIVE_TORQUE, 40.0)]);
    let (p, y) = (Load::params(&v), Load::initial(&v));
    assert!(0.3 <= Load::step_limit(&p, &y), "stable at rest");
    let mut sim = Sim::<Load>::start(&v, 0.0);
    match sim.advance(30.0, false, u64::MAX) {
        Err(Shortfall::BeyondLimit { reached, why }) => {
            assert!(
                reached < 30.0 && why.contains("use stepSize <="),
                "{reached}: {why}"
            );
            let advised: f64 = why.rsplit("<= ").next().unwrap().parse().unwrap();
            // The advice spins it up to the true steady state sqrt(T/q) = 375 rad/s... as long as
            // it is stable at that speed too.
            let steady = (40.0 / DEFAULT_QUADRATIC).sqrt();
            assert!(advised * Load::params(&v).decay_rate(steady) <= 2.785);
        }
        other => panic!("the unstable step was taken: {other:?}"),
    }
    let stable = values(&[(STEP_SIZE, 1e-3), (DRIVE_TORQUE, 40.0)]);
    let sim = run(&stable, &[3.0]);
    let steady = (40.0 / DEFAULT_QUADRATIC).sqrt();
    assert!((out(&sim, &stable, SPEED) - steady).abs() < 1e-6 * steady);
}

/// The Jacobian that serves tangents against central differences of the right-hand side.
#[test]
fn the_jacobian_matches_finite_differences() {
    let v = values(&[(COULOMB_TORQUE, 0.7), (COULOMB_SPEED, 0.3), (VISCOUS, 0.05)]);
    let p = Load::params(&v);
    for speed in [-3.0f64, -0.1, 0.0, 0.2, 40.0] {
        let y = [1.0, speed, 0.5];
        let d = 1e-6 * speed.abs().max(1.0);
        let up = Load::flow(&p, (), &[1.0, speed + d, 0.5]);
        let down = Load::flow(&p, (), &[1.0, speed - d, 0.5]);
        let j = Load::jacobian_times(&p, (), &y, &[0.0, 1.0, 0.0]);
        for i in 0..3 {
            let fd = (up[i] - down[i]) / (2.0 * d);
            assert!(
                (j[i] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                "speed {speed}: {j:?}"
            );
        }
    }
}
