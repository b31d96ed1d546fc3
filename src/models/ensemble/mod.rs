//! GearPairEnsemble: `lanes` GearPair trajectories in one FMI 3.0 Co-Simulation FMU. Every
//! variable of GearPair keeps its name and value reference and becomes an array of `lanes`
//! values — except the grid parameters omega and stepsPerPeriod, shared by all lanes (one
//! sub-step grid) — and the Poincaré points of each lane's last step come out as arrays of
//! `lanes` x `poincareCapacity`. A Boolean input `active` stops a lane (a settled orbit stops
//! costing work). The table is GearPair's, turned into arrays at compile time: the two cannot
//! drift apart.

use crate::core::model::{Capabilities, Declaration, ModelInfo};
use crate::core::variables::{vr, Causality, Start, VarType, Variability, Variable};
use crate::models::gear_pair::GearPair;

/// The rows of GearPair, then these.
pub const BASE_ROWS: usize = GearPair::INFO.variables.len();
pub const LANES: usize = BASE_ROWS;
pub const POINCARE_CAPACITY: usize = BASE_ROWS + 1;
pub const ACTIVE: usize = BASE_ROWS + 2;
pub const POINCARE_COUNT: usize = BASE_ROWS + 3;
pub const POINCARE_TIME: usize = BASE_ROWS + 4;
/// poincareX, poincareV: one per GearPair state, from here.
pub const POINCARE_STATES: usize = BASE_ROWS + 5;
pub const POINCARE_LYAPUNOV_SUM: usize = BASE_ROWS + 7;
pub const SAMPLES_PER_PERIOD: usize = BASE_ROWS + 8;
const ROWS: usize = BASE_ROWS + 9;

const PER_LANE: &[u32] = &[vr(LANES)];
const PER_LANE_AND_PERIOD: &[u32] = &[vr(LANES), vr(POINCARE_CAPACITY)];

/// A GearPair variable as the ensemble serves it: an array over the lanes unless it fixes the
/// grid; no Model Exchange states (the ensemble is Co-Simulation only), so no derivatives and
/// no dependencies on them.
const fn per_lane(mut v: Variable, row: usize) -> Variable {
    let mut k = 0;
    let mut grid = false;
    while k < GearPair::GRID_ROWS.len() {
        grid |= GearPair::GRID_ROWS[k] == row;
        k += 1;
    }
    if !grid {
        v.dimensions = PER_LANE;
        v.fmi3_only = true;
    }
    v.derivative_of = None;
    v.dependencies = &[];
    v
}

const fn poincare(name: &'static str, row: usize, description: &'static str) -> Variable {
    Variable {
        causality: Causality::Output,
        variability: Variability::Discrete,
        dimensions: PER_LANE_AND_PERIOD,
        fmi3_only: true,
        ..Variable::local(name, vr(row), None, description)
    }
}

const fn table() -> [Variable; ROWS] {
    let base = GearPair::INFO.variables;
    let filler = Variable::local("", 0, None, "");
    let mut rows = [filler; ROWS];
    let mut row = 0;
    while row < BASE_ROWS {
        rows[row] = per_lane(base[row], row);
        row += 1;
    }
    rows[LANES] = Variable::structural(
        "lanes",
        vr(LANES),
        64,
        (1.0, 100_000.0),
        "the number of lanes: parameter points integrated together, each an independent GearPair",
    );
    rows[POINCARE_CAPACITY] = Variable::structural(
        "poincareCapacity",
        vr(POINCARE_CAPACITY),
        1000,
        (1.0, 1e6),
        "the most records (mesh-period ends, or samples with samplesPerPeriod > 1) one step keeps per lane (the poincare* arrays)",
    );
    rows[ACTIVE] = Variable {
        variability: Variability::Discrete,
        start: Start::Boolean(true),
        dimensions: PER_LANE,
        fmi3_only: true,
        ..Variable::input("active", vr(ACTIVE), 0.0, None,
            "false: the lane is not integrated (its state waits); true again: it goes on from there")
    };
    rows[POINCARE_COUNT] = Variable {
        causality: Causality::Output,
        variability: Variability::Discrete,
        start: Start::None(VarType::Integer),
        dimensions: PER_LANE,
        fmi3_only: true,
        ..Variable::local("poincareCount", vr(POINCARE_COUNT), None,
            "how many records each lane's last step made (mesh-period ends t0 + k*T, or every T/samplesPerPeriod), at most poincareCapacity (then the arrays hold the last ones)")
    };
    rows[POINCARE_TIME] = poincare(
        "poincareTime",
        POINCARE_TIME,
        "the times of the records of each lane's last step, oldest first (0 past poincareCount)",
    );
    rows[POINCARE_STATES] = poincare(
        "poincareX",
        POINCARE_STATES,
        "x at those times: the Poincare section",
    );
    rows[POINCARE_STATES + 1] = poincare("poincareV", POINCARE_STATES + 1, "v at those times");
    rows[POINCARE_LYAPUNOV_SUM] = poincare("poincareLyapunovSum", POINCARE_LYAPUNOV_SUM,
        "ln|delta(t)| - ln|delta(t0)| at those times (t0 the start of the lane's Lyapunov estimate; 0 before)");
    rows[SAMPLES_PER_PERIOD] = Variable::structural(
        "samplesPerPeriod",
        vr(SAMPLES_PER_PERIOD),
        1,
        (1.0, 100_000.0),
        "records per mesh period in the poincare* arrays: 1, the period ends (the Poincare section); m > 1 (a divisor of stepsPerPeriod), every T/m, the last of them the period's end: a time history in one step",
    );
    rows
}

pub const VARIABLES: &[Variable] = &table();

pub const INFO: ModelInfo = ModelInfo {
    identifier: "GearPairEnsemble",
    description: "Many GearPair trajectories (parameter points and initial conditions) integrated \
                  together in one FMU: every GearPair variable an array over the lanes, the sub-step \
                  grid (omega, stepsPerPeriod) shared",
    variables: VARIABLES,
    default_stop_time: 100.0 * std::f64::consts::TAU,
    default_step_size: 100.0 * std::f64::consts::TAU,
    documentation: DOCUMENTATION,
    event_indicators: &[],
    capabilities: Capabilities {
        needs_completed_integrator_step: false,
        step_events: false,
        model_exchange: false,
    },
};

const DOCUMENTATION: &str = "<h2>Lanes</h2><p>Each lane is a GearPair (see GearPair.fmu's \
    documentation for the equation and the solver) with its own parameters, initial condition \
    (the start values of x and v) and input Fext; all lanes share omega and stepsPerPeriod, so \
    they step on one grid. Every lane's results equal those of a GearPair FMU started with the \
    same values, bit for bit. A step of n mesh periods records, per lane, the n period ends \
    (at most poincareCapacity of them) in poincareTime, poincareX, poincareV and \
    poincareLyapunovSum (row-major: lane, then record), their number in poincareCount; with \
    samplesPerPeriod = m > 1 (a divisor of stepsPerPeriod) they hold every T/m instead, a time \
    history of each lane in one step. A lane \
    set inactive is not integrated: its state waits, and it goes on from there when active \
    again. The state-transition matrix locals (stmXX...) are those of each lane's last step, \
    computed when first read.</p>";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::variables::check_table;
    use crate::models::gear_pair::{OMEGA, STEPS_PER_PERIOD, X, XI};

    #[test]
    fn every_gear_pair_variable_is_an_array_but_the_grid() {
        check_table(VARIABLES);
        for (row, v) in GearPair::INFO.variables.iter().enumerate() {
            assert_eq!(
                (VARIABLES[row].name, VARIABLES[row].value_reference),
                (v.name, v.value_reference)
            );
        }
        assert_eq!(VARIABLES[XI].dimensions, &[vr(LANES)]);
        assert_eq!(VARIABLES[X].start, Start::Real(0.0));
        assert!(
            VARIABLES[OMEGA].dimensions.is_empty()
                && VARIABLES[STEPS_PER_PERIOD].dimensions.is_empty()
        );
        assert_eq!(VARIABLES[POINCARE_STATES].name, "poincareX");
    }
}
