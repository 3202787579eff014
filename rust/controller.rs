//! Step-size control, all in one place: a PI controller (Gustafsson; the constants of Hairer's
//! DOPRI5) with a safety factor and bounded growth and shrink.

use crate::tableau::ERROR_ORDER;

/// Safety factor on the optimal step.
pub const SAFETY: f64 = 0.9;
/// Smallest factor by which one step may shrink the next.
pub const MIN_FACTOR: f64 = 0.2;
/// Largest factor by which one step may grow the next.
pub const MAX_FACTOR: f64 = 10.0;
/// PI exponents: the integral part 1/(q+1) - 0.75 β, the proportional part β.
pub const BETA: f64 = 0.04;
/// The integral exponent for the Dormand-Prince estimate (order 4).
pub const ALPHA: f64 = 1.0 / (ERROR_ORDER as f64 + 1.0) - 0.75 * BETA;
/// Floor on the remembered error, so one very accurate step does not over-boost the next.
const ERR_FLOOR: f64 = 1e-4;

/// The controller's memory between steps.
#[derive(Debug, Clone, Copy)]
pub struct Controller {
    /// ln of the last accepted step's error (at least ERR_FLOOR's): the PI factor is
    /// exp(-α ln err + β ln err_prev), one exp and one ln a step instead of two powers.
    log_err_prev: f64,
    rejected: bool,
    alpha: f64,
    beta: f64,
}

impl Default for Controller {
    fn default() -> Self {
        Controller::new(ERROR_ORDER)
    }
}

impl Controller {
    /// A controller for an error estimate of order `q` (the step ratio goes as err^(-1/(q+1))).
    pub fn new(q: i32) -> Self {
        let scale = (ERROR_ORDER as f64 + 1.0) / (q as f64 + 1.0);
        Controller { log_err_prev: ERR_FLOOR.ln(), rejected: false, alpha: ALPHA * scale, beta: BETA * scale }
    }

    /// Given the scaled error norm of a trial step of size `h`, says whether to accept it and
    /// returns the next step size to try.
    pub fn accept(&mut self, err: f64, h: f64) -> (bool, f64) {
        if err <= 1.0 {
            let log_err = err.ln();
            let factor = if err == 0.0 {
                MAX_FACTOR
            } else {
                (SAFETY * (self.beta * self.log_err_prev - self.alpha * log_err).exp()).clamp(MIN_FACTOR, MAX_FACTOR)
            };
            // No growth straight after a rejection (Hairer; SciPy does the same).
            let factor = if self.rejected { factor.min(1.0) } else { factor };
            // Floored (ln 0 = -∞ too).
            self.log_err_prev = log_err.max(ERR_FLOOR.ln());
            self.rejected = false;
            (true, h * factor)
        } else {
            let factor = if err.is_finite() { (SAFETY * err.powf(-self.alpha)).max(MIN_FACTOR) } else { MIN_FACTOR };
            self.rejected = true;
            (false, h * factor)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grows_on_small_error_and_shrinks_on_large() {
        let mut c = Controller::default();
        let (ok, h) = c.accept(1e-3, 1.0);
        assert!(ok && h > 1.0 && h <= MAX_FACTOR);
        let (ok, h) = c.accept(50.0, 1.0);
        assert!(!ok && (MIN_FACTOR..1.0).contains(&h));
        // After a rejection the next accepted step may not grow.
        let (ok, h) = c.accept(1e-6, 1.0);
        assert!(ok && h <= 1.0);
        let (ok, _) = c.accept(f64::NAN, 1.0);
        assert!(!ok);
    }
}
