//! The glue driven through the C ABI exactly as an importer drives it: the `FirstOrder` test model
//! is exported with `export_fmu!` into this test binary, and every call goes through a table of
//! function pointers typed from the FMI 2.0 headers, with a logger callback that records messages.

mod support {
    pub mod first_order;
    pub mod importer;
}

use fmi2_export::ffi::*;
use fmi2_export::{FmiFunction, ModelInfo, Phase};
use support::first_order::{FirstOrder, INFO, fault, vr};
use support::importer::{Fmu, InstantiateOptions, Record, instantiate_with};

fmi2_export::export_fmu!(FirstOrder);

use fmi2Status::{
    fmi2Discard as DISCARD, fmi2Error as ERROR, fmi2Fatal as FATAL, fmi2OK as OK,
    fmi2Warning as WARNING,
};

fn api() -> Fmi2Functions {
    fmi2_export::fmi2_functions!(crate)
}

fn guid() -> String {
    INFO.guid()
}

fn new_fmu() -> Fmu {
    let guid = guid();
    let (fmu, log) = instantiate_with(api(), &InstantiateOptions::new(&guid));
    fmu.unwrap_or_else(|| panic!("instantiate failed: {log:?}"))
}

fn initialized_fmu() -> Fmu {
    let fmu = new_fmu();
    fmu.initialize();
    fmu
}

/// Whether some record has the status and contains every needle.
fn logged(records: &[Record], status: fmi2Status, needles: &[&str]) -> bool {
    records
        .iter()
        .any(|r| r.status == status && needles.iter().all(|n| r.message.contains(n)))
}

fn assert_logged(fmu: &Fmu, status: fmi2Status, needles: &[&str]) {
    let records = fmu.messages();
    assert!(
        logged(&records, status, needles),
        "no {status:?} message with {needles:?} in {records:#?}"
    );
}

/// y after n steps of size h from y0 = 0 with constant u (exact solution of the lag).
fn expected_y(k: f64, u: f64, tau: f64, h: f64, n: usize) -> f64 {
    let mut y = 0.0;
    for _ in 0..n {
        y = k * u + (y - k * u) * (-h / tau).exp();
    }
    y
}

#[test]
fn version_and_platform() {
    let api = api();
    assert_eq!(
        unsafe { std::ffi::CStr::from_ptr((api.get_version)()) },
        c"2.0"
    );
    assert_eq!(
        unsafe { std::ffi::CStr::from_ptr((api.get_types_platform)()) },
        c"default"
    );
    assert_eq!(fmi2_export::EXPORTED_FUNCTIONS.len(), 34);
}

#[test]
fn a_normal_run() {
    let fmu = new_fmu();
    // Instantiated: parameters and inputs may be set.
    assert_eq!(fmu.set_real(vr::real::k, 3.0), OK);
    assert_eq!(fmu.set_real(vr::real::u, 0.5), OK);
    assert_eq!(fmu.setup(0.0, Some(1.0)), OK);
    assert_eq!(fmu.enter(), OK);
    assert_eq!(fmu.set_real(vr::real::tau, 0.25), OK);
    assert_eq!(fmu.set_string(vr::string::label, "lag"), OK);
    assert_eq!(fmu.exit(), OK);
    assert_eq!(fmu.real(vr::real::y), 0.0);
    assert_eq!(fmu.real(vr::real::k_db), 20.0 * 3.0f64.log10());
    let h = 0.1;
    for n in 0..10 {
        assert_eq!(fmu.step(n as f64 * h, h), OK, "{:?}", fmu.lines());
    }
    assert_eq!(fmu.real(vr::real::y), expected_y(3.0, 0.5, 0.25, h, 10));
    assert!(
        (fmu.real(vr::real::time) - 1.0).abs() < 1e-12,
        "time is answered by the glue"
    );
    assert_eq!(fmu.get_integer(vr::integer::steps), (OK, 10));
    assert_eq!(fmu.get_integer(vr::integer::version), (OK, 1));
    assert_eq!(fmu.get_boolean(vr::boolean::saturated), (OK, false));
    assert_eq!(
        fmu.get_string(vr::string::summary),
        (OK, "lag: 10 steps".to_owned())
    );
    assert_eq!(
        fmu.real_status(fmi2StatusKind::fmi2LastSuccessfulTime).0,
        OK
    );
    assert_eq!(
        fmu.boolean_status(fmi2StatusKind::fmi2Terminated),
        (OK, false)
    );
    assert_eq!(fmu.terminate(), OK);
    assert_eq!(
        fmu.real(vr::real::y),
        expected_y(3.0, 0.5, 0.25, h, 10),
        "readable after terminate"
    );
    let records = fmu.messages();
    assert!(
        records
            .iter()
            .all(|r| r.status == OK || r.status == WARNING),
        "{records:#?}"
    );
    assert!(
        records
            .iter()
            .all(|r| r.format == "%s" && r.instance == "test")
    );
}

#[test]
fn multi_value_calls_and_zero_length_arrays() {
    let fmu = initialized_fmu();
    let vrs = [vr::real::k, vr::real::tau, vr::real::u];
    let mut values = [0.0; 3];
    assert_eq!(
        unsafe { (fmu.api.get_real)(fmu.c, vrs.as_ptr(), 3, values.as_mut_ptr()) },
        OK
    );
    assert_eq!(values, [2.0, 0.5, 1.0]);
    // nvr = 0 with NULL arrays is a valid no-op.
    assert_eq!(
        unsafe { (fmu.api.get_real)(fmu.c, std::ptr::null(), 0, std::ptr::null_mut()) },
        OK
    );
    assert_eq!(
        unsafe { (fmu.api.set_real)(fmu.c, std::ptr::null(), 0, std::ptr::null()) },
        OK
    );
    // A rejected entry rejects the whole call before anything is set.
    let set_vrs = [vr::real::u, vr::real::y];
    let set_values = [7.0, 8.0];
    assert_eq!(
        unsafe { (fmu.api.set_real)(fmu.c, set_vrs.as_ptr(), 2, set_values.as_ptr()) },
        ERROR
    );
    assert_eq!(fmu.real(vr::real::u), 1.0);
}

#[test]
fn null_pointer_arguments() {
    let fmu = initialized_fmu();
    let v = vr::real::y;
    let mut out = 0.0;
    assert_eq!(
        unsafe { (fmu.api.get_real)(fmu.c, std::ptr::null(), 1, &mut out) },
        ERROR
    );
    assert_logged(&fmu, ERROR, &["fmi2GetReal", "vr[]"]);
    assert_eq!(
        unsafe { (fmu.api.get_real)(fmu.c, &v, 1, std::ptr::null_mut()) },
        ERROR
    );
    assert_logged(&fmu, ERROR, &["fmi2GetReal", "value[]"]);
    assert_eq!(
        unsafe { (fmu.api.set_integer)(fmu.c, &vr::integer::fault, 1, std::ptr::null()) },
        ERROR
    );
    let null_string: fmi2String = std::ptr::null();
    assert_eq!(
        unsafe { (fmu.api.set_string)(fmu.c, &vr::string::label, 1, &null_string) },
        ERROR
    );
    assert_eq!(
        unsafe { (fmu.api.get_fmu_state)(fmu.c, std::ptr::null_mut()) },
        ERROR
    );
    assert_eq!(
        unsafe { (fmu.api.free_fmu_state)(fmu.c, std::ptr::null_mut()) },
        ERROR
    );
    assert_eq!(
        unsafe { (fmu.api.set_fmu_state)(fmu.c, std::ptr::null_mut()) },
        ERROR
    );
    let mut size = 0;
    assert_eq!(
        unsafe { (fmu.api.serialized_fmu_state_size)(fmu.c, std::ptr::null_mut(), &mut size) },
        ERROR
    );
    assert_eq!(
        unsafe {
            (fmu.api.get_real_status)(
                fmu.c,
                fmi2StatusKind::fmi2LastSuccessfulTime,
                std::ptr::null_mut(),
            )
        },
        ERROR
    );
    assert_eq!(
        unsafe { (fmu.api.set_debug_logging)(fmu.c, fmi2True, 1, std::ptr::null()) },
        ERROR
    );
    let mut state = std::ptr::null_mut();
    assert_eq!(
        unsafe { (fmu.api.deserialize_fmu_state)(fmu.c, std::ptr::null(), 10, &mut state) },
        ERROR
    );
    // Still fully usable.
    assert_eq!(fmu.step(0.0, 0.1), OK);
}

#[test]
fn null_or_foreign_instance_is_an_error_and_no_crash() {
    let api = api();
    let null = std::ptr::null_mut();
    let mut real = 0.0;
    let mut int = 0;
    let mut boolean = 0;
    let mut string: fmi2String = std::ptr::null();
    let mut status = OK;
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    let mut size = 0;
    let v = 0u32;
    // A pointer to memory that is not an instance (zeroed, aligned) fails the tag check.
    let mut not_an_instance = [0u64; 64];
    for c in [
        null,
        not_an_instance.as_mut_ptr().cast::<std::ffi::c_void>(),
    ] {
        unsafe {
            // Each function, called in turn (the array is built in order).
            let statuses = [
                (api.set_debug_logging)(c, fmi2True, 0, std::ptr::null()),
                (api.setup_experiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0),
                (api.enter_initialization_mode)(c),
                (api.exit_initialization_mode)(c),
                (api.terminate)(c),
                (api.reset)(c),
                (api.get_real)(c, &v, 1, &mut real),
                (api.get_integer)(c, &v, 1, &mut int),
                (api.get_boolean)(c, &v, 1, &mut boolean),
                (api.get_string)(c, &v, 1, &mut string),
                (api.set_real)(c, &v, 1, &real),
                (api.set_integer)(c, &v, 1, &int),
                (api.set_boolean)(c, &v, 1, &boolean),
                (api.set_string)(c, &v, 1, &string),
                (api.get_fmu_state)(c, &mut state),
                (api.set_fmu_state)(c, state),
                (api.free_fmu_state)(c, &mut state),
                (api.serialized_fmu_state_size)(c, state, &mut size),
                (api.serialize_fmu_state)(c, state, std::ptr::null_mut(), 0),
                (api.deserialize_fmu_state)(c, std::ptr::null(), 0, &mut state),
                (api.get_directional_derivative)(c, &v, 1, &v, 1, &real, &mut real),
                (api.set_real_input_derivatives)(c, &v, 1, &int, &real),
                (api.get_real_output_derivatives)(c, &v, 1, &int, &mut real),
                (api.do_step)(c, 0.0, 0.1, fmi2True),
                (api.cancel_step)(c),
                (api.get_status)(c, fmi2StatusKind::fmi2DoStepStatus, &mut status),
                (api.get_real_status)(c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut real),
                (api.get_integer_status)(c, fmi2StatusKind::fmi2DoStepStatus, &mut int),
                (api.get_boolean_status)(c, fmi2StatusKind::fmi2Terminated, &mut boolean),
                (api.get_string_status)(c, fmi2StatusKind::fmi2PendingStatus, &mut string),
            ];
            assert!(statuses.iter().all(|&s| s == ERROR), "{statuses:?}");
            (api.free_instance)(c); // no crash, nothing freed
        }
    }
    assert!(not_an_instance.iter().all(|w| *w == 0));
}

#[test]
fn instantiate_rejects_bad_arguments_with_a_log_line() {
    let guid = guid();
    // Each case spoils one argument of a good call.
    let check = |spoil: &dyn Fn(&mut InstantiateOptions<'_>), needle: &str| {
        let mut options = InstantiateOptions::new(&guid);
        spoil(&mut options);
        let (fmu, log) = instantiate_with(api(), &options);
        assert!(fmu.is_none(), "instantiated despite: {needle}");
        assert!(
            logged(&log, ERROR, &["fmi2Instantiate", needle]),
            "no '{needle}' in {log:#?}"
        );
    };
    check(&|o| o.guid = Some("{not-the-guid}"), "GUID mismatch");
    check(&|o| o.guid = None, "fmuGUID is NULL");
    check(
        &|o| o.fmu_type = fmi2Type::fmi2ModelExchange,
        "Co-Simulation",
    );
    check(&|o| o.fmu_type = fmi2Type(7), "fmuType 7");
    check(&|o| o.name = None, "instanceName");
    check(&|o| o.name = Some(""), "instanceName");
    check(
        &|o| o.resource_location = Some("http://example.org/r"),
        "scheme 'http'",
    );
    check(&|o| o.resource_location = Some("resources"), "no scheme");
    check(&|o| o.resource_location = Some(""), "empty");
    // NULL callbacks: nothing to log with, just NULL.
    let name = c"x";
    let g = std::ffi::CString::new(guid.clone()).unwrap();
    let c = unsafe {
        (api().instantiate)(
            name.as_ptr(),
            fmi2Type::fmi2CoSimulation,
            g.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            fmi2False,
            fmi2False,
        )
    };
    assert!(c.is_null());
}

#[test]
fn null_logger_and_null_resources_are_accepted() {
    let guid = guid();
    let options = InstantiateOptions {
        with_logger: false,
        resource_location: None,
        ..InstantiateOptions::new(&guid)
    };
    let (fmu, _) = instantiate_with(api(), &options);
    let fmu = fmu.expect("a NULL logger is allowed");
    // Errors are simply not reported anywhere, and nothing crashes.
    assert_eq!(fmu.step(0.0, 0.1), ERROR);
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 0.1), OK);
}

/// Brings a fresh instance into `phase` (`state` receives an FMU state taken in stepComplete).
fn fmu_in(phase: Phase, state: &mut fmi2FMUstate) -> Fmu {
    let fmu = new_fmu();
    let initialize = |fmu: &Fmu| {
        fmu.initialize();
        fmu.get_state()
    };
    let failing_step = |fmu: &Fmu, code: i32, expected: fmi2Status| {
        let saved = initialize(fmu);
        assert_eq!(fmu.set_integer(vr::integer::fault, code), OK);
        assert_eq!(fmu.step(0.0, 0.1), expected);
        saved
    };
    match phase {
        Phase::Instantiated => {}
        Phase::InitializationMode => {
            assert_eq!(fmu.setup(0.0, None), OK);
            assert_eq!(fmu.enter(), OK);
        }
        Phase::StepComplete => *state = initialize(&fmu),
        Phase::StepFailed => *state = failing_step(&fmu, fault::DISCARD, DISCARD),
        Phase::Terminated => {
            *state = initialize(&fmu);
            assert_eq!(fmu.terminate(), OK);
        }
        Phase::Error => *state = failing_step(&fmu, fault::ERROR, ERROR),
        Phase::Fatal => *state = failing_step(&fmu, fault::PANIC, FATAL),
        Phase::StepInProgress | Phase::StepCanceled => unreachable!("never entered"),
    }
    fmu.messages();
    fmu
}

/// Calls `function` with well-formed arguments.
fn call(fmu: &Fmu, function: FmiFunction, state: fmi2FMUstate) -> fmi2Status {
    let api = fmu.api;
    let c = fmu.c;
    let mut real = 0.0;
    let mut int = 0;
    let mut boolean = 0;
    let mut string: fmi2String = std::ptr::null();
    let mut status = OK;
    let mut size = 0usize;
    let label = c"x";
    let label_ptr = label.as_ptr();
    unsafe {
        match function {
            FmiFunction::SetDebugLogging => {
                (api.set_debug_logging)(c, fmi2True, 0, std::ptr::null())
            }
            FmiFunction::FreeInstance => unreachable!("tested separately"),
            FmiFunction::SetupExperiment => {
                (api.setup_experiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0)
            }
            FmiFunction::EnterInitializationMode => (api.enter_initialization_mode)(c),
            FmiFunction::ExitInitializationMode => (api.exit_initialization_mode)(c),
            FmiFunction::Terminate => (api.terminate)(c),
            FmiFunction::Reset => (api.reset)(c),
            FmiFunction::GetReal => (api.get_real)(c, &vr::real::k, 1, &mut real),
            FmiFunction::GetInteger => (api.get_integer)(c, &vr::integer::steps, 1, &mut int),
            FmiFunction::GetBoolean => {
                (api.get_boolean)(c, &vr::boolean::saturated, 1, &mut boolean)
            }
            FmiFunction::GetString => (api.get_string)(c, &vr::string::label, 1, &mut string),
            FmiFunction::SetReal => (api.set_real)(c, &vr::real::u, 1, &real),
            FmiFunction::SetInteger => (api.set_integer)(c, &vr::integer::fault, 1, &int),
            FmiFunction::SetBoolean => (api.set_boolean)(c, &vr::boolean::clamp, 1, &boolean),
            FmiFunction::SetString => (api.set_string)(c, &vr::string::label, 1, &label_ptr),
            FmiFunction::GetFMUstate => {
                let mut fresh = std::ptr::null_mut();
                (api.get_fmu_state)(c, &mut fresh)
            }
            FmiFunction::SetFMUstate => (api.set_fmu_state)(c, state),
            FmiFunction::FreeFMUstate => {
                let mut nothing = std::ptr::null_mut();
                (api.free_fmu_state)(c, &mut nothing)
            }
            FmiFunction::SerializedFMUstateSize => {
                (api.serialized_fmu_state_size)(c, state, &mut size)
            }
            FmiFunction::SerializeFMUstate => {
                let mut buffer = [0u8; 8];
                (api.serialize_fmu_state)(c, state, buffer.as_mut_ptr().cast(), buffer.len())
            }
            FmiFunction::DeSerializeFMUstate => {
                let bytes = [0u8; 8];
                let mut out = std::ptr::null_mut();
                (api.deserialize_fmu_state)(c, bytes.as_ptr().cast(), bytes.len(), &mut out)
            }
            FmiFunction::GetDirectionalDerivative => (api.get_directional_derivative)(
                c,
                &vr::real::y,
                1,
                &vr::real::u,
                1,
                &1.0,
                &mut real,
            ),
            FmiFunction::SetRealInputDerivatives => {
                (api.set_real_input_derivatives)(c, &vr::real::u, 1, &1, &1.0)
            }
            FmiFunction::GetRealOutputDerivatives => {
                (api.get_real_output_derivatives)(c, &vr::real::y, 1, &1, &mut real)
            }
            FmiFunction::DoStep => (api.do_step)(c, 0.0, 0.1, fmi2True),
            FmiFunction::CancelStep => (api.cancel_step)(c),
            FmiFunction::GetStatus => {
                (api.get_status)(c, fmi2StatusKind::fmi2DoStepStatus, &mut status)
            }
            FmiFunction::GetRealStatus => {
                (api.get_real_status)(c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut real)
            }
            FmiFunction::GetIntegerStatus => {
                (api.get_integer_status)(c, fmi2StatusKind::fmi2DoStepStatus, &mut int)
            }
            FmiFunction::GetBooleanStatus => {
                (api.get_boolean_status)(c, fmi2StatusKind::fmi2Terminated, &mut boolean)
            }
            FmiFunction::GetStringStatus => {
                (api.get_string_status)(c, fmi2StatusKind::fmi2PendingStatus, &mut string)
            }
        }
    }
}

const REACHABLE: [Phase; 7] = [
    Phase::Instantiated,
    Phase::InitializationMode,
    Phase::StepComplete,
    Phase::StepFailed,
    Phase::Terminated,
    Phase::Error,
    Phase::Fatal,
];

#[test]
fn every_illegal_call_sequence_is_an_error_with_a_log_line() {
    let mut cases = 0;
    for phase in REACHABLE {
        let mut state = std::ptr::null_mut();
        let fmu = fmu_in(phase, &mut state);
        for function in FmiFunction::ALL {
            if function == FmiFunction::FreeInstance || function.is_allowed_in(phase) {
                continue;
            }
            let status = call(&fmu, function, state);
            assert_eq!(status, ERROR, "{} in {phase}", function.name());
            let records = fmu.messages();
            assert!(
                logged(
                    &records,
                    ERROR,
                    &[function.name(), "illegal call sequence", phase.name()]
                ),
                "{} in {phase}: {records:#?}",
                function.name()
            );
            cases += 1;
        }
        // The rejected calls changed nothing: the phase's own next step still works.
        match phase {
            Phase::Instantiated => fmu.initialize(),
            Phase::InitializationMode => assert_eq!(fmu.exit(), OK),
            Phase::StepComplete => assert_eq!(fmu.step(0.0, 0.1), OK),
            Phase::Fatal => {}
            _ => assert_eq!(fmu.reset(), OK),
        }
        if !state.is_null() && phase != Phase::Fatal {
            assert_eq!(fmu.free_state(&mut state), OK);
        }
    }
    // 31 instance functions minus the allowed ones, summed over the seven phases.
    let expected: usize = REACHABLE
        .iter()
        .map(|p| {
            FmiFunction::ALL
                .iter()
                .filter(|f| **f != FmiFunction::FreeInstance && !f.is_allowed_in(*p))
                .count()
        })
        .sum();
    assert_eq!(cases, expected);
    // 30 functions (FreeInstance aside) x 7 phases = 210 pairs, of which 113 are allowed.
    assert_eq!(cases, 97);
}

#[test]
fn free_instance_is_accepted_in_every_reachable_phase() {
    for phase in REACHABLE {
        let mut state = std::ptr::null_mut();
        let fmu = fmu_in(phase, &mut state);
        drop(fmu); // fmi2FreeInstance; the state box leaks on purpose in Fatal (no call allowed)
    }
}

#[test]
fn unknown_and_wrong_type_value_references() {
    let fmu = initialized_fmu();
    assert_eq!(fmu.get_real(999).0, ERROR);
    assert_logged(
        &fmu,
        ERROR,
        &["fmi2GetReal", "unknown Real value reference 999"],
    );
    assert_eq!(fmu.set_real(999, 1.0), ERROR);
    assert_logged(&fmu, ERROR, &["fmi2SetReal", "999"]);
    // String value reference 2 does not exist, but Real 2 ('tau') does: the log says so.
    assert_eq!(fmu.get_string(2).0, ERROR);
    assert_logged(
        &fmu,
        ERROR,
        &[
            "unknown String value reference 2",
            "Real variable 'tau'",
            "wrong type",
        ],
    );
    assert_eq!(fmu.set_boolean(5, true), ERROR);
    assert_logged(&fmu, ERROR, &["fmi2SetBoolean", "Real variable 'y'"]);
    assert_eq!(fmu.get_integer(7).0, ERROR);
    assert_logged(&fmu, ERROR, &["fmi2GetInteger", "Real variable 'y_dot'"]);
}

#[test]
fn set_permissions_follow_causality_variability_and_phase() {
    let fmu = new_fmu();
    let rejected = |status: fmi2Status, needle: &str| {
        assert_eq!(status, ERROR, "{needle}");
        assert_logged(&fmu, ERROR, &[needle]);
    };
    // Outputs (initial=calculated), constants, calculated parameters, the independent variable:
    // never, in any phase where setters run.
    for stage in 0..3 {
        rejected(fmu.set_real(vr::real::y, 1.0), "'y'");
        rejected(fmu.set_integer(vr::integer::version, 2), "'version'");
        rejected(fmu.set_real(vr::real::k_db, 1.0), "'k_db'");
        rejected(fmu.set_real(vr::real::time, 1.0), "'time'");
        rejected(fmu.set_boolean(vr::boolean::saturated, true), "'saturated'");
        rejected(fmu.set_string(vr::string::summary, "x"), "'summary'");
        match stage {
            0 => {
                assert_eq!(
                    fmu.set_real(vr::real::k, 4.0),
                    OK,
                    "fixed parameter before initialization"
                );
                assert_eq!(fmu.setup(0.0, None), OK);
                assert_eq!(fmu.enter(), OK);
            }
            1 => {
                assert_eq!(
                    fmu.set_real(vr::real::y0, 0.0),
                    OK,
                    "fixed parameter during initialization"
                );
                assert_eq!(fmu.exit(), OK);
            }
            _ => {}
        }
    }
    // After initialization: fixed parameters are frozen, tunable ones and inputs are not.
    rejected(fmu.set_real(vr::real::k, 5.0), "'k'");
    rejected(fmu.set_boolean(vr::boolean::clamp, true), "'clamp'");
    rejected(fmu.set_string(vr::string::label, "x"), "'label'");
    assert_eq!(fmu.real(vr::real::k), 4.0);
    assert_eq!(fmu.set_real(vr::real::tau, 2.0), OK);
    assert_eq!(fmu.set_real(vr::real::u, 2.0), OK);
    assert_eq!(fmu.step(0.0, 0.5), OK);
    assert_eq!(fmu.real(vr::real::y), expected_y(4.0, 2.0, 2.0, 0.5, 1));
}

#[test]
fn nan_and_infinite_sets_reach_the_model_and_are_rejected_without_harm() {
    let fmu = initialized_fmu();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -f64::NAN] {
        assert_eq!(fmu.set_real(vr::real::u, bad), ERROR);
        assert_logged(&fmu, ERROR, &["fmi2SetReal", "u =", "finite"]);
        assert_eq!(fmu.set_real(vr::real::tau, bad), ERROR);
        fmu.messages();
    }
    // Out-of-range value (tau has min 1e-3): rejected by the same helper.
    assert_eq!(fmu.set_real(vr::real::tau, 0.0), ERROR);
    assert_logged(&fmu, ERROR, &["tau", "below min"]);
    assert_eq!(fmu.set_integer(vr::integer::fault, 99), ERROR);
    // The instance is unharmed: values are as before, and stepping works.
    assert_eq!(fmu.real(vr::real::u), 1.0);
    assert_eq!(fmu.step(0.0, 0.1), OK);
    assert_eq!(fmu.real(vr::real::y), expected_y(2.0, 1.0, 0.5, 0.1, 1));
}

#[test]
fn integers_outside_their_declared_range_are_rejected_by_the_glue() {
    // `fault` is declared 0..=5; the test model stores whatever it is given, so a refusal can
    // only come from the glue.
    let fmu = initialized_fmu();
    for (bad, needle) in [
        (6, "fault = 6 rejected: above max = 5"),
        (-1, "fault = -1 rejected: below min = 0"),
        (i32::MAX, "above max = 5"),
        (i32::MIN, "below min = 0"),
    ] {
        assert_eq!(fmu.set_integer(vr::integer::fault, bad), ERROR, "{bad}");
        assert_logged(&fmu, ERROR, &["fmi2SetInteger", needle]);
        assert_eq!(
            fmu.get_integer(vr::integer::fault),
            (OK, fault::NONE),
            "{bad} not stored"
        );
    }
    // The bounds themselves are accepted.
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::NONE), OK);
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::WARNING), OK);
    assert_eq!(fmu.get_integer(vr::integer::fault), (OK, fault::WARNING));
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::NONE), OK);
    assert_eq!(fmu.step(0.0, 0.1), OK);
}

#[test]
fn communication_point_and_step_size_checks() {
    let fmu = initialized_fmu();
    assert_eq!(fmu.step(0.0, 0.1), OK);
    for (t, h, needle) in [
        (0.05, 0.1, "not the end of the previous step"),
        (0.0, 0.1, "not the end of the previous step"),
        (0.2, 0.1, "not the end of the previous step"),
        (f64::NAN, 0.1, "currentCommunicationPoint"),
        (0.1, 0.0, "positive and finite"),
        (0.1, -0.1, "positive and finite"),
        (0.1, f64::NAN, "positive and finite"),
        (0.1, f64::INFINITY, "positive and finite"),
    ] {
        assert_eq!(fmu.step(t, h), ERROR, "t={t} h={h}");
        assert_logged(&fmu, ERROR, &["fmi2DoStep", needle]);
    }
    // Within the tolerance (relative 1e-9): accepted; the rejected calls changed nothing.
    assert_eq!(fmu.step(0.1 + 1e-11, 0.1), OK, "{:?}", fmu.lines());
    assert_eq!(fmu.get_integer(vr::integer::steps), (OK, 2));
    // A master summing 0.1 ten times drifts from 1.0 by ~1e-16: still accepted.
    let mut t = 0.2 + 1e-11;
    for _ in 0..8 {
        assert_eq!(fmu.step(t, 0.1), OK);
        t += 0.1;
    }
}

#[test]
fn steps_past_stop_time_are_rejected() {
    let fmu = new_fmu();
    assert_eq!(fmu.setup(0.0, Some(0.3)), OK);
    assert_eq!(fmu.enter(), OK);
    assert_eq!(fmu.exit(), OK);
    assert_eq!(fmu.step(0.0, 0.2), OK);
    assert_eq!(fmu.step(0.2, 0.2), ERROR);
    assert_logged(&fmu, ERROR, &["past stopTime"]);
    assert_eq!(
        fmu.step(0.2, 0.1),
        OK,
        "ending exactly at stopTime (0.2 + 0.1 != 0.3 in binary) is fine"
    );
}

#[test]
fn setup_experiment_checks_its_arguments() {
    let fmu = new_fmu();
    assert_eq!(fmu.setup(f64::NAN, None), ERROR);
    assert_eq!(fmu.setup(1.0, Some(0.5)), ERROR);
    assert_logged(&fmu, ERROR, &["stopTime"]);
    let bad_tolerance =
        unsafe { (fmu.api.setup_experiment)(fmu.c, fmi2True, -1.0, 0.0, fmi2False, 0.0) };
    assert_eq!(bad_tolerance, ERROR);
    assert_eq!(fmu.setup(2.0, Some(3.0)), OK);
    assert_eq!(fmu.enter(), OK);
    assert_eq!(fmu.exit(), OK);
    assert_eq!(fmu.step(0.0, 0.1), ERROR, "time starts at startTime");
    assert_eq!(fmu.step(2.0, 0.1), OK);
}

#[test]
fn panic_in_the_model_is_fatal_and_logged() {
    let fmu = initialized_fmu();
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::PANIC), OK);
    assert_eq!(fmu.step(0.0, 0.1), FATAL);
    assert_logged(
        &fmu,
        FATAL,
        &["fmi2DoStep", "panicked", "injected panic at t = 0"],
    );
    assert_eq!(fmu.get_real(vr::real::y).0, ERROR);
    assert_logged(&fmu, ERROR, &["fmi2GetReal", "state fatal"]);
    assert_eq!(fmu.reset(), ERROR, "no recovery from fatal");
}

#[test]
fn model_error_enters_the_error_state_and_reset_recovers() {
    let fmu = initialized_fmu();
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::ERROR), OK);
    assert_eq!(fmu.step(0.0, 0.1), ERROR);
    assert_logged(&fmu, ERROR, &["fmi2DoStep", "injected error"]);
    assert_eq!(fmu.step(0.0, 0.1), ERROR);
    assert_logged(&fmu, ERROR, &["illegal call sequence", "state error"]);
    assert_eq!(
        fmu.get_integer(vr::integer::fault),
        (OK, fault::ERROR),
        "values stay readable for debugging"
    );
    assert_eq!(fmu.reset(), OK);
    fmu.initialize();
    assert_eq!(
        fmu.get_integer(vr::integer::fault),
        (OK, fault::NONE),
        "reset restores start values"
    );
    assert_eq!(fmu.step(0.0, 0.1), OK);
}

#[test]
fn discard_and_terminate_requests_and_status_queries() {
    // Discard: the step is not made; the master can ask when the last good time was.
    let fmu = initialized_fmu();
    assert_eq!(fmu.step(0.0, 0.1), OK);
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::DISCARD), OK);
    assert_eq!(fmu.step(0.1, 0.1), DISCARD);
    // Discard messages are for debug mode only (FMI 2.0 section 2.1.3).
    assert!(fmu.messages().is_empty());
    let (status, last) = fmu.real_status(fmi2StatusKind::fmi2LastSuccessfulTime);
    assert_eq!(status, OK);
    assert!((last - 0.1).abs() < 1e-15, "{last}");
    assert_eq!(
        fmu.boolean_status(fmi2StatusKind::fmi2Terminated),
        (OK, false)
    );
    assert_eq!(fmu.terminate(), OK, "terminate is allowed in stepFailed");
    assert_eq!(fmu.reset(), OK);
    fmu.initialize();
    assert_eq!(fmu.set_debug_logging(true, &["logStatusDiscard"]), OK);
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::DISCARD), OK);
    assert_eq!(fmu.step(0.0, 0.1), DISCARD);
    assert_logged(&fmu, DISCARD, &["fmi2DoStep", "injected discard at t = 0"]);

    // Terminate request: the step is made, then the model asks to stop.
    let fmu = initialized_fmu();
    assert_eq!(fmu.set_debug_logging(true, &["logStatusDiscard"]), OK);
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::TERMINATE), OK);
    assert_eq!(fmu.step(0.0, 0.25), DISCARD);
    assert_logged(
        &fmu,
        DISCARD,
        &[
            "fmi2DoStep",
            "asks to terminate at t = 0.25",
            "injected end of simulation",
        ],
    );
    assert_eq!(
        fmu.boolean_status(fmi2StatusKind::fmi2Terminated),
        (OK, true)
    );
    assert_eq!(
        fmu.real_status(fmi2StatusKind::fmi2LastSuccessfulTime),
        (OK, 0.25)
    );
    assert_eq!(fmu.get_integer(vr::integer::steps), (OK, 1));

    // Kinds that a getter does not answer, and the asynchronous ones: fmi2Discard with a line.
    let mut status = OK;
    let mut int = 0;
    let mut text: fmi2String = std::ptr::null();
    unsafe {
        assert_eq!(
            (fmu.api.get_status)(fmu.c, fmi2StatusKind::fmi2DoStepStatus, &mut status),
            DISCARD
        );
        assert_eq!(
            (fmu.api.get_string_status)(fmu.c, fmi2StatusKind::fmi2PendingStatus, &mut text),
            DISCARD
        );
        assert_eq!(
            (fmu.api.get_integer_status)(fmu.c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut int),
            DISCARD
        );
    }
    assert_eq!(fmu.real_status(fmi2StatusKind::fmi2Terminated).0, DISCARD);
    assert_eq!(fmu.boolean_status(fmi2StatusKind(42)).0, DISCARD);
    assert_eq!(fmu.set_debug_logging(true, &[]), OK);
    assert_eq!(
        fmu.real_status(fmi2StatusKind::fmi2PendingStatus).0,
        DISCARD
    );
    assert_logged(
        &fmu,
        DISCARD,
        &["fmi2GetRealStatus", "fmi2PendingStatus", "not available"],
    );
}

#[test]
fn warnings_are_returned_and_logged() {
    let fmu = initialized_fmu();
    assert_eq!(fmu.set_integer(vr::integer::fault, fault::WARNING), OK);
    assert_eq!(fmu.step(0.0, 0.1), WARNING);
    let records = fmu.messages();
    assert!(
        records
            .iter()
            .any(|r| r.status == WARNING && r.category == "logStatusWarning"),
        "{records:#?}"
    );
    assert_eq!(
        fmu.step(0.1, 0.1),
        WARNING,
        "the step was made, time advanced"
    );
}

#[test]
fn unsupported_capabilities_are_errors_with_a_log_line() {
    let fmu = initialized_fmu();
    for function in [
        FmiFunction::GetDirectionalDerivative,
        FmiFunction::SetRealInputDerivatives,
        FmiFunction::GetRealOutputDerivatives,
    ] {
        assert_eq!(call(&fmu, function, std::ptr::null_mut()), ERROR);
        assert_logged(&fmu, ERROR, &[function.name(), "not supported"]);
    }
    assert_eq!(
        call(&fmu, FmiFunction::CancelStep, std::ptr::null_mut()),
        ERROR
    );
    assert_logged(&fmu, ERROR, &["fmi2CancelStep", "illegal call sequence"]);
    assert_eq!(fmu.step(0.0, 0.1), OK);
}

#[test]
fn debug_logging_categories_are_honoured() {
    let fmu = new_fmu();
    assert!(fmu.messages().is_empty(), "logging off: no debug messages");
    assert_eq!(fmu.set_debug_logging(true, &["logNoSuchCategory"]), ERROR);
    assert_logged(&fmu, ERROR, &["unknown log category 'logNoSuchCategory'"]);
    assert_eq!(fmu.set_debug_logging(true, &["logCalls"]), OK);
    fmu.initialize();
    let records = fmu.messages();
    assert!(
        records
            .iter()
            .any(|r| r.category == "logCalls" && r.message.contains("fmi2SetupExperiment"))
    );
    assert!(
        records.iter().all(|r| r.category == "logCalls"),
        "{records:#?}"
    );
    assert_eq!(
        fmu.set_debug_logging(true, &["logModel"]),
        OK,
        "model categories are declared too"
    );
    assert_eq!(fmu.set_debug_logging(true, &["logAll"]), OK);
    assert_eq!(fmu.step(0.0, 0.1), OK);
    assert!(fmu.messages().iter().any(|r| r.category == "logCalls"));
    assert_eq!(fmu.set_debug_logging(false, &[]), OK);
    assert_eq!(fmu.step(0.1, 0.1), OK);
    assert!(fmu.messages().is_empty());
    // Errors are logged even with debug logging off.
    assert_eq!(fmu.step(0.0, 0.1), ERROR);
    assert_logged(&fmu, ERROR, &["fmi2DoStep"]);
}

#[test]
fn logging_on_at_instantiation_shows_model_messages() {
    let guid = guid();
    let (fmu, log) = instantiate_with(
        api(),
        &InstantiateOptions {
            logging_on: true,
            ..InstantiateOptions::new(&guid)
        },
    );
    let fmu = fmu.unwrap();
    assert!(
        log.iter()
            .any(|r| r.category == "logModel" && r.message.contains("resources at Some(\"/tmp\")")),
        "{log:#?}"
    );
    fmu.initialize();
    assert!(
        fmu.messages()
            .iter()
            .any(|r| r.category == "logModel" && r.message.contains("initialized"))
    );
}

#[test]
fn get_string_pointers_stay_valid_until_the_next_call() {
    let fmu = initialized_fmu();
    let vrs = [vr::string::label, vr::string::summary];
    let mut values: [fmi2String; 2] = [std::ptr::null(); 2];
    assert_eq!(
        unsafe { (fmu.api.get_string)(fmu.c, vrs.as_ptr(), 2, values.as_mut_ptr()) },
        OK
    );
    assert_eq!(fmu.step(0.0, 0.1), OK);
    let read = |p: fmi2String| {
        unsafe { std::ffi::CStr::from_ptr(p) }
            .to_str()
            .unwrap()
            .to_owned()
    };
    assert_eq!(read(values[0]), "first order");
    assert_eq!(read(values[1]), "first order: 0 steps");
}

fn run_steps(fmu: &Fmu, from: usize, to: usize, h: f64) -> Vec<u64> {
    (from..to)
        .map(|n| {
            assert_eq!(fmu.set_real(vr::real::u, (n as f64 * 0.37).sin()), OK);
            assert_eq!(fmu.step(n as f64 * h, h), OK);
            fmu.real(vr::real::y).to_bits()
        })
        .collect()
}

#[test]
fn fmu_state_get_set_round_trips_exactly() {
    let fmu = initialized_fmu();
    let h = 0.01;
    run_steps(&fmu, 0, 20, h);
    let mut state = fmu.get_state();
    let first = run_steps(&fmu, 20, 60, h);
    assert_eq!(fmu.set_state(state), OK);
    assert_eq!(fmu.get_integer(vr::integer::steps), (OK, 20));
    let again = run_steps(&fmu, 20, 60, h);
    assert_eq!(first, again);
    // fmi2GetFMUstate into an existing state reuses it (same pointer, new content).
    let before = state;
    assert_eq!(unsafe { (fmu.api.get_fmu_state)(fmu.c, &mut state) }, OK);
    assert_eq!(state, before);
    assert_eq!(fmu.set_state(state), OK);
    assert_eq!(fmu.get_integer(vr::integer::steps), (OK, 60));
    assert_eq!(fmu.free_state(&mut state), OK);
    assert!(state.is_null());
    assert_eq!(fmu.free_state(&mut state), OK, "freeing NULL is a no-op");
}

#[test]
fn fmu_state_restores_the_phase_too() {
    let fmu = new_fmu();
    let mut early = fmu.get_state(); // instantiated
    fmu.initialize();
    assert_eq!(fmu.set_state(early), OK);
    assert_eq!(fmu.step(0.0, 0.1), ERROR, "back in instantiated");
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 0.1), OK);
    assert_eq!(fmu.free_state(&mut early), OK);
}

#[test]
fn serialized_state_round_trips_exactly_across_instances() {
    let a = initialized_fmu();
    let h = 0.02;
    run_steps(&a, 0, 25, h);
    let mut state = a.get_state();
    let bytes = a.serialize(state);
    assert_eq!(&bytes[..8], b"FMI2RSST");
    let expected = run_steps(&a, 25, 75, h);

    // Another instance, started differently, continues identically from the blob.
    let b = new_fmu();
    assert_eq!(b.set_real(vr::real::k, 9.0), OK);
    let (status, mut restored) = b.deserialize(&bytes);
    assert_eq!(status, OK, "{:?}", b.lines());
    assert_eq!(
        b.serialize(restored),
        bytes,
        "re-serialization is byte-identical"
    );
    assert_eq!(b.set_state(restored), OK);
    assert_eq!(b.real(vr::real::k), 2.0);
    assert_eq!(run_steps(&b, 25, 75, h), expected);

    // Deserializing into an existing state reuses it.
    let before = restored;
    assert_eq!(
        unsafe {
            (b.api.deserialize_fmu_state)(b.c, bytes.as_ptr().cast(), bytes.len(), &mut restored)
        },
        OK
    );
    assert_eq!(restored, before);
    assert_eq!(b.free_state(&mut restored), OK);
    assert_eq!(a.free_state(&mut state), OK);
}

#[test]
fn bad_serialized_states_are_rejected() {
    let fmu = initialized_fmu();
    let mut state = fmu.get_state();
    let bytes = fmu.serialize(state);
    let reject = |blob: &[u8], needle: &str| {
        let (status, out) = fmu.deserialize(blob);
        assert_eq!(status, ERROR, "{needle}");
        assert!(out.is_null());
        assert_logged(&fmu, ERROR, &["fmi2DeSerializeFMUstate", needle]);
    };
    let mut version = bytes.clone();
    version[8] = 9;
    reject(&version, "format version 9");
    let mut guid = bytes.clone();
    guid[12] = if guid[12] == b'0' { b'1' } else { b'0' };
    reject(&guid, "GUID");
    reject(&bytes[..bytes.len() - 3], "size");
    reject(&bytes[..20], "shorter");
    let mut payload = bytes.clone();
    let last = payload.len() - 1;
    payload[last] ^= 1;
    reject(&payload, "checksum");
    // Serialize with a wrong size.
    let mut buffer = vec![0u8; bytes.len() + 1];
    let status = unsafe {
        (fmu.api.serialize_fmu_state)(fmu.c, state, buffer.as_mut_ptr().cast(), buffer.len())
    };
    assert_eq!(status, ERROR);
    assert_logged(
        &fmu,
        ERROR,
        &[
            "fmi2SerializeFMUstate",
            "differs from fmi2SerializedFMUstateSize",
        ],
    );
    // A state pointer that is not a state.
    let mut fake = [0u64; 8];
    assert_eq!(fmu.set_state(fake.as_mut_ptr().cast()), ERROR);
    assert_eq!(fmu.free_state(&mut state), OK);
}

#[test]
fn reset_returns_to_start_values() {
    let fmu = new_fmu();
    assert_eq!(fmu.set_real(vr::real::k, 7.0), OK);
    assert_eq!(fmu.set_debug_logging(true, &["logCalls"]), OK);
    fmu.initialize();
    run_steps(&fmu, 0, 10, 0.1);
    assert_eq!(fmu.reset(), OK);
    fmu.messages();
    fmu.initialize();
    assert!(
        fmu.messages().is_empty(),
        "logging settings are back to those of fmi2Instantiate"
    );
    assert_eq!(fmu.real(vr::real::k), 2.0);
    assert_eq!(fmu.real(vr::real::y), 0.0);
    assert_eq!(fmu.get_integer(vr::integer::steps), (OK, 0));
    let fresh = initialized_fmu();
    assert_eq!(run_steps(&fmu, 0, 10, 0.1), run_steps(&fresh, 0, 10, 0.1));
}

fn scenario(fmu: &Fmu, k: f64) -> Vec<u64> {
    assert_eq!(fmu.set_real(vr::real::k, k), OK);
    fmu.initialize();
    let mut trace = run_steps(fmu, 0, 400, 0.005);
    let mut state = fmu.get_state();
    let bytes = fmu.serialize(state);
    trace.extend(run_steps(fmu, 400, 500, 0.005));
    let (status, mut restored) = fmu.deserialize(&bytes);
    assert_eq!(status, OK);
    assert_eq!(fmu.set_state(restored), OK);
    trace.extend(run_steps(fmu, 400, 500, 0.005));
    assert_eq!(fmu.free_state(&mut state), OK);
    assert_eq!(fmu.free_state(&mut restored), OK);
    trace
}

#[test]
fn eight_instances_in_eight_threads_match_sequential_runs() {
    let gains: Vec<f64> = (0..8).map(|i| 0.5 + i as f64).collect();
    let sequential: Vec<Vec<u64>> = gains.iter().map(|k| scenario(&new_fmu(), *k)).collect();
    let guid = guid();
    let handles: Vec<_> = gains
        .iter()
        .enumerate()
        .map(|(i, k)| {
            let name = format!("thread{i}");
            let guid = guid.clone();
            let k = *k;
            std::thread::spawn(move || {
                let options = InstantiateOptions {
                    name: Some(&name),
                    ..InstantiateOptions::new(&guid)
                };
                let fmu = instantiate_with(api(), &options).0.expect("instantiate");
                let trace = scenario(&fmu, k);
                // This instance's logger saw only this instance.
                assert_eq!(fmu.step(0.0, 0.1), ERROR);
                let records = fmu.messages();
                assert!(!records.is_empty() && records.iter().all(|r| r.instance == name));
                trace
            })
        })
        .collect();
    for (i, handle) in handles.into_iter().enumerate() {
        assert_eq!(
            handle.join().expect("thread"),
            sequential[i],
            "instance {i}"
        );
    }
    assert_ne!(sequential[0], sequential[1], "the instances really differ");
}

/// A second model type in the same process, driven through the generic shims directly (only
/// one model per binary can own the `fmi2*` symbol names): it needs resources and a constant
/// step, and cannot save its state.
mod fixed_step {
    use super::*;
    use fmi2_export::exports;
    use fmi2_export::{
        Capabilities, Context, FmuError, FmuModel, InstantiateContext, StepOutcome, Variable,
    };
    use serde::{Deserialize, Serialize};

    static VARIABLES: &[Variable] = &[
        Variable::real("x", 0).output(),
        Variable::string("data", 0).output(),
    ];
    static INFO: ModelInfo = ModelInfo {
        requires_resources: true,
        capabilities: Capabilities {
            can_handle_variable_communication_step_size: false,
            can_get_and_set_fmu_state: false,
            can_serialize_fmu_state: false,
        },
        ..ModelInfo::new(
            "FixedStep",
            "FixedStep",
            "needs resources/data.txt and a constant step",
            VARIABLES,
        )
    };

    #[derive(Clone, Serialize, Deserialize)]
    struct FixedStep {
        data: String,
        x: f64,
    }

    impl FmuModel for FixedStep {
        fn model_info() -> &'static ModelInfo {
            &INFO
        }
        fn instantiate(ctx: &InstantiateContext<'_>) -> Result<Self, FmuError> {
            let path = ctx.resource_path("data.txt")?;
            let data = std::fs::read_to_string(&path)
                .map_err(|e| FmuError::error(format!("cannot read {}: {e}", path.display())))?;
            Ok(FixedStep { data, x: 0.0 })
        }
        fn do_step(&mut self, _: &Context<'_>, _: f64, h: f64) -> Result<StepOutcome, FmuError> {
            self.x += h;
            Ok(StepOutcome::Complete)
        }
        fn get_real(&self, _: u32) -> Result<f64, FmuError> {
            Ok(self.x)
        }
        fn set_real(&mut self, vr: u32, _: f64) -> Result<(), FmuError> {
            Err(FmuError::unknown_value_reference("Real", vr))
        }
        fn get_string(&self, _: u32) -> Result<String, FmuError> {
            Ok(self.data.clone())
        }
    }

    fn percent_encode(path: &std::path::Path) -> String {
        use std::os::unix::ffi::OsStrExt;
        path.as_os_str()
            .as_bytes()
            .iter()
            .map(|b| match b {
                b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => {
                    (*b as char).to_string()
                }
                _ => format!("%{b:02X}"),
            })
            .collect()
    }

    /// The generic shims in the shape of [`Fmi2Functions`], for this model.
    fn api() -> Fmi2Functions {
        unsafe extern "C" fn instantiate(
            a: fmi2String,
            b: fmi2Type,
            c: fmi2String,
            d: fmi2String,
            e: *const fmi2CallbackFunctions,
            f: fmi2Boolean,
            g: fmi2Boolean,
        ) -> fmi2Component {
            unsafe { exports::instantiate::<FixedStep>(a, b, c, d, e, f, g) }
        }
        unsafe extern "C" fn free_instance(c: fmi2Component) {
            unsafe { exports::free_instance::<FixedStep>(c) }
        }
        unsafe extern "C" fn setup(
            c: fmi2Component,
            a: fmi2Boolean,
            b: f64,
            s: f64,
            d: fmi2Boolean,
            e: f64,
        ) -> fmi2Status {
            unsafe { exports::setup_experiment::<FixedStep>(c, a, b, s, d, e) }
        }
        unsafe extern "C" fn enter(c: fmi2Component) -> fmi2Status {
            unsafe { exports::enter_initialization_mode::<FixedStep>(c) }
        }
        unsafe extern "C" fn exit(c: fmi2Component) -> fmi2Status {
            unsafe { exports::exit_initialization_mode::<FixedStep>(c) }
        }
        unsafe extern "C" fn do_step(
            c: fmi2Component,
            t: f64,
            h: f64,
            n: fmi2Boolean,
        ) -> fmi2Status {
            unsafe { exports::do_step::<FixedStep>(c, t, h, n) }
        }
        unsafe extern "C" fn get_string(
            c: fmi2Component,
            v: *const u32,
            n: usize,
            o: *mut fmi2String,
        ) -> fmi2Status {
            unsafe { exports::get_string::<FixedStep>(c, v, n, o) }
        }
        unsafe extern "C" fn get_fmu_state(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
            unsafe { exports::get_fmu_state::<FixedStep>(c, s) }
        }
        Fmi2Functions {
            instantiate,
            free_instance,
            setup_experiment: setup,
            enter_initialization_mode: enter,
            exit_initialization_mode: exit,
            do_step,
            get_string,
            get_fmu_state,
            ..super::api()
        }
    }

    #[test]
    fn resources_are_required_and_found_through_every_uri_form() {
        let guid = INFO.guid();
        let dir = tempfile::tempdir().unwrap();
        let resources = dir.path().join("my resources ä");
        std::fs::create_dir(&resources).unwrap();
        std::fs::write(resources.join("data.txt"), "payload").unwrap();
        let encoded = percent_encode(&resources);
        for uri in [
            format!("file://{encoded}"),
            format!("file://{encoded}/"),
            format!("file:{encoded}"),
            format!("file://localhost{encoded}/"),
        ] {
            let options = InstantiateOptions {
                resource_location: Some(&uri),
                ..InstantiateOptions::new(&guid)
            };
            let (fmu, log) = instantiate_with(api(), &options);
            let fmu = fmu.unwrap_or_else(|| panic!("{uri}: {log:#?}"));
            fmu.initialize();
            assert_eq!(fmu.get_string(0), (OK, "payload".to_owned()), "{uri}");
        }
        let check = |uri: Option<&str>, needle: &str| {
            let options = InstantiateOptions {
                resource_location: uri,
                ..InstantiateOptions::new(&guid)
            };
            let (fmu, log) = instantiate_with(api(), &options);
            assert!(fmu.is_none());
            assert!(
                logged(&log, ERROR, &["fmi2Instantiate", needle]),
                "{needle}: {log:#?}"
            );
        };
        check(None, "fmuResourceLocation is NULL");
        check(Some("file:///no/such/dir"), "does not exist");
        let empty = dir.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        check(
            Some(&format!("file://{}", percent_encode(&empty))),
            "data.txt",
        );
    }

    #[test]
    fn constant_step_and_no_state_capability_are_enforced() {
        let guid = INFO.guid();
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("data.txt"), "x").unwrap();
        let uri = format!("file://{}", percent_encode(dir.path()));
        let options = InstantiateOptions {
            resource_location: Some(&uri),
            ..InstantiateOptions::new(&guid)
        };
        let fmu = instantiate_with(api(), &options).0.unwrap();
        fmu.initialize();
        assert_eq!(fmu.step(0.0, 0.1), OK);
        assert_eq!(fmu.step(0.1, 0.2), ERROR);
        assert!(fmu.lines().iter().any(|l| l.contains("constant step")));
        assert_eq!(fmu.step(0.1, 0.1), OK);
        let mut state = std::ptr::null_mut();
        assert_eq!(unsafe { (fmu.api.get_fmu_state)(fmu.c, &mut state) }, ERROR);
        assert!(
            fmu.lines()
                .iter()
                .any(|l| l.contains("canGetAndSetFMUstate=false"))
        );

        // Handles of the other model type in this process are refused, in both directions.
        let first_order = initialized_fmu();
        assert_eq!(
            unsafe { (fmu.api.do_step)(first_order.c, 0.0, 0.1, fmi2True) },
            ERROR
        );
        assert_eq!(
            unsafe { (first_order.api.do_step)(fmu.c, 0.2, 0.1, fmi2True) },
            ERROR
        );
        assert_eq!(first_order.step(0.0, 0.1), OK);
        assert_eq!(fmu.step(0.2, 0.1), OK);
    }
}
