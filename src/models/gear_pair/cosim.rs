//! GearPair's Co-Simulation simulator: eq. 17 as a system of the fixed-step driver, with the
//! tangent (variational) equation integrated in the same stages.
//!
//! * On the grid, `cos(omega·t)` and `sin(omega·t + phi)` come from a table over one period at
//!   half-step resolution (the RK4 stage times); off the grid they are rotated from the nearest
//!   table entry by a small angle. No trigonometric call per sub-step.
//! * The tangent vector is renormalised by exact powers of two whenever it grows or shrinks past
//!   2^±64, so renormalisation changes no bit of the Lyapunov estimate and does not depend on how
//!   the master chops the time axis.
//! * The state-transition matrix of the last step is computed on demand: the step is integrated
//!   again from its saved start with two tangent columns instead of the renormalised one. The
//!   state part of that integration is the same arithmetic, so it retraces the step exactly.

use super::physics::{Forcing, Params};
use crate::models::backlash::{clearance, clearance_slope, Region};
use crate::numerics::fixed_step::{Arrival, Clock, Driver, Field, Point, System, Vector};
use crate::numerics::grid::GridPoint;
use std::f64::consts::{LN_2, TAU};

/// The tangent vector is rescaled when its largest component leaves [2^-64, 2^64].
pub const RENORMALISE_ABOVE: f64 = 18446744073709551616.0; // 2^64
pub const RENORMALISE_BELOW: f64 = 1.0 / 18446744073709551616.0;
/// A tangent component below this (2^-600) is flushed to 0.
pub const FLUSH_BELOW: f64 = f64::from_bits((1023 - 600) << 52);
const SIGN_BIT: u64 = 1 << 63;
const ABOVE_BITS: u64 = RENORMALISE_ABOVE.to_bits();
const BELOW_BITS: u64 = RENORMALISE_BELOW.to_bits();
const FLUSH_BITS: u64 = FLUSH_BELOW.to_bits();

/// The mesh phase at one table point: `cos(omega·t)`, `sin(omega·t)`, `sin(omega·t + phi)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Phase {
    cos_mesh: f64,
    sin_mesh: f64,
    sin_error: f64,
}

/// The phase over one period at half-step resolution; depends only on omega, phi,
/// steps_per_period and t_start.
#[derive(Clone, Debug)]
pub struct PhaseTable {
    omega: f64,
    cos_phi: f64,
    sin_phi: f64,
    /// Phase at t_start + i·h/2 for i = 0..=2·steps_per_period.
    table: Vec<Phase>,
}

impl PhaseTable {
    fn new(omega: f64, phi: f64, steps_per_period: u32, t_start: f64) -> PhaseTable {
        let half_steps = 2 * steps_per_period as usize;
        let phase0 = (omega * t_start).rem_euclid(TAU);
        let table = (0..=half_steps)
            .map(|i| {
                let angle = phase0 + TAU * i as f64 / half_steps as f64;
                Phase {
                    cos_mesh: angle.cos(),
                    sin_mesh: angle.sin(),
                    sin_error: (angle + phi).sin(),
                }
            })
            .collect();
        PhaseTable {
            omega,
            cos_phi: phi.cos(),
            sin_phi: phi.sin(),
            table,
        }
    }

    /// The phase `dt` after table point `half_index`, by rotating the table entry.
    #[inline]
    fn after(&self, half_index: usize, dt: f64) -> Phase {
        let base = self.table[half_index];
        let (sin_d, cos_d) = small_angle_sin_cos(self.omega * dt);
        let cos_mesh = base.cos_mesh * cos_d - base.sin_mesh * sin_d;
        let sin_mesh = base.sin_mesh * cos_d + base.cos_mesh * sin_d;
        Phase {
            cos_mesh,
            sin_mesh,
            sin_error: sin_mesh * self.cos_phi + cos_mesh * self.sin_phi,
        }
    }
}

/// sin and cos of an angle that is usually a fraction of one sub-step's phase advance.
#[inline]
fn small_angle_sin_cos(angle: f64) -> (f64, f64) {
    if angle.abs() < 0.25 {
        // Taylor series to the 15th / 14th power: truncation below 1e-21 for |angle| < 0.25.
        let a2 = angle * angle;
        let sin = angle
            * (1.0
                - a2 / 6.0
                    * (1.0
                        - a2 / 20.0
                            * (1.0
                                - a2 / 42.0
                                    * (1.0
                                        - a2 / 72.0
                                            * (1.0
                                                - a2 / 110.0
                                                    * (1.0 - a2 / 156.0 * (1.0 - a2 / 210.0)))))));
        let cos = 1.0
            - a2 / 2.0
                * (1.0
                    - a2 / 12.0
                        * (1.0
                            - a2 / 30.0
                                * (1.0
                                    - a2 / 56.0
                                        * (1.0
                                            - a2 / 90.0
                                                * (1.0 - a2 / 132.0 * (1.0 - a2 / 182.0))))));
        (sin, cos)
    } else {
        angle.sin_cos()
    }
}

/// The state (x, v) and N tangent vectors (δx, δv) of the variational equation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flow<const N: usize> {
    pub x: f64,
    pub v: f64,
    pub tangents: [[f64; 2]; N],
}

impl<const N: usize> Vector for Flow<N> {
    #[inline(always)]
    fn along(&self, k: &Self, s: f64) -> Self {
        Flow {
            x: self.x + s * k.x,
            v: self.v + s * k.v,
            tangents: std::array::from_fn(|i| {
                [
                    self.tangents[i][0] + s * k.tangents[i][0],
                    self.tangents[i][1] + s * k.tangents[i][1],
                ]
            }),
        }
    }

    #[inline(always)]
    fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        let sum = |a: f64, b: f64, c: f64, d: f64| a + 2.0 * (b + c) + d;
        Flow {
            x: sum(k1.x, k2.x, k3.x, k4.x),
            v: sum(k1.v, k2.v, k3.v, k4.v),
            tangents: std::array::from_fn(|i| {
                [0, 1].map(|j| {
                    sum(
                        k1.tangents[i][j],
                        k2.tangents[i][j],
                        k3.tangents[i][j],
                        k4.tangents[i][j],
                    )
                })
            }),
        }
    }
}

/// The Lyapunov bookkeeping of the renormalised tangent vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lyapunov {
    /// log2 of the factor removed from the tangent vector so far.
    pub tangent_exponent: i64,
    /// Whether the estimate is accumulating, since `time` with the log-norm `log_norm`.
    pub started: bool,
    pub time: f64,
    pub log_norm: f64,
}

/// The Poincare points of the current step: (t, x, v, Lyapunov sum) at each mesh-period end,
/// the last `capacity` of them.
#[derive(Clone, Debug, Default)]
pub struct Record {
    capacity: usize,
    samples: std::collections::VecDeque<[f64; 4]>,
}

impl Record {
    pub fn new(capacity: usize) -> Record {
        Record {
            capacity,
            samples: std::collections::VecDeque::with_capacity(capacity),
        }
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    fn push(&mut self, sample: [f64; 4]) {
        if self.capacity == 0 {
            return;
        }
        if self.samples.len() == self.capacity {
            self.samples.pop_front();
        }
        self.samples.push_back(sample);
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Column `i` (0 time, 1 x, 2 v, 3 Lyapunov sum) into `out`, zeros past the samples.
    pub fn column(&self, i: usize, out: &mut [f64]) {
        out.fill(0.0);
        for (slot, sample) in out.iter_mut().zip(&self.samples) {
            *slot = sample[i];
        }
    }
}

/// Eq. 17 for the driver, with N tangent vectors: N = 1 is the renormalised Lyapunov vector,
/// N = 2 the two columns of the state-transition matrix.
#[derive(Clone, Debug)]
pub struct Equation<const N: usize> {
    pub params: Params,
    pub locate_contacts: bool,
    pub lyapunov_start: f64,
    phases: PhaseTable,
    /// The Poincare points of the current step (N = 1 only).
    pub record: Record,
}

impl<const N: usize> Equation<N> {
    fn log_tangent_norm(y: &Flow<N>, lyapunov: &Lyapunov) -> f64 {
        let [dx, dv] = y.tangents[0];
        lyapunov.tangent_exponent as f64 * LN_2 + dx.hypot(dv).ln()
    }
}

impl<const N: usize> System for Equation<N> {
    type Y = Flow<N>;
    type Branch = Region;
    type Stage = Forcing;
    type Extra = Lyapunov;

    #[inline(always)]
    fn locates(&self) -> bool {
        self.locate_contacts && self.params.b > 0.0
    }

    #[inline(always)]
    fn stage_on_grid(&self, half: usize) -> Forcing {
        let phase = self.phases.table[half];
        self.params.forcing(phase.cos_mesh, phase.sin_error)
    }

    #[inline]
    fn stage_after(&self, half: usize, dt: f64) -> Forcing {
        let phase = self.phases.after(half, dt);
        self.params.forcing(phase.cos_mesh, phase.sin_error)
    }

    #[inline(always)]
    fn derivative(&self, field: Field<Region>, f: Forcing, y: &Flow<N>) -> Flow<N> {
        let b = self.params.b;
        let damping = 2.0 * self.params.xi;
        let (fx, slope) = match field {
            Field::Kinked => (clearance(y.x, b), clearance_slope(y.x, b)),
            Field::Branch(region) => {
                let branch = region.branch(b);
                (branch.eval(y.x), branch.gain)
            }
        };
        Flow {
            x: y.v,
            v: f.load - damping * y.v - f.stiffness * fx,
            tangents: y
                .tangents
                .map(|[dx, dv]| [dv, -damping * dv - f.stiffness * slope * dx]),
        }
    }

    #[inline(always)]
    fn branch_of(&self, y: &Flow<N>) -> Region {
        Region::of(y.x, self.params.b)
    }

    fn exit(&self, from: Region, to: Region) -> (f64, Region) {
        from.exit_towards(to, self.params.b)
    }

    fn gap(&self, y: &Flow<N>, boundary: f64) -> f64 {
        y.x - boundary
    }

    fn gap_rate(&self, y: &Flow<N>) -> f64 {
        y.v
    }

    fn gap_scale(&self, boundary: f64) -> f64 {
        boundary.abs().max(1.0)
    }

    /// Rescale the tangent vectors by a common exact power of two when their largest component
    /// leaves [2^-64, 2^64]: the Lyapunov vector (N = 1) and the state-transition matrix (N = 2,
    /// whose scale is reported as stmExponent) stay finite however long the step. Then flush to
    /// 0 every component below 2^-600, at least 2^-536 times the largest, far below its rounding:
    /// left alone it can decay into the subnormals (in free flight δv decays like e^(-2ξt) while
    /// δx stays) and make every sub-step about 10 times slower.
    #[inline(always)]
    fn after_sub_step(&self, lyapunov: &mut Lyapunov, _before: &Flow<N>, after: &mut Flow<N>) {
        if N == 0 {
            return;
        }
        // Both tests at once, on the magnitudes' bits (ordered as the magnitudes are): a zero
        // wraps to the top of `tiniest`, so exact zeros pass.
        let (mut largest, mut tiniest) = (0u64, u64::MAX);
        // Nested loops over the arrays, not `flatten`: that stayed a loop through memory.
        for tangent in &after.tangents {
            for t in tangent {
                let magnitude = t.to_bits() & !SIGN_BIT;
                largest = largest.max(magnitude);
                tiniest = tiniest.min(magnitude.wrapping_sub(1));
            }
        }
        if largest.wrapping_sub(BELOW_BITS) <= ABOVE_BITS - BELOW_BITS && tiniest >= FLUSH_BITS - 1
        {
            return;
        }
        let largest = f64::from_bits(largest);
        if !largest.is_finite() {
            return; // the step's finiteness check reports it
        }
        if largest != 0.0 && !(RENORMALISE_BELOW..=RENORMALISE_ABOVE).contains(&largest) {
            // Divide by 2^e exactly, with e the binary exponent of the largest component.
            let exponent = ((largest.to_bits() >> 52) & 0x7ff) as i64 - 1023;
            let scale = f64::from_bits(((1023 - exponent) as u64) << 52);
            for t in after.tangents.iter_mut().flatten() {
                *t *= scale;
            }
            lyapunov.tangent_exponent += exponent;
        }
        // After the rescaling: a tiny vector is rescaled, not flushed.
        for t in after.tangents.iter_mut().flatten() {
            if t.abs() < FLUSH_BELOW {
                *t = 0.0;
            }
        }
    }

    #[inline(always)]
    fn at_grid_point(&self, lyapunov: &mut Lyapunov, y: &Flow<N>, time: impl Fn() -> f64) {
        if N == 1 && !lyapunov.started && time() >= self.lyapunov_start {
            lyapunov.started = true;
            lyapunov.time = time();
            lyapunov.log_norm = Self::log_tangent_norm(y, lyapunov);
        }
    }

    fn at_cycle_end(&mut self, lyapunov: &Lyapunov, y: &Flow<N>, time: f64) {
        if N == 1 && self.record.capacity > 0 {
            let sum = if lyapunov.started {
                Self::log_tangent_norm(y, lyapunov) - lyapunov.log_norm
            } else {
                0.0
            };
            self.record.push([time, y.x, y.v, sum]);
        }
    }
}

/// Options fixed for the lifetime of a simulator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub steps_per_period: u32,
    pub locate_contacts: bool,
}

/// The start of the last step, to compute its state-transition matrix on demand.
#[derive(Clone, Copy, Debug)]
struct LastStep {
    start: Point<Equation<1>>,
    params: Params,
    target: GridPoint,
    stop_at_crossing: bool,
    /// The branch the step ended on: a change of b after the step moves the simulator's.
    end_branch: Region,
}

/// A state-transition matrix 2^exponent·(∂x/∂x0, ∂x/∂v0, ∂v/∂x0, ∂v/∂v0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    pub matrix: [f64; 4],
    pub exponent: i64,
}

impl Transition {
    pub const IDENTITY: Transition = Transition {
        matrix: [1.0, 0.0, 0.0, 1.0],
        exponent: 0,
    };
}

/// The running simulator.
pub struct Sim {
    driver: Driver<Equation<1>>,
    /// The mesh phase at the current instant, kept with it: the instance reads the outputs that
    /// need it after every step.
    phase_now: Phase,
    settings: Settings,
    last_step: Option<LastStep>,
    /// The state-transition matrix of the last step once computed.
    transition: Option<Result<Transition, String>>,
}

pub type SimState = Point<Equation<1>>;

/// The driver of eq. 17 from `y` at t_start, with N tangent vectors (N = 0 integrates the state
/// alone: the benchmarks' variant without the variational equation).
pub fn driver<const N: usize>(
    params: Params,
    settings: Settings,
    t_start: f64,
    y: Flow<N>,
    lyapunov_start: f64,
    record: Record,
) -> Driver<Equation<N>> {
    let phases = PhaseTable::new(params.omega, params.phi, settings.steps_per_period, t_start);
    let period = TAU / params.omega;
    let clock = Clock {
        t_start,
        h: period / settings.steps_per_period as f64,
        cycle: period,
        steps_per_cycle: settings.steps_per_period,
    };
    let equation = Equation {
        params,
        locate_contacts: settings.locate_contacts,
        lyapunov_start,
        phases,
        record,
    };
    let lyapunov = Lyapunov {
        tangent_exponent: 0,
        started: false,
        time: t_start,
        log_norm: 0.0,
    };
    Driver::new(equation, clock, y, lyapunov)
}

impl Sim {
    /// A simulator at t_start with state (x0, v0) and the tangent vector (1, 1)/√2, recording
    /// up to `poincare_capacity` Poincare points per step.
    pub fn new(
        params: Params,
        settings: Settings,
        t_start: f64,
        x0: f64,
        v0: f64,
        lyapunov_start: f64,
        poincare_capacity: usize,
    ) -> Sim {
        let unit = std::f64::consts::FRAC_1_SQRT_2;
        let y = Flow {
            x: x0,
            v: v0,
            tangents: [[unit, unit]],
        };
        let driver = driver(
            params,
            settings,
            t_start,
            y,
            lyapunov_start,
            Record::new(poincare_capacity),
        );
        let mut sim = Sim {
            driver,
            phase_now: Phase::default(),
            settings,
            last_step: None,
            transition: None,
        };
        sim.moved();
        sim
    }

    /// After the current instant changed.
    fn moved(&mut self) {
        let now = &self.driver.now;
        self.phase_now = self
            .driver
            .system
            .phases
            .after(2 * now.phase as usize, now.offset);
    }

    pub fn params(&self) -> &Params {
        &self.driver.system.params
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn t_start(&self) -> f64 {
        self.driver.clock.t_start
    }

    pub fn lyapunov_start(&self) -> f64 {
        self.driver.system.lyapunov_start
    }

    pub fn point(&self) -> &SimState {
        &self.driver.now
    }

    /// Replace the state wholesale (restoring a saved FMU state).
    pub fn set_point(&mut self, point: SimState) {
        self.driver.now = point;
        self.moved();
        self.last_step = None;
        self.transition = None;
        self.driver.system.record.samples.clear();
    }

    /// Sub-step length h.
    pub fn step_size(&self) -> f64 {
        self.driver.clock.h
    }

    pub fn time(&self) -> f64 {
        self.driver.time()
    }

    pub fn grid_point(&self) -> GridPoint {
        self.driver.grid_point()
    }

    pub fn grid_point_of(&self, t: f64) -> GridPoint {
        self.driver.grid_point_of(t)
    }

    /// The coefficients of eq. 17 at the current instant, for parameters `params` (the
    /// simulator's own or candidates).
    pub fn forcing_now(&self, params: &Params) -> Forcing {
        params.forcing(self.phase_now.cos_mesh, self.phase_now.sin_error)
    }

    /// The branch of f the located integration is on.
    pub fn region(&self) -> Region {
        self.driver.now.branch
    }

    /// Change the tunable parameters (xi, eps, b, Fm, Fh, Fext); omega and phi are fixed.
    pub fn set_params(&mut self, params: Params) {
        let system = &mut self.driver.system;
        debug_assert!(params.omega == system.params.omega && params.phi == system.params.phi);
        if params.b != system.params.b {
            self.driver.now.branch = Region::of(self.driver.now.y.x, params.b);
        }
        system.params = params;
    }

    /// Move the start of the Lyapunov accumulation; it restarts at the next grid point at or
    /// after `start`.
    pub fn set_lyapunov_start(&mut self, start: f64) {
        self.driver.system.lyapunov_start = start;
        self.driver.now.extra.started = false;
        if self.driver.now.offset == 0.0 {
            self.driver.arrived_at_grid_point();
        }
    }

    /// The running largest Lyapunov exponent (per unit time); 0 before the accumulation starts.
    pub fn lyapunov(&self) -> f64 {
        let lyapunov = &self.driver.now.extra;
        let elapsed = self.time() - lyapunov.time;
        if !lyapunov.started || elapsed <= 0.0 {
            return 0.0;
        }
        (Equation::<1>::log_tangent_norm(&self.driver.now.y, lyapunov) - lyapunov.log_norm)
            / elapsed
    }

    /// Integrate to grid position `target`; with `stop_at_crossing`, end at the first located
    /// contact change strictly inside the interval.
    pub fn advance_to(&mut self, target: GridPoint, stop_at_crossing: bool) -> Arrival {
        self.last_step = Some(LastStep {
            start: self.driver.now,
            params: self.driver.system.params,
            target,
            stop_at_crossing,
            end_branch: self.driver.now.branch,
        });
        self.transition = None;
        self.driver.system.record.samples.clear();
        let arrival = if stop_at_crossing {
            self.driver.advance_to::<true>(target)
        } else {
            self.driver.advance_to::<false>(target)
        };
        if let Some(last) = &mut self.last_step {
            last.end_branch = self.driver.now.branch;
        }
        self.moved();
        arrival
    }

    /// The Poincare points of the last step.
    pub fn record(&self) -> &Record {
        &self.driver.system.record
    }

    /// All state values finite?
    pub fn is_finite(&self) -> bool {
        let y = &self.driver.now.y;
        y.x.is_finite() && y.v.is_finite() && y.tangents[0].iter().all(|t| t.is_finite())
    }

    /// The state-transition matrix ∂(x, v)(end)/∂(x, v)(start) of the last step: the identity
    /// before a step (since the start or a restored state).
    pub fn transition_matrix(&mut self) -> Result<Transition, String> {
        if self.transition.is_none() {
            self.transition = Some(self.compute_transition());
        }
        self.transition.clone().expect("just computed")
    }

    fn compute_transition(&self) -> Result<Transition, String> {
        let Some(last) = self.last_step else {
            return Ok(Transition::IDENTITY);
        };
        let equation = Equation::<2> {
            params: last.params,
            locate_contacts: self.settings.locate_contacts,
            lyapunov_start: self.driver.system.lyapunov_start,
            phases: self.driver.system.phases.clone(),
            record: Record::new(0),
        };
        let start = last.start;
        let mut flow = Driver {
            system: equation,
            clock: self.driver.clock,
            now: Point {
                y: Flow {
                    x: start.y.x,
                    v: start.y.v,
                    tangents: [[1.0, 0.0], [0.0, 1.0]],
                },
                branch: start.branch,
                cycles: start.cycles,
                phase: start.phase,
                offset: start.offset,
                extra: Lyapunov {
                    tangent_exponent: 0,
                    ..start.extra
                },
            },
        };
        if last.stop_at_crossing {
            flow.advance_to::<true>(last.target);
        } else {
            flow.advance_to::<false>(last.target);
        }
        let now = &self.driver.now;
        let retraced = flow.now.y.x.to_bits() == now.y.x.to_bits()
            && flow.now.y.v.to_bits() == now.y.v.to_bits()
            && flow.now.branch == last.end_branch;
        if !retraced {
            return Err("internal: the variational integration did not retrace the step".into());
        }
        let [[xx, vx], [xv, vv]] = flow.now.y.tangents;
        Ok(Transition {
            matrix: [xx, xv, vx, vv],
            exponent: flow.now.extra.tangent_exponent,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solver(params: Params, steps_per_period: u32, locate_contacts: bool) -> Sim {
        let settings = Settings {
            steps_per_period,
            locate_contacts,
        };
        Sim::new(params, settings, 0.0, 0.0, 0.0, 0.0, 0)
    }

    fn periods_later(sim: &mut Sim, periods: u64) -> (f64, f64) {
        let steps = sim.grid_point().steps + periods * sim.settings.steps_per_period as u64;
        sim.advance_to(GridPoint { steps, offset: 0.0 }, false);
        (sim.point().y.x, sim.point().y.v)
    }

    fn light_load(xi: f64) -> Params {
        Params {
            xi,
            fh: 0.3,
            ..Params::default()
        }
    }

    /// b = 0, eps = 0: x'' + 2ξx' + x = Fm + Fh ω² sin(ωt + φ), solved in closed form from (0, 0).
    fn linear_exact(p: &Params, t: f64) -> (f64, f64) {
        let (xi, w) = (p.xi, p.omega);
        let force = p.fh * w * w;
        // Particular solution X sin(wt + phi) + Y cos(wt + phi) + Fm.
        let denominator = (1.0 - w * w).powi(2) + (2.0 * xi * w).powi(2);
        let big_x = force * (1.0 - w * w) / denominator;
        let big_y = -force * 2.0 * xi * w / denominator;
        let particular = |t: f64| {
            let angle = w * t + p.phi;
            (
                big_x * angle.sin() + big_y * angle.cos() + p.fm,
                w * (big_x * angle.cos() - big_y * angle.sin()),
            )
        };
        // Homogeneous part e^{-ξt}(A cos wd t + B sin wd t) matching x(0) = v(0) = 0.
        let wd = (1.0 - xi * xi).sqrt();
        let (x0, v0) = particular(0.0);
        let a = -x0;
        let b = (-v0 + xi * a) / wd;
        let decay = (-xi * t).exp();
        let (s, c) = (wd * t).sin_cos();
        let (xp, vp) = particular(t);
        (
            xp + decay * (a * c + b * s),
            vp + decay * (-xi * (a * c + b * s) + wd * (-a * s + b * c)),
        )
    }

    #[test]
    fn linear_limit_matches_the_closed_form() {
        let p = Params {
            b: 0.0,
            eps: 0.0,
            xi: 0.05,
            fh: 0.3,
            omega: 0.8,
            phi: 0.4,
            ..Params::default()
        };
        // RK4's global error is O(h^4): about 1e-7 at 200 steps per period, 16x less at 400.
        let max_error = |steps_per_period| {
            let mut s = solver(p, steps_per_period, true);
            let mut worst: f64 = 0.0;
            for _ in 1..=20 {
                let (x, v) = periods_later(&mut s, 1);
                let (xe, ve) = linear_exact(&p, s.time());
                worst = worst.max((x - xe).abs()).max((v - ve).abs());
            }
            assert_eq!(s.time(), 20.0 * (TAU / 0.8));
            worst
        };
        let (coarse, fine) = (max_error(200), max_error(400));
        assert!(coarse < 2e-7, "{coarse}");
        let ratio = coarse / fine;
        assert!(
            (14.0..18.0).contains(&ratio),
            "error ratio {ratio}, expected 16"
        );
    }

    fn order_of_convergence(params: Params, locate: bool, periods: u64) -> f64 {
        let reference = periods_later(&mut solver(params, 12_800, true), periods);
        let error = |n: u32| {
            let (x, v) = periods_later(&mut solver(params, n, locate), periods);
            (x - reference.0).hypot(v - reference.1)
        };
        let (coarse, fine) = (error(100), error(400));
        (coarse / fine).log2() / 2.0
    }

    #[test]
    fn contact_location_keeps_fourth_order() {
        let order = order_of_convergence(light_load(0.16), true, 5);
        assert!((3.6..4.5).contains(&order), "order {order}");
    }

    #[test]
    fn plain_rk4_across_the_kinks_is_about_second_order() {
        let order = order_of_convergence(light_load(0.16), false, 5);
        assert!(order < 3.0, "order {order}");
    }

    #[test]
    fn results_do_not_depend_on_how_the_interval_is_chopped() {
        let p = light_load(0.05);
        let n = 200u64;
        let mut whole = solver(p, n as u32, true);
        whole.advance_to(
            GridPoint {
                steps: 10 * n,
                offset: 0.0,
            },
            false,
        );
        let mut by_period = solver(p, n as u32, true);
        for k in 1..=10 {
            by_period.advance_to(
                GridPoint {
                    steps: k * n,
                    offset: 0.0,
                },
                false,
            );
        }
        let mut by_step = solver(p, n as u32, true);
        for k in 1..=10 * n {
            by_step.advance_to(
                GridPoint {
                    steps: k,
                    offset: 0.0,
                },
                false,
            );
        }
        assert_eq!(whole.point(), by_period.point());
        assert_eq!(whole.point(), by_step.point());
        assert_eq!(whole.lyapunov().to_bits(), by_step.lyapunov().to_bits());
        assert_eq!(whole.time(), 10.0 * TAU);
    }

    #[test]
    fn off_grid_points_get_a_partial_step_and_return_to_the_grid() {
        let p = light_load(0.16);
        let mut straight = solver(p, 200, true);
        let mut chopped = solver(p, 200, true);
        let h = chopped.step_size();
        for k in 1..=400u64 {
            // Three pieces per sub-step, of uneven length.
            let t0 = k as f64 * h;
            for fraction in [0.3, 0.75] {
                let target = chopped.grid_point_of(t0 - h + fraction * h);
                assert!(target.offset > 0.0);
                chopped.advance_to(target, false);
                assert!((chopped.time() - (t0 - h + fraction * h)).abs() < 1e-12);
            }
            let target = chopped.grid_point_of(t0);
            chopped.advance_to(target, false);
            assert_eq!(chopped.point().offset, 0.0);
        }
        straight.advance_to(
            GridPoint {
                steps: 400,
                offset: 0.0,
            },
            false,
        );
        // Both are 4th-order discretisations of the same solution: compare each with a fine one.
        let mut fine = solver(light_load(0.16), 12_800, true);
        fine.advance_to(
            GridPoint {
                steps: 2 * 12_800,
                offset: 0.0,
            },
            false,
        );
        let error = |s: &Sim| {
            (s.point().y.x - fine.point().y.x).abs() + (s.point().y.v - fine.point().y.v).abs()
        };
        assert!(error(&straight) < 1e-8, "{}", error(&straight));
        assert!(
            error(&chopped) < error(&straight),
            "{} vs {}",
            error(&chopped),
            error(&straight)
        );
        assert_eq!(straight.time(), chopped.time());
    }

    #[test]
    fn communication_points_within_rounding_snap_to_the_grid() {
        let s = solver(light_load(0.1), 200, true);
        let h = s.step_size();
        let t = 1_000_000.0 * TAU;
        assert_eq!(
            s.grid_point_of(t * (1.0 + 2.0 * f64::EPSILON)),
            GridPoint {
                steps: 200_000_000,
                offset: 0.0
            }
        );
        let off = s.grid_point_of(3.5 * h);
        assert_eq!(off.steps, 3);
        assert!((off.offset - 0.5 * h).abs() < 1e-15);
    }

    #[test]
    fn lyapunov_of_the_linear_oscillator_is_minus_xi() {
        // b = 0, eps = 0: the tangent equation is δ'' + 2ξδ' + δ = 0, both exponents −ξ.
        let p = Params {
            b: 0.0,
            eps: 0.0,
            xi: 0.05,
            ..Params::default()
        };
        let mut s = solver(p, 200, true);
        periods_later(&mut s, 2000);
        assert!((s.lyapunov() + 0.05).abs() < 2e-4, "{}", s.lyapunov());
        assert!(
            s.point().extra.tangent_exponent < -600,
            "renormalised by powers of two"
        );
    }

    /// The gears never touch: the tangent equation is δx' = δv, δv' = −2ξδv, so δv decays like
    /// e^(−2ξt) while δx tends to δx0 + δv0/(2ξ). Below 2^-600 δv is flushed to 0 (without the
    /// flush it would stall among the subnormals from period ~1100 on).
    #[test]
    fn free_flight_tangents_are_flushed_before_they_go_subnormal() {
        let xi = 0.05;
        let p = Params {
            xi,
            b: 5.0,
            fm: 0.0,
            fh: 0.05,
            ..Params::default()
        };
        let periods = 3000;
        let normal_or_zero = |t: f64| t == 0.0 || t.is_normal();
        let mut by_period = solver(p, 200, true);
        let mut sum_before_flush = f64::NAN;
        for k in 1..=periods {
            periods_later(&mut by_period, 1);
            assert_eq!(by_period.region(), Region::Separated, "period {k}");
            let tangent = by_period.point().y.tangents[0];
            assert!(
                tangent.iter().all(|&t| normal_or_zero(t)),
                "period {k}: {tangent:?}"
            );
            if k == 600 {
                // δv ≈ 2^-544: not flushed yet.
                assert!(tangent[1] != 0.0 && tangent[1].abs() < 1e-150);
                sum_before_flush = by_period.lyapunov() * by_period.time();
            }
        }
        assert_eq!(by_period.point().y.tangents[0][1], 0.0);
        // The largest exponent is 0: λ·t tends to ln|δx(∞)| = ln((1 + 1/(2ξ))/√2), so λ after
        // N periods is O(1/(N·T)); the flush changed the sum by nothing beyond rounding.
        let sum = by_period.lyapunov() * by_period.time();
        let expected = ((1.0 + 1.0 / (2.0 * xi)) * std::f64::consts::FRAC_1_SQRT_2).ln();
        assert!((sum - expected).abs() < 1e-9, "{sum} vs {expected}");
        assert!(
            (sum - sum_before_flush).abs() < 1e-12,
            "{sum} vs {sum_before_flush}"
        );

        // One step of all the periods, and its state-transition matrix (two tangent columns).
        let mut whole = solver(p, 200, true);
        periods_later(&mut whole, periods);
        assert_eq!(whole.point(), by_period.point());
        let transition = whole.transition_matrix().unwrap();
        let [xx, xv, vx, vv] = transition.matrix;
        assert!(
            transition.matrix.iter().all(|&t| normal_or_zero(t)),
            "{transition:?}"
        );
        assert_eq!((transition.exponent, xx, vx, vv), (0, 1.0, 0.0, 0.0));
        assert!((xv - 1.0 / (2.0 * xi)).abs() < 1e-9, "{xv}");
    }

    #[test]
    fn lyapunov_accumulates_from_its_start_time() {
        let p = light_load(0.16);
        let mut s = solver(p, 200, true);
        s.set_lyapunov_start(10.0 * TAU);
        periods_later(&mut s, 5);
        assert_eq!(s.lyapunov(), 0.0);
        periods_later(&mut s, 10);
        assert!(s.point().extra.started);
        assert_eq!(s.point().extra.time, 10.0 * TAU);
    }

    #[test]
    fn small_angle_sin_cos_matches_libm() {
        for i in -100..=100 {
            let angle = i as f64 * 0.0025;
            let (s, c) = small_angle_sin_cos(angle);
            assert!((s - angle.sin()).abs() < 2e-16 && (c - angle.cos()).abs() < 2e-16);
        }
    }

    /// The matrix is that of the last step, with the parameters it ran with: a change of b
    /// after the step (which moves the branch the simulator is on) does not change it.
    #[test]
    fn transition_matrix_survives_a_change_of_b_after_the_step() {
        let target = GridPoint {
            steps: 2 * 200,
            offset: 0.0,
        };
        let mut plain = solver(light_load(0.05), 200, true);
        plain.advance_to(target, false);
        let expected = plain.transition_matrix().unwrap();
        for b in [0.59, 0.01, 5.0] {
            let mut changed = solver(light_load(0.05), 200, true);
            changed.advance_to(target, false);
            let before = changed.region();
            changed.set_params(Params {
                b,
                ..light_load(0.05)
            });
            let moved = changed.region() != before;
            assert_eq!(
                changed.transition_matrix(),
                Ok(expected),
                "b = {b} (branch moved: {moved})"
            );
        }
    }

    /// The state-transition matrix against central finite differences of the flow.
    #[test]
    fn transition_matrix_matches_finite_differences() {
        for (xi, periods) in [(0.16, 3u64), (0.05, 2)] {
            let p = light_load(xi);
            let flow = |x0: f64, v0: f64| {
                let mut s = Sim::new(
                    p,
                    Settings {
                        steps_per_period: 400,
                        locate_contacts: true,
                    },
                    0.0,
                    x0,
                    v0,
                    0.0,
                    0,
                );
                let target = GridPoint {
                    steps: 400 * periods,
                    offset: 0.0,
                };
                s.advance_to(target, false);
                (s.point().y.x, s.point().y.v, s)
            };
            let (x0, v0) = (0.6, -0.1);
            let (_, _, mut s) = flow(x0, v0);
            let transition = s.transition_matrix().unwrap();
            assert_eq!(transition.exponent, 0);
            let stm = transition.matrix;
            let d = 1e-6;
            let (xp, vp, _) = flow(x0 + d, v0);
            let (xm, vm, _) = flow(x0 - d, v0);
            let (xq, vq, _) = flow(x0, v0 + d);
            let (xr, vr, _) = flow(x0, v0 - d);
            let fd = [
                (xp - xm) / (2.0 * d),
                (xq - xr) / (2.0 * d),
                (vp - vm) / (2.0 * d),
                (vq - vr) / (2.0 * d),
            ];
            for (a, b) in stm.iter().zip(fd) {
                assert!(
                    (a - b).abs() < 1e-5 * (1.0 + b.abs()),
                    "xi {xi}: {stm:?} vs {fd:?}"
                );
            }
            // Liouville: det = exp(−2ξ·t) (the divergence of the flow is −2ξ).
            let det = stm[0] * stm[3] - stm[1] * stm[2];
            let expected = (-2.0 * xi * periods as f64 * TAU).exp();
            assert!(
                (det / expected - 1.0).abs() < 1e-7,
                "det {det} vs {expected}"
            );
        }
    }
}
