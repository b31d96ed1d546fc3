//! The Co-Simulation calls: steps (with FMI 3.0's early returns and Event Mode), the FMI 2.0
//! status queries, the optional functions nobody provides; and what a Co-Simulation run reads:
//! the model's outputs, the records of the last step, and for FMI 3.0 the values of an FMI 2.0
//! instance of the same model driven with the same calls (the mirror), bit for bit.

use crate::common::known::Values;
use crate::common::reference::{refusal, rule_of, State};
use crate::common::variables::Version;
use crate::instance::StepOut;
use crate::ops::{Op, Point, Refused, Size};
use crate::runner::{all_of, clearly_at_most, error, ok_if, ok_or, Expect, Outcome, Runner, OK};
use gearpair::core::variables::VarType;
use gearpair::ffi::{fmi2, fmi3};
use std::ptr::null;

/// The tolerance of a communication point or stop time at time t with sub-step h, as the FMU
/// states it: relative 1e-9 of the time, at most a thousandth of a sub-step, at least 256
/// roundings of t.
fn time_tolerance(t: f64, h: f64) -> f64 {
    (1e-9 * t.abs().max(1.0))
        .min(1e-3 * h)
        .max(256.0 * f64::EPSILON * t.abs())
}

impl Runner {
    pub fn apply_co_simulation(&mut self, op: &Op) -> Outcome {
        match op {
            Op::EnterStepMode if self.version() == Version::Fmi3 => {
                let status = self.call(self.by_rule("EnterStepMode"), || {
                    self.fmu.simple("EnterStepMode")
                });
                if status == OK {
                    self.reference.state = State::Step;
                }
                self.refuse_or(status, Outcome::Unchanged)
            }
            Op::DoStep {
                point,
                size,
                no_prior,
            } => {
                let point = self.point(*point);
                let h = self.size(*size, point);
                self.do_step(point, h, *no_prior).1
            }
            Op::StepTo { size, events } if self.version() == Version::Fmi3 => {
                self.step_to(*size, *events)
            }
            Op::NonBoolean {
                completed_step: false,
                byte,
            } if self.version() == Version::Fmi3 => {
                let legal = self.by_rule("DoStep") == Expect::Ok;
                let expect = if legal {
                    error("noSetFMUStatePriorToCurrentPoint must be fmi3False or fmi3True")
                } else {
                    Expect::Error(vec![])
                };
                let (t, h) = (self.reference.time, self.reference.unit_step());
                let out = std::cell::Cell::new(None);
                self.call(expect, || {
                    let (name, status, step) = self.fmu.do_step(t, h, *byte);
                    out.set(Some(step));
                    (name, status)
                });
                let step = out.get().unwrap();
                let written = (
                    step.event_handling_needed,
                    step.terminate,
                    step.early_return,
                    step.last_successful_time.to_bits(),
                );
                assert_eq!(
                    written,
                    (7, 7, 7, f64::NAN.to_bits()),
                    "{}: a refused call wrote its outputs",
                    self.context
                );
                Outcome::Refused
            }
            // Calls of the other version in this sequence: none to make.
            _ => Outcome::Unchanged,
        }
    }

    pub fn point(&self, point: Point) -> f64 {
        let t = self.reference.time;
        let scale = t.abs().max(1.0);
        match point {
            Point::Exact => t,
            Point::Near(sign) => t + sign * 1e-12 * scale,
            Point::Off(relative) => t + relative * scale,
            Point::NaN => f64::NAN,
            Point::Inf => f64::INFINITY,
        }
    }

    pub fn size(&self, size: Size, point: f64) -> f64 {
        let r = &self.reference;
        let unit = r.unit_step();
        match size {
            Size::SubSteps(n) => n * unit,
            Size::ToGrid(k) => {
                let next = ((r.time - r.start_time) / unit).floor() + 1.0 + k as f64;
                r.start_time + next * unit - point
            }
            Size::Steps(f) => f * r.model.step(),
            Size::BelowGridResolution(fraction) => fraction * unit,
            Size::Smallest => f64::from_bits(1),
            Size::PastStop => r
                .stop_time
                .map_or(30.0 * r.model.step(), |stop| stop - point + r.model.step()),
            Size::Huge => 1e300,
            Size::Bad(value) => value,
        }
    }

    /// fmiXDoStep(point, h): refused naming the fault where it is clear; refused or done where
    /// rounding decides, or where the values may make the model refuse to go on (a step whose
    /// results are not finite is undone); else done, reaching its end unless it returned early.
    pub fn do_step(&mut self, point: f64, h: f64, no_prior: bool) -> (i32, Outcome) {
        let r = &self.reference;
        let (t, target, sub_step) = (r.time, point + h, r.sub_step());
        let tolerance_h = sub_step.unwrap_or(f64::INFINITY);
        let size_ok = h.is_finite() && h > 0.0;
        let clear = |check: Option<bool>| check == Some(false);
        let checks = if size_ok && point.is_finite() {
            [
                clearly_at_most((point - t).abs(), time_tolerance(t, tolerance_h)),
                r.stop_time.map_or(Some(true), |stop| {
                    clearly_at_most((target - stop).max(0.0), time_tolerance(stop, tolerance_h))
                }),
                // One call integrates at most 2e7 sub-steps (models without them: any step).
                sub_step.map_or((h < 1e200).then_some(true), |h_sub| {
                    clearly_at_most(h / h_sub, 2e7)
                }),
                self.resolves(target),
            ]
        } else {
            [
                Some(!point.is_finite()).map(|bad| !bad),
                Some(true),
                Some(true),
                Some(true),
            ]
        };
        let expect = match self.with_rule(
            "DoStep",
            &[
                (
                    !size_ok,
                    "communicationStepSize must be positive and finite".into(),
                ),
                (clear(checks[0]), "does not match the instance time".into()),
                (clear(checks[1]), "after stopTime".into()),
                (clear(checks[2]), "sub-steps".into()),
                (clear(checks[3]), "resolution".into()),
            ],
        ) {
            Expect::Ok => match (
                all_of(&checks),
                r.predictable() && r.oracle.bounded(r.values(), r.start_time),
            ) {
                (Some(true), true) => Expect::Ok,
                (Some(true), false) => ok_or(&["undone"]),
                _ => ok_or(&[
                    "does not match",
                    "after stopTime",
                    "sub-steps",
                    "resolution",
                    "undone",
                ]),
            },
            other => other,
        };
        let watch = r.interface.early_return();
        let before = watch.then(|| self.observe());
        let out = std::cell::Cell::new(None);
        let status = self.call(expect, || {
            let (name, status, step) = self.fmu.do_step(point, h, no_prior as u8);
            out.set(Some(step));
            (name, status)
        });
        if status != OK {
            return (status, Outcome::Refused);
        }
        let key = (self.reference.lineage, point.to_bits(), h.to_bits());
        let early = match self.version() {
            Version::Fmi2 => {
                self.reference.time = t + h;
                false
            }
            Version::Fmi3 => self.after_fmi3_step(point, h, out.get().unwrap(), before),
        };
        if target > t {
            self.reference.last_step = Some((t, self.reference.time));
        }
        let r = &mut self.reference;
        r.tainted |= !r.oracle.moderate(
            Values {
                model: r.model,
                rows: &r.values,
            },
            r.start_time,
        );
        (
            status,
            if early {
                Outcome::Changed
            } else {
                Outcome::Stepped(key)
            },
        )
    }

    /// What an accepted fmi3DoStep reported: early returns only where allowed, on an event, with
    /// eventHandlingNeeded exactly with eventModeUsed; else the end reached (the FMU may be off
    /// the point by as much as it accepted), no event inside, and the mirror follows. Returns
    /// whether the step returned early.
    fn after_fmi3_step(
        &mut self,
        point: f64,
        h: f64,
        out: StepOut,
        before: Option<crate::common::known::Observation>,
    ) -> bool {
        let context = self.context.clone();
        let (t, target) = (self.reference.time, point + h);
        let last = out.last_successful_time;
        assert_eq!(out.terminate, 0, "{context}: terminateSimulation");
        self.reference.time = last;
        let after = before.is_some().then(|| self.observe());
        let r = &self.reference;
        assert_eq!(
            last.to_bits(),
            self.fmu.observe(State::Step, r.interface).time.to_bits(),
            "{context}: lastSuccessfulTime is the time"
        );
        if out.early_return == 1 {
            assert!(
                r.interface.early_return(),
                "{context}: early return not allowed"
            );
            // (At the communication point itself when the event is closer to it than the time's
            // resolution: FMI 3.0.2 §4.2.1 allows that.)
            assert!(
                last >= t && last < target,
                "{context}: returned early at {last}"
            );
            let after = after.as_ref().unwrap();
            assert_ne!(
                r.oracle.at_event(r.values(), after),
                Some(false),
                "{context}: returned early at {last}, off an event"
            );
            assert_eq!(
                out.event_handling_needed,
                r.interface.event_mode() as u8,
                "{context}: eventHandlingNeeded"
            );
            let mirror = &mut self.reference.mirror;
            if mirror.pending.is_none() && mirror.time.to_bits() == t.to_bits() {
                mirror.pending = Some((point, h));
            }
            return true;
        }
        assert_eq!(
            (out.early_return, out.event_handling_needed),
            (0, 0),
            "{context}: earlyReturn, eventHandlingNeeded"
        );
        // The end is the target, within rounding and the FMU's tolerance of the point; a step
        // within that tolerance is taken for rounding and does not move the time.
        let slack = r.time_slack.max((point - t).abs());
        let tolerance = time_tolerance(t, r.sub_step().unwrap_or(f64::INFINITY));
        let scale = target.abs().max(1.0);
        assert!(
            (last - target).abs() <= 1e-12 * scale + 2.0 * slack || (h <= tolerance && last == t),
            "{context}: the step to {target} ended at {last}"
        );
        if let (Some(before), Some(after)) = (&before, &after) {
            r.oracle
                .check_no_event_inside(r.values(), before, after, &context);
        }
        // A step the FMU takes for rounding but that moved the time leaves the sub-step grid
        // where it was: a later step may end on the grid, off its target by as much (see
        // regressions::a_step_ends_at_its_target_after_a_step_below_the_grid_resolution).
        let slack = if h <= tolerance && last != t {
            slack + h
        } else {
            slack
        };
        self.reference.time_slack = slack;
        self.mirror_step(point, h, last);
        false
    }

    /// As an importer does: fmi3DoStep to the end, through Event Mode after each early return
    /// (if `events` and eventHandlingNeeded).
    fn step_to(&mut self, size: Size, events: bool) -> Outcome {
        let point = self.reference.time;
        let h = self.size(size, point);
        let target = point + h;
        let (status, outcome) = self.do_step(point, h, false);
        if status != OK || !matches!(outcome, Outcome::Changed) {
            return outcome;
        }
        let (mut standing, mut previous) = (0, point);
        for _ in 0..1000 {
            // An early return that did not advance is allowed, but the next step must.
            standing = if self.reference.time == previous {
                standing + 1
            } else {
                0
            };
            previous = self.reference.time;
            assert!(
                standing < 2,
                "{}: no progress after early returns",
                self.context
            );
            if events && self.reference.interface.event_mode() {
                self.call(Expect::Ok, || self.fmu.simple("EnterEventMode"));
                self.reference.state = State::Event;
                self.apply_exchange(&Op::Update { null: false });
                self.call(Expect::Ok, || self.fmu.simple("EnterStepMode"));
                self.reference.state = State::Step;
            }
            let t = self.reference.time;
            let (status, outcome) = self.do_step(t, target - t, false);
            if status != OK || !matches!(outcome, Outcome::Changed) {
                // The end reached, or the motion blew up (undone and refused, as documented).
                return Outcome::Changed;
            }
        }
        panic!("{}: 1000 early returns", self.context);
    }

    // ---- the FMI 2.0 mirror of an FMI 3.0 Co-Simulation run -----------------------------------

    /// The mirror gets the values the FMI 3.0 instance got (but the FMI 3.0-only ones), while
    /// it is at the same time; else it falls out of sync.
    pub fn mirror_values(&mut self, values: &[f64], refs: &[u32], changed: bool) {
        let Some(mirror) = &self.mirror else { return };
        let m = &self.reference;
        let at_same_time = !m.state.running()
            || (m.mirror.pending.is_none() && m.mirror.time.to_bits() == m.time.to_bits());
        if changed && !at_same_time {
            self.reference.mirror.synced = false;
            return;
        }
        if !m.mirror.synced || !changed {
            return;
        }
        // In one call per type, as the FMI 3.0 instance got them: values checked together can
        // pass where one of them alone would not (a Coulomb torque with its speed).
        let kept: Vec<(u32, f64, VarType)> = refs
            .iter()
            .map(|&vr| (vr, m.model.var(vr).unwrap()))
            .filter(|(_, v)| !v.fmi3_only)
            .map(|(vr, v)| (vr, values[m.row(vr).unwrap()], v.start.var_type()))
            .collect();
        for ty in [VarType::Real, VarType::Integer, VarType::Boolean] {
            let (vrs, typed): (Vec<u32>, Vec<f64>) = kept
                .iter()
                .filter(|(_, _, t)| *t == ty)
                .map(|&(vr, value, _)| (vr, value))
                .unzip();
            if vrs.is_empty() {
                continue;
            }
            let integers: Vec<i32> = typed.iter().map(|&x| x as i32).collect();
            let (c, n) = (mirror.c, vrs.len());
            // SAFETY: n value references and n values of the call's type.
            let status = unsafe {
                match ty {
                    VarType::Real => fmi2::fmi2SetReal(c, vrs.as_ptr(), n, typed.as_ptr()),
                    VarType::Integer => fmi2::fmi2SetInteger(c, vrs.as_ptr(), n, integers.as_ptr()),
                    _ => fmi2::fmi2SetBoolean(c, vrs.as_ptr(), n, integers.as_ptr()),
                }
            };
            assert_eq!(
                status,
                OK,
                "{}: the FMI 2.0 mirror refused {vrs:?} = {typed:?}: {}",
                self.context,
                mirror.last_error_any()
            );
        }
    }

    /// The mirror follows a step of the FMI 3.0 instance that reached its end: the same call;
    /// after early returns the call the FMI 3.0 instance got first, once it reached that end
    /// (the early returns split the sub-steps where the step without them splits them too, at
    /// the located events; the results can differ in the last bits); another step after an
    /// early return ends the comparison until the next initialization.
    fn mirror_step(&mut self, point: f64, h: f64, last: f64) {
        let Some(mirror) = &self.mirror else { return };
        let m = &mut self.reference;
        if !m.mirror.synced {
            return;
        }
        let start = m.mirror.time;
        let (call, exact) = match m.mirror.pending.take() {
            None => ((point, h), m.mirror.exact),
            Some((p0, h0)) if ((p0 + h0) - last).abs() <= 1e-12 * last.abs().max(1.0) => {
                ((p0, h0), false)
            }
            Some(_) => {
                m.mirror.synced = false;
                return;
            }
        };
        if call.1 > 0.0 {
            let status = fmi2::fmi2DoStep(mirror.c, call.0, call.1, 1);
            assert_eq!(
                status,
                OK,
                "{}: the FMI 2.0 mirror's step {call:?}: {}",
                self.context,
                mirror.last_error_any()
            );
        }
        let time = mirror.time();
        m.mirror.exact = exact && time.to_bits() == last.to_bits();
        if time.to_bits() != last.to_bits() {
            // Rounding of the end of a chain of early returns, off the grid.
            assert!(
                (time - last).abs() <= 1e-12 * last.abs().max(1.0),
                "{}: the FMI 2.0 mirror is at {time}, the FMI 3.0 instance at {last}",
                self.context
            );
            m.mirror.synced = false;
        }
        if call.0 + call.1 > start {
            m.mirror.last = Some((start, time));
        }
        m.mirror.time = time;
    }

    /// Co-Simulation after initialization: the model's outputs, the records of the last step,
    /// and the FMI 2.0 mirror's values.
    pub fn check_co_simulation(
        &self,
        _before: &crate::common::known::Observation,
        o: &crate::common::known::Observation,
    ) {
        let (context, r) = (&self.context, &self.reference);
        r.oracle.check_outputs(r.values(), o, true, context);
        if !o.arrays.is_empty() {
            r.oracle
                .check_step_records(r.values(), o, r.last_step, r.start_time, context);
        }
        let (Some(mirror), m) = (&self.mirror, r.mirror) else {
            return;
        };
        if !m.synced || m.pending.is_some() || m.time.to_bits() != r.time.to_bits() {
            return;
        }
        let read = read_fmi2(mirror, r.model);
        // The records of the last step depend on where it started: compared for the same step.
        let same_step = m.last == r.last_step;
        let (ours, theirs) = if same_step {
            (o.clone(), read)
        } else {
            (r.oracle.restored(o), r.oracle.restored(&read))
        };
        for (row, v) in r.model.info.variables.iter().enumerate() {
            if v.fmi3_only {
                continue;
            }
            let (got, want) = (ours.rows[row], theirs.rows[row]);
            let equal = if m.exact {
                got.to_bits() == want.to_bits()
            } else {
                (got - want).abs() <= 1e-9 * (1.0 + want.abs())
            };
            // After early returns a discrete output may differ on an event.
            let on_event = v.start.var_type() != VarType::Real
                && r.oracle.at_event(r.values(), o) != Some(false);
            assert!(
                equal || !m.exact && on_event,
                "{context}: {} = {got}, the FMI 2.0 instance has {want} ({m:?}, last step {:?})",
                v.name,
                r.last_step
            );
        }
    }

    // ---- refused everywhere ---------------------------------------------------------------

    /// Optional functions this FMU does not provide, status kinds it never has: refused in
    /// every state (by the reference table); FMI 3.0's Float32 and Binary functions fine for no
    /// value references where the setters are allowed, refused for one.
    pub fn refused(&mut self, which: Refused) -> Outcome {
        let c = self.fmu.c();
        let (vr, known) = (
            self.model().calculated().value_reference,
            self.model().input().value_reference,
        );
        let seed = 1.0;
        let v3 = self.version() == Version::Fmi3;
        if v3 && matches!(which, Refused::Float32 | Refused::Binary) {
            let setter = if matches!(which, Refused::Float32) {
                "fmi3SetFloat32"
            } else {
                "fmi3SetBinary"
            };
            let allowed = rule_of(Version::Fmi3, setter)
                .states
                .contains(&self.state());
            // SAFETY: no value references, no values.
            self.call(ok_if(allowed), || match which {
                Refused::Float32 => (setter.into(), unsafe {
                    fmi3::fmi3SetFloat32(c, null(), 0, null(), 0)
                }),
                _ => (setter.into(), unsafe {
                    fmi3::fmi3SetBinary(c, null(), 0, null(), null(), 0)
                }),
            });
            let kind = if matches!(which, Refused::Float32) {
                "Float32"
            } else {
                "Binary"
            };
            let function = if allowed {
                setter.to_string()
            } else {
                format!("fmi3Get{kind}")
            };
            // SAFETY: one value reference and one value.
            let status = self.call(
                error(&format!("this model has no {kind} variables")),
                || {
                    let status = unsafe {
                        match (which, allowed) {
                            (Refused::Float32, true) => fmi3::fmi3SetFloat32(c, &1, 1, &0.5, 1),
                            (Refused::Float32, false) => {
                                fmi3::fmi3GetFloat32(c, &1, 1, &mut 0.0, 1)
                            }
                            (_, true) => fmi3::fmi3SetBinary(c, &1, 1, &1, &[7u8].as_ptr(), 1),
                            (_, false) => fmi3::fmi3GetBinary(c, &1, 1, &mut 0, &mut null(), 1),
                        }
                    };
                    (function.clone(), status)
                },
            );
            return self.refuse_or(status, Outcome::Unchanged);
        }
        let time = self.reference.time;
        // SAFETY (every call): valid pointers of the announced lengths.
        let (function, call): (&str, Box<dyn Fn() -> i32>) = match (which, v3) {
            (Refused::DirectionalDerivative, false) => (
                "fmi2GetDirectionalDerivative",
                Box::new(move || {
                    fmi2::fmi2GetDirectionalDerivative(c, &vr, 1, &known, 1, &seed, &mut 0.0)
                }),
            ),
            (Refused::DirectionalDerivative, true) => (
                "fmi3GetDirectionalDerivative",
                Box::new(move || {
                    fmi3::fmi3GetDirectionalDerivative(c, &vr, 1, &known, 1, &seed, 1, &mut 0.0, 1)
                }),
            ),
            (Refused::AdjointDerivative, _) => (
                "fmi3GetAdjointDerivative",
                Box::new(move || {
                    fmi3::fmi3GetAdjointDerivative(c, &vr, 1, &known, 1, &seed, 1, &mut 0.0, 1)
                }),
            ),
            (Refused::InputDerivatives, _) => (
                "fmi2SetRealInputDerivatives",
                Box::new(move || fmi2::fmi2SetRealInputDerivatives(c, &known, 1, &1, &1.0)),
            ),
            (Refused::OutputDerivatives, false) => (
                "fmi2GetRealOutputDerivatives",
                Box::new(move || fmi2::fmi2GetRealOutputDerivatives(c, &vr, 1, &1, &mut 0.0)),
            ),
            (Refused::OutputDerivatives, true) => (
                "fmi3GetOutputDerivatives",
                Box::new(move || fmi3::fmi3GetOutputDerivatives(c, &vr, 1, &1, &mut 0.0, 1)),
            ),
            (Refused::CancelStep, _) => {
                ("fmi2CancelStep", Box::new(move || fmi2::fmi2CancelStep(c)))
            }
            (Refused::Status(kind), _) => (
                "fmi2GetStatus",
                Box::new(move || fmi2::fmi2GetStatus(c, kind, &mut 0)),
            ),
            (Refused::IntegerStatus(kind), _) => (
                "fmi2GetIntegerStatus",
                Box::new(move || fmi2::fmi2GetIntegerStatus(c, kind, &mut 0)),
            ),
            (Refused::StringStatus(kind), _) => (
                "fmi2GetStringStatus",
                Box::new(move || fmi2::fmi2GetStringStatus(c, kind, &mut null())),
            ),
            (Refused::Clock, _) => (
                "fmi3GetClock",
                Box::new(move || unsafe { fmi3::fmi3GetClock(c, &1, 1, &mut 0) }),
            ),
            (Refused::Interval, _) => (
                "fmi3GetIntervalDecimal",
                Box::new(move || fmi3::fmi3GetIntervalDecimal(c, &1, 1, &mut 0.0, &mut 0)),
            ),
            (Refused::Shift, _) => (
                "fmi3SetShiftDecimal",
                Box::new(move || fmi3::fmi3SetShiftDecimal(c, &1, 1, &0.5)),
            ),
            (Refused::VariableDependencies, _) => (
                "fmi3GetNumberOfVariableDependencies",
                Box::new(move || fmi3::fmi3GetNumberOfVariableDependencies(c, vr, &mut 0)),
            ),
            (Refused::ActivateModelPartition, _) => (
                "fmi3ActivateModelPartition",
                Box::new(move || fmi3::fmi3ActivateModelPartition(c, 1, time)),
            ),
            (Refused::Binary | Refused::Float32, _) => return Outcome::Unchanged,
        };
        let phrases = refusal(
            function,
            self.version(),
            self.model(),
            self.interface(),
            self.state(),
        )
        .unwrap_or_else(|| panic!("{function} is allowed"));
        self.call(Expect::Error(phrases), || (function.into(), call()));
        Outcome::Refused
    }

    /// FMI 2.0's fmi2GetRealStatus(fmi2LastSuccessfulTime) and fmi2GetBooleanStatus(fmi2Terminated):
    /// the master's clock, and never a request to terminate.
    pub fn status(&mut self, real: bool, kind: i32) -> Outcome {
        if self.version() == Version::Fmi3 {
            return Outcome::Unchanged;
        }
        let c = self.fmu.c();
        let wanted = if real {
            fmi2::fmi2LastSuccessfulTime
        } else {
            fmi2::fmi2Terminated
        };
        let function = if real {
            "GetRealStatus"
        } else {
            "GetBooleanStatus"
        };
        let expect = match self.by_rule(function) {
            Expect::Ok if kind != wanted => error("only fmi2LastSuccessfulTime (Real)"),
            other => other,
        };
        let (mut time, mut terminated) = (f64::NAN, -1);
        // SAFETY: valid out-pointers.
        let status = self.call(expect, || unsafe {
            if real {
                (
                    "fmi2GetRealStatus".into(),
                    fmi2::fmi2GetRealStatus(c, kind, &mut time),
                )
            } else {
                (
                    "fmi2GetBooleanStatus".into(),
                    fmi2::fmi2GetBooleanStatus(c, kind, &mut terminated),
                )
            }
        });
        if status == OK {
            let t = self.reference.time;
            if real {
                assert!(
                    (time - t).abs() <= 1e-9 * t.abs().max(1.0),
                    "{}: fmi2LastSuccessfulTime {time}, the master at {t}",
                    self.context
                );
            } else {
                assert_eq!(
                    terminated, 0,
                    "{}: the FMU never asks to terminate",
                    self.context
                );
            }
        }
        self.refuse_or(status, Outcome::Unchanged)
    }
}

/// Every FMI 2.0 row of the mirror, as an observation of the model (FMI 3.0-only rows NaN).
fn read_fmi2(
    mirror: &crate::common::Fmu,
    model: crate::common::variables::Model,
) -> crate::common::known::Observation {
    let mut rows = vec![f64::NAN; model.info.variables.len()];
    for ty in [VarType::Real, VarType::Integer, VarType::Boolean] {
        let refs = model.refs(Version::Fmi2, ty);
        let mut reals = vec![f64::NAN; refs.len()];
        let mut ints = vec![i32::MIN; refs.len()];
        // SAFETY: arrays of the announced lengths.
        let status = unsafe {
            match ty {
                VarType::Real => {
                    fmi2::fmi2GetReal(mirror.c, refs.as_ptr(), refs.len(), reals.as_mut_ptr())
                }
                VarType::Integer => {
                    fmi2::fmi2GetInteger(mirror.c, refs.as_ptr(), refs.len(), ints.as_mut_ptr())
                }
                _ => fmi2::fmi2GetBoolean(mirror.c, refs.as_ptr(), refs.len(), ints.as_mut_ptr()),
            }
        };
        assert_eq!(
            status,
            OK,
            "the FMI 2.0 mirror: {}",
            mirror.last_error_any()
        );
        for (i, vr) in refs.iter().enumerate() {
            let row = model
                .info
                .variables
                .iter()
                .position(|v| v.value_reference == *vr)
                .unwrap();
            rows[row] = if ty == VarType::Real {
                reals[i]
            } else {
                ints[i] as f64
            };
        }
    }
    crate::common::known::Observation {
        model,
        time: mirror.time(),
        rows,
        arrays: Vec::new(),
        x: None,
        z: None,
        dx: None,
        nominal: None,
    }
}
