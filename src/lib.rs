//! GearPair: an FMI 2.0 Co-Simulation FMU of a spur-gear pair with backlash, time-varying mesh
//! stiffness and transmission error (Wang, Shan & Chen 2022, eq. 17).
//!
//! Dependencies point one way: `model` → `solver` → `instance` → `fmi2` (the C ABI, the only
//! `unsafe` code). `variables` is the one table that feeds both `instance` and
//! `model_description`; `packaging` writes the `.fmu`.

pub mod checksum;
pub mod fmi2;
pub mod instance;
pub mod model;
pub mod model_description;
pub mod packaging;
pub mod solver;
pub mod state_blob;
pub mod variables;
