//! The thesis DP problems on the generic [`hev_dp`] solver, the dpm benchmark, rule extraction
//! to controller tables, and the pieces of the `hevdp` command line.

pub mod compare;
pub mod dpm_bench;
pub mod extract;
pub mod plots;
pub mod problems;
pub mod rules;
pub mod thesis;
