//! The models this library serves, with what each FMI version needs to instantiate them. Each
//! model's GUID is computed once per library load, not per instantiation or state.

use crate::core::log::Log;
use crate::core::model::{Declaration, Interface, ModelInfo};
use crate::fmi2::api::{Fmi2, Fmi2Api};
use crate::fmi3::api::{Fmi3, Fmi3Api};
use crate::instance::Instance;
use crate::{fmi2, fmi3};
use std::sync::OnceLock;

/// FMI 3.0 Co-Simulation options: (eventModeUsed, earlyReturnAllowed).
pub type StepOptions = (bool, bool);

pub struct ServedModel {
    pub info: ModelInfo,
    fmi2: fn(String, Log, Interface, &'static str) -> Box<dyn Fmi2Api>,
    fmi3: fn(String, Log, Interface, &'static str, StepOptions) -> Box<dyn Fmi3Api>,
}

const fn served<D: Declaration>() -> ServedModel {
    fn fmi2_instance<D: Declaration>(
        name: String,
        log: Log,
        interface: Interface,
        guid: &'static str,
    ) -> Box<dyn Fmi2Api> {
        Box::new(Fmi2::new(Instance::<D>::new(name, log), interface, guid))
    }
    fn fmi3_instance<D: Declaration>(
        name: String,
        log: Log,
        interface: Interface,
        token: &'static str,
        (event_mode_used, early_return_allowed): StepOptions,
    ) -> Box<dyn Fmi3Api> {
        let core = Instance::<D>::new(name, log);
        let fmi3 = Fmi3::new(
            core,
            interface,
            token,
            event_mode_used,
            early_return_allowed,
        );
        Box::new(fmi3)
    }
    ServedModel {
        info: D::INFO,
        fmi2: fmi2_instance::<D>,
        fmi3: fmi3_instance::<D>,
    }
}

/// Every model this library serves (listed once, in `models`).
pub const MODELS: &[ServedModel] = &crate::models::for_each_model!(served);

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
) -> Result<Box<dyn Fmi2Api>, String> {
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

/// The FMI 3.0 instantiation tokens of `MODELS`, in order.
pub fn fmi3_tokens() -> &'static [String] {
    static TOKENS: OnceLock<Vec<String>> = OnceLock::new();
    TOKENS.get_or_init(|| {
        MODELS
            .iter()
            .map(|m| fmi3::model_description::instantiation_token(&m.info))
            .collect()
    })
}

/// A new FMI 3.0 instance of the model whose instantiation token this is.
pub fn fmi3_instance(
    token: &str,
    name: String,
    log: Log,
    interface: Interface,
    options: StepOptions,
) -> Result<Box<dyn Fmi3Api>, String> {
    let tokens = fmi3_tokens();
    if let Some(i) = tokens.iter().position(|t| t == token) {
        let (event_mode_used, _) = options;
        if event_mode_used && !MODELS[i].info.capabilities.step_events {
            return Err(format!(
                "eventModeUsed = true, but {} has no events inside a step (hasEventMode = false)",
                MODELS[i].info.identifier
            ));
        }
        return Ok((MODELS[i].fmi3)(
            name,
            log,
            interface,
            tokens[i].as_str(),
            options,
        ));
    }
    let known: Vec<String> = MODELS
        .iter()
        .zip(tokens)
        .map(|(m, t)| format!("{} {t}", m.info.identifier))
        .collect();
    Err(format!(
        "instantiationToken {token} matches none of this binary's models ({}): the model \
         description and the binary are from different builds",
        known.join(", ")
    ))
}
