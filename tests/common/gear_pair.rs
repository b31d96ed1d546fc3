//! GearPair's own facts, for the tests that are about GearPair (and for the reference models
//! of `known`): value references by name (checked against the table by `checked`).

use crate::common::variables::Model;

pub const XI: u32 = 1;
pub const B: u32 = 3;
pub const FH: u32 = 5;
pub const OMEGA: u32 = 6;
pub const STEPS_PER_PERIOD: u32 = 8;
pub const LOCATE: u32 = 10;
pub const X: u32 = 12;
pub const V: u32 = 13;
pub const LYAPUNOV: u32 = 17;
pub const PERIOD: f64 = std::f64::consts::TAU;

/// The served GearPair, with the value references above checked against its table.
pub fn model() -> Model {
    let model = Model::named("GearPair");
    for (vr, name) in [
        (XI, "xi"),
        (B, "b"),
        (FH, "Fh"),
        (OMEGA, "omega"),
        (STEPS_PER_PERIOD, "stepsPerPeriod"),
        (LOCATE, "locateContacts"),
        (X, "x"),
        (V, "v"),
        (LYAPUNOV, "lyapunov"),
    ] {
        assert_eq!(model.var_named(name).value_reference, vr, "{name}");
    }
    model
}

// ---- the equations, for the reference models of the random call sequences -------------------------
//
// x' = v,  v' = Fm + Fext + Fh·ω²·sin(ω·t + φ) − 2·ξ·v − (1 + ε·cos ω·t)·(gain·x − offset)
// δx' = δv,  δv' = −2·ξ·δv − (1 + ε·cos ω·t)·gain·δx
//
// with the branch (gain, offset) of the contact region decided at the last event by where x is:
// (1, b) for x > b, (0, 0) for |x| ≤ b, (1, −b) for x < −b. A state within rounding of a
// boundary (1e-8 of max(b, 1) here) may be on either side; the `contact` output then tells which
// side the FMU took, and the reference follows it.

use crate::common::known::{EventInfo, Observation, Oracle, Values};
use gearpair::core::variables::Variable;
use std::f64::consts::{LN_2, TAU};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Region {
    Back,
    Separated,
    Drive,
}

const REGIONS: [Region; 3] = [Region::Back, Region::Separated, Region::Drive];

impl Region {
    pub fn code(self) -> i32 {
        match self {
            Region::Back => -1,
            Region::Separated => 0,
            Region::Drive => 1,
        }
    }

    /// f(x) = gain·x − offset on this branch.
    fn branch(self, b: f64) -> (f64, f64) {
        match self {
            Region::Back => (1.0, -b),
            Region::Separated => (0.0, 0.0),
            Region::Drive => (1.0, b),
        }
    }

    /// The closed interval of x of this region.
    fn interval(self, b: f64) -> (f64, f64) {
        match self {
            Region::Back => (f64::NEG_INFINITY, -b),
            Region::Separated => (-b, b),
            Region::Drive => (b, f64::INFINITY),
        }
    }

    fn bit(self) -> u8 {
        1 << (self.code() + 1)
    }

    /// The region x is in with the true clearance function.
    pub fn of(x: f64, b: f64) -> Region {
        if x > b {
            Region::Drive
        } else if x < -b {
            Region::Back
        } else {
            Region::Separated
        }
    }
}

/// A set of regions.
type Regions = u8;

/// How close to a boundary counts as "on it" (either side may be taken).
fn margin(b: f64) -> f64 {
    1e-8 * b.max(1.0)
}

/// The regions x may be taken to be in: those whose closed interval is within the margin.
fn regions_near(x: f64, b: f64) -> Regions {
    let m = margin(b);
    REGIONS
        .iter()
        .filter(|r| {
            let (lo, hi) = r.interval(b);
            x >= lo - m && x <= hi + m
        })
        .fold(0, |set, r| set | r.bit())
}

fn only(regions: Regions) -> Option<Region> {
    let mut it = REGIONS.iter().filter(|r| regions & r.bit() != 0);
    match (it.next(), it.next()) {
        (Some(&r), None) => Some(r),
        _ => None,
    }
}

/// Is x in this region with a margin (Some(true)), out of it with a margin (Some(false))?
fn clearly_in(region: Region, x: f64, b: f64) -> Option<bool> {
    let (lo, hi) = region.interval(b);
    let m = margin(b);
    if x > lo + m && x < hi - m {
        Some(true)
    } else if x < lo - m || x > hi + m {
        Some(false)
    } else {
        None
    }
}

/// The tangent vector's norm is kept in [2^-8, 2^8]: is it clearly outside (Some(true)), clearly
/// inside (Some(false)), or within rounding of a limit (None)?
fn tangent_out_of_range(norm: f64) -> Option<bool> {
    let (lo, hi, rel) = (2f64.powi(-8), 2f64.powi(8), 1e-12);
    if norm < lo * (1.0 - rel) || norm > hi * (1.0 + rel) {
        Some(true)
    } else if norm > lo * (1.0 + rel) && norm < hi * (1.0 - rel) {
        Some(false)
    } else {
        None
    }
}

/// Three-valued or: any Some(true) → Some(true); all Some(false) → Some(false); else None.
fn any_of(checks: &[Option<bool>]) -> Option<bool> {
    if checks.contains(&Some(true)) {
        Some(true)
    } else if checks.iter().all(|c| *c == Some(false)) {
        Some(false)
    } else {
        None
    }
}

/// The parameters and inputs the equations use.
struct Parameters {
    xi: f64,
    eps: f64,
    b: f64,
    fm: f64,
    fh: f64,
    omega: f64,
    phi: f64,
    fext: f64,
}

impl Parameters {
    fn of(values: Values) -> Parameters {
        Parameters {
            xi: values.get("xi"),
            eps: values.get("eps"),
            b: values.get("b"),
            fm: values.get("Fm"),
            fh: values.get("Fh"),
            omega: values.get("omega"),
            phi: values.get("phi"),
            fext: values.get("Fext"),
        }
    }

    /// The mesh stiffness and the load at time t.
    fn forcing(&self, t: f64) -> (f64, f64, f64) {
        let stiffness = 1.0 + self.eps * (self.omega * t).cos();
        let excitation = self.fh * self.omega * self.omega;
        (
            stiffness,
            excitation,
            self.fm + self.fext + excitation * (self.omega * t + self.phi).sin(),
        )
    }

    /// The right-hand side at time t on the branch of `region`, with the size of the terms of
    /// each component (for the tolerance).
    fn rhs(&self, t: f64, x: &[f64], region: Region) -> ([f64; 4], [f64; 4]) {
        let (stiffness, excitation, load) = self.forcing(t);
        let (gain, offset) = region.branch(self.b);
        let dv = load - 2.0 * self.xi * x[1] - stiffness * (gain * x[0] - offset);
        let ddv = -2.0 * self.xi * x[3] - stiffness * gain * x[2];
        let size_v = self.fm.abs()
            + self.fext.abs()
            + excitation.abs()
            + (2.0 * self.xi * x[1]).abs()
            + stiffness * ((gain * x[0]).abs() + offset.abs());
        let size_dv = (2.0 * self.xi * x[3]).abs() + stiffness * (gain * x[2]).abs();
        (
            [x[1], dv, x[3], ddv],
            [x[1].abs(), size_v, x[3].abs(), size_dv],
        )
    }

    /// a and meshForce with the true clearance function, and the size of their terms.
    fn acceleration_and_mesh_force(&self, t: f64, x: f64, v: f64) -> (f64, f64, f64) {
        let (stiffness, excitation, load) = self.forcing(t);
        let b = self.b;
        let f = if x > b {
            x - b
        } else if x < -b {
            x + b
        } else {
            0.0
        };
        let mesh_force = stiffness * f + 2.0 * self.xi * v;
        let size = self.fm.abs()
            + self.fext.abs()
            + excitation.abs()
            + (2.0 * self.xi * v).abs()
            + stiffness * (x.abs() + b);
        (load - mesh_force, mesh_force, size)
    }
}

fn close(got: f64, want: f64, size: f64) -> bool {
    (got - want).abs() <= 1e-14 * size + 1e-300
}

/// Is classical RK4 with step h stable for x'' + c·x' + k·x = 0 at every stiffness the motion
/// can have (separated, and 1 + eps·cos ωt in contact)? From the amplification factor
/// R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 at z = h·λ for both eigenvalues λ.
pub fn rk4_stable(h: f64, xi: f64, eps: f64) -> bool {
    let c = 2.0 * xi;
    [0.0, 1.0 - eps, 1.0, 1.0 + eps].iter().all(|&k| {
        let discriminant = c * c - 4.0 * k;
        let roots = if discriminant >= 0.0 {
            let s = discriminant.sqrt();
            [((-c + s) / 2.0, 0.0), ((-c - s) / 2.0, 0.0)]
        } else {
            let s = (-discriminant).sqrt();
            [(-c / 2.0, s / 2.0), (-c / 2.0, -s / 2.0)]
        };
        roots.iter().all(|&(re, im)| {
            let z = (h * re, h * im);
            let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
            let z2 = mul(z, z);
            let z3 = mul(z2, z);
            let z4 = mul(z3, z);
            let r = (
                1.0 + z.0 + z2.0 / 2.0 + z3.0 / 6.0 + z4.0 / 24.0,
                z.1 + z2.1 / 2.0 + z3.1 / 6.0 + z4.1 / 24.0,
            );
            r.0.hypot(r.1) <= 1.0 + 1e-9
        })
    })
}

/// Where the Lyapunov estimate stands.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Lyapunov {
    /// Not started: the first event at or after lyapunovStart starts it (a time event).
    Waiting,
    /// Started at an event at t0, where the tangent's log-norm (with the powers of two removed
    /// so far) was ln0.
    Started { t0: f64, ln0: f64 },
    /// Started at an event that was within rounding of lyapunovStart: where is not known.
    StartedSomewhere,
    /// Started or not: not known.
    Unknown,
}

/// Does an event at t start the estimate (the time event at lyapunovStart)? None within rounding.
fn starts_at(t: f64, start: f64) -> Option<bool> {
    if t >= start {
        Some(true)
    } else if t < start - 1e-9 * start.abs().max(1.0) {
        Some(false)
    } else {
        None
    }
}

/// GearPair's equations, and the discrete state of a Model Exchange run: the possible regions of
/// the branch in use, the powers of two removed from the tangent vector, the Lyapunov estimate.
#[derive(Clone, Debug)]
pub struct Equations {
    regions: Regions,
    exponent: i64,
    lyapunov: Lyapunov,
}

impl Equations {
    pub fn new() -> Equations {
        Equations {
            regions: 0,
            exponent: 0,
            lyapunov: Lyapunov::Waiting,
        }
    }

    fn log_norm(&self, x: &[f64]) -> f64 {
        self.exponent as f64 * LN_2 + x[2].hypot(x[3]).ln()
    }

    /// The Lyapunov bookkeeping of an event at t: whether the estimate runs after it (None: not
    /// known), and the state for either answer (if running, if not).
    fn lyapunov_event(&self, t: f64, start: f64, x: &[f64]) -> (Option<bool>, Lyapunov, Lyapunov) {
        let now = Lyapunov::Started {
            t0: t,
            ln0: self.log_norm(x),
        };
        match (self.lyapunov, starts_at(t, start)) {
            (Lyapunov::Waiting, Some(true)) => (Some(true), now, now),
            (Lyapunov::Waiting, Some(false)) => (Some(false), Lyapunov::Waiting, Lyapunov::Waiting),
            (Lyapunov::Waiting, None) => (None, now, Lyapunov::Waiting),
            (started @ (Lyapunov::Started { .. } | Lyapunov::StartedSomewhere), _) => {
                (Some(true), started, started)
            }
            (Lyapunov::Unknown, Some(true)) => (
                Some(true),
                Lyapunov::StartedSomewhere,
                Lyapunov::StartedSomewhere,
            ),
            (Lyapunov::Unknown, _) => (None, Lyapunov::StartedSomewhere, Lyapunov::Waiting),
        }
    }

    fn sub_step_of(values: Values) -> f64 {
        TAU / (values.get("omega") * values.get("stepsPerPeriod"))
    }

    /// The spectral radius of the monodromy matrix of the contact branch with its forcing
    /// removed, δx'' + 2·ξ·δx' + (1 + ε·cos ω·t)·δx = 0 (a damped Mathieu equation): above 1 the
    /// branch is parametrically unstable and the motion in contact grows without bound
    /// (eps = 0.99 with Fm = 0, found by the random sequences). Classical RK4 of its own with
    /// 2,000 steps per period (rounding about 1e-12), kept per (ξ, ε, ω).
    fn contact_multiplier(xi: f64, eps: f64, omega: f64) -> f64 {
        use std::cell::RefCell;
        use std::collections::HashMap;
        thread_local! {
            static KNOWN: RefCell<HashMap<[u64; 3], f64>> = RefCell::new(HashMap::new());
        }
        let key = [xi, eps, omega].map(f64::to_bits);
        if let Some(rho) = KNOWN.with(|k| k.borrow().get(&key).copied()) {
            return rho;
        }
        let steps = 2000;
        let h = TAU / omega / steps as f64;
        let rate =
            |t: f64, [x, v]: [f64; 2]| [v, -2.0 * xi * v - (1.0 + eps * (omega * t).cos()) * x];
        let mut columns = [[1.0, 0.0], [0.0, 1.0]];
        for column in &mut columns {
            for n in 0..steps {
                let t = n as f64 * h;
                let y = *column;
                let at = |k: [f64; 2], s: f64| [y[0] + s * k[0], y[1] + s * k[1]];
                let k1 = rate(t, y);
                let k2 = rate(t + 0.5 * h, at(k1, 0.5 * h));
                let k3 = rate(t + 0.5 * h, at(k2, 0.5 * h));
                let k4 = rate(t + h, at(k3, h));
                for c in 0..2 {
                    column[c] += h / 6.0 * (k1[c] + 2.0 * (k2[c] + k3[c]) + k4[c]);
                }
            }
        }
        let [[a, c], [b, d]] = columns;
        let (trace, det) = (a + d, a * d - b * c);
        let discriminant = trace * trace - 4.0 * det;
        let rho = if discriminant >= 0.0 {
            (trace.abs() + discriminant.sqrt()) / 2.0
        } else {
            det.abs().sqrt()
        };
        KNOWN.with(|k| k.borrow_mut().insert(key, rho));
        rho
    }

    /// How close to a contact boundary a located crossing is: |v|·(rounding of t).
    fn resolution(read: &Observation) -> f64 {
        1e-9 + 1e3 * read.get("v").abs() * f64::EPSILON * read.time.abs().max(1.0)
    }

    fn gap(x: f64, b: f64) -> f64 {
        (x - b).abs().min((x + b).abs()) / b.max(1.0)
    }
}

impl Default for Equations {
    fn default() -> Equations {
        Equations::new()
    }
}

impl Oracle for Equations {
    fn boxed(&self) -> Box<dyn Oracle> {
        Box::new(self.clone())
    }

    fn typical(&self, v: &Variable) -> Option<(f64, f64)> {
        Some(match v.name {
            "xi" => (0.0, 2.0),
            "eps" => (0.0, 0.999),
            "b" => (0.0, 2.0),
            "omega" => (0.5, 2.0),
            "phi" => (-4.0, 4.0),
            "lyapunovStart" => (-10.0, 50.0),
            "x" | "v" => (-3.0, 3.0),
            "Fm" | "Fh" | "Fext" => (-5.0, 5.0),
            _ => (-1.0, 1.0),
        })
    }

    fn sub_step(&self, values: Values) -> Option<f64> {
        Some(Equations::sub_step_of(values))
    }

    /// Decided with a margin: the same answer for a sub-step 5 % shorter and 5 % longer.
    fn stable(&self, values: Values) -> Option<bool> {
        let (h, xi, eps) = (
            Equations::sub_step_of(values),
            values.get("xi"),
            values.get("eps"),
        );
        let [shorter, longer] = [0.95, 1.05].map(|f| rk4_stable(f * h, xi, eps));
        (shorter == longer).then_some(shorter)
    }

    /// The classical RK4 is stable for h·|λ| below about 2.8; here |λ| ≤ 2·xi + 1.5 (xi ≤ 2 or
    /// so, stiffness ≤ 2); loads, backlash and states far from overflow; the contact branch
    /// not parametrically unstable.
    fn moderate(&self, values: Values, start_time: f64) -> bool {
        let bounded = ["b", "Fm", "Fh", "phi", "Fext", "x", "v", "lyapunovStart"]
            .iter()
            .all(|name| values.get(name).abs() <= 1e3);
        let stable = Equations::sub_step_of(values) * (2.0 * values.get("xi") + 1.5) < 1.5;
        // Not parametrically unstable in contact (the separated band |x| ≤ b is bounded).
        let damped = || {
            let (xi, eps, omega) = (values.get("xi"), values.get("eps"), values.get("omega"));
            Equations::contact_multiplier(xi, eps, omega) <= 1.0 + 1e-9
        };
        bounded && stable && start_time.abs() <= 1e7 && damped()
    }

    fn bounded(&self, values: Values, start_time: f64) -> bool {
        self.moderate(values, start_time)
    }

    /// Within the limits of the table every term of a and meshForce is bounded except the damping
    /// 2·xi·v, as xi has no upper limit. None when rounding decides: 2·xi overflows but xi·v does
    /// not (or the reverse).
    fn start_outputs_finite(&self, values: Values) -> Option<bool> {
        let (xi, v) = (values.get("xi"), values.get("v"));
        let one = (2.0 * xi * v).is_finite();
        let other = (2.0 * (xi * v)).is_finite();
        (one == other).then_some(one)
    }

    /// The contact output is the region of x (the branch the simulator took, on a boundary
    /// within rounding); before the start the Lyapunov exponent is 0.
    fn check_outputs(&self, values: Values, read: &Observation, running: bool, context: &str) {
        let (x, b, contact) = (read.get("x"), values.get("b"), read.get("contact") as i32);
        let regions = regions_near(x, b);
        let allowed = REGIONS
            .iter()
            .any(|r| r.code() == contact && regions & r.bit() != 0);
        assert!(allowed, "{context}: contact {contact} at x = {x}, b = {b}");
        if only(regions).is_some() {
            assert_eq!(
                contact,
                Region::of(x, b).code(),
                "{context}: contact at x = {x}, b = {b}"
            );
        }
        if !running {
            assert_eq!(
                read.get("lyapunov"),
                0.0,
                "{context}: lyapunov before the start"
            );
        }
        assert_eq!(
            read.get("der(x)").to_bits(),
            read.get("v").to_bits(),
            "{context}: der(x) = v"
        );
        assert_eq!(
            read.get("der(tangentX)").to_bits(),
            read.get("tangentV").to_bits(),
            "{context}: der(tangentX) = tangentV"
        );
        for (name, sign) in [("gapDrive", -1.0), ("gapBack", 1.0)] {
            assert_eq!(
                read.get(name).to_bits(),
                (x + sign * b).to_bits(),
                "{context}: {name}"
            );
        }
    }

    fn at_event(&self, values: Values, read: &Observation) -> Option<bool> {
        Some(Equations::gap(read.get("x"), values.get("b")) < Equations::resolution(read))
    }

    /// Without an early return no contact changed strictly inside the step (but with b = 0,
    /// where both branches of f are the same line and there is no kink to locate).
    fn check_no_event_inside(
        &self,
        values: Values,
        before: &Observation,
        after: &Observation,
        context: &str,
    ) {
        let (b, x0, x1) = (values.get("b"), before.get("x"), after.get("x"));
        let resolution = Equations::resolution(after);
        if b > 0.0 && Equations::gap(x0, b) > resolution && Equations::gap(x1, b) > resolution {
            assert_eq!(
                Region::of(x0, b),
                Region::of(x1, b),
                "{context}: the contact changed inside a step that did not return early (x {x0} -> {x1}, b = {b})"
            );
        }
    }

    /// x: Typical in [−3, 3), on a boundary ±b (within rounding) or near one (clearly on one
    /// side); v: Typical, zero or tiny; the tangent: of norm 2^l (l in [−12, 12]) at an angle,
    /// at the limits 2^±8 of renormalisation, zero, or as it is.
    fn states(
        &self,
        values: Values,
        current: &[f64],
        parts: &[(u8, f64, f64)],
    ) -> Option<Vec<f64>> {
        let b = values.get("b");
        let [(sx, ux, wx), (sv, uv, _), (st, ut, wt), ..] = parts else {
            return None;
        };
        let boundary = if *wx < 0.5 { b } else { -b };
        let x = match sx % 10 {
            0..=5 => -3.0 + 6.0 * ux,
            6 | 7 => boundary + ((ux * 5.0) as i32 - 2) as f64 * 1e-12 * b.max(1.0),
            _ => boundary + [-1e-2, -1e-6, 1e-6, 1e-2][(ux * 4.0) as usize % 4] * b.max(1.0),
        };
        let v = match sv % 8 {
            0..=5 => -3.0 + 6.0 * uv,
            6 => 0.0,
            _ => 1e-12f64.copysign(uv - 0.5),
        };
        let tangent = match st % 11 {
            0..=5 => {
                let norm = (-12.0 + 24.0 * ut).exp2();
                [norm * (TAU * wt).cos(), norm * (TAU * wt).sin()]
            }
            6 => [if *ut < 0.5 { 256.0 } else { 1.0 / 256.0 }, 0.0],
            7 => [0.0, 0.0],
            _ => [current[2], current[3]],
        };
        Some(vec![x, v, tangent[0], tangent[1]])
    }

    /// A restore clears the state-transition matrix of the last step.
    fn restored(&self, read: &Observation) -> Observation {
        let mut o = read.clone();
        for (name, value) in [
            ("stmXX", 1.0),
            ("stmXV", 0.0),
            ("stmVX", 0.0),
            ("stmVV", 1.0),
            ("stmExponent", 0.0),
        ] {
            let row = o
                .model
                .info
                .variables
                .iter()
                .position(|v| v.name == name)
                .unwrap();
            if !o.rows[row].is_nan() {
                o.rows[row] = value;
            }
        }
        o
    }

    fn start(&mut self, values: Values, t: f64, x: &[f64]) {
        self.regions = regions_near(x[0], values.get("b"));
        self.exponent = 0;
        self.lyapunov = Lyapunov::Waiting;
        let (known, running, waiting) = self.lyapunov_event(t, values.get("lyapunovStart"), x);
        self.lyapunov = match known {
            Some(true) => running,
            Some(false) => waiting,
            None => Lyapunov::Unknown,
        };
    }

    fn check_exchange(
        &mut self,
        values: Values,
        t: f64,
        x: &[f64],
        running: bool,
        read: &Observation,
        context: &str,
    ) {
        // No Co-Simulation step: the state-transition matrix of none.
        assert_eq!(
            ["stmXX", "stmXV", "stmVX", "stmVV"].map(|n| read.get(n)),
            [1.0, 0.0, 0.0, 1.0],
            "{context}: stm"
        );
        assert_eq!(read.get("stmExponent"), 0.0, "{context}: stmExponent");
        let p = Parameters::of(values);
        let regions = if running {
            self.regions
        } else {
            regions_near(x[0], p.b)
        };
        // The region: the contact output names the branch in use.
        let contact = read.get("contact") as i32;
        let region = REGIONS
            .iter()
            .copied()
            .find(|r| r.code() == contact)
            .unwrap_or_else(|| panic!("{context}: contact = {contact}"));
        assert!(
            regions & region.bit() != 0,
            "{context}: contact {contact} at x = {}, b = {}; the model allows {regions:#05b}",
            x[0],
            p.b
        );
        if running {
            self.regions = region.bit();
        }
        // The right-hand side, on that branch.
        let (dx, size) = p.rhs(t, x, region);
        assert_eq!(
            read.get("der(x)").to_bits(),
            x[1].to_bits(),
            "{context}: der(x) = v"
        );
        assert_eq!(
            read.get("der(tangentX)").to_bits(),
            x[3].to_bits(),
            "{context}: der(tangentX)"
        );
        for (name, i) in [("der(v)", 1), ("der(tangentV)", 3)] {
            let got = read.get(name);
            assert!(
                close(got, dx[i], size[i]),
                "{context}: {name} = {got}, the model has {} at t = {t}, x = {x:?}, {region:?}",
                dx[i]
            );
        }
        if let Some(derivatives) = &read.dx {
            for i in 0..4 {
                assert!(
                    close(derivatives[i], dx[i], size[i]),
                    "{context}: derivative {i} = {}, the model has {}",
                    derivatives[i],
                    dx[i]
                );
            }
        }
        for (name, sign) in [("gapDrive", -1.0), ("gapBack", 1.0)] {
            assert_eq!(
                read.get(name).to_bits(),
                (x[0] + sign * p.b).to_bits(),
                "{context}: {name}"
            );
        }
        let (a, mesh_force, size) = p.acceleration_and_mesh_force(t, x[0], x[1]);
        assert!(
            close(read.get("a"), a, size) && close(read.get("meshForce"), mesh_force, size),
            "{context}: a = {}, meshForce = {}, the model has {a}, {mesh_force}",
            read.get("a"),
            read.get("meshForce")
        );
        // The Lyapunov estimate: 0 until it starts, then the growth of the tangent's log-norm.
        let lyapunov = read.get("lyapunov");
        let expected = match (running, self.lyapunov) {
            (false, _) | (true, Lyapunov::Waiting) => Some((0.0, 0.0)),
            (true, Lyapunov::Started { t0, ln0 }) if t > t0 => {
                let terms = (self.exponent as f64 * LN_2).abs()
                    + x[2].hypot(x[3]).ln().abs()
                    + ln0.abs()
                    + 1.0;
                let value = (self.log_norm(x) - ln0) / (t - t0);
                Some((value, 1e-13 * terms / (t - t0) + 1e-13 * value.abs()))
            }
            (true, Lyapunov::Started { .. }) => Some((0.0, 0.0)),
            (true, Lyapunov::StartedSomewhere | Lyapunov::Unknown) => None,
        };
        match expected {
            Some((value, tolerance)) => assert!(
                (lyapunov - value).abs() <= tolerance,
                "{context}: lyapunov = {lyapunov}, the model has {value} ({:?})",
                self.lyapunov
            ),
            None => assert!(lyapunov.is_finite(), "{context}: lyapunov = {lyapunov}"),
        }
    }

    fn refuses_states(&self, x: &[f64]) -> Option<&'static str> {
        let norm = x[2].hypot(x[3]);
        if x[2] == 0.0 && x[3] == 0.0 {
            Some("has no direction")
        } else if !norm.is_finite() && x.iter().all(|v| v.is_finite()) {
            Some("overflows")
        } else {
            None
        }
    }

    /// An event is asked for when x left the region of the branch in use, or the tangent
    /// vector's norm left [2^-8, 2^8].
    fn event_needed(&self, values: Values, x: &[f64]) -> Option<bool> {
        let region = only(self.regions).expect("the region is known in continuous time");
        any_of(&[
            clearly_in(region, x[0], values.get("b")).map(|inside| !inside),
            tangent_out_of_range(x[2].hypot(x[3])),
        ])
    }

    /// One pass: the tangent vector renormalised by a power of two if its norm left [2^-8, 2^8]
    /// (x and v untouched), the region of x taken, the Lyapunov estimate started at lyapunovStart
    /// (announced as the next time event until then).
    fn event(
        &mut self,
        values: Values,
        t: f64,
        old: &[f64],
        new: &[f64],
        info: EventInfo,
        context: &str,
    ) {
        assert_eq!(
            [new[0], new[1]].map(f64::to_bits),
            [old[0], old[1]].map(f64::to_bits),
            "{context}: x and v are not changed by an event"
        );
        let norm = old[2].hypot(old[3]);
        let renormalised = [new[2], new[3]].map(f64::to_bits) != [old[2], old[3]].map(f64::to_bits);
        if let Some(expected) = tangent_out_of_range(norm) {
            assert_eq!(
                renormalised, expected,
                "{context}: the tangent vector renormalised with |tangent| = {norm}"
            );
        }
        if renormalised {
            let k0 = norm.log2().floor() as i64;
            let k = (k0 - 1..=k0 + 1)
                .find(|&k| {
                    let factor = 2f64.powi(-k as i32);
                    (old[2] * factor).to_bits() == new[2].to_bits()
                        && (old[3] * factor).to_bits() == new[3].to_bits()
                })
                .unwrap_or_else(|| {
                    panic!("{context}: tangent {old:?} became {new:?}: not a power of two")
                });
            assert_eq!(
                tangent_out_of_range(new[2].hypot(new[3])),
                Some(false),
                "{context}: renormalised to {new:?}"
            );
            self.exponent += k;
        }
        // valuesOfContinuousStatesChanged: a renormalised tangent, or a new contact region
        // (the right-hand side's branch), where both regions are known.
        let b = values.get("b");
        if info.reported {
            let (before, after) = (only(self.regions), only(regions_near(new[0], b)));
            match (before, after) {
                (Some(r0), Some(r1)) => assert_eq!(
                    info.states_changed,
                    renormalised || r0 != r1,
                    "{context}: valuesOfContinuousStatesChanged, region {r0:?} -> {r1:?}, \
                     |tangent| = {norm}"
                ),
                _ => assert!(
                    info.states_changed || !renormalised,
                    "{context}: valuesOfContinuousStatesChanged after a renormalisation"
                ),
            }
        }
        self.regions = regions_near(new[0], values.get("b"));
        let start = values.get("lyapunovStart");
        let (known, running, waiting) = self.lyapunov_event(t, start, new);
        if !info.reported {
            self.lyapunov = match known {
                Some(true) => running,
                Some(false) => waiting,
                None => Lyapunov::Unknown,
            };
            return;
        }
        if let Some(known) = known {
            assert_eq!(
                info.next_event_time.is_some(),
                !known,
                "{context}: nextEventTimeDefined at t = {t} with lyapunovStart = {start} ({:?})",
                self.lyapunov
            );
        }
        self.lyapunov = match info.next_event_time {
            Some(next) => {
                assert_eq!(
                    next.to_bits(),
                    start.to_bits(),
                    "{context}: the next time event is lyapunovStart"
                );
                waiting
            }
            None => running,
        };
    }
}
