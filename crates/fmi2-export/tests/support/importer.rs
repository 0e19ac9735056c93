//! A minimal FMI 2.0 importer for the tests: function-pointer types written from the standard's
//! `fmi2FunctionTypes.h`, a table of them taken from the functions `export_fmu!` generated in
//! this test binary, a logger callback that records every message, and a small wrapper around
//! an instance. Test code, so `unsafe` appears wherever the C ABI is called.
#![allow(non_camel_case_types, dead_code)]

use fmi2_export::ffi::*;
use std::ffi::{CStr, CString, c_char};
use std::sync::Mutex;

pub type GetTypesPlatformFn = unsafe extern "C" fn() -> *const c_char;
pub type GetVersionFn = unsafe extern "C" fn() -> *const c_char;
pub type SetDebugLoggingFn =
    unsafe extern "C" fn(fmi2Component, fmi2Boolean, usize, *const fmi2String) -> fmi2Status;
pub type InstantiateFn = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;
pub type FreeInstanceFn = unsafe extern "C" fn(fmi2Component);
pub type SetupExperimentFn = unsafe extern "C" fn(
    fmi2Component,
    fmi2Boolean,
    fmi2Real,
    fmi2Real,
    fmi2Boolean,
    fmi2Real,
) -> fmi2Status;
pub type InstanceFn = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
pub type GetRealFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *mut fmi2Real,
) -> fmi2Status;
pub type GetIntegerFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *mut fmi2Integer,
) -> fmi2Status;
pub type GetBooleanFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *mut fmi2Boolean,
) -> fmi2Status;
pub type GetStringFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *mut fmi2String,
) -> fmi2Status;
pub type SetRealFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Real,
) -> fmi2Status;
pub type SetIntegerFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Integer,
) -> fmi2Status;
pub type SetBooleanFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Boolean,
) -> fmi2Status;
pub type SetStringFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2String,
) -> fmi2Status;
pub type GetFMUstateFn = unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status;
pub type SetFMUstateFn = unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status;
pub type SerializedFMUstateSizeFn =
    unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut usize) -> fmi2Status;
pub type SerializeFMUstateFn =
    unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut fmi2Byte, usize) -> fmi2Status;
pub type DeSerializeFMUstateFn =
    unsafe extern "C" fn(fmi2Component, *const fmi2Byte, usize, *mut fmi2FMUstate) -> fmi2Status;
pub type GetDirectionalDerivativeFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2ValueReference,
    usize,
    *const fmi2Real,
    *mut fmi2Real,
) -> fmi2Status;
pub type SetRealInputDerivativesFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Integer,
    *const fmi2Real,
) -> fmi2Status;
pub type GetRealOutputDerivativesFn = unsafe extern "C" fn(
    fmi2Component,
    *const fmi2ValueReference,
    usize,
    *const fmi2Integer,
    *mut fmi2Real,
) -> fmi2Status;
pub type DoStepFn =
    unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;
pub type GetStatusFn =
    unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Status) -> fmi2Status;
pub type GetRealStatusFn =
    unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Real) -> fmi2Status;
pub type GetIntegerStatusFn =
    unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Integer) -> fmi2Status;
pub type GetBooleanStatusFn =
    unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Boolean) -> fmi2Status;
pub type GetStringStatusFn =
    unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2String) -> fmi2Status;

/// The 34 functions, as an importer holds them after looking them up.
#[derive(Clone, Copy)]
pub struct Api {
    pub get_types_platform: GetTypesPlatformFn,
    pub get_version: GetVersionFn,
    pub set_debug_logging: SetDebugLoggingFn,
    pub instantiate: InstantiateFn,
    pub free_instance: FreeInstanceFn,
    pub setup_experiment: SetupExperimentFn,
    pub enter_initialization_mode: InstanceFn,
    pub exit_initialization_mode: InstanceFn,
    pub terminate: InstanceFn,
    pub reset: InstanceFn,
    pub get_real: GetRealFn,
    pub get_integer: GetIntegerFn,
    pub get_boolean: GetBooleanFn,
    pub get_string: GetStringFn,
    pub set_real: SetRealFn,
    pub set_integer: SetIntegerFn,
    pub set_boolean: SetBooleanFn,
    pub set_string: SetStringFn,
    pub get_fmu_state: GetFMUstateFn,
    pub set_fmu_state: SetFMUstateFn,
    pub free_fmu_state: GetFMUstateFn,
    pub serialized_fmu_state_size: SerializedFMUstateSizeFn,
    pub serialize_fmu_state: SerializeFMUstateFn,
    pub deserialize_fmu_state: DeSerializeFMUstateFn,
    pub get_directional_derivative: GetDirectionalDerivativeFn,
    pub set_real_input_derivatives: SetRealInputDerivativesFn,
    pub get_real_output_derivatives: GetRealOutputDerivativesFn,
    pub do_step: DoStepFn,
    pub cancel_step: InstanceFn,
    pub get_status: GetStatusFn,
    pub get_real_status: GetRealStatusFn,
    pub get_integer_status: GetIntegerStatusFn,
    pub get_boolean_status: GetBooleanStatusFn,
    pub get_string_status: GetStringStatusFn,
}

/// Fills an [`Api`] from the `fmi2*` items at the root of the crate that invokes it (those of
/// `export_fmu!`); a signature that differs from the header's type is a compile error.
#[macro_export]
macro_rules! api_from_exports {
    () => {
        $crate::support::importer::Api {
            get_types_platform: $crate::fmi2GetTypesPlatform,
            get_version: $crate::fmi2GetVersion,
            set_debug_logging: $crate::fmi2SetDebugLogging,
            instantiate: $crate::fmi2Instantiate,
            free_instance: $crate::fmi2FreeInstance,
            setup_experiment: $crate::fmi2SetupExperiment,
            enter_initialization_mode: $crate::fmi2EnterInitializationMode,
            exit_initialization_mode: $crate::fmi2ExitInitializationMode,
            terminate: $crate::fmi2Terminate,
            reset: $crate::fmi2Reset,
            get_real: $crate::fmi2GetReal,
            get_integer: $crate::fmi2GetInteger,
            get_boolean: $crate::fmi2GetBoolean,
            get_string: $crate::fmi2GetString,
            set_real: $crate::fmi2SetReal,
            set_integer: $crate::fmi2SetInteger,
            set_boolean: $crate::fmi2SetBoolean,
            set_string: $crate::fmi2SetString,
            get_fmu_state: $crate::fmi2GetFMUstate,
            set_fmu_state: $crate::fmi2SetFMUstate,
            free_fmu_state: $crate::fmi2FreeFMUstate,
            serialized_fmu_state_size: $crate::fmi2SerializedFMUstateSize,
            serialize_fmu_state: $crate::fmi2SerializeFMUstate,
            deserialize_fmu_state: $crate::fmi2DeSerializeFMUstate,
            get_directional_derivative: $crate::fmi2GetDirectionalDerivative,
            set_real_input_derivatives: $crate::fmi2SetRealInputDerivatives,
            get_real_output_derivatives: $crate::fmi2GetRealOutputDerivatives,
            do_step: $crate::fmi2DoStep,
            cancel_step: $crate::fmi2CancelStep,
            get_status: $crate::fmi2GetStatus,
            get_real_status: $crate::fmi2GetRealStatus,
            get_integer_status: $crate::fmi2GetIntegerStatus,
            get_boolean_status: $crate::fmi2GetBooleanStatus,
            get_string_status: $crate::fmi2GetStringStatus,
        }
    };
}

/// One logged message.
#[derive(Debug, Clone)]
pub struct Record {
    pub instance: String,
    pub status: fmi2Status,
    pub category: String,
    pub format: String,
    pub message: String,
}

/// Where the recording logger puts messages (passed as `componentEnvironment`).
#[derive(Default)]
pub struct LogSink {
    pub records: Mutex<Vec<Record>>,
}

impl LogSink {
    pub fn take(&self) -> Vec<Record> {
        std::mem::take(&mut *self.records.lock().unwrap())
    }
}

unsafe fn text(p: *const c_char) -> String {
    if p.is_null() {
        "<NULL>".to_owned()
    } else {
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// The recording logger, declared with the one variadic argument the glue always passes. (Rust
/// cannot define C-variadic functions on stable; on the x86-64 System V ABI a callee with fixed
/// pointer parameters reads the same registers a variadic call fills.)
unsafe extern "C" fn record_message(
    environment: fmi2ComponentEnvironment,
    instance_name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    argument: *const c_char,
) {
    let sink = unsafe { &*(environment as *const LogSink) };
    let record = unsafe {
        Record {
            instance: text(instance_name),
            status,
            category: text(category),
            format: text(format),
            message: text(argument),
        }
    };
    sink.records.lock().unwrap().push(record);
}

type FixedLogger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    *const c_char,
);

pub fn recording_logger() -> fmi2CallbackLogger {
    // SAFETY (test): same size; calling convention compatible on x86-64 System V, see above.
    unsafe { std::mem::transmute::<FixedLogger, fmi2CallbackLogger>(record_message as FixedLogger) }
}

/// An instance with its recording logger. Frees the instance on drop.
pub struct Fmu {
    pub api: Api,
    pub c: fmi2Component,
    pub log: Box<LogSink>,
    pub callbacks: Box<fmi2CallbackFunctions>,
}

// The instance is used by one thread at a time (the tests move it, never share it).
unsafe impl Send for Fmu {}

pub struct InstantiateOptions<'a> {
    pub name: Option<&'a str>,
    pub fmu_type: fmi2Type,
    pub guid: Option<&'a str>,
    pub resource_location: Option<&'a str>,
    pub with_logger: bool,
    pub logging_on: bool,
}

impl<'a> InstantiateOptions<'a> {
    pub fn new(guid: &'a str) -> Self {
        InstantiateOptions {
            name: Some("test"),
            fmu_type: fmi2Type::fmi2CoSimulation,
            guid: Some(guid),
            resource_location: Some("file:///tmp"),
            with_logger: true,
            logging_on: false,
        }
    }
}

/// Instantiates; returns the instance (or `None`) and the log either way.
pub fn instantiate_with(api: Api, options: &InstantiateOptions<'_>) -> (Option<Fmu>, Vec<Record>) {
    let log = Box::new(LogSink::default());
    let callbacks = Box::new(fmi2CallbackFunctions {
        logger: options.with_logger.then(recording_logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: (&*log as *const LogSink).cast_mut().cast(),
    });
    let name = options.name.map(|s| CString::new(s).unwrap());
    let guid = options.guid.map(|s| CString::new(s).unwrap());
    let resources = options.resource_location.map(|s| CString::new(s).unwrap());
    let ptr_of = |s: &Option<CString>| s.as_ref().map_or(std::ptr::null(), |s| s.as_ptr());
    let c = unsafe {
        (api.instantiate)(
            ptr_of(&name),
            options.fmu_type,
            ptr_of(&guid),
            ptr_of(&resources),
            &*callbacks,
            fmi2False,
            if options.logging_on {
                fmi2True
            } else {
                fmi2False
            },
        )
    };
    let records = log.take();
    if c.is_null() {
        (None, records)
    } else {
        (
            Some(Fmu {
                api,
                c,
                log,
                callbacks,
            }),
            records,
        )
    }
}

impl Fmu {
    pub fn messages(&self) -> Vec<Record> {
        self.log.take()
    }

    /// The messages since the last call, as "status category message" lines.
    pub fn lines(&self) -> Vec<String> {
        self.messages()
            .iter()
            .map(|r| format!("{:?} {} {}", r.status, r.category, r.message))
            .collect()
    }

    pub fn setup(&self, start: f64, stop: Option<f64>) -> fmi2Status {
        unsafe {
            (self.api.setup_experiment)(
                self.c,
                fmi2False,
                0.0,
                start,
                if stop.is_some() { fmi2True } else { fmi2False },
                stop.unwrap_or(0.0),
            )
        }
    }

    pub fn enter(&self) -> fmi2Status {
        unsafe { (self.api.enter_initialization_mode)(self.c) }
    }

    pub fn exit(&self) -> fmi2Status {
        unsafe { (self.api.exit_initialization_mode)(self.c) }
    }

    /// setup(0, None) + enter + exit, all OK.
    pub fn initialize(&self) {
        assert_eq!(self.setup(0.0, None), fmi2Status::fmi2OK);
        assert_eq!(self.enter(), fmi2Status::fmi2OK);
        assert_eq!(self.exit(), fmi2Status::fmi2OK);
    }

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { (self.api.do_step)(self.c, t, h, fmi2True) }
    }

    pub fn terminate(&self) -> fmi2Status {
        unsafe { (self.api.terminate)(self.c) }
    }

    pub fn reset(&self) -> fmi2Status {
        unsafe { (self.api.reset)(self.c) }
    }

    pub fn set_real(&self, vr: u32, value: f64) -> fmi2Status {
        unsafe { (self.api.set_real)(self.c, &vr, 1, &value) }
    }

    pub fn get_real(&self, vr: u32) -> (fmi2Status, f64) {
        let mut value = f64::NAN;
        let status = unsafe { (self.api.get_real)(self.c, &vr, 1, &mut value) };
        (status, value)
    }

    pub fn real(&self, vr: u32) -> f64 {
        let (status, value) = self.get_real(vr);
        assert_eq!(
            status,
            fmi2Status::fmi2OK,
            "fmi2GetReal({vr}): {:?}",
            self.lines()
        );
        value
    }

    pub fn set_integer(&self, vr: u32, value: i32) -> fmi2Status {
        unsafe { (self.api.set_integer)(self.c, &vr, 1, &value) }
    }

    pub fn get_integer(&self, vr: u32) -> (fmi2Status, i32) {
        let mut value = i32::MIN;
        let status = unsafe { (self.api.get_integer)(self.c, &vr, 1, &mut value) };
        (status, value)
    }

    pub fn set_boolean(&self, vr: u32, value: bool) -> fmi2Status {
        let v: fmi2Boolean = if value { fmi2True } else { fmi2False };
        unsafe { (self.api.set_boolean)(self.c, &vr, 1, &v) }
    }

    pub fn get_boolean(&self, vr: u32) -> (fmi2Status, bool) {
        let mut value: fmi2Boolean = -1;
        let status = unsafe { (self.api.get_boolean)(self.c, &vr, 1, &mut value) };
        (status, value != fmi2False)
    }

    pub fn set_string(&self, vr: u32, value: &str) -> fmi2Status {
        let c = CString::new(value).unwrap();
        let p = c.as_ptr();
        unsafe { (self.api.set_string)(self.c, &vr, 1, &p) }
    }

    pub fn get_string(&self, vr: u32) -> (fmi2Status, String) {
        let mut value: fmi2String = std::ptr::null();
        let status = unsafe { (self.api.get_string)(self.c, &vr, 1, &mut value) };
        (status, unsafe { text(value) })
    }

    pub fn set_debug_logging(&self, on: bool, categories: &[&str]) -> fmi2Status {
        let owned: Vec<CString> = categories
            .iter()
            .map(|c| CString::new(*c).unwrap())
            .collect();
        let pointers: Vec<fmi2String> = owned.iter().map(|c| c.as_ptr()).collect();
        unsafe {
            (self.api.set_debug_logging)(
                self.c,
                if on { fmi2True } else { fmi2False },
                pointers.len(),
                pointers.as_ptr(),
            )
        }
    }

    pub fn get_state(&self) -> fmi2FMUstate {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(
            unsafe { (self.api.get_fmu_state)(self.c, &mut state) },
            fmi2Status::fmi2OK
        );
        state
    }

    pub fn set_state(&self, state: fmi2FMUstate) -> fmi2Status {
        unsafe { (self.api.set_fmu_state)(self.c, state) }
    }

    pub fn free_state(&self, state: &mut fmi2FMUstate) -> fmi2Status {
        unsafe { (self.api.free_fmu_state)(self.c, state) }
    }

    pub fn serialize(&self, state: fmi2FMUstate) -> Vec<u8> {
        let mut size = 0usize;
        assert_eq!(
            unsafe { (self.api.serialized_fmu_state_size)(self.c, state, &mut size) },
            fmi2Status::fmi2OK
        );
        let mut bytes = vec![0u8; size];
        assert_eq!(
            unsafe {
                (self.api.serialize_fmu_state)(self.c, state, bytes.as_mut_ptr().cast(), size)
            },
            fmi2Status::fmi2OK
        );
        bytes
    }

    pub fn deserialize(&self, bytes: &[u8]) -> (fmi2Status, fmi2FMUstate) {
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        let status = unsafe {
            (self.api.deserialize_fmu_state)(self.c, bytes.as_ptr().cast(), bytes.len(), &mut state)
        };
        (status, state)
    }

    pub fn real_status(&self, kind: fmi2StatusKind) -> (fmi2Status, f64) {
        let mut value = f64::NAN;
        let status = unsafe { (self.api.get_real_status)(self.c, kind, &mut value) };
        (status, value)
    }

    pub fn boolean_status(&self, kind: fmi2StatusKind) -> (fmi2Status, bool) {
        let mut value: fmi2Boolean = -1;
        let status = unsafe { (self.api.get_boolean_status)(self.c, kind, &mut value) };
        (status, value == fmi2True)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { (self.api.free_instance)(self.c) };
    }
}
