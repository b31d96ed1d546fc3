//! Logging: the categories every model description declares, which of them are switched on, and
//! the master's logger behind a safe closure (built by the C ABI layer).

use crate::core::error::{Error, Result, Status};
use std::sync::Arc;

/// Receives (status, category, message).
pub type Logger = Arc<dyn Fn(Status, &str, &str) + Send + Sync>;

/// The categories declared in every model description: (name, description).
pub const CATEGORIES: &[(&str, &str)] = &[
    (
        "logEvents",
        "Model Exchange events and Co-Simulation early returns: contact changes, renormalisations",
    ),
    ("logStatusWarning", "warnings"),
    ("logStatusDiscard", "discarded calls"),
    ("logStatusError", "errors (always logged)"),
    ("logStatusFatal", "fatal errors (always logged)"),
    ("logCalls", "the name of every FMI function called"),
    ("logAll", "all of the above"),
];

/// Standard FMI category names that these models never log to: accepted by
/// fmi2SetDebugLogging / fmi3SetDebugLogging and ignored.
const ACCEPTED_SILENT: &[&str] = &[
    "logSingularLinearSystems",
    "logNonlinearSystems",
    "logDynamicStateSelection",
    "logStatusPending",
];

pub const EVENTS: &str = "logEvents";
pub const CALLS: &str = "logCalls";
pub const ERROR: &str = "logStatusError";
pub const FATAL: &str = "logStatusFatal";
pub const WARNING: &str = "logStatusWarning";

fn position(category: &str) -> Option<usize> {
    CATEGORIES.iter().position(|(name, _)| *name == category)
}

/// The master's logger and the categories switched on.
#[derive(Clone)]
pub struct Log {
    logger: Option<Logger>,
    enabled: [bool; CATEGORIES.len()],
}

impl Log {
    pub fn new(logger: Option<Logger>, logging_on: bool) -> Log {
        Log {
            logger,
            enabled: [logging_on; CATEGORIES.len()],
        }
    }

    pub fn logger(&self) -> Option<&Logger> {
        self.logger.as_ref()
    }

    /// Whether a message of this category would reach the logger (to skip formatting it).
    pub fn enabled(&self, category: &str) -> bool {
        self.logger.is_some() && position(category).is_some_and(|i| self.enabled[i])
    }

    /// Errors and fatal errors always; the rest only if their category is switched on.
    pub fn log(&self, status: Status, category: &str, message: &str) {
        let Some(logger) = &self.logger else { return };
        if status >= Status::Error || self.enabled(category) {
            logger(status, category, message);
        }
    }

    /// fmiXSetDebugLogging: with no categories, `on` applies to all; `logAll` to all as well.
    /// All names are checked before anything changes.
    pub fn set(&mut self, on: bool, categories: &[&str]) -> Result<()> {
        let mut enabled = self.enabled;
        if categories.is_empty() {
            enabled = [on; CATEGORIES.len()];
        }
        for category in categories {
            match position(category) {
                Some(_) if *category == "logAll" => enabled = [on; CATEGORIES.len()],
                Some(i) => enabled[i] = on,
                None if ACCEPTED_SILENT.contains(category) => {}
                None => {
                    let known: Vec<_> = CATEGORIES.iter().map(|(n, _)| *n).collect();
                    return Err(Error::Argument(format!(
                        "unknown log category \"{category}\" (known: {}; also accepted: {})",
                        known.join(", "),
                        ACCEPTED_SILENT.join(", ")
                    )));
                }
            }
        }
        self.enabled = enabled;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    fn recording() -> (Log, Arc<Mutex<Vec<String>>>) {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let sink = seen.clone();
        let logger: Logger = Arc::new(move |_, category: &str, message: &str| {
            sink.lock().unwrap().push(format!("{category}: {message}"))
        });
        (Log::new(Some(logger), false), seen)
    }

    #[test]
    fn errors_always_the_rest_when_switched_on() {
        let (mut log, seen) = recording();
        log.log(Status::Ok, CALLS, "hidden");
        log.log(Status::Error, ERROR, "shown");
        log.set(true, &["logCalls"]).unwrap();
        log.log(Status::Ok, CALLS, "now shown");
        log.log(Status::Ok, EVENTS, "still hidden");
        log.set(true, &["logAll"]).unwrap();
        log.log(Status::Ok, EVENTS, "all on");
        assert_eq!(
            *seen.lock().unwrap(),
            [
                "logStatusError: shown",
                "logCalls: now shown",
                "logEvents: all on"
            ]
        );
    }

    #[test]
    fn unknown_categories_change_nothing() {
        let (mut log, _) = recording();
        assert!(log.set(true, &["logCalls", "logNonsense"]).is_err());
        assert!(!log.enabled(CALLS));
        log.set(true, &["logNonlinearSystems"]).unwrap();
        assert!(!log.enabled(CALLS));
    }
}
