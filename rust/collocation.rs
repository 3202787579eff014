//! The limit cycle as a periodic boundary-value problem: Fourier (trigonometric) collocation
//! of θ̇ = C_θ(α(t), θ) at N equally spaced times, solved by Newton's method. It serves the
//! stiff regime (large γ), where the explicit Dormand-Prince steps are held far below what
//! accuracy needs (order reduction along the slow manifold θ ≈ α/2), and most strokes
//! elsewhere, since θ(t) is smooth and periodic and its Fourier series converges
//! geometrically.
//!
//! - Collocation: D θ = C_θ(α(t_j), θ_j), with D the periodic spectral differentiation
//!   matrix D_ij = ½ (-1)^(i-j) cot((t_i - t_j)/2) (L. N. Trefethen, Spectral Methods in
//!   MATLAB, SIAM 2000, ch. 3), applied to θ - θ̄ so that round-off scales with θ's swing,
//!   not with θ. Newton's matrix is D - diag(∂C_θ/∂θ).
//! - Resolution: N grows, to where the geometric decay of the spectra predicts, until the top
//!   eighth of the spectrum of θ and of every integrand summed (the net rates of Eq. 3 and 5,
//!   the powers, ∂C_θ/∂θ, and the plain rates when samples are asked for) falls below that
//!   figure's tolerance in the accuracy contract (`cycle`).
//! - Quadratures (Δx', Δy', hinge displacement, work, ln μ = ∫ ∂C_θ/∂θ dt) by the
//!   trapezoidal rule, spectrally accurate for periodic integrands.

use std::f64::consts::TAU;

use nalgebra::{DMatrix, DVector};

use crate::cycle::{normalise_theta, sample_times, CycleOptions, Integrator, LastIterate, LimitCycle, Samples, Status, Totals, Work};
use crate::linearised;
use crate::model::{Rates, Swimmer};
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

/// One integrand of the period and what its spectrum's tail must stay below.
struct Check {
    name: &'static str,
    amp: Vec<f64>,
    tol: f64,
}

/// The limit cycle by collocation; not converged (with why) when Newton's method fails, the
/// cycle is not resolved with `N_MAX` points, or it is unstable.
pub fn solve(swimmer: &Swimmer, stroke: &Stroke, opts: &CycleOptions, cancel: &dyn Fn() -> bool) -> LimitCycle {
    let rtol = opts.integration.rtol;
    let atol = opts.integration.atol;
    let mut work = Work::default();
    let (lo, hi) = stroke.range();
    // Large strokes need finer grids: start them where most end up.
    let mut n = if hi - lo > 4.0 { 2 * N_START } else { N_START };
    // Start from the linearised cycle (Eq. 7), shifted to a given θ(0).
    let lin = |t: f64| linearised::theta(swimmer, stroke, t);
    let shift = opts.theta_guess.map(|g| g - lin(0.0)).unwrap_or(0.0);
    let mut theta: Vec<f64> = (0..n).map(|j| lin(TAU * j as f64 / n as f64) + shift).collect();
    let fail = |work: Work, status: Status, message: String, theta: &[f64]| {
        let mut c = LimitCycle::failed(swimmer, stroke, opts.samples, Integrator::Collocation, work, status, message);
        c.last_iterate = Some(LastIterate { theta0: theta[0], dx: f64::NAN, dy: f64::NAN, efficiency: f64::NAN });
        c
    };
    loop {
        work.points = n;
        let times: Vec<f64> = (0..n).map(|j| TAU * j as f64 / n as f64).collect();
        let strokes: Vec<(f64, f64)> = times.iter().map(|&t| stroke.eval(t)).collect();
        let d = differentiation_matrix(n);
        // Newton with the matrix factored once per grid (a chord iteration: the contraction
        // is fast because θ hardly moves after the first step), refactored only if it stalls.
        // The step's mean (a shift of the whole cycle) must meet θ0's tolerance, the rest
        // (the cycle's shape, of which the net displacement is a remainder) the swing's.
        let mut converged = false;
        let mut lu = None;
        let mut last = f64::INFINITY;
        let mut newton_error = f64::INFINITY;
        for _ in 0..MAX_NEWTON {
            if cancel() {
                return fail(work, Status::NotConverged, "interrupted".into(), &theta);
            }
            work.iterations += 1;
            let mean = theta.iter().sum::<f64>() / n as f64;
            let th = DVector::from_iterator(n, theta.iter().map(|v| v - mean));
            let mut residual = &d * &th;
            let mut diag = vec![0.0; n];
            for j in 0..n {
                let (c, dc) = swimmer.rotation(strokes[j].0, theta[j]);
                residual[j] -= c;
                diag[j] = dc;
            }
            work.stats.nfev += n;
            if lu.is_none() {
                let mut jac = d.clone();
                for j in 0..n {
                    jac[(j, j)] -= diag[j];
                }
                lu = Some(jac.lu());
            }
            let Some(step) = lu.as_ref().unwrap().solve(&(-residual)) else {
                return fail(work, Status::NotConverged, format!("the collocation matrix is singular with {n} points"), &theta);
            };
            let big = step.amax();
            if !big.is_finite() {
                return fail(work, Status::NotConverged, "Newton's method gave non-finite values".into(), &theta);
            }
            // A safeguard: no Newton step turns the body by more than half a radian.
            let damp = if big > 0.5 { 0.5 / big } else { 1.0 };
            for j in 0..n {
                theta[j] += damp * step[j];
            }
            let step_mean = step.mean();
            let shape = step.iter().fold(0.0f64, |m, v| m.max((v - step_mean).abs()));
            let swing = spread(&theta);
            let (tol_mean, tol_shape) = (opts.theta_tolerance(theta[0]), rtol * swing + atol * swing.min(1.0));
            newton_error = step_mean.abs().max(shape);
            if damp == 1.0 && step_mean.abs() <= 0.1 * tol_mean && shape <= 0.1 * tol_shape {
                converged = true;
                break;
            }
            if big > 0.25 * last {
                lu = None;
            }
            last = big;
        }
        if !converged {
            return fail(work, Status::NotConverged, format!("Newton's method did not converge with {n} points"), &theta);
        }
        let theta0 = theta[0];
        let rates: Vec<Rates> = (0..n).map(|j| swimmer.rates_about(strokes[j].0, strokes[j].1, theta0, theta[j] - theta0)).collect();
        work.stats.nfev += n;

        // Quadratures over the period by the trapezoidal rule.
        let h = TAU / n as f64;
        let sum = |f: &dyn Fn(&Rates) -> f64| rates.iter().map(f).sum::<f64>() * h;
        let l1 = |f: &dyn Fn(&Rates) -> f64| rates.iter().map(|r| f(r).abs()).sum::<f64>() * h;
        let totals = Totals {
            theta0,
            residual: 0.0,
            dx: sum(&|r| r.centre_net[0]),
            dy: sum(&|r| r.centre_net[1]),
            hinge_dx: sum(&|r| r.hinge_net[0]),
            hinge_dy: sum(&|r| r.hinge_net[1]),
            work: sum(&|r| r.power),
            hinge_work: sum(&|r| r.hinge_power),
            log_mu: sum(&|r| r.theta_dot_theta),
        };

        // Every integrand resolved to its figure's tolerance (the trapezoidal rule's error is
        // about 2π times the first modes beyond the grid, below the top eighth's largest).
        let swing = spread(&theta);
        let d_centre = l1(&|r| r.centre_net.norm());
        let d_hinge = l1(&|r| r.hinge_net.norm());
        let col = |f: &dyn Fn(&Rates) -> f64| amplitudes(&rates.iter().map(f).collect::<Vec<_>>());
        let quad = |scale: f64| (rtol * scale + atol) / TAU;
        let mut checks = vec![
            Check { name: "θ", amp: amplitudes(&theta.iter().map(|v| v - theta0).collect::<Vec<_>>()), tol: (rtol * swing + atol * swing.min(1.0)).min(opts.theta_tolerance(theta0)) },
            Check { name: "ẋ'", amp: col(&|r| r.centre_net[0]), tol: quad(d_centre) },
            Check { name: "ẏ'", amp: col(&|r| r.centre_net[1]), tol: quad(d_centre) },
            Check { name: "ẋ (hinge)", amp: col(&|r| r.hinge_net[0]), tol: quad(d_hinge) },
            Check { name: "ẏ (hinge)", amp: col(&|r| r.hinge_net[1]), tol: quad(d_hinge) },
            Check { name: "P", amp: col(&|r| r.power), tol: quad(totals.work.abs()) },
            Check { name: "τ α̇", amp: col(&|r| r.hinge_power), tol: quad(totals.work.abs()) },
            Check { name: "∂C_θ/∂θ", amp: col(&|r| r.theta_dot_theta), tol: quad(totals.log_mu.abs()) },
        ];
        if opts.samples > 0 {
            let s_centre = l1(&|r| r.centre.norm());
            let s_hinge = l1(&|r| r.hinge.norm());
            checks.push(Check { name: "ẋ' (samples)", amp: col(&|r| r.centre[0]), tol: quad(s_centre) });
            checks.push(Check { name: "ẏ' (samples)", amp: col(&|r| r.centre[1]), tol: quad(s_centre) });
            checks.push(Check { name: "ẋ (hinge samples)", amp: col(&|r| r.hinge[0]), tol: quad(s_hinge) });
            checks.push(Check { name: "ẏ (hinge samples)", amp: col(&|r| r.hinge[1]), tol: quad(s_hinge) });
        }
        let unresolved: Vec<&Check> = checks.iter().filter(|c| !(tail(&c.amp, n) <= c.tol)).collect();
        if let Some(worst) = unresolved.iter().max_by(|a, b| (tail(&a.amp, n) / a.tol).total_cmp(&(tail(&b.amp, n) / b.tol))) {
            // Jump straight to the grid the spectra's geometric decay asks for.
            let needed = unresolved.iter().map(|c| points_needed(&c.amp, n, c.tol)).max().unwrap_or(2 * n);
            let finer = needed.clamp(n + n / 4, 2 * n).div_ceil(8) * 8;
            if finer > N_MAX {
                let m = format!(
                    "not resolved with {n} points: the spectrum of {} ends at {:.1e}, above its tolerance {:.1e}",
                    worst.name,
                    tail(&worst.amp, n),
                    worst.tol
                );
                return fail(work, Status::NotConverged, m, &theta);
            }
            // Refine: the current solution, interpolated, starts Newton on the finer grid.
            let interp = Interpolant::new(&theta);
            n = finer;
            theta = (0..n).map(|j| interp.eval(TAU * j as f64 / n as f64).0).collect();
            continue;
        }

        // The cycle is defined up to whole turns: report the one within half a turn of the
        // stroke's equilibrium, as shooting does.
        let turned = normalise_theta(theta0, stroke) - theta0;
        if turned != 0.0 {
            theta.iter_mut().for_each(|v| *v += turned);
        }
        let totals = Totals { theta0: theta[0], residual: newton_error.max(tail(&checks[0].amp, n)), ..totals };
        let samples = sample(swimmer, stroke, &theta, &rates, &totals, opts.samples);
        let c = LimitCycle::from_totals(swimmer, totals, samples, Integrator::Collocation, work);
        if totals.log_mu >= 0.0 {
            let m = format!("the periodic solution found is not stable (ln μ = {:e} >= 0)", totals.log_mu);
            return c.reject(Status::Unstable, m);
        }
        return c;
    }
}

/// max - min of the values (θ's swing over the period), at least the smallest normal float.
fn spread(v: &[f64]) -> f64 {
    let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    (hi - lo).max(f64::MIN_POSITIVE)
}

/// Samples at `sample_times(m)` from the trigonometric interpolants of θ and of the rates.
/// At t = 0 and 2π the samples are the collocation values and the period's totals exactly.
fn sample(swimmer: &Swimmer, stroke: &Stroke, theta: &[f64], rates: &[Rates], totals: &Totals, m: usize) -> Samples {
    let mut s = Samples::default();
    if m == 0 {
        return s;
    }
    let theta0 = theta[0];
    let th = Interpolant::new(&theta.iter().map(|v| v - theta0).collect::<Vec<_>>());
    let col = |f: fn(&Rates) -> f64| Interpolant::new(&rates.iter().map(f).collect::<Vec<_>>());
    let (xc, yc, xh, yh) = (col(|r| r.centre[0]), col(|r| r.centre[1]), col(|r| r.hinge[0]), col(|r| r.hinge[1]));
    let ends = [totals.dx, totals.dy, totals.hinge_dx, totals.hinge_dy];
    for t in sample_times(m) {
        let (alpha, alpha_dot) = stroke.eval(t);
        let (u, q) = if t == 0.0 {
            (0.0, [0.0; 4])
        } else if t == TAU {
            (0.0, ends)
        } else {
            (th.eval(t).0, [xc.eval(t).1, yc.eval(t).1, xh.eval(t).1, yh.eval(t).1])
        };
        s.t.push(t);
        s.alpha.push(alpha);
        s.theta.push(theta0 + u);
        s.x.push(q[0]);
        s.y.push(q[1]);
        s.hinge_x.push(q[2]);
        s.hinge_y.push(q[3]);
        s.power.push(swimmer.rates_about(alpha, alpha_dot, theta0, u).power);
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
