//! GearPair's own facts, for the tests that are about GearPair (and for the reference models
//! of `known`): value references by name (checked against the table by `checked`).

use crate::common::variables::Model;

pub const XI: u32 = 1;
pub const B: u32 = 3;
pub const FH: u32 = 5;
pub const OMEGA: u32 = 6;
pub const STEPS_PER_PERIOD: u32 = 8;
pub const LOCATE: u32 = 10;
pub const X: u32 = 12;
pub const V: u32 = 13;
pub const LYAPUNOV: u32 = 17;
pub const PERIOD: f64 = std::f64::consts::TAU;

/// The served GearPair, with the value references above checked against its table.
pub fn model() -> Model {
    let model = Model::named("GearPair");
    for (vr, name) in [
        (XI, "xi"),
        (B, "b"),
        (FH, "Fh"),
        (OMEGA, "omega"),
        (STEPS_PER_PERIOD, "stepsPerPeriod"),
        (LOCATE, "locateContacts"),
        (X, "x"),
        (V, "v"),
        (LYAPUNOV, "lyapunov"),
    ] {
        assert_eq!(model.var_named(name).value_reference, vr, "{name}");
    }
    model
}
