//! The Load's equations: the resisting torque and the right-hand side.

use super::*;
use crate::numerics::fixed_step::Vector;

/// Parameters and the (held) input torques.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    pub inertia: f64,
    pub coulomb_torque: f64,
    pub coulomb_speed: f64,
    pub viscous: f64,
    pub quadratic: f64,
    pub drive_torque: f64,
    pub take_off_torque: f64,
}

/// The integrated quantities (the input work is summed exactly per sub-step instead).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    pub angle: f64,
    pub speed: f64,
    pub dissipated: f64,
}

impl Params {
    pub fn of(values: &[f64]) -> Params {
        Params {
            inertia: values[INERTIA],
            coulomb_torque: values[COULOMB_TORQUE],
            coulomb_speed: values[COULOMB_SPEED],
            viscous: values[VISCOUS],
            quadratic: values[QUADRATIC],
            drive_torque: values[DRIVE_TORQUE],
            take_off_torque: values[TAKE_OFF_TORQUE],
        }
    }

    /// R(w): always against the motion (R(w)·w ≥ 0).
    pub fn resisting(&self, speed: f64) -> f64 {
        self.coulomb_torque * (speed / self.coulomb_speed).tanh()
            + self.viscous * speed
            + self.quadratic * speed * speed.abs()
    }

    pub fn net_torque(&self) -> f64 {
        self.drive_torque - self.take_off_torque
    }

    /// dR/dw / inertia at `speed`, the largest there for the Coulomb part (at w = 0): the decay
    /// rate of a speed perturbation, for RK4's stability.
    pub fn decay_rate(&self, speed: f64) -> f64 {
        (self.coulomb_torque / self.coulomb_speed
            + self.viscous
            + 2.0 * self.quadratic * speed.abs())
            / self.inertia
    }

    pub fn derivative(&self, y: &State) -> State {
        let resisting = self.resisting(y.speed);
        State {
            angle: y.speed,
            speed: (self.net_torque() - resisting) / self.inertia,
            dissipated: resisting * y.speed,
        }
    }
}

impl Vector for State {
    #[inline(always)]
    fn along(&self, k: &State, s: f64) -> State {
        State {
            angle: self.angle + s * k.angle,
            speed: self.speed + s * k.speed,
            dissipated: self.dissipated + s * k.dissipated,
        }
    }

    #[inline(always)]
    fn rk4_sum(k1: &State, k2: &State, k3: &State, k4: &State) -> State {
        let sum = |a: f64, b: f64, c: f64, d: f64| a + 2.0 * (b + c) + d;
        State {
            angle: sum(k1.angle, k2.angle, k3.angle, k4.angle),
            speed: sum(k1.speed, k2.speed, k3.speed, k4.speed),
            dissipated: sum(k1.dissipated, k2.dissipated, k3.dissipated, k4.dissipated),
        }
    }
}
