//! The GearPair FMU: the dimensionless model of eq. 17 (`physics`), its variables table
//! (`table`, a public contract), its Co-Simulation simulator (`cosim`) and its Model Exchange
//! equations (`exchange`).

pub mod cosim;
pub mod exchange;
pub mod physics;
pub mod table;

use crate::core::blob::{Reader, Writer};
use crate::core::model::{Capabilities, CoSimulation, Interface, Model, ModelInfo, Reached};
use crate::models::backlash::{displacement_scale, Region};
use crate::numerics::fixed_step::Arrival;
use crate::numerics::stability::{largest_stable_step, rk4_stable};
use cosim::{Settings, Sim, SimState, RENORMALISE_ABOVE, RENORMALISE_BELOW};
use physics::Params;
use std::f64::consts::TAU;
pub use table::*;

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
The start values of x and v are the initial condition (settable until the end of initialization).
Tunable parameters may change between steps (Co-Simulation) or at events (Model Exchange).</p>
<h2>Co-Simulation</h2>
<ul>
<li>Classical 4th-order Runge-Kutta with fixed sub-steps h = 2 pi / (omega stepsPerPeriod) on the grid
t_k = t_start + k h. A step of any size is covered by sub-steps; a communication point off the
grid gets a partial step and the next step returns to the grid. Results at grid-aligned communication
points do not depend on how the master chops the interval. Time is kept as whole periods + sub-steps +
offset, so t = k T is exact. Values for which this RK4 sub-step is unstable are refused, with the
stepsPerPeriod that would be stable.</li>
<li><code>locateContacts = true</code> (default): each sub-step is integrated with one smooth branch
of f; when it leaves that branch's region the crossing of x = +-b is located and the sub-step is split
there, which keeps 4th order. <code>false</code>: plain RK4 across the kinks (about 2nd order), as the
paper did.</li>
<li>The tangent (variational) equation is integrated in the same stages (f' = 1 in contact, 0 inside
the clearance) and renormalised by exact powers of two; <code>lyapunov</code> is
(ln|delta(t)| - ln|delta(t0)|) / (t - t0) with t0 the first grid point at or after lyapunovStart.</li>
<li><code>stmXX, stmXV, stmVX, stmVV</code> times 2^<code>stmExponent</code>: the state-transition
matrix of the last step, computed when first read by integrating the step again with the variational
equation (for shooting on the Poincare map: one step of n mesh periods gives the monodromy matrix of a
period-n orbit). The identity before the first step and after a restored FMU state. Reading them costs
about one more integration of the step.</li>
<li>cos(omega t) and sin(omega t + phi) come from a table at half-step resolution; no trigonometric
call per sub-step.</li>
</ul>
<h2>Model Exchange</h2>
<ul>
<li>States x, v and the tangent vector (tangentX, tangentV); the importer integrates them. Between
events the right-hand side uses the branch of f fixed at the last event (a smooth right-hand side for
the importer's solver); the event indicators x - b and x + b mark the contact changes, and at an event
the branch of the side the state moves into is taken. fmi2CompletedIntegratorStep asks for an event
when a missed crossing left the branch inconsistent with x, or to renormalise the tangent vector by a
power of two when its norm leaves [2^-8, 2^8]; <code>lyapunov</code> is then computed as in
Co-Simulation, from t0 = lyapunovStart (a time event).</li>
<li>stepsPerPeriod and locateContacts do not apply; the state-transition-matrix locals read the
identity (there are no Co-Simulation steps).</li>
</ul>
"#;

/// A state-transition-matrix row's value.
pub(crate) fn transition_value(transition: &cosim::Transition, row: usize) -> f64 {
    let [xx, xv, vx, vv] = transition.matrix;
    match row {
        STM_XX => xx,
        STM_XV => xv,
        STM_VX => vx,
        STM_VV => vv,
        STM_EXPONENT => transition.exponent as f64,
        other => unreachable!("row {other} is not a state-transition-matrix row"),
    }
}

pub(crate) fn params(values: &[f64]) -> Params {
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
    }
}

/// The stiffness values that bound the linearisation: separated, and the range of the mesh
/// stiffness 1 + eps·cos(omega·t) in contact.
fn stiffnesses(eps: f64) -> [f64; 4] {
    [0.0, 1.0 - eps, 1.0, 1.0 + eps]
}

/// Refuse stepsPerPeriod / omega / xi / eps for which the RK4 sub-step is unstable, naming the
/// stepsPerPeriod that would be stable.
fn check_stability(values: &[f64]) -> Result<(), String> {
    let (xi, eps, omega) = (values[XI], values[EPS], values[OMEGA]);
    let steps_per_period = values[STEPS_PER_PERIOD];
    let h = TAU / (omega * steps_per_period);
    let damping = 2.0 * xi;
    if stiffnesses(eps).iter().all(|&k| rk4_stable(h, damping, k)) {
        return Ok(());
    }
    let largest = largest_stable_step(damping, &stiffnesses(eps));
    let needed = (TAU / (omega * largest)).ceil();
    let limit = VARIABLES[STEPS_PER_PERIOD]
        .max
        .expect("stepsPerPeriod has a maximum");
    let advice = if needed <= limit {
        format!("use stepsPerPeriod >= {needed}")
    } else {
        format!("no stepsPerPeriod up to {limit} is stable: raise omega or lower xi")
    };
    Err(format!(
        "the RK4 sub-step h = 2*pi/(omega*stepsPerPeriod) = {h:e} (omega = {omega}, stepsPerPeriod = \
         {steps_per_period}) is unstable for xi = {xi}, eps = {eps}: RK4 is stable up to h = {largest:e} \
         here; {advice}"
    ))
}

impl Model for GearPair {
    const INFO: ModelInfo = ModelInfo {
        identifier: "GearPair",
        description: "Spur-gear pair with backlash, time-varying mesh stiffness and transmission \
                      error (Wang, Shan & Chen, Front. Phys. 10:838008, 2022, eq. 17), dimensionless, \
                      integrated with fixed-step RK4 sub-steps",
        variables: VARIABLES,
        units: &[],
        default_stop_time: 100.0 * TAU,
        default_step_size: TAU,
        documentation: DOCUMENTATION,
        event_indicators: &[vr(GAP_DRIVE), vr(GAP_BACK)],
        capabilities: Capabilities {
            needs_completed_integrator_step: true,
            step_events: true,
        },
    };

    fn check(values: &[f64], interface: Interface) -> Result<(), String> {
        match interface {
            Interface::CoSimulation => check_stability(values),
            Interface::ModelExchange => Ok(()),
        }
    }
}

impl CoSimulation for GearPair {
    type Sim = Sim;
    type SimState = SimState;

    fn start(values: &[f64], start_time: f64) -> Sim {
        Sim::new(
            params(values),
            settings(values),
            start_time,
            values[X],
            values[V],
            values[LYAPUNOV_START],
            values[POINCARE_CAPACITY] as usize,
        )
    }

    fn update(sim: &mut Sim, values: &[f64]) {
        let next = params(values);
        if next != *sim.params() {
            sim.set_params(next);
        }
        if values[LYAPUNOV_START] != sim.lyapunov_start() {
            sim.set_lyapunov_start(values[LYAPUNOV_START]);
        }
    }

    /// The parameters and the phase are read only by the rows that need them: the instance
    /// computes every output after every step (one call per row).
    fn output(sim: &Sim, values: &[f64], row: usize) -> f64 {
        let y = &sim.point().y;
        let (x, v) = (y.x, y.v);
        let [tangent_x, tangent_v] = y.tangents[0];
        match row {
            X => x,
            V => v,
            A => {
                let p = params(values);
                p.acceleration(sim.forcing_now(&p), x, v)
            }
            MESH_FORCE => {
                let p = params(values);
                p.mesh_force(sim.forcing_now(&p), x, v)
            }
            // The branch the integrator is on, which at a located contact (x = ±b to a
            // rounding, where an early return stops) is the one entered; else that of x.
            CONTACT => {
                let b = values[B];
                let region = match sim.region() {
                    r if r.holds(x, v, b, displacement_scale(b)) => r,
                    _ => Region::of(x, b),
                };
                region.contact_code() as f64
            }
            LYAPUNOV => sim.lyapunov(),
            DER_X => v,
            DER_V => {
                let p = params(values);
                let f = sim.forcing_now(&p);
                f.load - 2.0 * p.xi * v - f.stiffness * sim.region().branch(p.b).eval(x)
            }
            TANGENT_X => tangent_x,
            TANGENT_V => tangent_v,
            DER_TANGENT_X => tangent_v,
            DER_TANGENT_V => {
                let p = params(values);
                let f = sim.forcing_now(&p);
                let gain = sim.region().branch(p.b).gain;
                -2.0 * p.xi * tangent_v - f.stiffness * gain * tangent_x
            }
            GAP_DRIVE => x - values[B],
            GAP_BACK => x + values[B],
            POINCARE_COUNT => sim.record().len() as f64,
            other => unreachable!("row {other} is not an output or local of the simulator"),
        }
    }

    const ON_DEMAND: &'static [usize] = &[STM_XX, STM_XV, STM_VX, STM_VV, STM_EXPONENT];

    fn on_demand(sim: &mut Sim, _values: &[f64], row: usize) -> Result<f64, String> {
        Ok(transition_value(&sim.transition_matrix()?, row))
    }

    fn output_array(sim: &Sim, _values: &[f64], row: usize, out: &mut [f64]) {
        let column = match row {
            POINCARE_TIME => 0,
            POINCARE_X => 1,
            POINCARE_V => 2,
            POINCARE_LYAPUNOV_SUM => 3,
            other => unreachable!("row {other} is not an array"),
        };
        sim.record().column(column, out);
    }

    fn time(sim: &Sim) -> f64 {
        sim.time()
    }

    fn sub_step(sim: &Sim) -> f64 {
        sim.step_size()
    }

    fn sub_steps_to(sim: &Sim, t: f64) -> u64 {
        sim.grid_point_of(t)
            .steps
            .saturating_sub(sim.grid_point().steps)
    }

    fn advance(sim: &mut Sim, t: f64, stop_at_event: bool) -> Reached {
        let target = sim.grid_point_of(t);
        match sim.advance_to(target, stop_at_event) {
            Arrival::Target => Reached::Target,
            Arrival::Crossing => Reached::Event,
        }
    }

    fn is_finite(sim: &Sim) -> bool {
        sim.is_finite()
    }

    fn state(sim: &Sim) -> SimState {
        *sim.point()
    }

    fn restore(existing: Option<Sim>, values: &[f64], start_time: f64, state: SimState) -> Sim {
        let p = params(values);
        let reusable = existing.filter(|s| {
            s.t_start() == start_time
                && *s.settings() == settings(values)
                && s.params().omega == p.omega
                && s.params().phi == p.phi
                && s.record().capacity() == values[POINCARE_CAPACITY] as usize
        });
        let mut sim = reusable.unwrap_or_else(|| Self::start(values, start_time));
        Self::update(&mut sim, values);
        sim.set_point(state);
        sim
    }

    fn write_state(s: &SimState, out: &mut Writer) {
        let [tangent_x, tangent_v] = s.y.tangents[0];
        for value in [s.y.x, s.y.v, tangent_x, tangent_v] {
            out.f64(value);
        }
        out.i64(s.extra.tangent_exponent);
        out.u64(s.cycles);
        out.u32(s.phase);
        out.f64(s.offset);
        s.branch.write(out);
        out.flag(s.extra.started);
        out.f64(s.extra.time);
        out.f64(s.extra.log_norm);
    }

    fn read_state(r: &mut Reader, values: &[f64], start_time: f64) -> Result<SimState, String> {
        let y = cosim::Flow {
            x: r.finite("x")?,
            v: r.finite("v")?,
            tangents: [[r.finite("tangent x")?, r.finite("tangent v")?]],
        };
        let tangent_exponent = r.i64()?;
        let cycles = r.u64()?;
        let phase = r.u32()?;
        let offset = r.finite("offset")?;
        let branch = Region::read(r)?;
        let lyapunov = cosim::Lyapunov {
            tangent_exponent,
            started: r.flag()?,
            time: r.finite("Lyapunov start time")?,
            log_norm: r.finite("Lyapunov reference")?,
        };
        let state = SimState {
            y,
            branch,
            cycles,
            phase,
            offset,
            extra: lyapunov,
        };
        let steps_per_period = values[STEPS_PER_PERIOD];
        let h = TAU / (values[OMEGA] * steps_per_period);
        if state.phase as f64 >= steps_per_period {
            return Err(format!(
                "the serialized state has sub-step {} of a period of {steps_per_period}",
                state.phase
            ));
        }
        if !(0.0..h).contains(&state.offset) {
            return Err(format!(
                "the serialized state's offset {} is outside one sub-step [0, {h})",
                state.offset
            ));
        }
        // The simulator keeps the tangent's largest component in [2^-64, 2^64].
        let [tangent_x, tangent_v] = state.y.tangents[0];
        let largest = tangent_x.abs().max(tangent_v.abs());
        if !(RENORMALISE_BELOW..=RENORMALISE_ABOVE).contains(&largest) {
            return Err(format!(
                "the serialized state's tangent vector has largest component {largest:e}, outside [2^-64, 2^64]"
            ));
        }
        // The Lyapunov reference is a time the simulator passed, and a log-norm it could reach.
        let period = TAU / values[OMEGA];
        let time =
            start_time + state.cycles as f64 * period + state.phase as f64 * h + state.offset;
        if lyapunov.started && !(start_time..=time).contains(&lyapunov.time) {
            return Err(format!(
                "the serialized state's Lyapunov start {} is outside [{start_time}, {time}]",
                lyapunov.time
            ));
        }
        if lyapunov.tangent_exponent.unsigned_abs() > MAX_TANGENT_EXPONENT as u64
            || lyapunov.log_norm.abs() > MAX_TANGENT_EXPONENT as f64
        {
            return Err(format!(
                "the serialized state's tangent scale (2^{}, log-norm reference {}) is beyond reach",
                lyapunov.tangent_exponent, lyapunov.log_norm
            ));
        }
        // Grid positions must stay exact integers in f64 arithmetic.
        if state.cycles as f64 * steps_per_period >= MAX_SUB_STEPS {
            return Err(format!(
                "the serialized state is {} periods in: more than 2^53 sub-steps",
                state.cycles
            ));
        }
        Ok(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn defaults() -> Vec<f64> {
        VARIABLES.iter().map(|v| v.start_value()).collect()
    }

    #[test]
    fn unstable_sub_steps_are_refused_with_the_stable_count() {
        let mut values = defaults();
        assert!(check_stability(&values).is_ok());
        values[STEPS_PER_PERIOD] = 1.0;
        let message = check_stability(&values).unwrap_err();
        assert!(message.contains("use stepsPerPeriod >= 3"), "{message}");
        values[STEPS_PER_PERIOD] = 3.0;
        assert!(check_stability(&values).is_ok());
        // Very slow meshing: the period is long, so is the sub-step.
        let mut slow = defaults();
        slow[OMEGA] = 2e-5;
        let message = check_stability(&slow).unwrap_err();
        assert!(
            message.contains("no stepsPerPeriod up to 100000"),
            "{message}"
        );
        // Heavy damping: the real eigenvalue -2*xi needs h < 2.785/(2 xi).
        let mut damped = defaults();
        damped[XI] = 1e6;
        let message = check_stability(&damped).unwrap_err();
        assert!(message.contains("no stepsPerPeriod"), "{message}");
        damped[XI] = 1000.0;
        let message = check_stability(&damped).unwrap_err();
        let needed: f64 = message
            .split("use stepsPerPeriod >= ")
            .nth(1)
            .unwrap()
            .parse()
            .unwrap();
        assert!(
            (needed - (TAU * 2000.0 / 2.785293563).ceil()).abs() <= 1.0,
            "{message}"
        );
        damped[STEPS_PER_PERIOD] = needed;
        assert!(check_stability(&damped).is_ok());
    }
}
