//! Flush-to-zero and denormals-are-zero for the hand-written passes.
//!
//! A trained soft-argmax encoder can produce softmax probabilities (and their gradients) far below
//! `f32::MIN_POSITIVE`; x86 handles such denormal operands in microcode: on random replay rows a
//! trained stage-1 agent's conv DDPG update took 36 ms with them and 13.5 ms flushed
//! (`examples/denormal_check.rs`, one run, both ways). While a [`FlushDenormals`] guard
//! lives, the current thread's MXCSR has FTZ and DAZ set (denormal results and inputs are zero,
//! as PyTorch's `set_flush_denormal(True)` does); dropping it restores the previous state, so
//! code outside the guarded passes keeps IEEE semantics. Deterministic: the same inputs give the
//! same bits. A no-op on other architectures.

/// Sets FTZ and DAZ on this thread until dropped (see the module docs).
pub struct FlushDenormals {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = 0x8040; // bit 15: flush to zero, bit 6: denormals are zero

impl FlushDenormals {
    /// Saves the current floating-point control state and sets FTZ and DAZ.
    #[inline]
    #[allow(deprecated)] // _mm_getcsr / _mm_setcsr: the plain way to reach MXCSR
    pub fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: reading and writing MXCSR only changes how this thread rounds and flushes
            // SSE/AVX results; no memory is touched. SSE is part of the x86_64 baseline.
            let saved = unsafe { std::arch::x86_64::_mm_getcsr() };
            unsafe { std::arch::x86_64::_mm_setcsr(saved | FTZ_DAZ) };
            Self { saved }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Self {}
    }
}

impl Default for FlushDenormals {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for FlushDenormals {
    #[inline]
    #[allow(deprecated)]
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: restores the state saved in `new` on the same thread.
        unsafe {
            std::arch::x86_64::_mm_setcsr(self.saved)
        };
    }
}

#[cfg(test)]
mod tests {
    use super::FlushDenormals;

    #[test]
    fn denormals_flush_inside_the_guard_only() {
        let tiny = std::hint::black_box(f32::MIN_POSITIVE);
        let half = std::hint::black_box(0.5f32);
        let outside = tiny * half;
        assert!(outside > 0.0 && !outside.is_normal(), "IEEE gives a denormal");
        let inside = {
            let _g = FlushDenormals::new();
            std::hint::black_box(tiny) * std::hint::black_box(half)
        };
        if cfg!(target_arch = "x86_64") {
            assert_eq!(inside, 0.0, "flushed to zero inside the guard");
        }
        let after = std::hint::black_box(tiny) * std::hint::black_box(half);
        assert_eq!(after.to_bits(), outside.to_bits(), "IEEE again after the guard");
    }
}
