//! (c) The FMU-state deserializer of the controller's model type.
#![no_main]
use std::sync::LazyLock;

static API: hev_fuzz::Api = hev_fuzz::fmi_api!(hev_controller_fmu, false);
static GUID: LazyLock<String> = LazyLock::new(|| hev_controller_fmu::INFO.guid());

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    hev_fuzz::state_target::<hev_controller_fmu::HevController>(&API, &GUID, data, true)
});
