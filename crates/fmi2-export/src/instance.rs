//! One FMU instance and the safe implementation of every FMI function on it. The raw-pointer
//! handling lives in [`crate::exports`]; everything here works on Rust types and slices.

use crate::error::{FmuError, StepOutcome, check_integer_value, check_real_value};
use crate::ffi::{
    fmi2Boolean, fmi2CallbackFunctions, fmi2False, fmi2Status, fmi2StatusKind, fmi2String,
    fmi2True, fmi2Type,
};
use crate::fmu::FmuModel;
use crate::fmu_state::{GlueState, Snapshot, deserialize_snapshot, serialize_snapshot};
use crate::index::{IndexEntry, VariableIndex};
use crate::logging::{
    Context, InstantiateContext, LogSettings, Logger, category_for_status, log_category,
};
use crate::model::{BaseType, Causality, ModelInfo, Variable};
use crate::permissions::check_set_allowed;
use crate::state_machine::{FmiFunction, Phase};
use crate::uri::resource_path_from_uri;
use std::any::Any;
use std::ffi::{CStr, CString};
use std::hash::{Hash, Hasher};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

/// Marks a live instance (ASCII "FMI2INST"); cleared when the instance is freed.
pub(crate) const INSTANCE_MAGIC: u64 = u64::from_le_bytes(*b"FMI2INST");
/// Marks a live FMU-state box (ASCII "FMI2STAT").
pub(crate) const STATE_BOX_MAGIC: u64 = u64::from_le_bytes(*b"FMI2STAT");

/// Relative tolerance of the communication-point and stop-time checks.
pub const TIME_RELATIVE_TOLERANCE: f64 = 1e-9;
/// Absolute tolerance of the communication-point and stop-time checks.
pub const TIME_ABSOLUTE_TOLERANCE: f64 = 1e-12;

/// Whether two times are equal within the tolerances above.
pub fn times_match(a: f64, b: f64) -> bool {
    (a - b).abs() <= TIME_ABSOLUTE_TOLERANCE + TIME_RELATIVE_TOLERANCE * a.abs().max(b.abs())
}

/// A number that tells the instances and FMU-state boxes of one model type from those of another
/// (two FMUs loaded into one process): a hash of the type's `TypeId`, cheap enough to check on
/// every call. (Serialized states carry the GUID instead, which survives processes.)
pub(crate) fn model_tag<M: 'static>() -> u64 {
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    std::any::TypeId::of::<M>().hash(&mut hasher);
    hasher.finish()
}

/// A saved FMU state as handed to the importer (`fmi2FMUstate`). `repr(C)` with the two tags
/// first, so that they can be checked before the pointer is trusted as this type.
#[repr(C)]
pub(crate) struct StateBox<M> {
    pub(crate) magic: u64,
    pub(crate) model_tag: u64,
    pub(crate) snapshot: Snapshot<M>,
    /// The serialized bytes, cached between `fmi2SerializedFMUstateSize` and
    /// `fmi2SerializeFMUstate` (a box never changes once written).
    pub(crate) serialized: Option<Vec<u8>>,
}

/// The arguments of `fmi2Instantiate`, with the C strings already borrowed.
pub(crate) struct InstantiateArgs<'a> {
    pub(crate) instance_name: Option<&'a CStr>,
    pub(crate) fmu_type: fmi2Type,
    pub(crate) guid: Option<&'a CStr>,
    pub(crate) resource_location: Option<&'a CStr>,
    pub(crate) callbacks: fmi2CallbackFunctions,
    pub(crate) visible: fmi2Boolean,
    pub(crate) logging_on: fmi2Boolean,
}

/// One instance. `repr(C)` with the two tags first (see [`StateBox`]).
#[repr(C)]
pub(crate) struct Instance<M: FmuModel> {
    pub(crate) magic: u64,
    pub(crate) model_tag: u64,
    guid: String,
    logger: Logger,
    settings_at_instantiate: LogSettings,
    info: &'static ModelInfo,
    index: VariableIndex,
    current: Snapshot<M>,
    reset_point: Snapshot<M>,
    /// Strings returned by the last `fmi2GetString`, kept alive until the next call.
    string_values: Vec<CString>,
}

/// A rejected call: the status to return (the message has been logged).
pub(crate) type Rejected = fmi2Status;

fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic with a non-string payload".to_owned()
    }
}

impl<M: FmuModel> Instance<M> {
    /// `fmi2Instantiate`: `None` when any check fails (after logging why).
    pub(crate) fn create(args: InstantiateArgs<'_>) -> Option<Box<Self>> {
        let info = M::model_info();
        let name = args
            .instance_name
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let settings = LogSettings::new(&info.all_log_categories(), args.logging_on != fmi2False);
        let logger = Logger::new(
            args.callbacks.logger,
            args.callbacks.componentEnvironment,
            &name,
            settings.clone(),
        );
        let fail = |message: String| {
            logger.log(
                fmi2Status::fmi2Error,
                log_category::STATUS_ERROR,
                &format!("fmi2Instantiate: {message}"),
            );
            None
        };
        if name.is_empty() {
            return fail("instanceName must be a non-empty string".to_owned());
        }
        if args.fmu_type != fmi2Type::fmi2CoSimulation {
            return fail(format!(
                "fmuType {} requested, but {} supports Co-Simulation (fmi2CoSimulation = 1) only",
                args.fmu_type.0, info.model_identifier
            ));
        }
        let guid = info.guid();
        match args.guid.map(CStr::to_bytes) {
            None => return fail("fmuGUID is NULL".to_owned()),
            Some(given) if given != guid.as_bytes() => {
                return fail(format!(
                    "GUID mismatch: the importer expects {} but this binary implements {guid} \
                     (modelDescription.xml and binary are out of sync)",
                    String::from_utf8_lossy(given)
                ));
            }
            Some(_) => {}
        }
        let resource_dir: Option<PathBuf> = match args.resource_location {
            None if info.requires_resources => {
                return fail(
                    "fmuResourceLocation is NULL, but this model reads its resources".to_owned(),
                );
            }
            None => None,
            Some(location) => {
                let Ok(text) = location.to_str() else {
                    return fail("fmuResourceLocation is not valid UTF-8".to_owned());
                };
                match resource_path_from_uri(text) {
                    Err(e) => return fail(e.to_string()),
                    Ok(path) if info.requires_resources && !path.is_dir() => {
                        return fail(format!(
                            "resource directory {} does not exist",
                            path.display()
                        ));
                    }
                    Ok(path) => Some(path),
                }
            }
        };
        let model = {
            let ctx = InstantiateContext::new(
                &logger,
                resource_dir.as_deref(),
                args.visible != fmi2False,
            );
            match catch_unwind(AssertUnwindSafe(|| M::instantiate(&ctx))) {
                Ok(Ok(model)) => model,
                Ok(Err(e)) => {
                    let status = e.status().max(fmi2Status::fmi2Error);
                    logger.log(
                        status,
                        category_for_status(status),
                        &format!("fmi2Instantiate: {}", e.message()),
                    );
                    return None;
                }
                Err(payload) => {
                    logger.log(
                        fmi2Status::fmi2Fatal,
                        log_category::STATUS_FATAL,
                        &format!(
                            "fmi2Instantiate: the model panicked: {}",
                            panic_message(payload.as_ref())
                        ),
                    );
                    return None;
                }
            }
        };
        let index = VariableIndex::new(info);
        let snapshot = Snapshot {
            glue: GlueState::instantiated(),
            model,
        };
        logger.log(
            fmi2Status::fmi2OK,
            log_category::EVENTS,
            &format!(
                "fmi2Instantiate: {} instantiated (resources: {})",
                info.model_identifier,
                resource_dir
                    .as_ref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_else(|| "none".into())
            ),
        );
        Some(Box::new(Instance {
            magic: INSTANCE_MAGIC,
            model_tag: model_tag::<M>(),
            guid,
            logger,
            settings_at_instantiate: settings,
            info,
            index,
            reset_point: snapshot.clone(),
            current: snapshot,
            string_values: Vec::new(),
        }))
    }

    /// The current state-machine phase.
    pub(crate) fn phase(&self) -> Phase {
        self.current.glue.phase
    }

    /// Runs one FMI function: the allowed-state check, then `body` under `catch_unwind`. A panic
    /// becomes `fmi2Fatal` and puts the instance into the Fatal state.
    pub(crate) fn run(
        &mut self,
        function: FmiFunction,
        body: impl FnOnce(&mut Self) -> fmi2Status,
    ) -> fmi2Status {
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            if !function.is_allowed_in(self.phase()) {
                return self.illegal_sequence(function);
            }
            body(&mut *self)
        }));
        match outcome {
            Ok(status) => status,
            Err(payload) => {
                self.current.glue.phase = Phase::Fatal;
                self.logger.log(
                    fmi2Status::fmi2Fatal,
                    log_category::STATUS_FATAL,
                    &format!(
                        "{}: the model panicked: {}; the instance is now in state fatal",
                        function.name(),
                        panic_message(payload.as_ref())
                    ),
                );
                fmi2Status::fmi2Fatal
            }
        }
    }

    fn illegal_sequence(&self, function: FmiFunction) -> fmi2Status {
        let allowed: Vec<&str> = Phase::ALL
            .iter()
            .filter(|p| function.is_allowed_in(**p))
            .map(|p| p.name())
            .collect();
        self.error(
            function,
            &format!(
                "illegal call sequence: not allowed in state {} (allowed in: {})",
                self.phase(),
                allowed.join(", ")
            ),
        )
    }

    /// Logs `message` with `fmi2Error` and returns `fmi2Error`, leaving the phase unchanged: the
    /// call was rejected before it had any effect.
    pub(crate) fn error(&self, function: FmiFunction, message: &str) -> fmi2Status {
        self.logger.log(
            fmi2Status::fmi2Error,
            log_category::STATUS_ERROR,
            &format!("{}: {message}", function.name()),
        );
        fmi2Status::fmi2Error
    }

    /// Logs a model error and applies its effect on the phase (`lifecycle`: Error enters the
    /// Error state; Fatal always enters the Fatal state).
    fn model_error(
        &mut self,
        function: FmiFunction,
        error: &FmuError,
        lifecycle: bool,
    ) -> fmi2Status {
        let status = self.log_model_error(function, error);
        match status {
            fmi2Status::fmi2Fatal => self.current.glue.phase = Phase::Fatal,
            fmi2Status::fmi2Error if lifecycle => self.current.glue.phase = Phase::Error,
            _ => {}
        }
        status
    }

    /// Logs a model error; returns its status.
    fn log_model_error(&self, function: FmiFunction, error: &FmuError) -> fmi2Status {
        let status = error.status();
        self.logger.log(
            status,
            category_for_status(status),
            &format!("{}: {}", function.name(), error.message()),
        );
        status
    }

    fn trace(&self, message: impl FnOnce() -> String) {
        if self.logger.wants_calls() {
            self.logger
                .log(fmi2Status::fmi2OK, log_category::CALLS, &message());
        }
    }

    fn event(&self, message: &str) {
        self.logger
            .log(fmi2Status::fmi2OK, log_category::EVENTS, message);
    }

    /// Runs a lifecycle callback of the model with a fresh context; returns the status.
    fn lifecycle(
        &mut self,
        function: FmiFunction,
        call: impl FnOnce(&mut M, &Context<'_>) -> Result<(), FmuError>,
    ) -> Result<fmi2Status, fmi2Status> {
        let ctx = Context::new(&self.logger);
        let result = call(&mut self.current.model, &ctx);
        let raised = ctx.raised_status();
        match result {
            Ok(()) => Ok(raised),
            Err(e @ FmuError::Warning(_)) => Ok(self.model_error(function, &e, true).max(raised)),
            Err(e) => Err(self.model_error(function, &e, true)),
        }
    }

    // ---- logging, setup, lifecycle ---------------------------------------------------------

    /// The texts of the C string array argument `what`, or the error naming its first element
    /// that is NULL or not UTF-8.
    fn texts<'s>(
        &self,
        function: FmiFunction,
        what: &str,
        strings: &[Option<&'s CStr>],
    ) -> Result<Vec<&'s str>, fmi2Status> {
        let mut texts = Vec::with_capacity(strings.len());
        for (i, s) in strings.iter().enumerate() {
            match s.map(CStr::to_str) {
                None => return Err(self.error(function, &format!("{what}[{i}] is NULL"))),
                Some(Err(_)) => {
                    return Err(self.error(function, &format!("{what}[{i}] is not valid UTF-8")));
                }
                Some(Ok(text)) => texts.push(text),
            }
        }
        Ok(texts)
    }

    pub(crate) fn set_debug_logging(
        &mut self,
        logging_on: bool,
        categories: &[Option<&CStr>],
    ) -> fmi2Status {
        let function = FmiFunction::SetDebugLogging;
        let names: Vec<String> = match self.texts(function, "categories", categories) {
            Ok(texts) => texts.into_iter().map(str::to_owned).collect(),
            Err(rejected) => return rejected,
        };
        match self.logger.settings.set_debug_logging(logging_on, &names) {
            Ok(()) => {
                self.trace(|| {
                    format!("fmi2SetDebugLogging(loggingOn={logging_on}, categories={names:?})")
                });
                fmi2Status::fmi2OK
            }
            Err(message) => self.error(function, &message),
        }
    }

    pub(crate) fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> fmi2Status {
        let function = FmiFunction::SetupExperiment;
        self.trace(|| format!("fmi2SetupExperiment(tolerance={tolerance:?}, startTime={start_time}, stopTime={stop_time:?})"));
        if !start_time.is_finite() {
            return self.error(
                function,
                &format!("startTime must be finite, got {start_time}"),
            );
        }
        if let Some(stop) = stop_time
            && !(stop.is_finite() && stop >= start_time)
        {
            return self.error(
                function,
                &format!("stopTime {stop} must be finite and not before startTime {start_time}"),
            );
        }
        if let Some(tol) = tolerance
            && !(tol.is_finite() && tol > 0.0)
        {
            return self.error(
                function,
                &format!("tolerance must be positive and finite, got {tol}"),
            );
        }
        let status = match self.lifecycle(function, |m, ctx| {
            m.setup_experiment(ctx, start_time, stop_time, tolerance)
        }) {
            Ok(status) => status,
            Err(status) => return status,
        };
        let glue = &mut self.current.glue;
        glue.start_time = start_time;
        glue.time = start_time;
        glue.last_successful_time = start_time;
        glue.stop_time = stop_time;
        glue.tolerance = tolerance;
        status
    }

    /// A lifecycle function without arguments: its trace line, the model's callback, and on
    /// success `enter`, which moves the glue's state into the new phase and says how (an event).
    fn transition(
        &mut self,
        function: FmiFunction,
        call: impl FnOnce(&mut M, &Context<'_>) -> Result<(), FmuError>,
        enter: impl FnOnce(&mut GlueState) -> String,
    ) -> fmi2Status {
        self.trace(|| format!("{}()", function.name()));
        match self.lifecycle(function, call) {
            Ok(status) => {
                let event = enter(&mut self.current.glue);
                self.event(&event);
                status
            }
            Err(status) => status,
        }
    }

    pub(crate) fn enter_initialization_mode(&mut self) -> fmi2Status {
        let function = FmiFunction::EnterInitializationMode;
        self.transition(function, M::enter_initialization_mode, |glue| {
            glue.phase = Phase::InitializationMode;
            "entered initialization mode".to_owned()
        })
    }

    pub(crate) fn exit_initialization_mode(&mut self) -> fmi2Status {
        let function = FmiFunction::ExitInitializationMode;
        self.transition(function, M::exit_initialization_mode, |glue| {
            glue.phase = Phase::StepComplete;
            glue.last_successful_time = glue.time;
            format!("initialized at t = {}", glue.time)
        })
    }

    pub(crate) fn terminate(&mut self) -> fmi2Status {
        self.transition(FmiFunction::Terminate, M::terminate, |glue| {
            glue.phase = Phase::Terminated;
            format!("terminated at t = {}", glue.time)
        })
    }

    pub(crate) fn reset(&mut self) -> fmi2Status {
        self.trace(|| "fmi2Reset()".to_owned());
        self.current = self.reset_point.clone();
        self.logger.settings = self.settings_at_instantiate.clone();
        self.string_values.clear();
        self.event("reset to the instantiated state");
        fmi2Status::fmi2OK
    }

    // ---- get / set ----------------------------------------------------------------------------

    /// The variable of `base_type` with this value reference, or the logged rejection.
    #[inline]
    fn lookup(
        &self,
        function: FmiFunction,
        base_type: BaseType,
        vr: u32,
    ) -> Result<IndexEntry, Rejected> {
        match self.index.entry(base_type, vr) {
            Some(entry) => Ok(entry),
            None => Err(self.unknown_reference(function, base_type, vr)),
        }
    }

    #[cold]
    #[inline(never)]
    fn unknown_reference(&self, function: FmiFunction, base_type: BaseType, vr: u32) -> Rejected {
        let others: Vec<String> = [
            BaseType::Real,
            BaseType::Integer,
            BaseType::Boolean,
            BaseType::String,
        ]
        .into_iter()
        .filter_map(|t| {
            self.index
                .get(t, vr)
                .map(|v| format!("{t} variable '{}'", v.name))
        })
        .collect();
        let hint = if others.is_empty() {
            String::new()
        } else {
            format!(
                " (value reference {vr} is the {}: wrong type)",
                others.join(", ")
            )
        };
        self.error(
            function,
            &format!("unknown {base_type} value reference {vr}{hint}"),
        )
    }

    /// Reads values: `read` answers the model's variables, the glue answers the independent
    /// variable itself. A model error is logged as by [`Self::model_error`]; the caller applies
    /// the Fatal state of an `fmi2Fatal` (`read` may borrow the model, so this cannot).
    fn read_values<T>(
        &self,
        function: FmiFunction,
        base_type: BaseType,
        vrs: &[u32],
        out: &mut [T],
        time_value: impl Fn(f64) -> Option<T>,
        mut read: impl FnMut(u32) -> Result<T, FmuError>,
    ) -> fmi2Status {
        let mut status = fmi2Status::fmi2OK;
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            let variable = match self.lookup(function, base_type, *vr) {
                Ok(entry) => entry.variable,
                Err(rejected) => return rejected,
            };
            let value = if variable.causality == Causality::Independent {
                time_value(self.current.glue.time)
                    .ok_or_else(|| FmuError::error("independent variable of wrong type"))
            } else {
                read(*vr)
            };
            match value {
                Ok(v) => *slot = v,
                Err(e) => {
                    let s = self.log_model_error(function, &e);
                    if s > fmi2Status::fmi2Warning {
                        return s;
                    }
                    status = status.max(s);
                }
            }
        }
        status
    }

    /// [`Self::read_values`] with the model's per-element reader, then the Fatal state.
    fn get_values<T>(
        &mut self,
        function: FmiFunction,
        base_type: BaseType,
        vrs: &[u32],
        out: &mut [T],
        time_value: impl Fn(f64) -> Option<T>,
        read: impl Fn(&M, u32) -> Result<T, FmuError>,
    ) -> fmi2Status {
        self.trace(|| format!("{}(vr={vrs:?})", function.name()));
        let model = &self.current.model;
        let status = self.read_values(function, base_type, vrs, out, time_value, |vr| {
            read(model, vr)
        });
        self.enter_fatal_on(status)
    }

    /// A getter's model error with `fmi2Fatal` puts the instance into the Fatal state.
    fn enter_fatal_on(&mut self, status: fmi2Status) -> fmi2Status {
        if status == fmi2Status::fmi2Fatal {
            self.current.glue.phase = Phase::Fatal;
        }
        status
    }

    pub(crate) fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> fmi2Status {
        let function = FmiFunction::GetReal;
        self.trace(|| format!("{}(vr={vrs:?})", function.name()));
        // One reader for the whole call: the model prepares what the values share once.
        let status = self.current.model.with_real_reader(|read| {
            self.read_values(function, BaseType::Real, vrs, out, Some, read)
        });
        self.enter_fatal_on(status)
    }

    pub(crate) fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> fmi2Status {
        self.get_values(
            FmiFunction::GetInteger,
            BaseType::Integer,
            vrs,
            out,
            |_| None,
            |m, vr| m.get_integer(vr),
        )
    }

    pub(crate) fn get_boolean(&mut self, vrs: &[u32], out: &mut [fmi2Boolean]) -> fmi2Status {
        self.get_values(
            FmiFunction::GetBoolean,
            BaseType::Boolean,
            vrs,
            out,
            |_| None,
            |m, vr| {
                m.get_boolean(vr)
                    .map(|b| if b { fmi2True } else { fmi2False })
            },
        )
    }

    /// `fmi2GetString`: the returned pointers stay valid until the next call on this instance
    /// that could change strings (the next `fmi2GetString`, a reset, a state restore, or free).
    pub(crate) fn get_string(&mut self, vrs: &[u32], out: &mut [fmi2String]) -> fmi2Status {
        let function = FmiFunction::GetString;
        let mut texts = vec![String::new(); vrs.len()];
        let status = self.get_values(
            function,
            BaseType::String,
            vrs,
            &mut texts,
            |_| None,
            |m, vr| m.get_string(vr),
        );
        if status > fmi2Status::fmi2Warning {
            return status;
        }
        let mut values = Vec::with_capacity(texts.len());
        for (text, vr) in texts.into_iter().zip(vrs) {
            match CString::new(text) {
                Ok(c) => values.push(c),
                Err(_) => {
                    return self.error(
                        function,
                        &format!("the String value of value reference {vr} contains NUL"),
                    );
                }
            }
        }
        // Replacing the cache frees the previous call's strings, which the standard allows.
        self.string_values = values;
        for (slot, value) in out.iter_mut().zip(&self.string_values) {
            *slot = value.as_ptr();
        }
        status
    }

    /// Checks every value reference and set permission first, so that a rejected call changes
    /// nothing; then hands the values to the model in order.
    fn set_values<T: Copy + std::fmt::Debug>(
        &mut self,
        function: FmiFunction,
        base_type: BaseType,
        vrs: &[u32],
        values: &[T],
        check: impl Fn(&Variable, T) -> Result<T, FmuError>,
        write: impl Fn(&mut M, u32, T) -> Result<(), FmuError>,
    ) -> fmi2Status {
        self.trace(|| format!("{}(vr={vrs:?}, value={values:?})", function.name()));
        let phase = self.phase();
        let phase_bit = phase.bit();
        for vr in vrs {
            let entry = match self.lookup(function, base_type, *vr) {
                Ok(entry) => entry,
                Err(rejected) => return rejected,
            };
            // The mask is `check_set_allowed`'s verdict per phase; it builds the message.
            if entry.settable & phase_bit == 0
                && let Err(message) = check_set_allowed(entry.variable, phase)
            {
                return self.error(function, &message);
            }
        }
        let mut status = fmi2Status::fmi2OK;
        for (vr, value) in vrs.iter().zip(values) {
            // every reference was found above
            let checked = match self.index.entry(base_type, *vr) {
                Some(entry) => check(entry.variable, *value),
                None => Ok(*value),
            };
            if let Err(e) = checked.and_then(|v| write(&mut self.current.model, *vr, v)) {
                let s = self.model_error(function, &e, false);
                if s > fmi2Status::fmi2Warning {
                    return s;
                }
                status = status.max(s);
            }
        }
        status
    }

    pub(crate) fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        self.set_values(
            FmiFunction::SetReal,
            BaseType::Real,
            vrs,
            values,
            check_real_value,
            |m, vr, v| m.set_real(vr, v),
        )
    }

    pub(crate) fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        self.set_values(
            FmiFunction::SetInteger,
            BaseType::Integer,
            vrs,
            values,
            check_integer_value,
            |m, vr, v| m.set_integer(vr, v),
        )
    }

    pub(crate) fn set_boolean(&mut self, vrs: &[u32], values: &[fmi2Boolean]) -> fmi2Status {
        self.set_values(
            FmiFunction::SetBoolean,
            BaseType::Boolean,
            vrs,
            values,
            |_, v| Ok(v),
            |m, vr, v| m.set_boolean(vr, v != fmi2False),
        )
    }

    /// `fmi2SetString`, with the strings as read from the importer's array (`None`: a NULL
    /// element).
    pub(crate) fn set_string(&mut self, vrs: &[u32], values: Vec<Option<&CStr>>) -> fmi2Status {
        let function = FmiFunction::SetString;
        let texts = match self.texts(function, "value", &values) {
            Ok(texts) => texts,
            Err(rejected) => return rejected,
        };
        let indices: Vec<usize> = (0..texts.len()).collect();
        self.set_values(
            function,
            BaseType::String,
            vrs,
            &indices,
            |_, i| Ok(i),
            |m, vr, i| m.set_string(vr, texts[i]),
        )
    }

    // ---- stepping ------------------------------------------------------------------------------

    pub(crate) fn do_step(&mut self, current_point: f64, step_size: f64) -> fmi2Status {
        let function = FmiFunction::DoStep;
        self.trace(|| format!("fmi2DoStep(currentCommunicationPoint={current_point}, communicationStepSize={step_size})"));
        let glue = self.current.glue;
        if !(step_size.is_finite() && step_size > 0.0) {
            return self.error(
                function,
                &format!("communicationStepSize must be positive and finite, got {step_size}"),
            );
        }
        if !current_point.is_finite() || !times_match(current_point, glue.time) {
            return self.error(
                function,
                &format!(
                    "currentCommunicationPoint {current_point} is not the end of the previous step ({}); \
                     restore an FMU state to go back in time",
                    glue.time
                ),
            );
        }
        let end = current_point + step_size;
        if let Some(stop) = glue.stop_time
            && end > stop
            && !times_match(end, stop)
        {
            return self.error(
                function,
                &format!("the step to t = {end} goes past stopTime = {stop}"),
            );
        }
        if !self
            .info
            .capabilities
            .can_handle_variable_communication_step_size
            && let Some(first) = glue.first_step_size
            && !times_match(first, step_size)
        {
            return self.error(
                function,
                &format!("communicationStepSize {step_size} differs from the first step {first}, and the FMU needs a constant step"),
            );
        }
        let ctx = Context::new(&self.logger);
        let result = self.current.model.do_step(&ctx, current_point, step_size);
        let raised = ctx.raised_status();
        let glue = &mut self.current.glue;
        glue.first_step_size.get_or_insert(step_size);
        match result {
            Ok(StepOutcome::Complete) => {
                glue.time = end;
                glue.last_successful_time = end;
                raised
            }
            Err(e @ FmuError::Warning(_)) => {
                glue.time = end;
                glue.last_successful_time = end;
                self.model_error(function, &e, true).max(raised)
            }
            Ok(StepOutcome::Stopped {
                reached_time,
                terminate,
                reason,
            }) => {
                let reached = if reached_time.is_nan() {
                    current_point
                } else {
                    reached_time.clamp(current_point, end)
                };
                glue.time = reached;
                glue.last_successful_time = reached;
                glue.terminate_requested = terminate;
                glue.phase = Phase::StepFailed;
                let what = if terminate {
                    "stopped and asks to terminate"
                } else {
                    "stopped early"
                };
                self.model_error(
                    function,
                    &FmuError::Discard(format!("{what} at t = {reached}: {reason}")),
                    true,
                )
            }
            Err(e @ FmuError::Discard(_)) => {
                glue.time = current_point;
                glue.last_successful_time = current_point;
                glue.phase = Phase::StepFailed;
                self.model_error(function, &e, true)
            }
            Err(e) => self.model_error(function, &e, true),
        }
    }

    // ---- status -----------------------------------------------------------------------------

    fn status_unavailable(
        &self,
        function: FmiFunction,
        kind: fmi2StatusKind,
        why: &str,
    ) -> fmi2Status {
        self.logger.log(
            fmi2Status::fmi2Discard,
            log_category::STATUS_DISCARD,
            &format!(
                "{}: status {} is not available: {why}",
                function.name(),
                kind.name()
            ),
        );
        fmi2Status::fmi2Discard
    }

    // The status getters all take the importer's variable (`out`), so that one shim serves them;
    // those that never answer leave it alone.

    pub(crate) fn get_status(&self, kind: fmi2StatusKind, _out: &mut fmi2Status) -> fmi2Status {
        let why = if kind == fmi2StatusKind::fmi2DoStepStatus {
            "steps are synchronous, no fmi2DoStep ever returned fmi2Pending"
        } else {
            "fmi2GetStatus answers only fmi2DoStepStatus"
        };
        self.status_unavailable(FmiFunction::GetStatus, kind, why)
    }

    pub(crate) fn get_real_status(&self, kind: fmi2StatusKind, out: &mut f64) -> fmi2Status {
        if kind == fmi2StatusKind::fmi2LastSuccessfulTime {
            *out = self.current.glue.last_successful_time;
            return fmi2Status::fmi2OK;
        }
        self.status_unavailable(
            FmiFunction::GetRealStatus,
            kind,
            "fmi2GetRealStatus answers only fmi2LastSuccessfulTime",
        )
    }

    pub(crate) fn get_integer_status(&self, kind: fmi2StatusKind, _out: &mut i32) -> fmi2Status {
        self.status_unavailable(
            FmiFunction::GetIntegerStatus,
            kind,
            "FMI 2.0 defines no Integer status",
        )
    }

    pub(crate) fn get_boolean_status(
        &self,
        kind: fmi2StatusKind,
        out: &mut fmi2Boolean,
    ) -> fmi2Status {
        if kind == fmi2StatusKind::fmi2Terminated {
            *out = if self.current.glue.terminate_requested {
                fmi2True
            } else {
                fmi2False
            };
            return fmi2Status::fmi2OK;
        }
        self.status_unavailable(
            FmiFunction::GetBooleanStatus,
            kind,
            "fmi2GetBooleanStatus answers only fmi2Terminated",
        )
    }

    pub(crate) fn get_string_status(
        &self,
        kind: fmi2StatusKind,
        _out: &mut fmi2String,
    ) -> fmi2Status {
        let why = if kind == fmi2StatusKind::fmi2PendingStatus {
            "steps are synchronous, nothing is ever pending"
        } else {
            "fmi2GetStringStatus answers only fmi2PendingStatus"
        };
        self.status_unavailable(FmiFunction::GetStringStatus, kind, why)
    }

    /// The log line and status of an optional function this FMU does not provide.
    pub(crate) fn unsupported(&self, function: FmiFunction, capability: &str) -> fmi2Status {
        self.error(
            function,
            &format!("not supported by this FMU ({capability})"),
        )
    }

    // ---- FMU state --------------------------------------------------------------------------

    fn require_state_capability(
        &self,
        function: FmiFunction,
        serialize: bool,
    ) -> Result<(), Rejected> {
        let caps = self.info.capabilities;
        if !caps.can_get_and_set_fmu_state {
            return Err(self.unsupported(function, "canGetAndSetFMUstate=false"));
        }
        if serialize && !caps.can_serialize_fmu_state {
            return Err(self.unsupported(function, "canSerializeFMUstate=false"));
        }
        Ok(())
    }

    /// A new box holding the current state, or the rejection.
    pub(crate) fn new_state_box(&self, function: FmiFunction) -> Result<StateBox<M>, Rejected> {
        self.require_state_capability(function, false)?;
        self.trace(|| format!("{}() at t = {}", function.name(), self.current.glue.time));
        Ok(StateBox {
            magic: STATE_BOX_MAGIC,
            model_tag: self.model_tag,
            snapshot: self.current.clone(),
            serialized: None,
        })
    }

    /// Whether a box pointer read as `[magic, tag]` belongs to this model.
    pub(crate) fn owns_state_tags(&self, tags: [u64; 2]) -> bool {
        tags == [STATE_BOX_MAGIC, self.model_tag]
    }

    pub(crate) fn set_state(&mut self, state: &StateBox<M>) -> fmi2Status {
        if let Err(rejected) = self.require_state_capability(FmiFunction::SetFMUstate, false) {
            return rejected;
        }
        self.current = state.snapshot.clone();
        self.string_values.clear();
        self.event(&format!(
            "FMU state restored: t = {}, state {}",
            self.current.glue.time, self.current.glue.phase
        ));
        fmi2Status::fmi2OK
    }

    pub(crate) fn check_free_state(&self) -> Result<(), Rejected> {
        self.require_state_capability(FmiFunction::FreeFMUstate, false)
    }

    /// The serialized bytes of a box (cached in it).
    pub(crate) fn serialized_bytes<'b>(
        &self,
        function: FmiFunction,
        state: &'b mut StateBox<M>,
    ) -> Result<&'b [u8], Rejected> {
        self.require_state_capability(function, true)?;
        if state.serialized.is_none() {
            match serialize_snapshot(&state.snapshot, &self.guid) {
                Ok(bytes) => state.serialized = Some(bytes),
                Err(message) => return Err(self.error(function, &message)),
            }
        }
        Ok(state.serialized.as_deref().unwrap_or_default())
    }

    /// Decodes a serialized state into a new box.
    pub(crate) fn deserialize(&self, bytes: &[u8]) -> Result<StateBox<M>, Rejected> {
        let function = FmiFunction::DeSerializeFMUstate;
        self.require_state_capability(function, true)?;
        let snapshot: Snapshot<M> =
            deserialize_snapshot(bytes, &self.guid).map_err(|m| self.error(function, &m))?;
        if matches!(
            snapshot.glue.phase,
            Phase::Fatal | Phase::StepInProgress | Phase::StepCanceled
        ) {
            return Err(self.error(
                function,
                &format!(
                    "serialized state has impossible phase {}",
                    snapshot.glue.phase
                ),
            ));
        }
        // Not cached from `bytes`: a later fmi2SerializeFMUstate re-encodes, which keeps the
        // round trip honest.
        Ok(StateBox {
            magic: STATE_BOX_MAGIC,
            model_tag: self.model_tag,
            snapshot,
            serialized: None,
        })
    }
}
