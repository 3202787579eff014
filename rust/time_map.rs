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
//! φ(τ) + 2π, and φ' at each centre c_i as its site asks (`sites`: the crossings, and the
//! stroke's extremes that come near an edge, each by its time scale), so points there are
//! 1/φ' times denser in t. The centres solve φ(c_i) = t_i, the times to cluster at, and the
//! weights ε_i set the depth at every centre, the other bumps' tails included (Newton's method on the
//! few c_i, a linear solve for the ε_i). Collocation then solves dθ/dτ = φ'(τ) C_θ(α(φ(τ)), θ),
//! and every period integral ∫ f dt is ∫ f φ' dτ.

use std::cell::RefCell;
use std::f64::consts::TAU;

use crate::kept::{kept, Kept};
use crate::stroke::Stroke;
use crate::trig::sin_cos;

/// The Poisson kernel's r: the width of each cluster is about 1 - r in τ. With `DEPTH` and
/// collocation's first clustered grid, chosen over r in [0.5, 0.85], depths in [0.7, 0.97] and
/// first grids of 64-192 points by the evaluations of maps of the sinusoid under slender-body
/// theory (L/R = 20 and 100, α0 up to 2π): 3 to 6 times fewer than unclustered.
pub const WIDTH_R: f64 = 0.6;
/// The least depth at a crossing of the series' edge: φ' ≤ 1 - DEPTH there (points at least
/// ten times denser in t), the join's kink asking for that whatever the time scale.
pub const DEPTH: f64 = 0.9;
/// φ' at a site per unit of its time scale (`sites`). With `RATE_MIN`, `NEAR` and
/// `EXTREME_RATE_MAX`, chosen by the right-hand sides of maps of the sinusoid (α0 in [0.3,
/// 6.2], γ in [0.1, 10]), of sinusoids reaching within 3 lo of 2π - lo, and of Fourier strokes
/// inside the valid range, at L/R = 20, 100, 300, 1000 and 10⁴, over 0.1-1 for STRETCH,
/// 0.01-0.03 for `RATE_MIN`, 3-8 for `NEAR` and 0.2-0.8 for `EXTREME_RATE_MAX`; against one
/// depth for every crossing (0.9), 1.7-2.2 times RFT's right-hand sides at L/R = 20 and 100
/// stay so, and 2.9, 5.8 and 25 times at L/R = 300, 1000 and 10⁴ become 2.5, 2.8 and 3.6
/// (benches/hydro_speed.py).
pub const STRETCH: f64 = 0.5;
/// The densest clustering: φ' ≥ RATE_MIN (50 times denser in t).
pub const RATE_MIN: f64 = 0.02;
/// An extreme of α within NEAR lo of an edge may be a site.
pub const NEAR: f64 = 8.0;
/// An extreme whose φ' would reach this is not a site.
pub const EXTREME_RATE_MAX: f64 = 0.3;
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
    /// `TimeMap::clustered`'s last maps, by the sites' bits.
    static KEPT_MAPS: Kept<Vec<u64>, TimeMap> = const { RefCell::new(Vec::new()) };
}

/// Clustered maps kept per thread.
const KEPT: usize = 4;

impl TimeMap {
    /// t = τ.
    pub fn identity() -> Self {
        TimeMap { centres: Vec::new(), trig: Vec::new(), offsets: Vec::new(), eps: Vec::new() }
    }

    /// Clustered at the sites' times (within [0, 2π)), with φ' at each as the site asks (the
    /// weights ε_i solve that, every bump's tail included); shallower depths, halved, while
    /// that cannot be met (`monotone`); the identity for none, for more than `MAX_CENTRES` or
    /// where no depth can be met.
    ///
    /// The maps of the last `KEPT` sets of sites are kept per thread (a map's row asks for one
    /// set at every γ): a kept map is the one computing it again gives, to the bit.
    pub fn clustered(sites: &[Site]) -> Self {
        if sites.is_empty() || sites.len() > MAX_CENTRES {
            return Self::identity();
        }
        let key: Vec<u64> = sites.iter().flat_map(|s| [s.t.to_bits(), s.rate.to_bits()]).collect();
        kept(&KEPT_MAPS, KEPT, key, || Self::clustered_anew(sites))
    }

    fn clustered_anew(sites: &[Site]) -> Self {
        let times: Vec<f64> = sites.iter().map(|s| s.t).collect();
        let mut depths: Vec<f64> = sites.iter().map(|s| 1.0 - s.rate).collect();
        for _ in 0..4 {
            if let Some(map) = Self::placed(&times, &depths) {
                return map;
            }
            depths.iter_mut().for_each(|d| *d *= 0.5);
        }
        Self::identity()
    }

    /// The map with φ(c_i) = t_i and φ'(c_i) = 1 - depth_i: in turn the weights for the centres
    /// (Σ_k ε_k (P(c_i - c_k) - 1) = depth_i) and a Newton step for the centres (F_i = φ(c_i) -
    /// t_i, ∂F_i/∂c_k = δ_ik φ'(c_i) + ε_k (P(c_i - c_k) - P(c_k))), until they settle; None if
    /// they do not, a weight is not positive, or `monotone` refuses the map.
    fn placed(times: &[f64], depths: &[f64]) -> Option<Self> {
        use nalgebra::{DMatrix, DVector};
        let n = times.len();
        let weights = |c: &[f64]| -> Option<Vec<f64>> {
            let a = DMatrix::from_fn(n, n, |i, k| poisson(c[i] - c[k]) - 1.0);
            let e = a.lu().solve(&DVector::from_column_slice(depths))?;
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

    /// Whether φ' stays above RATE_MIN/2 at the centres and midway between neighbours, where
    /// equal bumps have their least values. Where deep sites overlap, φ' may dip lower between
    /// them, below zero even: the map then folds (t runs back for a moment), which leaves
    /// collocation exact, since the substitution ∫ f dt = ∫ f φ' dτ, the flow over a period and
    /// the positions' running integrals hold for any smooth φ with φ(τ + 2π) = φ(τ) + 2π, and
    /// `inverse` finds a preimage (its bracket keeps φ - t of opposite signs at its ends). Such
    /// maps (thin links, L/R ~ 10⁴, with crossings close together) took 1.7 times fewer
    /// right-hand sides over maps of the sinusoid at L/R = 10⁴, and 5.5 times fewer over those
    /// that reach within 3 lo of 2π - lo, than refusing them and making the sites shallower.
    fn monotone(&self) -> bool {
        let mut c = self.centres.clone();
        c.sort_by(f64::total_cmp);
        let n = c.len();
        (0..n).all(|i| {
            let next = if i + 1 < n { c[i + 1] } else { c[0] + TAU };
            self.at(c[i]).1 > 0.5 * RATE_MIN && self.at(0.5 * (c[i] + next)).1 > 0.5 * RATE_MIN
        })
    }
}

/// A time to cluster collocation points at, and dt/dτ = φ' wanted there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    pub t: f64,
    pub rate: f64,
}

/// Where a stroke's points are clustered under a table whose series end at `lo` and 2π - lo,
/// and how densely: each site has a time scale T on which the coefficients change there, and
/// φ' = `STRETCH` T, so that T spans about the same stretch of τ whatever the aspect ratio.
/// - Every crossing of an edge (where the continuation is joined to the series to the third
///   derivative only): T = lo/|α̇|, the time α would take at that rate from lo to α = 0 (2π),
///   where the series' functions are singular; φ' within [`RATE_MIN`, 1 - `DEPTH`].
/// - The smallest or largest α, when it stays inside the series but within `NEAR` lo of an
///   edge: T = √(2 d/|α̈|), with d its distance to 0 (2π), the time α would take at that
///   curvature to get there; a site only where φ' < `EXTREME_RATE_MAX` (a gentler variation
///   is cheaper on the plain grid), and while there are fewer than `MAX_CENTRES` sites.
pub fn sites(stroke: &Stroke, lo: f64) -> Vec<Site> {
    let rate = |scale: f64| (STRETCH * scale).max(RATE_MIN);
    let mut out: Vec<Site> = stroke
        .crossings(&[lo, TAU - lo])
        .into_iter()
        .map(|t| Site { t, rate: rate(lo / stroke.eval(t).1.abs()).min(1.0 - DEPTH) })
        .collect();
    let (min, max) = stroke.range();
    let near_lo = min > lo && min < lo + NEAR * lo;
    let near_hi = max < TAU - lo && max > TAU - lo - NEAR * lo;
    if near_lo || near_hi {
        let (t_min, t_max) = stroke.extreme_times();
        for (near, t, distance) in [(near_lo, t_min, min), (near_hi, t_max, TAU - max)] {
            let curvature = stroke.acceleration(t).abs();
            // Crossings first: extremes only while a map can take them.
            if near && curvature > 0.0 && out.len() < MAX_CENTRES {
                let r = rate((2.0 * distance / curvature).sqrt());
                if r < EXTREME_RATE_MAX {
                    out.push(Site { t, rate: r });
                }
            }
        }
    }
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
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
        // anew, and different times or rates give different maps.
        let sets = [vec![1.0], vec![3.3, 5.9], vec![0.2, 1.9, 4.0, 6.1], vec![2.0, 2.5], vec![4.4], vec![0.7, 3.1]];
        for _ in 0..2 {
            for times in &sets {
                let sites = at(times, 0.1);
                assert_eq!(TimeMap::clustered(&sites), TimeMap::clustered_anew(&sites));
            }
        }
        assert_ne!(TimeMap::clustered(&at(&sets[0], 0.1)), TimeMap::clustered(&at(&[1.0 + 1e-12], 0.1)));
        assert_ne!(TimeMap::clustered(&at(&sets[0], 0.1)), TimeMap::clustered(&at(&sets[0], 0.05)));
    }

    fn at(times: &[f64], rate: f64) -> Vec<Site> {
        times.iter().map(|&t| Site { t, rate }).collect()
    }

    #[test]
    fn the_map_is_a_periodic_increasing_change_of_time_with_its_derivative() {
        let site = |t, rate| Site { t, rate };
        let mixed = [site(0.3, 0.02), site(2.0, 0.3), site(4.5, 0.1)];
        for sites in [at(&[1.0], 0.1), at(&[3.3, 5.9], 0.1), at(&[0.2, 1.9, 4.0, 6.1], 0.1), mixed.to_vec()] {
            let m = TimeMap::clustered(&sites);
            assert!(!m.is_identity(), "{sites:?}");
            // φ(0) = 0, φ(2π) = 2π, φ(c_i) = t_i, and φ' there as each site asks.
            assert!(m.at(0.0).0.abs() < 1e-14 && (m.at(TAU).0 - TAU).abs() < 1e-13);
            for s in &sites {
                let tau = m.inverse(s.t);
                assert!((m.at(tau).0 - s.t).abs() < 1e-13, "{s:?}");
                assert!((m.at(tau).1 - s.rate).abs() < 1e-12, "{s:?}: φ' = {}", m.at(tau).1);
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

    #[test]
    fn a_folded_map_keeps_integrals_and_finds_preimages() {
        // Two deep sites 0.04 apart: φ' dips below zero between them (t runs back), while
        // held above RATE_MIN/2 at the centres and midpoints. The substitution still holds:
        // ∫ exp(sin t) dt over a period = 2π I0(1), by the trapezoidal rule in τ; and `inverse`
        // finds a τ with φ(τ) = t for every t.
        let site = |t, rate| Site { t, rate };
        let m = TimeMap::clustered(&[site(1.57, 0.05), site(4.68, 0.02), site(4.72, 0.02)]);
        assert!(!m.is_identity());
        let least = (0..20000).map(|j| m.at(TAU * j as f64 / 20000.0).1).fold(f64::INFINITY, f64::min);
        assert!(least < 0.0, "{least}: no fold to test");
        let n = 1024;
        let integral = (0..n)
            .map(|j| {
                let (t, dt) = m.at(TAU * j as f64 / n as f64);
                t.sin().exp() * dt
            })
            .sum::<f64>()
            * (TAU / n as f64);
        assert!((integral - TAU * 1.266_065_877_752_008_4).abs() < 1e-12, "{integral}");
        for j in 1..400 {
            let t = TAU * j as f64 / 400.0;
            assert!((m.at(m.inverse(t)).0 - t).abs() < 1e-12, "{t}");
        }
    }

    #[test]
    fn sites_are_the_crossings_and_the_near_extremes_with_their_time_scales() {
        use std::f64::consts::PI;
        let lo = 0.012;
        // The sinusoid α0/2 (1 + sin t) crosses lo where sin t = 2 lo/α0 - 1, at α̇ = ±α0/2 cos t:
        // T = lo/|α̇|, φ' = T/2 within [RATE_MIN, 1 - DEPTH].
        for alpha0 in [0.05, 0.5, 3.0] {
            let got = sites(&Stroke::sinusoid(alpha0).unwrap(), lo);
            assert_eq!(got.len(), 2, "α0 {alpha0}: {got:?}");
            let s = 2.0 * lo / alpha0 - 1.0;
            let rate = (0.5 * lo / (0.5 * alpha0 * (1.0 - s * s).sqrt())).clamp(0.02, 0.1);
            let times = [PI - s.asin(), TAU + s.asin()];
            for (site, t) in got.iter().zip(times) {
                assert!((site.t - t).abs() < 1e-12 && (site.rate - rate).abs() < 1e-12, "α0 {alpha0}: {site:?}");
            }
        }
        // One whose largest α, α0, comes within 8 lo of 2π - lo without crossing it: a site at
        // t = π/2 too, with T = √(2 (2π - α0)/(α0/2)) (α̈ = -α0/2 there).
        let alpha0 = TAU - 5.0 * lo;
        let got = sites(&Stroke::sinusoid(alpha0).unwrap(), lo);
        assert_eq!(got.len(), 3, "{got:?}");
        let top = got.iter().find(|s| (s.t - 0.5 * PI).abs() < 1e-12).expect("a site at the top");
        let want = 0.5 * (2.0 * (TAU - alpha0) / (0.5 * alpha0)).sqrt();
        assert!((top.rate - want).abs() < 1e-12, "{top:?} vs {want}");
        assert!(got.windows(2).all(|w| w[0].t < w[1].t));
        // Further than 8 lo, or where it crosses: no site at the top.
        for alpha0 in [TAU - 10.0 * lo, TAU - 0.5 * lo] {
            let got = sites(&Stroke::sinusoid(alpha0).unwrap(), lo);
            assert!(got.iter().all(|s| (s.t - 0.5 * PI).abs() > 1e-3), "α0 {alpha0}: {got:?}");
        }
        // A Fourier stroke whose smallest α, 3 lo at t = 0, stays inside: one site there, its
        // curvature that of α = c0 - A cos t (α̈ = A at t = 0); none at the top, far from 2π.
        let amp = 1.0;
        let f = Stroke::fourier(3.0 * lo + amp, vec![-amp], vec![0.0]).unwrap();
        let got = sites(&f, lo);
        assert_eq!(got.len(), 1, "{got:?}");
        let want = 0.5 * (2.0 * 3.0 * lo / amp).sqrt();
        assert!(got[0].t.min(TAU - got[0].t) < 1e-9 && (got[0].rate - want).abs() < 1e-9, "{got:?} vs {want}");
        // Four crossings (two dips below lo) and a top within 8 lo of 2π - lo: the crossings
        // are the sites, the top is left out (five would be no map at all).
        let (low, top) = (0.5 * lo, TAU - 3.0 * lo);
        let two_dips = Stroke::fourier(0.5 * (low + top), vec![0.0, -0.5 * (top - low)], vec![0.0, 0.0]).unwrap();
        let got = sites(&two_dips, lo);
        assert_eq!(got.len(), MAX_CENTRES, "{got:?}");
        assert!(got.iter().all(|s| (two_dips.eval(s.t).0 - lo).abs() < 1e-9), "{got:?}");
        assert!(!TimeMap::clustered(&got).is_identity());
        // A gentle extreme (its φ' would reach EXTREME_RATE_MAX) is no site.
        assert!(sites(&Stroke::fourier(3.0 * lo + 0.01, vec![-0.01], vec![0.0]).unwrap(), lo).is_empty());
    }
}
