//! `Core`: what the FMI version layers need of an instance, whatever computes it. `Instance<D>`
//! (one declaration) implements it; a core that is not one declaration (K lanes of a model in
//! lockstep, every variable an array) can implement it as well and be served by the same
//! version layers.
//!
//! A core checks everything that does not depend on the FMI version and keeps a refused call
//! from changing anything; the version layer decides which call is allowed when and which
//! variables its state lets the caller set.

use crate::core::error::Result;
use crate::core::log::Log;
use crate::core::model::{EventUpdate, Interface, ModelInfo, Reached};
use crate::core::variables::{VarType, Variable};

/// The caller's rule of which variables its state lets it set.
pub type Settable<'a> = &'a dyn Fn(&Variable) -> Result<()>;

/// The version layer's check of a deserialized state's call-state code against the interface
/// running in it; the error says why the state is refused.
pub type CallStateCheck<'a> = &'a dyn Fn(u8, Option<Interface>) -> std::result::Result<(), String>;

pub trait Core: Send {
    /// The model served: its variables table, units, event indicators and capabilities.
    fn info(&self) -> ModelInfo;
    fn log(&self) -> &Log;
    fn log_mut(&mut self) -> &mut Log;

    // ---- values ----------------------------------------------------------------------------

    /// The table row of a value reference of this type.
    fn row(&self, value_reference: u32, var_type: VarType) -> Result<usize>;
    /// The number of values at table row `row`: 1 for a scalar, the product of its dimensions
    /// (the current values of structural parameters) for an array.
    fn length(&self, row: usize) -> usize;
    /// Append the current values at table row `row` (an array's elements in row-major order).
    fn values(&mut self, row: usize, out: &mut Vec<f64>) -> Result<()>;
    /// Set several variables at once: `values` holds `length(row)` values for each of `rows` in
    /// turn. `settable` says whether the caller's state allows setting a variable. Everything is
    /// checked before anything changes.
    fn set(&mut self, rows: &[usize], values: &[f64], settable: Settable) -> Result<()>;

    // ---- the run ---------------------------------------------------------------------------

    /// startTime and stopTime (fmi2SetupExperiment, fmi3EnterInitializationMode).
    fn set_times(&mut self, start_time: f64, stop_time: Option<f64>) -> Result<()>;
    /// The end of initialization: check the values and start the interface.
    fn start(&mut self, interface: Interface) -> Result<()>;
    /// Back to the start values and times, nothing running; logging and saved FMU states stay.
    fn reset(&mut self);
    /// The time of the running interface (the start time before it runs).
    fn time(&self) -> f64;
    /// One Co-Simulation step from `communication_point` (the instance time) of `step_size`;
    /// with `stop_at_event` it ends at the first event inside.
    fn do_step(
        &mut self,
        communication_point: f64,
        step_size: f64,
        stop_at_event: bool,
    ) -> Result<Reached>;

    // ---- Model Exchange --------------------------------------------------------------------

    /// Would `set_time(time)` accept this time?
    fn check_time(&self, time: f64) -> Result<()>;
    fn set_time(&mut self, time: f64) -> Result<()>;
    fn state_count(&self) -> usize;
    fn event_indicator_count(&self) -> usize;
    /// The continuous states (in initialization: those of the start values).
    fn continuous_states(&self) -> Vec<f64>;
    fn nominals(&self) -> Vec<f64>;
    /// The index among the continuous states of the state at table row `row`, if it is one.
    fn state_index(&self, row: usize) -> Option<usize>;
    /// Would `set_continuous_states(x)` accept these states?
    fn check_continuous_states(&self, x: &[f64]) -> Result<()>;
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<()>;
    /// An error (and nothing to write) if one is not finite.
    fn derivatives(&self, dx: &mut [f64]) -> Result<()>;
    fn event_indicators(&self, z: &mut [f64]) -> Result<()>;
    /// The event update: one pass, never an iteration.
    fn event_update(&mut self) -> Result<EventUpdate>;
    /// After an accepted integrator step: whether the model needs an event now.
    fn step_completed(&mut self) -> bool;

    // ---- FMU states ------------------------------------------------------------------------

    /// Save the current state with the version layer's call-state code under a new handle
    /// (`existing` 0) or over `existing`, one of this instance's handles. Handles are never
    /// reused.
    fn save_state(&mut self, call_state: u8, existing: u64) -> Result<u64>;
    /// The call-state code of a saved state.
    fn saved_call_state(&self, handle: u64) -> Result<u8>;
    /// Restore a saved state; returns its call-state code.
    fn restore_state(&mut self, handle: u64) -> Result<u8>;
    /// Free a saved state; an error if the handle is not one of this instance's.
    fn free_state(&mut self, handle: u64) -> Result<()>;
    /// A saved state as bytes, sealed with `token` (the model's id for this FMI version).
    fn serialize_state(&self, handle: u64, token: &str) -> Result<Vec<u8>>;
    /// Read a serialized state into a saved one (returned as its handle); `call_state_ok` checks
    /// the version layer's code against the interface running in it.
    fn deserialize_state(
        &mut self,
        blob: &[u8],
        token: &str,
        existing: u64,
        call_state_ok: CallStateCheck,
    ) -> Result<u64>;
}
