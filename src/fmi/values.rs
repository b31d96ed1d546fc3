//! Typed values: an instance keeps every value as an f64 (Integers, Booleans and UInt64 exactly);
//! the version layers pass them in the C API's types.

use crate::core::error::{Error, Result};
use crate::core::variables::{Causality, Initial, VarType, Variable};

/// A value type of the getters, and how it is read from the instance's f64.
pub trait ValueType: Copy {
    const TYPE: VarType;
    fn from_f64(x: f64) -> Self;
}

impl ValueType for f64 {
    const TYPE: VarType = VarType::Real;
    fn from_f64(x: f64) -> f64 {
        x
    }
}

impl ValueType for i32 {
    const TYPE: VarType = VarType::Integer;
    fn from_f64(x: f64) -> i32 {
        x as i32
    }
}

impl ValueType for bool {
    const TYPE: VarType = VarType::Boolean;
    fn from_f64(x: f64) -> bool {
        x != 0.0
    }
}

impl ValueType for u64 {
    const TYPE: VarType = VarType::UInt64;
    fn from_f64(x: f64) -> u64 {
        x as u64
    }
}

/// Values read from the instance, in the caller's type.
pub fn typed<V: ValueType>(values: Vec<f64>) -> Vec<V> {
    values.into_iter().map(V::from_f64).collect()
}

/// A UInt64 the caller sets: exact as an f64 up to 2^53.
pub fn from_u64(u: u64) -> Result<f64> {
    if u <= 1 << 53 {
        Ok(u as f64)
    } else {
        Err(Error::Value(format!("{u} is beyond 2^53")))
    }
}

/// A Boolean the caller sets as a C integer: 0 or 1; `refused` says what else it got.
pub fn from_boolean(b: i64, refused: impl FnOnce(i64) -> String) -> Result<f64> {
    match b {
        0 | 1 => Ok(b as f64),
        other => Err(Error::Value(refused(other))),
    }
}

/// A getter or setter of a type that no variable of these models has: fine for no value
/// references, an error naming the type otherwise.
pub fn none_of_type(refs: &[u32], type_name: &str) -> Result<()> {
    match refs.first() {
        Some(r) => Err(Error::Reference(format!(
            "value reference {r}: this model has no {type_name} variables"
        ))),
        None => Ok(()),
    }
}

/// A variable the caller may not set now, and why.
pub fn refused(var: &Variable, why: &str) -> Error {
    Error::Value(format!("cannot set {}: {why}", var.name))
}

/// Why a variable may not be set in the state called `state`, as both versions explain it;
/// `exit_initialization`: the version's fmiXExitInitializationMode.
pub fn not_settable(var: &Variable, state: &str, exit_initialization: &str) -> Error {
    let why = match (var.causality, var.initial) {
        (Causality::Output | Causality::Local, Some(Initial::Calculated)) => {
            "it is calculated by the model".to_string()
        }
        (Causality::Output, _) => format!(
            "it is an output whose start value (the initial condition) can only be set before \
             {exit_initialization}; now in state {state}"
        ),
        (Causality::Input, _) => format!("only continuous inputs may be set in {state}"),
        _ => format!(
            "it is a {:?} parameter and the instance is in state {state}",
            var.variability
        ),
    };
    refused(var, &why)
}
