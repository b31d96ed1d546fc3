//! Model Exchange of any declaration: the importer integrates the state vector (the states, the
//! tangent vector's components, the tallies); between events the right-hand side is the field of
//! the mode fixed at the last event (a smooth function for the importer's solver), the guards are
//! the event indicators, and an event update settles the mode the state moves into.
//!
//! Every event at which the right-hand side changes (a new mode) or a state changes (a reset,
//! a renormalised tangent vector) reports `states_changed`: an importer restarts its integrator
//! only when told (valuesOfContinuousStatesChanged), and a multistep method (CVODE's BDF) whose
//! history spans the jump of the field fails its error test at tight tolerances.
//!
//! The Lyapunov estimate means what it means in Co-Simulation: the tangent vector is
//! renormalised by powers of two at events (asked for by fmi2CompletedIntegratorStep when its
//! norm leaves [2^-8, 2^8], close enough to 1 that the importer's absolute tolerance does not
//! swamp it), and the accumulation starts at lyapunovStart (a time event).

use crate::core::blob::{Reader, Writer};
use crate::core::model::{Declaration, EventUpdate, Now, TimeBasis};
use crate::core::vector::{Tangents, Vector};
use crate::numerics::cosim::{value, Transition};
use crate::numerics::events::{missed, settle};
use crate::numerics::fixed_step::log_norm;
use crate::numerics::roles::{exchange_states, Role};

/// The tangent vector's norm is kept in [2^-LIMIT, 2^LIMIT].
const RENORMALISE_LIMIT: i32 = 8;
/// |log2| of the tangent's accumulated scale that a state may carry.
const MAX_TANGENT_EXPONENT: u64 = 1 << 52;

/// The discrete state between events.
pub struct Discrete<D: Declaration> {
    /// The mode whose field the right-hand side uses.
    pub mode: D::Mode,
    /// log2 of the factor removed from the tangent vector so far.
    pub tangent_exponent: i64,
    /// Since when (time, log-norm there) the Lyapunov estimate accumulates.
    pub lyapunov: Option<(f64, f64)>,
}

impl<D: Declaration> Clone for Discrete<D> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Declaration> Copy for Discrete<D> {}

impl<D: Declaration> PartialEq for Discrete<D> {
    fn eq(&self, other: &Self) -> bool {
        self.mode == other.mode
            && self.tangent_exponent == other.tangent_exponent
            && self.lyapunov == other.lyapunov
    }
}

impl<D: Declaration> std::fmt::Debug for Discrete<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.mode)?;
        if D::Tangents::COUNT > 0 {
            write!(f, " (tangent scale 2^{})", self.tangent_exponent)?;
        }
        Ok(())
    }
}

/// The Model Exchange state: what the importer integrates, and the discrete state.
pub struct Exchange<D: Declaration> {
    pub time: f64,
    pub x: Vec<f64>,
    pub discrete: Discrete<D>,
    /// The time-dependent terms (built once: omega and phi are fixed).
    basis: D::Time,
}

impl<D: Declaration> Clone for Exchange<D> {
    fn clone(&self) -> Self {
        Exchange {
            time: self.time,
            x: self.x.clone(),
            discrete: self.discrete,
            basis: self.basis.clone(),
        }
    }
}

impl<D: Declaration> PartialEq for Exchange<D> {
    fn eq(&self, other: &Self) -> bool {
        self.time.to_bits() == other.time.to_bits()
            && self.x == other.x
            && self.discrete == other.discrete
    }
}

impl<D: Declaration> std::fmt::Debug for Exchange<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Exchange")
            .field("time", &self.time)
            .field("x", &self.x)
            .field("discrete", &self.discrete)
            .finish()
    }
}

/// The parts of the state vector.
struct Parts<D: Declaration> {
    y: D::State,
    tangents: D::Tangents,
    tally: D::Tally,
}

fn parts<D: Declaration>(x: &[f64]) -> Parts<D> {
    let n = D::State::LEN;
    let mut tangents = D::Tangents::filled(D::State::zero());
    for (k, t) in tangents.vectors_mut().iter_mut().enumerate() {
        *t = D::State::from_slice(&x[n * (k + 1)..n * (k + 2)]);
    }
    let tally_start = n * (1 + D::Tangents::COUNT);
    Parts {
        y: D::State::from_slice(&x[..n]),
        tangents,
        tally: D::Tally::from_slice(&x[tally_start..]),
    }
}

impl<D: Declaration> Exchange<D> {
    /// The states and the discrete state at the start, from the start values.
    pub fn initial(values: &[f64], t_start: f64) -> Exchange<D> {
        let p = D::params(values);
        let (_, steps) = D::grid(values);
        let basis = D::time_basis(values, steps, t_start);
        let y = D::initial(values);
        let mut x = Vec::with_capacity(exchange_states::<D>());
        x.extend_from_slice(y.as_slice());
        let unit = (1.0 / D::State::LEN as f64).sqrt();
        x.extend(std::iter::repeat_n(
            unit,
            D::State::LEN * D::Tangents::COUNT,
        ));
        x.extend(std::iter::repeat_n(0.0, D::Tally::LEN));
        let mode = D::initial_mode(&p, D::stage(&p, basis.at(t_start)), &y);
        let mut exchange = Exchange {
            time: t_start,
            x,
            discrete: Discrete {
                mode,
                tangent_exponent: 0,
                lyapunov: None,
            },
            basis,
        };
        exchange.maybe_start_lyapunov(values);
        exchange
    }

    /// An exchange state with these parts (a deserialized FMU state).
    pub fn from_parts(
        values: &[f64],
        t_start: f64,
        time: f64,
        x: Vec<f64>,
        discrete: Discrete<D>,
    ) -> Exchange<D> {
        let (_, steps) = D::grid(values);
        Exchange {
            time,
            x,
            discrete,
            basis: D::time_basis(values, steps, t_start),
        }
    }

    fn stage(&self, p: &D::Params) -> D::Stage {
        D::stage(p, self.basis.at(self.time))
    }

    pub fn derivatives(&self, values: &[f64], dx: &mut [f64]) {
        let p = D::params(values);
        let stage = self.stage(&p);
        let parts = parts::<D>(&self.x);
        let mode = self.discrete.mode;
        let n = D::State::LEN;
        let field = D::field(&p, mode);
        dx[..n].copy_from_slice(D::flow(&field, stage, &parts.y).as_slice());
        for (k, t) in parts.tangents.vectors().iter().enumerate() {
            let dt = D::jacobian_times(&field, stage, &parts.y, t);
            dx[n * (k + 1)..n * (k + 2)].copy_from_slice(dt.as_slice());
        }
        let tally_start = n * (1 + D::Tangents::COUNT);
        dx[tally_start..].copy_from_slice(D::tally_rate(&p, stage, &parts.y).as_slice());
    }

    pub fn event_indicators(&self, values: &[f64], z: &mut [f64]) {
        let p = D::params(values);
        let y = D::State::from_slice(&self.x[..D::State::LEN]);
        z.copy_from_slice(D::guards(&p, &y).as_slice());
    }

    /// An event (state, time or step event, or the initial one): the mode the state moves
    /// into, a renormalised tangent vector, the Lyapunov start. One pass: the mode is settled
    /// completely, so no further iteration is ever needed.
    pub fn event_update(&mut self, values: &[f64], t_start: f64) -> EventUpdate {
        let p = D::params(values);
        let stage = self.stage(&p);
        let n = D::State::LEN;
        let y = D::State::from_slice(&self.x[..n]);
        let jump = settle::<D>(&p, stage, &y, self.discrete.mode);
        let mut update = EventUpdate::default();
        if jump.mode != self.discrete.mode {
            self.discrete.mode = jump.mode;
            update.states_changed = true;
        }
        if let Some(reset) = jump.reset {
            self.x[..n].copy_from_slice(reset.as_slice());
            update.states_changed = true;
        }
        if D::Tangents::COUNT > 0 && self.tangent_out_of_range() {
            let exponent = renormalise(&mut self.x[n..2 * n]);
            self.discrete.tangent_exponent += exponent as i64;
            update.states_changed = true;
        }
        self.maybe_start_lyapunov(values);
        let lyapunov_event = match (self.discrete.lyapunov, D::SERVICES.lyapunov_start) {
            (None, Some(row)) => Some(values[row]),
            _ => None,
        };
        let model_event = D::time_event(&p, t_start, self.time);
        update.next_time_event = match (lyapunov_event, model_event) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        update
    }

    /// After an accepted integrator step: is an event needed now (a crossing the importer
    /// missed, or a tangent vector to renormalise)?
    pub fn step_completed(&self, values: &[f64]) -> bool {
        let p = D::params(values);
        let y = D::State::from_slice(&self.x[..D::State::LEN]);
        let missed = missed::<D>(&p, self.discrete.mode, self.stage(&p), &y);
        missed || (D::Tangents::COUNT > 0 && self.tangent_out_of_range())
    }

    /// The value of a row (the states themselves, derivatives, indicators and outputs).
    pub fn output(&self, values: &[f64], t_start: f64, roles: &[Role], row: usize) -> f64 {
        let p = D::params(values);
        let parts = parts::<D>(&self.x);
        let here = Now::<D> {
            t: self.time,
            t_start,
            stage: self.stage(&p),
            y: &parts.y,
            mode: self.discrete.mode,
            tally: &parts.tally,
        };
        match roles[row] {
            Role::Lyapunov => match (self.discrete.lyapunov, parts.tangents.vectors().first()) {
                (Some((t0, log_norm0)), Some(v)) if self.time > t0 => {
                    (log_norm(v, self.discrete.tangent_exponent) - log_norm0) / (self.time - t0)
                }
                _ => 0.0,
            },
            // No Co-Simulation step: the transition matrix of none, the identity.
            Role::Transition(i) => Transition::identity(D::State::LEN).entry(i),
            role => value(&p, &here, &parts.tangents, role, values, row),
        }
    }

    fn tangent_out_of_range(&self) -> bool {
        let n = D::State::LEN;
        let norm = tangent_norm(&self.x[n..2 * n]);
        let limit = 2f64.powi(RENORMALISE_LIMIT);
        !(1.0 / limit..=limit).contains(&norm)
    }

    /// Start the Lyapunov estimate if lyapunovStart has come (within rounding of the time event).
    fn maybe_start_lyapunov(&mut self, values: &[f64]) {
        let (Some(row), None) = (D::SERVICES.lyapunov_start, self.discrete.lyapunov) else {
            return;
        };
        let start = values[row];
        if self.time >= start - 1e-12 * start.abs().max(1.0) {
            let n = D::State::LEN;
            let v = D::State::from_slice(&self.x[n..2 * n]);
            self.discrete.lyapunov =
                Some((self.time, log_norm(&v, self.discrete.tangent_exponent)));
        }
    }

    // ---- states an importer sets, and the codec ---------------------------------------------

    /// Conditions on a state vector an importer sets (finite values within the declared limits
    /// are checked by the instance): the model's own, and a tangent vector that has a direction
    /// and a norm f64 can hold.
    pub fn check_states(values: &[f64], x: &[f64]) -> Result<(), String> {
        let n = D::State::LEN;
        D::check_state(values, &D::State::from_slice(&x[..n]))?;
        if D::Tangents::COUNT == 0 {
            return Ok(());
        }
        let tangent = &x[n..2 * n];
        let norm = tangent_norm(tangent);
        if norm == 0.0 {
            return Err(
                "the tangent vector is zero and has no direction: the Lyapunov estimate \
                        needs a nonzero one"
                    .into(),
            );
        }
        if !norm.is_finite() {
            return Err(format!(
                "the norm of the tangent vector {tangent:?} overflows"
            ));
        }
        Ok(())
    }

    pub fn write_discrete(d: &Discrete<D>, out: &mut Writer) {
        let code = D::MODES
            .iter()
            .position(|m| *m == d.mode)
            .expect("a mode of the declaration");
        out.u8(code as u8);
        if D::Tangents::COUNT > 0 {
            out.i64(d.tangent_exponent);
            out.flag(d.lyapunov.is_some());
            let (time, log_norm) = d.lyapunov.unwrap_or((0.0, 0.0));
            out.f64(time);
            out.f64(log_norm);
        }
    }

    pub fn read_discrete(r: &mut Reader) -> Result<Discrete<D>, String> {
        let code = r.u8()?;
        let mode = *D::MODES
            .get(code as usize)
            .ok_or_else(|| format!("the serialized state has mode code {code}"))?;
        if D::Tangents::COUNT == 0 {
            return Ok(Discrete {
                mode,
                tangent_exponent: 0,
                lyapunov: None,
            });
        }
        let tangent_exponent = r.i64()?;
        if tangent_exponent.unsigned_abs() > MAX_TANGENT_EXPONENT {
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
        if log_norm.abs() > MAX_TANGENT_EXPONENT as f64 {
            return Err(format!(
                "the serialized state's Lyapunov reference {log_norm} is beyond reach"
            ));
        }
        Ok(Discrete {
            mode,
            tangent_exponent,
            lyapunov: started.then_some((time, log_norm)),
        })
    }
}

fn tangent_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |n, &c| n.hypot(c))
}

/// Divide a nonzero, finite vector by 2^e exactly, e the binary exponent of its norm, so that
/// its norm is in [1, 2); returns e. The factor 2^-e is applied in two halves: for a subnormal
/// vector (e down to -1074) 2^-e alone would overflow.
fn renormalise(v: &mut [f64]) -> i32 {
    let norm = tangent_norm(v);
    debug_assert!(
        norm > 0.0 && norm.is_finite(),
        "checked when the states were set"
    );
    let exponent = binary_exponent(norm);
    let first = -exponent / 2;
    for factor in [2f64.powi(first), 2f64.powi(-exponent - first)] {
        for c in v.iter_mut() {
            *c *= factor;
        }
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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn renormalising_a_subnormal_vector_is_exact() {
        let mut v = [3e-320, 0.0];
        let e = renormalise(&mut v);
        assert!((1.0..2.0).contains(&tangent_norm(&v)), "{v:?}");
        assert_eq!(v[0] * 2f64.powi(e / 2) * 2f64.powi(e - e / 2), 3e-320);
    }
}
