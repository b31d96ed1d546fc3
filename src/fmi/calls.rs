//! The mechanism of a call-state table, for both versions: each version lists its states (a
//! `CallState`, declared with `call_states!`) and, per function, the states it may be called in
//! and the interface it belongs to (a `Rule`); `check` applies a rule. A refused call changes
//! nothing.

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
    /// Before the end of initialization (and after a fatal error, where nothing is saved).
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

/// The states a function may be called in (never Fatal).
#[derive(Clone, Copy, Debug)]
pub enum Allowed<S: 'static> {
    In(&'static [S]),
    /// In every state but these.
    Except(&'static [S]),
}

impl<S: CallState> Allowed<S> {
    pub fn admits(self, state: S) -> bool {
        state != S::FATAL
            && match self {
                Allowed::In(states) => states.contains(&state),
                Allowed::Except(states) => !states.contains(&state),
            }
    }
}

/// One row of a call-state table: the states a function may be called in, and its scope.
pub type Rule<S> = (Allowed<S>, Scope);

/// Declares a version's call states: the enum, and `CallState` with what runs in each state
/// (`Runs`). The states are listed in the order of their codes in saved FMU states; the first is
/// the state after instantiation, and one must be `Fatal`.
macro_rules! call_states {
    ($(#[$doc:meta])* $name:ident { $($(#[$state_doc:meta])* $state:ident => $runs:ident,)* }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum $name {
            $($(#[$state_doc])* $state,)*
        }

        impl $crate::fmi::calls::CallState for $name {
            const ALL: &'static [$name] = &[$($name::$state),*];
            const FATAL: $name = $name::Fatal;

            fn name(self) -> &'static str {
                match self {
                    $($name::$state => stringify!($state),)*
                }
            }

            fn runs(self) -> $crate::fmi::calls::Runs {
                match self {
                    $($name::$state => $crate::fmi::calls::Runs::$runs,)*
                }
            }
        }
    };
}
pub(crate) use call_states;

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
    if allowed.admits(state) {
        return Ok(());
    }
    Err(Error::NotAllowed {
        state: state.name(),
        allowed: S::ALL
            .iter()
            .filter(|s| allowed.admits(**s))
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
