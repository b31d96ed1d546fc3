//! Nanoseconds per RK4 sub-step: the solver (plain / contact-located, with / without the tangent
//! equation), one fmi2DoStep of a mesh period through the C ABI, and beside them a minimal
//! hand-written loop of the same scheme for the same ODE (the floor). Medians of repeated runs
//! in one process, and the ensemble driver's lanes (GearPairEnsemble) against one trajectory;
//! run with `cargo bench --bench substep`. Times are this thread's CPU time (the kernel's
//! `/proc/thread-self/schedstat`), so that the other processes of a shared machine do not count.

use gearpair::core::model::Declaration;
use gearpair::core::vector::{Flow, Tangents};
use gearpair::models::backlash::Region;
use gearpair::models::gear_pair::physics::Params;
use gearpair::models::gear_pair::GearPair;
use gearpair::numerics::fixed_step::{Clock, Driver, System};
use gearpair::numerics::grid::GridPoint;
use gearpair::numerics::harmonic::Harmonic;
use gearpair::numerics::lockstep::HotLoop;
use gearpair::served::HotLoops;
use std::hint::black_box;

const STEPS_PER_PERIOD: u32 = 200;
const PERIODS: u64 = 20_000;
const REPEATS: usize = 7;

/// This thread's CPU time: nanoseconds on a CPU since it started (the first field of schedstat).
struct CpuClock(f64);

impl CpuClock {
    fn read() -> f64 {
        let text = std::fs::read_to_string("/proc/thread-self/schedstat")
            .expect("the benchmark needs Linux's /proc/thread-self/schedstat");
        let first = text.split_whitespace().next().unwrap_or_default();
        first
            .parse()
            .expect("schedstat starts with nanoseconds on the CPU")
    }

    fn now() -> CpuClock {
        CpuClock(Self::read())
    }

    fn elapsed_ns(&self) -> f64 {
        Self::read() - self.0
    }
}

fn light_load_chaos() -> Params {
    Params {
        xi: 0.05,
        fh: 0.3,
        ..Params::default()
    }
}

fn median_ns_per_step(mut run: impl FnMut() -> f64) -> f64 {
    let steps = (PERIODS * STEPS_PER_PERIOD as u64) as f64;
    let mut samples: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let start = CpuClock::now();
            black_box(run());
            start.elapsed_ns() / steps
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[REPEATS / 2]
}

/// The generic fixed-step driver on GearPair's declaration, with (N = 1) or without (N = 0) the
/// tangent vector.
fn solver_run<const N: usize>(locate_contacts: bool) -> f64 {
    let params = light_load_chaos();
    let period = std::f64::consts::TAU / params.omega;
    let system = System::<GearPair> {
        params,
        locates: locate_contacts,
        lyapunov_start: (N == 1).then_some(0.0),
    };
    let unit = std::f64::consts::FRAC_1_SQRT_2;
    let flow = Flow {
        y: [0.0, 0.0],
        tangents: <[[f64; 2]; N]>::filled([unit, unit]),
    };
    let clock = Clock::new(0.0, period, STEPS_PER_PERIOD);
    let time = Harmonic::new(params.omega, params.phi, STEPS_PER_PERIOD, 0.0);
    let mut solver = Driver::new(system, time, clock, flow, Region::Separated);
    for k in 1..=PERIODS {
        let steps = k * STEPS_PER_PERIOD as u64;
        solver.advance_to::<false>(GridPoint { steps, offset: 0.0 });
    }
    solver.now.flow.y[0]
}

/// The floor: plain RK4 of eq. 17 written out by hand, phase table precomputed.
fn hand_written(tangent: bool) -> f64 {
    let p = light_load_chaos();
    let n = STEPS_PER_PERIOD as usize;
    let h = std::f64::consts::TAU / (p.omega * n as f64);
    let table: Vec<(f64, f64)> = (0..=2 * n)
        .map(|i| {
            let angle = std::f64::consts::PI * i as f64 / n as f64;
            (
                1.0 + p.eps * angle.cos(),
                p.fm + p.fh * p.omega * p.omega * (angle + p.phi).sin(),
            )
        })
        .collect();
    let (b, c) = (p.b, 2.0 * p.xi);
    let f = |x: f64| x - x.clamp(-b, b);
    let df = |x: f64| if x.abs() > b { 1.0 } else { 0.0 };
    let (mut x, mut v, mut dx, mut dv) = (0.0f64, 0.0f64, 1.0f64, 1.0f64);
    for _ in 0..PERIODS {
        for j in 0..n {
            let (k0, l0) = table[2 * j];
            let (k1, l1) = table[2 * j + 1];
            let (k2, l2) = table[2 * j + 2];
            let a1 = l0 - c * v - k0 * f(x);
            let (x2, v2) = (x + 0.5 * h * v, v + 0.5 * h * a1);
            let a2 = l1 - c * v2 - k1 * f(x2);
            let (x3, v3) = (x + 0.5 * h * v2, v + 0.5 * h * a2);
            let a3 = l1 - c * v3 - k1 * f(x3);
            let (x4, v4) = (x + h * v3, v + h * a3);
            let a4 = l2 - c * v4 - k2 * f(x4);
            if tangent {
                let b1 = -c * dv - k0 * df(x) * dx;
                let (dx2, dv2) = (dx + 0.5 * h * dv, dv + 0.5 * h * b1);
                let b2 = -c * dv2 - k1 * df(x2) * dx2;
                let (dx3, dv3) = (dx + 0.5 * h * dv2, dv + 0.5 * h * b2);
                let b3 = -c * dv3 - k1 * df(x3) * dx3;
                let (dx4, dv4) = (dx + h * dv3, dv + h * b3);
                let b4 = -c * dv4 - k2 * df(x4) * dx4;
                dx += h / 6.0 * (dv + 2.0 * (dv2 + dv3) + dv4);
                dv += h / 6.0 * (b1 + 2.0 * (b2 + b3) + b4);
                let largest = dx.abs().max(dv.abs());
                if largest > 1e20 {
                    dx /= largest;
                    dv /= largest;
                }
            }
            x += h / 6.0 * (v + 2.0 * (v2 + v3) + v4);
            v += h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4);
        }
    }
    x + dx * 1e-300
}

/// The floor for `LANES` independent trajectories (xi spread around 0.05) advanced together in one
/// loop, plain RK4 + tangent: ns per sub-step of one trajectory. A single trajectory's sub-step is
/// one long chain of dependent multiply-adds (latency-bound); independent lanes fill the gaps and
/// the SIMD units. This measures what an ensemble interface (several parameter points per
/// instance) could gain; the FMU does not offer one.
fn hand_written_lanes<const LANES: usize>() -> f64 {
    let p = light_load_chaos();
    let n = STEPS_PER_PERIOD as usize;
    let h = std::f64::consts::TAU / (p.omega * n as f64);
    let table: Vec<(f64, f64)> = (0..=2 * n)
        .map(|i| {
            let angle = std::f64::consts::PI * i as f64 / n as f64;
            (
                1.0 + p.eps * angle.cos(),
                p.fm + p.fh * p.omega * p.omega * (angle + p.phi).sin(),
            )
        })
        .collect();
    let b = p.b;
    let c: [f64; LANES] = std::array::from_fn(|lane| 2.0 * (p.xi + 1e-3 * lane as f64));
    let f = |x: f64| x - x.clamp(-b, b);
    let df = |x: f64| if x.abs() > b { 1.0 } else { 0.0 };
    let (mut x, mut v) = ([0.0f64; LANES], [0.0f64; LANES]);
    let (mut dx, mut dv) = ([1.0f64; LANES], [1.0f64; LANES]);
    for _ in 0..PERIODS {
        for j in 0..n {
            let (k0, l0) = table[2 * j];
            let (k1, l1) = table[2 * j + 1];
            let (k2, l2) = table[2 * j + 2];
            for lane in 0..LANES {
                let (x0, v0, c) = (x[lane], v[lane], c[lane]);
                let a1 = l0 - c * v0 - k0 * f(x0);
                let (x2, v2) = (x0 + 0.5 * h * v0, v0 + 0.5 * h * a1);
                let a2 = l1 - c * v2 - k1 * f(x2);
                let (x3, v3) = (x0 + 0.5 * h * v2, v0 + 0.5 * h * a2);
                let a3 = l1 - c * v3 - k1 * f(x3);
                let (x4, v4) = (x0 + h * v3, v0 + h * a3);
                let a4 = l2 - c * v4 - k2 * f(x4);
                let (t0, s0) = (dx[lane], dv[lane]);
                let b1 = -c * s0 - k0 * df(x0) * t0;
                let (t2, s2) = (t0 + 0.5 * h * s0, s0 + 0.5 * h * b1);
                let b2 = -c * s2 - k1 * df(x2) * t2;
                let (t3, s3) = (t0 + 0.5 * h * s2, s0 + 0.5 * h * b2);
                let b3 = -c * s3 - k1 * df(x3) * t3;
                let (t4, s4) = (t0 + h * s3, s0 + h * b3);
                let b4 = -c * s4 - k2 * df(x4) * t4;
                let mut t = t0 + h / 6.0 * (s0 + 2.0 * (s2 + s3) + s4);
                let mut s = s0 + h / 6.0 * (b1 + 2.0 * (b2 + b3) + b4);
                let largest = t.abs().max(s.abs());
                if largest > 1e20 {
                    t /= largest;
                    s /= largest;
                }
                (dx[lane], dv[lane]) = (t, s);
                x[lane] = x0 + h / 6.0 * (v0 + 2.0 * (v2 + v3) + v4);
                v[lane] = v0 + h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4);
            }
        }
    }
    (0..LANES).map(|lane| x[lane] + dx[lane] * 1e-300).sum()
}

/// The ensemble driver: `LANES` GearPair lanes (xi spread around 0.05, the chaotic light load)
/// in lockstep, contact-located with the tangent vector, as the GearPairEnsemble FMU runs them,
/// its chunks run by `hot_loop`.
fn ensemble_run<const LANES: usize>(hot_loop: HotLoop<GearPair>) -> f64 {
    ensemble_periods::<LANES>(PERIODS, hot_loop)
}

/// `ensemble_run` over `periods` mesh periods.
fn ensemble_periods<const LANES: usize>(periods: u64, hot_loop: HotLoop<GearPair>) -> f64 {
    use gearpair::models::gear_pair::{FH, XI};
    use gearpair::numerics::ensemble::Lanes;
    let values: Vec<Vec<f64>> = (0..LANES)
        .map(|lane| {
            let mut v: Vec<f64> = GearPair::INFO
                .variables
                .iter()
                .map(|v| v.start_value())
                .collect();
            v[XI] = 0.05 + 1e-4 * lane as f64;
            v[FH] = 0.3;
            v
        })
        .collect();
    let mut lanes = Lanes::<GearPair>::start(&values, 0.0, 0, hot_loop);
    let steps = periods * STEPS_PER_PERIOD as u64;
    lanes.advance_to(GridPoint { steps, offset: 0.0 }, u64::MAX);
    lanes.points.iter().map(|p| p.flow.y[0]).sum()
}

fn fmu_do_step_run() -> f64 {
    use gearpair::ffi::fmi2::*;
    let guid = std::ffi::CString::new(gearpair::served::fmi2_guids()[0].as_str()).unwrap();
    let callbacks = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let period = std::f64::consts::TAU;
    // SAFETY: valid arguments; the instance is freed at the end.
    unsafe {
        let c = fmi2Instantiate(
            c"bench".as_ptr(),
            1,
            guid.as_ptr(),
            std::ptr::null(),
            &callbacks,
            0,
            0,
        );
        fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        for k in 0..PERIODS {
            fmi2DoStep(c, k as f64 * period, period, 1);
        }
        let mut x = 0.0;
        fmi2GetReal(c, &12, 1, &mut x);
        fmi2FreeInstance(c);
        x
    }
}

fn main() {
    // SUBSTEP_ENSEMBLE_PERIODS=n: only the ensemble case, once over n periods, its lanes' sum of
    // x printed to the last bit (for callgrind, and to check that a change keeps the results),
    // with the hot loop the FMU would use on this CPU (GEARPAIR_ISA=baseline: the baseline's).
    let this_cpu = gearpair::ffi::isa::hot_loops().gear_pair;
    if let Ok(text) = std::env::var("SUBSTEP_ENSEMBLE_PERIODS") {
        let periods: u64 = text
            .parse()
            .expect("SUBSTEP_ENSEMBLE_PERIODS: a whole number");
        let sum = ensemble_periods::<64>(periods, this_cpu);
        println!(
            "ensemble of 64 lanes over {periods} periods: sum of x {sum:e} (bits {:#x})",
            sum.to_bits()
        );
        return;
    }
    println!(
        "GearPair sub-step benchmark: light load xi = 0.05 (chaotic), {STEPS_PER_PERIOD} steps/period, {PERIODS} periods, median of {REPEATS}"
    );
    let floor_plain = median_ns_per_step(|| hand_written(false));
    let floor_tangent = median_ns_per_step(|| hand_written(true));
    let plain = median_ns_per_step(|| solver_run::<0>(false));
    let plain_tangent = median_ns_per_step(|| solver_run::<1>(false));
    let located = median_ns_per_step(|| solver_run::<0>(true));
    let located_tangent = median_ns_per_step(|| solver_run::<1>(true));
    let do_step = median_ns_per_step(fmu_do_step_run);
    // Per trajectory: the run advances LANES trajectories by PERIODS periods.
    let lanes_2 = median_ns_per_step(hand_written_lanes::<2>) / 2.0;
    let lanes_4 = median_ns_per_step(hand_written_lanes::<4>) / 4.0;
    let baseline = HotLoops::BASELINE.gear_pair;
    let ensemble_64 = median_ns_per_step(|| ensemble_run::<64>(baseline)) / 64.0;
    let ensemble_64_cpu = median_ns_per_step(|| ensemble_run::<64>(this_cpu)) / 64.0;
    println!("{:<48} {:>9} {:>9}", "case", "ns/step", "ratio");
    let row = |name: &str, ns: f64, base: f64, base_name: &str| {
        println!("{name:<48} {ns:>9.2} {:>8.2}x  (vs {base_name})", ns / base);
    };
    row(
        "floor: hand-written plain RK4",
        floor_plain,
        floor_plain,
        "itself",
    );
    row(
        "floor: hand-written plain RK4 + tangent",
        floor_tangent,
        floor_tangent,
        "itself",
    );
    row("solver plain RK4", plain, floor_plain, "floor");
    row(
        "solver plain RK4 + tangent",
        plain_tangent,
        floor_tangent,
        "floor + tangent",
    );
    row("solver contact-located RK4", located, plain, "solver plain");
    row(
        "solver contact-located RK4 + tangent",
        located_tangent,
        located,
        "located",
    );
    row(
        "fmi2DoStep of one period (located + tangent)",
        do_step,
        located_tangent,
        "solver located + tangent",
    );
    row(
        "floor + tangent, 2 trajectories in one loop",
        lanes_2,
        floor_tangent,
        "floor + tangent, per trajectory",
    );
    row(
        "floor + tangent, 4 trajectories in one loop",
        lanes_4,
        floor_tangent,
        "floor + tangent, per trajectory",
    );
    row(
        "ensemble of 64 lanes (located + tangent), per lane",
        ensemble_64,
        located_tangent,
        "solver located + tangent",
    );
    // The FMU's loop on this CPU: AVX2 where it has it, else the same baseline again.
    row(
        "  the same, the hot loop for this CPU, per lane",
        ensemble_64_cpu,
        located_tangent,
        "solver located + tangent",
    );
}
