//! Which variables `fmi2Set*` may write in which phase (FMI 2.0 section 4.2.4, footnotes of the
//! CS table), derived from causality, variability and `initial`.

use crate::model::{Causality, Initial, Variability, Variable};
use crate::state_machine::Phase;

/// Why a set is refused, or `Ok(())`.
///
/// - never: `variability="constant"`, `causality="independent"`;
/// - Instantiated: `initial` exact or approx, or an input (the standard's footnote names only
///   `initial`; inputs, which carry no `initial`, are accepted as fmpy and most importers set
///   their start values here);
/// - InitializationMode: `initial="exact"`, or an input;
/// - StepComplete: an input, or a tunable parameter;
/// - other phases: refused by the function's state mask before this check.
pub fn check_set_allowed(variable: &Variable, phase: Phase) -> Result<(), String> {
    let what = || {
        format!(
            "variable '{}' (causality={}, variability={}{})",
            variable.name,
            variable.causality.xml_name(),
            variable.variability.xml_name(),
            variable
                .effective_initial()
                .map(|i| format!(", initial={}", i.xml_name()))
                .unwrap_or_default()
        )
    };
    if variable.variability == Variability::Constant {
        return Err(format!("{} is a constant and can never be set", what()));
    }
    if variable.causality == Causality::Independent {
        return Err(format!(
            "{} is the independent variable and can never be set",
            what()
        ));
    }
    if set_allowed(variable, phase) {
        Ok(())
    } else {
        let rule = match phase {
            Phase::Instantiated => {
                "only variables with initial=exact/approx and inputs can be set before initialization"
            }
            Phase::InitializationMode => {
                "only variables with initial=exact and inputs can be set during initialization"
            }
            Phase::StepComplete => {
                "only inputs and tunable parameters can be set after initialization"
            }
            _ => "no variable can be set in this state",
        };
        Err(format!("{} cannot be set in state {phase}: {rule}", what()))
    }
}

/// Whether [`check_set_allowed`] accepts the set, without building a message.
pub(crate) fn set_allowed(variable: &Variable, phase: Phase) -> bool {
    if variable.variability == Variability::Constant || variable.causality == Causality::Independent
    {
        return false;
    }
    let is_input = variable.causality == Causality::Input;
    let initial = variable.effective_initial();
    match phase {
        Phase::Instantiated => {
            is_input || matches!(initial, Some(Initial::Exact | Initial::Approx))
        }
        Phase::InitializationMode => is_input || initial == Some(Initial::Exact),
        Phase::StepComplete => {
            is_input
                || (variable.causality == Causality::Parameter
                    && variable.variability == Variability::Tunable)
        }
        _ => false,
    }
}

/// The phases in which [`check_set_allowed`] accepts a set of `variable`, as a phase bitmask.
pub(crate) fn settable_phases(variable: &Variable) -> u16 {
    Phase::ALL
        .iter()
        .filter(|p| set_allowed(variable, **p))
        .fold(0, |mask, p| mask | p.bit())
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIXED: Variable = Variable::real("k", 0)
        .parameter(Variability::Fixed)
        .start_real(1.0);
    const TUNABLE: Variable = Variable::real("tau", 1)
        .parameter(Variability::Tunable)
        .start_real(1.0);
    const INPUT: Variable = Variable::real("u", 2).input().start_real(0.0);
    const OUTPUT: Variable = Variable::real("y", 3).output();
    const OUTPUT_EXACT: Variable = Variable::real("y0", 4)
        .output()
        .initial(Initial::Exact)
        .start_real(0.0);
    const CONSTANT: Variable = Variable::integer("c", 0)
        .output()
        .variability(Variability::Constant)
        .start_integer(1);
    const CALC_APPROX: Variable = Variable::real("cp", 5)
        .calculated_parameter(Variability::Fixed)
        .initial(Initial::Approx)
        .start_real(0.0);
    const TIME: Variable = Variable::real("time", 6).independent();

    fn ok(v: &Variable, p: Phase) -> bool {
        check_set_allowed(v, p).is_ok()
    }

    #[test]
    fn set_rules_per_phase() {
        use Phase::*;
        assert!(
            ok(&FIXED, Instantiated) && ok(&FIXED, InitializationMode) && !ok(&FIXED, StepComplete)
        );
        assert!(
            ok(&TUNABLE, Instantiated)
                && ok(&TUNABLE, InitializationMode)
                && ok(&TUNABLE, StepComplete)
        );
        assert!(
            ok(&INPUT, Instantiated) && ok(&INPUT, InitializationMode) && ok(&INPUT, StepComplete)
        );
        for p in Phase::ALL {
            assert!(!ok(&OUTPUT, p), "calculated output in {p}");
            assert!(!ok(&CONSTANT, p), "constant in {p}");
            assert!(!ok(&TIME, p), "independent in {p}");
            if !matches!(p, Instantiated | InitializationMode | StepComplete) {
                assert!(!ok(&INPUT, p), "input in {p}");
            }
        }
        assert!(ok(&OUTPUT_EXACT, Instantiated) && ok(&OUTPUT_EXACT, InitializationMode));
        assert!(!ok(&OUTPUT_EXACT, StepComplete));
        assert!(ok(&CALC_APPROX, Instantiated) && !ok(&CALC_APPROX, InitializationMode));
        for v in [
            &FIXED,
            &TUNABLE,
            &INPUT,
            &OUTPUT,
            &OUTPUT_EXACT,
            &CONSTANT,
            &CALC_APPROX,
            &TIME,
        ] {
            for p in Phase::ALL {
                assert_eq!(
                    settable_phases(v) & p.bit() != 0,
                    ok(v, p),
                    "{} in {p}",
                    v.name
                );
            }
        }
        let message = check_set_allowed(&FIXED, StepComplete).unwrap_err();
        assert!(
            message.contains("'k'") && message.contains("stepComplete"),
            "{message}"
        );
    }
}
