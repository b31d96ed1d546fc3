//! Clutch: a friction clutch between two inertias with stick–slip (after the Modelica Standard
//! Library's `Rotational.Components.Clutch`), torques in and speeds out:
//!
//! ```text
//! slipping: J1·w1' = T1 − Tf,  J2·w2' = Tf − T2,  Tf = ±muKinetic·normalForce·radius (against w1 − w2)
//! stuck:    w1 = w2,  (J1 + J2)·w' = T1 − T2,  Tf = (J2·T1 + J1·T2)/(J1 + J2), |Tf| ≤ muStatic·normalForce·radius
//! ```
//! Three modes; the guards are the slip speed w1 − w2 and the two margins of the static limit.
//! The lock is located inside a sub-step (and resets both speeds to the common one, momentum
//! kept); the break-away follows the held inputs, so it happens where they change.

#[cfg(test)]
mod tests;

use crate::core::model::{
    Bound, Capabilities, Declaration, Inside, Interface, Jump, ModelInfo, Now, Services, Stepping,
};
use crate::core::units::symbol::*;
use crate::core::variables::{vr, Start, VarType, Variability::*, Variable};

crate::rows! {
    J1, J2, RADIUS, MU_KINETIC, MU_STATIC, STEP_SIZE, T1, T2, NORMAL_FORCE, W1, W2,
    FRICTION_TORQUE, LOCKED, DISSIPATED_ENERGY, DER_W1, DER_W2, DER_DISSIPATED_ENERGY,
    SLIP_SPEED, MARGIN_FORWARD, MARGIN_BACKWARD,
}

const SPEEDS: &[u32] = &[vr(W1), vr(W2)];
const INPUTS: &[u32] = &[vr(T1), vr(T2), vr(NORMAL_FORCE)];
const ALL: &[u32] = &[vr(T1), vr(T2), vr(NORMAL_FORCE), vr(W1), vr(W2)];

#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("J1", vr(J1), Fixed, Start::Real(0.05), (Some(1e-9), Some(1e6)), KG_M2, "inertia on the driving side"),
    Variable::parameter("J2", vr(J2), Fixed, Start::Real(0.1), (Some(1e-9), Some(1e6)), KG_M2, "inertia on the driven side"),
    Variable::parameter("radius", vr(RADIUS), Tunable, Start::Real(0.1), (Some(0.0), Some(10.0)), M, "effective friction radius"),
    Variable::parameter("muKinetic", vr(MU_KINETIC), Tunable, Start::Real(0.3), (Some(0.0), Some(10.0)), None, "kinetic friction coefficient"),
    Variable::parameter("muStatic", vr(MU_STATIC), Tunable, Start::Real(0.35), (Some(0.0), Some(10.0)), None, "static friction coefficient (at least muKinetic)"),
    Variable::parameter("stepSize", vr(STEP_SIZE), Fixed, Start::Real(1e-4), (Some(1e-9), Some(1.0)), S, "RK4 sub-step (Co-Simulation)"),
    Variable::input("T1", vr(T1), 0.0, N_M, "driving torque on inertia 1").within(-1e9, 1e9),
    Variable::input("T2", vr(T2), 0.0, N_M, "load torque resisting inertia 2").within(-1e9, 1e9),
    Variable::input("normalForce", vr(NORMAL_FORCE), 0.0, N, "clutch normal force").within(0.0, 1e9),
    Variable::output("w1", vr(W1), Continuous, Start::Real(0.0), RAD_S, "speed of inertia 1; its start value is the initial condition", &[]).within(-1e9, 1e9),
    Variable::output("w2", vr(W2), Continuous, Start::Real(0.0), RAD_S, "speed of inertia 2; its start value is the initial condition", &[]).within(-1e9, 1e9),
    Variable::output("frictionTorque", vr(FRICTION_TORQUE), Continuous, Start::None(VarType::Real), N_M, "torque the clutch transmits from 1 to 2", ALL),
    Variable::output("locked", vr(LOCKED), Discrete, Start::None(VarType::Integer), None, "1 while stuck, else 0; the break-away follows the inputs", ALL),
    Variable::output("dissipatedEnergy", vr(DISSIPATED_ENERGY), Continuous, Start::None(VarType::Real), J, "energy dissipated by slip since the start", &[]),
    Variable::local("der(w1)", vr(DER_W1), RAD_S2, "dw1/dt in the mode fixed since the last event").derivative_of(vr(W1)).depending_on(ALL),
    Variable::local("der(w2)", vr(DER_W2), RAD_S2, "dw2/dt in the mode fixed since the last event").derivative_of(vr(W2)).depending_on(ALL),
    Variable::local("der(dissipatedEnergy)", vr(DER_DISSIPATED_ENERGY), W, "|Tf|*|w1 - w2| while slipping").derivative_of(vr(DISSIPATED_ENERGY)).depending_on(ALL),
    Variable::local("slipSpeed", vr(SLIP_SPEED), RAD_S, "w1 - w2: the event indicator of the lock").depending_on(SPEEDS),
    Variable::local("marginForward", vr(MARGIN_FORWARD), N_M, "muStatic*normalForce*radius - torque to stay stuck: break-away forward below 0").depending_on(INPUTS),
    Variable::local("marginBackward", vr(MARGIN_BACKWARD), N_M, "muStatic*normalForce*radius + torque to stay stuck: break-away backward below 0").depending_on(INPUTS),
];

const DOCUMENTATION: &str = "<h2>Equations</h2><pre>slipping: J1 w1' = T1 - Tf, J2 w2' = Tf - T2, \
    Tf = muKinetic normalForce radius sign(w1 - w2)\nstuck: w1 = w2, (J1 + J2) w' = T1 - T2, Tf = (J2 T1 + J1 T2)/(J1 + J2)</pre>\
    <p>Stuck while |Tf| stays within muStatic normalForce radius. Co-Simulation: RK4 sub-steps of stepSize, split \
    where the slip speed reaches 0 (the lock: both speeds set to the common one, momentum kept); the break-away \
    happens where the held inputs change. Model Exchange: event indicators slipSpeed, marginForward, \
    marginBackward; every mode change reports valuesOfContinuousStatesChanged.</p>";

/// Slipping with w1 > w2 or w1 < w2, or stuck.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engagement {
    SlipForward,
    SlipBackward,
    Stuck,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    j1: f64,
    j2: f64,
    t1: f64,
    t2: f64,
    kinetic: f64,
    fixed: f64,
}

impl Params {
    /// The friction torque that keeps w1 = w2.
    fn holding(&self) -> f64 {
        (self.j2 * self.t1 + self.j1 * self.t2) / (self.j1 + self.j2)
    }

    /// The mode at zero slip.
    fn at_zero_slip(&self) -> Engagement {
        match self.holding() {
            t if t > self.fixed => Engagement::SlipForward,
            t if t < -self.fixed => Engagement::SlipBackward,
            _ => Engagement::Stuck,
        }
    }

    /// The torque transmitted from 1 to 2.
    fn friction(&self, mode: Engagement) -> f64 {
        match mode {
            Engagement::SlipForward => self.kinetic,
            Engagement::SlipBackward => -self.kinetic,
            Engagement::Stuck => self.holding(),
        }
    }
}

pub struct Clutch;

/// (w1, w2, dissipated energy)
type State = [f64; 3];

impl Declaration for Clutch {
    const INFO: ModelInfo = ModelInfo {
        identifier: "Clutch",
        description: "Friction clutch between two inertias with stick-slip, torques in and speeds \
                      out, for drivetrain co-simulations",
        variables: VARIABLES,
        default_stop_time: 1.0,
        default_step_size: 1e-3,
        documentation: DOCUMENTATION,
        event_indicators: &[vr(SLIP_SPEED), vr(MARGIN_FORWARD), vr(MARGIN_BACKWARD)],
        capabilities: Capabilities::HYBRID,
    };
    const MODES: &'static [Engagement] = &[
        Engagement::SlipForward,
        Engagement::SlipBackward,
        Engagement::Stuck,
    ];
    const STEPPING: Stepping = Stepping::Rk4;
    const SERVICES: Services = Services::NONE;

    type State = State;
    type Tangents = [State; 0];
    type Tally = [f64; 0];
    type Guards = [f64; 3];
    type Mode = Engagement;
    type Params = Params;
    crate::autonomous!();
    type Field = (Params, Engagement);

    fn params(v: &[f64]) -> Params {
        let force = v[NORMAL_FORCE] * v[RADIUS];
        Params {
            j1: v[J1],
            j2: v[J2],
            t1: v[T1],
            t2: v[T2],
            kinetic: v[MU_KINETIC] * force,
            fixed: v[MU_STATIC] * force,
        }
    }

    fn grid(values: &[f64]) -> (f64, u32) {
        (values[STEP_SIZE], 1)
    }

    fn initial(values: &[f64]) -> State {
        [values[W1], values[W2], 0.0]
    }

    /// Stuck and slipping share the speeds w1 = w2: the state does not decide.
    fn mode_of(_p: &Params, _y: &State) -> Option<Engagement> {
        None
    }

    fn initial_mode(p: &Params, _stage: (), y: &State) -> Engagement {
        match y[0] - y[1] {
            slip if slip > 0.0 => Engagement::SlipForward,
            slip if slip < 0.0 => Engagement::SlipBackward,
            _ => p.at_zero_slip(),
        }
    }

    fn field(p: &Params, mode: Engagement) -> (Params, Engagement) {
        (*p, mode)
    }

    fn flow(&(p, mode): &(Params, Engagement), _stage: (), y: &State) -> State {
        let friction = p.friction(mode);
        let slip = y[0] - y[1];
        match mode {
            Engagement::Stuck => {
                let a = (p.t1 - p.t2) / (p.j1 + p.j2);
                [a, a, 0.0]
            }
            _ => [
                (p.t1 - friction) / p.j1,
                (friction - p.t2) / p.j2,
                friction * slip,
            ],
        }
    }

    fn jacobian_times(
        &(p, mode): &(Params, Engagement),
        _stage: (),
        _y: &State,
        d: &State,
    ) -> State {
        let dissipation = if mode == Engagement::Stuck {
            0.0
        } else {
            p.friction(mode) * (d[0] - d[1])
        };
        [0.0, 0.0, dissipation]
    }

    fn guards(p: &Params, y: &State) -> [f64; 3] {
        let holding = p.holding();
        [y[0] - y[1], p.fixed - holding, p.fixed + holding]
    }

    fn guard_rates(p: &Params, mode: Engagement, stage: (), y: &State) -> [f64; 3] {
        let f = Self::flow(&(*p, mode), stage, y);
        [f[0] - f[1], 0.0, 0.0]
    }

    fn guard_scale(p: &Params, guard: usize) -> f64 {
        match guard {
            0 => 1.0,
            _ => p.fixed.abs().max(1.0),
        }
    }

    fn domain(mode: Engagement) -> &'static [Bound] {
        const FORWARD: &[Bound] = &[Bound {
            guard: 0,
            inside: Inside::AboveZero,
        }];
        const BACKWARD: &[Bound] = &[Bound {
            guard: 0,
            inside: Inside::BelowZero,
        }];
        const STUCK: &[Bound] = &[
            Bound {
                guard: 1,
                inside: Inside::AtLeastZero,
            },
            Bound {
                guard: 2,
                inside: Inside::AtLeastZero,
            },
        ];
        match mode {
            Engagement::SlipForward => FORWARD,
            Engagement::SlipBackward => BACKWARD,
            Engagement::Stuck => STUCK,
        }
    }

    /// The lock keeps the momentum; a break-away starts slipping from the common speed.
    fn cross(
        p: &Params,
        _stage: (),
        y: &State,
        from: Engagement,
        guard: usize,
    ) -> Jump<Engagement, State> {
        match (from, guard) {
            (Engagement::Stuck, 1) => Jump::to(Engagement::SlipForward),
            (Engagement::Stuck, _) => Jump::to(Engagement::SlipBackward),
            _ => match p.at_zero_slip() {
                Engagement::Stuck => {
                    let w = (p.j1 * y[0] + p.j2 * y[1]) / (p.j1 + p.j2);
                    Jump {
                        mode: Engagement::Stuck,
                        reset: Some([w, w, y[2]]),
                    }
                }
                slipping => Jump::to(slipping),
            },
        }
    }

    fn locates(_values: &[f64]) -> bool {
        true
    }

    fn output(p: &Params, now: &Now<Self>, row: usize) -> f64 {
        match row {
            FRICTION_TORQUE => p.friction(now.mode),
            LOCKED => (now.mode == Engagement::Stuck) as u8 as f64,
            other => unreachable!("row {other} is not an output of Clutch"),
        }
    }

    fn check(values: &[f64], _interface: Interface) -> Result<(), String> {
        let (kinetic, fixed) = (values[MU_KINETIC], values[MU_STATIC]);
        if fixed < kinetic {
            return Err(format!(
                "muStatic = {fixed} is below muKinetic = {kinetic}: a stuck clutch would hold less \
                 than a slipping one transmits; set muStatic >= {kinetic}"
            ));
        }
        Ok(())
    }
}
