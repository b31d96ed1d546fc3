//! What each row of a model's variables table is to the generic code: a continuous state, a
//! derivative, an event indicator, one of the services (Lyapunov exponent, state-transition
//! matrix), or a value the declaration computes itself. Found once per model from the table and
//! the declaration's types, so that a model never writes the rows the generic code serves.
//!
//! The Model Exchange state vector is the declaration's states, then the components of its
//! tangent vector (if any), then its tallies, in the order of the table's derivative rows.

use crate::core::model::Declaration;
use crate::core::variables::{self, Causality};
use crate::core::vector::{Tangents, Vector};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A parameter or input: its stored value. (An output with a start value reads that value
    /// before initialization ends, whatever its role.)
    Stored,
    /// Component `i` of the Model Exchange state vector.
    State(usize),
    /// The derivative of component `i` of the Model Exchange state vector.
    Derivative(usize),
    /// Guard `i`'s residual (an event indicator).
    Guard(usize),
    Lyapunov,
    /// Entry `i` (row-major) of the last step's state-transition matrix, or (i = N·N) its
    /// binary exponent.
    Transition(usize),
    /// Computed by `Declaration::output`.
    Model,
}

/// The component of the Model Exchange state vector that index `i` is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    State(usize),
    Tangent(usize),
    Tally(usize),
}

/// The number of Model Exchange states of a declaration.
pub fn exchange_states<D: Declaration>() -> usize {
    D::State::LEN * (1 + D::Tangents::COUNT) + D::Tally::LEN
}

pub fn component<D: Declaration>(i: usize) -> Component {
    let n = D::State::LEN;
    let tangent = n * D::Tangents::COUNT;
    if i < n {
        Component::State(i)
    } else if i < n + tangent {
        Component::Tangent(i - n)
    } else {
        Component::Tally(i - n - tangent)
    }
}

/// The role of every row of `D`'s table. Panics (a model's unit test, `check_roles`, calls this
/// for every served model) when the table and the declaration disagree.
pub fn roles<D: Declaration>() -> Vec<Role> {
    let table = D::INFO.variables;
    let states = variables::states(table);
    assert_eq!(
        states.len(),
        exchange_states::<D>(),
        "{}: the table's state rows do not match the declaration's states, tangent and tallies",
        D::INFO.identifier
    );
    let services = D::SERVICES;
    table
        .iter()
        .enumerate()
        .map(|(row, v)| {
            if let Some(i) = states.iter().position(|&(state, _)| state == row) {
                return Role::State(i);
            }
            if let Some(i) = states.iter().position(|&(_, derivative)| derivative == row) {
                return Role::Derivative(i);
            }
            if let Some(i) = D::INFO
                .event_indicators
                .iter()
                .position(|&vr| vr == v.value_reference)
            {
                return Role::Guard(i);
            }
            if services.lyapunov == Some(row) {
                return Role::Lyapunov;
            }
            if let Some(i) = services.transition.iter().position(|&r| r == row) {
                return Role::Transition(i);
            }
            match v.causality {
                Causality::Output | Causality::Local => Role::Model,
                _ => Role::Stored,
            }
        })
        .collect()
}

/// Table and declaration agree: every model's unit tests call this.
pub fn check_roles<D: Declaration>() {
    variables::check_table(D::INFO.variables);
    let roles = roles::<D>();
    assert_eq!(
        D::INFO.event_indicators.len(),
        D::Guards::LEN,
        "{}: one event indicator per guard",
        D::INFO.identifier
    );
    let transition = D::SERVICES.transition.len();
    assert!(
        transition == 0 || transition == D::State::LEN * D::State::LEN + 1,
        "{}: a state-transition matrix has N·N entries and an exponent",
        D::INFO.identifier
    );
    assert_eq!(
        D::SERVICES.lyapunov.is_some(),
        D::Tangents::COUNT == 1,
        "{}: a Lyapunov output needs the tangent vector",
        D::INFO.identifier
    );
    // The Lyapunov start is a parameter.
    if let Some(row) = D::SERVICES.lyapunov_start {
        assert_eq!(roles[row], Role::Stored);
    }
    assert!(!D::MODES.is_empty() && D::MODES.len() < 256);
}
