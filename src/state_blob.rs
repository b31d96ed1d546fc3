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
use crate::instance::{Phase, Snapshot, Values};
use crate::model::{Params, Region};
use crate::solver::SolverState;

const MAGIC: &[u8; 8] = b"GEARPAIR";
pub const FORMAT_VERSION: u32 = 1;

/// Serialize a snapshot for the model with this GUID.
pub fn serialize(snapshot: &Snapshot, guid: &str) -> Vec<u8> {
    let mut payload = Writer::default();
    payload.u8(phase_code(snapshot.phase));
    let v = &snapshot.values;
    let p = &v.params;
    for value in [p.xi, p.eps, p.b, p.fm, p.fh, p.omega, p.phi, p.fext] {
        payload.f64(value);
    }
    payload.i32(v.steps_per_period);
    payload.f64(v.lyapunov_start);
    payload.u8(v.locate_contacts as u8);
    payload.f64(v.x0);
    payload.f64(v.v0);
    payload.f64(snapshot.start_time);
    payload.u8(snapshot.stop_time.is_some() as u8);
    payload.f64(snapshot.stop_time.unwrap_or(0.0));
    payload.u8(snapshot.solver.is_some() as u8);
    if let Some(s) = &snapshot.solver {
        for value in [s.x, s.v, s.tangent_x, s.tangent_v] {
            payload.f64(value);
        }
        payload.i64(s.tangent_exponent);
        payload.u64(s.periods);
        payload.u32(s.phase_index);
        payload.f64(s.offset);
        payload.u8((s.region.contact_code() + 1) as u8);
        payload.u8(s.lyapunov_started as u8);
        payload.f64(s.lyapunov_time);
        payload.f64(s.lyapunov_log_norm);
    }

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

/// Parse and check a blob made by `serialize` for the model with this GUID.
pub fn deserialize(blob: &[u8], guid: &str) -> Result<Snapshot, String> {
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
    let mut next_f64 = || r.f64();
    let params = Params {
        xi: next_f64()?,
        eps: next_f64()?,
        b: next_f64()?,
        fm: next_f64()?,
        fh: next_f64()?,
        omega: next_f64()?,
        phi: next_f64()?,
        fext: next_f64()?,
    };
    let values = Values {
        params,
        steps_per_period: r.i32()?,
        lyapunov_start: r.f64()?,
        locate_contacts: r.flag()?,
        x0: r.f64()?,
        v0: r.f64()?,
    };
    values.validate()?;
    let start_time = finite(r.f64()?, "start time")?;
    let has_stop = r.flag()?;
    let stop = r.f64()?;
    let stop_time = if has_stop {
        Some(finite(stop, "stop time")?)
    } else {
        None
    };
    let solver = if r.flag()? {
        let state = SolverState {
            x: finite(r.f64()?, "x")?,
            v: finite(r.f64()?, "v")?,
            tangent_x: finite(r.f64()?, "tangent x")?,
            tangent_v: finite(r.f64()?, "tangent v")?,
            tangent_exponent: r.i64()?,
            periods: r.u64()?,
            phase_index: r.u32()?,
            offset: finite(r.f64()?, "offset")?,
            region: match r.u8()? {
                0 => Region::BackContact,
                1 => Region::Separated,
                2 => Region::DriveContact,
                other => return Err(format!("the serialized state has region code {other}")),
            },
            lyapunov_started: r.flag()?,
            lyapunov_time: finite(r.f64()?, "Lyapunov start time")?,
            lyapunov_log_norm: finite(r.f64()?, "Lyapunov reference")?,
        };
        let h = std::f64::consts::TAU / (params.omega * values.steps_per_period as f64);
        if state.phase_index >= values.steps_per_period as u32 {
            return Err(format!(
                "the serialized state has sub-step {} of a period of {}",
                state.phase_index, values.steps_per_period
            ));
        }
        if !(0.0..h).contains(&state.offset) {
            return Err(format!(
                "the serialized state's offset {} is outside one sub-step [0, {h})",
                state.offset
            ));
        }
        if state.tangent_x == 0.0 && state.tangent_v == 0.0 {
            return Err("the serialized state's tangent vector is zero".into());
        }
        Some(state)
    } else {
        None
    };
    if !r.is_empty() {
        return Err("the serialized state's payload is longer than its fields".into());
    }
    match (phase, solver.is_some()) {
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
            solver,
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
        Some(Phase::Fatal) | None => Err(format!("the serialized state has phase code {code}")),
        Some(phase) => Ok(*phase),
    }
}

#[derive(Default)]
struct Writer {
    bytes: Vec<u8>,
}

impl Writer {
    fn u8(&mut self, value: u8) {
        self.bytes.push(value);
    }
    fn u32(&mut self, value: u32) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    fn i32(&mut self, value: i32) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    fn u64(&mut self, value: u64) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    fn i64(&mut self, value: i64) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }
    fn f64(&mut self, value: f64) {
        self.bytes.extend_from_slice(&value.to_bits().to_le_bytes());
    }
}

struct Reader<'a> {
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
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.array::<1>()?[0])
    }
    fn flag(&mut self) -> Result<bool, String> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(format!("the serialized state has flag byte {other}")),
        }
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.array()?))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    fn i64(&mut self) -> Result<i64, String> {
        Ok(i64::from_le_bytes(self.array()?))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instance::Instance;

    const GUID: &str = "{test-guid}";

    fn stepped_snapshot() -> Snapshot {
        let mut instance = Instance::new("blob".into(), None, false);
        instance.setup_experiment(0.0, Some(100.0), None).unwrap();
        instance.enter_initialization_mode().unwrap();
        instance.exit_initialization_mode().unwrap();
        instance.do_step(0.0, 12.3).unwrap();
        instance.snapshot().unwrap()
    }

    #[test]
    fn round_trip_is_exact() {
        let snapshot = stepped_snapshot();
        let blob = serialize(&snapshot, GUID);
        assert_eq!(deserialize(&blob, GUID).unwrap(), snapshot);
        let fresh = Instance::new("fresh".into(), None, false)
            .snapshot()
            .unwrap();
        assert_eq!(deserialize(&serialize(&fresh, GUID), GUID).unwrap(), fresh);
    }

    #[test]
    fn every_truncation_is_refused() {
        let blob = serialize(&stepped_snapshot(), GUID);
        for length in 0..blob.len() {
            assert!(
                deserialize(&blob[..length], GUID).is_err(),
                "length {length}"
            );
        }
    }

    #[test]
    fn every_single_bit_flip_is_refused() {
        let blob = serialize(&stepped_snapshot(), GUID);
        for byte in 0..blob.len() {
            for bit in 0..8 {
                let mut corrupted = blob.clone();
                corrupted[byte] ^= 1 << bit;
                assert!(
                    deserialize(&corrupted, GUID).is_err(),
                    "byte {byte} bit {bit}"
                );
            }
        }
    }

    #[test]
    fn foreign_and_future_blobs_are_refused() {
        let snapshot = stepped_snapshot();
        let err = deserialize(&serialize(&snapshot, "{other}"), GUID).unwrap_err();
        assert!(err.contains("another model"), "{err}");
        let mut future = serialize(&snapshot, GUID);
        future[8] = 2; // format version 2, checksum recomputed
        let n = future.len() - 8;
        let checksum = fnv1a_64(&future[..n]);
        future[n..].copy_from_slice(&checksum.to_le_bytes());
        assert!(deserialize(&future, GUID)
            .unwrap_err()
            .contains("version 2"));
    }

    #[test]
    fn a_well_formed_blob_with_bad_values_is_refused() {
        let mut snapshot = stepped_snapshot();
        snapshot.values.params.xi = f64::NAN;
        assert!(deserialize(&serialize(&snapshot, GUID), GUID).is_err());
        let mut snapshot = stepped_snapshot();
        snapshot.values.steps_per_period = 0;
        assert!(deserialize(&serialize(&snapshot, GUID), GUID).is_err());
        let mut snapshot = stepped_snapshot();
        snapshot.solver.as_mut().unwrap().phase_index = 200;
        assert!(deserialize(&serialize(&snapshot, GUID), GUID).is_err());
    }
}
