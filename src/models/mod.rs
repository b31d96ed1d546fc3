//! The model cores: physics, variables tables, and what each offers to Co-Simulation and Model
//! Exchange. No FMI types here.

pub mod backlash;
pub mod gear_pair;
pub mod load;
pub mod motor;
pub mod shaft;
pub mod torsional;
