//! Deviations the random sequences found (on GearPair), now plain calls on every served model.

use crate::common::fmi3::{Fmu3, ERROR, OK};
use crate::common::known::{oracle, Values};
use crate::common::reference::{settable, State, CS};
use crate::common::variables::{legal, models, models_of, start, Kind, Model, Version};
use crate::common::{report, says, Fmu};
use gearpair::core::variables::{VarType, Variable};
use gearpair::ffi::fmi2::*;
use gearpair::ffi::fmi3::*;

fn reals(model: Model, version: Version) -> impl Iterator<Item = &'static Variable> {
    model
        .rows(version)
        .filter(|v| v.start.var_type() == VarType::Real && v.dimensions.is_empty())
}

/// A value set is read back bit for bit, also -0.0 where the value was +0.0 (found as
/// `SetReal(phi, -0.0)` in Instantiated reading phi = 0), in both versions.
#[test]
fn a_negative_zero_is_read_back_as_set() {
    let mut cases = 0;
    for model in models() {
        let fmu3 = Fmu3::new(model, CS);
        let zero_allowed =
            |v: &&Variable| settable(v, State::Instantiated) && v.check_value(-0.0).is_ok();
        // (An ensemble is served in FMI 3.0 only.)
        let fmu = model.served_in(Version::Fmi2).then(|| Fmu::of(model, CS));
        for (fmu, v) in fmu.iter().flat_map(|fmu| {
            reals(model, Version::Fmi2)
                .filter(zero_allowed)
                .map(move |v| (fmu, v))
        }) {
            assert_eq!(
                fmu.set_real(v.value_reference, -0.0),
                0,
                "{model:?} {}",
                v.name
            );
            assert_eq!(
                fmu.real(v.value_reference).to_bits(),
                (-0.0f64).to_bits(),
                "FMI 2.0 {model:?}: {} set to -0.0",
                v.name
            );
            cases += 1;
        }
        for v in reals(model, Version::Fmi3).filter(zero_allowed) {
            assert_eq!(
                fmu3.set_f64(v.value_reference, -0.0),
                OK,
                "{model:?} {}",
                v.name
            );
            assert_eq!(
                fmu3.f64(v.value_reference).to_bits(),
                (-0.0f64).to_bits(),
                "FMI 3.0 {model:?}: {} set to -0.0",
                v.name
            );
            cases += 1;
        }
    }
    assert!(cases > 0);
    report("state_machine regressions", "variables set to -0.0", cases);
}

fn deserializes(fmu: &Fmu, context: &str) {
    let blob = fmu.serialized_state();
    let (status, mut state) = fmu.deserialize(&crate::common::blob::bytes(&blob));
    assert_eq!(status, 0, "{context}: {}", fmu.last_error_any());
    // SAFETY: a state of this instance.
    assert_eq!(unsafe { fmi2FreeFMUstate(fmu.c, &mut state) }, 0);
}

/// fmi2DeSerializeFMUstate takes back a state that this FMU serialized after legal calls: here a
/// master stepping by stopTime/10⁴ up to stopTime, whose last step ends within rounding of it
/// (found with 0.01 up to 100, 1.4e-11 past it: fmi2DoStep accepts that, the state was refused).
#[test]
fn a_state_saved_at_the_stop_time_can_be_deserialized() {
    for model in models_of(Version::Fmi2) {
        let fmu = Fmu::of(model, CS);
        let (stop, n) = (model.stop(), 10_000);
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 1, stop), 0);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), 0);
        assert_eq!(fmi2ExitInitializationMode(fmu.c), 0);
        let (h, mut t) = (stop / n as f64, 0.0);
        for _ in 0..n {
            assert_eq!(
                fmu.step(t, h),
                0,
                "{model:?} at t = {t}: {}",
                fmu.last_error_any()
            );
            t += h;
        }
        deserializes(&fmu, &format!("{model:?} at t = {t}, stopTime {stop}"));
    }
    report(
        "state_machine regressions",
        "runs to the stop time",
        models_of(Version::Fmi2).count(),
    );
}

/// A set that fmi2SetReal accepts in step mode leaves a state that the FMU can also take back
/// from its serialized form; otherwise the set itself must be refused (found with GearPair's xi,
/// which has no upper limit: at f64::MAX the outputs are not finite, and
/// fmi2DeSerializeFMUstate refuses such a state). Each tunable parameter and input at its limits,
/// or ±f64::MAX where it has none.
#[test]
fn a_state_after_an_accepted_set_can_be_deserialized() {
    let (mut cases, mut accepted) = (0, 0);
    for model in models_of(Version::Fmi2) {
        for v in reals(model, Version::Fmi2).filter(|v| settable(v, State::Step)) {
            for value in [v.max.unwrap_or(f64::MAX), v.min.unwrap_or(-f64::MAX)] {
                let fmu = Fmu::prepared(model, CS, State::Step);
                cases += 1;
                if fmu.set_real(v.value_reference, value) == 0 {
                    accepted += 1;
                    deserializes(
                        &fmu,
                        &format!(
                            "{model:?}: fmi2SetReal({} = {value:e}) was accepted",
                            v.name
                        ),
                    );
                }
            }
        }
    }
    assert!(accepted > 0, "no set accepted: the test checks nothing");
    report("state_machine regressions", "sets at the limits", cases);
}

/// The models with a fixed sub-step (the others solve their equations exactly).
fn with_sub_step() -> Vec<(Model, f64)> {
    let sub_step = |model: Model| {
        let rows: Vec<f64> = model.info.variables.iter().map(start).collect();
        oracle(model).sub_step(Values { model, rows: &rows })
    };
    let all: Vec<_> = models().filter_map(|m| Some((m, sub_step(m)?))).collect();
    assert!(!all.is_empty());
    all
}

/// A start time at which f64 cannot resolve the sub-step is refused when initialization ends
/// (before, a step at t = 1e303 returned OK and time never moved). The instance stays in
/// Initialization Mode, where it can be fixed; after fmi3Reset a nearer start time runs. For
/// every model with a fixed sub-step (the others solve their equations exactly).
#[test]
fn a_start_time_that_cannot_resolve_the_sub_step_is_refused_at_the_end_of_initialization() {
    let integrating = with_sub_step();
    for &(model, _) in &integrating {
        let f = Fmu3::new(model, CS);
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 1e303, 0, 0.0), OK);
        assert_eq!(fmi3ExitInitializationMode(f.c), ERROR, "{model:?}");
        let message = f.last_message();
        assert!(
            says(
                &message,
                "fmi3ExitInitializationMode: start time …cannot resolve the sub-step"
            ),
            "{model:?}: {message}"
        );
        let input = model.input();
        assert_eq!(
            f.set_f64(input.value_reference, legal(input)),
            OK,
            "{model:?}: still in Initialization Mode"
        );
        assert_eq!(
            fmi3ExitInitializationMode(f.c),
            ERROR,
            "{model:?}: 1e303 is still too far"
        );
        assert_eq!(fmi3Reset(f.c), OK);
        let far = 1e3;
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, far, 0, 0.0), OK);
        assert_eq!(
            fmi3ExitInitializationMode(f.c),
            OK,
            "{model:?}: {}",
            f.last_message()
        );
        assert_eq!(
            f.step(far, model.step()).status,
            OK,
            "{model:?}: {}",
            f.last_message()
        );
        for v in reals(model, Version::Fmi3).filter(|v| Kind::of(v).calculated()) {
            assert!(
                f.f64(v.value_reference).is_finite(),
                "{model:?}: {} after a step from {far}",
                v.name
            );
        }
    }
    report(
        "state_machine regressions",
        "start times that cannot resolve a sub-step",
        integrating.len(),
    );
}

/// The same start time on the models without a sub-step: a step from it cannot advance time
/// (1e303 + the step size is 1e303), so it must be refused, at the end of initialization or at
/// the step, rather than return OK with time standing still. (They refuse it at the end of
/// initialization: the start time cannot resolve their default communication step.)
#[test]
fn a_step_that_cannot_advance_time_is_refused() {
    for model in models() {
        let f = Fmu3::new(model, CS);
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 1e303, 0, 0.0), OK);
        if fmi3ExitInitializationMode(f.c) == ERROR {
            continue;
        }
        let r = f.step(1e303, model.step());
        assert!(
            r.status == ERROR || f.time() > 1e303,
            "{model:?}: fmi3DoStep(1e303, {}) returned {} at t = {:e}",
            model.step(),
            r.status,
            f.time()
        );
    }
}

/// fmi3DoStep without early return ends at currentCommunicationPoint + communicationStepSize
/// (FMI 3.0 §4.2.1: lastSuccessfulTime), also after a short step moved the time off the sub-step
/// grid by less than the grid's snap (1e-9 sub-steps, taken as a master's rounding): the next
/// step of 12.5 sub-steps ends on the grid point within rounding of its target, and the
/// instance reports the target (before, it reported the grid point, short by the short step:
/// 6.3e-12 s at t = 0.785 for GearPair, 8e-12 relative). The instance's `time` is the same
/// (misuse::fmi3::without_early_return_a_step_always_reaches_its_end), and a saved state keeps
/// it (`a_restored_state_reports_the_target_it_was_saved_at`).
#[test]
fn a_step_ends_at_its_target_after_a_step_below_the_grid_resolution() {
    for (model, sub_step) in with_sub_step() {
        let f = Fmu3::new(model, CS);
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi3ExitInitializationMode(f.c), OK);
        let mut t = 0.0;
        for h in [12.5 * sub_step, 2e-10 * sub_step, 12.5 * sub_step] {
            let end = f.step(t, h).last_successful_time;
            let target = t + h;
            assert!(
                (end - target).abs() <= 1e-12 * target.abs(),
                "{model:?}: the step from {t} by {h:e} ended at {end}, {:e} off",
                end - target
            );
            t = end;
        }
    }
}

/// Far from a start time far below 0 the grid snaps a step's end from further away than the
/// time's tolerance near t = 0 (the rounding of (t − t_start)/h grows with the sub-steps since
/// the start): a state saved after such a step, reporting its target 1.2e-9 s past the grid
/// point it reached, is its own and can be deserialized (the review of the change found it
/// refused as "more than a rounding").
#[test]
fn a_state_saved_after_a_snapped_step_far_from_its_start_can_be_deserialized() {
    for (model, sub_step) in with_sub_step() {
        let f = Fmu3::new(model, CS);
        let start = -1e5;
        assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, start, 0, 0.0), OK);
        if fmi3ExitInitializationMode(f.c) == ERROR {
            continue;
        }
        let whole = ((0.5 - start) / sub_step).round();
        let mut t = start;
        let mut refused = false;
        for h in [whole * sub_step - 0.5 * sub_step, 12.5 * sub_step + 1.2e-9] {
            let r = f.step(t, h);
            refused |= r.status != OK;
            t = r.last_successful_time;
        }
        if refused {
            continue; // (a model whose work per call or limits refuse so long a step)
        }
        let blob = f.serialized();
        let status = f.restore_serialized(&blob);
        assert_eq!(status, OK, "{model:?}: {}", f.last_message());
        assert_eq!(f.time().to_bits(), t.to_bits(), "{model:?}");
    }
}

/// The reported end of such a step survives a saved state: serialized, deserialized into a
/// fresh instance and restored, the instance reports the saved time to the bit, accepts a step
/// from it, and that step ends where the saving instance's ends, with the same states (a blob
/// of format 3 could not hold it, see `core::blob`).
#[test]
fn a_restored_state_reports_the_target_it_was_saved_at() {
    for (model, sub_step) in with_sub_step() {
        let started = || {
            let f = Fmu3::new(model, CS);
            assert_eq!(fmi3EnterInitializationMode(f.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi3ExitInitializationMode(f.c), OK);
            f
        };
        let source = started();
        let mut t = 0.0;
        for h in [12.5 * sub_step, 2e-10 * sub_step, 12.5 * sub_step] {
            t = source.step(t, h).last_successful_time;
        }
        let blob = source.serialized();
        let target = started();
        let status = target.restore_serialized(&blob);
        assert_eq!(status, OK, "{model:?}: {}", target.last_message());
        assert_eq!(target.time().to_bits(), t.to_bits(), "{model:?}");
        let ends = [&source, &target].map(|f| {
            let r = f.step(t, 3.25 * sub_step);
            assert_eq!(r.status, OK, "{model:?}: {}", f.last_message());
            (r.last_successful_time.to_bits(), f.observe(State::Step))
        });
        assert_eq!(ends[0], ends[1], "{model:?}");
    }
}
