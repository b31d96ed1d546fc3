//! The calls of a random sequence, and their strategies. A call names variables and values
//! abstractly (`Pick`, `Value`): the runner resolves them against the model's table, so that one
//! strategy serves every model.

use crate::common::blob::{damage, Damage};
use crate::common::reference::Interface;
use crate::common::variables::Version;
use crate::instance::Vector;
use gearpair::core::variables::VarType;
use proptest::prelude::*;

pub const SLOTS: usize = 2;

/// A variable of the call.
#[derive(Clone, Copy, Debug)]
pub enum Pick {
    /// The i-th row of the call's type that is stored (parameters, inputs, initial conditions).
    Settable(usize),
    /// The i-th row of the call's type, calculated ones too.
    OfType(usize),
    /// The i-th row of any type (usually another than the call's).
    Any(usize),
    /// FMI 3.0's time, value reference 0.
    Time,
    /// A value reference no variable has.
    Unknown(u32),
}

/// A value to set, resolved for the variable.
#[derive(Clone, Copy, Debug)]
pub enum Value {
    /// In the variable's moderate range: fraction in [0, 1).
    Typical(f64),
    Min,
    Max,
    BelowMin,
    AboveMax,
    NegZero,
    NaN,
    Inf,
    NegInf,
}

#[derive(Clone, Copy, Debug)]
pub enum StopTime {
    Undefined,
    /// start + this many communication steps.
    After(f64),
    Before,
    NaN,
}

/// fmiXSetTime's argument.
#[derive(Clone, Copy, Debug)]
pub enum TimeValue {
    /// startTime + u·(the run's span).
    Span(f64),
    /// The current time + this many half communication steps.
    Ahead(f64),
    /// The last announced time event + k·1e-13·max(|t|, 1): the event, within rounding.
    AtNextEvent(i8),
    BeforeStart,
    NaN,
    Inf,
    NegInf,
}

/// Continuous states for fmiXSetContinuousStates: a selector and two fractions per state (the
/// model's oracle may read them its way), and perhaps one component NaN (0), inf (1), −inf (2).
#[derive(Clone, Debug)]
pub struct States {
    pub parts: Vec<(u8, f64, f64)>,
    pub bad: Option<(usize, u8)>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Count {
    Exact,
    Zero,
    Less,
    More,
}

impl Count {
    pub fn of(self, n: usize) -> usize {
        match self {
            Count::Exact => n,
            Count::Zero => 0,
            Count::Less => n.saturating_sub(1),
            Count::More => n + 1,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub enum Handle {
    Slot(usize),
    /// A handle that was freed earlier (its address may have been reused since).
    Stale(usize),
    /// A live state of another instance.
    Foreign,
    Garbage,
    Null,
}

/// fmiXDoStep's currentCommunicationPoint.
#[derive(Clone, Copy, Debug)]
pub enum Point {
    /// The master's clock.
    Exact,
    /// Off by 1e-12 relative: within rounding, accepted.
    Near(f64),
    /// Off by this much relative (≥ 1e-6): refused.
    Off(f64),
    NaN,
    Inf,
}

/// fmiXDoStep's communicationStepSize.
#[derive(Clone, Copy, Debug)]
pub enum Size {
    /// This many fixed sub-steps (or hundredths of a communication step).
    SubSteps(f64),
    /// To the grid point this many sub-steps after the next one.
    ToGrid(u32),
    /// This many communication steps.
    Steps(f64),
    /// So little past a grid point that the FMU takes it for rounding (a fraction of 1e-9
    /// sub-steps): accepted, and the master's clock moves on by that much.
    BelowGridResolution(f64),
    Smallest,
    PastStop,
    /// So large that it needs more sub-steps than one call may take.
    Huge,
    Bad(f64),
}

/// Optional functions this FMU does not provide, status kinds it never has, and the other
/// interface's functions: refused in every state.
#[derive(Clone, Copy, Debug)]
pub enum Refused {
    DirectionalDerivative,
    AdjointDerivative,
    InputDerivatives,
    OutputDerivatives,
    CancelStep,
    Status(i32),
    IntegerStatus(i32),
    StringStatus(i32),
    Clock,
    Interval,
    Shift,
    VariableDependencies,
    ActivateModelPartition,
    Binary,
    Float32,
}

#[derive(Clone, Debug)]
pub enum Op {
    /// FMI 2.0: fmi2SetupExperiment; FMI 3.0: fmi3EnterInitializationMode.
    Experiment {
        tolerance: Option<f64>,
        start: f64,
        stop: StopTime,
    },
    /// FMI 2.0.
    EnterInitializationMode,
    ExitInitializationMode,
    EnterConfigurationMode,
    ExitConfigurationMode,
    Terminate,
    Reset,
    Set {
        ty: VarType,
        list: Vec<(Pick, Value)>,
        extra_value: bool,
    },
    Get {
        ty: VarType,
        refs: Vec<Pick>,
        extra: i8,
    },
    SetString(usize),
    GetString(Vec<Pick>),
    SetDebugLogging {
        on: bool,
        categories: Vec<&'static str>,
    },
    GetState(usize),
    SetState(Handle),
    FreeState(Handle),
    StateSize(Handle),
    Serialize {
        slot: usize,
        short_buffer: bool,
    },
    Deserialize {
        blob: usize,
        damage: Damage,
        slot: usize,
    },
    EnterEventMode,
    Update {
        null: bool,
    },
    EvaluateDiscreteStates,
    EnterContinuousTimeMode,
    Completed {
        null: bool,
    },
    SetTime(TimeValue),
    SetStates {
        states: States,
        count: Count,
        null: bool,
    },
    GetVector {
        which: Vector,
        count: Count,
        null: bool,
    },
    GetNumbers,
    EnterStepMode,
    DoStep {
        point: Point,
        size: Size,
        no_prior: bool,
    },
    /// As an importer does (FMI 3.0): fmi3DoStep, and after each early return (through Event
    /// Mode if `events`) fmi3DoStep to the end again.
    StepTo {
        size: Size,
        events: bool,
    },
    /// fmi3CompletedIntegratorStep or fmi3DoStep with noSetFMUStatePriorToCurrentPoint a byte
    /// other than 0 and 1.
    NonBoolean {
        completed_step: bool,
        byte: u8,
    },
    Refused(Refused),
    /// FMI 2.0: fmi2GetRealStatus / fmi2GetBooleanStatus of a status kind.
    RealStatus(i32),
    BooleanStatus(i32),
}

// ---- strategies -------------------------------------------------------------------------------------

fn pick() -> impl Strategy<Value = Pick> {
    prop_oneof![
        12 => (0..64usize).prop_map(Pick::Settable),
        3 => (0..64usize).prop_map(Pick::OfType),
        1 => (0..64usize).prop_map(Pick::Any),
        1 => prop::sample::select(vec![0u32, 99_999, u32::MAX]).prop_map(Pick::Unknown),
        1 => Just(Pick::Time),
    ]
}

fn picks() -> impl Strategy<Value = Vec<Pick>> {
    prop::collection::vec(pick(), 0..4)
}

fn value() -> impl Strategy<Value = Value> {
    prop_oneof![
        14 => (0.0..1.0f64).prop_map(Value::Typical),
        1 => Just(Value::Min),
        1 => Just(Value::Max),
        1 => Just(Value::BelowMin),
        1 => Just(Value::AboveMax),
        1 => Just(Value::NegZero),
        1 => Just(Value::NaN),
        1 => Just(Value::Inf),
        1 => Just(Value::NegInf),
    ]
}

fn typical() -> impl Strategy<Value = Value> {
    (0.0..1.0f64).prop_map(Value::Typical)
}

fn handle() -> impl Strategy<Value = Handle> {
    prop_oneof![
        8 => (0..SLOTS).prop_map(Handle::Slot),
        2 => (0..8usize).prop_map(Handle::Stale),
        1 => Just(Handle::Foreign),
        1 => Just(Handle::Garbage),
        1 => Just(Handle::Null),
    ]
}

fn states() -> impl Strategy<Value = States> {
    let part = (any::<u8>(), 0.0..1.0f64, 0.0..1.0f64);
    let bad = prop_oneof![10 => Just(None), 1 => (0..8usize, 0..3u8).prop_map(Some)];
    (prop::collection::vec(part, 8), bad).prop_map(|(parts, bad)| States { parts, bad })
}

fn count() -> impl Strategy<Value = Count> {
    prop_oneof![
        12 => Just(Count::Exact),
        1 => Just(Count::Zero),
        1 => Just(Count::Less),
        1 => Just(Count::More),
    ]
}

fn vector() -> impl Strategy<Value = Vector> {
    prop::sample::select(vec![
        Vector::ContinuousStates,
        Vector::Derivatives,
        Vector::EventIndicators,
        Vector::Nominals,
    ])
}

fn time_value() -> impl Strategy<Value = TimeValue> {
    prop_oneof![
        6 => (0.0..1.0f64).prop_map(TimeValue::Span),
        6 => prop_oneof![(0.0..3.0f64), Just(0.0), Just(1e-9)].prop_map(TimeValue::Ahead),
        2 => (-2..=2i8).prop_map(TimeValue::AtNextEvent),
        1 => Just(TimeValue::BeforeStart),
        1 => Just(TimeValue::NaN),
        1 => Just(TimeValue::Inf),
        1 => Just(TimeValue::NegInf),
    ]
}

fn point() -> impl Strategy<Value = Point> {
    prop_oneof![
        20 => Just(Point::Exact),
        3 => prop::sample::select(vec![-1.0, 1.0]).prop_map(Point::Near),
        3 => prop::sample::select(vec![-1.0, -1e-3, -1e-6, 1e-6, 1e-3, 1.0]).prop_map(Point::Off),
        1 => Just(Point::NaN),
        1 => Just(Point::Inf),
    ]
}

pub fn size() -> impl Strategy<Value = Size> {
    prop_oneof![
        8 => (-3.0..2.6f64).prop_map(|e| Size::SubSteps(10f64.powf(e))),
        // Sizes that recur, so that steps get repeated from restored states.
        8 => prop::sample::select(vec![0.37, 1.0, 12.5, 200.0]).prop_map(Size::SubSteps),
        6 => prop::sample::select(vec![0u32, 4, 60]).prop_map(Size::ToGrid),
        6 => prop::sample::select(vec![0.37, 1.0, 2.5, 3.0]).prop_map(Size::Steps),
        2 => prop::sample::select(vec![2e-10, 5e-10, 9e-10]).prop_map(Size::BelowGridResolution),
        1 => Just(Size::Smallest),
        1 => Just(Size::PastStop),
        1 => Just(Size::Huge),
        3 => prop::sample::select(vec![0.0, -0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY]).prop_map(Size::Bad),
    ]
}

fn refused(version: Version) -> impl Strategy<Value = Refused> {
    let mut all = vec![Refused::DirectionalDerivative, Refused::OutputDerivatives];
    all.extend(match version {
        Version::Fmi2 => vec![
            Refused::InputDerivatives,
            Refused::CancelStep,
            Refused::Status(0),
            Refused::Status(3),
            Refused::IntegerStatus(2),
            Refused::StringStatus(1),
        ],
        Version::Fmi3 => vec![
            Refused::Binary,
            Refused::Float32,
            Refused::AdjointDerivative,
            Refused::Clock,
            Refused::Interval,
            Refused::Shift,
            Refused::VariableDependencies,
            Refused::ActivateModelPartition,
        ],
    });
    prop::sample::select(all)
}

fn experiment(version: Version) -> impl Strategy<Value = Op> {
    let tolerance = prop_oneof![
        4 => Just(None),
        2 => Just(Some(1e-6)),
        1 => prop::sample::select(vec![0.0, -1.0, f64::NAN]).prop_map(Some),
    ];
    let far = if version == Version::Fmi2 { 1e6 } else { 1e3 };
    let start = prop_oneof![
        8 => prop::sample::select(vec![0.0, 1.5, -3.0, far]),
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]),
    ];
    let stop = prop_oneof![
        6 => Just(StopTime::Undefined),
        4 => prop::sample::select(vec![0.0, 0.8, 16.0]).prop_map(StopTime::After),
        1 => Just(StopTime::Before),
        1 => Just(StopTime::NaN),
    ];
    (tolerance, start, stop).prop_map(|(tolerance, start, stop)| Op::Experiment {
        tolerance,
        start,
        stop,
    })
}

fn set(ty: VarType) -> impl Strategy<Value = Op> {
    (
        prop::collection::vec((pick(), value()), 0..4),
        prop::bool::weighted(0.05),
    )
        .prop_map(move |(list, extra_value)| Op::Set {
            ty,
            list,
            extra_value,
        })
}

fn get(ty: VarType) -> impl Strategy<Value = Op> {
    (picks(), prop::sample::select(vec![0i8, 0, 0, 1, -1])).prop_map(move |(refs, extra)| Op::Get {
        ty,
        refs,
        extra,
    })
}

/// The calls every version and interface has (each refused where it does not belong).
fn common_op(version: Version) -> BoxedStrategy<Op> {
    let category = prop::sample::select(vec![
        "logStatusError",
        "logStatusWarning",
        "logCalls",
        "logAll",
        "logEvents",
        "",
    ]);
    let v3 = version == Version::Fmi3;
    weighted(vec![
        (3, experiment(version).boxed()),
        (
            4,
            Just(if v3 {
                Op::EnterConfigurationMode
            } else {
                Op::EnterInitializationMode
            })
            .boxed(),
        ),
        (
            if v3 { 2 } else { 0 },
            Just(Op::ExitConfigurationMode).boxed(),
        ),
        (3, Just(Op::ExitInitializationMode).boxed()),
        (1, Just(Op::Terminate).boxed()),
        (1, Just(Op::Reset).boxed()),
        (8, set(VarType::Real).boxed()),
        (2, get(VarType::Real).boxed()),
        (3, set(VarType::Integer).boxed()),
        (1, get(VarType::Integer).boxed()),
        (2, set(VarType::Boolean).boxed()),
        (1, get(VarType::Boolean).boxed()),
        (if v3 { 3 } else { 0 }, set(VarType::UInt64).boxed()),
        (if v3 { 1 } else { 0 }, get(VarType::UInt64).boxed()),
        (1, (0..3usize).prop_map(Op::SetString).boxed()),
        (1, picks().prop_map(Op::GetString).boxed()),
        (
            1,
            (any::<bool>(), prop::collection::vec(category, 0..3))
                .prop_map(|(on, categories)| Op::SetDebugLogging { on, categories })
                .boxed(),
        ),
        (5, (0..SLOTS).prop_map(Op::GetState).boxed()),
        (5, handle().prop_map(Op::SetState).boxed()),
        (2, handle().prop_map(Op::FreeState).boxed()),
        (1, handle().prop_map(Op::StateSize).boxed()),
        (
            3,
            (0..SLOTS, prop::bool::weighted(0.2))
                .prop_map(|(slot, short_buffer)| Op::Serialize { slot, short_buffer })
                .boxed(),
        ),
        (
            3,
            (0..8usize, damage(), 0..SLOTS)
                .prop_map(|(blob, damage, slot)| Op::Deserialize { blob, damage, slot })
                .boxed(),
        ),
        (2, refused(version).prop_map(Op::Refused).boxed()),
        (
            if v3 { 0 } else { 1 },
            (0..4i32).prop_map(Op::RealStatus).boxed(),
        ),
        (
            if v3 { 0 } else { 1 },
            (0..4i32).prop_map(Op::BooleanStatus).boxed(),
        ),
    ])
}

/// A choice among the strategies of positive weight (a weight of 0 leaves one out).
fn weighted(options: Vec<(u32, BoxedStrategy<Op>)>) -> BoxedStrategy<Op> {
    let options: Vec<_> = options
        .into_iter()
        .filter(|(weight, _)| *weight > 0)
        .collect();
    proptest::strategy::Union::new_weighted(options).boxed()
}

fn non_boolean() -> impl Strategy<Value = Op> {
    (any::<bool>(), prop::sample::select(vec![2u8, 7, 128, 255])).prop_map(
        |(completed_step, byte)| Op::NonBoolean {
            completed_step,
            byte,
        },
    )
}

/// A call of an interface's own (or, rarely, of the other one).
fn op(version: Version, interface: Interface) -> BoxedStrategy<Op> {
    let v3 = if version == Version::Fmi3 { 1 } else { 0 };
    let (me, cs) = if interface.is_me() { (6, 1) } else { (1, 6) };
    weighted(vec![
        (14, common_op(version).boxed()),
        (me, Just(Op::EnterEventMode).boxed()),
        (
            me,
            prop::bool::weighted(0.1)
                .prop_map(|null| Op::Update { null })
                .boxed(),
        ),
        (v3, Just(Op::EvaluateDiscreteStates).boxed()),
        (me, Just(Op::EnterContinuousTimeMode).boxed()),
        (
            me,
            prop::bool::weighted(0.1)
                .prop_map(|null| Op::Completed { null })
                .boxed(),
        ),
        (me + 2, time_value().prop_map(Op::SetTime).boxed()),
        (
            me + 4,
            (states(), count(), prop::bool::weighted(0.05))
                .prop_map(|(states, count, null)| Op::SetStates {
                    states,
                    count,
                    null,
                })
                .boxed(),
        ),
        (
            me,
            (vector(), count(), prop::bool::weighted(0.1))
                .prop_map(|(which, count, null)| Op::GetVector { which, count, null })
                .boxed(),
        ),
        (v3, Just(Op::GetNumbers).boxed()),
        (v3, non_boolean().boxed()),
        (v3 * cs, Just(Op::EnterStepMode).boxed()),
        (
            3 * cs,
            (point(), size(), any::<bool>())
                .prop_map(|(point, size, no_prior)| Op::DoStep {
                    point,
                    size,
                    no_prior,
                })
                .boxed(),
        ),
        (
            v3 * cs,
            (size(), any::<bool>())
                .prop_map(|(size, events)| Op::StepTo { size, events })
                .boxed(),
        ),
    ])
}

/// A sequence's chunks: single calls; the event loop, an integrator step, an event with changes
/// (Model Exchange); steps and changes between them (Co-Simulation); save, change, restore (and
/// with a serialized state); save, step, restore, step again.
fn chunk(version: Version, interface: Interface) -> BoxedStrategy<Vec<Op>> {
    let single = op(version, interface).prop_map(|op| vec![op]);
    let replay = (
        0..SLOTS,
        prop::collection::vec(op(version, interface), 1..4),
    )
        .prop_map(|(slot, changes)| {
            let mut ops = vec![Op::GetState(slot)];
            ops.extend(changes);
            ops.push(Op::SetState(Handle::Slot(slot)));
            ops
        });
    let round_trip = (
        0..SLOTS,
        prop::collection::vec(op(version, interface), 1..4),
    )
        .prop_map(|(slot, changes)| {
            let other = (slot + 1) % SLOTS;
            let mut ops = vec![
                Op::GetState(slot),
                Op::Serialize {
                    slot,
                    short_buffer: false,
                },
            ];
            ops.extend(changes);
            ops.extend([
                Op::Deserialize {
                    blob: 0,
                    damage: Damage::None,
                    slot: other,
                },
                Op::SetState(Handle::Slot(other)),
            ]);
            ops
        });
    let changes = prop::collection::vec(
        (
            prop_oneof![4 => (0..64usize).prop_map(Pick::Settable), 1 => (0..8usize).prop_map(Pick::OfType)],
            typical(),
        ),
        1..4,
    );
    if interface.is_me() {
        let event_loop = any::<bool>().prop_map(|twice| {
            let mut ops = vec![Op::EnterEventMode, Op::Update { null: false }];
            if twice {
                ops.push(Op::Update { null: false });
            }
            ops.push(Op::EnterContinuousTimeMode);
            ops
        });
        let integrator_step =
            (prop_oneof![(0.0..2.0f64), Just(1e-9)], states()).prop_map(|(h, mut states)| {
                states.bad = None;
                vec![
                    Op::SetTime(TimeValue::Ahead(h)),
                    Op::SetStates {
                        states,
                        count: Count::Exact,
                        null: false,
                    },
                    Op::Completed { null: false },
                    Op::GetVector {
                        which: Vector::Derivatives,
                        count: Count::Exact,
                        null: false,
                    },
                    Op::GetVector {
                        which: Vector::EventIndicators,
                        count: Count::Exact,
                        null: false,
                    },
                ]
            });
        let with_changes = changes.prop_map(|list| {
            vec![
                Op::EnterEventMode,
                Op::Set {
                    ty: VarType::Real,
                    list,
                    extra_value: false,
                },
                Op::Update { null: false },
                Op::EnterContinuousTimeMode,
            ]
        });
        prop_oneof![14 => single, 3 => event_loop, 2 => with_changes, 4 => integrator_step, 2 => replay, 1 => round_trip].boxed()
    } else {
        let step = move || {
            (size(), any::<bool>()).prop_map(move |(size, events)| match version {
                Version::Fmi2 => Op::DoStep {
                    point: Point::Exact,
                    size,
                    no_prior: events,
                },
                Version::Fmi3 => Op::StepTo { size, events },
            })
        };
        let with_changes = (changes, step()).prop_map(|(list, step)| {
            vec![
                Op::Set {
                    ty: VarType::Real,
                    list,
                    extra_value: false,
                },
                step,
            ]
        });
        // Save, step, restore and repeat the step: the repeat must give the same values.
        let repeat = (0..SLOTS, step()).prop_map(|(slot, step)| {
            vec![
                Op::GetState(slot),
                step.clone(),
                Op::SetState(Handle::Slot(slot)),
                step,
            ]
        });
        prop_oneof![14 => single, 6 => step().prop_map(|s| vec![s]), 2 => with_changes, 2 => replay, 1 => repeat, 1 => round_trip].boxed()
    }
}

/// Most sequences start by bringing the instance into a running state (most FMI 3.0 ones with
/// structural parameters set, in Configuration Mode or Instantiated).
fn prelude(version: Version, interface: Interface) -> impl Strategy<Value = Vec<Op>> {
    let configure = prop_oneof![
        1 => Just(vec![]),
        2 => (0..8usize).prop_map(|i| vec![
            Op::EnterConfigurationMode,
            Op::Set { ty: VarType::UInt64, list: vec![(Pick::Settable(0), Value::Typical(i as f64 / 8.0))], extra_value: false },
            Op::ExitConfigurationMode,
        ]),
        1 => (0..8usize).prop_map(|i| vec![
            Op::Set { ty: VarType::UInt64, list: vec![(Pick::Settable(0), Value::Typical(i as f64 / 8.0))], extra_value: false },
        ]),
    ];
    let far = if version == Version::Fmi2 { 1e6 } else { 1e3 };
    let setup = (
        prop::sample::select(vec![0.0, 1.5, -3.0, far]),
        prop::sample::select(vec![StopTime::Undefined, StopTime::After(16.0)]),
    )
        .prop_map(|(start, stop)| Op::Experiment {
            tolerance: None,
            start,
            stop,
        });
    let sets = prop::collection::vec(((0..64usize).prop_map(Pick::Settable), typical()), 0..5)
        .prop_map(|list| Op::Set {
            ty: VarType::Real,
            list,
            extra_value: false,
        });
    (configure, setup, sets, 0..6u8).prop_map(move |(configure, setup, sets, depth)| {
        let mut ops = if version == Version::Fmi3 {
            configure
        } else {
            vec![]
        };
        if depth == 0 {
            return ops;
        }
        match version {
            Version::Fmi2 => ops.extend([setup, Op::EnterInitializationMode, sets]),
            Version::Fmi3 => ops.extend([setup, sets]),
        }
        if depth == 1 {
            return ops;
        }
        ops.push(Op::ExitInitializationMode);
        if depth == 2 {
            return ops;
        }
        if interface.is_me() {
            ops.extend([Op::Update { null: false }, Op::EnterContinuousTimeMode]);
        } else if interface.event_mode() {
            ops.extend([Op::Update { null: false }, Op::EnterStepMode]);
        }
        ops
    })
}

/// A sequence: a prelude and up to 24 chunks (FMI 2.0: 26, 36 in Model Exchange), about 25
/// calls (FMI 2.0 Model Exchange 50).
pub fn sequence(version: Version, interface: Interface) -> impl Strategy<Value = Vec<Op>> {
    let chunks = match (version, interface.is_me()) {
        (Version::Fmi2, true) => 36,
        (Version::Fmi2, false) => 26,
        _ => 24,
    };
    (
        prelude(version, interface),
        prop::collection::vec(chunk(version, interface), 1..=chunks),
    )
        .prop_map(|(mut ops, chunks)| {
            ops.extend(chunks.into_iter().flatten());
            ops
        })
}
