//! What a model is, independent of any FMI version: its static description (`ModelInfo`) and its
//! one declaration (`Declaration`), a hybrid system in the sense of COCO's "hybrid" toolbox:
//!
//! * the continuous states and the parameters and inputs that the right-hand side reads;
//! * the modes (GearPair: separated, drive contact, back contact; Clutch: slipping forward,
//!   slipping back, stuck), per mode the vector field and its Jacobian (as a Jacobian-vector
//!   product: it serves the tangent / Lyapunov vector and the state-transition matrix);
//! * the guards: continuous residuals (the Model Exchange event indicators), which of them bound
//!   each mode, and what crossing one does (the mode entered, optionally a reset of the states);
//! * the outputs computed from the states;
//! * the model's own stability and resolution conditions on the sub-step.
//!
//! Generic code turns a declaration into every interface: `numerics::cosim` (Co-Simulation: the
//! grid-anchored RK4 that splits sub-steps at every guard crossing, grazing ones included, with
//! tangent, state-transition matrix and Lyapunov exponent), `numerics::exchange` (Model
//! Exchange: states, derivatives, event indicators, event update) and the FMI 2.0 and 3.0 layers.

use crate::core::variables::Variable;
use crate::core::vector::{Tangents, Vector};
use std::fmt::Debug;

/// The static description of a model: everything the model-description generators need.
#[derive(Clone, Copy, Debug)]
pub struct ModelInfo {
    /// modelIdentifier and file name of the FMU.
    pub identifier: &'static str,
    pub description: &'static str,
    /// The variables table (its units are those the model description declares).
    pub variables: &'static [Variable],
    /// DefaultExperiment: stop time and communication step size.
    pub default_stop_time: f64,
    pub default_step_size: f64,
    /// Model and solver notes for documentation/index.html (HTML fragment).
    pub documentation: &'static str,
    /// Model Exchange: the value references of the event-indicator variables, in the order of
    /// the declaration's guards (FMI 3.0 lists them; FMI 2.0 counts them).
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
    /// Served as Model Exchange too (an ensemble is Co-Simulation only).
    pub model_exchange: bool,
}

impl Capabilities {
    /// A model without guards: nothing to report at integrator steps, no events inside a step.
    pub const SMOOTH: Capabilities = Capabilities {
        needs_completed_integrator_step: false,
        step_events: false,
        model_exchange: true,
    };
    /// A model with guards: Model Exchange asks for an event at the completed integrator step
    /// that crossed one; Co-Simulation stops at it when the master wants to.
    pub const HYBRID: Capabilities = Capabilities {
        needs_completed_integrator_step: true,
        step_events: true,
        model_exchange: true,
    };
}

/// Which interface an instance serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    ModelExchange,
    CoSimulation,
}

/// How far a Co-Simulation advance went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reached {
    /// The requested time.
    Target,
    /// An event (a mode change) strictly inside the requested interval, located to the crossing
    /// search's precision; the simulator stopped there.
    Event,
}

/// What an event update did (Model Exchange).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventUpdate {
    /// The continuous states or the right-hand side changed (valuesOfContinuousStatesChanged).
    pub states_changed: bool,
    /// The next time event, if any (nextEventTime).
    pub next_time_event: Option<f64>,
}

/// How Co-Simulation advances a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stepping {
    /// Classical RK4 on the grid t_start + k·h, sub-steps split at guard crossings.
    Rk4,
    /// The model's own exact solution under inputs held over the step (`Declaration::exact`):
    /// no sub-steps.
    Exact,
}

/// On which side of zero a guard residual lies inside a mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inside {
    /// g ≤ 0 (the boundary belongs to the mode)
    AtMostZero,
    /// g < 0
    BelowZero,
    /// g ≥ 0
    AtLeastZero,
    /// g > 0
    AboveZero,
}

impl Inside {
    /// Does a residual `g` lie inside?
    #[inline(always)]
    pub fn holds(self, g: f64) -> bool {
        match self {
            Inside::AtMostZero => g <= 0.0,
            Inside::BelowZero => g < 0.0,
            Inside::AtLeastZero => g >= 0.0,
            Inside::AboveZero => g > 0.0,
        }
    }

    /// +1 when leaving means g growing, −1 when it means g falling.
    #[inline(always)]
    pub fn outward(self) -> f64 {
        match self {
            Inside::AtMostZero | Inside::BelowZero => 1.0,
            Inside::AtLeastZero | Inside::AboveZero => -1.0,
        }
    }
}

/// One guard that bounds a mode, and the side the mode is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bound {
    pub guard: usize,
    pub inside: Inside,
}

/// What crossing a guard does: the mode entered and, optionally, new values of the states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jump<M, S> {
    pub mode: M,
    pub reset: Option<S>,
}

impl<M, S> Jump<M, S> {
    pub fn to(mode: M) -> Jump<M, S> {
        Jump { mode, reset: None }
    }
}

/// The phase of the time-dependent terms at one instant, as a time basis supplies it: on the
/// sub-step grid (which Co-Simulation may tabulate), a little after a grid stage, or at any time.
pub trait TimeBasis: Clone + Debug + PartialEq + Send + Sync + 'static {
    type Phase: Copy + Debug + Default + PartialEq + Send + Sync;
    /// At grid stage `half` of a cycle: t = cycle start + half·h/2, half in 0..=2·steps.
    fn on_grid(&self, half: usize) -> Self::Phase;
    /// `dt` (0 ≤ dt ≤ h) after grid stage `half`.
    fn after(&self, half: usize, dt: f64) -> Self::Phase;
    /// At time t (Model Exchange: the importer picks any t).
    fn at(&self, t: f64) -> Self::Phase;
}

/// An autonomous model: time does not enter the right-hand side.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Steady;

impl TimeBasis for Steady {
    type Phase = ();
    #[inline(always)]
    fn on_grid(&self, _half: usize) {}
    #[inline(always)]
    fn after(&self, _half: usize, _dt: f64) {}
    #[inline(always)]
    fn at(&self, _t: f64) {}
}

/// Inside `impl Declaration`: the time basis and stage of an autonomous model (time does not
/// enter its right-hand side).
#[macro_export]
macro_rules! autonomous {
    () => {
        type Time = $crate::core::model::Steady;
        type Stage = ();

        fn time_basis(_values: &[f64], _steps: u32, _t_start: f64) -> Self::Time {
            $crate::core::model::Steady
        }

        fn stage(_p: &Self::Params, _phase: ()) {}
    };
}

/// The phase type of a declaration's time basis.
pub type PhaseOf<D> = <<D as Declaration>::Time as TimeBasis>::Phase;

/// Table rows whose values the generic code computes (beyond the states, their derivatives and
/// the event indicators, which it finds from the table itself).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Services {
    /// The parameter from whose time on the Lyapunov estimate accumulates (models with a
    /// tangent vector).
    pub lyapunov_start: Option<usize>,
    /// The running largest Lyapunov exponent.
    pub lyapunov: Option<usize>,
    /// The state-transition matrix of the last Co-Simulation step, row by row (N·N rows), then
    /// the row of its binary exponent; computed when first read.
    pub transition: &'static [usize],
}

impl Services {
    pub const NONE: Services = Services {
        lyapunov_start: None,
        lyapunov: None,
        transition: &[],
    };
}

/// Where the right-hand side is evaluated: what an output is computed from.
pub struct Now<'a, D: Declaration> {
    pub t: f64,
    /// The start time of the run (a ramp or an exact solution measures from it).
    pub t_start: f64,
    pub stage: D::Stage,
    pub y: &'a D::State,
    pub mode: D::Mode,
    pub tally: &'a D::Tally,
}

/// A model, declared once. Every function is pure (no FMI types, no allocation); `values` is one
/// f64 per row of `INFO.variables` (Integers and Booleans exactly).
pub trait Declaration: Sized + Send + Sync + 'static {
    const INFO: ModelInfo;
    /// Every mode, in the order of their codes in serialized states.
    const MODES: &'static [Self::Mode];
    const STEPPING: Stepping;
    const SERVICES: Services;
    /// The rows that fix the sub-step grid and the time basis (read by `grid`): shared by the
    /// lanes of an ensemble, which step on one grid.
    const GRID_ROWS: &'static [usize] = &[];
    /// The cost of one RK4 evaluation relative to GearPair's (about 30 ns on a 2-core machine
    /// of 2026): a Co-Simulation call's work budget is divided by it.
    const RK4_COST: u64 = 1;

    /// The continuous states, in the order of the table's state rows.
    type State: Vector;
    /// `[Self::State; 1]` for a model with a Lyapunov vector (its components are Model Exchange
    /// states after the states), `[Self::State; 0]` otherwise.
    type Tangents: Tangents<Self::State>;
    /// Sums taken exactly per Co-Simulation sub-step (the work of held input torques), and Model
    /// Exchange states (after the tangent) with `tally_rate` as derivative.
    type Tally: Vector;
    /// The guard residuals, in the order of `INFO.event_indicators`.
    type Guards: Vector;
    type Mode: Copy + Eq + Debug + Send + Sync + 'static;
    type Params: Copy + PartialEq + Debug + Send + Sync;
    type Time: TimeBasis;
    /// The right-hand side's time-dependent coefficients at one instant.
    type Stage: Copy + Debug;
    /// A mode's vector field with the parameters it reads bound: built once per sub-step and
    /// evaluated at its four stages (`(Params, Mode)` where nothing is worth precomputing).
    type Field: Copy;

    fn params(values: &[f64]) -> Self::Params;
    /// The sub-step grid: the length of a cycle and its number of sub-steps (h = cycle / steps;
    /// a mesh period for GearPair, one sub-step for the others). An exact model has none.
    fn grid(values: &[f64]) -> (f64, u32) {
        let _ = values;
        (f64::INFINITY, 1)
    }
    /// The time basis for a run from `t_start` on that grid.
    fn time_basis(values: &[f64], steps_per_cycle: u32, t_start: f64) -> Self::Time;
    fn stage(p: &Self::Params, phase: PhaseOf<Self>) -> Self::Stage;
    /// The states at the start, from the start values.
    fn initial(values: &[f64]) -> Self::State;
    /// The mode of a state where the state decides it (piecewise-smooth fields); None where it
    /// does not (a clutch may be stuck or slipping at the same speeds). A model of one mode
    /// leaves it out.
    fn mode_of(p: &Self::Params, y: &Self::State) -> Option<Self::Mode> {
        let _ = (p, y);
        Some(Self::MODES[0])
    }
    /// The mode at the start (and after a reset of the values).
    fn initial_mode(p: &Self::Params, stage: Self::Stage, y: &Self::State) -> Self::Mode {
        let _ = stage;
        Self::mode_of(p, y).expect("a model whose states do not decide its mode says so")
    }

    /// The vector field of `mode`.
    fn field(p: &Self::Params, mode: Self::Mode) -> Self::Field;
    fn flow(f: &Self::Field, stage: Self::Stage, y: &Self::State) -> Self::State;
    /// J(y)·dy, J the Jacobian of the field `f`.
    fn jacobian_times(
        f: &Self::Field,
        stage: Self::Stage,
        y: &Self::State,
        dy: &Self::State,
    ) -> Self::State;

    // The guards and what crossing one does: a model without guards leaves these out.

    fn guards(p: &Self::Params, y: &Self::State) -> Self::Guards {
        let _ = (p, y);
        Self::Guards::zero()
    }
    /// d/dt of the guards along `mode`'s flow.
    fn guard_rates(
        p: &Self::Params,
        mode: Self::Mode,
        stage: Self::Stage,
        y: &Self::State,
    ) -> Self::Guards {
        let _ = (p, mode, stage, y);
        Self::Guards::zero()
    }
    /// The scale of guard `guard`'s residual: the crossing search's tolerance and the width
    /// within which a Model Exchange event counts as on the boundary are relative to it.
    fn guard_scale(p: &Self::Params, guard: usize) -> f64 {
        let _ = (p, guard);
        1.0
    }
    /// The guards that bound `mode`.
    fn domain(mode: Self::Mode) -> &'static [Bound] {
        let _ = mode;
        &[]
    }
    /// Leaving `from` across `guard` at `y`.
    fn cross(
        p: &Self::Params,
        stage: Self::Stage,
        y: &Self::State,
        from: Self::Mode,
        guard: usize,
    ) -> Jump<Self::Mode, Self::State> {
        let _ = (p, stage, y);
        let model = Self::INFO.identifier;
        unreachable!("{model} declares no guard {guard} to leave mode {from:?} across")
    }
    /// Split Co-Simulation sub-steps at guard crossings? (false: plain RK4 on the field of the
    /// states' mode at every stage, as `mode_of` gives it.)
    fn locates(values: &[f64]) -> bool {
        let _ = values;
        false
    }

    /// Does a trial sub-step from `start` to `end` stay in `mode`: its end inside every bound of
    /// `domain`, and no bound's guard turning back from outward to inward on the way (which a
    /// contact shorter than the sub-step needs)? Evaluated after every Co-Simulation sub-step;
    /// a model may write it out for speed, and `models::declarations` checks that it agrees
    /// with this reading of `domain`.
    #[inline(always)]
    fn stays(
        p: &Self::Params,
        mode: Self::Mode,
        stages: [Self::Stage; 3],
        start: &Self::State,
        end: &Self::State,
    ) -> bool {
        stays_in_domain::<Self>(p, mode, stages, start, end)
    }

    /// The increment of the tallies over a Co-Simulation sub-step from `before` to `after`.
    fn tally(p: &Self::Params, before: &Self::State, after: &Self::State) -> Self::Tally {
        let _ = (p, before, after);
        Self::Tally::zero()
    }
    /// d/dt of the tallies (Model Exchange).
    fn tally_rate(p: &Self::Params, stage: Self::Stage, y: &Self::State) -> Self::Tally {
        let _ = (p, stage, y);
        Self::Tally::zero()
    }

    /// `Stepping::Exact` models: the states `elapsed` after `anchor` under held inputs.
    fn exact(
        p: &Self::Params,
        mode: Self::Mode,
        anchor: &Self::State,
        elapsed: f64,
    ) -> Self::State {
        let _ = (p, mode, elapsed);
        *anchor
    }

    /// An output or local that the generic code does not compute (see `Services`).
    fn output(p: &Self::Params, now: &Now<Self>, row: usize) -> f64;

    /// Checks across values, beyond each variable's limits: at the end of initialization and
    /// whenever tunable values change. For Co-Simulation this includes every stability and
    /// resolution condition that the values alone decide.
    fn check(values: &[f64], interface: Interface) -> Result<(), String> {
        let _ = (values, interface);
        Ok(())
    }
    /// Whether `step_limit` depends on the state (then the driver checks it at every RK4 stage).
    const STATE_LIMITED: bool = false;
    /// The largest sub-step that stays stable and resolved at state `y`: conditions that depend
    /// on where the model goes, checked at the four stage states of every RK4 step (the stages
    /// sample the path the step takes; a step that only settles on a spurious fixed point of the
    /// RK4 map, away from the model's equilibrium, overshoots it at its second stage).
    fn step_limit(p: &Self::Params, y: &Self::State) -> f64 {
        let _ = (p, y);
        f64::INFINITY
    }
    /// Why sub-step `h` is beyond `step_limit` at `y`, and what to do.
    fn explain_step_limit(p: &Self::Params, y: &Self::State, h: f64) -> String {
        let _ = (p, y);
        format!("the sub-step {h:e} is beyond the model's limit here")
    }
    /// Conditions on states that an importer sets or a serialized state holds (finite values
    /// within the declared limits are checked by the instance).
    fn check_state(values: &[f64], y: &Self::State) -> Result<(), String> {
        let _ = (values, y);
        Ok(())
    }
    /// Model Exchange: the next time event after `t` (a run started at `t_start`), if any.
    fn time_event(p: &Self::Params, t_start: f64, t: f64) -> Option<f64> {
        let _ = (p, t_start, t);
        None
    }
}

/// `Declaration::stays` read from `domain`, `guards` and `guard_rates`: the definition a model's
/// written-out `stays` must agree with.
pub fn stays_in_domain<D: Declaration>(
    p: &D::Params,
    mode: D::Mode,
    stages: [D::Stage; 3],
    start: &D::State,
    end: &D::State,
) -> bool {
    let g = D::guards(p, end);
    let r0 = D::guard_rates(p, mode, stages[0], start);
    let r1 = D::guard_rates(p, mode, stages[2], end);
    D::domain(mode).iter().all(|b| {
        let (i, s) = (b.guard, b.inside.outward());
        let turns_back = s * r0.as_slice()[i] > 0.0 && s * r1.as_slice()[i] < 0.0;
        b.inside.holds(g.as_slice()[i]) && !turns_back
    })
}
