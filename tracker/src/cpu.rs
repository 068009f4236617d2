//! What the CPU offers the vector paths, detected at run time (cached by std).

/// AVX2 and FMA.
pub fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Set by [`allow_avx512`]`(false)`.
static AVX512_REFUSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether what is built from now on (a tracker, a transform's fields) may take the
/// AVX-512 paths where the CPU has them (by default it may). The jets are the same
/// bit for bit either way: this is for timing the paths against each other in one
/// process (`threads_ab … avx2`).
pub fn allow_avx512(allowed: bool) {
    AVX512_REFUSED.store(!allowed, std::sync::atomic::Ordering::Relaxed);
}

/// AVX-512F beside AVX2 and FMA (the jets' taps take 512-bit registers), unless
/// refused by [`allow_avx512`].
pub fn has_avx512f() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !AVX512_REFUSED.load(std::sync::atomic::Ordering::Relaxed)
            && has_avx2_fma()
            && is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
