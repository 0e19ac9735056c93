//! The C-ABI shims: one function per FMI function, generic over the model, called by the
//! `extern "C"` items that [`crate::export_fmu!`] generates. This module is where raw pointers
//! become Rust references; each conversion is a small `unsafe` block that states what it relies
//! on, and every pointer is checked for NULL (and alignment) first. All model code runs under
//! `catch_unwind` (see `Instance::run`).
//!
//! What cannot be checked: that a non-NULL pointer really points to memory of the stated size
//! (the importer's FMI obligation). Instance and FMU-state handles carry two tag words that are
//! checked before use, which catches freed handles (the tags are cleared) and handles of another
//! FMU in the same process, though reading the tags of a wild pointer remains undefined.
#![allow(clippy::missing_safety_doc)] // the safety contract of every function is the FMI standard's

use crate::ffi::{
    fmi2Boolean, fmi2Byte, fmi2CallbackFunctions, fmi2Component, fmi2FMUstate, fmi2False,
    fmi2Integer, fmi2Real, fmi2Status, fmi2StatusKind, fmi2String, fmi2Type, fmi2ValueReference,
};
use crate::fmu::FmuModel;
use crate::instance::{INSTANCE_MAGIC, Instance, InstantiateArgs, StateBox, model_tag};
use crate::state_machine::FmiFunction;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr;

// ---- pointer helpers ------------------------------------------------------------------------

fn is_aligned<T>(p: *const T) -> bool {
    p.is_aligned()
}

/// The instance behind a handle, if the handle is non-NULL, aligned and carries this model's
/// tags.
///
/// # Safety
/// `c` is NULL or a pointer the importer got from `fmi2Instantiate` of this library (possibly
/// freed, which the tags then reveal as long as the memory was not reused).
unsafe fn instance_from_handle<'a, M: FmuModel>(c: fmi2Component) -> Option<&'a mut Instance<M>> {
    let p = c.cast::<Instance<M>>();
    if p.is_null() || !is_aligned(p) {
        return None;
    }
    // SAFETY: `p` is non-NULL and aligned; under the contract above it points to an
    // `Instance<M>`, whose first two fields (repr(C)) are the tag words.
    let (magic, tag) = unsafe {
        (
            ptr::addr_of!((*p).magic).read(),
            ptr::addr_of!((*p).model_tag).read(),
        )
    };
    if magic != INSTANCE_MAGIC || tag != model_tag::<M>() {
        return None;
    }
    // SAFETY: the tags identify a live instance of this model, created by `Box::into_raw` in
    // `instantiate`; FMI forbids concurrent calls on one instance, so the reference is unique.
    Some(unsafe { &mut *p })
}

/// Whether `len > 0` elements at `p` meet the preconditions of a slice that the pointer itself
/// shows: non-NULL, aligned, and a size within `isize::MAX`.
fn can_be_slice<T>(p: *const T, len: usize) -> bool {
    !p.is_null()
        && is_aligned(p)
        && len
            .checked_mul(std::mem::size_of::<T>())
            .is_some_and(|n| n <= isize::MAX as usize)
}

/// A read-only array argument: empty when `len == 0` (the pointer may then be NULL), `None` if
/// the pointer is NULL or misaligned while `len > 0`, or the length is impossible.
///
/// # Safety
/// If non-NULL, `p` points to `len` initialized values that stay valid during the call.
unsafe fn input_array<'a, T>(p: *const T, len: usize) -> Option<&'a [T]> {
    if len == 0 {
        return Some(&[]);
    }
    if !can_be_slice(p, len) {
        return None;
    }
    // SAFETY: non-NULL, aligned, size within isize::MAX, and valid for `len` reads by contract.
    Some(unsafe { std::slice::from_raw_parts(p, len) })
}

/// A writable array argument; see [`input_array`].
///
/// # Safety
/// If non-NULL, `p` points to `len` writable values, not aliased during the call.
unsafe fn output_array<'a, T>(p: *mut T, len: usize) -> Option<&'a mut [T]> {
    if len == 0 {
        return Some(&mut []);
    }
    if !can_be_slice(p, len) {
        return None;
    }
    // SAFETY: as in `input_array`, and the importer does not alias output buffers.
    Some(unsafe { std::slice::from_raw_parts_mut(p, len) })
}

/// A single output value.
///
/// # Safety
/// If non-NULL, `p` points to a writable `T`.
unsafe fn output_value<'a, T>(p: *mut T) -> Option<&'a mut T> {
    if p.is_null() || !is_aligned(p) {
        return None;
    }
    // SAFETY: non-NULL, aligned, writable by contract.
    Some(unsafe { &mut *p })
}

/// A C string argument, `None` for NULL.
///
/// # Safety
/// If non-NULL, `p` points to a NUL-terminated string valid during the call.
unsafe fn c_string<'a>(p: *const c_char) -> Option<&'a CStr> {
    if p.is_null() {
        return None;
    }
    // SAFETY: non-NULL and NUL-terminated by contract.
    Some(unsafe { CStr::from_ptr(p) })
}

/// An array of C strings (`fmi2String[]`), each `None` for a NULL element.
///
/// # Safety
/// As [`input_array`] for the array and [`c_string`] for each element.
unsafe fn c_string_array<'a>(p: *const fmi2String, len: usize) -> Option<Vec<Option<&'a CStr>>> {
    // SAFETY: forwarded contract.
    let pointers = unsafe { input_array(p, len) }?;
    // SAFETY: forwarded contract, per element.
    Some(pointers.iter().map(|s| unsafe { c_string(*s) }).collect())
}

/// The FMU-state box behind a handle, if it carries this model's tags.
///
/// # Safety
/// `state` is NULL or a handle this library returned (possibly freed; see module docs).
unsafe fn state_box<'a, M: FmuModel>(
    instance: &Instance<M>,
    state: fmi2FMUstate,
) -> Option<&'a mut StateBox<M>> {
    let p = state.cast::<StateBox<M>>();
    if p.is_null() || !is_aligned(p) {
        return None;
    }
    // SAFETY: non-NULL and aligned; a box of any model starts with the two tag words (repr(C)).
    let tags = unsafe {
        [
            ptr::addr_of!((*p).magic).read(),
            ptr::addr_of!((*p).model_tag).read(),
        ]
    };
    if !instance.owns_state_tags(tags) {
        return None;
    }
    // SAFETY: the tags identify a live `StateBox<M>` made by `Box::into_raw` below; the importer
    // does not use one FMU state in two calls at once.
    Some(unsafe { &mut *p })
}

/// Looks the instance up and runs `body` through [`Instance::run`] (state check, panic guard).
/// A NULL or foreign handle gives `fmi2Error` without a log line (there is no logger to use).
fn with_instance<M: FmuModel>(
    c: fmi2Component,
    function: FmiFunction,
    body: impl FnOnce(&mut Instance<M>) -> fmi2Status,
) -> fmi2Status {
    // SAFETY: `c` comes from the importer, which passes handles from fmi2Instantiate.
    match unsafe { instance_from_handle::<M>(c) } {
        Some(instance) => instance.run(function, body),
        None => fmi2Status::fmi2Error,
    }
}

fn null_argument<M: FmuModel>(
    instance: &Instance<M>,
    function: FmiFunction,
    what: &str,
) -> fmi2Status {
    instance.error(function, &format!("argument {what} is NULL or misaligned"))
}

// ---- the functions --------------------------------------------------------------------------

/// `fmi2GetTypesPlatform`.
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`.
pub unsafe fn set_debug_logging<M: FmuModel>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n_categories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    let f = FmiFunction::SetDebugLogging;
    with_instance::<M>(c, f, |i| {
        // SAFETY: FMI: `categories` holds `n_categories` strings.
        match unsafe { c_string_array(categories, n_categories) } {
            Some(names) => i.set_debug_logging(logging_on != fmi2False, &names),
            None => null_argument(i, f, "categories[]"),
        }
    })
}

/// `fmi2Instantiate`.
pub unsafe fn instantiate<M: FmuModel>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let outcome = catch_unwind(|| {
        if functions.is_null() || !is_aligned(functions) {
            // Without callbacks there is no way to say why: just fail.
            return ptr::null_mut();
        }
        // SAFETY: non-NULL, aligned, and by contract a live `fmi2CallbackFunctions`; copied
        // (it holds only pointers).
        let callbacks = unsafe { *functions };
        // SAFETY: by contract each string argument is NULL or NUL-terminated.
        let args = unsafe {
            InstantiateArgs {
                instance_name: c_string(instance_name),
                fmu_type,
                guid: c_string(guid),
                resource_location: c_string(resource_location),
                callbacks,
                visible,
                logging_on,
            }
        };
        match Instance::<M>::create(args) {
            Some(instance) => Box::into_raw(instance).cast(),
            None => ptr::null_mut(),
        }
    });
    outcome.unwrap_or(ptr::null_mut())
}

/// `fmi2FreeInstance`.
pub unsafe fn free_instance<M: FmuModel>(c: fmi2Component) {
    // SAFETY: as in `with_instance`.
    let Some(instance) = (unsafe { instance_from_handle::<M>(c) }) else {
        return;
    };
    if instance.run(FmiFunction::FreeInstance, |_| fmi2Status::fmi2OK) != fmi2Status::fmi2OK {
        return;
    }
    // Clearing the tag makes a later call with this dangling handle fail the tag check (as long
    // as the allocator has not reused the memory).
    instance.magic = 0;
    // SAFETY: the handle was made by `Box::into_raw` in `instantiate` and is not used again.
    let boxed = unsafe { Box::from_raw(c.cast::<Instance<M>>()) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(boxed)));
}

/// `fmi2SetupExperiment`.
pub unsafe fn setup_experiment<M: FmuModel>(
    c: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    with_instance::<M>(c, FmiFunction::SetupExperiment, |i| {
        i.setup_experiment(
            (tolerance_defined != fmi2False).then_some(tolerance),
            start_time,
            (stop_time_defined != fmi2False).then_some(stop_time),
        )
    })
}

/// `fmi2EnterInitializationMode`.
pub unsafe fn enter_initialization_mode<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, FmiFunction::EnterInitializationMode, |i| {
        i.enter_initialization_mode()
    })
}

/// `fmi2ExitInitializationMode`.
pub unsafe fn exit_initialization_mode<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, FmiFunction::ExitInitializationMode, |i| {
        i.exit_initialization_mode()
    })
}

/// `fmi2Terminate`.
pub unsafe fn terminate<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, FmiFunction::Terminate, |i| i.terminate())
}

/// `fmi2Reset`.
pub unsafe fn reset<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, FmiFunction::Reset, |i| i.reset())
}

/// The `fmi2Get{Real,Integer,Boolean,String}` and `fmi2Set{Real,Integer,Boolean,String}` shims,
/// one per entry `$name($function, $value_ptr, $values_from)`: `$values_from` turns the value
/// pointer into the getter's writable slice or the setter's values, which `Instance::$name`
/// takes with the value references.
macro_rules! value_array_functions {
    ($($name:ident($function:ident, $value_ptr:ty, $values_from:ident);)*) => {
        $(
            #[doc = concat!("`fmi2", stringify!($function), "`.")]
            pub unsafe fn $name<M: FmuModel>(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                nvr: usize,
                value: $value_ptr,
            ) -> fmi2Status {
                let f = FmiFunction::$function;
                with_instance::<M>(c, f, |i| {
                    // SAFETY: FMI: `vr` holds `nvr` value references; `value` has room for `nvr`
                    // values (getters) or holds `nvr` values (setters; for fmi2SetString each a
                    // NULL-terminated string); all are the importer's buffers, distinct from the
                    // instance.
                    let (vrs, values) =
                        unsafe { (input_array(vr, nvr), $values_from(value, nvr)) };
                    match (vrs, values) {
                        (Some(vrs), Some(values)) => i.$name(vrs, values),
                        (None, _) => null_argument(i, f, "vr[]"),
                        (_, None) => null_argument(i, f, "value[]"),
                    }
                })
            }
        )*
    };
}

value_array_functions! {
    get_real(GetReal, *mut fmi2Real, output_array);
    get_integer(GetInteger, *mut fmi2Integer, output_array);
    get_boolean(GetBoolean, *mut fmi2Boolean, output_array);
    get_string(GetString, *mut fmi2String, output_array);
    set_real(SetReal, *const fmi2Real, input_array);
    set_integer(SetInteger, *const fmi2Integer, input_array);
    set_boolean(SetBoolean, *const fmi2Boolean, input_array);
    set_string(SetString, *const fmi2String, c_string_array);
}

/// Stores `new_box` into `*slot`: a fresh allocation when `*slot` is NULL, otherwise in place of
/// the state `*slot` already refers to (as the standard suggests for `fmi2GetFMUstate`).
fn store_state<M: FmuModel>(
    instance: &Instance<M>,
    function: FmiFunction,
    slot: &mut fmi2FMUstate,
    new_box: StateBox<M>,
) -> fmi2Status {
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(new_box)).cast();
        return fmi2Status::fmi2OK;
    }
    // SAFETY: `*slot` is a handle the importer got from this library (FMI contract).
    match unsafe { state_box(instance, *slot) } {
        Some(existing) => {
            *existing = new_box;
            fmi2Status::fmi2OK
        }
        None => instance.error(
            function,
            "*FMUstate is neither NULL nor an FMU state of this FMU",
        ),
    }
}

/// `fmi2GetFMUstate`.
pub unsafe fn get_fmu_state<M: FmuModel>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    let f = FmiFunction::GetFMUstate;
    with_instance::<M>(c, f, |i| {
        // SAFETY: FMI: `state` points to the importer's `fmi2FMUstate` variable.
        let Some(slot) = (unsafe { output_value(state) }) else {
            return null_argument(i, f, "FMUstate");
        };
        match i.new_state_box(f) {
            Ok(new_box) => store_state(i, f, slot, new_box),
            Err(rejected) => rejected,
        }
    })
}

/// `fmi2SetFMUstate`.
pub unsafe fn set_fmu_state<M: FmuModel>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    let f = FmiFunction::SetFMUstate;
    with_instance::<M>(c, f, |i| {
        // SAFETY: FMI: `state` is a handle from fmi2GetFMUstate/fmi2DeSerializeFMUstate.
        match unsafe { state_box(i, state) } {
            Some(saved) => i.set_state(saved),
            None => i.error(f, "FMUstate is NULL or not an FMU state of this FMU"),
        }
    })
}

/// `fmi2FreeFMUstate`.
pub unsafe fn free_fmu_state<M: FmuModel>(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    let f = FmiFunction::FreeFMUstate;
    with_instance::<M>(c, f, |i| {
        // SAFETY: FMI: `state` points to the importer's `fmi2FMUstate` variable.
        let Some(slot) = (unsafe { output_value(state) }) else {
            return null_argument(i, f, "FMUstate");
        };
        if let Err(rejected) = i.check_free_state() {
            return rejected;
        }
        if slot.is_null() {
            return fmi2Status::fmi2OK; // freeing nothing is fine, as free(NULL) is
        }
        // SAFETY: `*slot` is a handle from this library (FMI contract).
        let Some(saved) = (unsafe { state_box(i, *slot) }) else {
            return i.error(f, "*FMUstate is not an FMU state of this FMU");
        };
        saved.magic = 0;
        // SAFETY: made by `Box::into_raw` in `store_state`; the importer hands it over here and
        // the slot is cleared so it is not used again.
        drop(unsafe { Box::from_raw(ptr::from_mut(saved)) });
        *slot = ptr::null_mut();
        fmi2Status::fmi2OK
    })
}

/// `fmi2SerializedFMUstateSize`.
pub unsafe fn serialized_fmu_state_size<M: FmuModel>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    let f = FmiFunction::SerializedFMUstateSize;
    with_instance::<M>(c, f, |i| {
        // SAFETY: FMI: `size` points to the importer's size variable.
        let Some(size) = (unsafe { output_value(size) }) else {
            return null_argument(i, f, "size");
        };
        // SAFETY: FMI: `state` is a handle from this library.
        let Some(saved) = (unsafe { state_box(i, state) }) else {
            return i.error(f, "FMUstate is NULL or not an FMU state of this FMU");
        };
        match i.serialized_bytes(f, saved) {
            Ok(bytes) => {
                *size = bytes.len();
                fmi2Status::fmi2OK
            }
            Err(rejected) => rejected,
        }
    })
}

/// `fmi2SerializeFMUstate`.
pub unsafe fn serialize_fmu_state<M: FmuModel>(
    c: fmi2Component,
    state: fmi2FMUstate,
    serialized_state: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    let f = FmiFunction::SerializeFMUstate;
    with_instance::<M>(c, f, |i| {
        // SAFETY: FMI: `state` is a handle from this library.
        let Some(saved) = (unsafe { state_box(i, state) }) else {
            return i.error(f, "FMUstate is NULL or not an FMU state of this FMU");
        };
        let bytes = match i.serialized_bytes(f, saved) {
            Ok(bytes) => bytes,
            Err(rejected) => return rejected,
        };
        if size != bytes.len() {
            return i.error(
                f,
                &format!(
                    "size {size} differs from fmi2SerializedFMUstateSize = {} for this state",
                    bytes.len()
                ),
            );
        }
        // SAFETY: FMI: `serialized_state` has room for `size` bytes.
        let Some(out) = (unsafe { output_array(serialized_state.cast::<u8>(), size) }) else {
            return null_argument(i, f, "serializedState[]");
        };
        out.copy_from_slice(bytes);
        fmi2Status::fmi2OK
    })
}

/// `fmi2DeSerializeFMUstate`.
pub unsafe fn deserialize_fmu_state<M: FmuModel>(
    c: fmi2Component,
    serialized_state: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    let f = FmiFunction::DeSerializeFMUstate;
    with_instance::<M>(c, f, |i| {
        // SAFETY: FMI: `state` points to the importer's `fmi2FMUstate` variable.
        let Some(slot) = (unsafe { output_value(state) }) else {
            return null_argument(i, f, "FMUstate");
        };
        if serialized_state.is_null() {
            return null_argument(i, f, "serializedState[]");
        }
        // SAFETY: FMI: `serialized_state` holds `size` bytes.
        let Some(bytes) = (unsafe { input_array(serialized_state.cast::<u8>(), size) }) else {
            return null_argument(i, f, "serializedState[]");
        };
        match i.deserialize(bytes) {
            Ok(new_box) => store_state(i, f, slot, new_box),
            Err(rejected) => rejected,
        }
    })
}

/// `fmi2GetDirectionalDerivative` (not provided).
pub unsafe fn get_directional_derivative<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    let f = FmiFunction::GetDirectionalDerivative;
    with_instance::<M>(c, f, |i| {
        i.unsupported(f, "providesDirectionalDerivative=false")
    })
}

/// `fmi2SetRealInputDerivatives` (not provided).
pub unsafe fn set_real_input_derivatives<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    let f = FmiFunction::SetRealInputDerivatives;
    with_instance::<M>(c, f, |i| i.unsupported(f, "canInterpolateInputs=false"))
}

/// `fmi2GetRealOutputDerivatives` (not provided).
pub unsafe fn get_real_output_derivatives<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    let f = FmiFunction::GetRealOutputDerivatives;
    with_instance::<M>(c, f, |i| i.unsupported(f, "maxOutputDerivativeOrder=0"))
}

/// `fmi2DoStep`.
pub unsafe fn do_step<M: FmuModel>(
    c: fmi2Component,
    current_communication_point: fmi2Real,
    communication_step_size: fmi2Real,
    _no_set_fmu_state_prior_to_current_point: fmi2Boolean,
) -> fmi2Status {
    with_instance::<M>(c, FmiFunction::DoStep, |i| {
        i.do_step(current_communication_point, communication_step_size)
    })
}

/// `fmi2CancelStep`: only allowed in stepInProgress, which synchronous steps never enter, so
/// the state check always answers `fmi2Error`.
pub unsafe fn cancel_step<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    let f = FmiFunction::CancelStep;
    with_instance::<M>(c, f, |i| i.unsupported(f, "canRunAsynchronuously=false"))
}

/// The `fmi2Get*Status` shims, one per entry `$name($function, $value)`: `Instance::$name`
/// answers the question `kind` into the importer's variable `*value`.
macro_rules! status_functions {
    ($($name:ident($function:ident, $value:ty);)*) => {
        $(
            #[doc = concat!("`fmi2", stringify!($function), "`.")]
            pub unsafe fn $name<M: FmuModel>(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut $value,
            ) -> fmi2Status {
                let f = FmiFunction::$function;
                with_instance::<M>(c, f, |i| {
                    // SAFETY: FMI: `value` points to the importer's variable.
                    match unsafe { output_value(value) } {
                        Some(out) => i.$name(kind, out),
                        None => null_argument(i, f, "value"),
                    }
                })
            }
        )*
    };
}

status_functions! {
    get_status(GetStatus, fmi2Status);
    get_real_status(GetRealStatus, fmi2Real);
    get_integer_status(GetIntegerStatus, fmi2Integer);
    get_boolean_status(GetBooleanStatus, fmi2Boolean);
    get_string_status(GetStringStatus, fmi2String);
}
