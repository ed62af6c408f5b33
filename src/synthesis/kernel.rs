//! The innermost loop of the tile search, `acc[j] += (a[j] - b[j])^2` over a
//! row of a cell band, and the run-time choice of instruction set for the
//! whole search.
//!
//! The loops are written so that the compiler vectorises them. The crate is
//! built for baseline x86-64 (SSE2), so `run_fast` runs a piece of work
//! (a tile search, a shortlist) inside a function compiled with AVX2 enabled
//! when the CPU has it; the work's `#[inline(always)]` loops are then
//! compiled for AVX2 (twice the lanes) with no call per row. Both paths are
//! the same source and return the same integers (tested, with
//! [`force_portable`] selecting the fallback).
#![allow(unsafe_code)]

/// Portable version.
#[inline(always)]
pub(crate) fn accumulate_portable(acc: &mut [u32], a: &[u8], b: &[u8]) {
    let n = acc.len().min(a.len()).min(b.len());
    let (acc, a, b) = (&mut acc[..n], &a[..n], &b[..n]);
    for j in 0..n {
        let d = i16::from(a[j]) - i16::from(b[j]);
        // d * d <= 65025 fits u16 exactly.
        acc[j] += u32::from(d.wrapping_mul(d) as u16);
    }
}

/// `sum_j (a[j] - b[j])^2` over the common length.
#[inline(always)]
pub(crate) fn sq_diff_sum(a: &[u8], b: &[u8]) -> u32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = 0u32;
    for j in 0..n {
        let d = i16::from(a[j]) - i16::from(b[j]);
        s += u32::from(d.wrapping_mul(d) as u16);
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn accumulate_avx2(acc: &mut [u32], a: &[u8], b: &[u8]) {
    accumulate_portable(acc, a, b);
}

#[cfg(target_arch = "x86_64")]
fn has_avx2() -> bool {
    use std::sync::OnceLock;
    static AVX2: OnceLock<bool> = OnceLock::new();
    *AVX2.get_or_init(|| std::is_x86_feature_detected!("avx2"))
}

/// `acc[j] += (a[j] - b[j])^2` over the common length, with the fastest
/// available instruction set.
#[inline]
pub(crate) fn accumulate_sq_diff(acc: &mut [u32], a: &[u8], b: &[u8]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU supports AVX2 (checked at run time just above).
        unsafe { accumulate_avx2(acc, a, b) };
        return;
    }
    accumulate_portable(acc, a, b);
}

/// The portable path, for tests against the dispatched one.
#[doc(hidden)]
pub fn accumulate_sq_diff_portable(acc: &mut [u32], a: &[u8], b: &[u8]) {
    accumulate_portable(acc, a, b);
}

/// The dispatched path (AVX2 when available), for tests.
#[doc(hidden)]
pub fn accumulate_sq_diff_dispatched(acc: &mut [u32], a: &[u8], b: &[u8]) {
    accumulate_sq_diff(acc, a, b);
}

#[cfg(feature = "internals")]
static FORCE_PORTABLE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Makes [`run_fast`] use the portable path even when AVX2 is present (for
/// the crate's tests of the fallback; with the `internals` feature).
#[cfg(feature = "internals")]
#[doc(hidden)]
pub fn force_portable(on: bool) {
    FORCE_PORTABLE.store(on, std::sync::atomic::Ordering::Relaxed);
}

/// Whether [`force_portable`] is on (never without `internals`).
#[inline]
fn portable_forced() -> bool {
    #[cfg(feature = "internals")]
    return FORCE_PORTABLE.load(std::sync::atomic::Ordering::Relaxed);
    #[cfg(not(feature = "internals"))]
    false
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Runs `f`, compiled with AVX2 when the CPU has it (see the module docs).
#[inline]
pub(crate) fn run_fast<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if has_avx2() && !portable_forced() {
        // SAFETY: the CPU supports AVX2 (checked at run time just above).
        return unsafe { run_avx2(f) };
    }
    f()
}

/// Bytes in one 6-px RGB patch row.
const PATCH_ROW: usize = 18;

/// SSD of a 6x6 RGB query patch `q` (108 contiguous bytes) against the patch
/// of `crop` starting at byte `start` with rows `stride` bytes apart; may stop
/// after three rows and return a partial sum once it exceeds `bound` (so a
/// result `> bound` means "worse than bound", an exact value otherwise).
///
/// # Panics
/// If the patch does not lie inside `crop`.
#[inline(always)]
pub(crate) fn patch_ssd_bounded(
    q: &[u8; 108],
    crop: &[u8],
    start: usize,
    stride: usize,
    bound: u32,
) -> u32 {
    assert!(
        start + 5 * stride + PATCH_ROW <= crop.len(),
        "patch inside crop"
    );
    #[cfg(target_arch = "x86_64")]
    if has_avx2() && !portable_forced() {
        // SAFETY: the CPU supports AVX2 (checked just above) and the patch
        // lies inside `crop` (asserted above).
        return unsafe { patch_ssd_avx2(q, crop, start, stride, bound) };
    }
    patch_ssd_portable(q, crop, start, stride, bound)
}

#[inline(always)]
fn patch_ssd_portable(q: &[u8; 108], crop: &[u8], start: usize, stride: usize, bound: u32) -> u32 {
    let mut s = 0u32;
    for r in 0..6 {
        let o = start + r * stride;
        s += sq_diff_sum(
            &q[r * PATCH_ROW..(r + 1) * PATCH_ROW],
            &crop[o..o + PATCH_ROW],
        );
        if r == 2 && s > bound {
            return s;
        }
    }
    s
}

/// u8 -> i16 widening, subtract, `madd` (pairs of squares summed into i32
/// lanes): 16 bytes of each row per instruction chain, the last 2 bytes of
/// each row scalar.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn patch_ssd_avx2(
    q: &[u8; 108],
    crop: &[u8],
    start: usize,
    stride: usize,
    bound: u32,
) -> u32 {
    use std::arch::x86_64::*;
    #[inline(always)]
    unsafe fn hsum(v: __m256i) -> u32 {
        let s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0b01_00_11_10));
        let s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0b10_11_00_01));
        _mm_cvtsi128_si32(s) as u32
    }
    let qp = q.as_ptr();
    let cp = crop.as_ptr().add(start);
    let mut acc = _mm256_setzero_si256();
    let mut tail = 0u32;
    for half in 0..2 {
        for r in half * 3..half * 3 + 3 {
            let a = _mm256_cvtepu8_epi16(_mm_loadu_si128(qp.add(r * PATCH_ROW) as *const __m128i));
            let b = _mm256_cvtepu8_epi16(_mm_loadu_si128(cp.add(r * stride) as *const __m128i));
            let d = _mm256_sub_epi16(a, b);
            acc = _mm256_add_epi32(acc, _mm256_madd_epi16(d, d));
            for j in 16..PATCH_ROW {
                let d = i32::from(*qp.add(r * PATCH_ROW + j)) - i32::from(*cp.add(r * stride + j));
                tail += (d * d) as u32;
            }
        }
        if half == 0 {
            let s = hsum(acc) + tail;
            if s > bound {
                return s;
            }
        }
    }
    hsum(acc) + tail
}

/// [`patch_ssd_bounded`] through the portable path, for tests.
#[doc(hidden)]
pub fn patch_ssd_bounded_portable(
    q: &[u8; 108],
    crop: &[u8],
    start: usize,
    stride: usize,
    bound: u32,
) -> u32 {
    patch_ssd_portable(q, crop, start, stride, bound)
}

/// [`patch_ssd_bounded`] through the dispatched path, for tests.
#[doc(hidden)]
pub fn patch_ssd_bounded_dispatched(
    q: &[u8; 108],
    crop: &[u8],
    start: usize,
    stride: usize,
    bound: u32,
) -> u32 {
    patch_ssd_bounded(q, crop, start, stride, bound)
}

/// Asks the CPU to bring the cache lines of `bytes` bytes from `p` closer
/// (a hint: no effect on results, never faults).
#[inline(always)]
pub(crate) fn prefetch_bytes(p: *const u8, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let mut o = 0;
        while o < bytes {
            // SAFETY: a prefetch is a hint that never dereferences in the
            // language's sense nor faults, whatever the address; SSE is part
            // of the x86-64 baseline.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(o).cast::<i8>()) };
            o += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, bytes);
}
