//! (d) Random FMI call sequences on the plant's exported C functions.
#![no_main]

hev_fuzz::calls_target!(hev_plant_fmu, HevPlant, true);
