//! The Co-Simulation driver of every declaration with `Stepping::Rk4`: classical RK4 on the grid
//! t_k = t_start + k·h, each sub-step integrated with the field of one mode and split where the
//! state crosses a guard of that mode, which keeps the scheme 4th order across the kinks.
//!
//! * Time is `cycles·cycle + step·h + offset` from t_start (a cycle is `steps_per_cycle`
//!   sub-steps: a mesh period for GearPair, one sub-step for the others), never a running sum.
//! * An off-grid target gets a partial step and the next advance first completes that sub-step,
//!   so results at grid points do not depend on how the master chops the time axis.
//! * A mode change is found two ways. A trial sub-step that ends outside its mode's domain is
//!   split at the located crossing. A trial that ends inside but whose guard turned back during
//!   the step (its rate points outward at the start and inward at the end) may have left and
//!   re-entered the domain inside one sub-step — a grazing contact: the cubic Hermite
//!   interpolant of the guard over the step gives its extremum; when that lies outside and an
//!   RK4 step to the extremum's time confirms it, the sub-step is split at both crossings.
//! * Tangent vectors (the Lyapunov vector, or the columns of a state-transition matrix) are
//!   integrated in the same stages with the mode's Jacobian and renormalised by exact powers of
//!   two.
//! * With `STOP`, the advance ends at the first located crossing strictly inside the interval
//!   (FMI 3.0 early return): the state is the one at the crossing, in the new mode.
//! * Every advance has a work budget (RK4 evaluations, trial and crossing-search steps included)
//!   and checks the declaration's state-dependent step limit after every sub-step.

use crate::core::model::{Bound, Declaration, PhaseOf, TimeBasis};
use crate::core::vector::{Flow, Tangents, Vector};
use crate::numerics::grid::{grid_steps, locate_crossing, Crossing, GridPoint};
use std::cell::Cell;
use std::cmp::Ordering;
use std::f64::consts::LN_2;

/// At most this many mode switches are resolved inside one sub-step; past it (a grazing orbit
/// chattering on a boundary) the rest of the sub-step is taken with the field of the states'
/// mode at every stage.
pub const MAX_SWITCHES_PER_STEP: usize = 8;

/// The tangent vectors are rescaled when their largest component leaves [2^-64, 2^64].
pub const RENORMALISE_ABOVE: f64 = 18446744073709551616.0; // 2^64
pub const RENORMALISE_BELOW: f64 = 1.0 / 18446744073709551616.0;
/// A tangent component below this (2^-600) is flushed to 0.
pub const FLUSH_BELOW: f64 = f64::from_bits((1023 - 600) << 52);
const SIGN_BIT: u64 = 1 << 63;
const ABOVE_BITS: u64 = RENORMALISE_ABOVE.to_bits();
const BELOW_BITS: u64 = RENORMALISE_BELOW.to_bits();
const FLUSH_BITS: u64 = FLUSH_BELOW.to_bits();

/// Grid geometry: fixed for the lifetime of a driver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    pub t_start: f64,
    /// Sub-step length h = cycle / steps_per_cycle (`sub_step`: the one place it is computed).
    pub h: f64,
    pub cycle: f64,
    pub steps_per_cycle: u32,
}

/// The sub-step of a grid of `steps_per_cycle` sub-steps per `cycle`.
pub fn sub_step(cycle: f64, steps_per_cycle: u32) -> f64 {
    cycle / steps_per_cycle as f64
}

impl Clock {
    pub fn new(t_start: f64, cycle: f64, steps_per_cycle: u32) -> Clock {
        Clock {
            t_start,
            h: sub_step(cycle, steps_per_cycle),
            cycle,
            steps_per_cycle,
        }
    }

    /// The time of a grid position.
    pub fn time_of(&self, cycles: u64, step: f64, offset: f64) -> f64 {
        self.t_start + cycles as f64 * self.cycle + step * self.h + offset
    }
}

/// A flow and the mode whose field it is integrated in.
pub type FlowInMode<D, T> = (Flow<<D as Declaration>::State, T>, <D as Declaration>::Mode);

/// The Lyapunov bookkeeping of the renormalised tangent vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lyapunov {
    /// log2 of the factor removed from the tangent vectors so far.
    pub tangent_exponent: i64,
    /// Whether the estimate is accumulating, since `time` with the log-norm `log_norm`.
    pub started: bool,
    pub time: f64,
    pub log_norm: f64,
}

impl Lyapunov {
    pub fn new(t_start: f64) -> Lyapunov {
        Lyapunov {
            tangent_exponent: 0,
            started: false,
            time: t_start,
            log_norm: 0.0,
        }
    }
}

/// ln of the norm of tangent vector `v` times 2^exponent.
pub fn log_norm<S: Vector>(v: &S, exponent: i64) -> f64 {
    let norm = v.as_slice().iter().fold(0.0f64, |n, &c| n.hypot(c));
    exponent as f64 * LN_2 + norm.ln()
}

/// Everything that changes while integrating: enough to continue bit for bit.
pub struct Point<D: Declaration, T> {
    pub flow: Flow<D::State, T>,
    /// The mode whose field the located integration uses.
    pub mode: D::Mode,
    /// Whole cycles since t_start, the sub-step inside the cycle, and the time past that grid
    /// point in [0, h) (non-zero only after an off-grid target or a stop at a crossing).
    pub cycles: u64,
    pub step: u32,
    pub offset: f64,
    pub tally: D::Tally,
    pub lyapunov: Lyapunov,
}

impl<D: Declaration, T: Tangents<D::State>> Point<D, T> {
    /// At the start of the grid, with nothing accumulated.
    pub fn at_start(flow: Flow<D::State, T>, mode: D::Mode, t_start: f64) -> Point<D, T> {
        Point {
            flow,
            mode,
            cycles: 0,
            step: 0,
            offset: 0.0,
            tally: D::Tally::zero(),
            lyapunov: Lyapunov::new(t_start),
        }
    }
}

// By hand, not derived: a derive would require the declaration itself to be Copy.
impl<D: Declaration, T: Copy> Clone for Point<D, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Declaration, T: Copy> Copy for Point<D, T> {}

impl<D: Declaration, T: Tangents<D::State>> PartialEq for Point<D, T> {
    fn eq(&self, other: &Self) -> bool {
        self.flow == other.flow
            && self.mode == other.mode
            && self.cycles == other.cycles
            && self.step == other.step
            && self.offset.to_bits() == other.offset.to_bits()
            && self.tally == other.tally
            && self.lyapunov == other.lyapunov
    }
}

impl<D: Declaration, T: Tangents<D::State>> std::fmt::Debug for Point<D, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Point")
            .field("flow", &self.flow)
            .field("mode", &self.mode)
            .field("cycles", &self.cycles)
            .field("step", &self.step)
            .field("offset", &self.offset)
            .field("tally", &self.tally)
            .field("lyapunov", &self.lyapunov)
            .finish()
    }
}

/// How an advance ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrival {
    Target,
    /// Stopped at a located crossing (only with `STOP`).
    Crossing,
    /// The work budget of the advance ran out.
    OutOfWork,
    /// After a sub-step the state was where the sub-step exceeds `Declaration::step_limit`.
    BeyondLimit,
}

/// What the driver integrates with, fixed between parameter changes.
pub struct System<D: Declaration> {
    pub params: D::Params,
    pub locates: bool,
    /// Accumulate the Lyapunov estimate of the first tangent vector from this time on (None:
    /// the tangents are the columns of a state-transition matrix).
    pub lyapunov_start: Option<f64>,
}

/// Which field a step's stages evaluate: one mode's, or that of the mode each stage's state is in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Field<M> {
    Mode(M),
    OfState,
}

/// Where a trial sub-step leaves its mode, found from its end (or its dense output).
#[derive(Clone, Copy, Debug)]
struct Exit<S: Copy> {
    guard: usize,
    /// The crossing lies in (lo, hi] of the step's length; `at_lo` and `at_hi` the states there.
    lo: f64,
    hi: f64,
    at_lo: S,
    at_hi: S,
}

/// The Poincaré records of one advance: (t, states…, Lyapunov sum) at each cycle end (the
/// ensemble's lanes: also at evenly spaced grid points inside it), the last `capacity` of them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sections {
    pub capacity: usize,
    pub width: usize,
    pub rows: std::collections::VecDeque<Vec<f64>>,
}

impl Sections {
    pub fn new(capacity: usize, states: usize) -> Sections {
        Sections {
            capacity,
            width: states + 2,
            // grown as points come: a large capacity costs nothing until a long step fills it
            rows: std::collections::VecDeque::new(),
        }
    }

    fn push(&mut self, row: Vec<f64>) {
        if self.capacity == 0 {
            return;
        }
        if self.rows.len() == self.capacity {
            self.rows.pop_front();
        }
        self.rows.push_back(row);
    }

    /// Record the point at a grid point (a cycle end, or a sample inside a cycle), if records
    /// are kept.
    pub fn record<D: Declaration, T: Tangents<D::State>>(
        &mut self,
        clock: &Clock,
        now: &Point<D, T>,
    ) {
        if self.capacity == 0 {
            return;
        }
        let time = clock.time_of(now.cycles, now.step as f64, 0.0);
        let mut row = Vec::with_capacity(self.width);
        row.push(time);
        row.extend_from_slice(now.flow.y.as_slice());
        let lyapunov = &now.lyapunov;
        row.push(match now.flow.tangents.vectors().first() {
            Some(v) if lyapunov.started => {
                log_norm(v, lyapunov.tangent_exponent) - lyapunov.log_norm
            }
            _ => 0.0,
        });
        self.push(row);
    }

    /// Column `i` (0 time, 1.. the states, last the Lyapunov sum) into `out`, zeros past the
    /// records.
    pub fn column(&self, i: usize, out: &mut [f64]) {
        out.fill(0.0);
        for (slot, row) in out.iter_mut().zip(&self.rows) {
            *slot = row[i];
        }
    }
}

impl<D: Declaration, T: Tangents<D::State>> Driver<D, T> {
    /// A driver at t_start with `flow` in `mode`.
    pub fn new(
        system: System<D>,
        time: D::Time,
        clock: Clock,
        flow: Flow<D::State, T>,
        mode: D::Mode,
    ) -> Driver<D, T> {
        let mut driver = Driver {
            system,
            time,
            clock,
            now: Point::at_start(flow, mode, clock.t_start),
            sections: Sections::default(),
            cells: Cells::new(flow, mode),
        };
        driver.arrived_at_grid_point();
        driver
    }

    pub fn time(&self) -> f64 {
        self.clock
            .time_of(self.now.cycles, self.now.step as f64, self.now.offset)
    }

    /// The current position on the grid.
    pub fn grid_point(&self) -> GridPoint {
        GridPoint {
            steps: self.now.cycles * self.clock.steps_per_cycle as u64 + self.now.step as u64,
            offset: self.now.offset,
        }
    }

    /// The grid position of time `t` (≥ t_start); times within rounding of a grid point snap to it.
    pub fn grid_point_of(&self, t: f64) -> GridPoint {
        let (steps, on_grid) = grid_steps(t, self.clock.t_start, self.clock.h);
        if on_grid {
            return GridPoint { steps, offset: 0.0 };
        }
        let n = self.clock.steps_per_cycle as u64;
        let grid_time = self.clock.time_of(steps / n, (steps % n) as f64, 0.0);
        GridPoint {
            steps,
            offset: (t - grid_time).clamp(0.0, self.clock.h * (1.0 - f64::EPSILON)),
        }
    }

    /// The phase of the time-dependent terms at the current instant.
    pub fn phase_now(&self) -> PhaseOf<D> {
        self.time.after(2 * self.now.step as usize, self.now.offset)
    }

    /// The running largest Lyapunov exponent (per unit time); 0 before the accumulation starts.
    pub fn lyapunov(&self) -> f64 {
        let lyapunov = &self.now.lyapunov;
        let elapsed = self.time() - lyapunov.time;
        let Some(vector) = self.now.flow.tangents.vectors().first() else {
            return 0.0;
        };
        if !lyapunov.started || elapsed <= 0.0 {
            return 0.0;
        }
        (log_norm(vector, lyapunov.tangent_exponent) - lyapunov.log_norm) / elapsed
    }

    /// At most `work` RK4 evaluations for the next advances (until set again).
    pub fn set_work_budget(&self, work: u64) {
        self.cells.work_left.set(work);
        self.cells.beyond_limit.set(None);
    }

    /// Where the last advance found a step beyond the model's limit.
    pub fn beyond_limit_at(&self) -> Option<D::State> {
        self.cells.beyond_limit.get()
    }

    pub fn work_left(&self) -> u64 {
        self.cells.work_left.get()
    }

    /// The stepping kernel of this driver's trajectory.
    pub fn kernel(&self) -> Kernel<'_, D, T> {
        Kernel::new(&self.system, &self.time, self.clock, &self.cells)
    }

    /// Run the grid-point hook at the current position (after the caller changed what it reads).
    pub fn arrived_at_grid_point(&mut self) {
        let mut now = self.now;
        self.kernel().arrive(&mut now);
        self.now = now;
    }

    /// Integrate to grid position `target` (a target at or before the current position does
    /// nothing); with `STOP`, end early at the first located crossing.
    pub fn advance_to<const STOP: bool>(&mut self, target: GridPoint) -> Arrival {
        // (Plain RK4 evaluates each stage in the mode of its state, else the current one.)
        self.cells.scratch.set((self.now.flow, self.now.mode));
        let arrival = if self.system.locates {
            self.advance::<true, STOP>(target)
        } else {
            self.advance::<false, STOP>(target)
        };
        if !self.system.locates {
            // Plain RK4 follows no mode: report the one the states are in.
            if let Some(mode) = D::mode_of(&self.system.params, &self.now.flow.y) {
                self.now.mode = mode;
            }
        }
        arrival
    }

    fn advance<const LOCATE: bool, const STOP: bool>(&mut self, target: GridPoint) -> Arrival {
        let here = self.grid_point();
        if target <= here {
            return Arrival::Target;
        }
        if here.offset > 0.0 {
            // Off the grid: finish this sub-step (or only part of it).
            let end = if target.steps == here.steps {
                target.offset
            } else {
                self.clock.h
            };
            let arrival = self.partial_step::<LOCATE, STOP>(here.offset, end);
            if arrival != Arrival::Target || target.steps == here.steps {
                return arrival;
            }
        }
        let whole_steps = target.steps - self.grid_point().steps;
        let arrival = self.whole_steps::<LOCATE, STOP>(whole_steps);
        if arrival != Arrival::Target {
            return arrival;
        }
        if target.offset > 0.0 {
            return self.partial_step::<LOCATE, STOP>(0.0, target.offset);
        }
        Arrival::Target
    }

    fn next_grid_point(&mut self) {
        self.now.offset = 0.0;
        self.now.step += 1;
        if self.now.step == self.clock.steps_per_cycle {
            self.end_cycle();
        } else {
            self.arrived_at_grid_point();
        }
    }

    /// The grid point that ends a cycle, reached with `step == steps_per_cycle`.
    fn end_cycle(&mut self) {
        self.now.step = 0;
        self.now.cycles += 1;
        self.arrived_at_grid_point();
        self.sections.record(&self.clock, &self.now);
    }

    /// A stop at a crossing `offset` past the current grid point.
    fn stopped_at(&mut self, offset: f64) -> Arrival {
        if offset >= self.clock.h {
            self.next_grid_point();
        } else {
            self.now.offset = offset;
        }
        Arrival::Crossing
    }

    /// Whole sub-steps from a grid point: the hot loop.
    ///
    /// The sub-steps up to the end of a cycle run on a local copy of the point, which LLVM keeps
    /// in registers; it is written back before the cycle-end hook or a stop reads it, and the
    /// slow path (`split_now`) gets its state through the driver's own point. Updated in place
    /// across a call of `next_grid_point` (not inlined) at every sub-step, the state went
    /// through memory: a store and a reload on the loop-carried dependency chain.
    fn whole_steps<const LOCATE: bool, const STOP: bool>(&mut self, count: u64) -> Arrival {
        let h = self.clock.h;
        let steps_per_cycle = self.clock.steps_per_cycle;
        let mut left = count;
        while left > 0 {
            let run = left.min(u64::from(steps_per_cycle - self.now.step));
            if self.cells.work_left.get() < run {
                return Arrival::OutOfWork;
            }
            left -= run;
            let mut now = self.now;
            let kernel = Kernel::new(&self.system, &self.time, self.clock, &self.cells);
            kernel.charge(run);
            let mut ended = Arrival::Target;
            for _ in 0..run {
                let j = 2 * now.step as usize;
                let stages = [j, j + 1, j + 2].map(|i| kernel.stage_on_grid(i));
                let stopped = kernel.step::<LOCATE, STOP>(&mut now, j, 0.0, h, stages);
                if STOP {
                    if let Some(offset) = stopped {
                        ended = Arrival::Crossing;
                        now.offset = offset;
                        break;
                    }
                }
                now.step += 1;
                if D::STATE_LIMITED && self.cells.beyond_limit.get().is_some() {
                    ended = Arrival::BeyondLimit;
                    break;
                }
                if now.step < steps_per_cycle {
                    kernel.arrive(&mut now);
                }
            }
            self.now = now;
            match ended {
                Arrival::Crossing => {
                    let offset = self.now.offset;
                    self.now.offset = 0.0;
                    return self.stopped_at(offset);
                }
                Arrival::Target => {}
                other => {
                    self.settle_on_grid();
                    return other;
                }
            }
            if self.now.step == steps_per_cycle {
                self.end_cycle();
            }
        }
        Arrival::Target
    }

    /// After a sub-step that ended a cycle was written back with `step == steps_per_cycle`.
    fn settle_on_grid(&mut self) {
        if self.now.step == self.clock.steps_per_cycle {
            self.end_cycle();
        }
    }

    /// A sub-step from `from` to `to` (both offsets past the current grid point, to ≤ h).
    fn partial_step<const LOCATE: bool, const STOP: bool>(
        &mut self,
        from: f64,
        to: f64,
    ) -> Arrival {
        if self.cells.work_left.get() == 0 {
            return Arrival::OutOfWork;
        }
        let j = 2 * self.now.step as usize;
        let mut now = self.now;
        let kernel = self.kernel();
        kernel.charge(1);
        let stages = [from, 0.5 * (from + to), to].map(|offset| kernel.stage_after(j, offset));
        let stopped = kernel.step::<LOCATE, STOP>(&mut now, j, from, to - from, stages);
        self.now = now;
        if STOP {
            if let Some(offset) = stopped {
                return self.stopped_at(offset);
            }
        }
        if to >= self.clock.h {
            self.next_grid_point();
        } else {
            self.now.offset = to;
        }
        if D::STATE_LIMITED && self.cells.beyond_limit.get().is_some() {
            return Arrival::BeyondLimit;
        }
        Arrival::Target
    }
}

pub struct Driver<D: Declaration, T: Tangents<D::State>> {
    pub system: System<D>,
    /// The phase of the time-dependent terms on the grid (shared by the lanes of an ensemble).
    pub time: D::Time,
    pub clock: Clock,
    pub now: Point<D, T>,
    pub sections: Sections,
    /// The cells a kernel shares with its driver.
    cells: Cells<D, T>,
}

/// What the stepping kernel of one trajectory updates besides its point: the work budget, the
/// first stage beyond the model's limit, and the scratch state of the slow path.
pub struct Cells<D: Declaration, T: Tangents<D::State>> {
    /// RK4 evaluations this advance may still make.
    pub work_left: Cell<u64>,
    /// The first stage state where a step was beyond `Declaration::step_limit` (STATE_LIMITED
    /// models).
    pub beyond_limit: Cell<Option<D::State>>,
    scratch: Cell<FlowInMode<D, T>>,
}

impl<D: Declaration, T: Tangents<D::State>> Cells<D, T> {
    pub fn new(flow: Flow<D::State, T>, mode: D::Mode) -> Cells<D, T> {
        Cells {
            work_left: Cell::new(u64::MAX),
            beyond_limit: Cell::new(None),
            scratch: Cell::new((flow, mode)),
        }
    }
}

/// The stepping of one trajectory: its system, the shared time basis and clock, its cells.
pub struct Kernel<'a, D: Declaration, T: Tangents<D::State>> {
    pub system: &'a System<D>,
    pub time: &'a D::Time,
    pub clock: Clock,
    work_left: &'a Cell<u64>,
    beyond_limit: &'a Cell<Option<D::State>>,
    scratch: &'a Cell<FlowInMode<D, T>>,
}

impl<'a, D: Declaration, T: Tangents<D::State>> Kernel<'a, D, T> {
    pub fn new(
        system: &'a System<D>,
        time: &'a D::Time,
        clock: Clock,
        cells: &'a Cells<D, T>,
    ) -> Kernel<'a, D, T> {
        Kernel {
            system,
            time,
            clock,
            work_left: &cells.work_left,
            beyond_limit: &cells.beyond_limit,
            scratch: &cells.scratch,
        }
    }

    pub(crate) fn work_left(&self) -> u64 {
        self.work_left.get()
    }

    pub(crate) fn beyond_limit(&self) -> Option<D::State> {
        self.beyond_limit.get()
    }

    /// The flow and mode the slow path works on.
    pub(crate) fn scratch(&self) -> &Cell<FlowInMode<D, T>> {
        self.scratch
    }

    pub(crate) fn charge(&self, work: u64) {
        self.work_left
            .set(self.work_left.get().saturating_sub(work));
    }

    /// The grid-point hook at grid point `now`: the start of the Lyapunov accumulation.
    #[inline(always)]
    pub fn arrive(&self, now: &mut Point<D, T>) {
        let Some(start) = self.system.lyapunov_start else {
            return;
        };
        if T::COUNT == 0 || now.lyapunov.started {
            return;
        }
        let time = self.clock.time_of(now.cycles, now.step as f64, 0.0);
        if time >= start {
            let vector = &now.flow.tangents.vectors()[0];
            now.lyapunov = Lyapunov {
                started: true,
                time,
                log_norm: log_norm(vector, now.lyapunov.tangent_exponent),
                ..now.lyapunov
            };
        }
    }

    #[inline(always)]
    pub fn stage_on_grid(&self, half: usize) -> D::Stage {
        D::stage(&self.system.params, self.time.on_grid(half))
    }

    #[inline(always)]
    pub fn stage_after(&self, half: usize, dt: f64) -> D::Stage {
        D::stage(&self.system.params, self.time.after(half, dt))
    }

    /// One sub-step of `now` of length `dt` starting `from` past grid stage `half`; Some(offset
    /// of the crossing) when it stopped at one.
    #[inline(always)]
    pub fn step<const LOCATE: bool, const STOP: bool>(
        &self,
        now: &mut Point<D, T>,
        half: usize,
        from: f64,
        dt: f64,
        stages: [D::Stage; 3],
    ) -> Option<f64> {
        let before = now.flow;
        let (mut flow, stopped) = if LOCATE {
            let trial = self.rk4(Field::Mode(now.mode), before, dt, stages);
            if self.stays(now.mode, &before.y, &trial.y, stages) {
                (trial, None)
            } else {
                self.scratch.set((before, now.mode));
                let stopped = self.split_now::<STOP>(half, from, dt, stages);
                let (flow, mode) = self.scratch.get();
                now.mode = mode;
                (flow, stopped)
            }
        } else {
            (self.rk4(Field::OfState, before, dt, stages), None)
        };
        now.tally = now
            .tally
            .along(&D::tally(&self.system.params, &before.y, &flow.y), 1.0);
        renormalise(&mut now.lyapunov, &mut flow.tangents);
        now.flow = flow;
        stopped
    }

    /// Does a trial sub-step from `start` to `end` stay in `mode`: its end inside every bound,
    /// and no guard turning back from outward to inward (which a grazing contact needs)?
    #[inline(always)]
    pub(crate) fn stays(
        &self,
        mode: D::Mode,
        start: &D::State,
        end: &D::State,
        stages: [D::Stage; 3],
    ) -> bool {
        D::stays(&self.system.params, mode, stages, start, end)
    }

    /// One classical RK4 step of length `dt` with the coefficients at its start, middle and end.
    #[inline(always)]
    pub(crate) fn rk4(
        &self,
        field: Field<D::Mode>,
        y: Flow<D::State, T>,
        dt: f64,
        stages: [D::Stage; 3],
    ) -> Flow<D::State, T> {
        // One mode's field is bound once for the four stages.
        let bound = match field {
            Field::Mode(mode) => Some(D::field(&self.system.params, mode)),
            Field::OfState => None,
        };
        let (end, [y2, y3, y4]) = rk4_step(&y, dt, stages, |stage, at| {
            self.derivative(bound, stage, at)
        });
        if D::STATE_LIMITED {
            let p = &self.system.params;
            // The limit is on the sub-step of the grid, not on this piece of it: a sub-step
            // split at events (or at early returns) is no better resolved than one taken whole,
            // and a run must not pass or fail by how its steps were chopped.
            let h = self.clock.h;
            let beyond = [&y, &y2, &y3, &y4].into_iter().find(|stage| {
                // Beyond the limit, or either is NaN.
                let within = h.partial_cmp(&D::step_limit(p, &stage.y));
                !matches!(within, Some(Ordering::Less | Ordering::Equal))
            });
            if let (Some(stage), None) = (beyond, self.beyond_limit.get()) {
                self.beyond_limit.set(Some(stage.y));
            }
        }
        end
    }

    /// The state and its tangents' derivatives in the bound field, else in the field of the
    /// mode the state is in (plain RK4: the current mode where the state does not decide).
    #[inline(always)]
    pub(crate) fn derivative(
        &self,
        bound: Option<D::Field>,
        stage: D::Stage,
        y: &Flow<D::State, T>,
    ) -> Flow<D::State, T> {
        let f = bound.unwrap_or_else(|| {
            let p = &self.system.params;
            D::field(p, D::mode_of(p, &y.y).unwrap_or(self.scratch.get().1))
        });
        derivative_in::<D, T>(&f, stage, y)
    }

    /// The stages of a (part of a) sub-step from `from` of length `dt` past grid stage `half`.
    #[inline(always)]
    fn stages(&self, half: usize, from: f64, dt: f64) -> [D::Stage; 3] {
        [from, from + 0.5 * dt, from + dt].map(|offset| self.stage_after(half, offset))
    }

    /// The slow path of `step`, whose trial left its mode (or may have): the sub-step from the
    /// scratch's flow and mode split at the located crossings, its end left there.
    ///
    /// Out of line, and handed its state through the scratch cell rather than as arguments or
    /// a return value (it even recomputes the trial step): a state passed by value to an
    /// out-of-line call or returned through a slot gave LLVM a home for it in memory, which the
    /// fast path used too, paying a store and a reload at every sub-step.
    #[cold]
    #[inline(never)]
    pub(crate) fn split_now<const STOP: bool>(
        &self,
        half: usize,
        from: f64,
        dt: f64,
        stages: [D::Stage; 3],
    ) -> Option<f64> {
        let (flow, mut mode) = self.scratch.get();
        let trial = self.rk4(Field::Mode(mode), flow, dt, stages);
        self.charge(1);
        let (end, stopped) = self.split_step::<STOP>(&mut mode, flow, half, from, dt, trial);
        self.scratch.set((end, mode));
        stopped
    }

    /// `split_now` of a whole sub-step from `start` in `mode` whose trial, `trial`, was already
    /// taken (an ensemble chunk takes every lane's trial at once): the same split, work and
    /// scratch, without taking the trial again. Returns the end and its mode.
    pub(crate) fn split_taken(
        &self,
        start: Flow<D::State, T>,
        mode: D::Mode,
        trial: Flow<D::State, T>,
        half: usize,
        dt: f64,
    ) -> (Flow<D::State, T>, D::Mode) {
        let mut mode_now = mode;
        // The scratch's mode is the fallback of a field chosen by state (`derivative`).
        self.scratch.set((start, mode));
        self.charge(1);
        let (end, _) = self.split_step::<false>(&mut mode_now, start, half, 0.0, dt, trial);
        self.scratch.set((end, mode_now));
        (end, mode_now)
    }

    /// The sub-step from `y` in mode `current` whose trial in that mode ended at `trial`, split
    /// at each located crossing (and `current` moved along).
    fn split_step<const STOP: bool>(
        &self,
        current: &mut D::Mode,
        mut y: Flow<D::State, T>,
        half: usize,
        mut from: f64,
        mut remaining: f64,
        mut trial: Flow<D::State, T>,
    ) -> (Flow<D::State, T>, Option<f64>) {
        let p = &self.system.params;
        for _ in 0..MAX_SWITCHES_PER_STEP {
            let mode = *current;
            let Some(exit) = self.exit(mode, &y, half, from, remaining, &trial) else {
                return (trial, None);
            };
            let crossing = self.find_crossing(mode, &y, half, from, exit);
            let mut at_switch = crossing.at;
            from += crossing.tau;
            remaining -= crossing.tau;
            let jump = D::cross(
                p,
                self.stage_after(half, from),
                &at_switch.y,
                mode,
                exit.guard,
            );
            if let Some(reset) = jump.reset {
                at_switch.y = reset;
            }
            y = at_switch;
            *current = jump.mode;
            if STOP && crossing.tau > 0.0 {
                return (y, Some(from));
            }
            let stages = self.stages(half, from, remaining);
            trial = self.rk4(Field::Mode(jump.mode), y, remaining, stages);
            self.charge(1);
        }
        // Chattering on a boundary: finish with the field of the states' mode.
        let stages = self.stages(half, from, remaining);
        let end = self.rk4(Field::OfState, y, remaining, stages);
        self.charge(1);
        if let Some(mode) = D::mode_of(p, &end.y) {
            *current = mode;
        }
        (end, None)
    }

    /// Where the piece from `y` of length `dt` (starting `from` past grid stage `half`), whose
    /// trial in `mode` ended at `trial`, leaves `mode` first; None when it stays.
    fn exit(
        &self,
        mode: D::Mode,
        y: &Flow<D::State, T>,
        half: usize,
        from: f64,
        dt: f64,
        trial: &Flow<D::State, T>,
    ) -> Option<Exit<Flow<D::State, T>>> {
        let p = &self.system.params;
        let domain = D::domain(mode);
        let (g0, g1) = (D::guards(p, &y.y), D::guards(p, &trial.y));
        let outside = |b: &Bound, g: &D::Guards| !b.inside.holds(g.as_slice()[b.guard]);
        // The end is outside a bound: the crossing of the first one violated.
        if let Some(bound) = domain.iter().find(|b| outside(b, &g1)) {
            if !outside(bound, &g0) {
                return Some(Exit {
                    guard: bound.guard,
                    lo: 0.0,
                    hi: dt,
                    at_lo: *y,
                    at_hi: *trial,
                });
            }
            // The start is already (a rounding) outside: the previous switch landed on the
            // boundary. If the path enters the mode before leaving it, the exit lies after the
            // guard's inner extremum; otherwise the mode is passed through at once.
            let entered = self.extremum_inside(mode, bound, y, half, from, dt, trial);
            return Some(match entered {
                Some((tau, at)) => Exit {
                    guard: bound.guard,
                    lo: tau,
                    hi: dt,
                    at_lo: at,
                    at_hi: *trial,
                },
                None => Exit {
                    guard: bound.guard,
                    lo: 0.0,
                    hi: dt,
                    at_lo: *y,
                    at_hi: *trial,
                },
            });
        }
        // The end is inside: a guard that turned back may have left and re-entered (grazing).
        let grazed = domain
            .iter()
            .filter_map(|b| {
                let peak = self.peak(mode, b, y, half, from, dt, trial)?;
                let outward = b.inside.outward();
                (outward * peak.1 > 0.0).then_some((b, peak.0))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let (bound, tau) = grazed;
        let at = self.rk4(Field::Mode(mode), *y, tau, self.stages(half, from, tau));
        self.charge(1);
        if !outside(bound, &D::guards(p, &at.y)) {
            return None; // the interpolant overshot: the step's path stays inside
        }
        Some(Exit {
            guard: bound.guard,
            lo: 0.0,
            hi: tau,
            at_lo: *y,
            at_hi: at,
        })
    }

    /// The extremum of bound `b`'s guard over the piece, from the cubic Hermite interpolant of
    /// its values and rates at both ends: (time into the piece, interpolated value), when the
    /// rate turns from outward to inward (a maximum towards the outside).
    #[allow(clippy::too_many_arguments)]
    fn peak(
        &self,
        mode: D::Mode,
        b: &Bound,
        y: &Flow<D::State, T>,
        half: usize,
        from: f64,
        dt: f64,
        trial: &Flow<D::State, T>,
    ) -> Option<(f64, f64)> {
        let s = b.inside.outward();
        let (g0, r0, g1, r1) = self.guard_ends(mode, b.guard, y, half, from, dt, trial);
        if !(s * r0 > 0.0 && s * r1 < 0.0) {
            return None;
        }
        let u = hermite_extremum(g0, r0 * dt, g1, r1 * dt)?;
        Some((u * dt, hermite(g0, r0 * dt, g1, r1 * dt, u)))
    }

    /// After a switch that left `y` a rounding outside `b`: where the piece is deepest inside
    /// (the extremum of the interpolant with the rate turning from inward to outward), if an
    /// RK4 step there confirms it is inside: (time into the piece, state there).
    #[allow(clippy::too_many_arguments)]
    fn extremum_inside(
        &self,
        mode: D::Mode,
        b: &Bound,
        y: &Flow<D::State, T>,
        half: usize,
        from: f64,
        dt: f64,
        trial: &Flow<D::State, T>,
    ) -> Option<(f64, Flow<D::State, T>)> {
        let s = b.inside.outward();
        let (g0, r0, g1, r1) = self.guard_ends(mode, b.guard, y, half, from, dt, trial);
        if !(s * r0 < 0.0 && s * r1 > 0.0) {
            return None;
        }
        let tau = hermite_extremum(g0, r0 * dt, g1, r1 * dt)? * dt;
        let at = self.rk4(Field::Mode(mode), *y, tau, self.stages(half, from, tau));
        self.charge(1);
        let g = D::guards(&self.system.params, &at.y).as_slice()[b.guard];
        b.inside.holds(g).then_some((tau, at))
    }

    /// A guard's value and rate at both ends of a piece.
    #[allow(clippy::too_many_arguments)]
    fn guard_ends(
        &self,
        mode: D::Mode,
        guard: usize,
        y: &Flow<D::State, T>,
        half: usize,
        from: f64,
        dt: f64,
        trial: &Flow<D::State, T>,
    ) -> (f64, f64, f64, f64) {
        let p = &self.system.params;
        let (start, end) = (
            self.stage_after(half, from),
            self.stage_after(half, from + dt),
        );
        (
            D::guards(p, &y.y).as_slice()[guard],
            D::guard_rates(p, mode, start, &y.y).as_slice()[guard],
            D::guards(p, &trial.y).as_slice()[guard],
            D::guard_rates(p, mode, end, &trial.y).as_slice()[guard],
        )
    }

    /// The crossing of `exit`'s guard on the piece from `y` in `mode`, inside its bracket.
    fn find_crossing(
        &self,
        mode: D::Mode,
        y: &Flow<D::State, T>,
        half: usize,
        from: f64,
        exit: Exit<Flow<D::State, T>>,
    ) -> Crossing<Flow<D::State, T>> {
        let p = &self.system.params;
        let guard = exit.guard;
        let evaluations = Cell::new(0u64);
        // Every trial step starts at the piece's start: its first stage is computed once.
        let start = self.stage_after(half, from);
        let step_to = |tau: f64| {
            evaluations.set(evaluations.get() + 1);
            let stages = [
                start,
                self.stage_after(half, from + 0.5 * tau),
                self.stage_after(half, from + tau),
            ];
            self.rk4(Field::Mode(mode), *y, tau, stages)
        };
        let crossing = locate_crossing(
            (exit.lo, exit.at_lo),
            (exit.hi, exit.at_hi),
            |s: &Flow<D::State, T>| D::guards(p, &s.y).as_slice()[guard],
            |s: &Flow<D::State, T>| {
                // The rate is only the Newton slope: the stage at the piece's start is close.
                D::guard_rates(p, mode, start, &s.y).as_slice()[guard]
            },
            step_to,
            D::guard_scale(p, guard),
        );
        self.charge(evaluations.get());
        crossing
    }
}

/// The state and its tangents' derivatives in bound field `field`.
#[inline(always)]
pub(crate) fn derivative_in<D: Declaration, T: Tangents<D::State>>(
    field: &D::Field,
    stage: D::Stage,
    y: &Flow<D::State, T>,
) -> Flow<D::State, T> {
    Flow {
        y: D::flow(field, stage, &y.y),
        tangents: y
            .tangents
            .map(|dy| D::jacobian_times(field, stage, &y.y, dy)),
    }
}

/// One classical RK4 step of length `dt` from `y`, `derivative` taken at the stage coefficients
/// of its start, middle and end: its end, and the states of its second to fourth stages. The
/// single kernel and the ensemble's lanes both step through it, so their arithmetic is one.
#[inline(always)]
pub(crate) fn rk4_step<S: Vector, T: Tangents<S>, St: Copy>(
    y: &Flow<S, T>,
    dt: f64,
    stages: [St; 3],
    derivative: impl Fn(St, &Flow<S, T>) -> Flow<S, T>,
) -> (Flow<S, T>, [Flow<S, T>; 3]) {
    let half = 0.5 * dt;
    let k1 = derivative(stages[0], y);
    let y2 = y.along(&k1, half);
    let k2 = derivative(stages[1], &y2);
    let y3 = y.along(&k2, half);
    let k3 = derivative(stages[1], &y3);
    let y4 = y.along(&k3, dt);
    let k4 = derivative(stages[2], &y4);
    let end = y.along(&Flow::rk4_sum(&k1, &k2, &k3, &k4), dt / 6.0);
    (end, [y2, y3, y4])
}

/// Rescale the tangent vectors by a common exact power of two when their largest component
/// leaves [2^-64, 2^64]: the Lyapunov vector and the state-transition matrix (whose scale is
/// reported with it) stay finite however long the step. Then flush to 0 every component below
/// 2^-600, at least 2^-536 times the largest, far below its rounding: left alone it can decay
/// into the subnormals (in free flight δv decays like e^(-2ξt) while δx stays) and make every
/// sub-step about 10 times slower.
#[inline(always)]
pub(crate) fn renormalise<S: Vector, T: Tangents<S>>(lyapunov: &mut Lyapunov, tangents: &mut T) {
    if T::COUNT == 0 {
        return;
    }
    // Both tests at once, on the magnitudes' bits (ordered as the magnitudes are): a zero
    // wraps to the top of `tiniest`, so exact zeros pass.
    let (mut largest, mut tiniest) = (0u64, u64::MAX);
    for tangent in tangents.vectors() {
        for t in tangent.as_slice() {
            let magnitude = t.to_bits() & !SIGN_BIT;
            largest = largest.max(magnitude);
            tiniest = tiniest.min(magnitude.wrapping_sub(1));
        }
    }
    if largest.wrapping_sub(BELOW_BITS) <= ABOVE_BITS - BELOW_BITS && tiniest >= FLUSH_BITS - 1 {
        return;
    }
    renormalise_slow(lyapunov, tangents, f64::from_bits(largest));
}

#[cold]
#[inline(never)]
fn renormalise_slow<S: Vector, T: Tangents<S>>(
    lyapunov: &mut Lyapunov,
    tangents: &mut T,
    largest: f64,
) {
    if !largest.is_finite() {
        return; // the step's finiteness check reports it
    }
    if largest != 0.0 && !(RENORMALISE_BELOW..=RENORMALISE_ABOVE).contains(&largest) {
        // Divide by 2^e exactly, e the binary exponent of the largest component, in two
        // halves: 2^-e alone is 0 for a component in the top binade (e = 1023).
        let exponent = ((largest.to_bits() >> 52) & 0x7ff) as i64 - 1023;
        let first = exponent / 2;
        let scales = [first, exponent - first].map(|e| f64::from_bits(((1023 - e) as u64) << 52));
        for t in tangents.vectors_mut() {
            for c in t.as_mut_slice() {
                *c = *c * scales[0] * scales[1];
            }
        }
        lyapunov.tangent_exponent += exponent;
    }
    // After the rescaling: a tiny vector is rescaled, not flushed.
    for t in tangents.vectors_mut() {
        for c in t.as_mut_slice() {
            if c.abs() < FLUSH_BELOW {
                *c = 0.0;
            }
        }
    }
}

/// The cubic Hermite interpolant on [0, 1] with values g0, g1 and slopes m0, m1 (per unit of u).
fn hermite(g0: f64, m0: f64, g1: f64, m1: f64, u: f64) -> f64 {
    let (u2, u3) = (u * u, u * u * u);
    (2.0 * u3 - 3.0 * u2 + 1.0) * g0
        + (u3 - 2.0 * u2 + u) * m0
        + (-2.0 * u3 + 3.0 * u2) * g1
        + (u3 - u2) * m1
}

/// The zero in (0, 1) of the interpolant's derivative when its end slopes m0, m1 have opposite
/// signs (there is then exactly one).
fn hermite_extremum(g0: f64, m0: f64, g1: f64, m1: f64) -> Option<f64> {
    // p'(u) = a·u² + b·u + c with p'(0) = m0, p'(1) = m1.
    let a = 6.0 * (g0 - g1) + 3.0 * (m0 + m1);
    let b = 6.0 * (g1 - g0) - 4.0 * m0 - 2.0 * m1;
    let c = m0;
    if (m0 * m1).partial_cmp(&0.0) != Some(Ordering::Less) {
        return None;
    }
    // The root where p' changes sign between 0 and 1, in the form without cancellation.
    let root = if a.abs() <= 1e-12 * (b.abs() + c.abs()) {
        -c / b
    } else {
        let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
        let q = -0.5 * (b + b.signum() * disc);
        let (r1, r2) = (q / a, c / q);
        if (0.0..=1.0).contains(&r1) && !(0.0..=1.0).contains(&r2) {
            r1
        } else if (0.0..=1.0).contains(&r2) && !(0.0..=1.0).contains(&r1) {
            r2
        } else {
            // Both (or neither, by rounding) in [0, 1]: the one where the slope's sign changes.
            let slope = |u: f64| (a * u + b) * u + c;
            [r1, r2]
                .into_iter()
                .filter(|r| r.is_finite())
                .min_by(|x, y| slope(*x).abs().total_cmp(&slope(*y).abs()))?
        }
    };
    root.is_finite().then_some(root.clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hermite_extremum_of_a_parabola_is_exact() {
        // g(t) = -1e-4 + 0.1 t - 0.5 t² over t in [0, 0.8]: peak at t = 0.1, g = 0.0049.
        let g = |t: f64| -1e-4 + 0.1 * t - 0.5 * t * t;
        let r = |t: f64| 0.1 - t;
        let dt = 0.8;
        let u = hermite_extremum(g(0.0), r(0.0) * dt, g(dt), r(dt) * dt).unwrap();
        assert!((u * dt - 0.1).abs() < 1e-14, "{}", u * dt);
        let peak = hermite(g(0.0), r(0.0) * dt, g(dt), r(dt) * dt, u);
        assert!((peak - 0.0049).abs() < 1e-15, "{peak}");
        // No turn, no extremum.
        assert!(hermite_extremum(0.0, 1.0, 1.0, 1.0).is_none());
    }
}
