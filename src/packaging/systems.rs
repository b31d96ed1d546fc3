//! The drivetrain systems shipped as SSP files: which components, their parameters, and how
//! they are connected. This table is the one description; `ssp` turns it into
//! `SystemStructure.ssd` and the `.ssp` archives, and the Python masters read those.
//!
//! Causality alternates along a drivetrain: inertias take torques and give speeds (Load, the
//! gear pair), compliances take speeds and give torques (Shaft), the Motor takes a speed and
//! gives a torque. A motor therefore drives a rotor inertia (a Load without resistance), and the
//! rotor drives the first shaft through its take-off torque.

/// One instance of a model in a system, with the parameters that differ from its defaults.
pub struct SspComponent {
    pub name: &'static str,
    /// The model identifier (the FMU's file name).
    pub model: &'static str,
    pub parameters: &'static [(&'static str, f64)],
}

/// An output connected to an input: (component, variable) → (component, variable).
pub struct Connection {
    pub from: (&'static str, &'static str),
    pub to: (&'static str, &'static str),
}

pub struct SspSystem {
    pub name: &'static str,
    pub description: &'static str,
    pub components: &'static [SspComponent],
    pub connections: &'static [Connection],
    pub stop_time: f64,
    /// The communication step for fixed-step masters.
    pub step_size: f64,
}

const fn component(
    name: &'static str,
    model: &'static str,
    parameters: &'static [(&'static str, f64)],
) -> SspComponent {
    SspComponent {
        name,
        model,
        parameters,
    }
}

const fn connect(
    from: (&'static str, &'static str),
    to: (&'static str, &'static str),
) -> Connection {
    Connection { from, to }
}

/// The motor rotor: an inertia with no resistance between the motor and the input shaft.
const ROTOR: &[(&str, f64)] = &[("inertia", 0.01), ("quadraticCoefficient", 0.0)];

/// Motor → rotor → input shaft → gear pair → output shaft → load, all with the models' defaults:
/// the default Motor, GearPairTorsional and Load settle at a pinion speed of 750 rad/s.
pub const DRIVETRAIN: SspSystem = SspSystem {
    name: "Drivetrain",
    description: "Motor, rotor, input shaft, spur-gear pair (GearPairTorsional), output shaft and \
                  a fan-like load; start-up from rest to the steady state",
    components: &[
        component("motor", "Motor", &[]),
        component("rotor", "Load", ROTOR),
        component("inputShaft", "Shaft", &[]),
        component("gear", "GearPairTorsional", &[]),
        component("outputShaft", "Shaft", &[]),
        component("load", "Load", &[]),
    ],
    connections: &[
        connect(("motor", "torque"), ("rotor", "driveTorque")),
        connect(("rotor", "speed"), ("motor", "speed")),
        connect(("rotor", "speed"), ("inputShaft", "speedA")),
        connect(("gear", "omega1"), ("inputShaft", "speedB")),
        connect(("inputShaft", "torque"), ("rotor", "takeOffTorque")),
        connect(("inputShaft", "torque"), ("gear", "T1")),
        connect(("gear", "omega2"), ("outputShaft", "speedA")),
        connect(("load", "speed"), ("outputShaft", "speedB")),
        connect(("outputShaft", "torque"), ("gear", "T2")),
        connect(("outputShaft", "torque"), ("load", "driveTorque")),
    ],
    stop_time: 1.0,
    step_size: 1e-4,
};

/// A two-stage gearbox: two GearPairTorsional stages (ratio 2 each) joined by an intermediate
/// shaft, between the same motor, rotor, shafts and load.
pub const TWO_STAGE_GEARBOX: SspSystem = SspSystem {
    name: "TwoStageGearbox",
    description: "Motor, rotor, input shaft, two spur-gear stages (GearPairTorsional) joined by \
                  an intermediate shaft, output shaft and a fan-like load",
    components: &[
        component("motor", "Motor", &[]),
        component("rotor", "Load", ROTOR),
        component("inputShaft", "Shaft", &[]),
        component("stage1", "GearPairTorsional", &[]),
        component("intermediateShaft", "Shaft", &[]),
        component("stage2", "GearPairTorsional", &[]),
        component("outputShaft", "Shaft", &[]),
        component("load", "Load", &[]),
    ],
    connections: &[
        connect(("motor", "torque"), ("rotor", "driveTorque")),
        connect(("rotor", "speed"), ("motor", "speed")),
        connect(("rotor", "speed"), ("inputShaft", "speedA")),
        connect(("stage1", "omega1"), ("inputShaft", "speedB")),
        connect(("inputShaft", "torque"), ("rotor", "takeOffTorque")),
        connect(("inputShaft", "torque"), ("stage1", "T1")),
        connect(("stage1", "omega2"), ("intermediateShaft", "speedA")),
        connect(("stage2", "omega1"), ("intermediateShaft", "speedB")),
        connect(("intermediateShaft", "torque"), ("stage1", "T2")),
        connect(("intermediateShaft", "torque"), ("stage2", "T1")),
        connect(("stage2", "omega2"), ("outputShaft", "speedA")),
        connect(("load", "speed"), ("outputShaft", "speedB")),
        connect(("outputShaft", "torque"), ("stage2", "T2")),
        connect(("outputShaft", "torque"), ("load", "driveTorque")),
    ],
    stop_time: 1.5,
    step_size: 1e-4,
};

/// The clutch of `CLUTCH_DRIVETRAIN` (below).
const CLUTCH: &[(&str, f64)] = &[
    ("J1", 0.01),
    ("J2", 0.005),
    ("normalForce", 1000.0),
    ("stepSize", 1e-5),
];

/// Everything starts at rest with the clutch (normal force 1000 N: 30 N.m slipping, 35 N.m held)
/// stuck; it breaks away at 1.5 ms, when the input shaft's torque lifts the holding torque above
/// 35 N.m, slips while the motor runs ahead, locks again at 0.315 s, and then carries the
/// drivetrain to the same steady state as `DRIVETRAIN` (20 N.m held). The speeds start at rest
/// because importers disagree on start values of outputs in SSP parameter sets (libcosim ignores
/// them, fmpy and Ecos apply them).
pub const CLUTCH_DRIVETRAIN: SspSystem = SspSystem {
    name: "ClutchDrivetrain",
    description: "Motor and rotor, a friction clutch engaging during the run, input shaft, \
                  spur-gear pair (GearPairTorsional), output shaft and a fan-like load",
    components: &[
        component("motor", "Motor", &[("rampTime", 0.0)]),
        component("clutch", "Clutch", CLUTCH),
        component("inputShaft", "Shaft", &[]),
        component("gear", "GearPairTorsional", &[]),
        component("outputShaft", "Shaft", &[]),
        component("load", "Load", &[]),
    ],
    connections: &[
        connect(("motor", "torque"), ("clutch", "T1")),
        connect(("clutch", "w1"), ("motor", "speed")),
        connect(("clutch", "w2"), ("inputShaft", "speedA")),
        connect(("gear", "omega1"), ("inputShaft", "speedB")),
        connect(("inputShaft", "torque"), ("clutch", "T2")),
        connect(("inputShaft", "torque"), ("gear", "T1")),
        connect(("gear", "omega2"), ("outputShaft", "speedA")),
        connect(("load", "speed"), ("outputShaft", "speedB")),
        connect(("outputShaft", "torque"), ("gear", "T2")),
        connect(("outputShaft", "torque"), ("load", "driveTorque")),
    ],
    stop_time: 1.5,
    step_size: 1e-4,
};

pub const SYSTEMS: &[SspSystem] = &[DRIVETRAIN, TWO_STAGE_GEARBOX, CLUTCH_DRIVETRAIN];
