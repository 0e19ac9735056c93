//! The NaN checks: a NaN the model returns is an error naming the stage and the input, never a
//! value of the solution (`DpError::ModelNaN`).

use crate::error::DpError;
use crate::input::InputRef;

/// The error for a NaN of input `u` at stage `k`: in the stage cost if `cost` is NaN, else in
/// the next state.
fn nan_error<const NU: usize>(k: usize, u: InputRef<'_, NU>, cost: f64) -> DpError {
    DpError::ModelNaN {
        stage: k,
        input_flat: u.flat,
        input: u.value.to_vec(),
        quantity: if cost.is_nan() {
            "stage cost"
        } else {
            "next state"
        },
    }
}

/// After a loop flagged a NaN: an error only if the model produced it (NaN cost, or NaN next
/// state of a pair it called feasible).
pub(super) fn check_nan<const NX: usize, const NU: usize>(
    k: usize,
    u: InputRef<'_, NU>,
    cost: &[f64],
    next: &[&[f64]; NX],
) -> Result<(), DpError> {
    for (i, &c) in cost.iter().enumerate() {
        let next_nan = (0..NX).any(|d| next[d][i].is_nan());
        if c.is_nan() || (next_nan && c != f64::INFINITY) {
            return Err(nan_error(k, u, c));
        }
    }
    Ok(())
}

/// The forward pass's check of the step it applies (`u`, leading to `next` at `cost`): the input
/// may be an interpolated, off-grid one, so the error carries no flat index (0).
pub(super) fn check_step<const NX: usize, const NU: usize>(
    k: usize,
    u: &[f64; NU],
    next: &[f64; NX],
    cost: f64,
) -> Result<(), DpError> {
    if cost.is_nan() || next.iter().any(|v| v.is_nan()) {
        return Err(DpError::ModelNaN {
            stage: k,
            input_flat: 0,
            input: u.to_vec(),
            quantity: if cost.is_nan() {
                "stage cost"
            } else {
                "next state"
            },
        });
    }
    Ok(())
}
