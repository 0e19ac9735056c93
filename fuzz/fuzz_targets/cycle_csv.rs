//! (a) The drive-cycle CSV parser, `hev_physics::cycle::Cycle::from_csv_str`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hev_fuzz::cycle_csv(data));
