//! The fixed-step Co-Simulation driver shared by every piecewise-smooth model: classical RK4 on
//! the grid t_k = t_start + k·h, each sub-step integrated on one smooth branch of the right-hand
//! side and split where the state crosses into another branch's region (the crossing located by
//! `locate_crossing`), which keeps the scheme 4th order across the kinks.
//!
//! * Time is `cycles·cycle + phase·h + offset` from t_start (a cycle is `steps_per_cycle`
//!   sub-steps: a mesh period for GearPair, one sub-step for GearPairTorsional), never a running
//!   sum.
//! * The time-dependent coefficients of a stage come from the system (`stage_on_grid` at the
//!   stage times of whole sub-steps, which a model can tabulate; `stage_after` off the grid).
//! * Any target is reached by whole sub-steps plus partial ones: an off-grid target gets a
//!   partial step, and the next advance first completes that sub-step, so results at grid points
//!   do not depend on how the master chops the time axis.
//! * With `STOP`, the advance ends at the first located crossing strictly inside the interval
//!   (FMI 3.0 early return): the state is the one at the crossing, on the new branch.

use crate::numerics::grid::{grid_steps, locate_crossing, GridPoint};
use std::fmt::Debug;

/// At most this many branch switches are resolved inside one sub-step; past it (a grazing orbit
/// chattering on a boundary) the rest of the sub-step is taken with the kinked right-hand side.
pub const MAX_SWITCHES_PER_STEP: usize = 8;

/// A vector that RK4 can combine: the integrated state and whatever is integrated with it.
pub trait Vector: Copy {
    /// self + s·k, component by component.
    fn along(&self, k: &Self, s: f64) -> Self;
    /// k1 + 2·(k2 + k3) + k4, component by component.
    fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self;
}

/// Which right-hand side a stage evaluates: the true, kinked one, or one smooth branch of it
/// extended to all states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Field<B> {
    Kinked,
    Branch(B),
}

/// A piecewise-smooth ODE as the driver integrates it.
pub trait System {
    type Y: Vector + Debug + PartialEq;
    /// The smooth branches (regions of the state space).
    type Branch: Copy + PartialEq + Debug;
    /// The time-dependent coefficients at one stage time.
    type Stage: Copy;
    /// Accumulators carried along (renormalisation exponents, work integrals).
    type Extra: Copy + PartialEq + Debug;

    /// Split sub-steps at branch crossings? Otherwise every stage uses the kinked field.
    fn locates(&self) -> bool;
    /// The coefficients at t = cycle start + half·h/2, for half in 0..=2·steps_per_cycle.
    fn stage_on_grid(&self, half: usize) -> Self::Stage;
    /// The coefficients `dt` after grid stage `half` (0 ≤ dt ≤ h).
    fn stage_after(&self, half: usize, dt: f64) -> Self::Stage;
    fn derivative(&self, field: Field<Self::Branch>, stage: Self::Stage, y: &Self::Y) -> Self::Y;
    fn branch_of(&self, y: &Self::Y) -> Self::Branch;
    /// Leaving `from` towards the region of `to`: the boundary crossed and the branch entered.
    fn exit(&self, from: Self::Branch, to: Self::Branch) -> (f64, Self::Branch);
    /// The signed distance of `y` from `boundary`, its time derivative, and the scale of the
    /// crossing search's tolerance.
    fn gap(&self, y: &Self::Y, boundary: f64) -> f64;
    fn gap_rate(&self, y: &Self::Y) -> f64;
    fn gap_scale(&self, boundary: f64) -> f64;
    /// After every sub-step, whole or partial, from `before` to `after`.
    fn after_sub_step(&self, extra: &mut Self::Extra, before: &Self::Y, after: &mut Self::Y);
    /// At every grid point reached; `time` computes its time.
    fn at_grid_point(&self, extra: &mut Self::Extra, y: &Self::Y, time: impl Fn() -> f64);
    /// At the end of every cycle (t = t_start + k·cycle), after `at_grid_point`.
    fn at_cycle_end(&mut self, _extra: &Self::Extra, _y: &Self::Y, _time: f64) {}
}

/// Grid geometry: fixed for the lifetime of a driver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    pub t_start: f64,
    /// Sub-step length h.
    pub h: f64,
    /// Length of one cycle of `steps_per_cycle` sub-steps (computed by the model, e.g. 2π/ω).
    pub cycle: f64,
    pub steps_per_cycle: u32,
}

impl Clock {
    fn time_of(&self, cycles: u64, phase_steps: f64, offset: f64) -> f64 {
        self.t_start + cycles as f64 * self.cycle + phase_steps * self.h + offset
    }
}

/// Everything that changes while integrating: enough to continue bit for bit.
pub struct Point<S: System> {
    pub y: S::Y,
    /// The branch the located integration is on.
    pub branch: S::Branch,
    /// Whole cycles since t_start, the sub-step inside the cycle, and the time past that grid
    /// point in [0, h) (non-zero only after an off-grid target or a stop at a crossing).
    pub cycles: u64,
    pub phase: u32,
    pub offset: f64,
    pub extra: S::Extra,
}

// By hand, not derived: a derive would require the system itself to be Copy.
impl<S: System> Clone for Point<S> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<S: System> Copy for Point<S> {}

impl<S: System> PartialEq for Point<S> {
    fn eq(&self, other: &Self) -> bool {
        self.y == other.y
            && self.branch == other.branch
            && self.cycles == other.cycles
            && self.phase == other.phase
            && self.offset.to_bits() == other.offset.to_bits()
            && self.extra == other.extra
    }
}

impl<S: System> Debug for Point<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Point")
            .field("y", &self.y)
            .field("branch", &self.branch)
            .field("cycles", &self.cycles)
            .field("phase", &self.phase)
            .field("offset", &self.offset)
            .field("extra", &self.extra)
            .finish()
    }
}

/// How an advance ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrival {
    Target,
    /// Stopped at a located crossing (only with `STOP`).
    Crossing,
}

pub struct Driver<S: System> {
    pub system: S,
    pub clock: Clock,
    pub now: Point<S>,
}

impl<S: System> Driver<S> {
    /// A driver at t_start with state `y` on the branch of its region.
    pub fn new(system: S, clock: Clock, y: S::Y, extra: S::Extra) -> Driver<S> {
        let branch = system.branch_of(&y);
        let mut driver = Driver {
            system,
            clock,
            now: Point {
                y,
                branch,
                cycles: 0,
                phase: 0,
                offset: 0.0,
                extra,
            },
        };
        driver.arrived_at_grid_point();
        driver
    }

    pub fn time(&self) -> f64 {
        self.clock
            .time_of(self.now.cycles, self.now.phase as f64, self.now.offset)
    }

    /// The current position on the grid.
    pub fn grid_point(&self) -> GridPoint {
        GridPoint {
            steps: self.now.cycles * self.clock.steps_per_cycle as u64 + self.now.phase as u64,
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

    /// The stage coefficients at the current instant.
    pub fn stage_now(&self) -> S::Stage {
        self.system
            .stage_after(2 * self.now.phase as usize, self.now.offset)
    }

    /// Run the grid-point hook at the current position (after the caller changed what it reads).
    pub fn arrived_at_grid_point(&mut self) {
        let mut now = self.now;
        self.arrive(&mut now);
        self.now = now;
    }

    /// The grid-point hook at grid point `now`.
    #[inline(always)]
    fn arrive(&self, now: &mut Point<S>) {
        let clock = self.clock;
        let (cycles, phase) = (now.cycles, now.phase as f64);
        let time = move || clock.time_of(cycles, phase, 0.0);
        self.system.at_grid_point(&mut now.extra, &now.y, time);
    }

    /// Integrate to grid position `target` (a target at or before the current position does
    /// nothing); with `STOP`, end early at the first located crossing.
    pub fn advance_to<const STOP: bool>(&mut self, target: GridPoint) -> Arrival {
        if self.system.locates() {
            self.advance::<true, STOP>(target)
        } else {
            self.advance::<false, STOP>(target)
        }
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
            if self.partial_step::<LOCATE, STOP>(here.offset, end) == Arrival::Crossing {
                return Arrival::Crossing;
            }
            if target.steps == here.steps {
                return Arrival::Target;
            }
        }
        let whole_steps = target.steps - self.grid_point().steps;
        if self.whole_steps::<LOCATE, STOP>(whole_steps) == Arrival::Crossing {
            return Arrival::Crossing;
        }
        if target.offset > 0.0 {
            return self.partial_step::<LOCATE, STOP>(0.0, target.offset);
        }
        Arrival::Target
    }

    fn next_grid_point(&mut self) {
        self.now.offset = 0.0;
        self.now.phase += 1;
        if self.now.phase == self.clock.steps_per_cycle {
            self.end_cycle();
        } else {
            self.arrived_at_grid_point();
        }
    }

    /// The grid point that ends a cycle, reached with `phase == steps_per_cycle`.
    fn end_cycle(&mut self) {
        self.now.phase = 0;
        self.now.cycles += 1;
        self.arrived_at_grid_point();
        let time = self.clock.time_of(self.now.cycles, 0.0, 0.0);
        self.system.at_cycle_end(&self.now.extra, &self.now.y, time);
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
    /// through memory: a store and a reload on the loop-carried x/v dependency chain.
    fn whole_steps<const LOCATE: bool, const STOP: bool>(&mut self, count: u64) -> Arrival {
        let h = self.clock.h;
        let steps_per_cycle = self.clock.steps_per_cycle;
        let mut left = count;
        while left > 0 {
            let run = left.min(u64::from(steps_per_cycle - self.now.phase));
            left -= run;
            let mut now = self.now;
            for _ in 0..run {
                let j = 2 * now.phase as usize;
                let stages = [j, j + 1, j + 2].map(|i| self.system.stage_on_grid(i));
                let stopped = self.step::<LOCATE, STOP>(&mut now, j, 0.0, h, stages);
                if STOP {
                    if let Some(offset) = stopped {
                        self.now = now;
                        return self.stopped_at(offset);
                    }
                }
                now.phase += 1;
                if now.phase < steps_per_cycle {
                    self.arrive(&mut now);
                }
            }
            self.now = now;
            if self.now.phase == steps_per_cycle {
                self.end_cycle();
            }
        }
        Arrival::Target
    }

    /// A sub-step from `from` to `to` (both offsets past the current grid point, to ≤ h).
    fn partial_step<const LOCATE: bool, const STOP: bool>(
        &mut self,
        from: f64,
        to: f64,
    ) -> Arrival {
        let j = 2 * self.now.phase as usize;
        let stages = [from, 0.5 * (from + to), to].map(|offset| self.system.stage_after(j, offset));
        let mut now = self.now;
        let stopped = self.step::<LOCATE, STOP>(&mut now, j, from, to - from, stages);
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
        Arrival::Target
    }

    /// One sub-step of `now` of length `dt` starting `from` past grid stage `half`; Some(offset
    /// of the crossing) when it stopped at one.
    #[inline(always)]
    fn step<const LOCATE: bool, const STOP: bool>(
        &mut self,
        now: &mut Point<S>,
        half: usize,
        from: f64,
        dt: f64,
        stages: [S::Stage; 3],
    ) -> Option<f64> {
        let before = now.y;
        let (mut y, stopped) = if LOCATE {
            let trial = self.rk4(Field::Branch(now.branch), before, dt, stages);
            if self.system.branch_of(&trial) == now.branch {
                (trial, None)
            } else {
                self.now.y = before;
                self.now.branch = now.branch;
                let stopped = self.split_now::<STOP>(half, from, dt, stages);
                now.branch = self.now.branch;
                (self.now.y, stopped)
            }
        } else {
            (self.rk4(Field::Kinked, before, dt, stages), None)
        };
        self.system.after_sub_step(&mut now.extra, &before, &mut y);
        now.y = y;
        stopped
    }

    /// One classical RK4 step of length `dt` with the coefficients at its start, middle and end.
    #[inline(always)]
    fn rk4(&self, field: Field<S::Branch>, y: S::Y, dt: f64, stages: [S::Stage; 3]) -> S::Y {
        let system = &self.system;
        let half = 0.5 * dt;
        let k1 = system.derivative(field, stages[0], &y);
        let k2 = system.derivative(field, stages[1], &y.along(&k1, half));
        let k3 = system.derivative(field, stages[1], &y.along(&k2, half));
        let k4 = system.derivative(field, stages[2], &y.along(&k3, dt));
        y.along(&S::Y::rk4_sum(&k1, &k2, &k3, &k4), dt / 6.0)
    }

    /// The stages of a (part of a) sub-step from `from` of length `dt` past grid stage `half`.
    #[inline(always)]
    fn stages(&self, half: usize, from: f64, dt: f64) -> [S::Stage; 3] {
        [from, from + 0.5 * dt, from + dt].map(|offset| self.system.stage_after(half, offset))
    }

    /// The slow path of `step`, whose trial step left its region: the sub-step from `self.now`
    /// (y and branch) split at the located crossings, its end left there.
    ///
    /// Out of line, and handed its state through the driver's own point rather than as
    /// arguments or a return value (it even recomputes the trial step): a state passed by value
    /// to an out-of-line call (the crossing search) or returned through a slot gave LLVM a home
    /// for it in memory, which the fast path used too, paying a store and a reload on its x/v
    /// dependency chain at every sub-step.
    #[cold]
    #[inline(never)]
    fn split_now<const STOP: bool>(
        &mut self,
        half: usize,
        from: f64,
        dt: f64,
        stages: [S::Stage; 3],
    ) -> Option<f64> {
        let (y, mut branch) = (self.now.y, self.now.branch);
        let trial = self.rk4(Field::Branch(branch), y, dt, stages);
        let (end, stopped) = self.split_step::<STOP>(&mut branch, y, half, from, dt, trial);
        self.now.y = end;
        self.now.branch = branch;
        stopped
    }

    /// The sub-step from `y` on branch `current` whose trial step on it ended at `trial`, split
    /// at each located crossing (and `current` moved along).
    #[inline(always)]
    fn split_step<const STOP: bool>(
        &self,
        current: &mut S::Branch,
        mut y: S::Y,
        half: usize,
        mut from: f64,
        mut remaining: f64,
        mut trial: S::Y,
    ) -> (S::Y, Option<f64>) {
        for _ in 0..MAX_SWITCHES_PER_STEP {
            let branch = *current;
            let landed = self.system.branch_of(&trial);
            if landed == branch {
                return (trial, None);
            }
            let (boundary, next) = self.system.exit(branch, landed);
            let (elapsed, at_switch) = self.find_crossing(
                y,
                Field::Branch(branch),
                half,
                from,
                remaining,
                boundary,
                trial,
            );
            y = at_switch;
            from += elapsed;
            remaining -= elapsed;
            *current = next;
            if STOP && elapsed > 0.0 {
                return (y, Some(from));
            }
            let stages = self.stages(half, from, remaining);
            trial = self.rk4(Field::Branch(next), y, remaining, stages);
        }
        // Chattering on a boundary: finish with the kinked field and trust the end's region.
        let stages = self.stages(half, from, remaining);
        let end = self.rk4(Field::Kinked, y, remaining, stages);
        *current = self.system.branch_of(&end);
        (end, None)
    }

    /// The step length in (0, dt] at which the RK4 step on `field` from `y` reaches `boundary`,
    /// and the state there.
    #[allow(clippy::too_many_arguments)]
    fn find_crossing(
        &self,
        y: S::Y,
        field: Field<S::Branch>,
        half: usize,
        from: f64,
        dt: f64,
        boundary: f64,
        end: S::Y,
    ) -> (f64, S::Y) {
        let step_to = |tau: f64| -> S::Y {
            let stages = [from, from + 0.5 * tau, from + tau]
                .map(|offset| self.system.stage_after(half, offset));
            self.rk4(field, y, tau, stages)
        };
        locate_crossing(
            y,
            end,
            dt,
            |s| self.system.gap(s, boundary),
            |s| self.system.gap_rate(s),
            step_to,
            self.system.gap_scale(boundary),
        )
    }
}
