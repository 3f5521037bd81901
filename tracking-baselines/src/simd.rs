//! Runtime dispatch of the trackers' inner loops, the workspace's one pattern (as
//! `rl_policy::fast`'s): each loop is compiled three times (AVX-512, AVX2 + FMA, and the
//! baseline target), the widest the CPU supports is chosen when it is called, and one
//! process-wide switch (`set_portable_kernels`) forces the baseline. Here each loop is
//! written once, as plain element-wise Rust that LLVM vectorises; the code does not ask
//! for fused multiply-adds and every reduction has a fixed order, so all three give the
//! same bits (`tests/baselines.rs`: `trackers_give_the_same_boxes_on_every_instruction_set`).

use std::sync::atomic::{AtomicBool, Ordering};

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

static PORTABLE: AtomicBool = AtomicBool::new(false);

/// Forces the baseline-target variants of every dispatched loop (what a CPU without AVX2
/// runs), process-wide, to check that they give the same results; `false` restores the
/// automatic choice.
pub fn set_portable_kernels(on: bool) {
    PORTABLE.store(on, Ordering::Relaxed);
}

/// Whether [`set_portable_kernels`] is in force.
pub fn portable_kernels() -> bool {
    PORTABLE.load(Ordering::Relaxed)
}

/// The widest level available here (cached by the standard library's detection), or
/// the baseline where [`set_portable_kernels`] asked for it.
#[inline]
pub(crate) fn level() -> Level {
    if portable_kernels() {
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
