//! The FMU-state deserializer under attack: random byte blobs and mutations of valid blobs (bit
//! flips, byte changes, truncations, extensions, splices of two valid blobs, and blobs with fields
//! changed and the FNV-1a-64 checksum recomputed) taken from instances in many states.
//!
//! Every blob goes through `fmi2DeSerializeFMUstate`. It must never crash (fmi2Fatal would be a
//! caught panic): it returns fmi2Error, or — for a blob that is valid — a state that
//! `fmi2SetFMUstate` accepts and that gives an instance whose every Real value is finite, every
//! parameter within its limits (`gearpair::gear_pair::VARIABLES`), and that can step.
//! `gearpair::state_blob::deserialize` is also attacked directly, with 16 blobs per case (what it
//! accepts goes on through `Instance::deserialize_state`, which also refuses states with a
//! non-finite output or a time past the stop time).
//!
//! An accepted state must step unless its values are extreme ones that a master could also set
//! through fmi2SetReal (huge loads or initial conditions, an unstable RK4 sub-step): then the
//! documented "became non-finite" fmi2Error, with the state kept, is accepted too.
//!
//! Cases: `PROPTEST_CASES` (default 256 per property, about 2 s in a debug build). Long run, about
//! 270 s on two cores:
//!
//! ```text
//! PROPTEST_CASES=100000 cargo test --release --test blob_attack
//! ```

mod common;

use common::{guid, Fmu};
use gearpair::core::checksum::fnv1a_64;
use gearpair::core::log::Log;
use gearpair::core::model::Interface;
use gearpair::core::variables::{Causality, Initial, VarType, Variable};
use gearpair::ffi::fmi2::*;
use gearpair::fmi2::api::{Api, Fmi2};
use gearpair::fmi2::state::State;
use gearpair::instance::snapshot::{self, Saved, Snapshot};
use gearpair::models::gear_pair::{GearPair, STEPS_PER_PERIOD, VARIABLES};
use proptest::prelude::*;
use std::f64::consts::TAU;
use std::ffi::c_char;
use std::ptr::null_mut;
use std::sync::OnceLock;

// ---- the layout (state_blob.rs docs) ------------------------------------------------------------

/// magic "GEARPAIR" | format u32 | guid length u32 | guid | payload length u32 | payload | FNV-1a-64.
const VERSION_AT: usize = 8;
const GUID_LENGTH_AT: usize = 12;
const GUID_AT: usize = 16;

fn payload_at(blob: &[u8]) -> usize {
    let guid_length = u32::from_le_bytes(blob[GUID_LENGTH_AT..GUID_AT].try_into().unwrap());
    GUID_AT + guid_length as usize + 4
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Width {
    U8,
    U32,
    I64,
    U64,
    F64,
}

impl Width {
    fn bytes(self) -> usize {
        match self {
            Width::U8 => 1,
            Width::U32 => 4,
            Width::I64 | Width::U64 | Width::F64 => 8,
        }
    }
}

/// The payload's fields: name, offset in the payload, width. After the phase, the interface code
/// (0 none, 1 Co-Simulation, 2 Model Exchange) and the value count, one f64 per row of the
/// variables table, in table order, named as the variables are except the start values `x0`,
/// `v0` of the states x, v and the calculated locals `tangentX`, `tangentV` (stored as 0.0, like
/// every calculated row: `tangentX0`, `tangentV0` here); then start and stop time, and
/// (`GearPair::write_state`) the simulator state. Fields from `x` on exist only in a Co-Simulation
/// state with a simulator.
fn fields() -> &'static [(String, usize, Width)] {
    static FIELDS: OnceLock<Vec<(String, usize, Width)>> = OnceLock::new();
    FIELDS.get_or_init(|| {
        let mut fields = vec![
            ("phase".to_string(), 0, Width::U8),
            ("interface".to_string(), 1, Width::U8),
            ("count".to_string(), 2, Width::U32),
        ];
        for row in 0..VARIABLES.len() {
            fields.push((
                value_field(row).to_string(),
                VALUES_AT + 8 * row,
                Width::F64,
            ));
        }
        let mut at = VALUES_AT + 8 * VARIABLES.len();
        for (name, width) in [
            ("startTime", Width::F64),
            ("hasStopTime", Width::U8),
            ("stopTime", Width::F64),
            ("x", Width::F64),
            ("v", Width::F64),
            ("tangentX", Width::F64),
            ("tangentV", Width::F64),
            ("tangentExponent", Width::I64),
            ("periods", Width::U64),
            ("phaseIndex", Width::U32),
            ("offset", Width::F64),
            ("region", Width::U8),
            ("lyapunovStarted", Width::U8),
            ("lyapunovTime", Width::F64),
            ("lyapunovLogNorm", Width::F64),
        ] {
            fields.push((name.to_string(), at, width));
            at += width.bytes();
        }
        fields
    })
}
/// Offset of the first table value in the payload (after phase u8, interface u8 and count u32).
const VALUES_AT: usize = 6;
fn payload_without_solver() -> usize {
    VALUES_AT + 8 * VARIABLES.len() + 17
}
fn payload_with_solver() -> usize {
    payload_without_solver() + 78
}

/// The field name of table row `row`.
fn value_field(row: usize) -> &'static str {
    match VARIABLES[row].name {
        "x" => "x0",
        "v" => "v0",
        "tangentX" => "tangentX0",
        "tangentV" => "tangentV0",
        name => name,
    }
}

fn field(blob: &[u8], name: &str) -> u64 {
    let &(_, offset, width) = fields().iter().find(|f| f.0 == name).expect("a field");
    let at = payload_at(blob) + offset;
    let mut bytes = [0u8; 8];
    bytes[..width.bytes()].copy_from_slice(&blob[at..at + width.bytes()]);
    u64::from_le_bytes(bytes)
}

fn reseal(blob: &mut [u8]) {
    let n = blob.len() - 8;
    let checksum = fnv1a_64(&blob[..n]);
    blob[n..].copy_from_slice(&checksum.to_le_bytes());
}

// ---- valid blobs from instances in many states --------------------------------------------------

struct Valid {
    label: &'static str,
    bytes: Vec<u8>,
}

fn to_bytes(blob: &[c_char]) -> Vec<u8> {
    blob.iter().map(|&b| b as u8).collect()
}

fn to_chars(blob: &[u8]) -> Vec<c_char> {
    blob.iter().map(|&b| b as c_char).collect()
}

/// A blob of an instance prepared by `prepare` (which gets the live instance).
fn blob_of(prepare: impl FnOnce(&Fmu)) -> Vec<u8> {
    let fmu = Fmu::new();
    prepare(&fmu);
    to_bytes(&fmu.serialized_state())
}

// SAFETY (all `unsafe` blocks in this file): calls of the exported functions on a live instance
// with pointers to live locals of the announced lengths.
fn init(fmu: &Fmu, start: f64, stop: Option<f64>, reals: &[(u32, f64)], ints: &[(u32, i32)]) {
    unsafe {
        assert_eq!(
            fmi2SetupExperiment(
                fmu.c,
                0,
                0.0,
                start,
                stop.is_some() as i32,
                stop.unwrap_or(0.0)
            ),
            0
        );
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        for &(vr, value) in reals {
            assert_eq!(fmu.set_real(vr, value), 0, "vr {vr}");
        }
        for &(vr, value) in ints {
            let status = if vr == 10 {
                fmi2SetBoolean(fmu.c, &vr, 1, &value)
            } else {
                fmi2SetInteger(fmu.c, &vr, 1, &value)
            };
            assert_eq!(status, 0, "vr {vr}");
        }
    }
}

fn exit(fmu: &Fmu) {
    assert_eq!({ fmi2ExitInitializationMode(fmu.c) }, 0);
}

fn corpus() -> &'static [Valid] {
    static CORPUS: OnceLock<Vec<Valid>> = OnceLock::new();
    CORPUS.get_or_init(|| {
        let period = TAU;
        vec![
            Valid {
                label: "fresh",
                bytes: blob_of(|_| {}),
            },
            Valid {
                label: "instantiated, set up, inputs set",
                bytes: blob_of(|f| {
                    assert_eq!(fmi2SetupExperiment(f.c, 1, 1e-6, 1.5, 1, 50.0), 0);
                    assert_eq!(f.set_real(11, 0.3), 0);
                    assert_eq!(f.set_real(1, 0.2), 0);
                }),
            },
            Valid {
                label: "initialization mode, other parameters",
                bytes: blob_of(|f| {
                    init(
                        f,
                        -3.0,
                        None,
                        &[(6, 2.0), (7, 1.0), (12, 0.7), (13, -0.2), (3, 0.0)],
                        &[(8, 7), (10, 0)],
                    )
                }),
            },
            Valid {
                label: "just initialized",
                bytes: blob_of(|f| {
                    init(f, 0.0, None, &[], &[]);
                    exit(f);
                }),
            },
            Valid {
                label: "whole periods, stop time",
                bytes: blob_of(|f| {
                    init(f, 0.0, Some(1000.0), &[(5, 0.8)], &[]);
                    exit(f);
                    assert_eq!(f.step(0.0, 3.0 * period), 0);
                }),
            },
            Valid {
                label: "off the grid, in contact",
                bytes: blob_of(|f| {
                    init(f, 0.0, None, &[(4, 1.0), (3, 0.2)], &[]);
                    exit(f);
                    assert_eq!(f.step(0.0, 12.345), 0);
                }),
            },
            Valid {
                label: "Lyapunov started late",
                bytes: blob_of(|f| {
                    init(f, 0.0, None, &[(9, 5.0), (1, 0.02)], &[]);
                    exit(f);
                    assert_eq!(f.step(0.0, 7.0), 0);
                    assert_eq!(f.set_real(9, 8.0), 0);
                    assert_eq!(f.step(7.0, 3.3), 0);
                }),
            },
            Valid {
                label: "no backlash, plain RK4, fast mesh",
                bytes: blob_of(|f| {
                    init(f, 1e6, None, &[(3, 0.0), (6, 1e6)], &[(10, 0), (8, 1)]);
                    exit(f);
                    assert_eq!(f.step(1e6, 2.5e-5), 0);
                }),
            },
            Valid {
                label: "finest grid, slow mesh",
                bytes: blob_of(|f| {
                    init(f, 0.0, None, &[(6, 0.5)], &[(8, 100_000)]);
                    exit(f);
                    assert_eq!(f.step(0.0, 0.01), 0);
                }),
            },
            Valid {
                label: "terminated",
                bytes: blob_of(|f| {
                    init(f, 0.0, None, &[], &[]);
                    exit(f);
                    assert_eq!(f.step(0.0, 2.0), 0);
                    assert_eq!({ fmi2Terminate(f.c) }, 0);
                }),
            },
        ]
    })
}

// ---- mutations --------------------------------------------------------------------------------------

#[derive(Clone, Debug)]
enum Value {
    Bits(u64),
    /// The field's own value with these bits flipped.
    Flip(u64),
    Real(f64),
}

#[derive(Clone, Debug)]
enum Mutation {
    /// Arbitrary bytes.
    Random(Vec<u8>),
    /// A valid header (magic, version, GUID, payload length) and checksum around random payload.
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
    /// Payload fields changed, checksum recomputed.
    Fields(Vec<(usize, Value)>),
    /// A header field (0 version, 1 GUID length, 2 a GUID byte, 3 payload length) changed,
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

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), 0..300).prop_map(Mutation::Random),
        2 => prop::collection::vec(any::<u8>(), 0..300).prop_map(Mutation::RandomPayload),
        2 => prop::collection::vec((fraction(), 0..8u8), 1..4).prop_map(Mutation::FlipBits),
        1 => prop::collection::vec((fraction(), any::<u8>()), 1..4).prop_map(Mutation::SetBytes),
        1 => fraction().prop_map(Mutation::Truncate),
        1 => prop::collection::vec(any::<u8>(), 1..16).prop_map(Mutation::Extend),
        2 => (0..64usize, fraction(), fraction(), any::<bool>()).prop_map(
            |(other, cut, other_cut, reseal)| Mutation::Splice {
                other,
                cut,
                other_cut,
                reseal
            }
        ),
        8 => prop::collection::vec((0..fields().len(), value()), 1..4).prop_map(Mutation::Fields),
        1 => (0..4u8, prop_oneof![interesting_bits().prop_map(|b| b as u32), any::<u32>()])
            .prop_map(|(which, v)| Mutation::Header(which, v)),
        1 => (fraction(), prop::collection::vec(any::<u8>(), 0..9), 0..9usize, any::<bool>())
            .prop_map(|(at, insert, remove, fix_length)| Mutation::Resize {
                at,
                insert,
                remove,
                fix_length
            }),
    ]
}

fn index(fraction: f64, length: usize) -> usize {
    ((fraction * length as f64) as usize).min(length.saturating_sub(1))
}

/// The attacked blob: `mutation` applied to valid blob `base`.
fn attack(base: usize, mutation: &Mutation) -> Vec<u8> {
    let valid = corpus();
    let mut blob = valid[base % valid.len()].bytes.clone();
    let n = blob.len();
    match mutation {
        Mutation::Random(bytes) => return bytes.clone(),
        Mutation::RandomPayload(payload) => {
            let at = payload_at(&blob);
            blob.truncate(at - 4);
            blob.extend_from_slice(&(payload.len() as u32).to_le_bytes());
            blob.extend_from_slice(payload);
            blob.extend_from_slice(&[0; 8]);
            reseal(&mut blob);
        }
        Mutation::FlipBits(flips) => {
            for &(at, bit) in flips {
                blob[index(at, n)] ^= 1 << bit;
            }
        }
        Mutation::SetBytes(changes) => {
            for &(at, byte) in changes {
                blob[index(at, n)] = byte;
            }
        }
        Mutation::Truncate(keep) => blob.truncate(index(*keep, n)),
        Mutation::Extend(bytes) => blob.extend_from_slice(bytes),
        Mutation::Splice {
            other,
            cut,
            other_cut,
            reseal: resealed,
        } => {
            let other = &valid[other % valid.len()].bytes;
            let mut spliced = blob[..index(*cut, n)].to_vec();
            spliced.extend_from_slice(&other[index(*other_cut, other.len())..]);
            blob = spliced;
            if *resealed && blob.len() >= 8 {
                reseal(&mut blob);
            }
        }
        Mutation::Fields(edits) => {
            let payload = payload_at(&blob);
            let payload_length = n - payload - 8;
            for (i, value) in edits {
                let (_, offset, width) = fields()[*i];
                if offset + width.bytes() > payload_length {
                    continue; // a solver field of a state without a solver
                }
                let at = payload + offset;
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
            reseal(&mut blob);
        }
        Mutation::Header(which, value) => {
            let payload = payload_at(&blob);
            match which {
                0 => blob[VERSION_AT..VERSION_AT + 4].copy_from_slice(&value.to_le_bytes()),
                1 => blob[GUID_LENGTH_AT..GUID_AT].copy_from_slice(&value.to_le_bytes()),
                2 => {
                    let at = GUID_AT + (*value as usize % (payload - 4 - GUID_AT));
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
            let payload = payload_at(&blob);
            let payload_length = n - payload - 8;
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

// ---- what an accepted state must satisfy ------------------------------------------------------------

/// Every parameter and input within its limits from the variables table, every value finite.
/// The limits of the states x and v bound their start values (the initial condition), so they
/// apply while x and v read as start values, before initialization ends (`initialized` false).
fn check_values(
    reals: &[(&Variable, f64)],
    steps_per_period: i32,
    contact: i32,
    initialized: bool,
    what: &str,
) {
    for &(v, value) in reals {
        assert!(value.is_finite(), "{what}: {} = {value}", v.name);
        let is_state = v.causality == Causality::Output && v.initial == Some(Initial::Exact);
        if v.causality == Causality::Output && (initialized || !is_state) {
            continue;
        }
        if let Some(min) = v.min {
            assert!(value >= min, "{what}: {} = {value} below {min}", v.name);
        }
        if let Some(max) = v.max {
            assert!(value <= max, "{what}: {} = {value} above {max}", v.name);
        }
    }
    let n = &VARIABLES[STEPS_PER_PERIOD];
    assert!(
        (n.min.unwrap()..=n.max.unwrap()).contains(&(steps_per_period as f64)),
        "{what}: stepsPerPeriod = {steps_per_period}"
    );
    assert!((-1..=1).contains(&contact), "{what}: contact = {contact}");
}

fn real_variables() -> impl Iterator<Item = &'static Variable> {
    VARIABLES
        .iter()
        .filter(|v| v.start.var_type() == VarType::Real && !v.fmi3_only)
}

/// What the checks need to know about an accepted blob, read with the layout above.
struct Decoded {
    phase: u8,
    xi: f64,
    omega: f64,
    steps_per_period: f64,
    start_time: f64,
    stop_time: Option<f64>,
    /// The largest magnitude among the loads, b, phi, the initial condition and the state.
    largest: f64,
}

impl Decoded {
    fn of(blob: &[u8]) -> Decoded {
        let real = |name| f64::from_bits(field(blob, name));
        let has_solver = field(blob, "interface") == 1;
        let mut magnitudes = vec![
            real("b"),
            real("Fm"),
            real("Fh") * real("omega") * real("omega"),
            real("phi"),
            real("Fext"),
            real("x0"),
            real("v0"),
        ];
        if has_solver {
            magnitudes.extend([real("x"), real("v")]);
        }
        Decoded {
            phase: field(blob, "phase") as u8,
            xi: real("xi"),
            omega: real("omega"),
            steps_per_period: real("stepsPerPeriod"),
            start_time: real("startTime"),
            stop_time: (field(blob, "hasStopTime") == 1).then(|| real("stopTime")),
            largest: magnitudes.iter().fold(0.0, |m, x| x.abs().max(m)),
        }
    }

    fn sub_step(&self) -> f64 {
        TAU / (self.omega * self.steps_per_period)
    }

    /// Values with which a master could also set up an instance through fmi2SetReal and for
    /// which a step must succeed: RK4 stable (h·|λ| < 2.5 with |λ| ≤ 2·xi + 1.5), loads, backlash
    /// and state far from overflow, and ω·t finite. Outside of this, an accepted state may refuse
    /// a step with the documented "became non-finite" fmi2Error (the state is kept), as the same
    /// values set through fmi2SetReal would.
    fn moderate(&self) -> bool {
        self.sub_step() * (2.0 * self.xi + 1.5) < 2.5
            && self.largest <= 1e100
            && (self.omega * self.start_time).abs() <= 1e15
            && f64::EPSILON * self.start_time.abs() * 1024.0 <= self.sub_step()
    }

    /// Is this outcome of fmi2ExitInitializationMode acceptable? It may refuse values a master
    /// could also have set (an unstable sub-step, a start time that cannot resolve it, outputs
    /// that would not be finite), but not moderate ones.
    fn check_exit(&self, refused: Option<&str>, what: &str) -> bool {
        if let Some(message) = refused {
            assert!(
                !self.moderate()
                    && (message.contains("unstable")
                        || message.contains("cannot resolve")
                        || message.contains("would be")),
                "{what}: an accepted state cannot leave initialization: {message}"
            );
        }
        refused.is_none()
    }

    /// A step of at most 50 sub-steps and at most 1, not past the stop time.
    fn step_from(&self, t: f64, what: &str) -> Option<f64> {
        let h = (50.0 * self.sub_step()).min(1.0);
        match self.stop_time {
            Some(stop) => {
                // fmi2DoStep may end within its time tolerance past the stop time.
                assert!(
                    stop >= self.start_time && t <= stop + 1e-9 * stop.abs().max(1.0),
                    "{what}: an accepted state has start time {}, time {t} and stop time {stop}",
                    self.start_time
                );
                (stop > t).then(|| h.min(stop - t))
            }
            None => Some(h),
        }
    }

    /// Is this outcome of a step acceptable? (A refused step reports a result that is not
    /// finite, and was undone.)
    fn check_step(&self, refused: Option<&str>, what: &str) {
        if let Some(message) = refused {
            assert!(
                !self.moderate() && message.contains("became") && message.contains("undone"),
                "{what}: an accepted state cannot step: {message}"
            );
        }
    }
}

/// An FMI 2.0 Co-Simulation instance in safe Rust, without the C ABI.
fn direct_instance() -> Fmi2<GearPair> {
    Fmi2::<GearPair>::new(
        "attacked".into(),
        Log::new(None, false),
        Interface::CoSimulation,
        guid_static(),
    )
}

fn guid_static() -> &'static str {
    gearpair::served::fmi2_guids()[0].as_str()
}

fn deserialize(blob: &[u8]) -> Result<Snapshot<GearPair>, String> {
    snapshot::deserialize::<GearPair>(blob, guid_static())
}

/// The messages with which an instance may still refuse a blob that `deserialize` accepted: an
/// output that would not be finite, a time past the stop time, values for which the RK4 sub-step
/// is unstable, or a state code (the version layer's) that is unknown or does not fit what runs
/// in it.
fn refusal_after_parsing(message: &str) -> bool {
    message.contains("the serialized state is unusable")
        || message.contains("the serialized state has state code")
        || message.contains("is after its stop time")
        || message.contains("the serialized state is in ")
        || message.contains("other interface")
}

/// The direct path: a snapshot accepted by `deserialize` goes into an instance through
/// `deserialize_fmu_state` (which may still refuse it, see `refusal_after_parsing`), is restored,
/// read and stepped.
fn check_snapshot(snapshot: &Snapshot<GearPair>, blob: &[u8], what: &str) {
    let decoded = Decoded::of(blob);
    let mut instance = direct_instance();
    let handle = match instance.deserialize_fmu_state(blob, 0) {
        Ok(handle) => handle,
        Err(e) => {
            assert!(
                refusal_after_parsing(&e.to_string()),
                "{what}: deserialize accepted the blob, the instance refused it: {e}"
            );
            return;
        }
    };
    instance
        .set_fmu_state(handle)
        .unwrap_or_else(|e| panic!("{what}: an accepted state is not restorable: {e:?}"));
    assert_eq!(instance.state().code(), snapshot.phase, "{what}");
    let read = |instance: &mut Fmi2<GearPair>, what: &str| {
        let refs: Vec<u32> = real_variables().map(|v| v.value_reference).collect();
        let values = instance.get_reals(&refs).unwrap();
        let reals: Vec<(&Variable, f64)> = real_variables().zip(values).collect();
        let ints = instance.get_integers(&[8, 16]).unwrap();
        check_values(
            &reals,
            ints[0],
            ints[1],
            matches!(instance.state(), State::StepComplete | State::Terminated),
            what,
        );
        instance.get_booleans(&[10]).unwrap();
    };
    read(&mut instance, what);
    let stepped = |instance: &mut Fmi2<GearPair>| {
        let t = instance.last_successful_time().unwrap();
        if let Some(h) = decoded.step_from(t, what) {
            let outcome = instance.do_step(t, h);
            let refused = outcome.err().map(|e| e.to_string());
            decoded.check_step(refused.as_deref(), &format!("{what} (from t = {t} by {h})"));
        }
    };
    match State::from_code(snapshot.phase).unwrap() {
        State::StepComplete => stepped(&mut instance),
        State::Instantiated | State::InitializationMode => {
            if snapshot.phase == State::Instantiated.code() {
                instance.enter_initialization_mode().unwrap();
            }
            let exit = instance
                .exit_initialization_mode()
                .err()
                .map(|e| e.to_string());
            if decoded.check_exit(exit.as_deref(), what) {
                stepped(&mut instance);
            }
        }
        State::Terminated => {
            assert!(instance.do_step(0.0, 0.5).is_err(), "{what}");
            instance.reset().unwrap();
        }
        other => panic!("{what}: a Co-Simulation instance accepted a state in {other:?}"),
    }
    read(&mut instance, &format!("{what}, after the step"));
}

/// The C path: fmi2DeSerializeFMUstate, and for an accepted blob fmi2SetFMUstate, every value read
/// back, and a step.
fn check_through_abi(blob: &[u8], what: &str) {
    let fmu = Fmu::new();
    let chars = to_chars(blob);
    let mut state = null_mut();
    let logged = fmu.log_len();
    let status = unsafe { fmi2DeSerializeFMUstate(fmu.c, chars.as_ptr(), chars.len(), &mut state) };
    assert!(status == 0 || status == 3, "{what}: status {status}");
    if status == 3 {
        let log = fmu.log.lock().unwrap();
        assert!(
            log[logged..]
                .iter()
                .any(|(s, _, m)| *s == 3 && m.starts_with("fmi2DeSerializeFMUstate: ")),
            "{what}: refused without a message"
        );
        assert!(state.is_null(), "{what}: a refused blob gave a state");
        return;
    }
    let decoded = Decoded::of(blob);
    assert_eq!({ fmi2SetFMUstate(fmu.c, state) }, 0, "{what}");
    let read = |fmu: &Fmu, initialized: bool, what: &str| {
        let reals: Vec<(&Variable, f64)> = real_variables()
            .map(|v| {
                let mut x = f64::NAN;
                assert_eq!(
                    unsafe { fmi2GetReal(fmu.c, &v.value_reference, 1, &mut x) },
                    0,
                    "{what}"
                );
                (v, x)
            })
            .collect();
        let (mut ints, mut flag) = ([0; 2], -1);
        unsafe {
            assert_eq!(
                fmi2GetInteger(fmu.c, [8, 16].as_ptr(), 2, ints.as_mut_ptr()),
                0
            );
            assert_eq!(fmi2GetBoolean(fmu.c, &10, 1, &mut flag), 0);
        }
        assert!(flag == 0 || flag == 1, "{what}: locateContacts = {flag}");
        check_values(&reals, ints[0], ints[1], initialized, what);
    };
    read(&fmu, decoded.phase >= 4, what);
    let step = |fmu: &Fmu| {
        let mut t = f64::NAN;
        assert_eq!(
            unsafe { fmi2GetRealStatus(fmu.c, fmi2LastSuccessfulTime, &mut t) },
            0,
            "{what}"
        );
        if let Some(h) = decoded.step_from(t, what) {
            let before = fmu.all_values();
            let logged = fmu.log_len();
            let status = fmu.step(t, h);
            assert!(
                status == 0 || status == 3,
                "{what}: fmi2DoStep returned {status}"
            );
            let message = fmu.log.lock().unwrap()[logged..]
                .iter()
                .map(|(_, _, m)| m.clone())
                .collect::<Vec<_>>()
                .join("; ");
            if status == 3 {
                assert_eq!(
                    fmu.all_values(),
                    before,
                    "{what}: a refused step changed values"
                );
            }
            decoded.check_step(
                (status == 3).then_some(message.as_str()),
                &format!("{what} (from t = {t} by {h})"),
            );
        }
    };
    unsafe {
        match decoded.phase {
            0 | 1 => {
                if decoded.phase == 0 {
                    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0, "{what}");
                }
                let logged = fmu.log_len();
                let status = fmi2ExitInitializationMode(fmu.c);
                let message = fmu.log.lock().unwrap()[logged..]
                    .iter()
                    .map(|(_, _, m)| m.clone())
                    .collect::<Vec<_>>()
                    .join("; ");
                if decoded.check_exit((status != 0).then_some(message.as_str()), what) {
                    step(&fmu);
                }
            }
            4 => step(&fmu),
            phase => {
                let mut t = 0.0;
                fmi2GetRealStatus(fmu.c, fmi2LastSuccessfulTime, &mut t);
                assert_eq!(
                    fmu.step(t, 0.5),
                    3,
                    "{what}: stepping in phase code {phase}"
                );
                assert_eq!(fmi2Reset(fmu.c), 0, "{what}");
            }
        }
    }
    // Stepped from phases 0, 1 and 4; reset (start values again) from Terminated (5).
    read(&fmu, decoded.phase != 5, &format!("{what}, after the step"));
}

fn config() -> ProptestConfig {
    ProptestConfig {
        // 256 cases unless PROPTEST_CASES says otherwise (read by ProptestConfig::default()).
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

#[test]
fn attacked_blobs_through_the_c_abi() {
    common::property(
        "blob_attack C ABI",
        config(),
        (0..64usize, mutation()),
        |_| 1,
        |(base, mutation)| {
            let blob = attack(base, &mutation);
            check_through_abi(&blob, &format!("{mutation:?} of blob {base}"));
        },
    );
}

#[test]
fn attacked_blobs_through_deserialize() {
    common::property(
        "blob_attack deserialize",
        config(),
        prop::collection::vec((0..64usize, mutation()), 16),
        |attacks| attacks.len(),
        |attacks| {
            for (base, mutation) in &attacks {
                let blob = attack(*base, mutation);
                let r = deserialize(&blob);
                if let Ok(snapshot) = r {
                    check_snapshot(&snapshot, &blob, &format!("{mutation:?} of blob {base}"));
                }
            }
        },
    );
}

#[test]
fn the_corpus_is_valid_and_the_layout_is_as_documented() {
    let guid = guid();
    let fields_end = fields().last().map(|&(_, at, width)| at + width.bytes());
    assert_eq!(fields_end, Some(payload_with_solver()));
    for valid in corpus() {
        let blob = &valid.bytes;
        assert_eq!(&blob[..8], b"GEARPAIR", "{}", valid.label);
        assert_eq!(&blob[GUID_AT..payload_at(blob) - 4], guid.as_bytes());
        let payload = blob.len() - payload_at(blob) - 8;
        let has_solver = field(blob, "interface") == 1;
        let expected = if has_solver {
            payload_with_solver()
        } else {
            payload_without_solver()
        };
        assert_eq!(payload, expected, "{}", valid.label);
        let snapshot = deserialize(blob).unwrap_or_else(|e| panic!("{}: {e}", valid.label));
        let v = &snapshot.values;
        let real = |name| f64::from_bits(field(blob, name));
        assert_eq!(
            field(blob, "count") as usize,
            VARIABLES.len(),
            "{}",
            valid.label
        );
        for (row, variable) in VARIABLES.iter().enumerate() {
            let name = value_field(row);
            let &(_, offset, width) = fields().iter().find(|f| f.0 == name).expect("a field");
            assert_eq!((offset, width), (VALUES_AT + 8 * row, Width::F64), "{name}");
            assert_eq!(
                real(name).to_bits(),
                v[row].to_bits(),
                "{}: {name}",
                valid.label
            );
            if !variable.is_stored() {
                assert_eq!(field(blob, name), 0, "{}: calculated {name}", valid.label);
            }
        }
        assert_eq!(real("startTime"), snapshot.start_time);
        if let Saved::CoSimulation(s) = snapshot.saved {
            assert_eq!(real("x"), s.y.x);
            assert_eq!(real("offset"), s.offset);
            assert_eq!(field(blob, "phaseIndex") as u32, s.phase);
            assert_eq!(real("lyapunovLogNorm"), s.extra.log_norm);
        }
        check_snapshot(&snapshot, blob, valid.label);
        check_through_abi(blob, valid.label);
    }
    // The corpus covers every phase a master can save and both payload sizes, on and off the grid.
    let phases: Vec<u8> = corpus()
        .iter()
        .map(|v| v.bytes[payload_at(&v.bytes)])
        .collect();
    for phase in [0, 1, 4, 5] {
        assert!(phases.contains(&phase), "phase {phase} in {phases:?}");
    }
    assert!(corpus()
        .iter()
        .any(|v| field(&v.bytes, "interface") == 1 && field(&v.bytes, "offset") != 0));
}

// ---- deviations found by the attacks, as plain tests ---------------------------------------------

fn edited(base: &str, edits: &[(&str, u64)]) -> Vec<u8> {
    let base = corpus()
        .iter()
        .position(|v| v.label == base)
        .expect("a corpus label");
    let edits = edits
        .iter()
        .map(|&(name, bits)| {
            let i = fields().iter().position(|f| f.0 == name).expect("a field");
            (i, Value::Bits(bits))
        })
        .collect();
    attack(base, &Mutation::Fields(edits))
}

fn both_paths(blob: &[u8], what: &str) {
    if let Ok(snapshot) = deserialize(blob) {
        check_snapshot(&snapshot, blob, what);
    }
    check_through_abi(blob, what);
}

/// periods·stepsPerPeriod beyond u64: the grid position overflows in fmi2DoStep (a panic, so
/// fmi2Fatal, with overflow checks; a wrapped sub-step count without).
#[test]
fn a_blob_with_a_huge_period_count_is_refused_or_steps() {
    let blob = edited("off the grid, in contact", &[("periods", 1 << 63)]);
    both_paths(&blob, "periods = 2^63");
}

/// A stop time before the start time (which fmi2SetupExperiment refuses) or before the state's
/// time (which fmi2DoStep never reaches).
#[test]
fn a_blob_with_a_stop_time_before_its_time_is_refused() {
    let blob = edited(
        "whole periods, stop time",
        &[("stopTime", 1.0f64.to_bits())],
    );
    both_paths(&blob, "stop time 1 at t = 3T");
}

/// A tangent vector far outside the range the solver keeps it in ([2^-64, 2^64]).
#[test]
fn a_blob_with_an_overflowing_tangent_vector_is_refused_or_steps() {
    let blob = edited(
        "off the grid, in contact",
        &[("tangentX", f64::MAX.to_bits())],
    );
    both_paths(&blob, "tangent x = f64::MAX");
}

/// A Lyapunov reference that makes the running exponent overflow.
#[test]
fn a_blob_with_an_inconsistent_lyapunov_reference_gives_a_finite_exponent() {
    let blob = edited(
        "off the grid, in contact",
        &[
            ("lyapunovTime", 12.3f64.to_bits()),
            ("lyapunovLogNorm", (-1e307f64).to_bits()),
        ],
    );
    both_paths(&blob, "Lyapunov reference -1e307 at 12.3, t = 12.345");
}

/// State codes of no state a Co-Simulation instance can save: the Model Exchange modes (2, 3),
/// Fatal (6) and beyond, and StepComplete without a simulator or Instantiated with one.
#[test]
fn a_blob_in_a_state_no_instance_saves_is_refused() {
    for base in ["fresh", "whole periods, stop time"] {
        let stepping = base != "fresh";
        for code in [2u64, 3, 6, 7, 255, if stepping { 0 } else { 4 }] {
            let blob = edited(base, &[("phase", code)]);
            let what = format!("{base}, state code {code}");
            let mut instance = direct_instance();
            let error = instance
                .deserialize_fmu_state(&blob, 0)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("state code") || error.contains("the serialized state is in "),
                "{what}: {error}"
            );
            let fmu = Fmu::new();
            let chars = to_chars(&blob);
            let mut state = null_mut();
            let status =
                unsafe { fmi2DeSerializeFMUstate(fmu.c, chars.as_ptr(), chars.len(), &mut state) };
            assert_eq!(status, 3, "{what}");
            let logged = fmu.last_error();
            assert!(
                logged.contains("state code") || logged.contains("the serialized state is in "),
                "{what}: {logged}"
            );
        }
    }
}

/// Values each within its limits for which an output is not finite: omega·startTime overflows,
/// so the mesh phase (and with it a and meshForce) is not defined. (A state with a solver cannot
/// be edited so: its Lyapunov and grid fields are checked against the start time and omega.)
#[test]
fn a_blob_with_valid_values_but_a_non_finite_output_is_refused() {
    {
        let base = "initialization mode, other parameters";
        let blob = edited(
            base,
            &[
                ("omega", 1e6f64.to_bits()),
                ("startTime", 1e303f64.to_bits()),
            ],
        );
        let what = format!("{base}, omega = 1e6, startTime = 1e303");
        assert!(deserialize(&blob).is_ok(), "{what}: the values are valid");
        let mut instance = direct_instance();
        let error = instance.deserialize_fmu_state(&blob, 0).unwrap_err();
        assert!(
            error.to_string().contains("unusable: output"),
            "{what}: {error}"
        );
        let fmu = Fmu::new();
        let chars = to_chars(&blob);
        let mut state = null_mut();
        let status =
            unsafe { fmi2DeSerializeFMUstate(fmu.c, chars.as_ptr(), chars.len(), &mut state) };
        assert_eq!(status, 3, "{what}");
        both_paths(&blob, &what);
    }
}

/// A Lyapunov reference time after the state's time (the solver sets it to the time at which the
/// accumulation starts, never later): the exponent reads 0 until then, and the first step past it
/// divides the reference's distance by a tiny elapsed time.
#[test]
fn a_blob_with_a_lyapunov_reference_in_the_future_gives_a_finite_exponent() {
    let blob = edited(
        "just initialized",
        &[
            ("lyapunovTime", 0.999f64.to_bits()),
            ("lyapunovLogNorm", f64::MAX.to_bits()),
        ],
    );
    both_paths(&blob, "Lyapunov reference f64::MAX at 0.999, t = 0");
}

/// stepsPerPeriod is an Integer, stored as f64: a value between whole numbers (here the next f64
/// after 200) with the sub-step index 200 (below 200.00000000000003, but past the last sub-step
/// of the solver's 200 per period).
#[test]
fn a_blob_with_a_fractional_steps_per_period_is_refused_or_steps() {
    let blob = edited(
        "just initialized",
        &[
            ("stepsPerPeriod", 200f64.to_bits() ^ 1),
            ("phaseIndex", 200),
        ],
    );
    check_through_abi(&blob, "stepsPerPeriod = 200.00000000000003, sub-step 200");
    both_paths(&blob, "stepsPerPeriod = 200.00000000000003, sub-step 200");
}
