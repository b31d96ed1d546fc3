//! The layout of a serialized FMU state, as both FMI versions write it:
//! magic (8 bytes) | format version u32 | token length u32 | token (the GUID or instantiation
//! token) | payload length u32 | payload | FNV-1a-64 checksum of everything before it (8 bytes).
//! The payload starts with the state code, the interface code (0 none, 1 Co-Simulation, 2 Model
//! Exchange) and the value count, then one f64 per row of the variables table, the start time,
//! whether there is a stop time and the stop time; then what the model's simulator keeps.

use proptest::prelude::*;

pub const VERSION_AT: usize = 8;
pub const TOKEN_LENGTH_AT: usize = 12;
pub const TOKEN_AT: usize = 16;
/// In the payload: the first table value (after state u8, interface u8, count u32).
pub const VALUES_AT: usize = 6;

pub fn payload_at(blob: &[u8]) -> usize {
    let length = u32::from_le_bytes(blob[TOKEN_LENGTH_AT..TOKEN_AT].try_into().unwrap());
    TOKEN_AT + length as usize + 4
}

/// Replace the checksum at the end of a blob after a deliberate edit.
pub fn reseal(blob: &mut [u8]) {
    let n = blob.len() - 8;
    let checksum = gearpair::core::checksum::fnv1a_64(&blob[..n]).to_le_bytes();
    blob[n..].copy_from_slice(&checksum);
}

/// A serialized state with its state-machine code replaced (and the checksum made valid again).
pub fn with_state_code(mut blob: Vec<u8>, code: u8) -> Vec<u8> {
    let at = payload_at(&blob);
    blob[at] = code;
    reseal(&mut blob);
    blob
}

pub fn bytes(blob: &[std::ffi::c_char]) -> Vec<u8> {
    blob.iter().map(|&b| b as u8).collect()
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Damage {
    None,
    Truncate(f64),
    FlipBit(f64, u8),
    Extend(u8),
    OtherVersion,
    OtherModel,
}

pub fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        6 => Just(Damage::None),
        1 => (0.0..1.0f64).prop_map(Damage::Truncate),
        1 => (0.0..1.0f64, 0..8u8).prop_map(|(at, bit)| Damage::FlipBit(at, bit)),
        1 => any::<u8>().prop_map(Damage::Extend),
        1 => Just(Damage::OtherVersion),
        1 => Just(Damage::OtherModel),
    ]
}

pub fn damaged(blob: &[u8], damage: Damage) -> Vec<u8> {
    let mut bytes = blob.to_vec();
    let n = bytes.len();
    match damage {
        Damage::None => {}
        Damage::Truncate(fraction) => bytes.truncate(((n as f64 * fraction) as usize).min(n - 1)),
        Damage::FlipBit(at, bit) => bytes[((n as f64 * at) as usize).min(n - 1)] ^= 1 << bit,
        Damage::Extend(byte) => bytes.push(byte),
        Damage::OtherVersion => {
            // A format version other than the one this FMU wrote, so not one it reads.
            let version =
                u32::from_le_bytes(bytes[VERSION_AT..TOKEN_LENGTH_AT].try_into().unwrap());
            bytes[VERSION_AT..TOKEN_LENGTH_AT].copy_from_slice(&(version + 1).to_le_bytes());
            reseal(&mut bytes);
        }
        Damage::OtherModel => {
            bytes[TOKEN_AT + 1] ^= 0x04; // a character of the token
            reseal(&mut bytes);
        }
    }
    bytes
}
