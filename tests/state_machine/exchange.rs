//! The Model Exchange calls (and the event calls FMI 3.0 Co-Simulation shares): the event loop,
//! time, continuous states, the vectors; checked against the reference and the model's oracle.

use crate::common::known::{EventInfo, Values};
use crate::common::reference::{refusal, State};
use crate::common::variables::Version;
use crate::instance::Vector;
use crate::ops::{Count, Op, States, TimeValue};
use crate::runner::{error, one_fault, Expect, Outcome, Runner, OK};

impl Runner {
    /// The reference table's answer for a function of this version (its name without "fmiX").
    pub fn by_rule(&self, function: &str) -> Expect {
        let name = format!("{}{function}", self.version().prefix());
        match refusal(
            &name,
            self.version(),
            self.model(),
            self.interface(),
            self.state(),
        ) {
            None => Expect::Ok,
            Some(phrases) => Expect::Error(phrases),
        }
    }

    /// The reference table's answer combined with the call's own faults: for the other
    /// interface refused for that or for a fault of the arguments (the FMU may check either
    /// first); else refused naming the one fault there is (the state one of them).
    pub fn with_rule(&self, function: &str, faults: &[(bool, String)]) -> Expect {
        match self.by_rule(function) {
            Expect::Error(mut phrases) if phrases.iter().any(|p| p.contains("other interface")) => {
                phrases.extend(
                    faults
                        .iter()
                        .filter(|(fault, _)| *fault)
                        .map(|(_, phrase)| phrase.clone()),
                );
                Expect::Error(phrases)
            }
            rule => {
                let mut all = vec![(rule != Expect::Ok, "not allowed in state".to_string())];
                all.extend(faults.iter().cloned());
                one_fault(&all)
            }
        }
    }

    pub fn apply_exchange(&mut self, op: &Op) -> Outcome {
        let v3 = self.version() == Version::Fmi3;
        match op {
            Op::EnterEventMode => {
                let status = self.call(self.by_rule("EnterEventMode"), || {
                    self.fmu.simple("EnterEventMode")
                });
                if status == OK {
                    self.reference.state = State::Event;
                    self.reference.events_from_now();
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Update { null } => self.update(*null),
            Op::EvaluateDiscreteStates if v3 => {
                let status = self.call(self.by_rule("EvaluateDiscreteStates"), || {
                    self.fmu.simple("EvaluateDiscreteStates")
                });
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::EnterContinuousTimeMode => {
                let status = self.call(self.by_rule("EnterContinuousTimeMode"), || {
                    self.fmu.simple("EnterContinuousTimeMode")
                });
                if status == OK {
                    self.reference.state = State::Continuous;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::Completed { null } => self.completed(*null, 1),
            Op::NonBoolean {
                completed_step: true,
                byte,
            } if v3 => {
                let legal = self.by_rule("CompletedIntegratorStep") == Expect::Ok;
                let expect = if legal {
                    error("noSetFMUStatePriorToCurrentPoint must be fmi3False or fmi3True")
                } else {
                    Expect::Error(vec![])
                };
                let outputs = std::cell::Cell::new([0u8; 2]);
                self.call(expect, || {
                    let (name, status, out) = self.fmu.completed_step(false, *byte);
                    outputs.set(out);
                    (name, status)
                });
                assert_eq!(
                    outputs.get(),
                    [7, 7],
                    "{}: a refused call wrote its outputs",
                    self.context
                );
                Outcome::Refused
            }
            Op::SetTime(value) => self.set_time(*value),
            Op::SetStates {
                states,
                count,
                null,
            } => self.set_states(states, *count, *null),
            Op::GetVector { which, count, null } => self.get_vector(*which, *count, *null),
            Op::GetNumbers if v3 => {
                let expect = self.by_rule("GetNumberOfContinuousStates");
                let (c, me) = (self.fmu.c(), self.interface().is_me());
                let (mut nx, mut ni) = (usize::MAX, usize::MAX);
                // SAFETY: valid out-pointers.
                self.call(expect.clone(), || {
                    ("fmi3GetNumberOfContinuousStates".into(), unsafe {
                        gearpair::ffi::fmi3::fmi3GetNumberOfContinuousStates(c, &mut nx)
                    })
                });
                self.call(expect, || {
                    ("fmi3GetNumberOfEventIndicators".into(), unsafe {
                        gearpair::ffi::fmi3::fmi3GetNumberOfEventIndicators(c, &mut ni)
                    })
                });
                let expected = if me {
                    (self.model().nx(), self.model().ni())
                } else {
                    (usize::MAX, usize::MAX)
                };
                assert_eq!((nx, ni), expected, "{}", self.context);
                Outcome::Unchanged
            }
            _ => self.apply_co_simulation(op),
        }
    }

    /// fmi2NewDiscreteStates / fmi3UpdateDiscreteStates: one pass (never another iteration):
    /// the model's event (its oracle checks it); in Co-Simulation nothing to do.
    fn update(&mut self, null: bool) -> Outcome {
        // FMI 2.0's eventInfo is required; FMI 3.0's outputs are optional.
        let expect = match self.version() {
            // (A NULL eventInfo is checked before the interface.)
            Version::Fmi2 if null => match self.by_rule("NewDiscreteStates") {
                Expect::Ok => error("eventInfo is NULL"),
                _ => Expect::Error(vec![]),
            },
            Version::Fmi2 => self.by_rule("NewDiscreteStates"),
            Version::Fmi3 => self.by_rule("UpdateDiscreteStates"),
        };
        let update = std::cell::Cell::new(None);
        let status = self.call(expect, || {
            let (name, status, u) = self.fmu.update(null);
            update.set(Some(u));
            (name, status)
        });
        if status != OK {
            return Outcome::Refused;
        }
        let (context, flags, next) = (
            self.context.clone(),
            update.get().unwrap().flags,
            update.get().unwrap().next,
        );
        if !null {
            assert!(flags.iter().all(|&f| f <= 1), "{context}: {flags:?}");
            assert_eq!(
                &flags[..3],
                &[0, 0, 0],
                "{context}: discreteStatesNeedUpdate, terminateSimulation, nominalsChanged"
            );
        }
        if !self.interface().is_me() {
            if !null {
                assert_eq!(&flags[3..], &[0, 0], "{context}: Co-Simulation");
            }
            return Outcome::Unchanged;
        }
        let old = self.reference.x.clone();
        let (_, status, new) = self
            .fmu
            .get_vector(Vector::ContinuousStates, old.len(), false);
        assert_eq!(status, OK, "{context}");
        let changed = new
            .iter()
            .zip(&old)
            .any(|(a, b)| a.to_bits() != b.to_bits());
        // A changed state must be reported; the flag is true also where the right-hand side
        // changed (a new mode) with the states as they were (docs/DESIGN.md, `exchange`):
        // the model's oracle checks that where it knows the mode.
        if !null && changed {
            assert_eq!(flags[3], 1, "{context}: valuesOfContinuousStatesChanged");
        }
        let next_event_time = (!null && flags[4] == 1).then_some(next);
        if let Some(next) = next_event_time {
            assert!(
                next.is_finite() && next >= self.reference.time,
                "{context}: the next time event {next} at t = {}",
                self.reference.time
            );
        }
        let info = EventInfo {
            states_changed: if null { changed } else { flags[3] == 1 },
            next_event_time,
            reported: !null,
        };
        let r = &mut self.reference;
        r.oracle.event(
            Values {
                model: r.model,
                rows: &r.values,
            },
            r.time,
            &old,
            &new,
            info,
            &context,
        );
        r.x = new;
        if !null {
            r.next_event = next_event_time;
        }
        Outcome::Changed
    }

    /// fmiXCompletedIntegratorStep: an event needed where the model says so; never without
    /// needsCompletedIntegratorStep; never termination.
    fn completed(&mut self, null: bool, no_prior: u8) -> Outcome {
        let expect = self.with_rule(
            "CompletedIntegratorStep",
            &[(null, "enterEventMode or terminateSimulation is NULL".into())],
        );
        let outputs = std::cell::Cell::new([7u8; 2]);
        let status = self.call(expect, || {
            let (name, status, out) = self.fmu.completed_step(null, no_prior);
            outputs.set(out);
            (name, status)
        });
        if status != OK {
            return Outcome::Refused;
        }
        let [enter, terminate] = outputs.get();
        let (context, r) = (&self.context, &mut self.reference);
        if let Some(previous) = r.last_completed {
            r.earliest = r.earliest.max(previous);
        }
        r.last_completed = Some(r.time);
        assert_eq!(terminate, 0, "{context}: terminateSimulation");
        assert!(enter <= 1, "{context}: enterEventMode = {enter}");
        if !r.model.info.capabilities.needs_completed_integrator_step {
            assert_eq!(
                enter, 0,
                "{context}: an event asked for without needsCompletedIntegratorStep"
            );
        }
        if let Some(needed) = r.oracle.event_needed(r.values(), &r.x) {
            assert_eq!(
                enter, needed as u8,
                "{context}: enterEventMode at x = {:?}",
                r.x
            );
        }
        Outcome::Unchanged
    }

    /// fmiXSetTime: finite, not before the start time (FMI 3.0: nor before the last event or the
    /// second-last completed integrator step); past the stop time accepted, as integrators
    /// evaluate beyond the end and interpolate.
    fn set_time(&mut self, value: TimeValue) -> Outcome {
        let r = &self.reference;
        let unit = r.model.step() / 2.0;
        let span = r
            .stop_time
            .map_or(30.0 * r.model.step(), |stop| stop - r.start_time);
        let t = match value {
            TimeValue::Span(u) => r.start_time + u * span,
            TimeValue::Ahead(h) => r.time + h * unit,
            TimeValue::AtNextEvent(k) => {
                let at = r.next_event.unwrap_or(r.time);
                (at + k as f64 * 1e-13 * at.abs().max(1.0)).max(r.start_time)
            }
            TimeValue::BeforeStart => r.start_time - 1.0,
            TimeValue::NaN => f64::NAN,
            TimeValue::Inf => f64::INFINITY,
            TimeValue::NegInf => f64::NEG_INFINITY,
        };
        let expect = match self.by_rule("SetTime") {
            Expect::Ok if !t.is_finite() => error("time must be finite"),
            Expect::Ok if t < r.start_time => error("is before the start time"),
            Expect::Ok if t < r.earliest && r.version == Version::Fmi3 => {
                error("the last event or the second-last completed integrator step")
            }
            other => other,
        };
        let status = self.call(expect, || self.fmu.set_time(t));
        if status == OK {
            self.reference.time = t;
        }
        self.refuse_or(status, Outcome::Changed)
    }

    /// The continuous states of an fmiXSetContinuousStates call: the model's oracle's, or near
    /// the current ones (or typical values of the states); one bad component.
    fn states(&self, s: &States) -> Vec<f64> {
        let r = &self.reference;
        let (_, current) = r.view();
        let mut x = r
            .oracle
            .states(r.values(), &current, &s.parts)
            .unwrap_or_else(|| {
                r.model
                    .states()
                    .iter()
                    .zip(&current)
                    .enumerate()
                    .map(|(i, (v, &now))| {
                        let (selector, u, _) = s.parts[i % s.parts.len()];
                        match selector % 4 {
                            0 | 1 => now + (2.0 * u - 1.0) * 0.1 * now.abs().max(1.0),
                            2 => now,
                            _ => {
                                let (lo, hi) = crate::common::known::typical_range(v);
                                lo + u * (hi - lo)
                            }
                        }
                    })
                    .collect()
            });
        if let Some((i, kind)) = s.bad {
            if !x.is_empty() {
                let n = x.len();
                x[i % n] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][kind as usize];
            }
        }
        x
    }

    fn set_states(&mut self, s: &States, count: Count, null: bool) -> Outcome {
        let x = self.states(s);
        let (nx, n) = (x.len(), count.of(x.len()));
        let bad = x.iter().any(|v| !v.is_finite());
        let beyond = |above: bool| {
            self.model().states().iter().zip(&x).any(|(v, &value)| {
                value.is_finite()
                    && if above {
                        value > v.max.unwrap_or(f64::INFINITY)
                    } else {
                        value < v.min.unwrap_or(f64::NEG_INFINITY)
                    }
            })
        };
        let whole = !null && n == nx;
        let own = self
            .reference
            .oracle
            .refuses_states(&x)
            .filter(|_| whole && !bad && !beyond(true) && !beyond(false));
        let pointer = if self.version() == Version::Fmi2 {
            "x is NULL"
        } else {
            "continuousStates is NULL"
        };
        let expect = self.with_rule(
            "SetContinuousStates",
            &[
                (null && n > 0, pointer.into()),
                (n != nx, format!("values announced, this model has {nx}")),
                (bad && !null, "must be finite".into()),
                (beyond(true) && whole, "is above its maximum".into()),
                (beyond(false) && whole, "is below its minimum".into()),
                (own.is_some(), own.unwrap_or_default().into()),
            ],
        );
        let mut array = x.clone();
        array.push(0.0);
        let status = self.call(expect, || self.fmu.set_states(&array, n, null));
        if status == OK {
            self.reference.x = x;
        }
        self.refuse_or(status, Outcome::Changed)
    }

    fn get_vector(&mut self, which: Vector, count: Count, null: bool) -> Outcome {
        let v2 = self.version() == Version::Fmi2;
        let (function, pointer, n) = match which {
            Vector::ContinuousStates => (
                "GetContinuousStates",
                if v2 {
                    "x is NULL"
                } else {
                    "continuousStates is NULL"
                },
                self.model().nx(),
            ),
            Vector::Derivatives => (
                if v2 {
                    "GetDerivatives"
                } else {
                    "GetContinuousStateDerivatives"
                },
                "derivatives is NULL",
                self.model().nx(),
            ),
            Vector::EventIndicators => (
                "GetEventIndicators",
                "eventIndicators is NULL",
                self.model().ni(),
            ),
            Vector::Nominals => (
                "GetNominalsOfContinuousStates",
                if v2 {
                    "x_nominal is NULL"
                } else {
                    "nominals is NULL"
                },
                self.model().nx(),
            ),
        };
        let count = count.of(n);
        let expect = self.with_rule(
            function,
            &[
                (null && count > 0, pointer.into()),
                (count != n, "values announced".into()),
            ],
        );
        let values = std::cell::RefCell::new(Vec::new());
        let status = self.call(expect, || {
            let (name, status, read) = self.fmu.get_vector(which, count, null);
            *values.borrow_mut() = read;
            (name, status)
        });
        if status == OK {
            let o = self.observe();
            let expected = match which {
                Vector::ContinuousStates => o.x,
                Vector::Derivatives => o.dx,
                Vector::EventIndicators => o.z,
                Vector::Nominals => o.nominal,
            };
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                expected.map(|v| bits(&v)),
                Some(bits(&values.borrow()[..n])),
                "{}: read twice",
                self.context
            );
        }
        self.refuse_or(status, Outcome::Unchanged)
    }
}
