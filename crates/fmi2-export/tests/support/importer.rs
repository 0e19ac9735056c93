//! A minimal FMI 2.0 importer for the tests: the glue's own table of the C functions
//! ([`Fmi2Functions`], filled by `fmi2_functions!` from the functions `export_fmu!` generated in
//! this test binary), a logger callback that records every message, and a small wrapper around
//! an instance. Test code, so `unsafe` appears wherever the C ABI is called.
#![allow(dead_code)]

use fmi2_export::ffi::*;
use std::ffi::{CStr, CString, c_char};
use std::sync::Mutex;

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

/// The recording logger, with the one argument the glue always passes (see
/// [`one_argument_logger`]).
unsafe extern "C" fn record_message(
    environment: fmi2ComponentEnvironment,
    instance_name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    argument: fmi2String,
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

pub fn recording_logger() -> fmi2CallbackLogger {
    one_argument_logger(record_message)
}

/// An instance with its recording logger. Frees the instance on drop.
pub struct Fmu {
    pub api: Fmi2Functions,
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
pub fn instantiate_with(
    api: Fmi2Functions,
    options: &InstantiateOptions<'_>,
) -> (Option<Fmu>, Vec<Record>) {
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

/// `set_*` and `get_*` of one element of a numeric type; `get_*` starts from `$unset`, a value
/// the FMU would not report, so that an unwritten output shows.
macro_rules! numeric_access {
    ($set:ident, $get:ident, $t:ty, $unset:expr) => {
        pub fn $set(&self, vr: u32, value: $t) -> fmi2Status {
            unsafe { (self.api.$set)(self.c, &vr, 1, &value) }
        }

        pub fn $get(&self, vr: u32) -> (fmi2Status, $t) {
            let mut value: $t = $unset;
            let status = unsafe { (self.api.$get)(self.c, &vr, 1, &mut value) };
            (status, value)
        }
    };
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

    numeric_access!(set_real, get_real, f64, f64::NAN);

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

    numeric_access!(set_integer, get_integer, i32, i32::MIN);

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
