//! GearPairTorsional: the two-inertia torsional model of the paper's eq. 1 in SI units, for
//! coupling with motors, shafts and loads; the same three modes as `GearPair` (the branches of
//! the clearance function). Equations, ports and solver notes: `DOCUMENTATION`.

pub mod physics;
pub mod table;
#[cfg(test)]
mod tests;

use crate::core::model::{
    Bound, Capabilities, Declaration, Interface, Jump, ModelInfo, Now, Services, Stepping,
};
use crate::models::backlash::Region;
use crate::numerics::stability::{largest_stable_step, rk4_stable};
use physics::{component, mesh, omega2, theta2, Params, State};
use std::f64::consts::TAU;
pub use table::*;

pub struct GearPairTorsional;

/// A mesh period must span at least this many sub-steps: RK4 then follows the stiffness and
/// error excitation to within about 1e-5 per mesh period (docs/DESIGN.md, "Resolution").
pub const MIN_STEPS_PER_MESH_PERIOD: f64 = 20.0;

const DOCUMENTATION: &str = r#"<h2>Equations (SI units)</h2>
<pre>
I1 theta1'' = T1 - rb1 F            I2 theta2'' = rb2 F - T2
F = k f(delta) + ch delta'           delta = rb1 theta1 - rb2 theta2 - e
k = km (1 + eps cos(z1 theta1))      e = ea sin(z1 theta1 + phiE)
f(d) = d - b (d &gt; b), 0 (|d| &lt;= b), d + b (d &lt; -b),  b = backlash/2
</pre>
<p>The paper's eq. 1 before the reduction to one coordinate. The mesh phase follows the pinion angle,
so the mesh frequency follows the speed the drivetrain gives the pinion. At constant pinion speed
Omega1 (I1 very large) delta obeys the paper's eq. 14 with m_e = I2/rb2^2, and
meshDeflection / b_c equals GearPair's x with xi = ch/(2 sqrt(km m_e)), omega = z1 Omega1 / omega_0,
omega_0 = sqrt(km/m_e), b = backlash/(2 b_c), Fh = ea/b_c, Fm = T2/(rb2 km b_c), phi = phiE, t = omega_0 t_phys.</p>
<h2>Co-simulation ports</h2>
<p>Torque in, speed out: inputs T1 (driving the pinion) and T2 (resisting on the wheel), held over a
communication step; outputs theta1/omega1, theta2/omega2. No output depends directly on an input.</p>
<h2>Co-Simulation solver</h2>
<p>Integrated states: theta1, omega1, the relative displacement rb1 theta1 - rb2 theta2 and its rate
(theta2, omega2 derived), so the mesh deflection keeps its precision as the angles grow. Classical RK4 with
fixed sub-steps of stepSize on the grid t_start + k stepSize, split where delta crosses +-b (locateContacts).
inputWork adds T1 dtheta1 - T2 dtheta2 per sub-step, exact for held torques: inputWork = kineticEnergy +
elasticEnergy + dissipatedEnergy (+ the work of the stiffness and error excitation when eps or ea are not
zero) up to the RK4 error. Refused: a stepSize for which RK4 is unstable on the mesh mode (with the largest
stable one), and a step in which a mesh period 2 pi/(z1 |omega1|) spans fewer than 20 sub-steps (undone,
with the stepSize that resolves it).</p>
<h2>Model Exchange</h2>
<p>States theta1, omega1, dte, dteRate, dissipatedEnergy and inputWork; event indicators
meshDeflection - b and meshDeflection + b; between events the branch of f fixed at the last event;
every event that changes the branch reports valuesOfContinuousStatesChanged = true.</p>
"#;

/// Refuse a stepSize for which RK4 is unstable on the mesh mode (its linearisation at the
/// stiffness values between km·(1 − eps) and km·(1 + eps), per unit m_e), naming the largest
/// stable one when stepSize can take it.
fn check_stability(values: &[f64]) -> Result<(), String> {
    let (p, h) = (Params::of(values), values[STEP_SIZE]);
    let m_e = p.equivalent_mass();
    let (damping, k) = (p.ch / m_e, p.km / m_e);
    let stiffnesses = [0.0, k * (1.0 - p.eps), k, k * (1.0 + p.eps)];
    let stable = |h: f64| stiffnesses.iter().all(|&k| rk4_stable(h, damping, k));
    if stable(h) {
        return Ok(());
    }
    let largest = largest_stable_step(damping, &stiffnesses);
    let suggestion = 0.99 * largest;
    let lowest = VARIABLES[STEP_SIZE].min.expect("stepSize has a minimum");
    let advice = if suggestion >= lowest && stable(suggestion) {
        format!("use stepSize <= {suggestion:.3e} (resolving the mesh period with ~100 steps is accurate)")
    } else {
        format!("no stepSize down to its minimum {lowest:e} s is stable: lower km or ch, or raise I1, I2")
    };
    Err(format!(
        "stepSize = {h:e} s is unstable for RK4 on the mesh mode (natural frequency \
         sqrt(km*(1+eps)/m_e) = {:e} rad/s, damping ch/m_e = {damping:e} 1/s, m_e = {m_e:e} kg): \
         RK4 is stable up to {largest:e} s; {advice}",
        stiffnesses[3].sqrt(),
    ))
}

impl Declaration for GearPairTorsional {
    const INFO: ModelInfo = ModelInfo {
        identifier: "GearPairTorsional",
        description: "Spur-gear pair as two torsional inertias with backlash, time-varying mesh \
                      stiffness following the pinion angle and static transmission error \
                      (Wang, Shan & Chen 2022, eq. 1), SI units, torque in / speed out",
        variables: VARIABLES,
        default_stop_time: 0.1,
        default_step_size: 1e-4,
        documentation: DOCUMENTATION,
        event_indicators: &[vr(GAP_DRIVE), vr(GAP_BACK)],
        capabilities: Capabilities::HYBRID,
    };
    const MODES: &'static [Region] = Region::ALL;
    const STEPPING: Stepping = Stepping::Rk4;
    const SERVICES: Services = Services::NONE;
    /// Five sin_cos calls per RK4 step (the mesh phase follows the pinion angle).
    const RK4_COST: u64 = 4;

    type State = State;
    type Tangents = [State; 0];
    /// The work of the input torques.
    type Tally = [f64; 1];
    /// (δ − b, δ + b)
    type Guards = [f64; 2];
    type Mode = Region;
    type Params = Params;
    crate::autonomous!();
    type Field = (Params, Region);

    fn params(values: &[f64]) -> Params {
        Params::of(values)
    }

    /// One sub-step per cycle: the time does not enter.
    fn grid(values: &[f64]) -> (f64, u32) {
        (values[STEP_SIZE], 1)
    }

    /// (θ1, ω1, rb1·θ1 − rb2·θ2, its rate, no energy dissipated yet)
    fn initial(values: &[f64]) -> State {
        let (p, theta1, omega1) = (Params::of(values), values[THETA1], values[OMEGA1]);
        let relative = p.rb1 * theta1 - p.rb2 * values[THETA2];
        [
            theta1,
            omega1,
            relative,
            p.rb1 * omega1 - p.rb2 * values[OMEGA2],
            0.0,
        ]
    }

    fn mode_of(p: &Params, y: &State) -> Option<Region> {
        Some(Region::of(mesh(p, y).deflection, p.b))
    }

    fn field(p: &Params, mode: Region) -> (Params, Region) {
        (*p, mode)
    }

    fn flow(&(p, mode): &(Params, Region), _stage: (), y: &State) -> State {
        physics::derivative(&p, mode, y)
    }

    fn jacobian_times(&(p, mode): &(Params, Region), _stage: (), y: &State, dy: &State) -> State {
        physics::jacobian_times(&p, mode, y, dy)
    }

    fn guards(p: &Params, y: &State) -> [f64; 2] {
        let deflection = mesh(p, y).deflection;
        [deflection - p.b, deflection + p.b]
    }

    fn guard_rates(p: &Params, _mode: Region, _stage: (), y: &State) -> [f64; 2] {
        let rate = mesh(p, y).rate;
        [rate, rate]
    }

    /// Metres: half the backlash, at least a nanometre.
    fn guard_scale(p: &Params, _guard: usize) -> f64 {
        p.b.max(1e-9)
    }

    fn domain(mode: Region) -> &'static [Bound] {
        mode.domain()
    }

    fn cross(
        _p: &Params,
        _stage: (),
        _y: &State,
        from: Region,
        guard: usize,
    ) -> Jump<Region, State> {
        Jump::to(from.across(guard))
    }

    fn locates(values: &[f64]) -> bool {
        values[LOCATE_CONTACTS] != 0.0 && values[BACKLASH] != 0.0
    }

    /// Torques are constant over the sub-step, so their work is exact for the angles reached.
    fn tally(p: &Params, before: &State, after: &State) -> [f64; 1] {
        let pinion = after[component::PINION_ANGLE] - before[component::PINION_ANGLE];
        [p.t1 * pinion - p.t2 * (theta2(p, after) - theta2(p, before))]
    }

    fn tally_rate(p: &Params, _stage: (), y: &State) -> [f64; 1] {
        [p.t1 * y[component::PINION_SPEED] - p.t2 * omega2(p, y)]
    }

    fn output(p: &Params, now: &Now<Self>, row: usize) -> f64 {
        let y = now.y;
        match row {
            THETA2 => theta2(p, y),
            OMEGA2 => omega2(p, y),
            MESH_FORCE => physics::mesh_force(p, y),
            MESH_DEFLECTION => mesh(p, y).deflection,
            // The mode: in Co-Simulation at a located contact (the displacement at ±b to a
            // rounding, where an early return stops) the one entered; in Model Exchange the
            // one fixed at the last event (a discrete output changes only at events).
            CONTACT => now.mode.contact_code() as f64,
            KINETIC_ENERGY => {
                let w2 = omega2(p, y);
                let w1 = y[component::PINION_SPEED];
                0.5 * (p.i1 * w1 * w1 + p.i2 * w2 * w2)
            }
            ELASTIC_ENERGY => physics::elastic_energy(p, y),
            other => unreachable!("row {other} is not an output of GearPairTorsional"),
        }
    }

    fn check(values: &[f64], interface: Interface) -> Result<(), String> {
        match interface {
            Interface::CoSimulation => check_stability(values),
            Interface::ModelExchange => Ok(()),
        }
    }

    const STATE_LIMITED: bool = true;

    /// The sub-step must resolve the mesh period at the pinion speed reached.
    fn step_limit(p: &Params, y: &State) -> f64 {
        TAU / (p.z1 * y[component::PINION_SPEED].abs() * MIN_STEPS_PER_MESH_PERIOD)
    }

    fn explain_step_limit(p: &Params, y: &State, h: f64) -> String {
        let speed = y[component::PINION_SPEED];
        let period = TAU / (p.z1 * speed.abs());
        format!(
            "at the pinion speed {speed:e} rad/s a mesh period 2*pi/(z1*|omega1|) = {period:e} s \
             spans {:.2} sub-steps of stepSize {h:e} s, fewer than the {MIN_STEPS_PER_MESH_PERIOD} \
             that resolve the mesh excitation: use stepSize <= {:.3e} for this speed",
            period / h,
            period / MIN_STEPS_PER_MESH_PERIOD
        )
    }
}
