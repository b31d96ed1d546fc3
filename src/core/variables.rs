//! The variables table: one per model. The get/set code of the instance and the
//! model-description generators both read it, so an FMU's behaviour and its XML cannot drift apart.

use crate::core::error::{Error, Result};
use crate::core::units::{self, Unit};

/// The units a table names, in the order of `units::ALL`: the model description declares these.
pub fn units_of(table: &[Variable]) -> Vec<Unit> {
    let named = |u: &&Unit| table.iter().any(|v| v.unit == Some(u.name));
    units::ALL.iter().filter(named).copied().collect()
}

/// The value reference of a table row: its index + 1 in every model.
pub const fn vr(row: usize) -> u32 {
    row as u32 + 1
}

/// Row constants of a variables table, numbered from 0 in the order given:
/// `rows!(XI, EPS, B)` declares `pub const XI: usize = 0;` and so on.
#[macro_export]
macro_rules! rows {
    ($($name:ident),+ $(,)?) => { $crate::rows!(@from 0usize; $($name),+); };
    (@from $row:expr; $name:ident $(, $rest:ident)*) => {
        pub const $name: usize = $row;
        $crate::rows!(@from $row + 1; $($rest),*);
    };
    (@from $row:expr;) => {};
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    /// An FMI 3.0 structural parameter: sizes arrays (settable before initialization).
    StructuralParameter,
    Input,
    Output,
    /// Internal variables worth reading: the derivatives of the Model Exchange states, and
    /// diagnostics.
    Local,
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
    /// FMI 3.0 only (structural parameters).
    UInt64,
}

/// A start value; its variant is the variable's type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    UInt64(u64),
    /// A calculated variable of this type: no start attribute.
    None(VarType),
}

impl Start {
    pub fn var_type(self) -> VarType {
        match self {
            Start::Real(_) => VarType::Real,
            Start::Integer(_) => VarType::Integer,
            Start::Boolean(_) => VarType::Boolean,
            Start::UInt64(_) => VarType::UInt64,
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
    /// Value references of the knowns this output or derivative depends on: inputs (direct
    /// feedthrough) and Model Exchange states (ModelStructure dependencies).
    pub dependencies: &'static [u32],
    /// For a derivative of a Model Exchange state: the value reference of that state.
    pub derivative_of: Option<u32>,
    /// For an array: the value references of the structural parameters that are its lengths,
    /// outermost first (values flattened in row-major order); empty for a scalar.
    pub dimensions: &'static [u32],
    /// Served by FMI 3.0 only (structural parameters and arrays, which FMI 2.0 cannot express).
    pub fmi3_only: bool,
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
            causality: Causality::Parameter,
            variability,
            initial: Some(Initial::Exact),
            start,
            min: limits.0,
            max: limits.1,
            ..Variable::local(name, value_reference, unit, description)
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
            causality: Causality::Input,
            initial: None,
            start: Start::Real(start),
            ..Variable::local(name, value_reference, unit, description)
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
        dependencies: &'static [u32],
    ) -> Variable {
        let initial = match start {
            Start::None(_) => Initial::Calculated,
            _ => Initial::Exact,
        };
        Variable {
            causality: Causality::Output,
            variability,
            initial: Some(initial),
            start,
            dependencies,
            ..Variable::local(name, value_reference, unit, description)
        }
    }

    /// A calculated continuous Real local variable (without limits, dependencies or dimensions:
    /// what the other constructors start from).
    pub const fn local(
        name: &'static str,
        value_reference: u32,
        unit: Option<&'static str>,
        description: &'static str,
    ) -> Variable {
        Variable {
            name,
            value_reference,
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: Some(Initial::Calculated),
            start: Start::None(VarType::Real),
            min: None,
            max: None,
            unit,
            description,
            dependencies: &[],
            derivative_of: None,
            dimensions: &[],
            fmi3_only: false,
        }
    }

    /// An FMI 3.0 structural parameter (fixed, UInt64) with a start value and limits.
    pub const fn structural(
        name: &'static str,
        value_reference: u32,
        start: u64,
        limits: (f64, f64),
        description: &'static str,
    ) -> Variable {
        let mut v = Variable::parameter(
            name,
            value_reference,
            Variability::Fixed,
            Start::UInt64(start),
            (Some(limits.0), Some(limits.1)),
            None,
            description,
        );
        v.causality = Causality::StructuralParameter;
        v.fmi3_only = true;
        v
    }

    /// An FMI 3.0 array of Reals, discrete (changing at communication points), whose lengths are
    /// the structural parameters with value references `dimensions`. A local, not an output:
    /// importers that record every output element by element (OMSimulator, fmi-sim) cannot
    /// read arrays, while any importer may read a local when asked to.
    pub const fn array_local(
        name: &'static str,
        value_reference: u32,
        dimensions: &'static [u32],
        unit: Option<&'static str>,
        description: &'static str,
    ) -> Variable {
        let mut v = Variable::local(name, value_reference, unit, description);
        v.variability = Variability::Discrete;
        v.dimensions = dimensions;
        v.fmi3_only = true;
        v
    }

    /// The same variable, served by FMI 3.0 only.
    pub const fn only_fmi3(mut self) -> Variable {
        self.fmi3_only = true;
        self
    }

    /// A calculated discrete Integer local variable.
    pub const fn local_integer(
        name: &'static str,
        value_reference: u32,
        description: &'static str,
    ) -> Variable {
        let mut v = Variable::local(name, value_reference, None, description);
        v.variability = Variability::Discrete;
        v.start = Start::None(VarType::Integer);
        v
    }

    /// The same variable declared as the time derivative of the state with this value reference
    /// (a Model Exchange state derivative).
    pub const fn derivative_of(mut self, state: u32) -> Variable {
        self.derivative_of = Some(state);
        self
    }

    /// The same variable with these dependencies (inputs and states).
    pub const fn depending_on(mut self, knowns: &'static [u32]) -> Variable {
        self.dependencies = knowns;
        self
    }

    /// The same variable with inclusive limits.
    pub const fn within(mut self, min: f64, max: f64) -> Variable {
        self.min = Some(min);
        self.max = Some(max);
        self
    }

    /// Check a value (Integers and Booleans as f64) against the variable's limits.
    pub fn check_value(&self, value: f64) -> Result<()> {
        self.check(value).map_err(Error::Value)
    }

    fn check(&self, value: f64) -> std::result::Result<(), String> {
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
            VarType::UInt64 if value.fract() != 0.0 || value < 0.0 => {
                return Err(format!(
                    "{} must be a non-negative whole number, got {value}",
                    self.name
                ));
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
            Start::UInt64(u) => u as f64,
            Start::None(_) => 0.0,
        }
    }
}

/// Value reference → table row, built once per model (value references need not be dense).
#[derive(Debug)]
pub struct Index {
    rows: std::collections::HashMap<u32, usize>,
}

impl Index {
    pub fn new(table: &[Variable]) -> Index {
        Index {
            rows: table
                .iter()
                .enumerate()
                .map(|(row, v)| (v.value_reference, row))
                .collect(),
        }
    }

    /// The row of the variable with this value reference and type.
    pub fn row(
        &self,
        table: &[Variable],
        value_reference: u32,
        var_type: VarType,
    ) -> Result<usize> {
        match self.rows.get(&value_reference) {
            Some(&i) if table[i].start.var_type() == var_type => Ok(i),
            Some(&i) => Err(Error::Reference(format!(
                "value reference {value_reference} is {} ({:?}), not a {var_type:?} variable",
                table[i].name,
                table[i].start.var_type()
            ))),
            None => Err(Error::Reference(format!(
                "unknown value reference {value_reference}"
            ))),
        }
    }
}

/// The rows of the Model Exchange state derivatives, in table order, with the rows of their
/// states: the order of the continuous-state vector.
pub fn states(table: &[Variable]) -> Vec<(usize, usize)> {
    table
        .iter()
        .enumerate()
        .filter_map(|(row, v)| {
            let state = v.derivative_of?;
            let state_row = table
                .iter()
                .position(|s| s.value_reference == state)
                .expect("a derivative names a state of the table");
            Some((state_row, row))
        })
        .collect()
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
            Causality::Local => {
                assert_eq!(v.initial, Some(Initial::Calculated), "{}", v.name);
                assert!(matches!(v.start, Start::None(_)), "{}", v.name);
            }
            Causality::StructuralParameter => {
                assert!(v.fmi3_only, "{}", v.name);
                assert_eq!(v.start.var_type(), VarType::UInt64, "{}", v.name);
                assert_eq!(v.variability, Variability::Fixed, "{}", v.name);
            }
        }
        if v.start.var_type() == VarType::UInt64 {
            assert!(v.fmi3_only, "{}: UInt64 exists in FMI 3.0 only", v.name);
        }
        for &dimension in v.dimensions {
            assert!(v.fmi3_only, "{}: arrays exist in FMI 3.0 only", v.name);
            let size = table
                .iter()
                .find(|s| s.value_reference == dimension)
                .expect("an array's dimension names a variable");
            assert_eq!(size.causality, Causality::StructuralParameter, "{}", v.name);
            assert!(v.derivative_of.is_none(), "{}", v.name);
        }
        if let Some(state) = v.derivative_of {
            let s = table
                .iter()
                .find(|s| s.value_reference == state)
                .expect("a derivative names a state of the table");
            assert_eq!(v.variability, Variability::Continuous, "{}", v.name);
            assert_eq!(s.variability, Variability::Continuous, "{}", s.name);
        }
        if v.variability == Variability::Continuous {
            assert_eq!(v.start.var_type(), VarType::Real, "{}", v.name);
        }
        if let Some(unit) = v.unit {
            let known = units::ALL.iter().any(|u| u.name == unit);
            assert!(known, "{}: unit {unit} is not in units::ALL", v.name);
        }
        if v.is_stored() {
            assert!(
                v.check_value(v.start_value()).is_ok(),
                "{}: start within limits",
                v.name
            );
        }
        let is_state = |vr: u32| table.iter().any(|d| d.derivative_of == Some(vr));
        for known in v.dependencies {
            let i = table
                .iter()
                .position(|u| u.value_reference == *known)
                .expect("a dependency exists");
            assert!(
                table[i].causality == Causality::Input || is_state(*known),
                "{} depends on {}, which is neither an input nor a state",
                v.name,
                table[i].name
            );
        }
    }
}
