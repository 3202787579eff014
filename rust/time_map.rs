//! A periodic change of time variable for collocation, t = φ(τ), that puts the collocation
//! points where the period's integrands are least smooth: where a stroke crosses the edge of a
//! slender-body table's series, whose continuation is joined to them to the third derivative
//! only (`hydrodynamics`), so that a Fourier series in t converges only algebraically there,
//! and the series themselves vary on the scale of that edge (hundreds of points in t, against
//! about a hundred in τ).
//!
//! φ(τ) = τ - Σ_i ε_i [B(τ - c_i) - B(-c_i)], φ'(τ) = 1 - Σ_i ε_i (P(τ - c_i) - 1), with P the
//! Poisson kernel (1 - r²)/(1 - 2r cos x + r²) (mean 1) and B(x) = 2 atan(r sin x /
//! (1 - r cos x)) the periodic antiderivative of P - 1: analytic, φ(0) = 0, φ(τ + 2π) =
//! φ(τ) + 2π, and φ' = 1 - `DEPTH` at each centre, so points there are 1/(1 - DEPTH) times
//! denser in t. The centres c_i solve φ(c_i) = t_i, the times to cluster at, and the weights
//! ε_i set the depth at every centre, the other bumps' tails included (Newton's method on the
//! few c_i, a linear solve for the ε_i). Collocation then solves dθ/dτ = φ'(τ) C_θ(α(φ(τ)), θ),
//! and every period integral ∫ f dt is ∫ f φ' dτ.

use std::cell::RefCell;
use std::f64::consts::TAU;

use crate::kept::{kept, Kept};
use crate::trig::sin_cos;

/// The Poisson kernel's r: the width of each cluster is about 1 - r in τ. With `DEPTH` and
/// collocation's first clustered grid, chosen over r in [0.5, 0.85], depths in [0.7, 0.97] and
/// first grids of 64-192 points by the evaluations of maps of the sinusoid under slender-body
/// theory (L/R = 20 and 100, α0 up to 2π): 3 to 6 times fewer than unclustered.
pub const WIDTH_R: f64 = 0.6;
/// How much sparser in τ (denser in t) the points are at each centre: φ' = 1 - DEPTH there.
pub const DEPTH: f64 = 0.9;
/// The most centres a map takes (more: no map).
pub const MAX_CENTRES: usize = 4;

#[derive(Debug, Clone, PartialEq)]
pub struct TimeMap {
    /// The centres c_i in τ (none: the identity), with (sin c_i, cos c_i), B(-c_i) and the
    /// weight ε_i of each bump.
    centres: Vec<f64>,
    trig: Vec<(f64, f64)>,
    offsets: Vec<f64>,
    eps: Vec<f64>,
}

thread_local! {
    /// `TimeMap::clustered`'s last maps, by the times' bits.
    static KEPT_MAPS: Kept<Vec<u64>, TimeMap> = const { RefCell::new(Vec::new()) };
}

/// Clustered maps kept per thread.
const KEPT: usize = 4;

impl TimeMap {
    /// t = τ.
    pub fn identity() -> Self {
        TimeMap { centres: Vec::new(), trig: Vec::new(), offsets: Vec::new(), eps: Vec::new() }
    }

    /// Clustered at the times `t_i` (within [0, 2π)), with φ' = 1 - `DEPTH` at each (the
    /// weights ε_i solve that, every bump's tail included); a shallower depth, halved, while
    /// that cannot be met with φ' > 0 everywhere; the identity for none, for more than
    /// `MAX_CENTRES` or where no depth can be met.
    ///
    /// The maps of the last `KEPT` sets of times are kept per thread (a map's row asks for one
    /// set at every γ): a kept map is the one computing it again gives, to the bit.
    pub fn clustered(times: &[f64]) -> Self {
        if times.is_empty() || times.len() > MAX_CENTRES {
            return Self::identity();
        }
        let key: Vec<u64> = times.iter().map(|t| t.to_bits()).collect();
        kept(&KEPT_MAPS, KEPT, key, || Self::clustered_anew(times))
    }

    fn clustered_anew(times: &[f64]) -> Self {
        let mut depth = DEPTH;
        for _ in 0..4 {
            if let Some(map) = Self::placed(times, depth) {
                return map;
            }
            depth *= 0.5;
        }
        Self::identity()
    }

    /// The map with φ(c_i) = t_i and φ'(c_i) = 1 - depth: in turn the weights for the centres
    /// (Σ_k ε_k (P(c_i - c_k) - 1) = depth) and a Newton step for the centres (F_i = φ(c_i) -
    /// t_i, ∂F_i/∂c_k = δ_ik φ'(c_i) + ε_k (P(c_i - c_k) - P(c_k))), until they settle; None if
    /// they do not, a weight is not positive, or φ' comes near zero.
    fn placed(times: &[f64], depth: f64) -> Option<Self> {
        use nalgebra::{DMatrix, DVector};
        let n = times.len();
        let weights = |c: &[f64]| -> Option<Vec<f64>> {
            let a = DMatrix::from_fn(n, n, |i, k| poisson(c[i] - c[k]) - 1.0);
            let e = a.lu().solve(&DVector::from_element(n, depth))?;
            e.iter().all(|v| *v > 0.0).then(|| e.iter().copied().collect())
        };
        let mut map = TimeMap::with_centres(times.to_vec(), weights(times)?);
        for _ in 0..60 {
            let f: Vec<f64> = (0..n).map(|i| map.at(map.centres[i]).0 - times[i]).collect();
            if f.iter().all(|v| v.abs() <= 1e-14) {
                return map.monotone().then_some(map);
            }
            let jac = DMatrix::from_fn(n, n, |i, k| {
                let (ci, ck) = (map.centres[i], map.centres[k]);
                map.eps[k] * (poisson(ci - ck) - poisson(ck)) + if i == k { map.at(ci).1 } else { 0.0 }
            });
            let step = jac.lu().solve(&DVector::from_vec(f))?;
            let moved: Vec<f64> = map.centres.iter().zip(step.iter()).map(|(c, s)| c - s.clamp(-0.5, 0.5)).collect();
            let eps = weights(&moved)?;
            map = TimeMap::with_centres(moved, eps);
        }
        None
    }

    fn with_centres(centres: Vec<f64>, eps: Vec<f64>) -> Self {
        let trig: Vec<(f64, f64)> = centres.iter().map(|c| c.sin_cos()).collect();
        let offsets = trig.iter().map(|&(s, c)| bump(-s, c).0).collect();
        TimeMap { centres, trig, offsets, eps }
    }

    /// Appends what the map is, as bits (its centres and weights; the rest follows from them),
    /// to a cache key.
    pub(crate) fn push_key(&self, key: &mut Vec<u64>) {
        key.push(self.centres.len() as u64);
        key.extend(self.centres.iter().chain(&self.eps).map(|v| v.to_bits()));
    }

    pub fn is_identity(&self) -> bool {
        self.centres.is_empty()
    }

    /// (t, dt/dτ) at τ.
    #[inline]
    pub fn at(&self, tau: f64) -> (f64, f64) {
        let (mut t, mut dt) = (tau, 1.0);
        if self.centres.is_empty() {
            return (t, dt);
        }
        // sin, cos of τ - c_i by angle addition from those of τ (one sin_cos per τ).
        let (st, ct) = sin_cos(tau);
        for ((&(sc, cc), &b0), &e) in self.trig.iter().zip(&self.offsets).zip(&self.eps) {
            let (s, c) = (st * cc - ct * sc, ct * cc + st * sc);
            let (b, p) = bump(s, c);
            t -= e * (b - b0);
            dt -= e * p;
        }
        (t, dt)
    }

    /// τ with φ(τ) = t, for t in [0, 2π] (Newton's method from τ = t, kept inside a bracket).
    pub fn inverse(&self, t: f64) -> f64 {
        if self.is_identity() || t <= 0.0 || t >= TAU {
            return t;
        }
        let (mut lo, mut hi) = (0.0, TAU);
        let mut tau = t;
        for _ in 0..100 {
            let (v, d) = self.at(tau);
            let f = v - t;
            if f > 0.0 {
                hi = tau;
            } else {
                lo = tau;
            }
            let next = tau - f / d;
            let next = if next > lo && next < hi { next } else { 0.5 * (lo + hi) };
            if (next - tau).abs() <= 4.0 * f64::EPSILON * TAU {
                return next;
            }
            tau = next;
        }
        tau
    }

    /// Whether φ' stays well above zero: its least values are at the centres or midway
    /// between neighbours (equal bumps), where it is checked.
    fn monotone(&self) -> bool {
        let mut c = self.centres.clone();
        c.sort_by(f64::total_cmp);
        let n = c.len();
        (0..n).all(|i| {
            let next = if i + 1 < n { c[i + 1] } else { c[0] + TAU };
            self.at(c[i]).1 > 0.01 && self.at(0.5 * (c[i] + next)).1 > 0.01
        })
    }
}

/// (B(x), P(x) - 1) from sin x, cos x: P(x) - 1 = 2 (r cos x - r²)/(1 - 2r cos x + r²), whose
/// periodic antiderivative with B(0) = 0 is B(x) = 2 Σ r^k sin(kx)/k = 2 atan(r sin x /
/// (1 - r cos x)) (1 - r cos x > 0: no branch to track).
#[inline]
fn bump(s: f64, c: f64) -> (f64, f64) {
    let r = WIDTH_R;
    let below = 1.0 - r * c;
    (2.0 * (r * s / below).atan(), 2.0 * r * (c - r) / (1.0 - 2.0 * r * c + r * r))
}

/// P(x) = (1 - r²)/(1 - 2r cos x + r²), from `bump`'s P - 1.
#[inline]
fn poisson(x: f64) -> f64 {
    let (s, c) = sin_cos(x);
    1.0 + bump(s, c).1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_maps_are_the_maps() {
        // More sets than are kept, asked for twice over: every answer is the map computed
        // anew, and different times give different maps.
        let sets = [vec![1.0], vec![3.3, 5.9], vec![0.2, 1.9, 4.0, 6.1], vec![2.0, 2.5], vec![4.4], vec![0.7, 3.1]];
        for _ in 0..2 {
            for times in &sets {
                assert_eq!(TimeMap::clustered(times), TimeMap::clustered_anew(times));
            }
        }
        assert_ne!(TimeMap::clustered(&sets[0]), TimeMap::clustered(&[1.0 + 1e-12]));
    }

    #[test]
    fn the_map_is_a_periodic_increasing_change_of_time_with_its_derivative() {
        for times in [vec![1.0], vec![3.3, 5.9], vec![0.2, 1.9, 4.0, 6.1]] {
            let m = TimeMap::clustered(&times);
            assert!(!m.is_identity(), "{times:?}");
            // φ(0) = 0, φ(2π) = 2π, φ(c_i) = t_i.
            assert!(m.at(0.0).0.abs() < 1e-14 && (m.at(TAU).0 - TAU).abs() < 1e-13);
            for &t in &times {
                let tau = m.inverse(t);
                assert!((m.at(tau).0 - t).abs() < 1e-13, "{t}");
                // Clustered there: φ' small.
                assert!(m.at(tau).1 < 1.0 - 0.5 * DEPTH, "{t}: φ' = {}", m.at(tau).1);
            }
            // φ' is the derivative of φ (central differences), and φ is increasing.
            for j in 0..200 {
                let tau = -1.0 + 0.04 * j as f64;
                let h = 1e-5;
                let fd = (m.at(tau + h).0 - m.at(tau - h).0) / (2.0 * h);
                assert!((fd - m.at(tau).1).abs() < 1e-8, "τ = {tau}: {fd} vs {}", m.at(tau).1);
                assert!(m.at(tau).1 > 0.0);
                // Periodic offset: φ(τ + 2π) = φ(τ) + 2π.
                assert!((m.at(tau + TAU).0 - m.at(tau).0 - TAU).abs() < 1e-12);
            }
            // The mean of φ' over a period is one (the trapezoidal rule converges as r^N).
            let mean = (0..256).map(|j| m.at(TAU * j as f64 / 256.0).1).sum::<f64>() / 256.0;
            assert!((mean - 1.0).abs() < 1e-12, "{mean}");
        }
        assert!(TimeMap::clustered(&[]).is_identity());
    }
}
