//! GearPairTorsional: the two-inertia torsional model of the paper's eq. 1, before its reduction
//! to one coordinate, in SI units, for coupling with motors, shafts and loads (`physics`). The
//! mesh phase follows the pinion angle, so the mesh frequency is whatever speed the rest of the
//! drivetrain gives the pinion; at constant pinion speed Ω1 it is the paper's constant mesh
//! frequency z1·Ω1 and δ obeys eq. 14 with m_e = I2/rb2² (I1 → ∞), which `GearPair` solves in
//! dimensionless form. Integrated with fixed RK4 sub-steps of `stepSize` seconds by the shared
//! driver, with the same contact location as `GearPair`.

pub mod exchange;
pub mod physics;
pub mod table;

use crate::core::blob::{Reader, Writer};
use crate::core::model::{Capabilities, CoSimulation, Interface, Model, ModelInfo, Reached};
use crate::models::backlash::{clearance, Region};
use crate::numerics::fixed_step::{Arrival, Clock, Driver, Field, Point, System};
use crate::numerics::stability::{largest_stable_step, rk4_stable};
use physics::{derivative, mesh, Params, State};
pub use table::*;

pub struct GearPairTorsional;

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
<p>Torque in, speed out: inputs T1 (driving torque on the pinion, N.m) and T2 (load torque on the wheel,
N.m, positive = resisting), held constant over a communication step; outputs theta1/omega1 and
theta2/omega2 (rad, rad/s). No output depends directly on an input, so there are no algebraic loops.</p>
<h2>Co-Simulation solver</h2>
<p>The integrated states are theta1, omega1, the relative displacement rb1 theta1 - rb2 theta2 and
its rate (theta2, omega2 are derived), so the mesh deflection does not lose precision as the angles grow.
Classical RK4 with fixed sub-steps of stepSize seconds on the grid t_start + k stepSize, with the
crossings of delta = +-b located and the sub-step split there (locateContacts). The dissipated energy
is integrated alongside; inputWork adds T1 dtheta1 - T2 dtheta2 per sub-step, exact for torques that are
constant over the step, so that inputWork = kineticEnergy + elasticEnergy + dissipatedEnergy (+ the
work of the stiffness and error excitation when eps or ea are not zero) up to the RK4 error. A stepSize
for which RK4 is unstable on the mesh mode is refused, with the largest stable one.</p>
<h2>Model Exchange</h2>
<p>States theta1, omega1, dte, dteRate, dissipatedEnergy and inputWork; event indicators
meshDeflection - b and meshDeflection + b; between events the branch of f fixed at the last event.</p>
"#;

/// The stiffness values bounding the mesh mode's linearisation (per unit m_e), and its damping.
fn mesh_mode(values: &[f64]) -> (f64, [f64; 4]) {
    let p = Params::of(values);
    let m_e = p.equivalent_mass();
    let k = p.km / m_e;
    (p.ch / m_e, [0.0, k * (1.0 - p.eps), k, k * (1.0 + p.eps)])
}

/// Refuse a stepSize for which RK4 is unstable on the mesh mode, naming the largest stable one.
fn check_stability(values: &[f64]) -> Result<(), String> {
    let h = values[STEP_SIZE];
    let (damping, stiffnesses) = mesh_mode(values);
    if stiffnesses.iter().all(|&k| rk4_stable(h, damping, k)) {
        return Ok(());
    }
    let largest = largest_stable_step(damping, &stiffnesses);
    Err(format!(
        "stepSize = {h:e} s is unstable for RK4 on the mesh mode (natural frequency \
         sqrt(km*(1+eps)/m_e) = {:e} rad/s, m_e = {:e} kg): RK4 is stable up to {largest:e} s; use \
         stepSize <= {:.3e} (resolving the mesh period with ~100 steps is accurate)",
        stiffnesses[3].sqrt(),
        Params::of(values).equivalent_mass(),
        0.99 * largest
    ))
}

/// Eq. 1 for the driver; the time does not enter (the mesh phase follows θ1), so no stages.
pub struct Mechanism {
    params: Params,
    locate_contacts: bool,
}

/// The work of the input torques, added per sub-step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Work {
    pub input: f64,
}

impl System for Mechanism {
    type Y = State;
    type Branch = Region;
    type Stage = ();
    type Extra = Work;

    fn locates(&self) -> bool {
        self.locate_contacts && self.params.b != 0.0
    }

    fn stage_on_grid(&self, _half: usize) {}

    fn stage_after(&self, _half: usize, _dt: f64) {}

    fn derivative(&self, field: Field<Region>, _stage: (), y: &State) -> State {
        derivative(&self.params, field, y)
    }

    fn branch_of(&self, y: &State) -> Region {
        Region::of(mesh(&self.params, y).deflection, self.params.b)
    }

    fn exit(&self, from: Region, to: Region) -> (f64, Region) {
        from.exit_towards(to, self.params.b)
    }

    fn gap(&self, y: &State, boundary: f64) -> f64 {
        mesh(&self.params, y).deflection - boundary
    }

    fn gap_rate(&self, y: &State) -> f64 {
        mesh(&self.params, y).rate
    }

    fn gap_scale(&self, boundary: f64) -> f64 {
        boundary.abs()
    }

    /// Torques are constant over the sub-step, so their work is exact for the angles reached.
    fn after_sub_step(&self, work: &mut Work, before: &State, after: &mut State) {
        let p = &self.params;
        work.input +=
            p.t1 * (after.theta1 - before.theta1) - p.t2 * (after.theta2(p) - before.theta2(p));
    }

    fn at_grid_point(&self, _work: &mut Work, _y: &State, _time: impl Fn() -> f64) {}
}

pub type Sim = Driver<Mechanism>;
pub type SimState = Point<Mechanism>;

/// The state vector of the start values (the initial condition).
fn initial_state(p: &Params, values: &[f64]) -> State {
    State::of(
        p,
        values[THETA1],
        values[OMEGA1],
        values[THETA2],
        values[OMEGA2],
    )
}

/// The outputs of a state; shared by both interfaces.
fn output(values: &[f64], y: &State, input_work: f64, region: Region, row: usize) -> f64 {
    let p = Params::of(values);
    let m = mesh(&p, y);
    let spring = clearance(m.deflection, p.b);
    match row {
        THETA1 => y.theta1,
        OMEGA1 => y.omega1,
        THETA2 => y.theta2(&p),
        OMEGA2 => y.omega2(&p),
        MESH_FORCE => m.stiffness * spring + p.ch * m.rate,
        DTE => y.relative,
        MESH_DEFLECTION => m.deflection,
        CONTACT => region.contact_code() as f64,
        DISSIPATED_ENERGY => y.dissipated,
        INPUT_WORK => input_work,
        KINETIC_ENERGY => {
            let omega2 = y.omega2(&p);
            0.5 * (p.i1 * y.omega1 * y.omega1 + p.i2 * omega2 * omega2)
        }
        ELASTIC_ENERGY => 0.5 * m.stiffness * spring * spring,
        DTE_RATE => y.relative_rate,
        GAP_DRIVE => m.deflection - p.b,
        GAP_BACK => m.deflection + p.b,
        _ => {
            let d = derivative(&p, Field::Branch(region), y);
            match row {
                DER_THETA1 => d.theta1,
                DER_OMEGA1 => d.omega1,
                DER_DTE => d.relative,
                DER_DTE_RATE => d.relative_rate,
                DER_DISSIPATED_ENERGY => d.dissipated,
                DER_INPUT_WORK => p.t1 * y.omega1 - p.t2 * y.omega2(&p),
                other => unreachable!("row {other} is not an output"),
            }
        }
    }
}

impl Model for GearPairTorsional {
    const INFO: ModelInfo = ModelInfo {
        identifier: "GearPairTorsional",
        description: "Spur-gear pair as two torsional inertias with backlash, time-varying mesh \
                      stiffness following the pinion angle and static transmission error \
                      (Wang, Shan & Chen 2022, eq. 1), SI units, torque in / speed out",
        variables: VARIABLES,
        units: UNITS,
        default_stop_time: 0.1,
        default_step_size: 1e-4,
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

impl CoSimulation for GearPairTorsional {
    type Sim = Sim;
    type SimState = SimState;

    fn start(values: &[f64], start_time: f64) -> Sim {
        let params = Params::of(values);
        let y = initial_state(&params, values);
        let h = values[STEP_SIZE];
        let clock = Clock {
            t_start: start_time,
            h,
            cycle: h,
            steps_per_cycle: 1,
        };
        let mechanism = Mechanism {
            params,
            locate_contacts: values[LOCATE_CONTACTS] != 0.0,
        };
        Driver::new(mechanism, clock, y, Work { input: 0.0 })
    }

    fn update(sim: &mut Sim, values: &[f64]) {
        let next = Params::of(values);
        let b_changed = next.b != sim.system.params.b;
        sim.system.params = next;
        if b_changed {
            sim.now.branch = sim.system.branch_of(&sim.now.y);
        }
    }

    fn output(sim: &Sim, values: &[f64], row: usize) -> f64 {
        let p = Params::of(values);
        let m = mesh(&p, &sim.now.y);
        // `contact`: the branch the integrator is on, which at a located contact (where an early
        // return stops, the deflection at ±b to a rounding) is the one entered; else the region
        // of the deflection. The other rows use the integrator's branch.
        let region = match sim.now.branch {
            branch if row != CONTACT => branch,
            branch if branch.holds(m.deflection, m.rate, p.b, exchange::scale(&p)) => branch,
            _ => Region::of(m.deflection, p.b),
        };
        output(values, &sim.now.y, sim.now.extra.input, region, row)
    }

    fn time(sim: &Sim) -> f64 {
        sim.time()
    }

    fn sub_step(sim: &Sim) -> f64 {
        sim.clock.h
    }

    fn sub_steps_to(sim: &Sim, t: f64) -> u64 {
        sim.grid_point_of(t)
            .steps
            .saturating_sub(sim.grid_point().steps)
    }

    fn advance(sim: &mut Sim, t: f64, stop_at_event: bool) -> Reached {
        let target = sim.grid_point_of(t);
        let arrival = if stop_at_event {
            sim.advance_to::<true>(target)
        } else {
            sim.advance_to::<false>(target)
        };
        match arrival {
            Arrival::Target => Reached::Target,
            Arrival::Crossing => Reached::Event,
        }
    }

    fn is_finite(sim: &Sim) -> bool {
        let y = &sim.now.y;
        [
            y.theta1,
            y.omega1,
            y.relative,
            y.relative_rate,
            y.dissipated,
            sim.now.extra.input,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    fn state(sim: &Sim) -> SimState {
        sim.now
    }

    fn restore(_existing: Option<Sim>, values: &[f64], start_time: f64, state: SimState) -> Sim {
        let mut sim = Self::start(values, start_time);
        sim.now = state;
        sim
    }

    fn write_state(s: &SimState, out: &mut Writer) {
        let y = &s.y;
        for value in [
            y.theta1,
            y.omega1,
            y.relative,
            y.relative_rate,
            y.dissipated,
            s.extra.input,
        ] {
            out.f64(value);
        }
        out.u64(s.cycles);
        out.f64(s.offset);
        s.branch.write(out);
    }

    fn read_state(r: &mut Reader, values: &[f64], _start_time: f64) -> Result<SimState, String> {
        let y = State {
            theta1: r.finite("theta1")?,
            omega1: r.finite("omega1")?,
            relative: r.finite("relative displacement")?,
            relative_rate: r.finite("relative velocity")?,
            dissipated: r.finite("dissipated energy")?,
        };
        let input = r.finite("input work")?;
        let cycles = r.u64()?;
        let offset = r.finite("offset")?;
        let branch = Region::read(r)?;
        if cycles >= 1 << 53 {
            return Err(format!(
                "the serialized state is {cycles} sub-steps in: more than 2^53"
            ));
        }
        if !(0.0..values[STEP_SIZE]).contains(&offset) {
            return Err(format!(
                "the serialized state's offset {offset} is outside one sub-step"
            ));
        }
        Ok(SimState {
            y,
            branch,
            cycles,
            phase: 0,
            offset,
            extra: Work { input },
        })
    }
}

#[cfg(test)]
mod tests;
