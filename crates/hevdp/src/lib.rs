//! The thesis DP problems on the generic [`dp_solver`] solver, the dpm benchmark, rule extraction
//! to controller tables, the stochastic DP policy ([`sdp`], with the driver's Markov model in
//! [`markov`]), and the pieces of the `hevdp` command line.

pub mod compare;
pub mod dpm_bench;
pub mod extract;
pub mod markov;
pub mod plots;
pub mod problems;
pub mod rules;
pub mod sdp;
pub mod sdp_plots;
pub mod thesis;
