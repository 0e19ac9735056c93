//! (d) Random FMI call sequences on the controller's exported C functions.
#![no_main]

hev_fuzz::calls_target!(hev_controller_fmu, HevController, false);
