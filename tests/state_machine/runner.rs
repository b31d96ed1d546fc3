//! Running a sequence: every call is made through the exported C functions and checked against
//! the reference (`model.rs`, `common::reference`, the model's `Oracle`): its status (never
//! Fatal), what it logged (an error naming the function, none on OK), that a refused call changed
//! nothing that can be read, that a restored FMU state reads exactly as when it was taken, that
//! a step repeated from the same state gives the same values, and that what is read agrees with
//! the reference. Model Exchange calls are in `exchange.rs`, Co-Simulation calls in `cosim.rs`.

use crate::common::blob::{damaged, Damage};
use crate::common::fmi2::Fmu;
use crate::common::known::{typical_range, Observation};
use crate::common::reference::{rule_of, settable, Interface, State, CS};
use crate::common::variables::{Kind, Model, Version};
use crate::instance::{Handle as Raw, Instance};
use crate::model::Reference;
use crate::ops::{Handle, Op, Pick, Value, SLOTS};
use gearpair::core::variables::{VarType, Variable};
use std::collections::HashMap;
use std::ptr::null_mut;

pub const OK: i32 = 0;
pub const ERROR: i32 = 3;

/// The reference's answer to one call.
#[derive(Clone, Debug, PartialEq)]
pub enum Expect {
    Ok,
    /// Refused, with a message containing one of these (any message if none).
    Error(Vec<String>),
    /// OK, or refused for one of these documented reasons (within rounding of a limit, or with
    /// values for which the model may refuse to go on).
    OkOr(Vec<String>),
}

pub fn error(phrase: &str) -> Expect {
    Expect::Error(vec![phrase.to_string()])
}

pub fn ok_or(reasons: &[&str]) -> Expect {
    Expect::OkOr(reasons.iter().map(|r| r.to_string()).collect())
}

pub fn ok_if(condition: bool) -> Expect {
    if condition {
        Expect::Ok
    } else {
        Expect::Error(vec![])
    }
}

/// Refused naming the fault if exactly one of these is present, refused if several (which one
/// is reported first is the FMU's choice), OK if none.
pub fn one_fault(faults: &[(bool, String)]) -> Expect {
    let present: Vec<&String> = faults
        .iter()
        .filter(|(fault, _)| *fault)
        .map(|(_, p)| p)
        .collect();
    match present.as_slice() {
        [] => Expect::Ok,
        [phrase] => error(phrase),
        _ => Expect::Error(vec![]),
    }
}

/// Three-valued: Some(a <= b) when the margin is clear, None within rounding.
pub fn clearly_at_most(a: f64, b: f64) -> Option<bool> {
    if a <= 0.5 * b {
        Some(true)
    } else if a > 2.0 * b {
        Some(false)
    } else {
        None
    }
}

/// Three-valued and: any Some(false) → Some(false); all Some(true) → Some(true); else None.
pub fn all_of(checks: &[Option<bool>]) -> Option<bool> {
    if checks.contains(&Some(false)) {
        Some(false)
    } else if checks.iter().all(|c| *c == Some(true)) {
        Some(true)
    } else {
        None
    }
}

/// What an FMU state holds for the reference, with what was read when it was taken.
#[derive(Clone)]
pub struct Saved {
    pub reference: Reference,
    pub observed: Observation,
    /// FMI 3.0 Co-Simulation: the FMI 2.0 mirror's state of the same time, while in sync.
    pub mirror: Option<usize>,
}

/// A serialized state, and what it restores; or the phrase of its refusal (another interface,
/// Event Mode for an instance without event mode).
#[derive(Clone)]
pub struct Blob {
    pub bytes: Vec<u8>,
    pub saved: Result<Saved, &'static str>,
}

pub enum Outcome {
    /// Refused: nothing may have changed.
    Refused,
    /// OK, and nothing that can be read changed.
    Unchanged,
    /// OK: it reads as this.
    Restored(Box<Observation>),
    /// OK, and values may have changed (checked against the reference afterwards).
    Changed,
    /// OK: a Co-Simulation step from this (lineage, communication point, step size).
    Stepped((u64, u64, u64)),
}

pub struct Runner {
    pub fmu: Instance,
    pub reference: Reference,
    /// FMI 3.0 Co-Simulation: the FMI 2.0 instance driven with the same calls.
    pub mirror: Option<Fmu>,
    /// The master's FMU state variables, the live states by handle, the freed ones.
    pub slots: [Raw; SLOTS],
    pub live: HashMap<usize, Saved>,
    pub stale: Vec<Raw>,
    pub blobs: Vec<Blob>,
    /// Other instances, for a foreign FMU state and blobs.
    pub _others: Vec<Instance>,
    pub foreign: Raw,
    pub fresh: Observation,
    /// Results of accepted Co-Simulation steps by (lineage, point, size): a repeated step from
    /// a restored state must give the same values bit for bit, and the same lineage.
    pub steps: HashMap<(u64, u64, u64), (Vec<u64>, u64)>,
    pub next_lineage: u64,
    /// The call being checked, for messages.
    pub context: String,
}

impl Runner {
    /// An instance of `model` for `interface`, with a foreign FMU state and blobs of other
    /// instances: a running state of another instance (foreign), a state of the other interface
    /// (refused), and without event mode one in Event Mode (refused).
    pub fn new(version: Version, model: Model, interface: Interface) -> Runner {
        let fmu = Instance::new(version, model, interface);
        let fresh = fmu.observe(State::Instantiated, interface);
        // (Not for a model served in FMI 3.0 only, an ensemble.)
        let mirror =
            (version == Version::Fmi3 && !interface.is_me() && model.served_in(Version::Fmi2))
                .then(|| Fmu::of(model, CS));
        let other_interface = if interface.is_me() { CS } else { Interface::Me };
        let other = running(version, model, interface);
        let wrong = running(version, model, other_interface);
        let mut foreign = null_mut();
        assert_eq!(other.get_state(&mut foreign).1, OK);
        let mut blobs = vec![Blob {
            bytes: wrong.serialized(),
            saved: Err("of the other interface"),
        }];
        let mut others = vec![other, wrong];
        if let (
            Version::Fmi3,
            Interface::Cs {
                event_mode: false,
                early_return,
            },
        ) = (version, interface)
        {
            if model.has_event_mode() {
                let events = running(
                    version,
                    model,
                    Interface::Cs {
                        event_mode: true,
                        early_return,
                    },
                );
                assert_eq!(events.simple("EnterEventMode").1, OK);
                blobs.push(Blob {
                    bytes: events.serialized(),
                    saved: Err("instantiated with eventModeUsed = false"),
                });
                others.push(events);
            }
        }
        Runner {
            fmu,
            reference: Reference::fresh(version, model, interface),
            mirror,
            slots: [null_mut(); SLOTS],
            live: HashMap::new(),
            stale: Vec::new(),
            blobs,
            _others: others,
            foreign,
            fresh,
            steps: HashMap::new(),
            next_lineage: 1,
            context: String::new(),
        }
    }

    pub fn version(&self) -> Version {
        self.reference.version
    }

    pub fn model(&self) -> Model {
        self.reference.model
    }

    pub fn interface(&self) -> Interface {
        self.reference.interface
    }

    pub fn state(&self) -> State {
        self.reference.state
    }

    /// Make one C call and check its status and what it logged.
    pub fn call(&self, expect: Expect, f: impl FnOnce() -> (String, i32)) -> i32 {
        let logged = self.fmu.messages().len();
        let (function, status) = f();
        let new: Vec<_> = self.fmu.messages()[logged..].to_vec();
        let context = &self.context;
        assert_ne!(
            status, 4,
            "{context}: {function} returned Fatal (a panic in the FMU): {new:?}"
        );
        match (&expect, status) {
            (Expect::Ok | Expect::OkOr(_), OK) | (Expect::Error(_) | Expect::OkOr(_), ERROR) => {}
            _ => panic!("{context}: {function} returned {status}, the reference expects {expect:?}; logged {new:?}"),
        }
        let prefix = format!("{function}: ");
        if status == ERROR {
            assert!(
                new.iter().any(|(s, _, m)| *s == ERROR
                    && m.starts_with(&prefix)
                    && m.len() > prefix.len()),
                "{context}: {function} returned Error without logging it: {new:?}"
            );
            if let Expect::Error(reasons) | Expect::OkOr(reasons) = &expect {
                assert!(
                    reasons.is_empty() || new.iter().any(|(_, _, m)| reasons.iter().any(|r| m.contains(r.as_str()))),
                    "{context}: {function} was refused for another reason than {reasons:?}: {new:?}"
                );
            }
        } else {
            assert!(
                new.iter().all(|(s, _, _)| *s < ERROR),
                "{context}: {function} returned OK but logged an error: {new:?}"
            );
        }
        status
    }

    pub fn refuse_or(&self, status: i32, ok: Outcome) -> Outcome {
        if status == OK {
            ok
        } else {
            Outcome::Refused
        }
    }

    pub fn observe(&self) -> Observation {
        self.fmu.observe(self.state(), self.interface())
    }

    pub fn run(&mut self, ops: &[Op]) {
        // What was read after a call is what the next one starts from.
        let mut before = self.observe();
        for (i, op) in ops.iter().enumerate() {
            self.context = format!(
                "{:?} {:?} call {i} {op:?} in {}",
                self.model(),
                self.interface(),
                self.state().name(self.version())
            );
            let outcome = self.apply(op);
            let after = self.observe();
            let context = &self.context;
            match outcome {
                Outcome::Refused | Outcome::Unchanged => {
                    assert!(after.same(&before), "{context}: a refused or read-only call changed what can be read:\n{before:?}\n{after:?}")
                }
                Outcome::Restored(expected) => {
                    assert!(
                        after.same(&expected),
                        "{context}: the restored state reads otherwise:\n{expected:?}\n{after:?}"
                    )
                }
                Outcome::Changed => {
                    self.reference.lineage = self.next_lineage;
                    self.next_lineage += 1;
                }
                // (The records of the last step aside: a step too short to integrate leaves them
                // as a restore left them.)
                Outcome::Stepped(key) => match self.steps.get(&key) {
                    Some((values, lineage)) => {
                        let bits = self.reference.oracle.restored(&after).bits();
                        assert_eq!(
                            &bits, values,
                            "{context}: the same step from the same state gave other values"
                        );
                        self.reference.lineage = *lineage;
                    }
                    None => {
                        self.reference.lineage = self.next_lineage;
                        self.next_lineage += 1;
                        self.steps.insert(
                            key,
                            (
                                self.reference.oracle.restored(&after).bits(),
                                self.reference.lineage,
                            ),
                        );
                    }
                },
            }
            self.check(&before, &after);
            before = after;
        }
    }

    // ---- checking what was read ---------------------------------------------------------------

    /// What was read agrees with the reference.
    fn check(&mut self, before: &Observation, o: &Observation) {
        let context = self.context.clone();
        let r = &self.reference;
        let (model, version, running) = (r.model, r.version, r.state.running());
        // Parameters and inputs read as set; the initial conditions too before the run (in
        // Model Exchange they are the states afterwards: see `check_exchange`).
        for (row, v) in model.info.variables.iter().enumerate() {
            let served = version == Version::Fmi3 || !v.fmi3_only;
            if served
                && v.is_stored()
                && v.dimensions.is_empty()
                && !(running && Kind::of(v) == Kind::ExactOutput)
            {
                assert_eq!(
                    o.rows[row].to_bits(),
                    r.values[row].to_bits(),
                    "{context}: {} reads {}, the reference has {}",
                    v.name,
                    o.rows[row],
                    r.values[row]
                );
            }
        }
        if version == Version::Fmi3 {
            let time = if running { r.time } else { r.start_time };
            assert_eq!(o.time.to_bits(), time.to_bits(), "{context}: time");
        } else if !o.time.is_nan() {
            assert!(
                (o.time - r.time).abs() <= 1e-9 * r.time.abs().max(1.0),
                "{context}: the FMU is at t = {}, the master at {}",
                o.time,
                r.time
            );
        }
        if r.predictable() {
            for (v, value) in model.info.variables.iter().zip(&o.rows) {
                let served = (version == Version::Fmi3 || !v.fmi3_only) && v.dimensions.is_empty();
                assert!(
                    !served || value.is_finite(),
                    "{context}: {} = {value} with moderate values",
                    v.name
                );
            }
        }
        if r.interface.is_me() || !running {
            self.check_exchange(o);
        } else {
            self.check_co_simulation(before, o);
        }
    }

    /// Model Exchange (and both interfaces before the run): the states and what is derived from
    /// them.
    fn check_exchange(&mut self, o: &Observation) {
        let context = self.context.clone();
        let (t, mut x) = self.reference.view();
        let model = self.model();
        let running = self.state().running();
        let row = |v: &Variable| {
            model
                .info
                .variables
                .iter()
                .position(|u| u.value_reference == v.value_reference)
                .unwrap()
        };
        // Before the run, the calculated states are what the FMU says (their equations check them).
        for (i, v) in model.states().iter().enumerate() {
            if x[i].is_nan() {
                x[i] = o.rows[row(v)];
            }
        }
        for (i, v) in model.states().iter().enumerate() {
            assert_eq!(
                o.rows[row(v)].to_bits(),
                x[i].to_bits(),
                "{context}: {} reads {}, the reference has {}",
                v.name,
                o.rows[row(v)],
                x[i]
            );
        }
        if let Some(states) = &o.x {
            assert_eq!(
                states.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "{context}: continuous states {states:?}, the reference has {x:?}"
            );
        }
        if let Some(dx) = &o.dx {
            for (v, d) in model.derivatives().iter().zip(dx) {
                assert_eq!(
                    o.rows[row(v)].to_bits(),
                    d.to_bits(),
                    "{context}: {} and the derivative vector",
                    v.name
                );
            }
        }
        if let Some(z) = &o.z {
            for (vr, z) in model.info.event_indicators.iter().zip(z) {
                let v = model.var(*vr).unwrap();
                assert_eq!(
                    o.rows[row(v)].to_bits(),
                    z.to_bits(),
                    "{context}: {} and the event indicators",
                    v.name
                );
            }
        }
        if let Some(nominal) = &o.nominal {
            assert!(
                nominal.iter().all(|v| v.is_finite() && *v > 0.0),
                "{context}: nominals {nominal:?}"
            );
        }
        let r = &mut self.reference;
        let values = crate::common::known::Values {
            model,
            rows: &r.values,
        };
        r.oracle
            .check_exchange(values, t, &x, running && r.interface.is_me(), o, &context);
    }

    // ---- the calls ------------------------------------------------------------------------------

    pub fn apply(&mut self, op: &Op) -> Outcome {
        let (state, version) = (self.state(), self.version());
        match op {
            Op::Experiment {
                tolerance,
                start,
                stop,
            } => self.experiment(*tolerance, *start, *stop),
            Op::EnterInitializationMode => {
                let status = self.call(ok_if(state == State::Instantiated), || {
                    self.fmu.simple("EnterInitializationMode")
                });
                if status == OK {
                    self.reference.state = State::Initialization;
                }
                // (Model Exchange: the vectors can be read from now on.)
                self.refuse_or(status, Outcome::Changed)
            }
            Op::ExitInitializationMode => self.exit_initialization(),
            Op::EnterConfigurationMode | Op::ExitConfigurationMode => {
                let enter = matches!(op, Op::EnterConfigurationMode);
                let function = if enter {
                    "EnterConfigurationMode"
                } else {
                    "ExitConfigurationMode"
                };
                let expect = match (version, enter) {
                    (Version::Fmi2, _) => return Outcome::Unchanged,
                    (_, true) => ok_if(
                        state == State::Instantiated && self.model().has_structural_parameters(),
                    ),
                    (_, false) => ok_if(state == State::Configuration),
                };
                let status = self.call(expect, || self.fmu.simple(function));
                if status == OK {
                    self.reference.state = if enter {
                        State::Configuration
                    } else {
                        State::Instantiated
                    };
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Terminate => {
                let status = self.call(
                    ok_if(matches!(
                        state,
                        State::Event | State::Continuous | State::Step
                    )),
                    || self.fmu.simple("Terminate"),
                );
                if status == OK {
                    self.reference.state = State::Terminated;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Reset => {
                self.call(Expect::Ok, || self.fmu.simple("Reset"));
                self.reference = Reference::fresh(version, self.model(), self.interface());
                if let Some(mirror) = &self.mirror {
                    assert_eq!(gearpair::ffi::fmi2::fmi2Reset(mirror.c), OK);
                }
                Outcome::Restored(Box::new(self.fresh.clone()))
            }
            Op::Set {
                ty,
                list,
                extra_value,
            } => self.set(*ty, list, *extra_value),
            Op::Get { ty, refs, extra } => self.get(*ty, refs, *extra),
            Op::SetString(n) => {
                // No String variables: only an empty list is fine.
                let allowed = rule_of(version, &format!("{}SetString", version.prefix()))
                    .states
                    .contains(&state);
                let status = self.call(ok_if(allowed && *n == 0), || self.fmu.set_strings(*n));
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::GetString(picks) => {
                let refs: Vec<u32> = picks
                    .iter()
                    .map(|p| self.resolve(*p, VarType::Real))
                    .collect();
                let status = self.call(ok_if(refs.is_empty()), || self.fmu.get_strings(&refs));
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::SetDebugLogging { on, categories } => self.set_debug_logging(*on, categories),
            Op::GetState(slot) => self.get_state(*slot),
            Op::SetState(handle) => self.set_state(*handle),
            Op::FreeState(handle) => self.free_state(*handle),
            Op::StateSize(handle) => {
                let value = self.handle_value(*handle);
                let known = self.live.contains_key(&(value as usize));
                let mut size = 0usize;
                let status = self.call(ok_if(known), || self.fmu.state_size(value, &mut size));
                if status == OK {
                    assert!(size > 0, "{}", self.context);
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Serialize { slot, short_buffer } => self.serialize(*slot, *short_buffer),
            Op::Deserialize { blob, damage, slot } => self.deserialize(*blob, *damage, *slot),
            Op::Refused(which) => self.refused(*which),
            Op::RealStatus(kind) | Op::BooleanStatus(kind) => {
                self.status(matches!(op, Op::RealStatus(_)), *kind)
            }
            // (Each interface's calls also in the other one, where the table refuses them.)
            _ => self.apply_exchange(op),
        }
    }

    fn experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: crate::ops::StopTime,
    ) -> Outcome {
        use crate::ops::StopTime;
        let h = self.model().step();
        let stop_value = match stop {
            StopTime::Undefined => None,
            StopTime::After(steps) => Some(start + steps * h),
            StopTime::Before => Some(start - 1.0),
            StopTime::NaN => Some(f64::NAN),
        };
        let valid = start.is_finite()
            && tolerance.is_none_or(|t| t > 0.0)
            && stop_value.is_none_or(|s| s >= start);
        let status = self.call(ok_if(self.state() == State::Instantiated && valid), || {
            self.fmu.experiment(tolerance, start, stop_value)
        });
        if status == OK {
            let r = &mut self.reference;
            (r.start_time, r.time, r.stop_time) = (start, start, stop_value);
            if r.version == Version::Fmi3 {
                r.state = State::Initialization;
                if let Some(mirror) = &self.mirror {
                    let status = gearpair::ffi::fmi2::fmi2SetupExperiment(
                        mirror.c,
                        0,
                        0.0,
                        start,
                        stop_value.is_some() as i32,
                        stop_value.unwrap_or(0.0),
                    );
                    assert_eq!(status, OK);
                    assert_eq!(
                        gearpair::ffi::fmi2::fmi2EnterInitializationMode(mirror.c),
                        OK
                    );
                }
            }
        }
        // The start time moves the forcing phase, so calculated values change.
        self.refuse_or(status, Outcome::Changed)
    }

    /// Values were checked when set; at the end of initialization the model checks them as a
    /// whole (Co-Simulation: the stability of its fixed step, whether the start time resolves it,
    /// whether an output would not be finite).
    fn exit_initialization(&mut self) -> Outcome {
        let r = &self.reference;
        let expect = if r.state != State::Initialization {
            error("not allowed in state")
        } else {
            let cs = !r.interface.is_me();
            let inconsistent = r.oracle.inconsistent(r.values());
            let checks = [
                (
                    Some(inconsistent.is_none()),
                    inconsistent.unwrap_or("inconsistent"),
                ),
                (r.oracle.start_outputs_finite(r.values()), "would be"),
                (
                    if cs {
                        r.oracle.stable(r.values())
                    } else {
                        Some(true)
                    },
                    "unstable",
                ),
                (
                    if cs {
                        self.resolves(r.start_time)
                    } else {
                        Some(true)
                    },
                    "cannot resolve",
                ),
                (if r.tainted { None } else { Some(true) }, "would be"),
            ];
            let faults: Vec<(bool, String)> = checks
                .iter()
                .map(|(c, phrase)| (*c == Some(false), phrase.to_string()))
                .collect();
            match all_of(&checks.map(|(c, _)| c)) {
                Some(true) => Expect::Ok,
                Some(false) => one_fault(&faults),
                None => ok_or(&["would be", "unstable", "cannot resolve"]),
            }
        };
        let status = self.call(expect, || self.fmu.simple("ExitInitializationMode"));
        if status != OK {
            return Outcome::Refused;
        }
        let read = if self.interface().is_me() {
            self.fmu
                .get_vector(
                    crate::instance::Vector::ContinuousStates,
                    self.model().nx(),
                    false,
                )
                .2
        } else {
            vec![]
        };
        self.reference.start(&read);
        if let (Some(mirror), true) = (&self.mirror, self.reference.mirror.synced) {
            let status = gearpair::ffi::fmi2::fmi2ExitInitializationMode(mirror.c);
            assert_eq!(
                status,
                OK,
                "{}: the FMI 2.0 mirror: {}",
                self.context,
                mirror.last_error_any()
            );
        }
        Outcome::Changed
    }

    /// Does the time axis at t resolve a sub-step (f64 rounding of t at most 1/1024 of it)?
    pub fn resolves(&self, t: f64) -> Option<bool> {
        match self.reference.sub_step() {
            Some(h) => clearly_at_most(f64::EPSILON * t.abs(), h / 1024.0),
            None => Some(true),
        }
    }

    fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Outcome {
        const KNOWN: [&str; 7] = [
            "logEvents",
            "logStatusWarning",
            "logStatusDiscard",
            "logStatusError",
            "logStatusFatal",
            "logCalls",
            "logAll",
        ];
        let known = categories.iter().all(|name| KNOWN.contains(name));
        let strings: Vec<std::ffi::CString> = categories
            .iter()
            .map(|s| std::ffi::CString::new(*s).unwrap())
            .collect();
        let pointers: Vec<*const std::ffi::c_char> = strings.iter().map(|s| s.as_ptr()).collect();
        let c = self.fmu.c();
        let status = self.call(ok_if(known), || match self.version() {
            // SAFETY: an array of the announced length.
            Version::Fmi2 => ("fmi2SetDebugLogging".into(), unsafe {
                gearpair::ffi::fmi2::fmi2SetDebugLogging(
                    c,
                    on as i32,
                    pointers.len(),
                    pointers.as_ptr(),
                )
            }),
            Version::Fmi3 => ("fmi3SetDebugLogging".into(), unsafe {
                gearpair::ffi::fmi3::fmi3SetDebugLogging(
                    c,
                    on as u8,
                    pointers.len(),
                    pointers.as_ptr(),
                )
            }),
        });
        self.refuse_or(status, Outcome::Unchanged)
    }

    // ---- values -------------------------------------------------------------------------------

    /// The value reference a pick names in this model, for a call of type `ty`.
    pub fn resolve(&self, pick: Pick, ty: VarType) -> u32 {
        let model = self.model();
        let rows: Vec<&Variable> = model.rows(self.version()).collect();
        let of = |keep: &dyn Fn(&Variable) -> bool, i: usize| {
            let chosen: Vec<&&Variable> = rows.iter().filter(|v| keep(v)).collect();
            chosen
                .get(i % chosen.len().max(1))
                .map_or(crate::unknown_vr(model), |v| v.value_reference)
        };
        match pick {
            Pick::Settable(i) => of(
                &|v| v.start.var_type() == ty && v.is_stored() && v.dimensions.is_empty(),
                i,
            ),
            Pick::OfType(i) => of(&|v| v.start.var_type() == ty, i),
            Pick::Any(i) => of(&|_| true, i),
            Pick::Time => 0,
            Pick::Unknown(vr)
                if model.var(vr).is_some() || vr == 0 && self.version() == Version::Fmi3 =>
            {
                crate::unknown_vr(model)
            }
            Pick::Unknown(vr) => vr,
        }
    }

    /// The value a choice names for variable `v` (Integers, Booleans and UInt64 as f64; bad
    /// Booleans as bytes that are bad in both versions).
    pub fn value_for(&self, v: Option<&Variable>, value: Value) -> f64 {
        let Some(v) = v else { return 0.5 };
        let ty = v.start.var_type();
        let (min, max) = (
            v.min.unwrap_or(f64::NEG_INFINITY),
            v.max.unwrap_or(f64::INFINITY),
        );
        if ty == VarType::Boolean {
            return match value {
                Value::Typical(u) => (u < 0.5) as u8 as f64,
                Value::Min | Value::NegZero => 0.0,
                Value::Max => 1.0,
                Value::BelowMin | Value::NegInf => 2.0,
                Value::AboveMax => 255.0,
                Value::NaN => 7.0,
                Value::Inf => 128.0,
            };
        }
        if ty != VarType::Real {
            // Beyond 2^53 a UInt64 has no exact f64: refused (as beyond the maximum).
            let huge = if ty == VarType::UInt64 {
                (1u64 << 60) as f64
            } else {
                i32::MAX as f64
            };
            return match value {
                Value::Typical(u) => whole_value(v, u),
                Value::Min if min.is_finite() => min,
                // (Arrays of the longest length allowed make every read slow: a structural
                // parameter's maximum is set in the misuse suite, once.)
                Value::Max if Kind::of(v) == Kind::StructuralParameter => max.min(1000.0),
                Value::Max if max.is_finite() => max,
                Value::BelowMin if min.is_finite() => min - 1.0,
                Value::AboveMax if max.is_finite() => max + 1.0,
                Value::NegZero => 0.0,
                Value::NaN | Value::Inf | Value::Max | Value::AboveMax => huge,
                Value::Min | Value::BelowMin | Value::NegInf => {
                    if ty == VarType::UInt64 {
                        0.0
                    } else {
                        i32::MIN as f64
                    }
                }
            };
        }
        let (lo, hi) = self
            .reference
            .oracle
            .typical(v)
            .unwrap_or_else(|| typical_range(v));
        match value {
            Value::Typical(u) => lo + u * (hi - lo),
            Value::Min if min.is_finite() => min,
            Value::Max if max.is_finite() => max,
            Value::Min => -1e300,
            Value::Max => 1e300,
            Value::BelowMin if min.is_finite() => min.next_down(),
            Value::AboveMax if max.is_finite() => max.next_up(),
            // The Model Exchange states without limits (GearPair's tangent vector): huge, but
            // with derivatives that stay finite.
            Value::BelowMin if self.model().state_index(v.value_reference).is_some() => -1e300,
            Value::AboveMax if self.model().state_index(v.value_reference).is_some() => 1e300,
            Value::BelowMin => -f64::MAX,
            Value::AboveMax => f64::MAX,
            Value::NegZero => -0.0,
            Value::NaN => f64::NAN,
            Value::Inf => f64::INFINITY,
            Value::NegInf => f64::NEG_INFINITY,
        }
    }

    fn set(&mut self, ty: VarType, list: &[(Pick, Value)], extra_value: bool) -> Outcome {
        let refs: Vec<u32> = list.iter().map(|(p, _)| self.resolve(*p, ty)).collect();
        let mut values: Vec<f64> = list
            .iter()
            .zip(&refs)
            .map(|((_, v), vr)| self.value_for(self.model().var(*vr), *v))
            .collect();
        let next = self.set_values(ty, &refs, &values);
        let version = self.version();
        let function = crate::fmi_name(version, "Set", ty);
        let expect = if !rule_of(version, &function).states.contains(&self.state()) {
            error("not allowed in state")
        } else if ty == VarType::Real && refs.contains(&0) && version == Version::Fmi3 {
            error("cannot set time (value reference 0)")
        } else if extra_value && version == Version::Fmi3 {
            error("scalar variables")
        } else {
            match &next {
                Ok(next) => self.set_expect(next),
                Err(phrase) => Expect::Error(phrase.iter().map(|p| p.to_string()).collect()),
            }
        };
        if extra_value && version == Version::Fmi3 {
            values.push(0.5);
        }
        let status = self.call(expect, || self.fmu.set(ty, &refs, &values));
        match (status, next) {
            (OK, Ok(next)) if !(extra_value && version == Version::Fmi3) => {
                self.commit(next, &refs)
            }
            (OK, _) => panic!("{}: accepted", self.context),
            _ => Outcome::Refused,
        }
    }

    /// While Co-Simulation runs, values for which the fixed step is unstable are refused at the
    /// set; immoderate values may be refused for making an output non-finite.
    fn set_expect(&self, next: &Next) -> Expect {
        let r = &self.reference;
        let values = crate::common::known::Values {
            model: r.model,
            rows: &next.values,
        };
        let changed = next
            .values
            .iter()
            .zip(&r.values)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        let moderate = r.oracle.moderate(values, r.start_time);
        let stable = if r.interface.is_me() || !r.state.running() || !changed {
            Some(true)
        } else {
            r.oracle.stable(values)
        };
        // The model's own checks come first, when a running instance's value changes.
        let inconsistent = if r.state.running() && changed {
            r.oracle.inconsistent(values)
        } else {
            None
        };
        match (stable, moderate) {
            _ if inconsistent.is_some() && stable != Some(true) => Expect::Error(vec![]),
            _ if inconsistent.is_some() => error(inconsistent.unwrap()),
            (Some(false), _) => error("unstable"),
            (Some(true), true) => Expect::Ok,
            (Some(true), false) => ok_or(&["would be"]),
            // Not known: a state-limited model checks a change against its step limit at the
            // state reached (Load: RK4 stability; GearPairTorsional: the mesh period resolved
            // at the pinion speed), which the reference does not follow.
            (None, _) => ok_or(&["unstable", "would be", "resolve the mesh excitation"]),
        }
    }

    /// The reference's values and states after a set of these values, or why it must be
    /// refused (a phrase of the message, if the reference knows which check comes first).
    fn set_values(
        &self,
        ty: VarType,
        refs: &[u32],
        values: &[f64],
    ) -> Result<Next, Option<&'static str>> {
        let r = &self.reference;
        let (model, state, version) = (r.model, r.state, r.version);
        let vars: Option<Vec<&Variable>> = refs
            .iter()
            .map(|&vr| {
                model.var(vr).filter(|v| {
                    v.start.var_type() == ty
                        && v.dimensions.is_empty()
                        && (version == Version::Fmi3 || !v.fmi3_only)
                })
            })
            .collect();
        let Some(vars) = vars else { return Err(None) };
        // A Boolean must be a 0 or 1, a UInt64 not beyond 2^53 (NaN here), before anything else.
        let byte_ok = |value: f64| match ty {
            VarType::Boolean => value == 0.0 || value == 1.0,
            VarType::UInt64 => !value.is_nan() && value <= (1u64 << 53) as f64,
            _ => true,
        };
        if !values.iter().all(|&value| byte_ok(value)) {
            return Err(None);
        }
        // FMI 3.0 Model Exchange: the states may be set with fmi3SetFloat64 at events and in
        // continuous time.
        let states_settable = version == Version::Fmi3
            && r.interface.is_me()
            && matches!(state, State::Event | State::Continuous);
        let mut next = Next {
            values: r.values.clone(),
            x: r.x.clone(),
        };
        let mut state_valid = vec![true; model.nx()];
        let (mut states_set, mut overwritten_bad) = (false, false);
        for (v, &value) in vars.iter().zip(values) {
            let valid = v.check_value(value).is_ok();
            let row = r.row(v.value_reference).unwrap();
            if let (true, Some(i)) = (states_settable, model.state_index(v.value_reference)) {
                overwritten_bad |= !state_valid[i];
                state_valid[i] = valid;
                next.x[i] = value;
                states_set = true;
                continue;
            }
            if !settable(v, state) {
                return Err((state == State::Configuration)
                    .then_some("only structural parameters may be set in ConfigurationMode"));
            }
            if !valid {
                return Err(None);
            }
            next.values[row] = value;
        }
        // A bad value of a state is refused even when a later value in the call replaces it;
        // states set with fmi3SetFloat64 are checked as fmi3SetContinuousStates checks them.
        if overwritten_bad
            || !state_valid.iter().all(|&v| v)
            || states_set && r.oracle.refuses_states(&next.x).is_some()
        {
            return Err(None);
        }
        Ok(next)
    }

    fn commit(&mut self, next: Next, refs: &[u32]) -> Outcome {
        let changed = next
            .values
            .iter()
            .zip(&self.reference.values)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        self.mirror_values(&next.values, refs, changed);
        let r = &mut self.reference;
        r.tainted |= !r.oracle.moderate(
            crate::common::known::Values {
                model: r.model,
                rows: &next.values,
            },
            r.start_time,
        );
        // States set with fmi3SetFloat64 (Model Exchange) may be far from moderate too.
        let states_set = next
            .x
            .iter()
            .zip(&r.x)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        r.tainted |= states_set && !r.oracle.moderate_states(&r.model.states(), &next.x);
        r.values = next.values;
        r.x = next.x;
        Outcome::Changed
    }

    /// Every value reference must be one of a variable of the type (arrays count their elements,
    /// FMI 3.0's time is a Float64); FMI 3.0 counts the values.
    fn get(&mut self, ty: VarType, picks: &[Pick], extra: i8) -> Outcome {
        let refs: Vec<u32> = picks.iter().map(|p| self.resolve(*p, ty)).collect();
        let (model, version, r) = (self.model(), self.version(), &self.reference);
        let length = |vr: u32| match model.var(vr) {
            _ if vr == 0 && version == Version::Fmi3 => (ty == VarType::Real).then_some(1),
            Some(v) if v.start.var_type() == ty && (version == Version::Fmi3 || !v.fmi3_only) => {
                Some(
                    v.dimensions
                        .iter()
                        .map(|&size| r.values[r.row(size).unwrap()] as usize)
                        .product(),
                )
            }
            _ => None,
        };
        let lengths: Option<Vec<usize>> = refs.iter().map(|&vr| length(vr)).collect();
        let n: usize = lengths.iter().flatten().sum();
        let count = if version == Version::Fmi3 {
            (n as isize + extra as isize).max(0) as usize
        } else {
            n
        };
        let status = self.call(ok_if(lengths.is_some() && count == n), || {
            let (name, status, values) = self.fmu.get(ty, &refs, count);
            if status == OK && ty == VarType::Boolean {
                assert!(
                    values.iter().all(|&b| b == 0.0 || b == 1.0),
                    "{}: {values:?}",
                    self.context
                );
            }
            (name, status)
        });
        self.refuse_or(status, Outcome::Unchanged)
    }

    // ---- FMU states ---------------------------------------------------------------------------

    pub fn saved_now(&self) -> Saved {
        let mirror = match &self.mirror {
            Some(fmu2) if self.reference.mirror.synced => {
                let mut state = null_mut();
                // SAFETY: a valid out-pointer.
                assert_eq!(
                    unsafe { gearpair::ffi::fmi2::fmi2GetFMUstate(fmu2.c, &mut state) },
                    OK
                );
                Some(state as usize)
            }
            _ => None,
        };
        Saved {
            reference: self.reference.clone(),
            observed: self.observe(),
            mirror,
        }
    }

    fn handle_value(&self, h: Handle) -> Raw {
        match h {
            Handle::Slot(i) => self.slots[i],
            Handle::Stale(i) if !self.stale.is_empty() => self.stale[i % self.stale.len()],
            Handle::Stale(_) | Handle::Garbage => 0x1000 as Raw,
            Handle::Foreign => self.foreign,
            Handle::Null => null_mut(),
        }
    }

    /// A new or reused FMU state handle in `slot`: an existing state is overwritten in place, a
    /// new one does not have the handle of a live one.
    fn keep(&mut self, slot: usize, existing: Raw, handle: Raw, saved: Saved) {
        assert!(!handle.is_null(), "{}: NULL state", self.context);
        if self.live.contains_key(&(existing as usize)) {
            assert_eq!(
                handle, existing,
                "{}: an existing state is reused",
                self.context
            );
        } else {
            assert!(
                !self.live.contains_key(&(handle as usize)),
                "{}: a new state has the handle of a live one",
                self.context
            );
        }
        self.slots[slot] = handle;
        self.live.insert(handle as usize, saved);
    }

    fn get_state(&mut self, slot: usize) -> Outcome {
        let existing = self.slots[slot];
        let saved = self.saved_now();
        let mut handle = existing;
        self.call(Expect::Ok, || self.fmu.get_state(&mut handle));
        self.keep(slot, existing, handle, saved);
        Outcome::Unchanged
    }

    fn set_state(&mut self, h: Handle) -> Outcome {
        let value = self.handle_value(h);
        let known = self.live.get(&(value as usize)).cloned();
        let status = self.call(ok_if(known.is_some()), || self.fmu.set_state(value));
        match known {
            Some(saved) if status == OK => self.restore(saved),
            _ => Outcome::Refused,
        }
    }

    /// fmiXSetFMUState accepted: the saved reference, and the mirror's state of the same time.
    fn restore(&mut self, saved: Saved) -> Outcome {
        let mut reference = saved.reference;
        reference.events_from_now();
        if self.mirror.is_some() {
            reference.last_step = None;
            reference.mirror.last = None;
            match (saved.mirror, &self.mirror) {
                (Some(state), Some(fmu2)) => {
                    let status = gearpair::ffi::fmi2::fmi2SetFMUstate(fmu2.c, state as Raw);
                    assert_eq!(status, OK, "{}: the FMI 2.0 mirror", self.context);
                }
                _ => reference.mirror.synced = false,
            }
        }
        let observed = reference.oracle.restored(&saved.observed);
        self.reference = reference;
        Outcome::Restored(Box::new(observed))
    }

    fn free_state(&mut self, h: Handle) -> Outcome {
        let mut value = self.handle_value(h);
        let original = value;
        let known = value.is_null() || self.live.contains_key(&(value as usize));
        let status = self.call(ok_if(known), || self.fmu.free_state(&mut value));
        if status == OK {
            assert!(
                value.is_null(),
                "{}: the freed handle is NULLed",
                self.context
            );
            if !original.is_null() {
                self.live.remove(&(original as usize));
                self.stale.push(original);
                self.slots
                    .iter_mut()
                    .filter(|s| **s == original)
                    .for_each(|s| *s = null_mut());
            }
        } else {
            assert_eq!(
                value, original,
                "{}: a refused free changed the handle",
                self.context
            );
        }
        self.refuse_or(status, Outcome::Unchanged)
    }

    fn serialize(&mut self, slot: usize, short_buffer: bool) -> Outcome {
        let value = self.slots[slot];
        let known = self.live.get(&(value as usize)).cloned();
        let mut size = 0usize;
        let status = self.call(ok_if(known.is_some()), || {
            self.fmu.state_size(value, &mut size)
        });
        let length = if status == OK {
            size - short_buffer as usize
        } else {
            512
        };
        let mut bytes = vec![0u8; length];
        let expect = match (&known, short_buffer) {
            (None, _) => Expect::Error(vec![]),
            (Some(_), true) => error("smaller than the serialized state"),
            (Some(_), false) => Expect::Ok,
        };
        let status = self.call(expect, || self.fmu.serialize(value, &mut bytes));
        if let (OK, Some(saved)) = (status, known) {
            self.blobs.push(Blob {
                bytes,
                saved: Ok(saved),
            });
        }
        Outcome::Unchanged
    }

    fn deserialize(&mut self, blob: usize, damage: Damage, slot: usize) -> Outcome {
        // 0 is the latest blob.
        let n = self.blobs.len();
        let Blob { bytes, saved } = self.blobs[n - 1 - blob % n].clone();
        let bytes = damaged(&bytes, damage);
        let existing = self.slots[slot];
        let mut handle = existing;
        // A state with a non-finite output (possible only with immoderate values) is refused.
        let version = self.version();
        let finite = |s: &Saved, kinds: &[Kind]| {
            let model = s.observed.model;
            model
                .info
                .variables
                .iter()
                .zip(&s.observed.rows)
                .all(|(v, x)| {
                    let served =
                        (version == Version::Fmi3 || !v.fmi3_only) && v.dimensions.is_empty();
                    x.is_finite() || !served || !kinds.contains(&Kind::of(v))
                })
        };
        let expect = match (damage, &saved) {
            (Damage::None, Ok(s))
                if finite(s, &[Kind::CalculatedOutput, Kind::CalculatedLocal]) =>
            {
                Expect::Ok
            }
            (Damage::None, Ok(s)) if finite(s, &[Kind::CalculatedOutput]) => ok_or(&["unusable"]),
            (Damage::None, Ok(_)) => error("unusable"),
            (Damage::None, Err(phrase)) => error(phrase),
            _ => Expect::Error(vec![]),
        };
        let status = self.call(expect, || self.fmu.deserialize(&bytes, &mut handle));
        if status == OK {
            let saved = saved.unwrap_or_else(|why| {
                panic!("{}: accepted a blob to refuse ({why})", self.context)
            });
            self.keep(slot, existing, handle, saved);
            Outcome::Unchanged
        } else {
            assert_eq!(
                handle, existing,
                "{}: a refused call changed the handle",
                self.context
            );
            Outcome::Refused
        }
    }
}

/// What an accepted set makes of the reference's values and (Model Exchange) states.
pub struct Next {
    pub values: Vec<f64>,
    pub x: Vec<f64>,
}

/// A whole value for Integers and UInt64: the start value, a quarter or twice it, or the limits.
fn whole_value(v: &Variable, u: f64) -> f64 {
    let s = v.start_value();
    let choices = [
        s,
        (s / 4.0).round(),
        2.0 * s,
        v.min.unwrap_or(s),
        (s / 25.0).round().max(1.0),
        (s / 4.0).round(),
    ];
    let value = choices[(u * choices.len() as f64) as usize % choices.len()];
    if v.check_value(value).is_ok() {
        value
    } else {
        s
    }
}

/// An instance of `model` running: FMI 2.0/3.0 Model Exchange at t = step in Continuous-Time Mode,
/// Co-Simulation after a step of a quarter communication step (cheap: these instances only lend
/// a foreign FMU state and blobs to refuse).
fn running(version: Version, model: Model, interface: Interface) -> Instance {
    let f = Instance::new(version, model, interface);
    let h = model.step();
    if version == Version::Fmi2 {
        assert_eq!(f.experiment(None, 0.0, None).1, OK);
        assert_eq!(f.simple("EnterInitializationMode").1, OK);
    } else {
        assert_eq!(f.experiment(None, 0.0, None).1, OK);
    }
    assert_eq!(f.simple("ExitInitializationMode").1, OK);
    if interface.is_me() {
        assert_eq!(f.update(false).1, OK);
        assert_eq!(f.simple("EnterContinuousTimeMode").1, OK);
        assert_eq!(f.set_time(h).1, OK);
    } else {
        if interface.event_mode() {
            assert_eq!(f.update(false).1, OK);
            assert_eq!(f.simple("EnterStepMode").1, OK);
        }
        assert_eq!(f.do_step(0.0, h / 4.0, 0).1, OK);
    }
    f
}
