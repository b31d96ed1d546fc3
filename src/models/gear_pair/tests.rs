//! GearPair through the generic drivers, against closed forms (the linear limit, the piecewise
//! exact solution of a grazing contact), finite differences and its own invariances.

use super::*;
use crate::core::blob::{Reader, Writer};
use crate::numerics::cosim::testing::{out, values_with};
use crate::numerics::cosim::{Sim, SimState};
use crate::numerics::exchange::Exchange;
use crate::numerics::fixed_step::Point;
use crate::numerics::roles::{check_roles, roles};

fn values(changes: &[(usize, f64)]) -> Vec<f64> {
    values_with::<GearPair>(changes)
}

fn light_load(xi: f64) -> Vec<f64> {
    values(&[(XI, xi), (FH, 0.3)])
}

fn with(mut v: Vec<f64>, changes: &[(usize, f64)]) -> Vec<f64> {
    for &(row, value) in changes {
        v[row] = value;
    }
    v
}

fn period(v: &[f64]) -> f64 {
    TAU / v[OMEGA]
}

fn point(sim: &Sim<GearPair>) -> Point<GearPair, [[f64; 2]; 1]> {
    match sim.state() {
        SimState::Grid(point) => point,
        SimState::Exact(_) => unreachable!("GearPair steps on the grid"),
    }
}

/// Advance by whole periods; (x, v) there.
fn periods_later(sim: &mut Sim<GearPair>, v: &[f64], periods: u64) -> (f64, f64) {
    let t = sim.time() + periods as f64 * period(v);
    sim.advance(t, false, u64::MAX).unwrap();
    let y = point(sim).flow.y;
    (y[0], y[1])
}

#[test]
fn the_declaration_and_its_table_agree() {
    check_roles::<GearPair>();
}

/// b = 0, eps = 0: x'' + 2ξx' + x = Fm + Fh ω² sin(ωt + φ), solved in closed form from (0, 0).
fn linear_exact(v: &[f64], t: f64) -> (f64, f64) {
    let (xi, w, phi, fm) = (v[XI], v[OMEGA], v[PHI], v[FM]);
    let force = v[FH] * w * w;
    // Particular solution X sin(wt + phi) + Y cos(wt + phi) + Fm.
    let denominator = (1.0 - w * w).powi(2) + (2.0 * xi * w).powi(2);
    let big_x = force * (1.0 - w * w) / denominator;
    let big_y = -force * 2.0 * xi * w / denominator;
    let particular = |t: f64| {
        let angle = w * t + phi;
        (
            big_x * angle.sin() + big_y * angle.cos() + fm,
            w * (big_x * angle.cos() - big_y * angle.sin()),
        )
    };
    // Homogeneous part e^{-ξt}(A cos wd t + B sin wd t) matching x(0) = v(0) = 0.
    let wd = (1.0 - xi * xi).sqrt();
    let (x0, v0) = particular(0.0);
    let a = -x0;
    let b = (-v0 + xi * a) / wd;
    let decay = (-xi * t).exp();
    let (s, c) = (wd * t).sin_cos();
    let (xp, vp) = particular(t);
    (
        xp + decay * (a * c + b * s),
        vp + decay * (-xi * (a * c + b * s) + wd * (-a * s + b * c)),
    )
}

#[test]
fn linear_limit_matches_the_closed_form() {
    let base = values(&[
        (B, 0.0),
        (EPS, 0.0),
        (XI, 0.05),
        (FH, 0.3),
        (OMEGA, 0.8),
        (PHI, 0.4),
    ]);
    // RK4's global error is O(h^4): about 1e-7 at 200 steps per period, 16x less at 400.
    let max_error = |steps: f64| {
        let v = with(base.clone(), &[(STEPS_PER_PERIOD, steps)]);
        let mut s = Sim::<GearPair>::start(&v, 0.0);
        let mut worst: f64 = 0.0;
        for _ in 1..=20 {
            let (x, xdot) = periods_later(&mut s, &v, 1);
            let (xe, ve) = linear_exact(&v, s.time());
            worst = worst.max((x - xe).abs()).max((xdot - ve).abs());
        }
        assert_eq!(s.time(), 20.0 * (TAU / 0.8));
        worst
    };
    let (coarse, fine) = (max_error(200.0), max_error(400.0));
    assert!(coarse < 2e-7, "{coarse}");
    let ratio = coarse / fine;
    assert!(
        (14.0..18.0).contains(&ratio),
        "error ratio {ratio}, expected 16"
    );
}

fn order_of_convergence(v: &[f64], locate: bool, periods: u64) -> f64 {
    let run = |steps: f64, locate: bool| {
        let v = with(
            v.to_vec(),
            &[
                (STEPS_PER_PERIOD, steps),
                (LOCATE_CONTACTS, locate as u8 as f64),
            ],
        );
        periods_later(&mut Sim::<GearPair>::start(&v, 0.0), &v, periods)
    };
    let reference = run(12_800.0, true);
    let error = |n: f64| {
        let (x, xdot) = run(n, locate);
        (x - reference.0).hypot(xdot - reference.1)
    };
    (error(100.0) / error(400.0)).log2() / 2.0
}

#[test]
fn contact_location_keeps_fourth_order() {
    let order = order_of_convergence(&light_load(0.16), true, 5);
    assert!((3.6..4.5).contains(&order), "order {order}");
}

#[test]
fn plain_rk4_across_the_kinks_is_about_second_order() {
    let order = order_of_convergence(&light_load(0.16), false, 5);
    assert!(order < 3.0, "order {order}");
}

#[test]
fn results_do_not_depend_on_how_the_interval_is_chopped() {
    let v = light_load(0.05);
    let h = period(&v) / 200.0;
    let mut whole = Sim::<GearPair>::start(&v, 0.0);
    whole.advance(10.0 * TAU, false, u64::MAX).unwrap();
    let mut by_period = Sim::<GearPair>::start(&v, 0.0);
    for k in 1..=10 {
        by_period.advance(k as f64 * TAU, false, u64::MAX).unwrap();
    }
    let mut by_step = Sim::<GearPair>::start(&v, 0.0);
    for k in 1..=2000 {
        by_step.advance(k as f64 * h, false, u64::MAX).unwrap();
    }
    assert_eq!(point(&whole), point(&by_period));
    assert_eq!(point(&whole), point(&by_step));
    assert_eq!(
        out(&whole, &v, LYAPUNOV).to_bits(),
        out(&by_step, &v, LYAPUNOV).to_bits()
    );
    assert_eq!(whole.time(), 10.0 * TAU);
}

#[test]
fn off_grid_points_get_a_partial_step_and_return_to_the_grid() {
    let v = light_load(0.16);
    let mut straight = Sim::<GearPair>::start(&v, 0.0);
    let mut chopped = Sim::<GearPair>::start(&v, 0.0);
    let h = chopped.sub_step();
    for k in 1..=400u64 {
        // Three pieces per sub-step, of uneven length.
        let t0 = k as f64 * h;
        for fraction in [0.3, 0.75] {
            let t = t0 - h + fraction * h;
            chopped.advance(t, false, u64::MAX).unwrap();
            assert!(point(&chopped).offset > 0.0);
            assert!((chopped.time() - t).abs() < 1e-12);
        }
        chopped.advance(t0, false, u64::MAX).unwrap();
        assert_eq!(point(&chopped).offset, 0.0);
    }
    straight.advance(400.0 * h, false, u64::MAX).unwrap();
    // Both are 4th-order discretisations of the same solution: compare each with a fine one.
    let fine_values = with(v.clone(), &[(STEPS_PER_PERIOD, 12_800.0)]);
    let mut fine = Sim::<GearPair>::start(&fine_values, 0.0);
    fine.advance(2.0 * TAU, false, u64::MAX).unwrap();
    let error = |s: &Sim<GearPair>| {
        let (a, b) = (point(s).flow.y, point(&fine).flow.y);
        (a[0] - b[0]).abs() + (a[1] - b[1]).abs()
    };
    assert!(error(&straight) < 1e-8, "{}", error(&straight));
    assert!(
        error(&chopped) < error(&straight),
        "{} vs {}",
        error(&chopped),
        error(&straight)
    );
    assert_eq!(straight.time(), chopped.time());
}

#[test]
fn lyapunov_of_the_linear_oscillator_is_minus_xi() {
    // b = 0, eps = 0: the tangent equation is δ'' + 2ξδ' + δ = 0, both exponents −ξ.
    let v = values(&[(B, 0.0), (EPS, 0.0), (XI, 0.05)]);
    let mut s = Sim::<GearPair>::start(&v, 0.0);
    periods_later(&mut s, &v, 2000);
    let lyapunov = out(&s, &v, LYAPUNOV);
    assert!((lyapunov + 0.05).abs() < 2e-4, "{lyapunov}");
    assert!(
        point(&s).lyapunov.tangent_exponent < -600,
        "renormalised by powers of two"
    );
}

/// The gears never touch: the tangent equation is δx' = δv, δv' = −2ξδv, so δv decays like
/// e^(−2ξt) while δx tends to δx0 + δv0/(2ξ). Below 2^-600 δv is flushed to 0 (without the
/// flush it would stall among the subnormals from period ~1100 on).
#[test]
fn free_flight_tangents_are_flushed_before_they_go_subnormal() {
    let xi = 0.05;
    let v = values(&[(XI, xi), (B, 5.0), (FM, 0.0), (FH, 0.05)]);
    let periods = 3000;
    let normal_or_zero = |t: f64| t == 0.0 || t.is_normal();
    let mut by_period = Sim::<GearPair>::start(&v, 0.0);
    let mut sum_before_flush = f64::NAN;
    for k in 1..=periods {
        periods_later(&mut by_period, &v, 1);
        let now = point(&by_period);
        assert_eq!(now.mode, Region::Separated, "period {k}");
        let tangent = now.flow.tangents[0];
        assert!(
            tangent.iter().all(|&t| normal_or_zero(t)),
            "period {k}: {tangent:?}"
        );
        if k == 600 {
            // δv ≈ 2^-544: not flushed yet.
            assert!(tangent[1] != 0.0 && tangent[1].abs() < 1e-150);
            sum_before_flush = out(&by_period, &v, LYAPUNOV) * by_period.time();
        }
    }
    assert_eq!(point(&by_period).flow.tangents[0][1], 0.0);
    // The largest exponent is 0: λ·t tends to ln|δx(∞)| = ln((1 + 1/(2ξ))/√2), so λ after
    // N periods is O(1/(N·T)); the flush changed the sum by nothing beyond rounding.
    let sum = out(&by_period, &v, LYAPUNOV) * by_period.time();
    let expected = ((1.0 + 1.0 / (2.0 * xi)) * std::f64::consts::FRAC_1_SQRT_2).ln();
    assert!((sum - expected).abs() < 1e-9, "{sum} vs {expected}");
    assert!(
        (sum - sum_before_flush).abs() < 1e-12,
        "{sum} vs {sum_before_flush}"
    );

    // One step of all the periods, and its state-transition matrix (two tangent columns).
    let mut whole = Sim::<GearPair>::start(&v, 0.0);
    periods_later(&mut whole, &v, periods);
    assert_eq!(point(&whole), point(&by_period));
    let entry = |sim: &mut Sim<GearPair>, i| sim.transition_entry(i).unwrap();
    let stm: Vec<f64> = (0..5).map(|i| entry(&mut whole, i)).collect();
    assert!(stm.iter().all(|&t| normal_or_zero(t)), "{stm:?}");
    assert_eq!((stm[4], stm[0], stm[2], stm[3]), (0.0, 1.0, 0.0, 0.0));
    assert!((stm[1] - 1.0 / (2.0 * xi)).abs() < 1e-9, "{}", stm[1]);
}

#[test]
fn lyapunov_accumulates_from_its_start_time() {
    let v = with(light_load(0.16), &[(LYAPUNOV_START, 10.0 * TAU)]);
    let mut s = Sim::<GearPair>::start(&v, 0.0);
    periods_later(&mut s, &v, 5);
    assert_eq!(out(&s, &v, LYAPUNOV), 0.0);
    periods_later(&mut s, &v, 10);
    assert!(point(&s).lyapunov.started);
    assert_eq!(point(&s).lyapunov.time, 10.0 * TAU);
}

/// The matrix is that of the last step, with the parameters it ran with: a change of b
/// after the step (which moves the mode the simulator is in) does not change it.
#[test]
fn transition_matrix_survives_a_change_of_b_after_the_step() {
    let v = light_load(0.05);
    let matrix =
        |sim: &mut Sim<GearPair>| (0..5).map(|i| sim.transition_entry(i)).collect::<Vec<_>>();
    let mut plain = Sim::<GearPair>::start(&v, 0.0);
    plain.advance(2.0 * TAU, false, u64::MAX).unwrap();
    let expected = matrix(&mut plain);
    for b in [0.59, 0.01, 5.0] {
        let mut changed = Sim::<GearPair>::start(&v, 0.0);
        changed.advance(2.0 * TAU, false, u64::MAX).unwrap();
        let before = point(&changed).mode;
        changed.update(&with(v.clone(), &[(B, b)]));
        let moved = point(&changed).mode != before;
        assert_eq!(
            matrix(&mut changed),
            expected,
            "b = {b} (mode moved: {moved})"
        );
    }
}

/// A tunable change of b to or from 0 switches the contact location as a start with the new b
/// would: set right after the start, the run equals the run started with it bit for bit (it
/// kept the location of its start values, and a restored state, built afresh, did not).
/// Also the transition matrix of a step before such a change is the step's own.
#[test]
fn a_change_of_b_to_or_from_zero_switches_the_contact_location() {
    let v = light_load(0.05);
    let state = |sim: &Sim<GearPair>| point(sim).flow.y.map(f64::to_bits);
    for (from, to) in [(0.5, 0.0), (0.0, 0.5)] {
        let mut changed = Sim::<GearPair>::start(&with(v.clone(), &[(B, from)]), 0.0);
        changed.update(&with(v.clone(), &[(B, to)]));
        let mut started = Sim::<GearPair>::start(&with(v.clone(), &[(B, to)]), 0.0);
        for sim in [&mut changed, &mut started] {
            sim.advance(20.0 * TAU, false, u64::MAX).unwrap();
        }
        assert_eq!(state(&changed), state(&started), "b from {from} to {to}");
    }
    let matrix =
        |sim: &mut Sim<GearPair>| (0..5).map(|i| sim.transition_entry(i)).collect::<Vec<_>>();
    let mut located = Sim::<GearPair>::start(&v, 0.0);
    located.advance(2.0 * TAU, false, u64::MAX).unwrap();
    let expected = matrix(&mut located);
    located.update(&with(v.clone(), &[(B, 0.0)]));
    assert_eq!(matrix(&mut located), expected);
}

/// The state-transition matrix against central finite differences of the flow.
#[test]
fn transition_matrix_matches_finite_differences() {
    for (xi, periods) in [(0.16, 3.0), (0.05, 2.0)] {
        let flow = |x0: f64, v0: f64| {
            let v = with(
                light_load(xi),
                &[(STEPS_PER_PERIOD, 400.0), (X, x0), (V, v0)],
            );
            let mut s = Sim::<GearPair>::start(&v, 0.0);
            s.advance(periods * TAU, false, u64::MAX).unwrap();
            let y = point(&s).flow.y;
            (y[0], y[1], s)
        };
        let (x0, v0) = (0.6, -0.1);
        let (_, _, mut s) = flow(x0, v0);
        let stm: Vec<f64> = (0..5).map(|i| s.transition_entry(i).unwrap()).collect();
        assert_eq!(stm[4], 0.0);
        let d = 1e-6;
        let (xp, vp, _) = flow(x0 + d, v0);
        let (xm, vm, _) = flow(x0 - d, v0);
        let (xq, vq, _) = flow(x0, v0 + d);
        let (xr, vr, _) = flow(x0, v0 - d);
        let fd = [
            (xp - xm) / (2.0 * d),
            (xq - xr) / (2.0 * d),
            (vp - vm) / (2.0 * d),
            (vq - vr) / (2.0 * d),
        ];
        for (a, b) in stm.iter().zip(fd) {
            assert!(
                (a - b).abs() < 1e-5 * (1.0 + b.abs()),
                "xi {xi}: {stm:?} vs {fd:?}"
            );
        }
        // Liouville: det = exp(−2ξ·t) (the divergence of the flow is −2ξ).
        let det = stm[0] * stm[3] - stm[1] * stm[2];
        let expected = (-2.0 * xi * periods * TAU).exp();
        assert!(
            (det / expected - 1.0).abs() < 1e-7,
            "det {det} vs {expected}"
        );
    }
}

// ---- grazing contacts --------------------------------------------------------------------------

/// x'' = Fm − f(x) with ξ = ε = Fh = 0: a parabola in the clearance, a harmonic oscillation
/// about x = b + Fm (drive side, Fm < 0) in contact. The exact state after `t` from (x0, v0)
/// inside the clearance, for a contact on the side of `sign` (+1 drive, −1 back) that is entered
/// and left once: `fm` pushes back towards the clearance.
fn grazing_exact(b: f64, fm: f64, x0: f64, v0: f64, t: f64) -> (f64, f64) {
    let sign = -fm.signum();
    let boundary = sign * b;
    // Parabola x0 + v0 s + fm s²/2 reaches the boundary first at s1.
    let a = 0.5 * fm;
    let disc = v0 * v0 - 4.0 * a * (x0 - boundary);
    assert!(disc > 0.0, "the parabola reaches the boundary");
    let s1 = (-v0 + sign * disc.sqrt()) / (2.0 * a);
    let s1 = if s1 > 0.0 {
        s1
    } else {
        (-v0 - sign * disc.sqrt()) / (2.0 * a)
    };
    let parabola = |s: f64| (x0 + v0 * s + a * s * s, v0 + fm * s);
    if t <= s1 {
        return parabola(t);
    }
    // In contact: u = x − (boundary + fm) obeys u'' = −u, from u = −fm, u' = v1.
    let v1 = v0 + fm * s1;
    let (u0, du0) = (-fm, v1);
    // It leaves where u = u0 again: at τ = 2·atan2(du0, u0) (mod 2π, the first positive one).
    let tau = 2.0 * du0.atan2(u0);
    let tau = if tau > 0.0 { tau } else { tau + TAU };
    if t <= s1 + tau {
        let (s, c) = (t - s1).sin_cos();
        return (boundary + fm + u0 * c + du0 * s, -u0 * s + du0 * c);
    }
    // Back in the clearance with the velocity mirrored.
    let s = t - s1 - tau;
    (boundary - v1 * s + a * s * s, -v1 + fm * s)
}

/// One sub-step of GearPair from (x0, v0) with ξ = ε = Fh = 0 and mean load `fm`.
fn one_sub_step(steps_per_period: f64, fm: f64, x0: f64, v0: f64) -> (f64, f64) {
    let v = values(&[
        (XI, 0.0),
        (EPS, 0.0),
        (FH, 0.0),
        (FM, fm),
        (B, 0.5),
        (X, x0),
        (V, v0),
        (STEPS_PER_PERIOD, steps_per_period),
    ]);
    let mut s = Sim::<GearPair>::start(&v, 0.0);
    s.advance(TAU / steps_per_period, false, u64::MAX).unwrap();
    let y = point(&s).flow.y;
    (y[0], y[1])
}

/// A contact entered and left inside one sub-step (issue: the driver used to classify only the
/// end of a trial step and returned the contact-free parabola (0.270015, −0.685398)).
#[test]
fn a_contact_shorter_than_a_sub_step_is_split_at_both_crossings() {
    for side in [1.0, -1.0] {
        // T/8: a contact of 0.198 inside a sub-step of 0.785; one RK4 piece through it is
        // itself off by about 2.5e-6.
        let (x0, v0, fm) = (side * 0.4999, side * 0.1, -side);
        let (x, v) = one_sub_step(8.0, fm, x0, v0);
        let (xe, ve) = grazing_exact(0.5, fm, x0, v0, TAU / 8.0);
        let error = (x - xe).abs().max((v - ve).abs());
        assert!(
            error <= 1e-5,
            "side {side}: ({x}, {v}) vs ({xe}, {ve}): {error:e}"
        );
        let parabola = (
            x0 + v0 * TAU / 8.0 + 0.5 * fm * (TAU / 8.0).powi(2),
            v0 + fm * TAU / 8.0,
        );
        assert!(
            (x - parabola.0).abs() > 100.0 * error,
            "side {side}: the contact was seen"
        );
        // T/200: a contact of 0.0096 inside a sub-step of 0.031, exact to 1e-10.
        let (x0, v0) = (side * (0.5 - 1e-6), side * 0.005);
        let (x, v) = one_sub_step(200.0, fm, x0, v0);
        let (xe, ve) = grazing_exact(0.5, fm, x0, v0, TAU / 200.0);
        let error = (x - xe).abs().max((v - ve).abs());
        assert!(
            error <= 1e-10,
            "side {side}: ({x}, {v}) vs ({xe}, {ve}): {error:e}"
        );
    }
}

/// The closed form itself: energy is conserved through the elastic contact.
#[test]
fn the_grazing_closed_form_conserves_energy() {
    let (b, fm, x0, v0) = (0.5, -1.0, 0.4999, 0.1);
    let energy = |(x, v): (f64, f64)| {
        let spring = if x > b { 0.5 * (x - b).powi(2) } else { 0.0 };
        0.5 * v * v - fm * x + spring
    };
    let e0 = energy((x0, v0));
    for k in 0..100 {
        let t = 0.008 * k as f64;
        assert!(
            (energy(grazing_exact(b, fm, x0, v0, t)) - e0).abs() < 1e-14,
            "t = {t}"
        );
    }
}

// ---- the state codec and the sub-step -----------------------------------------------------------

/// One definition of the sub-step: a state saved at omega 1.2 with lyapunovStart 36.5·h after a
/// step of 37·h restores in its own instance (it was refused when the check used 2π/(ω·n) and
/// the clock (2π/ω)/n, one ulp apart).
#[test]
fn a_saved_state_restores_whatever_omega_and_the_lyapunov_start() {
    for steps in [7.0, 200.0, 333.0] {
        for omega in [0.3, 1.2, 1.7, 2.9] {
            let h = sub_step(TAU / omega, steps as u32);
            let v = with(
                light_load(0.05),
                &[
                    (OMEGA, omega),
                    (STEPS_PER_PERIOD, steps),
                    (LYAPUNOV_START, 36.5 * h),
                ],
            );
            let mut sim = Sim::<GearPair>::start(&v, 0.0);
            sim.advance(37.0 * h, false, u64::MAX).unwrap();
            let mut out = Writer::default();
            Sim::<GearPair>::write_state(&sim.state(), &mut out);
            let bytes = out.into_bytes();
            let read = Sim::<GearPair>::read_state(&mut Reader::new(&bytes), &v, 0.0);
            assert_eq!(read, Ok(sim.state()), "omega {omega}, {steps} steps");
        }
    }
}

#[test]
fn unstable_sub_steps_are_refused_with_a_count_that_works() {
    let mut v = values(&[]);
    assert!(check_stability(&v).is_ok());
    v[STEPS_PER_PERIOD] = 1.0;
    let message = check_stability(&v).unwrap_err();
    assert!(message.contains("use stepsPerPeriod >= 3"), "{message}");
    v[STEPS_PER_PERIOD] = 3.0;
    assert!(check_stability(&v).is_ok());
    // Very slow meshing: the period is long, so is the sub-step.
    let slow = values(&[(OMEGA, 2e-5)]);
    let message = check_stability(&slow).unwrap_err();
    assert!(
        message.contains("no stepsPerPeriod up to 100000"),
        "{message}"
    );
    // Heavy damping: the real eigenvalue -2*xi needs h < 2.785/(2 xi); the advice works.
    for xi in [1000.0, 250.0, 47.0] {
        let damped = values(&[(XI, xi)]);
        let message = check_stability(&damped).unwrap_err();
        let needed: f64 = message
            .split("use stepsPerPeriod >= ")
            .nth(1)
            .unwrap()
            .parse()
            .unwrap();
        assert!(
            (needed - (TAU * 2.0 * xi / 2.785293563).ceil()).abs() <= 1.0,
            "{message}"
        );
        assert!(check_stability(&with(damped.clone(), &[(STEPS_PER_PERIOD, needed)])).is_ok());
        assert!(check_stability(&with(damped, &[(STEPS_PER_PERIOD, needed - 1.0)])).is_err());
    }
    let damped = values(&[(XI, 1e6)]);
    assert!(check_stability(&damped)
        .unwrap_err()
        .contains("no stepsPerPeriod"));
}

// ---- Model Exchange ----------------------------------------------------------------------------

#[test]
fn derivatives_are_eq_17_on_the_frozen_branch() {
    let v = values(&[(X, 0.7), (V, -0.2)]);
    let mut me = Exchange::<GearPair>::initial(&v, 0.0);
    assert_eq!(me.discrete.mode, Region::DriveContact);
    let t = 1.3;
    me.time = t;
    let mut dx = [0.0; 4];
    me.derivatives(&v, &mut dx);
    let p = params(&v);
    let f = |x: f64| crate::models::backlash::clearance(x, p.b);
    let expected =
        p.fm + p.fh * (t + p.phi).sin() - 2.0 * p.xi * -0.2 - (1.0 + p.eps * t.cos()) * f(0.7);
    assert!((dx[1] - expected).abs() < 1e-15);
    // On the frozen branch the right-hand side is the drive branch extended past the boundary.
    me.x.copy_from_slice(&[0.4, -0.2, 1.0, 0.0]);
    me.derivatives(&v, &mut dx);
    let extended =
        p.fm + p.fh * (t + p.phi).sin() - 2.0 * p.xi * -0.2 - (1.0 + p.eps * t.cos()) * (0.4 - p.b);
    assert!((dx[1] - extended).abs() < 1e-15, "{} vs {extended}", dx[1]);
    assert_eq!(dx[3], -(1.0 + p.eps * t.cos()) * 1.0);
}

/// An event that switches the branch reports valuesOfContinuousStatesChanged: the right-hand
/// side jumps there, and importers restart their integrator only when told.
#[test]
fn an_event_that_changes_the_branch_tells_the_importer_to_restart() {
    let v = values(&[(X, 0.49), (V, 0.3)]);
    let mut me = Exchange::<GearPair>::initial(&v, 0.0);
    assert!(
        !me.event_update(&v, 0.0).states_changed,
        "the initial event changes nothing"
    );
    // A rounding short of x = b, moving into contact: the importer's indicator will find the
    // crossing; no step event is needed.
    me.x[0] = 0.5 - 1e-12;
    assert!(!me.step_completed(&v));
    // A rounding past it: the crossing was missed, the step asks for the event.
    me.x[0] = 0.5 + 1e-12;
    assert!(me.step_completed(&v), "asks for the event");
    let update = me.event_update(&v, 0.0);
    assert_eq!(me.discrete.mode, Region::DriveContact);
    assert!(update.states_changed);
    // A second update at the same state changes nothing.
    assert!(!me.event_update(&v, 0.0).states_changed);
    assert!(!me.step_completed(&v));
}

#[test]
fn events_renormalise_and_start_the_lyapunov_estimate() {
    let v = values(&[(LYAPUNOV_START, 5.0)]);
    let mut me = Exchange::<GearPair>::initial(&v, 0.0);
    let update = me.event_update(&v, 0.0);
    assert_eq!(update.next_time_event, Some(5.0));
    assert!(me.discrete.lyapunov.is_none());
    me.x[2] = 1e-3;
    me.x[3] = 0.0;
    me.time = 4.0;
    assert!(me.step_completed(&v));
    me.time = 5.0;
    let update = me.event_update(&v, 0.0);
    assert!(update.states_changed);
    assert_eq!(update.next_time_event, None);
    assert_eq!(me.discrete.tangent_exponent, -10);
    assert_eq!(me.x[2], 1e-3 * 1024.0);
    let (t0, ln0) = me.discrete.lyapunov.unwrap();
    assert_eq!(t0, 5.0);
    assert!((ln0 - 1e-3f64.ln()).abs() < 1e-12);
    // The generic outputs read the same tangent state.
    assert_eq!(me.output(&v, 0.0, &roles::<GearPair>(), TANGENT_X), 1.024);
}
