//! One FMI 2.0 Co-Simulation FMU as an importer sees it: unzipped into a temporary folder,
//! its model description parsed, its shared library loaded, one instance, its log.
//!
//! Everything goes through rust-fmi's safe wrappers ([`fmi::fmi2`]): the unzipping (zip crate,
//! into a `tempfile` folder removed on drop), the model description (fmi-schema), the library
//! (libloading) and the C calls. The wrappers are thin (one indirect call each, no allocation
//! for the numeric get/set functions), so the co-simulation loop calls them directly with value
//! references and buffers prepared once.

use std::collections::HashMap;
use std::ffi::CString;
use std::fmt;
use std::path::{Path, PathBuf};

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::schema::ScalarVariableElement;
use fmi::fmi2::{Fmi2Error, Fmi2Res};
use fmi::traits::FmiImport;

use crate::Error;
use crate::log::LogSink;

/// The type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

impl Kind {
    /// The FMI type name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
            Kind::String => "String",
            Kind::Enumeration => "Enumeration",
        }
    }
}

/// The causality of a variable as fmi-schema reads it (`Display` spells it as in the model
/// description).
pub use fmi::fmi2::schema::Causality;

/// A scalar variable of the model description.
#[derive(Clone, Debug)]
pub struct Variable {
    pub name: String,
    pub vr: u32,
    pub causality: Causality,
    pub kind: Kind,
    /// The start value of a Real, Integer or Boolean (the schema does not keep String starts).
    pub start: Option<f64>,
}

impl Variable {
    /// A start value may be given (hevtools/cosim.py's `_settable`: causality parameter or input).
    pub fn settable(&self) -> bool {
        matches!(self.causality, Causality::Parameter | Causality::Input)
    }
}

/// The status of a failed call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// A call that did not return fmi2OK or fmi2Warning.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CallError {
    pub function: &'static str,
    pub status: Status,
}

impl fmt::Display for CallError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} returned status {}",
            self.function, self.status as i32
        )
    }
}

fn check(function: &'static str, result: Result<Fmi2Res, Fmi2Error>) -> Result<(), CallError> {
    match result {
        Ok(Fmi2Res::OK | Fmi2Res::Warning | Fmi2Res::Pending) => Ok(()),
        Err(Fmi2Error::Discard) => Err(CallError {
            function,
            status: Status::Discard,
        }),
        Err(Fmi2Error::Fatal) => Err(CallError {
            function,
            status: Status::Fatal,
        }),
        Err(_) => Err(CallError {
            function,
            status: Status::Error,
        }),
    }
}

/// An extracted FMU with at most one instance. Dropping it terminates (when initialized and
/// healthy) and frees the instance, then removes the extracted folder.
pub struct Fmu {
    /// Terminated and freed before the import (and its folder) go: fields drop in order.
    instance: Option<InstanceCS>,
    import: Fmi2Import,
    log: LogSink,
    label: String,
    path: PathBuf,
    id: String,
    variables: Vec<Variable>,
    by_name: HashMap<String, usize>,
    initialized: bool,
    failed: bool,
}

/// The array getters and setters of [`Fmu`]: each calls the instance's function of the same
/// name and names the FMI function (`$c_name`) in its error.
macro_rules! value_calls {
    ($($name:ident($values:ty) => $c_name:literal;)*) => {
        $(
            #[inline]
            pub fn $name(&mut self, vrs: &[u32], values: $values) -> Result<(), CallError> {
                let r = self.instance().$name(vrs, values);
                check($c_name, r)
            }
        )*
    };
}
impl Fmu {
    /// Unzips and reads the FMU at `path`; `label` ("plant", "controller", or the model
    /// identifier) names it in messages and is the base of the instance name.
    pub fn open(label: &str, path: &Path) -> Result<Fmu, Error> {
        if !path.is_file() {
            return Err(Error::Usage(format!(
                "{label} FMU {} does not exist (build it with scripts/build-fmus)",
                path.display()
            )));
        }
        let import: Fmi2Import = fmi::import::from_path(path).map_err(|e| {
            Error::Usage(format!(
                "{label} FMU {} cannot be read: {e}",
                path.display()
            ))
        })?;
        let md = import.model_description();
        let Some(cs) = md.co_simulation.as_ref() else {
            return Err(Error::Usage(format!(
                "{label} FMU {} has no Co-Simulation interface",
                path.display()
            )));
        };
        let id = cs.model_identifier.clone();
        let variables: Vec<Variable> = md
            .model_variables
            .variables
            .iter()
            .map(|v| {
                let (kind, start) = match &v.elem {
                    ScalarVariableElement::Real(r) => (Kind::Real, r.start),
                    ScalarVariableElement::Integer(i) => (Kind::Integer, i.start.map(f64::from)),
                    ScalarVariableElement::Boolean(b) => {
                        (Kind::Boolean, b.start.map(|b| f64::from(u8::from(b))))
                    }
                    ScalarVariableElement::String => (Kind::String, None),
                    ScalarVariableElement::Enumeration => (Kind::Enumeration, None),
                };
                Variable {
                    name: v.name.clone(),
                    vr: v.value_reference,
                    causality: v.causality.clone(),
                    kind,
                    start,
                }
            })
            .collect();
        let by_name = variables
            .iter()
            .enumerate()
            .map(|(i, v)| (v.name.clone(), i))
            .collect();
        Ok(Fmu {
            instance: None,
            import,
            log: LogSink::register(label),
            label: label.to_owned(),
            path: path.to_path_buf(),
            id,
            variables,
            by_name,
            initialized: false,
            failed: false,
        })
    }

    /// The model identifier (e.g. `HevPlant`).
    pub fn id(&self) -> &str {
        &self.id
    }

    pub fn label(&self) -> &str {
        &self.label
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The variables in model-description order.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.by_name.get(name).map(|&i| &self.variables[i])
    }

    /// The value reference of `name`, which must exist.
    pub fn vr(&self, name: &str) -> Result<u32, Error> {
        self.variable(name)
            .map(|v| v.vr)
            .ok_or_else(|| Error::Cosim(format!("{} has no variable {name:?}", self.id)))
    }

    /// The default experiment: (start, stop, step, tolerance), each optional.
    pub fn default_experiment(&self) -> (Option<f64>, Option<f64>, Option<f64>, Option<f64>) {
        match &self.import.model_description().default_experiment {
            Some(e) => (e.start_time, e.stop_time, e.step_size, e.tolerance),
            None => (None, None, None, None),
        }
    }

    /// canHandleVariableCommunicationStepSize.
    pub fn can_handle_variable_step(&self) -> bool {
        self.import
            .model_description()
            .co_simulation
            .as_ref()
            .and_then(|cs| cs.can_handle_variable_communication_step_size)
            .unwrap_or(false)
    }

    /// The kept log lines joined, or "(no log message)".
    pub fn last_log(&self) -> String {
        self.log.last_log()
    }

    /// The kept log lines.
    pub fn log_lines(&self) -> Vec<String> {
        self.log.lines()
    }

    /// Marks the instance as failed: it is freed without fmi2Terminate.
    pub fn set_failed(&mut self) {
        self.failed = true;
    }

    fn instance(&mut self) -> &mut InstanceCS {
        self.instance
            .as_mut()
            .expect("the FMU is instantiated before it is called")
    }

    /// fmi2Instantiate (Co-Simulation, not visible, logging off: errors are logged anyway).
    pub fn instantiate(&mut self) -> Result<(), Error> {
        match self.import.instantiate_cs(self.log.name(), false, false) {
            Ok(instance) => {
                self.instance = Some(instance);
                Ok(())
            }
            Err(e) => Err(Error::Cosim(format!(
                "{}: fmi2Instantiate failed ({e}): {}",
                self.id,
                self.last_log()
            ))),
        }
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), CallError> {
        let r = Common::setup_experiment(self.instance(), tolerance, start, stop);
        check("fmi2SetupExperiment", r)
    }

    pub fn enter_initialization_mode(&mut self) -> Result<(), CallError> {
        let r = Common::enter_initialization_mode(self.instance());
        check("fmi2EnterInitializationMode", r)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), CallError> {
        let r = Common::exit_initialization_mode(self.instance());
        check("fmi2ExitInitializationMode", r)?;
        self.initialized = true;
        Ok(())
    }

    value_calls! {
        get_real(&mut [f64]) => "fmi2GetReal";
        get_integer(&mut [i32]) => "fmi2GetInteger";
        get_boolean(&mut [i32]) => "fmi2GetBoolean";
        set_real(&[f64]) => "fmi2SetReal";
        set_integer(&[i32]) => "fmi2SetInteger";
        set_boolean(&[i32]) => "fmi2SetBoolean";
    }

    /// One String value.
    pub fn get_string(&mut self, vr: u32) -> Result<String, CallError> {
        let mut value = [CString::default()];
        let error = CallError {
            function: "fmi2GetString",
            status: Status::Error,
        };
        match self.instance().get_string(&[vr], &mut value) {
            Ok(()) => Ok(value[0].to_string_lossy().into_owned()),
            Err(Fmi2Error::Discard) => Err(CallError {
                status: Status::Discard,
                ..error
            }),
            Err(_) => Err(error),
        }
    }

    /// One String value (an interior NUL is an error of the caller's text).
    pub fn set_string(&mut self, vr: u32, value: &str) -> Result<(), CallError> {
        let error = CallError {
            function: "fmi2SetString",
            status: Status::Error,
        };
        let value = CString::new(value).map_err(|_| error)?;
        match self.instance().set_string(&[vr], &[value]) {
            Ok(()) => Ok(()),
            Err(Fmi2Error::Discard) => Err(CallError {
                status: Status::Discard,
                ..error
            }),
            Err(_) => Err(error),
        }
    }

    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        let r = self.instance().do_step(t, h, true);
        check("fmi2DoStep", r)
    }

    /// fmi2GetBooleanStatus(fmi2Terminated), false when the FMU cannot tell.
    pub fn terminated(&mut self) -> bool {
        self.instance().terminated().unwrap_or(false)
    }

    /// fmi2GetRealStatus(fmi2LastSuccessfulTime).
    pub fn last_successful_time(&mut self) -> Option<f64> {
        self.instance().last_successful_time().ok()
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        if let Some(mut instance) = self.instance.take() {
            if self.initialized && !self.failed {
                let _ = Common::terminate(&mut instance);
            }
            drop(instance);
        }
    }
}
