//! The Load's equations: the resisting torque and the right-hand side.

use super::*;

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

/// The integrated quantities: angle, speed, dissipated energy (the input work is summed exactly
/// per sub-step instead).
pub type State = [f64; 3];

/// The components of `State`.
pub mod component {
    pub const ANGLE: usize = 0;
    pub const SPEED: usize = 1;
    pub const DISSIPATED: usize = 2;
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
        let speed = y[component::SPEED];
        let resisting = self.resisting(speed);
        [speed, (self.net_torque() - resisting) / self.inertia, resisting * speed]
    }

    /// dR/dw at `speed`.
    fn resisting_slope(&self, speed: f64) -> f64 {
        let sech = 1.0 / (speed / self.coulomb_speed).cosh();
        self.coulomb_torque / self.coulomb_speed * sech * sech
            + self.viscous
            + 2.0 * self.quadratic * speed.abs()
    }

    /// J(y)·dy of `derivative`.
    pub fn jacobian_times(&self, y: &State, dy: &State) -> State {
        let speed = y[component::SPEED];
        let slope = self.resisting_slope(speed);
        let d_speed = dy[component::SPEED];
        [
            d_speed,
            -slope * d_speed / self.inertia,
            (slope * speed + self.resisting(speed)) * d_speed,
        ]
    }
}
