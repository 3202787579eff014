//! The limit cycle of a stroke: the stable periodic solution of θ̇ = C_θ(α(t), θ) and the
//! figures of merit of one period on it (docs/model.md, "Limit cycle" and "Figures of
//! merit"). This module only dispatches: the types are in `cycle`, the two solvers in
//! `shooting` (Newton on the period map with Dormand-Prince) and `collocation`.

use crate::collocation;
use crate::cycle::Work;
pub use crate::cycle::{CycleOptions, Integrator, LimitCycle, Samples, Status};
use crate::error::Error;
use crate::model::{Kinematics, Swimmer};
use crate::shooting;
use crate::stroke::Stroke;

/// The limit cycle of `swimmer` under `stroke`. A cycle that is not found comes back with a
/// status other than `Converged`, NaN figures and a message (invalid input is refused
/// earlier, when the swimmer, stroke and options are built).
pub fn limit_cycle(swimmer: &Swimmer, stroke: &Stroke, opts: &CycleOptions) -> LimitCycle {
    solve(swimmer, stroke, opts, &|| false)
}

/// `limit_cycle` that stops early once `cancel()` says so (asked once per Newton iteration
/// and every few thousand samples), returning `Error::Interrupted`.
pub fn limit_cycle_cancellable(
    swimmer: &Swimmer,
    stroke: &Stroke,
    opts: &CycleOptions,
    cancel: &dyn Fn() -> bool,
) -> Result<LimitCycle, Error> {
    let c = solve(swimmer, stroke, opts, cancel);
    if cancel() {
        Err(Error::Interrupted)
    } else {
        Ok(c)
    }
}

/// The smallest atol the general RFT solve (`Kinematics::RftSolve`) is vouched for at: its
/// hinge speed b = a + r' is the difference of two solves, each right to round-off, so where
/// the exact b is small (isotropic drag, where it vanishes) the displacements carry up to
/// ~1e-17 of round-off (9e-18 measured at drag ratio 1, α0 up to 6.2, γ from 0.01 to 10),
/// which an atol below this, times the contract's K, would not cover.
pub const RFT_ATOL_MIN: f64 = 1e-16;

/// `auto` tries collocation where `CycleOptions::method` chooses it and falls back to
/// shooting when it does not vouch for its result; the result says so. A solver asked for by
/// name never gives way.
fn solve(swimmer: &Swimmer, stroke: &Stroke, opts: &CycleOptions, cancel: &dyn Fn() -> bool) -> LimitCycle {
    let method = opts.method(swimmer);
    if swimmer.kinematics == Kinematics::RftSolve && opts.integration.atol < RFT_ATOL_MIN {
        let m = format!(
            "atol {:e} is below {RFT_ATOL_MIN:e}, which kinematics 'rft' cannot vouch for: its b = a + r' is a \
             difference of two solves, right to ~1e-17 absolute (use the closed forms, exact to round-off of b itself)",
            opts.integration.atol
        );
        return LimitCycle::failed(
            swimmer,
            stroke,
            opts.samples,
            method,
            Work::default(),
            Status::NotConverged,
            m,
            f64::NAN,
        );
    }
    match method {
        Integrator::Collocation => {
            let c = collocation::solve(swimmer, stroke, opts, cancel);
            if c.converged() || opts.integrator == Integrator::Collocation || cancel() {
                return c;
            }
            let mut d = shooting::solve(swimmer, stroke, opts, cancel);
            d.stats += c.stats;
            d.message = if d.message.is_empty() {
                format!("collocation gave way to dopri5: {}", c.message)
            } else {
                format!("collocation gave way to dopri5: {}; then {}", c.message, d.message)
            };
            d
        }
        _ => shooting::solve(swimmer, stroke, opts, cancel),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cycle_with(alpha0: f64, gamma: f64, guess: Option<f64>, integrator: Integrator) -> LimitCycle {
        let sw = Swimmer::new(gamma, 0.5).unwrap();
        let st = Stroke::sinusoid(alpha0).unwrap();
        let mut o = CycleOptions::new(1e-10, 1e-12).unwrap().with_theta_guess(guess).unwrap();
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
            assert!(
                rel(r.dx, e.dx) < 1e-7 && rel(r.dy, e.dy) < 1e-7,
                "{a0} {g}: Δ {} {} vs {} {}",
                r.dx,
                r.dy,
                e.dx,
                e.dy
            );
            assert!(rel(r.efficiency, e.efficiency) < 1e-7, "{a0} {g}");
            // μ spans hundreds of decades at large γ: compare ln μ.
            assert!(
                rel(r.floquet_exponent, e.floquet_exponent) < 1e-6,
                "{a0} {g}: ln μ {} vs {}",
                r.floquet_exponent,
                e.floquet_exponent
            );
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
