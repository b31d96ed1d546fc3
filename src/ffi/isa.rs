//! The instruction set of the ensembles' hot loop: AVX2 where the CPU has it, the baseline
//! otherwise or when the environment asks for it (`GEARPAIR_ISA=baseline`, for A/B
//! benchmarks). The loop built for AVX2 gives the same bits as the baseline's and runs more
//! lanes per instruction; calling it is sound only on a CPU that has AVX2, so the check lives
//! here, with the library's other `unsafe` code.

#[cfg(target_arch = "x86_64")]
use crate::numerics::lockstep::ChunkRun;
use crate::numerics::lockstep::{self, HotLoop, InstructionSet, Lockstep};
use crate::served::HotLoops;
use std::sync::OnceLock;

/// The ensembles' hot loops of this process, chosen once, at the first FMI 3.0 instantiation:
/// AVX2 where the CPU has it, unless `GEARPAIR_ISA` is exactly `baseline` (any other value is
/// ignored).
pub fn hot_loops() -> &'static HotLoops {
    static LOOPS: OnceLock<HotLoops> = OnceLock::new();
    LOOPS.get_or_init(|| match Avx2::detect() {
        Some(avx2) if !baseline_asked() => HotLoops::of(avx2),
        _ => HotLoops::BASELINE,
    })
}

/// Does the environment ask for the baseline loop?
fn baseline_asked() -> bool {
    std::env::var_os("GEARPAIR_ISA").is_some_and(|isa| isa == "baseline")
}

/// AVX2, present on this CPU: only `detect` makes a value, so holding one proves that code
/// built for AVX2 may run.
#[derive(Clone, Copy)]
pub struct Avx2(());

impl Avx2 {
    /// AVX2, if this CPU has it.
    pub fn detect() -> Option<Avx2> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Some(Avx2(()));
        }
        None
    }
}

impl InstructionSet for Avx2 {
    fn hot_loop<D: Lockstep>(self) -> HotLoop<D> {
        #[cfg(target_arch = "x86_64")]
        return HotLoop {
            wide: avx2_steps::<D, { lockstep::WIDE }>,
            narrow: avx2_steps::<D, { lockstep::NARROW }>,
        };
        // Never reached: `detect` makes no `Avx2` on other architectures.
        #[cfg(not(target_arch = "x86_64"))]
        return HotLoop::BASELINE;
    }
}

/// `lockstep::whole_steps_avx2`, reached only through `Avx2::hot_loop`.
#[cfg(target_arch = "x86_64")]
fn avx2_steps<D: Lockstep, const W: usize>(chunk: ChunkRun<'_, '_, D, W>) {
    // SAFETY: this function is private and handed out only by `Avx2::hot_loop`, which needs an
    // `Avx2`, and only `Avx2::detect` makes one, after finding AVX2 on this CPU.
    unsafe { lockstep::whole_steps_avx2(chunk) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::gear_pair::GearPair;
    use crate::numerics::ensemble::tests::{
        chunks_equal_single_simulators, records_equal_single_simulators,
    };

    /// The loop the FMU runs on this machine keeps every lane equal to its single simulator bit
    /// for bit, as the baseline loop does (`numerics::ensemble`'s tests); on a CPU with AVX2 (and
    /// without `GEARPAIR_ISA=baseline`) that loop is the AVX2 one. The records inside a period
    /// (samplesPerPeriod) too: their shorter runs go through the same loop.
    #[test]
    fn the_loop_for_this_cpu_keeps_lanes_equal_to_single_simulators() {
        let chosen = hot_loops().gear_pair;
        match Avx2::detect() {
            Some(avx2) if !baseline_asked() => {
                let avx2_loop: HotLoop<GearPair> = avx2.hot_loop();
                assert!(same_loops(chosen, avx2_loop), "AVX2 is not used");
            }
            _ => {
                eprintln!("this CPU runs the baseline loop (no AVX2, or GEARPAIR_ISA=baseline)");
                assert!(same_loops(chosen, HotLoops::BASELINE.gear_pair));
            }
        }
        chunks_equal_single_simulators(chosen);
        records_equal_single_simulators(chosen);
    }

    fn same_loops(a: HotLoop<GearPair>, b: HotLoop<GearPair>) -> bool {
        std::ptr::fn_addr_eq(a.wide, b.wide) && std::ptr::fn_addr_eq(a.narrow, b.narrow)
    }
}
