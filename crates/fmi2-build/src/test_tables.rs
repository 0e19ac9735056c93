//! A variable table for the unit tests: every base type, a display unit with an offset, a
//! calculated parameter, a constant output and a description that needs escaping.

use fmi2_export::{Variability, Variable};

pub(crate) static VARS: &[Variable] = &[
    Variable::real("time", 0).independent(),
    Variable::real("k", 1)
        .parameter(Variability::Fixed)
        .start_real(0.1)
        .describe("gain <&> \"quoted\""),
    Variable::real("k_db", 2)
        .calculated_parameter(Variability::Fixed)
        .unit("1"),
    Variable::real("u", 3)
        .input()
        .start_real(0.0)
        .unit("m/s")
        .display_unit("km/h"),
    Variable::real("y", 4)
        .output()
        .unit("m/s")
        .display_unit("km/h"),
    Variable::integer("version", 0)
        .output()
        .variability(Variability::Constant)
        .start_integer(3),
    Variable::real("T", 5)
        .output()
        .unit("K")
        .display_unit("degC"),
    Variable::boolean("b", 0).input().start_bool(false),
    Variable::string("s", 0)
        .parameter(Variability::Fixed)
        .start_string("x"),
];
