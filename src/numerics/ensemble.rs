//! Many trajectories of one declaration in lockstep: the lanes of the ensemble FMU. They share
//! the sub-step grid (omega and stepsPerPeriod) and the time basis; each has its own parameters,
//! mode, tangent vector and Poincaré records.
//!
//! Every active lane takes exactly the single driver's arithmetic, so each lane equals the
//! single FMU started with the same values bit for bit: its trial steps are computed for a chunk
//! of lanes (`lockstep::WIDE`, then `lockstep::NARROW` for those left) in one loop over the
//! lanes (independent dependency chains that the compiler interleaves in vector registers), and
//! a lane whose sub-step holds a mode change takes the single driver's slow path on its own, while the others go on. An inactive lane is not integrated:
//! its state waits, and it goes on from there when activated again.

use crate::core::model::{Declaration, TimeBasis};
use crate::core::vector::{Flow, Tangents, Vector};
use crate::numerics::cosim::{transition_of, unit_tangents, LastStep, Transition};
use crate::numerics::events::settle;
use crate::numerics::fixed_step::{
    log_norm, Arrival, Cells, Clock, FlowInMode, Kernel, Point, Sections, System,
};
use crate::numerics::grid::GridPoint;
use crate::numerics::lockstep::{self, Lockstep};

pub struct Lanes<D: Declaration> {
    /// The distinct time bases of the lanes (one unless their phases differ) and each lane's.
    pub times: Vec<D::Time>,
    pub time_of_lane: Vec<usize>,
    pub clock: Clock,
    pub systems: Vec<System<D>>,
    pub points: Vec<Point<D, D::Tangents>>,
    pub active: Vec<bool>,
    pub sections: Vec<Sections>,
    /// Sub-steps between two records (a divisor of the cycle's): the cycle's by default, so
    /// that the records are the period ends.
    steps_per_record: u32,
    cells: Vec<Cells<D, D::Tangents>>,
    /// Where every lane is on the grid (inactive ones too).
    position: GridPoint,
    last_steps: Vec<Option<LastStep<D>>>,
    /// The stage tables of the lockstep chunks, by width and chunk (each checks that it still
    /// serves its chunk's lanes and parameters).
    wide_tables: StageTables<D, { lockstep::WIDE }>,
    narrow_tables: StageTables<D, { lockstep::NARROW }>,
    /// The lockstep chunks' hot loop, compiled for the CPU at hand.
    hot_loop: lockstep::HotLoop<D>,
}

/// The stage tables of a width's lockstep chunks, by chunk.
type StageTables<D, const W: usize> = Vec<Option<lockstep::StageTable<D, W>>>;

impl<D: Lockstep> Lanes<D> {
    /// Lanes at t_start, each with its system and its start (flow, mode), recording up to
    /// `capacity` Poincaré points per advance.
    pub fn new(
        times: Vec<D::Time>,
        time_of_lane: Vec<usize>,
        clock: Clock,
        systems: Vec<System<D>>,
        starts: Vec<FlowInMode<D, D::Tangents>>,
        capacity: usize,
        hot_loop: lockstep::HotLoop<D>,
    ) -> Lanes<D> {
        let mut lanes = Lanes {
            times,
            time_of_lane,
            clock,
            cells: starts
                .iter()
                .map(|&(flow, mode)| Cells::new(flow, mode))
                .collect(),
            points: starts
                .iter()
                .map(|&(flow, mode)| Point::at_start(flow, mode, clock.t_start))
                .collect(),
            active: vec![true; systems.len()],
            sections: (0..systems.len())
                .map(|_| Sections::new(capacity, D::State::LEN))
                .collect(),
            last_steps: vec![None; systems.len()],
            steps_per_record: clock.steps_per_cycle,
            wide_tables: Vec::new(),
            narrow_tables: Vec::new(),
            hot_loop,
            systems,
            position: GridPoint {
                steps: 0,
                offset: 0.0,
            },
        };
        for lane in 0..lanes.len() {
            let mut now = lanes.points[lane];
            lanes.kernel(lane).arrive(&mut now);
            lanes.points[lane] = now;
        }
        lanes
    }

    /// Lanes started as single simulators with these values would be (`cosim::Sim::start`),
    /// their lockstep chunks run by `hot_loop` (`lockstep::whole_steps` or its AVX2 copy: the
    /// same bits); every lane's grid values (cycle, sub-steps, the time basis) must be the first
    /// lane's.
    pub fn start(
        values: &[Vec<f64>],
        t_start: f64,
        capacity: usize,
        hot_loop: lockstep::HotLoop<D>,
    ) -> Lanes<D> {
        let first = &values[0];
        let (cycle, steps) = D::grid(first);
        let clock = Clock::new(t_start, cycle, steps);
        // Lanes whose time bases are equal (the same phase phi) share one.
        let mut times: Vec<D::Time> = Vec::new();
        let time_of_lane: Vec<usize> = values
            .iter()
            .map(|v| {
                let time = D::time_basis(v, steps, t_start);
                times.iter().position(|t| *t == time).unwrap_or_else(|| {
                    times.push(time);
                    times.len() - 1
                })
            })
            .collect();
        let starts = values
            .iter()
            .zip(&time_of_lane)
            .map(|(v, &basis)| {
                let p = D::params(v);
                let y = D::initial(v);
                let mode = D::initial_mode(&p, D::stage(&p, times[basis].at(t_start)), &y);
                let tangents = unit_tangents::<D>();
                (Flow { y, tangents }, mode)
            })
            .collect();
        let systems = values
            .iter()
            .map(|v| System {
                params: D::params(v),
                locates: D::locates(v),
                lyapunov_start: D::SERVICES.lyapunov_start.map(|row| v[row]),
            })
            .collect();
        Lanes::new(
            times,
            time_of_lane,
            clock,
            systems,
            starts,
            capacity,
            hot_loop,
        )
    }

    /// Record `per_cycle` evenly spaced grid points per cycle instead of the cycle ends only
    /// (the last of them is the cycle's end); `per_cycle` must divide the sub-steps of a cycle,
    /// so that the records stay on the grid.
    pub fn record_per_cycle(&mut self, per_cycle: u32) -> Result<(), String> {
        let steps = self.clock.steps_per_cycle;
        if per_cycle == 0 || !steps.is_multiple_of(per_cycle) {
            return Err(format!(
                "does not divide the {steps} sub-steps of a mesh period (stepsPerPeriod): \
                 choose a divisor of {steps}"
            ));
        }
        self.steps_per_record = steps / per_cycle;
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    pub fn grid_point(&self) -> GridPoint {
        self.position
    }

    /// The grid position of time `t` (as a single driver on this grid finds it).
    pub fn clock_grid_point(&self, t: f64) -> GridPoint {
        let (steps, on_grid) =
            crate::numerics::grid::grid_steps(t, self.clock.t_start, self.clock.h);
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

    pub fn time(&self) -> f64 {
        let n = self.clock.steps_per_cycle as u64;
        let GridPoint { steps, offset } = self.position;
        self.clock.time_of(steps / n, (steps % n) as f64, offset)
    }

    fn kernel(&self, lane: usize) -> Kernel<'_, D, D::Tangents> {
        let time = &self.times[self.time_of_lane[lane]];
        Kernel::new(&self.systems[lane], time, self.clock, &self.cells[lane])
    }

    /// The phase of the time-dependent terms at the current instant, for lane `lane`.
    pub fn phase_now(&self, lane: usize) -> <D::Time as TimeBasis>::Phase {
        let step = (self.position.steps % self.clock.steps_per_cycle as u64) as usize;
        self.times[self.time_of_lane[lane]].after(2 * step, self.position.offset)
    }

    /// Lane `lane`'s running largest Lyapunov exponent (0 before its accumulation starts).
    pub fn lyapunov(&self, lane: usize) -> f64 {
        let point = &self.points[lane];
        let lyapunov = &point.lyapunov;
        let elapsed = self.time() - lyapunov.time;
        match point.flow.tangents.vectors().first() {
            Some(v) if lyapunov.started && elapsed > 0.0 => {
                (log_norm(v, lyapunov.tangent_exponent) - lyapunov.log_norm) / elapsed
            }
            _ => 0.0,
        }
    }

    /// Lane `lane`'s tunable values changed between steps (as `cosim::Sim::update` for one
    /// simulator): its parameters, the mode settled at its state, the Lyapunov start.
    pub fn update(&mut self, lane: usize, values: &[f64]) {
        let next = D::params(values);
        let phase = self.phase_now(lane);
        let system = &mut self.systems[lane];
        let point = &mut self.points[lane];
        // As `Sim::update`: a tunable value can switch the location on or off.
        system.locates = D::locates(values);
        if next != system.params {
            system.params = next;
            let jump = settle::<D>(&next, D::stage(&next, phase), &point.flow.y, point.mode);
            point.mode = jump.mode;
            if let Some(y) = jump.reset {
                point.flow.y = y;
            }
        }
        let start = D::SERVICES.lyapunov_start.map(|row| values[row]);
        if start != system.lyapunov_start {
            system.lyapunov_start = start;
            point.lyapunov.started = false;
            if point.offset == 0.0 {
                let mut now = *point;
                self.kernel(lane).arrive(&mut now);
                self.points[lane] = now;
            }
        }
    }

    /// Put every lane at `points` and the grid at `position` (a restored FMU state): no last
    /// step, no records.
    pub fn restore(&mut self, points: Vec<Point<D, D::Tangents>>, position: GridPoint) {
        self.points = points;
        self.position = position;
        for lane in 0..self.len() {
            self.sections[lane].rows.clear();
            self.last_steps[lane] = None;
        }
    }

    /// Integrate every active lane to grid position `target` with at most `work` RK4
    /// evaluations per lane.
    pub fn advance_to(&mut self, target: GridPoint, work: u64) -> Arrival {
        let active: Vec<usize> = (0..self.len()).filter(|&l| self.active[l]).collect();
        for &lane in &active {
            self.cells[lane].work_left.set(work);
            self.cells[lane].beyond_limit.set(None);
            self.sections[lane].rows.clear();
            self.last_steps[lane] = Some(LastStep {
                start: self.points[lane],
                params: self.systems[lane].params,
                locates: self.systems[lane].locates,
                target,
                stop_at_event: false,
                end_mode: self.points[lane].mode,
            });
        }
        let arrival = self.advance(&active, target);
        let n = self.clock.steps_per_cycle as u64;
        let position = self.position;
        for lane in 0..self.len() {
            let system = &self.systems[lane];
            let point = &mut self.points[lane];
            if !self.active[lane] {
                // A waiting lane keeps its state and moves with the grid.
                point.cycles = position.steps / n;
                point.step = (position.steps % n) as u32;
                point.offset = position.offset;
                continue;
            }
            if !system.locates {
                // Plain RK4 follows no mode: report the one the states are in.
                if let Some(mode) = D::mode_of(&system.params, &point.flow.y) {
                    point.mode = mode;
                }
            }
            if let Some(last) = &mut self.last_steps[lane] {
                last.end_mode = point.mode;
            }
        }
        arrival
    }

    fn advance(&mut self, active: &[usize], target: GridPoint) -> Arrival {
        let here = self.position;
        if target <= here {
            return Arrival::Target;
        }
        if here.offset > 0.0 {
            let end = if target.steps == here.steps {
                target.offset
            } else {
                self.clock.h
            };
            if let Some(stop) = self.partial_step(active, here.offset, end) {
                return stop;
            }
            if target.steps == here.steps {
                return Arrival::Target;
            }
        }
        while self.position.steps < target.steps {
            let n = self.clock.steps_per_cycle as u64;
            let step = self.position.steps % n;
            // Up to the cycle's end, or the next record inside it.
            let to_record = self.steps_per_record as u64 - step % self.steps_per_record as u64;
            let run = (target.steps - self.position.steps).min(to_record);
            if let Some(stop) = self.whole_steps(active, step as u32, run as u32) {
                return stop;
            }
        }
        if target.offset > 0.0 {
            if let Some(stop) = self.partial_step(active, 0.0, target.offset) {
                return stop;
            }
        }
        Arrival::Target
    }

    /// `run` whole sub-steps from sub-step `step` of a cycle: wide chunks of active lanes with
    /// located mode changes in lockstep, then narrow chunks of those left, the others one by
    /// one.
    fn whole_steps(&mut self, active: &[usize], step: u32, run: u32) -> Option<Arrival> {
        let (lockstep, single): (Vec<usize>, Vec<usize>) = active
            .iter()
            .partition(|&&lane| lockstep::fits::<D>() && self.systems[lane].locates);
        let hot_loop = self.hot_loop;
        let rest =
            match self.chunk_steps(hot_loop.wide, |l| &mut l.wide_tables, &lockstep, step, run) {
                Ok(rest) => rest,
                Err(stop) => return Some(stop),
            };
        let rest =
            match self.chunk_steps(hot_loop.narrow, |l| &mut l.narrow_tables, rest, step, run) {
                Ok(rest) => rest,
                Err(stop) => return Some(stop),
            };
        for &lane in rest.iter().chain(&single) {
            if let Some(stop) = self.lane_steps(lane, step, run) {
                return Some(stop);
            }
        }
        self.position.steps += run as u64;
        self.position.offset = 0.0;
        self.after_move(active, step + run);
        None
    }

    /// The full chunks of `W` lanes of `lanes` through `hot_loop`, each with its stage table in
    /// `tables` (by chunk): the lanes left over, or where a chunk stopped.
    fn chunk_steps<'l, const W: usize>(
        &mut self,
        hot_loop: lockstep::ChunkLoop<D, W>,
        tables: fn(&mut Self) -> &mut StageTables<D, W>,
        lanes: &'l [usize],
        step: u32,
        run: u32,
    ) -> Result<&'l [usize], Arrival> {
        let (chunks, rest) = lanes.as_chunks::<W>();
        for (index, &chunk) in chunks.iter().enumerate() {
            if tables(self).len() <= index {
                tables(self).resize_with(index + 1, || None);
            }
            // Taken out while the kernels borrow the lanes, and put back after the run.
            let mut table = tables(self)[index].take();
            let stop = self.lockstep_steps(hot_loop, &mut table, chunk, step, run);
            tables(self)[index] = table;
            if let Some(stop) = stop {
                return Err(stop);
            }
        }
        Ok(rest)
    }

    /// A chunk of `W` lanes through `hot_loop` (`lockstep::whole_steps` or its AVX2 copy), with
    /// `table` if it still serves them (else a new one, left in `table`).
    fn lockstep_steps<const W: usize>(
        &mut self,
        hot_loop: lockstep::ChunkLoop<D, W>,
        table: &mut Option<lockstep::StageTable<D, W>>,
        chunk: [usize; W],
        step: u32,
        run: u32,
    ) -> Option<Arrival> {
        let kernels = chunk.map(|lane| self.kernel(lane));
        if kernels.iter().any(|k| k.work_left() < run as u64) {
            return Some(Arrival::OutOfWork);
        }
        let served = match table.take() {
            Some(table) if table.serves(chunk, &kernels) => table,
            _ => lockstep::StageTable::new(chunk, &kernels),
        };
        kernels.iter().for_each(|k| k.charge(run as u64));
        let mut now = chunk.map(|lane| self.points[lane]);
        let steps_per_cycle = self.clock.steps_per_cycle;
        hot_loop(lockstep::ChunkRun {
            kernels: &kernels,
            table: &served,
            now: &mut now,
            step,
            run,
            steps_per_cycle,
        });
        for (point, &lane) in now.into_iter().zip(&chunk) {
            self.points[lane] = point;
        }
        *table = Some(served);
        None
    }

    /// One lane alone, as the single driver steps it.
    fn lane_steps(&mut self, lane: usize, step: u32, run: u32) -> Option<Arrival> {
        let kernel = self.kernel(lane);
        let h = self.clock.h;
        let mut now = self.points[lane];
        let locates = self.systems[lane].locates;
        if kernel.work_left() < run as u64 {
            return Some(Arrival::OutOfWork);
        }
        kernel.charge(run as u64);
        kernel.scratch().set((now.flow, now.mode));
        for s in step..step + run {
            let j = 2 * s as usize;
            let stages = [j, j + 1, j + 2].map(|i| kernel.stage_on_grid(i));
            if locates {
                kernel.step::<true, false>(&mut now, j, 0.0, h, stages);
            } else {
                kernel.step::<false, false>(&mut now, j, 0.0, h, stages);
            }
            now.step = s + 1;
            if D::STATE_LIMITED && kernel.beyond_limit().is_some() {
                return Some(Arrival::BeyondLimit);
            }
            if now.step < self.clock.steps_per_cycle {
                kernel.arrive(&mut now);
            }
        }
        self.points[lane] = now;
        None
    }

    /// A partial sub-step from `from` to `to` for every active lane, one at a time.
    fn partial_step(&mut self, active: &[usize], from: f64, to: f64) -> Option<Arrival> {
        let j = 2 * (self.position.steps % self.clock.steps_per_cycle as u64) as usize;
        for &lane in active {
            let kernel = self.kernel(lane);
            if kernel.work_left() == 0 {
                return Some(Arrival::OutOfWork);
            }
            kernel.charge(1);
            let mut now = self.points[lane];
            kernel.scratch().set((now.flow, now.mode));
            let stages = [from, 0.5 * (from + to), to].map(|offset| kernel.stage_after(j, offset));
            if self.systems[lane].locates {
                kernel.step::<true, false>(&mut now, j, from, to - from, stages);
            } else {
                kernel.step::<false, false>(&mut now, j, from, to - from, stages);
            }
            if D::STATE_LIMITED && kernel.beyond_limit().is_some() {
                return Some(Arrival::BeyondLimit);
            }
            self.points[lane] = now;
        }
        let step = (self.position.steps % self.clock.steps_per_cycle as u64) as u32;
        if to >= self.clock.h {
            self.position.steps += 1;
            self.position.offset = 0.0;
            self.after_move(active, step + 1);
        } else {
            self.position.offset = to;
            for &lane in active {
                self.points[lane].offset = to;
            }
        }
        None
    }

    /// After a move to grid sub-step `step` of the cycle (`steps_per_cycle`: the cycle's end):
    /// the grid-point hook (idempotent: the loop ran it at the sub-steps inside the run), and
    /// at a cycle's end (and every `steps_per_record` sub-steps inside it) the records.
    fn after_move(&mut self, active: &[usize], step: u32) {
        let n = self.clock.steps_per_cycle;
        for &lane in active {
            let mut now = self.points[lane];
            now.offset = 0.0;
            if step == n {
                now.step = 0;
                now.cycles += 1;
            } else {
                now.step = step;
            }
            self.kernel(lane).arrive(&mut now);
            if step.is_multiple_of(self.steps_per_record) {
                self.sections[lane].record(&self.clock, &now);
            }
            self.points[lane] = now;
        }
    }

    /// The state-transition matrix of lane `lane`'s last step.
    pub fn transition(&self, lane: usize) -> Result<Transition, String> {
        match &self.last_steps[lane] {
            None => Ok(Transition::identity(D::State::LEN)),
            Some(last) => transition_of(
                last,
                &self.times[self.time_of_lane[lane]],
                self.clock,
                &self.points[lane].flow.y,
            ),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::models::backlash::Region;
    use crate::models::gear_pair::{
        GearPair, B, FH, LOCATE_CONTACTS, LYAPUNOV_START, PHI, STEPS_PER_PERIOD, V, X, XI,
    };
    use crate::numerics::cosim::testing::values_with;
    use crate::numerics::cosim::{Sim, SimState};
    use std::f64::consts::TAU;

    const BASELINE: lockstep::HotLoop<GearPair> = lockstep::HotLoop::BASELINE;

    /// Lanes from both paper sweeps (light and heavy load, chaotic and periodic), a grazing
    /// start, plain RK4, a late Lyapunov start and another phase phi; 12 of them.
    fn lane_values() -> Vec<Vec<f64>> {
        let mut lanes: Vec<Vec<f64>> = [0.01, 0.05, 0.11, 0.16]
            .iter()
            .flat_map(|&xi| [0.3, 0.1].map(|fh| values_with::<GearPair>(&[(XI, xi), (FH, fh)])))
            .collect();
        lanes.push(values_with::<GearPair>(&[
            (XI, 0.0),
            (FH, 0.0),
            (X, 0.4999),
            (V, 0.1),
            (B, 0.5),
        ]));
        lanes.push(values_with::<GearPair>(&[
            (XI, 0.05),
            (LOCATE_CONTACTS, 0.0),
        ]));
        lanes.push(values_with::<GearPair>(&[
            (XI, 0.03),
            (LYAPUNOV_START, 7.5 * TAU),
        ]));
        lanes.push(values_with::<GearPair>(&[(XI, 0.07), (PHI, 0.4)]));
        lanes
    }

    fn point(sim: &Sim<GearPair>) -> Point<GearPair, [[f64; 2]; 1]> {
        match sim.state() {
            SimState::Grid(p) => p,
            SimState::Exact(_) => unreachable!(),
        }
    }

    /// Three wide lockstep chunks, a narrow one and a lane left over, over many periods: light
    /// load (xi 0.05 and around, chaotic), heavy load (xi 0.11 and 0.16, periodic with
    /// contacts), a grazing start, another phase, a late Lyapunov start; every lane against its
    /// single simulator at every 25 periods.
    #[test]
    fn lockstep_chunks_equal_single_simulators_over_many_periods() {
        chunks_equal_single_simulators(BASELINE);
    }

    /// The test above with the chunks run by `hot_loop` (the ABI layer's AVX2 loop runs it too).
    pub(crate) fn chunks_equal_single_simulators(hot_loop: lockstep::HotLoop<GearPair>) {
        let mut values: Vec<Vec<f64>> = lane_values()
            .into_iter()
            .filter(|v| v[LOCATE_CONTACTS] != 0.0)
            .collect();
        for xi in [0.045, 0.05, 0.055, 0.11, 0.16] {
            values.push(values_with::<GearPair>(&[(XI, xi), (FH, 0.3)]));
        }
        // More of both loads across the sweeps' range, until the chunks are full.
        let lane_count = 3 * lockstep::WIDE + lockstep::NARROW + 1;
        for extra in 0..lane_count.saturating_sub(values.len()) {
            let (xi, fh) = (0.015 + 0.0125 * extra as f64, [0.3, 0.1][extra % 2]);
            values.push(values_with::<GearPair>(&[(XI, xi), (FH, fh)]));
        }
        values.truncate(lane_count);
        assert_eq!(values.len(), lane_count);
        let mut lanes = Lanes::<GearPair>::start(&values, 0.0, 0, hot_loop);
        let mut singles: Vec<Sim<GearPair>> = values.iter().map(|v| Sim::start(v, 0.0)).collect();
        for k in 1..=6 {
            let t = 25.0 * k as f64 * TAU;
            let target = lanes.clock_grid_point(t);
            assert_eq!(lanes.advance_to(target, u64::MAX), Arrival::Target);
            for (lane, single) in singles.iter_mut().enumerate() {
                single.advance(t, false, u64::MAX).unwrap();
                let (a, b) = (lanes.points[lane], point(single));
                assert_eq!(a, b, "lane {lane} at t = {t}");
                let bits = |f: Flow<[f64; 2], [[f64; 2]; 1]>| {
                    [f.y[0], f.y[1], f.tangents[0][0], f.tangents[0][1]].map(f64::to_bits)
                };
                assert_eq!(bits(a.flow), bits(b.flow), "lane {lane} at t = {t}");
            }
        }
        // The lanes did change mode (contacts) and the Lyapunov vectors were rescaled.
        assert!(lanes.points.iter().any(|p| p.mode != Region::Separated));
        assert!(lanes
            .points
            .iter()
            .any(|p| p.lyapunov.tangent_exponent != 0));
    }

    /// A tunable change of b to or from 0 switches a lane's contact location as it does a single
    /// simulator's (`Sim::update`): the lanes stay equal to single simulators changed alike.
    #[test]
    fn a_lane_retuned_to_or_from_zero_backlash_equals_the_single_simulator() {
        let starts: Vec<Vec<f64>> = [0.5, 0.0, 0.5, 0.0]
            .iter()
            .enumerate()
            .map(|(i, &b)| values_with::<GearPair>(&[(XI, 0.02 + 0.03 * i as f64), (B, b)]))
            .collect();
        let mut lanes = Lanes::<GearPair>::start(&starts, 0.0, 0, BASELINE);
        let mut singles: Vec<Sim<GearPair>> = starts.iter().map(|v| Sim::start(v, 0.0)).collect();
        for round in 1..=3 {
            let t = 5.0 * round as f64 * TAU;
            lanes.advance_to(lanes.clock_grid_point(t), u64::MAX);
            for (lane, single) in singles.iter_mut().enumerate() {
                single.advance(t, false, u64::MAX).unwrap();
                let (a, b) = (lanes.points[lane].flow.y, point(single).flow.y);
                assert_eq!(
                    a.map(f64::to_bits),
                    b.map(f64::to_bits),
                    "lane {lane}, round {round}"
                );
                // Swap b between 0 and 0.5 for the next round.
                let mut retuned = starts[lane].clone();
                retuned[B] = if (lane + round) % 2 == 0 { 0.5 } else { 0.0 };
                lanes.update(lane, &retuned);
                single.update(&retuned);
            }
        }
    }

    /// With 50 records per period (of 200 sub-steps) the records are every lane's points at
    /// every 4th sub-step, the single simulator's there bit for bit, through two off-grid stops
    /// too (the split sub-step of the second ends on a record); a count that does not divide
    /// the period's sub-steps is refused.
    #[test]
    fn records_inside_the_period_are_the_single_simulators_points() {
        records_equal_single_simulators(BASELINE);
    }

    /// The test above with the chunks run by `hot_loop` (the ABI layer's AVX2 loop runs it too).
    pub(crate) fn records_equal_single_simulators(hot_loop: lockstep::HotLoop<GearPair>) {
        let values = lane_values();
        let per_cycle = 50;
        let mut lanes = Lanes::<GearPair>::start(&values, 0.0, 1000, hot_loop);
        assert!(lanes.record_per_cycle(3).is_err() && lanes.record_per_cycle(0).is_err());
        lanes.record_per_cycle(per_cycle).unwrap();
        let h = TAU / values[0][STEPS_PER_PERIOD];
        let off_grid = [TAU + 2.5 * h, 2.0 * TAU + 3.5 * h];
        let mut seen = vec![Vec::new(); values.len()];
        for &t in &[off_grid[0], off_grid[1], 3.0 * TAU] {
            assert_eq!(
                lanes.advance_to(lanes.clock_grid_point(t), u64::MAX),
                Arrival::Target
            );
            for (lane, rows) in seen.iter_mut().enumerate() {
                rows.extend(lanes.sections[lane].rows.iter().cloned());
            }
        }
        for (lane, rows) in seen.iter().enumerate() {
            assert_eq!(rows.len(), 3 * per_cycle as usize, "lane {lane}");
            let mut single = Sim::<GearPair>::start(&values[lane], 0.0);
            for (k, row) in rows.iter().enumerate() {
                let t = (k + 1) as f64 * TAU / per_cycle as f64;
                assert!(
                    (row[0] - t).abs() < 1e-12,
                    "lane {lane}, record {k}: {}",
                    row[0]
                );
                for &stop in &off_grid {
                    if row[0] > stop && row[0] - stop < 4.0 * h {
                        // The single simulator stops where the lanes stopped (a split sub-step).
                        single.advance(stop, false, u64::MAX).unwrap();
                    }
                }
                single.advance(row[0], false, u64::MAX).unwrap();
                let y = point(&single).flow.y;
                assert_eq!(
                    [row[1], row[2]].map(f64::to_bits),
                    y.map(f64::to_bits),
                    "lane {lane}, record {k}"
                );
            }
        }
    }

    #[test]
    fn every_lane_equals_the_single_simulator_bit_for_bit() {
        let values = lane_values();
        let mut lanes = Lanes::<GearPair>::start(&values, 0.0, 8, BASELINE);
        let mut singles: Vec<Sim<GearPair>> = values.iter().map(|v| Sim::start(v, 0.0)).collect();
        let h = TAU / values[0][STEPS_PER_PERIOD];
        // Whole periods, an off-grid stretch and back, with one lane waiting for a while.
        let times = [3.0 * TAU, 3.0 * TAU + 2.5 * h, 7.0 * TAU, 20.0 * TAU];
        for (k, &t) in times.iter().enumerate() {
            let waiting = k == 1 || k == 2;
            lanes.active[4] = !waiting;
            let frozen = lanes.points[4];
            if k == 3 {
                // Active again: it goes on from where it waited, at the grid's time.
                singles[4] = Sim::restore(None, &values[4], 0.0, SimState::Grid(frozen));
            }
            let target = lanes.clock_grid_point(t);
            assert_eq!(lanes.advance_to(target, u64::MAX), Arrival::Target);
            if waiting {
                assert_eq!(
                    lanes.points[4].flow, frozen.flow,
                    "a waiting lane is not integrated"
                );
            }
            for (lane, single) in singles.iter_mut().enumerate() {
                if lane == 4 && waiting {
                    continue;
                }
                single.advance(t, false, u64::MAX).unwrap();
                let (a, b) = (lanes.points[lane], point(single));
                let bits = |p: &Point<GearPair, [[f64; 2]; 1]>| {
                    let f = p.flow;
                    (
                        [f.y[0], f.y[1], f.tangents[0][0], f.tangents[0][1]].map(f64::to_bits),
                        p.mode,
                        p.lyapunov,
                    )
                };
                assert_eq!(bits(&a), bits(&b), "lane {lane} at t = {t}");
            }
        }
        // The Poincaré records of the last advance: 13 period ends, the last 8 kept.
        assert_eq!(lanes.sections[0].rows.len(), 8);
        assert_eq!(lanes.sections[0].rows[7][1], lanes.points[0].flow.y[0]);
        // And the state-transition matrix of a lane's last step is the single one's.
        for lane in [0, 3, 8] {
            let matrix = lanes.transition(lane).unwrap();
            for i in 0..5 {
                assert_eq!(
                    matrix.entry(i).to_bits(),
                    singles[lane].transition_entry(i).unwrap().to_bits()
                );
            }
        }
    }
}
