use super::*;
use crate::core::variables::check_table;

fn values(changes: &[(usize, f64)]) -> Vec<f64> {
    let mut v: Vec<f64> = VARIABLES.iter().map(Variable::start_value).collect();
    for &(row, value) in changes {
        v[row] = value;
    }
    v
}

fn run(v: &[f64], steps: &[f64]) -> Sim {
    let mut sim = Load::start(v, 0.0);
    for &t in steps {
        Load::advance(&mut sim, t, false);
    }
    sim
}

fn out(sim: &Sim, v: &[f64], row: usize) -> f64 {
    <Load as CoSimulation>::output(sim, v, row)
}

#[test]
fn the_table_is_consistent() {
    check_table(VARIABLES);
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
    let message = Load::check(&v, Interface::CoSimulation).unwrap_err();
    assert!(message.contains("use stepSize <="), "{message}");
    let limit: f64 = message.rsplit("<= ").next().unwrap().parse().unwrap();
    let fine = values(&[(VISCOUS, 1e4), (STEP_SIZE, limit)]);
    assert!(Load::check(&fine, Interface::CoSimulation).is_ok());
    assert!(Load::check(&v, Interface::ModelExchange).is_ok());
}

/// Model Exchange: the same right-hand side as Co-Simulation's RK4 sees.
#[test]
fn model_exchange_derivatives_are_the_equations() {
    let v = values(&[(DRIVE_TORQUE, 5.0), (TAKE_OFF_TORQUE, 1.0), (VISCOUS, 0.1)]);
    let mut x = [0.0; 4];
    Load::initial(&v, 0.0, &mut x);
    x[1] = 20.0;
    let mut dx = [0.0; 4];
    Load::derivatives(&v, 0.0, &x, &(), &mut dx);
    let resisting = 0.1 * 20.0 + DEFAULT_QUADRATIC * 400.0;
    assert_eq!(dx[0], 20.0);
    assert!((dx[1] - (4.0 - resisting) / 0.02).abs() < 1e-12);
    assert!((dx[2] - resisting * 20.0).abs() < 1e-12);
    assert_eq!(dx[3], 4.0 * 20.0);
}
