//! The safe trait an FMU implements.

use crate::error::{FmuError, StepOutcome};
use crate::logging::{Context, InstantiateContext};
use crate::model::ModelInfo;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A Co-Simulation model the glue can export with [`crate::export_fmu!`].
///
/// The glue has checked every call against the state machine, every value reference against
/// the table ([`FmuModel::model_info`]) and every set against the causality/variability rules
/// before a method is called, so a getter or setter only sees value references of its type
/// that the table declares (a fallback arm can return
/// [`FmuError::unknown_value_reference`]). Reads of the independent variable are answered by
/// the glue.
///
/// `Clone` and serde implement `fmi2GetFMUstate` / `fmi2SerializeFMUstate`: the whole model
/// value is the FMU state, so it must hold every quantity that influences later steps and no
/// handle to the outside (files are read during `instantiate`). Serialization goes through
/// `postcard`, which does not support `#[serde(flatten)]`, untagged enums or other
/// self-describing features.
///
/// Errors: `Warning` means the operation happened; `Discard` and `Error` from a setter or
/// getter leave the instance as it was (values of earlier value references in the same call
/// stay set); `Error` from a lifecycle method puts the instance into the Error state; `Fatal`
/// (or a panic) into the Fatal state.
pub trait FmuModel: Sized + Send + Clone + Serialize + DeserializeOwned + 'static {
    /// The variable table and model description data.
    fn model_info() -> &'static ModelInfo;

    /// Creates the model with every variable at its start value. Called by `fmi2Instantiate`;
    /// a snapshot of the result is what `fmi2Reset` returns to.
    fn instantiate(ctx: &InstantiateContext<'_>) -> Result<Self, FmuError>;

    /// `fmi2SetupExperiment` (the glue has already checked and stored the times).
    fn setup_experiment(
        &mut self,
        _ctx: &Context<'_>,
        _start_time: f64,
        _stop_time: Option<f64>,
        _tolerance: Option<f64>,
    ) -> Result<(), FmuError> {
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    fn enter_initialization_mode(&mut self, _ctx: &Context<'_>) -> Result<(), FmuError> {
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: compute calculated parameters and initial outputs.
    fn exit_initialization_mode(&mut self, _ctx: &Context<'_>) -> Result<(), FmuError> {
        Ok(())
    }

    /// `fmi2DoStep` from `current_time` over `step_size` (> 0, finite, checked by the glue).
    fn do_step(
        &mut self,
        ctx: &Context<'_>,
        current_time: f64,
        step_size: f64,
    ) -> Result<StepOutcome, FmuError>;

    /// `fmi2Terminate`.
    fn terminate(&mut self, _ctx: &Context<'_>) -> Result<(), FmuError> {
        Ok(())
    }

    /// Value of a Real variable.
    fn get_real(&self, value_reference: u32) -> Result<f64, FmuError>;

    /// Reads the values of one `fmi2GetReal` call: calls `read_all` once with a reader that
    /// [`FmuModel::get_real`] would answer alike, element by element (the glue has checked
    /// each value reference before it reads it). A model whose values share work, figures
    /// derived from the whole state say, overrides this to do that work once per call.
    fn with_real_reader<R>(
        &self,
        read_all: impl FnOnce(&mut dyn FnMut(u32) -> Result<f64, FmuError>) -> R,
    ) -> R {
        read_all(&mut |vr| self.get_real(vr))
    }

    /// Sets a Real variable. The glue has checked the value with [`crate::check_real_value`]
    /// (finite, within the variable's `min` and `max`) before it calls this.
    fn set_real(&mut self, value_reference: u32, value: f64) -> Result<(), FmuError>;

    /// Value of an Integer variable.
    fn get_integer(&self, value_reference: u32) -> Result<i32, FmuError> {
        Err(FmuError::unknown_value_reference(
            "Integer",
            value_reference,
        ))
    }

    /// Sets an Integer variable. The glue has checked the value with
    /// [`crate::check_integer_value`] (within the variable's `min` and `max`) before it calls this.
    fn set_integer(&mut self, value_reference: u32, _value: i32) -> Result<(), FmuError> {
        Err(FmuError::unknown_value_reference(
            "Integer",
            value_reference,
        ))
    }

    /// Value of a Boolean variable.
    fn get_boolean(&self, value_reference: u32) -> Result<bool, FmuError> {
        Err(FmuError::unknown_value_reference(
            "Boolean",
            value_reference,
        ))
    }

    /// Sets a Boolean variable.
    fn set_boolean(&mut self, value_reference: u32, _value: bool) -> Result<(), FmuError> {
        Err(FmuError::unknown_value_reference(
            "Boolean",
            value_reference,
        ))
    }

    /// Value of a String variable.
    fn get_string(&self, value_reference: u32) -> Result<String, FmuError> {
        Err(FmuError::unknown_value_reference("String", value_reference))
    }

    /// Sets a String variable.
    fn set_string(&mut self, value_reference: u32, _value: &str) -> Result<(), FmuError> {
        Err(FmuError::unknown_value_reference("String", value_reference))
    }
}
