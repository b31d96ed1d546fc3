//! Sequences written by hand, through the same reference model, on every served model: the
//! scenarios that the random sequences reach only now and then (the Model Exchange event loop
//! across a crossing and the time events; Co-Simulation through Event Mode with an FMU state
//! taken and restored in the middle of early returns), and the regressions they found.

use crate::common::blob::Damage;
use crate::common::reference::{interfaces, Interface};
use crate::common::variables::{Model, Version};
use crate::instance::Vector;
use crate::ops::{Count, Handle, Op, Pick, Size, States, StopTime, TimeValue, Value};
use crate::runner::Runner;
use gearpair::core::variables::VarType;

/// Every settable Real scalar of `model` at the same fraction `u` of its typical range.
fn all_reals_at(model: Model, version: Version, u: f64) -> Op {
    let n = model
        .rows(version)
        .filter(|v| v.start.var_type() == VarType::Real && v.is_stored() && v.dimensions.is_empty())
        .count();
    let list = (0..n)
        .map(|i| (Pick::Settable(i), Value::Typical(u)))
        .collect();
    Op::Set {
        ty: VarType::Real,
        list,
        extra_value: false,
    }
}

fn reals(list: &[(usize, f64)]) -> Op {
    let list = list
        .iter()
        .map(|&(i, u)| (Pick::Settable(i), Value::Typical(u)))
        .collect();
    Op::Set {
        ty: VarType::Real,
        list,
        extra_value: false,
    }
}

/// fmiXSetContinuousStates with these parts (GearPair's oracle reads the first three as x near
/// or on a contact boundary, v, the tangent vector; other models move their states with them).
fn states_at(parts: &[(u8, f64, f64)]) -> Op {
    let mut parts = parts.to_vec();
    parts.resize(8, (2, 0.0, 0.0));
    Op::SetStates {
        states: States { parts, bad: None },
        count: Count::Exact,
        null: false,
    }
}

fn vector(which: Vector) -> Op {
    Op::GetVector {
        which,
        count: Count::Exact,
        null: false,
    }
}

/// The event loop: x approaching the contact boundary b (1e-2 before it), past it with a
/// tangent vector too short (2^-10, an inconsistent region: an event is asked for), an event;
/// then on the boundary at the next time event, an event with a reinitialisation; FMI 3.0's
/// fmi3SetTime refused before the last event and back in time, non-Boolean arguments; the FMU
/// state of the start restored across all of it.
fn event_loop(version: Version, model: Model) -> Vec<Op> {
    let v3 = version == Version::Fmi3;
    let v = (0, 0.6, 0.0);
    let mut ops = vec![Op::Experiment {
        tolerance: None,
        start: 0.0,
        stop: StopTime::After(100.0),
    }];
    if !v3 {
        ops.push(Op::EnterInitializationMode);
    }
    ops.extend([
        all_reals_at(model, version, 0.6),
        vector(Vector::Derivatives),
        Op::ExitInitializationMode,
        Op::Update { null: false },
        Op::EnterContinuousTimeMode,
        Op::GetState(0),
        Op::SetTime(TimeValue::Ahead(1.0)),
        states_at(&[(8, 0.0, 0.0), v, (8, 0.0, 0.0)]),
        Op::Completed { null: false },
        Op::SetTime(TimeValue::Ahead(0.5)),
        states_at(&[
            (8, 0.75, 0.0),
            v,
            (0, 1.0 / 12.0, 1.0 / std::f64::consts::TAU),
        ]),
        Op::Completed { null: false },
        Op::EnterEventMode,
        Op::EnterEventMode,
        Op::Update { null: false },
        Op::EnterContinuousTimeMode,
        Op::SetTime(TimeValue::Span(0.0)),
        Op::SetTime(TimeValue::AtNextEvent(0)),
        states_at(&[(6, 0.6, 0.0), v, (8, 0.0, 0.0)]),
        Op::Completed { null: false },
        Op::EnterEventMode,
        Op::Update { null: true },
        Op::EvaluateDiscreteStates,
        reals(&[(0, 0.45), (1, 0.75), (2, 0.6)]),
        Op::Update { null: false },
        Op::EnterContinuousTimeMode,
        Op::SetTime(TimeValue::Ahead(0.5)),
        Op::Completed { null: false },
        Op::SetTime(TimeValue::Ahead(0.5)),
        Op::Completed { null: false },
        Op::SetTime(TimeValue::Ahead(-0.25)),
        Op::SetTime(TimeValue::Ahead(-0.4)),
        Op::NonBoolean {
            completed_step: true,
            byte: 2,
        },
        Op::GetNumbers,
        Op::SetTime(TimeValue::Ahead(2.0)),
        vector(Vector::Derivatives),
        Op::Get {
            ty: VarType::Real,
            refs: vec![Pick::OfType(0), Pick::OfType(5)],
            extra: 0,
        },
        Op::SetState(Handle::Slot(0)),
        Op::Terminate,
        vector(Vector::ContinuousStates),
        Op::Reset,
    ]);
    // (FMI 2.0 has none of FMI 3.0's extra calls.)
    ops.retain(|op| {
        v3 || !matches!(
            op,
            Op::EvaluateDiscreteStates | Op::NonBoolean { .. } | Op::GetNumbers
        )
    });
    ops
}

/// FMI 3.0 Co-Simulation: a structural parameter set in Configuration Mode; in Event Mode not
/// again, no fmi3EvaluateDiscreteStates, no Model Exchange numbers; steps with their early
/// returns; an FMU state taken and serialized in the middle, restored and deserialized later.
fn co_simulation() -> Vec<Op> {
    vec![
        Op::EnterConfigurationMode,
        Op::Set {
            ty: VarType::UInt64,
            list: vec![(Pick::Settable(0), Value::Typical(0.3))],
            extra_value: false,
        },
        Op::ExitConfigurationMode,
        Op::Experiment {
            tolerance: None,
            start: 0.0,
            stop: StopTime::After(200.0),
        },
        reals(&[(0, 0.4), (1, 0.4), (5, 0.7)]),
        Op::ExitInitializationMode,
        Op::EnterEventMode,
        Op::EvaluateDiscreteStates,
        Op::GetNumbers,
        Op::Update { null: false },
        Op::EnterStepMode,
        Op::NonBoolean {
            completed_step: false,
            byte: 255,
        },
        Op::StepTo {
            size: Size::Steps(2.5),
            events: true,
        },
        Op::DoStep {
            point: crate::ops::Point::Exact,
            size: Size::Steps(2.5),
            no_prior: false,
        },
        Op::GetState(0),
        Op::Serialize {
            slot: 0,
            short_buffer: false,
        },
        Op::StepTo {
            size: Size::ToGrid(60),
            events: false,
        },
        reals(&[(2, 0.8)]),
        Op::StepTo {
            size: Size::Steps(1.0),
            events: true,
        },
        Op::SetState(Handle::Slot(0)),
        Op::StepTo {
            size: Size::ToGrid(4),
            events: true,
        },
        Op::Deserialize {
            blob: 0,
            damage: Damage::None,
            slot: 1,
        },
        Op::SetState(Handle::Slot(1)),
        Op::Deserialize {
            blob: 1,
            damage: Damage::None,
            slot: 0,
        },
        Op::Terminate,
        Op::Reset,
    ]
}

#[test]
fn the_model_exchange_event_loop_by_hand() {
    let mut runs = 0;
    for version in [Version::Fmi2, Version::Fmi3] {
        for model in
            crate::sequenced().filter(|m| interfaces(version, *m).iter().any(|i| i.is_me()))
        {
            Runner::new(version, model, Interface::Me).run(&event_loop(version, model));
            runs += 1;
        }
    }
    crate::common::report("state_machine by hand", "Model Exchange event loops", runs);
}

#[test]
fn a_co_simulation_run_by_hand() {
    let mut runs = 0;
    for model in crate::sequenced() {
        for interface in interfaces(Version::Fmi3, model)
            .into_iter()
            .filter(|i| !i.is_me())
        {
            Runner::new(Version::Fmi3, model, interface).run(&co_simulation());
            runs += 1;
        }
    }
    crate::common::report("state_machine by hand", "FMI 3.0 Co-Simulation runs", runs);
}

/// The regressions below: an experiment from t = 0 without a stop time, in Co-Simulation
/// without Event Mode, with or without early returns.
fn from_zero() -> Op {
    Op::Experiment {
        tolerance: None,
        start: 0.0,
        stop: StopTime::Undefined,
    }
}

fn co_simulation_with(early_return: bool) -> Interface {
    Interface::Cs {
        event_mode: false,
        early_return,
    }
}

/// Found at random: eps near 1 at omega = 1 with Fm = 0 makes GearPair's contact branch
/// parametrically unstable (a damped Mathieu equation), and the motion grows past x's declared
/// range within 60 periods. The FMU refuses and undoes that step; the reference no longer
/// promises bounded outputs there.
#[test]
fn a_parametrically_unstable_contact_is_not_promised_bounded_outputs() {
    let past_stop = || Op::DoStep {
        point: crate::ops::Point::Exact,
        size: Size::PastStop,
        no_prior: false,
    };
    let ops = vec![
        from_zero(),
        Op::EnterInitializationMode,
        reals(&[(1, 0.9875624153542867)]), // eps
        Op::ExitInitializationMode,
        reals(&[(3, 0.0)]), // Fm
        past_stop(),
        past_stop(),
    ];
    Runner::new(
        Version::Fmi2,
        Model::named("GearPair"),
        co_simulation_with(false),
    )
    .run(&ops);
}

/// Found at random: a GearPairTorsional pinion fast enough that the stepSize no longer resolves
/// its mesh period. Without early returns the sub-step at t = 8e-6 is refused; with them every
/// sub-step was split at the tooth contacts into pieces shorter than the limit, and the same
/// interval passed. The limit is now on the grid's sub-step, however it is split, and the FMI 3.0
/// instance with early returns refuses the step as its FMI 2.0 mirror does.
#[test]
fn a_step_limit_does_not_depend_on_early_returns() {
    let ops = vec![
        from_zero(),
        // omega1, ea and rb1
        reals(&[
            (14, 0.5299812178174654),
            (8, 0.9786950742574226),
            (2, 0.6571536554599282),
        ]),
        Op::ExitInitializationMode,
        Op::StepTo {
            size: Size::SubSteps(12.5),
            events: false,
        },
    ];
    Runner::new(
        Version::Fmi3,
        Model::named("GearPairTorsional"),
        co_simulation_with(true),
    )
    .run(&ops);
}

/// Found at random: an FMI 3.0 set of Load's coulombTorque with coulombSpeed in one call, which
/// together keep the sub-step stable, was given to the FMI 2.0 mirror one value at a time, and
/// the mirror refused the first alone. The mirror now gets each type's values in one call.
#[test]
fn the_mirror_gets_values_that_are_checked_together_in_one_call() {
    let ops = vec![
        from_zero(),
        // stepSize, viscousCoefficient
        reals(&[(5, 0.7121947254254667), (3, 0.26770359647111663)]),
        Op::ExitInitializationMode,
        // coulombTorque, coulombSpeed
        reals(&[(1, 0.05297242510783058), (2, 0.9493695691882741)]),
        Op::StepTo {
            size: Size::SubSteps(1.0),
            events: false,
        },
    ];
    Runner::new(
        Version::Fmi3,
        Model::named("Load"),
        co_simulation_with(true),
    )
    .run(&ops);
}

/// Found at random: GearPairTorsional started at theta1 = -0.5 rad (in contact), its backlash
/// set to -0.0 after the start, a state taken, a step of 2.5 communication steps, the state
/// restored, and the same step again: the two steps differed in the last 12 or so bits. A zero
/// backlash switches the contact location off, and the change kept the location of the start
/// values while the restored state (a simulator built afresh) did not; a tunable change now
/// switches it (`Sim::update`).
#[test]
fn a_restored_torsional_state_repeats_its_step_bit_for_bit() {
    let step = || Op::DoStep {
        point: crate::ops::Point::Exact,
        size: Size::Steps(2.5),
        no_prior: false,
    };
    let ops = vec![
        from_zero(),
        Op::EnterInitializationMode,
        reals(&[(30, 0.0)]), // theta1 at the bottom of its typical range
        Op::ExitInitializationMode,
        Op::Set {
            ty: VarType::Real,
            list: vec![(Pick::Settable(7), Value::NegZero)], // backlash = -0.0
            extra_value: false,
        },
        Op::GetState(0),
        step(),
        Op::SetState(Handle::Slot(0)),
        step(),
    ];
    Runner::new(
        Version::Fmi2,
        Model::named("GearPairTorsional"),
        co_simulation_with(false),
    )
    .run(&ops);
}
