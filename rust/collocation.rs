//! The limit cycle as a periodic boundary-value problem: Fourier (trigonometric) collocation
//! of θ̇ = C_θ(α(t), θ) at N equally spaced times, solved by Newton's method, for the stiff
//! regime (large γ). There the explicit Dormand-Prince steps are held far below what accuracy
//! needs (order reduction along the slow manifold θ ≈ α/2, about 4,500 evaluations a period
//! at γ = 10), while θ(t) is smooth and periodic, so its Fourier series converges
//! geometrically: N = 32 to 128 points give θ to 1e-10.
//!
//! - Collocation: D θ = C_θ(α(t_j), θ_j), with D the periodic spectral differentiation
//!   matrix D_ij = ½ (-1)^(i-j) cot((t_i - t_j)/2) (L. N. Trefethen, Spectral Methods in
//!   MATLAB, SIAM 2000, ch. 3). Newton's matrix is D - diag(∂C_θ/∂θ).
//! - Resolution: N grows, to where the geometric decay of the spectra predicts, until the top
//!   eighth of θ's spectrum (and of the dissipated power's) falls below the tolerance; that
//!   tail is the error estimate reported.
//! - Quadratures (Δx', Δy', hinge displacement, work, ln μ = ∫ ∂C_θ/∂θ dt) by the
//!   trapezoidal rule, spectrally accurate for periodic integrands.

use std::f64::consts::TAU;

use nalgebra::{DMatrix, DVector, Vector2};

use crate::limit_cycle::{linearised, CycleOptions, Integrator, LimitCycle, Samples, Status};
use crate::model::{Rates, Swimmer};
use crate::stepper::Stats;
use crate::stroke::Stroke;

/// First and largest number of collocation points.
pub const N_START: usize = 32;
pub const N_MAX: usize = 512;
/// Newton iterations allowed per resolution.
pub const MAX_NEWTON: usize = 30;

/// The periodic spectral differentiation matrix on t_j = 2π j / N (N even).
pub fn differentiation_matrix(n: usize) -> DMatrix<f64> {
    let h = TAU / n as f64;
    // D is circulant: one column of cotangents, indexed by (i - j) mod N.
    let col: Vec<f64> = (0..n)
        .map(|k| if k == 0 { 0.0 } else { 0.5 * if k % 2 == 0 { 1.0 } else { -1.0 } / (0.5 * k as f64 * h).tan() })
        .collect();
    let mut d = DMatrix::zeros(n, n);
    for j in 0..n {
        for i in 0..n {
            d[(i, j)] = col[if i >= j { i - j } else { i + n - j }];
        }
    }
    d
}

/// Real DFT coefficients |c_k|, k = 0..=N/2, of samples at t_j = 2π j/N (c_k = Σ y_j e^{-ikt_j}/N).
fn spectrum(y: &[f64]) -> Vec<(f64, f64)> {
    let n = y.len();
    let (cos, sin): (Vec<f64>, Vec<f64>) = (0..n).map(|m| (TAU * m as f64 / n as f64).sin_cos()).map(|(s, c)| (c, s)).unzip();
    (0..=n / 2)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            // m = j k mod N, stepped rather than divided.
            let mut m = 0;
            for v in y {
                re += v * cos[m];
                im -= v * sin[m];
                m += k;
                if m >= n {
                    m -= n;
                }
            }
            (re / n as f64, im / n as f64)
        })
        .collect()
}

/// Amplitudes 2|c_k|, k = 0..=N/2, of the samples' spectrum.
fn amplitudes(y: &[f64]) -> Vec<f64> {
    spectrum(y).iter().map(|(re, im)| 2.0 * (re * re + im * im).sqrt()).collect()
}

/// The largest amplitude in the top eighth of the resolved spectrum, max_{k > 7N/16} 2|c_k|:
/// for a geometrically converging series, about the truncation error of the N-point
/// interpolant (the modes beyond N/2 that it misses are smaller still).
fn tail(amp: &[f64], n: usize) -> f64 {
    amp.iter().skip(7 * n / 16 + 1).cloned().fold(0.0, f64::max)
}

/// The number of points at which a geometrically decaying spectrum (fitted between k = N/8
/// and 3N/8, on its envelope) falls below `tol` at the Nyquist mode, with a 15 % margin.
fn points_needed(amp: &[f64], n: usize, tol: f64) -> usize {
    // Envelope: the largest magnitude from k on.
    let env = |k: usize| amp[k..].iter().cloned().fold(0.0f64, f64::max).max(1e-300);
    let (k1, k2) = (n / 8, 3 * n / 8);
    let rate = (env(k1).ln() - env(k2).ln()) / (k2 - k1) as f64;
    if !(rate > 1e-3) {
        return 2 * n;
    }
    let k_star = k2 as f64 + (env(k2).ln() - tol.ln()).max(0.0) / rate;
    ((2.0 * k_star * 1.15).ceil() as usize).min(4 * N_MAX)
}

/// Trigonometric interpolant of the samples y (at t_j = 2π j/N) and of their running
/// integral ∫0^t, evaluated at t.
struct Interpolant {
    coeffs: Vec<(f64, f64)>,
    n: usize,
}

impl Interpolant {
    fn new(y: &[f64]) -> Self {
        Interpolant { coeffs: spectrum(y), n: y.len() }
    }

    /// (y(t), ∫0^t y ds).
    fn eval(&self, t: f64) -> (f64, f64) {
        let half = self.n / 2;
        let mut v = self.coeffs[0].0;
        let mut integral = self.coeffs[0].0 * t;
        for (k, &(re, im)) in self.coeffs.iter().enumerate().skip(1) {
            // The Nyquist mode counts once; the others stand for ±k.
            let w = if k == half { 1.0 } else { 2.0 };
            let kf = k as f64;
            let (s, c) = (kf * t).sin_cos();
            v += w * (re * c - im * s);
            integral += w * (re * s + im * (c - 1.0)) / kf;
        }
        (v, integral)
    }
}

/// The limit cycle by collocation, or why not (then the caller integrates in time instead).
pub fn limit_cycle(swimmer: &Swimmer, stroke: &Stroke, opts: &CycleOptions) -> Result<LimitCycle, String> {
    let rtol = opts.integration.rtol;
    let atol = opts.integration.atol;
    let mut stats = Stats::default();
    let mut iterations = 0;
    let (lo, hi) = stroke.range();
    // Large strokes need finer grids: start them where most end up.
    let mut n = if hi - lo > 4.0 { 2 * N_START } else { N_START };
    // Start from the linearised cycle (Eq. 7), shifted to a given θ(0).
    let shift = opts.theta_guess.map(|g| g - linearised(swimmer, stroke, 0.0)).unwrap_or(0.0);
    let mut theta: Vec<f64> = (0..n).map(|j| linearised(swimmer, stroke, TAU * j as f64 / n as f64) + shift).collect();
    loop {
        let times: Vec<f64> = (0..n).map(|j| TAU * j as f64 / n as f64).collect();
        let strokes: Vec<(f64, f64)> = times.iter().map(|&t| stroke.eval(t)).collect();
        let d = differentiation_matrix(n);
        let scale = theta.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let newton_tol = 0.1 * (rtol * scale + atol);
        // Newton with the matrix factored once per grid (a chord iteration: the contraction
        // is fast because θ hardly moves after the first step), refactored only if it stalls.
        let mut converged = false;
        let mut lu = None;
        let mut last = f64::INFINITY;
        for _ in 0..MAX_NEWTON {
            iterations += 1;
            let th = DVector::from_column_slice(&theta);
            let mut residual = &d * &th;
            let mut diag = vec![0.0; n];
            for j in 0..n {
                let (c, dc) = swimmer.rotation(strokes[j].0, theta[j]);
                residual[j] -= c;
                diag[j] = dc;
            }
            stats.nfev += n;
            if lu.is_none() {
                let mut jac = d.clone();
                for j in 0..n {
                    jac[(j, j)] -= diag[j];
                }
                lu = Some(jac.lu());
            }
            let step = lu.as_ref().unwrap().solve(&(-residual)).ok_or("the collocation matrix is singular")?;
            let big = step.amax();
            if !big.is_finite() {
                return Err("Newton's method gave non-finite values".into());
            }
            // A safeguard: no Newton step turns the body by more than half a radian.
            let damp = if big > 0.5 { 0.5 / big } else { 1.0 };
            for j in 0..n {
                theta[j] += damp * step[j];
            }
            if big <= newton_tol {
                converged = true;
                break;
            }
            if big > 0.25 * last {
                lu = None;
            }
            last = big;
        }
        if !converged {
            return Err(format!("Newton's method did not converge with {n} points"));
        }
        let rates: Vec<Rates> = (0..n).map(|j| swimmer.rates(strokes[j].0, strokes[j].1, theta[j])).collect();
        stats.nfev += n;
        let power: Vec<f64> = rates.iter().map(|r| r.power).collect();
        let (amp_theta, amp_power) = (amplitudes(&theta), amplitudes(&power));
        let err_theta = tail(&amp_theta, n);
        let p_scale = power.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let (tol_theta, tol_power) = (rtol * scale + atol, rtol * p_scale + atol);
        let resolved = err_theta <= tol_theta && tail(&amp_power, n) <= tol_power;
        if !resolved {
            // Jump straight to the grid the spectra's geometric decay asks for.
            let needed = points_needed(&amp_theta, n, tol_theta).max(points_needed(&amp_power, n, tol_power));
            let finer = needed.clamp(n + n / 4, 2 * n);
            let finer = finer.div_ceil(8) * 8;
            if finer > N_MAX {
                return Err(format!("not resolved with {n} points (spectral tail {err_theta:.1e})"));
            }
            // Refine: the current solution, interpolated, starts Newton on the finer grid.
            let interp = Interpolant::new(&theta);
            n = finer;
            theta = (0..n).map(|j| interp.eval(TAU * j as f64 / n as f64).0).collect();
            continue;
        }

        // Quadratures over the period by the trapezoidal rule.
        let h = TAU / n as f64;
        let sum = |f: &dyn Fn(usize) -> f64| (0..n).map(f).sum::<f64>() * h;
        let dx = sum(&|j| rates[j].centre[0]);
        let dy = sum(&|j| rates[j].centre[1]);
        let work = sum(&|j| rates[j].power);
        let hinge_work = sum(&|j| rates[j].hinge_power);
        let (hinge_dx, hinge_dy) = (sum(&|j| rates[j].hinge[0]), sum(&|j| rates[j].hinge[1]));
        let log_mu = sum(&|j| rates[j].theta_dot_theta);
        // The cycle is defined up to whole turns: report the one within half a turn of the
        // stroke's equilibrium, as the time integration does.
        let centre = 0.5 * stroke.mean();
        let turns = ((theta[0] - centre) / TAU).round();
        if turns != 0.0 {
            for v in theta.iter_mut() {
                *v -= turns * TAU;
            }
        }
        let floquet = log_mu.exp();
        if !(0.0..1.0).contains(&floquet) {
            return Err(format!("the periodic solution found is not stable (Floquet multiplier {floquet})"));
        }
        let totals = [dx, dy, hinge_dx, hinge_dy];
        let samples = sample(swimmer, stroke, &theta, &rates, &totals, opts.samples);
        let mean_speed = Vector2::new(dx, dy).norm() / TAU;
        let mean_power = work / TAU;
        return Ok(LimitCycle {
            theta0: theta[0],
            residual: err_theta,
            dx,
            dy,
            hinge_dx,
            hinge_dy,
            work,
            hinge_work,
            mean_speed,
            mean_power,
            efficiency: swimmer.towing_power(mean_speed) / mean_power,
            floquet,
            periods: iterations,
            stats,
            status: Status::Converged,
            message: String::new(),
            samples,
            integrator: Integrator::Collocation,
        });
    }
}

/// Samples at t = 2π i/(m-1) from the trigonometric interpolants of θ and of the rates.
/// At t = 0 and 2π the samples are the collocation values and the period's totals exactly.
fn sample(swimmer: &Swimmer, stroke: &Stroke, theta: &[f64], rates: &[Rates], totals: &[f64; 4], m: usize) -> Samples {
    let mut s = Samples::default();
    if m == 0 {
        return s;
    }
    let th = Interpolant::new(theta);
    let col = |f: fn(&Rates) -> f64| Interpolant::new(&rates.iter().map(f).collect::<Vec<_>>());
    let (xc, yc, xh, yh) = (col(|r| r.centre[0]), col(|r| r.centre[1]), col(|r| r.hinge[0]), col(|r| r.hinge[1]));
    for i in 0..m {
        let t = if m == 1 { 0.0 } else { TAU * i as f64 / (m - 1) as f64 };
        let (alpha, alpha_dot) = stroke.eval(t);
        let (theta_t, q) = if i == 0 {
            (theta[0], [0.0; 4])
        } else if t == TAU {
            (theta[0], *totals)
        } else {
            (th.eval(t).0, [xc.eval(t).1, yc.eval(t).1, xh.eval(t).1, yh.eval(t).1])
        };
        s.t.push(t);
        s.alpha.push(alpha);
        s.theta.push(theta_t);
        s.x.push(q[0]);
        s.y.push(q[1]);
        s.hinge_x.push(q[2]);
        s.hinge_y.push(q[3]);
        s.power.push(swimmer.rates(alpha, alpha_dot, theta_t).power);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differentiation_is_spectral() {
        // d/dt exp(sin t) = cos t exp(sin t), to round-off with 32 points.
        let n = 32;
        let d = differentiation_matrix(n);
        let t: Vec<f64> = (0..n).map(|j| TAU * j as f64 / n as f64).collect();
        let y = DVector::from_iterator(n, t.iter().map(|t| t.sin().exp()));
        let dy = &d * &y;
        for j in 0..n {
            assert!((dy[j] - t[j].cos() * t[j].sin().exp()).abs() < 1e-11);
        }
    }

    #[test]
    fn interpolant_and_running_integral() {
        let n = 16;
        let y: Vec<f64> = (0..n).map(|j| 1.0 + (TAU * j as f64 / n as f64).cos() * 0.5 + (3.0 * TAU * j as f64 / n as f64).sin()).collect();
        let p = Interpolant::new(&y);
        for t in [0.0, 0.3, 1.7, 4.0, TAU] {
            let (v, i) = p.eval(t);
            assert!((v - (1.0 + 0.5 * t.cos() + (3.0 * t).sin())).abs() < 1e-13);
            let exact = t + 0.5 * t.sin() + (1.0 - (3.0 * t).cos()) / 3.0;
            assert!((i - exact).abs() < 1e-13, "{t}: {i} vs {exact}");
        }
        assert!(tail(&amplitudes(&y), n) < 1e-14);
    }
}
