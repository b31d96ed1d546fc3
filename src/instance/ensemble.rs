//! The core of an ensemble FMU: `lanes` instances of one declaration stepped together
//! (`numerics::ensemble::Lanes`), served through FMI 3.0 Co-Simulation. Each lane keeps one value
//! per row of the declaration's table, as a single instance would; the ensemble's table
//! (`models::ensemble`) is the declaration's with every row an array over the lanes except the
//! grid rows, then the rows below.
//!
//! Everything a single instance checks is checked per lane (limits, the model's own checks, the
//! outputs after a step: the message names the lane); a refused call changes nothing, a failed
//! step is undone for every lane.

use super::saved::Saved;
use super::snapshot::{deserialize_time_fields, serialize_time_fields};
use super::{check_run_time, step_target, CallStateCheck, Core, Settable, MAX_WORK_PER_CALL};
use crate::core::blob::{self, Reader, Writer};
use crate::core::error::{Error, Result};
use crate::core::log::Log;
use crate::core::model::{Declaration, EventUpdate, Interface, ModelInfo, Now, Reached};
use crate::core::variables::{Causality, Index, Initial, VarType, Variable};
use crate::core::vector::Vector;
use crate::numerics::cosim::{value, Sim, SimState, Transition};
use crate::numerics::ensemble::Lanes;
use crate::numerics::exchange::Exchange;
use crate::numerics::fixed_step::{Arrival, Point};
use crate::numerics::grid::{resolves, snap_reach, time_rounding, time_tolerance, GridPoint};
use crate::numerics::lockstep::{self, HotLoop, Lockstep};
use crate::numerics::roles::{roles, Role};

/// Where the rows the ensemble adds to a declaration's table are: `base` rows of the
/// declaration, then lanes, poincareCapacity, active, poincareCount, poincareTime, one
/// Poincaré array per state, poincareLyapunovSum, samplesPerPeriod.
#[derive(Clone, Copy)]
struct Layout {
    base: usize,
    states: usize,
}

impl Layout {
    fn lanes(self) -> usize {
        self.base
    }
    fn capacity(self) -> usize {
        self.base + 1
    }
    fn active(self) -> usize {
        self.base + 2
    }
    fn count(self) -> usize {
        self.base + 3
    }
    /// Column of the Poincaré records a row is (time, states…, Lyapunov sum), if it is one.
    fn record_column(self, row: usize) -> Option<usize> {
        let first = self.base + 4;
        (first..=first + self.states + 1)
            .contains(&row)
            .then(|| row - first)
    }
    fn samples(self) -> usize {
        self.base + 4 + self.states + 2
    }
}

/// Every lane's point and where the grid is.
/// The lanes' points, their grid position and the last target past it (`Running::snapped`).
type LanePoints<D> = (Vec<Point<D, <D as Declaration>::Tangents>>, GridPoint, f64);

/// A saved state of the ensemble.
struct EnsembleSnapshot<D: Declaration> {
    call_state: u8,
    capacity: usize,
    samples: u32,
    values: Vec<Vec<f64>>,
    active: Vec<bool>,
    start_time: f64,
    stop_time: Option<f64>,
    running: Option<LanePoints<D>>,
}

// By hand, not derived: a derive would require the declaration itself to be Clone.
impl<D: Declaration> Clone for EnsembleSnapshot<D> {
    fn clone(&self) -> Self {
        EnsembleSnapshot {
            call_state: self.call_state,
            capacity: self.capacity,
            samples: self.samples,
            values: self.values.clone(),
            active: self.active.clone(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            running: self.running.clone(),
        }
    }
}

struct Running<D: Declaration> {
    lanes: Lanes<D>,
    /// The master's target of the last step past the time the lanes reached, a rounding (as
    /// a single instance's `snapped`): the ensemble reports the target.
    snapped: f64,

    /// Each lane's state-transition matrix of the last step, once computed.
    transitions: Vec<Option<std::result::Result<Transition, String>>>,
}

pub struct EnsembleInstance<D: Declaration> {
    info: ModelInfo,
    log: Log,
    index: Index,
    layout: Layout,
    roles: Vec<Role>,
    capacity: usize,
    /// Records per mesh period (samplesPerPeriod).
    samples: u32,
    /// One value per row of the declaration's table, per lane (the grid rows equal in all).
    values: Vec<Vec<f64>>,
    active: Vec<bool>,
    start_time: f64,
    stop_time: Option<f64>,
    running: Option<Running<D>>,
    saved: Saved<EnsembleSnapshot<D>>,
    /// The lanes' hot loop, compiled for the CPU at hand.
    hot_loop: HotLoop<D>,
}

fn start_values(table: &[Variable]) -> Vec<f64> {
    table.iter().map(Variable::start_value).collect()
}

impl<D: Lockstep> EnsembleInstance<D> {
    /// An ensemble served with the table `info` (the declaration's, as `models::ensemble`
    /// makes it), its lanes run by `hot_loop`.
    pub fn new(info: ModelInfo, log: Log, hot_loop: HotLoop<D>) -> EnsembleInstance<D> {
        let layout = Layout {
            base: D::INFO.variables.len(),
            states: D::State::LEN,
        };
        let lanes = info.variables[layout.lanes()].start_value() as usize;
        let capacity = info.variables[layout.capacity()].start_value() as usize;
        let samples = info.variables[layout.samples()].start_value() as u32;
        EnsembleInstance {
            info,
            log,
            index: Index::new(info.variables),
            layout,
            roles: roles::<D>(),
            capacity,
            samples,
            values: vec![start_values(D::INFO.variables); lanes],
            active: vec![true; lanes],
            start_time: 0.0,
            stop_time: None,
            running: None,
            saved: Saved::default(),
            hot_loop,
        }
    }

    fn lane_count(&self) -> usize {
        self.values.len()
    }

    fn is_grid_row(row: usize) -> bool {
        D::GRID_ROWS.contains(&row)
    }

    /// The value of the declaration's row `row` for lane `lane`.
    fn lane_value(&mut self, lane: usize, row: usize) -> Result<f64> {
        let v = &D::INFO.variables[row];
        let state_start = v.causality == Causality::Output && v.initial == Some(Initial::Exact);
        let values = &self.values[lane];
        let role = self.roles[row];
        let Some(running) = &mut self.running else {
            if role == Role::Stored || state_start {
                return Ok(values[row]);
            }
            let me = Exchange::<D>::initial(values, self.start_time);
            return Ok(me.output(values, self.start_time, &self.roles, row));
        };
        let lanes = &running.lanes;
        Ok(match role {
            Role::Stored => values[row],
            Role::Lyapunov => lanes.lyapunov(lane),
            Role::Transition(i) => {
                let cached = &mut running.transitions[lane];
                if cached.is_none() {
                    *cached = Some(lanes.transition(lane));
                }
                match cached.as_ref().expect("just computed") {
                    Ok(t) => t.entry(i),
                    Err(e) => return Err(Error::Value(format!("lane {lane}: {e}"))),
                }
            }
            role => {
                let p = D::params(values);
                let point = &lanes.points[lane];
                let here = Now::<D> {
                    t: lanes.time(),
                    t_start: self.start_time,
                    stage: D::stage(&p, lanes.phase_now(lane)),
                    y: &point.flow.y,
                    mode: point.mode,
                    tally: &point.tally,
                };
                value(&p, &here, &point.flow.tangents, role, values, row)
            }
        })
    }

    /// The first lane whose values fail the model's checks or give an invalid output.
    fn check_lanes(&self, values: &[Vec<f64>]) -> Result<()> {
        for (lane, v) in values.iter().enumerate() {
            D::check(v, Interface::CoSimulation)
                .map_err(|e| Error::Value(format!("refused for lane {lane}: {e}")))?;
        }
        Ok(())
    }

    /// An output of an active lane that is not finite or outside its declared limits.
    fn invalid_output(&mut self) -> Option<String> {
        let rows: Vec<usize> = (0..self.roles.len())
            .filter(|&r| !matches!(self.roles[r], Role::Stored | Role::Transition(_)))
            .collect();
        for lane in 0..self.lane_count() {
            if !self.active[lane] {
                continue;
            }
            for &row in &rows {
                let value = self.lane_value(lane, row).unwrap_or(f64::NAN);
                let var = &D::INFO.variables[row];
                let outside =
                    var.min.is_some_and(|m| value < m) || var.max.is_some_and(|m| value > m);
                if !value.is_finite() || outside {
                    return Some(format!("lane {lane}: output {} became {value}", var.name));
                }
            }
        }
        None
    }

    fn snapshot(&self, call_state: u8) -> EnsembleSnapshot<D> {
        EnsembleSnapshot {
            call_state,
            capacity: self.capacity,
            samples: self.samples,
            values: self.values.clone(),
            active: self.active.clone(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            running: self
                .running
                .as_ref()
                .map(|r| (r.lanes.points.clone(), r.lanes.grid_point(), r.snapped)),
        }
    }

    /// Lanes of `values` started at `start_time`, each keeping `capacity` records of
    /// `samples` per mesh period, `active` as given.
    fn start_lanes(
        &self,
        values: &[Vec<f64>],
        start_time: f64,
        (capacity, samples): (usize, u32),
        active: &[bool],
    ) -> std::result::Result<Lanes<D>, String> {
        let mut lanes = Lanes::<D>::start(values, start_time, capacity, self.hot_loop);
        lanes
            .record_per_cycle(samples)
            .map_err(|e| format!("samplesPerPeriod = {samples} {e}"))?;
        lanes.active = active.to_vec();
        Ok(lanes)
    }

    /// Back to a saved state (its lanes are started first: nothing changes if they cannot be).
    fn restore(&mut self, snapshot: EnsembleSnapshot<D>) -> Result<u8> {
        let records = (snapshot.capacity, snapshot.samples);
        let running = match snapshot.running {
            None => None,
            Some((points, position, snapped)) => {
                let mut lanes = self
                    .start_lanes(
                        &snapshot.values,
                        snapshot.start_time,
                        records,
                        &snapshot.active,
                    )
                    .map_err(Error::FmuState)?;
                lanes.restore(points, position);
                Some(Running {
                    transitions: vec![None; snapshot.values.len()],
                    lanes,
                    snapped,
                })
            }
        };
        (self.capacity, self.samples) = records;
        self.values = snapshot.values;
        self.active = snapshot.active;
        self.start_time = snapshot.start_time;
        self.stop_time = snapshot.stop_time;
        self.running = running;
        Ok(snapshot.call_state)
    }
}

fn co_simulation_only<T>() -> Result<T> {
    Err(Error::WrongInterface(
        "an ensemble is served as Co-Simulation only: it has no Model Exchange".into(),
    ))
}

impl<D: Lockstep> Core for EnsembleInstance<D> {
    fn info(&self) -> ModelInfo {
        self.info
    }

    fn log(&self) -> &Log {
        &self.log
    }

    fn log_mut(&mut self) -> &mut Log {
        &mut self.log
    }

    fn row(&self, value_reference: u32, var_type: VarType) -> Result<usize> {
        self.index
            .row(self.info.variables, value_reference, var_type)
    }

    fn length(&self, row: usize) -> usize {
        let lanes = self.lane_count();
        let layout = self.layout;
        match row {
            r if r < layout.base && Self::is_grid_row(r) => 1,
            r if r < layout.base => lanes,
            r if r == layout.lanes() || r == layout.capacity() || r == layout.samples() => 1,
            r if r == layout.active() || r == layout.count() => lanes,
            _ => lanes * self.capacity,
        }
    }

    fn values(&mut self, row: usize, out: &mut Vec<f64>) -> Result<()> {
        let layout = self.layout;
        if row < layout.base {
            let lanes = if Self::is_grid_row(row) {
                1
            } else {
                self.lane_count()
            };
            for lane in 0..lanes {
                out.push(self.lane_value(lane, row)?);
            }
            return Ok(());
        }
        let sections = self.running.as_ref().map(|r| &r.lanes.sections);
        match row {
            r if r == layout.lanes() => out.push(self.lane_count() as f64),
            r if r == layout.capacity() => out.push(self.capacity as f64),
            r if r == layout.samples() => out.push(self.samples as f64),
            r if r == layout.active() => out.extend(self.active.iter().map(|&a| a as u8 as f64)),
            r if r == layout.count() => match sections {
                Some(s) => out.extend(s.iter().map(|lane| lane.rows.len() as f64)),
                None => out.extend(std::iter::repeat_n(0.0, self.values.len())),
            },
            r => {
                let column = layout.record_column(r).expect("a row of the table");
                let mut lane_column = vec![0.0; self.capacity];
                for lane in 0..self.values.len() {
                    lane_column.fill(0.0);
                    if let Some(s) = sections {
                        s[lane].column(column, &mut lane_column);
                    }
                    out.extend_from_slice(&lane_column);
                }
            }
        }
        Ok(())
    }

    fn set(&mut self, rows: &[usize], values: &[f64], settable: Settable) -> Result<()> {
        let layout = self.layout;
        let table = self.info.variables;
        let mut next_values = self.values.clone();
        let mut next_active = self.active.clone();
        let mut next_capacity = self.capacity;
        let mut next_samples = self.samples;
        let mut at = 0;
        for &row in rows {
            let var = &table[row];
            settable(var)?;
            let n = self.length(row);
            let given = values
                .get(at..at + n)
                .ok_or_else(|| Error::Argument(format!("{} needs {n} values", var.name)))?;
            at += n;
            for (k, &value) in given.iter().enumerate() {
                var.check_value(value).map_err(|e| match n {
                    1 => e,
                    _ => Error::Value(format!("element {k}: {e}")),
                })?;
            }
            match row {
                r if r < layout.base && Self::is_grid_row(r) => {
                    next_values.iter_mut().for_each(|lane| lane[r] = given[0]);
                }
                r if r < layout.base => {
                    for (lane, &value) in next_values.iter_mut().zip(given) {
                        lane[r] = value;
                    }
                }
                r if r == layout.lanes() => {
                    let lanes = given[0] as usize;
                    next_values.resize(lanes, start_values(D::INFO.variables));
                    next_active.resize(lanes, true);
                }
                r if r == layout.capacity() => next_capacity = given[0] as usize,
                r if r == layout.samples() => next_samples = given[0] as u32,
                r if r == layout.active() => {
                    next_active = given.iter().map(|&a| a != 0.0).collect();
                }
                _ => unreachable!("calculated rows are refused by `settable`"),
            }
        }
        check_poincare_size(next_values.len(), next_capacity).map_err(Error::Value)?;
        if let Some(running) = &mut self.running {
            // Check every lane before anything changes, then change each lane that did.
            let changed: Vec<usize> = (0..next_values.len())
                .filter(|&lane| next_values[lane] != self.values[lane])
                .collect();
            for &lane in &changed {
                D::check(&next_values[lane], Interface::CoSimulation)
                    .map_err(|e| Error::Value(format!("refused for lane {lane}: {e}")))?;
            }
            let lanes = &mut running.lanes;
            for &lane in &changed {
                lanes.update(lane, &next_values[lane]);
            }
            lanes.active.clone_from(&next_active);
        }
        self.values = next_values;
        self.active = next_active;
        self.capacity = next_capacity;
        self.samples = next_samples;
        Ok(())
    }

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

    fn start(&mut self, interface: Interface) -> Result<()> {
        if interface != Interface::CoSimulation {
            return co_simulation_only();
        }
        for (lane, v) in self.values.iter().enumerate() {
            for (var, &value) in D::INFO.variables.iter().zip(v) {
                if var.is_stored() {
                    var.check_value(value)
                        .map_err(|e| Error::Value(format!("lane {lane}: {e}")))?;
                }
            }
        }
        self.check_lanes(&self.values)
            .map_err(|e| Error::Model(e.to_string()))?;
        let records = (self.capacity, self.samples);
        let lanes = self
            .start_lanes(&self.values, self.start_time, records, &self.active)
            .map_err(Error::Model)?;
        let h = lanes.clock.h;
        if !resolves(self.start_time, h) {
            return Err(Error::Model(format!(
                "start time {} cannot resolve the sub-step {h:e}: start nearer to 0",
                self.start_time
            )));
        }
        self.running = Some(Running {
            transitions: vec![None; self.values.len()],
            lanes,
            snapped: 0.0,
        });
        if let Some(why) = self.invalid_output() {
            self.running = None;
            return Err(Error::Model(format!(
                "{why} with these values and start time"
            )));
        }
        Ok(())
    }

    fn reset(&mut self) {
        let fresh = EnsembleInstance::<D>::new(self.info, self.log.clone(), self.hot_loop);
        let saved = std::mem::take(&mut self.saved);
        *self = EnsembleInstance { saved, ..fresh };
    }

    fn time(&self) -> f64 {
        self.running
            .as_ref()
            .map_or(self.start_time, |r| r.lanes.time() + r.snapped)
    }

    /// One step of every active lane; refused or undone for all as a single instance's step
    /// would be for one. The work budget is shared: each active lane may make its share.
    fn do_step(&mut self, point: f64, step_size: f64, _stop_at_event: bool) -> Result<Reached> {
        let stop_time = self.stop_time;
        let active = self.active.iter().filter(|&&a| a).count().max(1) as u64;
        let Some(running) = &mut self.running else {
            unreachable!("the version layer steps only a running instance")
        };
        let lanes = &mut running.lanes;
        let (now, h) = (lanes.time() + running.snapped, lanes.clock.h);
        let target = step_target(now, h, point, step_size, stop_time)?;
        let work = MAX_WORK_PER_CALL / D::RK4_COST / active;
        let goal = lanes.clock_grid_point(target);
        let sub_steps = goal.steps.saturating_sub(lanes.grid_point().steps);
        if sub_steps > work {
            return Err(Error::Argument(format!(
                "communicationStepSize {step_size} needs {sub_steps} sub-steps of {h:e} for each \
                 of {active} active lanes; one call integrates at most {} lane sub-steps (a few \
                 seconds of work at most): take steps of at most {:e}",
                work * active,
                work as f64 * h
            )));
        }
        if target <= now {
            return Ok(Reached::Target);
        }
        let before = (lanes.points.clone(), lanes.grid_point());
        let arrival = lanes.advance_to(goal, work);
        running.transitions.iter_mut().for_each(|t| *t = None);
        let broken = match arrival {
            Arrival::Target => self.invalid_output(),
            Arrival::OutOfWork => Some(format!(
                "the step needed more than {work} RK4 evaluations in a lane (mode changes in \
                 almost every sub-step); take shorter steps"
            )),
            other => Some(format!("the step ended with {other:?}")),
        };
        if let Some(why) = broken {
            let running = self.running.as_mut().expect("running");
            running.lanes.restore(before.0, before.1);
            return Err(Error::Model(format!(
                "{why} between t = {now} and t = {target}; the step was undone for every lane \
                 and the instance keeps the state at t = {now}"
            )));
        }
        let running = self.running.as_mut().expect("running");
        // (As a single instance: a rounding of the time itself is reported as the grid time.)
        let past = target - running.lanes.time();
        running.snapped = if past.abs() > time_rounding(target) {
            past
        } else {
            0.0
        };
        Ok(Reached::Target)
    }

    fn check_time(&self, _time: f64) -> Result<()> {
        co_simulation_only()
    }
    fn set_time(&mut self, _time: f64) -> Result<()> {
        co_simulation_only()
    }
    fn state_count(&self) -> usize {
        0
    }
    fn event_indicator_count(&self) -> usize {
        0
    }
    fn continuous_states(&self) -> Vec<f64> {
        Vec::new()
    }
    fn nominals(&self) -> Vec<f64> {
        Vec::new()
    }
    fn state_index(&self, _row: usize) -> Option<usize> {
        None
    }
    fn check_continuous_states(&self, _x: &[f64]) -> Result<()> {
        co_simulation_only()
    }
    fn set_continuous_states(&mut self, _x: &[f64]) -> Result<()> {
        co_simulation_only()
    }
    fn derivatives(&self, _dx: &mut [f64]) -> Result<()> {
        co_simulation_only()
    }
    fn event_indicators(&self, _z: &mut [f64]) -> Result<()> {
        co_simulation_only()
    }
    fn event_update(&mut self) -> Result<EventUpdate> {
        co_simulation_only()
    }
    fn step_completed(&mut self) -> bool {
        false
    }

    fn save_state(&mut self, call_state: u8, existing: u64) -> Result<u64> {
        let snapshot = self.snapshot(call_state);
        self.saved.store(existing, snapshot)
    }

    fn saved_call_state(&self, handle: u64) -> Result<u8> {
        Ok(self.saved.get(handle)?.call_state)
    }

    fn restore_state(&mut self, handle: u64) -> Result<u8> {
        let snapshot = self.saved.get(handle)?.clone();
        self.restore(snapshot)
    }

    fn free_state(&mut self, handle: u64) -> Result<()> {
        self.saved.remove(handle)
    }

    fn serialize_state(&self, handle: u64, token: &str) -> Result<Vec<u8>> {
        let s = self.saved.get(handle)?;
        let mut out = Writer::default();
        out.u8(s.call_state);
        out.u32(s.values.len() as u32);
        out.u32(s.capacity as u32);
        out.u32(s.samples);
        for (lane, v) in s.values.iter().enumerate() {
            out.flag(s.active[lane]);
            for (var, &x) in D::INFO.variables.iter().zip(v) {
                out.f64(if var.is_stored() { x } else { 0.0 });
            }
        }
        serialize_time_fields(&mut out, s.start_time, s.stop_time);
        out.flag(s.running.is_some());
        if let Some((points, position, snapped)) = &s.running {
            out.u64(position.steps);
            out.f64(position.offset);
            for point in points {
                Sim::<D>::write_state(&SimState::Grid(*point), &mut out);
            }
            out.f64(*snapped);
        }
        Ok(blob::seal(token, &out.into_bytes()))
    }

    fn deserialize_state(
        &mut self,
        bytes: &[u8],
        token: &str,
        existing: u64,
        call_state_ok: CallStateCheck,
    ) -> Result<u64> {
        let state = |e: String| Error::FmuState(e);
        let payload = blob::open(bytes, token).map_err(state)?;
        let mut r = Reader::new(payload);
        let call_state = r.u8().map_err(state)?;
        let lanes = r.u32().map_err(state)? as usize;
        let capacity = r.u32().map_err(state)? as usize;
        let samples = r.u32().map_err(state)?;
        let table = self.info.variables;
        for (row, n) in [
            (self.layout.lanes(), lanes),
            (self.layout.capacity(), capacity),
            (self.layout.samples(), samples as usize),
        ] {
            table[row]
                .check_value(n as f64)
                .map_err(|e| Error::FmuState(format!("the serialized state: {e}")))?;
        }
        check_poincare_size(lanes, capacity)
            .map_err(|e| Error::FmuState(format!("the serialized state: {e}")))?;
        let mut values = Vec::with_capacity(lanes);
        let mut active = Vec::with_capacity(lanes);
        for lane in 0..lanes {
            active.push(r.flag().map_err(state)?);
            let mut v = Vec::with_capacity(D::INFO.variables.len());
            for var in D::INFO.variables {
                let x = r.f64().map_err(state)?;
                if var.is_stored() {
                    var.check_value(x).map_err(|e| {
                        Error::FmuState(format!("the serialized state, lane {lane}: {e}"))
                    })?;
                } else if x.to_bits() != 0 {
                    return Err(state(format!(
                        "the serialized state stores a value for the calculated {}",
                        var.name
                    )));
                }
                v.push(x);
            }
            values.push(v);
        }
        let grid_equal = values
            .iter()
            .all(|v| D::GRID_ROWS.iter().all(|&g| v[g] == values[0][g]));
        if !grid_equal {
            return Err(state(
                "the serialized state's lanes have different grid values".into(),
            ));
        }
        let (start_time, stop_time) = deserialize_time_fields(&mut r).map_err(state)?;
        let running = if r.flag().map_err(state)? {
            let steps = r.u64().map_err(state)?;
            let offset = r.finite("offset").map_err(state)?;
            let mut points = Vec::with_capacity(lanes);
            for (lane, v) in values.iter().enumerate() {
                match Sim::<D>::read_state(&mut r, v, start_time)
                    .map_err(|e| state(format!("lane {lane}: {e}")))?
                {
                    SimState::Grid(point) => points.push(point),
                    SimState::Exact(_) => unreachable!("an ensemble steps on the grid"),
                }
            }
            let snapped = r.finite("last target past the time").map_err(state)?;
            Some((points, GridPoint { steps, offset }, snapped))
        } else {
            None
        };
        if !r.is_empty() {
            return Err(state(
                "the serialized state's payload is longer than its fields".into(),
            ));
        }
        let interface = running.as_ref().map(|_| Interface::CoSimulation);
        call_state_ok(call_state, interface).map_err(state)?;
        for (lane, v) in values.iter().enumerate() {
            D::check(v, Interface::CoSimulation).map_err(|e| {
                state(format!(
                    "the serialized state is unusable for lane {lane}: {e}"
                ))
            })?;
        }
        if let Some((points, position, snapped)) = &running {
            let mut one_lane =
                Lanes::<D>::start(&values[..1], start_time, 1, lockstep::HotLoop::BASELINE);
            // As when the state was running: its records stay on its grid.
            one_lane.record_per_cycle(samples).map_err(|e| {
                state(format!(
                    "the serialized state's samplesPerPeriod = {samples} {e}"
                ))
            })?;
            let clock_time = one_lane.clock;
            let n = clock_time.steps_per_cycle as u64;
            let time = clock_time.time_of(
                position.steps / n,
                (position.steps % n) as f64,
                position.offset,
            );
            check_run_time(time, start_time).map_err(state)?;
            let consistent = points.iter().all(|p| {
                p.cycles * n + p.step as u64 == position.steps
                    && p.offset.to_bits() == position.offset.to_bits()
            });
            if !consistent || !(0.0..clock_time.h).contains(&position.offset) {
                return Err(state(
                    "the serialized state's lanes are not where its grid is".into(),
                ));
            }
            if snapped.abs() > snap_reach(time, start_time, clock_time.h) {
                return Err(state(format!(
                    "the serialized state is unusable: its last target is {snapped:e} past its \
                     time {time}, more than a rounding"
                )));
            }
            // As a single instance's state: not after its stop time (beyond its tolerance).
            let reported = time + snapped;
            if let Some(stop) =
                stop_time.filter(|&stop| reported > stop + time_tolerance(stop, clock_time.h))
            {
                return Err(state(format!(
                    "the serialized state's time {reported} is after its stop time {stop}"
                )));
            }
        }
        let snapshot = EnsembleSnapshot {
            call_state,
            capacity,
            samples,
            values,
            active,
            start_time,
            stop_time,
            running,
        };
        self.saved.store(existing, snapshot)
    }
}

/// The most values one Poincaré array may hold (lanes x poincareCapacity): 80 MB of Float64 per
/// array. Each limit alone is generous; their product must not ask for terabytes.
pub const MAX_POINCARE_VALUES: usize = 10_000_000;

fn check_poincare_size(lanes: usize, capacity: usize) -> std::result::Result<(), String> {
    match lanes.checked_mul(capacity) {
        Some(values) if values <= MAX_POINCARE_VALUES => Ok(()),
        _ => Err(format!(
            "lanes = {lanes} with poincareCapacity = {capacity} would make Poincare arrays of \
             {} values, more than {MAX_POINCARE_VALUES}: lower poincareCapacity to at most {} \
             (or the lanes)",
            lanes as f64 * capacity as f64,
            MAX_POINCARE_VALUES / lanes.max(1)
        )),
    }
}
