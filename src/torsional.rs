//! GearPairTorsional: the two-inertia torsional model of the paper's eq. 1, before its reduction
//! to one coordinate, in SI units, for coupling with motors, shafts and loads:
//!
//! ```text
//! I1·θ1'' = T1 − rb1·F        I2·θ2'' = rb2·F − T2
//! F = k·f̄(δ) + ch·δ'          δ = rb1·θ1 − rb2·θ2 − e            (mesh deflection, eq. 9)
//! k = km·(1 + eps·cos(z1·θ1))  e = ea·sin(z1·θ1 + phiE)           (static transmission error)
//! ```
//!
//! The mesh phase follows the pinion angle, so the mesh frequency is whatever speed the rest of
//! the drivetrain gives the pinion; at constant pinion speed Ω1 it is the paper's constant mesh
//! frequency z1·Ω1 and δ obeys eq. 14 with m_e = I2/rb2² (I1 → ∞), which `GearPair` solves in
//! dimensionless form. Integrated with fixed RK4 sub-steps of `stepSize` seconds, with the same
//! contact location as `GearPair`; the dissipated energy ∫ch·δ'² dt is integrated alongside.
//! The states are θ1, ω1 and the relative displacement rb1·θ1 − rb2·θ2 with its rate, so the
//! mesh deflection keeps its precision however many turns the gears have made.

use crate::fmu::{units, Model, ModelInfo, Unit};
use crate::model::{clearance, Branch, Region};
use crate::state_blob::{Reader, Writer};
use crate::stepping::{grid_steps, locate_crossing, GridPoint};
use crate::variables::{Start, VarType, Variability::*, Variable};

pub const I1: usize = 0;
pub const I2: usize = 1;
pub const RB1: usize = 2;
pub const RB2: usize = 3;
pub const Z1: usize = 4;
pub const KM: usize = 5;
pub const EPS: usize = 6;
pub const CH: usize = 7;
pub const BACKLASH: usize = 8;
pub const EA: usize = 9;
pub const PHI_E: usize = 10;
pub const STEP_SIZE: usize = 11;
pub const LOCATE_CONTACTS: usize = 12;
pub const T1: usize = 13;
pub const T2: usize = 14;
pub const THETA1: usize = 15;
pub const OMEGA1: usize = 16;
pub const THETA2: usize = 17;
pub const OMEGA2: usize = 18;
pub const MESH_FORCE: usize = 19;
pub const DTE: usize = 20;
pub const MESH_DEFLECTION: usize = 21;
pub const CONTACT: usize = 22;
pub const DISSIPATED_ENERGY: usize = 23;
pub const INPUT_WORK: usize = 24;
pub const KINETIC_ENERGY: usize = 25;
pub const ELASTIC_ENERGY: usize = 26;

const KG_M2: Option<&str> = Some("kg.m2");
const M: Option<&str> = Some("m");
const RAD: Option<&str> = Some("rad");
const RAD_S: Option<&str> = Some("rad/s");
const N_M: Option<&str> = Some("N.m");
const J: Option<&str> = Some("J");

const UNITS: &[Unit] = &[
    units::KG_M2,
    units::M,
    units::N_PER_M,
    units::N_S_PER_M,
    units::N,
    units::N_M,
    units::J,
    units::RAD,
    units::RAD_PER_S,
    units::S,
];

/// Default: a pinion of 20 teeth driving a wheel of twice its base radius; m_e = 1.11 kg,
/// natural frequency sqrt(km/m_e) = 13.4 krad/s, damping ratio 0.05, half backlash 5 µm.
#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("I1", 1, Fixed, Start::Real(2e-3), (Some(1e-12), Some(1e30)), KG_M2,
        "pinion moment of inertia"),
    Variable::parameter("I2", 2, Fixed, Start::Real(8e-3), (Some(1e-12), Some(1e30)), KG_M2,
        "wheel moment of inertia"),
    Variable::parameter("rb1", 3, Fixed, Start::Real(0.03), (Some(1e-6), Some(100.0)), M,
        "pinion base radius"),
    Variable::parameter("rb2", 4, Fixed, Start::Real(0.06), (Some(1e-6), Some(100.0)), M,
        "wheel base radius (gear ratio rb2/rb1)"),
    Variable::parameter("z1", 5, Fixed, Start::Integer(20), (Some(1.0), Some(10_000.0)), None,
        "pinion teeth: the mesh phase is z1*theta1"),
    Variable::parameter("km", 6, Tunable, Start::Real(2e8), (Some(0.0), None), Some("N/m"),
        "mean mesh stiffness"),
    Variable::parameter("eps", 7, Tunable, Start::Real(0.1), (Some(0.0), Some(0.999)), None,
        "stiffness fluctuation: k = km*(1 + eps*cos(z1*theta1))"),
    Variable::parameter("ch", 8, Tunable, Start::Real(1490.7), (Some(0.0), None), Some("N.s/m"),
        "mesh damping coefficient (damping ratio xi = ch/(2*sqrt(km*m_e)), m_e of the paper's eq. 12)"),
    Variable::parameter("backlash", 9, Tunable, Start::Real(1e-5), (Some(0.0), None), M,
        "total backlash 2b along the line of action"),
    Variable::parameter("ea", 10, Tunable, Start::Real(3e-6), (None, None), M,
        "static transmission error amplitude: e = ea*sin(z1*theta1 + phiE)"),
    Variable::parameter("phiE", 11, Fixed, Start::Real(0.0), (None, None), RAD,
        "static transmission error phase"),
    Variable::parameter("stepSize", 12, Fixed, Start::Real(2e-6), (Some(1e-12), Some(1.0)), Some("s"),
        "RK4 sub-step; resolve the mesh natural period 2*pi*sqrt(m_e/km) with ~100 or more"),
    Variable::parameter("locateContacts", 13, Fixed, Start::Boolean(true), (None, None), None,
        "split RK4 sub-steps where the deflection crosses +-backlash/2 (4th order kept)"),
    Variable::input("T1", 14, 0.0, N_M, "driving torque on the pinion").within(-1e12, 1e12),
    Variable::input("T2", 15, 0.0, N_M, "load torque on the wheel (resisting)").within(-1e12, 1e12),
    Variable::output("theta1", 16, Continuous, Start::Real(0.0), RAD,
        "pinion angle; its start value is the initial condition", &[]).within(-1e12, 1e12),
    Variable::output("omega1", 17, Continuous, Start::Real(0.0), RAD_S,
        "pinion speed; its start value is the initial condition", &[]).within(-1e12, 1e12),
    Variable::output("theta2", 18, Continuous, Start::Real(0.0), RAD,
        "wheel angle; its start value is the initial condition", &[]).within(-1e12, 1e12),
    Variable::output("omega2", 19, Continuous, Start::Real(0.0), RAD_S,
        "wheel speed; its start value is the initial condition", &[]).within(-1e12, 1e12),
    Variable::output("meshForce", 20, Continuous, Start::None(VarType::Real), Some("N"),
        "dynamic mesh force k*f(delta) + ch*delta'", &[]),
    Variable::output("dte", 21, Continuous, Start::None(VarType::Real), M,
        "dynamic transmission error rb1*theta1 - rb2*theta2 (paper eq. 8)", &[]),
    Variable::output("meshDeflection", 22, Continuous, Start::None(VarType::Real), M,
        "delta = dte - e (paper eq. 9), the coordinate of eq. 17 times its displacement scale", &[]),
    Variable::output("contact", 23, Discrete, Start::None(VarType::Integer), None,
        "+1 drive-side contact, 0 separated, -1 back-side contact", &[]),
    Variable::output("dissipatedEnergy", 24, Continuous, Start::None(VarType::Real), J,
        "energy dissipated by mesh damping since the start", &[]),
    Variable::output("inputWork", 25, Continuous, Start::None(VarType::Real), J,
        "work of T1 minus work against T2 since the start", &[]),
    Variable::output("kineticEnergy", 26, Continuous, Start::None(VarType::Real), J,
        "(I1*omega1^2 + I2*omega2^2)/2", &[]),
    Variable::output("elasticEnergy", 27, Continuous, Start::None(VarType::Real), J,
        "k*f(delta)^2/2", &[]),
];

/// Physical parameters and inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Params {
    i1: f64,
    i2: f64,
    rb1: f64,
    rb2: f64,
    z1: f64,
    km: f64,
    eps: f64,
    ch: f64,
    b: f64,
    ea: f64,
    cos_phi: f64,
    sin_phi: f64,
    t1: f64,
    t2: f64,
}

impl Params {
    fn of(values: &[f64]) -> Params {
        Params {
            i1: values[I1],
            i2: values[I2],
            rb1: values[RB1],
            rb2: values[RB2],
            z1: values[Z1],
            km: values[KM],
            eps: values[EPS],
            ch: values[CH],
            b: 0.5 * values[BACKLASH],
            ea: values[EA],
            cos_phi: values[PHI_E].cos(),
            sin_phi: values[PHI_E].sin(),
            t1: values[T1],
            t2: values[T2],
        }
    }
}

/// The integrated state: the pinion's angle and speed, the relative displacement
/// q = rb1·θ1 − rb2·θ2 (the dynamic transmission error) and its rate, and the dissipated energy.
/// Integrating q itself, rather than θ2, keeps the mesh deflection exact to rounding of its own
/// size however far the gears have turned.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Vector {
    theta1: f64,
    omega1: f64,
    relative: f64,
    relative_rate: f64,
    dissipated: f64,
}

impl Vector {
    fn of(p: &Params, theta1: f64, omega1: f64, theta2: f64, omega2: f64) -> Vector {
        Vector {
            theta1,
            omega1,
            relative: p.rb1 * theta1 - p.rb2 * theta2,
            relative_rate: p.rb1 * omega1 - p.rb2 * omega2,
            dissipated: 0.0,
        }
    }
    fn theta2(&self, p: &Params) -> f64 {
        (p.rb1 * self.theta1 - self.relative) / p.rb2
    }
    fn omega2(&self, p: &Params) -> f64 {
        (p.rb1 * self.omega1 - self.relative_rate) / p.rb2
    }
}

/// The mesh at one state: stiffness, deflection, its rate.
struct Mesh {
    stiffness: f64,
    deflection: f64,
    rate: f64,
}

fn mesh(p: &Params, y: &Vector) -> Mesh {
    let (sin, cos) = (p.z1 * y.theta1).sin_cos();
    let sin_error = sin * p.cos_phi + cos * p.sin_phi;
    let cos_error = cos * p.cos_phi - sin * p.sin_phi;
    Mesh {
        stiffness: p.km * (1.0 + p.eps * cos),
        deflection: y.relative - p.ea * sin_error,
        rate: y.relative_rate - p.ea * cos_error * p.z1 * y.omega1,
    }
}

/// How f̄ is evaluated: the kinked function, or one smooth branch.
#[derive(Clone, Copy)]
enum Spring {
    Kinked,
    Branch(Branch),
}

fn derivative(p: &Params, spring: Spring, y: &Vector) -> Vector {
    let m = mesh(p, y);
    let spring_force = match spring {
        Spring::Kinked => clearance(m.deflection, p.b),
        Spring::Branch(branch) => branch.gain * m.deflection - branch.offset,
    };
    let force = m.stiffness * spring_force + p.ch * m.rate;
    let pinion = (p.t1 - p.rb1 * force) / p.i1;
    let wheel = (p.rb2 * force - p.t2) / p.i2;
    Vector {
        theta1: y.omega1,
        omega1: pinion,
        relative: y.relative_rate,
        relative_rate: p.rb1 * pinion - p.rb2 * wheel,
        dissipated: p.ch * m.rate * m.rate,
    }
}

fn rk4(p: &Params, spring: Spring, y: Vector, dt: f64) -> Vector {
    let along = |y: Vector, k: Vector, s: f64| Vector {
        theta1: y.theta1 + s * k.theta1,
        omega1: y.omega1 + s * k.omega1,
        relative: y.relative + s * k.relative,
        relative_rate: y.relative_rate + s * k.relative_rate,
        dissipated: y.dissipated + s * k.dissipated,
    };
    let k1 = derivative(p, spring, &y);
    let k2 = derivative(p, spring, &along(y, k1, 0.5 * dt));
    let k3 = derivative(p, spring, &along(y, k2, 0.5 * dt));
    let k4 = derivative(p, spring, &along(y, k3, dt));
    let sum = |a: f64, b: f64, c: f64, d: f64| a + 2.0 * (b + c) + d;
    along(
        y,
        Vector {
            theta1: sum(k1.theta1, k2.theta1, k3.theta1, k4.theta1),
            omega1: sum(k1.omega1, k2.omega1, k3.omega1, k4.omega1),
            relative: sum(k1.relative, k2.relative, k3.relative, k4.relative),
            relative_rate: sum(
                k1.relative_rate,
                k2.relative_rate,
                k3.relative_rate,
                k4.relative_rate,
            ),
            dissipated: sum(k1.dissipated, k2.dissipated, k3.dissipated, k4.dissipated),
        },
        dt / 6.0,
    )
}

/// The integrator's mutable state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    y: Vector,
    input_work: f64,
    steps: u64,
    offset: f64,
    region: Region,
}

pub struct Sim {
    params: Params,
    locate: bool,
    t_start: f64,
    h: f64,
    state: State,
}

const MAX_SWITCHES_PER_STEP: usize = 8;

impl Sim {
    fn time(&self) -> f64 {
        self.t_start + self.state.steps as f64 * self.h + self.state.offset
    }

    fn grid_point_of(&self, t: f64) -> GridPoint {
        let (steps, on_grid) = grid_steps(t, self.t_start, self.h);
        let offset = if on_grid {
            0.0
        } else {
            let grid_time = self.t_start + steps as f64 * self.h;
            (t - grid_time).clamp(0.0, self.h * (1.0 - f64::EPSILON))
        };
        GridPoint { steps, offset }
    }

    fn advance_to(&mut self, target: GridPoint) {
        loop {
            let here = GridPoint {
                steps: self.state.steps,
                offset: self.state.offset,
            };
            if target <= here {
                return;
            }
            let end = if target.steps == here.steps {
                target.offset
            } else {
                self.h
            };
            self.sub_step(end - here.offset);
            if end >= self.h {
                self.state.steps += 1;
                self.state.offset = 0.0;
            } else {
                self.state.offset = end;
            }
        }
    }

    fn region_of(&self, y: &Vector) -> Region {
        Region::of(mesh(&self.params, y).deflection, self.params.b)
    }

    fn sub_step(&mut self, dt: f64) {
        let p = self.params;
        let start = self.state.y;
        let mut y = start;
        if !self.locate || p.b == 0.0 {
            y = rk4(&p, Spring::Kinked, y, dt);
        } else {
            let mut remaining = dt;
            let mut region = self.state.region;
            let mut trial = rk4(&p, Spring::Branch(region.branch(p.b)), y, remaining);
            let mut switches = 0;
            loop {
                let landed = self.region_of(&trial);
                if landed == region {
                    y = trial;
                    break;
                }
                if switches == MAX_SWITCHES_PER_STEP {
                    // Chattering on a boundary: finish with the kinked spring.
                    y = rk4(&p, Spring::Kinked, y, remaining);
                    region = self.region_of(&y);
                    break;
                }
                let (boundary, next) = region.exit_towards(landed, p.b);
                let spring = Spring::Branch(region.branch(p.b));
                let (elapsed, at) = locate_crossing(
                    y,
                    trial,
                    remaining,
                    |s| mesh(&p, s).deflection - boundary,
                    |s| mesh(&p, s).rate,
                    |tau| rk4(&p, spring, y, tau),
                    boundary.abs(),
                );
                y = at;
                remaining -= elapsed;
                region = next;
                switches += 1;
                trial = rk4(&p, Spring::Branch(region.branch(p.b)), y, remaining);
            }
            self.state.region = region;
        }
        // Torques are constant over the sub-step, so their work is exact for the angles reached.
        self.state.input_work +=
            p.t1 * (y.theta1 - start.theta1) - p.t2 * (y.theta2(&p) - start.theta2(&p));
        self.state.y = y;
    }
}

pub struct GearPairTorsional;

/// The state vector of the start values (the initial condition).
fn initial_vector(p: &Params, values: &[f64]) -> Vector {
    Vector::of(
        p,
        values[THETA1],
        values[OMEGA1],
        values[THETA2],
        values[OMEGA2],
    )
}

const DOCUMENTATION: &str = r#"<h2>Equations (SI units)</h2>
<pre>
I1 theta1'' = T1 - rb1 F            I2 theta2'' = rb2 F - T2
F = k f(delta) + ch delta'           delta = rb1 theta1 - rb2 theta2 - e
k = km (1 + eps cos(z1 theta1))      e = ea sin(z1 theta1 + phiE)
f(d) = d - b (d &gt; b), 0 (|d| &lt;= b), d + b (d &lt; -b),  b = backlash/2
</pre>
<p>The paper's eq. 1 before the reduction to one coordinate. The mesh phase follows the pinion angle,
so the mesh frequency follows the speed the drivetrain gives the pinion. At constant pinion speed
Omega1 (I1 very large) delta obeys the paper's eq. 14 with m_e = I2/rb2^2, and
meshDeflection / b_c equals GearPair's x with xi = ch/(2 sqrt(km m_e)), omega = z1 Omega1 / omega_0,
omega_0 = sqrt(km/m_e), b = backlash/(2 b_c), Fh = ea/b_c, Fm = T2/(rb2 km b_c), phi = phiE, t = omega_0 t_phys.</p>
<h2>Co-simulation ports</h2>
<p>Torque in, speed out: inputs T1 (driving torque on the pinion, N.m) and T2 (load torque on the wheel,
N.m, positive = resisting), held constant over a communication step; outputs theta1/omega1 and
theta2/omega2 (rad, rad/s). No output depends directly on an input, so there are no algebraic loops.</p>
<h2>Solver</h2>
<p>The integrated states are theta1, omega1, the relative displacement rb1 theta1 - rb2 theta2 and
its rate (theta2, omega2 are derived), so the mesh deflection does not lose precision as the angles grow.
Classical RK4 with fixed sub-steps of stepSize seconds on the grid t_start + k stepSize, with the
crossings of delta = +-b located and the sub-step split there (locateContacts). The dissipated energy
is integrated alongside; inputWork adds T1 dtheta1 - T2 dtheta2 per sub-step, exact for torques that are
constant over the step, so that inputWork = kineticEnergy + elasticEnergy + dissipatedEnergy (+ the
work of the stiffness and error excitation when eps or ea are not zero) up to the RK4 error.</p>
"#;

impl Model for GearPairTorsional {
    const INFO: ModelInfo = ModelInfo {
        identifier: "GearPairTorsional",
        description: "Spur-gear pair as two torsional inertias with backlash, time-varying mesh \
                      stiffness following the pinion angle and static transmission error \
                      (Wang, Shan & Chen 2022, eq. 1), SI units, torque in / speed out",
        variables: VARIABLES,
        units: UNITS,
        default_stop_time: 0.1,
        default_step_size: 1e-4,
        documentation: DOCUMENTATION,
    };
    type Sim = Sim;
    type State = State;

    fn start(values: &[f64], start_time: f64) -> Sim {
        let params = Params::of(values);
        let y = initial_vector(&params, values);
        let region = Region::of(mesh(&params, &y).deflection, params.b);
        Sim {
            params,
            locate: values[LOCATE_CONTACTS] != 0.0,
            t_start: start_time,
            h: values[STEP_SIZE],
            state: State {
                y,
                input_work: 0.0,
                steps: 0,
                offset: 0.0,
                region,
            },
        }
    }

    fn update(sim: &mut Sim, values: &[f64]) {
        let next = Params::of(values);
        if next.b != sim.params.b {
            sim.params = next;
            sim.state.region = sim.region_of(&sim.state.y);
        }
        sim.params = next;
    }

    fn output(sim: Option<&Sim>, values: &[f64], _start_time: f64, index: usize) -> f64 {
        // From the values, not the simulator's copy: outputs of candidate values are checked
        // before they are committed.
        let p = Params::of(values);
        let (y, input_work) = match sim {
            Some(s) => (s.state.y, s.state.input_work),
            None => (initial_vector(&p, values), 0.0),
        };
        let m = mesh(&p, &y);
        let spring = clearance(m.deflection, p.b);
        match index {
            THETA1 => y.theta1,
            OMEGA1 => y.omega1,
            THETA2 => y.theta2(&p),
            OMEGA2 => y.omega2(&p),
            MESH_FORCE => m.stiffness * spring + p.ch * m.rate,
            DTE => y.relative,
            MESH_DEFLECTION => m.deflection,
            CONTACT => Region::of(m.deflection, p.b).contact_code() as f64,
            DISSIPATED_ENERGY => y.dissipated,
            INPUT_WORK => input_work,
            KINETIC_ENERGY => {
                let omega2 = y.omega2(&p);
                0.5 * (p.i1 * y.omega1 * y.omega1 + p.i2 * omega2 * omega2)
            }
            ELASTIC_ENERGY => 0.5 * m.stiffness * spring * spring,
            other => unreachable!("row {other} is not an output"),
        }
    }

    fn time(sim: &Sim) -> f64 {
        sim.time()
    }

    fn sub_steps_to(sim: &Sim, t: f64) -> u64 {
        sim.grid_point_of(t).steps.saturating_sub(sim.state.steps)
    }

    fn advance(sim: &mut Sim, t: f64) {
        let target = sim.grid_point_of(t);
        sim.advance_to(target);
    }

    fn is_finite(sim: &Sim) -> bool {
        let y = &sim.state.y;
        [
            y.theta1,
            y.omega1,
            y.relative,
            y.relative_rate,
            y.dissipated,
            sim.state.input_work,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    fn state(sim: &Sim) -> State {
        sim.state
    }

    fn restore(_existing: Option<Sim>, values: &[f64], start_time: f64, state: State) -> Sim {
        let mut sim = Self::start(values, start_time);
        sim.state = state;
        sim
    }

    fn write_state(s: &State, out: &mut Writer) {
        let y = &s.y;
        for value in [
            y.theta1,
            y.omega1,
            y.relative,
            y.relative_rate,
            y.dissipated,
            s.input_work,
        ] {
            out.f64(value);
        }
        out.u64(s.steps);
        out.f64(s.offset);
        out.region(s.region);
    }

    fn read_state(r: &mut Reader, values: &[f64], _start_time: f64) -> Result<State, String> {
        let state = State {
            y: Vector {
                theta1: r.finite("theta1")?,
                omega1: r.finite("omega1")?,
                relative: r.finite("relative displacement")?,
                relative_rate: r.finite("relative velocity")?,
                dissipated: r.finite("dissipated energy")?,
            },
            input_work: r.finite("input work")?,
            steps: r.u64()?,
            offset: r.finite("offset")?,
            region: r.region()?,
        };
        if state.steps >= 1 << 53 {
            return Err(format!(
                "the serialized state is {} sub-steps in: more than 2^53",
                state.steps
            ));
        }
        if !(0.0..values[STEP_SIZE]).contains(&state.offset) {
            return Err(format!(
                "the serialized state's offset {} is outside one sub-step",
                state.offset
            ));
        }
        Ok(state)
    }
}

/// m_e of the paper's eq. 12.
pub fn equivalent_mass(values: &[f64]) -> f64 {
    let (i1, i2, rb1, rb2) = (values[I1], values[I2], values[RB1], values[RB2]);
    i1 * i2 / (i1 * rb2 * rb2 + i2 * rb1 * rb1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gear_pair::{self, GearPair};
    use crate::variables::check_table;
    use std::f64::consts::TAU;

    fn defaults() -> Vec<f64> {
        VARIABLES.iter().map(Variable::start_value).collect()
    }

    #[test]
    fn the_table_is_consistent() {
        check_table(VARIABLES);
        for (row, v) in VARIABLES.iter().enumerate() {
            assert_eq!(v.value_reference as usize, row + 1, "{}", v.name);
        }
        // The default damping coefficient is a damping ratio of 0.05 with m_e of eq. 12.
        let values = defaults();
        let xi = values[CH] / (2.0 * (values[KM] * equivalent_mass(&values)).sqrt());
        assert!((xi - 0.05).abs() < 1e-4, "{xi}");
    }

    /// At constant pinion speed (I1 huge) the mesh deflection is GearPair's x times b_c.
    #[test]
    fn constant_pinion_speed_reduces_to_the_dimensionless_model() {
        let (xi, eps, b, fm, fh, phi) = (0.1, 0.1, 0.5, 0.1, 0.1, 0.3);
        let steps_per_period = 2000u32;
        let periods = 60u64;
        // The dimensionless run.
        let mut gp_values: Vec<f64> = gear_pair::VARIABLES
            .iter()
            .map(Variable::start_value)
            .collect();
        gp_values[gear_pair::XI] = xi;
        gp_values[gear_pair::EPS] = eps;
        gp_values[gear_pair::B] = b;
        gp_values[gear_pair::FM] = fm;
        gp_values[gear_pair::FH] = fh;
        gp_values[gear_pair::PHI] = phi;
        gp_values[gear_pair::STEPS_PER_PERIOD] = steps_per_period as f64;
        let mut gp = GearPair::start(&gp_values, 0.0);
        // The torsional run with the scaling of eq. 15-16.
        let b_c = 1e-5;
        let mut v = defaults();
        v[I1] = 1e20;
        let m_e = equivalent_mass(&v);
        let omega_0 = (v[KM] / m_e).sqrt();
        let mesh_frequency = omega_0; // omega = 1
        let pinion_speed = mesh_frequency / v[Z1];
        v[EPS] = eps;
        v[CH] = 2.0 * xi * m_e * omega_0;
        v[BACKLASH] = 2.0 * b * b_c;
        v[EA] = fh * b_c;
        v[PHI_E] = phi;
        v[T2] = fm * b_c * v[KM] * v[RB2];
        v[T1] = v[T2] * v[RB1] / v[RB2];
        v[STEP_SIZE] = TAU / mesh_frequency / steps_per_period as f64;
        // delta(0) = 0 and delta'(0) = 0, as GearPair's x(0) = v(0) = 0.
        v[OMEGA1] = pinion_speed;
        v[THETA2] = -v[EA] * phi.sin() / v[RB2];
        v[OMEGA2] = (v[RB1] - v[EA] * phi.cos() * v[Z1]) * pinion_speed / v[RB2];
        let mut torsional = GearPairTorsional::start(&v, 0.0);
        let mut worst: f64 = 0.0;
        for k in 1..=periods {
            GearPair::advance(&mut gp, k as f64 * TAU);
            GearPairTorsional::advance(&mut torsional, k as f64 * TAU / mesh_frequency);
            let x = GearPair::output(Some(&gp), &gp_values, 0.0, gear_pair::X);
            let delta = GearPairTorsional::output(Some(&torsional), &v, 0.0, MESH_DEFLECTION);
            worst = worst.max((delta / b_c - x).abs() / x.abs().max(1e-3));
        }
        eprintln!("torsional vs GearPair: largest relative difference {worst:e}");
        assert!(worst < 1e-8, "largest relative difference {worst}");
    }

    /// The same motion after 10^4 more pinion turns: the mesh force must not notice. (Base radii
    /// that are powers of two make the start angles' relative displacement exact, so only the
    /// integration could lose precision; with absolute angles as states it lost ~1e-7 here.)
    #[test]
    fn precision_does_not_depend_on_how_far_the_gears_have_turned() {
        let run = |turns: f64| {
            let mut v = defaults();
            v[RB1] = 0.25;
            v[RB2] = 0.5;
            v[I1] = 0.15;
            v[I2] = 0.6;
            v[T1] = 20.0;
            v[T2] = 38.0;
            v[OMEGA1] = 100.0;
            v[OMEGA2] = 50.0;
            v[THETA1] = std::f64::consts::TAU * turns;
            v[THETA2] = std::f64::consts::TAU * turns * v[RB1] / v[RB2];
            let mut sim = GearPairTorsional::start(&v, 0.0);
            GearPairTorsional::advance(&mut sim, 0.01);
            GearPairTorsional::output(Some(&sim), &v, 0.0, MESH_FORCE)
        };
        let (near, far) = (run(0.0), run(1e4));
        assert!((near - far).abs() < 1e-9 * near.abs(), "{near} vs {far}");
    }

    #[test]
    fn rigid_gears_turn_as_one_and_energy_balances() {
        let mut v = defaults();
        v[BACKLASH] = 0.0;
        v[KM] = 1e10;
        v[EPS] = 0.0;
        v[EA] = 0.0;
        v[CH] = 2.0 * 0.2 * (v[KM] * equivalent_mass(&v)).sqrt();
        v[STEP_SIZE] = 2e-7;
        v[T1] = 10.0;
        v[T2] = 5.0;
        let mut sim = GearPairTorsional::start(&v, 0.0);
        let duration = 0.02;
        GearPairTorsional::advance(&mut sim, duration);
        let out = |index| GearPairTorsional::output(Some(&sim), &v, 0.0, index);
        // Rigid body: the pinion sees T1 − T2·rb1/rb2 on I1 + I2·(rb1/rb2)².
        let ratio = v[RB2] / v[RB1];
        let inertia = v[I1] + v[I2] / (ratio * ratio);
        let acceleration = (v[T1] - v[T2] / ratio) / inertia;
        let theta1 = 0.5 * acceleration * duration * duration;
        assert!(
            (out(THETA1) - theta1).abs() < 1e-4 * theta1,
            "{} vs {theta1}",
            out(THETA1)
        );
        assert!((out(OMEGA1) / out(OMEGA2) - ratio).abs() < 1e-4 * ratio);
        let stored = out(KINETIC_ENERGY) + out(ELASTIC_ENERGY) + out(DISSIPATED_ENERGY);
        let work = out(INPUT_WORK);
        let imbalance = (work - stored).abs() / work;
        eprintln!(
            "energy balance: work {work} J, stored + dissipated {stored} J, relative {imbalance:e}"
        );
        assert!(imbalance < 1e-6, "work {work}, stored {stored}");
    }
}
