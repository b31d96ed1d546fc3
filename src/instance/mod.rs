//! An FMU instance independent of the FMI version. `Core` (contract.rs) is what the version
//! layers (`fmi2`, `fmi3`) need of one; `Instance<D>` is the core of one declaration: the variable
//! values, the start and stop time, the running interface (the model's Co-Simulation simulator, or
//! the Model Exchange state the importer integrates), saved FMU states and logging. The version
//! layers own the state machine and decide which call is allowed when; everything here checks
//! values, keeps a refused call from changing anything, and keeps every accepted call bounded in
//! time with finite results.

mod contract;
pub mod ensemble;
mod saved;
pub mod snapshot;

pub use contract::{CallStateCheck, Core, Settable};

use crate::core::error::{Error, Result, Status};
use crate::core::log::{self, Log};
use crate::core::model::{Declaration, EventUpdate, Interface, ModelInfo, Reached};
use crate::core::variables::{self, Causality, Index, Initial, VarType, Variable};
use crate::numerics::cosim::{Shortfall, Sim};
use crate::numerics::exchange::Exchange;
use crate::numerics::grid::{resolves, snap_reach, time_rounding, time_tolerance};
use crate::numerics::roles::{roles, Role};
use saved::Saved;
use snapshot::{SavedRuntime, Snapshot};

/// A single Co-Simulation step may make at most this many RK4 evaluations (sub-steps, and the
/// trial and crossing-search steps of located mode changes), divided by the model's
/// `Declaration::RK4_COST`: measured (`cargo bench --bench longest_call`) at most 1.5 s of CPU
/// on a loaded 2-core machine, with a contact change in most of GearPair's sub-steps (about a
/// second or less for the other models and cases; at 5e7 it was 6 s). A step that needs more sub-steps is refused before it starts, one that runs out of
/// work inside (a mode change in every sub-step) is undone; both name the longest step that fits.
pub const MAX_WORK_PER_CALL: u64 = 20_000_000;

/// The interface running after initialization.
#[allow(
    clippy::large_enum_variant,
    reason = "one per instance: boxing the simulator would only add an indirection to every step"
)]
pub enum Runtime<D: Declaration> {
    /// Before the end of initialization (or after a reset).
    Idle,
    CoSimulation(Sim<D>),
    ModelExchange(Exchange<D>),
}

pub struct Instance<D: Declaration> {
    pub name: String,
    pub log: Log,
    index: Index,
    /// What each table row is to the generic code.
    roles: Vec<Role>,
    /// One value per table row: parameters, inputs and the start values of states.
    values: Vec<f64>,
    start_time: f64,
    stop_time: Option<f64>,
    runtime: Runtime<D>,
    /// Co-Simulation: the master's target of the last step past the time the simulator
    /// reached, a rounding (a target within rounding of a grid point ends on it): the instance
    /// reports the target, so that the next step starts and ends where the master counts.
    snapped: f64,
    saved: Saved<Snapshot<D>>,
}

fn start_values(table: &[Variable]) -> Vec<f64> {
    table.iter().map(Variable::start_value).collect()
}

fn table<D: Declaration>() -> &'static [Variable] {
    D::INFO.variables
}

/// The end of a communication step from `point` by `step_size`, checked against the instance
/// time `now`, its sub-step `h` (infinite without one) and stopTime: the arguments a single
/// instance and an ensemble refuse alike.
pub(crate) fn step_target(
    now: f64,
    h: f64,
    point: f64,
    step_size: f64,
    stop_time: Option<f64>,
) -> Result<f64> {
    if !step_size.is_finite() || step_size <= 0.0 {
        return Err(Error::Argument(format!(
            "communicationStepSize must be positive and finite, got {step_size}"
        )));
    }
    let tolerance = time_tolerance(now, h);
    if !point.is_finite() || (point - now).abs() > tolerance {
        return Err(Error::Argument(format!(
            "currentCommunicationPoint {point} does not match the instance time {now} \
             (tolerance {tolerance:e})"
        )));
    }
    let target = point + step_size;
    if !resolves(target, h) {
        return Err(Error::Argument(format!(
            "at t = {target} the time's resolution is coarser than the sub-step {h:e}: time \
             would not advance correctly; restart nearer to time 0"
        )));
    }
    if let Some(stop) = stop_time.filter(|&stop| target > stop + time_tolerance(stop, h)) {
        return Err(Error::Argument(format!(
            "the step would end at {target}, after stopTime {stop}"
        )));
    }
    Ok(target)
}

/// The rows whose values a step must leave finite and inside their declared limits: every
/// output and local except those computed on demand (which stay finite by construction).
fn checked_rows(roles: &[Role]) -> impl Iterator<Item = usize> + '_ {
    roles.iter().enumerate().filter_map(|(row, role)| {
        let calculated = !matches!(role, Role::Stored | Role::Transition(_));
        calculated.then_some(row)
    })
}

/// Every stored value against the table's limits, then the model's own checks for the
/// interface that runs (none before initialization ends: they are made when it ends).
fn validate<D: Declaration>(values: &[f64], interface: Option<Interface>) -> Result<()> {
    for (v, &value) in table::<D>().iter().zip(values) {
        if v.is_stored() {
            v.check_value(value)?;
        }
    }
    match interface {
        Some(interface) => D::check(values, interface).map_err(Error::Model),
        None => Ok(()),
    }
}

/// Continuous states an importer sets (or a serialized state holds): finite, within the limits
/// declared for their variables, and what the model itself requires.
pub(crate) fn check_states<D: Declaration>(
    values: &[f64],
    x: &[f64],
) -> std::result::Result<(), String> {
    for (i, (&value, (state_row, _))) in x.iter().zip(variables::states(table::<D>())).enumerate() {
        let var = &table::<D>()[state_row];
        if !value.is_finite() {
            return Err(format!(
                "state {i} ({}) must be finite, got {value}",
                var.name
            ));
        }
        var.check_value(value)
            .map_err(|e| format!("state {i}: {e}"))?;
    }
    Exchange::<D>::check_states(values, x)
}

/// Model Exchange times: not before the run's startTime (give or take rounding), where the
/// model has no solution. Times past a defined stopTime are accepted: integrators such as fmpy's
/// CVode evaluate the right-hand side beyond the end of the run and interpolate back. Deserialized
/// states are held to the same rule, so any state an instance reaches it can also restore.
pub(crate) fn check_run_time(time: f64, start: f64) -> std::result::Result<(), String> {
    if !time.is_finite() {
        return Err(format!("time must be finite, got {time}"));
    }
    if time < start - time_tolerance(start, f64::INFINITY) {
        return Err(format!("time {time} is before the start time {start}"));
    }
    Ok(())
}

impl<D: Declaration> Runtime<D> {
    fn interface(&self) -> Option<Interface> {
        match self {
            Runtime::Idle => None,
            Runtime::CoSimulation(_) => Some(Interface::CoSimulation),
            Runtime::ModelExchange(_) => Some(Interface::ModelExchange),
        }
    }

    /// The first output or local that would not be finite or would leave its declared limits
    /// (before initialization ends: those of the start values).
    fn invalid_output(
        &self,
        values: &[f64],
        start_time: f64,
        roles: &[Role],
    ) -> Option<(&'static str, f64)> {
        let idle;
        let view = match self {
            Runtime::Idle => {
                idle = Runtime::ModelExchange(Exchange::initial(values, start_time));
                &idle
            }
            running => running,
        };
        checked_rows(roles).find_map(|row| {
            let value = match view {
                Runtime::CoSimulation(sim) => sim.output(values, roles, row),
                Runtime::ModelExchange(me) => me.output(values, start_time, roles, row),
                Runtime::Idle => unreachable!("viewed as its initial Model Exchange state"),
            };
            let var = &table::<D>()[row];
            let outside = var.min.is_some_and(|m| value < m) || var.max.is_some_and(|m| value > m);
            (!value.is_finite() || outside).then_some((var.name, value))
        })
    }
}

/// Why a step result is refused.
fn describe(name: &str, value: f64) -> String {
    if value.is_finite() {
        format!("output {name} left its declared range with {value}")
    } else {
        format!("output {name} became {value}")
    }
}

impl<D: Declaration> Instance<D> {
    pub fn new(name: String, log: Log) -> Instance<D> {
        debug_assert!(
            table::<D>().iter().all(|v| v.dimensions.is_empty()),
            "a declaration computes one value per row: arrays need a core of their own"
        );
        Instance {
            name,
            log,
            index: Index::new(table::<D>()),
            roles: roles::<D>(),
            values: start_values(table::<D>()),
            start_time: 0.0,
            stop_time: None,
            runtime: Runtime::Idle,
            snapped: 0.0,
            saved: Saved::default(),
        }
    }

    /// The current value at table row `row`.
    fn value(&mut self, row: usize) -> Result<f64> {
        let v = &table::<D>()[row];
        let is_state_start = v.causality == Causality::Output && v.initial == Some(Initial::Exact);
        if self.roles[row] == Role::Stored
            || (is_state_start && matches!(self.runtime, Runtime::Idle))
        {
            return Ok(self.values[row]);
        }
        let (values, start_time, roles) = (&self.values, self.start_time, &self.roles);
        Ok(match &mut self.runtime {
            Runtime::CoSimulation(sim) => match roles[row] {
                Role::Transition(i) => sim.transition_entry(i).map_err(Error::Value)?,
                _ => sim.output(values, roles, row),
            },
            Runtime::ModelExchange(me) => me.output(values, start_time, roles, row),
            Runtime::Idle => {
                Exchange::<D>::initial(values, start_time).output(values, start_time, roles, row)
            }
        })
    }

    fn sim(&mut self) -> &mut Sim<D> {
        match &mut self.runtime {
            Runtime::CoSimulation(sim) => sim,
            _ => unreachable!(
                "the version layer calls Co-Simulation functions only in Co-Simulation"
            ),
        }
    }

    fn exchange(&mut self) -> &mut Exchange<D> {
        match &mut self.runtime {
            Runtime::ModelExchange(me) => me,
            _ => unreachable!(
                "the version layer calls Model Exchange functions only in Model Exchange"
            ),
        }
    }

    /// The RK4 evaluations one call may make for this model.
    pub fn work_per_call() -> u64 {
        MAX_WORK_PER_CALL / D::RK4_COST
    }

    /// The Model Exchange state: the running one, or (in initialization) that of the start values.
    fn exchange_view(&self) -> std::borrow::Cow<'_, Exchange<D>> {
        match &self.runtime {
            Runtime::ModelExchange(me) => std::borrow::Cow::Borrowed(me),
            _ => std::borrow::Cow::Owned(Exchange::initial(&self.values, self.start_time)),
        }
    }

    fn snapshot(&self, call_state: u8) -> Snapshot<D> {
        Snapshot {
            call_state,
            values: self.values.clone(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            snapped: self.snapped,
            saved: match &self.runtime {
                Runtime::Idle => SavedRuntime::Idle,
                Runtime::CoSimulation(sim) => SavedRuntime::CoSimulation(sim.state()),
                Runtime::ModelExchange(me) => SavedRuntime::ModelExchange(me.clone()),
            },
        }
    }

    fn restore(&mut self, snapshot: Snapshot<D>) -> Result<u8> {
        validate::<D>(&snapshot.values, snapshot.saved.interface())?;
        self.runtime = match snapshot.saved {
            SavedRuntime::Idle => Runtime::Idle,
            SavedRuntime::CoSimulation(state) => {
                let existing = match std::mem::replace(&mut self.runtime, Runtime::Idle) {
                    Runtime::CoSimulation(sim) => Some(sim),
                    _ => None,
                };
                Runtime::CoSimulation(Sim::restore(
                    existing,
                    &snapshot.values,
                    snapshot.start_time,
                    state,
                ))
            }
            SavedRuntime::ModelExchange(me) => Runtime::ModelExchange(me),
        };
        self.values = snapshot.values;
        self.start_time = snapshot.start_time;
        self.stop_time = snapshot.stop_time;
        self.snapped = snapshot.snapped;
        Ok(snapshot.call_state)
    }
}

impl<D: Declaration> Core for Instance<D> {
    fn info(&self) -> ModelInfo {
        D::INFO
    }

    fn log(&self) -> &Log {
        &self.log
    }

    fn log_mut(&mut self) -> &mut Log {
        &mut self.log
    }

    fn row(&self, value_reference: u32, var_type: VarType) -> Result<usize> {
        self.index.row(table::<D>(), value_reference, var_type)
    }

    /// Every row is a scalar (see `new`).
    fn length(&self, _row: usize) -> usize {
        1
    }

    fn values(&mut self, row: usize, out: &mut Vec<f64>) -> Result<()> {
        out.push(self.value(row)?);
        Ok(())
    }

    /// Also checked before anything changes: the model's own checks while running, and that
    /// every output stays finite and in range.
    fn set(&mut self, rows: &[usize], values: &[f64], settable: Settable) -> Result<()> {
        let mut next = self.values.clone();
        for (&row, &value) in rows.iter().zip(values) {
            let var = &table::<D>()[row];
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
            D::check(&next, interface).map_err(|e| Error::Value(format!("refused: {e}")))?;
        }
        if let Runtime::CoSimulation(sim) = &self.runtime {
            if let Some(why) = sim.beyond_step_limit(&next) {
                return Err(Error::Value(format!("refused: {why}")));
            }
        }
        // Values that pass their limits can still overflow together (e.g. damping times speed).
        if let Some((name, value)) =
            self.runtime
                .invalid_output(&next, self.start_time, &self.roles)
        {
            return Err(Error::Value(format!(
                "refused: output {name} would be {value} with these values"
            )));
        }
        if let Runtime::CoSimulation(sim) = &mut self.runtime {
            sim.update(&next);
        }
        self.values = next;
        Ok(())
    }

    /// fmi2SetupExperiment / the times of fmi3EnterInitializationMode.
    fn set_times(&mut self, start_time: f64, stop_time: Option<f64>) -> Result<()> {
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
    fn start(&mut self, interface: Interface) -> Result<()> {
        validate::<D>(&self.values, Some(interface))?;
        let runtime = match interface {
            Interface::CoSimulation => {
                let sim = Sim::<D>::start(&self.values, self.start_time);
                // Without a sub-step (exact models), the default communication step must resolve.
                let (h, what) = match sim.sub_step() {
                    h if h.is_finite() => (h, "the sub-step"),
                    _ => (D::INFO.default_step_size, "the default communication step"),
                };
                if !resolves(self.start_time, h) {
                    return Err(Error::Model(format!(
                        "start time {} cannot resolve {what} {h:e}: time would not advance \
                         (f64 has 16 significant digits); start nearer to 0",
                        self.start_time
                    )));
                }
                if let Some(why) = sim.beyond_step_limit(&self.values) {
                    return Err(Error::Model(why));
                }
                Runtime::CoSimulation(sim)
            }
            Interface::ModelExchange => {
                Runtime::ModelExchange(Exchange::initial(&self.values, self.start_time))
            }
        };
        if let Some((name, value)) =
            runtime.invalid_output(&self.values, self.start_time, &self.roles)
        {
            return Err(Error::Model(format!(
                "output {name} would be {value} with these values and start time"
            )));
        }
        self.runtime = runtime;
        self.snapped = 0.0;
        Ok(())
    }

    /// Back to the just-instantiated values: start values, times, no interface running. Logging
    /// settings and saved FMU states survive (they belong to the master).
    fn reset(&mut self) {
        self.values = start_values(table::<D>());
        self.start_time = 0.0;
        self.stop_time = None;
        self.runtime = Runtime::Idle;
        self.snapped = 0.0;
    }

    /// The time of the running interface (the start time before it runs).
    fn time(&self) -> f64 {
        match &self.runtime {
            Runtime::Idle => self.start_time,
            Runtime::CoSimulation(sim) => sim.time() + self.snapped,
            Runtime::ModelExchange(me) => me.time,
        }
    }

    // ---- Co-Simulation -------------------------------------------------------------------------

    /// One communication step from `communication_point` (which must be the instance time) of
    /// `step_size`; with `stop_at_event`, the step ends early at the first event inside it.
    /// Refused, with nothing changed: a step size that is not positive and finite, a point that
    /// is not the instance time (tolerance: `time_tolerance`), an end after the stop time, more
    /// work than one call may do, a state where the sub-step is beyond the model's stability or
    /// resolution limit, or a result that is not finite or leaves its declared range (undone).
    fn do_step(
        &mut self,
        communication_point: f64,
        step_size: f64,
        stop_at_event: bool,
    ) -> Result<Reached> {
        let stop_time = self.stop_time;
        let now = self.time();
        let sim = self.sim();
        let h = sim.sub_step();
        let target = step_target(now, h, communication_point, step_size, stop_time)?;
        let work = Self::work_per_call();
        let sub_steps = sim.sub_steps_to(target);
        if sub_steps > work {
            return Err(Error::Argument(format!(
                "communicationStepSize {step_size} needs {sub_steps} sub-steps of {h:e}; one call \
                 integrates at most {work} (a few seconds of work at most): take steps of at most {:e}",
                work as f64 * h
            )));
        }
        if target <= now {
            // A step shorter than the time's rounding (within the tolerance of the communication
            // point): nothing to integrate, and the master's clock does not move either.
            return Ok(Reached::Target);
        }
        let before = sim.state();
        let records = sim.step_records();
        let outcome = sim.advance(target, stop_at_event, work);
        let broken = match outcome {
            Err(Shortfall::OutOfWork { reached }) => Some(format!(
                "the step from t = {now} to t = {target} needed more than {work} RK4 evaluations \
                 (mode changes in almost every sub-step: each costs a crossing search), a few \
                 seconds of work at most; it had reached t = {reached}: take steps of at most {:e}",
                0.5 * (reached - now).max(h)
            )),
            Err(Shortfall::BeyondLimit { reached, ref why }) => {
                Some(format!("at t = {reached}: {why}"))
            }
            Ok(_) if !sim.is_finite() => Some(format!(
                "the state became non-finite between t = {now} and t = {target} (the sub-step or \
                 the values make the motion blow up)"
            )),
            Ok(_) => self
                .runtime
                .invalid_output(&self.values, self.start_time, &self.roles)
                .map(|(name, value)| {
                    format!(
                        "{} between t = {now} and t = {target}",
                        describe(name, value)
                    )
                }),
        };
        if let Some(why) = broken {
            let values = &self.values;
            let start_time = self.start_time;
            if let Runtime::CoSimulation(sim) = std::mem::replace(&mut self.runtime, Runtime::Idle)
            {
                let mut sim = Sim::restore(Some(sim), values, start_time, before);
                // Undone: the last step is the one before, with its records.
                sim.put_back(records);
                self.runtime = Runtime::CoSimulation(sim);
            }
            return Err(Error::Model(format!(
                "{why}; the step was undone and the instance keeps the state at t = {now}"
            )));
        }
        let reached = outcome.expect("failures returned above");
        // A target a rounding of the time itself off the grid time (a master's sum of its steps)
        // is reported as the grid's exact time: t = k·T stays exact for a master that adds up.
        let past = target - self.sim().time();
        self.snapped = match reached {
            Reached::Target if past.abs() > time_rounding(target) => past,
            _ => 0.0,
        };
        Ok(reached)
    }

    // ---- Model Exchange ------------------------------------------------------------------------

    /// Would `set_time(time)` accept this time?
    fn check_time(&self, time: f64) -> Result<()> {
        if !time.is_finite() {
            return Err(Error::Argument(format!("time must be finite, got {time}")));
        }
        check_run_time(time, self.start_time).map_err(Error::Value)
    }

    fn set_time(&mut self, time: f64) -> Result<()> {
        self.check_time(time)?;
        self.exchange().time = time;
        Ok(())
    }

    fn state_count(&self) -> usize {
        variables::states(table::<D>()).len()
    }

    fn event_indicator_count(&self) -> usize {
        D::INFO.event_indicators.len()
    }

    /// The importer's solver may scale the states by these; all states are of order one.
    fn nominals(&self) -> Vec<f64> {
        vec![1.0; self.state_count()]
    }

    fn continuous_states(&self) -> Vec<f64> {
        self.exchange_view().x.clone()
    }

    /// Would `set_continuous_states(x)` accept these states?
    fn check_continuous_states(&self, x: &[f64]) -> Result<()> {
        check_states::<D>(&self.values, x).map_err(Error::Value)
    }

    /// The index among the continuous states of the state at table row `row`, if it is one.
    fn state_index(&self, row: usize) -> Option<usize> {
        match self.roles[row] {
            Role::State(i) => Some(i),
            _ => None,
        }
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<()> {
        check_states::<D>(&self.values, x).map_err(Error::Value)?;
        self.exchange().x.copy_from_slice(x);
        Ok(())
    }

    /// The derivatives (in initialization: of the start values); an error (nothing written by
    /// the ABI layer) if one is not finite.
    fn derivatives(&self, dx: &mut [f64]) -> Result<()> {
        let me = self.exchange_view();
        me.derivatives(&self.values, dx);
        if let Some(i) = dx.iter().position(|d| !d.is_finite()) {
            return Err(Error::Model(format!(
                "derivative {i} is {} at t = {} with these states and values",
                dx[i], me.time
            )));
        }
        Ok(())
    }

    fn event_indicators(&self, z: &mut [f64]) -> Result<()> {
        let me = self.exchange_view();
        me.event_indicators(&self.values, z);
        if let Some(i) = z.iter().position(|v| !v.is_finite()) {
            return Err(Error::Model(format!("event indicator {i} is {}", z[i])));
        }
        Ok(())
    }

    /// The event update (fmi2NewDiscreteStates / fmi3UpdateDiscreteStates): one pass, never an
    /// iteration.
    fn event_update(&mut self) -> Result<EventUpdate> {
        let values = self.values.clone();
        let start_time = self.start_time;
        let me = self.exchange();
        let before = me.discrete;
        let update = me.event_update(&values, start_time);
        let (time, after) = (me.time, me.discrete);
        if before != after && self.log.enabled(log::EVENTS) {
            self.log.log(
                Status::Ok,
                log::EVENTS,
                &format!("event at t = {time}: {before:?} -> {after:?}"),
            );
        }
        Ok(update)
    }

    /// After an accepted integrator step: whether the model needs an event now.
    fn step_completed(&mut self) -> bool {
        match &self.runtime {
            Runtime::ModelExchange(me) => me.step_completed(&self.values),
            _ => false,
        }
    }

    // ---- FMU states ----------------------------------------------------------------------------

    /// Store the current state (with the version layer's call state); `existing`, if it is one
    /// of this instance's handles, is overwritten.
    fn save_state(&mut self, call_state: u8, existing: u64) -> Result<u64> {
        let snapshot = self.snapshot(call_state);
        self.saved.store(existing, snapshot)
    }

    /// The version layer's call state of a saved state (to check it before restoring).
    fn saved_call_state(&self, handle: u64) -> Result<u8> {
        Ok(self.saved.get(handle)?.call_state)
    }

    /// Restore a saved state; returns its call state for the version layer.
    fn restore_state(&mut self, handle: u64) -> Result<u8> {
        let snapshot = self.saved.get(handle)?.clone();
        self.restore(snapshot)
    }

    fn free_state(&mut self, handle: u64) -> Result<()> {
        self.saved.remove(handle)
    }

    fn serialize_state(&self, handle: u64, token: &str) -> Result<Vec<u8>> {
        Ok(snapshot::serialize(self.saved.get(handle)?, token))
    }

    /// Read a serialized state; `call_state_ok` checks the version layer's call-state code
    /// against the interface running in the blob. A state that could not go on (a value out of
    /// range, an invalid output, a time past its stop time) is refused.
    fn deserialize_state(
        &mut self,
        blob: &[u8],
        token: &str,
        existing: u64,
        call_state_ok: CallStateCheck,
    ) -> Result<u64> {
        let snapshot = snapshot::deserialize::<D>(blob, token).map_err(Error::FmuState)?;
        let interface = snapshot.saved.interface();
        call_state_ok(snapshot.call_state, interface).map_err(Error::FmuState)?;
        validate::<D>(&snapshot.values, interface)
            .map_err(|e| Error::FmuState(format!("the serialized state is unusable: {e}")))?;
        // Build what the state would be, to refuse one that cannot go on.
        let runtime: Runtime<D> = match &snapshot.saved {
            SavedRuntime::Idle => Runtime::Idle,
            SavedRuntime::CoSimulation(state) => Runtime::CoSimulation(Sim::restore(
                None,
                &snapshot.values,
                snapshot.start_time,
                *state,
            )),
            SavedRuntime::ModelExchange(me) => Runtime::ModelExchange(me.clone()),
        };
        if let Some((name, value)) =
            runtime.invalid_output(&snapshot.values, snapshot.start_time, &self.roles)
        {
            return Err(Error::FmuState(format!(
                "the serialized state is unusable: output {name} would be {value}"
            )));
        }
        let (time, h) = match &runtime {
            Runtime::Idle => (snapshot.start_time, f64::INFINITY),
            Runtime::CoSimulation(sim) => (sim.time(), sim.sub_step()),
            Runtime::ModelExchange(me) => (me.time, f64::INFINITY),
        };
        if !resolves(time, h) {
            return Err(Error::FmuState(format!(
                "the serialized state is unusable: at its time {time} the sub-step {h:e} is below \
                 the time's resolution"
            )));
        }
        let snapped = snapshot.snapped;
        let within_rounding = matches!(runtime, Runtime::CoSimulation(_))
            && snapped.abs() <= snap_reach(time, snapshot.start_time, h);
        if !(within_rounding || snapped.to_bits() == 0) {
            return Err(Error::FmuState(format!(
                "the serialized state is unusable: its last target is {snapped:e} past its time \
                 {time}, more than a rounding (or outside Co-Simulation)"
            )));
        }
        let time = time + snapped;
        // (Model Exchange times past the stop time are legal: see check_run_time.)
        let exchange = matches!(runtime, Runtime::ModelExchange(_));
        if let Some(stop) = snapshot.stop_time.filter(|_| !exchange) {
            if time > stop + time_tolerance(stop, h) {
                return Err(Error::FmuState(format!(
                    "the serialized state's time {time} is after its stop time {stop}"
                )));
            }
        }
        self.saved.store(existing, snapshot)
    }
}
