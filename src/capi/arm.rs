//! Runtime arm sizes over compile-time-sized core types: an enum with one variant per
//! supported size (2..=6, as `with_arm_links!`), and a macro that runs generic code on
//! whichever variant a handle holds.

/// Declares `enum $name { N2($inner<2>), .., N6($inner<6>) }` and `From<$inner<NM>>` for it.
macro_rules! arm_sized_enum {
    ($(#[$meta:meta])* $name:ident of $inner:ident) => {
        $(#[$meta])*
        // The handle boxes the whole enum once; boxing each variant would add an indirection per call.
        #[allow(clippy::large_enum_variant)]
        pub(crate) enum $name {
            N2($inner<2>),
            N3($inner<3>),
            N4($inner<4>),
            N5($inner<5>),
            N6($inner<6>),
        }
        arm_sized_enum!(@from $name, $inner, N2 2, N3 3, N4 4, N5 5, N6 6);
    };
    (@from $name:ident, $inner:ident, $($variant:ident $n:literal),*) => {
        $(impl From<$inner<$n>> for $name {
            fn from(value: $inner<$n>) -> Self {
                $name::$variant(value)
            }
        })*
    };
}

/// `arm_dispatch!(Enum, value, x => body)`: evaluates `body` with `x` bound to the variant's
/// payload; `body` is compiled once per arm size, so it may call generic functions.
macro_rules! arm_dispatch {
    ($name:ident, $value:expr, $x:ident => $body:expr) => {
        match $value {
            $name::N2($x) => $body,
            $name::N3($x) => $body,
            $name::N4($x) => $body,
            $name::N5($x) => $body,
            $name::N6($x) => $body,
        }
    };
}

pub(crate) use arm_dispatch;
pub(crate) use arm_sized_enum;
