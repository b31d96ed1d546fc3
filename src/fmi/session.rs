//! An instance as both version layers keep it: its core, the interface it was instantiated for,
//! its call state and the model's token; and the functions whose rules do not depend on the
//! version. The version layer checks the call against its table first (`require`), then calls
//! these.

use super::calls::{self, CallState, Rule, Runs};
use crate::core::error::{Error, Result, Status};
use crate::core::log;
use crate::core::model::{EventUpdate, Interface};
use crate::instance::Core;

/// The vectors of Model Exchange that an importer reads whole.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExchangeVector {
    Derivatives,
    EventIndicators,
    ContinuousStates,
    Nominals,
}

/// How a version names the announced counts of Model Exchange vectors.
pub struct CountNames {
    pub states: &'static str,
    pub event_indicators: &'static str,
}

pub struct Session<S> {
    pub core: Box<dyn Core>,
    pub interface: Interface,
    pub state: S,
    /// The model's id in serialized FMU states: the FMI 2.0 GUID or the FMI 3.0 instantiation
    /// token (so a blob of one version is refused by the other).
    token: &'static str,
}

/// A count of values an importer announces (Model Exchange vectors) against the model's.
fn check_count(what: &str, count: usize, expected: usize) -> Result<()> {
    if count == expected {
        Ok(())
    } else {
        Err(Error::Argument(format!(
            "{what}: {count} values announced, this model has {expected}"
        )))
    }
}

impl<S: CallState> Session<S> {
    pub fn new(core: Box<dyn Core>, interface: Interface, token: &'static str) -> Session<S> {
        Session {
            core,
            interface,
            state: S::ALL[0],
            token,
        }
    }

    /// Is the call allowed in the current state (the version's table row `rule`)?
    pub fn require(&self, rule: Rule<S>) -> Result<()> {
        calls::check(rule, self.interface, self.state)
    }

    // ---- life cycle ----------------------------------------------------------------------------

    /// The experiment's times. A tolerance, when given, must be positive; it changes nothing
    /// (the sub-step is a parameter).
    pub fn set_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<()> {
        if let Some(t) = tolerance.filter(|t| t.is_nan() || *t <= 0.0) {
            return Err(Error::Argument(format!(
                "tolerance must be positive, got {t}"
            )));
        }
        self.core.set_times(start, stop)
    }

    pub fn reset(&mut self) {
        self.core.reset();
        self.state = S::ALL[0];
    }

    // ---- values --------------------------------------------------------------------------------

    /// The values of these rows in turn (arrays flattened).
    pub fn read(&mut self, rows: &[usize]) -> Result<Vec<f64>> {
        let mut out = Vec::with_capacity(rows.len());
        for &row in rows {
            self.core.values(row, &mut out)?;
        }
        Ok(out)
    }

    /// The values a caller sets for these rows (`length(row)` each, in turn), converted; a value
    /// that cannot be converted is refused with its variable's name.
    pub fn converted(
        &self,
        rows: &[usize],
        values: impl IntoIterator<Item = Result<f64>>,
    ) -> Result<Vec<f64>> {
        let table = self.core.info().variables;
        let owners = rows
            .iter()
            .flat_map(|&row| std::iter::repeat_n(row, self.core.length(row)));
        owners
            .zip(values)
            .map(|(row, value)| value.map_err(|e| Error::Value(format!("{} {e}", table[row].name))))
            .collect()
    }

    // ---- Model Exchange ------------------------------------------------------------------------

    pub fn exchange_vector(
        &mut self,
        which: ExchangeVector,
        count: usize,
        names: CountNames,
    ) -> Result<Vec<f64>> {
        if which == ExchangeVector::EventIndicators {
            check_count(
                names.event_indicators,
                count,
                self.core.event_indicator_count(),
            )?;
        } else {
            check_count(names.states, count, self.core.state_count())?;
        }
        let mut out = vec![0.0; count];
        match which {
            ExchangeVector::Derivatives => self.core.derivatives(&mut out)?,
            ExchangeVector::EventIndicators => self.core.event_indicators(&mut out)?,
            ExchangeVector::ContinuousStates => out = self.core.continuous_states(),
            ExchangeVector::Nominals => out = self.core.nominals(),
        }
        Ok(out)
    }

    pub fn set_continuous_states(&mut self, x: &[f64], count_name: &str) -> Result<()> {
        check_count(count_name, x.len(), self.core.state_count())?;
        self.core.set_continuous_states(x)
    }

    /// After an accepted integrator step: does the model need an event now (logged)?
    pub fn completed_integrator_step(&mut self) -> bool {
        let enter = self.core.step_completed();
        if enter && self.core.log().enabled(log::EVENTS) {
            let t = self.core.time();
            self.core.log().log(
                Status::Ok,
                log::EVENTS,
                &format!("step event at t = {t}: the branch or the tangent scale needs an update"),
            );
        }
        enter
    }

    pub fn event_update(&mut self) -> Result<EventUpdate> {
        self.core.event_update()
    }

    // ---- FMU states ----------------------------------------------------------------------------

    pub fn save_state(&mut self, existing: u64) -> Result<u64> {
        self.core.save_state(self.state.code(), existing)
    }

    /// Restore a saved state, call state included.
    pub fn restore_state(&mut self, handle: u64) -> Result<()> {
        let code = self.core.saved_call_state(handle)?;
        let state = S::from_code(code).expect("saved by this layer");
        self.core.restore_state(handle)?;
        self.state = state;
        Ok(())
    }

    pub fn free_state(&mut self, handle: u64) -> Result<()> {
        self.core.free_state(handle)
    }

    pub fn serialize_state(&self, handle: u64) -> Result<Vec<u8>> {
        self.core.serialize_state(handle, self.token)
    }

    /// A serialized state is refused unless its call state fits what runs in it, `also` accepts
    /// the call state (the version's own conditions) and it runs this instance's interface.
    pub fn deserialize_state(
        &mut self,
        blob: &[u8],
        existing: u64,
        also: impl Fn(S) -> std::result::Result<(), String>,
    ) -> Result<u64> {
        let interface = self.interface;
        let call_state_ok = |code: u8, running: Option<Interface>| {
            let state = S::from_code(code)
                .filter(|s| *s != S::FATAL)
                .ok_or_else(|| format!("the serialized state has state code {code}"))?;
            let fits = match state.runs() {
                Runs::Nothing => running.is_none(),
                Runs::Either => running.is_some(),
                Runs::ModelExchange => running == Some(Interface::ModelExchange),
                Runs::CoSimulation => running == Some(Interface::CoSimulation),
            };
            if !fits {
                return Err(format!(
                    "the serialized state is in {} but has {} running",
                    state.name(),
                    match running {
                        None => "no interface",
                        Some(Interface::CoSimulation) => "a Co-Simulation simulator",
                        Some(Interface::ModelExchange) => "Model Exchange states",
                    }
                ));
            }
            also(state)?;
            if running.is_some_and(|r| r != interface) {
                return Err(
                    "the serialized state is of the other interface (Model Exchange vs \
                            Co-Simulation) than this instance"
                        .into(),
                );
            }
            Ok(())
        };
        self.core
            .deserialize_state(blob, self.token, existing, &call_state_ok)
    }
}
