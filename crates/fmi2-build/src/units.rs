//! The built-in unit registry: SI base-unit exponents of the units a vehicle model uses, and the
//! display units the model description can declare under them.
//!
//! FMI 2.0 conventions: `value_in_base_units = factor * value + offset` for a `BaseUnit`, and
//! `display_value = factor * value + offset` for a `DisplayUnit`.

use fmi2_export::{Exponents, ModelInfo, UnitDefinition};

const fn e(kg: i8, m: i8, s: i8, a: i8, k: i8, rad: i8) -> Exponents {
    Exponents {
        kg,
        m,
        s,
        a,
        k,
        mol: 0,
        cd: 0,
        rad,
    }
}

const PI: f64 = std::f64::consts::PI;

/// The built-in units. Display units are declared in the model description only when a
/// variable uses them.
pub static BUILTIN_UNITS: &[UnitDefinition] = &[
    unit("1", e(0, 0, 0, 0, 0, 0), 1.0, &[("%", 100.0, 0.0)]),
    unit(
        "s",
        e(0, 0, 1, 0, 0, 0),
        1.0,
        &[
            ("ms", 1000.0, 0.0),
            ("min", 1.0 / 60.0, 0.0),
            ("h", 1.0 / 3600.0, 0.0),
        ],
    ),
    unit(
        "m",
        e(0, 1, 0, 0, 0, 0),
        1.0,
        &[("km", 1e-3, 0.0), ("mm", 1e3, 0.0)],
    ),
    unit("m/s", e(0, 1, -1, 0, 0, 0), 1.0, &[("km/h", 3.6, 0.0)]),
    unit("m/s2", e(0, 1, -2, 0, 0, 0), 1.0, &[]),
    unit("rad", e(0, 0, 0, 0, 0, 1), 1.0, &[("deg", 180.0 / PI, 0.0)]),
    unit(
        "rad/s",
        e(0, 0, -1, 0, 0, 1),
        1.0,
        &[("rpm", 30.0 / PI, 0.0)],
    ),
    unit("rad/s2", e(0, 0, -2, 0, 0, 1), 1.0, &[]),
    unit(
        "kg",
        e(1, 0, 0, 0, 0, 0),
        1.0,
        &[("g", 1e3, 0.0), ("t", 1e-3, 0.0)],
    ),
    unit(
        "kg/s",
        e(1, 0, -1, 0, 0, 0),
        1.0,
        &[("g/s", 1e3, 0.0), ("kg/h", 3600.0, 0.0)],
    ),
    unit("kg.m2", e(1, 2, 0, 0, 0, 0), 1.0, &[]),
    unit("N", e(1, 1, -2, 0, 0, 0), 1.0, &[("kN", 1e-3, 0.0)]),
    unit("N.m", e(1, 2, -2, 0, 0, 0), 1.0, &[]),
    unit("W", e(1, 2, -3, 0, 0, 0), 1.0, &[("kW", 1e-3, 0.0)]),
    unit(
        "J",
        e(1, 2, -2, 0, 0, 0),
        1.0,
        &[
            ("kJ", 1e-3, 0.0),
            ("MJ", 1e-6, 0.0),
            ("kWh", 1.0 / 3.6e6, 0.0),
        ],
    ),
    unit("V", e(1, 2, -3, -1, 0, 0), 1.0, &[]),
    unit("A", e(0, 0, 0, 1, 0, 0), 1.0, &[]),
    unit("Ohm", e(1, 2, -3, -2, 0, 0), 1.0, &[("mOhm", 1e3, 0.0)]),
    unit("C", e(0, 0, 1, 1, 0, 0), 1.0, &[("A.h", 1.0 / 3600.0, 0.0)]),
    unit("K", e(0, 0, 0, 0, 1, 0), 1.0, &[("degC", 1.0, -273.15)]),
    unit("J/K", e(1, 2, -2, 0, -1, 0), 1.0, &[]),
    unit("W/K", e(1, 2, -3, 0, -1, 0), 1.0, &[]),
    unit(
        "Pa",
        e(1, -1, -2, 0, 0, 0),
        1.0,
        &[("kPa", 1e-3, 0.0), ("bar", 1e-5, 0.0)],
    ),
    unit("m3", e(0, 3, 0, 0, 0, 0), 1.0, &[("l", 1e3, 0.0)]),
    unit("m2", e(0, 2, 0, 0, 0, 0), 1.0, &[]),
    unit("1/s", e(0, 0, -1, 0, 0, 0), 1.0, &[("Hz", 1.0, 0.0)]),
    unit(
        "kg/J",
        e(0, -2, 2, 0, 0, 0),
        1.0,
        &[("g/(kW.h)", 3.6e9, 0.0)],
    ),
    unit("kg/m3", e(1, -3, 0, 0, 0, 0), 1.0, &[]),
];

const fn unit(
    name: &'static str,
    exponents: Exponents,
    factor: f64,
    display_units: &'static [(&'static str, f64, f64)],
) -> UnitDefinition {
    UnitDefinition {
        name,
        exponents,
        factor,
        offset: 0.0,
        display_units,
    }
}

/// Looks a unit up: the model's extra units first, then the built-in registry.
pub fn find_unit(info: &ModelInfo, name: &str) -> Option<&'static UnitDefinition> {
    info.extra_units
        .iter()
        .chain(BUILTIN_UNITS.iter())
        .find(|u| u.name == name)
}

/// A display unit of `unit`: `(name, factor, offset)`.
pub fn find_display_unit(unit: &UnitDefinition, name: &str) -> Option<(&'static str, f64, f64)> {
    unit.display_units
        .iter()
        .copied()
        .find(|(n, _, _)| *n == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_units_are_unique_and_dimensions_are_right() {
        let mut names: Vec<&str> = BUILTIN_UNITS.iter().map(|u| u.name).collect();
        names.sort_unstable();
        let before = names.len();
        names.dedup();
        assert_eq!(before, names.len(), "duplicate unit name");
        let info = ModelInfo::new("X", "X", "", &[]);
        let watt = find_unit(&info, "W").expect("W");
        let nm = find_unit(&info, "N.m").expect("N.m");
        let rads = find_unit(&info, "rad/s").expect("rad/s");
        // W = N.m * rad/s with rad treated as a dimension of its own: compare without rad.
        assert_eq!(watt.exponents.kg, nm.exponents.kg);
        assert_eq!(watt.exponents.s, nm.exponents.s + rads.exponents.s);
        assert_eq!(find_unit(&info, "V").map(|u| u.exponents.a), Some(-1));
        let (_, kmh, _) =
            find_display_unit(find_unit(&info, "m/s").expect("m/s"), "km/h").expect("km/h");
        assert_eq!(kmh, 3.6);
        let (_, _, c_offset) =
            find_display_unit(find_unit(&info, "K").expect("K"), "degC").expect("degC");
        assert_eq!(c_offset, -273.15);
    }
}
