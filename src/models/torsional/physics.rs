//! The paper's eq. 1 (`DOCUMENTATION`) in the integrated coordinates θ1, ω1 and the relative
//! displacement q = rb1·θ1 − rb2·θ2 (the dynamic transmission error) with its rate, so that the
//! mesh deflection keeps its precision however far the gears have turned.

use super::table::*;
use crate::models::backlash::{clearance, Region};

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

/// The integrated state: θ1, ω1, q = rb1·θ1 − rb2·θ2 (the dte), its rate, the dissipated energy.
pub type State = [f64; 5];
/// The components of `State`.
pub mod component {
    pub const PINION_ANGLE: usize = 0;
    pub const PINION_SPEED: usize = 1;
    pub const RELATIVE: usize = 2;
    pub const RELATIVE_RATE: usize = 3;
    pub const DISSIPATED: usize = 4;
}
use component::{PINION_ANGLE, PINION_SPEED, RELATIVE, RELATIVE_RATE};

pub fn theta2(p: &Params, y: &State) -> f64 {
    (p.rb1 * y[PINION_ANGLE] - y[RELATIVE]) / p.rb2
}

pub fn omega2(p: &Params, y: &State) -> f64 {
    (p.rb1 * y[PINION_SPEED] - y[RELATIVE_RATE]) / p.rb2
}

/// The mesh at one state: stiffness, deflection, its rate, and the phase terms.
pub struct Mesh {
    pub stiffness: f64,
    pub deflection: f64,
    pub rate: f64,
    sin: f64,
    sin_error: f64,
    cos_error: f64,
}

pub fn mesh(p: &Params, y: &State) -> Mesh {
    let (sin, cos) = (p.z1 * y[PINION_ANGLE]).sin_cos();
    let sin_error = sin * p.cos_phi + cos * p.sin_phi;
    let cos_error = cos * p.cos_phi - sin * p.sin_phi;
    Mesh {
        stiffness: p.km * (1.0 + p.eps * cos),
        deflection: y[RELATIVE] - p.ea * sin_error,
        rate: y[RELATIVE_RATE] - p.ea * cos_error * p.z1 * y[PINION_SPEED],
        sin,
        sin_error,
        cos_error,
    }
}

/// The spring force of the mesh: on `mode`'s branch, or (None) the true clearance function.
fn spring(p: &Params, mode: Option<Region>, deflection: f64) -> f64 {
    match mode {
        Some(region) => region.branch(p.b).eval(deflection),
        None => clearance(deflection, p.b),
    }
}

/// The time derivative of the state on `mode`'s branch.
pub fn derivative(p: &Params, mode: Region, y: &State) -> State {
    let m = mesh(p, y);
    let force = m.stiffness * spring(p, Some(mode), m.deflection) + p.ch * m.rate;
    let pinion = (p.t1 - p.rb1 * force) / p.i1;
    let wheel = (p.rb2 * force - p.t2) / p.i2;
    [
        y[PINION_SPEED],
        pinion,
        y[RELATIVE_RATE],
        p.rb1 * pinion - p.rb2 * wheel,
        p.ch * m.rate * m.rate,
    ]
}

/// J(y)·dy of `derivative` on `mode`'s branch.
pub fn jacobian_times(p: &Params, mode: Region, y: &State, dy: &State) -> State {
    let m = mesh(p, y);
    let gain = mode.branch(p.b).gain;
    let (z1, ea) = (p.z1, p.ea);
    let d_theta = dy[PINION_ANGLE];
    let d_stiffness = -p.km * p.eps * z1 * m.sin * d_theta;
    let d_deflection = -ea * z1 * m.cos_error * d_theta + dy[RELATIVE];
    let d_rate = ea * z1 * z1 * y[PINION_SPEED] * m.sin_error * d_theta
        - ea * z1 * m.cos_error * dy[PINION_SPEED]
        + dy[RELATIVE_RATE];
    let d_force = spring(p, Some(mode), m.deflection) * d_stiffness
        + m.stiffness * gain * d_deflection
        + p.ch * d_rate;
    let d_pinion = -p.rb1 * d_force / p.i1;
    let d_wheel = p.rb2 * d_force / p.i2;
    [
        dy[PINION_SPEED],
        d_pinion,
        dy[RELATIVE_RATE],
        p.rb1 * d_pinion - p.rb2 * d_wheel,
        2.0 * p.ch * m.rate * d_rate,
    ]
}

/// The mesh force with the true clearance function.
pub fn mesh_force(p: &Params, y: &State) -> f64 {
    let m = mesh(p, y);
    m.stiffness * spring(p, None, m.deflection) + p.ch * m.rate
}

/// The elastic energy k·f(δ)²/2.
pub fn elastic_energy(p: &Params, y: &State) -> f64 {
    let m = mesh(p, y);
    let f = spring(p, None, m.deflection);
    0.5 * m.stiffness * f * f
}
