//! Strokes: periodic hinge angles α(t) with period 2π, evaluated with α̇.

use std::f64::consts::TAU;

use nalgebra::Complex;

use crate::error::Error;
use crate::trig::sin_cos;

/// The share of the largest harmonic's amplitude below which a harmonic does not count for
/// the stroke's period (`Stroke::harmonics`): counting fewer harmonics can only find a longer
/// common divisor, so a finer grid floor.
const DOMINANT: f64 = 1e-3;

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Most harmonics a Fourier stroke may have.
pub const MAX_HARMONICS: usize = 64;
/// The smallest stroke amplitude: the net displacement goes as α0³ and the efficiency as α0⁴,
/// so below it they are lost to underflow and round-off (benches/accuracy.py).
pub const ALPHA0_MIN: f64 = 1e-4;

/// Checks a stroke amplitude α0 in [ALPHA0_MIN, 2π).
pub fn check_alpha0(alpha0: f64) -> Result<f64, Error> {
    if (ALPHA0_MIN..TAU).contains(&alpha0) {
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
    /// α(t) = c0 + Σ_{k=1..K} (a_k cos kt + b_k sin kt); `extremes` are its least and largest
    /// α and their times, found exactly once when the stroke is made (`Stroke::fourier`,
    /// `trig_extremes`).
    Fourier { c0: f64, a: Vec<f64>, b: Vec<f64>, extremes: Extremes },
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
            return Err(Error::invalid(
                "stroke",
                "Fourier coefficients a and b of equal length",
                format!("{} and {}", a.len(), b.len()),
            ));
        }
        if a.len() > MAX_HARMONICS {
            return Err(Error::invalid("stroke", format!("at most {MAX_HARMONICS} harmonics"), a.len()));
        }
        if !(c0.is_finite() && a.iter().chain(&b).all(|v| v.is_finite())) {
            return Err(Error::invalid("stroke", "finite Fourier coefficients", "a non-finite value"));
        }
        let ex = trig_extremes(c0, &a, &b)?;
        Self::fourier_in_range(c0, a, b, ex)
    }

    /// The Fourier stroke with its extremes known, refused unless α stays within [0, 2π) and
    /// swings by at least ALPHA0_MIN.
    fn fourier_in_range(c0: f64, a: Vec<f64>, b: Vec<f64>, extremes: Extremes) -> Result<Self, Error> {
        let (lo, hi) = (extremes.min, extremes.max);
        if lo < -1e-12 || hi >= TAU {
            return Err(Error::invalid(
                "stroke",
                "a hinge angle α(t) within [0, 2π) at all times",
                format!("α ranging over [{lo:.6e}, {hi:.6e}]"),
            ));
        }
        if !(hi - lo >= ALPHA0_MIN) {
            return Err(Error::invalid(
                "stroke",
                format!("a swing of α (max - min) of at least {ALPHA0_MIN:e}, as for the sinusoid's α0"),
                hi - lo,
            ));
        }
        Ok(Stroke::Fourier { c0, a, b, extremes })
    }

    /// The stroke with every hinge angle times `factor` > 0 (its extremes scale with it, so
    /// they are not searched for again); refused as `sinusoid` and `fourier` refuse.
    pub fn scaled(&self, factor: f64) -> Result<Self, Error> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(Error::invalid("factor", "a finite number > 0", factor));
        }
        match self {
            Stroke::Sinusoid { alpha0 } => Stroke::sinusoid(alpha0 * factor),
            Stroke::Fourier { c0, a, b, extremes: e } => Self::fourier_in_range(
                c0 * factor,
                a.iter().map(|v| v * factor).collect(),
                b.iter().map(|v| v * factor).collect(),
                Extremes { min: e.min * factor, max: e.max * factor, ..*e },
            ),
        }
    }

    /// α(t) and α̇(t).
    #[inline]
    pub fn eval(&self, t: f64) -> (f64, f64) {
        match self {
            Stroke::Sinusoid { alpha0 } => {
                let (s, c) = sin_cos(t);
                (0.5 * alpha0 * (1.0 + s), 0.5 * alpha0 * c)
            }
            Stroke::Fourier { c0, a, b, .. } => series(*c0, a, b, t),
        }
    }

    /// The times in [0, 2π) where α(t) crosses any of `levels`, in increasing order, exactly
    /// (to round-off): for the paper's sinusoid in closed form; for a Fourier stroke on the
    /// pieces between its critical times (`critical_times`), where α is monotone, so that a sign
    /// change of α - level on a piece is its one crossing there (Newton's method kept inside
    /// the piece), and no sign change none. Levels outside the stroke's range cost nothing.
    pub fn crossings(&self, levels: &[f64]) -> Vec<f64> {
        let (lo, hi) = self.range();
        let levels: Vec<f64> = levels.iter().copied().filter(|l| *l > lo && *l < hi).collect();
        let mut out = Vec::new();
        if levels.is_empty() {
            return out;
        }
        match self {
            Stroke::Sinusoid { alpha0 } => {
                for level in levels {
                    let s = 2.0 * level / alpha0 - 1.0;
                    let a = s.asin();
                    out.extend([a.rem_euclid(TAU), (std::f64::consts::PI - a).rem_euclid(TAU)]);
                }
            }
            Stroke::Fourier { a, b, .. } => {
                // The stroke was validated with these very times: they are found again.
                let mut knots = critical_times(a, b).unwrap_or_default();
                knots.extend((0..16).map(|j| TAU * j as f64 / 16.0));
                knots.iter_mut().for_each(|t| *t = t.rem_euclid(TAU));
                knots.sort_by(f64::total_cmp);
                knots.dedup();
                knots.push(knots[0] + TAU);
                for w in knots.windows(2) {
                    for &level in &levels {
                        if let Some(t) = self.crossing_between(w[0], w[1], level) {
                            out.push(t.rem_euclid(TAU));
                        }
                    }
                }
            }
        }
        out.sort_by(f64::total_cmp);
        out
    }

    /// The time in [a, b] where α (monotone there) crosses `level`, if α - level changes sign.
    fn crossing_between(&self, a: f64, b: f64, level: f64) -> Option<f64> {
        let (fa, fb) = (self.eval(a).0 - level, self.eval(b).0 - level);
        if (fa < 0.0) == (fb < 0.0) {
            return None;
        }
        let from_level = |t: f64| {
            let (v, dv) = self.eval(t);
            (v - level, dv)
        };
        Some(root_in_bracket(from_level, a, b, fb > fa))
    }

    /// The fraction of the period that α(t) spends below `lo` or above `hi`, exactly (from
    /// the crossings of both levels, each piece between them judged at its middle).
    pub fn fraction_outside(&self, lo: f64, hi: f64) -> f64 {
        let out = |t: f64| {
            let v = self.eval(t).0;
            v < lo || v > hi
        };
        let ts = self.crossings(&[lo, hi]);
        if ts.is_empty() {
            return if out(0.0) { 1.0 } else { 0.0 };
        }
        let mut total = 0.0;
        for (i, &t) in ts.iter().enumerate() {
            let next = if i + 1 < ts.len() { ts[i + 1] } else { ts[0] + TAU };
            if out(0.5 * (t + next)) {
                total += next - t;
            }
        }
        total / TAU
    }

    /// α̈(t).
    pub fn acceleration(&self, t: f64) -> f64 {
        match self {
            Stroke::Sinusoid { alpha0 } => -0.5 * alpha0 * sin_cos(t).0,
            Stroke::Fourier { a, b, .. } => {
                let (da, db) = rate_coefficients(a, b);
                series(0.0, &da, &db, t).1
            }
        }
    }

    /// The times of the smallest and of the largest α over a period.
    pub fn extreme_times(&self) -> (f64, f64) {
        match self {
            Stroke::Sinusoid { .. } => (1.5 * std::f64::consts::PI, 0.5 * std::f64::consts::PI),
            Stroke::Fourier { extremes, .. } => (extremes.t_min, extremes.t_max),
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
            Stroke::Fourier { extremes, .. } => (extremes.min, extremes.max),
        }
    }

    /// (K, g): the highest harmonic of the stroke, and the greatest common divisor of its
    /// harmonics of amplitude over `DOMINANT` of the largest (0, 0 for a constant stroke). With
    /// g > 1 the stroke, and so the limit cycle, has period 2π/g: its spectra live on the
    /// multiples of g alone (collocation's grid floor, `collocation::grid_floor`).
    pub fn harmonics(&self) -> (usize, usize) {
        match self {
            Stroke::Sinusoid { .. } => (1, 1),
            Stroke::Fourier { a, b, .. } => {
                let amp: Vec<f64> = a.iter().zip(b).map(|(x, y)| x.hypot(*y)).collect();
                let top = amp.iter().fold(0.0f64, |m, v| m.max(*v));
                let highest = amp.iter().rposition(|v| *v > 0.0).map_or(0, |i| i + 1);
                let g = (1..=amp.len()).filter(|k| amp[k - 1] > DOMINANT * top).fold(0, gcd);
                (highest, g)
            }
        }
    }

    /// A short description for messages.
    pub fn describe(&self) -> String {
        match self {
            Stroke::Sinusoid { alpha0 } => format!("sinusoid(alpha0={alpha0})"),
            Stroke::Fourier { a, .. } => format!("fourier({} harmonics)", a.len()),
        }
    }
}

/// The extremes of a trigonometric polynomial and where they are reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    pub min: f64,
    pub t_min: f64,
    pub max: f64,
    pub t_max: f64,
}

/// q(t) = c0 + Σ_{k=1..K} (a_k cos kt + b_k sin kt) and q'(t), with one sin_cos: angle
/// addition gives sin and cos of (k+1)t from kt.
#[inline]
fn series(c0: f64, a: &[f64], b: &[f64], t: f64) -> (f64, f64) {
    let (s1, c1) = sin_cos(t);
    series_at(c0, a, b, s1, c1)
}

/// `series` at the time whose sine and cosine are s1, c1.
#[inline]
fn series_at(c0: f64, a: &[f64], b: &[f64], s1: f64, c1: f64) -> (f64, f64) {
    let (mut s, mut c) = (s1, c1);
    let (mut q, mut dq) = (c0, 0.0);
    for (k, (ak, bk)) in a.iter().zip(b).enumerate() {
        let kf = (k + 1) as f64;
        q += ak * c + bk * s;
        dq += kf * (bk * c - ak * s);
        (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
    }
    (q, dq)
}

/// The coefficients of q'(t) = Σ_k (da_k cos kt + db_k sin kt) for q(t) = Σ_k (a_k cos kt +
/// b_k sin kt): da_k = k b_k, db_k = -k a_k.
fn rate_coefficients(a: &[f64], b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let k = |i: usize| (i + 1) as f64;
    (b.iter().enumerate().map(|(i, v)| k(i) * v).collect(), a.iter().enumerate().map(|(i, v)| -k(i) * v).collect())
}

/// The times in [0, 2π) of every critical point of q(t) = Σ_{k=1..K} (a_k cos kt + b_k sin kt)
/// (with, possibly, some other times). Every critical point is a root on the unit circle of
/// the degree-2n polynomial z^n q'(t), z = e^{it}, n the highest live harmonic (q' written with
/// cos kt = (z^k + z^-k)/2, sin kt = (z^k - z^-k)/2i): the angles of all 2n roots
/// (`polynomial_roots`), and the same angles polished by Newton's method on q' = 0.
pub fn critical_times(a: &[f64], b: &[f64]) -> Result<Vec<f64>, Error> {
    let Some(n) = a.iter().zip(b).rposition(|(x, y)| *x != 0.0 || *y != 0.0).map(|i| i + 1) else {
        return Ok(Vec::new());
    };
    let (da, db) = rate_coefficients(&a[..n], &b[..n]);
    // e_j: the coefficient of z^j in z^n q'.
    let mut e = vec![Complex::new(0.0, 0.0); 2 * n + 1];
    for k in 1..=n {
        e[n + k] = Complex::new(da[k - 1], -db[k - 1]) * 0.5;
        e[n - k] = Complex::new(da[k - 1], db[k - 1]) * 0.5;
    }
    let roots = polynomial_roots(&e).ok_or_else(|| {
        Error::invalid(
            "stroke",
            "Fourier coefficients whose extremes can be located",
            "a root search that did not converge",
        )
    })?;
    let mut times: Vec<f64> = roots.iter().map(|z| z.im.atan2(z.re).rem_euclid(TAU)).collect();
    // Each angle polished, and whether its last Newton step was at round-off (a settled root).
    let polish = |mut t: f64| {
        let mut step = f64::INFINITY;
        for _ in 0..3 {
            // The roots are close already: Newton converges at once.
            let (d1, d2) = series(0.0, &da, &db, t);
            step = if d2 != 0.0 { (d1 / d2).clamp(-0.5 / n as f64, 0.5 / n as f64) } else { f64::INFINITY };
            if step.is_finite() {
                t -= step;
            }
        }
        (t.rem_euclid(TAU), step.abs() <= 1e-12)
    };
    let polished: Vec<(f64, bool)> = times.iter().map(|&t| polish(t)).collect();
    let mut settled: Vec<f64> = polished.iter().filter(|p| p.1).map(|p| p.0).collect();
    settled.sort_by(f64::total_cmp);
    let missed = bracketed_roots(&da, &db, BRACKETS_PER_HARMONIC * n, &settled);
    let polished: Vec<f64> = polished.into_iter().map(|p| p.0).collect();
    times.extend(polished);
    times.extend(missed);
    Ok(times)
}

/// The root of g in [a, b], where g (with its derivative, `g(t) = (g, g')`) changes sign,
/// rising or falling: Newton's method kept inside the bracket, bisecting where it would leave.
fn root_in_bracket(g: impl Fn(f64) -> (f64, f64), a: f64, b: f64, rising: bool) -> f64 {
    let (mut lo, mut hi) = (a, b);
    let mut t = 0.5 * (a + b);
    for _ in 0..100 {
        let (v, dv) = g(t);
        if (v > 0.0) == rising {
            hi = t;
        } else {
            lo = t;
        }
        let newton = t - v / dv;
        let next = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if (next - t).abs() <= 1e-15 * TAU || hi - lo <= 1e-15 * TAU {
            return next;
        }
        t = next;
    }
    t
}

/// Whether any of `sorted` lies in [a, b].
fn holds_one(sorted: &[f64], a: f64, b: f64) -> bool {
    sorted.get(sorted.partition_point(|&t| t < a)).is_some_and(|&t| t <= b)
}

/// Grid points per highest harmonic at which `critical_times` looks for sign changes of q'.
const BRACKETS_PER_HARMONIC: usize = 32;

/// The roots of q'(t) = Σ_k (da_k cos kt + db_k sin kt) at each sign change on a grid of m
/// points that holds none of `known` (sorted, settled roots), by Newton's method kept inside its
/// bracket. The polynomial's roots alone can miss
/// some: where a dominant harmonic sits beside a tiny higher one, two roots lie far off the
/// unit circle and the iteration may stop before the rest settle (an independent check found
/// a stroke of 32 harmonics whose range missed its extremes by 0.033 rad). Critical points
/// closer together than the grid (a near-double root) are only missed where q hardly bulges
/// between them.
fn bracketed_roots(da: &[f64], db: &[f64], m: usize, known: &[f64]) -> Vec<f64> {
    let rate = |t: f64| series(0.0, da, db, t);
    let h = TAU / m as f64;
    // The grid's sines and cosines by rotation (off by about i ε at point i: signs only).
    let (sh, ch) = sin_cos(h);
    let (mut s1, mut c1) = (0.0, 1.0);
    let mut out = Vec::new();
    let (mut t0, mut v0) = (0.0, rate(0.0).0);
    for i in 1..=m {
        let t1 = if i == m { TAU } else { i as f64 * h };
        (s1, c1) = (s1 * ch + c1 * sh, c1 * ch - s1 * sh);
        let v1 = series_at(0.0, da, db, s1, c1).0;
        if v0 == 0.0 {
            out.push(t0);
        } else if (v0 < 0.0) != (v1 < 0.0) && v1 != 0.0 && !holds_one(known, t0, t1) {
            let t = root_in_bracket(rate, t0, t1, v1 > v0);
            out.push(t.rem_euclid(TAU));
        }
        (t0, v0) = (t1, v1);
    }
    out
}

/// Every root of the polynomial Σ_j e_j z^j (e_m ≠ 0), by the Aberth-Ehrlich iteration
/// (cubically convergent for simple roots, linearly for multiple ones), started on the unit
/// circle, where the roots of a real trigonometric polynomial's z^n q' lie or come in pairs
/// z, 1/z̄ about. None if it does not settle.
fn polynomial_roots(e: &[Complex<f64>]) -> Option<Vec<Complex<f64>>> {
    let m = e.len() - 1;
    let mut z: Vec<Complex<f64>> = (0..m).map(|j| Complex::from_polar(1.3, TAU * j as f64 / m as f64 + 0.4)).collect();
    let mut settled = false;
    for _ in 0..500 {
        let mut largest = 0.0f64;
        for j in 0..m {
            // p(z_j) and p'(z_j) by Horner's rule.
            let (mut v, mut d) = (e[m], Complex::new(0.0, 0.0));
            for c in e[..m].iter().rev() {
                d = d * z[j] + v;
                v = v * z[j] + c;
            }
            if v == Complex::new(0.0, 0.0) {
                continue;
            }
            let ratio = v / d;
            let repulsion: Complex<f64> = (0..m).filter(|&k| k != j).map(|k| (z[j] - z[k]).inv()).sum();
            let step = ratio / (Complex::new(1.0, 0.0) - ratio * repulsion);
            z[j] -= step;
            largest = largest.max(step.norm() / z[j].norm().max(1.0));
        }
        if !largest.is_finite() {
            return None;
        }
        // Steps below 1e-8 are cubically convergent ones: one more sweep reaches round-off.
        if settled {
            return Some(z);
        }
        settled = largest <= 1e-8;
    }
    // Multiple roots are approached linearly and stall at the accuracy round-off allows
    // (ε^(1/p) for a root of multiplicity p): good enough, since q is flat there to order p + 1.
    Some(z)
}

/// The smallest and largest values of q(t) = c0 + Σ_{k=1..K} (a_k cos kt + b_k sin kt) and
/// their times: exact up to round-off, not a sampling. The extremes are taken over a set of
/// times that holds every critical point (`critical_times`) and a coarse sampling (16 K).
pub fn trig_extremes(c0: f64, a: &[f64], b: &[f64]) -> Result<Extremes, Error> {
    if a.len() != b.len() {
        return Err(Error::invalid("b", "as many coefficients as a", format!("{} and {}", a.len(), b.len())));
    }
    let crit = critical_times(a, b)?;
    if crit.is_empty() {
        return Ok(Extremes { min: c0, t_min: 0.0, max: c0, t_max: 0.0 });
    }
    let samples = 16 * a.len();
    let mut ex = Extremes { min: f64::INFINITY, t_min: 0.0, max: f64::NEG_INFINITY, t_max: 0.0 };
    for t in crit.into_iter().chain((0..samples).map(|i| i as f64 * (TAU / samples as f64))) {
        let v = series(c0, a, b, t).0;
        if v < ex.min {
            (ex.min, ex.t_min) = (v, t);
        }
        if v > ex.max {
            (ex.max, ex.t_max) = (v, t);
        }
    }
    Ok(ex)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_of_a_level_in_closed_form_and_by_search() {
        // The sinusoid α0/2 (1 + sin t) as itself (closed form) and as a Fourier stroke (search).
        for alpha0 in [0.3, 2.0, 6.2] {
            let (s, f) = (
                Stroke::sinusoid(alpha0).unwrap(),
                Stroke::fourier(0.5 * alpha0, vec![0.0], vec![0.5 * alpha0]).unwrap(),
            );
            let levels = [0.12, 0.61, TAU - 0.12];
            let (a, b) = (s.crossings(&levels), f.crossings(&levels));
            assert_eq!(a.len(), b.len(), "α0 = {alpha0}: {a:?} vs {b:?}");
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-12, "α0 = {alpha0}: {x} vs {y}");
                assert!(levels.iter().any(|l| (s.eval(*x).0 - l).abs() < 1e-12));
            }
        }
        // α0 = 2 crosses 0.12 and 0.61 twice each, and never 2π - 0.12.
        assert_eq!(Stroke::sinusoid(2.0).unwrap().crossings(&[0.12, 0.61, TAU - 0.12]).len(), 4);
        // A narrow excursion between coarse samples is found: α = 1 - 0.999 cos(t) dips to
        // 0.001 at t = 0 only, through 0.01 at t = ±0.134.
        let dip = Stroke::fourier(1.0, vec![-0.999], vec![0.0]).unwrap();
        let c = dip.crossings(&[0.01]);
        assert_eq!(c.len(), 2, "{c:?}");
        let half = (1.0f64 - 0.01) / 0.999;
        assert!((c[0] - half.acos()).abs() < 1e-12 && (c[1] - (TAU - half.acos())).abs() < 1e-12, "{c:?}");
        // The fraction outside [lo, hi]: the sinusoid spends 2 acos(1 - 2 lo/α0)/(2π) below lo.
        for (alpha0, lo) in [(2.0, 0.12), (3.0, 0.61), (0.5, 0.61)] {
            let f = Stroke::sinusoid(alpha0).unwrap().fraction_outside(lo, TAU - lo);
            let want = if alpha0 <= lo { 1.0 } else { (1.0f64 - 2.0 * lo / alpha0).acos() / std::f64::consts::PI };
            assert!((f - want).abs() < 1e-12, "α0 {alpha0}: {f} vs {want}");
        }
        assert!((dip.fraction_outside(0.01, 5.0) - 2.0 * half.acos() / TAU).abs() < 1e-12);
        assert_eq!(Stroke::sinusoid(2.0).unwrap().fraction_outside(0.0, 3.0), 0.0);
    }

    #[test]
    fn extremes_beside_a_tiny_higher_harmonic_are_found() {
        // An independent check's stroke (a8, a15, a33, b32): its range was (0.93541, 5.26465)
        // where α reaches 0.90207 and 5.29796, so a stroke said to stay below 2π left it.
        let (mut a, mut b) = (vec![0.0; 36], vec![0.0; 36]);
        (a[7], a[14], a[32], b[31]) = (0.0027, -0.0001, 0.001, -2.1944);
        let s = Stroke::fourier(3.1, a.clone(), b.clone()).unwrap();
        let (lo, hi) = s.range();
        let m = 2_000_000;
        let (mut smin, mut smax) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..m {
            let v = s.eval(TAU * i as f64 / m as f64).0;
            (smin, smax) = (smin.min(v), smax.max(v));
        }
        // The sampled extremes within what a sampling at 2e6 points can be off by: |α''| h²/8
        // = 32² · 2.2 · (2π/2e6)²/8 = 2.8e-9.
        assert!(lo <= smin && smin - lo < 3e-9, "{lo} vs sampled {smin}");
        assert!(hi >= smax && hi - smax < 3e-9, "{hi} vs sampled {smax}");
        let ex = trig_extremes(3.1, &a, &b).unwrap();
        assert!((s.eval(ex.t_min).0 - lo).abs() < 1e-13 && (s.eval(ex.t_max).0 - hi).abs() < 1e-13);
    }

    #[test]
    fn acceleration_is_the_rate_of_the_rate_and_extremes_are_where_alpha_is_least_and_largest() {
        let strokes = [
            Stroke::sinusoid(2.5).unwrap(),
            Stroke::fourier(3.0, vec![0.4, -0.3, 0.1], vec![0.8, 0.2, -0.15]).unwrap(),
        ];
        for s in &strokes {
            for j in 0..40 {
                let (t, h) = (0.157 * j as f64, 1e-5);
                let fd = (s.eval(t + h).1 - s.eval(t - h).1) / (2.0 * h);
                assert!((fd - s.acceleration(t)).abs() < 1e-8, "{s:?} at {t}: {fd} vs {}", s.acceleration(t));
            }
            let (t_min, t_max) = s.extreme_times();
            let (lo, hi) = s.range();
            assert!((s.eval(t_min).0 - lo).abs() < 1e-12 && (s.eval(t_max).0 - hi).abs() < 1e-12, "{s:?}");
            assert!(s.acceleration(t_min) > 0.0 && s.acceleration(t_max) < 0.0);
        }
    }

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

    #[test]
    fn extremes_are_exact_and_bound_every_sample() {
        // cos t + cos 2t/4... with a known minimum: q = cos 2t - 2 cos t has q' = 2 sin t (1 - 2 cos t),
        // extremes at t = 0 (-1), π (3) and cos t = 1/2 (q = -1/2 - 1 = -3/2).
        let ex = trig_extremes(0.0, &[-2.0, 1.0], &[0.0, 0.0]).unwrap();
        assert!(
            (ex.min + 1.5).abs() < 1e-15
                && (ex.t_min - TAU / 6.0).abs().min((ex.t_min - 5.0 * TAU / 6.0).abs()) < 1e-12
        );
        assert!((ex.max - 3.0).abs() < 1e-15 && (ex.t_max - std::f64::consts::PI).abs() < 1e-12);
        let (a, b) = ([0.3, -0.2, 0.05, 0.0, 0.013], [0.5, 0.21, -0.07, 0.02, 0.0]);
        let ex = trig_extremes(1.0, &a, &b).unwrap();
        for i in 0..20_000 {
            let v = series(1.0, &a, &b, TAU * i as f64 / 20_000.0).0;
            assert!(v >= ex.min - 1e-15 && v <= ex.max + 1e-15);
        }
        assert_eq!(Stroke::fourier(1.0, a.to_vec(), b.to_vec()).unwrap().eval(ex.t_min).0, ex.min);
        assert_eq!(
            trig_extremes(2.5, &[0.0; 3], &[0.0; 3]).unwrap(),
            Extremes { min: 2.5, t_min: 0.0, max: 2.5, t_max: 0.0 }
        );
        // A single harmonic m (z^2m + 1, roots evenly spread: a shape root finders stall on)
        // at every m a stroke may have.
        for m in 1..=MAX_HARMONICS {
            let mut a = vec![0.0; m];
            a[m - 1] = 1.0;
            let ex = trig_extremes(0.0, &a, &vec![0.0; m]).unwrap();
            assert!((ex.min + 1.0).abs() < 1e-14 && (ex.max - 1.0).abs() < 1e-14, "harmonic {m}: {ex:?}");
        }
    }
}
