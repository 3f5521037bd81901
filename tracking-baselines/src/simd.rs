//! Runtime dispatch of the trackers' inner loops: each loop is written once, as plain
//! element-wise Rust that LLVM vectorises, and compiled three times (AVX-512, AVX2 + FMA,
//! and the baseline target); the widest one the CPU supports is chosen at run time. The
//! code does not ask for fused multiply-adds, so all three give the same bits.

/// The instruction-set level the running CPU supports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Level {
    /// AVX-512 F.
    V4,
    /// AVX2 and FMA.
    V3,
    /// The compilation target's baseline.
    Base,
}

thread_local! {
    /// Set by [`set_base_only`]: this thread runs the baseline variants.
    static BASE_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Makes this thread run the baseline-target variants of every dispatched loop (as on a
/// CPU without AVX2), to check that they give the same results; `false` restores the
/// automatic choice.
pub fn set_base_only(on: bool) {
    BASE_ONLY.with(|b| b.set(on));
}

/// The widest level available here (cached by the standard library's detection), or
/// the baseline where [`set_base_only`] asked for it.
#[inline]
pub(crate) fn level() -> Level {
    if BASE_ONLY.with(|b| b.get()) {
        return Level::Base;
    }
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Level::V4;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Level::V3;
        }
    }
    Level::Base
}

/// Defines `[vis] fn $name(args) -> ret` that runs `$body` compiled for the widest
/// instruction set the CPU has. The body must be safe code.
macro_rules! dispatched {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($a:ident: $t:ty),* $(,)?) -> $ret:ty $body:block) => {
        $(#[$m])*
        $vis fn $name($($a: $t),*) -> $ret {
            #[inline(always)]
            fn body($($a: $t),*) -> $ret $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512vl,avx2,fma,bmi2")]
                fn v4($($a: $t),*) -> $ret { body($($a),*) }
                #[target_feature(enable = "avx2,fma,bmi2")]
                fn v3($($a: $t),*) -> $ret { body($($a),*) }
                match $crate::simd::level() {
                    // SAFETY: the CPU has the features these variants were compiled for.
                    $crate::simd::Level::V4 => return unsafe { v4($($a),*) },
                    // SAFETY: as above.
                    $crate::simd::Level::V3 => return unsafe { v3($($a),*) },
                    $crate::simd::Level::Base => {}
                }
            }
            body($($a),*)
        }
    };
}
pub(crate) use dispatched;
