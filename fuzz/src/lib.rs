//! Shared parts of the fuzz targets (see `docs/reliability.md`, "Fuzzing").
//!
//! - [`cycle_csv`] and [`table_json`]: the two text parsers, with the invariants of what they
//!   accept checked;
//! - [`state_target`]: the FMU-state deserializer of one FMU's model type, fed raw blobs and
//!   fuzzed payloads wrapped in a consistent header (so that the fuzzer gets past the checksum);
//! - [`Driver`]: random FMI call sequences on the exported C functions of one FMU, inside a
//!   memory-safe envelope (valid pointers, or NULL with the length that makes it an error; arrays
//!   as long as their count), with an oracle: no call returns `fmi2Fatal` (a panic in the model),
//!   a call the FMI 2.0 state table forbids in the current state returns `fmi2Error` and changes
//!   nothing, Real values read back are finite, a restored state re-serializes to the same bytes.
//!
//! The targets call the FMU crates' `fmi2*` functions, so each FMU needs its own binary (both
//! define the same C symbols).

use std::cell::RefCell;
use std::ffi::{CStr, CString, c_int, c_void};
use std::marker::PhantomData;
use std::path::PathBuf;
use std::ptr;

use arbitrary::Arbitrary;
use fmi2_export::ffi::{
    Fmi2Functions, fmi2Boolean, fmi2CallbackFunctions, fmi2CallbackLogger, fmi2Component,
    fmi2FMUstate, fmi2Status, fmi2StatusKind, fmi2String, fmi2Type, one_argument_logger,
};
use fmi2_export::{
    BaseType, FmuModel, GlueState, ModelInfo, Phase, STATE_HEADER_LEN, STATE_MAGIC, Snapshot,
    VariableType, deserialize_snapshot, serialize_snapshot,
};
use sha2::{Digest, Sha256};

// =================================================================================================
// (a) the drive-cycle CSV parser
// =================================================================================================

/// `Cycle::from_csv_str` on arbitrary text: never panics; an accepted cycle keeps the documented
/// invariants, and its interpolation stays within its samples.
pub fn cycle_csv(data: &[u8]) {
    use hev_physics::cycle::Cycle;
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(cycle) = Cycle::from_csv_str(text, "fuzz.csv") else {
        return;
    };
    let n = cycle.time_s.len();
    assert!(n >= 2, "accepted a cycle of {n} samples");
    assert_eq!(cycle.speed_mps.len(), n);
    assert_eq!(cycle.time_s[0], 0.0);
    assert!(
        cycle.time_s.windows(2).all(|w| w[1] > w[0]),
        "times not increasing"
    );
    assert!(cycle.time_s.iter().all(|t| t.is_finite()));
    assert!(cycle.speed_mps.iter().all(|v| v.is_finite() && *v >= 0.0));
    if let Some(mu) = &cycle.mu {
        assert_eq!(mu.len(), n);
        assert!(mu.iter().all(|m| *m > 0.0 && *m <= 1.5));
    }
    let vmax = cycle.max_speed_mps();
    let end = cycle.duration_s();
    for t in [
        -1.0,
        0.0,
        end * 0.37,
        end * 0.5,
        end,
        end + 1.0,
        f64::INFINITY,
        -f64::INFINITY,
    ] {
        let v = cycle.speed_at(t);
        assert!(
            v.is_finite() && (0.0..=vmax).contains(&v),
            "speed_at({t}) = {v}"
        );
        if let Some(m) = cycle.mu_at(t) {
            assert!(m > 0.0 && m <= 1.5, "mu_at({t}) = {m}");
        }
    }
    assert!(cycle.speed_at(f64::NAN).is_nan());
    // Resampling: refused or bounded, never a panic.
    if end / 1e4 > 0.0
        && end.is_finite()
        && let Ok(fine) = cycle.resample(end / 1e4)
    {
        assert!(fine.time_s.len() <= 10_002);
        assert!(fine.speed_mps.iter().all(|v| v.is_finite() && *v <= vmax));
    }
}

// =================================================================================================
// (b) the table JSON parser
// =================================================================================================

/// `TableSet::from_json_str` on arbitrary text (bytes after a NUL, which JSON text cannot hold,
/// give a lookup point): never panics; an accepted set validates, round-trips through its JSON,
/// and its lookups stay within the table's values.
pub fn table_json(data: &[u8]) {
    use hev_tables::TableSet;
    let (text_bytes, point) = match data.iter().rposition(|b| *b == 0) {
        Some(at) => (&data[..at], &data[at + 1..]),
        None => (data, &[][..]),
    };
    let Ok(text) = std::str::from_utf8(text_bytes) else {
        return;
    };
    let Ok(set) = TableSet::from_json_str(text, "fuzz.json") else {
        return;
    };
    set.validate().expect("an accepted set validates");
    let again = TableSet::from_json_str(&set.to_json_pretty(), "again.json")
        .expect("the JSON of an accepted set loads again");
    assert!(again == set, "JSON round trip changed the set");
    let coordinates: Vec<f64> = point
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    for table in set.tables.values() {
        let lo = table.values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = table
            .values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let x: Vec<f64> = (0..table.ndim())
            .map(|i| coordinates.get(i).copied().unwrap_or(0.0))
            .collect();
        let y = table.eval(&x);
        if x.iter().any(|c| c.is_nan()) {
            assert!(y.is_nan());
        } else {
            assert!(y >= lo && y <= hi, "eval({x:?}) = {y} outside [{lo}, {hi}]");
        }
    }
    let _ = hev_control::ControllerTables::from_set(&set);
}

// =================================================================================================
// (c) the FMU-state deserializer
// =================================================================================================

/// A serialized state around `payload` with a consistent header (docs/fmi2-glue.md section 8).
pub fn blob_with_payload(guid: &str, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(STATE_HEADER_LEN + payload.len());
    out.extend_from_slice(&STATE_MAGIC);
    out.extend_from_slice(&fmi2_export::STATE_FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&Sha256::digest(payload)[..8]);
    out.extend_from_slice(payload);
    out
}

/// `deserialize_snapshot::<M>`. The first input byte chooses what the rest is (mode % 3):
/// 0, a raw blob; 1, a payload to wrap in a consistent header; 2, a patch of a state made by
/// this build (the next byte picks one of every reachable phase, then each 3 bytes are an offset
/// (u16) into its payload and a byte to xor there), wrapped in a consistent header: this mode
/// starts from valid states whatever the current GUID and layout are. An accepted state
/// re-serializes canonically; through the FMU's C API it can be restored, and every variable
/// read (`step` also steps it: the plant's crafted states are not stepped, see the known defect
/// in docs/reliability.md).
pub fn state_target<M: FmuModel>(api: &'static Api, guid: &str, data: &[u8], step: bool) {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let blob = match mode % 3 {
        0 => rest.to_vec(),
        1 => blob_with_payload(guid, rest),
        _ => {
            let bases = BASE_STATES.with(|b| {
                b.borrow_mut()
                    .get_or_insert_with(|| base_states::<M>(api))
                    .clone()
            });
            let Some((&pick, patch)) = rest.split_first() else {
                return;
            };
            let base = &bases[usize::from(pick) % bases.len()];
            let mut payload = base[STATE_HEADER_LEN..].to_vec();
            for p in patch.chunks_exact(3) {
                let at = usize::from(u16::from_le_bytes([p[0], p[1]])) % payload.len();
                payload[at] ^= p[2];
            }
            blob_with_payload(guid, &payload)
        }
    };
    let Ok(snapshot) = deserialize_snapshot::<M>(&blob, guid) else {
        return;
    };
    let again = serialize_snapshot(&snapshot, guid).expect("an accepted state serializes");
    let snapshot2: Snapshot<M> =
        deserialize_snapshot(&again, guid).expect("a re-serialized state loads");
    assert!(
        serialize_snapshot(&snapshot2, guid).expect("serializes") == again,
        "serialization is not canonical"
    );
    if matches!(
        snapshot.glue.phase,
        Phase::Fatal | Phase::StepInProgress | Phase::StepCanceled
    ) {
        return; // refused by fmi2DeSerializeFMUstate, as tested in the bad-input matrix
    }
    RESTORE_INSTANCE.with(|cell| {
        let mut slot = cell.borrow_mut();
        let driver = slot.get_or_insert_with(|| Driver::<M>::new(api).erased());
        driver.restore_and_read(&again, step);
    });
}

thread_local! {
    static RESTORE_INSTANCE: RefCell<Option<Box<dyn ErasedDriver>>> = const { RefCell::new(None) };
    static BASE_STATES: RefCell<Option<Vec<Vec<u8>>>> = const { RefCell::new(None) };
}

/// Serialized states of the FMU in each state it can be brought into (instantiated,
/// initializationMode, stepComplete, stepComplete past the end of the plant's cycle, terminated,
/// error), made through its C API; the plant runs a 2-s cycle so that its states stay small.
pub fn base_states<M: FmuModel>(api: &'static Api) -> Vec<Vec<u8>> {
    let mut d = Driver::<M>::new(api);
    std::fs::write(
        d.resources.join("short.csv"),
        "time_s,speed_mps\n0,0\n1,1\n2,0\n",
    )
    .expect("short cycle");
    let string_vr = |name: &str| api.info.variable_by_name(name).map(|v| v.value_reference);
    let mut out = Vec::new();
    for target in 0..6 {
        d.instantiate(0, false, false, 1, ResSel::Valid, false, true);
        let h = d.handle(0);
        let set_string = |vr: Option<u32>, text: &std::ffi::CStr| {
            if let Some(vr) = vr {
                let p = [text.as_ptr()];
                // SAFETY: a live handle, one value reference and one string.
                unsafe { (api.fmi.set_string)(h, &vr, 1, p.as_ptr()) };
            }
        };
        set_string(string_vr("cycle"), c"short.csv");
        if target == 5 {
            set_string(string_vr("cycle"), c"missing.csv");
            set_string(string_vr("tables_file"), c"missing.json");
        }
        // SAFETY: a live handle.
        unsafe {
            if target >= 1 {
                (api.fmi.setup_experiment)(h, 0, 0.0, 0.0, 0, 0.0);
                (api.fmi.enter_initialization_mode)(h);
            }
            if target >= 2 {
                (api.fmi.exit_initialization_mode)(h);
            }
            if (2..=4).contains(&target) {
                for k in 0..50 {
                    (api.fmi.do_step)(h, f64::from(k) * 0.01, 0.01, 1);
                }
            }
            if target == 3 {
                // the plant: past the end of the cycle, holding its last sample
                (api.fmi.do_step)(h, 0.5, 10.0, 1);
            }
            if target == 4 {
                (api.fmi.terminate)(h);
            }
        }
        if let Some((bytes, _)) = d.snapshot(0) {
            out.push(bytes);
        }
        // SAFETY: a live handle, freed once.
        unsafe { (api.fmi.free_instance)(h) };
        d.slots[0] = None;
    }
    out
}

/// What [`state_target`] needs of a driver, without its model type.
pub trait ErasedDriver {
    /// Restores `blob` into the driver's persistent instance and reads every variable.
    fn restore_and_read(&mut self, blob: &[u8], step: bool);
}

// =================================================================================================
// (d) FMI call sequences
// =================================================================================================

/// One FMU: its 34 exported functions (the glue's table of the C API) and its variable table.
pub struct Api {
    /// The exported functions.
    pub fmi: Fmi2Functions,
    /// The model's variable table.
    pub info: &'static ModelInfo,
    /// Whether a step costs time in proportion to its length (the plant's 1-ms internal steps),
    /// so that the driver keeps the simulated time of one input bounded.
    pub step_cost_grows_with_h: bool,
}

/// The [`Api`] of an FMU crate (`fmi_api!(hev_plant_fmu, true)`).
#[macro_export]
macro_rules! fmi_api {
    ($krate:ident, $costly:expr) => {
        $crate::Api {
            fmi: fmi2_export::fmi2_functions!($krate),
            info: &$krate::INFO,
            step_cost_grows_with_h: $costly,
        }
    };
}

/// A whole `calls_*` target, at the root of a `#![no_main]` binary: random call sequences on the
/// FMU crate's exported functions through one [`Driver`] kept across inputs
/// (`calls_target!(hev_plant_fmu, HevPlant, true)`; the flag as in [`fmi_api!`]).
#[macro_export]
macro_rules! calls_target {
    ($krate:ident, $model:ident, $costly:expr) => {
        static API: $crate::Api = $crate::fmi_api!($krate, $costly);

        thread_local! {
            static DRIVER: ::std::cell::RefCell<$crate::Driver<$krate::$model>> =
                ::std::cell::RefCell::new($crate::Driver::new(&API));
        }

        libfuzzer_sys::fuzz_target!(|input: $crate::Input| {
            $crate::inquiries(&API);
            DRIVER.with(|d| d.borrow_mut().run(&input));
        });
    };
}

/// The functions of the FMI 2.0 CS state table that take an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum F {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    Get,
    Set,
    FmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    Status,
}

impl F {
    /// Where the function may be called: the CS table of FMI 2.0 section 4.2.4, transcribed from
    /// the standard (columns instantiated, initializationMode, stepComplete, stepInProgress,
    /// stepFailed, stepCanceled, terminated, error, fatal), independently of the glue's masks.
    pub fn allowed(self, phase: Phase) -> bool {
        let row = match self {
            F::SetDebugLogging => "xxxxxxxx.",
            F::FreeInstance => "xxx.xxxx.",
            F::SetupExperiment | F::EnterInitializationMode => "x........",
            F::ExitInitializationMode => ".x.......",
            F::Terminate => "..x.x....",
            F::Reset | F::FmuState => "xxx.xxxx.",
            F::Get | F::GetDirectionalDerivative => ".xx.xxxx.",
            F::Set | F::SetRealInputDerivatives => "xxx......",
            F::GetRealOutputDerivatives => "..x.xxxx.",
            F::DoStep => "..x......",
            F::CancelStep => "...x.....",
            F::Status => "..xxx.x..",
        };
        let column = Phase::ALL.iter().position(|p| *p == phase).unwrap_or(8);
        row.as_bytes()[column] == b'x'
    }
}

/// A number from a palette of the interesting ones, or any bit pattern.
#[derive(Debug, Clone, Copy, Arbitrary)]
#[allow(missing_docs)]
pub enum Num {
    Zero,
    NegZero,
    One,
    Hundredths(u8),
    Tenths(u16),
    Negative(u8),
    Tiny,
    Subnormal,
    Huge,
    NegHuge,
    Nan,
    Inf,
    NegInf,
    Bits(u64),
}

impl Num {
    /// The value.
    pub fn value(self) -> f64 {
        match self {
            Num::Zero => 0.0,
            Num::NegZero => -0.0,
            Num::One => 1.0,
            Num::Hundredths(k) => f64::from(k) * 0.01,
            Num::Tenths(k) => f64::from(k) * 0.1,
            Num::Negative(k) => -f64::from(k) * 0.1,
            Num::Tiny => 1e-300,
            Num::Subnormal => 5e-324,
            Num::Huge => 1e300,
            Num::NegHuge => -1e300,
            Num::Nan => f64::NAN,
            Num::Inf => f64::INFINITY,
            Num::NegInf => f64::NEG_INFINITY,
            Num::Bits(b) => f64::from_bits(b),
        }
    }
}

/// Which value reference: of a declared variable of the call's type, of any declared variable
/// (possibly of another type), or any number.
#[derive(Debug, Clone, Copy, Arbitrary)]
#[allow(missing_docs)]
pub enum VrSel {
    Declared(u8),
    AnyType(u8),
    Raw(u32),
}

/// A value to set.
#[derive(Debug, Clone, Arbitrary)]
#[allow(missing_docs)]
pub enum Val {
    Num(Num),
    Start,
    Min,
    Max,
    Between(u8),
    Int(i32),
    Text(TextSel),
}

/// A string to set.
#[derive(Debug, Clone, Arbitrary)]
#[allow(missing_docs)]
pub enum TextSel {
    Builtin(u8),
    Resource(u8),
    Missing,
    Empty,
    Null,
    Bytes(Vec<u8>),
}

const BUILTIN_TEXTS: [&str; 8] = [
    "ftp75", "udds", "FTP-75", "us06", "hwfet", "nedc", "wltc3b", "jc08",
];
const RESOURCE_TEXTS: [&str; 5] = [
    "cycles/udds.csv",
    "vehicle/default.toml",
    "tables.json",
    "cycles",
    "/dev/null",
];

/// The base types.
#[derive(Debug, Clone, Copy, Arbitrary)]
#[allow(missing_docs)]
pub enum Ty {
    Real,
    Integer,
    Boolean,
    String,
}

impl Ty {
    fn base(self) -> BaseType {
        match self {
            Ty::Real => BaseType::Real,
            Ty::Integer => BaseType::Integer,
            Ty::Boolean => BaseType::Boolean,
            Ty::String => BaseType::String,
        }
    }
}

/// Where a step starts.
#[derive(Debug, Clone, Copy, Arbitrary)]
#[allow(missing_docs)]
pub enum PointSel {
    Current,
    Offset(Num),
    Absolute(Num),
}

/// A resource location to pass to fmi2Instantiate.
#[derive(Debug, Clone, Copy, Arbitrary)]
#[allow(missing_docs)]
pub enum ResSel {
    Valid,
    OneSlash,
    Null,
    Relative,
    Http,
    Missing,
}

/// One call.
#[derive(Debug, Clone, Arbitrary)]
#[allow(missing_docs)]
pub enum Call {
    Instantiate {
        slot: u8,
        empty_name: bool,
        wrong_guid: bool,
        fmu_type: u8,
        resources: ResSel,
        logging_on: bool,
        logger: bool,
    },
    Free {
        slot: u8,
    },
    SetDebugLogging {
        slot: u8,
        on: bool,
        categories: Vec<u8>,
    },
    Setup {
        slot: u8,
        tolerance: Option<Num>,
        start: Num,
        stop: Option<Num>,
    },
    Enter {
        slot: u8,
    },
    Exit {
        slot: u8,
    },
    Terminate {
        slot: u8,
    },
    Reset {
        slot: u8,
    },
    Get {
        slot: u8,
        ty: Ty,
        vrs: Vec<VrSel>,
    },
    GetAll {
        slot: u8,
    },
    Set {
        slot: u8,
        ty: Ty,
        vrs: Vec<VrSel>,
        values: Vec<Val>,
    },
    NullArray {
        slot: u8,
        ty: Ty,
        set: bool,
        null_vr: bool,
        n: u8,
    },
    GetState {
        slot: u8,
        state: u8,
    },
    SetState {
        slot: u8,
        state: u8,
    },
    FreeState {
        slot: u8,
        state: u8,
    },
    Serialize {
        slot: u8,
        state: u8,
        size_delta: i8,
    },
    Deserialize {
        slot: u8,
        blob: u8,
        flip: Option<(u32, u8)>,
        truncate: Option<u16>,
        state: u8,
    },
    DoStep {
        slot: u8,
        point: PointSel,
        h: Num,
    },
    Steps {
        slot: u8,
        count: u8,
        h: u8,
    },
    Status {
        slot: u8,
        which: u8,
        kind: i8,
        null: bool,
    },
    Unsupported {
        slot: u8,
        which: u8,
    },
    CancelStep {
        slot: u8,
    },
}

/// One fuzz input: an optional prologue (instantiate, and initialize, instance 0) and calls.
#[derive(Debug, Clone, Arbitrary)]
pub struct Input {
    /// 0: none, 1: instantiate slot 0, 2 and above: also set up and initialize it.
    pub prologue: u8,
    /// The calls, at most [`MAX_CALLS`] are made.
    pub calls: Vec<Call>,
}

/// Calls per input.
pub const MAX_CALLS: usize = 48;
/// Simulated seconds per input for an FMU whose step cost grows with the step.
pub const SIMULATED_SECONDS_PER_INPUT: f64 = 120.0;
const SLOTS: usize = 3;
const STATE_SLOTS: usize = 4;

struct Slot {
    handle: fmi2Component,
    /// Kept alive as long as the instance (the FMU holds a copy, but the strings must live).
    _callbacks: Box<fmi2CallbackFunctions>,
}

/// Random call sequences on one FMU; see the module documentation for the oracle.
pub struct Driver<M> {
    api: &'static Api,
    guid: CString,
    resources: PathBuf,
    slots: [Option<Slot>; SLOTS],
    /// FMU states with the slot of the instance that made them.
    states: [Option<(usize, fmi2FMUstate)>; STATE_SLOTS],
    blobs: Vec<Vec<u8>>,
    budget_s: f64,
    _model: PhantomData<M>,
}

/// The logger: the glue calls it with the format "%s" and one string argument (see
/// `fmi2_export::ffi::one_argument_logger`).
unsafe extern "C" fn logger_sink(
    _env: *mut c_void,
    instance: fmi2String,
    _status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
    argument: fmi2String,
) {
    assert!(!instance.is_null() && !category.is_null() && !message.is_null());
    // SAFETY: the glue passes NUL-terminated strings that live during the call.
    unsafe {
        assert_eq!(CStr::from_ptr(message).to_bytes(), b"%s", "logger format");
        assert!(!argument.is_null());
        let text = CStr::from_ptr(argument);
        assert!(text.to_str().is_ok(), "log message not UTF-8");
        std::hint::black_box(CStr::from_ptr(category).to_bytes().len());
    }
}

fn logger() -> fmi2CallbackLogger {
    one_argument_logger(logger_sink)
}

fn status_name(s: fmi2Status) -> &'static str {
    match s {
        fmi2Status::fmi2OK => "OK",
        fmi2Status::fmi2Warning => "Warning",
        fmi2Status::fmi2Discard => "Discard",
        fmi2Status::fmi2Error => "Error",
        fmi2Status::fmi2Fatal => "Fatal",
        fmi2Status::fmi2Pending => "Pending",
    }
}

/// A resources folder for the FMU, made once per process from the repository's data, laid out
/// as scripts/build-fmus lays it out in the FMU (the controller's tables downsampled).
pub fn resources_dir(model_identifier: &str) -> PathBuf {
    let root = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    // scripts/fuzz points HEV_FUZZ_SCRATCH at its scratch folder, removed when it ends.
    let scratch =
        std::env::var_os("HEV_FUZZ_SCRATCH").map_or_else(std::env::temp_dir, PathBuf::from);
    let dir = scratch.join(format!(
        "hev-fuzz-resources-{model_identifier}-{}",
        std::process::id()
    ));
    if dir.is_dir() {
        return dir;
    }
    std::fs::create_dir_all(&dir).expect("resources folder");
    match model_identifier {
        "HevPlant" => {
            std::fs::create_dir_all(dir.join("cycles")).expect("cycles");
            std::fs::create_dir_all(dir.join("vehicle")).expect("vehicle");
            for e in std::fs::read_dir(root.join("data/cycles")).expect("data/cycles") {
                let p = e.expect("entry").path();
                if p.extension().is_some_and(|x| x == "csv") {
                    std::fs::copy(&p, dir.join("cycles").join(p.file_name().expect("name")))
                        .expect("copy cycle");
                }
            }
            std::fs::copy(
                root.join("data/vehicle/default.toml"),
                dir.join("vehicle/default.toml"),
            )
            .expect("copy vehicle");
        }
        _ => {
            // Every file of the controller's resources (tables.json, sdp_policy.json, ...); table
            // files downsampled, so that instantiation and FMU states stay cheap.
            for e in std::fs::read_dir(root.join("fmu-controller/resources")).expect("resources") {
                let p = e.expect("entry").path();
                if !p.is_file() {
                    continue;
                }
                let target = dir.join(p.file_name().expect("name"));
                match hev_tables::TableSet::load(&p) {
                    Ok(set) => downsampled(set).save(&target).expect("write tables"),
                    Err(_) => {
                        std::fs::copy(&p, &target).expect("copy resource");
                    }
                }
            }
        }
    }
    dir
}

/// The set with each axis cut to at most 5 breakpoints (the first, the last and three evenly
/// spaced between), values taken at those grid points: same format, names and axes.
fn downsampled(mut set: hev_tables::TableSet) -> hev_tables::TableSet {
    for table in set.tables.values_mut() {
        let picks: Vec<Vec<usize>> = table
            .axes
            .iter()
            .map(|a| {
                let n = a.breakpoints.len();
                let mut idx: Vec<usize> = (0..5).map(|k| k * (n - 1) / 4).collect();
                idx.dedup();
                idx
            })
            .collect();
        let lengths: Vec<usize> = table.axes.iter().map(|a| a.breakpoints.len()).collect();
        let mut values = Vec::new();
        let mut counter = vec![0usize; picks.len()];
        'grid: loop {
            let offset = counter
                .iter()
                .zip(&picks)
                .zip(&lengths)
                .fold(0, |acc, ((&c, p), &len)| acc * len + p[c]);
            values.push(table.values[offset]);
            for axis in (0..picks.len()).rev() {
                counter[axis] += 1;
                if counter[axis] < picks[axis].len() {
                    continue 'grid;
                }
                counter[axis] = 0;
            }
            break;
        }
        for (axis, p) in table.axes.iter_mut().zip(&picks) {
            axis.breakpoints = p.iter().map(|&i| axis.breakpoints[i]).collect();
        }
        table.values = values;
    }
    set
}

impl<M: FmuModel> Driver<M> {
    /// A driver with no instance yet.
    pub fn new(api: &'static Api) -> Self {
        Driver {
            api,
            guid: CString::new(api.info.guid()).expect("GUID"),
            resources: resources_dir(api.info.model_identifier),
            slots: [None, None, None],
            states: [None; STATE_SLOTS],
            blobs: Vec::new(),
            budget_s: SIMULATED_SECONDS_PER_INPUT,
            _model: PhantomData,
        }
    }

    fn erased(self) -> Box<dyn ErasedDriver> {
        Box::new(self)
    }

    /// Runs one input and releases everything it created.
    pub fn run(&mut self, input: &Input) {
        self.budget_s = SIMULATED_SECONDS_PER_INPUT;
        if input.prologue >= 1 {
            self.instantiate(0, false, false, 1, ResSel::Valid, true, true);
            if input.prologue >= 2 && self.slots[0].is_some() {
                let h = self.handle(0);
                // SAFETY: a live handle of this FMU.
                unsafe {
                    (self.api.fmi.setup_experiment)(h, 0, 0.0, 0.0, 0, 0.0);
                    (self.api.fmi.enter_initialization_mode)(h);
                    (self.api.fmi.exit_initialization_mode)(h);
                }
            }
        }
        for call in input.calls.iter().take(MAX_CALLS) {
            self.call(call);
        }
        self.release();
    }

    fn release(&mut self) {
        for i in 0..STATE_SLOTS {
            if let Some((owner, mut state)) = self.states[i].take()
                && let Some(slot) = &self.slots[owner]
            {
                // SAFETY: a state made by this live instance.
                let s = unsafe { (self.api.fmi.free_fmu_state)(slot.handle, &mut state) };
                assert_eq!(s, fmi2Status::fmi2OK, "freeing an FMU state");
            }
        }
        for i in 0..SLOTS {
            if let Some(slot) = self.slots[i].take() {
                // SAFETY: a live handle, freed once.
                unsafe { (self.api.fmi.free_instance)(slot.handle) };
            }
        }
        self.blobs.clear();
    }

    fn handle(&self, slot: usize) -> fmi2Component {
        self.slots[slot]
            .as_ref()
            .map_or(ptr::null_mut(), |s| s.handle)
    }

    /// The current state serialized, and its glue part (the first field of the payload, decoded
    /// alone: decoding the model part would rebuild the plant's vehicle every call).
    fn snapshot(&self, slot: usize) -> Option<(Vec<u8>, GlueState)> {
        let h = self.handle(slot);
        if h.is_null() {
            return None;
        }
        let mut state: fmi2FMUstate = ptr::null_mut();
        // SAFETY: a live handle; the state is freed below.
        unsafe {
            if (self.api.fmi.get_fmu_state)(h, &mut state) != fmi2Status::fmi2OK {
                return None;
            }
            let bytes = self.serialize_state(h, state);
            (self.api.fmi.free_fmu_state)(h, &mut state);
            let bytes = bytes?;
            let (glue, _) = postcard::take_from_bytes::<GlueState>(&bytes[STATE_HEADER_LEN..])
                .expect("a state the FMU serialized starts with its glue part");
            Some((bytes, glue))
        }
    }

    /// # Safety
    /// `h` is live and `state` one of its states.
    unsafe fn serialize_state(&self, h: fmi2Component, state: fmi2FMUstate) -> Option<Vec<u8>> {
        let mut size = 0usize;
        // SAFETY: per the contract.
        unsafe {
            if (self.api.fmi.serialized_fmu_state_size)(h, state, &mut size) != fmi2Status::fmi2OK {
                return None;
            }
            let mut buf = vec![0u8; size];
            let s = (self.api.fmi.serialize_fmu_state)(h, state, buf.as_mut_ptr().cast(), size);
            assert_eq!(
                s,
                fmi2Status::fmi2OK,
                "serializing with the size just returned"
            );
            Some(buf)
        }
    }

    fn phase(&self, slot: usize) -> Option<Phase> {
        self.snapshot(slot).map(|(_, g)| g.phase)
    }

    #[allow(clippy::too_many_arguments)]
    fn instantiate(
        &mut self,
        slot: usize,
        empty_name: bool,
        wrong_guid: bool,
        fmu_type: u8,
        resources: ResSel,
        logging_on: bool,
        with_logger: bool,
    ) {
        if self.slots[slot].is_some() {
            return;
        }
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: with_logger.then(logger),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: ptr::null_mut(),
        });
        let name = if empty_name { c"" } else { c"fuzz" };
        let guid = if wrong_guid {
            c"00000000-0000-8000-8000-000000000000".to_owned()
        } else {
            self.guid.clone()
        };
        let path = self.resources.display().to_string();
        let location = match resources {
            ResSel::Valid => Some(format!("file://{path}")),
            ResSel::OneSlash => Some(format!("file:{path}")),
            ResSel::Null => None,
            ResSel::Relative => Some("resources".to_owned()),
            ResSel::Http => Some("http://example.invalid/r".to_owned()),
            ResSel::Missing => Some(format!("file://{path}/missing")),
        }
        .map(|s| CString::new(s).expect("no NUL"));
        // SAFETY: valid C strings and callbacks that outlive the instance (kept in the slot).
        let handle = unsafe {
            (self.api.fmi.instantiate)(
                name.as_ptr(),
                fmi2Type(c_int::from(fmu_type % 3)),
                guid.as_ptr(),
                location.as_ref().map_or(ptr::null(), |l| l.as_ptr()),
                &*callbacks,
                0,
                fmi2Boolean::from(logging_on),
            )
        };
        let should_work = !empty_name
            && !wrong_guid
            && fmu_type % 3 == 1
            && matches!(resources, ResSel::Valid | ResSel::OneSlash);
        assert_eq!(
            !handle.is_null(),
            should_work,
            "fmi2Instantiate with name_empty={empty_name} wrong_guid={wrong_guid} type={} {resources:?}",
            fmu_type % 3
        );
        if !handle.is_null() {
            self.slots[slot] = Some(Slot {
                handle,
                _callbacks: callbacks,
            });
        }
    }

    /// Runs one call on its instance and checks the oracle.
    fn call(&mut self, call: &Call) {
        let slot_of = |s: u8| usize::from(s) % SLOTS;
        match call {
            Call::Instantiate {
                slot,
                empty_name,
                wrong_guid,
                fmu_type,
                resources,
                logging_on,
                logger,
            } => self.instantiate(
                slot_of(*slot),
                *empty_name,
                *wrong_guid,
                *fmu_type,
                *resources,
                *logging_on,
                *logger,
            ),
            Call::Free { slot } => {
                let slot = slot_of(*slot);
                if let Some(s) = self.slots[slot].take() {
                    for st in self.states.iter_mut() {
                        if let Some((owner, mut state)) = *st
                            && owner == slot
                        {
                            // SAFETY: a state of this live instance.
                            unsafe { (self.api.fmi.free_fmu_state)(s.handle, &mut state) };
                            *st = None;
                        }
                    }
                    // SAFETY: a live handle, freed once.
                    unsafe { (self.api.fmi.free_instance)(s.handle) };
                }
            }
            _ => {
                let slot = slot_of(call_slot(call));
                if self.slots[slot].is_none() {
                    return;
                }
                self.checked(slot, call);
            }
        }
    }

    fn checked(&mut self, slot: usize, call: &Call) {
        let before = self.snapshot(slot);
        let phase = before.as_ref().map(|(_, g)| g.phase);
        let Some(phase) = phase else {
            return;
        };
        let (function, status) = self.perform(slot, call, before.as_ref().map(|(_, g)| g));
        let Some(status) = status else {
            return; // not made (outside the envelope)
        };
        assert_ne!(
            status,
            fmi2Status::fmi2Fatal,
            "fmi2Fatal from {call:?} in state {phase}: a panic in the model"
        );
        if !function.allowed(phase) {
            assert_eq!(
                status,
                fmi2Status::fmi2Error,
                "{call:?} is illegal in state {phase} but returned {}",
                status_name(status)
            );
            let after = self.snapshot(slot).map(|(b, _)| b);
            assert!(
                after.as_ref() == before.as_ref().map(|(b, _)| b),
                "{call:?}, illegal in state {phase}, changed the state"
            );
        }
    }

    /// Makes the call; returns its function (for the state table) and status (None: not made).
    fn perform(
        &mut self,
        slot: usize,
        call: &Call,
        snapshot: Option<&GlueState>,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        let h = self.handle(slot);
        // SAFETY (all calls below): `h` is a live handle of this FMU; every pointer passed is
        // valid for the count passed with it, or NULL with a count that makes the call an error.
        unsafe {
            match call {
                Call::Instantiate { .. } | Call::Free { .. } => unreachable!(),
                Call::SetDebugLogging { on, categories, .. } => {
                    self.set_debug_logging(h, *on, categories)
                }
                Call::Setup {
                    tolerance,
                    start,
                    stop,
                    ..
                } => self.setup_experiment(h, *tolerance, *start, *stop),
                Call::Enter { .. } => (
                    F::EnterInitializationMode,
                    Some((api.fmi.enter_initialization_mode)(h)),
                ),
                Call::Exit { .. } => (
                    F::ExitInitializationMode,
                    Some((api.fmi.exit_initialization_mode)(h)),
                ),
                Call::Terminate { .. } => (F::Terminate, Some((api.fmi.terminate)(h))),
                Call::Reset { .. } => (F::Reset, Some((api.fmi.reset)(h))),
                Call::Get { ty, vrs, .. } => {
                    let vrs: Vec<u32> = vrs.iter().take(64).map(|v| self.vr(*ty, *v)).collect();
                    (F::Get, Some(self.get(h, *ty, &vrs)))
                }
                Call::GetAll { .. } => self.get_all_variables(h),
                Call::Set {
                    ty, vrs, values, ..
                } => {
                    let vrs: Vec<u32> = vrs.iter().take(64).map(|v| self.vr(*ty, *v)).collect();
                    let s = self.set(h, *ty, &vrs, values);
                    (F::Set, Some(s))
                }
                Call::NullArray {
                    ty,
                    set,
                    null_vr,
                    n,
                    ..
                } => self.get_or_set_with_null_array(h, *ty, *set, *null_vr, *n, snapshot),
                Call::GetState { state, .. } => self.get_fmu_state(slot, h, *state),
                Call::SetState { state, .. } => self.set_fmu_state(slot, h, *state),
                Call::FreeState { state, .. } => self.free_fmu_state(slot, h, *state),
                Call::Serialize {
                    state, size_delta, ..
                } => self.serialize_with_size_delta(h, *state, *size_delta),
                Call::Deserialize {
                    blob,
                    flip,
                    truncate,
                    state,
                    ..
                } => self.deserialize_blob(slot, h, *blob, *flip, *truncate, *state, snapshot),
                Call::DoStep { point, h: step, .. } => self.do_step(h, *point, *step, snapshot),
                Call::Steps { count, h: k, .. } => self.steps_in_a_row(h, *count, *k, snapshot),
                Call::Status {
                    which, kind, null, ..
                } => self.status_inquiry(h, *which, *kind, *null),
                Call::Unsupported { which, .. } => self.unsupported_function(h, *which),
                Call::CancelStep { .. } => (F::CancelStep, Some((api.fmi.cancel_step)(h))),
            }
        }
    }

    /// fmi2SetDebugLogging with up to 8 categories, each one of the model's or a nonsense name.
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn set_debug_logging(
        &self,
        h: fmi2Component,
        on: bool,
        categories: &[u8],
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        let info = api.info;
        // SAFETY: per the contract; `pointers.len()` C strings that outlive the call.
        unsafe {
            let names: Vec<CString> = categories
                .iter()
                .take(8)
                .map(|&i| {
                    let all = info.all_log_categories();
                    match all.get(usize::from(i)) {
                        Some(category) => CString::new(category.name).expect("name"),
                        None => CString::new("logNonsense").expect("name"),
                    }
                })
                .collect();
            let pointers: Vec<fmi2String> = names.iter().map(|c| c.as_ptr()).collect();
            let s = (api.fmi.set_debug_logging)(
                h,
                fmi2Boolean::from(on),
                pointers.len(),
                pointers.as_ptr(),
            );
            (F::SetDebugLogging, Some(s))
        }
    }

    /// fmi2SetupExperiment, the tolerance and the stop time each given or not.
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn setup_experiment(
        &self,
        h: fmi2Component,
        tolerance: Option<Num>,
        start: Num,
        stop: Option<Num>,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract.
        unsafe {
            let s = (api.fmi.setup_experiment)(
                h,
                fmi2Boolean::from(tolerance.is_some()),
                tolerance.map_or(0.0, Num::value),
                start.value(),
                fmi2Boolean::from(stop.is_some()),
                stop.map_or(0.0, Num::value),
            );
            (F::SetupExperiment, Some(s))
        }
    }

    /// Reads every declared variable, one fmi2Get call per type; returns the worst status.
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn get_all_variables(&self, h: fmi2Component) -> (F, Option<fmi2Status>) {
        let info = self.api.info;
        // SAFETY: per the contract.
        unsafe {
            let mut worst = fmi2Status::fmi2OK;
            for ty in [Ty::Real, Ty::Integer, Ty::Boolean, Ty::String] {
                let vrs: Vec<u32> = info
                    .variables
                    .iter()
                    .filter(|v| v.base_type() == ty.base())
                    .map(|v| v.value_reference)
                    .collect();
                worst = worst.max(self.get(h, ty, &vrs));
            }
            (F::Get, Some(worst))
        }
    }

    /// An fmi2Get or fmi2Set call with a NULL value-reference array or NULL value array (the
    /// other valid), which must be refused where the call is allowed.
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn get_or_set_with_null_array(
        &self,
        h: fmi2Component,
        ty: Ty,
        set: bool,
        null_vr: bool,
        n: u8,
        snapshot: Option<&GlueState>,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract: the non-NULL arrays hold n elements.
        unsafe {
            let n = usize::from(n % 4) + 1;
            let vrs = vec![0u32; n];
            let mut reals = vec![0f64; n];
            let mut ints = vec![0i32; n];
            let mut strings: Vec<fmi2String> = vec![c"x".as_ptr(); n];
            let vp = if null_vr { ptr::null() } else { vrs.as_ptr() };
            let (rp, ip, sp) = if null_vr {
                (reals.as_mut_ptr(), ints.as_mut_ptr(), strings.as_mut_ptr())
            } else {
                (ptr::null_mut(), ptr::null_mut(), ptr::null_mut())
            };
            let s = match (ty, set) {
                (Ty::Real, false) => (api.fmi.get_real)(h, vp, n, rp),
                (Ty::Integer, false) => (api.fmi.get_integer)(h, vp, n, ip),
                (Ty::Boolean, false) => (api.fmi.get_boolean)(h, vp, n, ip),
                (Ty::String, false) => (api.fmi.get_string)(h, vp, n, sp),
                (Ty::Real, true) => (api.fmi.set_real)(h, vp, n, rp),
                (Ty::Integer, true) => (api.fmi.set_integer)(h, vp, n, ip),
                (Ty::Boolean, true) => (api.fmi.set_boolean)(h, vp, n, ip),
                (Ty::String, true) => (api.fmi.set_string)(h, vp, n, sp),
            };
            let f = if set { F::Set } else { F::Get };
            if f.allowed(snapshot.map_or(Phase::Fatal, |g| g.phase)) {
                assert_eq!(s, fmi2Status::fmi2Error, "NULL array accepted");
            }
            (f, Some(s))
        }
    }

    /// fmi2GetFMUstate into a state slot: a new state, or the slot's state of this instance
    /// updated in place; a new state's serialization is kept as a blob for later calls.
    ///
    /// # Safety
    /// `h` is the live handle of `slot`.
    unsafe fn get_fmu_state(
        &mut self,
        slot: usize,
        h: fmi2Component,
        state: u8,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract.
        unsafe {
            let i = usize::from(state) % STATE_SLOTS;
            let mut slot_value: fmi2FMUstate = match self.states[i] {
                Some((owner, s)) if owner == slot => s,
                _ => ptr::null_mut(),
            };
            let reused = !slot_value.is_null();
            if self.states[i].is_some() && !reused {
                return (F::FmuState, None); // another instance's state: leave it
            }
            let previous = slot_value;
            let s = (api.fmi.get_fmu_state)(h, &mut slot_value);
            if s == fmi2Status::fmi2OK {
                assert!(!reused || slot_value == previous, "state slot not reused");
                self.states[i] = Some((slot, slot_value));
                if let Some(bytes) = self.serialize_state(h, slot_value)
                    && self.blobs.len() < 8
                {
                    self.blobs.push(bytes);
                }
            }
            (F::FmuState, Some(s))
        }
    }

    /// fmi2SetFMUstate from a state slot (a state of any instance of this FMU, or NULL).
    ///
    /// # Safety
    /// `h` is the live handle of `slot`.
    unsafe fn set_fmu_state(
        &self,
        slot: usize,
        h: fmi2Component,
        state: u8,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract; a stored state's owner is live (freeing it frees its states).
        unsafe {
            let i = usize::from(state) % STATE_SLOTS;
            // Any of this FMU's states, also one made by another instance.
            let (owner, st) = match self.states[i] {
                Some(x) => x,
                None => (slot, ptr::null_mut()),
            };
            let s = (api.fmi.set_fmu_state)(h, st);
            if st.is_null() {
                assert_eq!(s, fmi2Status::fmi2Error, "NULL FMU state accepted");
            } else if s == fmi2Status::fmi2OK {
                // The restored state is the saved one, byte for byte.
                let saved = self.serialize_state(self.handle(owner), st);
                let now = self.snapshot(slot).map(|(b, _)| b);
                assert!(saved == now, "restored state differs from the saved one");
            }
            (F::FmuState, Some(s))
        }
    }

    /// fmi2FreeFMUstate of a state slot: this instance's state, or NULL for an empty slot.
    ///
    /// # Safety
    /// `h` is the live handle of `slot`.
    unsafe fn free_fmu_state(
        &mut self,
        slot: usize,
        h: fmi2Component,
        state: u8,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract.
        unsafe {
            let i = usize::from(state) % STATE_SLOTS;
            match self.states[i] {
                Some((owner, mut st)) if owner == slot => {
                    let s = (api.fmi.free_fmu_state)(h, &mut st);
                    if s == fmi2Status::fmi2OK {
                        assert!(st.is_null(), "*FMUstate not cleared");
                        self.states[i] = None;
                    }
                    (F::FmuState, Some(s))
                }
                Some(_) => (F::FmuState, None),
                None => {
                    let mut null: fmi2FMUstate = ptr::null_mut();
                    (F::FmuState, Some((api.fmi.free_fmu_state)(h, &mut null)))
                }
            }
        }
    }

    /// fmi2SerializedFMUstateSize, then fmi2SerializeFMUstate with that size off by up to 3
    /// (a buffer as large as both): a wrong size must be refused.
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn serialize_with_size_delta(
        &self,
        h: fmi2Component,
        state: u8,
        size_delta: i8,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract: the buffer holds at least the size passed.
        unsafe {
            let i = usize::from(state) % STATE_SLOTS;
            let Some((_, st)) = self.states[i] else {
                let mut size = 0usize;
                let s = (api.fmi.serialized_fmu_state_size)(h, ptr::null_mut(), &mut size);
                return (F::FmuState, Some(s));
            };
            let mut size = 0usize;
            let s = (api.fmi.serialized_fmu_state_size)(h, st, &mut size);
            if s != fmi2Status::fmi2OK {
                return (F::FmuState, Some(s));
            }
            let asked = size.saturating_add_signed(isize::from(size_delta % 4));
            let mut buf = vec![0u8; asked.max(size)];
            let s = (api.fmi.serialize_fmu_state)(h, st, buf.as_mut_ptr().cast(), asked);
            if asked != size {
                assert_eq!(s, fmi2Status::fmi2Error, "a wrong size was accepted");
            }
            (F::FmuState, Some(s))
        }
    }

    /// fmi2DeSerializeFMUstate of a kept blob, maybe with a flipped byte or truncated, into a
    /// state slot: a corrupted blob must be refused, an intact one accepted where allowed.
    ///
    /// # Safety
    /// `h` is the live handle of `slot`.
    #[allow(clippy::too_many_arguments)]
    unsafe fn deserialize_blob(
        &mut self,
        slot: usize,
        h: fmi2Component,
        blob: u8,
        flip: Option<(u32, u8)>,
        truncate: Option<u16>,
        state: u8,
        snapshot: Option<&GlueState>,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract: the blob's pointer and length are its own.
        unsafe {
            if self.blobs.is_empty() {
                return (F::FmuState, None);
            }
            let mut bytes = self.blobs[usize::from(blob) % self.blobs.len()].clone();
            let mut changed = false;
            if let Some((at, xor)) = flip
                && xor != 0
            {
                let at = at as usize % bytes.len();
                bytes[at] ^= xor;
                changed = true;
            }
            if let Some(keep) = truncate {
                let keep = usize::from(keep) % bytes.len();
                bytes.truncate(keep);
                changed = true;
            }
            let i = usize::from(state) % STATE_SLOTS;
            let mut st: fmi2FMUstate = match self.states[i] {
                Some((owner, s)) if owner == slot => s,
                Some(_) => return (F::FmuState, None),
                None => ptr::null_mut(),
            };
            let s = (api.fmi.deserialize_fmu_state)(h, bytes.as_ptr().cast(), bytes.len(), &mut st);
            if changed {
                assert_eq!(s, fmi2Status::fmi2Error, "a corrupted blob was accepted");
            } else if F::FmuState.allowed(snapshot.map_or(Phase::Fatal, |g| g.phase)) {
                assert_eq!(s, fmi2Status::fmi2OK, "an intact blob was refused");
            }
            if s == fmi2Status::fmi2OK {
                self.states[i] = Some((slot, st));
            }
            (F::FmuState, Some(s))
        }
    }

    /// One fmi2DoStep from the current time, an offset of it or any time (within the budget).
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn do_step(
        &mut self,
        h: fmi2Component,
        point: PointSel,
        step: Num,
        snapshot: Option<&GlueState>,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract.
        unsafe {
            let snap = snapshot.expect("a live instance");
            let t = match point {
                PointSel::Current => snap.time,
                PointSel::Offset(d) => snap.time + d.value(),
                PointSel::Absolute(x) => x.value(),
            };
            let step = step.value();
            if !self.affordable(snap, step) {
                return (F::DoStep, None);
            }
            let s = (api.fmi.do_step)(h, t, step, 1);
            if matches!(s, fmi2Status::fmi2OK | fmi2Status::fmi2Discard) {
                self.check_outputs(h);
            }
            (F::DoStep, Some(s))
        }
    }

    /// Several good steps in a row (the way a master drives it); returns the worst status.
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn steps_in_a_row(
        &mut self,
        h: fmi2Component,
        count: u8,
        k: u8,
        snapshot: Option<&GlueState>,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract.
        unsafe {
            let step = f64::from(k % 50 + 1) * 0.01;
            let mut worst = fmi2Status::fmi2OK;
            let mut snap_time = snapshot.map(|g| g.time).unwrap_or(0.0);
            let start_phase = snapshot.map(|g| g.phase);
            if start_phase != Some(Phase::StepComplete) {
                return (F::DoStep, Some((api.fmi.do_step)(h, snap_time, step, 1)));
            }
            for _ in 0..(count % 32) {
                if self.api.step_cost_grows_with_h {
                    if self.budget_s < step {
                        break;
                    }
                    self.budget_s -= step;
                }
                let s = (api.fmi.do_step)(h, snap_time, step, 1);
                worst = worst.max(s);
                if s != fmi2Status::fmi2OK {
                    break;
                }
                snap_time += step;
            }
            if worst <= fmi2Status::fmi2Discard {
                self.check_outputs(h);
            }
            (F::DoStep, Some(worst))
        }
    }

    /// One of the five fmi2Get*Status functions, of any status kind, maybe with a NULL value.
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn status_inquiry(
        &self,
        h: fmi2Component,
        which: u8,
        kind: i8,
        null: bool,
    ) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract: the value pointer is a local or NULL.
        unsafe {
            let kind = fmi2StatusKind(c_int::from(kind));
            let mut st = fmi2Status::fmi2OK;
            let mut r = 0.0f64;
            let mut i = 0i32;
            let mut b = 0i32;
            let mut s: fmi2String = ptr::null();
            let n = null;
            let status = match which % 5 {
                0 => (api.fmi.get_status)(h, kind, if n { ptr::null_mut() } else { &mut st }),
                1 => (api.fmi.get_real_status)(h, kind, if n { ptr::null_mut() } else { &mut r }),
                2 => {
                    (api.fmi.get_integer_status)(h, kind, if n { ptr::null_mut() } else { &mut i })
                }
                3 => {
                    (api.fmi.get_boolean_status)(h, kind, if n { ptr::null_mut() } else { &mut b })
                }
                _ => (api.fmi.get_string_status)(h, kind, if n { ptr::null_mut() } else { &mut s }),
            };
            if status == fmi2Status::fmi2OK && which % 5 == 1 {
                assert!(r.is_finite(), "fmi2LastSuccessfulTime = {r}");
            }
            (F::Status, Some(status))
        }
    }

    /// One of the derivative functions, which the FMUs do not support (capability flags off).
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn unsupported_function(&self, h: fmi2Component, which: u8) -> (F, Option<fmi2Status>) {
        let api = self.api;
        // SAFETY: per the contract: arrays of one element.
        unsafe {
            let vr = [0u32];
            let order = [1i32];
            let mut value = [0f64];
            match which % 3 {
                0 => (
                    F::GetDirectionalDerivative,
                    Some((api.fmi.get_directional_derivative)(
                        h,
                        vr.as_ptr(),
                        1,
                        vr.as_ptr(),
                        1,
                        value.as_ptr(),
                        value.as_mut_ptr(),
                    )),
                ),
                1 => (
                    F::SetRealInputDerivatives,
                    Some((api.fmi.set_real_input_derivatives)(
                        h,
                        vr.as_ptr(),
                        1,
                        order.as_ptr(),
                        value.as_ptr(),
                    )),
                ),
                _ => (
                    F::GetRealOutputDerivatives,
                    Some((api.fmi.get_real_output_derivatives)(
                        h,
                        vr.as_ptr(),
                        1,
                        order.as_ptr(),
                        value.as_mut_ptr(),
                    )),
                ),
            }
        }
    }

    /// Whether a step stays within the simulated-time budget of this input (only for an FMU
    /// whose step cost grows with h; steps that the glue refuses cost nothing).
    fn affordable(&mut self, snap: &GlueState, h: f64) -> bool {
        if !(self.api.step_cost_grows_with_h && h.is_finite() && h > 0.0) {
            return true;
        }
        let mut advance = h;
        if let Some(stop) = snap.stop_time {
            advance = advance.min((stop - snap.time).max(0.0) + 1e-9);
        }
        if advance > self.budget_s {
            return false;
        }
        self.budget_s -= advance;
        true
    }

    fn vr(&self, ty: Ty, sel: VrSel) -> u32 {
        let vars = self.api.info.variables;
        match sel {
            VrSel::Declared(i) => {
                let of_type: Vec<u32> = vars
                    .iter()
                    .filter(|v| v.base_type() == ty.base())
                    .map(|v| v.value_reference)
                    .collect();
                if of_type.is_empty() {
                    u32::from(i)
                } else {
                    of_type[usize::from(i) % of_type.len()]
                }
            }
            VrSel::AnyType(i) => vars[usize::from(i) % vars.len()].value_reference,
            VrSel::Raw(x) => x,
        }
    }

    /// # Safety
    /// `h` is live.
    unsafe fn get(&self, h: fmi2Component, ty: Ty, vrs: &[u32]) -> fmi2Status {
        let n = vrs.len();
        // SAFETY: buffers of n elements.
        unsafe {
            match ty {
                Ty::Real => {
                    let mut out = vec![0f64; n];
                    let s = (self.api.fmi.get_real)(h, vrs.as_ptr(), n, out.as_mut_ptr());
                    if s == fmi2Status::fmi2OK {
                        for (vr, x) in vrs.iter().zip(&out) {
                            assert!(x.is_finite(), "Real value reference {vr} reads {x}");
                        }
                    }
                    s
                }
                Ty::Integer => {
                    let mut out = vec![0i32; n];
                    (self.api.fmi.get_integer)(h, vrs.as_ptr(), n, out.as_mut_ptr())
                }
                Ty::Boolean => {
                    let mut out = vec![0i32; n];
                    let s = (self.api.fmi.get_boolean)(h, vrs.as_ptr(), n, out.as_mut_ptr());
                    if s == fmi2Status::fmi2OK {
                        assert!(out.iter().all(|b| *b == 0 || *b == 1), "Boolean not 0/1");
                    }
                    s
                }
                Ty::String => {
                    let mut out: Vec<fmi2String> = vec![ptr::null(); n];
                    let s = (self.api.fmi.get_string)(h, vrs.as_ptr(), n, out.as_mut_ptr());
                    if s == fmi2Status::fmi2OK {
                        for p in &out {
                            assert!(!p.is_null(), "NULL string returned");
                            assert!(CStr::from_ptr(*p).to_str().is_ok(), "string not UTF-8");
                        }
                    }
                    s
                }
            }
        }
    }

    /// # Safety
    /// `h` is live.
    unsafe fn set(&self, h: fmi2Component, ty: Ty, vrs: &[u32], values: &[Val]) -> fmi2Status {
        let n = vrs.len();
        let info = self.api.info;
        let value_for = |i: usize| values.get(i % values.len().max(1)).cloned();
        // SAFETY: arrays of n elements; strings NUL-terminated and alive during the call.
        unsafe {
            match ty {
                Ty::Real => {
                    let xs: Vec<f64> = (0..n)
                        .map(|i| {
                            let var = info.variable(BaseType::Real, vrs[i]);
                            let (start, min, max) = match var.map(|v| v.kind) {
                                Some(VariableType::Real {
                                    start, min, max, ..
                                }) => (start, min, max),
                                _ => (None, None, None),
                            };
                            match value_for(i) {
                                Some(Val::Num(x)) => x.value(),
                                Some(Val::Start) => start.unwrap_or(0.0),
                                Some(Val::Min) => min.unwrap_or(-1e300),
                                Some(Val::Max) => max.unwrap_or(1e300),
                                Some(Val::Between(k)) => {
                                    let lo = min.unwrap_or(-1e3);
                                    let hi = max.unwrap_or(1e3);
                                    lo + (hi - lo) * f64::from(k) / 255.0
                                }
                                Some(Val::Int(k)) => f64::from(k),
                                _ => 0.0,
                            }
                        })
                        .collect();
                    (self.api.fmi.set_real)(h, vrs.as_ptr(), n, xs.as_ptr())
                }
                Ty::Integer | Ty::Boolean => {
                    let xs: Vec<i32> = (0..n)
                        .map(|i| match value_for(i) {
                            Some(Val::Int(k)) => k,
                            Some(Val::Between(k)) => i32::from(k % 8),
                            Some(Val::Num(x)) => x.value() as i32,
                            Some(Val::Max) => i32::MAX,
                            Some(Val::Min) => i32::MIN,
                            _ => 1,
                        })
                        .collect();
                    if matches!(ty, Ty::Integer) {
                        (self.api.fmi.set_integer)(h, vrs.as_ptr(), n, xs.as_ptr())
                    } else {
                        (self.api.fmi.set_boolean)(h, vrs.as_ptr(), n, xs.as_ptr())
                    }
                }
                Ty::String => {
                    let texts: Vec<Option<CString>> = (0..n)
                        .map(|i| match value_for(i) {
                            Some(Val::Text(TextSel::Null)) => None,
                            Some(Val::Text(TextSel::Builtin(k))) => Some(
                                CString::new(BUILTIN_TEXTS[usize::from(k) % BUILTIN_TEXTS.len()])
                                    .expect("text"),
                            ),
                            Some(Val::Text(TextSel::Resource(k))) => Some(
                                CString::new(RESOURCE_TEXTS[usize::from(k) % RESOURCE_TEXTS.len()])
                                    .expect("text"),
                            ),
                            Some(Val::Text(TextSel::Missing)) => {
                                Some(CString::new("/nonexistent/file.csv").expect("text"))
                            }
                            Some(Val::Text(TextSel::Empty)) => Some(CString::default()),
                            Some(Val::Text(TextSel::Bytes(b))) => {
                                // One plain name (relative to the resources folder): no path
                                // separators or dots, so no file outside it is read.
                                let b: Vec<u8> = b
                                    .into_iter()
                                    .take(64)
                                    .filter(|c| !matches!(*c, 0 | b'/' | b'.'))
                                    .collect();
                                Some(CString::new(b).expect("no NUL"))
                            }
                            _ => Some(CString::new("ftp75").expect("text")),
                        })
                        .collect();
                    let pointers: Vec<fmi2String> = texts
                        .iter()
                        .map(|t| t.as_ref().map_or(ptr::null(), |c| c.as_ptr()))
                        .collect();
                    (self.api.fmi.set_string)(h, vrs.as_ptr(), n, pointers.as_ptr())
                }
            }
        }
    }

    /// After a step: every Real variable reads finite.
    ///
    /// # Safety
    /// `h` is live.
    unsafe fn check_outputs(&self, h: fmi2Component) {
        let vrs: Vec<u32> = self
            .api
            .info
            .variables
            .iter()
            .filter(|v| v.base_type() == BaseType::Real)
            .map(|v| v.value_reference)
            .collect();
        // SAFETY: forwarded.
        let s = unsafe { self.get(h, Ty::Real, &vrs) };
        assert!(
            matches!(s, fmi2Status::fmi2OK),
            "reading the Reals after a step: {}",
            status_name(s)
        );
    }
}

impl<M: FmuModel> ErasedDriver for Driver<M> {
    fn restore_and_read(&mut self, blob: &[u8], step: bool) {
        if self.slots[0].is_none() {
            self.instantiate(0, false, false, 1, ResSel::Valid, false, true);
        }
        let h = self.handle(0);
        let mut st: fmi2FMUstate = ptr::null_mut();
        // SAFETY: live handle, blob of its length, state freed below.
        unsafe {
            let s =
                (self.api.fmi.deserialize_fmu_state)(h, blob.as_ptr().cast(), blob.len(), &mut st);
            assert_eq!(
                s,
                fmi2Status::fmi2OK,
                "a state deserialize_snapshot accepts is refused"
            );
            assert_eq!((self.api.fmi.set_fmu_state)(h, st), fmi2Status::fmi2OK);
            (self.api.fmi.free_fmu_state)(h, &mut st);
            let phase = self.phase(0).expect("phase");
            if F::Get.allowed(phase) {
                for ty in [Ty::Real, Ty::Integer, Ty::Boolean, Ty::String] {
                    let vrs: Vec<u32> = self
                        .api
                        .info
                        .variables
                        .iter()
                        .filter(|v| v.base_type() == ty.base())
                        .map(|v| v.value_reference)
                        .collect();
                    let n = vrs.len();
                    // Values of a crafted state may be anything; reading must not panic.
                    let s = match ty {
                        Ty::Real => {
                            let mut out = vec![0f64; n];
                            (self.api.fmi.get_real)(h, vrs.as_ptr(), n, out.as_mut_ptr())
                        }
                        Ty::Integer => {
                            let mut out = vec![0i32; n];
                            (self.api.fmi.get_integer)(h, vrs.as_ptr(), n, out.as_mut_ptr())
                        }
                        Ty::Boolean => {
                            let mut out = vec![0i32; n];
                            (self.api.fmi.get_boolean)(h, vrs.as_ptr(), n, out.as_mut_ptr())
                        }
                        Ty::String => self.get(h, Ty::String, &vrs),
                    };
                    assert_ne!(
                        s,
                        fmi2Status::fmi2Fatal,
                        "reading a restored state panicked"
                    );
                }
            }
            if step && phase == Phase::StepComplete {
                let t = self.snapshot(0).map_or(0.0, |(_, g)| g.time);
                let s = (self.api.fmi.do_step)(h, t, 0.01, 1);
                assert_ne!(
                    s,
                    fmi2Status::fmi2Fatal,
                    "stepping a restored state panicked"
                );
            }
            // Back to a clean instance for the next input.
            (self.api.fmi.reset)(h);
        }
    }
}

fn call_slot(call: &Call) -> u8 {
    match call {
        Call::Instantiate { slot, .. }
        | Call::Free { slot }
        | Call::SetDebugLogging { slot, .. }
        | Call::Setup { slot, .. }
        | Call::Enter { slot }
        | Call::Exit { slot }
        | Call::Terminate { slot }
        | Call::Reset { slot }
        | Call::Get { slot, .. }
        | Call::GetAll { slot }
        | Call::Set { slot, .. }
        | Call::NullArray { slot, .. }
        | Call::GetState { slot, .. }
        | Call::SetState { slot, .. }
        | Call::FreeState { slot, .. }
        | Call::Serialize { slot, .. }
        | Call::Deserialize { slot, .. }
        | Call::DoStep { slot, .. }
        | Call::Steps { slot, .. }
        | Call::Status { slot, .. }
        | Call::Unsupported { slot, .. }
        | Call::CancelStep { slot } => *slot,
    }
}

/// Checks the two inquiry functions (no instance).
pub fn inquiries(api: &Api) {
    // SAFETY: static strings of the FMU.
    unsafe {
        assert_eq!(CStr::from_ptr((api.fmi.get_types_platform)()), c"default");
        assert_eq!(CStr::from_ptr((api.fmi.get_version)()), c"2.0");
    }
}
