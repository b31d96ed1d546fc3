//! The models this library serves, with what each FMI version needs to instantiate them. Each
//! model's GUID is computed once per library load, not per instantiation or state.

use crate::core::log::Log;
use crate::core::model::{Interface, ModelInfo};
use crate::fmi2;
use crate::instance::Served as Both;
use crate::models::{gear_pair::GearPair, motor::Motor, torsional::GearPairTorsional};
use std::sync::OnceLock;

pub struct Served {
    pub info: ModelInfo,
    fmi2: fn(String, Log, Interface, &'static str) -> Box<dyn fmi2::api::Api>,
}

const fn served<M: Both>() -> Served {
    fn fmi2_instance<M: Both>(
        name: String,
        log: Log,
        interface: Interface,
        guid: &'static str,
    ) -> Box<dyn fmi2::api::Api> {
        Box::new(fmi2::api::Fmi2::<M>::new(name, log, interface, guid))
    }
    Served {
        info: M::INFO,
        fmi2: fmi2_instance::<M>,
    }
}

/// Every model this library serves.
pub const MODELS: &[Served] = &[
    served::<GearPair>(),
    served::<GearPairTorsional>(),
    served::<Motor>(),
];

/// The FMI 2.0 GUIDs of `MODELS`, in order.
pub fn fmi2_guids() -> &'static [String] {
    static GUIDS: OnceLock<Vec<String>> = OnceLock::new();
    GUIDS.get_or_init(|| {
        MODELS
            .iter()
            .map(|m| fmi2::model_description::guid(&m.info))
            .collect()
    })
}

/// A new FMI 2.0 instance of the model whose GUID this is; on failure a message naming the
/// GUIDs this binary knows.
pub fn fmi2_instance(
    guid: &str,
    name: String,
    log: Log,
    interface: Interface,
) -> Result<Box<dyn fmi2::api::Api>, String> {
    let guids = fmi2_guids();
    if let Some(i) = guids.iter().position(|g| g == guid) {
        return Ok((MODELS[i].fmi2)(name, log, interface, guids[i].as_str()));
    }
    let known: Vec<String> = MODELS
        .iter()
        .zip(guids)
        .map(|(m, g)| format!("{} {g}", m.info.identifier))
        .collect();
    Err(format!(
        "fmuGUID {guid} matches none of this binary's models ({}): the model description and the \
         binary are from different builds",
        known.join(", ")
    ))
}
