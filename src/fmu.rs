//! What a model provides to be served as an FMU by the one FMI layer (`instance` + `fmi2`):
//! its variables table and description, and the few operations the state machine calls.
//! Values are kept by the instance as one f64 per table row (Integers and Booleans exactly).

use crate::state_blob::{Reader, Writer};
use crate::variables::Variable;
use std::fmt::Debug;

/// A unit of the model description's UnitDefinitions: name and SI base-unit exponents
/// (kg, m, s, A, K, mol, cd, rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
}

/// The units the models use.
pub mod units {
    use super::Unit;

    const fn unit(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Unit {
        Unit {
            name,
            kg,
            m,
            s,
            rad,
        }
    }
    pub const KG_M2: Unit = unit("kg.m2", 1, 2, 0, 0);
    pub const M: Unit = unit("m", 0, 1, 0, 0);
    pub const N_PER_M: Unit = unit("N/m", 1, 0, -2, 0);
    pub const N_S_PER_M: Unit = unit("N.s/m", 1, 0, -1, 0);
    pub const N: Unit = unit("N", 1, 1, -2, 0);
    pub const N_M: Unit = unit("N.m", 1, 2, -2, 0);
    pub const J: Unit = unit("J", 1, 2, -2, 0);
    pub const RAD: Unit = unit("rad", 0, 0, 0, 1);
    pub const RAD_PER_S: Unit = unit("rad/s", 0, 0, -1, 1);
    pub const S: Unit = unit("s", 0, 0, 1, 0);
}

/// The static description of a model.
#[derive(Clone, Copy, Debug)]
pub struct ModelInfo {
    /// modelIdentifier and file name of the FMU.
    pub identifier: &'static str,
    pub description: &'static str,
    pub variables: &'static [Variable],
    pub units: &'static [Unit],
    /// DefaultExperiment: stop time and communication step size.
    pub default_stop_time: f64,
    pub default_step_size: f64,
    /// Solver and model notes for documentation/index.html (HTML fragment).
    pub documentation: &'static str,
}

pub trait Model: 'static {
    const INFO: ModelInfo;
    /// The running integrator: built at fmi2ExitInitializationMode.
    type Sim;
    /// Everything of `Sim` that changes while stepping (saved in FMU states).
    type State: Copy + PartialEq + Debug;

    /// Checks across variables, beyond each variable's own limits (at exit of initialization).
    fn check(_values: &[f64]) -> Result<(), String> {
        Ok(())
    }
    fn start(values: &[f64], start_time: f64) -> Self::Sim;
    /// Tunable parameters or inputs changed while stepping.
    fn update(sim: &mut Self::Sim, values: &[f64]);
    /// An output (a state or a calculated variable) at table row `index`; `sim` is None before
    /// initialization ends, when states are their start values in `values`.
    fn output(sim: Option<&Self::Sim>, values: &[f64], start_time: f64, index: usize) -> f64;
    fn time(sim: &Self::Sim) -> f64;
    /// Sub-steps needed to reach time `t` (to refuse absurdly long calls).
    fn sub_steps_to(sim: &Self::Sim, t: f64) -> u64;
    fn advance(sim: &mut Self::Sim, t: f64);
    fn is_finite(sim: &Self::Sim) -> bool;
    fn state(sim: &Self::Sim) -> Self::State;
    /// A simulator at `state`, reusing `existing` when it was built for the same fixed values.
    fn restore(
        existing: Option<Self::Sim>,
        values: &[f64],
        start_time: f64,
        state: Self::State,
    ) -> Self::Sim;
    fn write_state(state: &Self::State, out: &mut Writer);
    /// Read and check a state written by `write_state` (values are already checked).
    fn read_state(
        input: &mut Reader,
        values: &[f64],
        start_time: f64,
    ) -> Result<Self::State, String>;
}
