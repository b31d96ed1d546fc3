//! FMI 3.0: the call-state table (`state`), one instance type for Model Exchange and
//! Co-Simulation over any model (`api`), and the model-description generator.

pub mod api;
pub mod model_description;
pub mod state;
