//! GearPair's snapshot codec attacked directly, without the C ABI: the one place of these tests
//! that uses the library's internals (`gearpair::instance::snapshot`, `gearpair::fmi2::api`, the
//! GearPair model type) and GearPair's simulator layout. `gearpair::instance::snapshot::deserialize`
//! gets 16 blobs per case; what it accepts goes on through `Instance::deserialize_fmu_state`, which
//! also refuses states with a non-finite output or a time past the stop time. Also GearPair's
//! regressions found by the attacks, through both paths.

use crate::common::reference::CS;
use crate::common::variables::Model;
use crate::mutations::{
    attack, blob_of, exit, fields, init, mutation, real, set, tail_at, Valid, Width,
};
use crate::{check_through_abi, Attacked};
use gearpair::core::log::Log;
use gearpair::core::model::Interface;
use gearpair::core::variables::{Causality, Initial, VarType};
use gearpair::ffi::fmi2::fmi2Terminate;
use gearpair::fmi::calls::CallState;
use gearpair::fmi2::api::Fmi2;
use gearpair::fmi2::state::Fmi2State as State;
use gearpair::instance::snapshot::{self, SavedRuntime, Snapshot};
use gearpair::instance::Instance;
use gearpair::models::gear_pair::GearPair;
use gearpair::numerics::cosim::SimState;
use std::f64::consts::TAU;
use std::sync::OnceLock;

fn model() -> Model {
    crate::common::gear_pair::model()
}

/// GearPair's simulator state after the fields every model writes
/// (`numerics::cosim::Sim::write_state`, format 4): the states, the tangent vector, the (empty)
/// tally, the Lyapunov estimate, the grid position (cycles, sub-step, offset) and the mode; then
/// the instance's last target past that time (`instance::snapshot`).
const SIMULATOR: [(&str, Width); 13] = [
    ("simulator.x", Width::F64),
    ("simulator.v", Width::F64),
    ("simulator.tangentX", Width::F64),
    ("simulator.tangentV", Width::F64),
    ("simulator.tangentExponent", Width::U64),
    ("simulator.lyapunovStarted", Width::U8),
    ("simulator.lyapunovTime", Width::F64),
    ("simulator.lyapunovLogNorm", Width::F64),
    ("simulator.cycles", Width::U64),
    ("simulator.step", Width::U32),
    ("simulator.offset", Width::F64),
    ("simulator.mode", Width::U8),
    ("simulator.snapped", Width::F64),
];

/// The offset of a simulator field in the payload.
fn simulator_field(name: &str) -> (usize, Width) {
    let mut at = tail_at(model());
    for (field, width) in SIMULATOR {
        if field == name {
            return (at, width);
        }
        at += width.bytes();
    }
    panic!("no simulator field {name}")
}

fn simulator_real(blob: &[u8], name: &str) -> f64 {
    let (offset, _) = simulator_field(name);
    let at = crate::common::blob::payload_at(blob) + offset;
    f64::from_bits(u64::from_le_bytes(blob[at..at + 8].try_into().unwrap()))
}

fn has_simulator(blob: &[u8]) -> bool {
    blob.len() - crate::common::blob::payload_at(blob) - 8 > tail_at(model())
}

/// The generic corpus and GearPair's own corners: the Lyapunov estimate started late, no
/// backlash with plain RK4 on a fast mesh far from t = 0, the finest grid on a slow mesh.
fn gear_pair_corpus() -> &'static [Valid] {
    static CORPUS: OnceLock<Vec<Valid>> = OnceLock::new();
    CORPUS.get_or_init(|| {
        let m = model();
        let mut corpus = crate::mutations::corpus(m);
        let integers = |f: &crate::common::Fmu, values: &[(u32, i32)]| {
            for &(vr, value) in values {
                let status = unsafe {
                    if vr == 10 {
                        gearpair::ffi::fmi2::fmi2SetBoolean(f.c, &vr, 1, &value)
                    } else {
                        gearpair::ffi::fmi2::fmi2SetInteger(f.c, &vr, 1, &value)
                    }
                };
                assert_eq!(status, 0, "vr {vr}");
            }
        };
        corpus.extend([
            blob_of(m, CS, "initialization mode, other parameters", |f| {
                init(f, -3.0, None);
                set(f, &[(6, 2.0), (7, 1.0), (12, 0.7), (13, -0.2), (3, 0.0)]);
                integers(f, &[(8, 7), (10, 0)]);
            }),
            blob_of(m, CS, "Lyapunov started late", |f| {
                init(f, 0.0, None);
                set(f, &[(9, 5.0), (1, 0.02)]);
                exit(f);
                assert_eq!(f.step(0.0, 7.0), 0);
                set(f, &[(9, 8.0)]);
                assert_eq!(f.step(7.0, 3.3), 0);
            }),
            blob_of(m, CS, "no backlash, plain RK4, fast mesh", |f| {
                init(f, 1e6, None);
                // Fh 1e-9: the excitation Fh·omega² is 1e3. (With 0.3, or 1e-3, one sub-step
                // per period drives x past its declared range within 1/16 of a step.)
                set(f, &[(3, 0.0), (6, 1e6), (5, 1e-9)]);
                integers(f, &[(10, 0), (8, 1)]);
                exit(f);
                assert_eq!(f.step(1e6, 2.5e-5), 0);
            }),
            blob_of(m, CS, "finest grid, slow mesh", |f| {
                init(f, 0.0, None);
                set(f, &[(6, 0.5)]);
                integers(f, &[(8, 100_000)]);
                exit(f);
                assert_eq!(f.step(0.0, 0.01), 0);
            }),
            blob_of(m, CS, "terminated after a step", |f| {
                init(f, 0.0, None);
                exit(f);
                assert_eq!(f.step(0.0, 2.0), 0);
                assert_eq!(fmi2Terminate(f.c), 0);
            }),
        ]);
        corpus
    })
}

/// What the checks need to know about an accepted GearPair blob.
struct Decoded {
    xi: f64,
    omega: f64,
    steps_per_period: f64,
    start_time: f64,
    /// The largest magnitude among the loads, b, phi, the initial condition and the state.
    largest: f64,
}

impl Decoded {
    fn of(blob: &[u8]) -> Decoded {
        let m = model();
        let value = |name| real(m, blob, name);
        let mut magnitudes = vec![
            value("b"),
            value("Fm"),
            value("Fh") * value("omega") * value("omega"),
            value("phi"),
            value("Fext"),
            value("x"),
            value("v"),
        ];
        if has_simulator(blob) {
            magnitudes.extend([
                simulator_real(blob, "simulator.x"),
                simulator_real(blob, "simulator.v"),
            ]);
        }
        Decoded {
            xi: value("xi"),
            omega: value("omega"),
            steps_per_period: value("stepsPerPeriod"),
            start_time: value("startTime"),
            largest: magnitudes.iter().fold(0.0, |m, x| x.abs().max(m)),
        }
    }

    fn sub_step(&self) -> f64 {
        TAU / (self.omega * self.steps_per_period)
    }

    /// Values with which a master could also set up an instance through fmi2SetReal and for
    /// which a step must succeed: RK4 stable (h·|λ| < 2.5 with |λ| ≤ 2·xi + 1.5), loads, backlash
    /// and state far from overflow, and ω·t finite.
    fn moderate(&self) -> bool {
        self.sub_step() * (2.0 * self.xi + 1.5) < 2.5
            && self.largest <= 1e100
            && (self.omega * self.start_time).abs() <= 1e15
            && f64::EPSILON * self.start_time.abs() * 1024.0 <= self.sub_step()
    }
}

/// GearPair knows when an accepted blob must go on; other models do not (None).
pub fn moderate(model: Model, blob: &[u8]) -> Option<bool> {
    (model.identifier() == "GearPair").then(|| Decoded::of(blob).moderate())
}

/// An FMI 2.0 Co-Simulation instance in safe Rust, without the C ABI.
fn direct_instance() -> Fmi2 {
    Fmi2::new(
        Box::new(Instance::<GearPair>::new(
            "attacked".into(),
            Log::new(None, false),
        )),
        Interface::CoSimulation,
        model().guid(),
    )
}

fn deserialize(blob: &[u8]) -> Result<Snapshot<GearPair>, String> {
    snapshot::deserialize::<GearPair>(blob, model().guid())
}

/// The messages with which an instance may still refuse a blob that `deserialize` accepted: an
/// output that would not be finite, a time past the stop time, values for which the RK4 sub-step
/// is unstable, or a state code (the version layer's) that is unknown or does not fit what runs
/// in it.
fn refusal_after_parsing(message: &str) -> bool {
    [
        "the serialized state is unusable",
        "the serialized state has state code",
        "is after its stop time",
        "the serialized state is in ",
        "other interface",
    ]
    .iter()
    .any(|m| message.contains(m))
}

/// Every value finite, parameters and inputs within their limits (the initial conditions too
/// before initialization ends).
fn check_values(instance: &mut Fmi2, what: &str) {
    let initialized = matches!(instance.state(), State::StepComplete | State::Terminated);
    let rows: Vec<_> = model()
        .rows(crate::common::variables::Version::Fmi2)
        .filter(|v| v.start.var_type() == VarType::Real)
        .collect();
    let refs: Vec<u32> = rows.iter().map(|v| v.value_reference).collect();
    for (v, value) in rows.iter().zip(instance.get_reals(&refs).unwrap()) {
        assert!(value.is_finite(), "{what}: {} = {value}", v.name);
        let is_state = v.causality == Causality::Output && v.initial == Some(Initial::Exact);
        if v.causality != Causality::Output || !initialized && is_state {
            assert!(
                v.check_value(value).is_ok(),
                "{what}: {} = {value} beyond its limits",
                v.name
            );
        }
    }
    let ints = instance.get_integers(&[8, 16]).unwrap();
    assert!(
        (1..=100_000).contains(&ints[0]),
        "{what}: stepsPerPeriod = {}",
        ints[0]
    );
    assert!((-1..=1).contains(&ints[1]), "{what}: contact = {}", ints[1]);
    instance.get_booleans(&[10]).unwrap();
}

/// The direct path: a snapshot accepted by `deserialize` goes into an instance through
/// `deserialize_fmu_state` (which may still refuse it), is restored, read and stepped.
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
    assert_eq!(instance.state().code(), snapshot.call_state, "{what}");
    check_values(&mut instance, what);
    let stepped = |instance: &mut Fmi2| {
        let t = instance.last_successful_time().unwrap();
        let mut h = (50.0 * decoded.sub_step()).min(1.0);
        if let Some(stop) =
            (real(model(), blob, "hasStopTime") != 0.0).then(|| real(model(), blob, "stopTime"))
        {
            assert!(
                stop >= decoded.start_time && t <= stop + 1e-9 * stop.abs().max(1.0),
                "{what}: stop time {stop} at t = {t}"
            );
            if stop <= t {
                return;
            }
            // As a master does: not past the stop time.
            h = h.min(stop - t);
        }
        if let Err(e) = instance.do_step(t, h) {
            let message = e.to_string();
            // Any accepted state may drive an output out of its declared range within the step
            // (moderate loads allow Fh·omega² far beyond v's ±1e6): refused and undone. Only an
            // immoderate one may blow up.
            let left_range = message.contains("left its declared range");
            assert!(
                (left_range || !decoded.moderate() && message.contains("became"))
                    && message.contains("undone"),
                "{what}: cannot step: {message}"
            );
            assert_eq!(
                instance.last_successful_time().unwrap().to_bits(),
                t.to_bits(),
                "{what}: a refused step moved the time"
            );
        }
    };
    match State::from_code(snapshot.call_state).unwrap() {
        State::StepComplete => stepped(&mut instance),
        State::Instantiated | State::InitializationMode => {
            if snapshot.call_state == State::Instantiated.code() {
                instance.enter_initialization_mode().unwrap();
            }
            match instance.exit_initialization_mode() {
                Ok(()) => stepped(&mut instance),
                Err(e) => {
                    let message = e.to_string();
                    let documented = crate::EXIT_REFUSALS.iter().any(|r| message.contains(r));
                    assert!(
                        !decoded.moderate() && documented,
                        "{what}: cannot leave initialization: {message}"
                    );
                }
            }
        }
        State::Terminated => {
            assert!(instance.do_step(0.0, 0.5).is_err(), "{what}");
            instance.reset().unwrap();
        }
        other => panic!("{what}: a Co-Simulation instance accepted a state in {other:?}"),
    }
    check_values(&mut instance, &format!("{what}, afterwards"));
}

/// Both paths, for a blob of GearPair's corpus.
fn both_paths(blob: &[u8], what: &str) {
    if let Ok(snapshot) = deserialize(blob) {
        check_snapshot(&snapshot, blob, what);
    }
    let attacked = Attacked {
        model: model(),
        interface: CS,
        bytes: blob,
        valid: false,
    };
    check_through_abi(&attacked, what);
}

#[test]
fn attacked_gear_pair_blobs_through_deserialize() {
    crate::common::property(
        "blob_attack deserialize (GearPair)",
        crate::common::proptest_config(),
        proptest::collection::vec((0..64usize, mutation()), 16),
        |attacks| attacks.len(),
        |attacks| {
            let corpus = gear_pair_corpus();
            for (base, mutation) in &attacks {
                let blob = attack(model(), corpus, *base, mutation);
                if let Ok(snapshot) = deserialize(&blob) {
                    check_snapshot(
                        &snapshot,
                        &blob,
                        &format!("{mutation:?} of {}", corpus[base % corpus.len()].label),
                    );
                }
            }
        },
    );
}

/// The layout of GearPair's simulator state, as `SIMULATOR` lists it, on its corpus.
#[test]
fn the_gear_pair_corpus_is_valid_and_its_simulator_layout_is_as_documented() {
    for valid in gear_pair_corpus() {
        let blob = &valid.bytes;
        let snapshot = deserialize(blob).unwrap_or_else(|e| panic!("{}: {e}", valid.label));
        for (row, v) in model().info.variables.iter().enumerate() {
            assert_eq!(
                real(model(), blob, v.name).to_bits(),
                snapshot.values[row].to_bits(),
                "{}: {}",
                valid.label,
                v.name
            );
        }
        assert_eq!(real(model(), blob, "startTime"), snapshot.start_time);
        if let SavedRuntime::CoSimulation(SimState::Grid(s)) = snapshot.saved {
            let end = simulator_field("simulator.snapped").0 + 8;
            assert_eq!(
                blob.len() - crate::common::blob::payload_at(blob) - 8,
                end,
                "{}",
                valid.label
            );
            assert_eq!(simulator_real(blob, "simulator.x"), s.flow.y[0]);
            assert_eq!(simulator_real(blob, "simulator.offset"), s.offset);
            assert_eq!(
                simulator_real(blob, "simulator.lyapunovLogNorm"),
                s.lyapunov.log_norm
            );
        }
        both_paths(blob, &valid.label);
    }
    assert!(gear_pair_corpus()
        .iter()
        .any(|v| has_simulator(&v.bytes) && simulator_real(&v.bytes, "simulator.offset") != 0.0));
}

// ---- deviations found by the attacks, as plain tests ---------------------------------------------

/// A corpus blob with fields (generic or simulator) replaced, resealed.
fn edited(base: &str, edits: &[(&str, u64)]) -> Vec<u8> {
    let corpus = gear_pair_corpus();
    let base = corpus
        .iter()
        .position(|v| v.label.ends_with(base))
        .expect("a corpus label");
    let mut blob = corpus[base].bytes.clone();
    let payload = crate::common::blob::payload_at(&blob);
    let generic = fields(model());
    for &(name, bits) in edits {
        let (offset, width) = match generic.iter().find(|f| f.0 == name) {
            Some(&(_, offset, width)) => (offset, width),
            None => simulator_field(name),
        };
        let at = payload + offset;
        blob[at..at + width.bytes()].copy_from_slice(&bits.to_le_bytes()[..width.bytes()]);
    }
    crate::common::blob::reseal(&mut blob);
    blob
}

/// cycles·stepsPerPeriod beyond u64: the grid position overflows in fmi2DoStep (a panic, so
/// fmi2Fatal, with overflow checks; a wrapped sub-step count without).
#[test]
fn a_blob_with_a_huge_period_count_is_refused_or_steps() {
    both_paths(
        &edited("off the grid, moving", &[("simulator.cycles", 1 << 63)]),
        "cycles = 2^63",
    );
}

/// A stop time before the start time (which fmi2SetupExperiment refuses) or before the state's
/// time (which fmi2DoStep never reaches).
#[test]
fn a_blob_with_a_stop_time_before_its_time_is_refused() {
    both_paths(
        &edited("whole steps, stop time", &[("stopTime", 1.0f64.to_bits())]),
        "stop time 1 at t = 3T",
    );
}

/// A tangent vector far outside the range the solver keeps it in ([2^-64, 2^64]).
#[test]
fn a_blob_with_an_overflowing_tangent_vector_is_refused_or_steps() {
    both_paths(
        &edited(
            "off the grid, moving",
            &[("simulator.tangentX", f64::MAX.to_bits())],
        ),
        "tangent x = f64::MAX",
    );
}

/// A Lyapunov reference that makes the running exponent overflow.
#[test]
fn a_blob_with_an_inconsistent_lyapunov_reference_gives_a_finite_exponent() {
    let edits = [
        ("simulator.lyapunovTime", 12.3f64.to_bits()),
        ("simulator.lyapunovLogNorm", (-1e307f64).to_bits()),
    ];
    both_paths(
        &edited("off the grid, moving", &edits),
        "Lyapunov reference -1e307 at 12.3",
    );
}

/// A Lyapunov reference time after the state's time (the solver sets it to the time at which the
/// accumulation starts, never later): the exponent reads 0 until then, and the first step past it
/// divides the reference's distance by a tiny elapsed time.
#[test]
fn a_blob_with_a_lyapunov_reference_in_the_future_gives_a_finite_exponent() {
    let edits = [
        ("simulator.lyapunovTime", 0.999f64.to_bits()),
        ("simulator.lyapunovLogNorm", f64::MAX.to_bits()),
    ];
    both_paths(
        &edited("just initialized", &edits),
        "Lyapunov reference f64::MAX at 0.999, t = 0",
    );
}

/// Values each within its limits for which an output is not finite: omega·startTime overflows,
/// so the mesh phase (and with it a and meshForce) is not defined.
#[test]
fn a_blob_with_valid_values_but_a_non_finite_output_is_refused() {
    let blob = edited(
        "initialization mode, other parameters",
        &[
            ("omega", 1e6f64.to_bits()),
            ("startTime", 1e303f64.to_bits()),
        ],
    );
    assert!(deserialize(&blob).is_ok(), "the values are valid");
    let error = direct_instance()
        .deserialize_fmu_state(&blob, 0)
        .unwrap_err();
    assert!(error.to_string().contains("unusable: output"), "{error}");
    let fmu = crate::common::Fmu::of(model(), CS);
    assert_eq!(fmu.deserialize(&blob).0, 3);
    both_paths(&blob, "omega = 1e6, startTime = 1e303");
}

/// stepsPerPeriod is an Integer, stored as f64: a value between whole numbers (here the next f64
/// after 200) with the sub-step index 200 (past the last sub-step of the solver's 200 per period).
#[test]
fn a_blob_with_a_fractional_steps_per_period_is_refused_or_steps() {
    let blob = edited(
        "just initialized",
        &[
            ("stepsPerPeriod", 200f64.to_bits() ^ 1),
            ("simulator.step", 200),
        ],
    );
    both_paths(&blob, "stepsPerPeriod = 200.00000000000003, sub-step 200");
}

/// State codes of no state a Co-Simulation instance can save: the Model Exchange modes (2, 3),
/// Fatal (6) and beyond, and StepComplete without a simulator or Instantiated with one; refused
/// by the instance directly and through the C ABI, naming the state code.
#[test]
fn a_blob_in_a_state_no_instance_saves_is_refused() {
    for base in ["fresh", "whole steps, stop time"] {
        let stepping = base != "fresh";
        for code in [2u64, 3, 6, 7, 255, if stepping { 0 } else { 4 }] {
            let blob = edited(base, &[("state", code)]);
            let what = format!("{base}, state code {code}");
            let error = direct_instance()
                .deserialize_fmu_state(&blob, 0)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("state code") || error.contains("the serialized state is in "),
                "{what}: {error}"
            );
        }
    }
}
