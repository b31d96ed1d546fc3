//! GearPair's own behaviour through the C ABI, beyond what every model shares (the registry-driven
//! suites check that): the tangent vector of its Lyapunov estimate in Model Exchange (FMI 2.0
//! and 3.0), and the Poincaré record of the Co-Simulation steps of GearPairEnsemble (FMI 3.0,
//! its lanes GearPairs), each a deviation these tests found, now a regression test.
//!
//! SAFETY (every `unsafe` block below): an exported function called on a live instance, with
//! pointers to live locals of at least the announced lengths.

mod common;

use common::fmi3::{Fmu3, ERROR, OK};
use common::gear_pair::{self, PERIOD};
use common::reference::{Interface, State, CS};
use common::variables::Model;
use common::Fmu;
use gearpair::ffi::{fmi2::*, fmi3::*};

/// An FMI 2.0 Model Exchange instance in Continuous-Time Mode (states set off the start).
fn continuous() -> Fmu {
    Fmu::prepared(gear_pair::model(), Interface::Me, State::Continuous)
}

fn set_states(fmu: &Fmu, x: &[f64]) -> fmi2Status {
    unsafe { fmi2SetContinuousStates(fmu.c, x.as_ptr(), x.len()) }
}

/// No Fatal, finite states and outputs, and its own FMU state restorable.
fn assert_sound(fmu: &Fmu, what: &str) {
    let log = fmu.log.lock().unwrap().clone();
    assert!(
        log.iter().all(|(s, _, _)| *s != 4),
        "{what}: fmi2Fatal: {log:?}"
    );
    assert!(
        fmu.continuous_states().iter().all(|v| v.is_finite()),
        "{what}"
    );
    for vr in [gear_pair::X, gear_pair::V, 14, 15, gear_pair::LYAPUNOV] {
        assert!(fmu.real(vr).is_finite(), "{what}: value reference {vr}");
    }
    let blob = common::blob::bytes(&fmu.serialized_state());
    assert_eq!(
        fmu.deserialize(&blob).0,
        0,
        "{what}: its own FMU state is refused: {}",
        fmu.last_error_any()
    );
}

/// `value` scaled by a power of two into [1, 2) (exact: halving and doubling lose nothing here).
fn significand(value: f64) -> f64 {
    let mut m = value.abs();
    while m >= 2.0 {
        m /= 2.0;
    }
    while m != 0.0 && m < 1.0 {
        m *= 2.0;
    }
    m.copysign(value)
}

/// The event loop after an integrator step that left the tangent vector at `tangent`: the
/// renormalisation event gives a finite tangent vector of norm in [1, 2), the direction kept
/// bit for bit, and a sound instance.
fn event_with_tangent(tangent: [f64; 2]) {
    let fmu = continuous();
    let what = format!("tangent {tangent:?}");
    let status = set_states(&fmu, &[0.8, -0.1, tangent[0], tangent[1]]);
    assert_eq!(status, 0, "{what}: {}", fmu.last_error_any());
    assert_eq!(fmi2SetTime(fmu.c, 2.0 * fmu.model.step()), 0);
    assert_eq!(
        fmu.completed_integrator_step(),
        (0, 1),
        "{what}: renormalisation is asked for"
    );
    assert_eq!(fmi2EnterEventMode(fmu.c), 0);
    let (status, info) = fmu.new_discrete_states();
    assert_eq!(status, 0, "{what}: {}", fmu.last_error_any());
    assert_eq!(info.valuesOfContinuousStatesChanged, 1, "{what}");
    let x = fmu.continuous_states();
    let norm = x[2].hypot(x[3]);
    assert!((1.0..2.0).contains(&norm), "{what}: renormalised to {x:?}");
    for (after, before) in [(x[2], tangent[0]), (x[3], tangent[1])] {
        assert_eq!(significand(after), significand(before), "{what}: {x:?}");
    }
    assert_sound(&fmu, &what);
}

/// Found by these tests: a zero tangent vector was accepted, and the renormalisation event then
/// panicked (the exponent of log2(0)) and made the instance Fatal. Now fmi2SetContinuousStates
/// refuses it and changes nothing.
#[test]
fn a_zero_tangent_vector_is_refused() {
    let fmu = continuous();
    let before = fmu.continuous_states();
    assert_eq!(set_states(&fmu, &[0.8, -0.1, 0.0, 0.0]), 3);
    let message = fmu.last_error_any();
    assert!(
        message.starts_with("fmi2SetContinuousStates: ") && message.contains("has no direction"),
        "{message}"
    );
    assert_eq!(fmu.continuous_states(), before);
    assert_sound(&fmu, "after the refusal");
}

/// Found by these tests: a subnormal tangent vector was "renormalised" by 2^1030 = inf. Now the
/// factor is applied in two exact halves.
#[test]
fn a_subnormal_tangent_vector_is_renormalised_to_finite_values() {
    event_with_tangent([1e-310, 0.0]);
    event_with_tangent([5e-324, 0.0]);
    event_with_tangent([-3e-320, 2e-321]);
}

/// Found by these tests: a tangent vector whose norm overflows was renormalised to (0, 0). Now it
/// is refused; the largest one whose norm is finite is renormalised.
#[test]
fn a_tangent_vector_whose_norm_overflows_is_refused() {
    let fmu = continuous();
    assert_eq!(set_states(&fmu, &[0.8, -0.1, f64::MAX, f64::MAX]), 3);
    assert!(
        fmu.last_error_any().contains("overflows"),
        "{}",
        fmu.last_error_any()
    );
    event_with_tangent([f64::MAX, 0.0]);
    event_with_tangent([1e300, -1e300]);
}

/// The same refusals in FMI 3.0, through fmi3SetContinuousStates and (the states set with
/// fmi3SetFloat64 in Event and Continuous-Time Mode) fmi3SetFloat64; nothing changes.
#[test]
fn fmi3_refuses_tangent_vectors_without_direction_or_finite_norm() {
    let no_direction = "the tangent vector is zero and has no direction";
    for state in [State::Event, State::Continuous] {
        let f = Fmu3::prepared(gear_pair::model(), Interface::Me, state);
        let before = f.observe(state);
        let refused = |function: &str, phrase: &str, status: fmi3Status| {
            let message = f.last_message();
            assert_eq!(status, ERROR, "{state:?} {function}: {message}");
            assert!(
                message.starts_with(&format!("{function}: ")) && message.contains(phrase),
                "{message}"
            );
        };
        let zero = [0.1, 0.0, -0.0];
        refused("fmi3SetFloat64", no_direction, unsafe {
            fmi3SetFloat64(f.c, [12, 20, 21].as_ptr(), 3, zero.as_ptr(), 3)
        });
        let huge = [f64::MAX, -f64::MAX];
        refused("fmi3SetFloat64", "the norm of the tangent vector", unsafe {
            fmi3SetFloat64(f.c, [20, 21].as_ptr(), 2, huge.as_ptr(), 2)
        });
        if state == State::Continuous {
            let x = [0.1, 0.2, 0.0, 0.0];
            refused("fmi3SetContinuousStates", no_direction, unsafe {
                fmi3SetContinuousStates(f.c, x.as_ptr(), 4)
            });
        }
        assert_eq!(f.observe(state), before, "{state:?}");
    }
}

/// GearPairEnsemble (FMI 3.0 Co-Simulation only; GearPair's FMI 3.0 FMU has no Poincaré arrays):
/// its value references by name, and an instance with `lanes` lanes recording at most
/// `capacity` mesh-period ends per lane, initialized at t = 0.
struct Ensemble {
    f: Fmu3,
    lanes: usize,
    capacity: usize,
}

impl Ensemble {
    fn vr(name: &str) -> u32 {
        Model::named("GearPairEnsemble")
            .var_named(name)
            .value_reference
    }

    fn new(lanes: u64, capacity: u64) -> Ensemble {
        Ensemble::sampling(lanes, capacity, 1)
    }

    /// With `samples` records per mesh period (samplesPerPeriod).
    fn sampling(lanes: u64, capacity: u64, samples: u64) -> Ensemble {
        let f = Fmu3::new(Model::named("GearPairEnsemble"), CS);
        unsafe {
            let refs = ["lanes", "poincareCapacity", "samplesPerPeriod"].map(Ensemble::vr);
            let values = [lanes, capacity, samples];
            assert_eq!(fmi3SetUInt64(f.c, refs.as_ptr(), 3, values.as_ptr(), 3), OK);
            assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi3ExitInitializationMode(f.c), OK, "{}", f.last_message());
        }
        Ensemble {
            f,
            lanes: lanes as usize,
            capacity: capacity as usize,
        }
    }

    fn counts(&self) -> Vec<i32> {
        let mut counts = vec![-1; self.lanes];
        let vr = Ensemble::vr("poincareCount");
        let status = unsafe { fmi3GetInt32(self.f.c, &vr, 1, counts.as_mut_ptr(), self.lanes) };
        assert_eq!(status, OK, "{}", self.f.last_message());
        counts
    }

    /// The records of these arrays, one after the other, each lanes x capacity (row-major).
    fn records(&self, names: &[&str]) -> Vec<f64> {
        let refs: Vec<u32> = names.iter().map(|n| Ensemble::vr(n)).collect();
        let n = names.len() * self.lanes * self.capacity;
        let mut values = vec![f64::NAN; n];
        let status =
            unsafe { fmi3GetFloat64(self.f.c, refs.as_ptr(), refs.len(), values.as_mut_ptr(), n) };
        assert_eq!(status, OK, "{}", self.f.last_message());
        values
    }
}

const RECORDS: [&str; 4] = [
    "poincareTime",
    "poincareX",
    "poincareV",
    "poincareLyapunovSum",
];

/// The structural parameters size GearPairEnsemble's Poincaré arrays (lanes x
/// poincareCapacity), and a Co-Simulation step over three and a half mesh periods records their
/// ends in each lane, oldest first, zeros after them, in all four arrays; a lane's point is
/// GearPair's state at that time, bit for bit (the ensemble's documented promise).
#[test]
fn the_ensemble_poincare_arrays_record_the_mesh_period_ends() {
    let e = Ensemble::new(2, 5);
    assert_eq!(e.f.values_in(&[Ensemble::vr("poincareTime")]), 10);
    assert_eq!(e.f.step(0.0, 3.5 * PERIOD).status, OK);
    assert_eq!(e.counts(), vec![3, 3]);
    let all = e.records(&RECORDS);
    let lane = |array: usize, lane: usize| &all[(array * 2 + lane) * 5..][..5];
    let times = [PERIOD, 2.0 * PERIOD, 3.0 * PERIOD, 0.0, 0.0];
    for l in 0..2 {
        assert_eq!(lane(0, l), times, "lane {l}: poincareTime");
        for (array, name) in RECORDS.iter().enumerate().skip(1) {
            assert_eq!(lane(array, l)[3..], [0.0, 0.0], "lane {l}: {name}");
        }
    }
    // Both lanes start from GearPair's start values: the same points, those of a GearPair
    // stepped to each period end.
    let single = Fmu3::new(gear_pair::model(), CS);
    assert_eq!(
        fmi3EnterInitializationMode(single.c, 0, 0.0, 0.0, 0, 0.0),
        OK
    );
    assert_eq!(fmi3ExitInitializationMode(single.c), OK);
    for k in 0..3 {
        assert_eq!(single.step(k as f64 * PERIOD, PERIOD).status, OK);
        for l in 0..2 {
            assert_eq!(
                (lane(1, l)[k].to_bits(), lane(2, l)[k].to_bits()),
                (
                    single.f64(gear_pair::X).to_bits(),
                    single.f64(gear_pair::V).to_bits()
                ),
                "lane {l}, period end {}",
                k + 1
            );
        }
    }
}

/// samplesPerPeriod = 50 records every fourth of the 200 sub-steps: one step over two and a half
/// mesh periods records 125 points per lane, each GearPair's state stepped by T/50 to that time
/// bit for bit, every 50th at a period's end exactly; a serialized state keeps the samples; 7,
/// which does not divide 200, is refused at the end of initialization with its name.
#[test]
fn samples_per_period_records_a_time_history_in_one_step() {
    let (samples, capacity) = (50, 200);
    let e = Ensemble::sampling(2, capacity as u64, samples as u64);
    assert_eq!(e.f.step(0.0, 2.5 * PERIOD).status, OK);
    assert_eq!(e.counts(), vec![125, 125]);
    let all = e.records(&RECORDS);
    let lane = |array: usize, lane: usize| &all[(array * 2 + lane) * capacity..][..capacity];
    let single = Fmu3::new(gear_pair::model(), CS);
    assert_eq!(
        fmi3EnterInitializationMode(single.c, 0, 0.0, 0.0, 0, 0.0),
        OK
    );
    assert_eq!(fmi3ExitInitializationMode(single.c), OK);
    let dt = PERIOD / samples as f64;
    for k in 0..125 {
        assert_eq!(single.step(k as f64 * dt, dt).status, OK);
        let t = (k + 1) as f64 * dt;
        for l in 0..2 {
            assert!(
                (lane(0, l)[k] - t).abs() <= 1e-12 * t,
                "lane {l}, record {k}"
            );
            assert_eq!(
                (lane(1, l)[k].to_bits(), lane(2, l)[k].to_bits()),
                (
                    single.f64(gear_pair::X).to_bits(),
                    single.f64(gear_pair::V).to_bits()
                ),
                "lane {l}, record {k}"
            );
        }
    }
    assert_eq!((lane(0, 1)[49], lane(0, 1)[99]), (PERIOD, 2.0 * PERIOD));
    assert_eq!(lane(0, 0)[125..], vec![0.0; capacity - 125][..]);
    // A serialized state keeps its samples: restored into an instance recording period ends,
    // the next step records as the saving one's does.
    let blob = e.f.serialized();
    let target = Ensemble::new(2, capacity as u64);
    assert_eq!(
        target.f.restore_serialized(&blob),
        OK,
        "{}",
        target.f.last_message()
    );
    assert_eq!(target.f.u64(Ensemble::vr("samplesPerPeriod")), 50);
    let after = [&e, &target].map(|x| {
        assert_eq!(x.f.step(2.5 * PERIOD, PERIOD).status, OK);
        (
            x.counts(),
            x.records(&RECORDS)
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
        )
    });
    assert_eq!(after[0], after[1]);
    assert_eq!(after[0].0, vec![50, 50]);
    // Not a divisor of stepsPerPeriod: refused when initialization ends, naming the value.
    let f = Fmu3::new(Model::named("GearPairEnsemble"), CS);
    let vr = Ensemble::vr("samplesPerPeriod");
    // SAFETY: one value reference and one value.
    assert_eq!(unsafe { fmi3SetUInt64(f.c, &vr, 1, &7, 1) }, OK);
    assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi3ExitInitializationMode(f.c), ERROR);
    let message = f.last_message();
    assert!(
        message.contains("samplesPerPeriod = 7") && message.contains("200"),
        "{message}"
    );
}

/// As a single instance's (`state_machine::regressions`): after a short step moved the time off
/// the sub-step grid by less than its snap, the next step ends on the grid point within rounding
/// of its target, and the ensemble reports the target; a serialized state keeps it, and the
/// restored ensemble's next step ends where the saving one's does, with the same records.
#[test]
fn an_ensemble_step_ends_at_its_target_after_a_step_below_the_grid_resolution() {
    let sub_step = PERIOD / 200.0;
    let source = Ensemble::new(2, 5);
    let mut t = 0.0;
    for h in [12.5 * sub_step, 2e-10 * sub_step, 12.5 * sub_step] {
        let r = source.f.step(t, h);
        assert_eq!(r.status, OK, "{}", source.f.last_message());
        let target = t + h;
        assert!(
            (r.last_successful_time - target).abs() <= 1e-12 * target,
            "the step from {t} by {h:e} ended at {}",
            r.last_successful_time
        );
        t = r.last_successful_time;
    }
    assert_eq!(source.f.time().to_bits(), t.to_bits());
    let blob = source.f.serialized();
    let target = Ensemble::new(2, 5);
    let status = target.f.restore_serialized(&blob);
    assert_eq!(status, OK, "{}", target.f.last_message());
    assert_eq!(target.f.time().to_bits(), t.to_bits());
    let ends = [&source, &target].map(|e| {
        let r = e.f.step(t, 3.25 * PERIOD);
        assert_eq!(r.status, OK, "{}", e.f.last_message());
        let bits: Vec<u64> = e.records(&RECORDS).iter().map(|x| x.to_bits()).collect();
        (r.last_successful_time.to_bits(), bits)
    });
    assert_eq!(ends[0], ends[1]);
}

/// Found by these tests (on GearPair's FMI 3.0 arrays, before they moved to the ensemble):
/// poincareCapacity is "the most mesh-period ends one step records", but fmi3SetFMUState reused
/// the Co-Simulation simulator when its grid settings matched, with the Poincaré record of the
/// capacity it was started with: a state with capacity 3 restored into an instance started with
/// 1000 recorded poincareCount = 10 > poincareCapacity = 3 points over 10 mesh periods, the
/// first three instead of the last three; 1000 restored into 3 recorded only 3. The restored
/// instance must record what the saving one records, lanes and capacity included.
#[test]
fn a_restored_ensemble_state_keeps_its_poincare_capacity() {
    let started = |lanes: u64, capacity: u64| {
        let e = Ensemble::new(lanes, capacity);
        assert_eq!(e.f.step(0.0, 0.5).status, OK);
        e
    };
    for ((lanes, saved), (running_lanes, running)) in
        [((2, 3), (1, 1000)), ((1, 1000), (3, 3)), ((2, 5), (2, 5))]
    {
        let source = started(lanes, saved);
        let blob = source.f.serialized();
        let mut target = started(running_lanes, running);
        assert_eq!(target.f.restore_serialized(&blob), OK);
        let what = format!("saved ({lanes}, {saved}) into ({running_lanes}, {running})");
        assert_eq!(
            (
                target.f.u64(Ensemble::vr("lanes")),
                target.f.u64(Ensemble::vr("poincareCapacity"))
            ),
            (lanes, saved),
            "{what}"
        );
        (target.lanes, target.capacity) = (lanes as usize, saved as usize);
        for e in [&source, &target] {
            assert_eq!(e.f.step(0.5, 10.0 * PERIOD).status, OK, "{what}");
        }
        let counts = source.counts();
        assert_eq!(counts, vec![10.min(saved as i32); lanes as usize], "{what}");
        assert_eq!(target.counts(), counts, "{what}: poincareCount");
        let times = source.records(&RECORDS[..1]);
        assert_eq!(target.records(&RECORDS[..1]), times, "{what}: poincareTime");
        // The last ones: the tenth period end is the last recorded.
        assert_eq!(times[counts[0] as usize - 1], 10.0 * PERIOD, "{what}");
    }
}

/// The tangent vector of the initial condition is a unit vector (the Lyapunov estimate starts
/// from a log-norm of 0).
#[test]
fn the_initial_tangent_vector_is_a_unit_vector() {
    let fmu = Fmu::of(gear_pair::model(), Interface::Me);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    let x = fmu.continuous_states();
    assert!(
        (x[2].hypot(x[3]) - 1.0).abs() < 1e-15,
        "initial tangent {x:?}"
    );
}

/// The RK4 stability decision of the reference model (`gear_pair::rk4_stable`) is the FMU's:
/// at the default xi and eps, fmi2ExitInitializationMode refuses exactly the stepsPerPeriod for
/// which it is unstable (1: h = 2π), and takes 3, the FMU's advice for the default values.
#[test]
fn the_rk4_stability_of_the_reference_is_the_fmus() {
    let model = gear_pair::model();
    let default = |name| common::variables::start(model.var_named(name));
    let (xi, eps, omega) = (default("xi"), default("eps"), default("omega"));
    assert!(!gear_pair::rk4_stable(PERIOD / omega, xi, eps), "h = 2π");
    assert!(
        gear_pair::rk4_stable(PERIOD / (3.0 * omega), xi, eps),
        "h = 2π/3"
    );
    for n in 1..=6 {
        let fmu = Fmu::of(model, CS);
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        assert_eq!(
            unsafe { fmi2SetInteger(fmu.c, &gear_pair::STEPS_PER_PERIOD, 1, &n) },
            0
        );
        let stable = gear_pair::rk4_stable(PERIOD / (n as f64 * omega), xi, eps);
        let status = fmi2ExitInitializationMode(fmu.c);
        assert_eq!(
            status == 0,
            stable,
            "stepsPerPeriod {n}: {}",
            fmu.last_error_any()
        );
    }
}

/// After fmi2DoStep(t, h) returned fmi2OK the instance is at t + h, so the master's next
/// communication point t + h must be accepted, also for a step shorter than the FMU's grid
/// snapping (1e-9 sub-steps), which matters when a sub-step is longer than 1.
#[test]
fn an_accepted_step_advances_the_time_by_its_size() {
    let fmu = Fmu::of(gear_pair::model(), CS);
    // stepsPerPeriod = 3: the longest stable sub-step, 2π/3; steps of 2e-10 sub-steps.
    let h = 2e-10 * PERIOD / 3.0;
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(
        unsafe { fmi2SetInteger(fmu.c, &gear_pair::STEPS_PER_PERIOD, 1, &3) },
        0
    );
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    assert_eq!(fmu.step(0.0, h), 0);
    let t = fmu.time();
    assert_eq!(
        fmu.step(h, 1.0),
        0,
        "the FMU is at t = {t} after a step to {h}: {}",
        fmu.last_error_any()
    );
}

/// FMI 2.0's refusal of a start time that cannot resolve the sub-step (every model's, see the
/// state_machine suite) also where ω·startTime overflows: omega set first (finite outputs at
/// the default start time), then startTime = 1e303.
#[test]
fn a_start_time_where_the_phase_overflows_is_refused_at_the_end_of_initialization() {
    let fmu = Fmu::of(gear_pair::model(), CS);
    assert_eq!(fmu.set_real(gear_pair::OMEGA, 1e6), 0);
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 1e303, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 3);
    let message = fmu.last_error();
    assert!(
        common::says(&message, "fmi2ExitInitializationMode: …cannot resolve"),
        "{message}"
    );
    assert_eq!(
        fmu.set_real(gear_pair::OMEGA, 1.0),
        0,
        "still in initialization mode"
    );
    assert_eq!(
        fmi2ExitInitializationMode(fmu.c),
        3,
        "1e303 is still too far"
    );
    assert_eq!(fmi2Reset(fmu.c), 0);
    assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 1e6, 0, 0.0), 0);
    assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
    assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
    assert_eq!(fmu.step(1e6, 1.0), 0);
    assert!(fmu.real(14).is_finite(), "a is finite");
}

/// What the Co-Simulation comparison of the random sequences relies on, on one case: steps with
/// early returns at the located contact changes (here also from an off-grid communication point)
/// end where the same steps without early returns end, with the same values to the last bits
/// (the step without them splits its sub-steps at the same crossings; the stops change a rounding
/// here and there).
#[test]
fn early_returns_change_results_in_the_last_bits_at_most() {
    let model = gear_pair::model();
    let make = |early_return| {
        let f = Fmu3::new(
            model,
            Interface::Cs {
                event_mode: false,
                early_return,
            },
        );
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, -3.0, 0, 0.0), OK);
        assert_eq!(f.set_f64(model.var_named("Fm").value_reference, -0.5), OK);
        assert_eq!(
            unsafe { fmi3SetInt32(f.c, &gear_pair::STEPS_PER_PERIOD, 1, &20, 1) },
            OK
        );
        assert_eq!(fmi3ExitInitializationMode(f.c), OK);
        f
    };
    let step_to = |f: &Fmu3, target: f64| {
        let mut returns = 0;
        loop {
            let t = f.time();
            let r = f.step(t, target - t);
            assert_eq!(r.status, OK, "{}", f.last_message());
            if r.early_return == 0 {
                return returns;
            }
            returns += 1;
        }
    };
    let (early, plain) = (make(true), make(false));
    let h = PERIOD / 20.0;
    let off_grid = -3.0 + 1.37 * PERIOD;
    let grid = -3.0 + (((off_grid + 3.0) / h).floor() + 1.0) * h;
    let mut returns = 0;
    for target in [-3.0 + 0.37 * PERIOD, off_grid, grid] {
        returns += step_to(&early, target);
        assert_eq!(step_to(&plain, target), 0);
        assert_eq!(early.time().to_bits(), plain.time().to_bits());
        for name in ["x", "v", "lyapunov", "tangentX", "tangentV"] {
            let vr = model.var_named(name).value_reference;
            let (a, b) = (early.f64(vr), plain.f64(vr));
            assert!(
                (a - b).abs() <= 1e-14 * b.abs(),
                "{name} at {target}: {a} vs {b}"
            );
        }
    }
    assert!(returns >= 3, "{returns} early returns");
}

/// Found by these tests: a Co-Simulation step refused because an output left its declared range
/// was undone, but the state-transition matrix then read as the identity (the records of the
/// last step were cleared with it), so the refused call changed what can be read. A refused
/// step changes nothing (docs/FMU.md): the matrix is still that of the step before.
#[test]
fn an_undone_step_keeps_the_records_of_the_step_before() {
    let model = gear_pair::model();
    let stm: Vec<u32> = ["stmXX", "stmXV", "stmVX", "stmVV"]
        .map(|n| model.var_named(n).value_reference)
        .to_vec();
    let f = Fmu3::new(model, CS);
    assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi3ExitInitializationMode(f.c), OK);
    assert_eq!(f.step(0.0, 0.25 * PERIOD).status, OK);
    let read = || {
        stm.iter()
            .map(|&vr| f.f64(vr).to_bits())
            .collect::<Vec<_>>()
    };
    let before = read();
    assert_ne!(
        before,
        [1.0, 0.0, 0.0, 1.0].map(f64::to_bits),
        "a step was taken"
    );
    let fext = model.var_named("Fext");
    assert_eq!(f.set_f64(fext.value_reference, fext.min.unwrap()), OK);
    let t = f.time();
    let r = f.step(t, 0.37 * PERIOD);
    assert_eq!(r.status, ERROR, "Fext at its minimum drives x out of range");
    assert!(f.last_message().contains("undone"), "{}", f.last_message());
    assert_eq!(f.time().to_bits(), t.to_bits());
    assert_eq!(
        read(),
        before,
        "the state-transition matrix of the step before"
    );
}

/// lanes (at most 100000) and poincareCapacity (at most 1e6) were each accepted at their
/// maximum, together asking for Poincaré arrays of 1e11 values (about 2.4 TB reserved when
/// initialization ended: the host process aborted). Their product is bounded: the set is
/// refused, names a capacity that fits, that capacity is accepted, and the instance is unchanged.
#[test]
fn lanes_times_poincare_capacity_is_bounded() {
    let f = Fmu3::new(Model::named("GearPairEnsemble"), CS);
    let refs = [Ensemble::vr("lanes"), Ensemble::vr("poincareCapacity")];
    let set = |lanes: u64, capacity: u64| unsafe {
        fmi3SetUInt64(f.c, refs.as_ptr(), 2, [lanes, capacity].as_ptr(), 2)
    };
    assert_eq!(set(100_000, 1_000_000), 3);
    let message = f.last_message();
    assert!(
        message.contains("lower poincareCapacity to at most 100"),
        "{message}"
    );
    assert_eq!(f.u64(refs[0]), 64, "lanes unchanged");
    assert_eq!(f.u64(refs[1]), 1000, "poincareCapacity unchanged");
    assert_eq!(set(100_000, 100), OK, "{}", f.last_message());
    assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
    assert_eq!(fmi3ExitInitializationMode(f.c), OK, "{}", f.last_message());
}
