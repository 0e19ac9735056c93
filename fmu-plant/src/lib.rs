//! `HevPlant`: the dynamic parallel-hybrid vehicle plant of `hev-physics` as an FMI 2.0
//! Co-Simulation FMU (SPEC 8, thesis 2.3).
//!
//! The crate is deliberately thin:
//! - [`variables`] declares each variable once (with [`fmi2_export::fmu_variables!`]: its
//!   attributes and how it is read and set), which gives the one variable table
//!   ([`variables::INFO`]) from which the glue derives the model description, the GUID, the set
//!   checks and the documentation;
//! - [`state`] is the model value those accessors read, on [`hev_physics::run::PlantRun`];
//! - [`model`] is the FMU's functions on it: parameters build the vehicle and the drive cycle at
//!   `fmi2ExitInitializationMode`, inputs become the [`hev_physics::run::SplitCommand`] held over
//!   a communication step, outputs read the plant's last signals and the run's summary figures;
//! - [`overrides`] declares the vehicle overrides, and [`setup`] resolves the `cycle` and
//!   `vehicle_file` parameters against the FMU's resources and applies the overrides;
//!
//! Bottom to top: `clock`, `overrides`, `setup`, `state`, `variables`, `model`; no module
//! imports one above it.
//! - `docs` (feature `docs`, for the doc tool `hevplant-doc` and the tests) writes
//!   `documentation/index.html` and the variable table of `docs/fmu-interface.md` from the
//!   table with `fmi2-build`, which the FMU's cdylib does not link.
//!
//! The exported C functions come from [`fmi2_export::export_fmu!`]; this crate itself contains
//! no `unsafe` code.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod clock;
#[cfg(feature = "docs")]
pub mod docs;
pub mod model;
pub mod overrides;
pub mod setup;
pub mod state;
pub mod variables;

pub use state::HevPlant;
pub use variables::INFO;

fmi2_export::export_fmu!(crate::state::HevPlant);
