//! [`fmu_variables!`](crate::fmu_variables): an FMU's variables declared once, one entry per
//! variable, from which the table, the value-reference constants and the get/set dispatch come.

/// Declares an FMU's variables once: each entry gives the base type, the name, the value
/// reference, the [`Variable`](crate::Variable) builder calls (causality, variability, start,
/// unit, range, description) and the accessor expressions. From it come
///
/// - `static $table: &[Variable]`, in entry order (the `ModelVariables` order);
/// - `mod $vr` with one `u32` constant per variable, named as the variable, in the submodules
///   `real`, `integer`, `boolean` and `string` (value references are unique per base type only);
/// - `mod $access` with `get_<type>(binder, vr) -> Option<T>` and
///   `set_<type>(binder, vr, value) -> Option<Result<(), FmuError>>` per base type (`None`: no
///   entry of that type and reference has that accessor), which the model's
///   [`FmuModel`](crate::FmuModel) methods call.
///
/// The `access` block names, per base type, the binder and type the getter and setter
/// expressions see and the name of the value being set; `mod access for Model(m, value);` is
/// short for the same binder `m: &Model` (getters) and `m: &mut Model` (setters) for every
/// type. The setter expression may use `?` on a `Result<_, FmuError>`; the glue has checked the value against the variable (finite and in
/// range for Reals, in range for Integers) before the setter runs. The access module imports the
/// declaring module's items (`use super::*`).
///
/// ```
/// use fmi2_export::{FmuError, ModelInfo, Variability, Variable};
///
/// pub struct Lag { gain: f64, y: f64, steps: i32 }
///
/// fmi2_export::fmu_variables! {
///     /// The variables.
///     pub static VARIABLES;
///     /// Value references.
///     pub mod vr;
///     /// Get/set dispatch.
///     mod access {
///         real(get m: &Lag, set m: &mut Lag, value);
///         integer(get m: &Lag, set m: &mut Lag, value);
///         boolean(get m: &Lag, set m: &mut Lag, value);
///         string(get m: &Lag, set m: &mut Lag, value);
///     }
///     variables {
///         real gain = 0 .parameter(Variability::Tunable).start_real(1.0).range(0.0, 10.0),
///             get m.gain, set m.gain = value;
///         real y = 1 .output().describe("the output"), get m.y;
///         integer steps = 0 .output(), get m.steps;
///     }
/// }
///
/// static INFO: ModelInfo = ModelInfo::new("Lag", "Lag", "a lag", VARIABLES);
///
/// # fn main() {
/// let mut lag = Lag { gain: 1.0, y: 0.5, steps: 3 };
/// assert_eq!(VARIABLES[1].name, "y");
/// assert_eq!(vr::real::y, 1);
/// assert_eq!(access::get_real(&lag, vr::real::y), Some(0.5));
/// assert_eq!(access::set_real(&mut lag, vr::real::gain, 2.0), Some(Ok(())));
/// assert_eq!(lag.gain, 2.0);
/// assert!(access::set_real(&mut lag, vr::real::y, 1.0).is_none(), "y has no setter");
/// assert_eq!(access::get_integer(&lag, vr::integer::steps), Some(3));
/// assert_eq!(INFO.variables.len(), 3);
/// # }
/// ```
#[macro_export]
macro_rules! fmu_variables {
    // Shorthand: every base type's getter sees `$m: &$model`, its setter `$m: &mut $model`.
    (
        $(#[$table_meta:meta])* $table_vis:vis static $table:ident;
        $(#[$vr_meta:meta])* $vr_vis:vis mod $vr:ident;
        $(#[$access_meta:meta])* $access_vis:vis mod $access:ident for $model:ident($m:ident, $v:ident);
        variables { $($variables:tt)* }
    ) => {
        $crate::fmu_variables! {
            $(#[$table_meta])* $table_vis static $table;
            $(#[$vr_meta])* $vr_vis mod $vr;
            $(#[$access_meta])* $access_vis mod $access {
                real(get $m: &$model, set $m: &mut $model, $v);
                integer(get $m: &$model, set $m: &mut $model, $v);
                boolean(get $m: &$model, set $m: &mut $model, $v);
                string(get $m: &$model, set $m: &mut $model, $v);
            }
            variables { $($variables)* }
        }
    };
    (
        $(#[$table_meta:meta])* $table_vis:vis static $table:ident;
        $(#[$vr_meta:meta])* $vr_vis:vis mod $vr:ident;
        $(#[$access_meta:meta])* $access_vis:vis mod $access:ident {
            real(get $rg:ident: $rgt:ty, set $rs:ident: $rst:ty, $rv:ident);
            integer(get $ig:ident: $igt:ty, set $is:ident: $ist:ty, $iv:ident);
            boolean(get $bg:ident: $bgt:ty, set $bs:ident: $bst:ty, $bv:ident);
            string(get $sg:ident: $sgt:ty, set $ss:ident: $sst:ty, $sv:ident);
        }
        variables {
            $(
                $(#[$var_meta:meta])*
                $ty:ident $name:ident = $value_reference:literal
                    $(.$method:ident($($arg:expr),* $(,)?))*
                    $(, get $get:expr)? $(, set $set:expr)?;
            )*
        }
    ) => {
        $(#[$table_meta])*
        $table_vis static $table: &[$crate::Variable] = &[
            $(
                $crate::Variable::$ty(stringify!($name), $value_reference)
                    $(.$method($($arg),*))*,
            )*
        ];

        $(#[$vr_meta])*
        $vr_vis mod $vr {
            $crate::__fmu_vr_module!(real, "`fmi2Real` value references.", $($ty $name $value_reference)*);
            $crate::__fmu_vr_module!(integer, "`fmi2Integer` value references.", $($ty $name $value_reference)*);
            $crate::__fmu_vr_module!(boolean, "`fmi2Boolean` value references.", $($ty $name $value_reference)*);
            $crate::__fmu_vr_module!(string, "`fmi2String` value references.", $($ty $name $value_reference)*);
        }

        $(#[$access_meta])*
        #[allow(dead_code, unused_variables)]
        $access_vis mod $access {
            #[allow(unused_imports)]
            use super::*;

            $crate::__fmu_accessors!(real "Real", get_real -> f64, set_real(f64), $rg: $rgt, $rs: $rst, $rv;
                $($ty $value_reference [$($get)?] [$($set)?])*);
            $crate::__fmu_accessors!(integer "Integer", get_integer -> i32, set_integer(i32), $ig: $igt, $is: $ist, $iv;
                $($ty $value_reference [$($get)?] [$($set)?])*);
            $crate::__fmu_accessors!(boolean "Boolean", get_boolean -> bool, set_boolean(bool), $bg: $bgt, $bs: $bst, $bv;
                $($ty $value_reference [$($get)?] [$($set)?])*);
            $crate::__fmu_accessors!(string "String", get_string -> String, set_string(&str), $sg: $sgt, $ss: $sst, $sv;
                $($ty $value_reference [$($get)?] [$($set)?])*);
        }
    };
}

/// [`FmuModel`](crate::FmuModel) get/set methods that call the `access` module declared by
/// [`fmu_variables!`] and refuse a value reference it has no accessor for; used inside the
/// model's `impl FmuModel`, naming the methods to generate (the others the model writes):
/// `fmi2_export::fmu_access_methods!(access: get_real, set_real, get_integer);`.
#[macro_export]
macro_rules! fmu_access_methods {
    ($access:ident: $($method:ident),+ $(,)?) => {
        $($crate::__fmu_access_method!($access $method);)+
    };
}

/// Helper of [`fmu_access_methods!`]: one method.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmu_access_method {
    ($access:ident get_real) => { $crate::__fmu_access_method!(@get $access get_real f64, "Real"); };
    ($access:ident set_real) => { $crate::__fmu_access_method!(@set $access set_real f64, "Real"); };
    ($access:ident get_integer) => {
        $crate::__fmu_access_method!(@get $access get_integer i32, "Integer");
    };
    ($access:ident set_integer) => {
        $crate::__fmu_access_method!(@set $access set_integer i32, "Integer");
    };
    ($access:ident get_boolean) => {
        $crate::__fmu_access_method!(@get $access get_boolean bool, "Boolean");
    };
    ($access:ident set_boolean) => {
        $crate::__fmu_access_method!(@set $access set_boolean bool, "Boolean");
    };
    ($access:ident get_string) => {
        $crate::__fmu_access_method!(@get $access get_string String, "String");
    };
    ($access:ident set_string) => {
        $crate::__fmu_access_method!(@set $access set_string &str, "String");
    };
    (@get $access:ident $method:ident $value:ty, $type_name:literal) => {
        fn $method(&self, vr: u32) -> Result<$value, $crate::FmuError> {
            $access::$method(self, vr)
                .ok_or_else(|| $crate::FmuError::unknown_value_reference($type_name, vr))
        }
    };
    (@set $access:ident $method:ident $value:ty, $type_name:literal) => {
        // (the glue has checked the value against the variable before this call)
        fn $method(&mut self, vr: u32, value: $value) -> Result<(), $crate::FmuError> {
            $access::$method(self, vr, value)
                .ok_or_else(|| $crate::FmuError::unknown_value_reference($type_name, vr))?
        }
    };
}

/// Helper of [`fmu_variables!`]: the getter and the setter of one base type, each a chain of
/// value-reference tests over the entries of that type (`[]`: the entry has no such accessor).
#[doc(hidden)]
#[macro_export]
macro_rules! __fmu_accessors {
    (
        $base:ident $type_name:literal, $get_fn:ident -> $value:ty, $set_fn:ident($set_value:ty),
        $g:ident: $gt:ty, $s:ident: $st:ty, $v:ident;
        $($ty:ident $value_reference:literal [$($get:expr)?] [$($set:expr)?])*
    ) => {
        #[doc = concat!("The ", $type_name, " getter of the entry with this value reference.")]
        pub fn $get_fn($g: $gt, vr: u32) -> Option<$value> {
            $($crate::__fmu_if!($base $ty { $( if vr == $value_reference { return Some($get); } )? });)*
            None
        }
        #[doc = concat!("The ", $type_name, " setter of the entry with this value reference.")]
        pub fn $set_fn($s: $st, vr: u32, $v: $set_value) -> Option<Result<(), $crate::FmuError>> {
            $($crate::__fmu_if!($base $ty { $( if vr == $value_reference {
                return Some((|| -> Result<(), $crate::FmuError> { $set; Ok(()) })());
            } )? });)*
            None
        }
    };
}

/// Helper of [`fmu_variables!`]: the value-reference constants of one base type.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmu_vr_module {
    ($base:ident, $doc:literal, $($ty:ident $name:ident $value_reference:literal)*) => {
        #[doc = $doc]
        #[allow(non_upper_case_globals)]
        pub mod $base {
            $($crate::__fmu_if!($base $ty {
                #[doc = concat!("`", stringify!($name), "`.")]
                pub const $name: u32 = $value_reference;
            });)*
        }
    };
}

/// Helper of [`fmu_variables!`]: the tokens when the two base types are the same, else nothing
/// (how one mixed, ordered list is split by type without a recursive macro).
#[doc(hidden)]
#[macro_export]
macro_rules! __fmu_if {
    (real real { $($t:tt)* }) => { $($t)* };
    (integer integer { $($t:tt)* }) => { $($t)* };
    (boolean boolean { $($t:tt)* }) => { $($t)* };
    (string string { $($t:tt)* }) => { $($t)* };
    ($want:ident $have:ident { $($t:tt)* }) => {};
}
