//! Runtime dispatch of the engine's kernels, the workspace's one pattern (as
//! `tracking-baselines`' trackers'): each is compiled three times (AVX-512, AVX2 + FMA,
//! and the baseline), the best the CPU has is chosen when it is called, and one
//! process-wide switch ([`set_portable_kernels`]) forces the baseline.
//!
//! What is bit-identical: on one machine, every result, run after run and whatever the
//! thread count (fixed chunks reduced in order). Across instruction sets, not: the
//! intrinsic kernels (`rows`, `spectral`) use fused multiply-adds and their own blockings
//! and Conv4b's frequency-domain path runs only with AVX2 + FMA, so another CPU's results
//! agree to float precision, not bit for bit (`tests/portable.rs`: the portable kernels
//! within 1e-4 of the reference's outputs and 1e-3 of its gradients, as the SIMD ones).

use std::sync::atomic::{AtomicBool, Ordering};

static PORTABLE: AtomicBool = AtomicBool::new(false);

/// Forces the portable kernels (no SIMD intrinsics, no feature-specific builds),
/// process-wide: to test the paths CPUs without AVX-512 or AVX2 take, or to compare speed.
/// Matrix products inside the `gemm` crate keep its own dispatch.
pub fn set_portable_kernels(on: bool) {
    PORTABLE.store(on, Ordering::Relaxed);
}

/// Whether [`set_portable_kernels`] is in force.
pub fn portable_kernels() -> bool {
    PORTABLE.load(Ordering::Relaxed)
}

/// Defines `$vis fn $name(args) -> ret` calling the `#[inline(always)]` kernel `$imp`
/// compiled for the best instruction set available at run time.
macro_rules! dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident => $imp:ident ( $($arg:ident : $ty:ty),* $(,)? ) $(-> $ret:ty)?) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            if !$crate::fast::simd::portable_kernels() {
                #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma,bmi2")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn v4($($arg: $ty),*) $(-> $ret)? {
                    $imp($($arg),*)
                }
                #[target_feature(enable = "avx2,fma,bmi2")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn v3($($arg: $ty),*) $(-> $ret)? {
                    $imp($($arg),*)
                }
                if std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("avx512vl")
                    && std::is_x86_feature_detected!("avx512bw")
                    && std::is_x86_feature_detected!("avx512dq")
                {
                    // SAFETY: the CPU has every feature `v4` is compiled for.
                    return unsafe { v4($($arg),*) };
                }
                if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                    // SAFETY: the CPU has every feature `v3` is compiled for.
                    return unsafe { v3($($arg),*) };
                }
            }
            $imp($($arg),*)
        }
    };
}

pub(crate) use dispatch;
