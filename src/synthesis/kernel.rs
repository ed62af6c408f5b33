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

use std::sync::atomic::{AtomicBool, Ordering};

static FORCE_PORTABLE: AtomicBool = AtomicBool::new(false);

/// Makes [`run_fast`] use the portable path even when AVX2 is present (for
/// tests and benchmarks of the fallback).
#[doc(hidden)]
pub fn force_portable(on: bool) {
    FORCE_PORTABLE.store(on, Ordering::Relaxed);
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
    if has_avx2() && !FORCE_PORTABLE.load(Ordering::Relaxed) {
        // SAFETY: the CPU supports AVX2 (checked at run time just above).
        return unsafe { run_avx2(f) };
    }
    f()
}
