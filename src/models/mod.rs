//! The model declarations: physics, variables tables, modes, flows and guards; no FMI types
//! here. `backlash` is the clearance function shared by the gear-pair models.
//!
//! The served models are listed once, in `served_models!` below: adding a model is adding its
//! folder and its entry there (docs/DESIGN.md, "How to add a model").

pub mod backlash;
pub mod ensemble;

/// Declares the model modules and `for_each_model!`, which expands to
/// `[callback::<Model>(), …]` over the served models, in their order.
macro_rules! served_models {
    ($d:tt $($module:ident :: $model:ident),* $(,)?) => {
        $(pub mod $module;)*

        #[macro_export]
        #[doc(hidden)]
        macro_rules! for_each_model {
            ($d callback:ident) => {
                [$($d callback::<$crate::models::$module::$model>()),*]
            };
        }
        pub use for_each_model;
    };
}

served_models!($
    gear_pair::GearPair,
    torsional::GearPairTorsional,
    motor::Motor,
    shaft::Shaft,
    load::Load,
    clutch::Clutch,
);

#[cfg(test)]
mod declarations;
