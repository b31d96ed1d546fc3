//! A time basis for models forced at one frequency (GearPair's mesh frequency omega): the phase
//! `cos(omega·t)`, `sin(omega·t)`, `sin(omega·t + phi)`.
//!
//! On the sub-step grid it comes from a table over one cycle at half-step resolution (the RK4
//! stage times); off the grid it is rotated from the nearest table entry by a small angle; no
//! trigonometric call per sub-step. Model Exchange evaluates it with libm at the importer's time.

use crate::core::model::TimeBasis;
use std::f64::consts::TAU;

/// The mesh phase at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeshPhase {
    pub cos_mesh: f64,
    pub sin_mesh: f64,
    /// sin(omega·t + phi)
    pub sin_error: f64,
}

/// The phase over one cycle of `steps_per_cycle` sub-steps, from t_start.
#[derive(Clone, Debug, PartialEq)]
pub struct Harmonic {
    omega: f64,
    phi: f64,
    cos_phi: f64,
    sin_phi: f64,
    /// Phase at t_start + i·h/2 for i = 0..=2·steps_per_cycle.
    table: Vec<MeshPhase>,
}

impl Harmonic {
    pub fn new(omega: f64, phi: f64, steps_per_cycle: u32, t_start: f64) -> Harmonic {
        let half_steps = 2 * steps_per_cycle as usize;
        let phase0 = (omega * t_start).rem_euclid(TAU);
        let table = (0..=half_steps)
            .map(|i| {
                let angle = phase0 + TAU * i as f64 / half_steps as f64;
                MeshPhase {
                    cos_mesh: angle.cos(),
                    sin_mesh: angle.sin(),
                    sin_error: (angle + phi).sin(),
                }
            })
            .collect();
        Harmonic {
            omega,
            phi,
            cos_phi: phi.cos(),
            sin_phi: phi.sin(),
            table,
        }
    }
}

impl TimeBasis for Harmonic {
    type Phase = MeshPhase;

    #[inline(always)]
    fn on_grid(&self, half: usize) -> MeshPhase {
        self.table[half]
    }

    // Always inlined: where a model ignores the stage (GearPair's guard rates and crossings in
    // the slow path of a sub-step) the compiler then drops the rotation and its divisions.
    #[inline(always)]
    fn after(&self, half: usize, dt: f64) -> MeshPhase {
        let base = self.table[half];
        let (sin_d, cos_d) = small_angle_sin_cos(self.omega * dt);
        let cos_mesh = base.cos_mesh * cos_d - base.sin_mesh * sin_d;
        let sin_mesh = base.sin_mesh * cos_d + base.cos_mesh * sin_d;
        MeshPhase {
            cos_mesh,
            sin_mesh,
            sin_error: sin_mesh * self.cos_phi + cos_mesh * self.sin_phi,
        }
    }

    fn at(&self, t: f64) -> MeshPhase {
        let angle = self.omega * t;
        MeshPhase {
            cos_mesh: angle.cos(),
            sin_mesh: angle.sin(),
            sin_error: (angle + self.phi).sin(),
        }
    }
}

/// sin and cos of an angle that is usually a fraction of one sub-step's phase advance.
#[inline(always)]
fn small_angle_sin_cos(angle: f64) -> (f64, f64) {
    // (NaN takes libm's way too.)
    if angle.abs().partial_cmp(&0.25) != Some(std::cmp::Ordering::Less) {
        return angle.sin_cos();
    }
    // Taylor series to the 15th / 14th power: truncation below 1e-21 for |angle| < 0.25,
    // in Horner form 1 − a²/n·(1 − a²/m·(…)).
    let a2 = angle * angle;
    let term = |n: f64, rest: f64| 1.0 - a2 / n * rest;
    let sin = angle
        * term(
            6.0,
            term(
                20.0,
                term(42.0, term(72.0, term(110.0, term(156.0, term(210.0, 1.0))))),
            ),
        );
    let cos = term(
        2.0,
        term(
            12.0,
            term(30.0, term(56.0, term(90.0, term(132.0, term(182.0, 1.0))))),
        ),
    );
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_angle_sin_cos_matches_libm() {
        for i in -100..=100 {
            let angle = i as f64 * 0.0025;
            let (s, c) = small_angle_sin_cos(angle);
            assert!((s - angle.sin()).abs() < 2e-16 && (c - angle.cos()).abs() < 2e-16);
        }
    }

    #[test]
    fn the_table_and_the_rotation_agree_with_libm() {
        let (omega, phi, t_start) = (1.3, 0.4, 2.0);
        let h = TAU / omega / 50.0;
        let basis = Harmonic::new(omega, phi, 50, t_start);
        for (half, dt) in [(0, 0.0), (7, 0.3 * h), (99, 0.5 * h), (100, 0.0)] {
            let t = t_start + half as f64 * 0.5 * h + dt;
            let (rotated, exact) = (basis.after(half, dt), basis.at(t));
            assert!(
                (rotated.cos_mesh - exact.cos_mesh).abs() < 1e-14,
                "{half} {dt}"
            );
            assert!(
                (rotated.sin_error - exact.sin_error).abs() < 1e-14,
                "{half} {dt}"
            );
        }
    }
}
