//! Co-Simulation of any declaration: the running simulator (`Sim`) that the instance steps, its
//! outputs, the state-transition matrix of the last step computed on demand, and the codec of
//! its state in FMU states.
//!
//! * `Stepping::Rk4` models run on the fixed-step driver (`fixed_step`), with the Lyapunov
//!   vector when the declaration has one.
//! * `Stepping::Exact` models keep an anchor (the time and states of the last change of values)
//!   and evaluate their exact solution at the current time: no sub-steps.
//! * The state-transition matrix of the last step is computed when first read: the step is
//!   integrated again from its saved start with the identity as tangent columns. The state part
//!   of that integration is the same arithmetic, so it retraces the step exactly (checked).

use crate::core::blob::{Reader, Writer};
use crate::core::model::{Declaration, Now, PhaseOf, Reached, Stepping, TimeBasis};
use crate::core::vector::{Flow, Tangents, Vector};
use crate::numerics::events::{outside, settle};
use crate::numerics::fixed_step::{
    Arrival, Clock, Driver, Lyapunov, Point, System, RENORMALISE_ABOVE, RENORMALISE_BELOW,
};
use crate::numerics::grid::GridPoint;
use crate::numerics::roles::{component, Component, Role};

/// |log2| of the tangent's accumulated scale, and |log-norm| of the Lyapunov reference, that a
/// state may carry: far beyond any run, small enough that the estimate stays finite.
const MAX_TANGENT_EXPONENT: i64 = 1 << 52;
/// Sub-steps since the start stay below 2^53, where f64 still counts them exactly.
const MAX_SUB_STEPS: f64 = 9_007_199_254_740_992.0;

/// Why an advance did not reach its target (the instance undoes the step).
#[derive(Clone, Debug, PartialEq)]
pub enum Shortfall {
    /// The work budget ran out at this time.
    OutOfWork { reached: f64 },
    /// The state reached a place where the sub-step is beyond the model's limit.
    BeyondLimit { reached: f64, why: String },
}

/// A state-transition matrix 2^exponent·(∂y_i/∂y0_j), row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub matrix: Vec<f64>,
    pub exponent: i64,
}

impl Transition {
    pub fn identity(n: usize) -> Transition {
        Transition {
            matrix: (0..n * n)
                .map(|k| if k / n == k % n { 1.0 } else { 0.0 })
                .collect(),
            exponent: 0,
        }
    }

    /// The value of service row `i` (entries, then the exponent).
    pub fn entry(&self, i: usize) -> f64 {
        self.matrix.get(i).copied().unwrap_or(self.exponent as f64)
    }
}

/// What `Sim::step_records` keeps of the last step (nothing for an exact solution).
pub struct StepRecords<D: Declaration>(Option<GridRecords<D>>);

struct GridRecords<D: Declaration> {
    last_step: Option<LastStep<D>>,
    transition: Option<Result<Transition, String>>,
    sections: crate::numerics::fixed_step::Sections,
}

/// The start of the last step, to compute its state-transition matrix on demand.
pub struct LastStep<D: Declaration> {
    pub start: Point<D, D::Tangents>,
    pub params: D::Params,
    /// Whether the step located its mode changes (a tunable change after it may switch that).
    pub locates: bool,
    pub target: GridPoint,
    pub stop_at_event: bool,
    /// The mode the step ended in: a change of values after the step may move the simulator's.
    pub end_mode: D::Mode,
}

impl<D: Declaration> Clone for LastStep<D> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Declaration> Copy for LastStep<D> {}

/// The state-transition matrix of the step `last` that ended at `end`: the step integrated again
/// from its start with the identity as tangent columns, which retraces it bit for bit.
pub fn transition_of<D: Declaration>(
    last: &LastStep<D>,
    time: &D::Time,
    clock: Clock,
    end: &D::State,
) -> Result<Transition, String> {
    let n = D::State::LEN;
    let system = System::<D> {
        params: last.params,
        locates: last.locates,
        lyapunov_start: None,
    };
    let start = last.start;
    let flow = Flow {
        y: start.flow.y,
        tangents: D::State::identity(),
    };
    let mut columns: Driver<D, <D::State as Vector>::Columns> =
        Driver::new(system, time.clone(), clock, flow, start.mode);
    columns.now.cycles = start.cycles;
    columns.now.step = start.step;
    columns.now.offset = start.offset;
    columns.now.tally = start.tally;
    columns.now.lyapunov = Lyapunov {
        tangent_exponent: 0,
        ..start.lyapunov
    };
    if last.stop_at_event {
        columns.advance_to::<true>(last.target);
    } else {
        columns.advance_to::<false>(last.target);
    }
    let bits = |v: &D::State| v.as_slice().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    if bits(&columns.now.flow.y) != bits(end) || columns.now.mode != last.end_mode {
        return Err("internal: the variational integration did not retrace the step".into());
    }
    // Column j is ∂y/∂y0_j: entry (i, j) is row-major i·n + j.
    let cols = columns.now.flow.tangents.vectors();
    Ok(Transition {
        matrix: (0..n * n).map(|k| cols[k % n].as_slice()[k / n]).collect(),
        exponent: columns.now.lyapunov.tangent_exponent,
    })
}

struct GridRun<D: Declaration> {
    driver: Driver<D, D::Tangents>,
    /// The phase at the current instant, kept with it: the instance reads the outputs that need
    /// it after every step.
    phase_now: PhaseOf<D>,
    last_step: Option<LastStep<D>>,
    transition: Option<Result<Transition, String>>,
}

/// An exact solution since its anchor.
pub struct Anchored<D: Declaration> {
    pub anchor_time: f64,
    pub anchor: D::State,
    pub mode: D::Mode,
    pub now: f64,
}

// By hand, not derived: a derive would require the declaration itself to be Copy.
impl<D: Declaration> Clone for Anchored<D> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Declaration> Copy for Anchored<D> {}

impl<D: Declaration> PartialEq for Anchored<D> {
    fn eq(&self, other: &Self) -> bool {
        self.anchor_time.to_bits() == other.anchor_time.to_bits()
            && self.anchor == other.anchor
            && self.mode == other.mode
            && self.now.to_bits() == other.now.to_bits()
    }
}

impl<D: Declaration> std::fmt::Debug for Anchored<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Anchored")
            .field("anchor_time", &self.anchor_time)
            .field("anchor", &self.anchor)
            .field("mode", &self.mode)
            .field("now", &self.now)
            .finish()
    }
}

struct ExactRun<D: Declaration> {
    params: D::Params,
    time: D::Time,
    at: Anchored<D>,
}

enum Run<D: Declaration> {
    /// Boxed: the driver (with its phase table) is far larger than an anchor.
    Grid(Box<GridRun<D>>),
    Exact(ExactRun<D>),
}

/// The running Co-Simulation simulator of declaration `D`.
pub struct Sim<D: Declaration> {
    run: Run<D>,
    t_start: f64,
    /// (cycle, steps per cycle, locates): what a reused simulator must share.
    grid: (f64, u32, bool),
}

/// Everything of a `Sim` that changes while stepping (saved in FMU states).
pub enum SimState<D: Declaration> {
    Grid(Point<D, D::Tangents>),
    Exact(Anchored<D>),
}

impl<D: Declaration> Clone for SimState<D> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Declaration> Copy for SimState<D> {}

impl<D: Declaration> PartialEq for SimState<D> {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (SimState::Grid(a), SimState::Grid(b)) => a == b,
            (SimState::Exact(a), SimState::Exact(b)) => a == b,
            _ => false,
        }
    }
}

impl<D: Declaration> std::fmt::Debug for SimState<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimState::Grid(point) => point.fmt(f),
            SimState::Exact(at) => at.fmt(f),
        }
    }
}

/// The initial tangent vector: all components equal, unit norm.
pub(crate) fn unit_tangents<D: Declaration>() -> D::Tangents {
    let mut unit = D::State::zero();
    unit.as_mut_slice()
        .fill((1.0 / D::State::LEN as f64).sqrt());
    D::Tangents::filled(unit)
}

impl<D: Declaration> Sim<D> {
    /// A simulator at `t_start` with the start values.
    pub fn start(values: &[f64], t_start: f64) -> Sim<D> {
        let params = D::params(values);
        let (cycle, steps) = D::grid(values);
        let time = D::time_basis(values, steps, t_start);
        let y = D::initial(values);
        let stage = D::stage(&params, time.at(t_start));
        let mode = D::initial_mode(&params, stage, &y);
        let locates = D::locates(values);
        let run = match D::STEPPING {
            Stepping::Rk4 => {
                let system = System {
                    params,
                    locates,
                    lyapunov_start: D::SERVICES.lyapunov_start.map(|row| values[row]),
                };
                let flow = Flow {
                    y,
                    tangents: unit_tangents::<D>(),
                };
                let clock = Clock::new(t_start, cycle, steps);
                let driver = Driver::new(system, time, clock, flow, mode);
                let mut run = GridRun {
                    phase_now: driver.phase_now(),
                    driver,
                    last_step: None,
                    transition: None,
                };
                run.moved();
                Run::Grid(Box::new(run))
            }
            Stepping::Exact => Run::Exact(ExactRun {
                params,
                time,
                at: Anchored {
                    anchor_time: t_start,
                    anchor: y,
                    mode,
                    now: t_start,
                },
            }),
        };
        Sim {
            run,
            t_start,
            grid: (cycle, steps, locates),
        }
    }

    /// Would the sub-step be beyond the model's `step_limit` at the current state with
    /// `values` (a change of tunable parameters or inputs, checked before it is made)?
    pub fn beyond_step_limit(&self, values: &[f64]) -> Option<String> {
        let Run::Grid(run) = &self.run else {
            return None;
        };
        let (p, y, h) = (
            D::params(values),
            &run.driver.now.flow.y,
            run.driver.clock.h,
        );
        (D::STATE_LIMITED && h > D::step_limit(&p, y)).then(|| D::explain_step_limit(&p, y, h))
    }

    /// Tunable parameters or inputs changed between steps.
    pub fn update(&mut self, values: &[f64]) {
        let next = D::params(values);
        match &mut self.run {
            Run::Grid(run) => {
                let driver = &mut run.driver;
                // A tunable value can switch the location on or off (GearPair's b to or from
                // 0): the next step runs as a simulator started with these values would.
                driver.system.locates = D::locates(values);
                self.grid.2 = driver.system.locates;
                if next != driver.system.params {
                    driver.system.params = next;
                    let stage = D::stage(&next, run.phase_now);
                    let now = &mut driver.now;
                    let jump = settle::<D>(&next, stage, &now.flow.y, now.mode);
                    now.mode = jump.mode;
                    if let Some(y) = jump.reset {
                        now.flow.y = y;
                    }
                }
                let start = D::SERVICES.lyapunov_start.map(|row| values[row]);
                if start != driver.system.lyapunov_start {
                    driver.system.lyapunov_start = start;
                    driver.now.lyapunov.started = false;
                    if driver.now.offset == 0.0 {
                        driver.arrived_at_grid_point();
                    }
                }
            }
            Run::Exact(run) => {
                if next != run.params {
                    let y = run.states();
                    let stage = D::stage(&next, run.time.at(run.at.now));
                    let jump = settle::<D>(&next, stage, &y, run.at.mode);
                    run.at = Anchored {
                        anchor_time: run.at.now,
                        anchor: jump.reset.unwrap_or(y),
                        mode: jump.mode,
                        now: run.at.now,
                    };
                    run.params = next;
                }
            }
        }
    }

    pub fn time(&self) -> f64 {
        match &self.run {
            Run::Grid(run) => run.driver.time(),
            Run::Exact(run) => run.at.now,
        }
    }

    /// The sub-step length (for time tolerances); infinite for exact models.
    pub fn sub_step(&self) -> f64 {
        match &self.run {
            Run::Grid(run) => run.driver.clock.h,
            Run::Exact(_) => f64::INFINITY,
        }
    }

    /// The sub-steps needed to reach time `t` (to refuse calls that would take too long).
    pub fn sub_steps_to(&self, t: f64) -> u64 {
        match &self.run {
            Run::Grid(run) => run
                .driver
                .grid_point_of(t)
                .steps
                .saturating_sub(run.driver.grid_point().steps),
            Run::Exact(_) => 0,
        }
    }

    /// Integrate to `t` with at most `work` RK4 evaluations; with `stop_at_event`, stop at the
    /// first mode change strictly after the current time instead.
    pub fn advance(
        &mut self,
        t: f64,
        stop_at_event: bool,
        work: u64,
    ) -> Result<Reached, Shortfall> {
        let run = match &mut self.run {
            Run::Grid(run) => run,
            Run::Exact(run) => {
                run.at.now = t;
                return Ok(Reached::Target);
            }
        };
        let driver = &mut run.driver;
        let target = driver.grid_point_of(t);
        run.last_step = Some(LastStep {
            start: driver.now,
            params: driver.system.params,
            locates: driver.system.locates,
            target,
            stop_at_event,
            end_mode: driver.now.mode,
        });
        run.transition = None;
        driver.sections.rows.clear();
        driver.set_work_budget(work);
        let arrival = if stop_at_event {
            driver.advance_to::<true>(target)
        } else {
            driver.advance_to::<false>(target)
        };
        if let Some(last) = &mut run.last_step {
            last.end_mode = run.driver.now.mode;
        }
        run.moved();
        let reached = run.driver.time();
        match arrival {
            Arrival::Target => Ok(Reached::Target),
            Arrival::Crossing => Ok(Reached::Event),
            Arrival::OutOfWork => Err(Shortfall::OutOfWork { reached }),
            Arrival::BeyondLimit => {
                let driver = &run.driver;
                let y = driver.beyond_limit_at().unwrap_or(driver.now.flow.y);
                let why = D::explain_step_limit(&driver.system.params, &y, driver.clock.h);
                Err(Shortfall::BeyondLimit { reached, why })
            }
        }
    }

    /// Every integrated quantity finite (outputs are checked separately)?
    pub fn is_finite(&self) -> bool {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match &self.run {
            Run::Grid(run) => {
                run.driver.now.flow.is_finite() && finite(run.driver.now.tally.as_slice())
            }
            Run::Exact(run) => finite(run.states().as_slice()),
        }
    }

    pub fn state(&self) -> SimState<D> {
        match &self.run {
            Run::Grid(run) => SimState::Grid(run.driver.now),
            Run::Exact(run) => SimState::Exact(run.at),
        }
    }

    /// The records of the last step (its start, its state-transition matrix, its Poincaré
    /// records), which a step replaces: to put back with `put_back` when the step is undone.
    pub fn step_records(&self) -> StepRecords<D> {
        match &self.run {
            Run::Grid(run) => StepRecords(Some(GridRecords {
                last_step: run.last_step,
                transition: run.transition.clone(),
                sections: run.driver.sections.clone(),
            })),
            Run::Exact(_) => StepRecords(None),
        }
    }

    /// An undone step: the last step's records as they were before it.
    pub fn put_back(&mut self, records: StepRecords<D>) {
        if let (Run::Grid(run), StepRecords(Some(records))) = (&mut self.run, records) {
            run.last_step = records.last_step;
            run.transition = records.transition;
            run.driver.sections = records.sections;
        }
    }

    /// A simulator at `state`, reusing `existing` when it was built for the same fixed values.
    pub fn restore(
        existing: Option<Sim<D>>,
        values: &[f64],
        t_start: f64,
        state: SimState<D>,
    ) -> Sim<D> {
        let (cycle, steps) = D::grid(values);
        let grid = (cycle, steps, D::locates(values));
        let same_time = |sim: &Sim<D>| match &sim.run {
            Run::Grid(run) => run.driver.time == D::time_basis(values, steps, t_start),
            Run::Exact(_) => true,
        };
        let reusable = existing.filter(|s| s.t_start == t_start && s.grid == grid && same_time(s));
        let mut sim = reusable.unwrap_or_else(|| Sim::start(values, t_start));
        sim.update(values);
        match (&mut sim.run, state) {
            (Run::Grid(run), SimState::Grid(point)) => {
                run.driver.now = point;
                run.driver.sections.rows.clear();
                run.last_step = None;
                run.transition = None;
                run.moved();
            }
            (Run::Exact(run), SimState::Exact(at)) => run.at = at,
            _ => unreachable!("a state of the model's own stepping"),
        }
        sim
    }

    /// The value of a row that the generic code or the declaration computes (not on demand),
    /// with parameters and inputs read from `values` (candidates are checked before commit).
    pub fn output(&self, values: &[f64], roles: &[Role], row: usize) -> f64 {
        let p = D::params(values);
        match &self.run {
            Run::Grid(run) => {
                let now = &run.driver.now;
                let stage = D::stage(&p, run.phase_now);
                let here = Now::<D> {
                    t: run.driver.time(),
                    t_start: self.t_start,
                    stage,
                    y: &now.flow.y,
                    mode: now.mode,
                    tally: &now.tally,
                };
                match roles[row] {
                    Role::Lyapunov => run.driver.lyapunov(),
                    role => value(&p, &here, &now.flow.tangents, role, values, row),
                }
            }
            Run::Exact(run) => {
                let y = run.states();
                let here = Now::<D> {
                    t: run.at.now,
                    t_start: self.t_start,
                    stage: D::stage(&p, run.time.at(run.at.now)),
                    y: &y,
                    mode: run.at.mode,
                    tally: &D::Tally::zero(),
                };
                value(
                    &p,
                    &here,
                    &D::Tangents::filled(D::State::zero()),
                    roles[row],
                    values,
                    row,
                )
            }
        }
    }

    /// A row of the last step's state-transition matrix (computed on first read).
    pub fn transition_entry(&mut self, i: usize) -> Result<f64, String> {
        let Run::Grid(run) = &mut self.run else {
            return Ok(Transition::identity(D::State::LEN).entry(i));
        };
        if run.transition.is_none() {
            run.transition = Some(run.compute_transition());
        }
        match run.transition.as_ref().expect("just computed") {
            Ok(t) => Ok(t.entry(i)),
            Err(e) => Err(e.clone()),
        }
    }

    /// The Poincaré records of the last step (ensemble lanes).
    pub fn sections(&self) -> Option<&crate::numerics::fixed_step::Sections> {
        match &self.run {
            Run::Grid(run) => Some(&run.driver.sections),
            Run::Exact(_) => None,
        }
    }

    // ---- the codec of SimState ----------------------------------------------------------------

    pub fn write_state(state: &SimState<D>, out: &mut Writer) {
        let code = |mode: &D::Mode| {
            D::MODES
                .iter()
                .position(|m| m == mode)
                .expect("a mode of the declaration") as u8
        };
        match state {
            SimState::Grid(point) => {
                write_vector(out, &point.flow.y);
                for t in point.flow.tangents.vectors() {
                    write_vector(out, t);
                }
                write_vector(out, &point.tally);
                if D::Tangents::COUNT > 0 {
                    let l = &point.lyapunov;
                    out.i64(l.tangent_exponent);
                    out.flag(l.started);
                    out.f64(l.time);
                    out.f64(l.log_norm);
                }
                out.u64(point.cycles);
                out.u32(point.step);
                out.f64(point.offset);
                out.u8(code(&point.mode));
            }
            SimState::Exact(at) => {
                out.f64(at.anchor_time);
                write_vector(out, &at.anchor);
                out.f64(at.now);
                out.u8(code(&at.mode));
            }
        }
    }

    /// Read and check a state written by `write_state` (values are already checked).
    pub fn read_state(r: &mut Reader, values: &[f64], t_start: f64) -> Result<SimState<D>, String> {
        let state = match D::STEPPING {
            Stepping::Rk4 => SimState::Grid(read_point::<D>(r, values, t_start)?),
            Stepping::Exact => {
                let anchor_time = r.finite("anchor time")?;
                let anchor = read_vector::<D::State>(r, "state")?;
                let now = r.finite("time")?;
                let mode = read_mode::<D>(r)?;
                if !(t_start <= anchor_time && anchor_time <= now) {
                    return Err(format!(
                        "the serialized state's times are out of order: start {t_start}, last \
                         change of values {anchor_time}, now {now}"
                    ));
                }
                SimState::Exact(Anchored {
                    anchor_time,
                    anchor,
                    mode,
                    now,
                })
            }
        };
        let y = match &state {
            SimState::Grid(point) => point.flow.y,
            SimState::Exact(at) => at.anchor,
        };
        D::check_state(values, &y).map_err(|e| format!("the serialized state: {e}"))?;
        Ok(state)
    }
}

/// The value of a row at `here`, for any role but the on-demand ones (Model Exchange uses it
/// too).
pub(crate) fn value<D: Declaration>(
    p: &D::Params,
    here: &Now<D>,
    tangents: &D::Tangents,
    role: Role,
    values: &[f64],
    row: usize,
) -> f64 {
    let n = D::State::LEN;
    match role {
        Role::Stored => values[row],
        Role::State(i) => match component::<D>(i) {
            Component::State(j) => here.y.as_slice()[j],
            Component::Tangent(k) => tangents.vectors()[k / n].as_slice()[k % n],
            Component::Tally(j) => here.tally.as_slice()[j],
        },
        Role::Derivative(i) => match component::<D>(i) {
            Component::State(j) => {
                D::flow(&D::field(p, here.mode), here.stage, here.y).as_slice()[j]
            }
            Component::Tangent(k) => {
                let dy = &tangents.vectors()[k / n];
                let field = D::field(p, here.mode);
                D::jacobian_times(&field, here.stage, here.y, dy).as_slice()[k % n]
            }
            Component::Tally(j) => D::tally_rate(p, here.stage, here.y).as_slice()[j],
        },
        Role::Guard(i) => D::guards(p, here.y).as_slice()[i],
        Role::Model => D::output(p, here, row),
        Role::Lyapunov | Role::Transition(_) => unreachable!("served by the caller"),
    }
}

impl<D: Declaration> GridRun<D> {
    /// After the current instant changed.
    fn moved(&mut self) {
        self.phase_now = self.driver.phase_now();
    }

    fn compute_transition(&self) -> Result<Transition, String> {
        let Some(last) = &self.last_step else {
            return Ok(Transition::identity(D::State::LEN));
        };
        let driver = &self.driver;
        transition_of(last, &driver.time, driver.clock, &driver.now.flow.y)
    }
}

impl<D: Declaration> ExactRun<D> {
    fn states(&self) -> D::State {
        D::exact(
            &self.params,
            self.at.mode,
            &self.at.anchor,
            self.at.now - self.at.anchor_time,
        )
    }
}

fn write_vector<S: Vector>(out: &mut Writer, v: &S) {
    for &x in v.as_slice() {
        out.f64(x);
    }
}

fn read_vector<S: Vector>(r: &mut Reader, what: &str) -> Result<S, String> {
    let mut v = S::zero();
    for (i, x) in v.as_mut_slice().iter_mut().enumerate() {
        *x = r.finite(&format!("{what} {i}"))?;
    }
    Ok(v)
}

fn read_mode<D: Declaration>(r: &mut Reader) -> Result<D::Mode, String> {
    let code = r.u8()?;
    D::MODES
        .get(code as usize)
        .copied()
        .ok_or_else(|| format!("the serialized state has mode code {code}"))
}

fn read_point<D: Declaration>(
    r: &mut Reader,
    values: &[f64],
    t_start: f64,
) -> Result<Point<D, D::Tangents>, String> {
    let y = read_vector::<D::State>(r, "state")?;
    let mut tangents = D::Tangents::filled(D::State::zero());
    for t in tangents.vectors_mut() {
        *t = read_vector::<D::State>(r, "tangent")?;
    }
    let tally = read_vector::<D::Tally>(r, "tally")?;
    let lyapunov = if D::Tangents::COUNT > 0 {
        Lyapunov {
            tangent_exponent: r.i64()?,
            started: r.flag()?,
            time: r.finite("Lyapunov start time")?,
            log_norm: r.finite("Lyapunov reference")?,
        }
    } else {
        Lyapunov::new(t_start)
    };
    let cycles = r.u64()?;
    let step = r.u32()?;
    let offset = r.finite("offset")?;
    let mode = read_mode::<D>(r)?;
    let (cycle, steps) = D::grid(values);
    let clock = Clock::new(t_start, cycle, steps);
    if step >= steps {
        return Err(format!(
            "the serialized state has sub-step {step} of a cycle of {steps}"
        ));
    }
    if !(0.0..clock.h).contains(&offset) {
        return Err(format!(
            "the serialized state's offset {offset} is outside one sub-step [0, {})",
            clock.h
        ));
    }
    if cycles as f64 * steps as f64 >= MAX_SUB_STEPS {
        return Err(format!(
            "the serialized state is {cycles} cycles in: more than 2^53 sub-steps"
        ));
    }
    for t in tangents.vectors() {
        // The driver keeps the tangent's largest component in [2^-64, 2^64].
        let largest = t.as_slice().iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if !(RENORMALISE_BELOW..=RENORMALISE_ABOVE).contains(&largest) {
            return Err(format!(
                "the serialized state's tangent vector has largest component {largest:e}, \
                 outside [2^-64, 2^64]"
            ));
        }
    }
    // The Lyapunov reference is a time the simulator passed, and a log-norm it could reach.
    let time = clock.time_of(cycles, step as f64, offset);
    if lyapunov.started && !(t_start..=time).contains(&lyapunov.time) {
        return Err(format!(
            "the serialized state's Lyapunov start {} is outside [{t_start}, {time}]",
            lyapunov.time
        ));
    }
    if lyapunov.tangent_exponent.unsigned_abs() > MAX_TANGENT_EXPONENT as u64
        || lyapunov.log_norm.abs() > MAX_TANGENT_EXPONENT as f64
    {
        return Err(format!(
            "the serialized state's tangent scale (2^{}, log-norm reference {}) is beyond reach",
            lyapunov.tangent_exponent, lyapunov.log_norm
        ));
    }
    if let Some(guard) = outside::<D>(&D::params(values), mode, &y) {
        return Err(format!(
            "the serialized state's mode {mode:?} does not hold at its states (guard {guard})"
        ));
    }
    Ok(Point {
        flow: Flow { y, tangents },
        mode,
        cycles,
        step,
        offset,
        tally,
        lyapunov,
    })
}

/// Helpers for the models' unit tests: a simulator driven to given times, and its outputs.
#[cfg(test)]
pub mod testing {
    use super::*;
    use crate::numerics::roles::roles;

    /// A simulator from `t_start` advanced to each of `times` in turn (no work limit).
    pub fn run<D: Declaration>(values: &[f64], t_start: f64, times: &[f64]) -> Sim<D> {
        let mut sim = Sim::<D>::start(values, t_start);
        for &t in times {
            sim.advance(t, false, u64::MAX)
                .expect("a step within the limits");
        }
        sim
    }

    /// The value of `row` (state-transition rows included).
    pub fn out<D: Declaration>(sim: &Sim<D>, values: &[f64], row: usize) -> f64 {
        let roles = roles::<D>();
        match roles[row] {
            Role::Transition(_) => panic!("read transition rows with transition_entry"),
            _ => sim.output(values, &roles, row),
        }
    }

    /// The start values of a model's table with some rows changed.
    pub fn values_with<D: Declaration>(changes: &[(usize, f64)]) -> Vec<f64> {
        let mut v: Vec<f64> = D::INFO
            .variables
            .iter()
            .map(crate::core::variables::Variable::start_value)
            .collect();
        for &(row, value) in changes {
            v[row] = value;
        }
        v
    }
}
