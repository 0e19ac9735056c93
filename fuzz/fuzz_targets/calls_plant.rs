//! (d) Random FMI call sequences on the plant's exported C functions.
#![no_main]
use std::cell::RefCell;

static API: hev_fuzz::Api = hev_fuzz::fmi_api!(hev_plant_fmu, true);

thread_local! {
    static DRIVER: RefCell<hev_fuzz::Driver<hev_plant_fmu::HevPlant>> =
        RefCell::new(hev_fuzz::Driver::new(&API));
}

libfuzzer_sys::fuzz_target!(|input: hev_fuzz::Input| {
    hev_fuzz::inquiries(&API);
    DRIVER.with(|d| d.borrow_mut().run(&input));
});
