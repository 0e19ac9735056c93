//! The FMI 2.0 C types (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`), written by hand.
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
