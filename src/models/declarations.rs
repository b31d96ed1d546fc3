//! Checks every served declaration must pass: its table and its types agree, its Jacobian is
//! the derivative of its flow, its guard rates are the derivatives of its guards along the flow
//! (central differences, every mode, at the start state moved off its special points).

use crate::core::model::{stays_in_domain, Declaration, Stepping, TimeBasis};
use crate::core::vector::Vector;
use crate::numerics::roles::check_roles;

/// A state near the start state with no component at a special value (0, a boundary).
fn probe<D: Declaration>(values: &[f64]) -> D::State {
    let mut y = D::initial(values);
    for (i, c) in y.as_mut_slice().iter_mut().enumerate() {
        *c += 0.37 + 0.11 * i as f64 + 0.013 * c.abs();
    }
    y
}

/// |a − b| within a relative tolerance, allowing for the rounding of a difference quotient.
fn close(a: f64, b: f64, noise: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()) + noise
}

fn declaration_is_consistent<D: Declaration>() {
    check_roles::<D>();
    let values: Vec<f64> = D::INFO.variables.iter().map(|v| v.start_value()).collect();
    let p = D::params(&values);
    let (cycle, steps) = D::grid(&values);
    let stage = D::stage(&p, D::time_basis(&values, steps, 0.0).at(0.3));
    let y = probe::<D>(&values);
    let name = D::INFO.identifier;
    // `grid` defaults to none, which only an exact model may leave.
    if D::STEPPING == Stepping::Rk4 {
        assert!(
            cycle.is_finite() && cycle > 0.0 && steps > 0,
            "{name}: RK4 without a sub-step grid"
        );
    }
    for &mode in D::MODES {
        for j in 0..D::State::LEN {
            let d = 1e-6 * y.as_slice()[j].abs().max(1e-3);
            let shifted = |s: f64| {
                let mut z = y;
                z.as_mut_slice()[j] += s * d;
                D::flow(&D::field(&p, mode), stage, &z)
            };
            let (up, down) = (shifted(1.0), shifted(-1.0));
            let mut e = D::State::zero();
            e.as_mut_slice()[j] = 1.0;
            let jv = D::jacobian_times(&D::field(&p, mode), stage, &y, &e);
            for i in 0..D::State::LEN {
                let (u, w) = (up.as_slice()[i], down.as_slice()[i]);
                let fd = (u - w) / (2.0 * d);
                let noise = 1e-14 * u.abs().max(w.abs()) / d;
                let analytic = jv.as_slice()[i];
                assert!(
                    close(analytic, fd, noise),
                    "{name} {mode:?}: d(flow {i})/d(y {j}) = {analytic}, differences {fd}"
                );
            }
        }
        // Guard rates along the flow.
        let f = D::flow(&D::field(&p, mode), stage, &y);
        let dt = 1e-7;
        let g = |s: f64| D::guards(&p, &y.along(&f, s * dt));
        let (up, down) = (g(1.0), g(-1.0));
        let rates = D::guard_rates(&p, mode, stage, &y);
        for i in 0..D::Guards::LEN {
            let (u, w) = (up.as_slice()[i], down.as_slice()[i]);
            let fd = (u - w) / (2.0 * dt);
            let noise = 1e-14 * u.abs().max(w.abs()) / dt;
            assert!(
                close(rates.as_slice()[i], fd, noise),
                "{name} {mode:?}: rate of guard {i}"
            );
        }
        for bound in D::domain(mode) {
            assert!(
                bound.guard < D::Guards::LEN,
                "{name}: a bound names a guard"
            );
        }
    }
}

/// A model's `stays` (written out for speed, or the default) agrees with its domain's reading on
/// trial sub-steps whose components are drawn from the values where the answer changes: zero of
/// either sign, the start values of the parameters (a boundary such as x = ±b among them) and
/// their neighbours, and NaN.
fn stays_is_the_domain_reading<D: Declaration>() {
    let values: Vec<f64> = D::INFO.variables.iter().map(|v| v.start_value()).collect();
    let p = D::params(&values);
    let (_, steps) = D::grid(&values);
    let basis = D::time_basis(&values, steps, 0.0);
    let stages = [0.3, 0.35, 0.4].map(|t| D::stage(&p, basis.at(t)));
    let mut special = vec![0.0, -0.0, 1.0, -1.0, f64::NAN, f64::INFINITY];
    for v in values.iter().filter(|v| v.is_finite()) {
        for x in [*v, v.next_up(), v.next_down()] {
            special.extend([x, -x]);
        }
    }
    // A fixed linear congruential sequence picks the components.
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut pick = || {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        special[(seed >> 33) as usize % special.len()]
    };
    for &mode in D::MODES {
        for _ in 0..20_000 {
            let (mut start, mut end) = (D::State::zero(), D::State::zero());
            start.as_mut_slice().iter_mut().for_each(|c| *c = pick());
            end.as_mut_slice().iter_mut().for_each(|c| *c = pick());
            assert_eq!(
                D::stays(&p, mode, stages, &start, &end),
                stays_in_domain::<D>(&p, mode, stages, &start, &end),
                "{}: stays in {mode:?} from {start:?} to {end:?}",
                D::INFO.identifier
            );
        }
    }
}

#[test]
fn every_written_out_stays_is_the_domain_reading() {
    let checked = super::for_each_model!(stays_is_the_domain_reading);
    assert_eq!(checked.len(), crate::served::MODELS.len());
}

#[test]
fn every_served_declaration_is_consistent() {
    let checked = super::for_each_model!(declaration_is_consistent);
    assert_eq!(checked.len(), crate::served::MODELS.len());
}
