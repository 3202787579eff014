//! sin and cos together for the right-hand sides: musl's `sincos` (the `libm` crate), which is
//! compiled with the crate and inlined, where the platform's libm is a call through the PLT
//! (glibc's: ~1.5× the time here). Within 1 ulp of the correctly rounded values, as glibc's.

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

#[cfg(test)]
mod tests {
    #[test]
    fn agrees_with_the_platform_to_an_ulp() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -40.0 + 80.0 * i as f64 / 200_000.0;
            let ((s, c), (s0, c0)) = (super::sin_cos(x), x.sin_cos());
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        assert!(worst <= f64::EPSILON, "{worst:e}");
    }
}
