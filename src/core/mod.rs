//! What every layer shares and no FMI version owns: status and typed errors, logging categories,
//! the handles given to masters, the variables-table types, units, a model's declaration, vectors, the FMU-state codec, and XML
//! rendering.

pub mod blob;
pub mod checksum;
pub mod error;
pub mod handles;
pub mod log;
pub mod model;
pub mod units;
pub mod variables;
pub mod vector;
pub mod xml;
