//! The limit cycle: the stable periodic solution of θ̇ = C_θ(α(t), θ) for a periodic stroke,
//! found as the fixed point of the period map θ(0) ↦ θ(2π) by Newton's method on the
//! variational equation δθ̇ = ∂C_θ/∂θ · δθ (whose value at 2π is the Floquet multiplier), and
//! the figures of merit of one period on it (MODEL.md, "Limit cycle" and "Figures of merit").

use std::f64::consts::TAU;

use nalgebra::{SVector, Vector2};

use crate::error::{check_positive, Error};
use crate::model::{Kinematics, Swimmer};
use crate::collocation;
use crate::stepper::{integrate, Failure, Options, Stats, System};
use crate::stroke::Stroke;

/// θ and its variational equation: all the Newton iterations carry.
pub struct Rotation<'a> {
    pub swimmer: &'a Swimmer,
    pub stroke: &'a Stroke,
}

impl System<2> for Rotation<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, 2>) -> SVector<f64, 2> {
        let (alpha, _) = self.stroke.eval(t);
        let (c, dc) = self.swimmer.rotation(alpha, y[0]);
        SVector::<f64, 2>::new(c, dc * y[1])
    }
}

/// The full system of the final period: θ, δθ, then the quadratures x', y' (Eq. 5), the
/// hinge x, y (Eq. 3), the dissipated work ∫P dt and the hinge work ∫τ α̇ dt.
pub struct Period<'a> {
    pub swimmer: &'a Swimmer,
    pub stroke: &'a Stroke,
}

/// Indices into the state of `Period`.
pub mod ix {
    pub const THETA: usize = 0;
    pub const DTHETA: usize = 1;
    pub const XC: usize = 2;
    pub const YC: usize = 3;
    pub const XH: usize = 4;
    pub const YH: usize = 5;
    pub const WORK: usize = 6;
    pub const HINGE_WORK: usize = 7;
}

impl System<8> for Period<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, 8>) -> SVector<f64, 8> {
        let (alpha, alpha_dot) = self.stroke.eval(t);
        let theta = y[ix::THETA];
        let r = self.swimmer.rates(alpha, alpha_dot, theta);
        SVector::<f64, 8>::from([
            r.theta_dot,
            r.theta_dot_theta * y[ix::DTHETA],
            r.centre[0],
            r.centre[1],
            r.hinge[0],
            r.hinge[1],
            r.power,
            r.hinge_power,
        ])
    }
}

/// Which integrator carries θ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// Collocation where it is measured cheaper (most strokes, and stiff equations), else
    /// Dormand-Prince; see `CycleOptions::method`.
    Auto,
    /// The explicit Dormand-Prince 5(4) (`stepper`).
    Dopri5,
    /// Fourier collocation of the periodic problem, solved by Newton (`collocation`).
    Collocation,
}

/// Where collocation beats Dormand-Prince (measured with `examples/crossover.rs` at rtol
/// 1e-6..1e-10): with λ = γ · max k(α) over the stroke (the largest |∂C_θ/∂θ|, the
/// stiffness) and A the stroke's range of α, collocation wins at any γ for strokes up to
/// A = MID_STROKE, and for larger ones except where the equation is moderately stiff
/// (MILD < λ ≤ STIFF): there large strokes need the most collocation points, whose dense
/// Newton solve costs O(N³), while Dormand-Prince is still cheap.
pub const MID_STROKE: f64 = 5.0;
pub const MILD: f64 = 2.0;
pub const STIFF: f64 = 9.0;

/// Settings of a limit-cycle computation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleOptions {
    pub integration: Options,
    /// Most period integrations (Newton iterations plus the final period).
    pub max_periods: usize,
    /// Number of equally spaced samples of the final period, t = 2π i/(N-1), i = 0..N-1.
    pub samples: usize,
    /// θ(0) to start from; `None` starts from the linearised cycle (Eq. 7).
    pub theta_guess: Option<f64>,
    pub integrator: Integrator,
}

impl Default for CycleOptions {
    fn default() -> Self {
        CycleOptions { integration: Options::default(), max_periods: 60, samples: 0, theta_guess: None, integrator: Integrator::Auto }
    }
}

impl CycleOptions {
    pub fn new(rtol: f64, atol: f64) -> Result<Self, Error> {
        check_positive("rtol", rtol)?;
        check_positive("atol", atol)?;
        if rtol < 1e-14 {
            return Err(Error::invalid("rtol", "at least 1e-14 (round-off limits what is reachable)", rtol));
        }
        Ok(CycleOptions { integration: Options { rtol, atol, ..Options::default() }, ..Default::default() })
    }

    /// The integrator used for this swimmer and stroke (resolving `Auto`).
    pub fn method(&self, swimmer: &Swimmer, stroke: &Stroke) -> Integrator {
        match self.integrator {
            Integrator::Auto => {
                // Dopri5 for the RFT solve, and for slender-body tables, whose functions vary on
                // the scale of α itself near contact (collocation then needs many modes).
                let slender = matches!(swimmer.kinematics, Kinematics::Table(t) if t.model == crate::hydrodynamics::Model::Sbt);
                if swimmer.kinematics == Kinematics::RftSolve || slender {
                    return Integrator::Dopri5;
                }
                let (lo, hi) = stroke.range();
                let lambda = swimmer.gamma * swimmer.coefficients(lo).k.max(swimmer.coefficients(hi).k);
                let range = hi - lo;
                if range <= MID_STROKE || lambda <= MILD || lambda > STIFF {
                    Integrator::Collocation
                } else {
                    Integrator::Dopri5
                }
            }
            m => m,
        }
    }

    /// The periodicity tolerance: |θ(2π) - θ(0)| below this is converged.
    pub fn periodic_tolerance(&self, theta0: f64) -> f64 {
        self.integration.rtol * theta0.abs().max(1.0) + self.integration.atol
    }
}

/// How a limit-cycle computation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Converged = 0,
    /// The period map did not settle within `max_periods`.
    NotConverged = 1,
    /// An integration failed (step size too small, too many steps, non-finite values).
    IntegrationFailed = 2,
    /// The only fixed point found is not stable (Floquet multiplier outside (0, 1)).
    Unstable = 3,
}

/// Sampled final period (from dense output).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Samples {
    pub t: Vec<f64>,
    pub alpha: Vec<f64>,
    pub theta: Vec<f64>,
    /// x', y': the centre of rotation (Eq. 5).
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// The hinge (Eq. 3).
    pub hinge_x: Vec<f64>,
    pub hinge_y: Vec<f64>,
    /// Dissipated power P(t).
    pub power: Vec<f64>,
}

/// One limit cycle and its figures of merit; lengths in L, time in 1/σ, power in η⊥ L³ σ².
#[derive(Debug, Clone, PartialEq)]
pub struct LimitCycle {
    /// θ at t = 0 on the cycle.
    pub theta0: f64,
    /// θ(2π) - θ(0) of the final period.
    pub residual: f64,
    /// Δx', Δy' per period (Eq. 5).
    pub dx: f64,
    pub dy: f64,
    /// Hinge displacement per period (Eq. 3); equals (Δx', Δy') on a closed cycle.
    pub hinge_dx: f64,
    pub hinge_dy: f64,
    /// Dissipated work per period and the work done at the hinge.
    pub work: f64,
    pub hinge_work: f64,
    /// ŝ = |Δ| / 2π.
    pub mean_speed: f64,
    /// ⟨P⟩ = work / 2π.
    pub mean_power: f64,
    /// E = P_tow / ⟨P⟩, as a fraction.
    pub efficiency: f64,
    /// dθ(2π)/dθ(0) on the cycle.
    pub floquet: f64,
    /// Period integrations used.
    pub periods: usize,
    pub stats: Stats,
    pub status: Status,
    pub message: String,
    pub samples: Samples,
    /// The integrator that carried θ.
    pub integrator: Integrator,
}

impl LimitCycle {
    pub fn converged(&self) -> bool {
        self.status == Status::Converged
    }
}

/// θ(t) of the linearised cycle: θ̇ + κθ = κα/2 with κ = 6γ, solved harmonic by harmonic
/// (the paper's Eq. 7 for its sinusoid; any Fourier stroke alike). Newton starts from it.
pub fn linearised(swimmer: &Swimmer, stroke: &Stroke, t: f64) -> f64 {
    let kappa = 6.0 * swimmer.gamma;
    // The sinusoid as its one-term Fourier series, so both strokes take the same arithmetic.
    let sine_b: [f64; 1];
    let (c0, a, b): (f64, &[f64], &[f64]) = match stroke {
        Stroke::Sinusoid { alpha0 } => {
            sine_b = [0.5 * alpha0];
            (0.5 * alpha0, &[0.0], &sine_b)
        }
        Stroke::Fourier { c0, a, b, .. } => (*c0, a, b),
    };
    let mut theta = 0.5 * c0;
    for (m, (am, bm)) in a.iter().zip(b).enumerate() {
        let m = (m + 1) as f64;
        // θ_m = (a_m - i b_m)/2 · κ/(κ + i m), the response to the harmonic (a_m - i b_m) e^{imt}.
        let f = kappa / (2.0 * (kappa * kappa + m * m));
        let (re, im) = (f * (am * kappa - bm * m), -f * (am * m + bm * kappa));
        let (s, c) = (m * t).sin_cos();
        theta += re * c - im * s;
    }
    theta
}

/// θ(0) of the linearised cycle, where Newton starts.
pub fn initial_guess(swimmer: &Swimmer, stroke: &Stroke) -> f64 {
    linearised(swimmer, stroke, 0.0)
}

/// One period of θ from θ0 (Newton's inner work): θ(2π) and the multiplier μ = dθ(2π)/dθ(0).
struct PeriodMap {
    theta: f64,
    mu: f64,
    stats: Stats,
    first_step: f64,
    failure: Option<Failure>,
}

fn period_map(swimmer: &Swimmer, stroke: &Stroke, theta0: f64, o: &Options) -> PeriodMap {
    let sys = Rotation { swimmer, stroke };
    let sol = integrate(&sys, 0.0, SVector::<f64, 2>::new(theta0, 1.0), TAU, o, |_| {});
    PeriodMap { theta: sol.y[0], mu: sol.y[1], stats: sol.stats, first_step: sol.first_step, failure: sol.failure }
}

/// The final period with everything riding along, in the layout of `ix` (δθ holds μ), and
/// the samples at `times` from dense output.
fn final_period(
    swimmer: &Swimmer,
    stroke: &Stroke,
    theta0: f64,
    o: &Options,
    times: &[f64],
    samples: &mut Samples,
) -> (SVector<f64, 8>, Stats, Option<Failure>) {
    let mut record = |t: f64, y: &SVector<f64, 8>| {
        let (alpha, alpha_dot) = stroke.eval(t);
        samples.t.push(t);
        samples.alpha.push(alpha);
        samples.theta.push(y[ix::THETA]);
        samples.x.push(y[ix::XC]);
        samples.y.push(y[ix::YC]);
        samples.hinge_x.push(y[ix::XH]);
        samples.hinge_y.push(y[ix::YH]);
        samples.power.push(swimmer.rates(alpha, alpha_dot, y[ix::THETA]).power);
    };
    let mut y0 = SVector::<f64, 8>::zeros();
    y0[ix::THETA] = theta0;
    y0[ix::DTHETA] = 1.0;
    let n = times.len();
    let mut next = 0;
    while next < n && times[next] <= 0.0 {
        record(times[next], &y0);
        next += 1;
    }
    let sys = Period { swimmer, stroke };
    let sol = integrate(&sys, 0.0, y0, TAU, o, |step| {
        while next < n && times[next] <= step.t {
            let y = if times[next] == step.t { *step.y } else { step.dense(times[next]) };
            record(times[next], &y);
            next += 1;
        }
    });
    (sol.y, sol.stats, sol.failure)
}

/// Newton's method on the period map F(θ0) = θ(2π; θ0) - θ0, F' = μ - 1, with its
/// safeguards: a fixed-point step where Newton would step badly (μ near or above one, or a
/// step over a radian), a push off an unstable cycle (buoyant arm down), θ0 kept within half
/// a turn of the stroke's equilibrium. The θ-only system carries the iterations until θ0 is
/// expected to close the cycle (Newton converges quadratically, |F_next| ≈ c s² for a step s,
/// with c learnt on the way); then `full_next` asks for the full system's period, which is
/// both the last check and the result. Independent of the integrator (the benches drive it
/// with `ode_solvers`).
#[derive(Debug, Clone)]
pub struct PeriodNewton {
    /// Where the next period starts.
    pub theta0: f64,
    /// Whether the next period should be the full system's.
    pub full_next: bool,
    centre: f64,
    curvature: f64,
    last_step: Option<f64>,
    kicks: usize,
}

impl PeriodNewton {
    pub fn new(theta0: f64, stroke: &Stroke) -> Self {
        PeriodNewton { theta0, full_next: false, centre: 0.5 * stroke.mean(), curvature: 10.0, last_step: None, kicks: 0 }
    }

    /// Takes θ(2π) and μ of the period that started at `theta0` (run with the full system if
    /// `full`); returns true when that period closes the cycle, else moves `theta0` on.
    pub fn update(&mut self, theta1: f64, mu: f64, full: bool, opts: &CycleOptions) -> bool {
        // δθ underflows at large γ (ln μ ≈ -∫ 6γ dt), where round-off may even flip its
        // sign: still a stable cycle.
        let mu = if mu.abs() < 1e-200 { 0.0 } else { mu };
        let f = theta1 - self.theta0;
        let stable = (0.0..1.0).contains(&mu);
        let newton = if stable { f / (1.0 - mu) } else { f64::INFINITY };
        if let Some(s) = self.last_step.filter(|s| *s != 0.0) {
            self.curvature = (f.abs() / (s * s)).clamp(1e-3, 1e3);
        }
        self.last_step = None;
        let tol = opts.periodic_tolerance(self.theta0);
        if stable && f.abs() <= tol {
            if full {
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
            self.full_next = self.curvature * newton * newton <= 0.01 * tol;
        } else if !stable && f.abs() < 0.1 && self.kicks < 3 {
            // Near an unstable cycle (buoyant arm down): push off it and let the flow carry.
            self.theta0 += 0.5;
            self.kicks += 1;
        } else {
            self.theta0 = theta1;
        }
        let pi = std::f64::consts::PI;
        self.theta0 = self.centre + (self.theta0 - self.centre + pi).rem_euclid(TAU) - pi;
        false
    }
}

/// The limit cycle of `swimmer` under `stroke`. A cycle that is not found comes back with a
/// status other than `Converged` and a message (invalid input is refused earlier, when the
/// swimmer, stroke and options are built).
pub fn limit_cycle(swimmer: &Swimmer, stroke: &Stroke, opts: &CycleOptions) -> LimitCycle {
    let mut note = String::new();
    if opts.method(swimmer, stroke) == Integrator::Collocation {
        match collocation::limit_cycle(swimmer, stroke, opts) {
            Ok(c) => return c,
            // Not resolved or not stable: the time integration decides, and says why it ran.
            Err(why) => note = format!("collocation gave way to time integration: {why}; "),
        }
    }
    let mut o = opts.integration;
    let mut stats = Stats::default();
    let mut periods = 0;
    let mut newton = PeriodNewton::new(opts.theta_guess.unwrap_or_else(|| initial_guess(swimmer, stroke)), stroke);
    let mut status = Status::NotConverged;
    let mut message = String::new();
    let n = opts.samples;
    let times: Vec<f64> = (0..n).map(|i| if n == 1 { 0.0 } else { TAU * i as f64 / (n - 1) as f64 }).collect();
    let mut samples = Samples::default();
    let mut full: Option<SVector<f64, 8>> = None;
    let mut start = newton.theta0;
    while periods < opts.max_periods {
        start = newton.theta0;
        let run_full = newton.full_next || periods + 1 == opts.max_periods;
        let (theta1, mu, failure) = if run_full {
            samples = Samples::default();
            let (y, st, failure) = final_period(swimmer, stroke, start, &o, &times, &mut samples);
            stats += st;
            full = Some(y);
            (y[ix::THETA], y[ix::DTHETA], failure)
        } else {
            let map = period_map(swimmer, stroke, start, &o);
            stats += map.stats;
            full = None;
            if map.first_step.is_finite() {
                o.first_step = Some(map.first_step);
            }
            (map.theta, map.mu, map.failure)
        };
        periods += 1;
        if let Some(f) = failure {
            status = Status::IntegrationFailed;
            message = format!("integration failed in period {periods}: {f}");
            break;
        }
        if newton.update(theta1, mu, run_full, opts) {
            status = Status::Converged;
            break;
        }
    }
    let theta0 = newton.theta0;
    if status == Status::NotConverged {
        message = format!("the period map did not converge in {} periods", opts.max_periods);
    }
    // Values to report even when not converged: the full period from the last θ0 tried.
    let y = match full {
        Some(y) => y,
        None => {
            start = theta0;
            samples = Samples::default();
            let (y, st, failure) = final_period(swimmer, stroke, theta0, &o, &times, &mut samples);
            stats += st;
            periods += 1;
            if let (Some(f), Status::NotConverged) = (failure, status) {
                status = Status::IntegrationFailed;
                message = format!("integration of the final period failed: {f}");
            }
            y
        }
    };
    let theta0 = start;
    let residual = y[ix::THETA] - theta0;
    let floquet = if y[ix::DTHETA].abs() < 1e-200 { 0.0 } else { y[ix::DTHETA] };
    if status == Status::Converged {
        if !(0.0..1.0).contains(&floquet) {
            status = Status::Unstable;
            message = format!("the cycle found is not stable (Floquet multiplier {floquet})");
        } else if residual.abs() > opts.periodic_tolerance(theta0) {
            status = Status::NotConverged;
            message = format!("the final period is not closed: θ(2π) - θ(0) = {residual:e}");
        }
    }
    if !message.is_empty() || status != Status::Converged {
        message = note + &message;
    }
    let (dx, dy) = (y[ix::XC], y[ix::YC]);
    let mean_speed = Vector2::new(dx, dy).norm() / TAU;
    let mean_power = y[ix::WORK] / TAU;
    LimitCycle {
        theta0,
        residual,
        dx,
        dy,
        hinge_dx: y[ix::XH],
        hinge_dy: y[ix::YH],
        work: y[ix::WORK],
        hinge_work: y[ix::HINGE_WORK],
        mean_speed,
        mean_power,
        efficiency: swimmer.towing_power(mean_speed) / mean_power,
        floquet,
        periods,
        stats,
        status,
        message,
        samples,
        integrator: Integrator::Dopri5,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cycle_with(alpha0: f64, gamma: f64, guess: Option<f64>, integrator: Integrator) -> LimitCycle {
        let sw = Swimmer::new(gamma, 0.5).unwrap();
        let st = Stroke::sinusoid(alpha0).unwrap();
        let mut o = CycleOptions::new(1e-10, 1e-12).unwrap();
        o.theta_guess = guess;
        o.integrator = integrator;
        limit_cycle(&sw, &st, &o)
    }

    fn cycle(alpha0: f64, gamma: f64, guess: Option<f64>) -> LimitCycle {
        cycle_with(alpha0, gamma, guess, Integrator::Auto)
    }

    #[test]
    fn both_integrators_find_the_same_cycle() {
        for &(a0, g) in &[(0.5, 0.1), (2.0, 0.3), (3.0, 1.0), (5.5, 2.0), (2.0, 10.0), (4.0, 10.0)] {
            let e = cycle_with(a0, g, None, Integrator::Dopri5);
            let r = cycle_with(a0, g, None, Integrator::Collocation);
            assert_eq!(r.integrator, Integrator::Collocation);
            assert!(e.converged() && r.converged(), "{} / {}", e.message, r.message);
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1e-300);
            assert!((e.theta0 - r.theta0).abs() < 1e-8, "{a0} {g}: θ0 {} vs {}", e.theta0, r.theta0);
            assert!(rel(r.dx, e.dx) < 1e-7 && rel(r.dy, e.dy) < 1e-7, "{a0} {g}: Δ {} {} vs {} {}", r.dx, r.dy, e.dx, e.dy);
            assert!(rel(r.efficiency, e.efficiency) < 1e-7, "{a0} {g}");
            // μ spans hundreds of decades at large γ: compare ln μ.
            assert!(rel(r.floquet.ln(), e.floquet.ln()) < 1e-6, "{a0} {g}: μ {} vs {}", r.floquet, e.floquet);
        }
    }

    #[test]
    fn cycle_is_periodic_stable_and_independent_of_the_guess() {
        for &(a0, g) in &[(0.5, 0.1), (2.0, 0.3), (3.0, 1.0 / 6.0), (5.5, 2.0), (2.0, 10.0)] {
            let c = cycle(a0, g, None);
            assert!(c.converged(), "{a0} {g}: {}", c.message);
            assert!(c.residual.abs() < 1e-8);
            assert!(c.floquet > 0.0 && c.floquet < 1.0);
            for guess in [c.theta0 - 1.2, c.theta0 + 1.0, 0.0] {
                let d = cycle(a0, g, Some(guess));
                assert!(d.converged(), "{}", d.message);
                assert!((d.theta0 - c.theta0).abs() < 1e-8, "{a0} {g} guess {guess}: {} vs {}", d.theta0, c.theta0);
            }
        }
    }

    #[test]
    fn linearised_cycle_is_the_papers_eq_7() {
        let sw = Swimmer::new(0.4, 0.5).unwrap();
        let (a0, k) = (1.3, 6.0 * 0.4);
        let sin = Stroke::sinusoid(a0).unwrap();
        let four = Stroke::fourier(0.5 * a0, vec![0.0], vec![0.5 * a0]).unwrap();
        for i in 0..20 {
            let t = 0.31 * i as f64;
            let eq7 = a0 / 4.0 + a0 * k / (4.0 * (1.0 + k * k)) * (k * t.sin() - t.cos());
            assert!((linearised(&sw, &sin, t) - eq7).abs() < 1e-14);
            assert!((linearised(&sw, &four, t) - eq7).abs() < 1e-14);
        }
    }

    #[test]
    fn hinge_and_centre_displacements_agree() {
        let c = cycle(2.5, 0.4, None);
        assert!((c.hinge_dx - c.dx).abs() < 1e-8 && (c.hinge_dy - c.dy).abs() < 1e-8);
    }

    #[test]
    fn energy_balance() {
        let c = cycle(4.0, 0.7, None);
        assert!(((c.work - c.hinge_work) / c.work).abs() < 1e-8, "{} vs {}", c.work, c.hinge_work);
    }
}
