//! The ensemble's hot loop: whole sub-steps of a chunk of lanes with located mode changes. Every
//! number a lane reads or writes — states and tangent vectors, parameters, stage coefficients,
//! bound fields — is held component by component across the lanes (structure of arrays). A
//! sub-step is a loop over the lanes of one lane's whole RK4 step, the single kernel's own
//! `fixed_step::rk4_step`, reading and writing the lanes' columns: the compiler interleaves the
//! lanes' independent chains of operations in vector instructions, and each lane's arithmetic
//! is the single kernel's, so that lanes stay equal to single simulators bit for bit.
//!
//! The loop is built twice: `whole_steps` for the baseline instruction set, and
//! `whole_steps_avx2`, the same body, for CPUs with AVX2 (the ABI layer checks the CPU and
//! chooses, `ffi::isa`). Both give the same bits.
//!
//! What depends only on the time grid and a lane's parameters — the stage coefficients at every
//! grid stage of a cycle — is tabulated once per chunk (`StageTable`), not computed per sub-step.
//! A sub-step is first taken for all lanes assuming that none changes mode, and tested for all
//! lanes at once; only when a lane's trial leaves its mode (or may have), its tangent needs
//! rescaling, or its Lyapunov estimate still waits to start are the lanes settled one by one,
//! a lane that leaves its mode with the single kernel's slow path.

use crate::core::model::Declaration;
use crate::core::vector::{Flow, Numbers, Tangents, Vector};
use crate::numerics::fixed_step::{
    derivative_in, renormalise, rk4_step, Kernel, Point, FLUSH_BELOW, RENORMALISE_ABOVE,
    RENORMALISE_BELOW,
};

/// Lanes stepped together in a chunk: two AVX2 vectors (four SSE2 vectors) per column. A
/// sub-step is one chain of dependent operations, so one vector's chain leaves the arithmetic
/// units waiting; a second, independent one fills the gaps (a chunk's sub-step of 4 lanes took
/// about as long as one of 8).
pub const WIDE: usize = 8;
/// The chunk for the lanes that no wide chunk takes (fewer than `WIDE` active lanes).
pub const NARROW: usize = 4;
/// The most state components the lockstep loop holds (larger models step lane by lane).
pub const MAX_STATES: usize = 2;
/// The most numbers in a lane's parameters, stage coefficients or bound field.
pub const MAX_NUMBERS: usize = 8;

type Column<const W: usize> = [f64; W];

/// A declaration whose parameters, stage coefficients and bound fields are plain numbers, which
/// the lockstep loop can hold in columns.
pub trait Lockstep: Declaration<Params: Numbers, Stage: Numbers, Field: Numbers> {}

impl<D> Lockstep for D where D: Declaration<Params: Numbers, Stage: Numbers, Field: Numbers> {}

/// Can declaration `D` step in lockstep? (At most one tangent vector, `MAX_STATES` states and
/// `MAX_NUMBERS` numbers per value.)
pub fn fits<D: Lockstep>() -> bool {
    D::State::LEN <= MAX_STATES
        && D::Tangents::COUNT <= 1
        && !D::STATE_LIMITED
        && [
            <D::Params as Numbers>::LEN,
            <D::Stage as Numbers>::LEN,
            <D::Field as Numbers>::LEN,
        ]
        .iter()
        .all(|&n| n <= MAX_NUMBERS)
}

/// The numbers of one value per lane, number by number: `[number][lane]`.
#[derive(Clone, Copy)]
struct NumberColumns<const W: usize>([Column<W>; MAX_NUMBERS]);

impl<const W: usize> NumberColumns<W> {
    const ZERO: Self = NumberColumns([[0.0; W]; MAX_NUMBERS]);

    #[inline(always)]
    fn set<N: Numbers>(&mut self, i: usize, value: &N) {
        for c in 0..N::LEN {
            self.0[c][i] = value.number(c);
        }
    }

    #[inline(always)]
    fn lane<N: Numbers>(&self, i: usize) -> N {
        lane_of(&self.0, i)
    }
}

/// Lane `i`'s value from its numbers' columns.
#[inline(always)]
fn lane_of<N: Numbers, const W: usize>(columns: &[Column<W>], i: usize) -> N {
    N::from_numbers(|c| columns[c][i])
}

/// States and tangents component by component: `[component][lane]`.
#[derive(Clone, Copy)]
struct LaneColumns<const W: usize> {
    y: [Column<W>; MAX_STATES],
    t: [Column<W>; MAX_STATES],
}

impl<const W: usize> LaneColumns<W> {
    const ZERO: Self = LaneColumns {
        y: [[0.0; W]; MAX_STATES],
        t: [[0.0; W]; MAX_STATES],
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

    /// Which lanes' tangents `renormalise` would change.
    fn rescaling<D: Declaration>(&self) -> [bool; W] {
        std::array::from_fn(|i| self.rescales::<D>(i))
    }

    /// Would `renormalise` change lane `i`'s tangent? Its test, read on the magnitudes as
    /// floats (a NaN fails every comparison). Non-short-circuit `&` and `|`: with `||` each
    /// component's test was a branch, and the test, at every sub-step, took a third of the
    /// loop's instructions.
    #[inline(always)]
    fn rescales<D: Declaration>(&self, i: usize) -> bool {
        if D::Tangents::COUNT == 0 {
            return false;
        }
        let (mut fits, mut largest_fits) = (true, false);
        for c in 0..D::State::LEN {
            let m = self.t[c][i].abs();
            let not_tiny = (m >= FLUSH_BELOW) | (m == 0.0);
            fits &= (m <= RENORMALISE_ABOVE) & not_tiny;
            largest_fits |= m >= RENORMALISE_BELOW;
        }
        !(fits & largest_fits)
    }
}

/// The stage coefficients of a chunk's lanes at every grid stage of a cycle (they depend only
/// on the lanes' parameters and time bases), `[half·LEN + number][lane]`: computed once, not at
/// every sub-step, and rebuilt when the chunk's lanes or their parameters change.
pub struct StageTable<D: Declaration, const W: usize> {
    lanes: [usize; W],
    params: [D::Params; W],
    columns: Vec<Column<W>>,
}

impl<D: Lockstep, const W: usize> StageTable<D, W> {
    /// The table of lanes `lanes` with these kernels (`Kernel::stage_on_grid` at every stage).
    pub fn new(lanes: [usize; W], kernels: &[Kernel<'_, D, D::Tangents>; W]) -> Self {
        let len = <D::Stage as Numbers>::LEN;
        let halves = 2 * kernels[0].clock.steps_per_cycle as usize + 1;
        let mut columns = vec![[0.0; W]; halves * len];
        for (half, row) in columns.chunks_exact_mut(len).enumerate() {
            for (i, kernel) in kernels.iter().enumerate() {
                let stage = kernel.stage_on_grid(half);
                for (c, column) in row.iter_mut().enumerate() {
                    column[i] = stage.number(c);
                }
            }
        }
        StageTable {
            lanes,
            params: kernels.each_ref().map(|k| k.system.params),
            columns,
        }
    }

    /// Was this table made for these lanes with these kernels' parameters?
    pub fn serves(&self, lanes: [usize; W], kernels: &[Kernel<'_, D, D::Tangents>; W]) -> bool {
        self.lanes == lanes && (0..W).all(|i| self.params[i] == kernels[i].system.params)
    }

    /// The columns of grid stage `half`.
    #[inline(always)]
    fn at(&self, half: usize) -> &[Column<W>] {
        let len = <D::Stage as Numbers>::LEN;
        &self.columns[half * len..(half + 1) * len]
    }
}

/// Is lane `i`'s Lyapunov estimate still to start (at a grid point `Kernel::arrive` checks)?
fn waits_to_start<D: Declaration>(
    kernel: &Kernel<'_, D, D::Tangents>,
    now: &Point<D, D::Tangents>,
) -> bool {
    D::Tangents::COUNT > 0 && kernel.system.lyapunov_start.is_some() && !now.lyapunov.started
}

/// What one call of the hot loop works on: `run` whole sub-steps from sub-step `step` of a
/// cycle (of `steps_per_cycle`) for `W` lanes, their kernels, stage table and points (changed
/// in place).
pub struct ChunkRun<'r, 'k, D: Declaration, const W: usize> {
    pub kernels: &'r [Kernel<'k, D, D::Tangents>; W],
    pub table: &'r StageTable<D, W>,
    pub now: &'r mut [Point<D, D::Tangents>; W],
    pub step: u32,
    pub run: u32,
    pub steps_per_cycle: u32,
}

/// The hot loop of one chunk width as the lanes call it.
pub type ChunkLoop<D, const W: usize> = fn(ChunkRun<'_, '_, D, W>);

/// The hot loop as the lanes call it, compiled for one instruction set: `whole_steps`, or the
/// same body built for a wider set (`InstructionSet`), for wide chunks and for a narrow one.
pub struct HotLoop<D: Declaration> {
    pub wide: ChunkLoop<D, WIDE>,
    pub narrow: ChunkLoop<D, NARROW>,
}

// By hand: derived, they would ask `D: Copy`.
impl<D: Declaration> Clone for HotLoop<D> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Declaration> Copy for HotLoop<D> {}

impl<D: Lockstep> HotLoop<D> {
    /// The loops built for the instruction set the library is built for.
    pub const BASELINE: HotLoop<D> = HotLoop {
        wide: whole_steps::<D, WIDE>,
        narrow: whole_steps::<D, NARROW>,
    };
}

/// An instruction set wider than the one the library is built for (SSE2 on x86-64), which the
/// hot loop can be compiled for (`whole_steps_avx2`). Calling code built for it needs `unsafe`
/// and is sound only on a CPU that has it: the ABI layer checks the CPU and implements this trait
/// (another implementation can only hand out safe function pointers, so it can do no harm).
pub trait InstructionSet: Copy {
    /// The hot loop of declaration `D` compiled for this instruction set.
    fn hot_loop<D: Lockstep>(self) -> HotLoop<D>;
}

/// The whole sub-steps of a chunk run with located mode changes.
// Out of line: one call per run of sub-steps, and the hot loop stays one function in profiles.
#[inline(never)]
pub fn whole_steps<D: Lockstep, const W: usize>(chunk: ChunkRun<'_, '_, D, W>) {
    steps_of(chunk);
}

/// `whole_steps` built for AVX2: the same body, whose loop over the lanes the compiler then
/// vectorises with four numbers per register instead of two. It gives the same bits as `whole_steps`: AVX2 adds
/// wider registers, not other arithmetic (FMA is a feature of its own, not enabled here).
///
/// # Safety
///
/// Code not built for AVX2 calls this with `unsafe`, and only where the CPU has AVX2
/// (`is_x86_feature_detected!("avx2")`): the ABI layer, `ffi::isa`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub fn whole_steps_avx2<D: Lockstep, const W: usize>(chunk: ChunkRun<'_, '_, D, W>) {
    steps_of(chunk);
}

/// The body of `whole_steps`, inlined into each instruction set's copy.
#[inline(always)]
fn steps_of<D: Lockstep, const W: usize>(chunk: ChunkRun<'_, '_, D, W>) {
    let ChunkRun {
        kernels,
        table,
        now,
        step,
        run,
        steps_per_cycle,
    } = chunk;
    let mut lanes = Chunk {
        kernels,
        params: NumberColumns::ZERO,
        fields: NumberColumns::ZERO,
        modes: now.each_ref().map(|point| point.mode),
    };
    let mut after = LaneColumns::ZERO;
    for (i, point) in now.iter().enumerate() {
        after.put::<D>(i, &point.flow);
        kernels[i].scratch().set((point.flow, point.mode));
        lanes.params.set(i, &kernels[i].system.params);
        lanes.bind(i, point.mode);
    }
    let mut waiting = (0..W).any(|i| waits_to_start(&kernels[i], &now[i]));
    let h = kernels[0].clock.h;
    for s in step..step + run {
        let j = 2 * s as usize;
        let stages = [j, j + 1, j + 2].map(|half| table.at(half));
        let before = &after.clone();
        // Into a local that nothing else can reach (`after` escapes to `settle`): the compiler
        // then knows that the step's stores cannot change what it reads, and vectorises the loop
        // over the lanes.
        let mut trial = LaneColumns::ZERO;
        lanes.rk4(stages, before, h, &mut trial);
        after = trial;
        // Non-short-circuit `|`, accumulated in an integer: the lanes' tests are evaluated side
        // by side in vector registers (as `bool`s combined with `&` they were shuffled into
        // bytes and back; as a `fold` they became an out-of-line call).
        let mut to_settle = 0u64;
        for i in 0..W {
            let leaves = !lanes.stays(i, stages, before, &after);
            to_settle |= u64::from(leaves | after.rescales::<D>(i));
        }
        if to_settle != 0 || D::Tally::LEN > 0 || waiting {
            let sub_step = SubStep {
                half: j,
                stages,
                before,
            };
            lanes.settle(now, &sub_step, &mut after);
            if waiting && s + 1 < steps_per_cycle {
                for (i, point) in now.iter_mut().enumerate() {
                    if waits_to_start(&kernels[i], point) {
                        point.flow = after.flow::<D>(i);
                        point.step = s + 1;
                        kernels[i].arrive(point);
                    }
                }
            }
            waiting = (0..W).any(|i| waits_to_start(&kernels[i], &now[i]));
        }
    }
    for (i, point) in now.iter_mut().enumerate() {
        point.flow = after.flow::<D>(i);
        point.mode = lanes.modes[i];
        point.step = step + run;
    }
}

/// The lanes of a chunk as a run holds them: their kernels, parameters, bound fields and modes.
struct Chunk<'k, 'a, D: Lockstep, const W: usize> {
    kernels: &'k [Kernel<'a, D, D::Tangents>; W],
    params: NumberColumns<W>,
    fields: NumberColumns<W>,
    modes: [D::Mode; W],
}

/// The sub-step being taken: its first grid stage, its stage columns and its start.
struct SubStep<'s, const W: usize> {
    half: usize,
    stages: [&'s [Column<W>]; 3],
    before: &'s LaneColumns<W>,
}

impl<D: Lockstep, const W: usize> Chunk<'_, '_, D, W> {
    /// Bind lane `i`'s field in `mode` (`Declaration::field`).
    fn bind(&mut self, i: usize, mode: D::Mode) {
        self.fields
            .set(i, &D::field(&self.kernels[i].system.params, mode));
    }

    /// One RK4 step of every lane from `before` into `after` in its bound field (`Kernel::rk4`).
    /// A loop over the lanes of one lane's whole step, which the compiler vectorises across
    /// lanes, as it does the hand-written floor of `benches/substep.rs`.
    #[inline(always)]
    fn rk4(
        &self,
        stages: [&[Column<W>]; 3],
        before: &LaneColumns<W>,
        h: f64,
        after: &mut LaneColumns<W>,
    ) {
        for i in 0..W {
            let field: D::Field = self.fields.lane(i);
            let lane_stages = stages.map(|st| lane_of::<D::Stage, W>(st, i));
            let (end, _) = rk4_step(&before.flow::<D>(i), h, lane_stages, |stage, y| {
                derivative_in::<D, D::Tangents>(&field, stage, y)
            });
            after.put::<D>(i, &end);
        }
    }

    /// Does lane `i`'s trial from `before` to `after` stay in its mode (`Kernel::stays`)?
    #[inline(always)]
    fn stays(
        &self,
        i: usize,
        stages: [&[Column<W>]; 3],
        before: &LaneColumns<W>,
        after: &LaneColumns<W>,
    ) -> bool {
        let lane_stages = stages.map(|st| lane_of(st, i));
        let (start, end) = (before.state::<D>(i), after.state::<D>(i));
        D::stays(
            &self.params.lane(i),
            self.modes[i],
            lane_stages,
            &start,
            &end,
        )
    }

    /// The lanes whose trial ends in `after` but does not stay in its mode, whose tangent needs
    /// rescaling, or that keep tallies, one by one as `Kernel::step` does it.
    #[inline(never)]
    fn settle(
        &mut self,
        now: &mut [Point<D, D::Tangents>; W],
        sub_step: &SubStep<'_, W>,
        after: &mut LaneColumns<W>,
    ) {
        let h = self.kernels[0].clock.h;
        let before = sub_step.before;
        let rescale = after.rescaling::<D>();
        for i in 0..W {
            let kernel = &self.kernels[i];
            // The lane's trial, in `after`, is the single kernel's (the same arithmetic), so the
            // split starts from it.
            let split = (!self.stays(i, sub_step.stages, before, after)).then(|| {
                let (start, trial) = (before.flow::<D>(i), after.flow::<D>(i));
                split::<D>(kernel, start, self.modes[i], trial, sub_step.half, h)
            });
            if let Some((_, mode)) = split {
                if mode != self.modes[i] {
                    self.modes[i] = mode;
                    now[i].mode = mode;
                    self.bind(i, mode);
                }
            }
            let flow = split.map(|(flow, _)| flow);
            if D::Tally::LEN > 0 {
                let end = flow.map_or_else(|| after.state::<D>(i), |f| f.y);
                let increment = D::tally(&kernel.system.params, &before.state::<D>(i), &end);
                now[i].tally = now[i].tally.along(&increment, 1.0);
            }
            if flow.is_some() || rescale[i] {
                let mut flow = flow.unwrap_or_else(|| after.flow::<D>(i));
                renormalise(&mut now[i].lyapunov, &mut flow.tangents);
                after.put::<D>(i, &flow);
            }
        }
    }
}

/// A lane's sub-step from `start` in `mode`, whose trial ended at `trial`, through the single
/// kernel's slow path: its end and mode.
#[cold]
fn split<D: Lockstep>(
    kernel: &Kernel<'_, D, D::Tangents>,
    start: Flow<D::State, D::Tangents>,
    mode: D::Mode,
    trial: Flow<D::State, D::Tangents>,
    half: usize,
    h: f64,
) -> (Flow<D::State, D::Tangents>, D::Mode) {
    kernel.split_taken(start, mode, trial, half, h)
}
