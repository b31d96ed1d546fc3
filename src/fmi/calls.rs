//! The mechanism of a call-state table, for both versions: each version lists its states (a
//! `CallState`) and, per function, the states it may be called in and the interface it belongs
//! to (a `Rule`); `check` applies a rule. A refused call changes nothing.

use crate::core::error::{Error, Result};
use crate::core::model::Interface;

/// The states of one version's state machine.
pub trait CallState: Copy + Eq + std::fmt::Debug + Send + 'static {
    /// Every state, in the order of their codes in saved FMU states; the first is the state after
    /// instantiation.
    const ALL: &'static [Self];
    /// After a caught panic: only freeing the instance is allowed.
    const FATAL: Self;

    fn name(self) -> &'static str;

    /// What runs in this state (to check a deserialized state against it).
    fn runs(self) -> Runs;

    /// The code of the state in saved FMU states.
    fn code(self) -> u8 {
        Self::ALL
            .iter()
            .position(|s| *s == self)
            .expect("ALL lists every state") as u8
    }

    fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }
}

/// What runs in a call state: which interface's simulator or states a saved state in it holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Runs {
    /// Before the end of initialization.
    Nothing,
    ModelExchange,
    CoSimulation,
    /// Either interface (Terminated; FMI 3.0's Event Mode).
    Either,
}

/// Which interface a function belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    Both,
    ModelExchange,
    CoSimulation,
}

/// One row of a call-state table: the states a function may be called in, and its scope.
pub type Rule<S> = (&'static [S], Scope);

/// Is a call under `rule` allowed for an instance of `interface` in `state`?
pub fn check<S: CallState>(
    (allowed, scope): Rule<S>,
    interface: Interface,
    state: S,
) -> Result<()> {
    let other = match (scope, interface) {
        (Scope::ModelExchange, Interface::CoSimulation) => Some("Model Exchange"),
        (Scope::CoSimulation, Interface::ModelExchange) => Some("Co-Simulation"),
        _ => None,
    };
    if let Some(kind) = other {
        return Err(Error::WrongInterface(format!(
            "a {kind} function, but this instance was instantiated for the other interface"
        )));
    }
    if state == S::FATAL {
        return Err(Error::Unusable);
    }
    if allowed.contains(&state) {
        return Ok(());
    }
    Err(Error::NotAllowed {
        state: state.name(),
        allowed: S::ALL
            .iter()
            .filter(|s| allowed.contains(s))
            .map(|s| s.name())
            .collect(),
    })
}

/// An optional function this FMU does not provide: a call of the wrong interface or on a Fatal
/// instance says so, any other is refused with `why`, whatever the state.
pub fn unsupported(checked: Result<()>, why: &str) -> Result<()> {
    match checked {
        Err(e @ (Error::WrongInterface(_) | Error::Unusable)) => Err(e),
        _ => Err(Error::Unsupported(why.to_string())),
    }
}
