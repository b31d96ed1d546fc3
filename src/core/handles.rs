//! The handles a master holds: instances and FMU states. Every FMU of this project carries its
//! own copy of this library, and an importer that loads two of them (or mixes up two function
//! tables) may pass one copy's handle to the other. So a handle is never a bare counter: it
//! carries a tag drawn at random when this copy is loaded, and its kind, and a handle with
//! another copy's tag or of another kind is refused before any instance or saved state is looked
//! up.
//!
//! Layout (64 bits): `tag` (24 bits, never 0) | `id` (36 bits, never reused) | `kind` (4 bits).
//! The tag alone makes every handle at least 2^40, far from the small numbers or NULL-like
//! values a confused master would pass. Two loaded copies draw the same tag with probability
//! 2^-24; even then their handles only collide if the ids collide as well.

use crate::core::error::{Error, Result};
use std::collections::hash_map::RandomState;
use std::hash::{BuildHasher, Hasher};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

const KIND_BITS: u32 = 4;
const ID_BITS: u32 = 36;
const TAG_BITS: u32 = 24;
const ID_MASK: u64 = (1 << ID_BITS) - 1;
const TAG_MASK: u64 = (1 << TAG_BITS) - 1;

const _: () = assert!(KIND_BITS + ID_BITS + TAG_BITS == 64);
const _: () = assert!(usize::BITS == 64, "handles are 64-bit pointers");

/// What a handle stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Fmi2Instance = 0x2,
    Fmi3Instance = 0x3,
    FmuState = 0x5,
}

impl Kind {
    fn describe(self) -> &'static str {
        match self {
            Kind::Fmi2Instance => "an FMI 2.0 instance",
            Kind::Fmi3Instance => "an FMI 3.0 instance",
            Kind::FmuState => "an FMU state",
        }
    }

    fn from_bits(bits: u64) -> Option<Kind> {
        [Kind::Fmi2Instance, Kind::Fmi3Instance, Kind::FmuState]
            .into_iter()
            .find(|k| *k as u64 == bits)
    }
}

/// This copy's tag: std's per-process random hash keys (each copy of the library has its own
/// std, seeded from the operating system), mixed with the address of a static of this copy.
fn tag() -> u64 {
    static TAG: OnceLock<u64> = OnceLock::new();
    *TAG.get_or_init(|| {
        let mut hasher = RandomState::new().build_hasher();
        hasher.write_usize(&TAG as *const _ as usize);
        let tag = hasher.finish() & TAG_MASK;
        if tag == 0 {
            1
        } else {
            tag
        }
    })
}

/// One counter per kind: ids are never reused, so a freed handle is recognised forever.
fn counter(kind: Kind) -> &'static AtomicU64 {
    static INSTANCES: AtomicU64 = AtomicU64::new(1);
    static STATES: AtomicU64 = AtomicU64::new(1);
    match kind {
        Kind::Fmi2Instance | Kind::Fmi3Instance => &INSTANCES,
        Kind::FmuState => &STATES,
    }
}

/// A new handle of `kind`, or an error once 2^36 - 1 of that kind were handed out (at a million
/// a second, after 19 hours).
pub fn new(kind: Kind) -> Result<u64> {
    let id = counter(kind).fetch_add(1, Ordering::Relaxed);
    if id > ID_MASK {
        return Err(Error::Argument(format!(
            "this process has used up the {ID_MASK} handles of {} this library can tell apart",
            kind.describe()
        )));
    }
    Ok(tag() << (ID_BITS + KIND_BITS) | id << KIND_BITS | kind as u64)
}

/// Why `handle` cannot be one of this copy's handles of `kind`, if it cannot (`what` names it
/// in the message). A handle that passes may still be unknown (freed, or another instance's).
pub fn check(handle: u64, kind: Kind, what: &str) -> Result<()> {
    if handle == 0 {
        return Err(Error::Argument(format!("{what} is NULL")));
    }
    if handle >> (ID_BITS + KIND_BITS) != tag() {
        return Err(Error::Argument(format!(
            "{what} {handle:#x} was not made by this FMU: it belongs to another FMU, another \
             copy of this library, or is not a handle at all"
        )));
    }
    match Kind::from_bits(handle & ((1 << KIND_BITS) - 1)) {
        Some(k) if k == kind => Ok(()),
        Some(other) => Err(Error::Argument(format!(
            "{what} {handle:#x} is {}, not {}",
            other.describe(),
            kind.describe()
        ))),
        None => Err(Error::Argument(format!(
            "{what} {handle:#x} is not a handle of this FMU"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handles_are_distinct_tagged_and_checked() {
        let a = new(Kind::FmuState).unwrap();
        let b = new(Kind::FmuState).unwrap();
        let instance = new(Kind::Fmi2Instance).unwrap();
        assert_ne!(a, b);
        assert!(a >= 1 << 40 && instance >= 1 << 40);
        assert!(check(a, Kind::FmuState, "FMUstate").is_ok());
        let wrong_kind = check(instance, Kind::FmuState, "FMUstate").unwrap_err();
        assert!(
            wrong_kind.to_string().contains("FMI 2.0 instance"),
            "{wrong_kind}"
        );
        // Another copy's handle: the same id and kind under a different tag.
        let foreign = a ^ (1 << 63);
        let refused = check(foreign, Kind::FmuState, "FMUstate").unwrap_err();
        assert!(refused.to_string().contains("another copy"), "{refused}");
        // What an older build (and every copy before tags) handed out: small numbers.
        assert!(check(0x10, Kind::Fmi2Instance, "c").is_err());
        assert!(check(0x1, Kind::FmuState, "FMUstate").is_err());
        assert!(check(0, Kind::FmuState, "FMUstate").is_err());
    }
}
