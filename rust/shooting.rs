//! Shooting: the limit cycle as the fixed point of the period map θ(0) ↦ θ(2π), found by
//! Newton's method with the Dormand-Prince 5(4) time integration (docs/model.md, "Limit
//! cycle"). The derivative of the map is the Floquet multiplier μ, from ln μ = ∫ ∂C_θ/∂θ dt
//! (the variational equation integrated in logarithmic form: no underflow at large γ).
//!
//! θ is carried as θ(t) = θ0 + Θ(t) + σ w, with Θ(t) = θ_lin(t) - θ_lin(0) the swing of the
//! linearised cycle (Eq. 7) and w(0) = 0 the nonlinear rest in units of σ, so the
//! integrator's relative tolerance applies to what the linear theory does not already know.
//! That is what both limits need: where θ hardly moves (tiny γ or α0) its swing is all the
//! net displacement is made of, and the period map's slope 1 - μ is tiny, so Newton's error
//! in θ0, about |F| / (1 - μ), is only small if F = θ(2π) - θ0 = σ w(2π) is accurate relative
//! to the swing; where θ follows α/2 closely (large γ) the buoyant couple and the power it
//! dissipates are set by the small lag α/2 - θ, which must be accurate relative to itself.

use std::cell::{Cell, OnceCell};
use std::f64::consts::TAU;

use nalgebra::SVector;

use crate::cycle::{
    normalise_theta, sample_times, CycleOptions, Integrator, LimitCycle, Samples, Status, Totals, Work,
};
use crate::linearised;
use crate::model::{Heading, Rates, Swimmer};
use crate::stepper::{integrate, integrate_through_cancellable, Failure, Options, Solution, Stats, System};
use crate::stroke::Stroke;

/// θ = θ0 + Θ(t) + σ w over one period (see the module doc): the frame both systems share.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    pub swimmer: &'a Swimmer,
    pub stroke: &'a Stroke,
    pub sigma: f64,
    /// Whether Θ rides along (off for `trajectory`, which integrates θ itself).
    pub linear: bool,
    /// θ0 with its sine and cosine.
    pub start: Heading,
    /// The stroke and the linearised swing Θ.
    swing: linearised::Swing<'a>,
    /// w's rate round-off per unit time (`with_rotation_bound`; none until given).
    w_rate_round_off: f64,
    /// α_max/2 + |θ0| + the swing: a bound on the lag's terms (`with_rotation_bound`).
    lag_scale: f64,
    /// The times a step lands on (`kinks`; none until given).
    kinks: &'a [f64],
}

impl<'a> Frame<'a> {
    pub fn new(swimmer: &'a Swimmer, stroke: &'a Stroke, theta0: f64, sigma: f64, linear: bool) -> Self {
        Frame {
            swimmer,
            stroke,
            sigma,
            linear,
            start: Heading::new(theta0),
            swing: linearised::Swing::new(swimmer, stroke),
            w_rate_round_off: 0.0,
            lag_scale: 0.0,
            kinks: &[],
        }
    }

    /// The frame whose integrations land a step on each of `kinks` (`kinks(swimmer, stroke)`).
    pub fn landing_on(mut self, kinks: &'a [f64]) -> Self {
        self.kinks = kinks;
        self
    }

    /// α, α̇, θ - θ0 at t given w, and Θ'(t) (what w's equation subtracts).
    #[inline]
    fn at(&self, t: f64, w: f64) -> (f64, f64, f64, f64) {
        if !self.linear {
            let (alpha, alpha_dot) = self.stroke.eval(t);
            return (alpha, alpha_dot, self.sigma * w, 0.0);
        }
        let (alpha, alpha_dot, big, dbig) = self.swing.at(t);
        (alpha, alpha_dot, big + self.sigma * w, dbig)
    }

    /// θ - θ0 at t given w.
    #[inline]
    fn swing(&self, t: f64, w: f64) -> f64 {
        self.at(t, w).2
    }

    /// The frame with w held to its rate's round-off (`rate_round_off`), which `rotation_bound`,
    /// a bound on the buoyant rotation rate, sets: what shooting runs an integration again with
    /// after it failed without (`run_floored`).
    pub fn with_rotation_bound(mut self, bound: f64) -> Self {
        let (_, hi) = self.stroke.range();
        self.lag_scale = 0.5 * hi + self.start.theta.abs() + linearised::swing(self.swimmer, self.stroke);
        self.w_rate_round_off = W_RATE_ROUND_OFF_ULPS * f64::EPSILON * self.lag_scale * bound / self.sigma;
        self
    }

    /// What holding w to its rate's round-off (rather than to an atol below it) may leave in
    /// θ: `THETA_FLOOR_FACTOR` × `W_RATE_ROUND_OFF_ULPS`·ε·(α_max/2 + |θ0| + the swing), where
    /// that floor is above `atol` over a step of up to 2π; 0 where it is not.
    pub fn theta_floor(&self, atol: f64) -> f64 {
        if atol >= TAU * self.w_rate_round_off {
            return 0.0;
        }
        THETA_FLOOR_FACTOR * W_RATE_ROUND_OFF_ULPS * f64::EPSILON * self.lag_scale
    }

    /// The state's rate round-off (`System::rate_round_off`), w's in component `ix::U` (0):
    /// w's rate is (C_θ - Θ')/σ, and C_θ = γ k sin(α/2 - θ) carries the round-off of the lag,
    /// a few ε(α/2 + |θ|), times γ k. Without it an atol far below rtol can never be met where
    /// w passes through zero at large γ: the step shrinks until it is too small.
    fn rate_round_off<const N: usize>(&self) -> SVector<f64, N> {
        let mut r = SVector::<f64, N>::zeros();
        r[ix::U] = self.w_rate_round_off;
        r
    }
}

/// The rate round-off w is held to, in ε (α_max/2 + |θ0| + the swing) max γk / σ
/// (`Frame::with_rotation_bound`; the bound is pessimistic, the rate's actual round-off a few
/// to ten times below it), so that what the floor lets through stays near what that round-off
/// does to θ anyway. At 0.1 (and 0.03) every one of 40 sinusoids with γ from 10 to 1000 and α0
/// from 1e-4 to 3 converges at atol 1e-300, none of which did before; at 0.01, 38, and at
/// 0.003, 3. The sampled power's error at tiny α0 and large γ, where it needs θ to its
/// round-off, grows with it: 3.5, 6 and 30 × its tolerance at 0.1, 0.5 and 2 (α0 = 1e-3,
/// γ = 900, rtol 1e-12).
pub const W_RATE_ROUND_OFF_ULPS: f64 = 0.1;

/// θ's error from that floor, in `W_RATE_ROUND_OFF_ULPS`·ε·(α_max/2 + |θ0| + the swing)
/// (`Frame::theta_floor`): measured at up to ~10 (the case above); at 16 an independent
/// search of the refusal's edge found the sampled power vouched for at 10.5 and 11.3 × its
/// tolerance (α0 = 3.1e-4, γ ≈ 267, drag ratio 0.002, rtol 1.7e-13, atol 1e-22: θ off by
/// 2.4e-19 where 2.1e-19 was counted), so three times that.
pub const THETA_FLOOR_FACTOR: f64 = 48.0;

/// The largest buoyant rotation rate γ k(α) over the stroke (on 33 of its times), for
/// `Frame::with_rotation_bound`.
pub fn rotation_bound(swimmer: &Swimmer, stroke: &Stroke) -> f64 {
    (0..=32).map(|i| swimmer.rotation_gain(stroke.eval(TAU * i as f64 / 32.0).0)).fold(0.0, f64::max) * swimmer.gamma
}

/// The times in (0, 2π) where the stroke crosses a table's series edge (α = lo or 2π - lo),
/// where the coefficients are joined to their continuation only to the third derivative
/// (`hydrodynamics`): a Dormand-Prince step across one can miss its own error (an independent
/// check found the sampled centre of rotation at 12 × its tolerance after the two crossings
/// around α = 0 at L/R = 10⁴, rtol 1e-12), so every period lands a step on each. None for
/// the closed forms and the RFT solve.
pub fn kinks(swimmer: &Swimmer, stroke: &Stroke) -> Vec<f64> {
    let Some(lo) = swimmer.series_edge() else { return Vec::new() };
    stroke.crossings(&[lo, TAU - lo]).into_iter().filter(|&t| t > 0.0 && t < TAU).collect()
}

/// One period of w with ln μ: what Newton's iterations carry (state (w, ln μ)).
pub struct PeriodMap<'a>(pub Frame<'a>);

impl System<2> for PeriodMap<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, 2>) -> SVector<f64, 2> {
        let f = &self.0;
        let (alpha, _, u, du) = f.at(t, y[0]);
        let (c, dc) = f.swimmer.buoyant_rotation(alpha, f.start.theta + u);
        SVector::<f64, 2>::new((c - du) / f.sigma, dc)
    }

    fn rate_round_off(&self) -> SVector<f64, 2> {
        self.0.rate_round_off()
    }

    fn kinks(&self) -> &[f64] {
        self.0.kinks
    }
}

/// The final period: (w, ln μ) and the quadratures of Eq. 3 and 5, in the layout of `ix`;
/// 8 components, or 12 with the plain positions that samples need.
pub struct FullPeriod<'a>(pub Frame<'a>);

/// Indices into the state of `FullPeriod`.
pub mod ix {
    pub const U: usize = 0;
    pub const LOG_MU: usize = 1;
    /// The net displacement of the centre of rotation (x', y') and of the hinge (`Rates::centre_net`).
    pub const XC: usize = 2;
    pub const YC: usize = 3;
    pub const XH: usize = 4;
    pub const YH: usize = 5;
    pub const WORK: usize = 6;
    pub const HINGE_WORK: usize = 7;
    /// With samples only: the positions x', y' and the hinge's.
    pub const X: usize = 8;
    pub const Y: usize = 9;
    pub const HX: usize = 10;
    pub const HY: usize = 11;
}

impl FullPeriod<'_> {
    /// θ - θ0 at t, for the samples.
    pub fn swing(&self, t: f64, w: f64) -> f64 {
        self.0.swing(t, w)
    }

    #[inline]
    fn head(&self, t: f64, w: f64) -> ([f64; 8], Rates) {
        let f = &self.0;
        let (alpha, alpha_dot, u, du) = f.at(t, w);
        let r = f.swimmer.rates_about(alpha, alpha_dot, f.start, u);
        (
            [
                (r.theta_dot - du) / f.sigma,
                r.theta_dot_theta,
                r.centre_net[0],
                r.centre_net[1],
                r.hinge_net[0],
                r.hinge_net[1],
                r.power,
                r.hinge_power,
            ],
            r,
        )
    }
}

impl System<8> for FullPeriod<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, 8>) -> SVector<f64, 8> {
        SVector::<f64, 8>::from(self.head(t, y[ix::U]).0)
    }

    fn rate_round_off(&self) -> SVector<f64, 8> {
        self.0.rate_round_off()
    }

    fn kinks(&self) -> &[f64] {
        self.0.kinks
    }
}

impl System<12> for FullPeriod<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, 12>) -> SVector<f64, 12> {
        let (h, r) = self.head(t, y[ix::U]);
        SVector::<f64, 12>::from([
            h[0],
            h[1],
            h[2],
            h[3],
            h[4],
            h[5],
            h[6],
            h[7],
            r.centre[0],
            r.centre[1],
            r.hinge[0],
            r.hinge[1],
        ])
    }

    fn rate_round_off(&self) -> SVector<f64, 12> {
        self.0.rate_round_off()
    }

    fn kinks(&self) -> &[f64] {
        self.0.kinks
    }
}

/// Newton's method on the period map F(θ0) = θ(2π; θ0) - θ0, F' = μ - 1, with its
/// safeguards: a fixed-point step where Newton would step badly (μ near or above one, or a
/// step over a radian), a push off an unstable cycle (buoyant arm down), θ0 kept within half
/// a turn of the stroke's equilibrium. The error estimate of θ0 is the Newton step
/// |F| / (1 - μ), conditioning included. The θ-only system carries the iterations until θ0
/// is expected to close the cycle (Newton converges quadratically, |F_next| ≈ c s² for a step
/// s, with c learnt on the way); then `full_next` asks for the full system's period, which is
/// both the last check and the result. Independent of the integrator (the benches drive it
/// with `ode_solvers`).
#[derive(Debug, Clone)]
pub struct PeriodNewton {
    /// Where the next period starts.
    pub theta0: f64,
    /// Whether the next period should be the full system's.
    pub full_next: bool,
    /// The error estimate of the θ0 of the last period taken.
    pub error: f64,
    curvature: f64,
    last_step: Option<f64>,
    kicks: usize,
    /// What the sampled power asks of θ0 (`tighten`), beyond its own tolerance.
    samples_tol: f64,
    /// The Newton step of the last full period that closed the cycle (not taken).
    closing_step: f64,
}

impl PeriodNewton {
    pub fn new(theta0: f64, stroke: &Stroke) -> Self {
        PeriodNewton {
            theta0: normalise_theta(theta0, stroke),
            full_next: false,
            error: f64::INFINITY,
            curvature: 10.0,
            last_step: None,
            kicks: 0,
            samples_tol: f64::INFINITY,
            closing_step: 0.0,
        }
    }

    /// Takes F = θ(2π) - θ0 and ln μ of the period that started at `theta0` (run with the full
    /// system if `full`); returns true when that period closes the cycle, else moves `theta0`.
    pub fn update(&mut self, f: f64, log_mu: f64, full: bool, opts: &CycleOptions, stroke: &Stroke) -> bool {
        let stable = log_mu < 0.0;
        let one_minus_mu = -log_mu.exp_m1();
        let newton = if stable { f / one_minus_mu } else { f64::INFINITY };
        self.error = newton.abs();
        if let Some(s) = self.last_step.filter(|s| *s != 0.0) {
            self.curvature = (f.abs() / (s * s)).clamp(1e-3, 1e3);
        }
        self.last_step = None;
        let tol = opts.theta_tolerance(self.theta0).min(self.samples_tol);
        if stable && newton.abs() <= tol {
            if full {
                self.closing_step = newton;
                return true;
            }
            self.theta0 += newton;
            self.full_next = true;
            return false;
        }
        self.full_next = false;
        if newton.abs() <= 1.0 {
            self.theta0 += newton;
            self.last_step = Some(newton);
            self.full_next = self.curvature * newton * newton <= 0.01 * tol * one_minus_mu;
        } else if !stable && f.abs() < 0.1 && self.kicks < 3 {
            // Near an unstable cycle (buoyant arm down): push off it and let the flow carry.
            self.theta0 += 0.5;
            self.kicks += 1;
        } else {
            self.theta0 += f;
        }
        self.theta0 = normalise_theta(self.theta0, stroke);
        false
    }

    /// Asks θ0 to `tol` as well (`CycleOptions::sampled_power_tolerance`) after a full period
    /// closed the cycle to θ0's own tolerance: θ0 takes the step that period gave, and the next
    /// period is a full one again.
    pub fn tighten(&mut self, tol: f64) {
        self.samples_tol = tol;
        self.theta0 += self.closing_step;
        self.full_next = true;
    }
}

/// The tolerance factor of the final period: its quadratures (Δx', Δy', the work) add up the
/// local errors of every step with nothing to damp them, and its samples are step ends; at a
/// tenth of the tolerance they stay within the contract's K (measured by benches/accuracy.py).
pub const FINAL_TIGHTENING: f64 = 0.1;

/// How much looser the first Newton period is when it starts from the linearised cycle
/// (inexact Newton): its F only has to be accurate relative to the linear guess's error, far
/// above the tolerance, to give a step that the tight periods after it refine; θ0 and every
/// figure still come from, and are certified by, the periods at the full tolerance. A quarter
/// of the steps of a tight period at rtol 1e-8 (the 25 points of benches/vs_peers.py: 25%
/// fewer evaluations, the same periods and the same answers).
pub const FIRST_LOOSENING: f64 = 1e3;

/// The loosest relative tolerance the first period is given.
pub const LOOSEST_FIRST_RTOL: f64 = 1e-5;

/// The options of the first period from the linearised guess: `FIRST_LOOSENING` times looser,
/// at most `LOOSEST_FIRST_RTOL`, with no first step to carry; `None` (a tight first period)
/// when that would loosen by less than 100 (at rtol above 1e-7), where the rough period would
/// save less than it can cost (the period after it is never the last).
fn loosened(o: &Options) -> Option<Options> {
    let factor = FIRST_LOOSENING.min(LOOSEST_FIRST_RTOL / o.rtol);
    (factor >= 100.0).then_some(Options { rtol: o.rtol * factor, atol: o.atol * factor, first_step: None, ..*o })
}

/// The scale σ of what the linear theory leaves of θ's swing: at most the swing itself, and
/// at most 1/κ (the lag α/2 - θ at large γ); at most a radian.
pub fn rest_scale(swimmer: &Swimmer, stroke: &Stroke) -> f64 {
    let kappa = linearised::KAPPA_PER_GAMMA * swimmer.gamma;
    linearised::swing(swimmer, stroke).min(1.0 / kappa).min(1.0)
}

/// How one period of a system is integrated, from the zero state over [0, 2π]: the crate's
/// Dormand-Prince (`Dopri5`) or, for comparison, another integrator (the benches drive
/// `solve_with` with ode_solvers' Dopri5, so both run the same Newton driver).
pub trait PeriodIntegrator {
    fn period<const N: usize, S: System<N>>(&self, sys: &S, o: &Options) -> Solution<N>;
}

/// The crate's own Dormand-Prince 5(4) (`stepper`).
pub struct Dopri5;

impl PeriodIntegrator for Dopri5 {
    fn period<const N: usize, S: System<N>>(&self, sys: &S, o: &Options) -> Solution<N> {
        integrate(sys, 0.0, SVector::<f64, N>::zeros(), TAU, o, |_| {})
    }
}

/// The final period from θ0, in the layout of `ix` (the first 8), and the samples at `times`,
/// each the end of a step of the crate's own integrator (skipped once `cancel` says so).
fn final_period<P: PeriodIntegrator>(
    integ: &P,
    frame: Frame<'_>,
    o: &Options,
    times: &[f64],
    cancel: &dyn Fn() -> bool,
) -> ([f64; 8], Samples, Stats, Option<Failure>) {
    let (swimmer, stroke, theta0) = (frame.swimmer, frame.stroke, frame.start.theta);
    let sys = FullPeriod(frame);
    if times.is_empty() {
        let sol: Solution<8> = integ.period(&sys, o);
        return (sol.y.into(), Samples::default(), sol.stats, sol.failure);
    }
    let mut s = Samples::default();
    let n = times.len();
    let mut record = |t: f64, y: &SVector<f64, 12>| {
        let (alpha, alpha_dot) = stroke.eval(t);
        let u = sys.swing(t, y[ix::U]);
        s.t.push(t);
        s.alpha.push(alpha);
        s.theta.push(theta0 + u);
        s.x.push(y[ix::X]);
        s.y.push(y[ix::Y]);
        s.hinge_x.push(y[ix::HX]);
        s.hinge_y.push(y[ix::HY]);
        s.power.push(swimmer.rates_about(alpha, alpha_dot, frame.start, u).power);
    };
    let y0 = SVector::<f64, 12>::zeros();
    let mut next = 0;
    while next < n && times[next] <= 0.0 {
        record(times[next], &y0);
        next += 1;
    }
    let stops: Vec<f64> = times.iter().copied().filter(|&t| t > 0.0 && t < TAU).chain([TAU]).collect();
    // In batches of stops, so that Ctrl-C (`cancel`) is asked between them.
    let sol = integrate_through_cancellable(&sys, 0.0, y0, &stops, o, SAMPLE_BATCH, cancel, |step| {
        while next < n && times[next] <= step.t {
            let y = if times[next] == step.t { *step.y } else { step.dense(times[next]) };
            record(times[next], &y);
            next += 1;
        }
    });
    let mut head = [0.0; 8];
    head.copy_from_slice(&sol.y.as_slice()[..8]);
    (head, s, sol.stats, sol.failure)
}

/// θ's round-off on the final period, in ε times its largest value
/// (`CycleOptions::sampled_power_tolerance`): the sampled power's error from it was measured
/// at about a quarter of (2ε·max|θ|)/wanted × its tolerance (α0 from 1 to 6.28, γ 300 and 1000,
/// rtol 1e-13 and 1e-12, against SciPy on the lag itself), so about 2.5 at the limit K = 10;
/// two independent checks found at most 2.6 over 574 and 6.0 over 1,924 converged cycles at
/// γ ≥ 10 (Fourier strokes, rtol down to 1e-13), and a third, searching the refusal's edge at
/// tiny α0 and drag ratio 0.002, 8.9 with 2ε: hence 4ε.
pub const ROUND_OFF_ULPS: f64 = 4.0;

/// Samples integrated between two looks at Ctrl-C.
pub const SAMPLE_BATCH: usize = 4096;

/// The limit cycle by shooting with Dormand-Prince. Not converged (with why) when the period
/// map does not settle within `max_periods`, an integration fails or the cycle is unstable.
pub fn solve(swimmer: &Swimmer, stroke: &Stroke, opts: &CycleOptions, cancel: &dyn Fn() -> bool) -> LimitCycle {
    solve_with(&Dopri5, swimmer, stroke, opts, cancel)
}

/// `solve` with the periods integrated by `integ` (samples always by the crate's own).
pub fn solve_with<P: PeriodIntegrator>(
    integ: &P,
    swimmer: &Swimmer,
    stroke: &Stroke,
    opts: &CycleOptions,
    cancel: &dyn Fn() -> bool,
) -> LimitCycle {
    let sigma = rest_scale(swimmer, stroke);
    // w is held to its rate's round-off (`Frame::with_rotation_bound`) from the first
    // integration that failed for want of it on: runs that never need it are unchanged.
    let floored = Cell::new(false);
    let bound = OnceCell::new();
    let kinks = kinks(swimmer, stroke);
    let frame = |theta0: f64| {
        let f = Frame::new(swimmer, stroke, theta0, sigma, true).landing_on(&kinks);
        if floored.get() {
            f.with_rotation_bound(*bound.get_or_init(|| rotation_bound(swimmer, stroke)))
        } else {
            f
        }
    };
    let failed_at = |periods: usize, f: Failure| {
        let held = if floored.get() { " (w held to its rate's round-off)" } else { "" };
        format!("integration of period {periods} failed: {f}{held}")
    };
    let mut o = opts.integration;
    let mut work = Work::default();
    let guess = opts.theta_guess.unwrap_or_else(|| linearised::theta(swimmer, stroke, 0.0));
    let mut newton = PeriodNewton::new(guess, stroke);
    let times = sample_times(opts.samples);
    let tightened = |o: &Options| Options { rtol: o.rtol * FINAL_TIGHTENING, atol: o.atol * FINAL_TIGHTENING, ..*o };
    let fail = |work: Work, status: Status, message: String, theta0: f64| {
        LimitCycle::failed(swimmer, stroke, opts.samples, Integrator::Dopri5, work, status, message, theta0)
    };
    while work.periods < opts.max_periods {
        if cancel() {
            return fail(work, Status::NotConverged, "interrupted".into(), newton.theta0);
        }
        let start = newton.theta0;
        let run_full = newton.full_next || work.periods + 1 == opts.max_periods;
        work.periods += 1;
        work.iterations += 1;
        if run_full {
            let (y, samples, _, failure) = run_floored(
                &floored,
                || final_period(integ, frame(start), &tightened(&o), &times, cancel),
                |r| r.3,
                |r| work.stats += r.2,
            );
            if let Some(f) = failure {
                return fail(work, Status::IntegrationFailed, failed_at(work.periods, f), start);
            }
            let (f, log_mu) = (sigma * y[ix::U], y[ix::LOG_MU]);
            if newton.update(f, log_mu, true, opts, stroke) {
                // With samples, θ0 to what their power asks too (the samples inside the
                // period are step ends, within the integrator's tolerance of the lag).
                let points = samples.t.iter().zip(&samples.theta).map(|(&t, &theta)| {
                    let (alpha, alpha_dot) = stroke.eval(t);
                    (alpha, theta, swimmer.rates(alpha, alpha_dot, theta))
                });
                let floor = frame(start).theta_floor(tightened(&o).atol);
                match opts.sampled_power_tolerance(swimmer, points, newton.error, ROUND_OFF_ULPS, floor) {
                    Ok(None) => return finish(swimmer, stroke, start, newton.error, &y, samples, work),
                    Ok(Some(tol)) if work.periods < opts.max_periods => {
                        newton.tighten(tol);
                        continue;
                    }
                    Ok(Some(tol)) => {
                        let m = format!(
                            "the period map did not converge in {} periods (estimated error in θ0 {:.1e} > \
                             {:.1e}, what the sampled power needs)",
                            opts.max_periods,
                            newton.error,
                            2.0 * tol
                        );
                        return fail(work, Status::NotConverged, m, start);
                    }
                    Err(m) => return fail(work, Status::NotConverged, m, start),
                }
            }
            if work.periods == opts.max_periods {
                let c = finish(swimmer, stroke, start, newton.error, &y, samples, work);
                let why = if log_mu >= 0.0 {
                    (Status::Unstable, format!("the cycle found is not stable (ln μ = {log_mu:e} >= 0)"))
                } else {
                    (Status::NotConverged, not_settled(opts, newton.error, start))
                };
                return c.reject(why.0, why.1);
            }
        } else {
            let rough = if work.periods == 1 && opts.theta_guess.is_none() { loosened(&o) } else { None };
            let sol: Solution<2> = run_floored(
                &floored,
                || integ.period(&PeriodMap(frame(start)), rough.as_ref().unwrap_or(&o)),
                |r| r.failure,
                |r| work.stats += r.stats,
            );
            if let Some(fl) = sol.failure {
                return fail(work, Status::IntegrationFailed, failed_at(work.periods, fl), start);
            }
            if sol.first_step.is_finite() && rough.is_none() {
                o.first_step = Some(sol.first_step);
            }
            newton.update(sigma * sol.y[0], sol.y[1], false, opts, stroke);
            if rough.is_some() {
                // Its F is not accurate enough to decide that the next period is the last.
                newton.full_next = false;
            }
        }
    }
    fail(work, Status::NotConverged, not_settled(opts, newton.error, newton.theta0), newton.theta0)
}

/// Runs an integration (`run`, which reads `floored`), and runs it again with w held to its
/// rate's round-off, from now on, if it failed as one does where an atol far below rtol asks
/// w for less than that (the step too small, or too many steps) before w was held to it.
/// `failure` reads a run's failure; `spent` is told of each run (its work).
pub fn run_floored<T>(
    floored: &Cell<bool>,
    run: impl Fn() -> T,
    failure: impl Fn(&T) -> Option<Failure>,
    mut spent: impl FnMut(&T),
) -> T {
    let first = run();
    spent(&first);
    let starved = matches!(failure(&first), Some(Failure::StepTooSmall { .. } | Failure::TooManySteps { .. }));
    if !starved || floored.get() {
        return first;
    }
    floored.set(true);
    let again = run();
    spent(&again);
    again
}

fn not_settled(opts: &CycleOptions, error: f64, theta0: f64) -> String {
    format!(
        "the period map did not converge in {} periods (estimated error in θ0 {error:.1e} > tolerance {:.1e})",
        opts.max_periods,
        opts.theta_tolerance(theta0)
    )
}

/// The converged cycle from the final period that started at `start`.
fn finish(
    swimmer: &Swimmer,
    stroke: &Stroke,
    start: f64,
    error: f64,
    y: &[f64; 8],
    mut samples: Samples,
    work: Work,
) -> LimitCycle {
    // Report θ0 within half a turn of equilibrium, as collocation does; the samples follow.
    let theta0 = normalise_theta(start, stroke);
    let shift = theta0 - start;
    if shift != 0.0 {
        samples.theta.iter_mut().for_each(|v| *v += shift);
    }
    let totals = Totals {
        theta0,
        residual: error,
        dx: y[ix::XC],
        dy: y[ix::YC],
        hinge_dx: y[ix::XH],
        hinge_dy: y[ix::YH],
        work: y[ix::WORK],
        hinge_work: y[ix::HINGE_WORK],
        log_mu: y[ix::LOG_MU],
    };
    let c = LimitCycle::from_totals(swimmer, totals, samples, Integrator::Dopri5, work);
    if totals.log_mu >= 0.0 {
        let m = format!("the cycle found is not stable (ln μ = {:e} >= 0)", totals.log_mu);
        return c.reject(Status::Unstable, m);
    }
    c
}
