//! FNV-1a hashes: the serialized state's checksum and the content-derived GUID. Integrity checks
//! against accidents, not a defence against forgery.

const FNV64_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV64_PRIME: u64 = 0x0000_0100_0000_01b3;
const FNV128_OFFSET: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
const FNV128_PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;

pub fn fnv1a_64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(FNV64_OFFSET, |hash, &byte| {
        (hash ^ byte as u64).wrapping_mul(FNV64_PRIME)
    })
}

pub fn fnv1a_128(bytes: &[u8]) -> u128 {
    bytes.iter().fold(FNV128_OFFSET, |hash, &byte| {
        (hash ^ byte as u128).wrapping_mul(FNV128_PRIME)
    })
}

/// FNV-1a-128 of `bytes` in UUID layout, `{8-4-4-4-12}` hex digits: the content-derived GUID
/// (FMI 2.0) and instantiation token (FMI 3.0).
pub fn content_uuid(bytes: &[u8]) -> String {
    let hex = format!("{:032x}", fnv1a_128(bytes));
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_test_vectors() {
        // From the FNV reference (draft-eastlake-fnv): "" and "a".
        assert_eq!(fnv1a_64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a_64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a_128(b""), 0x6c62272e07bb014262b821756295c58d);
        assert_eq!(fnv1a_128(b"a"), 0xd228cb696f1a8caf78912b704e4a8964);
    }
}
