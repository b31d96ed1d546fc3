//! Random call sequences through the exported C functions, for every served model, in FMI 2.0
//! Co-Simulation and Model Exchange and FMI 3.0 Model Exchange and Co-Simulation (each sequence
//! with its own eventModeUsed and earlyReturnAllowed), checked call by call against a reference
//! model written here, independently of the library's state tables and equations:
//!
//! * the FMI state machines of `common::reference`, with the leniencies the FMU documents
//!   (values may be read in every state; a refused call returns fmiXError, changes nothing and
//!   keeps the state);
//! * the variables table of the model: settability per state, limits, types, Boolean bytes,
//!   FMI 3.0's structural parameters, arrays and `time`, Model Exchange states set with
//!   fmi3SetFloat64 (checked as fmi3SetContinuousStates checks them);
//! * what the model's `Oracle` knows of its equations (`common::known`; GearPair's: its
//!   right-hand side with the branch of the clearance function fixed at the last event, the
//!   renormalisation of the tangent vector, the Lyapunov time event, RK4 stability, the contact
//!   output, the Poincaré record);
//! * FMI 3.0 Co-Simulation: an FMI 2.0 instance of the same model driven with the same calls,
//!   whose values the FMI 3.0 instance must reproduce bit for bit (after early returns to 1e-9).
//!
//! After every call: the status is the reference's (never Fatal); an error is logged with the
//! function's name, an OK logs none; a refused call leaves everything that can be read bit for bit
//! as it was; a restored FMU state reads exactly as when it was taken; a step repeated from the
//! same state gives the same values; what is read agrees with the reference.
//!
//! `PROPTEST_CASES` sequences per suite (default 256), spread over the served models (about 25
//! calls each, 40 to 50 in Model Exchange). The long run:
//!
//! ```text
//! PROPTEST_CASES=20000 cargo test --release --test state_machine
//! ```
//!
//! SAFETY (every `unsafe` block in this test): an exported function called on a live instance,
//! with pointers that are NULL or point to live locals of at least the announced lengths.

mod by_hand;
#[path = "../common/mod.rs"]
mod common;
mod cosim;
mod exchange;
mod instance;
mod model;
mod ops;
mod regressions;
mod runner;

use common::reference::Interface;
use common::variables::{models, Model, Version};
use gearpair::core::variables::VarType;
use proptest::prelude::*;
use runner::Runner;

/// A value reference no variable of `model` has.
pub fn unknown_vr(model: Model) -> u32 {
    1 + model
        .rows(Version::Fmi3)
        .map(|v| v.value_reference)
        .max()
        .unwrap()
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

/// The models the reference runs: those served in FMI 2.0 too. Not yet an ensemble (FMI 3.0
/// Co-Simulation only): the runner lends every instance a running state of the other interface
/// and checks FMI 3.0 Co-Simulation against an FMI 2.0 mirror, neither of which an ensemble has,
/// and its default step (100 mesh periods for each of 64 lanes) makes a sequence minutes long in
/// a debug build. Its FMI 3.0 calls are in the misuse matrix; its Poincaré records in
/// tests/gear_pair.rs.
pub fn sequenced() -> impl Iterator<Item = Model> {
    models().filter(|m| m.served_in(Version::Fmi2))
}

/// `PROPTEST_CASES` sequences of `version` in Model Exchange (`me`) or Co-Simulation, each on a
/// model of the registry served so, with one of the interfaces it can have (FMI 3.0
/// Co-Simulation: eventModeUsed and earlyReturnAllowed).
fn sequences(name: &str, version: Version, me: bool) {
    let choices = move |model| -> Vec<Interface> {
        common::reference::interfaces(version, model)
            .into_iter()
            .filter(|i| i.is_me() == me)
            .collect()
    };
    let all: Vec<Model> = sequenced().filter(|&m| !choices(m).is_empty()).collect();
    let strategy = (0..all.len(), 0..4usize).prop_flat_map(move |(m, i)| {
        let choices = choices(all[m]);
        let interface = choices[i % choices.len()];
        (
            Just(all[m]),
            Just(interface),
            ops::sequence(version, interface),
        )
    });
    common::property(
        name,
        common::proptest_config(),
        strategy,
        |(_, _, ops)| ops.len(),
        |(model, interface, ops)| Runner::new(version, model, interface).run(&ops),
    );
}

#[test]
fn random_fmi2_co_simulation_sequences_follow_the_state_machine() {
    sequences("state_machine FMI 2.0 CS", Version::Fmi2, false);
}

#[test]
fn random_fmi2_model_exchange_sequences_follow_the_state_machine() {
    sequences("state_machine FMI 2.0 ME", Version::Fmi2, true);
}

#[test]
fn random_fmi3_model_exchange_sequences_follow_the_state_machine() {
    sequences("state_machine FMI 3.0 ME", Version::Fmi3, true);
}

#[test]
fn random_fmi3_co_simulation_sequences_follow_the_state_machine() {
    sequences("state_machine FMI 3.0 CS", Version::Fmi3, false);
}
