//! GearPair: FMUs of a spur-gear pair with backlash, time-varying mesh stiffness and transmission
//! error (Wang, Shan & Chen 2022): the dimensionless model of their eq. 17 (`GearPair`), the
//! torsional two-inertia model of their eq. 1 in SI units (`GearPairTorsional`), the drivetrain
//! components `Motor`, `Shaft`, `Load` and `Clutch`, each served as FMI 2.0 and FMI 3.0, Model
//! Exchange and Co-Simulation, and `GearPairEnsemble` (lanes of GearPair in one FMI 3.0
//! Co-Simulation instance), all from one shared library.
//!
//! Layers, each using only those listed before it (docs/DESIGN.md):
//! `core` (errors, logging, variables tables, the model traits, the state codec) →
//! `numerics` (grid time, crossing search, the branch-splitting RK4 driver, stability) →
//! `models` (physics and tables, no FMI types) → `instance` (the `Core` the version layers
//! serve, and `Instance`, the core of one declaration) → `fmi` (what both FMI versions share:
//! call-state tables, the session of an instance, values, the model description's parts) →
//! `fmi2`, `fmi3` (each: its state table, its typed functions, its model description) →
//! `served` (the list of models) → `ffi` (the `extern "C"` functions: the only `unsafe` code) and
//! `packaging` (the .fmu files).

#![deny(unsafe_code)]

pub mod core;
#[allow(unsafe_code)]
pub mod ffi;
pub mod fmi;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod models;
pub mod numerics;
pub mod packaging;
pub mod served;
