//! GearPairTorsional against GearPair, a rigid body and its energy balance.
use super::*;
use crate::core::model::CoSimulation;
use crate::core::variables::{check_table, Variable};
use crate::models::gear_pair::{self, GearPair};
use physics::equivalent_mass;
use std::f64::consts::TAU;

fn defaults() -> Vec<f64> {
    VARIABLES.iter().map(Variable::start_value).collect()
}

#[test]
fn the_table_is_consistent() {
    check_table(VARIABLES);
    for (row, v) in VARIABLES.iter().enumerate() {
        assert_eq!(v.value_reference as usize, row + 1, "{}", v.name);
    }
    // The default damping coefficient is a damping ratio of 0.05 with m_e of eq. 12.
    let values = defaults();
    let xi = values[CH] / (2.0 * (values[KM] * equivalent_mass(&values)).sqrt());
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
    let mut gp = GearPair::start(&gp_values, 0.0);
    // The torsional run with the scaling of eq. 15-16.
    let b_c = 1e-5;
    let mut v = defaults();
    v[I1] = 1e20;
    let m_e = equivalent_mass(&v);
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
    let mut torsional = GearPairTorsional::start(&v, 0.0);
    let mut worst: f64 = 0.0;
    for k in 1..=periods {
        GearPair::advance(&mut gp, k as f64 * TAU, false);
        GearPairTorsional::advance(&mut torsional, k as f64 * TAU / mesh_frequency, false);
        let x = GearPair::output(&gp, &gp_values, gear_pair::X);
        let delta = GearPairTorsional::output(&torsional, &v, MESH_DEFLECTION);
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
        let mut sim = GearPairTorsional::start(&v, 0.0);
        GearPairTorsional::advance(&mut sim, 0.01, false);
        GearPairTorsional::output(&sim, &v, MESH_FORCE)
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
    v[CH] = 2.0 * 0.2 * (v[KM] * equivalent_mass(&v)).sqrt();
    v[STEP_SIZE] = 2e-7;
    v[T1] = 10.0;
    v[T2] = 5.0;
    let mut sim = GearPairTorsional::start(&v, 0.0);
    let duration = 0.02;
    GearPairTorsional::advance(&mut sim, duration, false);
    let out = |index| GearPairTorsional::output(&sim, &v, index);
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
