//! The GearPair FMU: the dimensionless model of eq. 17 (`physics`) and its variables table
//! (`table`, a public contract), declared once as a hybrid system with three modes — the
//! branches of the clearance function — and the guards x − b and x + b. The generic drivers
//! serve it as Co-Simulation (RK4 with located and grazing contacts, the Lyapunov vector, the
//! state-transition matrix) and Model Exchange.

pub mod physics;
pub mod table;
#[cfg(test)]
mod tests;

use crate::core::model::{
    Bound, Capabilities, Declaration, Interface, Jump, ModelInfo, Now, Services, Stepping,
};
use crate::core::vector::Numbers;
use crate::models::backlash::{displacement_scale, Region};
use crate::numerics::fixed_step::sub_step;
use crate::numerics::harmonic::{Harmonic, MeshPhase};
use crate::numerics::stability::{largest_stable_step, rk4_stable};
use physics::{Forcing, Params};
use std::f64::consts::TAU;
pub use table::*;

pub struct GearPair;

/// The field of one branch of f: x'' = load − damping·x' − stiffness·(gain·x − offset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BranchField {
    damping: f64,
    branch: crate::models::backlash::Branch,
}

impl Numbers for BranchField {
    const LEN: usize = 3;

    #[inline(always)]
    fn number(&self, i: usize) -> f64 {
        [self.damping, self.branch.gain, self.branch.offset][i]
    }

    #[inline(always)]
    fn from_numbers(number: impl Fn(usize) -> f64) -> Self {
        BranchField {
            damping: number(0),
            branch: crate::models::backlash::Branch {
                gain: number(1),
                offset: number(2),
            },
        }
    }
}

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
<li>Classical 4th-order Runge-Kutta with fixed sub-steps h = (2 pi / omega) / stepsPerPeriod on the grid
t_k = t_start + k h. A step of any size is covered by sub-steps; a communication point off the
grid gets a partial step and the next step returns to the grid. Results at grid-aligned communication
points do not depend on how the master chops the interval. Time is kept as whole periods + sub-steps +
offset, so t = k T is exact. Values for which this RK4 sub-step is unstable are refused, with the
stepsPerPeriod that would be stable.</li>
<li><code>locateContacts = true</code> (default): each sub-step is integrated with one smooth branch
of f; when it leaves that branch's region the crossing of x = +-b is located and the sub-step is split
there, which keeps 4th order. A contact entered and left inside one sub-step (a grazing contact) is
found too: where dx/dt turns back towards the clearance during a sub-step, the cubic Hermite
interpolant of x over the sub-step gives its extremum, and when that lies beyond +-b (confirmed by an
RK4 step to it) the sub-step is split at both crossings. <code>false</code>: plain RK4 across the
kinks (about 2nd order), as the paper did.</li>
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
<li>One call integrates at most a few seconds of work (2e7 RK4 evaluations); longer steps are
refused with the longest step that fits.</li>
</ul>
<h2>Model Exchange</h2>
<ul>
<li>States x, v and the tangent vector (tangentX, tangentV); the importer integrates them. Between
events the right-hand side uses the branch of f fixed at the last event (a smooth right-hand side for
the importer's solver); the event indicators x - b and x + b mark the contact changes, and at an event
the branch of the side the state moves into is taken. Every event that changes the branch reports
valuesOfContinuousStatesChanged = true, so that the importer restarts its integrator across the jump of
the right-hand side. fmi2CompletedIntegratorStep asks for an event when a missed crossing left the
branch inconsistent with x, or to renormalise the tangent vector by a power of two when its norm leaves
[2^-8, 2^8]; <code>lyapunov</code> is then computed as in Co-Simulation, from t0 = lyapunovStart (a
time event).</li>
<li>stepsPerPeriod and locateContacts do not apply; the state-transition-matrix locals read the
identity (there are no Co-Simulation steps).</li>
</ul>
"#;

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

/// The stiffness values that bound the linearisation: separated, and the range of the mesh
/// stiffness 1 + eps·cos(omega·t) in contact.
fn stiffnesses(eps: f64) -> [f64; 4] {
    [0.0, 1.0 - eps, 1.0, 1.0 + eps]
}

/// Refuse stepsPerPeriod / omega / xi / eps for which the RK4 sub-step is unstable, naming the
/// smallest stepsPerPeriod that is stable (checked, so that the advice works).
fn check_stability(values: &[f64]) -> Result<(), String> {
    let (xi, eps, omega) = (values[XI], values[EPS], values[OMEGA]);
    let steps_per_period = values[STEPS_PER_PERIOD];
    let damping = 2.0 * xi;
    let stable = |steps: f64| {
        let h = sub_step(TAU / omega, steps as u32);
        stiffnesses(eps).iter().all(|&k| rk4_stable(h, damping, k))
    };
    if stable(steps_per_period) {
        return Ok(());
    }
    let h = sub_step(TAU / omega, steps_per_period as u32);
    let largest = largest_stable_step(damping, &stiffnesses(eps));
    let limit = VARIABLES[STEPS_PER_PERIOD]
        .max
        .expect("stepsPerPeriod has a maximum");
    let estimate = (TAU / (omega * largest)).ceil().max(1.0);
    let needed = (0..8)
        .map(|k| estimate + k as f64)
        .find(|&n| n <= limit && stable(n));
    let advice = match needed {
        Some(n) => format!("use stepsPerPeriod >= {n}"),
        None => format!("no stepsPerPeriod up to {limit} is stable: raise omega or lower xi"),
    };
    Err(format!(
        "the RK4 sub-step h = (2*pi/omega)/stepsPerPeriod = {h:e} (omega = {omega}, stepsPerPeriod = \
         {steps_per_period}) is unstable for xi = {xi}, eps = {eps}: RK4 is stable up to h = {largest:e} \
         here; {advice}"
    ))
}

impl Declaration for GearPair {
    const INFO: ModelInfo = ModelInfo {
        identifier: "GearPair",
        description: "Spur-gear pair with backlash, time-varying mesh stiffness and transmission \
                      error (Wang, Shan & Chen, Front. Phys. 10:838008, 2022, eq. 17), dimensionless, \
                      integrated with fixed-step RK4 sub-steps",
        variables: VARIABLES,
        default_stop_time: 100.0 * TAU,
        default_step_size: TAU,
        documentation: DOCUMENTATION,
        event_indicators: &[vr(GAP_DRIVE), vr(GAP_BACK)],
        capabilities: Capabilities::HYBRID,
    };
    /// In the order of the serialized codes 0, 1, 2.
    const MODES: &'static [Region] = Region::ALL;
    const STEPPING: Stepping = Stepping::Rk4;
    const GRID_ROWS: &'static [usize] = &[OMEGA, STEPS_PER_PERIOD];
    const SERVICES: Services = Services {
        lyapunov_start: Some(LYAPUNOV_START),
        lyapunov: Some(LYAPUNOV),
        transition: &[STM_XX, STM_XV, STM_VX, STM_VV, STM_EXPONENT],
    };

    /// (x, v)
    type State = [f64; 2];
    type Tangents = [[f64; 2]; 1];
    type Tally = [f64; 0];
    /// (x − b, x + b)
    type Guards = [f64; 2];
    type Mode = Region;
    type Params = Params;
    type Time = Harmonic;
    type Stage = Forcing;
    type Field = BranchField;

    fn params(values: &[f64]) -> Params {
        params(values)
    }

    fn grid(values: &[f64]) -> (f64, u32) {
        (TAU / values[OMEGA], values[STEPS_PER_PERIOD] as u32)
    }

    fn time_basis(values: &[f64], steps_per_cycle: u32, t_start: f64) -> Harmonic {
        Harmonic::new(values[OMEGA], values[PHI], steps_per_cycle, t_start)
    }

    #[inline(always)]
    fn stage(p: &Params, phase: MeshPhase) -> Forcing {
        p.forcing(phase.cos_mesh, phase.sin_error)
    }

    fn initial(values: &[f64]) -> [f64; 2] {
        [values[X], values[V]]
    }

    #[inline(always)]
    fn mode_of(p: &Params, y: &[f64; 2]) -> Option<Region> {
        Some(Region::of(y[0], p.b))
    }

    #[inline(always)]
    fn field(p: &Params, mode: Region) -> BranchField {
        BranchField {
            damping: 2.0 * p.xi,
            branch: mode.branch(p.b),
        }
    }

    #[inline(always)]
    fn flow(field: &BranchField, f: Forcing, y: &[f64; 2]) -> [f64; 2] {
        let spring = field.branch.eval(y[0]);
        [y[1], f.load - field.damping * y[1] - f.stiffness * spring]
    }

    #[inline(always)]
    fn jacobian_times(field: &BranchField, f: Forcing, _y: &[f64; 2], d: &[f64; 2]) -> [f64; 2] {
        let gain = field.branch.gain;
        [d[1], -field.damping * d[1] - f.stiffness * gain * d[0]]
    }

    #[inline(always)]
    fn guards(p: &Params, y: &[f64; 2]) -> [f64; 2] {
        [y[0] - p.b, y[0] + p.b]
    }

    #[inline(always)]
    fn guard_rates(_p: &Params, _mode: Region, _f: Forcing, y: &[f64; 2]) -> [f64; 2] {
        [y[1], y[1]]
    }

    fn guard_scale(p: &Params, _guard: usize) -> f64 {
        displacement_scale(p.b)
    }

    #[inline(always)]
    fn domain(mode: Region) -> &'static [Bound] {
        mode.domain()
    }

    /// `domain`'s reading written out: the region of x, and x turning back towards the
    /// boundary (v changing sign towards the clearance) inside the sub-step.
    #[inline(always)]
    fn stays(
        p: &Params,
        mode: Region,
        _stages: [Forcing; 3],
        start: &[f64; 2],
        end: &[f64; 2],
    ) -> bool {
        let (v0, v1) = (start[1], end[1]);
        // Non-short-circuit `&` and `|`: straight-line code (see `Region::holds`). A maximum
        // turns towards x = +b, a minimum towards x = −b: separated, either matters; in drive
        // contact a minimum; in back contact a maximum.
        let up = (v0 > 0.0) & (v1 < 0.0);
        let down = (v0 < 0.0) & (v1 > 0.0);
        let turns_back =
            (up & (mode != Region::DriveContact)) | (down & (mode != Region::BackContact));
        mode.holds(end[0], p.b) & !turns_back
    }

    fn cross(
        _p: &Params,
        _f: Forcing,
        _y: &[f64; 2],
        from: Region,
        guard: usize,
    ) -> Jump<Region, [f64; 2]> {
        Jump::to(from.across(guard))
    }

    fn locates(values: &[f64]) -> bool {
        values[LOCATE_CONTACTS] != 0.0 && values[B] > 0.0
    }

    fn output(p: &Params, now: &Now<Self>, row: usize) -> f64 {
        let [x, v] = *now.y;
        match row {
            A => p.acceleration(now.stage, x, v),
            MESH_FORCE => p.mesh_force(now.stage, x, v),
            // The mode: in Co-Simulation at a located contact (the displacement at ±b to a
            // rounding, where an early return stops) the one entered; in Model Exchange the
            // one fixed at the last event (a discrete output changes only at events).
            CONTACT => now.mode.contact_code() as f64,
            other => unreachable!("row {other} is not an output of GearPair"),
        }
    }

    fn check(values: &[f64], interface: Interface) -> Result<(), String> {
        match interface {
            Interface::CoSimulation => check_stability(values),
            Interface::ModelExchange => Ok(()),
        }
    }
}
