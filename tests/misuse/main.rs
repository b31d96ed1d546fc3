//! The misuse matrices of FMI 2.0 (`fmi2.rs`) and FMI 3.0 (`fmi3.rs`): every call an importer
//! might make wrongly, on an instance of every served model, in each interface (FMI 3.0: each
//! combination of eventModeUsed and earlyReturnAllowed the model allows) and each state it can
//! be in. Each case must
//!
//! * return fmiXError (never fmiXFatal),
//! * log an fmiXError message that starts with "<functionName>: " and names the problem,
//! * leave every value that can be read bit for bit as it was (every variable of every type,
//!   arrays with all their elements, and in Model Exchange the continuous states, event
//!   indicators, derivatives and nominals where they may be read),
//! * leave the instance usable: a legal call afterwards succeeds.
//!
//! The cases come from three places: the reference state table (`common::reference`: every
//! function in every state and interface where the standard forbids it), the variables table of
//! every model (every set the state forbids, every bad value, every wrong type), and hand-written
//! argument cases (NULL pointers, counts, steps, times, FMU states) expanded over every model they
//! apply to. The state table is also checked the other way: every function with legal arguments
//! succeeds wherever it is allowed.
//!
//! SAFETY (every `unsafe` block in this test): an exported function called on a live instance
//! (or a deliberately NULL, freed or foreign handle, which the FMU checks against its registry),
//! with pointers that are NULL or point to live locals of at least the announced lengths, and
//! NUL-terminated strings.

#[path = "../common/mod.rs"]
mod common;
mod fmi2;
mod fmi3;

use common::reference::{instances, me_state_settable, refusal, set_refusal, settable, Interface};
use common::reference::{interfaces, State};
use common::variables::{bad_values, legal, wrong_type, Kind, Model, Version};
use gearpair::core::variables::VarType;
use std::collections::HashMap;
use std::ffi::c_void;
use std::rc::Rc;

const ERROR: i32 = 3;
const FATAL: i32 = 4;

/// An instance the matrix can prepare, read, use and set values of.
pub trait Instance: Sized {
    const VERSION: Version;
    fn prepared(model: Model, interface: Interface, state: State) -> Self;
    fn model(&self) -> Model;
    fn handle(&self) -> *mut c_void;
    fn observe(&self, state: State) -> Vec<u64>;
    fn still_usable(&self, state: State) -> Result<(), String>;
    fn messages(&self) -> Vec<(i32, String, String)>;
    /// fmiXSet<ty> of one value: the function's name and status.
    fn set(&self, vr: u32, ty: VarType, value: f64) -> (&'static str, i32);
    /// fmiXGet<ty> of one value: the function's name and status.
    fn get(&self, vr: u32, ty: VarType) -> (&'static str, i32);
}

/// A function with legal arguments (on the instance handle given, normally the instance's).
pub struct Entry<F> {
    pub name: &'static str,
    pub call: fn(*mut c_void, &F) -> i32,
}

/// A refused call, on a fresh instance prepared in `state`.
pub struct Case<F> {
    pub model: Model,
    pub interface: Interface,
    pub state: State,
    pub function: String,
    /// The logged message must contain one of these.
    pub phrases: Vec<String>,
    /// Legal calls after the preparation, before the values are read.
    pub setup: Option<fn(&F)>,
    pub call: Rc<dyn Fn(&F) -> i32>,
    /// Legal calls after the refusal that undo the setup, before the instance is used again.
    pub repair: Option<fn(&F)>,
}

impl<F> Case<F> {
    fn at(
        (model, interface, state): (Model, Interface, State),
        function: &str,
        phrase: String,
        call: impl Fn(&F) -> i32 + 'static,
    ) -> Case<F> {
        Case {
            model,
            interface,
            state,
            function: function.into(),
            phrases: vec![phrase],
            setup: None,
            call: Rc::new(call),
            repair: None,
        }
    }
}

/// The instances of the state matrix, whose entries call every function with a scalar input
/// and calculated output: of the models that have them (`any`).
fn matrix_instances(version: Version) -> Vec<(Model, Interface, State)> {
    instances(version)
        .into_iter()
        .filter(|&(model, _, _)| any(model))
        .collect()
}

/// The state matrix: every function where the reference forbids it.
pub fn state_cases<F: Instance + 'static>(entries: &[Entry<F>]) -> Vec<Case<F>> {
    let mut cases = Vec::new();
    for entry in entries {
        let call = entry.call;
        for (model, interface, state) in matrix_instances(F::VERSION) {
            if let Some(phrases) = refusal(entry.name, F::VERSION, model, interface, state) {
                cases.push(Case {
                    phrases,
                    ..Case::at(
                        (model, interface, state),
                        entry.name,
                        String::new(),
                        move |f: &F| call(f.handle(), f),
                    )
                });
            }
        }
    }
    cases
}

/// The table the other way round: every function with legal arguments succeeds, and logs no
/// error, in every state where the reference allows it. Returns the failures and the count.
pub fn allowed_calls<F: Instance>(entries: &[Entry<F>]) -> (Vec<String>, usize) {
    let (mut failures, mut count) = (Vec::new(), 0);
    for entry in entries {
        for (model, interface, state) in matrix_instances(F::VERSION) {
            if refusal(entry.name, F::VERSION, model, interface, state).is_some() {
                continue;
            }
            count += 1;
            let f = F::prepared(model, interface, state);
            let status = (entry.call)(f.handle(), &f);
            let errors: Vec<_> = f.messages().into_iter().filter(|m| m.0 >= ERROR).collect();
            if status != 0 || !errors.is_empty() {
                failures.push(format!(
                    "{} on {model:?} {interface:?} in {state:?}: status {status}, {errors:?}",
                    entry.name
                ));
            }
        }
    }
    (failures, count)
}

/// The interfaces whose settability differs: Model Exchange, and Co-Simulation with and without
/// Event Mode (earlyReturnAllowed changes nothing here).
fn settability_interfaces(version: Version, model: Model) -> Vec<Interface> {
    interfaces(version, model)
        .into_iter()
        .filter(|i| !i.early_return())
        .collect()
}

/// From every variables table: each variable set in each state where it may not be, each bad
/// value where it may be, and (once per variable) a get and a set of the wrong type.
pub fn value_cases<F: Instance + 'static>() -> Vec<Case<F>> {
    let version = F::VERSION;
    let setter = |ty| fmi_name(version, "Set", ty);
    let mut cases = Vec::new();
    for model in common::variables::models() {
        for interface in settability_interfaces(version, model) {
            // Co-Simulation with Event Mode adds Event Mode only; the rest is as without it.
            let states = common::reference::STATES.into_iter().filter(|&s| {
                s.reachable(version, model, interface)
                    && (interface.is_me() || !interface.event_mode() || s == State::Event)
            });
            for state in states {
                let here = (model, interface, state);
                for v in model.rows(version).filter(|v| v.dimensions.is_empty()) {
                    let (vr, ty) = (v.value_reference, v.start.var_type());
                    // The wrong types, once per variable (Model Exchange): gets in
                    // Continuous-Time Mode, sets in Instantiated.
                    let running = matches!(state, State::Continuous | State::Step);
                    for other in wrong_types(version, ty)
                        .into_iter()
                        .filter(|_| interface.is_me())
                    {
                        if running {
                            let name = fmi_name(version, "Get", other);
                            cases.push(Case::at(
                                here,
                                &name,
                                wrong_type(v, other),
                                move |f: &F| f.get(vr, other).1,
                            ));
                        }
                        if state == State::Instantiated {
                            let name = setter(other);
                            cases.push(Case::at(
                                here,
                                &name,
                                wrong_type(v, other),
                                move |f: &F| f.set(vr, other, 1.0).1,
                            ));
                        }
                    }
                    let name = setter(ty);
                    // (In Configuration Mode fmi3SetFloat64 is allowed for structural parameters.)
                    let set_allowed = common::reference::rule_of(version, &name)
                        .states
                        .contains(&state);
                    if !set_allowed || me_state_settable(version, model, vr, state, interface) {
                        continue;
                    }
                    if !settable(v, state) {
                        let value = legal(v);
                        let phrase = set_refusal(v, state, version);
                        cases.push(Case::at(here, &name, phrase, move |f: &F| {
                            f.set(vr, ty, value).1
                        }));
                        continue;
                    }
                    for (value, phrase) in bad_values(v, version) {
                        cases.push(Case::at(here, &name, phrase, move |f: &F| {
                            f.set(vr, ty, value).1
                        }));
                    }
                }
            }
        }
    }
    cases
}

/// The types of a version a variable of type `ty` is not.
fn wrong_types(version: Version, ty: VarType) -> Vec<VarType> {
    let mut all = vec![VarType::Real, VarType::Integer, VarType::Boolean];
    if version == Version::Fmi3 {
        all.push(VarType::UInt64);
    }
    all.retain(|&t| t != ty);
    all
}

/// "fmi2SetReal", "fmi3GetInt32", ...: the function of a version for a type.
pub fn fmi_name(version: Version, verb: &str, ty: VarType) -> String {
    let ty = match (version, ty) {
        (Version::Fmi2, VarType::Real) => "Real",
        (Version::Fmi2, VarType::Integer) => "Integer",
        (Version::Fmi3, VarType::Real) => "Float64",
        (Version::Fmi3, VarType::Integer) => "Int32",
        (_, VarType::Boolean) => "Boolean",
        (_, VarType::UInt64) => "UInt64",
    };
    format!("{}{verb}{ty}", version.prefix())
}

/// Which interfaces a hand-written case is for.
#[derive(Clone, Copy, Debug)]
pub enum Kinds {
    Any,
    Me,
    Cs,
}

/// A hand-written case, for every model it applies to, in every interface of `kinds` and every
/// state of `states` the instance can be in.
pub struct Spec<F> {
    pub applies: fn(Model) -> bool,
    pub kinds: Kinds,
    pub states: &'static [State],
    pub function: &'static str,
    /// With the placeholders of `phrase`.
    pub message: &'static str,
    pub call: fn(&F) -> i32,
    pub setup: Option<fn(&F)>,
    pub repair: Option<fn(&F)>,
}

impl<F> Spec<F> {
    /// Legal calls before the wrong one, and the legal calls that undo them afterwards.
    pub fn around(mut self, setup: fn(&F), repair: fn(&F)) -> Spec<F> {
        self.setup = Some(setup);
        self.repair = Some(repair);
        self
    }
}

/// Set values by variable name (legal calls: each must succeed).
pub fn set_named<F: Instance>(f: &F, settings: &[(&str, f64)]) {
    for &(name, value) in settings {
        let v = f.model().var_named(name);
        let (function, status) = f.set(v.value_reference, v.start.var_type(), value);
        assert_eq!(
            status,
            0,
            "{function} {name} = {value}: {:?}",
            f.messages().last()
        );
    }
}

/// Values for which the model's fixed step is unstable (`common::known`), and back.
pub fn make_unstable<F: Instance>(f: &F) {
    set_named(f, common::known::known(f.model()).unstable_at_exit);
}

pub fn make_stable<F: Instance>(f: &F) {
    set_named(f, common::known::known(f.model()).stable_again);
}

/// Every model the matrix's cases can be written for: with a scalar Real input and a scalar
/// calculated output, which they set and read. Not GearPairEnsemble (FMI 3.0 Co-Simulation
/// only), whose variables are arrays over its lanes: its calls are in the tests that take
/// arrays (fmi3.rs: arrays, instantiation, handles, steps) and tests/gear_pair.rs.
pub fn any(model: Model) -> bool {
    let scalar = |kind: Kind| {
        model
            .of_kind(Version::Fmi3, kind)
            .iter()
            .any(|v| v.start.var_type() == VarType::Real)
    };
    scalar(Kind::Input) && scalar(Kind::CalculatedOutput)
}

/// The models with continuous states.
pub fn stateful(model: Model) -> bool {
    model.nx() > 0
}

/// The models with event indicators.
pub fn with_indicators(model: Model) -> bool {
    model.ni() > 0
}

/// A placeholder of a message, for `model`.
pub fn phrase(text: &str, model: Model) -> String {
    let (nx, ni) = (model.nx(), model.ni());
    let mut text = text
        .replace("{nx+1}", &(nx + 1).to_string())
        .replace("{nx-1}", &nx.saturating_sub(1).to_string())
        .replace("{nx}", &nx.to_string())
        .replace("{ni+1}", &(ni + 1).to_string())
        .replace("{ni-1}", &ni.saturating_sub(1).to_string())
        .replace("{ni}", &ni.to_string())
        .replace("{unknown}", &unknown(model).to_string())
        .replace("{stop}", &model.stop().to_string())
        .replace("{step}", &model.step().to_string())
        .replace("{unstable}", common::known::known(model).unstable);
    // (A model without scalar inputs, an ensemble, has cases without these.)
    if text.contains("{input}") {
        text = text.replace("{input}", model.input().name);
    }
    if text.contains("{calculated}") {
        text = text.replace("{calculated}", model.calculated().name);
    }
    text.replace("{tunable}", model.tunable().map_or("{tunable}", |v| v.name))
}

/// For the cases about a tunable parameter: only on models with one.
pub fn has_tunable(model: Model) -> bool {
    model.tunable().is_some()
}

pub fn tunable(model: Model) -> &'static gearpair::core::variables::Variable {
    model
        .tunable()
        .expect("a case of a model with a tunable parameter")
}

/// A value reference no variable of `model` has.
pub fn unknown(model: Model) -> u32 {
    1 + model
        .rows(Version::Fmi3)
        .map(|v| v.value_reference)
        .max()
        .unwrap()
}

pub fn expand<F: 'static>(version: Version, specs: Vec<Spec<F>>) -> Vec<Case<F>> {
    let mut cases = Vec::new();
    for spec in specs {
        let before = cases.len();
        for (model, interface, state) in instances(version) {
            let kind = match spec.kinds {
                Kinds::Any => true,
                Kinds::Me => interface.is_me(),
                Kinds::Cs => !interface.is_me(),
            };
            if !(spec.applies)(model) || !kind || !spec.states.contains(&state) {
                continue;
            }
            let call = spec.call;
            cases.push(Case {
                setup: spec.setup,
                repair: spec.repair,
                ..Case::at(
                    (model, interface, state),
                    spec.function,
                    phrase(spec.message, model),
                    call,
                )
            });
        }
        assert!(
            cases.len() > before,
            "the case {} \"{}\" applies to no instance",
            spec.function,
            spec.message
        );
    }
    cases
}

/// What a freshly prepared instance reads, by model, interface and state: preparing is
/// deterministic, so one observation serves every case without a setup of its own.
type Fresh = HashMap<(&'static str, Interface, State), Vec<u64>>;

/// Run one case: a refusal with fmiXError, the message, nothing changed, still usable.
fn run_case<F: Instance>(case: &Case<F>, fresh: &mut Fresh) -> Result<(), String> {
    let f = F::prepared(case.model, case.interface, case.state);
    let before = match case.setup {
        Some(setup) => {
            setup(&f);
            f.observe(case.state)
        }
        None => fresh
            .entry((case.model.identifier(), case.interface, case.state))
            .or_insert_with(|| f.observe(case.state))
            .clone(),
    };
    let logged_before = f.messages().len();
    let status = (case.call)(&f);
    let new = f.messages()[logged_before..].to_vec();
    let prefix = format!("{}: ", case.function);
    let named = new
        .iter()
        .any(|(s, _, m)| *s == ERROR && m.starts_with(&prefix) && m.len() > prefix.len());
    let explained = new
        .iter()
        .any(|(_, _, m)| m.starts_with(&prefix) && case.phrases.iter().any(|p| common::says(m, p)));
    let problem = if status != ERROR {
        Some(format!("status {status}"))
    } else if new.iter().any(|(s, _, _)| *s == FATAL) {
        Some("Fatal logged".into())
    } else if !named {
        Some("no Error message starting with the function's name".into())
    } else if !explained {
        Some(format!("the message does not say {:?}", case.phrases))
    } else if f.observe(case.state) != before {
        Some("VALUES CHANGED".into())
    } else {
        if let Some(repair) = case.repair {
            repair(&f);
        }
        f.still_usable(case.state).err()
    };
    problem.map_or(Ok(()), |problem| {
        Err(format!(
            "{} on {:?} {:?} in {:?}: {problem}; logged {:?}",
            case.function,
            case.model,
            case.interface,
            case.state,
            new.iter().map(|(_, _, m)| m).collect::<Vec<_>>()
        ))
    })
}

/// Run every case; fail with all the failures.
pub fn run_all<F: Instance>(name: &str, cases: &[Case<F>]) {
    let mut fresh = Fresh::new();
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|c| run_case(c, &mut fresh).err())
        .collect();
    common::report(name, "misuse cases refused", cases.len());
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// Every model, interface and state, and every function of the table but `exempt`, has a case.
pub fn assert_complete<F: Instance>(cases: &[Case<F>], entries: &[Entry<F>], exempt: &[&str]) {
    for (model, interface, state) in instances(F::VERSION) {
        assert!(
            cases
                .iter()
                .any(|c| (c.model, c.interface, c.state) == (model, interface, state)),
            "no case for {model:?} {interface:?} {state:?}"
        );
    }
    for entry in entries.iter().filter(|e| !exempt.contains(&e.name)) {
        assert!(
            cases.iter().any(|c| c.function == entry.name),
            "{} is never refused",
            entry.name
        );
    }
}
