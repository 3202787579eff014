//! What a limit-cycle computation takes and gives back, shared by both solvers (`shooting`,
//! `collocation`) and the dispatcher above them (`limit_cycle`): the options and their valid
//! ranges, the choice of solver, the result with its status, and the accuracy contract
//! (docs/model.md, "The accuracy contract").
//!
//! The contract: a result with `status == Converged` at tolerances (rtol, atol) has every
//! figure within `CONTRACT_K · (rtol · s + atol)` of the exact limit cycle of the model, with
//! the scale s of each figure:
//! - θ0 and the sampled θ(t): s = max(1, |θ|) (radians);
//! - Δx', Δy': s = D, the deviation path length D = ∫0^2π |e(θ(t)) - e(θ0)| |b(α) α̇| dt
//!   ≥ |Δ| (what the net displacement is the remainder of: it shrinks with γ and with α0 as
//!   Δ does); mean_speed: s = D/2π;
//! - the hinge displacement: s = D_h, the hinge's own deviation path length
//!   ∫0^2π |v(t) - a(α) α̇ e(θ0)| dt with v the hinge's velocity (`Rates::hinge_net`), its
//!   turning about the centre of rotation included;
//! - work, mean_power, floquet_exponent (ln μ): s = |value|;
//! - the sampled positions (x', y') and hinge (x, y): s = their largest distance from the
//!   start over the period (as vectors); the sampled power: s = its largest value;
//! - efficiency E = 2ε ŝ²/⟨P⟩ and floquet μ = exp(ln μ): the relative error that follows from
//!   theirs (2 δŝ/ŝ + δP/P, and δ(ln μ)).
//!
//! Where the solver cannot vouch for that, the result is not converged, its figures are NaN
//! and `message` says why.

use std::f64::consts::TAU;

use crate::error::Error;
use crate::model::{Kinematics, Rates, Swimmer};
use crate::stepper::{Options, Stats};
use crate::stroke::Stroke;
use crate::trig::sin_cos;

/// The constant of the accuracy contract (see the module doc), measured by
/// `benches/accuracy.py` over the whole valid domain on every path.
pub const CONTRACT_K: f64 = 10.0;

/// Valid tolerances: below RTOL_MIN round-off decides, above the maximum the error estimates
/// that the solvers' stopping tests rest on are no longer asymptotic.
pub const RTOL_MIN: f64 = 1e-13;
pub const RTOL_MAX: f64 = 1e-3;
pub const ATOL_MIN: f64 = 1e-300;
pub const ATOL_MAX: f64 = 1e-3;
/// Most period integrations (Newton iterations plus the final period) by default.
pub const DEFAULT_MAX_PERIODS: usize = 60;
/// Largest number of samples of the final period.
pub const MAX_SAMPLES: usize = 10_000_000;
/// Largest |theta_guess|: beyond it θ has lost the digits that say where in its turn it is.
pub const THETA_GUESS_MAX: f64 = 1e4;

/// Which solver finds the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// Collocation (measured cheaper everywhere) for the closed-form kinematics, Dormand-Prince
    /// for the RFT solve; Dormand-Prince also where collocation does not resolve the cycle
    /// (the message says why).
    Auto,
    /// Newton on the period map with the explicit Dormand-Prince 5(4) (`shooting`).
    Dopri5,
    /// Fourier collocation of the periodic problem, solved by Newton (`collocation`).
    Collocation,
}

impl Integrator {
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Auto => "auto",
            Integrator::Dopri5 => "dopri5",
            Integrator::Collocation => "collocation",
        }
    }

    pub fn from_name(name: &str) -> Result<Self, Error> {
        match name {
            "auto" => Ok(Integrator::Auto),
            "dopri5" => Ok(Integrator::Dopri5),
            "collocation" => Ok(Integrator::Collocation),
            other => Err(Error::invalid("integrator", "'auto', 'dopri5' or 'collocation'", format!("{other:?}"))),
        }
    }
}

/// Settings of a limit-cycle computation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleOptions {
    pub integration: Options,
    /// Most period integrations (Newton iterations plus the final period).
    pub max_periods: usize,
    /// Number of samples of the final period at `sample_times(samples)`.
    pub samples: usize,
    /// θ(0) to start from; `None` starts from the linearised cycle (Eq. 7).
    pub theta_guess: Option<f64>,
    pub integrator: Integrator,
}

impl Default for CycleOptions {
    fn default() -> Self {
        CycleOptions {
            integration: Options::default(),
            max_periods: DEFAULT_MAX_PERIODS,
            samples: 0,
            theta_guess: None,
            integrator: Integrator::Auto,
        }
    }
}

fn check_range(name: &'static str, x: f64, lo: f64, hi: f64) -> Result<f64, Error> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(x)
    } else {
        Err(Error::invalid(name, format!("in [{lo:e}, {hi:e}]"), x))
    }
}

impl CycleOptions {
    /// Options with the given tolerances, checked against their valid ranges.
    pub fn new(rtol: f64, atol: f64) -> Result<Self, Error> {
        check_range("rtol", rtol, RTOL_MIN, RTOL_MAX)?;
        check_range("atol", atol, ATOL_MIN, ATOL_MAX)?;
        Ok(CycleOptions { integration: Options { rtol, atol, ..Options::default() }, ..Default::default() })
    }

    pub fn with_samples(mut self, samples: usize) -> Result<Self, Error> {
        if samples > MAX_SAMPLES {
            return Err(Error::invalid("samples", format!("an integer in [0, {MAX_SAMPLES}]"), samples));
        }
        self.samples = samples;
        Ok(self)
    }

    pub fn with_max_periods(mut self, max_periods: usize) -> Result<Self, Error> {
        if !(2..=100_000).contains(&max_periods) {
            return Err(Error::invalid("max_periods", "an integer in [2, 100000]", max_periods));
        }
        self.max_periods = max_periods;
        Ok(self)
    }

    pub fn with_theta_guess(mut self, guess: Option<f64>) -> Result<Self, Error> {
        if let Some(g) = guess {
            if !(g.is_finite() && g.abs() <= THETA_GUESS_MAX) {
                return Err(Error::invalid(
                    "theta_guess",
                    format!("None or finite with |theta_guess| <= {THETA_GUESS_MAX:e}"),
                    g,
                ));
            }
        }
        self.theta_guess = guess;
        Ok(self)
    }

    /// The solver used for this swimmer and stroke (resolving `Auto`).
    pub fn method(&self, swimmer: &Swimmer) -> Integrator {
        match self.integrator {
            // Collocation is measured cheaper than Dormand-Prince over the whole range of
            // strokes and γ (`examples/crossover.rs`, rtol 1e-6..1e-10, since its Newton steps
            // are FFT-preconditioned GMRES solves), slender-body strokes that leave their
            // table's series included (its points clustered where they cross the series' edge,
            // `time_map`: 2-3× cheaper than Dormand-Prince there, benches/hydro_speed.py); the
            // RFT solve has no closed-form k(α) for its nodes to reuse, and shooting carries it.
            Integrator::Auto => {
                if swimmer.kinematics == Kinematics::RftSolve {
                    Integrator::Dopri5
                } else {
                    Integrator::Collocation
                }
            }
            m => m,
        }
    }

    /// The tolerance of θ0, rtol·max(1, |θ0|) + atol: what the error estimate of θ0 must meet.
    pub fn theta_tolerance(&self, theta0: f64) -> f64 {
        self.integration.rtol * theta0.abs().max(1.0) + self.integration.atol
    }

    /// What the sampled power asks of θ beyond θ's own tolerance, from the cycle's
    /// (α, θ, rates) at points over the period and the solver's estimate of θ's error:
    /// `Ok(None)` where that estimate meets it (always without samples), `Ok(Some(tol))` for the
    /// tolerance to iterate on (half of it, a margin for its own change as θ moves), `Err(why)`
    /// where that is below what θ can hold in floating point.
    ///
    /// P = D α̇² + k G² depends on θ through the buoyant torque G = γ sin(α/2 - θ) alone, so
    /// ∂P/∂θ = 2 G ∂C_θ/∂θ, and an error δθ moves a sample by |∂P/∂θ| δθ, which the contract
    /// holds to rtol·max P + atol. Where θ follows α/2 closely (large γ) that asks θ to about
    /// rtol times half the lag α/2 - θ, far below rtol·max(1, |θ|) and rtol times θ's swing
    /// (what the solvers' stopping tests ask otherwise). θ's own round-off, `ulps`·ε times its
    /// largest value (each solver's own measure, `shooting::ROUND_OFF_ULPS`,
    /// `collocation::ROUND_OFF_ULPS`) plus the solver's own error `floor` (shooting's, where
    /// its integrator holds θ to its rate's round-off: `shooting::Frame::theta_floor`), may
    /// take up the contract's K; the solver's estimate is held to the larger of the two.
    pub fn sampled_power_tolerance(
        &self,
        swimmer: &Swimmer,
        points: impl Iterator<Item = (f64, f64, Rates)>,
        theta_error: f64,
        ulps: f64,
        floor: f64,
    ) -> Result<Option<f64>, String> {
        if self.samples == 0 {
            return Ok(None);
        }
        let (mut largest, mut slope, mut theta_max) = (0.0f64, 0.0f64, 0.0f64);
        for (alpha, theta, r) in points {
            let torque = swimmer.gamma * sin_cos(0.5 * alpha - theta).0;
            largest = largest.max(r.power.abs());
            slope = slope.max((2.0 * torque * r.theta_dot_theta).abs());
            theta_max = theta_max.max(theta.abs());
        }
        let wanted = (self.integration.rtol * largest + self.integration.atol) / slope;
        let round_off = ulps * f64::EPSILON * theta_max + floor;
        if round_off > CONTRACT_K * wanted {
            return Err(format!(
                "the sampled power needs θ to {wanted:.1e} (its buoyant torque hangs on the lag α/2 - θ), \
                 below θ's round-off {round_off:.1e}: ask for no samples or a looser rtol"
            ));
        }
        let held = wanted.max(round_off);
        Ok((theta_error > held).then_some(0.5 * held))
    }
}

/// N sample times over one period: t_i = 2π i/(N-1), with t_0 = 0 and t_{N-1} = 2π exactly
/// (a computed 2π i/(N-1) overshoots 2π by an ulp for some N); N = 1 gives t = 0.
pub fn sample_times(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            if i + 1 == n && n > 1 {
                TAU
            } else if n == 1 {
                0.0
            } else {
                (TAU * i as f64 / (n - 1) as f64).min(TAU)
            }
        })
        .collect()
}

/// The limit cycle's θ0 within half a turn of the stroke's equilibrium θ = ᾱ/2, in
/// [ᾱ/2 - π, ᾱ/2 + π) (the cycle is defined up to whole turns), on every path. A θ already
/// there is returned to the bit: at large γ the buoyant torque and the power it dissipates
/// hang on the lag α/2 - θ, which a round trip through θ - ᾱ/2 + π would round to ulp(π)
/// (a sampled power 15 times its tolerance at α0 = 2.8e-4, γ = 83).
pub fn normalise_theta(theta: f64, stroke: &Stroke) -> f64 {
    let centre = 0.5 * stroke.mean();
    let turns = ((theta - centre) / TAU + 0.5).floor();
    if turns == 0.0 {
        theta
    } else {
        theta - turns * TAU
    }
}

/// How a limit-cycle computation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Converged = 0,
    /// The solver did not meet the tolerance (period map not settled within `max_periods`,
    /// collocation not resolved).
    NotConverged = 1,
    /// An integration failed (step size too small, too many steps, non-finite values).
    IntegrationFailed = 2,
    /// The only fixed point found is not stable (ln μ ≥ 0).
    Unstable = 3,
}

/// Sampled final period.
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

/// What a solver integrates over the final period; the figures of merit follow from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Totals {
    pub theta0: f64,
    /// Estimated error in θ0.
    pub residual: f64,
    pub dx: f64,
    pub dy: f64,
    pub hinge_dx: f64,
    pub hinge_dy: f64,
    pub work: f64,
    pub hinge_work: f64,
    /// ln μ = ∫0^2π ∂C_θ/∂θ dt.
    pub log_mu: f64,
}

/// The raw figures of a computation that did not converge, kept for diagnosis only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LastIterate {
    pub theta0: f64,
    pub dx: f64,
    pub dy: f64,
    pub efficiency: f64,
}

/// One limit cycle and its figures of merit; lengths in L, time in 1/σ, power in η⊥ L³ σ².
/// When `status != Converged` every figure (and sample but t and α) is NaN; `last_iterate`
/// keeps where the solver stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitCycle {
    /// θ at t = 0 on the cycle, within half a turn of the stroke's equilibrium.
    pub theta0: f64,
    /// The estimated error in θ0.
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
    /// μ = dθ(2π)/dθ(0) on the cycle (0 where exp(ln μ) underflows).
    pub floquet: f64,
    /// ln μ = ∫0^2π ∂C_θ/∂θ dt, by quadrature (no underflow).
    pub floquet_exponent: f64,
    /// Newton iterations (period-map updates, or collocation steps over all grids).
    pub iterations: usize,
    /// Period integrations (Dormand-Prince; 0 for collocation).
    pub periods: usize,
    /// Collocation points of the final grid (0 for Dormand-Prince).
    pub points: usize,
    /// Points of the grid the figures' quadratures took (≥ `points`: finer where θ was
    /// resolved and only the integrands were not, `collocation::interpolable`; 0 for
    /// Dormand-Prince).
    pub quadrature_points: usize,
    pub stats: Stats,
    pub status: Status,
    pub message: String,
    pub samples: Samples,
    /// The solver that produced this result.
    pub integrator: Integrator,
    pub last_iterate: Option<LastIterate>,
}

/// The work a solver did, reported with its result.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Work {
    pub iterations: usize,
    pub periods: usize,
    pub points: usize,
    pub quadrature_points: usize,
    pub stats: Stats,
}

impl LimitCycle {
    /// A converged cycle from a solver's totals over the final period.
    pub fn from_totals(
        swimmer: &Swimmer,
        totals: Totals,
        samples: Samples,
        integrator: Integrator,
        work: Work,
    ) -> Self {
        let mean_speed = totals.dx.hypot(totals.dy) / TAU;
        let mean_power = totals.work / TAU;
        LimitCycle {
            theta0: totals.theta0,
            residual: totals.residual,
            dx: totals.dx,
            dy: totals.dy,
            hinge_dx: totals.hinge_dx,
            hinge_dy: totals.hinge_dy,
            work: totals.work,
            hinge_work: totals.hinge_work,
            mean_speed,
            mean_power,
            efficiency: swimmer.towing_power(mean_speed) / mean_power,
            floquet: totals.log_mu.exp(),
            floquet_exponent: totals.log_mu,
            iterations: work.iterations,
            periods: work.periods,
            points: work.points,
            quadrature_points: work.quadrature_points,
            stats: work.stats,
            status: Status::Converged,
            message: String::new(),
            samples,
            integrator,
            last_iterate: None,
        }
    }

    /// A cycle that was not found, with nothing to report but why.
    /// `theta0` is where the solver stopped (kept in `last_iterate`, the only figure it has).
    #[allow(clippy::too_many_arguments)]
    pub fn failed(
        swimmer: &Swimmer,
        stroke: &Stroke,
        n_samples: usize,
        integrator: Integrator,
        work: Work,
        status: Status,
        message: String,
        theta0: f64,
    ) -> Self {
        let nan = f64::NAN;
        let totals = Totals {
            theta0: nan,
            residual: nan,
            dx: nan,
            dy: nan,
            hinge_dx: nan,
            hinge_dy: nan,
            work: nan,
            hinge_work: nan,
            log_mu: nan,
        };
        let mut c = LimitCycle::from_totals(swimmer, totals, nan_samples(n_samples, stroke), integrator, work);
        c.status = status;
        c.message = message;
        c.last_iterate = Some(LastIterate { theta0, dx: nan, dy: nan, efficiency: nan });
        c
    }

    /// Marks the cycle not converged: figures become NaN, the raw ones go to `last_iterate`.
    pub fn reject(mut self, status: Status, message: String) -> Self {
        debug_assert!(status != Status::Converged);
        if self.last_iterate.is_none() {
            self.last_iterate =
                Some(LastIterate { theta0: self.theta0, dx: self.dx, dy: self.dy, efficiency: self.efficiency });
        }
        let nan = f64::NAN;
        for v in [
            &mut self.theta0,
            &mut self.residual,
            &mut self.dx,
            &mut self.dy,
            &mut self.hinge_dx,
            &mut self.hinge_dy,
            &mut self.work,
            &mut self.hinge_work,
            &mut self.mean_speed,
            &mut self.mean_power,
            &mut self.efficiency,
            &mut self.floquet,
            &mut self.floquet_exponent,
        ] {
            *v = nan;
        }
        let s = &mut self.samples;
        for v in [&mut s.theta, &mut s.x, &mut s.y, &mut s.hinge_x, &mut s.hinge_y, &mut s.power] {
            v.iter_mut().for_each(|x| *x = nan);
        }
        self.status = status;
        self.message = message;
        self
    }

    pub fn converged(&self) -> bool {
        self.status == Status::Converged
    }
}

/// Samples of a cycle that was not found: the times and the stroke, NaN for the rest.
fn nan_samples(n: usize, stroke: &Stroke) -> Samples {
    let t = sample_times(n);
    let alpha = t.iter().map(|&t| stroke.eval(t).0).collect();
    let nan = vec![f64::NAN; n];
    Samples {
        t,
        alpha,
        theta: nan.clone(),
        x: nan.clone(),
        y: nan.clone(),
        hinge_x: nan.clone(),
        hinge_y: nan.clone(),
        power: nan,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_times_end_exactly_on_the_period() {
        for n in [1usize, 2, 3, 14, 27, 48, 100, 1001] {
            let t = sample_times(n);
            assert_eq!(t.len(), n);
            assert_eq!(t[0], 0.0);
            if n > 1 {
                assert_eq!(t[n - 1], TAU);
            }
            assert!(t.windows(2).all(|w| w[0] < w[1]) && t.iter().all(|&x| x <= TAU));
        }
    }

    #[test]
    fn theta_within_half_a_turn_is_kept_to_the_bit_and_whole_turns_removed() {
        let stroke = Stroke::sinusoid(2.758e-4).unwrap();
        let centre = 0.5 * stroke.mean();
        // Through θ - ᾱ/2 + π these came back rounded to ulp(π).
        for theta in [6.881870240520899e-5, -1.3e-7, 1e-300, 0.0, 3.0, -3.1] {
            assert_eq!(normalise_theta(theta, &stroke).to_bits(), theta.to_bits(), "{theta:e}");
        }
        for (theta, turns) in [(7.0, 1.0), (-7.0, -1.0), (100.0, 16.0), (1e4, 1592.0)] {
            let n = normalise_theta(theta, &stroke);
            assert!(
                (n - (theta - turns * TAU)).abs() <= 1e-12 && (n - centre).abs() <= std::f64::consts::PI,
                "{theta}"
            );
        }
    }

    #[test]
    fn the_sampled_power_asks_theta_to_the_lag_and_refuses_below_round_off() {
        let stroke = Stroke::sinusoid(6.0).unwrap();
        let swimmer = Swimmer { gamma: 1000.0, drag_ratio: 0.5, kinematics: Kinematics::ClosedForm };
        // The lag at large γ, θ̇ ≈ α̇/2 = γ k sin(α/2 - θ), with k from the model.
        let points = || {
            sample_times(64).into_iter().map(|t| {
                let (alpha, alpha_dot) = stroke.eval(t);
                let lag = (0.5 * alpha_dot / (swimmer.gamma * swimmer.rotation_gain(alpha))).asin();
                let theta = 0.5 * alpha - lag;
                (alpha, theta, swimmer.rates(alpha, alpha_dot, theta))
            })
        };
        let opts = |rtol: f64, samples: usize| CycleOptions::new(rtol, 1e-30).unwrap().with_samples(samples).unwrap();
        assert_eq!(opts(1e-13, 0).sampled_power_tolerance(&swimmer, points(), 1.0, 2.0, 0.0), Ok(None));
        let (mut largest, mut slope) = (0.0f64, 0.0f64);
        for (alpha, theta, r) in points() {
            largest = largest.max(r.power);
            slope = slope.max((2.0 * swimmer.gamma * (0.5 * alpha - theta).sin() * r.theta_dot_theta).abs());
        }
        let wanted = 1e-8 * largest / slope;
        // Lags below 1e-3 here: a thousandth of rtol·max(1, |θ|) or less.
        assert!(wanted < 1e-3 * 1e-8 * 3.0, "{wanted:e}");
        let tol = opts(1e-8, 64).sampled_power_tolerance(&swimmer, points(), 1e-9, 2.0, 0.0).unwrap().unwrap();
        assert!((tol - 0.5 * wanted).abs() <= 1e-12 * wanted);
        assert_eq!(opts(1e-8, 64).sampled_power_tolerance(&swimmer, points(), 0.9 * wanted, 2.0, 0.0), Ok(None));
        // At rtol 1e-13 that is below θ's round-off, 2ε·max|θ| ≈ 1.3e-15, by more than K.
        let m = opts(1e-13, 64).sampled_power_tolerance(&swimmer, points(), 0.0, 2.0, 0.0).unwrap_err();
        assert!(m.contains("round-off"), "{m}");
        // A solver's own error floor counts with the round-off: at rtol 1e-8 one of 100 × what
        // the samples need is refused, and one below it is what the estimate is held to.
        let m = opts(1e-8, 64).sampled_power_tolerance(&swimmer, points(), 0.0, 2.0, 100.0 * wanted).unwrap_err();
        assert!(m.contains("round-off"), "{m}");
        let tol = opts(1e-8, 64).sampled_power_tolerance(&swimmer, points(), 1e-9, 2.0, 3.0 * wanted).unwrap().unwrap();
        assert!(tol > 1.5 * wanted && tol < 1.6 * wanted, "{tol:e} {wanted:e}");
    }

    #[test]
    fn options_refuse_tolerances_outside_their_range() {
        for (r, a) in [(1.0, 1e-10), (1e300, 1e-10), (1e-14, 1e-10), (1e-8, 1e300), (1e-8, 0.0), (f64::NAN, 1e-10)] {
            assert!(CycleOptions::new(r, a).is_err(), "{r} {a}");
        }
        assert!(CycleOptions::new(1e-8, 1e-10).is_ok());
        assert!(CycleOptions::default().with_theta_guess(Some(1e15)).is_err());
    }
}
