//! The instruction set the hottest kernels may use, detected at run time.
//!
//! The library is built for the baseline of its target (x86-64: SSE2), so that one FMU
//! binary runs on any machine of the platform. The Riccati machinery's dense kernels on
//! fixed-size arrays (the LQR regulator's update, its operator and expansion, the real
//! Schur form, the prepared Lyapunov solves) are twins (`avx2_twin!`): compiled a second time for
//! AVX2, that copy taken when the processor has it. No bit changes: Rust never fuses a
//! product and a sum into one operation nor reorders a sum, so a wider vector does lane for
//! lane what two narrower ones did; only the instruction count falls (the pinned LQR and
//! COUPLED runs hold bit for bit either way). The multibody layer is not twinned.

/// Whether the processor runs AVX2 instructions (cached by the standard library after the
/// first call: one load and a test).
#[inline(always)]
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines a function `name` that runs `body` (an `#[inline(always)]` function of the same
/// parameters, which holds the work) in a copy compiled for AVX2 where the processor has it,
/// as built otherwise. Everything `body` inlines is compiled into the copy; what it calls out
/// of line runs as built (and may be a twin itself).
///
/// ```text
/// avx2_twin! {
///     /// Docs of `update`.
///     pub fn update(&mut self, h_b: &Square<M>) -> Result<()> = update_avx2 / update_inline(self, h_b)
/// }
/// ```
macro_rules! avx2_twin {
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident $([$($generics:tt)*])? ($($params:tt)*) -> $ret:ty = $avx2:ident / $body:ident ($($args:tt)*)
    ) => {
        $(#[$attr])*
        $vis fn $name $(<$($generics)*>)? ($($params)*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            if $crate::linalg::isa::avx2() {
                // SAFETY: the processor runs AVX2, all that the copy asks of it.
                return unsafe { Self::$avx2($($args)*) };
            }
            Self::$body($($args)*)
        }

        /// The copy compiled for AVX2 (the same bits, see `linalg::isa`).
        ///
        /// # Safety
        /// The processor must run AVX2.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[inline(never)]
        unsafe fn $avx2 $(<$($generics)*>)? ($($params)*) -> $ret {
            Self::$body($($args)*)
        }
    };
}
pub(crate) use avx2_twin;
