//! The models this library serves, each with the constructor of its core, and the instances of
//! both FMI versions made from them. Each model's GUID and instantiation token are computed once
//! per library load, not per instantiation or state.

use crate::core::log::Log;
use crate::core::model::{Declaration, Interface, ModelInfo};
use crate::fmi2::api::Fmi2;
use crate::fmi3::api::Fmi3;
use crate::instance::ensemble::EnsembleInstance;
use crate::instance::{Core, Instance};
use crate::models::gear_pair::GearPair;
use crate::numerics::lockstep::{HotLoop, InstructionSet};
use crate::{fmi2, fmi3};
use std::sync::OnceLock;

/// FMI 3.0 Co-Simulation options: (eventModeUsed, earlyReturnAllowed).
pub type StepOptions = (bool, bool);

pub struct ServedModel {
    pub info: ModelInfo,
    /// A new core of the model: (instance name, log, the ensembles' hot loops).
    core: fn(String, Log, &HotLoops) -> Box<dyn Core>,
}

/// The hot loops of the ensembles' lanes, compiled for the CPU at hand. The ABI layer chooses
/// them, because only it may vouch that the CPU has a wider instruction set than the baseline.
pub struct HotLoops {
    /// GearPairEnsemble's lanes (an ensemble of another declaration adds its field here).
    pub gear_pair: HotLoop<GearPair>,
}

impl HotLoops {
    /// The loops built for the instruction set the library is built for.
    pub const BASELINE: HotLoops = HotLoops {
        gear_pair: HotLoop::BASELINE,
    };

    /// The loops compiled for instruction set `isa`.
    pub fn of<I: InstructionSet>(isa: I) -> HotLoops {
        HotLoops {
            gear_pair: isa.hot_loop::<GearPair>(),
        }
    }
}

const fn served<D: Declaration>() -> ServedModel {
    fn core<D: Declaration>(name: String, log: Log, _: &HotLoops) -> Box<dyn Core> {
        Box::new(Instance::<D>::new(name, log))
    }
    ServedModel {
        info: D::INFO,
        core: core::<D>,
    }
}

/// Every model this library serves (listed once, in `models`).
pub const MODELS: &[ServedModel] = &crate::models::for_each_model!(served);

/// The ensembles this library serves: FMI 3.0 Co-Simulation only, lanes of a declaration.
pub const ENSEMBLES: &[ServedModel] = &[ServedModel {
    info: crate::models::ensemble::INFO,
    core: |_name, log, hot_loops| {
        Box::new(EnsembleInstance::<GearPair>::new(
            crate::models::ensemble::INFO,
            log,
            hot_loops.gear_pair,
        ))
    },
}];

/// The FMI 3.0 instantiation tokens of `ENSEMBLES`, in order.
pub fn ensemble_tokens() -> &'static [String] {
    static TOKENS: OnceLock<Vec<String>> = OnceLock::new();
    TOKENS.get_or_init(|| {
        ENSEMBLES
            .iter()
            .map(|m| fmi3::model_description::instantiation_token(&m.info))
            .collect()
    })
}

/// The FMI 2.0 GUIDs of `MODELS`, in order.
pub fn fmi2_guids() -> &'static [String] {
    static GUIDS: OnceLock<Vec<String>> = OnceLock::new();
    GUIDS.get_or_init(|| ids(fmi2::model_description::guid))
}

/// The FMI 3.0 instantiation tokens of `MODELS`, in order.
pub fn fmi3_tokens() -> &'static [String] {
    static TOKENS: OnceLock<Vec<String>> = OnceLock::new();
    TOKENS.get_or_init(|| ids(fmi3::model_description::instantiation_token))
}

fn ids(id: fn(&ModelInfo) -> String) -> Vec<String> {
    MODELS.iter().map(|m| id(&m.info)).collect()
}

/// The model with this id among `ids` (in the order of `MODELS`); on failure a message naming
/// the ids this binary knows.
fn find(ids: &'static [String], id: &str, what: &str) -> Result<(usize, &'static str), String> {
    if let Some(i) = ids.iter().position(|known| known == id) {
        return Ok((i, ids[i].as_str()));
    }
    let known: Vec<String> = MODELS
        .iter()
        .zip(ids)
        .map(|(m, known)| format!("{} {known}", m.info.identifier))
        .collect();
    Err(format!(
        "{what} {id} matches none of this binary's models ({}): the model description and the \
         binary are from different builds",
        known.join(", ")
    ))
}

/// A new FMI 2.0 instance of the model whose GUID this is.
pub fn fmi2_instance(
    guid: &str,
    name: String,
    log: Log,
    interface: Interface,
) -> Result<Box<Fmi2>, String> {
    let (i, guid) = find(fmi2_guids(), guid, "fmuGUID")?;
    let core = (MODELS[i].core)(name, log, &HotLoops::BASELINE);
    Ok(Box::new(Fmi2::new(core, interface, guid)))
}

/// A new FMI 3.0 instance of the model whose instantiation token this is.
pub fn fmi3_instance(
    token: &str,
    name: String,
    log: Log,
    interface: Interface,
    (event_mode_used, early_return_allowed): StepOptions,
    hot_loops: &HotLoops,
) -> Result<Box<Fmi3>, String> {
    let (model, token) = match ensemble_tokens().iter().position(|t| t == token) {
        Some(i) => (&ENSEMBLES[i], ensemble_tokens()[i].as_str()),
        None => {
            let (i, token) = find(fmi3_tokens(), token, "instantiationToken")?;
            (&MODELS[i], token)
        }
    };
    if interface == Interface::ModelExchange && !model.info.capabilities.model_exchange {
        return Err(format!(
            "{} is served as Co-Simulation only (its model description has no ModelExchange)",
            model.info.identifier
        ));
    }
    if event_mode_used && !model.info.capabilities.step_events {
        return Err(format!(
            "eventModeUsed = true, but {} has no events inside a step (hasEventMode = false)",
            model.info.identifier
        ));
    }
    let core = (model.core)(name, log, hot_loops);
    let fmi3 = Fmi3::new(
        core,
        interface,
        token,
        event_mode_used,
        early_return_allowed,
    );
    Ok(Box::new(fmi3))
}
