//! The generic drivers that turn a model's declaration (`core::model::Declaration`) into its
//! interfaces: time on the sub-step grid and the crossing search (`grid`), the mode-splitting
//! fixed-step RK4 driver (`fixed_step`), Co-Simulation (`cosim`) and Model Exchange
//! (`exchange`), mode changes at one instant (`events`), the roles of table rows (`roles`), the
//! harmonic time basis (`harmonic`) and RK4's stability limits (`stability`).

pub mod cosim;
pub mod ensemble;
pub mod events;
pub mod exchange;
pub mod fixed_step;
pub mod grid;
pub mod harmonic;
pub mod lockstep;
pub mod roles;
pub mod stability;
