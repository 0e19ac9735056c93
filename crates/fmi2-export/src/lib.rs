//! FMI 2.0 Co-Simulation export glue.
//!
//! An FMU crate describes its interface once, as a [`ModelInfo`] table whose variables it
//! declares with [`fmu_variables!`] (one entry per variable: attributes and accessors; the table
//! can also be written by hand, as below), implements the safe [`FmuModel`] trait, and calls
//! [`export_fmu!`] in its `cdylib`. The glue then provides all 34
//! FMI 2.0 common and Co-Simulation functions with:
//!
//! - NULL and tag checks on every handle and pointer argument, and `catch_unwind` around all model
//!   code (a panic becomes `fmi2Fatal`, the instance enters the Fatal state);
//! - the Co-Simulation state machine as a bitmask of allowed states per function
//!   ([`FmiFunction::allowed_states`]);
//! - value-reference, type and set-permission checks derived from the table, and the value
//!   checks: Reals finite and within `min`/`max` ([`check_real_value`]), Integers within
//!   `min`/`max` ([`check_integer_value`]);
//! - the GUID check, the resource-URI conversion, communication-point and step-size checks;
//! - FMU-state copy, restore and versioned serialization; `fmi2Reset` from a snapshot taken right
//!   after instantiation;
//! - logging through the importer's callback with categories.
//!
//! The GUID ([`guid_of`]) is derived from the same table, at instantiation (a hash of it, so that
//! the binary and its model description cannot silently disagree). The model description, its
//! checks and the documentation page are made from the table at build time by the crate
//! `fmi2-build`, which no FMU binary links.
//!
//! This is the only crate of the workspace with `unsafe` code; it is confined to the pointer
//! shims in `exports`, the logger call in `logging`, the `extern "C"` items of the macro and
//! [`ffi::one_argument_logger`] (a logger for importers written in Rust). See
//! `docs/fmi2-glue.md` for the design.
//!
//! ```
//! use fmi2_export::*;
//! use serde::{Deserialize, Serialize};
//!
//! static VARIABLES: &[Variable] = &[
//!     Variable::real("u", 0).input().start_real(0.0),
//!     Variable::real("y", 1).output(),
//! ];
//! static INFO: ModelInfo = ModelInfo::new("Echo", "Echo", "y follows u with one step delay", VARIABLES);
//!
//! #[derive(Clone, Serialize, Deserialize)]
//! struct Echo { u: f64, y: f64 }
//!
//! impl FmuModel for Echo {
//!     fn model_info() -> &'static ModelInfo { &INFO }
//!     fn instantiate(_: &InstantiateContext<'_>) -> Result<Self, FmuError> { Ok(Echo { u: 0.0, y: 0.0 }) }
//!     fn do_step(&mut self, _: &Context<'_>, _t: f64, _h: f64) -> Result<StepOutcome, FmuError> {
//!         self.y = self.u;
//!         Ok(StepOutcome::Complete)
//!     }
//!     fn get_real(&self, vr: u32) -> Result<f64, FmuError> {
//!         match vr { 0 => Ok(self.u), 1 => Ok(self.y), _ => Err(FmuError::unknown_value_reference("Real", vr)) }
//!     }
//!     fn set_real(&mut self, vr: u32, value: f64) -> Result<(), FmuError> {
//!         match vr { 0 => { self.u = value; Ok(()) } _ => Err(FmuError::unknown_value_reference("Real", vr)) }
//!     }
//! }
//!
//! // At the root of the FMU's cdylib:
//! fmi2_export::export_fmu!(Echo);
//!
//! assert_eq!(INFO.guid().len(), 36);
//! assert_eq!(unsafe { std::ffi::CStr::from_ptr(fmi2GetVersion()) }, c"2.0");
//! ```
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

mod declare;
mod error;
#[doc(hidden)]
pub mod exports;
pub mod ffi;
mod fmu;
mod fmu_state;
mod guid;
mod index;
mod instance;
mod logging;
mod model;
mod permissions;
mod state_machine;
mod uri;

pub use error::{FmuError, StepOutcome, check_integer_value, check_real_value};
pub use fmu::FmuModel;
pub use fmu_state::{
    GlueState, STATE_FORMAT_VERSION, STATE_HEADER_LEN, STATE_MAGIC, Snapshot, deserialize_snapshot,
    serialize_snapshot,
};
pub use guid::{canonical_rendering, guid_of};
pub use index::VariableIndex;
pub use instance::{TIME_ABSOLUTE_TOLERANCE, TIME_RELATIVE_TOLERANCE, times_match};
pub use logging::{
    Context, InstantiateContext, STANDARD_LOG_CATEGORIES, category_for_status, log_category,
};
pub use model::{
    BaseType, Capabilities, Causality, DefaultExperiment, Exponents, Initial, LogCategory,
    ModelInfo, NamingConvention, StartValue, UnitDefinition, Variability, Variable, VariableType,
};
pub use permissions::check_set_allowed;
pub use state_machine::{FmiFunction, Phase, StateMask};
pub use uri::{PathStyle, ResourceUriError, resource_path_from_uri, resource_path_in_style};

/// The names of the 34 functions [`export_fmu!`] exports, in the order of the FMI 2.0 headers.
pub const EXPORTED_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// Exports the 34 FMI 2.0 Co-Simulation functions for a model type implementing [`FmuModel`].
///
/// Use it once, at the root of the FMU's `cdylib` crate (the functions are `#[no_mangle]`, so a
/// second use in one binary is a link error): `fmi2_export::export_fmu!(my_crate::MyModel);`
/// (see the crate example).
///
/// The generated functions only forward to `fmi2_export::exports`; they carry the C names and
/// signatures of `fmi2FunctionTypes.h`, so Rust code (tests) can call them directly. The
/// expansion contains the crate's only `unsafe` outside this crate's sources, and since it comes
/// from an external macro an FMU crate can keep `#![forbid(unsafe_code)]`.
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        /// FMI 2.0 `fmi2GetTypesPlatform`.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub extern "C" fn fmi2GetTypesPlatform() -> *const ::std::ffi::c_char {
            $crate::exports::get_types_platform()
        }

        /// FMI 2.0 `fmi2GetVersion`.
        #[unsafe(no_mangle)]
        #[allow(non_snake_case)]
        pub extern "C" fn fmi2GetVersion() -> *const ::std::ffi::c_char {
            $crate::exports::get_version()
        }

        // The 32 functions that take the model type: each forwards its arguments to its shim in
        // `exports`.
        $crate::__export_forwarding! {
            $model;
            fn fmi2SetDebugLogging(
                c: $crate::ffi::fmi2Component,
                loggingOn: $crate::ffi::fmi2Boolean,
                nCategories: usize,
                categories: *const $crate::ffi::fmi2String,
            ) -> $crate::ffi::fmi2Status = set_debug_logging;
            fn fmi2Instantiate(
                instanceName: $crate::ffi::fmi2String,
                fmuType: $crate::ffi::fmi2Type,
                fmuGUID: $crate::ffi::fmi2String,
                fmuResourceLocation: $crate::ffi::fmi2String,
                functions: *const $crate::ffi::fmi2CallbackFunctions,
                visible: $crate::ffi::fmi2Boolean,
                loggingOn: $crate::ffi::fmi2Boolean,
            ) -> $crate::ffi::fmi2Component = instantiate;
            fn fmi2FreeInstance(c: $crate::ffi::fmi2Component) = free_instance;
            fn fmi2SetupExperiment(
                c: $crate::ffi::fmi2Component,
                toleranceDefined: $crate::ffi::fmi2Boolean,
                tolerance: $crate::ffi::fmi2Real,
                startTime: $crate::ffi::fmi2Real,
                stopTimeDefined: $crate::ffi::fmi2Boolean,
                stopTime: $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status = setup_experiment;
            fn fmi2EnterInitializationMode(c: $crate::ffi::fmi2Component)
                -> $crate::ffi::fmi2Status = enter_initialization_mode;
            fn fmi2ExitInitializationMode(c: $crate::ffi::fmi2Component)
                -> $crate::ffi::fmi2Status = exit_initialization_mode;
            fn fmi2Terminate(c: $crate::ffi::fmi2Component) -> $crate::ffi::fmi2Status = terminate;
            fn fmi2Reset(c: $crate::ffi::fmi2Component) -> $crate::ffi::fmi2Status = reset;
            fn fmi2GetFMUstate(
                c: $crate::ffi::fmi2Component,
                FMUstate: *mut $crate::ffi::fmi2FMUstate,
            ) -> $crate::ffi::fmi2Status = get_fmu_state;
            fn fmi2SetFMUstate(
                c: $crate::ffi::fmi2Component,
                FMUstate: $crate::ffi::fmi2FMUstate,
            ) -> $crate::ffi::fmi2Status = set_fmu_state;
            fn fmi2FreeFMUstate(
                c: $crate::ffi::fmi2Component,
                FMUstate: *mut $crate::ffi::fmi2FMUstate,
            ) -> $crate::ffi::fmi2Status = free_fmu_state;
            fn fmi2SerializedFMUstateSize(
                c: $crate::ffi::fmi2Component,
                FMUstate: $crate::ffi::fmi2FMUstate,
                size: *mut usize,
            ) -> $crate::ffi::fmi2Status = serialized_fmu_state_size;
            fn fmi2SerializeFMUstate(
                c: $crate::ffi::fmi2Component,
                FMUstate: $crate::ffi::fmi2FMUstate,
                serializedState: *mut $crate::ffi::fmi2Byte,
                size: usize,
            ) -> $crate::ffi::fmi2Status = serialize_fmu_state;
            fn fmi2DeSerializeFMUstate(
                c: $crate::ffi::fmi2Component,
                serializedState: *const $crate::ffi::fmi2Byte,
                size: usize,
                FMUstate: *mut $crate::ffi::fmi2FMUstate,
            ) -> $crate::ffi::fmi2Status = deserialize_fmu_state;
            /// Not provided: returns `fmi2Error`.
            fn fmi2GetDirectionalDerivative(
                c: $crate::ffi::fmi2Component;
                _vUnknown_ref: *const $crate::ffi::fmi2ValueReference,
                _nUnknown: usize,
                _vKnown_ref: *const $crate::ffi::fmi2ValueReference,
                _nKnown: usize,
                _dvKnown: *const $crate::ffi::fmi2Real,
                _dvUnknown: *mut $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status = get_directional_derivative;
            /// Not provided: returns `fmi2Error`.
            fn fmi2SetRealInputDerivatives(
                c: $crate::ffi::fmi2Component;
                _vr: *const $crate::ffi::fmi2ValueReference,
                _nvr: usize,
                _order: *const $crate::ffi::fmi2Integer,
                _value: *const $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status = set_real_input_derivatives;
            /// Not provided: returns `fmi2Error`.
            fn fmi2GetRealOutputDerivatives(
                c: $crate::ffi::fmi2Component;
                _vr: *const $crate::ffi::fmi2ValueReference,
                _nvr: usize,
                _order: *const $crate::ffi::fmi2Integer,
                _value: *mut $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status = get_real_output_derivatives;
            fn fmi2DoStep(
                c: $crate::ffi::fmi2Component,
                currentCommunicationPoint: $crate::ffi::fmi2Real,
                communicationStepSize: $crate::ffi::fmi2Real,
                noSetFMUStatePriorToCurrentPoint: $crate::ffi::fmi2Boolean,
            ) -> $crate::ffi::fmi2Status = do_step;
            fn fmi2CancelStep(c: $crate::ffi::fmi2Component) -> $crate::ffi::fmi2Status = cancel_step;
        }

        $crate::__export_value_arrays! {
            $model;
            fmi2GetReal(*mut $crate::ffi::fmi2Real) = get_real;
            fmi2GetInteger(*mut $crate::ffi::fmi2Integer) = get_integer;
            fmi2GetBoolean(*mut $crate::ffi::fmi2Boolean) = get_boolean;
            fmi2GetString(*mut $crate::ffi::fmi2String) = get_string;
            fmi2SetReal(*const $crate::ffi::fmi2Real) = set_real;
            fmi2SetInteger(*const $crate::ffi::fmi2Integer) = set_integer;
            fmi2SetBoolean(*const $crate::ffi::fmi2Boolean) = set_boolean;
            fmi2SetString(*const $crate::ffi::fmi2String) = set_string;
        }
        $crate::__export_statuses! {
            $model;
            fmi2GetStatus($crate::ffi::fmi2Status) = get_status;
            fmi2GetRealStatus($crate::ffi::fmi2Real) = get_real_status;
            fmi2GetIntegerStatus($crate::ffi::fmi2Integer) = get_integer_status;
            fmi2GetBooleanStatus($crate::ffi::fmi2Boolean) = get_boolean_status;
            fmi2GetStringStatus($crate::ffi::fmi2String) = get_string_status;
        }

        // The functions above have the header's signatures: this table does not compile
        // otherwise (evaluated at compile time, nothing of it is in the binary).
        const _: $crate::ffi::Fmi2Functions = $crate::fmi2_functions!(@prefix);
    };
}

/// The [`ffi::Fmi2Functions`] table of the `fmi2*` items [`export_fmu!`] generated in a module:
/// `fmi2_functions!(hev_plant_fmu)` for an FMU crate, `fmi2_functions!(crate)` in a test binary
/// that invokes `export_fmu!` at its root.
#[macro_export]
macro_rules! fmi2_functions {
    ($($module:ident)::+) => {
        $crate::fmi2_functions!(@prefix $($module::)+)
    };
    // The items by bare name (no path) or under a path prefix such as `crate ::`.
    (@prefix $($prefix:tt)*) => {
        $crate::ffi::Fmi2Functions {
            get_types_platform: $($prefix)* fmi2GetTypesPlatform,
            get_version: $($prefix)* fmi2GetVersion,
            set_debug_logging: $($prefix)* fmi2SetDebugLogging,
            instantiate: $($prefix)* fmi2Instantiate,
            free_instance: $($prefix)* fmi2FreeInstance,
            setup_experiment: $($prefix)* fmi2SetupExperiment,
            enter_initialization_mode: $($prefix)* fmi2EnterInitializationMode,
            exit_initialization_mode: $($prefix)* fmi2ExitInitializationMode,
            terminate: $($prefix)* fmi2Terminate,
            reset: $($prefix)* fmi2Reset,
            get_real: $($prefix)* fmi2GetReal,
            get_integer: $($prefix)* fmi2GetInteger,
            get_boolean: $($prefix)* fmi2GetBoolean,
            get_string: $($prefix)* fmi2GetString,
            set_real: $($prefix)* fmi2SetReal,
            set_integer: $($prefix)* fmi2SetInteger,
            set_boolean: $($prefix)* fmi2SetBoolean,
            set_string: $($prefix)* fmi2SetString,
            get_fmu_state: $($prefix)* fmi2GetFMUstate,
            set_fmu_state: $($prefix)* fmi2SetFMUstate,
            free_fmu_state: $($prefix)* fmi2FreeFMUstate,
            serialized_fmu_state_size: $($prefix)* fmi2SerializedFMUstateSize,
            serialize_fmu_state: $($prefix)* fmi2SerializeFMUstate,
            deserialize_fmu_state: $($prefix)* fmi2DeSerializeFMUstate,
            get_directional_derivative: $($prefix)* fmi2GetDirectionalDerivative,
            set_real_input_derivatives: $($prefix)* fmi2SetRealInputDerivatives,
            get_real_output_derivatives: $($prefix)* fmi2GetRealOutputDerivatives,
            do_step: $($prefix)* fmi2DoStep,
            cancel_step: $($prefix)* fmi2CancelStep,
            get_status: $($prefix)* fmi2GetStatus,
            get_real_status: $($prefix)* fmi2GetRealStatus,
            get_integer_status: $($prefix)* fmi2GetIntegerStatus,
            get_boolean_status: $($prefix)* fmi2GetBooleanStatus,
            get_string_status: $($prefix)* fmi2GetStringStatus,
        }
    };
}

/// Helper of [`export_fmu!`]: per entry, the `extern "C"` function of that C name and signature,
/// which hands its arguments unchanged to the shim `exports::$shim` for the model type; the
/// parameters after a `;` are not handed on (functions this FMU does not provide).
#[doc(hidden)]
#[macro_export]
macro_rules! __export_forwarding {
    ($model:ty; $(
        $(#[$doc:meta])*
        fn $c_name:ident(
            $($param:ident: $param_ty:ty),*
            $(; $($unused:ident: $unused_ty:ty),*)? $(,)?
        ) $(-> $ret:ty)? = $shim:ident;
    )*) => {
        $(
            #[doc = concat!("FMI 2.0 `", stringify!($c_name), "`.")]
            $(#[$doc])*
            ///
            /// # Safety
            /// The FMI 2.0 calling conventions.
            #[unsafe(no_mangle)]
            #[allow(non_snake_case)]
            pub unsafe extern "C" fn $c_name(
                $($param: $param_ty,)*
                $($($unused: $unused_ty,)*)?
            ) $(-> $ret)? {
                // SAFETY: the arguments the shim takes are forwarded unchanged; it checks the
                // handle and every pointer it reads or writes.
                unsafe { $crate::exports::$shim::<$model>($($param),*) }
            }
        )*
    };
}

/// Helper of [`export_fmu!`]: `fmi2Get*` / `fmi2Set*`, which differ only in the value array's
/// type.
#[doc(hidden)]
#[macro_export]
macro_rules! __export_value_arrays {
    ($model:ty; $($c_name:ident($value:ty) = $shim:ident;)*) => {
        $crate::__export_forwarding! {
            $model;
            $(
                fn $c_name(
                    c: $crate::ffi::fmi2Component,
                    vr: *const $crate::ffi::fmi2ValueReference,
                    nvr: usize,
                    value: $value,
                ) -> $crate::ffi::fmi2Status = $shim;
            )*
        }
    };
}

/// Helper of [`export_fmu!`]: `fmi2Get*Status`, which differ only in the answer's type.
#[doc(hidden)]
#[macro_export]
macro_rules! __export_statuses {
    ($model:ty; $($c_name:ident($value:ty) = $shim:ident;)*) => {
        $crate::__export_forwarding! {
            $model;
            $(
                fn $c_name(
                    c: $crate::ffi::fmi2Component,
                    s: $crate::ffi::fmi2StatusKind,
                    value: *mut $value,
                ) -> $crate::ffi::fmi2Status = $shim;
            )*
        }
    };
}
