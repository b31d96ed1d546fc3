//! The FMU-state deserializer under attack, for every served model: random byte blobs and
//! mutations of valid blobs (`mutations.rs`) taken from instances in many states.
//!
//! Every blob goes through `fmi2DeSerializeFMUstate`. It must never crash (fmi2Fatal would be a
//! caught panic): it returns fmi2Error with a message, or — for a blob that is valid — a state
//! that `fmi2SetFMUstate` accepts and that gives an instance whose every Real value is finite,
//! every parameter and input within its limits, and that can step (or, in Model Exchange, give
//! its derivatives). An accepted state must step unless its values are ones a master could also
//! set through fmi2SetReal and for which the model refuses to go on (an unstable fixed step,
//! values whose results overflow): then the documented refusals ("unstable", "became
//! non-finite ... undone", ...) with nothing changed are accepted too; a blob that holds what a
//! valid one holds (only its header or state code changed) must step. `snapshot.rs` also
//! attacks GearPair's `gearpair::instance::snapshot::deserialize` directly.
//!
//! Cases: `PROPTEST_CASES` (default 256 per property and model). Long run:
//!
//! ```text
//! PROPTEST_CASES=100000 cargo test --release --test blob_attack
//! ```
//!
//! SAFETY (every `unsafe` block in this test): an exported function called on a live instance,
//! with pointers to live locals of at least the announced lengths.

#[path = "../common/mod.rs"]
mod common;
mod mutations;
mod snapshot;

use common::blob::payload_at;
use common::fmi2::Fmu;
use common::reference::{Interface, CS};
use common::variables::{models_of, Kind, Model, Version};
use gearpair::core::variables::VarType;
use gearpair::ffi::fmi2::*;
use mutations::{attack, contents, corpus, field, mutation, real, Valid};
use std::sync::OnceLock;

/// The corpus of every model served in FMI 2.0 (the corpus is made through its C ABI), built once.
pub fn corpora() -> &'static [Vec<Valid>] {
    static CORPORA: OnceLock<Vec<Vec<Valid>>> = OnceLock::new();
    CORPORA.get_or_init(|| models_of(Version::Fmi2).map(corpus).collect())
}

/// Messages of the refusals a master could also meet with the same values set through
/// fmi2SetReal: at the end of initialization, and at a step. ("resolve the mesh excitation":
/// GearPairTorsional's sub-step against the mesh period at the initial pinion speed, checked
/// when a run starts; an attacked pinion speed of 1e5 rad/s met it, at 2,000 cases.)
const EXIT_REFUSALS: [&str; 4] = [
    "unstable",
    "cannot resolve",
    "would be",
    "resolve the mesh excitation",
];
/// ("coarser than the sub-step": a state at the time where f64 stops resolving the sub-step,
/// which a master stepping there meets as well; an attacked start time of 8.8e6 s with a
/// sub-step of 2e-6 s, at 2,000 cases.)
const STEP_REFUSALS: [&str; 3] = ["became", "undone", "coarser than the sub-step"];

/// What the checks need of an attacked blob.
pub struct Attacked<'a> {
    pub model: Model,
    /// The interface of the instance it is given to (that of the valid blob it came from).
    pub interface: Interface,
    pub bytes: &'a [u8],
    /// It holds what a valid blob holds (values, times, simulator state): it must go on.
    pub valid: bool,
}

impl Attacked<'_> {
    fn state_code(&self) -> u8 {
        field(self.model, self.bytes, "state") as u8
    }

    /// Valid, or (for the models that know, GearPair) values with which a master could go on.
    fn must_go_on(&self) -> bool {
        self.valid || snapshot::moderate(self.model, self.bytes) == Some(true)
    }

    /// The phrase of the model's refusal of the blob's values as a whole (a relation between
    /// them the model requires, `Oracle::inconsistent`): a master setting them through
    /// fmi2SetReal meets it too at the end of initialization.
    fn inconsistent(&self) -> Option<&'static str> {
        let rows: Vec<f64> = self
            .model
            .info
            .variables
            .iter()
            .map(|v| real(self.model, self.bytes, v.name))
            .collect();
        common::known::oracle(self.model).inconsistent(common::known::Values {
            model: self.model,
            rows: &rows,
        })
    }

    /// An acceptable refusal of a state the FMU took back.
    fn check_refusal(&self, message: &str, allowed: &[&str], what: &str) {
        assert!(
            !self.must_go_on() && allowed.iter().any(|a| message.contains(a)),
            "{what}: an accepted state cannot go on: {message}"
        );
    }

    /// A step of a sixteenth of the default communication step (a short run in any state the
    /// blob may hold), not past the stop time.
    fn step_from(&self, t: f64, what: &str) -> Option<f64> {
        let h = self.model.step() / 16.0;
        if field(self.model, self.bytes, "hasStopTime") != 1 {
            return Some(h);
        }
        let (start, stop) = (
            real(self.model, self.bytes, "startTime"),
            real(self.model, self.bytes, "stopTime"),
        );
        // fmi2DoStep may end within its time tolerance past the stop time.
        assert!(
            stop >= start && t <= stop + 1e-9 * stop.abs().max(1.0),
            "{what}: an accepted state has start time {start}, time {t} and stop time {stop}"
        );
        (stop > t).then(|| h.min(stop - t))
    }
}

/// The messages logged since `logged`, joined.
fn messages_since(fmu: &Fmu, logged: usize) -> String {
    let log = fmu.log.lock().unwrap();
    log[logged..]
        .iter()
        .map(|(_, _, m)| m.as_str())
        .collect::<Vec<_>>()
        .join("; ")
}

/// Every value finite; parameters and inputs within their limits, and the initial conditions
/// too while they read as start values (before the end of initialization).
fn check_values(fmu: &Fmu, initialized: bool, what: &str) {
    let model = fmu.model;
    for v in model.rows(Version::Fmi2) {
        let kind = Kind::of(v);
        let value = match v.start.var_type() {
            VarType::Real => fmu.real(v.value_reference),
            VarType::Integer => integer(fmu, v.value_reference, fmi2GetInteger),
            _ => integer(fmu, v.value_reference, fmi2GetBoolean),
        };
        assert!(value.is_finite(), "{what}: {} = {value}", v.name);
        let limited = !kind.calculated() && (kind != Kind::ExactOutput || !initialized);
        if limited {
            assert!(
                v.check_value(value).is_ok(),
                "{what}: {} = {value} beyond its limits",
                v.name
            );
        }
    }
}

fn integer(
    fmu: &Fmu,
    vr: u32,
    get: unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut i32) -> fmi2Status,
) -> f64 {
    let mut value = i32::MIN;
    assert_eq!(unsafe { get(fmu.c, &vr, 1, &mut value) }, 0);
    value as f64
}

/// A step from the instance's time; a refused one changes nothing and says why.
fn step(fmu: &Fmu, blob: &Attacked, what: &str) {
    let t = fmu.time();
    let Some(h) = blob.step_from(t, what) else {
        return;
    };
    let (before, logged) = (fmu.all_values(), fmu.log_len());
    let status = fmu.step(t, h);
    assert!(
        status == 0 || status == 3,
        "{what}: fmi2DoStep returned {status}"
    );
    if status == 3 {
        assert_eq!(
            fmu.all_values(),
            before,
            "{what}: a refused step changed values"
        );
        blob.check_refusal(
            &messages_since(fmu, logged),
            &STEP_REFUSALS,
            &format!("{what} (from t = {t} by {h})"),
        );
    }
}

/// The C path: fmi2DeSerializeFMUstate, and for an accepted blob fmi2SetFMUstate, every value
/// read back, and the run goes on from the state it holds.
pub fn check_through_abi(blob: &Attacked, what: &str) {
    let (model, interface) = (blob.model, blob.interface);
    let fmu = Fmu::of(model, interface);
    let logged = fmu.log_len();
    let (status, state) = fmu.deserialize(blob.bytes);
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
    assert_eq!(fmi2SetFMUstate(fmu.c, state), 0, "{what}");
    let code = blob.state_code();
    check_values(&fmu, code >= 2, what);
    let initialized = match code {
        0 | 1 => {
            if code == 0 {
                assert_eq!(fmi2EnterInitializationMode(fmu.c), 0, "{what}");
            }
            let logged = fmu.log_len();
            let exited = fmi2ExitInitializationMode(fmu.c) == 0;
            match (exited, interface) {
                (false, _) => {
                    let message = messages_since(&fmu, logged);
                    match blob.inconsistent() {
                        Some(phrase) => assert!(message.contains(phrase), "{what}: {message}"),
                        None => blob.check_refusal(&message, &EXIT_REFUSALS, what),
                    }
                }
                (true, Interface::Me) => assert_eq!(fmu.new_discrete_states().0, 0, "{what}"),
                (true, _) => step(&fmu, blob, what),
            }
            exited
        }
        2 | 3 => {
            // Model Exchange: the derivatives at the state.
            let mut dx = vec![f64::NAN; model.nx()];
            let status = unsafe { fmi2GetDerivatives(fmu.c, dx.as_mut_ptr(), dx.len()) };
            assert_eq!(status, 0, "{what}: {}", fmu.last_error_any());
            if blob.must_go_on() {
                assert!(
                    dx.iter().all(|d| d.is_finite()),
                    "{what}: derivatives {dx:?}"
                );
            }
            true
        }
        4 => {
            step(&fmu, blob, what);
            true
        }
        code => {
            // Terminated: no step (Co-Simulation), no time to move to (Model Exchange).
            let status = match interface {
                Interface::Me => fmi2SetTime(fmu.c, model.step()),
                _ => fmu.step(fmu.time(), model.step()),
            };
            assert_eq!(status, 3, "{what}: stepping in state code {code}");
            assert_eq!(fmi2Reset(fmu.c), 0, "{what}");
            false
        }
    };
    check_values(&fmu, initialized, &format!("{what}, afterwards"));
}

/// Does the attacked blob hold what its base holds (but perhaps another state code)?
pub fn holds_what(base: &[u8], attacked: &[u8]) -> bool {
    attacked.len() == base.len()
        && payload_at(attacked) == payload_at(base)
        && contents(attacked) == contents(base)
}

/// `PROPTEST_CASES` attacks on the blobs of each model.
#[test]
fn attacked_blobs_through_the_c_abi() {
    for (model, corpus) in models_of(Version::Fmi2).zip(corpora()) {
        common::property(
            &format!("blob_attack C ABI ({model:?})"),
            common::proptest_config(),
            (0..64usize, mutation()),
            |_| 1,
            |(base, mutation)| {
                let bytes = attack(model, corpus, base, &mutation);
                let base = &corpus[base % corpus.len()];
                let valid = holds_what(&base.bytes, &bytes);
                let blob = Attacked {
                    model,
                    interface: base.interface,
                    bytes: &bytes,
                    valid,
                };
                check_through_abi(&blob, &format!("{mutation:?} of {}", base.label));
            },
        );
    }
}

/// The corpus covers every state a master can save, with and without a simulator; each blob
/// holds the table's values where the layout says, and goes through the checks.
#[test]
fn the_corpus_is_valid_and_the_layout_is_as_documented() {
    for (model, corpus) in models_of(Version::Fmi2).zip(corpora()) {
        let fields = mutations::fields(model);
        assert_eq!(fields.len(), model.info.variables.len() + 6);
        for valid in corpus {
            let (blob, what) = (&valid.bytes, &valid.label);
            assert_eq!(&blob[..8], b"GEARPAIR", "{what}");
            let token = &blob[common::blob::TOKEN_AT..payload_at(blob) - 4];
            assert_eq!(token, model.guid().as_bytes(), "{what}");
            assert_eq!(
                field(model, blob, "count") as usize,
                model.info.variables.len(),
                "{what}"
            );
            let fmu = Fmu::of(model, CS);
            for v in model.rows(Version::Fmi2) {
                let stored = real(model, blob, v.name);
                if !v.is_stored() {
                    assert_eq!(stored.to_bits(), 0, "{what}: calculated {}", v.name);
                } else if field(model, blob, "state") < 2 && v.start.var_type() == VarType::Real {
                    // Before initialization every stored value reads as it is stored.
                    let (status, state) = fmu.deserialize(blob);
                    assert_eq!(status, 0, "{what}");
                    assert_eq!(fmi2SetFMUstate(fmu.c, state), 0);
                    assert_eq!(
                        fmu.real(v.value_reference).to_bits(),
                        stored.to_bits(),
                        "{what}: {}",
                        v.name
                    );
                }
            }
            let interface = valid.interface;
            check_through_abi(
                &Attacked {
                    model,
                    interface,
                    bytes: blob,
                    valid: true,
                },
                what,
            );
        }
        let codes: Vec<u64> = corpus
            .iter()
            .map(|v| field(model, &v.bytes, "state"))
            .collect();
        for code in [0, 1, 3, 4, 5] {
            assert!(
                codes.contains(&code),
                "{model:?}: state code {code} in {codes:?}"
            );
        }
        let tails: Vec<bool> = corpus
            .iter()
            .map(|v| v.bytes.len() - payload_at(&v.bytes) - 8 > mutations::tail_at(model))
            .collect();
        assert!(
            tails.contains(&true) && tails.contains(&false),
            "{model:?}: with and without a simulator"
        );
    }
}

/// State codes of no state a Co-Simulation instance can save: the Model Exchange modes (2, 3),
/// Fatal (6) and beyond, and StepComplete without a simulator or Instantiated with one: refused,
/// naming the state code.
#[test]
fn a_blob_in_a_state_no_instance_saves_is_refused() {
    for (model, corpus) in models_of(Version::Fmi2).zip(corpora()) {
        for (base, stepping) in [(&corpus[0], false), (&corpus[4], true)] {
            for code in [2u8, 3, 6, 7, 255, if stepping { 0 } else { 4 }] {
                let blob = common::blob::with_state_code(base.bytes.clone(), code);
                let what = format!("{}, state code {code}", base.label);
                let fmu = Fmu::of(model, CS);
                assert_eq!(fmu.deserialize(&blob).0, 3, "{what}");
                let message = fmu.last_error();
                assert!(
                    message.contains("state code")
                        || message.contains("the serialized state is in "),
                    "{what}: {message}"
                );
            }
        }
    }
}
