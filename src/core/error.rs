//! Status codes and the typed errors of every layer, rendered to one message at the boundary.

use std::fmt;

/// FMI status codes; the numbers are those of `fmi2Status` and `fmi3Status` (FMI 2.0 adds
/// fmi2Pending = 5, which these FMUs never return).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// Why a call was refused. A refused call changes nothing; only `Unusable` reports an instance
/// that cannot go on.
#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// The call is not allowed in the instance's current state.
    NotAllowed {
        state: &'static str,
        allowed: Vec<&'static str>,
    },
    /// A function of the other interface (Model Exchange vs Co-Simulation).
    WrongInterface(String),
    /// The instance is unusable after a fatal error.
    Unusable,
    /// Another call on this instance is still running (another thread, or a callback into the
    /// FMU from inside a call).
    Busy,
    /// An argument is invalid: a NULL pointer, a size, a time or a step size.
    Argument(String),
    /// A value reference that the model does not have, or not of the type asked for.
    Reference(String),
    /// A value refused: not finite, outside its limits, or not settable in this state.
    Value(String),
    /// The model refuses: an unstable sub-step, outputs that would not be finite, more work than
    /// one call may do.
    Model(String),
    /// A saved or serialized FMU state that cannot be used.
    FmuState(String),
    /// An optional function this FMU does not provide.
    Unsupported(String),
}

impl Error {
    pub fn status(&self) -> Status {
        match self {
            Error::Unusable => Status::Fatal,
            _ => Status::Error,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NotAllowed { state, allowed } => write!(
                f,
                "not allowed in state {state} (allowed in: {})",
                allowed.join(", ")
            ),
            Error::Unusable => f.write_str(
                "the instance is unusable after an earlier fatal error; only freeing it is allowed",
            ),
            Error::Busy => f.write_str(
                "another call on this instance is still running (a second thread, or a callback \
                 calling back into the FMU); the call was refused and changed nothing",
            ),
            Error::WrongInterface(message)
            | Error::Argument(message)
            | Error::Reference(message)
            | Error::Value(message)
            | Error::Model(message)
            | Error::FmuState(message)
            | Error::Unsupported(message) => f.write_str(message),
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
