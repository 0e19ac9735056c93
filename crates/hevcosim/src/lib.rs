//! `hevcosim`: a native FMI 2.0 Co-Simulation master.
//!
//! - [`cosim`]: HevPlant.fmu coupled with HevController.fmu, the coupling, outputs and summary
//!   of `scripts/cosim.py` (the same columns, keys and figures in result.csv and summary.json),
//!   without the Python interpreter in the loop.
//! - [`standalone`]: any single FMI 2.0 CS FMU run on its own, as `fmpy simulate` does.
//!
//! # The importer side and `unsafe`
//!
//! This crate imports FMUs, so it must call C functions from a shared library it loads at run
//! time. It does that through rust-fmi (`fmi` crate, FMI 2.0 only), whose safe API unzips the
//! FMU, parses the model description, loads the library and wraps each FMI call; the C
//! logger callback is rust-fmi's, a C shim that expands the variadic message with `vsnprintf`
//! (any format string, not only the `"%s"` our glue uses) and passes it to the `log` facade,
//! from which [`log`] files it per instance. The crate therefore has no `unsafe` code of its
//! own (`forbid(unsafe_code)` below); the project rule "unsafe lives only in the FMI glue
//! crate" concerns the exporters and stays true.

#![forbid(unsafe_code)]

pub mod constants;
pub mod cosim;
pub mod coupling;
pub mod fmu;
pub mod json;
pub mod log;
pub mod soak;
pub mod standalone;
pub mod table;
pub mod values;

/// Why a run did not finish.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input from the user (an option, a start value, a value an FMU rejects): exit code 2.
    #[error("{0}")]
    Usage(String),
    /// An FMU failed during the run: names the FMU, the function, the time and its log: exit
    /// code 1.
    #[error("{0}")]
    Cosim(String),
}
