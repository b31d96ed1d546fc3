//! The variables table: one per model. The get/set code of the instance and the
//! model-description generator both read it, so an FMU's behaviour and its XML cannot drift apart.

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
    pub name: &'static str,
    pub value_reference: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub start: Start,
    /// Inclusive limits, enforced when the value is set and written to the model description.
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// A unit of the model's UnitDefinitions, if any.
    pub unit: Option<&'static str>,
    pub description: &'static str,
    /// Value references of the inputs this output depends on algebraically (direct feedthrough).
    pub feedthrough: &'static [u32],
}

impl Variable {
    /// A parameter (initial exact) with a start value and limits.
    pub const fn parameter(
        name: &'static str,
        value_reference: u32,
        variability: Variability,
        start: Start,
        limits: (Option<f64>, Option<f64>),
        unit: Option<&'static str>,
        description: &'static str,
    ) -> Variable {
        Variable {
            name,
            value_reference,
            causality: Causality::Parameter,
            variability,
            initial: Some(Initial::Exact),
            start,
            min: limits.0,
            max: limits.1,
            unit,
            description,
            feedthrough: &[],
        }
    }

    /// A continuous Real input with a start value.
    pub const fn input(
        name: &'static str,
        value_reference: u32,
        start: f64,
        unit: Option<&'static str>,
        description: &'static str,
    ) -> Variable {
        Variable {
            name,
            value_reference,
            causality: Causality::Input,
            variability: Variability::Continuous,
            initial: None,
            start: Start::Real(start),
            min: None,
            max: None,
            unit,
            description,
            feedthrough: &[],
        }
    }

    /// An output: initial exact when it has a start value (a state), calculated otherwise.
    pub const fn output(
        name: &'static str,
        value_reference: u32,
        variability: Variability,
        start: Start,
        unit: Option<&'static str>,
        description: &'static str,
        feedthrough: &'static [u32],
    ) -> Variable {
        let initial = match start {
            Start::None(_) => Initial::Calculated,
            _ => Initial::Exact,
        };
        Variable {
            name,
            value_reference,
            causality: Causality::Output,
            variability,
            initial: Some(initial),
            start,
            min: None,
            max: None,
            unit,
            description,
            feedthrough,
        }
    }

    /// The same variable with inclusive limits.
    pub const fn within(mut self, min: f64, max: f64) -> Variable {
        self.min = Some(min);
        self.max = Some(max);
        self
    }

    /// Check a value (Integers and Booleans as f64) against the variable's limits.
    pub fn check_value(&self, value: f64) -> Result<(), String> {
        if !value.is_finite() {
            return Err(format!("{} must be finite, got {value}", self.name));
        }
        match self.start.var_type() {
            VarType::Integer if value.fract() != 0.0 => {
                return Err(format!("{} must be a whole number, got {value}", self.name));
            }
            VarType::Boolean if value != 0.0 && value != 1.0 => {
                return Err(format!("{} must be 0 or 1, got {value}", self.name));
            }
            _ => {}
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

    /// Whether the instance keeps this variable's value (parameters, inputs and the start
    /// values of states); the others are calculated by the model.
    pub fn is_stored(&self) -> bool {
        self.initial != Some(Initial::Calculated)
    }

    /// The start value as f64 (Booleans as 0/1); 0 for calculated variables (never read).
    pub fn start_value(&self) -> f64 {
        match self.start {
            Start::Real(x) => x,
            Start::Integer(i) => i as f64,
            Start::Boolean(b) => b as u8 as f64,
            Start::None(_) => 0.0,
        }
    }
}

/// The position in `table` of the variable with this value reference and type.
pub fn lookup(
    table: &[Variable],
    value_reference: u32,
    var_type: VarType,
) -> Result<usize, String> {
    match table
        .iter()
        .position(|v| v.value_reference == value_reference)
    {
        Some(i) if table[i].start.var_type() == var_type => Ok(i),
        Some(i) => Err(format!(
            "value reference {value_reference} is {} ({:?}), not a {var_type:?} variable",
            table[i].name,
            table[i].start.var_type()
        )),
        None => Err(format!("unknown value reference {value_reference}")),
    }
}

/// Table invariants every model must keep; each model's tests call this on its table.
pub fn check_table(table: &[Variable]) {
    use std::collections::HashSet;
    let names: HashSet<_> = table.iter().map(|v| v.name).collect();
    let refs: HashSet<_> = table.iter().map(|v| v.value_reference).collect();
    assert_eq!(names.len(), table.len(), "names are unique");
    assert_eq!(refs.len(), table.len(), "value references are unique");
    for v in table {
        match v.causality {
            Causality::Parameter => {
                assert!(
                    matches!(v.variability, Variability::Fixed | Variability::Tunable),
                    "{}",
                    v.name
                );
                assert_eq!(v.initial, Some(Initial::Exact), "{}", v.name);
                assert!(!matches!(v.start, Start::None(_)), "{}", v.name);
            }
            Causality::Input => {
                assert!(matches!(
                    v.variability,
                    Variability::Discrete | Variability::Continuous
                ));
                assert_eq!(v.initial, None);
                assert!(!matches!(v.start, Start::None(_)));
            }
            Causality::Output => {
                assert!(matches!(
                    v.variability,
                    Variability::Discrete | Variability::Continuous
                ));
                let has_start = !matches!(v.start, Start::None(_));
                assert_eq!(has_start, v.initial == Some(Initial::Exact), "{}", v.name);
            }
        }
        if v.variability == Variability::Continuous {
            assert_eq!(v.start.var_type(), VarType::Real, "{}", v.name);
        }
        if v.is_stored() {
            assert!(
                v.check_value(v.start_value()).is_ok(),
                "{}: start within limits",
                v.name
            );
        }
        for input in v.feedthrough {
            let i = table
                .iter()
                .position(|u| u.value_reference == *input)
                .expect("feedthrough input exists");
            assert_eq!(
                table[i].causality,
                Causality::Input,
                "{} feeds through an input",
                v.name
            );
        }
    }
}
