//! Units of the model descriptions' UnitDefinitions: a name, the quantity it measures (FMI 3.0
//! declares the units through one Float64Type per quantity) and its SI base-unit exponents.
//! A variables table names its units (`symbol`); a model description declares the ones its
//! table uses (`core::variables::units_of`).

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub quantity: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
}

const fn unit(
    name: &'static str,
    quantity: &'static str,
    (kg, m, s, rad): (i32, i32, i32, i32),
) -> Unit {
    Unit {
        name,
        quantity,
        kg,
        m,
        s,
        rad,
    }
}

pub const KG_M2: Unit = unit("kg.m2", "MomentOfInertia", (1, 2, 0, 0));
pub const M: Unit = unit("m", "Length", (0, 1, 0, 0));
pub const M_PER_S: Unit = unit("m/s", "Velocity", (0, 1, -1, 0));
pub const M_PER_S2: Unit = unit("m/s2", "Acceleration", (0, 1, -2, 0));
pub const N_PER_M: Unit = unit("N/m", "TranslationalStiffness", (1, 0, -2, 0));
pub const N_S_PER_M: Unit = unit("N.s/m", "TranslationalDampingConstant", (1, 0, -1, 0));
pub const N: Unit = unit("N", "Force", (1, 1, -2, 0));
pub const N_M: Unit = unit("N.m", "Torque", (1, 2, -2, 0));
pub const N_M_PER_RAD: Unit = unit("N.m/rad", "RotationalStiffness", (1, 2, -2, -1));
pub const N_M_S_PER_RAD: Unit = unit("N.m.s/rad", "RotationalDampingConstant", (1, 2, -1, -1));
pub const N_M_S2_PER_RAD2: Unit = unit("N.m.s2/rad2", "QuadraticRotationalDamping", (1, 2, 0, -2));
pub const J: Unit = unit("J", "Energy", (1, 2, -2, 0));
pub const W: Unit = unit("W", "Power", (1, 2, -3, 0));
pub const RAD: Unit = unit("rad", "Angle", (0, 0, 0, 1));
pub const RAD_PER_S: Unit = unit("rad/s", "AngularVelocity", (0, 0, -1, 1));
pub const RAD_PER_S2: Unit = unit("rad/s2", "AngularAcceleration", (0, 0, -2, 1));
pub const S: Unit = unit("s", "Time", (0, 0, 1, 0));

/// Every unit a variables table may name.
pub const ALL: &[Unit] = &[
    KG_M2,
    M,
    M_PER_S,
    M_PER_S2,
    N_PER_M,
    N_S_PER_M,
    N,
    N_M,
    N_M_PER_RAD,
    N_M_S_PER_RAD,
    N_M_S2_PER_RAD2,
    J,
    W,
    RAD,
    RAD_PER_S,
    RAD_PER_S2,
    S,
];

/// The unit of a variables-table row, by the constant's name.
pub mod symbol {
    use super::*;

    pub const KG_M2: Option<&str> = Some(super::KG_M2.name);
    pub const M: Option<&str> = Some(super::M.name);
    pub const M_S: Option<&str> = Some(M_PER_S.name);
    pub const M_S2: Option<&str> = Some(M_PER_S2.name);
    pub const N_PER_M: Option<&str> = Some(super::N_PER_M.name);
    pub const N_S_PER_M: Option<&str> = Some(super::N_S_PER_M.name);
    pub const N: Option<&str> = Some(super::N.name);
    pub const N_M: Option<&str> = Some(super::N_M.name);
    pub const N_M_PER_RAD: Option<&str> = Some(super::N_M_PER_RAD.name);
    pub const N_M_S_PER_RAD: Option<&str> = Some(super::N_M_S_PER_RAD.name);
    pub const N_M_S2_PER_RAD2: Option<&str> = Some(super::N_M_S2_PER_RAD2.name);
    pub const J: Option<&str> = Some(super::J.name);
    pub const W: Option<&str> = Some(super::W.name);
    pub const RAD: Option<&str> = Some(super::RAD.name);
    pub const RAD_S: Option<&str> = Some(RAD_PER_S.name);
    pub const RAD_S2: Option<&str> = Some(RAD_PER_S2.name);
    pub const S: Option<&str> = Some(super::S.name);
}
