//! GearPairTorsional against GearPair, a rigid body and its energy balance.
use super::*;
use crate::core::variables::Variable;
use crate::models::gear_pair::{self, GearPair};
use crate::numerics::cosim::testing::{out, values_with};
use crate::numerics::cosim::{Shortfall, Sim};
use crate::numerics::roles::check_roles;

fn defaults() -> Vec<f64> {
    values_with::<GearPairTorsional>(&[])
}

#[test]
fn the_table_is_consistent() {
    check_roles::<GearPairTorsional>();
    for (row, v) in VARIABLES.iter().enumerate() {
        assert_eq!(v.value_reference as usize, row + 1, "{}", v.name);
    }
    // The default damping coefficient is a damping ratio of 0.05 with m_e of eq. 12.
    let values = defaults();
    let xi = values[CH] / (2.0 * (values[KM] * Params::of(&values).equivalent_mass()).sqrt());
    assert!((xi - 0.05).abs() < 1e-4, "{xi}");
}

/// At constant pinion speed (I1 huge) the mesh deflection is GearPair's x times b_c.
#[test]
fn constant_pinion_speed_reduces_to_the_dimensionless_model() {
    let (xi, eps, b, fm, fh, phi) = (0.1, 0.1, 0.5, 0.1, 0.1, 0.3);
    let steps_per_period = 2000u32;
    let periods = 60u64;
    // The dimensionless run.
    let mut gp_values: Vec<f64> = gear_pair::VARIABLES
        .iter()
        .map(Variable::start_value)
        .collect();
    gp_values[gear_pair::XI] = xi;
    gp_values[gear_pair::EPS] = eps;
    gp_values[gear_pair::B] = b;
    gp_values[gear_pair::FM] = fm;
    gp_values[gear_pair::FH] = fh;
    gp_values[gear_pair::PHI] = phi;
    gp_values[gear_pair::STEPS_PER_PERIOD] = steps_per_period as f64;
    let mut gp = Sim::<GearPair>::start(&gp_values, 0.0);
    // The torsional run with the scaling of eq. 15-16.
    let b_c = 1e-5;
    let mut v = defaults();
    v[I1] = 1e20;
    let m_e = Params::of(&v).equivalent_mass();
    let omega_0 = (v[KM] / m_e).sqrt();
    let mesh_frequency = omega_0; // omega = 1
    let pinion_speed = mesh_frequency / v[Z1];
    v[EPS] = eps;
    v[CH] = 2.0 * xi * m_e * omega_0;
    v[BACKLASH] = 2.0 * b * b_c;
    v[EA] = fh * b_c;
    v[PHI_E] = phi;
    v[T2] = fm * b_c * v[KM] * v[RB2];
    v[T1] = v[T2] * v[RB1] / v[RB2];
    v[STEP_SIZE] = TAU / mesh_frequency / steps_per_period as f64;
    // delta(0) = 0 and delta'(0) = 0, as GearPair's x(0) = v(0) = 0.
    v[OMEGA1] = pinion_speed;
    v[THETA2] = -v[EA] * phi.sin() / v[RB2];
    v[OMEGA2] = (v[RB1] - v[EA] * phi.cos() * v[Z1]) * pinion_speed / v[RB2];
    let mut torsional = Sim::<GearPairTorsional>::start(&v, 0.0);
    let mut worst: f64 = 0.0;
    for k in 1..=periods {
        gp.advance(k as f64 * TAU, false, u64::MAX).unwrap();
        let t = k as f64 * TAU / mesh_frequency;
        torsional.advance(t, false, u64::MAX).unwrap();
        let x = out(&gp, &gp_values, gear_pair::X);
        let delta = out(&torsional, &v, MESH_DEFLECTION);
        worst = worst.max((delta / b_c - x).abs() / x.abs().max(1e-3));
    }
    eprintln!("torsional vs GearPair: largest relative difference {worst:e}");
    assert!(worst < 1e-8, "largest relative difference {worst}");
}

/// The same motion after 10^4 more pinion turns: the mesh force must not notice. (Base radii
/// that are powers of two make the start angles' relative displacement exact, so only the
/// integration could lose precision; with absolute angles as states it lost ~1e-7 here.)
#[test]
fn precision_does_not_depend_on_how_far_the_gears_have_turned() {
    let run = |turns: f64| {
        let mut v = defaults();
        v[RB1] = 0.25;
        v[RB2] = 0.5;
        v[I1] = 0.15;
        v[I2] = 0.6;
        v[T1] = 20.0;
        v[T2] = 38.0;
        v[OMEGA1] = 100.0;
        v[OMEGA2] = 50.0;
        v[THETA1] = std::f64::consts::TAU * turns;
        v[THETA2] = std::f64::consts::TAU * turns * v[RB1] / v[RB2];
        let mut sim = Sim::<GearPairTorsional>::start(&v, 0.0);
        sim.advance(0.01, false, u64::MAX).unwrap();
        out(&sim, &v, MESH_FORCE)
    };
    let (near, far) = (run(0.0), run(1e4));
    assert!((near - far).abs() < 1e-9 * near.abs(), "{near} vs {far}");
}

#[test]
fn rigid_gears_turn_as_one_and_energy_balances() {
    let mut v = defaults();
    v[BACKLASH] = 0.0;
    v[KM] = 1e10;
    v[EPS] = 0.0;
    v[EA] = 0.0;
    v[CH] = 2.0 * 0.2 * (v[KM] * Params::of(&v).equivalent_mass()).sqrt();
    v[STEP_SIZE] = 2e-7;
    v[T1] = 10.0;
    v[T2] = 5.0;
    let mut sim = Sim::<GearPairTorsional>::start(&v, 0.0);
    let duration = 0.02;
    sim.advance(duration, false, u64::MAX).unwrap();
    let out = |index| out(&sim, &v, index);
    // Rigid body: the pinion sees T1 − T2·rb1/rb2 on I1 + I2·(rb1/rb2)².
    let ratio = v[RB2] / v[RB1];
    let inertia = v[I1] + v[I2] / (ratio * ratio);
    let acceleration = (v[T1] - v[T2] / ratio) / inertia;
    let theta1 = 0.5 * acceleration * duration * duration;
    assert!(
        (out(THETA1) - theta1).abs() < 1e-4 * theta1,
        "{} vs {theta1}",
        out(THETA1)
    );
    assert!((out(OMEGA1) / out(OMEGA2) - ratio).abs() < 1e-4 * ratio);
    let stored = out(KINETIC_ENERGY) + out(ELASTIC_ENERGY) + out(DISSIPATED_ENERGY);
    let work = out(INPUT_WORK);
    let imbalance = (work - stored).abs() / work;
    eprintln!(
        "energy balance: work {work} J, stored + dissipated {stored} J, relative {imbalance:e}"
    );
    assert!(imbalance < 1e-6, "work {work}, stored {stored}");
}

#[test]
fn unstable_sub_steps_are_refused_with_a_stable_one() {
    let mut v = defaults();
    assert!(check_stability(&v).is_ok());
    // The mesh mode's natural frequency is ~14 krad/s: RK4 needs h < 2.8/14e3 = 2e-4 s.
    v[STEP_SIZE] = 4e-4;
    let message = check_stability(&v).unwrap_err();
    let advised: f64 = message
        .split("use stepSize <= ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(advised < 2.1e-4 && advised > 1.9e-4, "{message}");
    v[STEP_SIZE] = advised;
    assert!(check_stability(&v).is_ok());
}

/// km = 1e300 needs a stepSize below stepSize's own minimum: the refusal says so instead of
/// advising 2.8e-150 s; huge damping likewise (it advised 0).
#[test]
fn advice_that_cannot_be_followed_is_not_given() {
    for (row, value) in [(KM, 1e300), (CH, 1e300)] {
        let mut v = defaults();
        v[row] = value;
        let message = check_stability(&v).unwrap_err();
        assert!(
            message.contains("no stepSize down to its minimum"),
            "{message}"
        );
        assert!(!message.contains("use stepSize"), "{message}");
    }
}

/// A mesh period must span MIN_STEPS_PER_MESH_PERIOD sub-steps at the speed the pinion
/// reaches: spun up by T1 with no load, the step that gets too fast is refused (it cost
/// 4.9 µs per sub-step at 50,000 rad/s, every sub-step a contact change).
#[test]
fn the_mesh_period_is_resolved_where_the_pinion_goes() {
    let mut v = defaults();
    v[T1] = 10.0;
    let mut sim = Sim::<GearPairTorsional>::start(&v, 0.0);
    match sim.advance(100.0, false, u64::MAX) {
        Err(Shortfall::BeyondLimit { why, .. }) => {
            assert!(why.contains("use stepSize <="), "{why}");
            let speed = out(&sim, &v, OMEGA1).abs();
            let limit = TAU / (v[Z1] * speed * MIN_STEPS_PER_MESH_PERIOD);
            assert!(
                v[STEP_SIZE] > limit * 0.999,
                "stopped where it had to: {speed} rad/s"
            );
        }
        other => panic!("the unresolved step was taken: {other:?}"),
    }
}

/// The Jacobian that serves tangents against central differences of the right-hand side, on
/// each branch, at a state with every term active.
#[test]
fn the_jacobian_matches_finite_differences() {
    let mut v = defaults();
    v[T1] = 3.0;
    v[T2] = 1.0;
    v[EA] = 4e-6;
    v[PHI_E] = 0.3;
    let p = Params::of(&v);
    let y: [f64; 5] = [0.37, 120.0, 2e-6, 3e-4, 0.1];
    for mode in Region::ALL.iter().copied() {
        for j in 0..5 {
            let mut e = [0.0; 5];
            let d = 1e-7 * y[j].abs().max(1e-6);
            e[j] = 1.0;
            let shifted = |s: f64| {
                let mut z = y;
                z[j] += s * d;
                physics::derivative(&p, mode, &z)
            };
            let (up, down) = (shifted(1.0), shifted(-1.0));
            let jv = physics::jacobian_times(&p, mode, &y, &e);
            for i in 0..5 {
                let fd = (up[i] - down[i]) / (2.0 * d);
                // Rounding of the difference quotient itself.
                let noise = 1e-15 * up[i].abs().max(down[i].abs()) / d;
                assert!(
                    (jv[i] - fd).abs() <= 1e-5 * fd.abs() + noise,
                    "{mode:?} d/dy{j} of component {i}: {} vs {fd}",
                    jv[i]
                );
            }
        }
    }
}
