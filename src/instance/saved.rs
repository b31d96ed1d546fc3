//! The FMU states an instance saved for its master, by handle: one store for every instance
//! type, so that every one refuses the same way a handle that is not its own.

use crate::core::error::{Error, Result};
use crate::core::handles::{self, Kind};
use std::collections::HashMap;

/// How the messages of both FMI versions name the handle.
const WHAT: &str = "FMUstate";

#[derive(Clone)]
pub struct Saved<T> {
    states: HashMap<u64, T>,
}

impl<T> Default for Saved<T> {
    fn default() -> Self {
        Saved {
            states: HashMap::new(),
        }
    }
}

impl<T> Saved<T> {
    /// Store `state` under a new handle (`existing` 0) or over `existing`, which must then be
    /// one of this instance's live handles (the FMI contract of GetFMUstate and
    /// DeSerializeFMUstate: a non-NULL state is updated, not replaced).
    pub fn store(&mut self, existing: u64, state: T) -> Result<u64> {
        if existing == 0 {
            let handle = handles::new(Kind::FmuState)?;
            self.states.insert(handle, state);
            return Ok(handle);
        }
        *self.get_mut(existing)? = state;
        Ok(existing)
    }

    pub fn get(&self, handle: u64) -> Result<&T> {
        handles::check(handle, Kind::FmuState, WHAT)?;
        self.states.get(&handle).ok_or_else(|| unknown(handle))
    }

    fn get_mut(&mut self, handle: u64) -> Result<&mut T> {
        handles::check(handle, Kind::FmuState, WHAT)?;
        self.states.get_mut(&handle).ok_or_else(|| unknown(handle))
    }

    /// Forget a saved state.
    pub fn remove(&mut self, handle: u64) -> Result<()> {
        handles::check(handle, Kind::FmuState, WHAT)?;
        self.states
            .remove(&handle)
            .map(drop)
            .ok_or_else(|| unknown(handle))
    }
}

fn unknown(handle: u64) -> Error {
    Error::FmuState(format!(
        "{WHAT} {handle:#x} was not created by this instance, or was already freed"
    ))
}
