//! The linearised cycle (the paper's Eq. 6-7): for small strokes C_θ ≈ κ (α/2 - θ) with
//! κ = 6γ, so θ̇ + κθ = κα/2, solved harmonic by harmonic for any Fourier stroke. Both
//! solvers start Newton from it, and Python's `twolink.linearized.theta` is `theta_of` for the
//! paper's sinusoid.

use crate::model::Swimmer;
use crate::stroke::Stroke;
use crate::trig::sin_cos;

/// The small-stroke rotation rate per unit γ, C_θ ≈ 6γ (α/2 - θ) (Eq. 6; k(0) = 6 for every
/// drag ratio).
pub const KAPPA_PER_GAMMA: f64 = 6.0;

/// θ(t) of the linearised cycle (the paper's Eq. 7 for its sinusoid).
pub fn theta(swimmer: &Swimmer, stroke: &Stroke, t: f64) -> f64 {
    let kappa = KAPPA_PER_GAMMA * swimmer.gamma;
    match stroke {
        Stroke::Sinusoid { alpha0 } => theta_of(kappa, 0.5 * alpha0, &[0.0], &[0.5 * alpha0], t),
        Stroke::Fourier { c0, a, b, .. } => theta_of(kappa, *c0, a, b, t),
    }
}

/// θ(t) of the linearised cycle with relaxation rate κ (= 6γ) for the stroke
/// α = c0 + Σ (a_m cos mt + b_m sin mt); for the paper's sinusoid (c0 = b_1 = α0/2) it is
/// Eq. 7, α0/4 + α0 κ/(4 (1 + κ²)) (κ sin t - cos t). Any κ ≥ 0 and coefficients (the theory
/// is linear in them); `twolink.linearized.theta` is this.
pub fn theta_of(kappa: f64, c0: f64, a: &[f64], b: &[f64], t: f64) -> f64 {
    let mut theta = 0.5 * c0;
    series_harmonics(kappa, a, b, |re, im, m| {
        let (s, c) = sin_cos(m * t);
        theta += re * c - im * s;
    });
    theta
}

/// θ(t) - θ(0) of the linearised cycle, summed harmonic by harmonic (no cancellation
/// against the mean: accurate however small the swing).
pub fn swing_since_start(swimmer: &Swimmer, stroke: &Stroke, t: f64) -> f64 {
    let mut d = 0.0;
    harmonics(swimmer, stroke, |re, im, m| {
        let (s, c) = sin_cos(0.5 * m * t);
        // cos mt - 1 = -2 sin²(mt/2), sin mt = 2 sin(mt/2) cos(mt/2).
        d -= 2.0 * s * (re * s + im * c);
    });
    d
}

/// The stroke (α, α̇) and the linearised cycle's Θ(t) = θ(t) - θ(0) and Θ'(t) at any t
/// (`Swing::at`), with what does not depend on t found once (`Swing::new`): for the paper's
/// sinusoid, its response θ_1 = re + i im (`harmonics` with a = [0], b = [α0/2]).
#[derive(Debug, Clone, Copy)]
pub struct Swing<'a> {
    swimmer: &'a Swimmer,
    stroke: &'a Stroke,
    /// α0 and θ_1 for the sinusoid.
    sine: Option<(f64, (f64, f64))>,
}

impl<'a> Swing<'a> {
    pub fn new(swimmer: &'a Swimmer, stroke: &'a Stroke) -> Self {
        let sine = match stroke {
            Stroke::Sinusoid { alpha0 } => {
                let kappa = KAPPA_PER_GAMMA * swimmer.gamma;
                let half = 0.5 * alpha0;
                let g = kappa / (2.0 * (kappa * kappa + 1.0));
                Some((*alpha0, (-g * half, -g * half * kappa)))
            }
            Stroke::Fourier { .. } => None,
        };
        Swing { swimmer, stroke, sine }
    }

    /// (α, α̇, Θ, Θ') at t in one pass: one sin_cos of mt/2 per harmonic m (sin mt =
    /// 2 sin(mt/2) cos(mt/2), cos mt - 1 = -2 sin²(mt/2)), which for the paper's sinusoid also
    /// gives its α(t). Θ' is the derivative of the series itself, equal to κ (α/2 - θ) without
    /// that difference's cancellation.
    #[inline]
    pub fn at(&self, t: f64) -> (f64, f64, f64, f64) {
        if let Some((alpha0, (re, im))) = self.sine {
            let half = 0.5 * alpha0;
            let (s, c) = sin_cos(0.5 * t);
            let (sin, cos) = (2.0 * s * c, (c - s) * (c + s));
            return (half * (1.0 + sin), half * cos, -2.0 * s * (re * s + im * c), -(re * sin + im * cos));
        }
        let (alpha, alpha_dot) = self.stroke.eval(t);
        let (mut big, mut rate) = (0.0, 0.0);
        harmonics(self.swimmer, self.stroke, |re, im, m| {
            let (s, c) = sin_cos(0.5 * m * t);
            let (sin, cos) = (2.0 * s * c, (c - s) * (c + s));
            big -= 2.0 * s * (re * s + im * c);
            rate -= m * (re * sin + im * cos);
        });
        (alpha, alpha_dot, big, rate)
    }
}

/// Calls `f(re, im, m)` with the response θ_m = re + i im to each harmonic m of the stroke.
#[inline]
fn harmonics(swimmer: &Swimmer, stroke: &Stroke, f: impl FnMut(f64, f64, f64)) {
    let kappa = KAPPA_PER_GAMMA * swimmer.gamma;
    // The sinusoid as its one-term Fourier series, so both strokes take the same arithmetic.
    match stroke {
        Stroke::Sinusoid { alpha0 } => series_harmonics(kappa, &[0.0], &[0.5 * alpha0], f),
        Stroke::Fourier { a, b, .. } => series_harmonics(kappa, a, b, f),
    }
}

/// `harmonics` for the series a, b with relaxation rate κ.
#[inline]
fn series_harmonics(kappa: f64, a: &[f64], b: &[f64], mut f: impl FnMut(f64, f64, f64)) {
    for (m, (am, bm)) in a.iter().zip(b).enumerate() {
        let m = (m + 1) as f64;
        // θ_m = (a_m - i b_m)/2 · κ/(κ + i m), the response to the harmonic (a_m - i b_m) e^{imt}.
        let g = kappa / (2.0 * (kappa * kappa + m * m));
        f(g * (am * kappa - bm * m), -g * (am * m + bm * kappa), m);
    }
}

/// The swing of θ over a period expected from the linearised cycle, about (range of α)/2 ·
/// min(1, κ): the scale against which θ's shape must be accurate for the net displacement
/// (a remainder of that swing) to be.
pub fn swing(swimmer: &Swimmer, stroke: &Stroke) -> f64 {
    let (lo, hi) = stroke.range();
    (0.5 * (hi - lo) * (KAPPA_PER_GAMMA * swimmer.gamma).min(1.0)).max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linearised_cycle_is_the_papers_eq_7() {
        let sw = Swimmer::new(0.4, 0.5).unwrap();
        let (a0, k) = (1.3, 6.0 * 0.4);
        let sin = Stroke::sinusoid(a0).unwrap();
        let four = Stroke::fourier(0.5 * a0, vec![0.0], vec![0.5 * a0]).unwrap();
        for i in 0..20 {
            let t = 0.31 * i as f64;
            assert!((swing_since_start(&sw, &sin, t) - (theta(&sw, &sin, t) - theta(&sw, &sin, 0.0))).abs() < 1e-14);
            let eq7 = a0 / 4.0 + a0 * k / (4.0 * (1.0 + k * k)) * (k * t.sin() - t.cos());
            assert!((theta(&sw, &sin, t) - eq7).abs() < 1e-14);
            assert!((theta(&sw, &four, t) - eq7).abs() < 1e-14);
            // One pass gives the stroke, Θ and Θ' = κ (α/2 - θ) for either form of the stroke.
            for st in [&sin, &four] {
                let (al, ad, big, rate) = Swing::new(&sw, st).at(t);
                let (al_e, ad_e) = st.eval(t);
                assert!((al - al_e).abs() < 1e-14 && (ad - ad_e).abs() < 1e-14);
                assert!((big - swing_since_start(&sw, st, t)).abs() < 1e-14);
                assert!((rate - k * (0.5 * al_e - theta(&sw, st, t))).abs() < 1e-13);
            }
        }
    }
}
