//! The machine's measured single-precision FMA peak: independent chains of fused
//! multiply-adds (enough to hide their latency), on 1 and on all cores, with the widest
//! instructions the CPU offers to the fast engine (AVX-512 or AVX2 + FMA), the ceiling
//! to set the engine's rates against (`bench_fast` prints them in GFLOP/s).
//!
//! `cargo run --release -p rl-policy --example fma_peak -- [--seconds 2]`
//!
//! Last line: `fma_peak_gflops_1core=.. fma_peak_gflops_all=.. isa=.. threads=..`.

use std::time::Instant;

/// Chains per call: twice the FMA latency (4 cycles) times the pipes (2).
const CHAINS: usize = 16;

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2(iters: u64) -> f32 {
    use std::arch::x86_64::*;
    let mut acc = [_mm256_set1_ps(0.0); CHAINS];
    let a = _mm256_set1_ps(0.999_999);
    let b = _mm256_set1_ps(1e-7);
    for _ in 0..iters {
        for x in &mut acc {
            *x = _mm256_fmadd_ps(*x, a, b);
        }
    }
    let mut out = [0f32; 8];
    let s = acc
        .iter()
        .fold(_mm256_set1_ps(0.0), |s, x| _mm256_add_ps(s, *x));
    // SAFETY: `out` holds 8 floats.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), s) };
    out.iter().sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn avx512(iters: u64) -> f32 {
    use std::arch::x86_64::*;
    let mut acc = [_mm512_set1_ps(0.0); CHAINS];
    let a = _mm512_set1_ps(0.999_999);
    let b = _mm512_set1_ps(1e-7);
    for _ in 0..iters {
        for x in &mut acc {
            *x = _mm512_fmadd_ps(*x, a, b);
        }
    }
    let s = acc
        .iter()
        .fold(_mm512_set1_ps(0.0), |s, x| _mm512_add_ps(s, *x));
    _mm512_reduce_add_ps(s)
}

/// The kernel and its lanes per instruction.
fn kernel() -> (&'static str, usize, fn(u64) -> f32) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the feature was detected.
            return ("avx512", 16, |n| unsafe { avx512(n) });
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the features were detected.
            return ("avx2+fma", 8, |n| unsafe { avx2(n) });
        }
    }
    ("none", 0, |_| 0.0)
}

/// GFLOP/s of `threads` threads running the kernel for about `seconds` (best of 3).
fn peak(threads: usize, seconds: f64, lanes: usize, f: fn(u64) -> f32) -> f64 {
    // Calibrate one thread's iterations for the duration.
    let t = Instant::now();
    std::hint::black_box(f(std::hint::black_box(1 << 20)));
    let per_iter = t.elapsed().as_secs_f64() / (1 << 20) as f64;
    let iters = (seconds / per_iter) as u64;
    (0..3)
        .map(|_| {
            let t = Instant::now();
            std::thread::scope(|s| {
                for _ in 0..threads {
                    s.spawn(|| std::hint::black_box(f(std::hint::black_box(iters))));
                }
            });
            let flops = (threads as u64 * iters * (CHAINS * lanes * 2) as u64) as f64;
            flops / t.elapsed().as_secs_f64() / 1e9
        })
        .fold(0.0, f64::max)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seconds = args
        .iter()
        .position(|a| a == "--seconds")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    let (isa, lanes, f) = kernel();
    if lanes == 0 {
        eprintln!("no AVX2 + FMA on this CPU: nothing to measure");
        std::process::exit(1);
    }
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let one = peak(1, seconds, lanes, f);
    let many = peak(all, seconds, lanes, f);
    println!("{isa}: 1 core {one:.1} GFLOP/s, {all} cores {many:.1} GFLOP/s");
    println!(
        "fma_peak_gflops_1core={one:.1} fma_peak_gflops_all={many:.1} isa={isa} threads={all}"
    );
}
