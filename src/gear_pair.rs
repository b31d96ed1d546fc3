//! The GearPair FMU: the dimensionless model of eq. 17 (`model`) integrated by `solver`, with
//! its variables table (a public contract, DESIGN.md §2).

use crate::fmu::{Model, ModelInfo};
use crate::model::{Params, Region};
use crate::solver::{Settings, Solver, SolverState, RENORMALISE_ABOVE, RENORMALISE_BELOW};
use crate::state_blob::{Reader, Writer};
use crate::variables::{Start, VarType, Variability::*, Variable};

// Table rows; the value reference of each is its row + 1.
pub const XI: usize = 0;
pub const EPS: usize = 1;
pub const B: usize = 2;
pub const FM: usize = 3;
pub const FH: usize = 4;
pub const OMEGA: usize = 5;
pub const PHI: usize = 6;
pub const STEPS_PER_PERIOD: usize = 7;
pub const LYAPUNOV_START: usize = 8;
pub const LOCATE_CONTACTS: usize = 9;
pub const FEXT: usize = 10;
pub const X: usize = 11;
pub const V: usize = 12;
pub const A: usize = 13;
pub const MESH_FORCE: usize = 14;
pub const CONTACT: usize = 15;
pub const LYAPUNOV: usize = 16;

/// Limits for quantities the physics leaves unbounded, far beyond any meaningful value, so that
/// no accepted value can overflow the right-hand side.
const BOUNDED: (Option<f64>, Option<f64>) = (Some(-1e6), Some(1e6));

/// Every variable, in model-description order (ModelStructure indices are 1-based into it).
#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    Variable::parameter("xi", 1, Tunable, Start::Real(0.05), (Some(0.0), Some(1e6)), None,
        "mesh damping ratio xi"),
    Variable::parameter("eps", 2, Tunable, Start::Real(0.1), (Some(0.0), Some(0.999)), None,
        "stiffness fluctuation eps = k_a/k_m (the stiffness 1 + eps*cos(omega*t) stays positive)"),
    Variable::parameter("b", 3, Tunable, Start::Real(0.5), (Some(0.0), Some(1e6)), None,
        "half backlash b (dimensionless; total clearance 2b)"),
    Variable::parameter("Fm", 4, Tunable, Start::Real(0.1), BOUNDED, None,
        "mean load Fm"),
    Variable::parameter("Fh", 5, Tunable, Start::Real(0.3), BOUNDED, None,
        "transmission-error excitation amplitude Fh"),
    Variable::parameter("omega", 6, Fixed, Start::Real(1.0), (Some(1e-6), Some(1e6)), None,
        "mesh frequency ratio omega"),
    Variable::parameter("phi", 7, Fixed, Start::Real(0.0), BOUNDED, None,
        "transmission-error phase phi (rad)"),
    Variable::parameter("stepsPerPeriod", 8, Fixed, Start::Integer(200), (Some(1.0), Some(100_000.0)), None,
        "RK4 sub-steps per mesh period 2*pi/omega"),
    Variable::parameter("lyapunovStart", 9, Tunable, Start::Real(0.0), (None, None), None,
        "time from which the Lyapunov estimate accumulates (restarts at the next sub-step grid point when changed)"),
    Variable::parameter("locateContacts", 10, Fixed, Start::Boolean(true), (None, None), None,
        "split RK4 sub-steps at x = +-b, keeping 4th order; false = plain RK4 as in the paper"),
    Variable::input("Fext", 11, 0.0, None,
        "extra force added to the load (for coupling), held constant over a communication step")
        .within(-1e6, 1e6),
    Variable::output("x", 12, Continuous, Start::Real(0.0), None,
        "relative mesh displacement; its start value is the initial condition", &[])
        .within(-1e6, 1e6),
    Variable::output("v", 13, Continuous, Start::Real(0.0), None,
        "dx/dt; its start value is the initial condition", &[])
        .within(-1e6, 1e6),
    Variable::output("a", 14, Continuous, Start::None(VarType::Real), None,
        "d2x/dt2", &[11]),
    Variable::output("meshForce", 15, Continuous, Start::None(VarType::Real), None,
        "dynamic mesh force (1 + eps*cos(omega*t))*f(x) + 2*xi*v", &[]),
    Variable::output("contact", 16, Discrete, Start::None(VarType::Integer), None,
        "+1 drive-side contact (x > b), 0 separated, -1 back-side contact (x < -b)", &[]),
    Variable::output("lyapunov", 17, Continuous, Start::None(VarType::Real), None,
        "running largest Lyapunov exponent per unit time since lyapunovStart (0 before)", &[]),
];

pub struct GearPair;

/// |log2| of the tangent's accumulated scale, and |log-norm| of the Lyapunov reference, that a
/// state may carry: far beyond any run, small enough that the estimate stays finite.
const MAX_TANGENT_EXPONENT: i64 = 1 << 52;
/// Sub-steps since the start stay below 2^53, where f64 still counts them exactly.
const MAX_SUB_STEPS: f64 = 9_007_199_254_740_992.0;

const DOCUMENTATION: &str = r#"<h2>Equation</h2>
<pre>
x'' + 2 xi x' + (1 + eps cos(omega t)) f(x) = Fm + Fext + Fh omega^2 sin(omega t + phi)

f(x) = x - b   (x &gt; b)
       0       (|x| &lt;= b)
       x + b   (x &lt; -b)
</pre>
<p>All quantities are dimensionless (time t = omega_0 * physical time, displacement in units of the
nominal scale b_c of the paper's eq. 16). The mesh force output is
(1 + eps cos omega t) f(x) + 2 xi v, so that a + meshForce = Fm + Fext + Fh omega^2 sin(omega t + phi).
The start values of x and v are the initial condition (settable until fmi2ExitInitializationMode).
Tunable parameters may change between fmi2DoStep calls; the state is kept.</p>
<h2>Solver</h2>
<ul>
<li>Classical 4th-order Runge-Kutta with fixed sub-steps h = 2 pi / (omega stepsPerPeriod) on the grid
t_k = t_start + k h. An fmi2DoStep of any size is covered by sub-steps; a communication point off the
grid gets a partial step and the next step returns to the grid. Results at grid-aligned communication
points do not depend on how the master chops the interval. Time is kept as whole periods + sub-steps +
offset, so t = k T is exact.</li>
<li><code>locateContacts = true</code> (default): each sub-step is integrated with one smooth branch
of f; when it leaves that branch's region the crossing of x = +-b is located and the sub-step is split
there, which keeps 4th order. <code>false</code>: plain RK4 across the kinks (about 2nd order), as the
paper did.</li>
<li>The tangent (variational) equation is integrated in the same stages (f' = 1 in contact, 0 inside
the clearance) and renormalised by exact powers of two; <code>lyapunov</code> is
(ln|delta(t)| - ln|delta(t0)|) / (t - t0) with t0 the first grid point at or after lyapunovStart.</li>
<li>cos(omega t) and sin(omega t + phi) come from a table at half-step resolution; no trigonometric
call per sub-step.</li>
</ul>
"#;

fn params(values: &[f64]) -> Params {
    Params {
        xi: values[XI],
        eps: values[EPS],
        b: values[B],
        fm: values[FM],
        fh: values[FH],
        omega: values[OMEGA],
        phi: values[PHI],
        fext: values[FEXT],
    }
}

fn settings(values: &[f64]) -> Settings {
    Settings {
        steps_per_period: values[STEPS_PER_PERIOD] as u32,
        locate_contacts: values[LOCATE_CONTACTS] != 0.0,
        tangent: true,
    }
}

impl Model for GearPair {
    const INFO: ModelInfo = ModelInfo {
        identifier: "GearPair",
        description: "Spur-gear pair with backlash, time-varying mesh stiffness and transmission \
                      error (Wang, Shan & Chen, Front. Phys. 10:838008, 2022, eq. 17), dimensionless, \
                      integrated with fixed-step RK4 sub-steps",
        variables: VARIABLES,
        units: &[],
        default_stop_time: 100.0 * std::f64::consts::TAU,
        default_step_size: std::f64::consts::TAU,
        documentation: DOCUMENTATION,
    };
    type Sim = Solver;
    type State = SolverState;

    fn start(values: &[f64], start_time: f64) -> Solver {
        Solver::new(
            params(values),
            settings(values),
            start_time,
            values[X],
            values[V],
            values[LYAPUNOV_START],
        )
    }

    fn update(sim: &mut Solver, values: &[f64]) {
        let next = params(values);
        if next != *sim.params() {
            sim.set_params(next);
        }
        if values[LYAPUNOV_START] != sim.lyapunov_start() {
            sim.set_lyapunov_start(values[LYAPUNOV_START]);
        }
    }

    fn output(sim: Option<&Solver>, values: &[f64], start_time: f64, index: usize) -> f64 {
        let p = params(values);
        let (x, v) = sim.map_or((values[X], values[V]), |s| (s.state().x, s.state().v));
        let forcing = || match sim {
            Some(solver) => solver.forcing_now(),
            None => {
                let angle = p.omega * start_time;
                p.forcing(angle.cos(), (angle + p.phi).sin())
            }
        };
        match index {
            X => x,
            V => v,
            A => p.acceleration(forcing(), x, v),
            MESH_FORCE => p.mesh_force(forcing(), x, v),
            CONTACT => Region::of(x, p.b).contact_code() as f64,
            LYAPUNOV => sim.map_or(0.0, Solver::lyapunov),
            other => unreachable!("row {other} is not an output"),
        }
    }

    fn time(sim: &Solver) -> f64 {
        sim.time()
    }

    fn sub_steps_to(sim: &Solver, t: f64) -> u64 {
        sim.grid_point_of(t)
            .steps
            .saturating_sub(sim.grid_point().steps)
    }

    fn advance(sim: &mut Solver, t: f64) {
        let target = sim.grid_point_of(t);
        sim.advance_to(target);
    }

    fn is_finite(sim: &Solver) -> bool {
        sim.is_finite()
    }

    fn state(sim: &Solver) -> SolverState {
        *sim.state()
    }

    fn restore(
        existing: Option<Solver>,
        values: &[f64],
        start_time: f64,
        state: SolverState,
    ) -> Solver {
        let p = params(values);
        let reusable = existing.filter(|s| {
            s.t_start() == start_time
                && *s.settings() == settings(values)
                && s.params().omega == p.omega
                && s.params().phi == p.phi
        });
        let mut solver = reusable.unwrap_or_else(|| Self::start(values, start_time));
        Self::update(&mut solver, values);
        solver.set_state(state);
        solver
    }

    fn write_state(s: &SolverState, out: &mut Writer) {
        for value in [s.x, s.v, s.tangent_x, s.tangent_v] {
            out.f64(value);
        }
        out.i64(s.tangent_exponent);
        out.u64(s.periods);
        out.u32(s.phase_index);
        out.f64(s.offset);
        out.region(s.region);
        out.u8(s.lyapunov_started as u8);
        out.f64(s.lyapunov_time);
        out.f64(s.lyapunov_log_norm);
    }

    fn read_state(r: &mut Reader, values: &[f64], start_time: f64) -> Result<SolverState, String> {
        let state = SolverState {
            x: r.finite("x")?,
            v: r.finite("v")?,
            tangent_x: r.finite("tangent x")?,
            tangent_v: r.finite("tangent v")?,
            tangent_exponent: r.i64()?,
            periods: r.u64()?,
            phase_index: r.u32()?,
            offset: r.finite("offset")?,
            region: r.region()?,
            lyapunov_started: r.flag()?,
            lyapunov_time: r.finite("Lyapunov start time")?,
            lyapunov_log_norm: r.finite("Lyapunov reference")?,
        };
        let steps_per_period = values[STEPS_PER_PERIOD];
        let h = std::f64::consts::TAU / (values[OMEGA] * steps_per_period);
        if state.phase_index as f64 >= steps_per_period {
            return Err(format!(
                "the serialized state has sub-step {} of a period of {steps_per_period}",
                state.phase_index
            ));
        }
        if !(0.0..h).contains(&state.offset) {
            return Err(format!(
                "the serialized state's offset {} is outside one sub-step [0, {h})",
                state.offset
            ));
        }
        // The solver keeps the tangent's largest component in [2^-64, 2^64] (renormalisation).
        let largest = state.tangent_x.abs().max(state.tangent_v.abs());
        if !(RENORMALISE_BELOW..=RENORMALISE_ABOVE).contains(&largest) {
            return Err(format!(
                "the serialized state's tangent vector has largest component {largest:e}, outside [2^-64, 2^64]"
            ));
        }
        // The Lyapunov reference is a time the solver passed, and a log-norm it could reach.
        let period = std::f64::consts::TAU / values[OMEGA];
        let time = start_time
            + state.periods as f64 * period
            + state.phase_index as f64 * h
            + state.offset;
        if state.lyapunov_started && !(start_time..=time).contains(&state.lyapunov_time) {
            return Err(format!(
                "the serialized state's Lyapunov start {} is outside [{start_time}, {time}]",
                state.lyapunov_time
            ));
        }
        if state.tangent_exponent.unsigned_abs() > MAX_TANGENT_EXPONENT as u64
            || state.lyapunov_log_norm.abs() > MAX_TANGENT_EXPONENT as f64
        {
            return Err(format!(
                "the serialized state's tangent scale (2^{}, log-norm reference {}) is beyond reach",
                state.tangent_exponent, state.lyapunov_log_norm
            ));
        }
        // Grid positions must stay exact integers in f64 arithmetic.
        let sub_steps = state.periods as f64 * steps_per_period;
        if sub_steps >= MAX_SUB_STEPS {
            return Err(format!(
                "the serialized state is {} periods in: more than 2^53 sub-steps",
                state.periods
            ));
        }
        Ok(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::{check_table, Causality, Initial};

    #[test]
    fn the_table_is_consistent() {
        check_table(VARIABLES);
        for (row, v) in VARIABLES.iter().enumerate() {
            assert_eq!(v.value_reference as usize, row + 1, "{}", v.name);
        }
    }

    #[test]
    fn the_public_contract_of_design_section_2() {
        use Causality::*;
        // (name, causality, variability, start) exactly as DESIGN.md §2 lists them.
        let contract: &[(&str, Causality, crate::variables::Variability, Start)] = &[
            ("xi", Parameter, Tunable, Start::Real(0.05)),
            ("eps", Parameter, Tunable, Start::Real(0.1)),
            ("b", Parameter, Tunable, Start::Real(0.5)),
            ("Fm", Parameter, Tunable, Start::Real(0.1)),
            ("Fh", Parameter, Tunable, Start::Real(0.3)),
            ("omega", Parameter, Fixed, Start::Real(1.0)),
            ("phi", Parameter, Fixed, Start::Real(0.0)),
            ("stepsPerPeriod", Parameter, Fixed, Start::Integer(200)),
            ("lyapunovStart", Parameter, Tunable, Start::Real(0.0)),
            ("locateContacts", Parameter, Fixed, Start::Boolean(true)),
            ("Fext", Input, Continuous, Start::Real(0.0)),
            ("x", Output, Continuous, Start::Real(0.0)),
            ("v", Output, Continuous, Start::Real(0.0)),
            ("a", Output, Continuous, Start::None(VarType::Real)),
            ("meshForce", Output, Continuous, Start::None(VarType::Real)),
            ("contact", Output, Discrete, Start::None(VarType::Integer)),
            ("lyapunov", Output, Continuous, Start::None(VarType::Real)),
        ];
        assert_eq!(contract.len(), VARIABLES.len());
        for (expected, actual) in contract.iter().zip(VARIABLES) {
            assert_eq!(
                (expected.0, expected.1, expected.2, expected.3),
                (
                    actual.name,
                    actual.causality,
                    actual.variability,
                    actual.start
                )
            );
        }
        assert_eq!(VARIABLES[X].initial, Some(Initial::Exact));
        assert_eq!(VARIABLES[LYAPUNOV].initial, Some(Initial::Calculated));
    }

    #[test]
    fn limits_are_checked() {
        assert!(VARIABLES[XI].check_value(-0.01).is_err());
        assert!(VARIABLES[XI].check_value(f64::NAN).is_err());
        assert!(VARIABLES[FM].check_value(f64::INFINITY).is_err());
        assert!(VARIABLES[EPS].check_value(1.0).is_err());
        assert!(VARIABLES[B].check_value(0.0).is_ok());
        assert!(VARIABLES[STEPS_PER_PERIOD].check_value(0.0).is_err());
    }

    #[test]
    fn lookup_checks_the_type() {
        use crate::variables::lookup;
        assert_eq!(lookup(VARIABLES, 1, VarType::Real), Ok(XI));
        assert!(lookup(VARIABLES, 1, VarType::Integer)
            .unwrap_err()
            .contains("not a Integer"));
        assert!(lookup(VARIABLES, 999, VarType::Real)
            .unwrap_err()
            .contains("unknown"));
        assert_eq!(lookup(VARIABLES, 8, VarType::Integer), Ok(STEPS_PER_PERIOD));
    }
}
