//! Valid FMU-state blobs of every served model, and mutations of them: bit flips, byte changes,
//! truncations, extensions, splices of two valid blobs, and blobs with fields changed and the
//! FNV-1a-64 checksum recomputed. The fields are those every model writes (`common::blob`: the
//! state code, the interface, the value count, one f64 per table row, the start and stop time);
//! after them the model's own simulator state, which is attacked word by word.

use crate::common::blob::{payload_at, reseal, TOKEN_AT, TOKEN_LENGTH_AT, VALUES_AT, VERSION_AT};
use crate::common::fmi2::{initial_conditions, Fmu};
use crate::common::reference::{Interface, State, CS};
use crate::common::variables::{legal, Model};
use gearpair::ffi::fmi2::*;
use proptest::prelude::*;
use std::f64::consts::TAU;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    U8,
    U32,
    /// An integer of 8 bytes.
    U64,
    F64,
}

impl Width {
    pub fn bytes(self) -> usize {
        match self {
            Width::U8 => 1,
            Width::U32 => 4,
            Width::U64 | Width::F64 => 8,
        }
    }
}

/// The payload's fields every model writes: name (table rows by their variable's name), offset
/// in the payload, width.
pub fn fields(model: Model) -> Vec<(String, usize, Width)> {
    let rows = model.info.variables;
    let mut fields = vec![
        ("state".to_string(), 0, Width::U8),
        ("interface".to_string(), 1, Width::U8),
        ("count".to_string(), 2, Width::U32),
    ];
    fields.extend(
        rows.iter()
            .enumerate()
            .map(|(row, v)| (v.name.to_string(), VALUES_AT + 8 * row, Width::F64)),
    );
    let at = VALUES_AT + 8 * rows.len();
    fields.extend([
        ("startTime".to_string(), at, Width::F64),
        ("hasStopTime".to_string(), at + 8, Width::U8),
        ("stopTime".to_string(), at + 9, Width::F64),
    ]);
    fields
}

/// The offset in the payload of the model's own simulator state.
pub fn tail_at(model: Model) -> usize {
    VALUES_AT + 8 * model.info.variables.len() + 17
}

pub fn field(model: Model, blob: &[u8], name: &str) -> u64 {
    let (_, offset, width) = fields(model)
        .into_iter()
        .find(|f| f.0 == name)
        .expect("a field");
    let at = payload_at(blob) + offset;
    let mut bytes = [0u8; 8];
    bytes[..width.bytes()].copy_from_slice(&blob[at..at + width.bytes()]);
    u64::from_le_bytes(bytes)
}

pub fn real(model: Model, blob: &[u8], name: &str) -> f64 {
    f64::from_bits(field(model, blob, name))
}

/// The table values, times and simulator state of a blob (everything but its header and the
/// state code), to tell whether a mutation changed what the state holds.
pub fn contents(blob: &[u8]) -> &[u8] {
    let at = payload_at(blob);
    &blob[(at + 2).min(blob.len())..blob.len().saturating_sub(8)]
}

// ---- valid blobs from instances in many states --------------------------------------------------

pub struct Valid {
    pub label: String,
    pub interface: Interface,
    pub bytes: Vec<u8>,
}

/// A blob of an instance of `model` prepared by `prepare`.
pub fn blob_of(
    model: Model,
    interface: Interface,
    label: &str,
    prepare: impl FnOnce(&Fmu),
) -> Valid {
    let fmu = Fmu::of(model, interface);
    prepare(&fmu);
    Valid {
        label: format!("{model:?}: {label}"),
        interface,
        bytes: crate::common::blob::bytes(&fmu.serialized_state()),
    }
}

pub fn init(fmu: &Fmu, start: f64, stop: Option<f64>) {
    let status = fmi2SetupExperiment(
        fmu.c,
        0,
        0.0,
        start,
        stop.is_some() as i32,
        stop.unwrap_or(0.0),
    );
    assert_eq!(status, 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
}

pub fn exit(fmu: &Fmu) {
    assert_eq!(
        fmi2ExitInitializationMode(fmu.c),
        0,
        "{}",
        fmu.last_error_any()
    );
}

pub fn set(fmu: &Fmu, values: &[(u32, f64)]) {
    for &(vr, value) in values {
        assert_eq!(fmu.set_real(vr, value), 0, "{vr}: {}", fmu.last_error_any());
    }
}

/// Blobs of every state a master can save a Co-Simulation instance in (and two Model Exchange
/// states), with inputs, initial conditions and a tunable parameter (if any) off their start
/// values, on and off the grid.
pub fn corpus(model: Model) -> Vec<Valid> {
    let h = model.step();
    let (refs, values) = initial_conditions(model);
    let conditions: Vec<(u32, f64)> = refs.into_iter().zip(values).collect();
    let mut sets = vec![(model.input().value_reference, legal(model.input()))];
    sets.extend(model.tunable().map(|v| (v.value_reference, legal(v))));
    vec![
        blob_of(model, CS, "fresh", |_| {}),
        blob_of(model, CS, "instantiated, set up, inputs set", |f| {
            assert_eq!(fmi2SetupExperiment(f.c, 1, 1e-6, 1.5 * h, 1, 50.0 * h), 0);
            set(f, &sets);
        }),
        blob_of(model, CS, "initialization mode, initial conditions", |f| {
            init(f, -3.0 * h, None);
            set(f, &conditions);
        }),
        blob_of(model, CS, "just initialized", |f| {
            init(f, 0.0, None);
            exit(f);
        }),
        blob_of(model, CS, "whole steps, stop time", |f| {
            init(f, 0.0, Some(1000.0 * h));
            exit(f);
            assert_eq!(f.step(0.0, 3.0 * h), 0);
        }),
        blob_of(model, CS, "off the grid, moving", |f| {
            init(f, 0.0, None);
            set(f, &conditions);
            exit(f);
            set(f, &model.drive(1));
            assert_eq!(f.step(0.0, 1.2345 * h), 0, "{}", f.last_error_any());
        }),
        blob_of(
            model,
            CS,
            "a tunable (or an input) changed between steps",
            |f| {
                init(f, 0.0, None);
                exit(f);
                assert_eq!(f.step(0.0, 2.0 * h), 0);
                set(f, &sets[sets.len() - 1..]);
                assert_eq!(f.step(2.0 * h, TAU / 6.0 * h), 0);
            },
        ),
        blob_of(model, CS, "terminated", |f| {
            init(f, 0.0, None);
            exit(f);
            assert_eq!(f.step(0.0, h), 0);
            assert_eq!(fmi2Terminate(f.c), 0);
        }),
        Valid {
            label: format!("{model:?}: Model Exchange, continuous time"),
            interface: Interface::Me,
            bytes: crate::common::blob::bytes(
                &Fmu::prepared(model, Interface::Me, State::Continuous).serialized_state(),
            ),
        },
    ]
}

// ---- mutations --------------------------------------------------------------------------------------

#[derive(Clone, Debug)]
pub enum Value {
    Bits(u64),
    /// The field's own value with these bits flipped.
    Flip(u64),
    Real(f64),
}

#[derive(Clone, Debug)]
pub enum Mutation {
    /// Arbitrary bytes.
    Random(Vec<u8>),
    /// A valid header (magic, version, token, payload length) and checksum around random payload.
    RandomPayload(Vec<u8>),
    FlipBits(Vec<(f64, u8)>),
    SetBytes(Vec<(f64, u8)>),
    Truncate(f64),
    Extend(Vec<u8>),
    /// The head of one valid blob and the tail of another, optionally resealed.
    Splice {
        other: usize,
        cut: f64,
        other_cut: f64,
        reseal: bool,
    },
    /// Payload fields (by index among `fields`) changed, checksum recomputed.
    Fields(Vec<(usize, Value)>),
    /// 8-byte words of the simulator state (at a fraction of it) changed, checksum recomputed.
    Words(Vec<(f64, Value)>),
    /// A header field (0 version, 1 token length, 2 a token byte, 3 payload length) changed,
    /// checksum recomputed.
    Header(u8, u32),
    /// Bytes inserted into or removed from the payload, length field fixed or not, resealed.
    Resize {
        at: f64,
        insert: Vec<u8>,
        remove: usize,
        fix_length: bool,
    },
}

fn interesting_real() -> impl Strategy<Value = f64> {
    prop::sample::select(vec![
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        f64::from_bits(1),
        -f64::from_bits(1),
        f64::MIN_POSITIVE,
        f64::MAX,
        -f64::MAX,
        1e300,
        -1e300,
        1e-300,
        1.0,
        -1.0,
        0.5,
        2.0,
        7.0,
        0.999,
        0.999f64.next_up(),
        1e-6,
        1e-6f64.next_down(),
        1e6,
        1e6f64.next_up(),
        1e12f64.next_up(),
        1e15,
        100_000.0,
        TAU,
        // Integers and Booleans are f64 in the payload: values between whole numbers.
        1.5,
        2.5,
        200.5,
    ])
}

fn interesting_bits() -> impl Strategy<Value = u64> {
    prop::sample::select(vec![
        0u64,
        1,
        2,
        3,
        4,
        5,
        6,
        7,
        199,
        200,
        255,
        100_000,
        100_001,
        i32::MAX as u64,
        i32::MIN as u32 as u64,
        u32::MAX as u64,
        1 << 53,
        u64::MAX / 200,
        i64::MAX as u64,
        i64::MAX as u64 - 1000,
        i64::MIN as u64,
        u64::MAX,
    ])
}

fn value() -> impl Strategy<Value = Value> {
    prop_oneof![
        4 => interesting_real().prop_map(Value::Real),
        2 => (-10.0..10.0f64).prop_map(Value::Real),
        3 => interesting_bits().prop_map(Value::Bits),
        1 => any::<u64>().prop_map(Value::Bits),
        2 => (0..64u32).prop_map(|bit| Value::Flip(1 << bit)),
    ]
}

fn fraction() -> impl Strategy<Value = f64> {
    0.0..1.0f64
}

pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), 0..300).prop_map(Mutation::Random),
        2 => prop::collection::vec(any::<u8>(), 0..300).prop_map(Mutation::RandomPayload),
        2 => prop::collection::vec((fraction(), 0..8u8), 1..4).prop_map(Mutation::FlipBits),
        1 => prop::collection::vec((fraction(), any::<u8>()), 1..4).prop_map(Mutation::SetBytes),
        1 => fraction().prop_map(Mutation::Truncate),
        1 => prop::collection::vec(any::<u8>(), 1..16).prop_map(Mutation::Extend),
        2 => (0..64usize, fraction(), fraction(), any::<bool>()).prop_map(|(other, cut, other_cut, reseal)| {
            Mutation::Splice { other, cut, other_cut, reseal }
        }),
        6 => prop::collection::vec((0..1000usize, value()), 1..4).prop_map(Mutation::Fields),
        2 => prop::collection::vec((fraction(), value()), 1..3).prop_map(Mutation::Words),
        1 => (0..4u8, prop_oneof![interesting_bits().prop_map(|b| b as u32), any::<u32>()])
            .prop_map(|(which, v)| Mutation::Header(which, v)),
        1 => (fraction(), prop::collection::vec(any::<u8>(), 0..9), 0..9usize, any::<bool>())
            .prop_map(|(at, insert, remove, fix_length)| Mutation::Resize { at, insert, remove, fix_length }),
    ]
}

fn index(fraction: f64, length: usize) -> usize {
    ((fraction * length as f64) as usize).min(length.saturating_sub(1))
}

/// Write `value` into `width` bytes at `at`.
fn edit(blob: &mut [u8], at: usize, width: Width, value: &Value) {
    let mut old = [0u8; 8];
    old[..width.bytes()].copy_from_slice(&blob[at..at + width.bytes()]);
    let old = u64::from_le_bytes(old);
    let new = match *value {
        Value::Bits(bits) => bits,
        Value::Flip(mask) => old ^ mask,
        Value::Real(x) if width == Width::F64 => x.to_bits(),
        Value::Real(x) => x as i64 as u64,
    };
    blob[at..at + width.bytes()].copy_from_slice(&new.to_le_bytes()[..width.bytes()]);
}

/// The attacked blob: `mutation` applied to valid blob `base` of `corpus`.
pub fn attack(model: Model, corpus: &[Valid], base: usize, mutation: &Mutation) -> Vec<u8> {
    let mut blob = corpus[base % corpus.len()].bytes.clone();
    let n = blob.len();
    let payload = payload_at(&blob);
    let payload_length = n - payload - 8;
    match mutation {
        Mutation::Random(bytes) => return bytes.clone(),
        Mutation::RandomPayload(random) => {
            blob.truncate(payload - 4);
            blob.extend_from_slice(&(random.len() as u32).to_le_bytes());
            blob.extend_from_slice(random);
            blob.extend_from_slice(&[0; 8]);
            reseal(&mut blob);
        }
        Mutation::FlipBits(flips) => flips
            .iter()
            .for_each(|&(at, bit)| blob[index(at, n)] ^= 1 << bit),
        Mutation::SetBytes(changes) => changes
            .iter()
            .for_each(|&(at, byte)| blob[index(at, n)] = byte),
        Mutation::Truncate(keep) => blob.truncate(index(*keep, n)),
        Mutation::Extend(bytes) => blob.extend_from_slice(bytes),
        Mutation::Splice {
            other,
            cut,
            other_cut,
            reseal: resealed,
        } => {
            let other = &corpus[other % corpus.len()].bytes;
            let mut spliced = blob[..index(*cut, n)].to_vec();
            spliced.extend_from_slice(&other[index(*other_cut, other.len())..]);
            blob = spliced;
            if *resealed && blob.len() >= 8 {
                reseal(&mut blob);
            }
        }
        Mutation::Fields(edits) => {
            let fields = fields(model);
            for (i, value) in edits {
                let (_, offset, width) = fields[i % fields.len()];
                edit(&mut blob, payload + offset, width, value);
            }
            reseal(&mut blob);
        }
        Mutation::Words(edits) => {
            let tail = tail_at(model);
            if payload_length >= tail + 8 {
                for (at, value) in edits {
                    edit(
                        &mut blob,
                        payload + tail + index(*at, payload_length - tail - 7),
                        Width::F64,
                        value,
                    );
                }
            }
            reseal(&mut blob);
        }
        Mutation::Header(which, value) => {
            match which {
                0 => blob[VERSION_AT..VERSION_AT + 4].copy_from_slice(&value.to_le_bytes()),
                1 => blob[TOKEN_LENGTH_AT..TOKEN_AT].copy_from_slice(&value.to_le_bytes()),
                2 => {
                    let at = TOKEN_AT + (*value as usize % (payload - 4 - TOKEN_AT));
                    blob[at] ^= (*value >> 8) as u8 | 1;
                }
                _ => blob[payload - 4..payload].copy_from_slice(&value.to_le_bytes()),
            }
            reseal(&mut blob);
        }
        Mutation::Resize {
            at,
            insert,
            remove,
            fix_length,
        } => {
            let start = payload + index(*at, payload_length);
            let end = (start + remove).min(n - 8);
            blob.splice(start..end, insert.iter().copied());
            if *fix_length {
                let length = (blob.len() - payload - 8) as u32;
                blob[payload - 4..payload].copy_from_slice(&length.to_le_bytes());
            }
            reseal(&mut blob);
        }
    }
    blob
}
