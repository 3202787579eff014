//! Benchmarks of the numerical core (issue 5): one right-hand-side evaluation of each system,
//! one period and one limit cycle with the crate's Dormand-Prince 5(4) and, like for like, with
//! `ode_solvers`' Dopri5 (the same right-hand side, tolerances, step controller constants and
//! limit-cycle algorithm), the default limit cycle (collocation where θ is stiff), and a 32×32
//! efficiency map (the paper's Fig. 4) on one thread and on all of them. The work each
//! integrator does (right-hand-side evaluations) is printed once, outside the timed loops, so
//! the cost per evaluation can be read off.
//!
//! The collocation kernels (FFT derivative, GMRES step against dense LU) and collocation cycles
//! are the `collocation` group.
//!
//! Run with `cargo bench` (a few minutes on two cores); `cargo bench -- cycle` runs one group.

use std::f64::consts::TAU;
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode};
use nalgebra::SVector;
use ode_solvers::{Dopri5, OutputType};

use twolink::collocation::{dense_step, Gmres, Spectral};
use twolink::cycle::Integrator;
use twolink::shooting::{self, ix, Frame, FullPeriod, PeriodIntegrator, PeriodMap};
use twolink::stepper::{integrate, Failure, Options, Solution, Stats, System};
use twolink::sweep::{sweep, with_threads, Progress, StrokeFamily, SweepSettings};
use twolink::{limit_cycle, CycleOptions, Kinematics, LimitCycle, Stroke, Swimmer};

const RTOL: f64 = 1e-8;
const ATOL: f64 = 1e-10;

const ALPHA0: f64 = 2.0;
/// The paper's range has its efficiency peaks near γ = 0.3; at γ = 10 the rotation is stiff.
const GAMMAS: [f64; 2] = [0.3, 10.0];
/// Where DOPRI5's stability region meets the negative real axis (Hairer & Wanner IV.2).
const DOPRI5_STABILITY: f64 = 3.307;

fn options() -> Options {
    Options { rtol: RTOL, atol: ATOL, ..Options::default() }
}

/// The crate's defaults at the benches' tolerances (`Integrator::Auto`).
fn cycle_options() -> CycleOptions {
    CycleOptions::new(RTOL, ATOL).expect("valid tolerances")
}

/// Dormand-Prince throughout, the like-for-like match of `ode_limit_cycle`.
fn dopri5_options() -> CycleOptions {
    CycleOptions { integrator: Integrator::Dopri5, ..cycle_options() }
}

fn problem(gamma: f64) -> (Swimmer, Stroke) {
    (Swimmer::new(gamma, 0.5).unwrap(), Stroke::sinusoid(ALPHA0).unwrap())
}

/// θ alone, θ̇ = C_θ(α(t), θ): the cheapest system, without the variational equation.
struct Theta<'a> {
    swimmer: &'a Swimmer,
    stroke: &'a Stroke,
}

impl System<1> for Theta<'_> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, 1>) -> SVector<f64, 1> {
        let (alpha, _) = self.stroke.eval(t);
        SVector::<f64, 1>::new(self.swimmer.buoyant_rotation(alpha, y[0]).0)
    }
}

/// A twolink system handed to ode_solvers: the same right-hand side, written into its buffer.
struct Ode<S>(S);

impl<const N: usize, S: System<N>> ode_solvers::System<f64, SVector<f64, N>> for Ode<S> {
    #[inline]
    fn system(&self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>) {
        *dy = self.0.rhs(t, y);
    }
}

/// One ode_solvers run over [0, 2π].
struct OdeRun<const N: usize> {
    y: SVector<f64, N>,
    stats: Option<ode_solvers::dop_shared::Stats>,
    /// The first accepted step, to start the next period with (as twolink's `first_step`).
    first_step: f64,
}

/// ode_solvers' Dopri5 over one period with the default controller (0.9, β = 0.04, factors
/// 0.2..10, as twolink's) and a first step `h` (0: its automatic choice). Sparse output records
/// (t, y) at every accepted step (one push each), which gives the exact end state and the first
/// step; dense output at dx = 2π records only both ends but builds the dense coefficients at
/// every step and interpolates the end state. Both cost the same to within 1-3 %.
fn ode_period<const N: usize, S: System<N>>(sys: S, y0: SVector<f64, N>, h: f64, out: OutputType) -> OdeRun<N> {
    let mut stepper =
        Dopri5::from_param(Ode(sys), 0.0, TAU, TAU, y0, RTOL, ATOL, 0.9, 0.04, 0.2, 10.0, TAU, h, 100_000, 1000, out);
    let stats = stepper.integrate().ok();
    let (x, y) = stepper.results().get();
    let first_step = if x.len() >= 2 { x[1] - x[0] } else { f64::NAN };
    OdeRun { y: y.last().copied().unwrap_or(y0), stats, first_step }
}

/// ode_solvers' Dopri5 as the period integrator of twolink's own shooting driver
/// (`shooting::solve_with`: Newton on the period map with its safeguards, the full 8-state
/// period once θ0 is expected to close the cycle), each period started with the previous one's
/// first step as twolink does, so the two differ only in the integrator.
struct OdeSolvers;

impl PeriodIntegrator for OdeSolvers {
    fn period<const N: usize, S: System<N>>(&self, sys: &S, o: &Options) -> Solution<N> {
        let run =
            ode_period(Borrowed(sys), SVector::<f64, N>::zeros(), o.first_step.unwrap_or(0.0), OutputType::Sparse);
        let stats = run.stats.map_or(Stats::default(), |s| Stats {
            nfev: s.num_eval as usize,
            accepted: s.accepted_steps as usize,
            rejected: s.rejected_steps as usize,
        });
        let failure = if run.stats.is_none() { Some(Failure::TooManySteps { t: f64::NAN }) } else { None };
        Solution { y: run.y, t: TAU, stats, first_step: run.first_step, failure }
    }
}

/// A borrowed twolink system (ode_solvers takes its system by value).
struct Borrowed<'a, S>(&'a S);

impl<const N: usize, S: System<N>> System<N> for Borrowed<'_, S> {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, N>) -> SVector<f64, N> {
        self.0.rhs(t, y)
    }
}

/// twolink's shooting driver on ode_solvers' Dopri5.
fn ode_limit_cycle(swimmer: &Swimmer, stroke: &Stroke, opts: &CycleOptions) -> LimitCycle {
    shooting::solve_with(&OdeSolvers, swimmer, stroke, opts, &|| false)
}

/// θ and ln μ from θ0 over a period: the system Newton's iterations carry.
fn period_map<'a>(swimmer: &'a Swimmer, stroke: &'a Stroke, theta0: f64) -> PeriodMap<'a> {
    PeriodMap(Frame::new(swimmer, stroke, theta0, shooting::rest_scale(swimmer, stroke), true))
}

/// The full 8-state period from θ0.
fn full_period<'a>(swimmer: &'a Swimmer, stroke: &'a Stroke, theta0: f64) -> FullPeriod<'a> {
    FullPeriod(Frame::new(swimmer, stroke, theta0, shooting::rest_scale(swimmer, stroke), true))
}

/// One period of twolink's stepper on θ and ln μ.
fn twolink_period(swimmer: &Swimmer, stroke: &Stroke, theta0: f64) -> Solution<2> {
    integrate(&period_map(swimmer, stroke, theta0), 0.0, SVector::<f64, 2>::zeros(), TAU, &options(), |_| {})
}

/// Prints the work per period and per limit cycle of both integrators, how their answers
/// agree, and why a period at large γ costs what it does: the step size against the stiffness
/// λ = ∂C_θ/∂θ = -3γ (3 + cos α)/(3 - cos α) · cos(α/2 - θ) along the cycle.
fn report_work() {
    for gamma in GAMMAS {
        let (sw, st) = problem(gamma);
        let c: LimitCycle = limit_cycle(&sw, &st, &dopri5_options());
        assert!(c.converged(), "{}", c.message);
        let auto = limit_cycle(&sw, &st, &cycle_options());
        assert!(auto.converged(), "{}", auto.message);
        let o = ode_limit_cycle(&sw, &st, &dopri5_options());
        assert!(o.converged(), "ode_solvers cycle at γ = {gamma} did not converge: {}", o.message);

        // One period on the cycle, step by step: h·|λ| at each step's midpoint.
        let (mut steps, mut h_lambda_sum, mut h_lambda_max, mut lambda_integral) = (0usize, 0.0, 0.0f64, 0.0);
        let (mut lambda_min, mut lambda_max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut h_min, mut h_max) = (f64::INFINITY, 0.0f64);
        let rotation = period_map(&sw, &st, c.theta0);
        let sol = integrate(&rotation, 0.0, SVector::<f64, 2>::zeros(), TAU, &options(), |s| {
            let h = s.t - s.t_old;
            let tm = 0.5 * (s.t + s.t_old);
            // ∂C_θ/∂θ at the step's midpoint: the rate of ln μ there.
            let lambda = rotation.rhs(tm, &s.dense(tm))[1];
            steps += 1;
            h_lambda_sum += h * lambda.abs();
            h_lambda_max = h_lambda_max.max(h * lambda.abs());
            lambda_integral += h * lambda;
            lambda_min = lambda_min.min(lambda);
            lambda_max = lambda_max.max(lambda);
            h_min = h_min.min(h);
            h_max = h_max.max(h);
        });
        let ode1 = ode_period(period_map(&sw, &st, c.theta0), SVector::<f64, 2>::zeros(), 0.0, OutputType::Sparse);
        let ode1_stats = ode1.stats.expect("ode_solvers period");
        let theta_only = integrate(
            &Theta { swimmer: &sw, stroke: &st },
            0.0,
            SVector::<f64, 1>::new(c.theta0),
            TAU,
            &options(),
            |_| {},
        );
        let full =
            integrate(&full_period(&sw, &st, c.theta0), 0.0, SVector::<f64, 8>::zeros(), TAU, &options(), |_| {});

        eprintln!("\n== (α0, γ) = ({ALPHA0}, {gamma}), rtol {RTOL:e}, atol {ATOL:e} ==");
        eprintln!("one period of θ and ln μ (from θ0 on the cycle, automatic first step):");
        eprintln!(
            "  twolink      nfev {:5}  accepted {:4}  rejected {:3}",
            sol.stats.nfev, sol.stats.accepted, sol.stats.rejected
        );
        eprintln!(
            "  ode_solvers  nfev {:5}  accepted {:4}  rejected {:3}  (|Δθ(2π)| between them {:.1e})",
            ode1_stats.num_eval,
            ode1_stats.accepted_steps,
            ode1_stats.rejected_steps,
            (ode1.y[0] - sol.y[0]).abs() * shooting::rest_scale(&sw, &st)
        );
        eprintln!("  twolink θ only: nfev {}; full 8-state: nfev {}", theta_only.stats.nfev, full.stats.nfev);
        eprintln!("limit cycle (Newton periods + final 8-state period):");
        for (name, r) in [("twolink    ", &c), ("ode_solvers", &o)] {
            eprintln!(
                "  {name}  nfev {:5}  periods {}  θ0 {:.12}  Δy' {:.10e}  E {:.8e}  ln μ {:.3}  residual {:.1e}",
                r.stats.nfev, r.periods, r.theta0, r.dy, r.efficiency, r.floquet_exponent, r.residual
            );
        }
        if o.periods != c.periods {
            eprintln!(
                "  WARNING: ode_limit_cycle took {} periods, limit_cycle {}: the bench no longer mirrors limit_cycle",
                o.periods, c.periods
            );
        }
        if auto.integrator != Integrator::Dopri5 {
            eprintln!(
                "  default ({:?}): nfev {} (θ's right-hand side at the collocation points)  θ0 {:.12}  Δy' {:.10e}  E {:.8e}  ln μ {:.2}",
                auto.integrator,
                auto.stats.nfev,
                auto.theta0,
                auto.dy,
                auto.efficiency,
                auto.floquet_exponent
            );
        }
        eprintln!(
            "stiffness along the cycle: λ = ∂C_θ/∂θ in [{lambda_min:.2}, {lambda_max:.2}], ∫λ dt = {lambda_integral:.2} \
             (ln μ = {:.2}); steps h in [{h_min:.4}, {h_max:.4}], h|λ| mean {:.2}, max {:.2} \
             (DOPRI5 is stable for h|λ| < {DOPRI5_STABILITY}); stability alone needs ≥ {:.0} steps = {:.0} evaluations",
            sol.y[1],
            h_lambda_sum / steps as f64,
            h_lambda_max,
            -lambda_integral / DOPRI5_STABILITY,
            6.0 * -lambda_integral / DOPRI5_STABILITY
        );
    }
}

fn rhs(c: &mut Criterion) {
    report_work();
    let (sw, st) = problem(0.3);
    let (swimmer, stroke) = (&sw, &st);
    let t = 1.0;
    let mut g = c.benchmark_group("rhs");
    g.sample_size(20).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(2));
    let theta = Theta { swimmer, stroke };
    let y1 = SVector::<f64, 1>::new(0.6);
    g.bench_function("theta", |b| b.iter(|| theta.rhs(black_box(t), black_box(&y1))));
    let rot = period_map(swimmer, stroke, 0.6);
    let y2 = SVector::<f64, 2>::new(0.01, -0.9);
    g.bench_function("theta_log_mu", |b| b.iter(|| rot.rhs(black_box(t), black_box(&y2))));
    let period = full_period(swimmer, stroke, 0.6);
    let mut y8 = SVector::<f64, 8>::repeat(0.1);
    y8[ix::U] = 0.01;
    g.bench_function("full_8_state", |b| b.iter(|| period.rhs(black_box(t), black_box(&y8))));
    g.finish();
}

fn period(c: &mut Criterion) {
    let mut g = c.benchmark_group("period");
    g.sample_size(20).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(2));
    for gamma in GAMMAS {
        let (sw, st) = problem(gamma);
        let theta0 = limit_cycle(&sw, &st, &dopri5_options()).theta0;
        g.bench_with_input(BenchmarkId::new("twolink", gamma), &theta0, |b, &th| {
            b.iter(|| twolink_period(&sw, &st, black_box(th)))
        });
        g.bench_with_input(BenchmarkId::new("ode_solvers", gamma), &theta0, |b, &th| {
            b.iter(|| {
                ode_period(period_map(&sw, &st, black_box(th)), SVector::<f64, 2>::zeros(), 0.0, OutputType::Sparse)
            })
        });
        if gamma == GAMMAS[0] {
            // The brief's alternative: dense output at dx = 2π (only the two ends recorded).
            g.bench_with_input(BenchmarkId::new("ode_solvers_dense_dx_2pi", gamma), &theta0, |b, &th| {
                b.iter(|| {
                    ode_period(period_map(&sw, &st, black_box(th)), SVector::<f64, 2>::zeros(), 0.0, OutputType::Dense)
                })
            });
        }
    }
    g.finish();
}

fn cycle(c: &mut Criterion) {
    let mut g = c.benchmark_group("cycle");
    g.sample_size(20).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(2));
    for gamma in GAMMAS {
        let (sw, st) = problem(gamma);
        let o = dopri5_options();
        g.bench_with_input(BenchmarkId::new("twolink", gamma), &o, |b, o| {
            b.iter(|| limit_cycle(&sw, black_box(&st), o))
        });
        g.bench_with_input(BenchmarkId::new("ode_solvers", gamma), &o, |b, o| {
            b.iter(|| ode_limit_cycle(&sw, black_box(&st), o))
        });
        let auto = cycle_options();
        if auto.method(&sw) != Integrator::Dopri5 {
            let id = BenchmarkId::new(format!("twolink_default_{:?}", auto.method(&sw)).to_lowercase(), gamma);
            g.bench_with_input(id, &auto, |b, o| b.iter(|| limit_cycle(&sw, black_box(&st), o)));
        }
    }
    g.finish();
}

/// α0 = linspace(0.1, 6, 32) × γ = geomspace(0.1, 10, 32), α0 outer.
fn map_points() -> Vec<(f64, f64)> {
    let n = 32;
    let alpha0 = (0..n).map(|i| 0.1 + (6.0 - 0.1) * i as f64 / (n - 1) as f64);
    alpha0.flat_map(|a| (0..n).map(move |j| (a, 0.1 * 100f64.powf(j as f64 / (n - 1) as f64)))).collect()
}

fn map(c: &mut Criterion) {
    let settings_with = |cycle: CycleOptions| SweepSettings {
        family: StrokeFamily::Sinusoid,
        drag_ratio: 0.5,
        kinematics: Kinematics::ClosedForm,
        cycle,
    };
    // The default (collocation at the stiff points) is what is timed below.
    let settings = settings_with(cycle_options());
    let points = map_points();
    // The chunk size of the Python `map_points` binding.
    let chunk = 16;
    let run_with = |settings: &SweepSettings, threads: Option<usize>| {
        with_threads(threads, || sweep(settings, &points, chunk, &Progress::default(), |_, _| {}))
            .expect("thread pool")
            .expect("valid points")
    };
    let run = |threads: Option<usize>| run_with(&settings, threads);
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let first = run(Some(1));
    let nfev: usize = first.iter().map(|c| c.stats.nfev).sum();
    let converged = first.iter().filter(|c| c.converged()).count();
    eprintln!(
        "\n32×32 map: {converged}/{} converged, {nfev} evaluations in all ({:.0} per point); all threads = {all}",
        first.len(),
        nfev as f64 / first.len() as f64
    );
    assert_eq!(first, run(None), "thread count changed the map");
    let stiff = first.iter().filter(|c| c.integrator != Integrator::Dopri5).count();
    // For scale, once and untimed by criterion: the same map with Dormand-Prince everywhere.
    let start = std::time::Instant::now();
    let explicit = run_with(&settings_with(dopri5_options()), Some(1));
    let seconds = start.elapsed().as_secs_f64();
    let explicit_nfev: usize = explicit.iter().map(|c| c.stats.nfev).sum();
    eprintln!(
        "  default: {stiff} points by collocation; Dormand-Prince everywhere instead: {} converged, \
         {explicit_nfev} evaluations ({:.0} per point), one run on 1 thread {seconds:.2} s",
        explicit.iter().filter(|c| c.converged()).count(),
        explicit_nfev as f64 / explicit.len() as f64
    );

    let mut g = c.benchmark_group("map_32x32");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("1_thread", |b| b.iter(|| run(Some(1))));
    g.bench_function(format!("all_threads_{all}"), |b| b.iter(|| run(None)));
    g.finish();
}

/// The collocation kernels (issue 12): D θ by real FFT, Newton's step by circulant-
/// preconditioned GMRES against the dense LU it replaced, at the grid sizes cycles use; and
/// whole collocation cycles, small to large strokes.
fn collocation_kernels(c: &mut Criterion) {
    let mut g = c.benchmark_group("collocation");
    g.sample_size(20).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(2));
    for n in [32usize, 64, 128, 256] {
        let t: Vec<f64> = (0..n).map(|j| TAU * j as f64 / n as f64).collect();
        let y: Vec<f64> = t.iter().map(|t| t.sin().exp()).collect();
        let mut fft = Spectral::new(n);
        let mut out = vec![0.0; n];
        g.bench_with_input(BenchmarkId::new("fft_derivative", n), &n, |b, _| {
            b.iter(|| fft.derivative(black_box(&y), &mut out))
        });
        // ∂C_θ/∂θ = -γ k(α) cos(α/2 - θ) along a large stroke at γ = 1 and γ = 10.
        for gamma in [1.0, 10.0] {
            let d: Vec<f64> = t.iter().map(|t| -gamma * (3.75 + 2.25 * (3.0 * (1.0 + t.sin())).cos())).collect();
            let mut krylov = Gmres::new(n);
            let mut x = vec![0.0; n];
            g.bench_with_input(BenchmarkId::new(format!("gmres_step_gamma_{gamma}"), n), &n, |b, _| {
                b.iter(|| krylov.solve(&mut fft, black_box(&d), black_box(&y), &mut x, false))
            });
            g.bench_with_input(BenchmarkId::new(format!("dense_lu_step_gamma_{gamma}"), n), &n, |b, &n| {
                b.iter(|| dense_step(n, black_box(&d), black_box(&y)))
            });
        }
    }
    let mut o = cycle_options();
    o.integrator = Integrator::Collocation;
    for (alpha0, gamma) in [(0.5, 0.3), (3.0, 1.0), (6.0, 1.0), (6.0, 10.0)] {
        let sw = Swimmer::new(gamma, 0.5).unwrap();
        let st = Stroke::sinusoid(alpha0).unwrap();
        g.bench_function(format!("cycle_alpha0_{alpha0}_gamma_{gamma}"), |b| {
            b.iter(|| limit_cycle(&sw, black_box(&st), &o))
        });
    }
    g.finish();
}

criterion_group!(benches, rhs, period, cycle, map, collocation_kernels);
criterion_main!(benches);
