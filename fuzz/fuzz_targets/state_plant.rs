//! (c) The FMU-state deserializer of the plant's model type.
#![no_main]
use std::sync::LazyLock;

static API: hev_fuzz::Api = hev_fuzz::fmi_api!(hev_plant_fmu, true);
static GUID: LazyLock<String> = LazyLock::new(|| hev_plant_fmu::INFO.guid());

// The plant's restored states are not stepped: a crafted internal step size makes fmi2DoStep
// loop (a known defect, docs/reliability.md).
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    hev_fuzz::state_target::<hev_plant_fmu::HevPlant>(&API, &GUID, data, false)
});
