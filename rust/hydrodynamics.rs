//! Hydrodynamic interactions between the links: the generalised resistance matrix ℛ(α) of the
//! two-link body from slender-body theory, its reduction to the coefficient functions of the
//! reconstruction equation (docs/model.md: a, r, r', k and the dissipation D), and tables of those
//! functions so that a limit cycle with interactions costs what one with RFT costs.
//!
//! Convention (docs/model.md): q = (ẋ, ẏ, θ̇, α̇), Q = -ℛ q; buoyant arm along e(θ - α/2), drag arm
//! along e(θ + α/2) from the hinge; links of length L = 1 and radius R; viscosity μ = 1.
//!
//! Slender-body model: each link is a tube of radius R carrying a force density f(s) spread
//! uniformly round its circumference (the leading Fourier mode of the surface traction, the
//! boundary-integral form of slender-body theory of Koens & Lauga, J. Fluid Mech. 850 R1, 2018).
//! The fluid velocity averaged over a cross-section is the prescribed rigid-link velocity:
//!
//! ```text
//! 8πμ u(s) = Σ_links ∫ 𝒦(X(s) - X(s')) f(s') ds',
//! 𝒦(X) = A(|X|) X̂X̂ + B(|X|) (I - X̂X̂),
//! ```
//!
//! where A, B are the Stokeslet averaged over two coaxial rings of radius R a distance |X|
//! apart (complete elliptic integrals, `ring`). For |X| ≫ R, 𝒦 is the Stokeslet
//! I/|X| + XX/|X|³ (the full interaction between the links); on a straight tube it gives
//! Keller–Rubinow/Johnson's local operator L(I + tt) + (I - 3tt), L = ln(4 s(ℓ - s)/R²), to
//! leading order, with a logarithmic instead of a 1/|s - s'| singularity. Unlike the
//! local-plus-finite-part form with constant radius, this first-kind equation is well posed
//! (a logarithmic, Symm-type kernel), so its discretisation converges under refinement; the
//! free ends carry the square-root edge concentration of an open tube over a length ~R.
//! At α = π the two links form one straight tube (the kernel is the same across the hinge).
//!
//! Discretisation: Gauss–Legendre panels on each link, geometrically graded to R·2^-g at the
//! tip and the hinge; Nyström collocation at the Gauss nodes, with the panel integrals near a
//! node done by Gauss rules on intervals shrinking geometrically to the nearest point.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::atomic::Ordering;
use std::sync::{Mutex, OnceLock};

use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix4, Vector2, Vector3};
use rayon::prelude::*;

use crate::error::Error;
use crate::model::{e, Coefficients};
use crate::sweep::Progress;

/// The resistance model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Model {
    /// Slender-body theory with the interactions between the links (this module).
    Sbt,
    /// RFT with the slender-body coefficients η⊥ = 4πμ/(ln(L/R) + ½), η∥ = 2πμ/(ln(L/R) - ½).
    Rft,
    /// RFT with the paper's η⊥ = 1, η∥ = ½ (independent of L/R).
    Paper,
}

impl Model {
    pub fn parse(name: &str) -> Result<Model, Error> {
        match name {
            "sbt" => Ok(Model::Sbt),
            "rft" => Ok(Model::Rft),
            "paper" => Ok(Model::Paper),
            other => Err(Error::invalid("model", "'sbt', 'rft' or 'paper'", format!("{other:?}"))),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Model::Sbt => "sbt",
            Model::Rft => "rft",
            Model::Paper => "paper",
        }
    }
}

/// Smallest aspect ratio L/R accepted: the slender-body η∥ stays below η⊥ (as `physical`).
pub const MIN_ASPECT: f64 = 4.4816890703380645; // e^{3/2}
/// Largest aspect ratio accepted (ln(L/R) ≤ 46; far beyond any physical link).
pub const MAX_ASPECT: f64 = 1e20;

/// Largest aspect ratio of the slender-body model: its mesh grows as ln(L/R) and a table
/// takes ~20 s at 1e6 (and the model is within a few per cent of RFT there anyway).
pub const MAX_SBT_ASPECT: f64 = 1e6;
/// Smallest aspect ratio of the slender-body model. Its valid range sin(α/2) ≥ 6R/L
/// (`valid_alpha_min`) is empty at L/R = 6, and just above it the series cover a sliver on
/// which the continuation is joined (at L/R = 6.00001, D(0) ≈ 3e169); from L/R = 7 on the
/// continuation stays within the factors it has at L/R = 20 (D up to 7 times RFT's), and at
/// 10 the valid range is α ∈ [1.29, 5.00], most of the stroke range.
pub const MIN_SBT_ASPECT: f64 = 10.0;

/// Checks L/R in (e^{3/2}, 1e20].
pub fn check_aspect(aspect_ratio: f64) -> Result<f64, Error> {
    if aspect_ratio.is_finite() && aspect_ratio > MIN_ASPECT && aspect_ratio <= MAX_ASPECT {
        Ok(aspect_ratio)
    } else {
        Err(Error::invalid("aspect_ratio", "finite, > e^(3/2) ≈ 4.482 and <= 1e20", aspect_ratio))
    }
}

/// `check_aspect`, and within [`MIN_SBT_ASPECT`, `MAX_SBT_ASPECT`] for slender-body theory.
pub fn check_aspect_for(model: Model, aspect_ratio: f64) -> Result<f64, Error> {
    check_aspect(aspect_ratio)?;
    if model == Model::Sbt && !(MIN_SBT_ASPECT..=MAX_SBT_ASPECT).contains(&aspect_ratio) {
        return Err(Error::invalid("aspect_ratio", "in [10, 1e6] for model 'sbt'", aspect_ratio));
    }
    Ok(aspect_ratio)
}

/// The slender-body drag coefficients per length (η⊥, η∥) of a rod of aspect L/R, μ = 1.
pub fn slender_coefficients(aspect_ratio: f64) -> (f64, f64) {
    let ln = aspect_ratio.ln();
    (4.0 * PI / (ln + 0.5), 2.0 * PI / (ln - 0.5))
}

/// The drag per length that makes forces dimensionless in each model: γ = m g l/(η⊥ L³ σ)
/// with this η⊥ (the slender-body one for "sbt" and "rft", so the same physical swimmer has
/// the same γ under both; 1 for "paper").
pub fn unit_drag(model: Model, aspect_ratio: f64) -> f64 {
    match model {
        Model::Paper => 1.0,
        _ => slender_coefficients(aspect_ratio).0,
    }
}

// ---------------------------------------------------------------------------------------------
// Geometry and rigid motions

/// Direction u and in-plane normal n = ẑ × u of link `j` (0 buoyant, 1 drag) at (α, θ).
fn frame(j: usize, alpha: f64, theta: f64) -> (Vector2<f64>, Vector2<f64>) {
    let u = if j == 0 { e(theta - 0.5 * alpha) } else { e(theta + 0.5 * alpha) };
    (u, Vector2::new(-u[1], u[0]))
}

/// Velocity of the point at arc length s on link j under the unit generalised velocity
/// `i` ∈ {ẋ, ẏ, θ̇, α̇}: v = ṗ + s ω n with ω = θ̇ ∓ α̇/2.
fn unit_velocity(i: usize, j: usize, s: f64, n: &Vector2<f64>) -> Vector2<f64> {
    match i {
        0 => Vector2::new(1.0, 0.0),
        1 => Vector2::new(0.0, 1.0),
        2 => n * s,
        _ => n * (s * if j == 0 { -0.5 } else { 0.5 }),
    }
}

// ---------------------------------------------------------------------------------------------
// RFT

/// ℛ of resistive-force theory with drag per length η⊥ across and η∥ along each link:
/// ℛ_ij = Σ_links ∫0..1 v_i · (η⊥ nn + η∥ uu) v_j ds (exact: 2-point Gauss on quadratics).
pub fn rft_resistance(alpha: f64, theta: f64, eta_perp: f64, eta_par: f64) -> Matrix4<f64> {
    let mut m = Matrix4::zeros();
    let g = 0.5 / 3f64.sqrt();
    for j in 0..2 {
        let (u, n) = frame(j, alpha, theta);
        let drag = n * n.transpose() * eta_perp + u * u.transpose() * eta_par;
        for s in [0.5 - g, 0.5 + g] {
            let v: Vec<Vector2<f64>> = (0..4).map(|i| unit_velocity(i, j, s, &n)).collect();
            for a in 0..4 {
                for b in 0..4 {
                    m[(a, b)] += 0.5 * v[a].dot(&(drag * v[b]));
                }
            }
        }
    }
    m
}

// ---------------------------------------------------------------------------------------------
// The ring-averaged Stokeslet

/// Complete elliptic integrals K and E of parameter m = k², given k and k' = sqrt(1 - m)
/// separately (so that k' → 0 loses nothing): arithmetic-geometric mean.
fn elliptic_ke(k: f64, kp: f64) -> (f64, f64) {
    let (mut a, mut b) = (1.0, kp);
    let mut sum = 0.5 * k * k; // Σ 2^{n-1} c_n², c_0 = k
    let mut pow = 0.5;
    for _ in 0..40 {
        let c = 0.5 * (a - b);
        let an = 0.5 * (a + b);
        b = (a * b).sqrt();
        a = an;
        pow *= 2.0;
        sum += pow * c * c;
        if c.abs() <= 1e-16 * a {
            break;
        }
    }
    let kk = PI / (2.0 * a);
    (kk, kk * (1.0 - sum))
}

/// (A, B): the Stokeslet I/ρ + ρρ/ρ³ averaged over two coaxial rings of radius R at axial
/// distance r; A along the axis, B across. With Q = sqrt(r² + 4R²), k = 2R/Q, k' = |r|/Q:
/// A = 2(K + E)/(π Q), B = (3K - E)/(π Q). For r ≫ R: A → 2/r, B → 1/r (the Stokeslet).
#[inline]
pub fn ring(r: f64, radius: f64) -> (f64, f64) {
    let q = (r * r + 4.0 * radius * radius).sqrt();
    let (kk, ee) = elliptic_ke(2.0 * radius / q, r.abs() / q);
    (2.0 * (kk + ee) / (PI * q), (3.0 * kk - ee) / (PI * q))
}

/// The in-plane 2×2 block of 𝒦(X) = A X̂X̂ + B (I - X̂X̂): A, B of `ring` at |X| on one link,
/// at sqrt(|X|² + R²) between the links. The coaxial ring average grows without bound as the
/// rings meet; two links meeting at an angle do not coincide, and the regularised distance
/// keeps their interaction below each link's own near the hinge (the operator stays
/// positive), changing it only within a radius of the hinge, whose shape at that scale the
/// model does not describe anyway.
#[inline]
fn kernel(x: Vector2<f64>, radius: f64, same_link: bool) -> Matrix2<f64> {
    let d = x.norm();
    let rho = if same_link { d } else { (d * d + radius * radius).sqrt() };
    let (a, b) = ring(rho, radius);
    let h = x / d;
    Matrix2::identity() * b + h * h.transpose() * (a - b)
}

// ---------------------------------------------------------------------------------------------
// Quadrature

/// Gauss–Legendre nodes and weights on [-1, 1] (Newton on P_n).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            if n == 1 {
                p0 = 1.0;
            }
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[n - 1 - i] = z;
        w[n - 1 - i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// The discretisation: panel order and grading depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolution {
    /// Gauss nodes per panel.
    pub order: usize,
    /// Smallest panel at the tip and the hinge, R·2^-grading.
    pub grading: i32,
}

impl Resolution {
    /// Refinement level ℓ (0, 1, 2, ...): order 6 + 2ℓ, grading 4 + 2ℓ.
    pub fn level(l: usize) -> Resolution {
        Resolution { order: 6 + 2 * l, grading: 4 + 2 * l as i32 }
    }
}

/// The resolution the tables use: level 1, within ~3e-6 of the converged ℛ
/// (`tests::converges_under_refinement`), far below the model's own O(R²) and the
/// interactions' 10-40 % effect.
pub const TABLE_RESOLUTION: Resolution = Resolution { order: 8, grading: 6 };

/// Panel breakpoints on [0, 1]: doubling from R·2^-g at both ends up to panels of length ≤ 1/4.
fn breakpoints(radius: f64, grading: i32) -> Vec<f64> {
    let mut h = radius * 2f64.powi(-grading);
    let mut left = vec![0.0];
    while h < 0.25 {
        left.push(h);
        h *= 2.0;
    }
    let mut pts = left.clone();
    // Fill the middle with panels of at most 1/4.
    let (a, b) = (*left.last().unwrap(), 1.0 - *left.last().unwrap());
    let m = ((b - a) / 0.25).ceil().max(1.0) as usize;
    for i in 1..m {
        pts.push(a + (b - a) * i as f64 / m as f64);
    }
    for &x in left.iter().rev() {
        pts.push(1.0 - x);
    }
    pts
}

struct Mesh {
    /// Panels (link, a, b).
    panels: Vec<(usize, f64, f64)>,
    /// Node arc lengths, weights, link; panel p owns nodes p*order .. (p+1)*order.
    s: Vec<f64>,
    w: Vec<f64>,
    link: Vec<usize>,
    order: usize,
    /// Reference Gauss nodes on [-1, 1] and barycentric weights.
    ref_x: Vec<f64>,
    bary: Vec<f64>,
}

impl Mesh {
    fn new(radius: f64, res: Resolution) -> Mesh {
        let (gx, gw) = gauss_legendre(res.order);
        let bp = breakpoints(radius, res.grading);
        let mut panels = Vec::new();
        let (mut s, mut w, mut link) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..2 {
            for k in 0..bp.len() - 1 {
                let (a, b) = (bp[k], bp[k + 1]);
                panels.push((j, a, b));
                for (x, wt) in gx.iter().zip(&gw) {
                    s.push(0.5 * (a + b) + 0.5 * (b - a) * x);
                    w.push(0.5 * (b - a) * wt);
                    link.push(j);
                }
            }
        }
        let bary = (0..res.order)
            .map(|i| 1.0 / (0..res.order).filter(|&k| k != i).map(|k| gx[i] - gx[k]).product::<f64>())
            .collect();
        Mesh { panels, s, w, link, order: res.order, ref_x: gx, bary }
    }

    /// Lagrange basis of the panel's nodes at reference point x ∈ [-1, 1].
    fn lagrange(&self, x: f64, out: &mut [f64]) {
        for (i, &xi) in self.ref_x.iter().enumerate() {
            if x == xi {
                out.iter_mut().for_each(|o| *o = 0.0);
                out[i] = 1.0;
                return;
            }
        }
        let mut den = 0.0;
        for (o, (&b, &xi)) in out.iter_mut().zip(self.bary.iter().zip(&self.ref_x)) {
            *o = b / (x - xi);
            den += *o;
        }
        out.iter_mut().for_each(|o| *o /= den);
    }
}

/// Gauss rule used on each piece of a near-panel integral.
const NEAR_ORDER: usize = 10;
/// Depth of the geometric subdivision towards the nearest point (2^-40 of the panel).
const NEAR_DEPTH: usize = 40;

/// Rows `targets` of the collocation matrix (8πμ u = M f) of the two links at (α, θ), radius R:
/// 2×2 blocks, target node by source node.
fn collocation(
    mesh: &Mesh,
    targets: std::ops::Range<usize>,
    alpha: f64,
    theta: f64,
    radius: f64,
) -> Vec<Vec<Matrix2<f64>>> {
    let n = mesh.s.len();
    let frames = [frame(0, alpha, theta), frame(1, alpha, theta)];
    let pos = |j: usize, s: f64| frames[j].0 * s;
    let (qx, qw) = gauss_legendre(NEAR_ORDER);
    let p = mesh.order;
    targets
        .into_par_iter()
        .map(|i| {
            let x = pos(mesh.link[i], mesh.s[i]);
            let mut row = vec![Matrix2::zeros(); n];
            let mut basis = vec![0.0; p];
            for (pi, &(j, a, b)) in mesh.panels.iter().enumerate() {
                let (u, _) = frames[j];
                let same = j == mesh.link[i];
                let len = b - a;
                // Nearest point of the panel to x.
                let t = x.dot(&u).clamp(a, b);
                let dist = (x - u * t).norm();
                if dist >= 2.0 * len {
                    for k in 0..p {
                        let m = pi * p + k;
                        row[m] = kernel(x - pos(j, mesh.s[m]), radius, same) * mesh.w[m];
                    }
                    continue;
                }
                // Near: split at t, shrink geometrically towards t; offsets δ from t kept
                // apart so that points a hair from t are not rounded onto it.
                let xt = x - u * t;
                let ct = (2.0 * t - a - b) / len;
                let mut add = |lo: f64, hi: f64| {
                    for (z, wz) in qx.iter().zip(&qw) {
                        let d = 0.5 * (lo + hi) + 0.5 * (hi - lo) * z;
                        let wt = 0.5 * (hi - lo) * wz;
                        mesh.lagrange(ct + 2.0 * d / len, &mut basis);
                        let kmat = kernel(xt - u * d, radius, same) * wt;
                        for k in 0..p {
                            row[pi * p + k] += kmat * basis[k];
                        }
                    }
                };
                for (end, sign) in [(b, 1.0), (a, -1.0)] {
                    let span = sign * (end - t);
                    if span <= 0.0 {
                        continue;
                    }
                    let mut h = span;
                    for _ in 0..NEAR_DEPTH {
                        if h <= dist {
                            // The rest is smooth on its own length scale.
                            add((sign * h).min(0.0), (sign * h).max(0.0));
                            break;
                        }
                        let (lo, hi) = (sign * 0.5 * h, sign * h);
                        add(lo.min(hi), lo.max(hi));
                        h *= 0.5;
                    }
                }
            }
            row
        })
        .collect()
}

/// M⁻¹ B by LU with partial pivoting (faer's blocked LU, sequential: 2.5-3× as fast as
/// nalgebra's at the 336-816 unknowns of the tables' solves, most of their time); None unless
/// every entry is finite (a singular M).
fn dense_solve(m: &DMatrix<f64>, rhs: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    use faer::linalg::solvers::Solve;
    let a = faer::MatRef::from_column_major_slice(m.as_slice(), m.nrows(), m.ncols());
    let b = faer::MatRef::from_column_major_slice(rhs.as_slice(), rhs.nrows(), rhs.ncols());
    let x = a.partial_piv_lu().solve(b);
    let out = DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)]);
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// ℛ of slender-body theory with interactions at (α, θ), link radius R (L = 1, μ = 1): the
/// whole collocation system, for any θ (the reference for `sbt_resistance`).
pub fn sbt_resistance_full(alpha: f64, theta: f64, radius: f64, res: Resolution) -> Matrix4<f64> {
    let mesh = Mesh::new(radius, res);
    let n = mesh.s.len();
    let rows = collocation(&mesh, 0..n, alpha, theta, radius);
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    for (i, row) in rows.iter().enumerate() {
        for (k, blk) in row.iter().enumerate() {
            m.fixed_view_mut::<2, 2>(2 * i, 2 * k).copy_from(blk);
        }
    }
    let frames = [frame(0, alpha, theta), frame(1, alpha, theta)];
    let mut rhs = DMatrix::zeros(2 * n, 4);
    for i in 0..n {
        let (j, s) = (mesh.link[i], mesh.s[i]);
        for q in 0..4 {
            let v = unit_velocity(q, j, s, &frames[j].1) * (8.0 * PI);
            rhs[(2 * i, q)] = v[0];
            rhs[(2 * i + 1, q)] = v[1];
        }
    }
    let f = dense_solve(&m, &rhs).expect("the collocation matrix is invertible");
    let mut out = Matrix4::zeros();
    for i in 0..n {
        let (j, s) = (mesh.link[i], mesh.s[i]);
        for a in 0..4 {
            let v = unit_velocity(a, j, s, &frames[j].1);
            for b in 0..4 {
                out[(a, b)] += mesh.w[i] * (v[0] * f[(2 * i, b)] + v[1] * f[(2 * i + 1, b)]);
            }
        }
    }
    out
}

/// ℛ of slender-body theory with interactions at (α, θ = 0), link radius R (L = 1, μ = 1),
/// using the mirror symmetry about the medial line: motions even under it (ẏ, α̇) have
/// f_drag(s) = P f_buoyant(s), odd ones (ẋ, θ̇) f_drag = -P f_buoyant, P = diag(-1, 1); so
/// only the buoyant arm's unknowns are solved for, and ℛ couples no even with no odd motion.
pub fn sbt_resistance(alpha: f64, radius: f64, res: Resolution) -> Matrix4<f64> {
    let mesh = Mesh::new(radius, res);
    let n0 = mesh.s.len() / 2;
    let rows = collocation(&mesh, 0..n0, alpha, 0.0, radius);
    let mirror = Matrix2::new(-1.0, 0.0, 0.0, 1.0);
    let n = frame(0, alpha, 0.0).1;
    let mut out = Matrix4::zeros();
    for (parity, motions) in [(1.0, [1usize, 3]), (-1.0, [0, 2])] {
        let mut m = DMatrix::zeros(2 * n0, 2 * n0);
        for (i, row) in rows.iter().enumerate() {
            for k in 0..n0 {
                let blk = row[k] + row[k + n0] * mirror * parity;
                m.fixed_view_mut::<2, 2>(2 * i, 2 * k).copy_from(&blk);
            }
        }
        let mut rhs = DMatrix::zeros(2 * n0, 2);
        for i in 0..n0 {
            for (c, &q) in motions.iter().enumerate() {
                let v = unit_velocity(q, 0, mesh.s[i], &n) * (8.0 * PI);
                rhs[(2 * i, c)] = v[0];
                rhs[(2 * i + 1, c)] = v[1];
            }
        }
        let f = dense_solve(&m, &rhs).expect("the collocation matrix is invertible");
        for &qa in motions.iter() {
            for (cb, &qb) in motions.iter().enumerate() {
                let mut sum = 0.0;
                for i in 0..n0 {
                    let v = unit_velocity(qa, 0, mesh.s[i], &n);
                    sum += mesh.w[i] * (v[0] * f[(2 * i, cb)] + v[1] * f[(2 * i + 1, cb)]);
                }
                out[(qa, qb)] = 2.0 * sum;
            }
        }
    }
    out
}

/// ℛ(α) at θ for `model` and L/R (in μ = 1 units; the paper's model in its η⊥ = 1 units).
pub fn resistance_at(model: Model, alpha: f64, theta: f64, aspect_ratio: f64, res: Resolution) -> Matrix4<f64> {
    match model {
        Model::Sbt if theta == 0.0 => sbt_resistance(alpha, 1.0 / aspect_ratio, res),
        Model::Sbt => sbt_resistance_full(alpha, theta, 1.0 / aspect_ratio, res),
        Model::Rft => {
            let (ep, ea) = slender_coefficients(aspect_ratio);
            rft_resistance(alpha, theta, ep, ea)
        }
        Model::Paper => rft_resistance(alpha, theta, 1.0, 0.5),
    }
}

/// Checks α in (0, 2π) and L/R, then ℛ(α) at θ = 0 (`resistance_at`).
pub fn resistance(model: Model, alpha: f64, aspect_ratio: f64) -> Result<Matrix4<f64>, Error> {
    crate::error::check_open("alpha", alpha, 0.0, 2.0 * PI, "in (0, 2π)")?;
    check_aspect_for(model, aspect_ratio)?;
    Ok(resistance_at(model, alpha, 0.0, aspect_ratio, TABLE_RESOLUTION))
}

// ---------------------------------------------------------------------------------------------
// Reduction to the reconstruction equation

/// The coefficient functions at one α from ℛ at θ = 0 (any units; `k` and `d` then in them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reduced {
    /// Hinge speed along the medial line per unit α̇ at zero net force and torque.
    pub a: f64,
    /// Centre of buoyant rotation, up the medial line from the hinge.
    pub r: f64,
    /// θ̇ per unit buoyant torque G (θ̇ = k G; G = γ sin(α/2 - θ)).
    pub k: f64,
    /// Dissipation per α̇²: P = D α̇² + k G².
    pub d: f64,
    /// What mirror symmetry makes zero: the sideways hinge speed and θ̇ per unit α̇.
    pub asymmetry: f64,
}

/// Splits Q = -ℛ q into the 3 free velocities (ẋ, ẏ, θ̇) driven by α̇ and by the buoyant torque:
/// ℛ₃ v = -ℛ₃α α̇ + G e₃ (zero net force; the drag torque balances G).
pub fn reduce(m: &Matrix4<f64>) -> Reduced {
    let r3: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let ra: Vector3<f64> = m.fixed_view::<3, 1>(0, 3).into_owned();
    let chol = r3.cholesky().expect("ℛ is positive definite");
    let va = -chol.solve(&ra);
    let vg = chol.solve(&Vector3::new(0.0, 0.0, 1.0));
    let d = m[(3, 3)] + ra.dot(&va);
    Reduced { a: va[1], r: vg[0] / vg[2], k: vg[2], d, asymmetry: va[0].abs().max(va[2].abs()) }
}

// ---------------------------------------------------------------------------------------------
// Where slender-body theory stops

/// The part of each arm allowed within one radius of the other arm's surface (centreline
/// separation below 3R): a quarter of its length. The separation at arc length s is
/// 2 s sin(α/2), so this is sin(α/2) ≥ 6 R/L.
pub const CONTACT_FRACTION: f64 = 0.25;

/// The smallest valid α of slender-body theory at L/R (valid on [α_min, 2π - α_min]);
/// 0 for the RFT models (they have no interaction to fail).
pub fn valid_alpha_min(model: Model, aspect_ratio: f64) -> f64 {
    match model {
        Model::Sbt => 2.0 * (1.5 / (CONTACT_FRACTION * aspect_ratio)).min(1.0).asin(),
        _ => 0.0,
    }
}

// ---------------------------------------------------------------------------------------------
// Tables

/// Chebyshev–Lobatto points cos(π j/N), j = 0..N, on [-1, 1]: doubling N keeps them all.
fn lobatto(n_intervals: usize) -> Vec<f64> {
    (0..=n_intervals).map(|j| (PI * j as f64 / n_intervals as f64).cos()).collect()
}

/// Chebyshev coefficients of the interpolant through values at `lobatto(N)` (a DCT-I).
fn cheb_coeffs(v: &[f64]) -> Vec<f64> {
    let n = v.len() - 1;
    (0..=n)
        .map(|k| {
            let s: f64 = (0..=n)
                .map(|j| v[j] * (PI * (j * k) as f64 / n as f64).cos() * if j == 0 || j == n { 0.5 } else { 1.0 })
                .sum();
            s * 2.0 / n as f64 * if k == 0 || k == n { 0.5 } else { 1.0 }
        })
        .collect()
}

/// Chebyshev coefficients of the derivative d/dx of Σ c_k T_k(x).
fn cheb_derivative(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    if n < 2 {
        return vec![0.0];
    }
    let mut d = vec![0.0; n];
    for k in (0..n - 1).rev() {
        d[k] = (if k + 2 < n { d[k + 2] } else { 0.0 }) + 2.0 * (k + 1) as f64 * c[k + 1];
    }
    d[0] *= 0.5;
    d.truncate(n - 1);
    d
}

/// Σ c_k T_k(x) and its derivative d/dx (Clenshaw for both).
#[inline]
fn clenshaw(c: &[f64], x: f64) -> (f64, f64) {
    let (mut b1, mut b2, mut d1, mut d2) = (0.0, 0.0, 0.0, 0.0);
    for k in (1..c.len()).rev() {
        let b0 = 2.0 * x * b1 - b2 + c[k];
        let d0 = 2.0 * x * d1 - d2 + 2.0 * b1;
        b2 = b1;
        b1 = b0;
        d2 = d1;
        d1 = d0;
    }
    (x * b1 - b2 + c[0], x * d1 - d2 + b1)
}

/// `clenshaw` of four series at once (rows of `packed`: the k-th coefficients), with d/dx of
/// the second only (r'): the four recurrences interleaved run side by side in the pipeline
/// instead of one after another. A padding zero leaves a recurrence at zero, so each value is
/// the same to the bit as `clenshaw` of its own series.
#[inline]
fn clenshaw4(packed: &[[f64; 4]], x: f64) -> ([f64; 4], f64) {
    let (mut b1, mut b2) = ([0.0f64; 4], [0.0f64; 4]);
    let (mut d1, mut d2) = (0.0, 0.0);
    for c in packed.iter().skip(1).rev() {
        let d0 = 2.0 * x * d1 - d2 + 2.0 * b1[1];
        d2 = d1;
        d1 = d0;
        for i in 0..4 {
            let b0 = 2.0 * x * b1[i] - b2[i] + c[i];
            b2[i] = b1[i];
            b1[i] = b0;
        }
    }
    let c0 = packed.first().copied().unwrap_or([0.0; 4]);
    let v = [0, 1, 2, 3].map(|i| x * b1[i] - b2[i] + c0[i]);
    (v, x * d1 - d2 + b1[1])
}

/// Number of Chebyshev nodes of a slender-body table (in ln α) and of an RFT table (in α) to
/// start with, and the most a table doubles to.
pub const SBT_NODES: usize = 41;
pub const RFT_NODES: usize = 49;
pub const MAX_NODES: usize = 321;
/// Where a slender-body table read back is checked against a solve (`from_parts`): x = 0.3 of
/// the series' variable (α ≈ 1.77 at L/R = 20, 1.00 at 100), between the nodes of every table, and to what
/// share of each function's largest coefficient (its interpolation is to 1e-9).
const CHECK_X: f64 = 0.3;
const CHECK_TOL: f64 = 1e-7;

/// Drops the trailing coefficients below 1e-16 of the largest (evaluation cost only).
fn chop(mut s: Vec<f64>) -> Vec<f64> {
    let top = s.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    while s.len() > 2 && s.last().unwrap().abs() <= 1e-16 * top {
        s.pop();
    }
    s
}

/// Equal parts of x ∈ [-1, 1] that a table is evaluated by, and the most Chebyshev terms each
/// part's series may take: a short series per part costs a tenth of the whole one (80-160
/// terms), and reproduces it to round-off (`tests::pieces_are_the_series`).
pub const PIECES: usize = 16;
const PIECE_TERMS: usize = 28;
const PIECE_CHOP: f64 = 1e-14;

/// The part of x ∈ [-1, 1] and the local variable y ∈ [-1, 1] in it.
#[inline]
fn part(x: f64) -> (usize, f64) {
    let u = (x + 1.0) * (0.5 * PIECES as f64);
    let m = (u.floor().max(0.0) as usize).min(PIECES - 1);
    (m, 2.0 * (u - m as f64) - 1.0)
}

/// Part `m` of the four packed series and of r's derivative in x: their interpolant at
/// `PIECE_TERMS` Chebyshev points of the part (a cosine transform), with the trailing terms
/// below `PIECE_CHOP` of each function's coefficient sum dropped: past ~8-12 terms the
/// coefficients are the whole series' own round-off (1e-16 to 4e-15 of it).
fn piece(packed: &[[f64; 4]], m: usize) -> Vec<[f64; 5]> {
    use std::f64::consts::PI;
    let n = PIECE_TERMS;
    let (lo, w) = (-1.0 + 2.0 * m as f64 / PIECES as f64, 2.0 / PIECES as f64);
    // Values at y_j = cos(π (j + 1/2) / n), x = lo + w (y + 1)/2.
    let vals: Vec<[f64; 5]> = (0..n)
        .map(|j| {
            let y = (PI * (j as f64 + 0.5) / n as f64).cos();
            let ([a, r, k, d], dr) = clenshaw4(packed, lo + 0.5 * w * (y + 1.0));
            [a, r, k, d, dr]
        })
        .collect();
    let mut c: Vec<[f64; 5]> = (0..n)
        .map(|k| {
            let mut acc = [0.0; 5];
            for (j, v) in vals.iter().enumerate() {
                let t = (PI * k as f64 * (j as f64 + 0.5) / n as f64).cos();
                for i in 0..5 {
                    acc[i] += v[i] * t;
                }
            }
            acc.map(|a| a * if k == 0 { 1.0 } else { 2.0 } / n as f64)
        })
        .collect();
    let sum: [f64; 5] = std::array::from_fn(|i| c.iter().map(|r| r[i].abs()).sum());
    while c.len() > 2 && c.last().is_some_and(|r| (0..5).all(|i| r[i].abs() <= PIECE_CHOP * sum[i])) {
        c.pop();
    }
    c
}

/// Σ c_k T_k(x) for five series at once (rows: the k-th coefficients), the recurrences side by
/// side in the pipeline.
#[inline]
fn clenshaw5(rows: &[[f64; 5]], x: f64) -> [f64; 5] {
    let (mut b1, mut b2) = ([0.0f64; 5], [0.0f64; 5]);
    for c in rows.iter().skip(1).rev() {
        for i in 0..5 {
            let b0 = 2.0 * x * b1[i] - b2[i] + c[i];
            b2[i] = b1[i];
            b1[i] = b0;
        }
    }
    let c0 = rows.first().copied().unwrap_or([0.0; 5]);
    std::array::from_fn(|i| x * b1[i] - b2[i] + c0[i])
}

/// One lane of `clenshaw5` (the same arithmetic, so the same bits as that lane).
#[inline]
fn clenshaw_lane(rows: &[[f64; 5]], lane: usize, x: f64) -> f64 {
    let (mut b1, mut b2) = (0.0f64, 0.0f64);
    for c in rows.iter().skip(1).rev() {
        let b0 = 2.0 * x * b1 - b2 + c[lane];
        b2 = b1;
        b1 = b0;
    }
    x * b1 - b2 + rows.first().map(|c| c[lane]).unwrap_or(0.0)
}

/// The coefficient functions of one model and aspect ratio, as Chebyshev series over the half
/// range α ∈ [lo, π] (α → 2π - α maps a, k, D to themselves and r to -r; `tests`), in ln α
/// for slender-body theory (whose functions vary fastest near contact) and in α for RFT.
/// Forces are in units of `unit_drag` (so θ̇ = γ k sin(α/2 - θ) as in `model.rs`).
#[derive(Debug, Clone)]
pub struct CoefficientTable {
    pub model: Model,
    pub aspect_ratio: f64,
    /// Where the series start; below, the RFT functions scaled to join smoothly (`join`),
    /// outside the valid range (`valid_alpha_min`), so flagged.
    pub lo: f64,
    pub log_map: bool,
    /// Chebyshev coefficients of a, r, k, D.
    pub series: [Vec<f64>; 4],
    /// The RFT coefficients' drag ratio for the continuation below `lo`.
    pub rft_ratio: f64,
    /// Power to tow the straightened swimmer along its axis per speed², ℛ_xx(π)/η⊥.
    pub tow: f64,
    /// The valid range starts here (`valid_alpha_min`).
    pub valid_min: f64,
    /// The continuation below `lo`: f = f_RFT · exp(p0 + p1 d + p2 d²/2 + p3 d³/6),
    /// d = α - lo, for a, r, k, D, matching the series at `lo` to the third derivative (so
    /// b = a + r' is C²). A step's error estimate across such a kink can still miss its error,
    /// so collocation clusters its points at the crossings (`time_map`) and Dormand-Prince
    /// lands a step on each (`shooting::kinks`).
    join: [[f64; 4]; 4],
    /// The four series side by side, zero-padded to one length (`clenshaw4`).
    packed: Vec<[f64; 4]>,
    /// a, r, k, D and dr/dx as `PIECES` short series over equal parts of x ∈ [-1, 1] (rows of
    /// each part's Chebyshev coefficients in its local variable, `clenshaw5`): what evaluation
    /// uses.
    pieces: Vec<Vec<[f64; 5]>>,
}

impl PartialEq for CoefficientTable {
    fn eq(&self, o: &Self) -> bool {
        self.model == o.model && self.aspect_ratio.to_bits() == o.aspect_ratio.to_bits()
    }
}
impl Eq for CoefficientTable {}

/// The table's format version (part of any cache key): bump it whenever the discretisation,
/// `TABLE_RESOLUTION`, the nodes or the model change, so that stale caches are not read.
pub const TABLE_VERSION: u32 = 1;

impl CoefficientTable {
    /// Computes the table (slender-body solves in parallel over the nodes).
    pub fn build(model: Model, aspect_ratio: f64) -> Result<CoefficientTable, Error> {
        Self::build_watched(model, aspect_ratio, &Progress::default())
    }

    /// `build`, counting solves in `progress.done` and stopping (`Error::Interrupted`) soon
    /// after `progress.cancel` is set.
    pub fn build_watched(model: Model, aspect_ratio: f64, progress: &Progress) -> Result<CoefficientTable, Error> {
        check_aspect_for(model, aspect_ratio)?;
        let unit = unit_drag(model, aspect_ratio);
        let (_, lo, log_map) = Self::domain(model, aspect_ratio);
        let n = match model {
            Model::Sbt => SBT_NODES,
            _ => RFT_NODES,
        };
        let solve = |xs: &[f64]| -> Result<Vec<Reduced>, Error> {
            xs.par_iter()
                .map(|&x| {
                    if progress.cancel.load(Ordering::Relaxed) {
                        return Err(Error::Interrupted);
                    }
                    let al = Self::from_unit(lo, log_map, x);
                    let r = reduce(&(resistance_at(model, al, 0.0, aspect_ratio, TABLE_RESOLUTION) / unit));
                    progress.done.fetch_add(1, Ordering::Relaxed);
                    Ok(r)
                })
                .collect()
        };
        // Double the intervals (the Lobatto points nest, so only the new ones are solved)
        // until the series' tails are below 1e-11 of their largest coefficient (1e-9 relative
        // interpolation is asked).
        let mut n = n - 1;
        let mut values = solve(&lobatto(n))?;
        let series = loop {
            let pick = |f: fn(&Reduced) -> f64| cheb_coeffs(&values.iter().map(f).collect::<Vec<_>>());
            let series = [pick(|c| c.a), pick(|c| c.r), pick(|c| c.k), pick(|c| c.d)];
            let resolved = series.iter().all(|s| {
                let top = s.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                s[n - 3..].iter().all(|c| c.abs() <= 1e-11 * top)
            });
            if resolved || 2 * n + 1 > MAX_NODES {
                break series.map(chop);
            }
            let fresh = solve(&lobatto(2 * n).into_iter().skip(1).step_by(2).collect::<Vec<_>>())?;
            values = (0..=2 * n).map(|j| if j % 2 == 0 { values[j / 2] } else { fresh[j / 2] }).collect();
            n *= 2;
        };
        let tow = resistance_at(model, PI, 0.0, aspect_ratio, TABLE_RESOLUTION)[(0, 0)] / unit;
        Ok(Self::assembled(model, aspect_ratio, series, tow))
    }

    /// (the valid range's lower end, where the series start, whether they are in ln α).
    fn domain(model: Model, aspect_ratio: f64) -> (f64, f64, bool) {
        let valid_min = valid_alpha_min(model, aspect_ratio);
        match model {
            Model::Sbt => (valid_min, valid_min, true),
            _ => (valid_min, 0.0, false),
        }
    }

    /// The table of (model, L/R) from its series and towing drag, joined to its continuation.
    fn assembled(model: Model, aspect_ratio: f64, series: [Vec<f64>; 4], tow: f64) -> CoefficientTable {
        let (valid_min, lo, log_map) = Self::domain(model, aspect_ratio);
        let (ep, ea) = match model {
            Model::Paper => (1.0, 0.5),
            _ => slender_coefficients(aspect_ratio),
        };
        CoefficientTable {
            model,
            aspect_ratio,
            lo,
            log_map,
            series,
            rft_ratio: ea / ep,
            tow,
            valid_min,
            join: [[0.0; 4]; 4],
            packed: Vec::new(),
            pieces: Vec::new(),
        }
        .joined()
    }

    /// A table from stored series (a disk cache), checked for shape and finiteness.
    pub fn from_parts(
        model: Model,
        aspect_ratio: f64,
        series: [Vec<f64>; 4],
        tow: f64,
    ) -> Result<CoefficientTable, Error> {
        check_aspect_for(model, aspect_ratio)?;
        if series.iter().any(|s| s.len() < 2 || s.len() > MAX_NODES || s.iter().any(|x| !x.is_finite()))
            || !(tow.is_finite() && tow > 0.0)
        {
            return Err(Error::invalid(
                "series",
                format!("2 to {MAX_NODES} finite Chebyshev coefficients per function"),
                "a damaged table",
            ));
        }
        let t = Self::assembled(model, aspect_ratio, series, tow);
        if model == Model::Sbt {
            // A table read back (from the cache) is the one of this model and L/R: its values
            // at a point between the nodes, and its towing drag, against solves there.
            let unit = unit_drag(model, aspect_ratio);
            let al = Self::from_unit(t.lo, t.log_map, CHECK_X);
            let r = reduce(&(resistance_at(model, al, 0.0, aspect_ratio, TABLE_RESOLUTION) / unit));
            let [a, rr, _, k, d] = t.series_at(al);
            let close = |x: f64, y: f64, scale: &[f64]| {
                (x - y).abs() <= CHECK_TOL * scale.iter().fold(0.0f64, |m, c| m.max(c.abs()))
            };
            let towed = resistance_at(model, PI, 0.0, aspect_ratio, TABLE_RESOLUTION)[(0, 0)] / unit;
            let agree = close(a, r.a, &t.series[0])
                && close(rr, r.r, &t.series[1])
                && close(k, r.k, &t.series[2])
                && close(d, r.d, &t.series[3])
                && (towed - tow).abs() <= CHECK_TOL * tow;
            if !agree {
                return Err(Error::invalid(
                    "series",
                    format!("the table of model 'sbt' at L/R = {aspect_ratio}"),
                    format!("one that disagrees with a slender-body solve at α = {al}"),
                ));
            }
        }
        Ok(t)
    }

    /// The RFT functions a, r, k, D at drag ratio `rft_ratio`.
    fn rft_values(&self, alpha: f64) -> [f64; 4] {
        let c = crate::model::closed_form(alpha, self.rft_ratio);
        [c.a, c.r, c.k, rft_dissipation(alpha, self.rft_ratio)]
    }

    /// Sets `join` from the series at `lo` (no continuation needed when lo = 0).
    fn joined(mut self) -> Self {
        let n = self.series.iter().map(|c| c.len()).max().unwrap_or(0);
        self.packed = (0..n).map(|k| self.series.each_ref().map(|c| c.get(k).copied().unwrap_or(0.0))).collect();
        self.pieces = (0..PIECES).map(|m| piece(&self.packed, m)).collect();
        if self.lo <= 0.0 {
            return self;
        }
        let lo = self.lo;
        let (x, x1) = self.to_unit(lo);
        // Derivatives of the map x(α) (0 for the linear one).
        let (x2, x3) = if self.log_map { (-x1 / lo, 2.0 * x1 / (lo * lo)) } else { (0.0, 0.0) };
        let h = 1e-3 * lo;
        let g: Vec<[f64; 4]> = (-2..=2).map(|k| self.rft_values(lo + k as f64 * h)).collect();
        for (i, c) in self.series.iter().enumerate() {
            let d1 = cheb_derivative(c);
            let d2 = cheb_derivative(&d1);
            let d3 = cheb_derivative(&d2);
            let (v, vx, vxx, vxxx) = (clenshaw(c, x).0, clenshaw(&d1, x).0, clenshaw(&d2, x).0, clenshaw(&d3, x).0);
            let f = [v, vx * x1, vxx * x1 * x1 + vx * x2, vxxx * x1.powi(3) + 3.0 * vxx * x1 * x2 + vx * x3];
            let gi = |k: usize| g[k][i];
            // r' of RFT exactly, so that r' joins exactly too.
            let slope =
                if i == 1 { crate::model::closed_form(lo, self.rft_ratio).dr } else { (gi(3) - gi(1)) / (2.0 * h) };
            let q = [
                gi(2),
                slope,
                (gi(3) - 2.0 * gi(2) + gi(1)) / (h * h),
                (gi(4) - 2.0 * gi(3) + 2.0 * gi(1) - gi(0)) / (2.0 * h.powi(3)),
            ];
            // Derivatives 1-3 of ln f from those of f: u1, u2 - u1², u3 - 3 u1 u2 + 2 u1³ with
            // u_k = f⁽ᵏ⁾/f.
            let logd = |f: &[f64; 4]| {
                let (u1, u2, u3) = (f[1] / f[0], f[2] / f[0], f[3] / f[0]);
                [u1, u2 - u1 * u1, u3 - 3.0 * u1 * u2 + 2.0 * u1.powi(3)]
            };
            let (lf, lg) = (logd(&f), logd(&q));
            self.join[i] = [(v / q[0]).ln(), lf[0] - lg[0], lf[1] - lg[1], lf[2] - lg[2]];
        }
        self
    }

    fn from_unit(lo: f64, log_map: bool, x: f64) -> f64 {
        if log_map {
            let (l0, l1) = (lo.ln(), PI.ln());
            (0.5 * (l0 + l1) + 0.5 * (l1 - l0) * x).exp()
        } else {
            0.5 * (lo + PI) + 0.5 * (PI - lo) * x
        }
    }

    /// (x ∈ [-1, 1], dx/dα) of α ∈ [lo, π].
    fn to_unit(&self, alpha: f64) -> (f64, f64) {
        if self.log_map {
            let (l0, l1) = (self.lo.ln(), PI.ln());
            ((2.0 * alpha.ln() - l0 - l1) / (l1 - l0), 2.0 / ((l1 - l0) * alpha))
        } else {
            ((2.0 * alpha - self.lo - PI) / (PI - self.lo), 2.0 / (PI - self.lo))
        }
    }

    /// (a, r, r', k, D) on [lo, π].
    fn series_at(&self, alpha: f64) -> [f64; 5] {
        let (x, dx) = self.to_unit(alpha);
        let (m, y) = part(x);
        let [a, r, k, d, drx] = clenshaw5(&self.pieces[m], y);
        [a, r, drx * dx, k, d]
    }

    /// (a, r, r', k, D) at any α in [0, 2π]: the series on [lo, 2π - lo] (reflected about π),
    /// outside, the RFT closed forms times the smooth factor `join`.
    pub fn evaluate(&self, alpha: f64) -> [f64; 5] {
        if self.model != Model::Sbt {
            return self.rft_evaluate(alpha);
        }
        let (al, flip) = if alpha > PI { (2.0 * PI - alpha, -1.0) } else { (alpha, 1.0) };
        let [a, r, dr, k, d] = if al >= self.lo {
            self.series_at(al)
        } else {
            // One closed form for all five (the same values as `rft_values`, to the bit).
            let c = crate::model::closed_form(al, self.rft_ratio);
            let d_rft = crate::model::power(al, 1.0, Vector2::new(0.0, c.a), 0.0, self.rft_ratio).0;
            let dd = al - self.lo;
            let e = self.join.map(|p| Self::join_factor(p, dd));
            let p = self.join[1];
            let slope = p[1] + dd * (p[2] + dd * p[3] / 2.0);
            [c.a * e[0], c.r * e[1], (c.dr + c.r * slope) * e[1], c.k * e[2], d_rft * e[3]]
        };
        // a, k, D even about π; r odd, so r' even.
        [a, flip * r, dr, k, d]
    }

    /// (a, r, r', k, D) of RFT's own models ("rft", "paper"), which are the closed forms at the
    /// table's drag ratio, exactly. Their series reproduce them to ~1e-14 of each function's
    /// scale, but b = a + r' vanishes at α = 0 and the series do not: r'(0) came out 1.5e-12
    /// for 0, b 1.2e-5 off relative at α = 1e-6, and a cycle at α0 = 0.003 1.4 × its
    /// tolerance off in Δx' (an independent check). The series still serve the checks of the
    /// reduction (tests) and the cache.
    fn rft_evaluate(&self, alpha: f64) -> [f64; 5] {
        let c = crate::model::closed_form(alpha, self.rft_ratio);
        [c.a, c.r, c.dr, c.k, rft_dissipation(alpha, self.rft_ratio)]
    }

    /// The continuation's factor exp(p0 + p1 d + p2 d²/2 + p3 d³/6) at d = α - lo (`join`).
    #[inline]
    fn join_factor(p: [f64; 4], dd: f64) -> f64 {
        (p[0] + dd * (p[1] + dd * (p[2] / 2.0 + dd * p[3] / 6.0))).exp()
    }

    /// k(α) alone (the rotation rate's coefficient, evaluated at every step; below `lo` without
    /// the other four functions, the same value as `evaluate`'s to the bit).
    #[inline]
    pub fn k(&self, alpha: f64) -> f64 {
        if self.model != Model::Sbt {
            return crate::model::closed_form(alpha, self.rft_ratio).k;
        }
        let al = if alpha > PI { 2.0 * PI - alpha } else { alpha };
        if al >= self.lo {
            let (m, y) = part(self.to_unit(al).0);
            clenshaw_lane(&self.pieces[m], 2, y)
        } else {
            crate::model::closed_form(al, self.rft_ratio).k * Self::join_factor(self.join[2], al - self.lo)
        }
    }

    /// The model's coefficients in `model.rs`'s form.
    #[inline]
    pub fn coefficients(&self, alpha: f64) -> Coefficients {
        let [a, r, dr, k, _] = self.evaluate(alpha);
        Coefficients { a, r, dr, b: a + dr, k }
    }

    /// D(α), the dissipation per α̇² at zero buoyant torque.
    #[inline]
    pub fn dissipation(&self, alpha: f64) -> f64 {
        self.evaluate(alpha)[4]
    }

    /// Whether α lies in the model's valid range.
    pub fn valid(&self, alpha: f64) -> bool {
        alpha >= self.valid_min - 1e-12 && alpha <= 2.0 * PI - self.valid_min + 1e-12
    }
}

/// D(α) of RFT in η⊥ units at drag ratio ε (the hinge held at zero force: P at q = (0, a, 0, 1)).
pub fn rft_dissipation(alpha: f64, ratio: f64) -> f64 {
    let a = crate::model::closed_form(alpha, ratio).a;
    crate::model::power(alpha, 1.0, Vector2::new(0.0, a), 0.0, ratio).0
}

/// The process-wide tables, built once per (model, L/R) and kept for the process's life (a
/// few kilobytes each), so that `Kinematics::Table` stays `Copy`.
fn registry() -> &'static Mutex<HashMap<(Model, u64), &'static CoefficientTable>> {
    static R: OnceLock<Mutex<HashMap<(Model, u64), &'static CoefficientTable>>> = OnceLock::new();
    R.get_or_init(|| Mutex::new(HashMap::new()))
}

/// The table of (model, L/R): the registered one, or built now and registered.
pub fn table(model: Model, aspect_ratio: f64) -> Result<&'static CoefficientTable, Error> {
    table_watched(model, aspect_ratio, &Progress::default())
}

/// `table`, building with `CoefficientTable::build_watched`.
pub fn table_watched(model: Model, aspect_ratio: f64, progress: &Progress) -> Result<&'static CoefficientTable, Error> {
    check_aspect_for(model, aspect_ratio)?;
    let key = (model, aspect_ratio.to_bits());
    if let Some(t) = registry().lock().unwrap().get(&key) {
        return Ok(t);
    }
    let t: &'static CoefficientTable =
        Box::leak(Box::new(CoefficientTable::build_watched(model, aspect_ratio, progress)?));
    Ok(*registry().lock().unwrap().entry(key).or_insert(t))
}

/// Registers a table loaded from a cache (replacing none already registered).
pub fn register(t: CoefficientTable) -> &'static CoefficientTable {
    let key = (t.model, t.aspect_ratio.to_bits());
    let mut reg = registry().lock().unwrap();
    if let Some(old) = reg.get(&key) {
        return old;
    }
    let t: &'static CoefficientTable = Box::leak(Box::new(t));
    reg.insert(key, t);
    t
}

/// Whether a table of (model, L/R) is registered.
pub fn is_registered(model: Model, aspect_ratio: f64) -> bool {
    registry().lock().unwrap().contains_key(&(model, aspect_ratio.to_bits()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{closed_form, power};

    /// Tirado & García de la Torre's end corrections (shared/data/cylinder_drag.json),
    /// linear in 1/p.
    fn tgt(inv_p: f64) -> (f64, f64, f64) {
        let tr = [0.50, 0.46, 0.42, 0.38, 0.33, 0.30, 0.25, 0.20, 0.17, 0.10, 0.06, 0.02, 0.00];
        let gp = [0.99, 0.97, 0.96, 0.94, 0.92, 0.91, 0.90, 0.88, 0.87, 0.86, 0.85, 0.84, 0.84];
        let ga = [0.25, 0.21, 0.18, 0.14, 0.10, 0.07, 0.03, -0.02, -0.05, -0.11, -0.15, -0.18, -0.20];
        let rt = [0.50, 0.45, 0.40, 0.35, 0.30, 0.25, 0.20, 0.15, 0.10, 0.05, 0.00];
        let dp = [-0.216, -0.260, -0.303, -0.348, -0.392, -0.436, -0.481, -0.526, -0.571, -0.616, -0.662];
        let interp = |xs: &[f64], ys: &[f64]| {
            let i = (0..xs.len() - 1).find(|&i| inv_p <= xs[i] && inv_p >= xs[i + 1]).unwrap();
            let t = (inv_p - xs[i + 1]) / (xs[i] - xs[i + 1]);
            ys[i + 1] + t * (ys[i] - ys[i + 1])
        };
        (interp(&tr, &gp), interp(&tr, &ga), interp(&rt, &dp))
    }

    fn asym(m: &Matrix4<f64>) -> f64 {
        (m - m.transpose()).abs().max() / m.abs().max()
    }

    #[test]
    fn rft_reduction_is_the_closed_form() {
        for ratio in [0.5, 0.6218, 0.9] {
            for i in 1..63 {
                let al = 0.1 * i as f64;
                let c = closed_form(al, ratio);
                let m = rft_resistance(al, 0.0, 1.0, ratio);
                let red = reduce(&m);
                assert!(
                    (red.a - c.a).abs() < 1e-12 && (red.r - c.r).abs() < 1e-12 && (red.k - c.k).abs() < 1e-12,
                    "{al} {red:?} {c:?}"
                );
                assert!(red.asymmetry < 1e-13);
                // D against model.rs's power at q = (0, a, 0, 1).
                let (p, _) = power(al, 1.0, Vector2::new(0.0, c.a), 0.0, ratio);
                assert!((red.d - p).abs() < 1e-12, "{al}: {} vs {p}", red.d);
            }
        }
    }

    #[test]
    fn rft_tables_are_the_closed_forms() {
        for (model, aspect) in [(Model::Paper, 50.0), (Model::Rft, 100.0), (Model::Rft, 20.0)] {
            let t = CoefficientTable::build(model, aspect).unwrap();
            let ratio = if model == Model::Paper {
                0.5
            } else {
                let (p, a) = slender_coefficients(aspect);
                a / p
            };
            assert!((t.tow - 2.0 * ratio).abs() < 1e-13);
            // The series, reduced from ℛ (a different path), reproduce the closed forms.
            for i in 0..200 {
                let al = 0.005 + 6.27 * i as f64 / 199.0;
                let (half, flip) = if al > PI { (2.0 * PI - al, -1.0) } else { (al, 1.0) };
                let c = closed_form(al, ratio);
                let [a, r, dr, k, d] = t.series_at(half);
                for (x, y) in [(c.a, a), (c.r, flip * r), (c.dr, dr), (c.k, k), (rft_dissipation(al, ratio), d)] {
                    assert!((x - y).abs() < 1e-12 * (1.0 + x.abs()), "{model:?} α {al}: {x} vs {y}");
                }
            }
            // What a cycle uses is the closed forms themselves, so b = a + r' is exact where it
            // vanishes (α → 0; the series' r'(0) is ~1e-12, not 0).
            for al in [0.0, 1e-6, 1e-3, 1.0, PI, 5.0, 2.0 * PI - 1e-6] {
                let (c, tc) = (closed_form(al, ratio), t.coefficients(al));
                assert_eq!((c.a, c.r, c.dr, c.k), (tc.a, tc.r, tc.dr, tc.k), "{model:?} α {al}");
                assert!(
                    (c.b - tc.b).abs() <= 4.0 * f64::EPSILON * c.b.abs(),
                    "{model:?} α {al}: b {} vs {}",
                    c.b,
                    tc.b
                );
                assert_eq!(rft_dissipation(al, ratio), t.dissipation(al));
            }
        }
    }

    #[test]
    fn symmetric_positive_definite_and_mirror_symmetric() {
        let res = Resolution::level(1);
        for (aspect, al) in [(20.0, 0.9), (50.0, 2.5), (100.0, 4.0)] {
            let m = sbt_resistance_full(al, 0.0, 1.0 / aspect, res);
            // Lorentz reciprocity, to the discretisation error of a collocation scheme.
            assert!(asym(&m) < 1e-5, "asymmetry {}", asym(&m));
            let sym = (m + m.transpose()) * 0.5;
            assert!(sym.symmetric_eigenvalues().min() > 0.0);
            // Mirror about the medial line: no coupling of (ẋ, θ̇) with (ẏ, α̇).
            for (i, j) in [(0, 1), (0, 3), (2, 1), (2, 3)] {
                assert!(
                    m[(i, j)].abs() < 1e-10 * m.abs().max() && m[(j, i)].abs() < 1e-10 * m.abs().max(),
                    "{i}{j}: {}",
                    m[(i, j)]
                );
            }
            let red = reduce(&m);
            assert!(red.asymmetry < 1e-10);
            // The mirror-reduced solve is the same system.
            assert!((sbt_resistance(al, 1.0 / aspect, res) - m).abs().max() < 1e-11 * m.abs().max());
        }
    }

    #[test]
    fn reflection_and_rotation_covariance() {
        let res = Resolution::level(0);
        let radius = 1.0 / 30.0;
        // α → 2π - α is the mirror image turned by π: ℛ(2π - α) = T ℛ(α) T, T = diag(1, -1, -1, -1);
        // so a, k, D are unchanged and r changes sign.
        let t = Matrix4::from_diagonal(&nalgebra::Vector4::new(1.0, -1.0, -1.0, -1.0));
        for al in [0.8, 2.0] {
            let (m, w) =
                (sbt_resistance_full(al, 0.0, radius, res), sbt_resistance_full(2.0 * PI - al, 0.0, radius, res));
            assert!((w - t * m * t).abs().max() < 1e-10 * m.abs().max());
            let (p, q) = (reduce(&m), reduce(&w));
            assert!(
                (p.a - q.a).abs() < 1e-10
                    && (p.k - q.k).abs() < 1e-10
                    && (p.d - q.d).abs() < 1e-10
                    && (p.r + q.r).abs() < 1e-10
            );
            // Turning the body by θ turns the hinge velocity and force: ℛ(θ) = P ℛ(0) Pᵀ.
            let th: f64 = 0.7;
            let (sn, cs) = th.sin_cos();
            let mut rot = Matrix4::identity();
            rot[(0, 0)] = cs;
            rot[(0, 1)] = -sn;
            rot[(1, 0)] = sn;
            rot[(1, 1)] = cs;
            let mt = sbt_resistance_full(al, th, radius, res);
            assert!((mt - rot * m * rot.transpose()).abs().max() < 1e-10 * m.abs().max());
        }
    }

    #[test]
    fn straight_rod_matches_tirado_and_garcia_de_la_torre() {
        // At α = π the links are one cylinder of length l = 2L and radius R, p = l/(2R) = L/R,
        // along x: ℛ_xx is axial drag, ℛ_yy transverse, ℛ_θθ rotation about the centre (μ = 1).
        for aspect in [20.0, 30.0, 50.0, 100.0] {
            let m = sbt_resistance(PI, 1.0 / aspect, TABLE_RESOLUTION);
            let (gp, ga, dp) = tgt(1.0 / aspect);
            let lnp = f64::ln(aspect);
            let (perp, par, rot) = (8.0 * PI / (lnp + gp), 4.0 * PI / (lnp + ga), 8.0 * PI / (3.0 * (lnp + dp)));
            let errs = [m[(1, 1)] / perp - 1.0, m[(0, 0)] / par - 1.0, m[(2, 2)] / rot - 1.0];
            println!("L/R {aspect}: across {:+.4} along {:+.4} rotation {:+.4}", errs[0], errs[1], errs[2]);
            assert!(errs.iter().all(|e| e.abs() < 0.03), "{errs:?}");
        }
    }

    #[test]
    fn converges_under_refinement() {
        // Levels ℓ = 0..4; the differences between successive levels must fall geometrically.
        for (aspect, al) in [(20.0, PI), (20.0, 1.2), (100.0, 0.5)] {
            let ms: Vec<Matrix4<f64>> =
                (0..5).map(|l| sbt_resistance(al, 1.0 / aspect, Resolution::level(l))).collect();
            let diffs: Vec<f64> = (0..4).map(|l| (ms[l + 1] - ms[l]).abs().max() / ms[4].abs().max()).collect();
            let orders: Vec<f64> = (0..3).map(|l| (diffs[l] / diffs[l + 1]).log2()).collect();
            println!(
                "L/R {aspect} α {al}: level differences {:?}, log2 ratios {orders:.2?}",
                diffs.iter().map(|d| format!("{d:.2e}")).collect::<Vec<_>>()
            );
            for l in 0..3 {
                assert!(diffs[l + 1] < 0.5 * diffs[l], "{diffs:?}");
            }
            assert!(diffs[2] < 1e-5, "{diffs:?}");
        }
    }

    #[test]
    fn tends_to_rft_as_links_get_slender() {
        // The relative difference from RFT with the slender-body coefficients is O(1/ln(L/R)).
        let mut last = [f64::INFINITY; 3];
        for aspect in [20.0, 1e3, 1e6, 1e12] {
            let unit = unit_drag(Model::Sbt, aspect);
            let (ep, ea) = slender_coefficients(aspect);
            let mut now = [0.0; 3];
            for (n, al) in [1.0, 2.0, 3.0].iter().enumerate() {
                let s = reduce(&(sbt_resistance(*al, 1.0 / aspect, Resolution::level(0)) / unit));
                let c = closed_form(*al, ea / ep);
                now[n] = ((s.k / c.k - 1.0).abs()).max((s.a / c.a - 1.0).abs());
            }
            println!("L/R {aspect:e}: max relative difference from RFT {now:.3?}");
            for n in 0..3 {
                assert!(now[n] < last[n]);
            }
            last = now;
        }
        assert!(last.iter().all(|&d| d < 0.05));
    }

    #[test]
    fn pieces_are_the_series() {
        for (model, aspect) in [(Model::Sbt, 20.0), (Model::Sbt, 100.0), (Model::Rft, 100.0)] {
            let t = table(model, aspect).unwrap();
            let top: [f64; 4] = std::array::from_fn(|i| t.series[i].iter().map(|c| c.abs()).sum());
            let (mut worst, mut worst_dr, mut terms) = (0.0f64, 0.0f64, 0);
            for j in 0..=4000 {
                let x = -1.0 + 2.0 * j as f64 / 4000.0;
                let (whole, dr) = clenshaw4(&t.packed, x);
                let (m, y) = part(x);
                let v = clenshaw5(&t.pieces[m], y);
                for i in 0..4 {
                    worst = worst.max((v[i] - whole[i]).abs() / top[i]);
                }
                worst_dr = worst_dr.max((v[4] - dr).abs() / top[1]);
                terms = terms.max(t.pieces[m].len());
            }
            println!("{model:?} L/R {aspect}: pieces of up to {terms} terms (the whole series {}), worst {worst:.1e}, r' {worst_dr:.1e}", t.packed.len());
            assert!(worst < 2e-14 && worst_dr < 2e-13, "{worst} {worst_dr}");
            assert!(terms < PIECE_TERMS, "a piece kept all its terms: not resolved");
        }
    }

    #[test]
    fn table_interpolates_the_solves() {
        for aspect in [20.0, 100.0] {
            let t = table(Model::Sbt, aspect).unwrap();
            // The fused evaluation is the four single ones, to the bit.
            for j in 0..=200 {
                let x = -1.0 + 0.01 * j as f64;
                let (v, dr) = clenshaw4(&t.packed, x);
                for (vi, series) in v.iter().zip(&t.series) {
                    assert_eq!(vi.to_bits(), clenshaw(series, x).0.to_bits());
                }
                assert_eq!(dr.to_bits(), clenshaw(&t.series[1], x).1.to_bits());
            }
            let unit = unit_drag(Model::Sbt, aspect);
            let mut worst: f64 = 0.0;
            for al in [t.lo * 1.01, 0.77, 1.9, 2.8, PI - 0.01, 2.0 * PI - 1.3] {
                let s = reduce(&(sbt_resistance(al, 1.0 / aspect, TABLE_RESOLUTION) / unit));
                let [a, r, _, k, d] = t.evaluate(al);
                for (x, y, scale) in [(s.a, a, s.a), (s.r, r, 1.0), (s.k, k, s.k), (s.d, d, s.d)] {
                    worst = worst.max((x - y).abs() / scale.abs());
                }
                // r' against a central difference of the solves.
                let h = 1e-4;
                let rr = |x: f64| reduce(&sbt_resistance(x, 1.0 / aspect, TABLE_RESOLUTION)).r;
                let fd = (rr(al + h) - rr(al - h)) / (2.0 * h);
                assert!((fd - t.evaluate(al)[2]).abs() < 1e-6, "r' at {al}: {fd} vs {}", t.evaluate(al)[2]);
            }
            println!("table at L/R = {aspect}: worst relative interpolation error {worst:.2e}");
            assert!(worst < 1e-9, "{worst}");
            // Continuous where the series hand over to the scaled RFT continuation.
            let (below, above) = (t.evaluate(t.lo * (1.0 - 1e-12)), t.evaluate(t.lo));
            assert!((0..5).all(|i| (below[i] - above[i]).abs() < 1e-9 * (1.0 + above[i].abs())), "{below:?} {above:?}");
            // Slopes and curvatures join too (second differences across lo).
            let h = 1e-3 * t.lo;
            for i in [0usize, 1, 3, 4] {
                let f = |x: f64| t.evaluate(x)[i];
                let (l1, r1) = ((f(t.lo) - f(t.lo - h)) / h, (f(t.lo + h) - f(t.lo)) / h);
                let (l2, r2) = (
                    (f(t.lo) - 2.0 * f(t.lo - h) + f(t.lo - 2.0 * h)) / (h * h),
                    (f(t.lo + 2.0 * h) - 2.0 * f(t.lo + h) + f(t.lo)) / (h * h),
                );
                assert!(
                    (l1 - r1).abs() < 1e-2 * (1.0 + r1.abs()) && (l2 - r2).abs() < 0.05 * (1.0 + r2.abs()),
                    "function {i}: slopes {l1} {r1}, curvatures {l2} {r2}"
                );
            }
            // k alone is evaluate's k to the bit, on both sides of lo and reflected.
            for j in 0..=400 {
                let x = 2.0 * PI * j as f64 / 400.0;
                assert_eq!(t.k(x).to_bits(), t.evaluate(x)[3].to_bits(), "α {x}");
            }
            // Below lo: the RFT functions (`rft_values`) times the factors.
            for x in [1e-3 * t.lo, 0.3 * t.lo, 0.9 * t.lo] {
                let (g, v) = (t.rft_values(x), t.evaluate(x));
                for (i, j) in [(0usize, 0usize), (1, 1), (2, 3), (3, 4)] {
                    let want = g[i] * CoefficientTable::join_factor(t.join[i], x - t.lo);
                    assert!((v[j] - want).abs() <= 1e-15 * want.abs(), "function {i} at {x}: {} vs {want}", v[j]);
                }
            }
            // The continuation stays finite and signed as RFT's down to α = 0.
            for x in [0.0, 0.25 * t.lo, 0.5 * t.lo] {
                let v = t.evaluate(x);
                assert!(v.iter().all(|y| y.is_finite()) && v[3] > 0.0 && v[4] > 0.0 && v[0] >= 0.0, "{v:?}");
            }
        }
    }
}
