//! The serialized FMU state's envelope and its little-endian field codec: a versioned,
//! pointer-free byte layout with a checksum, so that a state saved in one process restores bit for
//! bit in another.
//!
//! ```text
//! magic "GEARPAIR" | format u32 | token length u32 | token bytes | payload length u32 | payload |
//! FNV-1a-64 checksum u64 of everything before it
//! ```
//! The token is the model description's GUID (FMI 2.0) or instantiation token (FMI 3.0), so a
//! state of another model, interface or build is refused. Lengths are checked first (a short blob
//! is reported as truncated), then the checksum, then the meaning of every field.

use crate::core::checksum::fnv1a_64;

const MAGIC: &[u8; 8] = b"GEARPAIR";
pub const FORMAT_VERSION: u32 = 4;

/// Wrap a payload into a blob for the model with this token.
pub fn seal(token: &str, payload: &[u8]) -> Vec<u8> {
    let mut blob = Writer::default();
    blob.bytes.extend_from_slice(MAGIC);
    blob.u32(FORMAT_VERSION);
    blob.u32(token.len() as u32);
    blob.bytes.extend_from_slice(token.as_bytes());
    blob.u32(payload.len() as u32);
    blob.bytes.extend_from_slice(payload);
    let checksum = fnv1a_64(&blob.bytes);
    blob.u64(checksum);
    blob.bytes
}

/// The payload of a blob made by `seal` with this token.
pub fn open<'a>(blob: &'a [u8], token: &str) -> Result<&'a [u8], String> {
    if blob.len() < MAGIC.len() + 8 {
        return Err(format!(
            "the serialized state is {} bytes, too short to be a state of this FMU",
            blob.len()
        ));
    }
    if &blob[..MAGIC.len()] != MAGIC {
        return Err("the serialized state is not a state of this FMU (bad magic bytes)".into());
    }
    let mut header = Reader::new(&blob[MAGIC.len()..]);
    let version = header.u32()?;
    let token_length = header.u32()? as usize;
    let stored_token = header.take(token_length)?;
    let payload_length = header.u32()? as usize;
    let header_length = MAGIC.len() + 12 + token_length;
    let expected_length = header_length
        .saturating_add(payload_length)
        .saturating_add(8);
    if blob.len() < expected_length {
        return Err(format!(
            "the serialized state is truncated: {} bytes, its header announces {expected_length}",
            blob.len()
        ));
    }
    if blob.len() > expected_length {
        return Err(format!(
            "the serialized state has {} trailing bytes after its checksum",
            blob.len() - expected_length
        ));
    }
    let (body, stored_checksum) = blob.split_at(blob.len() - 8);
    let checksum = u64::from_le_bytes(stored_checksum.try_into().expect("8 bytes"));
    if checksum != fnv1a_64(body) {
        return Err("the serialized state is corrupted (checksum mismatch)".into());
    }
    if version != FORMAT_VERSION {
        return Err(format!(
            "the serialized state has format version {version}; this FMU reads version {FORMAT_VERSION}"
        ));
    }
    if stored_token != token.as_bytes() {
        return Err(format!(
            "the serialized state belongs to another model or interface (token {}), not {token}",
            String::from_utf8_lossy(stored_token)
        ));
    }
    Ok(&body[header_length..])
}

/// Little-endian writer of a payload.
#[derive(Default)]
pub struct Writer {
    bytes: Vec<u8>,
}

impl Writer {
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
    pub fn u8(&mut self, value: u8) {
        self.bytes.push(value);
    }
    pub fn flag(&mut self, value: bool) {
        self.u8(value as u8);
    }
    pub fn u32(&mut self, value: u32) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    pub fn i32(&mut self, value: i32) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    pub fn u64(&mut self, value: u64) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    pub fn i64(&mut self, value: i64) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    pub fn f64(&mut self, value: f64) {
        self.bytes.extend_from_slice(&value.to_bits().to_le_bytes());
    }
}

/// Little-endian reader of a payload; every read checks the remaining length.
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { rest: bytes }
    }
    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }
    fn take(&mut self, count: usize) -> Result<&'a [u8], String> {
        if self.rest.len() < count {
            return Err("the serialized state is truncated".into());
        }
        let (head, tail) = self.rest.split_at(count);
        self.rest = tail;
        Ok(head)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        Ok(self.take(N)?.try_into().expect("took N bytes"))
    }
    pub fn u8(&mut self) -> Result<u8, String> {
        Ok(self.array::<1>()?[0])
    }
    pub fn flag(&mut self) -> Result<bool, String> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(format!("the serialized state has flag byte {other}")),
        }
    }
    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    pub fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.array()?))
    }
    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    pub fn i64(&mut self) -> Result<i64, String> {
        Ok(i64::from_le_bytes(self.array()?))
    }
    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// An f64 that must be finite; `what` names it in the error.
    pub fn finite(&mut self, what: &str) -> Result<f64, String> {
        finite(self.f64()?, what)
    }
}

pub fn finite(value: f64, what: &str) -> Result<f64, String> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(format!("the serialized state's {what} is {value}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_every_truncation_and_bit_flip() {
        let mut payload = Writer::default();
        payload.f64(1.5);
        payload.u32(7);
        let blob = seal("{token}", &payload.into_bytes());
        let mut r = Reader::new(open(&blob, "{token}").unwrap());
        assert_eq!(r.f64().unwrap(), 1.5);
        assert_eq!(r.u32().unwrap(), 7);
        assert!(r.is_empty());
        for length in 0..blob.len() {
            assert!(open(&blob[..length], "{token}").is_err(), "length {length}");
        }
        for byte in 0..blob.len() {
            for bit in 0..8 {
                let mut bad = blob.clone();
                bad[byte] ^= 1 << bit;
                assert!(open(&bad, "{token}").is_err(), "byte {byte} bit {bit}");
            }
        }
        assert!(open(&blob, "{other}")
            .unwrap_err()
            .contains("another model"));
    }
}
