//! Strokes: periodic hinge angles α(t) with period 2π, evaluated with α̇.

use std::f64::consts::TAU;

use crate::error::Error;

/// Most harmonics a Fourier stroke may have.
pub const MAX_HARMONICS: usize = 64;
/// The smallest stroke amplitude: the net displacement goes as α0³ and the efficiency as α0⁴,
/// so below it they are lost to underflow and round-off (benches/accuracy.py).
pub const ALPHA0_MIN: f64 = 1e-4;

/// Checks a stroke amplitude α0 in [ALPHA0_MIN, 2π).
pub fn check_alpha0(alpha0: f64) -> Result<f64, Error> {
    if alpha0.is_finite() && alpha0 >= ALPHA0_MIN && alpha0 < TAU {
        Ok(alpha0)
    } else {
        Err(Error::invalid("alpha0", format!("in [{ALPHA0_MIN:e}, 2π)"), alpha0))
    }
}

/// A periodic stroke α(t), period 2π (time in units of 1/σ).
#[derive(Debug, Clone, PartialEq)]
pub enum Stroke {
    /// The paper's stroke α(t) = α0/2 · (1 + sin t): α sweeps [0, α0] once per period.
    Sinusoid { alpha0: f64 },
    /// α(t) = c0 + Σ_{k=1..K} (a_k cos kt + b_k sin kt); `range` is its (min, max) of α,
    /// found once when the stroke is made (`Stroke::fourier`).
    Fourier { c0: f64, a: Vec<f64>, b: Vec<f64>, range: (f64, f64) },
}

impl Stroke {
    /// The paper's sinusoid; α0 must be in [ALPHA0_MIN, 2π).
    pub fn sinusoid(alpha0: f64) -> Result<Self, Error> {
        check_alpha0(alpha0)?;
        Ok(Stroke::Sinusoid { alpha0 })
    }

    /// A Fourier stroke; refused unless its coefficients are finite, a and b have the same
    /// length (at most `MAX_HARMONICS`), and α(t) stays within [0, 2π) over the whole period
    /// (touching 0, as the paper's stroke does, is allowed; the links then overlap).
    pub fn fourier(c0: f64, a: Vec<f64>, b: Vec<f64>) -> Result<Self, Error> {
        if a.len() != b.len() {
            return Err(Error::invalid("stroke", "Fourier coefficients a and b of equal length", format!("{} and {}", a.len(), b.len())));
        }
        if a.len() > MAX_HARMONICS {
            return Err(Error::invalid("stroke", format!("at most {MAX_HARMONICS} harmonics"), a.len()));
        }
        if !(c0.is_finite() && a.iter().chain(&b).all(|v| v.is_finite())) {
            return Err(Error::invalid("stroke", "finite Fourier coefficients", "a non-finite value"));
        }
        let mut s = Stroke::Fourier { c0, a, b, range: (f64::NAN, f64::NAN) };
        let (lo, hi) = s.sampled_range();
        if let Stroke::Fourier { range, .. } = &mut s {
            *range = (lo, hi);
        }
        if lo < -1e-12 || hi >= TAU {
            return Err(Error::invalid("stroke", "a hinge angle α(t) within [0, 2π) at all times", format!("α ranging over [{lo:.6e}, {hi:.6e}]")));
        }
        if !(hi - lo >= ALPHA0_MIN) {
            return Err(Error::invalid("stroke", format!("a swing of α (max - min) of at least {ALPHA0_MIN:e}, as for the sinusoid's α0"), hi - lo));
        }
        Ok(s)
    }

    /// α(t) and α̇(t).
    #[inline]
    pub fn eval(&self, t: f64) -> (f64, f64) {
        match self {
            Stroke::Sinusoid { alpha0 } => {
                let (s, c) = t.sin_cos();
                (0.5 * alpha0 * (1.0 + s), 0.5 * alpha0 * c)
            }
            Stroke::Fourier { c0, a, b, .. } => {
                let (s1, c1) = t.sin_cos();
                let (mut s, mut c) = (s1, c1);
                let (mut al, mut ad) = (*c0, 0.0);
                for (k, (ak, bk)) in a.iter().zip(b).enumerate() {
                    let kf = (k + 1) as f64;
                    al += ak * c + bk * s;
                    ad += kf * (bk * c - ak * s);
                    // Angle addition gives sin and cos of (k+1)t from kt.
                    let (sn, cn) = (s * c1 + c * s1, c * c1 - s * s1);
                    s = sn;
                    c = cn;
                }
                (al, ad)
            }
        }
    }

    /// α̈(t), for locating the extremes of α.
    fn second_derivative(&self, t: f64) -> f64 {
        match self {
            Stroke::Sinusoid { alpha0 } => -0.5 * alpha0 * t.sin(),
            Stroke::Fourier { a, b, .. } => a
                .iter()
                .zip(b)
                .enumerate()
                .map(|(k, (ak, bk))| {
                    let kf = (k + 1) as f64;
                    let (s, c) = (kf * t).sin_cos();
                    -kf * kf * (ak * c + bk * s)
                })
                .sum(),
        }
    }

    /// Mean hinge angle over a period.
    pub fn mean(&self) -> f64 {
        match self {
            Stroke::Sinusoid { alpha0 } => 0.5 * alpha0,
            Stroke::Fourier { c0, .. } => *c0,
        }
    }

    /// The smallest and largest α over a period.
    pub fn range(&self) -> (f64, f64) {
        match self {
            Stroke::Sinusoid { alpha0 } => (0.0, *alpha0),
            Stroke::Fourier { range, .. } => *range,
        }
    }

    /// The range by a fine sampling, then Newton on α̇ = 0 from the extreme samples.
    fn sampled_range(&self) -> (f64, f64) {
        let harmonics = match self {
            Stroke::Sinusoid { .. } => 1,
            Stroke::Fourier { a, .. } => a.len().max(1),
        };
        let n = 256 * harmonics;
        let dt = TAU / n as f64;
        let (mut tmin, mut tmax, mut lo, mut hi) = (0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..n {
            let t = i as f64 * dt;
            let al = self.eval(t).0;
            if al < lo {
                lo = al;
                tmin = t;
            }
            if al > hi {
                hi = al;
                tmax = t;
            }
        }
        let refine = |mut t: f64| {
            let t0 = t;
            for _ in 0..20 {
                let d2 = self.second_derivative(t);
                if d2 == 0.0 {
                    break;
                }
                t = (t - self.eval(t).1 / d2).clamp(t0 - dt, t0 + dt);
            }
            self.eval(t).0
        };
        (lo.min(refine(tmin)), hi.max(refine(tmax)))
    }

    /// A short description for messages.
    pub fn describe(&self) -> String {
        match self {
            Stroke::Sinusoid { alpha0 } => format!("sinusoid(alpha0={alpha0})"),
            Stroke::Fourier { a, .. } => format!("fourier({} harmonics)", a.len()),
        }
    }
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourier_with_one_sine_term_is_the_sinusoid() {
        let s = Stroke::sinusoid(2.0).unwrap();
        let f = Stroke::fourier(1.0, vec![0.0], vec![1.0]).unwrap();
        for i in 0..100 {
            let t = 0.0731 * i as f64;
            let (x, y) = (s.eval(t), f.eval(t));
            assert!((x.0 - y.0).abs() < 1e-15 && (x.1 - y.1).abs() < 1e-15);
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let f = Stroke::fourier(2.0, vec![0.3, -0.1, 0.05], vec![0.5, 0.2, -0.07]).unwrap();
        for i in 0..50 {
            let t = 0.13 * i as f64;
            let h = 1e-6;
            let fd = (f.eval(t + h).0 - f.eval(t - h).0) / (2.0 * h);
            assert!((fd - f.eval(t).1).abs() < 1e-8);
        }
    }

    #[test]
    fn strokes_leaving_the_range_are_refused() {
        assert!(Stroke::fourier(0.5, vec![0.0], vec![0.6]).is_err());
        assert!(Stroke::fourier(6.0, vec![0.3], vec![0.0]).is_err());
        assert!(Stroke::fourier(1.0, vec![0.0, 0.1], vec![0.5]).is_err());
        assert!(Stroke::fourier(1.0, vec![f64::NAN], vec![0.5]).is_err());
        assert!(Stroke::sinusoid(0.0).is_err());
        assert!(Stroke::sinusoid(TAU).is_err());
        let (lo, hi) = Stroke::sinusoid(3.0).unwrap().range();
        assert!(lo.abs() < 1e-14 && (hi - 3.0).abs() < 1e-14);
    }
}
