//! The buoyant two-link swimmer (docs/model.md; Burton, Hatton, Choset & Hosoi 2010).
//!
//! Dimensionless: lengths in L, time in 1/σ, forces per length in η⊥ L σ. The body is
//! symmetric about its medial line, so in the frame of that line the resistive-force system
//! decouples: the shape change α̇ drives the hinge along the medial line and turns nothing,
//! the buoyant couple turns the body about a point on the medial line. That gives closed forms
//! for any drag ratio ε = η∥/η⊥; at ε = 1/2 they are the paper's Eq. 3-4. The general RFT
//! solve (Eq. 1-2, nalgebra) is kept beside them as the reference and an alternative path.

use std::ops::AddAssign;

use nalgebra::{Matrix3, Vector2, Vector3};

use crate::error::Error;
use crate::hydrodynamics::CoefficientTable;
use crate::trig::sin_cos;

/// The paper's drag ratio η∥/η⊥.
pub const PAPER_DRAG_RATIO: f64 = 0.5;
/// The valid γ: below GAMMA_MIN the net displacement (∝ γ) is a remainder the tolerance
/// contract cannot vouch for, above GAMMA_MAX θ is pinned to α/2 within round-off of the
/// stiffness; measured by benches/accuracy.py.
pub const GAMMA_MIN: f64 = 1e-6;
pub const GAMMA_MAX: f64 = 1e3;
/// The smallest valid drag ratio η∥/η⊥: the links' drag along themselves vanishes as it goes
/// to zero, and the hinge speed a(α) peaks as 1/√ε near α = 0.
pub const DRAG_RATIO_MIN: f64 = 1e-3;

/// e(φ) = (-sin φ, cos φ): the unit vector at angle φ from the vertical.
#[inline]
pub(crate) fn e(phi: f64) -> Vector2<f64> {
    let (s, c) = sin_cos(phi);
    Vector2::new(-s, c)
}

/// n = ẑ × u, the in-plane normal of a link with direction u.
#[inline]
fn normal(u: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-u[1], u[0])
}

/// The shape-dependent coefficients of the equations of motion at one hinge angle α:
/// hinge velocity a·α̇ along the medial line, centre of rotation at r, its speed b = a + r',
/// and rotation rate θ̇ = γ k sin(α/2 - θ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    pub a: f64,
    pub r: f64,
    pub dr: f64,
    pub b: f64,
    pub k: f64,
}

/// Coefficients for drag ratio ε in closed form (the paper's Eq. 3-5 generalised to any ε).
///
/// With s = sin(α/2), c = cos(α/2), q = c² + ε s², p = s² + ε c²:
/// a = s / (4p), r = c / (2q), r' = s (2c²(1 - ε) - q) / (4q²), k = 6q / (4q - 3c²).
#[inline]
pub fn closed_form(alpha: f64, ratio: f64) -> Coefficients {
    let (s, c) = sin_cos(0.5 * alpha);
    closed_form_at(s, c, ratio)
}

/// `closed_form` from s = sin(α/2), c = cos(α/2).
#[inline]
fn closed_form_at(s: f64, c: f64, ratio: f64) -> Coefficients {
    let (s2, c2) = (s * s, c * c);
    let q = c2 + ratio * s2;
    let p = s2 + ratio * c2;
    let a = s / (4.0 * p);
    let r = c / (2.0 * q);
    let dr = s * (2.0 * c2 * (1.0 - ratio) - q) / (4.0 * q * q);
    let k = 6.0 * q / (4.0 * q - 3.0 * c2);
    // b = a + r' with the cancellation done by hand: q - p = (c² - s²)(1 - ε), so
    // b = s (1 - ε) (q (c² - s²) + 2 p c²) / (4 p q²), exactly 0 for isotropic drag (ε = 1,
    // where no stroke swims) and right to round-off relative to itself near it (a + r' left
    // ~1e-17 there: a displacement of 1e-18 where 0 is exact).
    let b = s * (1.0 - ratio) * (q * (c2 - s2) + 2.0 * p * c2) / (4.0 * p * q * q);
    Coefficients { a, r, dr, b, k }
}

/// Resistive-force rows of both links summed into the 3×3 system K·(ẋ, ẏ, θ̇) = f (Eq. 1-2).
///
/// Link direction u, normal n, angular velocity ω = θ̇ ± α̇/2: force
/// -(v·n + ω/2) n - ε (v·u) u and hinge moment -(v·n)/2 - ω/3 per unit η⊥, with the hinge
/// velocity v. Zero net force and zero net moment with the buoyant couple γ sin(α/2 - θ).
pub fn rft_system(alpha: f64, theta: f64, alpha_dot: f64, couple: f64, ratio: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let mut k = Matrix3::zeros();
    let mut f = Vector3::new(0.0, 0.0, couple);
    // Buoyant arm (ω = θ̇ - α̇/2) and drag arm (ω = θ̇ + α̇/2).
    for (sign, phi) in [(-1.0, theta - alpha / 2.0), (1.0, theta + alpha / 2.0)] {
        let u = e(phi);
        let n = normal(&u);
        let kvv = n * n.transpose() + u * u.transpose() * ratio;
        k.fixed_view_mut::<2, 2>(0, 0).add_assign(&kvv);
        k[(0, 2)] += n[0] / 2.0;
        k[(1, 2)] += n[1] / 2.0;
        k[(2, 0)] += n[0] / 2.0;
        k[(2, 1)] += n[1] / 2.0;
        k[(2, 2)] += 1.0 / 3.0;
        f[0] -= sign * alpha_dot * n[0] / 4.0;
        f[1] -= sign * alpha_dot * n[1] / 4.0;
        f[2] -= sign * alpha_dot / 6.0;
    }
    (k, f)
}

/// Solves K v = f for the symmetric positive definite resistance matrix K; NaN where round-off
/// has cost K its definiteness (the integrators then report a non-finite right-hand side).
fn solve_resistance(k: Matrix3<f64>, f: &Vector3<f64>) -> Vector3<f64> {
    match k.cholesky() {
        Some(ch) => ch.solve(f),
        None => Vector3::repeat(f64::NAN),
    }
}

/// (ẋ, ẏ, θ̇) of the hinge from the general RFT solve (Eq. 1-2), any drag ratio.
pub fn rft_velocity(alpha: f64, theta: f64, alpha_dot: f64, gamma: f64, ratio: f64) -> Vector3<f64> {
    let couple = gamma * (alpha / 2.0 - theta).sin();
    let (k, f) = rft_system(alpha, theta, alpha_dot, couple, ratio);
    solve_resistance(k, &f)
}

/// dK/dα of `rft_system`'s matrix: each link turns at dφ/dα = ±1/2 (φ = θ ∓ α/2), so its
/// direction and normal change at de/dφ = (-cos φ, -sin φ) and ẑ × that.
fn rft_system_slope(alpha: f64, theta: f64, ratio: f64) -> Matrix3<f64> {
    let mut dk = Matrix3::zeros();
    for (sign, phi) in [(-1.0, theta - alpha / 2.0), (1.0, theta + alpha / 2.0)] {
        let (u, n) = (e(phi), normal(&e(phi)));
        let (sn, cs) = sin_cos(phi);
        let du = Vector2::new(-cs, -sn) * (0.5 * sign);
        let dn = normal(&du);
        let dkvv = dn * n.transpose() + n * dn.transpose() + (du * u.transpose() + u * du.transpose()) * ratio;
        dk.fixed_view_mut::<2, 2>(0, 0).add_assign(&dkvv);
        dk[(0, 2)] += dn[0] / 2.0;
        dk[(1, 2)] += dn[1] / 2.0;
        dk[(2, 0)] += dn[0] / 2.0;
        dk[(2, 1)] += dn[1] / 2.0;
    }
    dk
}

/// Coefficients from the general RFT solve in the body frame (θ = 0), the reference for
/// `closed_form`; r' from the derivative of that solve, d(K⁻¹f)/dα = -K⁻¹ (dK/dα) K⁻¹ f (a
/// unit couple's f does not change with α), so that r' is as exact as r (a 5-point difference
/// at h = 1e-3 left ~2e-7 of it near α = π at small drag ratios, an error no tolerance controls).
pub fn rft_coefficients(alpha: f64, ratio: f64) -> Coefficients {
    // A unit couple and no shape change: rotation k about a centre r up the medial line,
    // which moves the hinge sideways at r θ̇. In the body frame "sideways" is x, "up" is y.
    let (kc, fc) = rft_system(alpha, 0.0, 0.0, 1.0, ratio);
    let v = solve_resistance(kc, &fc);
    let dv = -solve_resistance(kc, &(rft_system_slope(alpha, 0.0, ratio) * v));
    let (r, k) = (v[0] / v[2], v[2]);
    let dr = (dv[0] * v[2] - v[0] * dv[2]) / (v[2] * v[2]);
    let (ka, fa) = rft_system(alpha, 0.0, 1.0, 0.0, ratio);
    let a = solve_resistance(ka, &fa)[1];
    Coefficients { a, r, dr, b: a + dr, k }
}

/// Power dissipated by both links, Σ ∫0..1 [(v·n)² + ε (v·u)²] ds, and the power the hinge
/// puts in, τ α̇ with τ = -(drag moment on the drag arm about the hinge), given the hinge
/// velocity `v` in the body frame (side, axis) and the body's rotation rate.
#[inline]
pub fn power(alpha: f64, alpha_dot: f64, v: Vector2<f64>, theta_dot: f64, ratio: f64) -> (f64, f64) {
    let (s, c) = sin_cos(0.5 * alpha);
    power_at(s, c, alpha_dot, v, theta_dot, ratio)
}

/// `power` from s = sin(α/2), c = cos(α/2).
#[inline]
fn power_at(s: f64, c: f64, alpha_dot: f64, v: Vector2<f64>, theta_dot: f64, ratio: f64) -> (f64, f64) {
    // Body frame (θ = 0): buoyant arm u = (s, c), n = (-c, s); drag arm u = (-s, c), n = (-c, -s).
    let (vn_b, vu_b) = (-c * v[0] + s * v[1], s * v[0] + c * v[1]);
    let (vn_d, vu_d) = (-c * v[0] - s * v[1], -s * v[0] + c * v[1]);
    let (w_b, w_d) = (theta_dot - 0.5 * alpha_dot, theta_dot + 0.5 * alpha_dot);
    let link = |vn: f64, vu: f64, w: f64| vn * vn + vn * w + w * w / 3.0 + ratio * vu * vu;
    let dissipated = link(vn_b, vu_b, w_b) + link(vn_d, vu_d, w_d);
    let torque = 0.5 * vn_d + w_d / 3.0;
    (dissipated, torque * alpha_dot)
}

/// How the equations of motion are evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kinematics {
    /// The closed forms (fast; exact for every drag ratio).
    ClosedForm,
    /// The general 3×3 RFT solve at every evaluation (the reference path).
    RftSolve,
    /// Coefficient functions a, r, k and the dissipation D from a resistance model's table
    /// (`hydrodynamics`: slender-body theory with the links' interactions, or RFT).
    Table(&'static CoefficientTable),
}

impl Kinematics {
    /// The Python name: "closed_form" or "rft".
    pub fn from_name(name: &str) -> Result<Self, Error> {
        match name {
            "closed_form" => Ok(Kinematics::ClosedForm),
            "rft" => Ok(Kinematics::RftSolve),
            other => Err(Error::invalid("kinematics", "'closed_form' or 'rft'", format!("{other:?}"))),
        }
    }
}

/// The swimmer's physical parameters: γ = m g l / (η⊥ L³ σ) and the drag ratio η∥/η⊥.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Swimmer {
    pub gamma: f64,
    pub drag_ratio: f64,
    pub kinematics: Kinematics,
}

/// Everything the full system needs at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    /// θ̇ = C_θ (Eq. 3).
    pub theta_dot: f64,
    /// ∂C_θ/∂θ, the coefficient of the variational equation.
    pub theta_dot_theta: f64,
    /// (ẋ', ẏ'), the centre of rotation (Eq. 5).
    pub centre: Vector2<f64>,
    /// (ẋ, ẏ), the hinge (Eq. 3).
    pub hinge: Vector2<f64>,
    /// The same two velocities less e(θ0)·g(α)α̇ (g = b for the centre, a for the hinge), a
    /// term whose integral over a closed stroke vanishes: what is left is what moves the
    /// body net, so its period integral is accurate relative to the net displacement, not to
    /// the back-and-forth of the stroke (see `Swimmer::rates_about`).
    pub centre_net: Vector2<f64>,
    pub hinge_net: Vector2<f64>,
    /// The hinge's velocity per unit θ̇, r(α) across the medial line: it turns about the
    /// centre of rotation (Eq. 3-4; `Rates::turn_hinge_at`).
    pub lever: Vector2<f64>,
    /// Dissipated power P(t).
    pub power: f64,
    /// Mechanical power at the hinge, τ α̇.
    pub hinge_power: f64,
}

impl Rates {
    /// The hinge turning at θ̇ = `theta_dot` instead of at C_θ: it moves at
    /// r(α) θ̇ across the medial line and a(α) α̇ along it (Eq. 3), so only that term
    /// changes; θ̇ itself and the power stay.
    #[inline]
    pub(crate) fn turn_hinge_at(&mut self, theta_dot: f64) {
        let change = self.lever * (theta_dot - self.theta_dot);
        self.hinge += change;
        self.hinge_net += change;
    }
}

/// (sin θ, cos θ) of θ = θ0 + u and e(θ) - e(θ0) = -2 sin(u/2) (cos m, sin m), m = θ0 + u/2,
/// from the sines and cosines of θ0 and u/2 alone (angle addition; cos u = 1 - 2 sin²(u/2)):
/// the difference keeps its relative accuracy however small the swing u.
#[inline]
fn turned(start: Heading, u: f64) -> ((f64, f64), Vector2<f64>) {
    let (s0, c0) = (start.sin, start.cos);
    let (sh, ch) = sin_cos(0.5 * u);
    let (su, cu) = (2.0 * sh * ch, 1.0 - 2.0 * sh * sh);
    let (sm, cm) = (s0 * ch + c0 * sh, c0 * ch - s0 * sh);
    ((s0 * cu + c0 * su, c0 * cu - s0 * su), Vector2::new(cm, sm) * (-2.0 * sh))
}

/// The terms of the rates that depend on α alone (`Swimmer::alpha_terms`): sin and cos of α/2
/// with the coefficients, or a table's values (a, r, r', k, D).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum AlphaTerms {
    Rft { sa: f64, ca: f64, co: Coefficients },
    Table([f64; 5]),
}

impl AlphaTerms {
    /// k(α), what `Swimmer::rotation_gain` gives (to the bit: the same closed form or RFT
    /// solve, and a table's k alone is its evaluate's k, `hydrodynamics` tests).
    #[inline]
    pub(crate) fn k(&self) -> f64 {
        match self {
            AlphaTerms::Rft { co, .. } => co.k,
            AlphaTerms::Table(values) => values[3],
        }
    }
}

/// An orientation θ0 with its sine and cosine, found once for all the rates about it
/// (`Swimmer::rates_about`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    pub theta: f64,
    sin: f64,
    cos: f64,
}

impl Heading {
    pub fn new(theta: f64) -> Self {
        let (sin, cos) = sin_cos(theta);
        Heading { theta, sin, cos }
    }
}

/// Checks a drag ratio ε = η∥/η⊥ in [DRAG_RATIO_MIN, 1].
pub fn check_drag_ratio(drag_ratio: f64) -> Result<f64, Error> {
    if drag_ratio.is_finite() && (DRAG_RATIO_MIN..=1.0).contains(&drag_ratio) {
        Ok(drag_ratio)
    } else {
        Err(Error::invalid("drag_ratio", format!("in [{DRAG_RATIO_MIN:e}, 1]"), drag_ratio))
    }
}

impl Swimmer {
    /// Checks γ in [GAMMA_MIN, GAMMA_MAX] and the drag ratio in [DRAG_RATIO_MIN, 1].
    pub fn new(gamma: f64, drag_ratio: f64) -> Result<Self, Error> {
        if !(gamma.is_finite() && (GAMMA_MIN..=GAMMA_MAX).contains(&gamma)) {
            return Err(Error::invalid("gamma", format!("in [{GAMMA_MIN:e}, {GAMMA_MAX:e}]"), gamma));
        }
        check_drag_ratio(drag_ratio)?;
        Ok(Swimmer { gamma, drag_ratio, kinematics: Kinematics::ClosedForm })
    }

    pub fn with_kinematics(mut self, kinematics: Kinematics) -> Self {
        if let Kinematics::Table(t) = kinematics {
            self.drag_ratio = t.rft_ratio;
        }
        self.kinematics = kinematics;
        self
    }

    /// A swimmer whose coefficients come from `table` (its drag ratio is the table's RFT one,
    /// used only for reporting); checks γ.
    pub fn with_table(gamma: f64, table: &'static CoefficientTable) -> Result<Self, Error> {
        Ok(Swimmer::new(gamma, table.rft_ratio)?.with_kinematics(Kinematics::Table(table)))
    }

    #[inline]
    pub fn coefficients(&self, alpha: f64) -> Coefficients {
        match self.kinematics {
            Kinematics::ClosedForm => closed_form(alpha, self.drag_ratio),
            Kinematics::RftSolve => rft_coefficients(alpha, self.drag_ratio),
            Kinematics::Table(t) => t.coefficients(alpha),
        }
    }

    /// Where a table's series end and its continuation starts (α = lo, and 2π - lo by the
    /// symmetry): the coefficients are only C³ there (`hydrodynamics`), which collocation
    /// clusters its points at (`time_map`); None for the closed forms and the RFT solve.
    pub fn series_edge(&self) -> Option<f64> {
        match self.kinematics {
            Kinematics::Table(t) if t.lo > 0.0 => Some(t.lo),
            _ => None,
        }
    }

    /// k(α) of C_θ = γ k(α) sin(α/2 - θ) alone (a table's single series, not all four).
    #[inline]
    pub fn rotation_gain(&self, alpha: f64) -> f64 {
        match self.kinematics {
            Kinematics::ClosedForm => closed_form(alpha, self.drag_ratio).k,
            Kinematics::RftSolve => rft_coefficients(alpha, self.drag_ratio).k,
            Kinematics::Table(t) => t.k(alpha),
        }
    }

    /// C_θ(α, θ) and ∂C_θ/∂θ (the variational equation's coefficient).
    #[inline]
    pub fn buoyant_rotation(&self, alpha: f64, theta: f64) -> (f64, f64) {
        let k = self.rotation_gain(alpha);
        let (s, c) = sin_cos(0.5 * alpha - theta);
        let g = self.gamma * k;
        (g * s, -g * c)
    }

    /// All rates at (α, α̇, θ): Eq. 3 for the hinge, Eq. 5 for the centre of rotation, and the
    /// dissipated and hinge powers.
    #[inline]
    pub fn rates(&self, alpha: f64, alpha_dot: f64, theta: f64) -> Rates {
        self.rates_about(alpha, alpha_dot, Heading::new(theta), 0.0)
    }

    /// All rates at θ = θ0 + u, with the net parts `centre_net`, `hinge_net` taken relative
    /// to θ0. e(θ) - e(θ0) = -2 sin(u/2) (cos m, sin m), m = θ0 + u/2, is evaluated from u
    /// itself, so it keeps its relative accuracy however small the swing of θ about θ0 (tiny
    /// γ or α0, where the net displacement is a small remainder of the stroke's motion).
    #[inline]
    pub fn rates_about(&self, alpha: f64, alpha_dot: f64, start: Heading, u: f64) -> Rates {
        self.rates_with(&self.alpha_terms(alpha), alpha, alpha_dot, start, u)
    }

    /// What the rates need of α alone (`rates_with`): kept per node by the collocation grids
    /// that serve many θ and γ.
    #[inline]
    pub(crate) fn alpha_terms(&self, alpha: f64) -> AlphaTerms {
        match self.kinematics {
            Kinematics::Table(t) => AlphaTerms::Table(t.evaluate(alpha)),
            _ => {
                // sin and cos of α/2 serve the coefficients, the power and α/2 - θ.
                let (sa, ca) = sin_cos(0.5 * alpha);
                let co = match self.kinematics {
                    Kinematics::ClosedForm => closed_form_at(sa, ca, self.drag_ratio),
                    _ => self.coefficients(alpha),
                };
                AlphaTerms::Rft { sa, ca, co }
            }
        }
    }

    /// `rates_about` with the terms of α given (this swimmer's `alpha_terms(alpha)`).
    #[inline]
    pub(crate) fn rates_with(&self, terms: &AlphaTerms, alpha: f64, alpha_dot: f64, start: Heading, u: f64) -> Rates {
        let (sa, ca, co) = match *terms {
            AlphaTerms::Table(values) => return self.table_rates_about(values, alpha, alpha_dot, start, u),
            AlphaTerms::Rft { sa, ca, co } => (sa, ca, co),
        };
        let theta = start.theta + u;
        let ((sth, cth), swing) = turned(start, u);
        let axis = Vector2::new(-sth, cth); // e(θ)
        let side = Vector2::new(cth, sth); // across the medial line
        let (sp, cp) = (sa * cth - ca * sth, ca * cth + sa * sth);
        let g = self.gamma * co.k;
        let (theta_dot, v_body, hinge, hinge_net) = match self.kinematics {
            Kinematics::ClosedForm => {
                let td = g * sp;
                let v_body = Vector2::new(co.r * td, co.a * alpha_dot);
                let turn = side * v_body[0];
                (td, v_body, turn + axis * v_body[1], turn + swing * v_body[1])
            }
            Kinematics::Table(_) => unreachable!("tables have AlphaTerms::Table"),
            Kinematics::RftSolve => {
                let v = rft_velocity(alpha, theta, alpha_dot, self.gamma, self.drag_ratio);
                let h = Vector2::new(v[0], v[1]);
                (
                    v[2],
                    Vector2::new(h.dot(&side), h.dot(&axis)),
                    h,
                    h - Vector2::new(-start.sin, start.cos) * (co.a * alpha_dot),
                )
            }
        };
        let centre = axis * (co.b * alpha_dot);
        let centre_net = swing * (co.b * alpha_dot);
        let (power, hinge_power) = power_at(sa, ca, alpha_dot, v_body, theta_dot, self.drag_ratio);
        let lever = side * co.r;
        Rates { theta_dot, theta_dot_theta: -g * cp, centre, hinge, centre_net, hinge_net, lever, power, hinge_power }
    }

    /// `rates_about` from a coefficient table, evaluated once: P = D α̇² + k G² with the
    /// buoyant torque G = γ sin(α/2 - θ); the hinge puts in τ α̇ with τ = D α̇ + G/2 (minus the
    /// drag arm's drag moment about the hinge: Q_α = (M_d - M_b)/2 and M_d + M_b = -G).
    #[inline]
    fn table_rates_about(
        &self,
        [a, r, dr, k, d]: [f64; 5],
        alpha: f64,
        alpha_dot: f64,
        start: Heading,
        u: f64,
    ) -> Rates {
        let ((sth, cth), swing) = turned(start, u);
        let axis = Vector2::new(-sth, cth);
        let side = Vector2::new(cth, sth);
        let (sp, cp) = sin_cos(0.5 * alpha - (start.theta + u));
        let g = self.gamma * k;
        let td = g * sp;
        let torque = self.gamma * sp;
        let turn = side * (r * td);
        Rates {
            theta_dot: td,
            theta_dot_theta: -g * cp,
            centre: axis * ((a + dr) * alpha_dot),
            hinge: turn + axis * (a * alpha_dot),
            centre_net: swing * ((a + dr) * alpha_dot),
            hinge_net: turn + swing * (a * alpha_dot),
            lever: side * r,
            power: d * alpha_dot * alpha_dot + k * torque * torque,
            hinge_power: (d * alpha_dot + 0.5 * torque) * alpha_dot,
        }
    }

    /// Power to tow the straightened swimmer (length 2L) along its axis at speed `speed`.
    pub fn towing_power(&self, speed: f64) -> f64 {
        match self.kinematics {
            Kinematics::Table(t) => t.tow * speed * speed,
            _ => self.drag_ratio * 2.0 * speed * speed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turned_is_the_direct_trigonometry() {
        for k in 0..200 {
            let (theta0, u) = (-7.0 + 0.0731 * k as f64, (0.37 * k as f64).sin() * 3.0);
            let ((s, c), swing) = turned(Heading::new(theta0), u);
            let (s_ref, c_ref) = (theta0 + u).sin_cos();
            assert!((s - s_ref).abs() < 4e-15 && (c - c_ref).abs() < 4e-15, "θ0 = {theta0}, u = {u}");
            let direct = e(theta0 + u) - e(theta0);
            assert!((swing - direct).norm() < 4e-15, "θ0 = {theta0}, u = {u}");
        }
        // A tiny swing keeps its relative accuracy (the direct difference would not).
        let (_, swing) = turned(Heading::new(1.0), 1e-12);
        let exact = Vector2::new(-(1.0f64).cos(), -(1.0f64).sin()) * 1e-12;
        assert!((swing - exact).norm() < 1e-12 * 1e-12);
    }

    // The paper's Eq. 3-4 at ε = 1/2, written out as printed, for the closed forms to meet.
    /// a(α), the hinge speed along the medial line per unit α̇ (paper Eq. 3 at ε = 1/2).
    fn a(alpha: f64) -> f64 {
        (alpha / 2.0).sin() / (3.0 - alpha.cos())
    }

    /// r(α), the distance along the medial line from the hinge to the centre of buoyant rotation
    /// (paper Eq. 4).
    fn r(alpha: f64) -> f64 {
        2.0 * (alpha / 2.0).cos() / (3.0 + alpha.cos())
    }

    /// r'(α), derivative of Eq. 4.
    fn dr(alpha: f64) -> f64 {
        let (s, c) = (alpha / 2.0).sin_cos();
        let d = 3.0 + alpha.cos();
        (-s * d + 2.0 * c * alpha.sin()) / (d * d)
    }

    /// b(α) = a(α) + r'(α), the translation per unit α̇ of the centre of rotation (paper Eq. 5).
    fn b(alpha: f64) -> f64 {
        a(alpha) + dr(alpha)
    }

    /// C_θ(α, θ) = 3γ (3 + cos α)/(3 - cos α) · sin(α/2 - θ), the buoyant rotation rate (Eq. 3).
    fn c_theta(alpha: f64, theta: f64, gamma: f64) -> f64 {
        3.0 * gamma * (3.0 + alpha.cos()) / (3.0 - alpha.cos()) * (alpha / 2.0 - theta).sin()
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn closed_form_is_the_papers_eq_3_at_one_half() {
        let mut s = 7;
        for _ in 0..200 {
            let al = 6.2 * lcg(&mut s) + 0.01;
            let c = closed_form(al, 0.5);
            assert!((c.a - a(al)).abs() < 1e-14);
            assert!((c.r - r(al)).abs() < 1e-14);
            assert!((c.dr - dr(al)).abs() < 1e-14);
            assert!((c.b - b(al)).abs() < 1e-14);
            let th = lcg(&mut s) * 4.0 - 2.0;
            let g = 0.1 + 10.0 * lcg(&mut s);
            assert!((g * c.k * (al / 2.0 - th).sin() - c_theta(al, th, g)).abs() < 1e-12);
        }
    }

    #[test]
    fn dr_is_the_derivative_of_r() {
        for i in 1..60 {
            let al = 0.1 * i as f64;
            let h = 1e-5;
            let fd = (r(al + h) - r(al - h)) / (2.0 * h);
            assert!((fd - dr(al)).abs() < 1e-9);
            for ratio in [0.2, 0.5, 0.9, 1.0] {
                let f = |x| closed_form(x, ratio).r;
                let fd = (f(al + h) - f(al - h)) / (2.0 * h);
                assert!((fd - closed_form(al, ratio).dr).abs() < 1e-9, "ratio {ratio} α {al}");
            }
        }
    }

    #[test]
    fn a_table_of_the_papers_rft_is_the_closed_form_swimmer() {
        // The table path (ℛ reduced to a, r, k, D; powers from D and k) against the closed
        // forms and `power` (RFT summed over the links).
        let t = crate::hydrodynamics::table(crate::hydrodynamics::Model::Paper, 50.0).unwrap();
        let (sw, tab) = (Swimmer::new(0.7, 0.5).unwrap(), Swimmer::with_table(0.7, t).unwrap());
        assert_eq!(tab.drag_ratio, 0.5);
        let mut s = 11;
        for _ in 0..300 {
            let (al, ad, th) = (std::f64::consts::TAU * lcg(&mut s), 4.0 * lcg(&mut s) - 2.0, 6.0 * lcg(&mut s) - 3.0);
            let (p, q) = (sw.rates(al, ad, th), tab.rates(al, ad, th));
            for (x, y) in [
                (p.theta_dot, q.theta_dot),
                (p.theta_dot_theta, q.theta_dot_theta),
                (p.centre[0], q.centre[0]),
                (p.centre[1], q.centre[1]),
                (p.hinge[0], q.hinge[0]),
                (p.hinge[1], q.hinge[1]),
                (p.power, q.power),
                (p.hinge_power, q.hinge_power),
            ] {
                assert!((x - y).abs() < 1e-11, "α {al} α̇ {ad} θ {th}: {x} vs {y}");
            }
        }
        assert!((sw.towing_power(0.3) - tab.towing_power(0.3)).abs() < 1e-14);
    }
}
