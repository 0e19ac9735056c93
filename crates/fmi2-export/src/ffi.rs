//! The FMI 2.0 C API (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`), written by hand: the types,
//! the signatures of the 34 Co-Simulation functions and their table [`Fmi2Functions`].
//!
//! This is the one declaration of the API in the project: `export_fmu!` checks the functions it
//! generates against [`Fmi2Functions`] at compile time, and the Rust importers (the glue's
//! C-ABI tests, the fuzz targets) call through the same table, filled by
//! [`fmi2_functions!`](crate::fmi2_functions).
//!
//! Names follow the C headers so that a reader can put this file beside the standard. Enums
//! that arrive *from* the importer (`fmi2Type`, `fmi2StatusKind`) are transparent integers with
//! associated constants, because an out-of-range value in a Rust `enum` would be undefined
//! behaviour; `fmi2Status`, which only this crate produces, is a real `#[repr(C)]` enum.
#![allow(non_camel_case_types, non_upper_case_globals, non_snake_case)]

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: the opaque instance handle returned by `fmi2Instantiate`.
pub type fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's opaque pointer, handed back to the logger.
pub type fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: an opaque handle to a saved FMU state.
pub type fmi2FMUstate = *mut c_void;
/// `fmi2ValueReference`: the handle of a variable (unique per base type).
pub type fmi2ValueReference = c_uint;
/// `fmi2Real`.
pub type fmi2Real = f64;
/// `fmi2Integer`.
pub type fmi2Integer = c_int;
/// `fmi2Boolean`: `fmi2True` (1) or `fmi2False` (0); any non-zero value is read as true.
pub type fmi2Boolean = c_int;
/// `fmi2Char`.
pub type fmi2Char = c_char;
/// `fmi2String`: a NUL-terminated UTF-8 string.
pub type fmi2String = *const fmi2Char;
/// `fmi2Byte`: one byte of a serialized FMU state.
pub type fmi2Byte = c_char;

/// `fmi2True`.
pub const fmi2True: fmi2Boolean = 1;
/// `fmi2False`.
pub const fmi2False: fmi2Boolean = 0;

/// The value of `fmi2GetTypesPlatform()`.
pub const fmi2TypesPlatform: &str = "default";
/// The value of `fmi2GetVersion()`.
pub const fmi2Version: &str = "2.0";

/// `fmi2Status`: the result of every FMI function that returns a status.
///
/// The order is the severity order, so `max` of two statuses is the worse one.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum fmi2Status {
    /// All well.
    fmi2OK = 0,
    /// Things are not quite right, but the computation can continue.
    fmi2Warning = 1,
    /// The call was not successful; the master may try something else (CS: `fmi2DoStep`, setters, status getters).
    fmi2Discard = 2,
    /// The instance cannot continue (only `fmi2SetFMUstate`, `fmi2Reset` or `fmi2FreeInstance` may follow).
    fmi2Error = 3,
    /// The model computations are irreparably corrupted.
    fmi2Fatal = 4,
    /// An asynchronous `fmi2DoStep` is still running (never returned by this crate).
    fmi2Pending = 5,
}

/// `fmi2Type`: which interface `fmi2Instantiate` is asked for.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct fmi2Type(pub c_int);

impl fmi2Type {
    /// `fmi2ModelExchange`.
    pub const fmi2ModelExchange: fmi2Type = fmi2Type(0);
    /// `fmi2CoSimulation`.
    pub const fmi2CoSimulation: fmi2Type = fmi2Type(1);
}

/// `fmi2StatusKind`: the question asked of `fmi2Get*Status`.
#[repr(transparent)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct fmi2StatusKind(pub c_int);

impl fmi2StatusKind {
    /// `fmi2DoStepStatus`: the status of an asynchronous `fmi2DoStep`.
    pub const fmi2DoStepStatus: fmi2StatusKind = fmi2StatusKind(0);
    /// `fmi2PendingStatus`: a description of a pending asynchronous step.
    pub const fmi2PendingStatus: fmi2StatusKind = fmi2StatusKind(1);
    /// `fmi2LastSuccessfulTime`: the end time of the last successful communication step.
    pub const fmi2LastSuccessfulTime: fmi2StatusKind = fmi2StatusKind(2);
    /// `fmi2Terminated`: whether the slave asks the master to stop the simulation.
    pub const fmi2Terminated: fmi2StatusKind = fmi2StatusKind(3);

    /// The C name of the kind, for log messages.
    pub fn name(self) -> String {
        match self.0 {
            0 => "fmi2DoStepStatus".to_owned(),
            1 => "fmi2PendingStatus".to_owned(),
            2 => "fmi2LastSuccessfulTime".to_owned(),
            3 => "fmi2Terminated".to_owned(),
            other => format!("fmi2StatusKind({other})"),
        }
    }
}

/// `fmi2CallbackLogger`. Variadic in C: this crate always calls it with the format `"%s"` and
/// exactly one C-string argument, the message formatted in Rust.
pub type fmi2CallbackLogger = unsafe extern "C" fn(
    componentEnvironment: fmi2ComponentEnvironment,
    instanceName: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
    ...
);

/// `fmi2CallbackAllocateMemory` (never used: `canNotUseMemoryManagementFunctions="true"`).
pub type fmi2CallbackAllocateMemory = unsafe extern "C" fn(nobj: usize, size: usize) -> *mut c_void;
/// `fmi2CallbackFreeMemory` (never used).
pub type fmi2CallbackFreeMemory = unsafe extern "C" fn(obj: *mut c_void);
/// `fmi2StepFinished` (never used: no asynchronous steps).
pub type fmi2StepFinished =
    unsafe extern "C" fn(componentEnvironment: fmi2ComponentEnvironment, status: fmi2Status);

/// `fmi2CallbackFunctions`. Function pointers are `Option` so that a NULL from C is a valid value.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct fmi2CallbackFunctions {
    /// Message sink; may be NULL (messages are then dropped, see `docs/fmi2-glue.md`).
    pub logger: Option<fmi2CallbackLogger>,
    /// Unused by this crate.
    pub allocateMemory: Option<fmi2CallbackAllocateMemory>,
    /// Unused by this crate.
    pub freeMemory: Option<fmi2CallbackFreeMemory>,
    /// Unused by this crate.
    pub stepFinished: Option<fmi2StepFinished>,
    /// Passed back unchanged as the first logger argument.
    pub componentEnvironment: fmi2ComponentEnvironment,
}

// -------------------------------------------------------------------------------------------------
// The functions (fmi2FunctionTypes.h). The header declares function types `fmi2XxxTYPE`; here
// they are the pointer types an importer holds. All are `unsafe`: a caller must keep the FMI
// calling conventions (valid handle, arrays of the given length, NUL-terminated strings).
// -------------------------------------------------------------------------------------------------

/// `fmi2GetTypesPlatformTYPE`.
pub type fmi2GetTypesPlatformTYPE = unsafe extern "C" fn() -> *const c_char;
/// `fmi2GetVersionTYPE`.
pub type fmi2GetVersionTYPE = unsafe extern "C" fn() -> *const c_char;
/// `fmi2SetDebugLoggingTYPE`.
pub type fmi2SetDebugLoggingTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status;
/// `fmi2InstantiateTYPE`.
pub type fmi2InstantiateTYPE = unsafe extern "C" fn(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component;
/// `fmi2FreeInstanceTYPE`.
pub type fmi2FreeInstanceTYPE = unsafe extern "C" fn(c: fmi2Component);
/// `fmi2SetupExperimentTYPE`.
pub type fmi2SetupExperimentTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status;
/// `fmi2EnterInitializationModeTYPE`, `fmi2ExitInitializationModeTYPE`, `fmi2TerminateTYPE`,
/// `fmi2ResetTYPE` and `fmi2CancelStepTYPE`: a function of the instance alone.
pub type fmi2ComponentFunctionTYPE = unsafe extern "C" fn(c: fmi2Component) -> fmi2Status;
/// `fmi2GetRealTYPE`.
pub type fmi2GetRealTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status;
/// `fmi2GetIntegerTYPE`.
pub type fmi2GetIntegerTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status;
/// `fmi2GetBooleanTYPE`.
pub type fmi2GetBooleanTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status;
/// `fmi2GetStringTYPE`.
pub type fmi2GetStringTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status;
/// `fmi2SetRealTYPE`.
pub type fmi2SetRealTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status;
/// `fmi2SetIntegerTYPE`.
pub type fmi2SetIntegerTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status;
/// `fmi2SetBooleanTYPE`.
pub type fmi2SetBooleanTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status;
/// `fmi2SetStringTYPE`.
pub type fmi2SetStringTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status;
/// `fmi2GetFMUstateTYPE` and `fmi2FreeFMUstateTYPE`.
pub type fmi2GetFMUstateTYPE =
    unsafe extern "C" fn(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status;
/// `fmi2SetFMUstateTYPE`.
pub type fmi2SetFMUstateTYPE =
    unsafe extern "C" fn(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status;
/// `fmi2SerializedFMUstateSizeTYPE`.
pub type fmi2SerializedFMUstateSizeTYPE =
    unsafe extern "C" fn(c: fmi2Component, FMUstate: fmi2FMUstate, size: *mut usize) -> fmi2Status;
/// `fmi2SerializeFMUstateTYPE`.
pub type fmi2SerializeFMUstateTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status;
/// `fmi2DeSerializeFMUstateTYPE`.
pub type fmi2DeSerializeFMUstateTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status;
/// `fmi2GetDirectionalDerivativeTYPE`.
pub type fmi2GetDirectionalDerivativeTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status;
/// `fmi2SetRealInputDerivativesTYPE`.
pub type fmi2SetRealInputDerivativesTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status;
/// `fmi2GetRealOutputDerivativesTYPE`.
pub type fmi2GetRealOutputDerivativesTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status;
/// `fmi2DoStepTYPE`.
pub type fmi2DoStepTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status;
/// `fmi2GetStatusTYPE`.
pub type fmi2GetStatusTYPE =
    unsafe extern "C" fn(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status;
/// `fmi2GetRealStatusTYPE`.
pub type fmi2GetRealStatusTYPE =
    unsafe extern "C" fn(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status;
/// `fmi2GetIntegerStatusTYPE`.
pub type fmi2GetIntegerStatusTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status;
/// `fmi2GetBooleanStatusTYPE`.
pub type fmi2GetBooleanStatusTYPE = unsafe extern "C" fn(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status;
/// `fmi2GetStringStatusTYPE`.
pub type fmi2GetStringStatusTYPE =
    unsafe extern "C" fn(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2String) -> fmi2Status;

/// The 34 Co-Simulation functions of one FMU, in the order of the header, as an importer holds
/// them after looking them up. [`fmi2_functions!`](crate::fmi2_functions) fills the table from
/// `export_fmu!`'s items; a generated function whose signature differs from the header's type
/// does not compile.
#[derive(Debug, Clone, Copy)]
#[allow(missing_docs)] // each field is the function of the C name in snake case
pub struct Fmi2Functions {
    pub get_types_platform: fmi2GetTypesPlatformTYPE,
    pub get_version: fmi2GetVersionTYPE,
    pub set_debug_logging: fmi2SetDebugLoggingTYPE,
    pub instantiate: fmi2InstantiateTYPE,
    pub free_instance: fmi2FreeInstanceTYPE,
    pub setup_experiment: fmi2SetupExperimentTYPE,
    pub enter_initialization_mode: fmi2ComponentFunctionTYPE,
    pub exit_initialization_mode: fmi2ComponentFunctionTYPE,
    pub terminate: fmi2ComponentFunctionTYPE,
    pub reset: fmi2ComponentFunctionTYPE,
    pub get_real: fmi2GetRealTYPE,
    pub get_integer: fmi2GetIntegerTYPE,
    pub get_boolean: fmi2GetBooleanTYPE,
    pub get_string: fmi2GetStringTYPE,
    pub set_real: fmi2SetRealTYPE,
    pub set_integer: fmi2SetIntegerTYPE,
    pub set_boolean: fmi2SetBooleanTYPE,
    pub set_string: fmi2SetStringTYPE,
    pub get_fmu_state: fmi2GetFMUstateTYPE,
    pub set_fmu_state: fmi2SetFMUstateTYPE,
    pub free_fmu_state: fmi2GetFMUstateTYPE,
    pub serialized_fmu_state_size: fmi2SerializedFMUstateSizeTYPE,
    pub serialize_fmu_state: fmi2SerializeFMUstateTYPE,
    pub deserialize_fmu_state: fmi2DeSerializeFMUstateTYPE,
    pub get_directional_derivative: fmi2GetDirectionalDerivativeTYPE,
    pub set_real_input_derivatives: fmi2SetRealInputDerivativesTYPE,
    pub get_real_output_derivatives: fmi2GetRealOutputDerivativesTYPE,
    pub do_step: fmi2DoStepTYPE,
    pub cancel_step: fmi2ComponentFunctionTYPE,
    pub get_status: fmi2GetStatusTYPE,
    pub get_real_status: fmi2GetRealStatusTYPE,
    pub get_integer_status: fmi2GetIntegerStatusTYPE,
    pub get_boolean_status: fmi2GetBooleanStatusTYPE,
    pub get_string_status: fmi2GetStringStatusTYPE,
}

/// A logger written in Rust: the [`fmi2CallbackLogger`] parameters with the one argument the
/// glue passes for its format `"%s"` as a sixth, fixed parameter (stable Rust cannot define a
/// C-variadic function).
pub type fmi2OneArgumentLogger = unsafe extern "C" fn(
    componentEnvironment: fmi2ComponentEnvironment,
    instanceName: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
    argument: fmi2String,
);

/// `logger` as an [`fmi2CallbackLogger`], for importers written in Rust (tests, fuzzing). Sound
/// only for the glue's call shape (format `"%s"`, one string), and only where a variadic call
/// passes its first six integer arguments as a fixed-argument call does (x86-64 System V).
#[cfg(all(target_arch = "x86_64", unix))]
pub fn one_argument_logger(logger: fmi2OneArgumentLogger) -> fmi2CallbackLogger {
    // SAFETY: both are function pointers of the same size; on x86-64 System V the callee reads
    // the six pointer-sized arguments from the same registers either way.
    unsafe { std::mem::transmute::<fmi2OneArgumentLogger, fmi2CallbackLogger>(logger) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_match_the_c_headers_on_lp64() {
        assert_eq!(std::mem::size_of::<fmi2Status>(), 4);
        assert_eq!(std::mem::size_of::<fmi2Type>(), 4);
        assert_eq!(std::mem::size_of::<fmi2StatusKind>(), 4);
        assert_eq!(std::mem::size_of::<fmi2Boolean>(), 4);
        // Four function pointers and one data pointer, no padding.
        assert_eq!(
            std::mem::size_of::<fmi2CallbackFunctions>(),
            5 * std::mem::size_of::<*const c_void>()
        );
        assert_eq!(fmi2Status::fmi2Fatal as i32, 4);
        assert!(fmi2Status::fmi2Error > fmi2Status::fmi2Discard);
    }
}
