//! The one table of model variables. The get/set code of the instance and the model-description
//! generator both read it, so the FMU's behaviour and its XML cannot drift apart.

/// Identifies a variable inside the crate; every `match` on it is exhaustive, so adding a variable
/// without handling it does not compile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarId {
    Xi,
    Eps,
    B,
    Fm,
    Fh,
    Omega,
    Phi,
    StepsPerPeriod,
    LyapunovStart,
    LocateContacts,
    Fext,
    X,
    V,
    A,
    MeshForce,
    Contact,
    Lyapunov,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial`; `None` in the table where the attribute does not apply (inputs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Calculated,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
}

/// A start value; its variant is the variable's type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    /// A calculated variable of this type: no start attribute.
    None(VarType),
}

impl Start {
    pub fn var_type(self) -> VarType {
        match self {
            Start::Real(_) => VarType::Real,
            Start::Integer(_) => VarType::Integer,
            Start::Boolean(_) => VarType::Boolean,
            Start::None(t) => t,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variable {
    pub id: VarId,
    pub name: &'static str,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub start: Start,
    /// Inclusive limits, enforced when the value is set and written to the model description.
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: &'static str,
    /// Inputs that this output depends on algebraically (direct feedthrough).
    pub feedthrough: &'static [VarId],
}

const fn parameter(
    id: VarId,
    name: &'static str,
    value_reference: u32,
    variability: Variability,
    start: Start,
    limits: (Option<f64>, Option<f64>),
    description: &'static str,
) -> Variable {
    Variable {
        id,
        name,
        value_reference,
        causality: Causality::Parameter,
        variability,
        initial: Some(Initial::Exact),
        start,
        min: limits.0,
        max: limits.1,
        description,
        feedthrough: &[],
    }
}

const fn output(
    id: VarId,
    name: &'static str,
    value_reference: u32,
    variability: Variability,
    start: Start,
    description: &'static str,
    feedthrough: &'static [VarId],
) -> Variable {
    let initial = match start {
        Start::None(_) => Initial::Calculated,
        _ => Initial::Exact,
    };
    Variable {
        id,
        name,
        value_reference,
        causality: Causality::Output,
        variability,
        initial: Some(initial),
        start,
        min: None,
        max: None,
        description,
        feedthrough,
    }
}

use Variability::{Continuous, Discrete, Fixed, Tunable};

/// Every model variable, in model-description order (ModelStructure indices are 1-based into it).
#[rustfmt::skip]
pub const VARIABLES: &[Variable] = &[
    parameter(VarId::Xi, "xi", 1, Tunable, Start::Real(0.05), (Some(0.0), None),
        "mesh damping ratio xi"),
    parameter(VarId::Eps, "eps", 2, Tunable, Start::Real(0.1), (Some(0.0), Some(0.999)),
        "stiffness fluctuation eps = k_a/k_m (the stiffness 1 + eps*cos(omega*t) stays positive)"),
    parameter(VarId::B, "b", 3, Tunable, Start::Real(0.5), (Some(0.0), None),
        "half backlash b (dimensionless; total clearance 2b)"),
    parameter(VarId::Fm, "Fm", 4, Tunable, Start::Real(0.1), (None, None),
        "mean load Fm"),
    parameter(VarId::Fh, "Fh", 5, Tunable, Start::Real(0.3), (None, None),
        "transmission-error excitation amplitude Fh"),
    parameter(VarId::Omega, "omega", 6, Fixed, Start::Real(1.0), (Some(1e-6), Some(1e6)),
        "mesh frequency ratio omega"),
    parameter(VarId::Phi, "phi", 7, Fixed, Start::Real(0.0), (None, None),
        "transmission-error phase phi (rad)"),
    parameter(VarId::StepsPerPeriod, "stepsPerPeriod", 8, Fixed, Start::Integer(200),
        (Some(1.0), Some(100_000.0)),
        "RK4 sub-steps per mesh period 2*pi/omega"),
    parameter(VarId::LyapunovStart, "lyapunovStart", 9, Tunable, Start::Real(0.0), (None, None),
        "time from which the Lyapunov estimate accumulates (restarts at the next sub-step grid point when changed)"),
    parameter(VarId::LocateContacts, "locateContacts", 10, Fixed, Start::Boolean(true), (None, None),
        "split RK4 sub-steps at x = +-b, keeping 4th order; false = plain RK4 as in the paper"),
    Variable {
        id: VarId::Fext,
        name: "Fext",
        value_reference: 11,
        causality: Causality::Input,
        variability: Continuous,
        initial: None,
        start: Start::Real(0.0),
        min: None,
        max: None,
        description: "extra force added to the load (for coupling), held constant over a communication step",
        feedthrough: &[],
    },
    output(VarId::X, "x", 12, Continuous, Start::Real(0.0),
        "relative mesh displacement; its start value is the initial condition", &[]),
    output(VarId::V, "v", 13, Continuous, Start::Real(0.0),
        "dx/dt; its start value is the initial condition", &[]),
    output(VarId::A, "a", 14, Continuous, Start::None(VarType::Real),
        "d2x/dt2", &[VarId::Fext]),
    output(VarId::MeshForce, "meshForce", 15, Continuous, Start::None(VarType::Real),
        "dynamic mesh force (1 + eps*cos(omega*t))*f(x) + 2*xi*v", &[]),
    output(VarId::Contact, "contact", 16, Discrete, Start::None(VarType::Integer),
        "+1 drive-side contact (x > b), 0 separated, -1 back-side contact (x < -b)", &[]),
    output(VarId::Lyapunov, "lyapunov", 17, Continuous, Start::None(VarType::Real),
        "running largest Lyapunov exponent per unit time since lyapunovStart (0 before)", &[]),
];

/// The variable with this value reference and type, if any.
pub fn lookup(value_reference: u32, var_type: VarType) -> Result<&'static Variable, String> {
    match VARIABLES
        .iter()
        .find(|v| v.value_reference == value_reference)
    {
        Some(v) if v.start.var_type() == var_type => Ok(v),
        Some(v) => Err(format!(
            "value reference {value_reference} is {} ({:?}), not a {var_type:?} variable",
            v.name,
            v.start.var_type()
        )),
        None => Err(format!("unknown value reference {value_reference}")),
    }
}

/// The table entry of a variable.
pub fn get(id: VarId) -> &'static Variable {
    VARIABLES
        .iter()
        .find(|v| v.id == id)
        .expect("every VarId has a table entry")
}

/// 1-based index in the model description's variable list.
pub fn index_of(id: VarId) -> usize {
    VARIABLES
        .iter()
        .position(|v| v.id == id)
        .expect("every VarId has a table entry")
        + 1
}

impl Variable {
    /// Check a Real (or Integer, as f64) value against the variable's limits.
    pub fn check_value(&self, value: f64) -> Result<(), String> {
        if !value.is_finite() {
            return Err(format!("{} must be finite, got {value}", self.name));
        }
        if let Some(min) = self.min {
            if value < min {
                return Err(format!(
                    "{} = {value} is below its minimum {min}",
                    self.name
                ));
            }
        }
        if let Some(max) = self.max {
            if value > max {
                return Err(format!(
                    "{} = {value} is above its maximum {max}",
                    self.name
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn names_and_value_references_are_unique() {
        let names: HashSet<_> = VARIABLES.iter().map(|v| v.name).collect();
        let refs: HashSet<_> = VARIABLES.iter().map(|v| v.value_reference).collect();
        let ids: HashSet<_> = VARIABLES.iter().map(|v| v.id).collect();
        assert_eq!(names.len(), VARIABLES.len());
        assert_eq!(refs.len(), VARIABLES.len());
        assert_eq!(ids.len(), VARIABLES.len());
    }

    #[test]
    fn the_public_contract_of_design_section_2() {
        use Causality::*;
        // (name, causality, variability, type, start) exactly as DESIGN.md §2 lists them.
        let contract: &[(&str, Causality, Variability, Start)] = &[
            ("xi", Parameter, Tunable, Start::Real(0.05)),
            ("eps", Parameter, Tunable, Start::Real(0.1)),
            ("b", Parameter, Tunable, Start::Real(0.5)),
            ("Fm", Parameter, Tunable, Start::Real(0.1)),
            ("Fh", Parameter, Tunable, Start::Real(0.3)),
            ("omega", Parameter, Fixed, Start::Real(1.0)),
            ("phi", Parameter, Fixed, Start::Real(0.0)),
            ("stepsPerPeriod", Parameter, Fixed, Start::Integer(200)),
            ("lyapunovStart", Parameter, Tunable, Start::Real(0.0)),
            ("locateContacts", Parameter, Fixed, Start::Boolean(true)),
            ("Fext", Input, Continuous, Start::Real(0.0)),
            ("x", Output, Continuous, Start::Real(0.0)),
            ("v", Output, Continuous, Start::Real(0.0)),
            ("a", Output, Continuous, Start::None(VarType::Real)),
            ("meshForce", Output, Continuous, Start::None(VarType::Real)),
            ("contact", Output, Discrete, Start::None(VarType::Integer)),
            ("lyapunov", Output, Continuous, Start::None(VarType::Real)),
        ];
        assert_eq!(contract.len(), VARIABLES.len());
        for (expected, actual) in contract.iter().zip(VARIABLES) {
            assert_eq!(
                (expected.0, expected.1, expected.2, expected.3),
                (
                    actual.name,
                    actual.causality,
                    actual.variability,
                    actual.start
                )
            );
        }
        assert_eq!(get(VarId::X).initial, Some(Initial::Exact));
        assert_eq!(get(VarId::Lyapunov).initial, Some(Initial::Calculated));
    }

    #[test]
    fn combinations_are_legal_in_fmi2() {
        for v in VARIABLES {
            match v.causality {
                // parameters: fixed or tunable, initial exact, start required
                Causality::Parameter => {
                    assert!(matches!(v.variability, Fixed | Tunable), "{}", v.name);
                    assert_eq!(v.initial, Some(Initial::Exact), "{}", v.name);
                    assert!(!matches!(v.start, Start::None(_)), "{}", v.name);
                }
                // inputs: start required, no initial attribute
                Causality::Input => {
                    assert!(matches!(v.variability, Discrete | Continuous));
                    assert_eq!(v.initial, None);
                    assert!(!matches!(v.start, Start::None(_)));
                }
                // outputs: start only when initial is exact
                Causality::Output => {
                    assert!(matches!(v.variability, Discrete | Continuous));
                    let has_start = !matches!(v.start, Start::None(_));
                    assert_eq!(has_start, v.initial == Some(Initial::Exact), "{}", v.name);
                }
            }
            if v.variability == Continuous {
                assert_eq!(v.start.var_type(), VarType::Real, "{}", v.name);
            }
        }
    }

    #[test]
    fn lookup_checks_the_type() {
        assert_eq!(lookup(1, VarType::Real).unwrap().name, "xi");
        assert!(lookup(1, VarType::Integer)
            .unwrap_err()
            .contains("not a Integer"));
        assert!(lookup(999, VarType::Real).unwrap_err().contains("unknown"));
        assert_eq!(lookup(8, VarType::Integer).unwrap().name, "stepsPerPeriod");
    }

    #[test]
    fn limits_are_checked() {
        assert!(get(VarId::Xi).check_value(-0.01).is_err());
        assert!(get(VarId::Xi).check_value(f64::NAN).is_err());
        assert!(get(VarId::Fm).check_value(f64::INFINITY).is_err());
        assert!(get(VarId::Eps).check_value(1.0).is_err());
        assert!(get(VarId::B).check_value(0.0).is_ok());
        assert!(get(VarId::StepsPerPeriod).check_value(0.0).is_err());
    }
}
