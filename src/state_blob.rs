//! The serialized FMU state: a versioned, pointer-free, little-endian byte layout with a
//! checksum, so that a state saved in one process restores bit for bit in another.
//!
//! ```text
//! magic "GEARPAIR" | format u32 | guid length u32 | guid bytes | payload length u32 | payload |
//! FNV-1a-64 checksum u64 of everything before it
//! ```
//! Every field of the payload is checked on the way in: a truncated, corrupted, foreign or
//! inconsistent blob is an error, never a state with NaN or out-of-range values.

use crate::checksum::fnv1a_64;
use crate::fmu::Model;
use crate::instance::{Phase, Snapshot};
use crate::model::Region;
use crate::model_description::guid;

const MAGIC: &[u8; 8] = b"GEARPAIR";
pub const FORMAT_VERSION: u32 = 1;

/// Serialize a snapshot of model `M`.
pub fn serialize<M: Model>(snapshot: &Snapshot<M::State>) -> Vec<u8> {
    let mut payload = Writer::default();
    payload.u8(phase_code(snapshot.phase));
    payload.u32(snapshot.values.len() as u32);
    for &value in &snapshot.values {
        payload.f64(value);
    }
    payload.f64(snapshot.start_time);
    payload.u8(snapshot.stop_time.is_some() as u8);
    payload.f64(snapshot.stop_time.unwrap_or(0.0));
    payload.u8(snapshot.sim.is_some() as u8);
    if let Some(state) = &snapshot.sim {
        M::write_state(state, &mut payload);
    }

    let guid = guid(&M::INFO);
    let mut blob = Writer::default();
    blob.bytes.extend_from_slice(MAGIC);
    blob.u32(FORMAT_VERSION);
    blob.u32(guid.len() as u32);
    blob.bytes.extend_from_slice(guid.as_bytes());
    blob.u32(payload.bytes.len() as u32);
    blob.bytes.extend_from_slice(&payload.bytes);
    let checksum = fnv1a_64(&blob.bytes);
    blob.u64(checksum);
    blob.bytes
}

/// Parse and check a blob made by `serialize::<M>`. Values are checked against the table's
/// limits by the caller (`Instance`), the model's state by `M::read_state`.
pub fn deserialize<M: Model>(blob: &[u8]) -> Result<Snapshot<M::State>, String> {
    let guid = guid(&M::INFO);
    let guid = guid.as_str();
    if blob.len() < MAGIC.len() + 8 {
        return Err(format!(
            "the serialized state is {} bytes, too short to be a GearPair state",
            blob.len()
        ));
    }
    if &blob[..MAGIC.len()] != MAGIC {
        return Err("the serialized state is not a GearPair state (bad magic bytes)".into());
    }
    // Lengths first (so a short blob is reported as truncated), then the checksum, then meaning.
    let mut header = Reader::new(&blob[MAGIC.len()..]);
    let version = header.u32()?;
    let guid_length = header.u32()? as usize;
    let stored_guid = header.take(guid_length)?;
    let payload_length = header.u32()? as usize;
    let header_length = MAGIC.len() + 12 + guid_length;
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
    if stored_guid != guid.as_bytes() {
        return Err(format!(
            "the serialized state belongs to another model (GUID {}), not {guid}",
            String::from_utf8_lossy(stored_guid)
        ));
    }
    let mut r = Reader::new(&body[header_length..]);

    let phase = phase_from_code(r.u8()?)?;
    let count = r.u32()? as usize;
    let table = M::INFO.variables;
    if count != table.len() {
        return Err(format!(
            "the serialized state has {count} values; this model has {}",
            table.len()
        ));
    }
    let mut values = Vec::with_capacity(count);
    for v in table {
        let value = r.f64()?;
        if v.is_stored() {
            v.check_value(value)?;
        } else if value.to_bits() != 0 {
            return Err(format!(
                "the serialized state stores a value for the calculated {}",
                v.name
            ));
        }
        values.push(value);
    }
    let start_time = r.finite("start time")?;
    let has_stop = r.flag()?;
    let stop = r.f64()?;
    if !has_stop && stop.to_bits() != 0 {
        return Err("the serialized state has a stop time but no stop-time flag".into());
    }
    let stop_time = if has_stop {
        let stop = finite(stop, "stop time")?;
        if stop < start_time {
            return Err(format!(
                "the serialized state's stop time {stop} is before its start time {start_time}"
            ));
        }
        Some(stop)
    } else {
        None
    };
    let sim = if r.flag()? {
        Some(M::read_state(&mut r, &values, start_time)?)
    } else {
        None
    };
    if !r.is_empty() {
        return Err("the serialized state's payload is longer than its fields".into());
    }
    match (phase, sim.is_some()) {
        (Phase::StepComplete | Phase::Terminated, false) => Err(format!(
            "the serialized state is in {phase:?} but has no solver state"
        )),
        (Phase::Instantiated | Phase::InitializationMode, true) => Err(format!(
            "the serialized state is in {phase:?} but has a solver state"
        )),
        _ => Ok(Snapshot {
            phase,
            values,
            start_time,
            stop_time,
            sim,
        }),
    }
}

fn finite(value: f64, what: &str) -> Result<f64, String> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(format!("the serialized state's {what} is {value}"))
    }
}

fn phase_code(phase: Phase) -> u8 {
    Phase::ALL
        .iter()
        .position(|p| *p == phase)
        .expect("phase is listed") as u8
}

fn phase_from_code(code: u8) -> Result<Phase, String> {
    match Phase::ALL.get(code as usize) {
        // A Fatal instance saves nothing.
        Some(Phase::Fatal) | None => Err(format!("the serialized state has phase code {code}")),
        Some(phase) => Ok(*phase),
    }
}

/// Little-endian writer of a state payload.
#[derive(Default)]
pub struct Writer {
    bytes: Vec<u8>,
}

impl Writer {
    pub fn u8(&mut self, value: u8) {
        self.bytes.push(value);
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
    /// A clearance region as one byte: 0 back contact, 1 separated, 2 drive contact.
    pub fn region(&mut self, region: Region) {
        self.u8((region.contact_code() + 1) as u8);
    }
}

/// Little-endian reader of a state payload; every read checks the remaining length.
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Reader { rest: bytes }
    }
    fn is_empty(&self) -> bool {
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
    pub fn region(&mut self) -> Result<Region, String> {
        match self.u8()? {
            0 => Ok(Region::BackContact),
            1 => Ok(Region::Separated),
            2 => Ok(Region::DriveContact),
            other => Err(format!("the serialized state has region code {other}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gear_pair::{GearPair, STEPS_PER_PERIOD, XI};
    use crate::instance::{Instance, Slave};

    fn stepped_blob() -> Vec<u8> {
        let mut instance = Instance::<GearPair>::new("blob".into(), None, false);
        instance.setup_experiment(0.0, Some(100.0), None).unwrap();
        instance.enter_initialization_mode().unwrap();
        instance.exit_initialization_mode().unwrap();
        instance.do_step(0.0, 12.3).unwrap();
        let handle = instance.save_state(0).unwrap();
        instance.serialize_state(handle).unwrap()
    }

    fn reseal(blob: &mut [u8]) {
        let n = blob.len() - 8;
        let checksum = fnv1a_64(&blob[..n]);
        blob[n..].copy_from_slice(&checksum.to_le_bytes());
    }

    #[test]
    fn round_trip_is_exact() {
        let blob = stepped_blob();
        let snapshot = deserialize::<GearPair>(&blob).unwrap();
        assert_eq!(serialize::<GearPair>(&snapshot), blob);
        let fresh = Instance::<GearPair>::new("fresh".into(), None, false);
        let mut fresh = fresh;
        let handle = fresh.save_state(0).unwrap();
        let blob = fresh.serialize_state(handle).unwrap();
        assert_eq!(
            serialize::<GearPair>(&deserialize::<GearPair>(&blob).unwrap()),
            blob
        );
    }

    #[test]
    fn every_truncation_is_refused() {
        let blob = stepped_blob();
        for length in 0..blob.len() {
            assert!(
                deserialize::<GearPair>(&blob[..length]).is_err(),
                "length {length}"
            );
        }
    }

    #[test]
    fn every_single_bit_flip_is_refused() {
        let blob = stepped_blob();
        for byte in 0..blob.len() {
            for bit in 0..8 {
                let mut corrupted = blob.clone();
                corrupted[byte] ^= 1 << bit;
                assert!(
                    deserialize::<GearPair>(&corrupted).is_err(),
                    "byte {byte} bit {bit}"
                );
            }
        }
    }

    #[test]
    fn foreign_and_future_blobs_are_refused() {
        let mut other = stepped_blob();
        other[20] ^= 0x01; // a character of the GUID
        reseal(&mut other);
        assert!(deserialize::<GearPair>(&other)
            .unwrap_err()
            .contains("another model"));
        let mut future = stepped_blob();
        future[8] = 2; // format version 2
        reseal(&mut future);
        assert!(deserialize::<GearPair>(&future)
            .unwrap_err()
            .contains("version 2"));
    }

    #[test]
    fn a_well_formed_blob_with_bad_values_is_refused() {
        let mut snapshot = deserialize::<GearPair>(&stepped_blob()).unwrap();
        snapshot.values[XI] = f64::NAN;
        assert!(deserialize::<GearPair>(&serialize::<GearPair>(&snapshot)).is_err());
        let mut snapshot = deserialize::<GearPair>(&stepped_blob()).unwrap();
        snapshot.values[STEPS_PER_PERIOD] = 0.0;
        assert!(deserialize::<GearPair>(&serialize::<GearPair>(&snapshot)).is_err());
        let mut snapshot = deserialize::<GearPair>(&stepped_blob()).unwrap();
        snapshot.sim.as_mut().unwrap().phase_index = 200;
        assert!(deserialize::<GearPair>(&serialize::<GearPair>(&snapshot)).is_err());
        let mut snapshot = deserialize::<GearPair>(&stepped_blob()).unwrap();
        snapshot.sim.as_mut().unwrap().tangent_x = 1.7e308;
        assert!(deserialize::<GearPair>(&serialize::<GearPair>(&snapshot)).is_err());
        let mut snapshot = deserialize::<GearPair>(&stepped_blob()).unwrap();
        snapshot.sim.as_mut().unwrap().periods = u64::MAX;
        assert!(deserialize::<GearPair>(&serialize::<GearPair>(&snapshot)).is_err());
        let mut snapshot = deserialize::<GearPair>(&stepped_blob()).unwrap();
        snapshot.stop_time = Some(-1.0);
        assert!(deserialize::<GearPair>(&serialize::<GearPair>(&snapshot)).is_err());
    }
}
