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
//! - Cost: D is circulant, diagonal in Fourier space, so D θ, the spectra and the refinement
//!   of a grid are real FFTs (`realfft`), O(N log N); Newton's steps are solved by GMRES
//!   preconditioned with the circulant D - c̄ I (a few FFTs per iteration), the dense
//!   O(N³) LU kept only for where GMRES does not converge. What depends on the stroke alone
//!   (α, α̇, k(α) and the rates' terms of α at the nodes, `StrokeNodes`) is computed once per
//!   grid and kept per thread, so that the γ of a map's row share it; γ k(α) once per grid.
//! - Resolution: N grows, to where the geometric decay of the spectra predicts, until the top
//!   eighth of the spectrum of θ and of every integrand summed (the net rates of Eq. 3 and 5,
//!   the powers, ∂C_θ/∂θ, and the plain rates when samples are asked for) falls below that
//!   figure's tolerance in the accuracy contract (`cycle`). Where θ is resolved and only the
//!   integrands are not, and θ's interpolant is right enough (`interpolable`), the integrands
//!   alone move to the finer grid, with θ interpolated there: no Newton iterations on it.
//! - Quadratures (Δx', Δy', hinge displacement, work, ln μ = ∫ ∂C_θ/∂θ dt) by the
//!   trapezoidal rule, spectrally accurate for periodic integrands.

use std::cell::RefCell;
use std::f64::consts::TAU;
use std::rc::Rc;
use std::sync::Arc;

use nalgebra::{DMatrix, DVector};
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

use crate::cycle::{
    normalise_theta, sample_times, CycleOptions, Integrator, LimitCycle, Samples, Status, Totals, Work,
};
use crate::kept::{kept, peek, Kept};
use crate::linearised;
use crate::model::{AlphaTerms, Heading, Kinematics, Rates, Swimmer};
use crate::stroke::Stroke;
use crate::time_map::{self, TimeMap};
use crate::trig::sin_cos;

/// First and largest number of collocation points.
pub const N_START: usize = 32;
pub const N_MAX: usize = 512;

/// The first grid of a large stroke (α's range over 4 rad): a predictor for the grid it ends
/// on, cheapest at about half that grid's points, which grow with the digits asked for: 16 + 4
/// per digit of rtol, to a multiple of 8 (40 at rtol 1e-6, 48 at 1e-8, 56 at 1e-10, 64 at
/// 1e-12). From a scan of the evaluations over the 30 × 30 map of benches/vs_peers.py at rtol
/// 1e-6 to 1e-12 (first grids of 32 to 80); a fixed 64 took 7 % more at 1e-8.
fn first_grid_of_large_stroke(rtol: f64) -> usize {
    let digits = -rtol.log10();
    (((16.0 + 4.0 * digits) / 8.0).round() as usize * 8).max(N_START)
}
/// The fewest points a stroke's spectrum allows a grid (a multiple of 8): 8K for its highest
/// harmonic K, and, where its harmonics are the multiples of g > 1 (`Stroke::harmonics`), as
/// many points per period 2π/g as `N_START` per period of the sinusoid. The resolution test
/// reads the top eighth of each spectrum (`tail`); a harmonic K makes bumps at its multiples
/// mK, and those beyond N/2 alias below that band, unseen. At N ≥ 8K the bumps up to 3K are
/// resolved and 4K, with its lower side-bands, sits in the band (at N/2), so the unseen ones
/// are those smaller still. On coarser grids the test vouched for wrong cycles: α = 1 + ½ sin
/// 11t on 32 points (no multiple of 11 in 15..16) had Δx' 2 % off, sin 31t the wrong sign,
/// and a 2 % ripple at harmonic 26 on 72 points (its 2K alias below the band) 6 × the tolerance.
pub fn grid_floor(stroke: &Stroke) -> usize {
    let (k, g) = stroke.harmonics();
    (8 * k).max(N_START * g).max(N_START).div_ceil(8) * 8
}

/// The first grid of a clustered time (`time_map`): where most such cycles end up (of 64, 96,
/// 112, 128, 144, 160 and 192 points, 96 took the fewest evaluations over the sinusoid maps of
/// benches/hydro_speed.py with the map's `WIDTH_R` and `DEPTH`; with the sites' time scales,
/// 128 and 160 took 8 % and 14 % more in all over maps at L/R = 20 to 10⁴).
pub const N_START_CLUSTERED: usize = 96;
/// θ's share of its tolerance where it is interpolated to a finer grid for the figures
/// (`interpolable`): a tenth, as Newton's stopping test takes.
pub const THETA_SHARE: f64 = 0.1;
/// The range of α over which Newton's start is corrected for k(α) (`solve`): smaller strokes
/// took as many right-hand sides with the correction as without (from α0 = 0.05 to 1.5 over
/// γ in [0.1, 10]) at 4-6 % more instructions a cycle; from α0 = 2 on it saves 4-9 %.
pub const CORRECTED_RANGE: f64 = 1.5;
/// Newton iterations allowed per resolution.
pub const MAX_NEWTON: usize = 30;
/// θ's round-off at the nodes, in ε times its largest value (`CycleOptions::sampled_power_tolerance`):
/// an independent check found collocation's θ off by 1.7-2.2e-15 (8ε·max|θ|) at γ ≈ 680,
/// rtol 5e-13, where a correctly rounded θ is off by ε/2, and sampled powers at 5-10 (up to 18)
/// times their tolerance where 2ε had let them through; shooting's θ is within 2ε.
pub const ROUND_OFF_ULPS: f64 = 16.0;
/// Most times the sampled power may ask θ for more (`CycleOptions::sampled_power_tolerance`):
/// once is what it takes, the rest is margin for the change of its tolerance with θ.
const MAX_SAMPLES_ASKED: usize = 3;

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

thread_local! {
    /// FFT plans by size, one planner per thread: a plan depends on the size alone, so the
    /// results do not depend on which thread (or how many) computes a point.
    static PLANNER: RefCell<RealFftPlanner<f64>> = RefCell::new(RealFftPlanner::new());
}

/// Real FFTs of one grid size N (even) with their buffers: spectra, the spectral derivative
/// (the action of D), the circulant solve with D - c I, and interpolation to a finer grid, each
/// O(N log N) instead of the O(N²) of a dense D or a direct DFT.
pub struct Spectral {
    n: usize,
    fwd: Arc<dyn RealToComplex<f64>>,
    inv: Arc<dyn ComplexToReal<f64>>,
    real: Vec<f64>,
    spec: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Spectral {
    pub fn new(n: usize) -> Self {
        let (fwd, inv) = PLANNER.with(|p| {
            let mut p = p.borrow_mut();
            (p.plan_fft_forward(n), p.plan_fft_inverse(n))
        });
        let scratch = vec![Complex::default(); fwd.get_scratch_len().max(inv.get_scratch_len())];
        Spectral { n, fwd, inv, real: vec![0.0; n], spec: vec![Complex::default(); n / 2 + 1], scratch }
    }

    /// X_k = Σ y_j e^{-ik t_j}, k = 0..=N/2, into `self.spec`.
    fn forward(&mut self, y: &[f64]) {
        self.real.copy_from_slice(y);
        self.forward_real();
    }

    /// The same of what `self.real` holds.
    fn forward_real(&mut self) {
        // Sizes are right by construction: the Result carries nothing.
        let _ = self.fwd.process_with_scratch(&mut self.real, &mut self.spec, &mut self.scratch);
    }

    /// out_j = (1/N) Σ_k X_k e^{ik t_j} from `self.spec` (its k = 0 and Nyquist terms real).
    fn inverse(&mut self, out: &mut [f64]) {
        let last = self.n / 2;
        self.spec[0].im = 0.0;
        self.spec[last].im = 0.0;
        let _ = self.inv.process_with_scratch(&mut self.spec, out, &mut self.scratch);
        let scale = 1.0 / self.n as f64;
        out.iter_mut().for_each(|v| *v *= scale);
    }

    /// The spectrum c_k = X_k / N, k = 0..=N/2.
    pub fn spectrum(&mut self, y: &[f64]) -> Vec<Complex<f64>> {
        self.forward(y);
        let scale = 1.0 / self.n as f64;
        self.spec.iter().map(|c| c * scale).collect()
    }

    /// Amplitudes 2|c_k|, k = 0..=N/2.
    pub fn amplitudes(&mut self, y: &[f64]) -> Vec<f64> {
        self.forward(y);
        let scale = 2.0 / self.n as f64;
        self.spec.iter().map(|c| scale * modulus(c)).collect()
    }

    /// D y: the derivative of the trigonometric interpolant at the nodes (the Nyquist mode,
    /// cos(N t/2), has zero derivative there), as the dense D_ij of Trefethen's ch. 3 gives.
    pub fn derivative(&mut self, y: &[f64], out: &mut [f64]) {
        self.forward(y);
        let last = self.n / 2;
        for (k, c) in self.spec.iter_mut().enumerate() {
            *c = if k == last { Complex::default() } else { Complex::new(-c.im, c.re) * k as f64 };
        }
        self.inverse(out);
    }

    /// D (D - c I)^{-1} (f - c y): the rate of y on the grid where y' = f with ∂f/∂y ≈ c, from
    /// both. Where y solves it exactly this is D y = f; where y is off by δ (round-off, what
    /// Newton leaves), D y is off by D δ and f by about c δ, and mode k here takes D y's
    /// where |k| < |c| and f's beyond: off by min(|k|, |c|) δ_k, and with no mean.
    pub fn collocated_rate(&mut self, y: &[f64], f: &[f64], c: f64, out: &mut [f64]) {
        self.real.iter_mut().zip(y.iter().zip(f)).for_each(|(g, (y, f))| *g = f - c * y);
        self.forward_real();
        let last = self.n / 2;
        for (k, z) in self.spec.iter_mut().enumerate() {
            *z = if k == 0 || k == last {
                Complex::default()
            } else {
                // ik / (ik - c) = (k² - ikc) / (k² + c²).
                let k = k as f64;
                *z * Complex::new(k * k, -k * c) / (k * k + c * c)
            };
        }
        self.inverse(out);
    }

    /// x = (D - c I)^{-1} r, c < 0: D is diagonal in Fourier space (eigenvalues ik, and 0 at
    /// the Nyquist mode).
    fn circulant_solve(&mut self, c: f64, r: &[f64], out: &mut [f64]) {
        self.forward(r);
        let last = self.n / 2;
        for (k, z) in self.spec.iter_mut().enumerate() {
            let kf = if k == last { 0.0 } else { k as f64 };
            *z /= Complex::new(-c, kf);
        }
        self.inverse(out);
    }

    /// The trigonometric interpolant of y at the nodes of a grid of m ≥ N points (zero
    /// padding; the Nyquist mode splits evenly between ±N/2).
    pub fn refine(&mut self, y: &[f64], m: usize) -> Vec<f64> {
        self.forward(y);
        let mut fine = Spectral::new(m);
        let scale = m as f64 / self.n as f64;
        fine.spec.iter_mut().for_each(|z| *z = Complex::default());
        let last = self.n / 2;
        for k in 0..=last {
            fine.spec[k] = self.spec[k] * if k == last && m > self.n { 0.5 * scale } else { scale };
        }
        let mut out = vec![0.0; m];
        fine.inverse(&mut out);
        out
    }
}

/// |z| without over- or underflow, cheaper than libm's hypot (which rounds correctly).
#[inline]
fn modulus(z: &Complex<f64>) -> f64 {
    let (a, b) = (z.re.abs(), z.im.abs());
    let (hi, lo) = if a > b { (a, b) } else { (b, a) };
    if hi == 0.0 {
        return 0.0;
    }
    let q = lo / hi;
    hi * (1.0 + q * q).sqrt()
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
    coeffs: Vec<Complex<f64>>,
    n: usize,
}

impl Interpolant {
    fn new(fft: &mut Spectral, y: &[f64]) -> Self {
        Interpolant { coeffs: fft.spectrum(y), n: y.len() }
    }

    /// (y(t), ∫0^t y ds).
    fn eval(&self, t: f64) -> (f64, f64) {
        let half = self.n / 2;
        let mut v = self.coeffs[0].re;
        let mut integral = self.coeffs[0].re * t;
        // sin kt, cos kt by angle addition from sin t, cos t (one sin_cos per time).
        let (s1, c1) = sin_cos(t);
        let (mut s, mut c) = (s1, c1);
        for (k, z) in self.coeffs.iter().enumerate().skip(1) {
            // The Nyquist mode counts once; the others stand for ±k.
            let w = if k == half { 1.0 } else { 2.0 };
            let kf = k as f64;
            v += w * (z.re * c - z.im * s);
            integral += w * (z.re * s + z.im * (c - 1.0)) / kf;
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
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

/// Δx', Δy', the hinge displacement, the work and ln μ over the period from the rates at the
/// nodes, by the trapezoidal rule in τ (∫ f dt = ∫ f φ' dτ, `weights` the φ'; spectrally
/// accurate for periodic integrands).
fn period_totals(rates: &[Rates], weights: &[f64], theta0: f64) -> Totals {
    let h = TAU / rates.len() as f64;
    let sum = |f: &dyn Fn(&Rates) -> f64| rates.iter().zip(weights).map(|(r, w)| w * f(r)).sum::<f64>() * h;
    Totals {
        theta0,
        residual: 0.0,
        dx: sum(&|r| r.centre_net[0]),
        dy: sum(&|r| r.centre_net[1]),
        hinge_dx: sum(&|r| r.hinge_net[0]),
        hinge_dy: sum(&|r| r.hinge_net[1]),
        work: sum(&|r| r.power),
        hinge_work: sum(&|r| r.hinge_power),
        log_mu: sum(&|r| r.theta_dot_theta),
    }
}

/// The spectrum of every integrand summed over the period (and of the plain rates when
/// samples are asked for) with its figure's tolerance in the accuracy contract.
fn integrand_checks(
    fft: &mut Spectral,
    rates: &[Rates],
    weights: &[f64],
    totals: &Totals,
    opts: &CycleOptions,
) -> Vec<Check> {
    let (rtol, atol) = (opts.integration.rtol, opts.integration.atol);
    let h = TAU / rates.len() as f64;
    let l1 = |f: &dyn Fn(&Rates) -> f64| rates.iter().zip(weights).map(|(r, w)| w * f(r).abs()).sum::<f64>() * h;
    let d_centre = l1(&|r| r.centre_net.norm());
    let d_hinge = l1(&|r| r.hinge_net.norm());
    // The integrands in τ: f φ'.
    let mut col = |f: &dyn Fn(&Rates) -> f64| {
        fft.amplitudes(&rates.iter().zip(weights).map(|(r, w)| w * f(r)).collect::<Vec<_>>())
    };
    let quad = |scale: f64| (rtol * scale + atol) / TAU;
    let mut checks = vec![
        Check { name: "ẋ'", amp: col(&|r| r.centre_net[0]), tol: quad(d_centre) },
        Check { name: "ẏ'", amp: col(&|r| r.centre_net[1]), tol: quad(d_centre) },
        Check { name: "ẋ (hinge)", amp: col(&|r| r.hinge_net[0]), tol: quad(d_hinge) },
        Check { name: "ẏ (hinge)", amp: col(&|r| r.hinge_net[1]), tol: quad(d_hinge) },
        Check { name: "P", amp: col(&|r| r.power), tol: quad(totals.work.abs()) },
        Check { name: "τ α̇", amp: col(&|r| r.hinge_power), tol: quad(totals.work.abs()) },
        Check { name: "∂C_θ/∂θ", amp: col(&|r| r.theta_dot_theta), tol: quad(totals.log_mu.abs()) },
    ];
    if opts.samples > 0 {
        // The sampled positions' scale in the contract: their largest distance from the start
        // (here from the running trapezoidal sums at the nodes), not the path length ∫|v| dt,
        // which is 30 times the reach where the links swing to and fro (small α0). (The hinge
        // at 22-24 × its tolerance there, first put down to that, was the hinge turning at
        // C_θ(θ): see `collocated_rate`'s use in `solve`.)
        let reach = |f: &dyn Fn(&Rates) -> [f64; 2]| {
            let v: Vec<[f64; 2]> = rates.iter().zip(weights).map(|(r, w)| f(r).map(|c| w * c)).collect();
            let (mut p, mut far) = ([0.0f64; 2], 0.0f64);
            for (a, b) in v.iter().zip(v.iter().cycle().skip(1)) {
                p = [p[0] + 0.5 * h * (a[0] + b[0]), p[1] + 0.5 * h * (a[1] + b[1])];
                far = far.max(p[0].hypot(p[1]));
            }
            far
        };
        let s_centre = reach(&|r| [r.centre[0], r.centre[1]]);
        let s_hinge = reach(&|r| [r.hinge[0], r.hinge[1]]);
        checks.push(Check { name: "ẋ' (samples)", amp: col(&|r| r.centre[0]), tol: quad(s_centre) });
        checks.push(Check { name: "ẏ' (samples)", amp: col(&|r| r.centre[1]), tol: quad(s_centre) });
        checks.push(Check { name: "ẋ (hinge samples)", amp: col(&|r| r.hinge[0]), tol: quad(s_hinge) });
        checks.push(Check { name: "ẏ (hinge samples)", amp: col(&|r| r.hinge[1]), tol: quad(s_hinge) });
    }
    checks
}

/// The limit cycle by collocation; not converged (with why) when Newton's method fails, the
/// cycle is not resolved with `N_MAX` points, or it is unstable.
pub fn solve(swimmer: &Swimmer, stroke: &Stroke, opts: &CycleOptions, cancel: &dyn Fn() -> bool) -> LimitCycle {
    let rtol = opts.integration.rtol;
    let atol = opts.integration.atol;
    let mut work = Work::default();
    let (lo, hi) = stroke.range();
    // Large strokes need finer grids.
    let mut n = if hi - lo > 4.0 { first_grid_of_large_stroke(rtol) } else { N_START };
    // Points clustered where the stroke crosses a table's series edge or comes near it (`time_map`).
    let map = TimeMap::clustered(&swimmer.series_edge().map(|lo| time_map::sites(stroke, lo)).unwrap_or_default());
    if !map.is_identity() {
        n = N_START_CLUSTERED;
    }
    let floor = grid_floor(stroke);
    if floor > N_MAX {
        let (k, g) = stroke.harmonics();
        let m = format!(
            "the stroke's harmonics (up to {k}, multiples of {g}) need more than {N_MAX} collocation points ({floor})"
        );
        return LimitCycle::failed(
            swimmer,
            stroke,
            opts.samples,
            Integrator::Collocation,
            work,
            Status::NotConverged,
            m,
            f64::NAN,
        );
    }
    n = n.max(floor);
    // Newton's first step, from the linearised start and solved loosely, is taken on half the
    // first grid, whose points it does not need (it leaves an error far above the grid's): 6 %
    // fewer right-hand sides over the maps of benches/vs_peers.py, 10 % under slender-body
    // tables (benches/hydro_speed.py); a third or a quarter of the grid took more. Half the
    // floor still holds the stroke's harmonics below its Nyquist mode (4K > K).
    let first_grid_points = n;
    n /= 2;
    // Its nodes are every other node of the first grid's (`StrokeNodes::kept`).
    StrokeNodes::kept(swimmer, stroke, &map, first_grid_points);
    // Start from the linearised cycle (Eq. 7), for a stroke over CORRECTED_RANGE or with a time
    // map corrected for the change of the rate k(α) over it (`linearised::varying_rate_correction`;
    // 7 % fewer right-hand sides over the maps of benches/hydro_speed.py with RFT, 10-15 % with
    // slender-body tables), shifted to a given θ(0).
    let first = StrokeNodes::kept(swimmer, stroke, &map, n);
    let mut theta: Vec<f64> = first.times.iter().map(|&t| linearised::theta(swimmer, stroke, t)).collect();
    if hi - lo > CORRECTED_RANGE || !map.is_identity() {
        // The rates in τ: φ' γ k(α) (the nodes' gain) and φ' 6γ.
        let varying = Nodes::new(swimmer, stroke, &map, n).gain;
        let constant: Vec<f64> =
            first.weights.iter().map(|w| w * swimmer.gamma * linearised::KAPPA_PER_GAMMA).collect();
        if let Some(d) = linearised::varying_rate_correction(&varying, &constant, &first.half_alpha) {
            theta.iter_mut().zip(d).for_each(|(t, d)| *t += d);
        }
    }
    if let Some(g) = opts.theta_guess {
        let shift = g - theta[0];
        theta.iter_mut().for_each(|v| *v += shift);
    }
    let fail = |work: Work, status: Status, message: String, theta: &[f64]| {
        LimitCycle::failed(swimmer, stroke, opts.samples, Integrator::Collocation, work, status, message, theta[0])
    };
    // The grid of the figures' quadratures, n_quad ≥ n: finer than the collocation grid where θ
    // is resolved and only the integrands are not, with θ interpolated there.
    let mut n_quad = n;
    let mut first_grid = true;
    // Newton's quadratic constant, |s_next| / |s|², carried from grid to grid.
    let mut curvature = 10.0f64;
    // What the sampled power asks of θ once it is known (`CycleOptions::sampled_power_tolerance`;
    // with samples only), and how often it has asked for more.
    let mut samples_tol = f64::INFINITY;
    let mut samples_asked = 0;
    'grids: loop {
        work.points = n;
        let mut ws = Workspace::take(n);
        // What depends on the stroke alone, once per grid (once per thread and stroke where
        // that does not involve γ): α, α̇ and γ k(α) at the nodes.
        let nodes = Nodes::new(swimmer, stroke, &map, n);
        // Newton's method, each step solved by GMRES preconditioned with the circulant
        // D - c̄ I (dense LU where that does not converge). Newton's residual is exact, so the
        // inexact solves only slow the convergence, never move its limit. The step's mean (a
        // shift of the whole cycle) must meet θ0's tolerance, the rest (the cycle's shape, of
        // which the net displacement is a remainder) the swing's.
        let mut converged = false;
        let mut newton_error = f64::INFINITY;
        // The last full step on this grid (steps on another grid are not comparable).
        let mut last_step: Option<f64> = None;
        // Only the first grid starts far from its solution (later ones from the last, refined):
        // its one step, on half the first grid's points, is solved loosely.
        let loose = first_grid;
        first_grid = false;
        for _ in 0..MAX_NEWTON {
            if cancel() {
                return fail(work, Status::NotConverged, "interrupted".into(), &theta);
            }
            work.iterations += 1;
            let mean = theta.iter().sum::<f64>() / n as f64;
            ws.centred.iter_mut().zip(&theta).for_each(|(c, v)| *c = v - mean);
            ws.fft.derivative(&ws.centred, &mut ws.residual);
            for (j, &th) in theta.iter().enumerate() {
                let (c, dc) = nodes.buoyant_rotation(j, th);
                ws.residual[j] = c - ws.residual[j];
                ws.diag[j] = dc;
            }
            work.stats.nfev += n;
            // The step solves (D - diag(∂C_θ/∂θ)) s = -(D θ - C_θ).
            if !ws.krylov.solve(&mut ws.fft, &ws.diag, &ws.residual, &mut ws.step, loose) {
                let Some(s) = dense_step(n, &ws.diag, &ws.residual) else {
                    return fail(
                        work,
                        Status::NotConverged,
                        format!("the collocation matrix is singular with {n} points"),
                        &theta,
                    );
                };
                ws.step = s;
            }
            let big = ws.step.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if !big.is_finite() {
                return fail(work, Status::NotConverged, "Newton's method gave non-finite values".into(), &theta);
            }
            // A safeguard: no Newton step turns the body by more than half a radian.
            let damp = if big > 0.5 { 0.5 / big } else { 1.0 };
            for (th, s) in theta.iter_mut().zip(&ws.step) {
                *th += damp * s;
            }
            let step_mean = ws.step.iter().sum::<f64>() / n as f64;
            let shape = ws.step.iter().fold(0.0f64, |m, v| m.max((v - step_mean).abs()));
            let swing = spread(&theta);
            let (tol_mean, tol_shape) = (
                opts.theta_tolerance(theta[0]).min(samples_tol),
                (rtol * swing + atol * swing.min(1.0)).min(samples_tol),
            );
            newton_error = step_mean.abs().max(shape);
            // A loosely solved step is no error estimate: it never ends the iteration.
            if damp == 1.0 && !loose && step_mean.abs() <= 0.1 * tol_mean && shape <= 0.1 * tol_shape {
                converged = true;
                break;
            }
            // Newton converges quadratically, |s_next| ≈ C |s|² (C learnt from the steps), plus
            // what the inexact solve leaves, GMRES_ACCURACY |s|: where both are predicted far
            // below the tolerance the step just taken ends the iteration, without the
            // confirming one (its residual would cost as much as the step).
            if let Some(prev) = last_step.filter(|p| *p > 0.0) {
                curvature = (big / (prev * prev)).clamp(1e-3, 1e3);
            }
            last_step = if damp == 1.0 && !loose { Some(big) } else { None };
            let next = (GMRES_ACCURACY * big).max(curvature * big * big);
            if damp == 1.0 && !loose && next <= 0.01 * tol_mean.min(tol_shape) {
                newton_error = next;
                converged = true;
                break;
            }
            if loose {
                // On to the first grid itself.
                theta = ws.fft.refine(&theta, first_grid_points);
                ws.give_back();
                (n, n_quad) = (first_grid_points, first_grid_points);
                continue 'grids;
            }
        }
        if !converged {
            return fail(
                work,
                Status::NotConverged,
                format!("Newton's method did not converge with {n} points"),
                &theta,
            );
        }
        let theta0 = theta[0];
        let swing = spread(&theta);
        let theta_tol = (rtol * swing + atol * swing.min(1.0)).min(opts.theta_tolerance(theta0)).min(samples_tol);
        let theta_amp = ws.fft.amplitudes(&theta.iter().map(|v| v - theta0).collect::<Vec<_>>());
        let theta_tail = tail(&theta_amp, n);
        let theta_check = Check { name: "θ", amp: theta_amp, tol: theta_tol };
        let start = Heading::new(theta0);
        // The rates at the figures' grid, θ interpolated there where it is finer (n_quad > n
        // only where `interpolable` allowed it).
        loop {
            let at =
                if n_quad == n { Rc::clone(&nodes.stroke) } else { StrokeNodes::kept(swimmer, stroke, &map, n_quad) };
            let mut fine = if n_quad == n { theta.clone() } else { ws.fft.refine(&theta, n_quad) };
            let mut quad_ws = (n_quad != n).then(|| Workspace::take(n_quad));
            let fft = quad_ws.as_mut().map_or(&mut ws.fft, |w| &mut w.fft);
            let turns: Vec<f64> = fine.iter().map(|v| v - theta0).collect();
            let mut rates: Vec<Rates> = (0..n_quad)
                .map(|j| swimmer.rates_with(&at.terms[j], at.strokes[j].0, at.strokes[j].1, start, turns[j]))
                .collect();
            // The hinge turns at θ's collocated rate, not at C_θ(θ): C_θ carries θ's error at
            // the nodes times ∂C_θ/∂θ (γ k, in the thousands), which the period's sum does not
            // cancel (the sampled hinge at 22 × its tolerance where a small stroke swings the
            // links to and fro at large γ, two independent checks), and D θ its error times the
            // mode (θ's round-off, ε|θ|, times N/2 at tiny γ); `Spectral::collocated_rate`
            // takes each mode from the better of the two.
            let in_tau: Vec<f64> = rates.iter().zip(&at.weights).map(|(r, w)| w * r.theta_dot).collect();
            // The mean slope ∂C_θ/∂θ in τ (ln μ / 2π).
            let slope = rates.iter().zip(&at.weights).map(|(r, w)| w * r.theta_dot_theta).sum::<f64>() / n_quad as f64;
            let mut turning = vec![0.0; n_quad];
            fft.collocated_rate(&turns, &in_tau, slope, &mut turning);
            for ((r, d), w) in rates.iter_mut().zip(&turning).zip(&at.weights) {
                r.turn_hinge_at(d / w);
            }
            work.stats.nfev += n_quad;
            work.quadrature_points = n_quad;
            let totals = period_totals(&rates, &at.weights, theta0);
            // Every integrand resolved to its figure's tolerance (the trapezoidal rule's error
            // is about 2π times the first modes beyond the grid, below the top eighth's largest).
            let integrands = integrand_checks(fft, &rates, &at.weights, &totals, opts);
            if let Some(w) = quad_ws {
                w.give_back();
            }
            // θ on its grid, the integrands on theirs.
            let checks: Vec<(&Check, usize)> =
                std::iter::once((&theta_check, n)).chain(integrands.iter().map(|c| (c, n_quad))).collect();
            let ratio = |(c, size): &(&Check, usize)| tail(&c.amp, *size) / c.tol;
            let unresolved: Vec<&(&Check, usize)> = checks.iter().filter(|c| !(ratio(c) <= 1.0)).collect();
            if let Some(&&(worst, worst_size)) = unresolved.iter().max_by(|a, b| ratio(a).total_cmp(&ratio(b))) {
                // Jump straight to the grid the spectra's geometric decay asks for.
                let needed =
                    unresolved.iter().map(|(c, size)| points_needed(&c.amp, *size, c.tol)).max().unwrap_or(2 * n_quad);
                let finer = needed.clamp(n_quad + n_quad / 4, 2 * n_quad).div_ceil(8) * 8;
                // The last try is N_MAX itself, whichever grid the refinement started from.
                let finer = if finer > N_MAX && n_quad < N_MAX { N_MAX } else { finer };
                if finer > N_MAX {
                    let m = format!(
                        "not resolved with {} points: the spectrum of {} ends at {:.1e}, above its tolerance {:.1e}",
                        worst_size,
                        worst.name,
                        tail(&worst.amp, worst_size),
                        worst.tol
                    );
                    return fail(work, Status::NotConverged, m, &theta);
                }
                if theta_tail <= theta_tol && interpolable(&mut ws, nodes.weights(), theta_tail, theta_tol, opts) {
                    // θ holds: only the figures' grid is refined, without Newton's iterations.
                    if cancel() {
                        return fail(work, Status::NotConverged, "interrupted".into(), &theta);
                    }
                    n_quad = finer;
                    continue;
                }
                // Refine: the current solution, interpolated, starts Newton on the finer grid.
                theta = ws.fft.refine(&theta, finer);
                ws.give_back();
                (n, n_quad) = (finer, finer);
                continue 'grids;
            }
            // With samples, θ to what their power asks too: Newton again on this grid, to
            // that tolerance (and a finer grid if θ's spectrum then says so).
            let points = (0..n_quad).map(|j| (at.strokes[j].0, fine[j], rates[j]));
            match opts.sampled_power_tolerance(swimmer, points, newton_error.max(theta_tail), ROUND_OFF_ULPS, 0.0) {
                Ok(None) => {}
                Ok(Some(tol)) if samples_asked < MAX_SAMPLES_ASKED => {
                    samples_asked += 1;
                    samples_tol = tol;
                    ws.give_back();
                    continue 'grids;
                }
                Ok(Some(tol)) => {
                    let m = format!(
                        "θ's error {:.1e} is above the {:.1e} the sampled power needs with {n} points",
                        newton_error.max(theta_tail),
                        2.0 * tol
                    );
                    return fail(work, Status::NotConverged, m, &theta);
                }
                Err(m) => return fail(work, Status::NotConverged, m, &theta),
            }
            ws.give_back();
            // The cycle is defined up to whole turns: report the one within half a turn of the
            // stroke's equilibrium, as shooting does.
            let turned = normalise_theta(theta0, stroke) - theta0;
            if turned != 0.0 {
                fine.iter_mut().for_each(|v| *v += turned);
            }
            let totals = Totals { theta0: fine[0], residual: newton_error.max(theta_tail), ..totals };
            let samples = sample(swimmer, stroke, &map, &at.weights, &fine, &rates, &totals, opts.samples, cancel);
            let c = LimitCycle::from_totals(swimmer, totals, samples, Integrator::Collocation, work);
            if totals.log_mu >= 0.0 {
                let m = format!("the periodic solution found is not stable (ln μ = {:e} >= 0)", totals.log_mu);
                return c.reject(Status::Unstable, m);
            }
            return c;
        }
    }
}

/// Whether θ, resolved on its collocation grid (`theta_tail` ≤ `theta_tol`), may stand
/// interpolated on a finer grid of the figures' quadratures: its interpolant right there to
/// `THETA_SHARE` of its tolerance, times the stiffest rate ∂C_θ/∂θ, which carries an error in
/// θ into θ̇ and so into the rates (the nodes' own θ̇ is collocated, the interpolant's between
/// them is not); and the collocated right-hand side resolved on the grid (∂C_θ/∂θ's spectrum,
/// to the tolerance of ln μ, as the figures' checks ask of it), since what the grid misses of
/// it aliases into every mode of θ. From Newton's last ∂C_θ/∂θ (`ws.diag`, in τ), a step
/// within tolerance before θ.
fn interpolable(ws: &mut Workspace, weights: &[f64], theta_tail: f64, theta_tol: f64, opts: &CycleOptions) -> bool {
    let (rtol, atol) = (opts.integration.rtol, opts.integration.atol);
    let stiffest = ws.diag.iter().zip(weights).fold(1.0f64, |m, (d, w)| m.max((d / w).abs()));
    let log_mu = TAU / ws.diag.len() as f64 * ws.diag.iter().sum::<f64>();
    let rate_tail = tail(&ws.fft.amplitudes(&ws.diag), ws.diag.len());
    theta_tail * stiffest <= THETA_SHARE * theta_tol && rate_tail <= (rtol * log_mu.abs() + atol) / TAU
}

/// The buffers of one grid size (the FFTs, GMRES and Newton's vectors), kept per thread and
/// reused by every cycle that thread solves on a grid of that size: each use overwrites them
/// before reading, so results do not depend on what ran before (or on the thread).
struct Workspace {
    fft: Spectral,
    krylov: Gmres,
    residual: Vec<f64>,
    diag: Vec<f64>,
    centred: Vec<f64>,
    step: Vec<f64>,
}

thread_local! {
    static WORKSPACES: RefCell<Vec<Workspace>> = const { RefCell::new(Vec::new()) };
}

/// At most this many grid sizes' buffers are kept per thread.
const WORKSPACES_KEPT: usize = 16;

impl Workspace {
    fn take(n: usize) -> Self {
        let kept = WORKSPACES.with(|w| {
            let mut w = w.borrow_mut();
            w.iter().position(|x| x.fft.n == n).map(|i| w.swap_remove(i))
        });
        kept.unwrap_or_else(|| Workspace {
            fft: Spectral::new(n),
            krylov: Gmres::new(n),
            residual: vec![0.0; n],
            diag: vec![0.0; n],
            centred: vec![0.0; n],
            step: vec![0.0; n],
        })
    }

    fn give_back(self) {
        WORKSPACES.with(|w| {
            let mut w = w.borrow_mut();
            if w.len() == WORKSPACES_KEPT {
                w.remove(0);
            }
            w.push(self);
        });
    }
}

/// The nodes τ_j = 2π j/N, their weights φ'(τ_j) (`TimeMap`; t_j = τ_j and weight one
/// without a map), α, α̇ and the gain φ' γ k(α) of φ' C_θ = φ' γ k(α) sin(α/2 - θ) at them:
/// all of the collocated right-hand side that does not depend on θ, shared by every Newton
/// iteration on the grid. What does not depend on γ either (`StrokeNodes`) is shared by every
/// γ the thread solves the stroke at (a map's row).
struct Nodes {
    stroke: Rc<StrokeNodes>,
    gain: Vec<f64>,
}

impl Nodes {
    fn new(swimmer: &Swimmer, stroke: &Stroke, map: &TimeMap, n: usize) -> Self {
        let at = StrokeNodes::kept(swimmer, stroke, map, n);
        // (φ' γ) k(α), in the order the products were always taken.
        let gain = at.weights.iter().zip(&at.terms).map(|(w, t)| w * swimmer.gamma * t.k()).collect();
        Nodes { stroke: at, gain }
    }

    fn weights(&self) -> &[f64] {
        &self.stroke.weights
    }

    /// φ' C_θ and φ' ∂C_θ/∂θ at node j (`Swimmer::buoyant_rotation`'s, times the weight).
    #[inline]
    fn buoyant_rotation(&self, j: usize, theta: f64) -> (f64, f64) {
        let (s, c) = sin_cos(self.stroke.half_alpha[j] - theta);
        (self.gain[j] * s, -self.gain[j] * c)
    }
}

/// A grid's times and weights, (α, α̇), α/2 and the rates' terms of α (`Swimmer::alpha_terms`,
/// k(α) among them) at its nodes: what depends on the stroke, the grid (N and the time map)
/// and the swimmer's coefficients, not on γ or θ.
struct StrokeNodes {
    times: Vec<f64>,
    weights: Vec<f64>,
    strokes: Vec<(f64, f64)>,
    half_alpha: Vec<f64>,
    terms: Vec<AlphaTerms>,
}

thread_local! {
    /// The last `STROKE_NODES_KEPT` grids' `StrokeNodes` this thread computed, by
    /// `StrokeNodes::key`.
    static STROKE_NODES: Kept<Vec<u64>, Rc<StrokeNodes>> = const { RefCell::new(Vec::new()) };
}

/// Grids kept per thread: a stroke's refinements (32 → 40 → 48 → ... over a row's γ) fit.
const STROKE_NODES_KEPT: usize = 8;

impl StrokeNodes {
    /// The stroke, N, the time map and the coefficients (drag ratio, kinematics), as bits.
    fn key(swimmer: &Swimmer, stroke: &Stroke, map: &TimeMap, n: usize) -> Vec<u64> {
        let mut key = vec![n as u64, swimmer.drag_ratio.to_bits()];
        match swimmer.kinematics {
            Kinematics::ClosedForm => key.push(0),
            Kinematics::RftSolve => key.push(1),
            // Tables live for the process (`&'static`): one address, one table.
            Kinematics::Table(t) => key.extend([2, t as *const _ as usize as u64]),
        }
        match stroke {
            Stroke::Sinusoid { alpha0 } => key.extend([0, alpha0.to_bits()]),
            Stroke::Fourier { c0, a, b, .. } => {
                key.extend([1, a.len() as u64, c0.to_bits()]);
                key.extend(a.iter().chain(b).map(|v| v.to_bits()));
            }
        }
        map.push_key(&mut key);
        key
    }

    /// The kept entry for this grid, or a new one (`kept`): every other node of a kept grid of
    /// 2N points where there is one (Newton's first step on half the first grid), the same to
    /// the bit (τ_j = 2π j/N and 2π (2j)/(2N) round alike), without evaluating the stroke and the
    /// coefficients again.
    fn kept(swimmer: &Swimmer, stroke: &Stroke, map: &TimeMap, n: usize) -> Rc<Self> {
        kept(&STROKE_NODES, STROKE_NODES_KEPT, Self::key(swimmer, stroke, map, n), || {
            Rc::new(match peek(&STROKE_NODES, &Self::key(swimmer, stroke, map, 2 * n)) {
                Some(fine) => fine.every_other(),
                None => Self::compute(swimmer, stroke, map, n),
            })
        })
    }

    fn every_other(&self) -> Self {
        fn halve<T: Copy>(v: &[T]) -> Vec<T> {
            v.iter().step_by(2).copied().collect()
        }
        StrokeNodes {
            times: halve(&self.times),
            weights: halve(&self.weights),
            strokes: halve(&self.strokes),
            half_alpha: halve(&self.half_alpha),
            terms: halve(&self.terms),
        }
    }

    fn compute(swimmer: &Swimmer, stroke: &Stroke, map: &TimeMap, n: usize) -> Self {
        let (times, weights): (Vec<f64>, Vec<f64>) = (0..n).map(|j| map.at(TAU * j as f64 / n as f64)).unzip();
        let strokes: Vec<(f64, f64)> = times.iter().map(|&t| stroke.eval(t)).collect();
        let half_alpha = strokes.iter().map(|s| 0.5 * s.0).collect();
        let terms = strokes.iter().map(|s| swimmer.alpha_terms(s.0)).collect();
        StrokeNodes { times, weights, strokes, half_alpha, terms }
    }
}

/// The relative residual GMRES reaches is GMRES_ACCURACY / κ, κ ≈ (N/2 + max|∂C_θ/∂θ|)/|c̄|
/// the condition of Newton's matrix (within [GMRES_TOL_MIN, GMRES_TOL_MAX]): the step is then
/// right to a relative GMRES_ACCURACY, enough for Newton's stopping test on it; its restart
/// length and its most iterations per solve.
const GMRES_ACCURACY: f64 = 1e-3;
const GMRES_TOL_MIN: f64 = 1e-13;
const GMRES_TOL_MAX: f64 = 1e-4;
/// The first step from the linearised cycle needs no accurate solve (Eisenstat & Walker 1996):
/// the relative residual there.
const GMRES_TOL_LOOSE: f64 = 1e-2;
const GMRES_RESTART: usize = 40;
const GMRES_MAX: usize = 160;

/// Restarted GMRES (Saad & Schultz 1986) for Newton's matrix J = D - diag(∂C_θ/∂θ), right-
/// preconditioned by the circulant M = D - c̄ I, c̄ the mean of ∂C_θ/∂θ (ln μ / 2π: negative
/// near a stable cycle). J M^{-1} = I + diag(c̄ - ∂C_θ/∂θ) M^{-1}: the identity plus a
/// perturbation damped as 1/|k| in mode k, so few iterations resolve it; each costs two FFTs.
pub struct Gmres {
    v: Vec<Vec<f64>>,
    /// M^{-1} v_j, kept so that the solution is Σ y_j M^{-1} v_j without another solve.
    zs: Vec<Vec<f64>>,
    h: Vec<Vec<f64>>,
    restart: usize,
    rot: Vec<(f64, f64)>,
    g: Vec<f64>,
    r: Vec<f64>,
}

impl Gmres {
    pub fn new(n: usize) -> Self {
        let m = GMRES_RESTART.min(n);
        // The Krylov basis grows as needed (most solves take a few vectors).
        Gmres {
            v: vec![vec![0.0; n]; 2],
            zs: vec![vec![0.0; n]; 1],
            h: Vec::with_capacity(m),
            restart: m,
            rot: vec![(1.0, 0.0); m],
            g: vec![0.0; m + 1],
            r: vec![0.0; n],
        }
    }

    /// x with |J x - b| ≤ tol |b| (see GMRES_ACCURACY; GMRES_TOL_LOOSE if `loose`); false where it is not reached (or c̄ ≥ 0).
    pub fn solve(&mut self, fft: &mut Spectral, d: &[f64], b: &[f64], x: &mut [f64], loose: bool) -> bool {
        let n = b.len();
        let m = self.restart;
        let c = d.iter().sum::<f64>() / n as f64;
        x.iter_mut().for_each(|v| *v = 0.0);
        let bnorm = norm(b);
        if !(c < 0.0) || !bnorm.is_finite() {
            return false;
        }
        if bnorm == 0.0 {
            return true;
        }
        let big = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tight = (GMRES_ACCURACY * c.abs() / (0.5 * n as f64 + big)).clamp(GMRES_TOL_MIN, GMRES_TOL_MAX);
        let goal = if loose { tight.max(GMRES_TOL_LOOSE) } else { tight } * bnorm;
        self.r.copy_from_slice(b);
        let mut beta = bnorm;
        let mut total = 0;
        loop {
            self.v[0].iter_mut().zip(&self.r).for_each(|(v, r)| *v = r / beta);
            self.g.iter_mut().for_each(|g| *g = 0.0);
            self.g[0] = beta;
            let mut k = 0;
            let mut reached = false;
            for j in 0..m {
                // w = J M^{-1} v_j = v_j + (c̄ - d) ∘ M^{-1} v_j.
                if self.zs.len() < j + 1 {
                    self.zs.push(vec![0.0; n]);
                }
                fft.circulant_solve(c, &self.v[j], &mut self.zs[j]);
                if self.v.len() < j + 2 {
                    self.v.push(vec![0.0; n]);
                }
                if self.h.len() < j + 1 {
                    self.h.push(vec![0.0; m + 1]);
                }
                let (head, tail) = self.v.split_at_mut(j + 1);
                let w = &mut tail[0];
                for ((w, v), (d, z)) in w.iter_mut().zip(&head[j]).zip(d.iter().zip(&self.zs[j])) {
                    *w = v + (c - d) * z;
                }
                let col = &mut self.h[j];
                for (i, vi) in head.iter().enumerate() {
                    let hij = dot(w, vi);
                    col[i] = hij;
                    w.iter_mut().zip(vi).for_each(|(w, v)| *w -= hij * v);
                }
                let hn = norm(w);
                col[j + 1] = hn;
                if hn > 0.0 {
                    w.iter_mut().for_each(|w| *w /= hn);
                }
                for i in 0..j {
                    let (cs, sn) = self.rot[i];
                    let (a, b) = (col[i], col[i + 1]);
                    col[i] = cs * a + sn * b;
                    col[i + 1] = cs * b - sn * a;
                }
                let r = (col[j] * col[j] + col[j + 1] * col[j + 1]).sqrt();
                let (cs, sn) = if r == 0.0 { (1.0, 0.0) } else { (col[j] / r, col[j + 1] / r) };
                self.rot[j] = (cs, sn);
                col[j] = r;
                col[j + 1] = 0.0;
                self.g[j + 1] = -sn * self.g[j];
                self.g[j] *= cs;
                total += 1;
                k = j + 1;
                reached = self.g[j + 1].abs() <= goal;
                if reached || hn == 0.0 || total >= GMRES_MAX {
                    break;
                }
            }
            // y from the triangular system, x += M^{-1} V y = Σ y_j M^{-1} v_j.
            let mut y = vec![0.0; k];
            for i in (0..k).rev() {
                let s: f64 = (i + 1..k).map(|l| self.h[l][i] * y[l]).sum();
                if self.h[i][i] == 0.0 {
                    return false;
                }
                y[i] = (self.g[i] - s) / self.h[i][i];
            }
            for (yi, zi) in y.iter().zip(&self.zs) {
                x.iter_mut().zip(zi).for_each(|(x, z)| *x += yi * z);
            }
            // The residual estimate |g_k| is the true residual's in exact arithmetic, and with
            // the few well-conditioned iterations these solves take, to within rounding far
            // below the goal: where it meets the goal the solve ends.
            if reached {
                return true;
            }
            // Otherwise the true residual b - J x restarts the iteration.
            fft.derivative(x, &mut self.r);
            for ((r, b), (d, x)) in self.r.iter_mut().zip(b).zip(d.iter().zip(x.iter())) {
                *r = b - (*r - d * x);
            }
            beta = norm(&self.r);
            if !beta.is_finite() {
                return false;
            }
            if beta <= goal {
                return true;
            }
            if total >= GMRES_MAX {
                return false;
            }
        }
    }
}

/// Σ a_i b_i, in four interleaved partial sums (a single running sum is bound by the latency
/// of its additions, and GMRES's orthogonalisation is mostly dot products).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let mut tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    let mut acc = [0.0f64; 4];
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    tail += (acc[0] + acc[1]) + (acc[2] + acc[3]);
    tail
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// The Newton step by dense LU of D - diag(d) (O(N³)): where GMRES does not converge.
pub fn dense_step(n: usize, d: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    let mut jac = differentiation_matrix(n);
    for j in 0..n {
        jac[(j, j)] -= d[j];
    }
    jac.lu().solve(&DVector::from_column_slice(b)).map(|s| s.iter().copied().collect())
}

/// max - min of the values (θ's swing over the period), at least the smallest normal float.
fn spread(v: &[f64]) -> f64 {
    let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    (hi - lo).max(f64::MIN_POSITIVE)
}

/// Samples at `sample_times(m)` from the trigonometric interpolants of θ and of the rates.
/// At t = 0 and 2π the samples are the collocation values and the period's totals exactly.
/// Stops early (the samples so far) once `cancel` says so, asked every 4096 samples.
#[allow(clippy::too_many_arguments)]
fn sample(
    swimmer: &Swimmer,
    stroke: &Stroke,
    map: &TimeMap,
    weights: &[f64],
    theta: &[f64],
    rates: &[Rates],
    totals: &Totals,
    m: usize,
    cancel: &dyn Fn() -> bool,
) -> Samples {
    let mut s = Samples::default();
    if m == 0 {
        return s;
    }
    let theta0 = theta[0];
    let start = Heading::new(theta0);
    let mut fft = Spectral::new(theta.len());
    let th = Interpolant::new(&mut fft, &theta.iter().map(|v| v - theta0).collect::<Vec<_>>());
    // The rates in τ (times φ'), whose running integrals in τ are the positions at t = φ(τ).
    let mut col = |f: fn(&Rates) -> f64| {
        Interpolant::new(&mut fft, &rates.iter().zip(weights).map(|(r, w)| w * f(r)).collect::<Vec<_>>())
    };
    let (xc, yc, xh, yh) = (col(|r| r.centre[0]), col(|r| r.centre[1]), col(|r| r.hinge[0]), col(|r| r.hinge[1]));
    let ends = [totals.dx, totals.dy, totals.hinge_dx, totals.hinge_dy];
    for (i, t) in sample_times(m).into_iter().enumerate() {
        if i % 4096 == 4095 && cancel() {
            break;
        }
        let (alpha, alpha_dot) = stroke.eval(t);
        let (u, q) = if t == 0.0 {
            (0.0, [0.0; 4])
        } else if t == TAU {
            (0.0, ends)
        } else {
            let tau = map.inverse(t);
            (th.eval(tau).0, [xc.eval(tau).1, yc.eval(tau).1, xh.eval(tau).1, yh.eval(tau).1])
        };
        s.t.push(t);
        s.alpha.push(alpha);
        s.theta.push(theta0 + u);
        s.x.push(q[0]);
        s.y.push(q[1]);
        s.hinge_x.push(q[2]);
        s.hinge_y.push(q[3]);
        s.power.push(swimmer.rates_about(alpha, alpha_dot, start, u).power);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clustered_time_solves_strokes_through_a_tables_continuation() {
        // The sinusoid crosses the slender-body series' edge (lo = 0.61 at L/R = 20) twice, and
        // near 2π four times: collocation in the clustered time agrees with shooting, with
        // fewer than 200 points (in plain t it needed 310-380, and often did not vouch).
        let t = crate::hydrodynamics::table(crate::hydrodynamics::Model::Sbt, 20.0).unwrap();
        for (alpha0, gamma) in [(3.0, 0.5), (1.2, 4.0), (6.1, 0.3)] {
            let sw = Swimmer::with_table(gamma, t).unwrap();
            let st = Stroke::sinusoid(alpha0).unwrap();
            let crossings = st.crossings(&[t.lo, TAU - t.lo]).len();
            assert_eq!(crossings, if alpha0 > TAU - t.lo { 4 } else { 2 });
            let mut o = CycleOptions::new(1e-10, 1e-12).unwrap();
            o.integrator = Integrator::Collocation;
            let c = solve(&sw, &st, &o, &|| false);
            o.integrator = Integrator::Dopri5;
            let d = crate::shooting::solve(&sw, &st, &o, &|| false);
            assert!(c.converged() && d.converged(), "α0 {alpha0}: {} / {}", c.message, d.message);
            assert!(c.points < 200, "α0 {alpha0}: {} points", c.points);
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
            assert!((c.theta0 - d.theta0).abs() < 1e-8, "α0 {alpha0}: θ0 {} vs {}", c.theta0, d.theta0);
            let scale = d.dx.hypot(d.dy);
            assert!((c.dx - d.dx).abs() < 1e-8 * scale && (c.dy - d.dy).abs() < 1e-8 * scale, "α0 {alpha0}");
            assert!(rel(c.efficiency, d.efficiency) < 1e-7 && rel(c.work, d.work) < 1e-8, "α0 {alpha0}");
        }
    }

    #[test]
    fn integrands_alone_move_to_a_finer_grid_where_theta_is_resolved() {
        // Under slender-body theory at L/R = 100 the powers of these sinusoids need 104-128
        // points where θ is resolved on the first clustered grid (96): the figures' grid alone
        // is refined, θ interpolated onto it, and the figures still agree with shooting at rtol
        // 1e-12 within the contract at rtol 1e-8 (K = 10).
        let t = crate::hydrodynamics::table(crate::hydrodynamics::Model::Sbt, 100.0).unwrap();
        for (alpha0, gamma) in [(3.0, 0.3), (5.5, 3.0)] {
            let sw = Swimmer::with_table(gamma, t).unwrap();
            let st = Stroke::sinusoid(alpha0).unwrap();
            let mut o = CycleOptions::new(1e-8, 1e-10).unwrap();
            o.integrator = Integrator::Collocation;
            let c = solve(&sw, &st, &o, &|| false);
            let mut o = CycleOptions::new(1e-12, 1e-14).unwrap();
            o.integrator = Integrator::Dopri5;
            let d = crate::shooting::solve(&sw, &st, &o, &|| false);
            assert!(c.converged() && d.converged(), "α0 {alpha0}: {} / {}", c.message, d.message);
            assert!(c.quadrature_points > c.points, "α0 {alpha0}: {} and {}", c.points, c.quadrature_points);
            let tol = 10.0 * 1e-8;
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
            assert!((c.theta0 - d.theta0).abs() < tol, "α0 {alpha0}: θ0 {} vs {}", c.theta0, d.theta0);
            let scale = d.dx.hypot(d.dy);
            assert!((c.dx - d.dx).abs() < tol * scale && (c.dy - d.dy).abs() < tol * scale, "α0 {alpha0}");
            assert!(rel(c.work, d.work) < tol && rel(c.efficiency, d.efficiency) < tol, "α0 {alpha0}");
        }
    }

    #[test]
    fn every_other_node_of_a_grid_is_the_half_grids_node_to_the_bit() {
        // Newton's first step on half the first grid takes its nodes from the first grid's.
        let t = crate::hydrodynamics::table(crate::hydrodynamics::Model::Sbt, 20.0).unwrap();
        let clustered = TimeMap::clustered(&[0.4, 5.9].map(|t| time_map::Site { t, rate: 0.05 }));
        assert!(!clustered.is_identity());
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (sw, map) in
            [(Swimmer::new(0.7, 0.5).unwrap(), TimeMap::identity()), (Swimmer::with_table(0.7, t).unwrap(), clustered)]
        {
            let st = Stroke::sinusoid(3.0).unwrap();
            for n in [16, 24, 48] {
                let (half, fine) = (
                    StrokeNodes::compute(&sw, &st, &map, n),
                    StrokeNodes::compute(&sw, &st, &map, 2 * n).every_other(),
                );
                assert_eq!(bits(&half.times), bits(&fine.times));
                assert_eq!(bits(&half.weights), bits(&fine.weights));
                assert_eq!(bits(&half.half_alpha), bits(&fine.half_alpha));
                assert_eq!(
                    format!("{:?} {:?}", half.strokes, half.terms),
                    format!("{:?} {:?}", fine.strokes, fine.terms)
                );
            }
        }
    }

    #[test]
    fn kept_stroke_nodes_change_nothing() {
        // A point solved on a thread that has solved others (its grids kept, and other
        // strokes', drag ratios' and tables' grids beside them) is the point solved on a fresh
        // thread, to the bit; the kept entries are what computing them again gives.
        let t = crate::hydrodynamics::table(crate::hydrodynamics::Model::Sbt, 20.0).unwrap();
        let swimmers =
            [Swimmer::new(0.7, 0.5).unwrap(), Swimmer::new(0.7, 0.3).unwrap(), Swimmer::with_table(0.7, t).unwrap()];
        let strokes = [
            Stroke::sinusoid(2.0).unwrap(),
            Stroke::sinusoid(5.5).unwrap(),
            Stroke::fourier(2.0, vec![0.8], vec![0.0]).unwrap(),
        ];
        let o = CycleOptions::new(1e-9, 1e-11).unwrap();
        let cold = |sw: Swimmer, st: Stroke| std::thread::spawn(move || solve(&sw, &st, &o, &|| false)).join().unwrap();
        let mut warm = Vec::new();
        for gamma in [0.3, 3.0] {
            for sw in &swimmers {
                for st in &strokes {
                    let sw = Swimmer { gamma, ..*sw };
                    warm.push((sw, st.clone(), solve(&sw, st, &o, &|| false)));
                }
            }
        }
        for (sw, st, c) in warm {
            assert!(c.converged(), "{st:?}: {}", c.message);
            let fresh = cold(sw, st.clone());
            assert_eq!(format!("{c:?}"), format!("{fresh:?}"), "{st:?} at γ {}", sw.gamma);
        }
        // Keys tell apart what the nodes depend on.
        let m = TimeMap::identity();
        let k = |sw: &Swimmer, st: &Stroke, n| StrokeNodes::key(sw, st, &m, n);
        assert_ne!(k(&swimmers[0], &strokes[0], 32), k(&swimmers[1], &strokes[0], 32));
        assert_ne!(k(&swimmers[0], &strokes[0], 32), k(&swimmers[2], &strokes[0], 32));
        assert_ne!(k(&swimmers[0], &strokes[0], 32), k(&swimmers[0], &strokes[0], 40));
        assert_ne!(k(&swimmers[0], &strokes[0], 32), k(&swimmers[0], &strokes[1], 32));
        assert_ne!(
            k(&swimmers[0], &strokes[2], 32),
            k(&swimmers[0], &Stroke::fourier(2.0, vec![0.0], vec![0.8]).unwrap(), 32)
        );
        let clustered = TimeMap::clustered(&[1.0, 4.0].map(|t| time_map::Site { t, rate: 0.1 }));
        assert!(!clustered.is_identity());
        assert_ne!(k(&swimmers[0], &strokes[0], 32), StrokeNodes::key(&swimmers[0], &strokes[0], &clustered, 32));
        assert_eq!(k(&Swimmer { gamma: 9.0, ..swimmers[0] }, &strokes[0], 32), k(&swimmers[0], &strokes[0], 32));
    }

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
        let y: Vec<f64> = (0..n)
            .map(|j| 1.0 + (TAU * j as f64 / n as f64).cos() * 0.5 + (3.0 * TAU * j as f64 / n as f64).sin())
            .collect();
        let mut fft = Spectral::new(n);
        let p = Interpolant::new(&mut fft, &y);
        for t in [0.0, 0.3, 1.7, 4.0, TAU] {
            let (v, i) = p.eval(t);
            assert!((v - (1.0 + 0.5 * t.cos() + (3.0 * t).sin())).abs() < 1e-13);
            let exact = t + 0.5 * t.sin() + (1.0 - (3.0 * t).cos()) / 3.0;
            assert!((i - exact).abs() < 1e-13, "{t}: {i} vs {exact}");
        }
        assert!(tail(&fft.amplitudes(&y), n) < 1e-14);
    }

    /// A smooth periodic test function with every mode (including Nyquist) present.
    fn wavy(n: usize) -> Vec<f64> {
        (0..n).map(|j| (TAU * j as f64 / n as f64).sin().exp() + 0.3 * if j % 2 == 0 { 1.0 } else { -1.0 }).collect()
    }

    #[test]
    fn fft_derivative_is_the_dense_matrix() {
        for n in [16, 40, 64, 120] {
            let y = wavy(n);
            let dense = differentiation_matrix(n) * DVector::from_column_slice(&y);
            let mut out = vec![0.0; n];
            Spectral::new(n).derivative(&y, &mut out);
            for j in 0..n {
                assert!((out[j] - dense[j]).abs() < 1e-12 * n as f64, "{n} {j}: {} vs {}", out[j], dense[j]);
            }
        }
    }

    #[test]
    fn collocated_rate_cancels_an_error_in_y_that_the_slope_carries_into_f() {
        // y' = c y + g: y_k = g_k / (ik - c) for g = cos t + 0.3 sin 3t, and y' = c y + g.
        let (n, c) = (64, -50.0);
        let t: Vec<f64> = (0..n).map(|j| TAU * j as f64 / n as f64).collect();
        let mode = |k: f64, a: f64, b: f64, t: f64| {
            // Re[(a - ib) e^{ikt} / (ik - c)]: the periodic response to a cos kt + b sin kt.
            let z = Complex::new(a, -b) * Complex::new(0.0, k * t).exp() / Complex::new(-c, k);
            z.re
        };
        let y: Vec<f64> = t.iter().map(|&t| mode(1.0, 1.0, 0.0, t) + mode(3.0, 0.0, 0.3, t)).collect();
        let exact: Vec<f64> = y.iter().zip(&t).map(|(y, &t)| c * y + t.cos() + 0.3 * (3.0 * t).sin()).collect();
        // An error δ in y (as round-off or an unfinished Newton leaves), and f evaluated there.
        let off: Vec<f64> = y.iter().enumerate().map(|(j, y)| y + 1e-6 * ((j * j % 7) as f64 - 3.0)).collect();
        let f: Vec<f64> = off.iter().zip(&t).map(|(y, &t)| c * y + t.cos() + 0.3 * (3.0 * t).sin()).collect();
        let mut fft = Spectral::new(n);
        let (mut rate, mut dy) = (vec![0.0; n], vec![0.0; n]);
        fft.collocated_rate(&off, &f, c, &mut rate);
        fft.derivative(&off, &mut dy);
        let worst = |v: &[f64]| v.iter().zip(&exact).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(worst(&rate) < 1e-13, "{}", worst(&rate));
        // Either alone carries δ: f times |c|, D y times the modes.
        assert!(worst(&f) > 1e-5 && worst(&dy) > 1e-6, "{} {}", worst(&f), worst(&dy));
        // And where y solves it, the rate is D y = f.
        fft.collocated_rate(&y, &exact, c, &mut rate);
        assert!(worst(&rate) < 1e-13);
    }

    #[test]
    fn refinement_is_the_trigonometric_interpolant() {
        // The Nyquist mode splits evenly: the interpolant of (-1)^j on N points is cos(N t/2).
        let (n, m) = (24, 40);
        let y = wavy(n);
        let mut fft = Spectral::new(n);
        let p = Interpolant::new(&mut fft, &y);
        let fine = fft.refine(&y, m);
        for (j, v) in fine.iter().enumerate() {
            assert!((v - p.eval(TAU * j as f64 / m as f64).0).abs() < 1e-13, "{j}");
        }
    }

    #[test]
    fn gmres_step_is_the_dense_solve() {
        // Newton's matrix of a stiff and of a mild problem, against dense LU.
        for (n, gain) in [(32, 0.05), (64, 3.0), (128, 60.0)] {
            let d: Vec<f64> = (0..n).map(|j| -gain * (1.5 + (TAU * j as f64 / n as f64).sin())).collect();
            let b = wavy(n);
            let mut x = vec![0.0; n];
            let mut fft = Spectral::new(n);
            assert!(Gmres::new(n).solve(&mut fft, &d, &b, &mut x, false), "{n} {gain}");
            let exact = dense_step(n, &d, &b).unwrap();
            let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for j in 0..n {
                assert!((x[j] - exact[j]).abs() < GMRES_ACCURACY * scale, "{n} {gain} {j}: {} vs {}", x[j], exact[j]);
            }
        }
        // Where c̄ ≥ 0 (no stable cycle near) it gives way to the dense solve.
        assert!(!Gmres::new(8).solve(&mut Spectral::new(8), &[1.0; 8], &[1.0; 8], &mut [0.0; 8], false));
    }
}
