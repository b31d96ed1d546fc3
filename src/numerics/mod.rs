//! The numerics shared by the models: time on the sub-step grid, the crossing search, the
//! branch-splitting fixed-step RK4 driver, and RK4's stability limits.

pub mod fixed_step;
pub mod grid;
pub mod stability;
