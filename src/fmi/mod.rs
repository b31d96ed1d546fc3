//! What FMI 2.0 and FMI 3.0 share, written once: the mechanism of the call-state tables
//! (`calls`), an instance as both version layers keep it with the functions whose rules do not
//! depend on the version (`session`: typed values, Model Exchange, FMU states), value
//! conversion (`values`) and the parts of the model descriptions (`description`). The version
//! modules `fmi2` and `fmi3` keep their own state table, types, signatures and features.

pub mod calls;
pub mod description;
pub mod session;
pub mod values;

use crate::core::log::Log;

/// What the C ABI's panic boundary needs of an instance of either version.
pub trait Boundary: Send {
    fn log(&self) -> &Log;
    /// A panic was caught at the boundary: only freeing the instance is allowed from now on.
    fn mark_fatal(&mut self);
}
