//! What a model core provides, independent of any FMI version: its static description, checks of
//! its values, a Co-Simulation simulator (`CoSimulation`) and its Model Exchange equations
//! (`ModelExchange`). Values are kept by the instance as one f64 per table row (Integers and
//! Booleans exactly); the model reads them by row.

use crate::core::blob::{Reader, Writer};
use crate::core::units::Unit;
use crate::core::variables::Variable;
use std::fmt::Debug;

/// The static description of a model: everything the model-description generators need.
#[derive(Clone, Copy, Debug)]
pub struct ModelInfo {
    /// modelIdentifier and file name of the FMU.
    pub identifier: &'static str,
    pub description: &'static str,
    pub variables: &'static [Variable],
    pub units: &'static [Unit],
    /// DefaultExperiment: stop time and communication step size.
    pub default_stop_time: f64,
    pub default_step_size: f64,
    /// Model and solver notes for documentation/index.html (HTML fragment).
    pub documentation: &'static str,
    /// Model Exchange: the value references of the event-indicator variables, in the order of
    /// `ModelExchange::event_indicators` (FMI 3.0 lists them; FMI 2.0 counts them).
    pub event_indicators: &'static [u32],
    pub capabilities: Capabilities,
}

/// What the model supports beyond the basics every model has (both interfaces, FMU states and
/// their serialization, variable communication steps).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capabilities {
    /// Model Exchange: fmi2CompletedIntegratorStep / fmi3CompletedIntegratorStep may ask for an
    /// event (needsCompletedIntegratorStep).
    pub needs_completed_integrator_step: bool,
    /// Co-Simulation: events inside a step that a master can stop at (FMI 3.0 event mode and
    /// early return).
    pub step_events: bool,
}

/// Which interface an instance serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    ModelExchange,
    CoSimulation,
}

pub trait Model: 'static {
    const INFO: ModelInfo;

    /// Checks across variables, beyond each variable's own limits: at the end of initialization
    /// and whenever tunable values change. For Co-Simulation this includes the stability of the
    /// fixed-step scheme.
    fn check(_values: &[f64], _interface: Interface) -> Result<(), String> {
        Ok(())
    }
}

/// How far a Co-Simulation advance went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reached {
    /// The requested time.
    Target,
    /// An event (a contact change) strictly inside the requested interval, located to the
    /// crossing search's precision; the simulator stopped there.
    Event,
}

/// The model's own fixed-step simulator, for Co-Simulation.
pub trait CoSimulation: Model {
    /// The running simulator: built at the end of initialization.
    type Sim: Send;
    /// Everything of `Sim` that changes while stepping (saved in FMU states).
    type SimState: Copy + PartialEq + Debug + Send;

    fn start(values: &[f64], start_time: f64) -> Self::Sim;
    /// Tunable parameters or inputs changed between steps.
    fn update(sim: &mut Self::Sim, values: &[f64]);
    /// An output or local at table row `row`. Reads parameters and inputs from `values`, not
    /// from the simulator's copy: candidate values are checked before they are committed.
    fn output(sim: &Self::Sim, values: &[f64], row: usize) -> f64;
    /// An array output (FMI 3.0) at table row `row` into `out`, whose length is the array's.
    fn output_array(_sim: &Self::Sim, _values: &[f64], row: usize, _out: &mut [f64]) {
        unreachable!("row {row} is not an array of this model")
    }
    fn time(sim: &Self::Sim) -> f64;
    /// The sub-step length (for time tolerances) and the sub-steps needed to reach time `t`
    /// (to refuse calls that would take too long).
    fn sub_step(sim: &Self::Sim) -> f64;
    fn sub_steps_to(sim: &Self::Sim, t: f64) -> u64;
    /// Integrate to `t`; with `stop_at_event`, stop at the first event strictly after the
    /// current time instead.
    fn advance(sim: &mut Self::Sim, t: f64, stop_at_event: bool) -> Reached;
    /// Every integrated quantity finite (outputs are checked separately)?
    fn is_finite(sim: &Self::Sim) -> bool;
    fn state(sim: &Self::Sim) -> Self::SimState;
    /// A simulator at `state`, reusing `existing` when it was built for the same fixed values.
    fn restore(
        existing: Option<Self::Sim>,
        values: &[f64],
        start_time: f64,
        state: Self::SimState,
    ) -> Self::Sim;
    fn write_state(state: &Self::SimState, out: &mut Writer);
    /// Read and check a state written by `write_state` (values are already checked).
    fn read_state(
        input: &mut Reader,
        values: &[f64],
        start_time: f64,
    ) -> Result<Self::SimState, String>;
    /// Rows computed only when read (costly, e.g. the state-transition matrix of the last step).
    const ON_DEMAND: &'static [usize] = &[];
    /// A row of `ON_DEMAND`; Err explains why it is not available.
    fn on_demand(_sim: &mut Self::Sim, _values: &[f64], row: usize) -> Result<f64, String> {
        Err(format!("row {row} is not computed on demand"))
    }
}

/// What an event update did (Model Exchange).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventUpdate {
    /// The continuous states were changed (valuesOfContinuousStatesChanged).
    pub states_changed: bool,
    /// The next time event, if any (nextEventTime).
    pub next_time_event: Option<f64>,
}

/// The model's equations, for importers that integrate them (Model Exchange). The continuous
/// states are the variables that the table's derivative rows point to, in the order of those rows.
pub trait ModelExchange: Model {
    /// The discrete state between events (e.g. which branch of the clearance function applies).
    type Discrete: Copy + PartialEq + Debug + Send;

    /// The continuous states and the discrete state at the start, from the start values.
    fn initial(values: &[f64], start_time: f64, x: &mut [f64]) -> Self::Discrete;
    fn derivatives(values: &[f64], t: f64, x: &[f64], d: &Self::Discrete, dx: &mut [f64]);
    /// Model-specific conditions on continuous states that an importer sets (finite values
    /// within the declared limits are checked by the instance): `Err` says what is wrong.
    fn check_states(_values: &[f64], _x: &[f64]) -> Result<(), String> {
        Ok(())
    }
    /// Continuous residuals whose sign changes mark the events.
    fn event_indicators(values: &[f64], t: f64, x: &[f64], d: &Self::Discrete, z: &mut [f64]);
    /// At an event (state, time or step event, or the initial one): the new discrete state and
    /// possibly new continuous states. Called once per event; never asks for another iteration.
    fn event_update(values: &[f64], t: f64, x: &mut [f64], d: &mut Self::Discrete) -> EventUpdate;
    /// After an accepted integrator step: whether an event is needed now.
    fn step_completed(_values: &[f64], _t: f64, _x: &[f64], _d: &Self::Discrete) -> bool {
        false
    }
    /// An output or local at table row `row`, including the states themselves (and the rows
    /// that Co-Simulation computes on demand).
    fn output(values: &[f64], t: f64, x: &[f64], d: &Self::Discrete, row: usize) -> f64;
    /// An array output (FMI 3.0) at row `row`: the Co-Simulation records have no Model Exchange
    /// counterpart, so zeros unless a model says otherwise.
    fn output_array(_values: &[f64], _row: usize, out: &mut [f64]) {
        out.fill(0.0);
    }
    fn write_discrete(d: &Self::Discrete, out: &mut Writer);
    fn read_discrete(input: &mut Reader, values: &[f64]) -> Result<Self::Discrete, String>;
}
