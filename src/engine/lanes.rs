//! Four f64 lanes in an AVX2 register: the loads, transposes and per-lane operations that the
//! pair kernels share ([`super::forces`] and [`super::tangential`]). Each helper is inlined
//! into a function compiled with AVX2 enabled, whose caller has checked that the CPU has it.
//! Every operation rounds as its scalar form does (IEEE 754, and no multiply-add is fused), so
//! a kernel written with them in its scalar form's order gives its bits.
#![cfg(target_arch = "x86_64")]

use super::forces::LANES;
use glam::DVec3;
use std::arch::x86_64::*;

/// Four f64 from the start of `v`.
#[inline(always)]
pub fn load(v: &[f64]) -> __m256d {
    assert!(v.len() >= LANES);
    // SAFETY: `v` holds at least four f64; AVX2 is enabled where this is inlined.
    unsafe { _mm256_loadu_pd(v.as_ptr()) }
}

/// The three components of `v` and a zero, without reading past it.
#[inline(always)]
pub fn load3(v: &DVec3) -> __m256d {
    // SAFETY: a DVec3 is three f64 (repr C), and the mask reads only those; AVX2 is enabled
    // where this is inlined.
    unsafe { _mm256_maskload_pd((v as *const DVec3).cast(), _mm256_set_epi64x(0, -1, -1, -1)) }
}

/// `v[k..k + 4]`, widened (exactly) to f64.
///
/// # Safety
/// `v` must hold `k + 4` values, and the CPU must have AVX2.
#[inline(always)]
pub unsafe fn widen(v: &[f32], k: usize) -> __m256d {
    debug_assert!(v.len() >= k + LANES);
    // SAFETY: the caller's guarantee.
    unsafe { _mm256_cvtps_pd(_mm_loadu_ps(v.as_ptr().add(k))) }
}

#[inline(always)]
pub fn store(v: __m256d) -> [f64; LANES] {
    let mut out = [0.0; LANES];
    // SAFETY: four f64 fit in `out`; AVX2 is enabled where this is inlined.
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
    out
}

/// Rows to columns of a 4 x 4 matrix.
#[inline(always)]
pub fn transpose([r0, r1, r2, r3]: [__m256d; 4]) -> [__m256d; 4] {
    // SAFETY: AVX2 is enabled where this is inlined.
    unsafe {
        let (t0, t1) = (_mm256_unpacklo_pd(r0, r1), _mm256_unpackhi_pd(r0, r1));
        let (t2, t3) = (_mm256_unpacklo_pd(r2, r3), _mm256_unpackhi_pd(r2, r3));
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    }
}

/// [`super::domain::Domain::separation`]'s minimum image along one periodic side.
#[inline(always)]
pub fn minimum_image(d: __m256d, size: __m256d, half: __m256d) -> __m256d {
    // SAFETY: AVX2 is enabled where this is inlined.
    unsafe {
        let above = _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(d, half), size);
        let below = _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d, _mm256_xor_pd(half, _mm256_set1_pd(-0.0))), size);
        _mm256_add_pd(_mm256_sub_pd(d, above), below)
    }
}
