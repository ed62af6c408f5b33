//! The innermost loop of the tile search: add the squared byte differences of
//! one row to a band accumulator, `acc[j] += (a[j] - b[j])^2`.
//!
//! The loop is written so that the compiler vectorises it; the crate is built
//! for baseline x86-64 (SSE2), so on x86-64 a copy compiled with AVX2 enabled
//! is chosen at run time when the CPU has it (2x the lanes; measured in
//! `benches/synthesis.rs`). Both copies are the same source, so they return
//! the same integers (also tested).
#![allow(unsafe_code)]

/// Portable version.
#[inline(always)]
fn accumulate_portable(acc: &mut [u32], a: &[u8], b: &[u8]) {
    let n = acc.len().min(a.len()).min(b.len());
    let (acc, a, b) = (&mut acc[..n], &a[..n], &b[..n]);
    for j in 0..n {
        let d = i16::from(a[j]) - i16::from(b[j]);
        // d * d <= 65025 fits u16 exactly.
        acc[j] += u32::from(d.wrapping_mul(d) as u16);
    }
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
