//! GearPair: FMI 2.0 Co-Simulation FMUs of a spur-gear pair with backlash, time-varying mesh
//! stiffness and transmission error (Wang, Shan & Chen 2022): the dimensionless model of their
//! eq. 17 (`GearPair`), the torsional two-inertia model of their eq. 1 in SI units
//! (`GearPairTorsional`), and a small motor for drivetrain co-simulations (`Motor`).
//!
//! One library serves all three; `fmi2Instantiate` picks the model by GUID. Dependencies point
//! one way: model physics (`model`, `torsional`, `motor`) → solvers (`solver`, `crossing`) →
//! `fmu` (what a model provides) → `instance` (the one state machine) → `fmi2` (the C ABI, the
//! only `unsafe` code). Each model's variables table feeds both `instance` and
//! `model_description`; `packaging` writes the `.fmu` files.

pub mod checksum;
pub mod fmi2;
pub mod fmu;
pub mod gear_pair;
pub mod instance;
pub mod model;
pub mod model_description;
pub mod motor;
pub mod packaging;
pub mod solver;
pub mod state_blob;
pub mod stepping;
pub mod torsional;
pub mod variables;

use fmu::{Model, ModelInfo};
use instance::{Instance, Logger, Slave};

/// A model this library serves, with the constructor of its instances.
pub struct Served {
    pub info: ModelInfo,
    construct: fn(String, Option<Logger>, bool) -> Box<dyn Slave>,
}

const fn served<M: Model>() -> Served {
    fn construct<M: Model>(name: String, logger: Option<Logger>, on: bool) -> Box<dyn Slave> {
        Box::new(Instance::<M>::new(name, logger, on))
    }
    Served {
        info: M::INFO,
        construct: construct::<M>,
    }
}

/// Every model this library serves.
pub const MODELS: &[Served] = &[
    served::<gear_pair::GearPair>(),
    served::<torsional::GearPairTorsional>(),
    served::<motor::Motor>(),
];

/// A new instance of the model whose GUID this is; on failure the message and the logger back.
#[allow(clippy::type_complexity)]
pub fn new_instance(
    guid: &str,
    name: String,
    logger: Option<Logger>,
    logging_on: bool,
) -> Result<Box<dyn Slave>, (String, Option<Logger>)> {
    if let Some(model) = MODELS
        .iter()
        .find(|m| model_description::guid(&m.info) == guid)
    {
        return Ok((model.construct)(name, logger, logging_on));
    }
    let known: Vec<String> = MODELS
        .iter()
        .map(|m| format!("{} {}", m.info.identifier, model_description::guid(&m.info)))
        .collect();
    Err((
        format!(
            "fmuGUID {guid} matches none of this binary's models ({}): the model description and the binary are from different builds",
            known.join(", ")
        ),
        logger,
    ))
}
