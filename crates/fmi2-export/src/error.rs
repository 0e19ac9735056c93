//! The error type a model returns, and the result of a communication step.

use crate::ffi::fmi2Status;
use crate::model::{Variable, VariableType};

/// A non-OK outcome of a model callback. Each variant is one `fmi2Status`; the message is
/// logged through the importer's logger (category `logStatusWarning`, `logStatusDiscard`,
/// `logStatusError` or `logStatusFatal`) before the status is returned.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FmuError {
    /// `fmi2Warning`: the operation took effect, but something is not quite right.
    #[error("{0}")]
    Warning(String),
    /// `fmi2Discard`: the operation did not take effect; the instance is unchanged and the
    /// importer may try something else (from `do_step`: the step was not made).
    #[error("{0}")]
    Discard(String),
    /// `fmi2Error`: the operation failed. From a setter or getter the instance is left as it
    /// was; from a lifecycle callback (`setup_experiment`, initialization, `do_step`,
    /// `terminate`) the instance enters the Error state.
    #[error("{0}")]
    Error(String),
    /// `fmi2Fatal`: the instance is corrupted and enters the Fatal state.
    #[error("{0}")]
    Fatal(String),
}

impl FmuError {
    /// A [`FmuError::Warning`].
    pub fn warning(message: impl Into<String>) -> Self {
        FmuError::Warning(message.into())
    }

    /// A [`FmuError::Discard`].
    pub fn discard(message: impl Into<String>) -> Self {
        FmuError::Discard(message.into())
    }

    /// A [`FmuError::Error`].
    pub fn error(message: impl Into<String>) -> Self {
        FmuError::Error(message.into())
    }

    /// A [`FmuError::Fatal`].
    pub fn fatal(message: impl Into<String>) -> Self {
        FmuError::Fatal(message.into())
    }

    /// The error a model returns for a value reference its getter or setter does not know
    /// (the glue checks value references against the table first, so this signals a table and
    /// model that disagree).
    pub fn unknown_value_reference(kind: &str, value_reference: u32) -> Self {
        FmuError::Error(format!(
            "the model has no {kind} variable with value reference {value_reference}"
        ))
    }

    /// The matching `fmi2Status`.
    pub fn status(&self) -> fmi2Status {
        match self {
            FmuError::Warning(_) => fmi2Status::fmi2Warning,
            FmuError::Discard(_) => fmi2Status::fmi2Discard,
            FmuError::Error(_) => fmi2Status::fmi2Error,
            FmuError::Fatal(_) => fmi2Status::fmi2Fatal,
        }
    }

    /// The message.
    pub fn message(&self) -> &str {
        match self {
            FmuError::Warning(m)
            | FmuError::Discard(m)
            | FmuError::Error(m)
            | FmuError::Fatal(m) => m,
        }
    }
}

/// What [`crate::FmuModel::do_step`] achieved.
#[derive(Debug, Clone, PartialEq)]
pub enum StepOutcome {
    /// The step reached `t + h`.
    Complete,
    /// The step stopped at `reached_time` (clamped by the glue to `[t, t + h]`): the glue returns
    /// `fmi2Discard`, the instance enters StepFailed, and `fmi2GetRealStatus(fmi2LastSuccessfulTime)`
    /// answers `reached_time`. With `terminate` the model asks the master to end the simulation
    /// (`fmi2GetBooleanStatus(fmi2Terminated)` answers true), e.g. at the end of a drive cycle.
    Stopped {
        /// Time the model state now corresponds to.
        reached_time: f64,
        /// Whether the master should end the simulation.
        terminate: bool,
        /// Why (logged with the discard).
        reason: String,
    },
}

impl StepOutcome {
    /// The model has nothing more to simulate: it stopped at `reached_time` and asks to terminate.
    pub fn terminate_at(reached_time: f64, reason: impl Into<String>) -> Self {
        StepOutcome::Stopped {
            reached_time,
            terminate: true,
            reason: reason.into(),
        }
    }
}

/// Checks a Real value before a model stores it: rejects NaN and infinities, and values
/// outside the variable's `min`/`max`, with a [`FmuError::Error`] naming the variable.
///
/// ```
/// use fmi2_export::{check_real_value, Variable};
/// static GAIN: Variable = Variable::real("gain", 0).range(0.0, 10.0);
/// assert_eq!(check_real_value(&GAIN, 2.5), Ok(2.5));
/// assert!(check_real_value(&GAIN, f64::NAN).is_err());
/// assert!(check_real_value(&GAIN, 11.0).is_err());
/// ```
pub fn check_real_value(variable: &Variable, value: f64) -> Result<f64, FmuError> {
    if !value.is_finite() {
        return Err(FmuError::error(format!(
            "{} = {value} rejected: the value must be finite",
            variable.name
        )));
    }
    match variable.kind {
        VariableType::Real { min, max, .. } => check_bounds(variable, value, min, max),
        _ => Ok(value),
    }
}

/// Checks an Integer value against the variable's `min`/`max`, with a [`FmuError::Error`] naming
/// the variable and the bound; the glue applies it to every `fmi2SetInteger` element.
///
/// ```
/// use fmi2_export::{check_integer_value, Variable};
/// static GEAR: Variable = Variable::integer("gear", 0).integer_range(0, 5);
/// assert_eq!(check_integer_value(&GEAR, 5), Ok(5));
/// assert!(check_integer_value(&GEAR, 6).is_err());
/// ```
pub fn check_integer_value(variable: &Variable, value: i32) -> Result<i32, FmuError> {
    match variable.kind {
        VariableType::Integer { min, max, .. } => check_bounds(variable, value, min, max),
        _ => Ok(value),
    }
}

/// `value` if it is within `min` and `max` (each optional), else the error naming the variable
/// and the bound it crosses.
fn check_bounds<T: PartialOrd + std::fmt::Display>(
    variable: &Variable,
    value: T,
    min: Option<T>,
    max: Option<T>,
) -> Result<T, FmuError> {
    if let Some(lo) = min
        && value < lo
    {
        return Err(FmuError::error(format!(
            "{} = {value} rejected: below min = {lo}",
            variable.name
        )));
    }
    if let Some(hi) = max
        && value > hi
    {
        return Err(FmuError::error(format!(
            "{} = {value} rejected: above max = {hi}",
            variable.name
        )));
    }
    Ok(value)
}
