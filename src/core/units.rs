//! Units of the model descriptions' UnitDefinitions: a name and its SI base-unit exponents.

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
}

const fn unit(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Unit {
    Unit {
        name,
        kg,
        m,
        s,
        rad,
    }
}

pub const KG_M2: Unit = unit("kg.m2", 1, 2, 0, 0);
pub const M: Unit = unit("m", 0, 1, 0, 0);
pub const M_PER_S: Unit = unit("m/s", 0, 1, -1, 0);
pub const M_PER_S2: Unit = unit("m/s2", 0, 1, -2, 0);
pub const N_PER_M: Unit = unit("N/m", 1, 0, -2, 0);
pub const N_S_PER_M: Unit = unit("N.s/m", 1, 0, -1, 0);
pub const N: Unit = unit("N", 1, 1, -2, 0);
pub const N_M: Unit = unit("N.m", 1, 2, -2, 0);
pub const N_M_PER_RAD: Unit = unit("N.m/rad", 1, 2, -2, -1);
pub const N_M_S_PER_RAD: Unit = unit("N.m.s/rad", 1, 2, -1, -1);
pub const N_M_S2_PER_RAD2: Unit = unit("N.m.s2/rad2", 1, 2, 0, -2);
pub const J: Unit = unit("J", 1, 2, -2, 0);
pub const W: Unit = unit("W", 1, 2, -3, 0);
pub const RAD: Unit = unit("rad", 0, 0, 0, 1);
pub const RAD_PER_S: Unit = unit("rad/s", 0, 0, -1, 1);
pub const RAD_PER_S2: Unit = unit("rad/s2", 0, 0, -2, 1);
pub const S: Unit = unit("s", 0, 0, 1, 0);
