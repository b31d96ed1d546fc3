//! Shared by the integration tests: FMU instances of every served model driven through the
//! exported C functions (`fmi2`, `fmi3`), what the tests derive from a model's table
//! (`variables`), the reference FMI state machines (`reference`), the layout of serialized FMU
//! states (`blob`), and GearPair's own facts (`gear_pair`).
#![allow(dead_code)]

pub mod blob;
pub mod fmi2;
pub mod fmi3;
pub mod gear_pair;
pub mod known;
pub mod reference;
pub mod variables;

#[allow(unused_imports)]
pub use fmi2::Fmu;
#[allow(unused_imports)]
pub use gear_pair::*;
use std::sync::Mutex;

/// Log lines received by a test logger: (status, category, message).
pub type Log = Mutex<Vec<(i32, String, String)>>;

/// Does the message contain the phrase ("…" between parts that must come in this order)?
pub fn says(message: &str, phrase: &str) -> bool {
    let mut rest = message;
    for part in phrase.split('…') {
        match rest.find(part) {
            Some(at) => rest = &rest[at + part.len()..],
            None => return false,
        }
    }
    true
}

/// The GearPair model's GUID.
pub fn guid() -> String {
    gear_pair::model().guid().to_string()
}

/// Print how many cases a test checked, for the before/after tables of a rewrite:
/// `cargo test -- --nocapture 2>&1 | grep '^cases '`.
pub fn report(test: &str, what: &str, n: usize) {
    eprintln!("cases {test}: {n} {what}");
}

/// Check `test` on `config.cases` random values of `strategy` (PROPTEST_CASES overrides the
/// count, as in `proptest!`), and report how many values and how many calls (`calls` of each)
/// were checked. A failure panics with the shrunk value.
pub fn property<S: proptest::strategy::Strategy>(
    name: &str,
    config: proptest::test_runner::Config,
    strategy: S,
    calls: impl Fn(&S::Value) -> usize,
    test: impl Fn(S::Value),
) {
    use std::cell::Cell;
    let (cases, total) = (Cell::new(0), Cell::new(0));
    let mut runner = proptest::test_runner::TestRunner::new(config);
    let result = runner.run(&strategy, |value| {
        cases.set(cases.get() + 1);
        total.set(total.get() + calls(&value));
        test(value);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    report(name, "random cases", cases.get());
    report(name, "calls in them", total.get());
}

/// 256 cases unless PROPTEST_CASES says otherwise (read by ProptestConfig::default()); failures
/// are reported with their shrunk input, no regression files are written.
pub fn proptest_config() -> proptest::test_runner::Config {
    proptest::test_runner::Config {
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    }
}
