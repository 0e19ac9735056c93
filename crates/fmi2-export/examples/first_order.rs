//! The `FirstOrder` test model as a real FMI 2.0 cdylib (`libfirst_order.so`), for the
//! importer-side checks of `tests/fmu_roundtrip.sh`. The crate forbids `unsafe`: the exported
//! functions come from `export_fmu!`, as in the project's FMU crates.
#![forbid(unsafe_code)]

#[path = "../tests/support/first_order.rs"]
#[allow(dead_code)] // the test-only constants are not all used here
mod first_order;

fmi2_export::export_fmu!(first_order::FirstOrder);
