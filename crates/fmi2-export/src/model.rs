//! The variable table: the one description of an FMU from which the glue derives its checks,
//! the model description XML, the documentation page and the GUID.
//!
//! Tables are meant to be written as `static` data with the `const` builder methods of
//! [`Variable`]:
//!
//! ```
//! use fmi2_export::{StartValue, Variable, Variability};
//! static SPEED: Variable = Variable::real("vehicle_speed", 3)
//!     .output()
//!     .unit("m/s")
//!     .display_unit("km/h")
//!     .describe("longitudinal vehicle speed");
//! static GEAR: Variable = Variable::integer("gear", 1)
//!     .parameter(Variability::Tunable)
//!     .start_integer(1)
//!     .integer_range(0, 5);
//! assert_eq!(SPEED.value_reference, 3);
//! assert_eq!(GEAR.start(), Some(StartValue::Integer(1)));
//! ```

use std::fmt;

/// Base type of a scalar variable; value references are unique per base type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BaseType {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer`.
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// `fmi2String`.
    String,
}

impl BaseType {
    /// The XML element name (`Real`, `Integer`, `Boolean`, `String`).
    pub const fn xml_name(self) -> &'static str {
        match self {
            BaseType::Real => "Real",
            BaseType::Integer => "Integer",
            BaseType::Boolean => "Boolean",
            BaseType::String => "String",
        }
    }
}

impl fmt::Display for BaseType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.xml_name())
    }
}

/// FMI 2.0 `causality`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Causality {
    /// Set by the importer before or during initialization (and later if tunable).
    Parameter,
    /// Computed by the FMU from parameters during initialization.
    CalculatedParameter,
    /// Set by the importer; may change between communication points.
    Input,
    /// Computed by the FMU; read by the importer.
    Output,
    /// Internal, exposed for inspection only.
    Local,
    /// The independent variable (time).
    Independent,
}

impl Causality {
    /// The XML attribute value.
    pub const fn xml_name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}

/// FMI 2.0 `variability`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Fixed after initialization.
    Fixed,
    /// Changes only at event instants (tunable parameters: between communication points).
    Tunable,
    /// Changes only at discrete instants.
    Discrete,
    /// May change continuously (Real only).
    Continuous,
}

impl Variability {
    /// The XML attribute value.
    pub const fn xml_name(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI 2.0 `initial`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Initial {
    /// Initialized with the start value.
    Exact,
    /// The start value is a guess, the FMU may change it during initialization.
    Approx,
    /// Computed during initialization; no start value.
    Calculated,
}

impl Initial {
    /// The XML attribute value.
    pub const fn xml_name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// Type-specific attributes of a variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VariableType {
    /// `<Real>`.
    Real {
        /// Unit name as in `UnitDefinitions` (e.g. `"m/s"`, `"N.m"`, `"1"`).
        unit: Option<&'static str>,
        /// Display unit, defined under the unit (e.g. `"km/h"` for `"m/s"`).
        display_unit: Option<&'static str>,
        /// Lower bound (documentation and [`crate::check_real_value`]).
        min: Option<f64>,
        /// Upper bound.
        max: Option<f64>,
        /// Start value.
        start: Option<f64>,
    },
    /// `<Integer>`.
    Integer {
        /// Lower bound.
        min: Option<i32>,
        /// Upper bound.
        max: Option<i32>,
        /// Start value.
        start: Option<i32>,
    },
    /// `<Boolean>`.
    Boolean {
        /// Start value.
        start: Option<bool>,
    },
    /// `<String>`.
    String {
        /// Start value.
        start: Option<&'static str>,
    },
}

/// A start value, typed (see [`Variable::start`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartValue {
    /// Real start.
    Real(f64),
    /// Integer start.
    Integer(i32),
    /// Boolean start.
    Boolean(bool),
    /// String start.
    String(&'static str),
}

impl VariableType {
    /// The base type.
    pub const fn base_type(&self) -> BaseType {
        match self {
            VariableType::Real { .. } => BaseType::Real,
            VariableType::Integer { .. } => BaseType::Integer,
            VariableType::Boolean { .. } => BaseType::Boolean,
            VariableType::String { .. } => BaseType::String,
        }
    }

    /// `unit` and `displayUnit` (none but on Real variables).
    pub const fn units(&self) -> (Option<&'static str>, Option<&'static str>) {
        match *self {
            VariableType::Real {
                unit, display_unit, ..
            } => (unit, display_unit),
            _ => (None, None),
        }
    }

    /// `min` and `max` as text, Real bounds written by `real` (none on Boolean and String
    /// variables).
    pub fn bounds_text(&self, real: impl Fn(f64) -> String) -> (Option<String>, Option<String>) {
        match *self {
            VariableType::Real { min, max, .. } => (min.map(&real), max.map(&real)),
            VariableType::Integer { min, max, .. } => {
                (min.map(|x| x.to_string()), max.map(|x| x.to_string()))
            }
            _ => (None, None),
        }
    }

    const fn has_start(&self) -> bool {
        match self {
            VariableType::Real { start, .. } => start.is_some(),
            VariableType::Integer { start, .. } => start.is_some(),
            VariableType::Boolean { start } => start.is_some(),
            VariableType::String { start } => start.is_some(),
        }
    }
}

/// One `ScalarVariable`.
///
/// Build with [`Variable::real`], [`Variable::integer`], [`Variable::boolean`] or
/// [`Variable::string`], then the `const` modifiers. A modifier that does not fit the type (say
/// [`Variable::unit`] on an Integer) panics, which in a `static` is a compile-time error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    /// Name (unique in the table).
    pub name: &'static str,
    /// Value reference (unique per base type).
    pub value_reference: u32,
    /// One-line description.
    pub description: Option<&'static str>,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// `initial` as written; `None` means the FMI default for the causality/variability pair
    /// (see [`Variable::effective_initial`]).
    pub initial: Option<Initial>,
    /// Type, unit, bounds and start value.
    pub kind: VariableType,
}

impl Variable {
    const fn new(
        name: &'static str,
        value_reference: u32,
        kind: VariableType,
        variability: Variability,
    ) -> Self {
        Variable {
            name,
            value_reference,
            description: None,
            causality: Causality::Local,
            variability,
            initial: None,
            kind,
        }
    }

    /// A Real variable, initially `local`/`continuous` without unit or start.
    pub const fn real(name: &'static str, value_reference: u32) -> Self {
        Self::new(
            name,
            value_reference,
            VariableType::Real {
                unit: None,
                display_unit: None,
                min: None,
                max: None,
                start: None,
            },
            Variability::Continuous,
        )
    }

    /// An Integer variable, initially `local`/`discrete`.
    pub const fn integer(name: &'static str, value_reference: u32) -> Self {
        Self::new(
            name,
            value_reference,
            VariableType::Integer {
                min: None,
                max: None,
                start: None,
            },
            Variability::Discrete,
        )
    }

    /// A Boolean variable, initially `local`/`discrete`.
    pub const fn boolean(name: &'static str, value_reference: u32) -> Self {
        Self::new(
            name,
            value_reference,
            VariableType::Boolean { start: None },
            Variability::Discrete,
        )
    }

    /// A String variable, initially `local`/`discrete`.
    pub const fn string(name: &'static str, value_reference: u32) -> Self {
        Self::new(
            name,
            value_reference,
            VariableType::String { start: None },
            Variability::Discrete,
        )
    }

    /// Sets the description.
    pub const fn describe(mut self, description: &'static str) -> Self {
        self.description = Some(description);
        self
    }

    /// Sets the causality.
    pub const fn causality(mut self, causality: Causality) -> Self {
        self.causality = causality;
        self
    }

    /// Sets the variability.
    pub const fn variability(mut self, variability: Variability) -> Self {
        self.variability = variability;
        self
    }

    /// Sets `initial` explicitly.
    pub const fn initial(mut self, initial: Initial) -> Self {
        self.initial = Some(initial);
        self
    }

    /// `causality="parameter"` with the given variability (`Fixed` or `Tunable`).
    pub const fn parameter(self, variability: Variability) -> Self {
        self.causality(Causality::Parameter)
            .variability(variability)
    }

    /// `causality="calculatedParameter"` with the given variability (`Fixed` or `Tunable`).
    pub const fn calculated_parameter(self, variability: Variability) -> Self {
        self.causality(Causality::CalculatedParameter)
            .variability(variability)
    }

    /// `causality="input"` (keeps the type's default variability: continuous for Real).
    pub const fn input(self) -> Self {
        self.causality(Causality::Input)
    }

    /// `causality="output"` (keeps the type's default variability).
    pub const fn output(self) -> Self {
        self.causality(Causality::Output)
    }

    /// `causality="independent"`, `variability="continuous"`: the time variable (Real only).
    /// The glue answers reads of it with the current communication time.
    pub const fn independent(self) -> Self {
        self.causality(Causality::Independent)
            .variability(Variability::Continuous)
    }

    /// Sets the unit (Real only).
    pub const fn unit(mut self, unit: &'static str) -> Self {
        match &mut self.kind {
            VariableType::Real { unit: u, .. } => *u = Some(unit),
            _ => panic!("Variable::unit applies to Real variables only"),
        }
        self
    }

    /// Sets the display unit (Real only).
    pub const fn display_unit(mut self, display_unit: &'static str) -> Self {
        match &mut self.kind {
            VariableType::Real {
                display_unit: d, ..
            } => *d = Some(display_unit),
            _ => panic!("Variable::display_unit applies to Real variables only"),
        }
        self
    }

    /// Sets `min` and `max` (Real only).
    pub const fn range(mut self, min: f64, max: f64) -> Self {
        match &mut self.kind {
            VariableType::Real {
                min: lo, max: hi, ..
            } => {
                *lo = Some(min);
                *hi = Some(max);
            }
            _ => panic!("Variable::range applies to Real variables only"),
        }
        self
    }

    /// Sets `min` and `max` from a `(min, max)` pair (Real only), e.g. a range declared by the
    /// library whose parameter the variable is.
    pub const fn bounded(self, (min, max): (f64, f64)) -> Self {
        self.range(min, max)
    }

    /// Sets `min` and `max` (Integer only).
    pub const fn integer_range(mut self, min: i32, max: i32) -> Self {
        match &mut self.kind {
            VariableType::Integer {
                min: lo, max: hi, ..
            } => {
                *lo = Some(min);
                *hi = Some(max);
            }
            _ => panic!("Variable::integer_range applies to Integer variables only"),
        }
        self
    }

    /// Sets the start value (Real only).
    pub const fn start_real(mut self, value: f64) -> Self {
        match &mut self.kind {
            VariableType::Real { start, .. } => *start = Some(value),
            _ => panic!("Variable::start_real applies to Real variables only"),
        }
        self
    }

    /// Sets the start value (Integer only).
    pub const fn start_integer(mut self, value: i32) -> Self {
        match &mut self.kind {
            VariableType::Integer { start, .. } => *start = Some(value),
            _ => panic!("Variable::start_integer applies to Integer variables only"),
        }
        self
    }

    /// Sets the start value (Boolean only).
    pub const fn start_bool(mut self, value: bool) -> Self {
        match &mut self.kind {
            VariableType::Boolean { start } => *start = Some(value),
            _ => panic!("Variable::start_bool applies to Boolean variables only"),
        }
        self
    }

    /// Sets the start value (String only).
    pub const fn start_string(mut self, value: &'static str) -> Self {
        match &mut self.kind {
            VariableType::String { start } => *start = Some(value),
            _ => panic!("Variable::start_string applies to String variables only"),
        }
        self
    }

    /// The base type.
    pub const fn base_type(&self) -> BaseType {
        self.kind.base_type()
    }

    /// The start value, if any.
    pub const fn start(&self) -> Option<StartValue> {
        match self.kind {
            VariableType::Real { start: Some(v), .. } => Some(StartValue::Real(v)),
            VariableType::Integer { start: Some(v), .. } => Some(StartValue::Integer(v)),
            VariableType::Boolean { start: Some(v) } => Some(StartValue::Boolean(v)),
            VariableType::String { start: Some(v) } => Some(StartValue::String(v)),
            _ => None,
        }
    }

    /// Whether a start value is given.
    pub const fn has_start(&self) -> bool {
        self.kind.has_start()
    }

    /// The unit, for Real variables.
    pub const fn unit_name(&self) -> Option<&'static str> {
        match self.kind {
            VariableType::Real { unit, .. } => unit,
            _ => None,
        }
    }

    /// `initial` as it applies: the explicit value, else the FMI 2.0 default for the
    /// causality/variability pair (FMI 2.0 section 2.2.7, the table of `initial` defaults).
    /// `None` for inputs and the independent variable, which have no `initial`.
    pub const fn effective_initial(&self) -> Option<Initial> {
        if let Some(initial) = self.initial {
            return Some(initial);
        }
        match (self.causality, self.variability) {
            (Causality::Input, _) | (Causality::Independent, _) => None,
            (_, Variability::Constant) => Some(Initial::Exact),
            (Causality::Parameter, _) => Some(Initial::Exact),
            _ => Some(Initial::Calculated),
        }
    }
}

/// An extra log category of a model (the standard ones come from the glue, see
/// [`crate::log_category`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogCategory {
    /// Category name, as passed to `fmi2SetDebugLogging`.
    pub name: &'static str,
    /// What the category contains.
    pub description: &'static str,
}

/// `<DefaultExperiment>`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DefaultExperiment {
    /// `startTime`.
    pub start_time: Option<f64>,
    /// `stopTime`.
    pub stop_time: Option<f64>,
    /// `tolerance`.
    pub tolerance: Option<f64>,
    /// `stepSize`: the suggested communication step.
    pub step_size: Option<f64>,
}

/// The capability choices a model makes (the rest are fixed by what the glue implements and
/// written by the model-description generator, crate `fmi2-build`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capabilities {
    /// `canHandleVariableCommunicationStepSize`. When false, the glue rejects every step whose
    /// size differs from the first one.
    pub can_handle_variable_communication_step_size: bool,
    /// `canGetAndSetFMUstate`. When false, `fmi2Get/Set/FreeFMUstate` return `fmi2Error`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate` (requires `can_get_and_set_fmu_state`).
    pub can_serialize_fmu_state: bool,
}

impl Capabilities {
    /// Everything the glue can do switched on.
    pub const FULL: Capabilities = Capabilities {
        can_handle_variable_communication_step_size: true,
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
    };
}

impl Default for Capabilities {
    fn default() -> Self {
        Self::FULL
    }
}

/// `variableNamingConvention`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NamingConvention {
    /// Any name without CR, LF or TAB.
    Flat,
    /// Dotted identifiers with optional array indices (`a.b[1].c`), checked against the FMI 2.0
    /// grammar (quoted names excepted) by `fmi2_build::validate_model_info`.
    Structured,
}

impl NamingConvention {
    /// The XML attribute value.
    pub const fn xml_name(self) -> &'static str {
        match self {
            NamingConvention::Flat => "flat",
            NamingConvention::Structured => "structured",
        }
    }
}

/// Exponents of the SI base units (and rad) in the order of the FMI `BaseUnit` attributes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Exponents {
    /// kilogram
    pub kg: i8,
    /// metre
    pub m: i8,
    /// second
    pub s: i8,
    /// ampere
    pub a: i8,
    /// kelvin
    pub k: i8,
    /// mole
    pub mol: i8,
    /// candela
    pub cd: i8,
    /// radian
    pub rad: i8,
}

impl Exponents {
    /// Dimensionless.
    pub const ONE: Exponents = Exponents {
        kg: 0,
        m: 0,
        s: 0,
        a: 0,
        k: 0,
        mol: 0,
        cd: 0,
        rad: 0,
    };

    /// The attribute name/value pairs, non-zero ones only, in XSD order.
    pub fn non_zero(&self) -> Vec<(&'static str, i8)> {
        [
            ("kg", self.kg),
            ("m", self.m),
            ("s", self.s),
            ("A", self.a),
            ("K", self.k),
            ("mol", self.mol),
            ("cd", self.cd),
            ("rad", self.rad),
        ]
        .into_iter()
        .filter(|(_, e)| *e != 0)
        .collect()
    }
}

/// A unit that is not in the built-in registry of the model-description generator (crate
/// `fmi2-build`, module `units`): SI base-unit
/// exponents plus `factor`/`offset` (value in base units = factor * value + offset).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitDefinition {
    /// Unit name.
    pub name: &'static str,
    /// Exponents of kg, m, s, A, K, mol, cd, rad.
    pub exponents: Exponents,
    /// Factor to base units.
    pub factor: f64,
    /// Offset to base units.
    pub offset: f64,
    /// Display units defined under this unit: (name, factor, offset) with
    /// display value = factor * value + offset.
    pub display_units: &'static [(&'static str, f64, f64)],
}

/// The variable table and everything else that defines an FMU's interface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInfo {
    /// `modelIdentifier`: the shared-library name and the FMU file name.
    pub model_identifier: &'static str,
    /// `modelName`.
    pub model_name: &'static str,
    /// `description`.
    pub description: &'static str,
    /// `author`.
    pub author: Option<&'static str>,
    /// `version` of the model.
    pub version: Option<&'static str>,
    /// `copyright`.
    pub copyright: Option<&'static str>,
    /// `license`.
    pub license: Option<&'static str>,
    /// `generationDateAndTime` (xs:dateTime). A fixed date written in the model's source, not
    /// the build time, so that the same sources give the same FMU.
    pub generation_date_and_time: Option<&'static str>,
    /// `variableNamingConvention`.
    pub naming_convention: NamingConvention,
    /// `ModelVariables`, in this order (indices in `ModelStructure` are 1-based positions here).
    pub variables: &'static [Variable],
    /// Model-specific log categories, declared after the glue's standard ones.
    pub log_categories: &'static [LogCategory],
    /// `DefaultExperiment` (omitted when `None`).
    pub default_experiment: Option<DefaultExperiment>,
    /// Capability flags the model chooses.
    pub capabilities: Capabilities,
    /// Units not in the built-in registry.
    pub extra_units: &'static [UnitDefinition],
    /// Whether `fmi2Instantiate` must be given a usable resource location.
    pub requires_resources: bool,
}

impl ModelInfo {
    /// A table with the given identifier, name and variables and defaults for the rest
    /// (flat names, no extra categories or units, full capabilities, no resources).
    pub const fn new(
        model_identifier: &'static str,
        model_name: &'static str,
        description: &'static str,
        variables: &'static [Variable],
    ) -> Self {
        ModelInfo {
            model_identifier,
            model_name,
            description,
            author: None,
            version: None,
            copyright: None,
            license: None,
            generation_date_and_time: None,
            naming_convention: NamingConvention::Flat,
            variables,
            log_categories: &[],
            default_experiment: None,
            capabilities: Capabilities::FULL,
            extra_units: &[],
            requires_resources: false,
        }
    }

    /// The same table with the model's `version`, `license` and `generationDateAndTime` (a
    /// fixed date written in the model's source, so that the same sources give the same FMU).
    pub const fn released(
        self,
        version: &'static str,
        license: &'static str,
        generation_date_and_time: &'static str,
    ) -> Self {
        ModelInfo {
            version: Some(version),
            license: Some(license),
            generation_date_and_time: Some(generation_date_and_time),
            ..self
        }
    }

    /// The same table with a `DefaultExperiment` from 0 to `stop_time` s in communication
    /// steps of `step_size` s, without a tolerance.
    pub const fn fixed_step_experiment(self, stop_time: f64, step_size: f64) -> Self {
        ModelInfo {
            default_experiment: Some(DefaultExperiment {
                start_time: Some(0.0),
                stop_time: Some(stop_time),
                tolerance: None,
                step_size: Some(step_size),
            }),
            ..self
        }
    }

    /// The variable with the given base type and value reference.
    pub fn variable(&self, base_type: BaseType, value_reference: u32) -> Option<&'static Variable> {
        self.variables
            .iter()
            .find(|v| v.base_type() == base_type && v.value_reference == value_reference)
    }

    /// The variable with the given name.
    pub fn variable_by_name(&self, name: &str) -> Option<&'static Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}
