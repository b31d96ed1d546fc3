//! One FMU instance of any model, independent of the FMI version: the variable values, the start
//! and stop time, the running interface (the model's Co-Simulation simulator, or the Model
//! Exchange state the importer integrates), saved FMU states and logging. The FMI-version layers
//! (`fmi2`, `fmi3`) own the state machine and decide which call is allowed when; everything here
//! checks values, keeps a refused call from changing anything, and keeps every accepted call
//! bounded in time with finite results.

pub mod snapshot;

use crate::core::error::{Error, Result, Status};
use crate::core::log::{self, Log};
use crate::core::model::{CoSimulation, EventUpdate, Interface, ModelExchange, Reached};
use crate::core::variables::{self, Causality, Index, Initial, VarType, Variable};
use crate::numerics::grid::{resolves, time_tolerance};
use snapshot::{Saved, Snapshot};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};

/// Every model this layer serves implements both interfaces.
pub trait Served: CoSimulation + ModelExchange {}
impl<M: CoSimulation + ModelExchange> Served for M {}

/// A count of values an importer announces (Model Exchange vectors) against the model's.
pub fn check_count(what: &str, count: usize, expected: usize) -> Result<()> {
    if count == expected {
        Ok(())
    } else {
        Err(Error::Argument(format!(
            "{what}: {count} values announced, this model has {expected}"
        )))
    }
}

/// A tolerance an importer announces must be positive when given; it changes nothing (the
/// sub-step is fixed by a parameter).
pub fn check_tolerance(tolerance: Option<f64>) -> Result<()> {
    match tolerance {
        Some(t) if t.is_nan() || t <= 0.0 => Err(Error::Argument(format!(
            "tolerance must be positive, got {t}"
        ))),
        _ => Ok(()),
    }
}

/// A single Co-Simulation step may integrate at most this many sub-steps: about a second of work
/// for GearPair (~25 ns per sub-step) and a few for GearPairTorsional; longer steps are refused
/// with the longest step that is allowed.
pub const MAX_SUB_STEPS_PER_CALL: u64 = 50_000_000;

/// FMU-state handles: never reused, across all instances, so a freed or foreign handle is
/// always recognised.
static NEXT_STATE_HANDLE: AtomicU64 = AtomicU64::new(1);

/// The Model Exchange state: what the importer integrates, and the discrete state between events.
#[derive(Clone, Debug, PartialEq)]
pub struct Exchange<D> {
    pub time: f64,
    pub x: Vec<f64>,
    pub discrete: D,
}

/// The interface running after initialization.
pub enum Runtime<M: Served> {
    /// Before the end of initialization (or after a reset).
    Idle,
    CoSimulation(M::Sim),
    ModelExchange(Exchange<M::Discrete>),
}

pub struct Instance<M: Served> {
    pub name: String,
    pub log: Log,
    index: Index,
    /// One value per table row: parameters, inputs and the start values of states.
    values: Vec<f64>,
    start_time: f64,
    stop_time: Option<f64>,
    runtime: Runtime<M>,
    saved: HashMap<u64, Snapshot<M>>,
}

fn start_values(table: &[Variable]) -> Vec<f64> {
    table.iter().map(Variable::start_value).collect()
}

fn table<M: Served>() -> &'static [Variable] {
    M::INFO.variables
}

/// The rows whose values a step must leave finite: every output and local except those
/// computed on demand (which stay finite by construction).
fn checked_rows<M: Served>() -> impl Iterator<Item = usize> {
    table::<M>().iter().enumerate().filter_map(|(row, v)| {
        let calculated = matches!(v.causality, Causality::Output | Causality::Local);
        let scalar = v.dimension.is_none();
        (calculated && scalar && !M::ON_DEMAND.contains(&row)).then_some(row)
    })
}

/// Every stored value against the table's limits, then the model's own checks for the
/// interface that runs (none before initialization ends: they are made when it ends).
fn validate<M: Served>(values: &[f64], interface: Option<Interface>) -> Result<()> {
    for (v, &value) in table::<M>().iter().zip(values) {
        if v.is_stored() {
            v.check_value(value)?;
        }
    }
    match interface {
        Some(interface) => M::check(values, interface).map_err(Error::Model),
        None => Ok(()),
    }
}

/// Continuous states an importer sets (or a serialized state holds): finite, within the limits
/// declared for their variables, and what the model itself requires.
fn check_states<M: Served>(values: &[f64], x: &[f64]) -> std::result::Result<(), String> {
    for (i, (&value, (state_row, _))) in x.iter().zip(variables::states(table::<M>())).enumerate() {
        let var = &table::<M>()[state_row];
        if !value.is_finite() {
            return Err(format!(
                "state {i} ({}) must be finite, got {value}",
                var.name
            ));
        }
        var.check_value(value)
            .map_err(|e| format!("state {i}: {e}"))?;
    }
    M::check_states(values, x)
}

/// Model Exchange times: not before the run's startTime (give or take rounding), where the
/// model has no solution. Times past a defined stopTime are accepted: integrators such as fmpy's
/// CVode evaluate the right-hand side beyond the end of the run and interpolate back. Deserialized
/// states are held to the same rule, so any state an instance reaches it can also restore.
fn check_run_time(time: f64, start: f64) -> std::result::Result<(), String> {
    if !time.is_finite() {
        return Err(format!("time must be finite, got {time}"));
    }
    if time < start - time_tolerance(start, f64::INFINITY) {
        return Err(format!("time {time} is before the start time {start}"));
    }
    Ok(())
}

impl<M: Served> Runtime<M> {
    fn interface(&self) -> Option<Interface> {
        match self {
            Runtime::Idle => None,
            Runtime::CoSimulation(_) => Some(Interface::CoSimulation),
            Runtime::ModelExchange(_) => Some(Interface::ModelExchange),
        }
    }

    /// The value at an output or local row (not on demand).
    fn output(&self, values: &[f64], start_time: f64, row: usize) -> f64 {
        match self {
            Runtime::Idle => {
                let mut x = vec![0.0; variables::states(table::<M>()).len()];
                let discrete = M::initial(values, start_time, &mut x);
                <M as ModelExchange>::output(values, start_time, &x, &discrete, row)
            }
            Runtime::CoSimulation(sim) => <M as CoSimulation>::output(sim, values, row),
            Runtime::ModelExchange(me) => {
                <M as ModelExchange>::output(values, me.time, &me.x, &me.discrete, row)
            }
        }
    }

    /// The first output or local that would not be finite.
    fn non_finite_output(&self, values: &[f64], start_time: f64) -> Option<(&'static str, f64)> {
        checked_rows::<M>().find_map(|row| {
            let value = self.output(values, start_time, row);
            (!value.is_finite()).then(|| (table::<M>()[row].name, value))
        })
    }
}

impl<M: Served> Instance<M> {
    pub fn new(name: String, log: Log) -> Instance<M> {
        Instance {
            name,
            log,
            index: Index::new(table::<M>()),
            values: start_values(table::<M>()),
            start_time: 0.0,
            stop_time: None,
            runtime: Runtime::Idle,
            saved: HashMap::new(),
        }
    }

    pub fn values(&self) -> &[f64] {
        &self.values
    }

    pub fn runtime(&self) -> &Runtime<M> {
        &self.runtime
    }

    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    pub fn stop_time(&self) -> Option<f64> {
        self.stop_time
    }

    /// Log with the instance's settings.
    pub fn log(&self, status: Status, category: &str, message: &str) {
        self.log.log(status, category, message);
    }

    /// The table row of a value reference of this type.
    pub fn row(&self, value_reference: u32, var_type: VarType) -> Result<usize> {
        self.index.row(table::<M>(), value_reference, var_type)
    }

    /// The current value at table row `row`.
    pub fn value(&mut self, row: usize) -> Result<f64> {
        let v = &table::<M>()[row];
        let is_state_start = v.causality == Causality::Output && v.initial == Some(Initial::Exact);
        let calculated = matches!(v.causality, Causality::Output | Causality::Local);
        if !calculated || (is_state_start && matches!(self.runtime, Runtime::Idle)) {
            return Ok(self.values[row]);
        }
        if let (true, Runtime::CoSimulation(sim)) = (M::ON_DEMAND.contains(&row), &mut self.runtime)
        {
            return M::on_demand(sim, &self.values, row).map_err(Error::Value);
        }
        Ok(self.runtime.output(&self.values, self.start_time, row))
    }

    /// The length of the array at table row `row` (1 for a scalar).
    pub fn length(&self, row: usize) -> usize {
        match table::<M>()[row].dimension {
            Some(vr) => {
                let size = table::<M>()
                    .iter()
                    .position(|v| v.value_reference == vr)
                    .expect("a dimension names a structural parameter");
                self.values[size] as usize
            }
            None => 1,
        }
    }

    /// The values of the array output at table row `row` (FMI 3.0).
    pub fn array(&self, row: usize) -> Vec<f64> {
        let mut out = vec![0.0; self.length(row)];
        match &self.runtime {
            Runtime::CoSimulation(sim) => {
                <M as CoSimulation>::output_array(sim, &self.values, row, &mut out)
            }
            _ => <M as ModelExchange>::output_array(&self.values, row, &mut out),
        }
        out
    }

    /// Set several values at once. `settable` decides per variable whether the current state
    /// allows it. Everything is checked first (limits, the model's own checks while running, and
    /// that every output stays finite), so a refused call changes nothing.
    pub fn set(
        &mut self,
        changes: &[(usize, f64)],
        settable: impl Fn(&Variable) -> Result<()>,
    ) -> Result<()> {
        let mut next = self.values.clone();
        for &(row, value) in changes {
            let var = &table::<M>()[row];
            settable(var)?;
            var.check_value(value)?;
            next[row] = value;
        }
        let changed = next
            .iter()
            .zip(&self.values)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        if !changed {
            return Ok(());
        }
        if let Some(interface) = self.runtime.interface() {
            M::check(&next, interface).map_err(|e| Error::Value(format!("refused: {e}")))?;
        }
        // Values that pass their limits can still overflow together (e.g. damping times speed).
        if let Some((name, value)) = self.runtime.non_finite_output(&next, self.start_time) {
            return Err(Error::Value(format!(
                "refused: output {name} would be {value} with these values"
            )));
        }
        if let Runtime::CoSimulation(sim) = &mut self.runtime {
            M::update(sim, &next);
        }
        self.values = next;
        Ok(())
    }

    /// fmi2SetupExperiment / the times of fmi3EnterInitializationMode.
    pub fn set_times(&mut self, start_time: f64, stop_time: Option<f64>) -> Result<()> {
        if !start_time.is_finite() {
            return Err(Error::Argument(format!(
                "startTime must be finite, got {start_time}"
            )));
        }
        if let Some(stop) = stop_time {
            if stop.is_nan() || stop < start_time {
                return Err(Error::Argument(format!(
                    "stopTime {stop} must be a number not before startTime {start_time}"
                )));
            }
        }
        self.start_time = start_time;
        self.stop_time = stop_time.filter(|s| s.is_finite());
        Ok(())
    }

    /// End of initialization: check the values and start the interface.
    pub fn start(&mut self, interface: Interface) -> Result<()> {
        validate::<M>(&self.values, Some(interface))?;
        let runtime = match interface {
            Interface::CoSimulation => {
                let sim = M::start(&self.values, self.start_time);
                let h = M::sub_step(&sim);
                if !resolves(self.start_time, h) {
                    return Err(Error::Model(format!(
                        "start time {} cannot resolve the sub-step {h:e}: time would not advance \
                         (f64 has 16 significant digits); start nearer to 0",
                        self.start_time
                    )));
                }
                Runtime::CoSimulation(sim)
            }
            Interface::ModelExchange => {
                let mut x = vec![0.0; variables::states(table::<M>()).len()];
                let discrete = M::initial(&self.values, self.start_time, &mut x);
                Runtime::ModelExchange(Exchange {
                    time: self.start_time,
                    x,
                    discrete,
                })
            }
        };
        if let Some((name, value)) = runtime.non_finite_output(&self.values, self.start_time) {
            return Err(Error::Model(format!(
                "output {name} would be {value} with these values and start time"
            )));
        }
        self.runtime = runtime;
        Ok(())
    }

    /// Back to the just-instantiated values: start values, times, no interface running. Logging
    /// settings and saved FMU states survive (they belong to the master).
    pub fn reset(&mut self) {
        self.values = start_values(table::<M>());
        self.start_time = 0.0;
        self.stop_time = None;
        self.runtime = Runtime::Idle;
    }

    /// The time of the running interface (the start time before it runs).
    pub fn time(&self) -> f64 {
        match &self.runtime {
            Runtime::Idle => self.start_time,
            Runtime::CoSimulation(sim) => M::time(sim),
            Runtime::ModelExchange(me) => me.time,
        }
    }

    fn sim(&mut self) -> &mut M::Sim {
        match &mut self.runtime {
            Runtime::CoSimulation(sim) => sim,
            _ => unreachable!(
                "the version layer calls Co-Simulation functions only in Co-Simulation"
            ),
        }
    }

    fn exchange(&mut self) -> &mut Exchange<M::Discrete> {
        match &mut self.runtime {
            Runtime::ModelExchange(me) => me,
            _ => unreachable!(
                "the version layer calls Model Exchange functions only in Model Exchange"
            ),
        }
    }

    // ---- Co-Simulation -------------------------------------------------------------------------

    /// One communication step from `communication_point` (which must be the instance time) of
    /// `step_size`; with `stop_at_event`, the step ends early at the first event inside it.
    /// Refused, with nothing changed: a step size that is not positive and finite, a point that
    /// is not the instance time (tolerance: `time_tolerance`), an end after the stop time, more
    /// sub-steps than one call may integrate, or a result that is not finite (rolled back).
    pub fn do_step(
        &mut self,
        communication_point: f64,
        step_size: f64,
        stop_at_event: bool,
    ) -> Result<Reached> {
        let stop_time = self.stop_time;
        let sim = self.sim();
        let now = M::time(sim);
        let h = M::sub_step(sim);
        if !step_size.is_finite() || step_size <= 0.0 {
            return Err(Error::Argument(format!(
                "communicationStepSize must be positive and finite, got {step_size}"
            )));
        }
        let tolerance = time_tolerance(now, h);
        if !communication_point.is_finite() || (communication_point - now).abs() > tolerance {
            return Err(Error::Argument(format!(
                "currentCommunicationPoint {communication_point} does not match the instance time \
                 {now} (tolerance {tolerance:e})"
            )));
        }
        let target = communication_point + step_size;
        if !resolves(target, h) {
            return Err(Error::Argument(format!(
                "at t = {target} the time's resolution is coarser than the sub-step {h:e}: time \
                 would not advance correctly; restart nearer to time 0"
            )));
        }
        if let Some(stop) = stop_time {
            if target > stop + time_tolerance(stop, h) {
                return Err(Error::Argument(format!(
                    "the step would end at {target}, after stopTime {stop}"
                )));
            }
        }
        let sub_steps = M::sub_steps_to(sim, target);
        if sub_steps > MAX_SUB_STEPS_PER_CALL {
            return Err(Error::Argument(format!(
                "communicationStepSize {step_size} needs {sub_steps} sub-steps of {h:e}; one call \
                 integrates at most {MAX_SUB_STEPS_PER_CALL} (about a second): take steps of at \
                 most {:e}",
                MAX_SUB_STEPS_PER_CALL as f64 * h
            )));
        }
        if target <= now {
            // A step shorter than the time's rounding (within the tolerance of the communication
            // point): nothing to integrate, and the master's clock does not move either.
            return Ok(Reached::Target);
        }
        let before = M::state(sim);
        let reached = M::advance(sim, target, stop_at_event);
        let broken = if !M::is_finite(sim) {
            Some("the state became non-finite".to_string())
        } else {
            self.runtime
                .non_finite_output(&self.values, self.start_time)
                .map(|(name, value)| format!("output {name} became {value}"))
        };
        if let Some(why) = broken {
            let values = &self.values;
            let start_time = self.start_time;
            if let Runtime::CoSimulation(sim) = std::mem::replace(&mut self.runtime, Runtime::Idle)
            {
                self.runtime =
                    Runtime::CoSimulation(M::restore(Some(sim), values, start_time, before));
            }
            return Err(Error::Model(format!(
                "{why} between t = {now} and t = {target} (the sub-step or the values make the \
                 motion blow up); the step was undone and the instance keeps the state at t = {now}"
            )));
        }
        Ok(reached)
    }

    // ---- Model Exchange ------------------------------------------------------------------------

    /// Would `set_time(time)` accept this time?
    pub fn check_time(&self, time: f64) -> Result<()> {
        if !time.is_finite() {
            return Err(Error::Argument(format!("time must be finite, got {time}")));
        }
        check_run_time(time, self.start_time).map_err(Error::Value)
    }

    pub fn set_time(&mut self, time: f64) -> Result<()> {
        if !time.is_finite() {
            return Err(Error::Argument(format!("time must be finite, got {time}")));
        }
        check_run_time(time, self.start_time).map_err(Error::Value)?;
        self.exchange().time = time;
        Ok(())
    }

    pub fn state_count(&self) -> usize {
        variables::states(table::<M>()).len()
    }

    /// The Model Exchange state: the running one, or (in initialization) that of the start values.
    fn exchange_view(&self) -> std::borrow::Cow<'_, Exchange<M::Discrete>> {
        match &self.runtime {
            Runtime::ModelExchange(me) => std::borrow::Cow::Borrowed(me),
            _ => {
                let mut x = vec![0.0; self.state_count()];
                let discrete = M::initial(&self.values, self.start_time, &mut x);
                std::borrow::Cow::Owned(Exchange {
                    time: self.start_time,
                    x,
                    discrete,
                })
            }
        }
    }

    pub fn continuous_states(&self) -> Vec<f64> {
        self.exchange_view().x.clone()
    }

    /// Would `set_continuous_states(x)` accept these states?
    pub fn check_continuous_states(&self, x: &[f64]) -> Result<()> {
        check_states::<M>(&self.values, x).map_err(Error::Value)
    }

    /// The index among the continuous states of the state at table row `row`, if it is one.
    pub fn state_index(&self, row: usize) -> Option<usize> {
        variables::states(table::<M>())
            .iter()
            .position(|&(state, _)| state == row)
    }

    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        check_states::<M>(&self.values, x).map_err(Error::Value)?;
        self.exchange().x.copy_from_slice(x);
        Ok(())
    }

    /// The derivatives; an error (nothing written by the ABI layer) if one is not finite.
    /// The derivatives (in initialization: of the start values).
    pub fn derivatives(&self, dx: &mut [f64]) -> Result<()> {
        let me = self.exchange_view();
        M::derivatives(&self.values, me.time, &me.x, &me.discrete, dx);
        if let Some(i) = dx.iter().position(|d| !d.is_finite()) {
            return Err(Error::Model(format!(
                "derivative {i} is {} at t = {} with these states and values",
                dx[i], me.time
            )));
        }
        Ok(())
    }

    pub fn event_indicators(&self, z: &mut [f64]) -> Result<()> {
        let me = self.exchange_view();
        M::event_indicators(&self.values, me.time, &me.x, &me.discrete, z);
        if let Some(i) = z.iter().position(|v| !v.is_finite()) {
            return Err(Error::Model(format!("event indicator {i} is {}", z[i])));
        }
        Ok(())
    }

    /// The event update (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates): one pass, never an
    /// iteration.
    pub fn event_update(&mut self) -> Result<EventUpdate> {
        let values = self.values.clone();
        let me = self.exchange();
        let before = me.discrete;
        let update = M::event_update(&values, me.time, &mut me.x, &mut me.discrete);
        let (time, after) = (me.time, me.discrete);
        if before != after && self.log.enabled(log::EVENTS) {
            self.log(
                Status::Ok,
                log::EVENTS,
                &format!("event at t = {time}: {before:?} -> {after:?}"),
            );
        }
        Ok(update)
    }

    /// After an accepted integrator step: whether the model needs an event now.
    pub fn step_completed(&mut self) -> bool {
        let values = &self.values;
        match &self.runtime {
            Runtime::ModelExchange(me) => M::step_completed(values, me.time, &me.x, &me.discrete),
            _ => false,
        }
    }

    // ---- FMU states ----------------------------------------------------------------------------

    fn snapshot(&self, phase: u8) -> Snapshot<M> {
        Snapshot {
            phase,
            values: self.values.clone(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            saved: match &self.runtime {
                Runtime::Idle => Saved::Idle,
                Runtime::CoSimulation(sim) => Saved::CoSimulation(M::state(sim)),
                Runtime::ModelExchange(me) => Saved::ModelExchange(me.clone()),
            },
        }
    }

    /// Store the current state (with the version layer's `phase`); `existing`, if it is one of
    /// this instance's handles, is overwritten.
    pub fn save_state(&mut self, phase: u8, existing: u64) -> u64 {
        let snapshot = self.snapshot(phase);
        self.store(existing, snapshot)
    }

    fn store(&mut self, existing: u64, snapshot: Snapshot<M>) -> u64 {
        if let Some(slot) = self.saved.get_mut(&existing) {
            *slot = snapshot;
            return existing;
        }
        let handle = NEXT_STATE_HANDLE.fetch_add(1, Ordering::Relaxed);
        self.saved.insert(handle, snapshot);
        handle
    }

    fn saved(&self, handle: u64) -> Result<&Snapshot<M>> {
        if handle == 0 {
            return Err(Error::FmuState("FMUstate is NULL".into()));
        }
        self.saved.get(&handle).ok_or_else(|| {
            Error::FmuState(
                "FMUstate was not created by this instance, or was already freed".into(),
            )
        })
    }

    /// The version layer's phase of a saved state (to check it before restoring).
    pub fn saved_phase(&self, handle: u64) -> Result<u8> {
        Ok(self.saved(handle)?.phase)
    }

    /// Restore a saved state; returns its phase for the version layer.
    pub fn restore_state(&mut self, handle: u64) -> Result<u8> {
        let snapshot = self.saved(handle)?.clone();
        self.restore(snapshot)
    }

    fn restore(&mut self, snapshot: Snapshot<M>) -> Result<u8> {
        let interface = match snapshot.saved {
            Saved::Idle => None,
            Saved::CoSimulation(_) => Some(Interface::CoSimulation),
            Saved::ModelExchange(_) => Some(Interface::ModelExchange),
        };
        validate::<M>(&snapshot.values, interface)?;
        self.runtime = match snapshot.saved {
            Saved::Idle => Runtime::Idle,
            Saved::CoSimulation(state) => {
                let existing = match std::mem::replace(&mut self.runtime, Runtime::Idle) {
                    Runtime::CoSimulation(sim) => Some(sim),
                    _ => None,
                };
                Runtime::CoSimulation(M::restore(
                    existing,
                    &snapshot.values,
                    snapshot.start_time,
                    state,
                ))
            }
            Saved::ModelExchange(me) => Runtime::ModelExchange(me),
        };
        self.values = snapshot.values;
        self.start_time = snapshot.start_time;
        self.stop_time = snapshot.stop_time;
        Ok(snapshot.phase)
    }

    /// Free a saved state; false if the handle is not one of this instance's.
    pub fn free_state(&mut self, handle: u64) -> bool {
        self.saved.remove(&handle).is_some()
    }

    pub fn saved_state_count(&self) -> usize {
        self.saved.len()
    }

    pub fn serialize_state(&self, handle: u64, token: &str) -> Result<Vec<u8>> {
        Ok(snapshot::serialize(self.saved(handle)?, token))
    }

    /// Read a serialized state; `phase_ok` checks the version layer's phase code against the
    /// interface running in the blob. A state that could not go on (a value out of range, a
    /// non-finite output, a time past its stop time) is refused.
    pub fn deserialize_state(
        &mut self,
        blob: &[u8],
        token: &str,
        existing: u64,
        phase_ok: impl Fn(u8, Option<Interface>) -> std::result::Result<(), String>,
    ) -> Result<u64> {
        let snapshot = snapshot::deserialize::<M>(blob, token).map_err(Error::FmuState)?;
        let interface = match &snapshot.saved {
            Saved::Idle => None,
            Saved::CoSimulation(_) => Some(Interface::CoSimulation),
            Saved::ModelExchange(_) => Some(Interface::ModelExchange),
        };
        phase_ok(snapshot.phase, interface).map_err(Error::FmuState)?;
        validate::<M>(&snapshot.values, interface)
            .map_err(|e| Error::FmuState(format!("the serialized state is unusable: {e}")))?;
        // Build what the state would be, to refuse one that cannot go on.
        let runtime: Runtime<M> = match &snapshot.saved {
            Saved::Idle => Runtime::Idle,
            Saved::CoSimulation(state) => Runtime::CoSimulation(M::restore(
                None,
                &snapshot.values,
                snapshot.start_time,
                *state,
            )),
            Saved::ModelExchange(me) => Runtime::ModelExchange(me.clone()),
        };
        if let Some((name, value)) =
            runtime.non_finite_output(&snapshot.values, snapshot.start_time)
        {
            return Err(Error::FmuState(format!(
                "the serialized state is unusable: output {name} would be {value}"
            )));
        }
        let time = match &runtime {
            Runtime::Idle => snapshot.start_time,
            Runtime::CoSimulation(sim) => M::time(sim),
            Runtime::ModelExchange(me) => me.time,
        };
        let h = match &runtime {
            Runtime::CoSimulation(sim) => M::sub_step(sim),
            _ => f64::INFINITY,
        };
        if !resolves(time, h) {
            return Err(Error::FmuState(format!(
                "the serialized state is unusable: at its time {time} the sub-step {h:e} is below \
                 the time's resolution"
            )));
        }
        // (Model Exchange times past the stop time are legal: see check_run_time.)
        let exchange = matches!(runtime, Runtime::ModelExchange(_));
        if let Some(stop) = snapshot.stop_time.filter(|_| !exchange) {
            if time > stop + time_tolerance(stop, h) {
                return Err(Error::FmuState(format!(
                    "the serialized state's time {time} is after its stop time {stop}"
                )));
            }
        }
        Ok(self.store(existing, snapshot))
    }
}
