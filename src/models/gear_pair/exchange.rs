//! GearPair for Model Exchange: eq. 17 and its variational equation as the importer's ODE.
//!
//! States (x, v, δx, δv). Between events the right-hand side uses the branch of f fixed at the
//! last event, so the importer integrates a smooth function; the event indicators x − b and
//! x + b mark the contact changes, and at an event the branch the state moves into is taken.
//! The tangent vector is renormalised by powers of two at events (asked for by
//! fmi2CompletedIntegratorStep when its norm leaves [2^-8, 2^8]), and the Lyapunov estimate
//! starts at lyapunovStart (a time event), as in Co-Simulation.

use super::table::*;
use super::{params, GearPair};
use crate::core::blob::{Reader, Writer};
use crate::core::model::{EventUpdate, ModelExchange};
use crate::models::backlash::{displacement_scale as scale, Region};
use std::f64::consts::LN_2;

/// The tangent vector's norm is kept in [2^-LIMIT, 2^LIMIT]: close enough to 1 that an importer's
/// absolute tolerance does not swamp it.
const RENORMALISE_LIMIT: i32 = 8;

/// The discrete state between events.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Discrete {
    /// The branch of f the right-hand side uses.
    pub region: Region,
    /// log2 of the factor removed from the tangent vector so far.
    pub tangent_exponent: i64,
    /// Since when (time, log-norm there) the Lyapunov estimate accumulates.
    pub lyapunov: Option<(f64, f64)>,
}

fn log_norm(x: &[f64], d: &Discrete) -> f64 {
    d.tangent_exponent as f64 * LN_2 + x[2].hypot(x[3]).ln()
}

fn tangent_out_of_range(x: &[f64]) -> bool {
    let norm = x[2].hypot(x[3]);
    let limit = 2f64.powi(RENORMALISE_LIMIT);
    !(1.0 / limit..=limit).contains(&norm)
}

/// Divide a nonzero, finite vector by 2^e exactly, e the binary exponent of its norm, so that
/// its norm is in [1, 2); returns e. The factor 2^-e is applied in two halves: for a subnormal
/// vector (e down to -1074) 2^-e alone would overflow.
fn renormalise(v: &mut [f64]) -> i32 {
    let norm = v[0].hypot(v[1]);
    debug_assert!(
        norm > 0.0 && norm.is_finite(),
        "checked when the states were set"
    );
    let exponent = binary_exponent(norm);
    let first = -exponent / 2;
    for factor in [2f64.powi(first), 2f64.powi(-exponent - first)] {
        v[0] *= factor;
        v[1] *= factor;
    }
    exponent
}

/// floor(log2(value)) of a positive finite value, subnormals included, from its bits.
fn binary_exponent(value: f64) -> i32 {
    let biased = ((value.to_bits() >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // subnormal: 2^-1074 times the mantissa
        let mantissa = value.to_bits() & ((1 << 52) - 1);
        -1074 + 63 - mantissa.leading_zeros() as i32
    } else {
        biased - 1023
    }
}

/// The coefficients of eq. 17 at time t, from libm (the importer chooses any t).
fn forcing(values: &[f64], t: f64) -> super::physics::Forcing {
    let p = params(values);
    let angle = p.omega * t;
    p.forcing(angle.cos(), (angle + p.phi).sin())
}

/// Start the Lyapunov estimate at an event at `t` if lyapunovStart has come (within rounding of
/// the time event).
fn maybe_start_lyapunov(values: &[f64], t: f64, x: &[f64], d: &mut Discrete) {
    let start = values[LYAPUNOV_START];
    if d.lyapunov.is_none() && t >= start - 1e-12 * start.abs().max(1.0) {
        d.lyapunov = Some((t, log_norm(x, d)));
    }
}

impl ModelExchange for GearPair {
    type Discrete = Discrete;

    fn initial(values: &[f64], start_time: f64, x: &mut [f64]) -> Discrete {
        let unit = std::f64::consts::FRAC_1_SQRT_2;
        x.copy_from_slice(&[values[X], values[V], unit, unit]);
        let mut d = Discrete {
            region: Region::of(values[X], values[B]),
            tangent_exponent: 0,
            lyapunov: None,
        };
        maybe_start_lyapunov(values, start_time, x, &mut d);
        d
    }

    fn derivatives(values: &[f64], t: f64, x: &[f64], d: &Discrete, dx: &mut [f64]) {
        let p = params(values);
        let f = forcing(values, t);
        let branch = d.region.branch(p.b);
        let damping = 2.0 * p.xi;
        dx[0] = x[1];
        dx[1] = f.load - damping * x[1] - f.stiffness * branch.eval(x[0]);
        dx[2] = x[3];
        dx[3] = -damping * x[3] - f.stiffness * branch.gain * x[2];
    }

    /// The tangent vector must have a direction and a norm that f64 can hold: a zero one has no
    /// Lyapunov exponent, and an overflowing norm cannot be renormalised.
    fn check_states(_values: &[f64], x: &[f64]) -> Result<(), String> {
        let norm = x[2].hypot(x[3]);
        if norm == 0.0 {
            return Err(
                "the tangent vector (tangentX, tangentV) = (0, 0) has no direction: the \
                        Lyapunov estimate needs a nonzero one"
                    .into(),
            );
        }
        if !norm.is_finite() {
            return Err(format!(
                "the norm of the tangent vector ({:e}, {:e}) overflows",
                x[2], x[3]
            ));
        }
        Ok(())
    }

    fn event_indicators(values: &[f64], _t: f64, x: &[f64], _d: &Discrete, z: &mut [f64]) {
        let b = values[B];
        z[0] = x[0] - b;
        z[1] = x[0] + b;
    }

    fn event_update(values: &[f64], t: f64, x: &mut [f64], d: &mut Discrete) -> EventUpdate {
        let b = values[B];
        d.region = Region::at_event(x[0], x[1], b, scale(b));
        let mut update = EventUpdate::default();
        if tangent_out_of_range(x) {
            let exponent = renormalise(&mut x[2..4]);
            d.tangent_exponent += exponent as i64;
            update.states_changed = true;
        }
        maybe_start_lyapunov(values, t, x, d);
        if d.lyapunov.is_none() {
            update.next_time_event = Some(values[LYAPUNOV_START]);
        }
        update
    }

    fn step_completed(values: &[f64], _t: f64, x: &[f64], d: &Discrete) -> bool {
        let b = values[B];
        !d.region.holds(x[0], x[1], b, scale(b)) || tangent_out_of_range(x)
    }

    fn output(values: &[f64], t: f64, x: &[f64], d: &Discrete, row: usize) -> f64 {
        let p = params(values);
        let derivative = |i: usize| {
            let mut dx = [0.0; 4];
            Self::derivatives(values, t, x, d, &mut dx);
            dx[i]
        };
        match row {
            X => x[0],
            V => x[1],
            A => p.acceleration(forcing(values, t), x[0], x[1]),
            MESH_FORCE => p.mesh_force(forcing(values, t), x[0], x[1]),
            CONTACT => d.region.contact_code() as f64,
            LYAPUNOV => match d.lyapunov {
                Some((t0, log_norm0)) if t > t0 => (log_norm(x, d) - log_norm0) / (t - t0),
                _ => 0.0,
            },
            DER_X => derivative(0),
            DER_V => derivative(1),
            TANGENT_X => x[2],
            TANGENT_V => x[3],
            DER_TANGENT_X => derivative(2),
            DER_TANGENT_V => derivative(3),
            GAP_DRIVE => x[0] - p.b,
            GAP_BACK => x[0] + p.b,
            POINCARE_COUNT => 0.0,
            // No Co-Simulation step: the transition matrix of none, the identity.
            STM_XX | STM_XV | STM_VX | STM_VV | STM_EXPONENT => {
                super::transition_value(&super::cosim::Transition::IDENTITY, row)
            }
            other => unreachable!("row {other} is not a Model Exchange output"),
        }
    }

    fn write_discrete(d: &Discrete, out: &mut Writer) {
        d.region.write(out);
        out.i64(d.tangent_exponent);
        out.flag(d.lyapunov.is_some());
        let (time, log_norm) = d.lyapunov.unwrap_or((0.0, 0.0));
        out.f64(time);
        out.f64(log_norm);
    }

    fn read_discrete(r: &mut Reader, _values: &[f64]) -> Result<Discrete, String> {
        let region = Region::read(r)?;
        let tangent_exponent = r.i64()?;
        if tangent_exponent.unsigned_abs() > 1 << 52 {
            return Err(format!(
                "the serialized state's tangent scale 2^{tangent_exponent} is beyond reach"
            ));
        }
        let started = r.flag()?;
        let time = r.finite("Lyapunov start time")?;
        let log_norm = r.finite("Lyapunov reference")?;
        if !started && (time.to_bits() != 0 || log_norm.to_bits() != 0) {
            return Err("the serialized state has a Lyapunov reference but no start flag".into());
        }
        if log_norm.abs() > (1u64 << 52) as f64 {
            return Err(format!(
                "the serialized state's Lyapunov reference {log_norm} is beyond reach"
            ));
        }
        Ok(Discrete {
            region,
            tangent_exponent,
            lyapunov: started.then_some((time, log_norm)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::backlash::clearance;

    fn defaults() -> Vec<f64> {
        VARIABLES.iter().map(|v| v.start_value()).collect()
    }

    #[test]
    fn binary_exponents_agree_with_log2_over_the_whole_range() {
        for value in [
            5e-324,
            1e-310,
            f64::MIN_POSITIVE,
            0.75,
            1.0,
            3.0,
            1e300,
            f64::MAX,
        ] {
            let exponent = binary_exponent(value);
            // value / 2^exponent in [1, 2), computed with an exact two-step scaling
            let scaled = value * 2f64.powi(-exponent / 2) * 2f64.powi(-exponent + exponent / 2);
            assert!((1.0..2.0).contains(&scaled), "{value:e}: 2^{exponent}");
        }
        assert_eq!(binary_exponent(5e-324), -1074);
        assert_eq!(binary_exponent(f64::MAX), 1023);
    }

    #[test]
    fn derivatives_are_eq_17_on_the_frozen_branch() {
        let mut values = defaults();
        values[X] = 0.7;
        values[V] = -0.2;
        let mut x = [0.0; 4];
        let d = GearPair::initial(&values, 0.0, &mut x);
        assert_eq!(d.region, Region::DriveContact);
        let mut dx = [0.0; 4];
        let t = 1.3;
        GearPair::derivatives(&values, t, &x, &d, &mut dx);
        let p = params(&values);
        let expected = p.fm + p.fh * (t + p.phi).sin()
            - 2.0 * p.xi * x[1]
            - (1.0 + p.eps * t.cos()) * clearance(x[0], values[B]);
        assert!((dx[1] - expected).abs() < 1e-15);
        // On the frozen branch the right-hand side is the drive branch extended past the boundary.
        let inside = [0.4, -0.2, 1.0, 0.0];
        GearPair::derivatives(&values, t, &inside, &d, &mut dx);
        let extended = p.fm + p.fh * (t + p.phi).sin()
            - 2.0 * p.xi * inside[1]
            - (1.0 + p.eps * t.cos()) * (inside[0] - p.b);
        assert!((dx[1] - extended).abs() < 1e-15, "{} vs {extended}", dx[1]);
        assert_eq!(dx[3], -(1.0 + p.eps * t.cos()) * inside[2]);
    }

    #[test]
    fn events_renormalise_and_start_the_lyapunov_estimate() {
        let mut values = defaults();
        values[LYAPUNOV_START] = 5.0;
        let mut x = [0.0; 4];
        let mut d = GearPair::initial(&values, 0.0, &mut x);
        let update = GearPair::event_update(&values, 0.0, &mut x, &mut d);
        assert_eq!(update.next_time_event, Some(5.0));
        assert!(d.lyapunov.is_none());
        x[2] = 1e-3;
        x[3] = 0.0;
        assert!(GearPair::step_completed(&values, 4.0, &x, &d));
        let update = GearPair::event_update(&values, 5.0, &mut x, &mut d);
        assert!(update.states_changed);
        assert_eq!(update.next_time_event, None);
        assert_eq!(d.tangent_exponent, -10);
        assert_eq!(x[2], 1e-3 * 1024.0);
        let (t0, ln0) = d.lyapunov.unwrap();
        assert_eq!(t0, 5.0);
        assert!((ln0 - 1e-3f64.ln()).abs() < 1e-12);
    }
}
