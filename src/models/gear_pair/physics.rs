//! The dimensionless gear-pair model of Wang, Shan & Chen (Front. Phys. 2022), eq. 17:
//!
//! ```text
//! x'' + 2·xi·x' + (1 + eps·cos(omega·t))·f(x) = Fm + Fext + Fh·omega²·sin(omega·t + phi)
//! f(x) = x − b (x > b);  0 (|x| ≤ b);  x + b (x < −b)
//! ```
//!
//! Pure functions only: no FFI, no allocation, no trigonometry (the caller supplies
//! `cos(omega·t)` and `sin(omega·t + phi)`: a table in Co-Simulation, libm in Model Exchange).

use crate::core::vector::Numbers;
use crate::models::backlash::clearance;

/// Physical parameters of eq. 17 that enter the right-hand side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Mesh damping ratio ξ.
    pub xi: f64,
    /// Stiffness fluctuation ε = k_a / k_m.
    pub eps: f64,
    /// Half backlash b.
    pub b: f64,
    /// Mean load Fm.
    pub fm: f64,
    /// Transmission-error excitation amplitude Fh.
    pub fh: f64,
    /// Mesh frequency ratio ω.
    pub omega: f64,
    /// Error phase φ.
    pub phi: f64,
    /// External force added to the load (the FMU's input).
    pub fext: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            xi: 0.05,
            eps: 0.1,
            b: 0.5,
            fm: 0.1,
            fh: 0.3,
            omega: 1.0,
            phi: 0.0,
            fext: 0.0,
        }
    }
}

/// The time-dependent coefficients of eq. 17 at one instant, given the phase values the solver
/// supplies: `cos_mesh = cos(omega·t)`, `sin_error = sin(omega·t + phi)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forcing {
    /// 1 + eps·cos(omega·t)
    pub stiffness: f64,
    /// Fm + Fext + Fh·omega²·sin(omega·t + phi)
    pub load: f64,
}

impl Numbers for Params {
    const LEN: usize = 8;

    #[inline(always)]
    fn number(&self, i: usize) -> f64 {
        [
            self.xi, self.eps, self.b, self.fm, self.fh, self.omega, self.phi, self.fext,
        ][i]
    }

    #[inline(always)]
    fn from_numbers(number: impl Fn(usize) -> f64) -> Self {
        Params {
            xi: number(0),
            eps: number(1),
            b: number(2),
            fm: number(3),
            fh: number(4),
            omega: number(5),
            phi: number(6),
            fext: number(7),
        }
    }
}

impl Numbers for Forcing {
    const LEN: usize = 2;

    #[inline(always)]
    fn number(&self, i: usize) -> f64 {
        [self.stiffness, self.load][i]
    }

    #[inline(always)]
    fn from_numbers(number: impl Fn(usize) -> f64) -> Self {
        Forcing {
            stiffness: number(0),
            load: number(1),
        }
    }
}

impl Params {
    /// Fh·ω², the amplitude of the error excitation force.
    #[inline(always)]
    pub fn excitation_amplitude(&self) -> f64 {
        self.fh * self.omega * self.omega
    }

    /// The coefficients at one instant.
    #[inline(always)]
    pub fn forcing(&self, cos_mesh: f64, sin_error: f64) -> Forcing {
        Forcing {
            stiffness: 1.0 + self.eps * cos_mesh,
            load: self.fm + self.fext + self.excitation_amplitude() * sin_error,
        }
    }

    /// Acceleration x'' with the true (kinked) clearance function.
    #[inline(always)]
    pub fn acceleration(&self, forcing: Forcing, x: f64, v: f64) -> f64 {
        forcing.load - 2.0 * self.xi * v - forcing.stiffness * clearance(x, self.b)
    }

    /// The dynamic mesh force (1 + eps·cos ωt)·f(x) + 2·xi·v.
    #[inline(always)]
    pub fn mesh_force(&self, forcing: Forcing, x: f64, v: f64) -> f64 {
        forcing.stiffness * clearance(x, self.b) + 2.0 * self.xi * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acceleration_and_mesh_force_balance_the_load() {
        let p = Params::default();
        let forcing = p.forcing(0.3, -0.7);
        let (x, v) = (0.9, -0.2);
        // x'' + meshForce = load, by eq. 17.
        let sum = p.acceleration(forcing, x, v) + p.mesh_force(forcing, x, v);
        assert!((sum - forcing.load).abs() < 1e-15);
        assert_eq!(forcing.stiffness, 1.0 + 0.1 * 0.3);
        assert_eq!(forcing.load, 0.1 + 0.3 * -0.7);
    }
}
