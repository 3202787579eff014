//! The crate's public surface (`use twolink::...`), checked against physics: the closed forms
//! against an independent nalgebra resistive-force solve (docs/model.md, "Resistive-force theory"),
//! and the limit cycle through the public API.

use std::f64::consts::{PI, TAU};

use nalgebra::{Matrix3, Vector2, Vector3};
use twolink::model::{self, closed_form, rft_coefficients, Kinematics, Swimmer, PAPER_DRAG_RATIO};

/// The paper's Eq. 3-4 at η∥/η⊥ = 1/2, as printed (docs/model.md), for the crate to meet.
mod paper {
    pub fn a(alpha: f64) -> f64 {
        (alpha / 2.0).sin() / (3.0 - alpha.cos())
    }
    pub fn r(alpha: f64) -> f64 {
        2.0 * (alpha / 2.0).cos() / (3.0 + alpha.cos())
    }
    /// r'(α) = -s³ / (2 (1 + c²)²), s = sin(α/2), c = cos(α/2).
    pub fn b(alpha: f64) -> f64 {
        let (s, c) = (alpha / 2.0).sin_cos();
        a(alpha) - s * s * s / (2.0 * (1.0 + c * c).powi(2))
    }
    pub fn c_theta(alpha: f64, theta: f64, gamma: f64) -> f64 {
        3.0 * gamma * (3.0 + alpha.cos()) / (3.0 - alpha.cos()) * (alpha / 2.0 - theta).sin()
    }
}
use twolink::sweep::{self, Progress, StrokeFamily, SweepSettings};
use twolink::{limit_cycle, CycleOptions, Error, LimitCycle, Status, Stroke};

/// A 64-bit LCG (Knuth's MMIX constants): uniform in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn unit(phi: f64) -> Vector2<f64> {
    Vector2::new(-phi.sin(), phi.cos())
}

/// The RFT balance of both links, written here from docs/model.md: per link (direction u, normal
/// n = ẑ × u, ω = θ̇ ∓ α̇/2 for the buoyant/drag arm) the drag f = -(v·n + sω) n - ε (v·u) u
/// integrates to the force -(v·n) n - ε (v·u) u - (ω/2) n and the hinge moment
/// -(v·n)/2 - ω/3. Zero net force, zero net moment with the couple γ sin(α/2 - θ).
/// Solved by LU (the core uses Cholesky).
fn rft_solve(alpha: f64, theta: f64, alpha_dot: f64, gamma: f64, ratio: f64) -> Vector3<f64> {
    rft_solve_couple(alpha, theta, alpha_dot, gamma * (0.5 * alpha - theta).sin(), ratio)
}

/// The same with the couple given directly.
fn rft_solve_couple(alpha: f64, theta: f64, alpha_dot: f64, couple: f64, ratio: f64) -> Vector3<f64> {
    let mut k = Matrix3::<f64>::zeros();
    let mut rhs = Vector3::new(0.0, 0.0, couple);
    for sign in [-1.0, 1.0] {
        let u = unit(theta + sign * 0.5 * alpha);
        let n = Vector2::new(-u.y, u.x);
        let w = sign * 0.5 * alpha_dot; // the shape part of ω
        for i in 0..2 {
            for j in 0..2 {
                k[(i, j)] += n[i] * n[j] + ratio * u[i] * u[j];
            }
            k[(i, 2)] += 0.5 * n[i];
            k[(2, i)] += 0.5 * n[i];
            rhs[i] -= 0.5 * w * n[i];
        }
        k[(2, 2)] += 1.0 / 3.0;
        rhs[2] -= w / 3.0;
    }
    k.lu().solve(&rhs).expect("the resistance matrix is invertible")
}

/// (r, k) from the solve: a unit couple, no shape change, body frame; the hinge moves at r θ̇
/// across the medial line.
fn rft_centre(alpha: f64, ratio: f64) -> (f64, f64) {
    let q = rft_solve_couple(alpha, 0.0, 0.0, 1.0, ratio);
    (q.x / q.z, q.z)
}

fn close(got: f64, want: f64, tol: f64) -> bool {
    (got - want).abs() <= tol * want.abs().max(1.0)
}

#[test]
fn closed_form_equals_the_nalgebra_rft_solve_at_one_half() {
    let mut rng = Lcg(2010);
    for _ in 0..2000 {
        let al = rng.uniform(0.01, TAU - 0.01);
        let th = rng.uniform(-PI, PI);
        let ad = rng.uniform(-3.0, 3.0);
        let g = 10f64.powf(rng.uniform(-1.0, 1.0));
        let want = rft_solve(al, th, ad, g, 0.5);
        // The paper's Eq. 3 from the public scalar functions.
        let ct = paper::c_theta(al, th, g);
        let eq3 = [
            -th.sin() * paper::a(al) * ad + paper::r(al) * ct * th.cos(),
            th.cos() * paper::a(al) * ad + paper::r(al) * ct * th.sin(),
            ct,
        ];
        let core = model::rft_velocity(al, th, ad, g, 0.5);
        let sw = Swimmer::new(g, PAPER_DRAG_RATIO).unwrap();
        let rates = sw.rates(al, ad, th);
        let swr = [rates.hinge.x, rates.hinge.y, rates.theta_dot];
        let via_rft = sw.with_kinematics(Kinematics::RftSolve).rates(al, ad, th);
        for i in 0..3 {
            assert!(
                close(eq3[i], want[i], 1e-12),
                "Eq. 3 [{i}] at α {al} θ {th} α̇ {ad} γ {g}: {} vs {}",
                eq3[i],
                want[i]
            );
            assert!(close(core[i], want[i], 1e-12), "rft_velocity [{i}]");
            assert!(close(swr[i], want[i], 1e-12), "Swimmer::rates [{i}]");
        }
        assert!(close(via_rft.theta_dot, want.z, 1e-12) && close(via_rft.hinge.x, want.x, 1e-12));
        // Eq. 5: the centre of rotation moves only with the shape, at b(α) along the medial line.
        let b = paper::b(al) * ad;
        assert!(close(rates.centre.x, -th.sin() * b, 1e-12) && close(rates.centre.y, th.cos() * b, 1e-12));
    }
}

#[test]
fn closed_form_equals_rft_coefficients_and_the_solve_at_other_ratios() {
    let mut rng = Lcg(7);
    let mut ratios = vec![1e-3, 0.05, 0.2, 0.3, 0.5, 0.8, 1.0];
    ratios.extend((0..6).map(|_| rng.uniform(0.01, 1.0)));
    for &ratio in &ratios {
        for _ in 0..100 {
            let al = rng.uniform(0.01, TAU - 0.01);
            let cf = closed_form(al, ratio);
            let rc = rft_coefficients(al, ratio);
            let (r, k) = rft_centre(al, ratio);
            let a = rft_solve(al, 0.0, 1.0, 0.0, ratio).y;
            for (name, got, want) in
                [("a", cf.a, a), ("r", cf.r, r), ("k", cf.k, k), ("a", rc.a, a), ("r", rc.r, r), ("k", rc.k, k)]
            {
                assert!(close(got, want, 1e-12), "{name} at α {al}, ratio {ratio}: {got} vs {want}");
            }
            // rft_coefficients differentiates the solve (a 5-point difference was off by ~2e-7
            // near α = π at small drag ratios).
            for al in [al, PI + 1e-3 * (al - PI)] {
                let (rc, cf) = (rft_coefficients(al, ratio), closed_form(al, ratio));
                assert!(close(rc.dr, cf.dr, 1e-11), "r' at α {al}, ratio {ratio}: {} vs {}", rc.dr, cf.dr);
            }
            // b is a + r' with the cancellation done by hand: equal to a + r' to its round-off.
            assert!((cf.b - (cf.a + cf.dr)).abs() <= 1e-15 * (cf.a.abs() + cf.dr.abs()), "b at α {al}, ratio {ratio}");
            // Full velocities at a random orientation.
            let th = rng.uniform(-PI, PI);
            let ad = rng.uniform(-3.0, 3.0);
            let g = rng.uniform(0.1, 10.0);
            let want = rft_solve(al, th, ad, g, ratio);
            let rates = Swimmer::new(g, ratio).unwrap().rates(al, ad, th);
            assert!(close(rates.hinge.x, want.x, 1e-12) && close(rates.hinge.y, want.y, 1e-12));
            assert!(close(rates.theta_dot, want.z, 1e-12));
        }
    }
}

fn options(guess: Option<f64>) -> CycleOptions {
    let mut o = CycleOptions::new(1e-10, 1e-12).unwrap();
    o.theta_guess = guess;
    o
}

fn cycle(alpha0: f64, gamma: f64, guess: Option<f64>) -> LimitCycle {
    limit_cycle(&Swimmer::new(gamma, 0.5).unwrap(), &Stroke::sinusoid(alpha0).unwrap(), &options(guess))
}

#[test]
fn limit_cycle_is_periodic_stable_and_independent_of_the_guess() {
    let mut rng = Lcg(99);
    for _ in 0..12 {
        let a0 = rng.uniform(0.1, 6.0);
        let g = 10f64.powf(rng.uniform(-1.0, 1.0));
        let c = cycle(a0, g, None);
        assert!(c.converged() && c.status == Status::Converged, "α0 {a0} γ {g}: {}", c.message);
        assert!(c.residual.abs() < 10.0 * (1e-10 * c.theta0.abs().max(1.0) + 1e-12));
        assert!(c.floquet > 0.0 && c.floquet < 1.0, "Floquet multiplier {}", c.floquet);
        // Periodic: integrating the θ equation once more from θ0 (RK4, fine fixed steps).
        let sw = Swimmer::new(g, 0.5).unwrap();
        let st = Stroke::sinusoid(a0).unwrap();
        let f = |t: f64, th: f64| sw.buoyant_rotation(st.eval(t).0, th).0;
        let n = 20_000;
        let h = TAU / n as f64;
        let mut th = c.theta0;
        for i in 0..n {
            let t = i as f64 * h;
            let k1 = f(t, th);
            let k2 = f(t + h / 2.0, th + h / 2.0 * k1);
            let k3 = f(t + h / 2.0, th + h / 2.0 * k2);
            let k4 = f(t + h, th + h * k3);
            th += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        assert!((th - c.theta0).abs() < 1e-8, "θ(2π) - θ0 = {}", th - c.theta0);
        for d in [-2.8, -1.0, 0.5, 2.8] {
            let other = cycle(a0, g, Some(c.theta0 + d));
            assert!(other.converged(), "{}", other.message);
            assert!(
                (other.theta0 - c.theta0).abs() < 1e-8,
                "α0 {a0} γ {g} guess θ0{d:+}: {} vs {}",
                other.theta0,
                c.theta0
            );
        }
        // Over a closed cycle the hinge moves as the centre of rotation, and the hinge does
        // all the work that is dissipated.
        let disp = c.dx.hypot(c.dy);
        assert!((c.hinge_dx - c.dx).abs() < 1e-8 * disp && (c.hinge_dy - c.dy).abs() < 1e-8 * disp);
        assert!((c.work - c.hinge_work).abs() < 1e-8 * c.work);
        assert!((c.efficiency - disp * disp / (TAU * TAU) / c.mean_power).abs() < 1e-13 * c.efficiency);
    }
}

#[test]
fn fourier_with_one_sine_term_is_the_sinusoid() {
    for &(a0, g) in &[(0.5, 0.1), (2.0, 1.0 / 6.0), (4.0, 0.7), (6.0, 10.0)] {
        let sin = Stroke::sinusoid(a0).unwrap();
        let four = Stroke::fourier(a0 / 2.0, vec![0.0], vec![a0 / 2.0]).unwrap();
        let mut worst: f64 = 0.0;
        for i in 0..=1000 {
            let t = TAU * i as f64 / 1000.0;
            let (x, y) = (sin.eval(t), four.eval(t));
            // α0/2 (1 + sin t) against α0/2 + α0/2 sin t: equal to the last bit or two.
            worst = worst.max((x.0 - y.0).abs()).max((x.1 - y.1).abs());
        }
        assert!(worst <= 4.0 * f64::EPSILON * a0, "stroke differs by {worst}");
        assert_eq!(four.mean(), sin.mean());
        let sw = Swimmer::new(g, 0.5).unwrap();
        // The same start (the Fourier stroke would otherwise start from half its mean angle).
        let o = options(Some(twolink::linearised::theta(&sw, &sin, 0.0)));
        let (c, d) = (limit_cycle(&sw, &sin, &o), limit_cycle(&sw, &four, &o));
        assert!(c.converged() && d.converged());
        assert_eq!(c.periods, d.periods);
        for (name, x, y) in [
            ("θ0", c.theta0, d.theta0),
            ("Δx'", c.dx, d.dx),
            ("Δy'", c.dy, d.dy),
            ("work", c.work, d.work),
            ("E", c.efficiency, d.efficiency),
        ] {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(1e-3), "{name}: sinusoid {x} vs Fourier {y}");
        }
        // From each one's default start: the same cycle to the convergence tolerance.
        let e = limit_cycle(&sw, &four, &options(None));
        assert!((e.theta0 - c.theta0).abs() < 1e-8 && (e.dx - c.dx).abs() < 1e-8);
    }
}

#[test]
fn sweep_matches_single_cycles_and_the_fourier_family() {
    let pts: Vec<(f64, f64)> = (0..10).map(|i| (0.4 + 0.55 * i as f64, 0.1 * 1.6f64.powi(i))).collect();
    let settings =
        |family| SweepSettings { family, drag_ratio: 0.5, kinematics: Kinematics::ClosedForm, cycle: options(None) };
    let s = settings(StrokeFamily::Sinusoid);
    let out =
        sweep::with_threads(None, || sweep::sweep(&s, &pts, 3, &Progress::default(), |_, _| {})).unwrap().unwrap();
    assert_eq!(out.len(), pts.len());
    for (c, &(a0, g)) in out.iter().zip(&pts) {
        assert_eq!(*c, cycle(a0, g, None));
    }
    // α0 · g(t) / max g with g = 1 + sin t is the paper's stroke.
    let f = settings(StrokeFamily::fourier_shape(1.0, vec![0.0], vec![1.0]).unwrap());
    let four = sweep::sweep(&f, &pts, 4, &Progress::default(), |_, _| {}).unwrap();
    for (c, d) in out.iter().zip(&four) {
        assert!(d.converged());
        assert!((c.theta0 - d.theta0).abs() < 1e-8 && (c.dx - d.dx).abs() < 1e-8 && (c.dy - d.dy).abs() < 1e-8);
    }
}

#[test]
fn bad_input_is_an_error_naming_the_argument() {
    let name = |e: Error| match e {
        Error::InvalidArgument { name, .. } => name,
        other => panic!("{other:?}"),
    };
    for bad in [0.0, 1e-5, TAU, -1.0, 7.0, f64::NAN, f64::INFINITY] {
        let e = Stroke::sinusoid(bad).unwrap_err();
        assert!(e.to_string().contains("[1e-4, 2π)"), "{e}");
        assert_eq!(name(e), "alpha0");
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e300] {
        assert_eq!(name(Swimmer::new(bad, 0.5).unwrap_err()), "gamma");
        assert_eq!(name(CycleOptions::new(bad, 1e-10).unwrap_err()), "rtol");
        assert_eq!(name(CycleOptions::new(1e-8, bad).unwrap_err()), "atol");
    }
    for bad in [0.0, 1e-20, -0.5, 1.0 + 1e-12, f64::NAN] {
        let e = Swimmer::new(1.0, bad).unwrap_err();
        assert!(e.to_string().contains("[1e-3, 1]"), "{e}");
        assert_eq!(name(e), "drag_ratio");
    }
    assert!(Swimmer::new(1.0, 1.0).is_ok());
    let s = SweepSettings {
        family: StrokeFamily::Sinusoid,
        drag_ratio: 0.5,
        kinematics: Kinematics::ClosedForm,
        cycle: CycleOptions::default(),
    };
    let e = sweep::sweep(&s, &[(2.0, 1.0), (0.0, 1.0)], 1, &Progress::default(), |_, _| {}).unwrap_err();
    assert_eq!(name(e), "alpha0");
}

#[test]
fn strongly_buoyant_cycles_converge() {
    // For γ above ~20 the Floquet multiplier exp(-∫ γ k cos(α/2 - θ) dt) underflows to 0: the
    // cycle is super-stable, not unstable or unconverged; its exponent is still exact.
    for &(a0, g) in &[(0.2, 20.0), (2.0, 50.0), (3.0, 1000.0)] {
        let c = limit_cycle(&Swimmer::new(g, 0.5).unwrap(), &Stroke::sinusoid(a0).unwrap(), &CycleOptions::default());
        assert!(c.converged(), "α0 {a0} γ {g}: {:?} {}", c.status, c.message);
        assert!(c.residual.abs() < 1e-7 && (0.0..1.0).contains(&c.floquet), "{} {}", c.residual, c.floquet);
        assert!(c.floquet_exponent < -100.0 && c.floquet_exponent.is_finite(), "{}", c.floquet_exponent);
        if g >= 1000.0 {
            // θ lags the equilibrium α/2 by θ̇/(γk) ≈ (α̇/2)/(γk): at t = 0, α0/(4γk(α0/2)).
            let k = closed_form(a0 / 2.0, 0.5).k;
            let lagged = a0 / 4.0 - a0 / (4.0 * g * k);
            assert!((c.theta0 - lagged).abs() < 1e-6, "θ0 {} vs {lagged}", c.theta0);
        }
    }
}
