//! Units of the model descriptions' UnitDefinitions: a name, the quantity it measures (FMI 3.0
//! declares the units through one Float64Type per quantity) and its SI base-unit exponents.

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
