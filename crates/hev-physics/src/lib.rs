//! Parallel-hybrid vehicle physics (SPEC 3-4; thesis chapter 2).
//!
//! One implementation of each component equation, used by two vehicle models:
//! - [`simplified`]: the quasi-static model of the DP (thesis 2.2), states SOC and RRSR, inputs
//!   TSR and TSF, exogenous speed, acceleration, gear and road friction from the drive cycle;
//! - [`plant`]: the dynamic model of the plant FMU (thesis 2.3), with wheel dynamics, a driver,
//!   thermal states and an energy ledger, stepped at <= 1 ms.
//!
//! Parameters come from a TOML file ([`Vehicle::from_toml_path`], default compiled in) and are
//! validated on load. Control stays outside: the split (TSR, TSF, regeneration, torque
//! reduction) is an input of both models.

pub mod battery;
pub mod brakes;
pub mod chassis;
pub mod cycle;
pub mod driveline;
pub mod driver;
pub mod engine;
pub mod maps;
pub mod mode;
pub mod motor;
pub mod params;
pub mod plant;
pub mod run;
pub mod simplified;
pub mod tyre;
pub mod vehicle;

pub use params::{ParamError, VehicleParams};
pub use vehicle::Vehicle;
