//! The machine's double-precision peak, measured rather than assumed, for the
//! roofline of the force pass (criterion_summary.py): independent chains of
//! arithmetic, enough of them to hide the latency, on every core at once.
//!
//! Two peaks: AVX2 fused multiply-adds (the most the cores can do), and
//! SSE2 multiplies and adds in equal numbers, without FMA: the instructions
//! the pair loop is built from (it avoids FMA so that every build gives the
//! same bits). A CPU that splits 256-bit operations into two 128-bit halves
//! (AMD Zen 1) shows its true width here, which a table of flops per cycle
//! would not. Throughput is in flops, and for `clock_one_core` in cycles
//! (a chain of dependent integer adds).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};

/// Independent accumulators per thread: more than latency x issue width,
/// and with the two constants no more than the 16 vector registers.
const CHAINS: usize = 14;
const ROUNDS: usize = 1_000_000;

#[cfg(target_arch = "x86_64")]
mod kernels {
    use super::{CHAINS, ROUNDS};
    use std::arch::x86_64::*;

    /// Flops of one call of `fma_chains`: 4 lanes x 2 flops per chain and round.
    pub const FMA_FLOPS: u64 = (CHAINS * ROUNDS * 8) as u64;
    /// Flops of one call of `mul_add_chains`: 2 lanes x 1 flop per chain and round.
    pub const MUL_ADD_FLOPS: u64 = (CHAINS * ROUNDS * 2) as u64;

    /// Adds of one call of `add_chain`, each waiting for the last: one per
    /// clock cycle, so its rate is the core's clock (this VM reports only
    /// the nominal one).
    pub const ADDS: u64 = (ROUNDS * 4) as u64;

    pub fn add_chain(seed: u64) -> u64 {
        let mut x = seed;
        for _ in 0..ROUNDS {
            // SAFETY: register arithmetic only.
            unsafe { std::arch::asm!("add {0}, 1", "add {0}, 1", "add {0}, 1", "add {0}, 1", inout(reg) x, options(nomem, nostack)) };
        }
        x
    }

    /// # Safety
    /// The CPU must have AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn fma_chains(seed: f64) -> f64 {
        let (m, c) = (_mm256_set1_pd(0.999_999), _mm256_set1_pd(1e-9));
        let mut acc = [_mm256_set1_pd(seed); CHAINS];
        for _ in 0..ROUNDS {
            for a in acc.iter_mut() {
                *a = _mm256_fmadd_pd(*a, m, c);
            }
        }
        let mut out = [0.0; 4];
        let sum = acc.iter().fold(_mm256_setzero_pd(), |s, a| _mm256_add_pd(s, *a));
        _mm256_storeu_pd(out.as_mut_ptr(), sum);
        out.iter().sum()
    }

    /// Half the chains multiply, half add (SSE2, two lanes).
    pub fn mul_add_chains(seed: f64) -> f64 {
        // SAFETY: SSE2 is part of x86-64.
        unsafe {
            let (m, c) = (_mm_set1_pd(0.999_999), _mm_set1_pd(1e-9));
            let mut acc = [_mm_set1_pd(seed); CHAINS];
            for _ in 0..ROUNDS {
                let (products, sums) = acc.split_at_mut(CHAINS / 2);
                for a in products.iter_mut() {
                    *a = _mm_mul_pd(*a, m);
                }
                for a in sums.iter_mut() {
                    *a = _mm_add_pd(*a, c);
                }
            }
            let mut out = [0.0; 2];
            let sum = acc.iter().fold(_mm_setzero_pd(), |s, a| _mm_add_pd(s, *a));
            _mm_storeu_pd(out.as_mut_ptr(), sum);
            out.iter().sum()
        }
    }
}

/// Run `work` on every thread of rayon's pool at once (one per core).
fn on_every_core(work: impl Fn(f64) -> f64 + Sync) -> f64 {
    use rayon::prelude::*;
    (0..rayon::current_num_threads()).into_par_iter().with_max_len(1).map(|i| work(1.0 + i as f64)).sum()
}

#[cfg(target_arch = "x86_64")]
fn benches(c: &mut Criterion) {
    let threads = rayon::current_num_threads() as u64;
    let mut group = c.benchmark_group("peak");
    group.sample_size(10);
    // One core: the clock with the other idle (criterion_summary reads it as Hz).
    group.throughput(Throughput::Elements(kernels::ADDS));
    group.bench_function("clock_one_core", |b| b.iter(|| kernels::add_chain(std::hint::black_box(1))));
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        group.throughput(Throughput::Elements(kernels::FMA_FLOPS * threads));
        // SAFETY: AVX2 and FMA were detected just above.
        group.bench_function("avx2_fma", |b| b.iter(|| on_every_core(|seed| unsafe { kernels::fma_chains(seed) })));
    }
    group.throughput(Throughput::Elements(kernels::MUL_ADD_FLOPS * threads));
    group.bench_function("sse2_mul_add", |b| b.iter(|| on_every_core(kernels::mul_add_chains)));
    group.finish();
}

#[cfg(not(target_arch = "x86_64"))]
fn benches(_: &mut Criterion) {
    eprintln!("peak: measured on x86-64 only");
}

criterion_group!(peak, benches);
criterion_main!(peak);
