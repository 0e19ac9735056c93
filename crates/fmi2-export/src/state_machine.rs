//! The FMI 2.0 Co-Simulation state machine (FMI 2.0 section 4.2.4): the states of an instance and,
//! for every function, the bitmask of states in which it may be called.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The state of one instance. ("start and end", where no instance exists, has no value here:
/// only `fmi2Instantiate`, `fmi2GetTypesPlatform` and `fmi2GetVersion` are called there.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Phase {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode,
    /// After initialization or a successful `fmi2DoStep`.
    StepComplete,
    /// An asynchronous step is running (never entered: steps are synchronous).
    StepInProgress,
    /// `fmi2DoStep` returned `fmi2Discard`.
    StepFailed,
    /// `fmi2CancelStep` was called (never entered).
    StepCanceled,
    /// After `fmi2Terminate`.
    Terminated,
    /// A function returned `fmi2Error`.
    Error,
    /// A function returned `fmi2Fatal`, or a panic was caught.
    Fatal,
}

impl Phase {
    /// Every phase, in the column order of the standard's table.
    pub const ALL: [Phase; 9] = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::StepInProgress,
        Phase::StepFailed,
        Phase::StepCanceled,
        Phase::Terminated,
        Phase::Error,
        Phase::Fatal,
    ];

    /// This phase's bit in a [`StateMask`].
    pub const fn bit(self) -> u16 {
        1 << (self as u16)
    }

    /// The name used in log messages and in the standard.
    pub const fn name(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated",
            Phase::InitializationMode => "initializationMode",
            Phase::StepComplete => "stepComplete",
            Phase::StepInProgress => "stepInProgress",
            Phase::StepFailed => "stepFailed",
            Phase::StepCanceled => "stepCanceled",
            Phase::Terminated => "terminated",
            Phase::Error => "error",
            Phase::Fatal => "fatal",
        }
    }
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateMask(pub u16);

impl StateMask {
    /// Whether `phase` is in the set.
    pub const fn contains(self, phase: Phase) -> bool {
        self.0 & phase.bit() != 0
    }

    const fn of(phases: &[Phase]) -> StateMask {
        let mut bits = 0;
        let mut i = 0;
        while i < phases.len() {
            bits |= phases[i].bit();
            i += 1;
        }
        StateMask(bits)
    }
}

use Phase::{
    Error as Er, InitializationMode as Init, Instantiated as Inst, StepCanceled as Canc,
    StepComplete as Comp, StepFailed as Fail, StepInProgress as Prog, Terminated as Term,
};

/// Every phase but Fatal (`fmi2SetDebugLogging`).
const ALL_BUT_FATAL: StateMask = StateMask::of(&[Inst, Init, Comp, Prog, Fail, Canc, Term, Er]);
/// `fmi2FreeInstance`, `fmi2Reset` and the FMU-state functions.
const RESTARTABLE: StateMask = StateMask::of(&[Inst, Init, Comp, Fail, Canc, Term, Er]);
/// `fmi2Get{Real,Integer,Boolean,String}` and `fmi2GetDirectionalDerivative`.
const READABLE: StateMask = StateMask::of(&[Init, Comp, Fail, Canc, Term, Er]);
/// `fmi2Set{Real,Integer,Boolean,String}` (per-variable rules come on top, see
/// [`crate::permissions`]).
const WRITABLE: StateMask = StateMask::of(&[Inst, Init, Comp]);
/// `fmi2Get*Status`.
const STATUS: StateMask = StateMask::of(&[Comp, Prog, Fail, Term]);

/// The FMI functions that take an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(missing_docs)] // the variants are the standard's function names
pub enum FmiFunction {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl FmiFunction {
    /// Every function that takes an instance (31; with `fmi2GetTypesPlatform`,
    /// `fmi2GetVersion` and `fmi2Instantiate` the 34 of FMI 2.0 CS).
    pub const ALL: [FmiFunction; 31] = [
        FmiFunction::SetDebugLogging,
        FmiFunction::FreeInstance,
        FmiFunction::SetupExperiment,
        FmiFunction::EnterInitializationMode,
        FmiFunction::ExitInitializationMode,
        FmiFunction::Terminate,
        FmiFunction::Reset,
        FmiFunction::GetReal,
        FmiFunction::GetInteger,
        FmiFunction::GetBoolean,
        FmiFunction::GetString,
        FmiFunction::SetReal,
        FmiFunction::SetInteger,
        FmiFunction::SetBoolean,
        FmiFunction::SetString,
        FmiFunction::GetFMUstate,
        FmiFunction::SetFMUstate,
        FmiFunction::FreeFMUstate,
        FmiFunction::SerializedFMUstateSize,
        FmiFunction::SerializeFMUstate,
        FmiFunction::DeSerializeFMUstate,
        FmiFunction::GetDirectionalDerivative,
        FmiFunction::SetRealInputDerivatives,
        FmiFunction::GetRealOutputDerivatives,
        FmiFunction::DoStep,
        FmiFunction::CancelStep,
        FmiFunction::GetStatus,
        FmiFunction::GetRealStatus,
        FmiFunction::GetIntegerStatus,
        FmiFunction::GetBooleanStatus,
        FmiFunction::GetStringStatus,
    ];

    /// The C name.
    pub const fn name(self) -> &'static str {
        match self {
            FmiFunction::SetDebugLogging => "fmi2SetDebugLogging",
            FmiFunction::FreeInstance => "fmi2FreeInstance",
            FmiFunction::SetupExperiment => "fmi2SetupExperiment",
            FmiFunction::EnterInitializationMode => "fmi2EnterInitializationMode",
            FmiFunction::ExitInitializationMode => "fmi2ExitInitializationMode",
            FmiFunction::Terminate => "fmi2Terminate",
            FmiFunction::Reset => "fmi2Reset",
            FmiFunction::GetReal => "fmi2GetReal",
            FmiFunction::GetInteger => "fmi2GetInteger",
            FmiFunction::GetBoolean => "fmi2GetBoolean",
            FmiFunction::GetString => "fmi2GetString",
            FmiFunction::SetReal => "fmi2SetReal",
            FmiFunction::SetInteger => "fmi2SetInteger",
            FmiFunction::SetBoolean => "fmi2SetBoolean",
            FmiFunction::SetString => "fmi2SetString",
            FmiFunction::GetFMUstate => "fmi2GetFMUstate",
            FmiFunction::SetFMUstate => "fmi2SetFMUstate",
            FmiFunction::FreeFMUstate => "fmi2FreeFMUstate",
            FmiFunction::SerializedFMUstateSize => "fmi2SerializedFMUstateSize",
            FmiFunction::SerializeFMUstate => "fmi2SerializeFMUstate",
            FmiFunction::DeSerializeFMUstate => "fmi2DeSerializeFMUstate",
            FmiFunction::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            FmiFunction::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            FmiFunction::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            FmiFunction::DoStep => "fmi2DoStep",
            FmiFunction::CancelStep => "fmi2CancelStep",
            FmiFunction::GetStatus => "fmi2GetStatus",
            FmiFunction::GetRealStatus => "fmi2GetRealStatus",
            FmiFunction::GetIntegerStatus => "fmi2GetIntegerStatus",
            FmiFunction::GetBooleanStatus => "fmi2GetBooleanStatus",
            FmiFunction::GetStringStatus => "fmi2GetStringStatus",
        }
    }

    /// The phases in which the function may be called: the CS columns of the table in FMI 2.0
    /// section 4.2.4. One deliberate addition: `fmi2FreeInstance` is also accepted in Fatal, so an
    /// importer can release the memory of a broken instance (freeing touches no model code
    /// besides `Drop`, and a panic there is caught too).
    pub const fn allowed_states(self) -> StateMask {
        match self {
            FmiFunction::SetDebugLogging => ALL_BUT_FATAL,
            FmiFunction::FreeInstance => StateMask(RESTARTABLE.0 | Phase::Fatal.bit()),
            FmiFunction::SetupExperiment | FmiFunction::EnterInitializationMode => {
                StateMask::of(&[Inst])
            }
            FmiFunction::ExitInitializationMode => StateMask::of(&[Init]),
            FmiFunction::Terminate => StateMask::of(&[Comp, Fail]),
            FmiFunction::Reset
            | FmiFunction::GetFMUstate
            | FmiFunction::SetFMUstate
            | FmiFunction::FreeFMUstate
            | FmiFunction::SerializedFMUstateSize
            | FmiFunction::SerializeFMUstate
            | FmiFunction::DeSerializeFMUstate => RESTARTABLE,
            FmiFunction::GetReal
            | FmiFunction::GetInteger
            | FmiFunction::GetBoolean
            | FmiFunction::GetString
            | FmiFunction::GetDirectionalDerivative => READABLE,
            FmiFunction::SetReal
            | FmiFunction::SetInteger
            | FmiFunction::SetBoolean
            | FmiFunction::SetString => WRITABLE,
            FmiFunction::SetRealInputDerivatives => StateMask::of(&[Inst, Init, Comp]),
            FmiFunction::GetRealOutputDerivatives => StateMask::of(&[Comp, Fail, Canc, Term, Er]),
            FmiFunction::DoStep => StateMask::of(&[Comp]),
            FmiFunction::CancelStep => StateMask::of(&[Prog]),
            FmiFunction::GetStatus
            | FmiFunction::GetRealStatus
            | FmiFunction::GetIntegerStatus
            | FmiFunction::GetBooleanStatus
            | FmiFunction::GetStringStatus => STATUS,
        }
    }

    /// Whether the function may be called in `phase`.
    pub const fn is_allowed_in(self, phase: Phase) -> bool {
        self.allowed_states().contains(phase)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CS table of FMI 2.0 section 4.2.4, transcribed as text, one row per function; columns:
    /// instantiated, initializationMode, stepComplete, stepInProgress, stepFailed, stepCanceled,
    /// terminated, error, fatal. Kept apart from the masks so that a slip in either shows.
    const STANDARD_TABLE: &[(&str, &str)] = &[
        ("fmi2SetDebugLogging", "xxxxxxxx."),
        ("fmi2FreeInstance", "xxx.xxxxX"), // X: our addition (see allowed_states)
        ("fmi2SetupExperiment", "x........"),
        ("fmi2EnterInitializationMode", "x........"),
        ("fmi2ExitInitializationMode", ".x......."),
        ("fmi2Terminate", "..x.x...."),
        ("fmi2Reset", "xxx.xxxx."),
        ("fmi2GetReal", ".xx.xxxx."),
        ("fmi2GetInteger", ".xx.xxxx."),
        ("fmi2GetBoolean", ".xx.xxxx."),
        ("fmi2GetString", ".xx.xxxx."),
        ("fmi2SetReal", "xxx......"),
        ("fmi2SetInteger", "xxx......"),
        ("fmi2SetBoolean", "xxx......"),
        ("fmi2SetString", "xxx......"),
        ("fmi2GetFMUstate", "xxx.xxxx."),
        ("fmi2SetFMUstate", "xxx.xxxx."),
        ("fmi2FreeFMUstate", "xxx.xxxx."),
        ("fmi2SerializedFMUstateSize", "xxx.xxxx."),
        ("fmi2SerializeFMUstate", "xxx.xxxx."),
        ("fmi2DeSerializeFMUstate", "xxx.xxxx."),
        ("fmi2GetDirectionalDerivative", ".xx.xxxx."),
        ("fmi2SetRealInputDerivatives", "xxx......"),
        ("fmi2GetRealOutputDerivatives", "..x.xxxx."),
        ("fmi2DoStep", "..x......"),
        ("fmi2CancelStep", "...x....."),
        ("fmi2GetStatus", "..xxx.x.."),
        ("fmi2GetRealStatus", "..xxx.x.."),
        ("fmi2GetIntegerStatus", "..xxx.x.."),
        ("fmi2GetBooleanStatus", "..xxx.x.."),
        ("fmi2GetStringStatus", "..xxx.x.."),
    ];

    #[test]
    fn masks_match_the_transcribed_standard_table() {
        assert_eq!(STANDARD_TABLE.len(), FmiFunction::ALL.len());
        for function in FmiFunction::ALL {
            let (_, row) = STANDARD_TABLE
                .iter()
                .find(|(name, _)| *name == function.name())
                .unwrap_or_else(|| panic!("{} missing from the table", function.name()));
            for (phase, mark) in Phase::ALL.iter().zip(row.chars()) {
                let expected = mark != '.';
                assert_eq!(
                    function.is_allowed_in(*phase),
                    expected,
                    "{} in {}",
                    function.name(),
                    phase
                );
            }
        }
    }

    #[test]
    fn phase_bits_are_distinct() {
        let all = Phase::ALL.iter().fold(0u16, |acc, p| {
            assert_eq!(acc & p.bit(), 0);
            acc | p.bit()
        });
        assert_eq!(all.count_ones(), 9);
    }
}
