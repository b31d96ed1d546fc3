//! The ensemble's hot loop: whole sub-steps of `WIDTH` lanes with located mode changes, their
//! states and tangent vectors held component by component across the lanes (structure of
//! arrays), so that every RK4 operation is a loop over the lanes that the compiler turns into
//! vector instructions. Each lane's arithmetic is the single kernel's (`fixed_step::Kernel`),
//! operation for operation, so lanes stay equal to single simulators bit for bit; a lane whose
//! trial leaves its mode (or may have) takes the single kernel's slow path alone.

use crate::core::model::{Declaration, PhaseOf, TimeBasis};
use crate::core::vector::{Flow, Tangents, Vector};
use crate::numerics::fixed_step::{renormalise, Kernel, Point};

/// Lanes stepped together.
pub const WIDTH: usize = 8;
/// The most state components the lockstep loop holds (larger models step lane by lane).
pub const MAX_STATES: usize = 2;

type Lanes = [f64; WIDTH];

/// Can declaration `D` step in lockstep? (At most one tangent vector and `MAX_STATES` states.)
pub fn fits<D: Declaration>() -> bool {
    D::State::LEN <= MAX_STATES && D::Tangents::COUNT <= 1 && !D::STATE_LIMITED
}

/// States and tangents component by component: `[component][lane]`.
#[derive(Clone, Copy)]
struct Columns {
    y: [Lanes; MAX_STATES],
    t: [Lanes; MAX_STATES],
}

impl Columns {
    const ZERO: Columns = Columns {
        y: [[0.0; WIDTH]; MAX_STATES],
        t: [[0.0; WIDTH]; MAX_STATES],
    };

    fn put<D: Declaration>(&mut self, i: usize, flow: &Flow<D::State, D::Tangents>) {
        for (c, &x) in flow.y.as_slice().iter().enumerate() {
            self.y[c][i] = x;
        }
        if let Some(t) = flow.tangents.vectors().first() {
            for (c, &x) in t.as_slice().iter().enumerate() {
                self.t[c][i] = x;
            }
        }
    }

    #[inline(always)]
    fn state<D: Declaration>(&self, i: usize) -> D::State {
        let mut y = D::State::zero();
        for (c, x) in y.as_mut_slice().iter_mut().enumerate() {
            *x = self.y[c][i];
        }
        y
    }

    #[inline(always)]
    fn tangent<D: Declaration>(&self, i: usize) -> D::State {
        let mut t = D::State::zero();
        for (c, x) in t.as_mut_slice().iter_mut().enumerate() {
            *x = self.t[c][i];
        }
        t
    }

    fn flow<D: Declaration>(&self, i: usize) -> Flow<D::State, D::Tangents> {
        let mut tangents = D::Tangents::filled(D::State::zero());
        if let Some(t) = tangents.vectors_mut().first_mut() {
            *t = self.tangent::<D>(i);
        }
        Flow {
            y: self.state::<D>(i),
            tangents,
        }
    }

    /// out = self + s·k, every component of every lane (`Flow::along`).
    #[inline(always)]
    fn along_into<D: Declaration>(&self, k: &Columns, s: f64, out: &mut Columns) {
        for c in 0..D::State::LEN {
            for i in 0..WIDTH {
                out.y[c][i] = self.y[c][i] + s * k.y[c][i];
            }
            if D::Tangents::COUNT == 1 {
                for i in 0..WIDTH {
                    out.t[c][i] = self.t[c][i] + s * k.t[c][i];
                }
            }
        }
    }
}

/// The derivatives of every lane at `at` into `k` (`Kernel::derivative` in a bound field).
#[inline(always)]
fn derivatives<D: Declaration>(
    fields: &[D::Field; WIDTH],
    stages: &[D::Stage; WIDTH],
    at: &Columns,
    k: &mut Columns,
) {
    for i in 0..WIDTH {
        let y = at.state::<D>(i);
        for (c, &x) in D::flow(&fields[i], stages[i], &y)
            .as_slice()
            .iter()
            .enumerate()
        {
            k.y[c][i] = x;
        }
        if D::Tangents::COUNT == 1 {
            let t = at.tangent::<D>(i);
            let dt = D::jacobian_times(&fields[i], stages[i], &y, &t);
            for (c, &x) in dt.as_slice().iter().enumerate() {
                k.t[c][i] = x;
            }
        }
    }
}

/// The scratch columns of one RK4 step, kept across the steps of a run.
struct Scratch {
    k: [Columns; 4],
    at: Columns,
}

/// The bits of a flow's first tangent vector (to see whether renormalising changed it).
#[inline(always)]
fn bits<D: Declaration>(flow: &Flow<D::State, D::Tangents>) -> [u64; MAX_STATES] {
    let mut out = [0; MAX_STATES];
    if let Some(t) = flow.tangents.vectors().first() {
        for (slot, x) in out.iter_mut().zip(t.as_slice()) {
            *slot = x.to_bits();
        }
    }
    out
}

/// One RK4 step of every lane from `y` into `end` (`Kernel::rk4` in a bound field).
#[inline(always)]
fn rk4<D: Declaration>(
    fields: &[D::Field; WIDTH],
    stages: &[[D::Stage; WIDTH]; 3],
    y: &Columns,
    dt: f64,
    scratch: &mut Scratch,
    end: &mut Columns,
) {
    let half = 0.5 * dt;
    let Scratch {
        k: [k1, k2, k3, k4],
        at,
    } = scratch;
    derivatives::<D>(fields, &stages[0], y, k1);
    y.along_into::<D>(k1, half, at);
    derivatives::<D>(fields, &stages[1], at, k2);
    y.along_into::<D>(k2, half, at);
    derivatives::<D>(fields, &stages[1], at, k3);
    y.along_into::<D>(k3, dt, at);
    derivatives::<D>(fields, &stages[2], at, k4);
    // k1 + 2·(k2 + k3) + k4 (`Vector::rk4_sum`), into k1
    for c in 0..D::State::LEN {
        for i in 0..WIDTH {
            k1.y[c][i] = k1.y[c][i] + 2.0 * (k2.y[c][i] + k3.y[c][i]) + k4.y[c][i];
        }
        if D::Tangents::COUNT == 1 {
            for i in 0..WIDTH {
                k1.t[c][i] = k1.t[c][i] + 2.0 * (k2.t[c][i] + k3.t[c][i]) + k4.t[c][i];
            }
        }
    }
    y.along_into::<D>(k1, dt / 6.0, end);
}

/// `run` whole sub-steps from sub-step `step` of a cycle for `WIDTH` lanes with located mode
/// changes: their kernels and points, changed in place.
pub fn whole_steps<D: Declaration>(
    kernels: &[Kernel<'_, D, D::Tangents>; WIDTH],
    now: &mut [Point<D, D::Tangents>; WIDTH],
    step: u32,
    run: u32,
    steps_per_cycle: u32,
) {
    let h = kernels[0].clock.h;
    let mut columns = Columns::ZERO;
    for (i, point) in now.iter().enumerate() {
        columns.put::<D>(i, &point.flow);
        kernels[i].scratch().set((point.flow, point.mode));
    }
    let field_of = |i: usize, mode: D::Mode| D::field(&kernels[i].system.params, mode);
    let mut fields: [D::Field; WIDTH] = std::array::from_fn(|i| field_of(i, now[i].mode));
    let mut scratch = Scratch {
        k: [Columns::ZERO; 4],
        at: Columns::ZERO,
    };
    let mut before = Columns::ZERO;
    for s in step..step + run {
        let j = 2 * s as usize;
        let phases: [[PhaseOf<D>; 3]; WIDTH] =
            std::array::from_fn(|i| [j, j + 1, j + 2].map(|k| kernels[i].time.on_grid(k)));
        let stages: [[D::Stage; WIDTH]; 3] = std::array::from_fn(|k| {
            std::array::from_fn(|i| D::stage(&kernels[i].system.params, phases[i][k]))
        });
        std::mem::swap(&mut before, &mut columns);
        rk4::<D>(&fields, &stages, &before, h, &mut scratch, &mut columns);
        for i in 0..WIDTH {
            let kernel = &kernels[i];
            let p = &kernel.system.params;
            let lane_stages = [stages[0][i], stages[1][i], stages[2][i]];
            let (start, end) = (before.state::<D>(i), columns.state::<D>(i));
            let mut flow = columns.flow::<D>(i);
            let mut changed = false;
            if !D::stays(p, now[i].mode, lane_stages, &start, &end) {
                kernel.scratch().set((before.flow::<D>(i), now[i].mode));
                kernel.split_now::<false>(j, 0.0, h, lane_stages);
                let (end, mode) = kernel.scratch().get();
                flow = end;
                changed = true;
                if mode != now[i].mode {
                    now[i].mode = mode;
                    fields[i] = field_of(i, mode);
                }
            }
            if D::Tally::LEN > 0 {
                now[i].tally = now[i].tally.along(&D::tally(p, &start, &flow.y), 1.0);
            }
            let exponent = now[i].lyapunov.tangent_exponent;
            let tangent = bits::<D>(&flow);
            renormalise(&mut now[i].lyapunov, &mut flow.tangents);
            changed |= now[i].lyapunov.tangent_exponent != exponent || bits::<D>(&flow) != tangent;
            if changed {
                columns.put::<D>(i, &flow);
            }
            if !now[i].lyapunov.started && s + 1 < steps_per_cycle {
                now[i].flow = flow;
                now[i].step = s + 1;
                kernel.arrive(&mut now[i]);
            }
        }
    }
    for (i, point) in now.iter_mut().enumerate() {
        point.flow = columns.flow::<D>(i);
        point.step = step + run;
    }
}
