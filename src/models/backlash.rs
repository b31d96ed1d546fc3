//! The backlash (clearance) function shared by the gear-pair models, eq. 4 of the paper:
//!
//! ```text
//! f(x) = x − b  (x > b);   0  (|x| ≤ b);   x + b  (x < −b)
//! ```
//! and its three smooth branches, which the solvers integrate one at a time.

use crate::core::blob::{Reader, Writer};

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

/// A displacement this close to a boundary, relative to the model's displacement scale, counts
/// as on it when an event decides the region: an importer's event location lands on either side
/// of the crossing.
const ON_BOUNDARY: f64 = 1e-9;

/// The displacement scale of a model with half backlash `b`, for deciding the side of a
/// boundary: |b|, but at least 1.
pub fn displacement_scale(b: f64) -> f64 {
    b.abs().max(1.0)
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

    /// The region entered at an event at (x, rate): the region of x, except that a point on a
    /// boundary (within 1e-9 of `scale`) belongs to the side it moves into: an importer's
    /// located crossing may end a rounding short of the boundary.
    pub fn at_event(x: f64, rate: f64, b: f64, scale: f64) -> Region {
        let tolerance = ON_BOUNDARY * scale;
        let near = |boundary: f64| (x - boundary).abs() <= tolerance;
        match Region::of(x, b) {
            _ if near(b) && rate > 0.0 => Region::DriveContact,
            _ if near(b) && rate < 0.0 && b > 0.0 => Region::Separated,
            _ if near(-b) && rate < 0.0 => Region::BackContact,
            _ if near(-b) && rate > 0.0 && b > 0.0 => Region::Separated,
            region => region,
        }
    }

    /// Is `region` consistent with (x, rate) up to the event tolerance? (An importer that missed
    /// an event is asked for one.)
    pub fn holds(self, x: f64, rate: f64, b: f64, scale: f64) -> bool {
        self == Region::of(x, b) || self == Region::at_event(x, rate, b, scale)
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

    /// The boundary crossed when leaving this region towards `to`, and the region entered.
    pub fn exit_towards(self, to: Region, b: f64) -> (f64, Region) {
        match (self, to) {
            (Region::Separated, Region::DriveContact) => (b, Region::DriveContact),
            (Region::Separated, _) => (-b, Region::BackContact),
            (Region::DriveContact, _) => (b, Region::Separated),
            (Region::BackContact, _) => (-b, Region::Separated),
        }
    }

    /// As one byte in serialized states: 0 back contact, 1 separated, 2 drive contact.
    pub fn write(self, out: &mut Writer) {
        out.u8((self.contact_code() + 1) as u8);
    }

    pub fn read(input: &mut Reader) -> Result<Region, String> {
        match input.u8()? {
            0 => Ok(Region::BackContact),
            1 => Ok(Region::Separated),
            2 => Ok(Region::DriveContact),
            other => Err(format!("the serialized state has region code {other}")),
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

/// f'(x): 1 in contact, 0 inside the clearance (the kink itself counts as inside).
#[inline(always)]
pub fn clearance_slope(x: f64, b: f64) -> f64 {
    if x.abs() > b {
        1.0
    } else {
        0.0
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
            assert_eq!(branch.eval(x), clearance(x, b));
            assert_eq!(branch.gain, clearance_slope(x, b));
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
    fn an_event_on_a_boundary_takes_the_side_it_moves_into() {
        let (b, scale) = (0.5, 1.0);
        let short = b - 1e-12;
        assert_eq!(Region::at_event(short, 0.3, b, scale), Region::DriveContact);
        assert_eq!(
            Region::at_event(b + 1e-12, -0.3, b, scale),
            Region::Separated
        );
        assert_eq!(
            Region::at_event(-short, -0.3, b, scale),
            Region::BackContact
        );
        assert_eq!(
            Region::at_event(-b - 1e-12, 0.3, b, scale),
            Region::Separated
        );
        // Away from the boundaries the position decides.
        assert_eq!(Region::at_event(0.49, 0.3, b, scale), Region::Separated);
        assert_eq!(Region::at_event(0.51, -0.3, b, scale), Region::DriveContact);
        assert!(Region::DriveContact.holds(short, 0.3, b, scale));
        assert!(!Region::Separated.holds(0.51, 0.3, b, scale));
    }
}
