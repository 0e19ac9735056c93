//! (b) The table JSON parser, `hev_tables::TableSet::from_json_str`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hev_fuzz::table_json(data));
