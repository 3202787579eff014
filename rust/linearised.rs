//! The linearised cycle (the paper's Eq. 6-7): for small strokes C_θ ≈ κ (α/2 - θ) with
//! κ = 6γ, so θ̇ + κθ = κα/2, solved harmonic by harmonic for any Fourier stroke. Shooting
//! starts Newton from it, collocation from it corrected for κ = γ k(α(t)) changing over the
//! stroke (`varying_rate_correction`), and Python's `twolink.linearized.theta` is `theta_of`
//! for the paper's sinusoid.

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

/// How much the change of the rate over the stroke moves the linearised cycle, at the nodes of
/// a collocation grid: `varying_rate_cycle` at `rates` (φ' γ k(α) at the nodes) less the same at
/// `constant` (φ' 6γ, Eq. 7's rate), so that the scheme's own O(h²) error cancels and a small
/// stroke, where k(α) ≈ k(0) = 6, keeps Eq. 7's accuracy. None where either is None.
pub fn varying_rate_correction(rates: &[f64], constant: &[f64], half_alpha: &[f64]) -> Option<Vec<f64>> {
    let (v, c) = (varying_rate_cycle(rates, half_alpha)?, varying_rate_cycle(constant, half_alpha)?);
    Some(v.iter().zip(&c).map(|(v, c)| v - c).collect())
}

/// The periodic solution of Eq. 6 with the rate taken at the stroke's α instead of α = 0,
/// dθ/dτ = κ(τ) (α/2 - θ), on the nodes τ_j = 2π j/N of a collocation grid: `rates` κ_j (in τ:
/// φ' γ k(α) at the nodes), `half_alpha` α_j/2, both held at their midpoint values between
/// nodes, where the equation is solved exactly (θ_{j+1} = α̃/2 + (θ_j - α̃/2) e^{-κ̃ h}). Closer
/// to the cycle than Eq. 7 where k(α) changes over the stroke (large strokes, resistance
/// tables); None if the period's total relaxation ∫κ dτ is below 1e-6 (θ(0) is then not
/// determined to this order).
pub fn varying_rate_cycle(rates: &[f64], half_alpha: &[f64]) -> Option<Vec<f64>> {
    let n = rates.len();
    let h = std::f64::consts::TAU / n as f64;
    // Each step as (e^{-κ̃h} - 1, α̃/2); the period's map is θ ↦ A θ + B, A = e^{-∫κ dτ}.
    // (A rate equal to the last step's reuses its exponential: one for a constant rate on
    // equal steps.)
    let (mut relaxation, mut last) = (0.0, (f64::NAN, 0.0));
    let steps: Vec<(f64, f64)> = (0..n)
        .map(|j| {
            let k = (j + 1) % n;
            let kh = 0.5 * (rates[j] + rates[k]) * h;
            relaxation += kh;
            if kh != last.0 {
                last = (kh, (-kh).exp_m1());
            }
            (last.1, 0.5 * (half_alpha[j] + half_alpha[k]))
        })
        .collect();
    let b = steps.iter().fold(0.0, |b, &(q, ha)| b + q * (b - ha));
    // 1 - A = -expm1(-∫κ dτ), accurate when the relaxation is slow.
    let one_less_a = -(-relaxation).exp_m1();
    if !(one_less_a > 1e-6) {
        return None;
    }
    let mut theta = b / one_less_a;
    Some(
        steps
            .iter()
            .map(|&(q, ha)| {
                let now = theta;
                theta += q * (theta - ha);
                now
            })
            .collect(),
    )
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

    /// θ(0) of dθ/dt = κ(t) (α/2 - θ)'s periodic solution by RK4 from θ = 0 over enough
    /// periods to forget the start (an independent integration).
    fn relaxed_by_rk4(kappa: impl Fn(f64) -> f64, half_alpha: impl Fn(f64) -> f64, periods: usize) -> f64 {
        let f = |t: f64, th: f64| kappa(t) * (half_alpha(t) - th);
        let (steps, mut th) = (4000, 0.0);
        let h = std::f64::consts::TAU / steps as f64;
        for i in 0..steps * periods {
            let t = h * i as f64;
            let k1 = f(t, th);
            let k2 = f(t + h / 2.0, th + h / 2.0 * k1);
            let k3 = f(t + h / 2.0, th + h / 2.0 * k2);
            let k4 = f(t + h, th + h * k3);
            th += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        th
    }

    #[test]
    fn varying_rate_cycle_is_the_relaxations_periodic_solution() {
        let a0 = 2.0;
        // The paper's sinusoid, α = α0 (1 + sin t)/2.
        let half_alpha = |t: f64| 0.25 * a0 * (1.0 + t.sin());
        let at = |n: usize, kappa: &dyn Fn(f64) -> f64| {
            let ts: Vec<f64> = (0..n).map(|j| std::f64::consts::TAU * j as f64 / n as f64).collect();
            let r: Vec<f64> = ts.iter().map(|&t| kappa(t)).collect();
            let h: Vec<f64> = ts.iter().map(|&t| half_alpha(t)).collect();
            varying_rate_cycle(&r, &h).unwrap()
        };
        // A constant rate: Eq. 7 itself, to second order in the node spacing.
        let k = 1.7;
        let errors: Vec<f64> = [64, 128, 256]
            .iter()
            .map(|&n| {
                let th = at(n, &|_| k);
                (0..n)
                    .map(|j| {
                        let t = std::f64::consts::TAU * j as f64 / n as f64;
                        (th[j] - theta_of(k, 0.5 * a0, &[0.0], &[0.5 * a0], t)).abs()
                    })
                    .fold(0.0, f64::max)
            })
            .collect();
        assert!(errors[2] < 1e-4, "{errors:?}");
        let order = (errors[0] / errors[2]).log2() / 2.0;
        assert!((1.8..2.3).contains(&order), "observed order {order} ({errors:?})");
        // A rate that changes over the stroke: against RK4 over 40 periods.
        let kappa = |t: f64| 0.4 + 0.35 * (1.0 + t.cos()).powi(2);
        let want = relaxed_by_rk4(kappa, half_alpha, 40);
        let got = at(512, &kappa)[0];
        assert!((got - want).abs() < 1e-4 * want.abs(), "{got} against {want}");
        // No relaxation over the period: no cycle to this order.
        assert!(varying_rate_cycle(&[1e-9; 16], &[0.3; 16]).is_none());
    }
}
