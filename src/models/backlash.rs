//! The backlash (clearance) function shared by the gear-pair models, eq. 4 of the paper:
//!
//! ```text
//! f(x) = x − b  (x > b);   0  (|x| ≤ b);   x + b  (x < −b)
//! ```
//! and its three smooth branches: the modes of the gear-pair models, which the solvers integrate
//! one at a time. Their guards are g0 = δ − b and g1 = δ + b (δ the displacement or deflection).

use crate::core::model::{Bound, Inside};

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

/// The displacement scale of a model with half backlash `b`, for deciding the side of a
/// boundary: |b|, but at least 1.
pub fn displacement_scale(b: f64) -> f64 {
    b.abs().max(1.0)
}

impl Region {
    /// Every region, in the order of their codes in serialized states.
    pub const ALL: &'static [Region] =
        &[Region::BackContact, Region::Separated, Region::DriveContact];

    /// The guards that bound the region: δ − b ≤ 0 and δ + b ≥ 0 separated, δ − b > 0 in drive
    /// contact, δ + b < 0 in back contact (the boundaries belong to the separated region).
    #[inline(always)]
    pub fn domain(self) -> &'static [Bound] {
        const SEPARATED: &[Bound] = &[
            Bound {
                guard: 0,
                inside: Inside::AtMostZero,
            },
            Bound {
                guard: 1,
                inside: Inside::AtLeastZero,
            },
        ];
        const DRIVE: &[Bound] = &[Bound {
            guard: 0,
            inside: Inside::AboveZero,
        }];
        const BACK: &[Bound] = &[Bound {
            guard: 1,
            inside: Inside::BelowZero,
        }];
        match self {
            Region::Separated => SEPARATED,
            Region::DriveContact => DRIVE,
            Region::BackContact => BACK,
        }
    }

    /// The region entered by leaving this one across guard `guard`.
    pub fn across(self, guard: usize) -> Region {
        match (self, guard) {
            (Region::Separated, 0) => Region::DriveContact,
            (Region::Separated, _) => Region::BackContact,
            _ => Region::Separated,
        }
    }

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

    /// Is displacement `x` inside this region's domain (`domain`'s reading: `Region::of(x, b)`
    /// for a number, no region for NaN)? Straight-line code: the lockstep loop tests every lane's
    /// trial each sub-step, and a branch per test mispredicts on a chaotic orbit.
    #[inline(always)]
    pub fn holds(self, x: f64, b: f64) -> bool {
        let (above, below) = (x > b, x < -b);
        let within = (x <= b) & (x >= -b);
        (above & (self == Region::DriveContact))
            | (below & (self == Region::BackContact))
            | (within & (self == Region::Separated))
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
    ///
    /// Straight-line integer code, bit for bit the offsets −b, 0 and b: LLVM computes it once per
    /// RK4 step. A `match` (a tree of branches) and an indexed array (stack stores and loads) were
    /// both evaluated again in each of the four stages.
    #[inline(always)]
    pub fn branch(self, b: f64) -> Branch {
        let contact = self != Region::Separated;
        let keep = u64::from(contact).wrapping_neg();
        let sign = u64::from(self == Region::BackContact) << 63;
        Branch {
            gain: f64::from(u8::from(contact)),
            offset: f64::from_bits((b.to_bits() & keep) ^ sign),
        }
    }
}

/// One branch of the clearance function as an affine map: `f(x) = gain·x − offset`, `f'(x) = gain`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Branch {
    pub gain: f64,
    pub offset: f64,
}

impl Branch {
    #[inline(always)]
    pub fn eval(self, x: f64) -> f64 {
        self.gain * x - self.offset
    }
}

/// The clearance (backlash) function f of eq. 4, written branch-free.
#[inline(always)]
pub fn clearance(x: f64, b: f64) -> f64 {
    x - x.clamp(-b, b)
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
            assert_eq!(branch.eval(x), clearance(x, b));
            assert_eq!(branch.gain, if x.abs() > b { 1.0 } else { 0.0 });
        }
    }

    #[test]
    fn branches_are_bit_for_bit_minus_b_zero_and_b() {
        for b in [0.5, 0.0, -0.0, 1e-300, 1e6, f64::MAX] {
            let bits = |region: Region| {
                let branch = region.branch(b);
                (branch.gain.to_bits(), branch.offset.to_bits())
            };
            assert_eq!(bits(Region::BackContact), (1f64.to_bits(), (-b).to_bits()));
            assert_eq!(bits(Region::Separated), (0f64.to_bits(), 0f64.to_bits()));
            assert_eq!(bits(Region::DriveContact), (1f64.to_bits(), b.to_bits()));
        }
    }

    #[test]
    fn holds_is_the_region_of_x() {
        for b in [0.5f64, 0.0, -0.0, 1e-300] {
            let special = [b, -b, b.next_up(), (-b).next_down(), 0.0, -0.0, 2.0, -2.0];
            for x in special
                .into_iter()
                .chain([f64::NAN, f64::INFINITY, -f64::INFINITY])
            {
                for &region in Region::ALL {
                    let inside = !x.is_nan() && Region::of(x, b) == region;
                    assert_eq!(region.holds(x, b), inside, "{x} {b}");
                }
            }
        }
    }

    #[test]
    fn zero_backlash_is_linear() {
        for &x in &[-1.5, -1e-9, 0.0, 2.5] {
            assert_eq!(clearance(x, 0.0), x);
        }
    }
}
