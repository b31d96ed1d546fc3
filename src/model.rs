//! The dimensionless gear-pair model of Wang, Shan & Chen (Front. Phys. 2022), eq. 17:
//!
//! ```text
//! x'' + 2·xi·x' + (1 + eps·cos(omega·t))·f(x) = Fm + Fext + Fh·omega²·sin(omega·t + phi)
//! f(x) = x − b (x > b);  0 (|x| ≤ b);  x + b (x < −b)
//! ```
//!
//! Pure functions only: no FFI, no allocation, no trigonometry (the solver supplies
//! `cos(omega·t)` and `sin(omega·t + phi)`).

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

/// Where the tooth pair is: which branch of the clearance function applies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Region {
    /// x < −b: back-side contact.
    BackContact,
    /// |x| ≤ b: teeth separated.
    Separated,
    /// x > b: drive-side contact.
    DriveContact,
}

impl Region {
    /// The branch of f that applies at displacement `x`.
    pub fn of(x: f64, b: f64) -> Region {
        if x > b {
            Region::DriveContact
        } else if x < -b {
            Region::BackContact
        } else {
            Region::Separated
        }
    }

    /// The `contact` output: +1 drive side, 0 separated, −1 back side.
    pub fn contact_code(self) -> i32 {
        match self {
            Region::BackContact => -1,
            Region::Separated => 0,
            Region::DriveContact => 1,
        }
    }

    /// This branch of f, extended smoothly to all x: `f(x) = gain·x − offset`.
    /// Integrating a sub-step with one fixed branch keeps RK4 at 4th order.
    pub fn branch(self, b: f64) -> Branch {
        match self {
            Region::BackContact => Branch {
                gain: 1.0,
                offset: -b,
            },
            Region::Separated => Branch {
                gain: 0.0,
                offset: 0.0,
            },
            Region::DriveContact => Branch {
                gain: 1.0,
                offset: b,
            },
        }
    }

    /// The boundary crossed when leaving this region towards `to`, and the region entered.
    pub fn exit_towards(self, to: Region, b: f64) -> (f64, Region) {
        match (self, to) {
            (Region::Separated, Region::DriveContact) => (b, Region::DriveContact),
            (Region::Separated, _) => (-b, Region::BackContact),
            (Region::DriveContact, _) => (b, Region::Separated),
            (Region::BackContact, _) => (-b, Region::Separated),
        }
    }
}

/// One branch of the clearance function as an affine map: `f(x) = gain·x − offset`, `f'(x) = gain`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Branch {
    pub gain: f64,
    pub offset: f64,
}

/// The clearance (backlash) function f of eq. 4, written branch-free.
#[inline(always)]
pub fn clearance(x: f64, b: f64) -> f64 {
    x - x.clamp(-b, b)
}

/// f'(x): 1 in contact, 0 inside the clearance (the kink itself counts as inside).
#[inline(always)]
pub fn clearance_slope(x: f64, b: f64) -> f64 {
    if x.abs() > b {
        1.0
    } else {
        0.0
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
    fn clearance_matches_the_piecewise_definition() {
        let b = 0.5;
        for &x in &[-2.0, -0.5000001, -0.5, -0.2, 0.0, 0.3, 0.5, 0.5000001, 3.0] {
            let expected = if x > b {
                x - b
            } else if x < -b {
                x + b
            } else {
                0.0
            };
            assert_eq!(clearance(x, b), expected, "x = {x}");
        }
    }

    #[test]
    fn branches_agree_with_clearance_inside_their_region() {
        let b = 0.5;
        for &x in &[-3.0, -0.7, -0.1, 0.0, 0.4, 0.9, 2.0] {
            let branch = Region::of(x, b).branch(b);
            assert_eq!(branch.gain * x - branch.offset, clearance(x, b));
            assert_eq!(branch.gain, clearance_slope(x, b));
        }
    }

    #[test]
    fn zero_backlash_is_linear() {
        for &x in &[-1.5, -1e-9, 0.0, 2.5] {
            assert_eq!(clearance(x, 0.0), x);
        }
    }

    #[test]
    fn exits_cross_the_nearest_boundary() {
        let b = 0.5;
        assert_eq!(
            Region::Separated.exit_towards(Region::DriveContact, b),
            (b, Region::DriveContact)
        );
        assert_eq!(
            Region::Separated.exit_towards(Region::BackContact, b),
            (-b, Region::BackContact)
        );
        assert_eq!(
            Region::DriveContact.exit_towards(Region::BackContact, b),
            (b, Region::Separated)
        );
        assert_eq!(
            Region::BackContact.exit_towards(Region::DriveContact, b),
            (-b, Region::Separated)
        );
    }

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
