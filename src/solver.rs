//! Fixed-step RK4 on the grid t_k = t_start + k·h, h = 2π/(omega·steps_per_period), integrating the
//! state (x, v) and the tangent vector (δx, δv) of the variational equation in the same stages.
//!
//! * Time is `periods·T + phase_index·h + offset`, never a running sum, so t = k·T stays exact.
//! * On the grid, `cos(omega·t)` and `sin(omega·t + phi)` come from a table over one period at
//!   half-step resolution (the RK4 stage times); off the grid they are rotated from the nearest
//!   table entry by a small angle. No trigonometric call per sub-step.
//! * With contact location, each sub-step is integrated with one smooth branch of the clearance
//!   function; when the end point leaves that branch's region the crossing time is found (a
//!   safeguarded Newton iteration on the RK4 step length) and the step is split there, which keeps
//!   the scheme 4th order. Without it the kinked right-hand side is used as is (plain RK4, as the
//!   paper did; about 2nd order).
//! * The tangent vector is renormalised by exact powers of two whenever it grows or shrinks past
//!   2^±64, so renormalisation changes no bit of the Lyapunov estimate and does not depend on how
//!   the master chops the time axis.

use crate::model::{clearance, clearance_slope, Branch, Forcing, Params, Region};
pub use crate::stepping::GridPoint;
use crate::stepping::{grid_steps, locate_crossing};
use std::f64::consts::{LN_2, TAU};

/// At most this many contact switches are resolved inside one sub-step; past it (a grazing orbit
/// chattering on a boundary) the rest of the sub-step is taken with the kinked right-hand side.
const MAX_SWITCHES_PER_STEP: usize = 8;
/// The tangent vector is rescaled when its largest component leaves [2^-64, 2^64].
pub const RENORMALISE_ABOVE: f64 = 18446744073709551616.0; // 2^64
pub const RENORMALISE_BELOW: f64 = 1.0 / 18446744073709551616.0;

/// Solver options fixed for the lifetime of a solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub steps_per_period: u32,
    pub locate_contacts: bool,
    /// Integrate the tangent (variational) equation for the Lyapunov estimate.
    pub tangent: bool,
}

/// The mesh phase at one table point: `cos(omega·t)`, `sin(omega·t)`, `sin(omega·t + phi)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Phase {
    cos_mesh: f64,
    sin_mesh: f64,
    sin_error: f64,
}

/// Grid geometry and the phase table; depends only on omega, phi, steps_per_period and t_start.
#[derive(Clone, Debug)]
struct Grid {
    t_start: f64,
    omega: f64,
    period: f64,
    h: f64,
    steps_per_period: u32,
    cos_phi: f64,
    sin_phi: f64,
    /// Phase at t_start + i·h/2 for i = 0..=2·steps_per_period.
    table: Vec<Phase>,
}

impl Grid {
    fn new(omega: f64, phi: f64, steps_per_period: u32, t_start: f64) -> Grid {
        let period = TAU / omega;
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
        Grid {
            t_start,
            omega,
            period,
            h: period / steps_per_period as f64,
            steps_per_period,
            cos_phi: phi.cos(),
            sin_phi: phi.sin(),
            table,
        }
    }

    /// The phase `dt` after table point `half_index`, by rotating the table entry.
    #[inline]
    fn phase_after(&self, half_index: usize, dt: f64) -> Phase {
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

/// State and tangent vector: (x, v, δx, δv).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Vector {
    x: f64,
    v: f64,
    dx: f64,
    dv: f64,
}

/// How the clearance function is evaluated inside an RK4 step.
trait Clearance: Copy {
    /// (f(x), f'(x))
    fn eval(self, x: f64) -> (f64, f64);
}

/// The true, kinked clearance function (plain RK4).
#[derive(Clone, Copy)]
struct Kinked {
    b: f64,
}

impl Clearance for Kinked {
    #[inline(always)]
    fn eval(self, x: f64) -> (f64, f64) {
        (clearance(x, self.b), clearance_slope(x, self.b))
    }
}

impl Clearance for Branch {
    #[inline(always)]
    fn eval(self, x: f64) -> (f64, f64) {
        (self.gain * x - self.offset, self.gain)
    }
}

/// One classical RK4 step of length `dt` with the forcing at its start, middle and end.
#[inline(always)]
fn rk4<C: Clearance, const TANGENT: bool>(
    params: &Params,
    clearance: C,
    y: Vector,
    dt: f64,
    forcing: [Forcing; 3],
) -> Vector {
    let damping = 2.0 * params.xi;
    let derivative = |y: Vector, f: Forcing| -> Vector {
        let (fx, slope) = clearance.eval(y.x);
        let (ddx, ddv) = if TANGENT {
            (y.dv, -damping * y.dv - f.stiffness * slope * y.dx)
        } else {
            (0.0, 0.0)
        };
        Vector {
            x: y.v,
            v: f.load - damping * y.v - f.stiffness * fx,
            dx: ddx,
            dv: ddv,
        }
    };
    let along = |y: Vector, k: Vector, s: f64| Vector {
        x: y.x + s * k.x,
        v: y.v + s * k.v,
        dx: y.dx + s * k.dx,
        dv: y.dv + s * k.dv,
    };
    let half = 0.5 * dt;
    let k1 = derivative(y, forcing[0]);
    let k2 = derivative(along(y, k1, half), forcing[1]);
    let k3 = derivative(along(y, k2, half), forcing[1]);
    let k4 = derivative(along(y, k3, dt), forcing[2]);
    let sixth = dt / 6.0;
    Vector {
        x: y.x + sixth * (k1.x + 2.0 * (k2.x + k3.x) + k4.x),
        v: y.v + sixth * (k1.v + 2.0 * (k2.v + k3.v) + k4.v),
        dx: if TANGENT {
            y.dx + sixth * (k1.dx + 2.0 * (k2.dx + k3.dx) + k4.dx)
        } else {
            y.dx
        },
        dv: if TANGENT {
            y.dv + sixth * (k1.dv + 2.0 * (k2.dv + k3.dv) + k4.dv)
        } else {
            y.dv
        },
    }
}

/// The integrator's complete mutable state: everything needed to continue bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverState {
    pub x: f64,
    pub v: f64,
    pub tangent_x: f64,
    pub tangent_v: f64,
    /// log2 of the factor removed from the tangent vector so far.
    pub tangent_exponent: i64,
    /// Whole mesh periods since t_start.
    pub periods: u64,
    /// Sub-steps since the start of the current period, in 0..steps_per_period.
    pub phase_index: u32,
    /// Time past the grid point, in [0, h); non-zero only after an off-grid communication point.
    pub offset: f64,
    /// The branch of the clearance function the located integration is on.
    pub region: Region,
    /// Whether the Lyapunov estimate is accumulating, since `lyapunov_time` with `lyapunov_log_norm`.
    pub lyapunov_started: bool,
    pub lyapunov_time: f64,
    pub lyapunov_log_norm: f64,
}

/// The RK4 sub-stepper.
#[derive(Clone, Debug)]
pub struct Solver {
    params: Params,
    settings: Settings,
    lyapunov_start: f64,
    grid: Grid,
    state: SolverState,
}

impl Solver {
    /// A solver at t_start with state (x0, v0) and the tangent vector (1, 1)/√2.
    pub fn new(
        params: Params,
        settings: Settings,
        t_start: f64,
        x0: f64,
        v0: f64,
        lyapunov_start: f64,
    ) -> Solver {
        let grid = Grid::new(params.omega, params.phi, settings.steps_per_period, t_start);
        let unit = std::f64::consts::FRAC_1_SQRT_2;
        let mut solver = Solver {
            params,
            settings,
            lyapunov_start,
            grid,
            state: SolverState {
                x: x0,
                v: v0,
                tangent_x: unit,
                tangent_v: unit,
                tangent_exponent: 0,
                periods: 0,
                phase_index: 0,
                offset: 0.0,
                region: Region::of(x0, params.b),
                lyapunov_started: false,
                lyapunov_time: t_start,
                lyapunov_log_norm: 0.0,
            },
        };
        solver.maybe_start_lyapunov();
        solver
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn state(&self) -> &SolverState {
        &self.state
    }

    pub fn lyapunov_start(&self) -> f64 {
        self.lyapunov_start
    }

    pub fn t_start(&self) -> f64 {
        self.grid.t_start
    }

    /// Sub-step length h.
    pub fn step_size(&self) -> f64 {
        self.grid.h
    }

    /// Replace the state wholesale (restoring a saved FMU state).
    pub fn set_state(&mut self, state: SolverState) {
        self.state = state;
    }

    /// Change the tunable parameters (xi, eps, b, Fm, Fh, Fext); omega and phi are fixed.
    pub fn set_params(&mut self, params: Params) {
        debug_assert!(params.omega == self.params.omega && params.phi == self.params.phi);
        if params.b != self.params.b {
            self.state.region = Region::of(self.state.x, params.b);
        }
        self.params = params;
    }

    /// Move the start of the Lyapunov accumulation; it restarts at the next grid point at or
    /// after `start`.
    pub fn set_lyapunov_start(&mut self, start: f64) {
        self.lyapunov_start = start;
        self.state.lyapunov_started = false;
        if self.state.offset == 0.0 {
            self.maybe_start_lyapunov();
        }
    }

    pub fn time(&self) -> f64 {
        self.time_of(
            self.state.periods,
            self.state.phase_index as f64,
            self.state.offset,
        )
    }

    fn time_of(&self, periods: u64, phase_steps: f64, offset: f64) -> f64 {
        self.grid.t_start + periods as f64 * self.grid.period + phase_steps * self.grid.h + offset
    }

    /// The current position on the grid.
    pub fn grid_point(&self) -> GridPoint {
        GridPoint {
            steps: self.state.periods * self.grid.steps_per_period as u64
                + self.state.phase_index as u64,
            offset: self.state.offset,
        }
    }

    /// The grid position of time `t` (≥ t_start); times within rounding of a grid point snap to it.
    pub fn grid_point_of(&self, t: f64) -> GridPoint {
        let (steps, on_grid) = grid_steps(t, self.grid.t_start, self.grid.h);
        if on_grid {
            return GridPoint { steps, offset: 0.0 };
        }
        let n = self.grid.steps_per_period as u64;
        let grid_time = self.time_of(steps / n, (steps % n) as f64, 0.0);
        GridPoint {
            steps,
            offset: (t - grid_time).clamp(0.0, self.grid.h * (1.0 - f64::EPSILON)),
        }
    }

    /// The phase values at the current instant.
    pub fn forcing_now(&self) -> Forcing {
        let phase = self
            .grid
            .phase_after(2 * self.state.phase_index as usize, self.state.offset);
        self.params.forcing(phase.cos_mesh, phase.sin_error)
    }

    /// The running largest Lyapunov exponent (per unit time); 0 before the accumulation starts.
    pub fn lyapunov(&self) -> f64 {
        let elapsed = self.time() - self.state.lyapunov_time;
        if !self.state.lyapunov_started || elapsed <= 0.0 {
            return 0.0;
        }
        (self.log_tangent_norm() - self.state.lyapunov_log_norm) / elapsed
    }

    fn log_tangent_norm(&self) -> f64 {
        let s = &self.state;
        self.state.tangent_exponent as f64 * LN_2 + s.tangent_x.hypot(s.tangent_v).ln()
    }

    fn maybe_start_lyapunov(&mut self) {
        if !self.state.lyapunov_started && self.time() >= self.lyapunov_start {
            self.state.lyapunov_started = true;
            self.state.lyapunov_time = self.time();
            self.state.lyapunov_log_norm = self.log_tangent_norm();
        }
    }

    /// Integrate to grid position `target`; a target at or before the current position does nothing.
    pub fn advance_to(&mut self, target: GridPoint) {
        let tangent = self.settings.tangent;
        let locate = self.settings.locate_contacts && self.params.b > 0.0;
        match (locate, tangent) {
            (true, true) => self.advance::<true, true>(target),
            (true, false) => self.advance::<true, false>(target),
            (false, true) => self.advance::<false, true>(target),
            (false, false) => self.advance::<false, false>(target),
        }
    }

    fn advance<const LOCATE: bool, const TANGENT: bool>(&mut self, target: GridPoint) {
        let here = self.grid_point();
        if target <= here {
            return;
        }
        if here.offset > 0.0 {
            // Off the grid: finish this sub-step (or only part of it).
            let end = if target.steps == here.steps {
                target.offset
            } else {
                self.grid.h
            };
            self.partial_step::<LOCATE, TANGENT>(here.offset, end);
            if target.steps == here.steps {
                return;
            }
        }
        let grid_steps = target.steps - self.grid_point().steps;
        self.grid_steps::<LOCATE, TANGENT>(grid_steps);
        if target.offset > 0.0 {
            self.partial_step::<LOCATE, TANGENT>(0.0, target.offset);
        }
    }

    /// Whole sub-steps from a grid point: the hot loop.
    fn grid_steps<const LOCATE: bool, const TANGENT: bool>(&mut self, count: u64) {
        let h = self.grid.h;
        let steps_per_period = self.grid.steps_per_period;
        for _ in 0..count {
            let j = 2 * self.state.phase_index as usize;
            let table = &self.grid.table;
            let forcing = [j, j + 1, j + 2].map(|i| {
                let phase = table[i];
                self.params.forcing(phase.cos_mesh, phase.sin_error)
            });
            self.step::<LOCATE, TANGENT>(j, 0.0, h, forcing);
            self.state.phase_index += 1;
            if self.state.phase_index == steps_per_period {
                self.state.phase_index = 0;
                self.state.periods += 1;
            }
            self.maybe_start_lyapunov();
        }
    }

    /// A sub-step from `from` to `to` (both offsets past the current grid point, to ≤ h).
    fn partial_step<const LOCATE: bool, const TANGENT: bool>(&mut self, from: f64, to: f64) {
        let j = 2 * self.state.phase_index as usize;
        let forcing = [from, 0.5 * (from + to), to].map(|offset| self.forcing_after(j, offset));
        self.step::<LOCATE, TANGENT>(j, from, to - from, forcing);
        if to >= self.grid.h {
            self.state.offset = 0.0;
            self.state.phase_index += 1;
            if self.state.phase_index == self.grid.steps_per_period {
                self.state.phase_index = 0;
                self.state.periods += 1;
            }
            self.maybe_start_lyapunov();
        } else {
            self.state.offset = to;
        }
    }

    #[inline]
    fn forcing_after(&self, half_index: usize, offset: f64) -> Forcing {
        let phase = self.grid.phase_after(half_index, offset);
        self.params.forcing(phase.cos_mesh, phase.sin_error)
    }

    /// One step of length `dt` starting `from` past table point `half_index`, with its forcing.
    #[inline(always)]
    fn step<const LOCATE: bool, const TANGENT: bool>(
        &mut self,
        half_index: usize,
        from: f64,
        dt: f64,
        forcing: [Forcing; 3],
    ) {
        let s = &self.state;
        let y = Vector {
            x: s.x,
            v: s.v,
            dx: s.tangent_x,
            dv: s.tangent_v,
        };
        let y = if LOCATE {
            self.located_step::<TANGENT>(y, half_index, from, dt, forcing)
        } else {
            let kinked = Kinked { b: self.params.b };
            rk4::<_, TANGENT>(&self.params, kinked, y, dt, forcing)
        };
        self.state.x = y.x;
        self.state.v = y.v;
        if TANGENT {
            self.state.tangent_x = y.dx;
            self.state.tangent_v = y.dv;
            self.renormalise_tangent();
        }
    }

    /// RK4 on one smooth branch, split at each located contact switch.
    #[inline(always)]
    fn located_step<const TANGENT: bool>(
        &mut self,
        y: Vector,
        half_index: usize,
        from: f64,
        dt: f64,
        forcing: [Forcing; 3],
    ) -> Vector {
        let b = self.params.b;
        let region = self.state.region;
        let trial = rk4::<_, TANGENT>(&self.params, region.branch(b), y, dt, forcing);
        let landed = Region::of(trial.x, b);
        if landed == region {
            return trial;
        }
        self.split_step::<TANGENT>(y, half_index, from, dt, trial)
    }

    /// The slow path of `located_step`: the trial step left its region. Inlined: as a call, its
    /// return slot forced the fast path's state through memory (measured 16 % slower per sub-step,
    /// docs/PERFORMANCE.md).
    #[inline(always)]
    fn split_step<const TANGENT: bool>(
        &mut self,
        mut y: Vector,
        half_index: usize,
        mut from: f64,
        mut remaining: f64,
        mut trial: Vector,
    ) -> Vector {
        let b = self.params.b;
        for _ in 0..MAX_SWITCHES_PER_STEP {
            let region = self.state.region;
            let landed = Region::of(trial.x, b);
            if landed == region {
                return trial;
            }
            let (boundary, next_region) = region.exit_towards(landed, b);
            let (elapsed, at_switch) = self.find_crossing::<TANGENT>(
                y,
                region.branch(b),
                half_index,
                from,
                remaining,
                boundary,
                trial,
            );
            y = at_switch;
            from += elapsed;
            remaining -= elapsed;
            self.state.region = next_region;
            let forcing = [from, from + 0.5 * remaining, from + remaining]
                .map(|offset| self.forcing_after(half_index, offset));
            trial = rk4::<_, TANGENT>(&self.params, next_region.branch(b), y, remaining, forcing);
        }
        // Chattering on a boundary: finish with the kinked field and trust the end point's region.
        let forcing = [from, from + 0.5 * remaining, from + remaining]
            .map(|offset| self.forcing_after(half_index, offset));
        let end = rk4::<_, TANGENT>(&self.params, Kinked { b }, y, remaining, forcing);
        self.state.region = Region::of(end.x, b);
        end
    }

    /// The step length τ in (0, dt] at which the RK4 step on `branch` reaches x = `boundary`, and
    /// the state there. Newton's method with the step's own velocity as slope, kept inside a
    /// shrinking bracket (bisection when Newton leaves it).
    #[allow(clippy::too_many_arguments)]
    fn find_crossing<const TANGENT: bool>(
        &self,
        y: Vector,
        branch: Branch,
        half_index: usize,
        from: f64,
        dt: f64,
        boundary: f64,
        end: Vector,
    ) -> (f64, Vector) {
        let step_to = |tau: f64| -> Vector {
            let forcing = [from, from + 0.5 * tau, from + tau]
                .map(|offset| self.forcing_after(half_index, offset));
            rk4::<_, TANGENT>(&self.params, branch, y, tau, forcing)
        };
        locate_crossing(
            y,
            end,
            dt,
            |s| s.x - boundary,
            |s| s.v,
            step_to,
            boundary.abs().max(1.0),
        )
    }

    fn renormalise_tangent(&mut self) {
        let s = &mut self.state;
        let largest = s.tangent_x.abs().max(s.tangent_v.abs());
        if (RENORMALISE_BELOW..=RENORMALISE_ABOVE).contains(&largest) || largest == 0.0 {
            return;
        }
        if !largest.is_finite() {
            return; // the caller's finiteness check reports it
        }
        // Divide by 2^e exactly, with e the binary exponent of the largest component.
        let exponent = ((largest.to_bits() >> 52) & 0x7ff) as i64 - 1023;
        let scale = f64::from_bits(((1023 - exponent) as u64) << 52);
        s.tangent_x *= scale;
        s.tangent_v *= scale;
        s.tangent_exponent += exponent;
    }

    /// All state values finite?
    pub fn is_finite(&self) -> bool {
        let s = &self.state;
        s.x.is_finite() && s.v.is_finite() && s.tangent_x.is_finite() && s.tangent_v.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solver(params: Params, steps_per_period: u32, locate_contacts: bool) -> Solver {
        let settings = Settings {
            steps_per_period,
            locate_contacts,
            tangent: true,
        };
        Solver::new(params, settings, 0.0, 0.0, 0.0, 0.0)
    }

    fn periods_later(solver: &mut Solver, periods: u64) -> (f64, f64) {
        let steps = solver.grid_point().steps + periods * solver.settings.steps_per_period as u64;
        solver.advance_to(GridPoint { steps, offset: 0.0 });
        (solver.state().x, solver.state().v)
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
        whole.advance_to(GridPoint {
            steps: 10 * n,
            offset: 0.0,
        });
        let mut by_period = solver(p, n as u32, true);
        for k in 1..=10 {
            by_period.advance_to(GridPoint {
                steps: k * n,
                offset: 0.0,
            });
        }
        let mut by_step = solver(p, n as u32, true);
        for k in 1..=10 * n {
            by_step.advance_to(GridPoint {
                steps: k,
                offset: 0.0,
            });
        }
        assert_eq!(whole.state(), by_period.state());
        assert_eq!(whole.state(), by_step.state());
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
                chopped.advance_to(target);
                assert!((chopped.time() - (t0 - h + fraction * h)).abs() < 1e-12);
            }
            chopped.advance_to(chopped.grid_point_of(t0));
            assert_eq!(chopped.state().offset, 0.0);
        }
        straight.advance_to(GridPoint {
            steps: 400,
            offset: 0.0,
        });
        // Both are 4th-order discretisations of the same solution: compare each with a fine one.
        let mut fine = solver(light_load(0.16), 12_800, true);
        fine.advance_to(GridPoint {
            steps: 2 * 12_800,
            offset: 0.0,
        });
        let error = |s: &Solver| {
            (s.state().x - fine.state().x).abs() + (s.state().v - fine.state().v).abs()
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
            s.state().tangent_exponent < -600,
            "renormalised by powers of two"
        );
    }

    #[test]
    fn lyapunov_accumulates_from_its_start_time() {
        let p = light_load(0.16);
        let mut s = solver(p, 200, true);
        s.set_lyapunov_start(10.0 * TAU);
        periods_later(&mut s, 5);
        assert_eq!(s.lyapunov(), 0.0);
        periods_later(&mut s, 10);
        assert!(s.state().lyapunov_started);
        assert_eq!(s.state().lyapunov_time, 10.0 * TAU);
    }

    #[test]
    fn small_angle_sin_cos_matches_libm() {
        for i in -100..=100 {
            let angle = i as f64 * 0.0025;
            let (s, c) = small_angle_sin_cos(angle);
            assert!((s - angle.sin()).abs() < 2e-16 && (c - angle.cos()).abs() < 2e-16);
        }
    }
}
