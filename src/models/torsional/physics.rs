//! The two-inertia torsional gear pair of the paper's eq. 1, in SI units:
//!
//! ```text
//! I1·θ1'' = T1 − rb1·F        I2·θ2'' = rb2·F − T2
//! F = k·f̄(δ) + ch·δ'          δ = rb1·θ1 − rb2·θ2 − e            (mesh deflection, eq. 9)
//! k = km·(1 + eps·cos(z1·θ1))  e = ea·sin(z1·θ1 + phiE)           (static transmission error)
//! ```
//! The integrated coordinates are θ1, ω1 and the relative displacement q = rb1·θ1 − rb2·θ2 (the
//! dynamic transmission error) with its rate, so the mesh deflection keeps its precision however
//! far the gears have turned; the dissipated energy ∫ch·δ'² dt is integrated alongside.

use super::table::*;
use crate::models::backlash::{clearance, Region};
use crate::numerics::fixed_step::{Field, Vector};

/// Physical parameters and inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    pub i1: f64,
    pub i2: f64,
    pub rb1: f64,
    pub rb2: f64,
    pub z1: f64,
    pub km: f64,
    pub eps: f64,
    pub ch: f64,
    /// Half backlash.
    pub b: f64,
    pub ea: f64,
    pub cos_phi: f64,
    pub sin_phi: f64,
    pub t1: f64,
    pub t2: f64,
}

impl Params {
    pub fn of(values: &[f64]) -> Params {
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

    /// m_e of the paper's eq. 12: the mass of the relative coordinate.
    pub fn equivalent_mass(&self) -> f64 {
        self.i1 * self.i2 / (self.i1 * self.rb2 * self.rb2 + self.i2 * self.rb1 * self.rb1)
    }
}

/// m_e of the paper's eq. 12.
pub fn equivalent_mass(values: &[f64]) -> f64 {
    Params::of(values).equivalent_mass()
}

/// The integrated state (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    pub theta1: f64,
    pub omega1: f64,
    pub relative: f64,
    pub relative_rate: f64,
    pub dissipated: f64,
}

impl State {
    pub fn of(p: &Params, theta1: f64, omega1: f64, theta2: f64, omega2: f64) -> State {
        State {
            theta1,
            omega1,
            relative: p.rb1 * theta1 - p.rb2 * theta2,
            relative_rate: p.rb1 * omega1 - p.rb2 * omega2,
            dissipated: 0.0,
        }
    }
    pub fn theta2(&self, p: &Params) -> f64 {
        (p.rb1 * self.theta1 - self.relative) / p.rb2
    }
    pub fn omega2(&self, p: &Params) -> f64 {
        (p.rb1 * self.omega1 - self.relative_rate) / p.rb2
    }
}

impl Vector for State {
    #[inline(always)]
    fn along(&self, k: &State, s: f64) -> State {
        State {
            theta1: self.theta1 + s * k.theta1,
            omega1: self.omega1 + s * k.omega1,
            relative: self.relative + s * k.relative,
            relative_rate: self.relative_rate + s * k.relative_rate,
            dissipated: self.dissipated + s * k.dissipated,
        }
    }

    #[inline(always)]
    fn rk4_sum(k1: &State, k2: &State, k3: &State, k4: &State) -> State {
        let sum = |a: f64, b: f64, c: f64, d: f64| a + 2.0 * (b + c) + d;
        State {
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
        }
    }
}

/// The mesh at one state: stiffness, deflection, its rate.
pub struct Mesh {
    pub stiffness: f64,
    pub deflection: f64,
    pub rate: f64,
}

pub fn mesh(p: &Params, y: &State) -> Mesh {
    let (sin, cos) = (p.z1 * y.theta1).sin_cos();
    let sin_error = sin * p.cos_phi + cos * p.sin_phi;
    let cos_error = cos * p.cos_phi - sin * p.sin_phi;
    Mesh {
        stiffness: p.km * (1.0 + p.eps * cos),
        deflection: y.relative - p.ea * sin_error,
        rate: y.relative_rate - p.ea * cos_error * p.z1 * y.omega1,
    }
}

/// The time derivative of the state on `field`.
pub fn derivative(p: &Params, field: Field<Region>, y: &State) -> State {
    let m = mesh(p, y);
    let spring_force = match field {
        Field::Kinked => clearance(m.deflection, p.b),
        Field::Branch(region) => region.branch(p.b).eval(m.deflection),
    };
    let force = m.stiffness * spring_force + p.ch * m.rate;
    let pinion = (p.t1 - p.rb1 * force) / p.i1;
    let wheel = (p.rb2 * force - p.t2) / p.i2;
    State {
        theta1: y.omega1,
        omega1: pinion,
        relative: y.relative_rate,
        relative_rate: p.rb1 * pinion - p.rb2 * wheel,
        dissipated: p.ch * m.rate * m.rate,
    }
}
