//! The adaptive Dormand-Prince 5(4) integrator with FSAL, dense output and statistics, generic
//! over the state dimension N (nalgebra `SVector`), so the θ-only, θ-plus-variational and full
//! systems of the swimmer share one stepper.

use nalgebra::SVector;

use crate::controller::{Controller, MIN_FACTOR};
use crate::tableau::{A, B, C, E, ERROR_ORDER, P, STAGES};

/// A first-order system y' = f(t, y) of dimension N.
pub trait System<const N: usize> {
    fn rhs(&self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N>;

    /// A bound on the round-off of each component's rate, per unit time. A rate that is a
    /// small remainder of large terms carries their round-off, so a step's error estimate
    /// is at least about h times it, whatever h: near the component's zeros an atol below
    /// that can never be met (the step shrinks until it is too small). The stepper holds
    /// each component to at least h times this (what the rate's round-off adds to the step
    /// anyway); none by default.
    fn rate_round_off(&self) -> SVector<f64, N> {
        SVector::<f64, N>::zeros()
    }

    /// The times, increasing, where the right-hand side is less smooth than the method's order
    /// asks (a coefficient joined to its continuation only to some derivative): the stepper
    /// ends a step on each, so that no step's error estimate straddles one (across a kink
    /// the embedded pair's difference can miss the step's error). None by default.
    fn kinks(&self) -> &[f64] {
        &[]
    }
}

/// Integration settings: tolerances scale the error as atol + rtol·max(|y|, |y_new|), atol at
/// least h times the rate's round-off in each component (`System::rate_round_off`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    pub rtol: f64,
    pub atol: f64,
    /// First trial step; `None` chooses one automatically (Hairer & Wanner's algorithm).
    pub first_step: Option<f64>,
    /// Largest number of accepted plus rejected steps before giving up.
    pub max_steps: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options { rtol: 1e-8, atol: 1e-10, first_step: None, max_steps: 200_000 }
    }
}

/// Counters of the work done, like SciPy's `nfev` and `ode_solvers`' `Stats`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub nfev: usize,
    pub accepted: usize,
    pub rejected: usize,
}

impl std::ops::AddAssign for Stats {
    fn add_assign(&mut self, o: Stats) {
        self.nfev += o.nfev;
        self.accepted += o.accepted;
        self.rejected += o.rejected;
    }
}

impl std::fmt::Display for Stats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} evaluations, {} accepted steps, {} rejected", self.nfev, self.accepted, self.rejected)
    }
}

/// Why an integration stopped before its end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Failure {
    /// The step size fell below the round-off of t.
    StepTooSmall { t: f64 },
    /// `max_steps` were taken without reaching the end.
    TooManySteps { t: f64 },
    /// The right-hand side returned NaN or infinity.
    NonFinite { t: f64 },
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::StepTooSmall { t } => write!(f, "step size too small at t = {t}"),
            Failure::TooManySteps { t } => write!(f, "too many steps, stopped at t = {t}"),
            Failure::NonFinite { t } => write!(f, "non-finite right-hand side at t = {t}"),
        }
    }
}

/// One accepted step, with what dense output needs.
pub struct Step<'a, const N: usize> {
    pub t_old: f64,
    pub t: f64,
    pub y_old: &'a SVector<f64, N>,
    pub y: &'a SVector<f64, N>,
    k: &'a [SVector<f64, N>; STAGES],
}

impl<const N: usize> Step<'_, N> {
    /// The continuous extension at t_old <= s <= t (4th order, exact at both ends).
    pub fn dense(&self, s: f64) -> SVector<f64, N> {
        let h = self.t - self.t_old;
        let x = (s - self.t_old) / h;
        let powers = [x, x * x, x * x * x, x * x * x * x];
        let mut y = *self.y_old;
        for (i, k) in self.k.iter().enumerate() {
            let w: f64 = (0..4).map(|j| P[i][j] * powers[j]).sum();
            if w != 0.0 {
                y += k * (h * w);
            }
        }
        y
    }
}

/// What an integration over [t0, t1] returns.
#[derive(Debug, Clone, Copy)]
pub struct Solution<const N: usize> {
    pub y: SVector<f64, N>,
    pub t: f64,
    pub stats: Stats,
    /// The first accepted step size: a good first step for the next period of a periodic
    /// problem, which starts where this one did.
    pub first_step: f64,
    pub failure: Option<Failure>,
}

/// RMS norm of x / scale, as SciPy and Hairer.
#[inline]
fn rms_norm<const N: usize>(x: &SVector<f64, N>, scale: &SVector<f64, N>) -> f64 {
    (x.component_div(scale).norm_squared() / N as f64).sqrt()
}

#[inline]
fn scale_of<const N: usize>(
    y: &SVector<f64, N>,
    y_new: &SVector<f64, N>,
    o: &Options,
    round_off: &SVector<f64, N>,
) -> SVector<f64, N> {
    y.abs().sup(&y_new.abs()) * o.rtol + round_off.map(|r| r.max(o.atol))
}

/// Initial step: Hairer, Nørsett & Wanner, Solving ODEs I, II.4 (as SciPy `select_initial_step`).
fn initial_step<const N: usize, S: System<N>>(
    sys: &S,
    t0: f64,
    y0: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    span: f64,
    o: &Options,
    stats: &mut Stats,
) -> f64 {
    let scale = y0.abs() * o.rtol + SVector::<f64, N>::repeat(o.atol);
    let d0 = rms_norm(y0, &scale);
    let d1 = rms_norm(f0, &scale);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 }.min(span);
    let y1 = y0 + f0 * h0;
    let f1 = sys.rhs(t0 + h0, &y1);
    stats.nfev += 1;
    let d2 = rms_norm(&(f1 - f0), &scale) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / (ERROR_ORDER as f64 + 1.0))
    };
    (100.0 * h0).min(h1).min(span)
}

/// The smallest step size `integrate_through` takes at time t.
#[inline]
fn min_step(t: f64) -> f64 {
    10.0 * f64::EPSILON * t.abs().max(1.0)
}

/// A floor on the estimated first step: a few rejections above `min_step`. Hairer's estimate
/// scales the rate by atol wherever y0 is zero (a hinge position starting at the origin), so
/// at an atol far below rtol it asks for steps of ~atol^(1/5) or less, below what the step
/// floor allows, and the integration would fail at once; from this floor the controller
/// shrinks or grows the step on the step's own error estimate, as after any step.
#[inline]
fn min_first_step(t: f64, span: f64) -> f64 {
    (min_step(t) / (MIN_FACTOR * MIN_FACTOR * MIN_FACTOR)).min(span)
}

/// Integrates `sys` from (t0, y0) to t1 > t0, calling `on_step` after every accepted step.
pub fn integrate<const N: usize, S: System<N>>(
    sys: &S,
    t0: f64,
    y0: SVector<f64, N>,
    t1: f64,
    o: &Options,
    on_step: impl FnMut(&Step<'_, N>),
) -> Solution<N> {
    integrate_through(sys, t0, y0, &[t1], o, on_step)
}

/// `integrate_through` in batches of `batch` stops, asking `cancel` between them: a long run
/// through many stops (millions of samples) stops promptly when told to. Each batch starts
/// with the first step the previous one took. Returns the state reached (at the last stop,
/// or where it stopped), the work done and any failure.
#[allow(clippy::too_many_arguments)]
pub fn integrate_through_cancellable<const N: usize, S: System<N>>(
    sys: &S,
    t0: f64,
    y0: SVector<f64, N>,
    stops: &[f64],
    o: &Options,
    batch: usize,
    cancel: &dyn Fn() -> bool,
    mut on_step: impl FnMut(&Step<'_, N>),
) -> Solution<N> {
    let (mut t, mut y, mut stats, mut o) = (t0, y0, Stats::default(), *o);
    let mut first_step = f64::NAN;
    for chunk in stops.chunks(batch.max(1)) {
        let sol = integrate_through(sys, t, y, chunk, &o, &mut on_step);
        stats += sol.stats;
        (t, y) = (sol.t, sol.y);
        if first_step.is_nan() {
            first_step = sol.first_step;
        }
        if sol.failure.is_some() || cancel() {
            return Solution { y, t, stats, first_step, failure: sol.failure };
        }
        if sol.first_step.is_finite() {
            o.first_step = Some(sol.first_step);
        }
    }
    Solution { y, t, stats, first_step, failure: None }
}

/// Integrates `sys` from (t0, y0) to the last of `stops` (increasing, after t0), landing a
/// step exactly on each of them, so the state there is a step's error-controlled end value
/// rather than dense output's (which is an order less accurate and not error-controlled).
pub fn integrate_through<const N: usize, S: System<N>>(
    sys: &S,
    t0: f64,
    y0: SVector<f64, N>,
    stops: &[f64],
    o: &Options,
    mut on_step: impl FnMut(&Step<'_, N>),
) -> Solution<N> {
    let mut stats = Stats::default();
    let Some(&t1) = stops.last().filter(|&&t1| t1 > t0) else {
        return Solution { y: y0, t: t0, stats, first_step: f64::NAN, failure: None };
    };
    // The stops and the system's kinks between t0 and t1, merged in order.
    let mut stops = Merged::new(stops, sys.kinks(), t0, t1);
    let mut target = stops.next().unwrap_or(t1);
    let span = t1 - t0;
    let mut t = t0;
    let mut y = y0;
    let rate_round_off = sys.rate_round_off();
    let mut k = [SVector::<f64, N>::zeros(); STAGES];
    k[0] = sys.rhs(t, &y);
    stats.nfev += 1;
    let mut h = match o.first_step {
        Some(h) if h > 0.0 => h.min(span),
        _ => initial_step(sys, t, &y, &k[0], span, o, &mut stats).max(min_first_step(t, span)),
    };
    let mut controller = Controller::default();
    let mut first_step = f64::NAN;
    if !k[0].iter().all(|v| v.is_finite()) {
        return Solution { y, t, stats, first_step, failure: Some(Failure::NonFinite { t }) };
    }

    while t < t1 {
        if stats.accepted + stats.rejected >= o.max_steps {
            return Solution { y, t, stats, first_step, failure: Some(Failure::TooManySteps { t }) };
        }
        if h < min_step(t) {
            return Solution { y, t, stats, first_step, failure: Some(Failure::StepTooSmall { t }) };
        }
        // Land exactly on the next stop, and do not leave a sliver of a step behind.
        let last = t + 1.01 * h >= target;
        let h_try = if last { target - t } else { h };

        for s in 1..6 {
            let mut ys = y;
            for (j, kj) in k.iter().enumerate().take(s) {
                if A[s][j] != 0.0 {
                    ys += kj * (h_try * A[s][j]);
                }
            }
            k[s] = sys.rhs(t + C[s] * h_try, &ys);
        }
        let mut y_new = y;
        for (j, kj) in k.iter().enumerate().take(6) {
            if B[j] != 0.0 {
                y_new += kj * (h_try * B[j]);
            }
        }
        let t_new = if last { target } else { t + h_try };
        k[6] = sys.rhs(t_new, &y_new);
        stats.nfev += 6;

        let mut err_vec = SVector::<f64, N>::zeros();
        for (j, kj) in k.iter().enumerate() {
            if E[j] != 0.0 {
                err_vec += kj * (h_try * E[j]);
            }
        }
        let err = rms_norm(&err_vec, &scale_of(&y, &y_new, o, &(rate_round_off * h_try)));
        let (accepted, h_next) = controller.accept(if err.is_finite() { err } else { f64::INFINITY }, h_try);
        if accepted {
            stats.accepted += 1;
            on_step(&Step { t_old: t, t: t_new, y_old: &y, y: &y_new, k: &k });
            t = t_new;
            y = y_new;
            k[0] = k[6];
            if stats.accepted == 1 {
                first_step = h_try;
            }
            // A step cut short to land on a stop says little about the next: keep the larger.
            h = if last { h_next.max(h) } else { h_next };
            if last && t < t1 {
                target = stops.next().unwrap_or(t1);
            }
        } else {
            stats.rejected += 1;
            h = h_next;
        }
        if !y.iter().all(|v| v.is_finite()) {
            return Solution { y, t, stats, first_step, failure: Some(Failure::NonFinite { t }) };
        }
    }
    Solution { y, t, stats, first_step, failure: None }
}

/// Two increasing sequences of times merged into one, strictly increasing, keeping only those
/// in (t0, t1]: the stops and the kinks a step lands on.
struct Merged<'a> {
    a: std::iter::Peekable<std::slice::Iter<'a, f64>>,
    b: std::iter::Peekable<std::slice::Iter<'a, f64>>,
    after: f64,
    t1: f64,
}

impl<'a> Merged<'a> {
    fn new(a: &'a [f64], b: &'a [f64], t0: f64, t1: f64) -> Self {
        Merged { a: a.iter().peekable(), b: b.iter().peekable(), after: t0, t1 }
    }
}

impl Iterator for Merged<'_> {
    type Item = f64;
    fn next(&mut self) -> Option<f64> {
        loop {
            let t = match (self.a.peek(), self.b.peek()) {
                (Some(&&x), Some(&&y)) if y < x => *self.b.next()?,
                (Some(_), _) => *self.a.next()?,
                (None, Some(_)) => *self.b.next()?,
                (None, None) => return None,
            };
            if t > self.after && t <= self.t1 {
                self.after = t;
                return Some(t);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// The harmonic oscillator y'' = -y: exact solution (cos t, -sin t).
    struct Oscillator;
    impl System<2> for Oscillator {
        fn rhs(&self, _t: f64, y: &Vector2<f64>) -> Vector2<f64> {
            Vector2::new(y[1], -y[0])
        }
    }

    /// y' = y cos t, exact y = exp(sin t): non-autonomous.
    struct ExpSin;
    impl System<1> for ExpSin {
        fn rhs(&self, t: f64, y: &SVector<f64, 1>) -> SVector<f64, 1> {
            y * t.cos()
        }
    }

    /// Fixed-step global error, by forcing every step accepted with a tolerance so loose that
    /// the controller never rejects and a first step of T/n with max growth one.
    fn fixed_step_error(n: usize) -> f64 {
        // Run n steps of size h by integrating over successive intervals of one step each.
        let h = 2.0 / n as f64;
        let o = Options { rtol: 1e3, atol: 1e3, first_step: Some(h), max_steps: 10 };
        let mut y = SVector::<f64, 1>::new(1.0);
        let mut t = 0.0;
        for _ in 0..n {
            let s = integrate(&ExpSin, t, y, t + h, &o, |_| {});
            assert_eq!(s.stats.accepted, 1);
            y = s.y;
            t += h;
        }
        (y[0] - (2.0f64).sin().exp()).abs()
    }

    #[test]
    fn observed_order_is_five() {
        let ns = [8usize, 16, 32, 64];
        let errs: Vec<f64> = ns.iter().map(|&n| fixed_step_error(n)).collect();
        // Least-squares slope of log err against log n.
        let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
        let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
        let (mx, my) = (xs.iter().sum::<f64>() / 4.0, ys.iter().sum::<f64>() / 4.0);
        let slope = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
            / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
        assert!((-slope - 5.0).abs() < 0.3, "observed order {} from errors {errs:?}", -slope);
    }

    #[test]
    fn global_error_is_proportional_to_tolerance() {
        let t1 = 10.0;
        let mut errs = vec![];
        for rtol in [1e-6, 1e-8, 1e-10] {
            let o = Options { rtol, atol: rtol * 1e-2, ..Options::default() };
            let s = integrate(&Oscillator, 0.0, Vector2::new(1.0, 0.0), t1, &o, |_| {});
            assert!(s.failure.is_none());
            assert_eq!(s.t, t1);
            let e = ((s.y[0] - t1.cos()).powi(2) + (s.y[1] + t1.sin()).powi(2)).sqrt();
            errs.push(e);
        }
        // Each factor 100 in tolerance buys roughly a factor 100 in error (within 10x slack).
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!(ratio > 10.0 && ratio < 1000.0, "error ratio {ratio}, errors {errs:?}");
        }
        assert!(errs[2] < 1e-8, "{errs:?}");
    }

    #[test]
    fn dense_output_between_steps() {
        let o = Options { rtol: 1e-9, atol: 1e-12, ..Options::default() };
        let mut worst: f64 = 0.0;
        let mut n = 0;
        integrate(&Oscillator, 0.0, Vector2::new(1.0, 0.0), 6.0, &o, |st| {
            for q in [0.0, 0.25, 0.5, 0.75, 1.0] {
                let s = st.t_old + q * (st.t - st.t_old);
                let y = st.dense(s);
                worst = worst.max((y[0] - s.cos()).abs()).max((y[1] + s.sin()).abs());
                n += 1;
            }
            assert!((st.dense(st.t) - st.y).norm() < 1e-13);
        });
        assert!(n > 20);
        assert!(worst < 1e-8, "dense output error {worst}");
    }

    #[test]
    fn statistics_count_the_work() {
        let o = Options::default();
        let s = integrate(&Oscillator, 0.0, Vector2::new(1.0, 0.0), 3.0, &o, |_| {});
        // FSAL: 6 evaluations per step attempt, plus the first and the initial-step probe.
        assert_eq!(s.stats.nfev, 6 * (s.stats.accepted + s.stats.rejected) + 2);
    }

    /// y' = cos t from y(0) = 0, exact sin t, plus a deterministic jitter of up to `jitter`
    /// (what round-off does to a rate that is a small remainder of large terms), which it
    /// declares as its rate's round-off if `declared`.
    struct Cosine {
        jitter: f64,
        declared: bool,
    }
    impl System<1> for Cosine {
        fn rhs(&self, t: f64, _y: &SVector<f64, 1>) -> SVector<f64, 1> {
            let noise = ((t * 1e9).sin() * 1e4).fract();
            SVector::<f64, 1>::new(t.cos() + self.jitter * noise)
        }
        fn rate_round_off(&self) -> SVector<f64, 1> {
            SVector::<f64, 1>::repeat(if self.declared { self.jitter } else { 0.0 })
        }
    }

    #[test]
    fn a_zero_start_at_the_smallest_atol_is_integrated_to_rtol() {
        // Hairer's first-step estimate scales the rate by atol where y0 = 0: at atol 1e-300 it
        // asked for a step of ~1e-62 and the integration stopped at once as too small.
        let o = Options { rtol: 1e-10, atol: 1e-300, ..Options::default() };
        let sys = Cosine { jitter: 0.0, declared: false };
        let s = integrate(&sys, 0.0, SVector::<f64, 1>::zeros(), 1.0, &o, |_| {});
        assert!(s.failure.is_none(), "{:?}", s.failure);
        assert!((s.y[0] - 1f64.sin()).abs() < 1e-9 * 1f64.sin(), "{}", s.y[0]);
    }

    #[test]
    fn a_rate_with_round_off_crosses_zero_at_the_smallest_atol_when_it_says_so() {
        // Near y = sin t's zero at π the tolerance is rtol |y| ~ rtol h, while the error
        // estimate is at least h times the rate's round-off: never met at rtol 1e-6.
        let o = Options { rtol: 1e-6, atol: 1e-300, ..Options::default() };
        let y0 = SVector::<f64, 1>::zeros();
        let silent = integrate(&Cosine { jitter: 1e-3, declared: false }, 0.0, y0, 4.0, &o, |_| {});
        assert!(silent.failure.is_some(), "the test's premise: {:?}", silent.failure);
        let s = integrate(&Cosine { jitter: 1e-3, declared: true }, 0.0, y0, 4.0, &o, |_| {});
        assert!(s.failure.is_none(), "{:?}", s.failure);
        // Within what the jitter adds over [0, 4] (4e-3 at most) and the tolerance.
        assert!((s.y[0] - 4f64.sin()).abs() < 4e-3, "{}", s.y[0]);
    }

    #[test]
    fn merged_stops_and_kinks_are_in_order_once_and_within_the_span() {
        let m: Vec<f64> = Merged::new(&[0.5, 1.0, 2.0, 3.0], &[0.0, 1.0, 1.5, 2.5, 4.0], 0.2, 3.0).collect();
        assert_eq!(m, vec![0.5, 1.0, 1.5, 2.0, 2.5, 3.0]);
        assert_eq!(Merged::new(&[1.0], &[], 0.0, 1.0).collect::<Vec<_>>(), vec![1.0]);
    }

    /// y' = 1 + s (t - t_k)₊³ (the rate only C² at t_k, as a table's b at its series edge) from
    /// 0 to 2: exact y(2) = 2 + s (2 - t_k)⁴ / 4. Returns the error relative to rtol·|y(2)| with and
    /// without landing on t_k, and the steps taken.
    fn kink_errors(t_k: f64, rtol: f64) -> [(f64, usize); 2] {
        struct Kinked<'a>(f64, &'a [f64]);
        impl System<1> for Kinked<'_> {
            fn rhs(&self, t: f64, _y: &SVector<f64, 1>) -> SVector<f64, 1> {
                SVector::<f64, 1>::new(1.0 + 1e3 * (t - self.0).max(0.0).powi(3))
            }
            fn kinks(&self) -> &[f64] {
                self.1
            }
        }
        let exact = 2.0 + 1e3 * (2.0 - t_k).powi(4) / 4.0;
        let o = Options { rtol, atol: 1e-300, ..Options::default() };
        [&[t_k][..], &[]].map(|kinks| {
            let s = integrate(&Kinked(t_k, kinks), 0.0, SVector::<f64, 1>::zeros(), 2.0, &o, |_| {});
            ((s.y[0] - exact).abs() / (rtol * exact), s.stats.accepted)
        })
    }

    #[test]
    fn steps_land_on_the_kinks_a_system_names() {
        // Straddling the kink, the embedded pair's estimate misses the step's error (up to 7 ×
        // rtol here); landing on it, each step's rate is smooth, and fewer steps are taken.
        let mut straddled_worst: f64 = 0.0;
        for t_k in [0.3, 0.77, 1.1, 1.5, 1.9] {
            for rtol in [1e-6, 1e-8, 1e-10, 1e-12] {
                let [(landed, landed_steps), (straddled, straddled_steps)] = kink_errors(t_k, rtol);
                assert!(landed <= 1e-2, "t_k {t_k}, rtol {rtol}: {landed} × rtol·|y|");
                assert!(landed_steps <= straddled_steps);
                straddled_worst = straddled_worst.max(straddled);
            }
        }
        assert!(straddled_worst > 1.0, "{straddled_worst}");
    }

    #[test]
    fn reports_too_many_steps_and_non_finite() {
        let o = Options { max_steps: 3, ..Options::default() };
        let s = integrate(&Oscillator, 0.0, Vector2::new(1.0, 0.0), 100.0, &o, |_| {});
        assert!(matches!(s.failure, Some(Failure::TooManySteps { .. })));
        struct Blowup;
        impl System<1> for Blowup {
            fn rhs(&self, _t: f64, y: &SVector<f64, 1>) -> SVector<f64, 1> {
                SVector::<f64, 1>::new(y[0] * y[0])
            }
        }
        // y' = y², y(0) = 1 blows up at t = 1.
        let s = integrate(&Blowup, 0.0, SVector::<f64, 1>::new(1.0), 2.0, &Options::default(), |_| {});
        assert!(s.failure.is_some(), "{:?}", s.failure);
        assert!(s.t < 1.0 + 1e-6);
    }
}
