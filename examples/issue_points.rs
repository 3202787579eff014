//! The issue-12 timing points in Rust alone, one thread (`cargo run --release --example
//! issue_points -- [auto|dopri5|collocation] [reps]`): the 25 points α0 ∈ linspace(0.5, 6, 5) ×
//! γ ∈ geomspace(0.1, 10, 5) and the 30×30 map α0 = linspace(0.2, 6, 30), γ = geomspace(0.1,
//! 10, 30), at rtol 1e-8, atol 1e-10; best of `reps` runs, with the work done.

use std::time::Instant;

use twolink::limit_cycle::Integrator;
use twolink::{limit_cycle, CycleOptions, Stroke, Swimmer};

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect()
}

fn geomspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    linspace(a.ln(), b.ln(), n).into_iter().map(f64::exp).collect()
}

fn run(points: &[(f64, f64)], o: &CycleOptions, reps: usize) -> (f64, usize, usize, usize, usize) {
    let mut best = f64::INFINITY;
    let (mut nfev, mut bad, mut iterations, mut points_n) = (0, 0, 0, 0);
    for _ in 0..reps {
        let start = Instant::now();
        nfev = 0;
        bad = 0;
        iterations = 0;
        points_n = 0;
        for &(a0, g) in points {
            let c = limit_cycle(&Swimmer::new(g, 0.5).unwrap(), &Stroke::sinusoid(a0).unwrap(), o);
            nfev += c.stats.nfev;
            iterations += c.iterations;
            points_n += c.points;
            bad += usize::from(!c.converged());
        }
        best = best.min(start.elapsed().as_secs_f64());
    }
    (best, nfev, bad, iterations, points_n)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let integrator = Integrator::from_name(args.get(1).map(String::as_str).unwrap_or("auto")).unwrap();
    let reps = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let mut o = CycleOptions::new(1e-8, 1e-10).unwrap();
    o.integrator = integrator;
    let grid = |a: Vec<f64>, g: Vec<f64>| a.iter().flat_map(|&a| g.iter().map(move |&g| (a, g))).collect::<Vec<_>>();
    let p25 = grid(linspace(0.5, 6.0, 5), geomspace(0.1, 10.0, 5));
    let map = grid(linspace(0.2, 6.0, 30), geomspace(0.1, 10.0, 30));
    let (t, nfev, bad, it, pts) = run(&p25, &o, reps);
    println!("{}: 25 points {:.1} us per point, {nfev} evaluations, {it} Newton iterations, {pts} final points, {bad} not converged", integrator.name(), t / 25.0 * 1e6);
    let (t, nfev, bad, it, pts) = run(&map, &o, reps.div_ceil(2));
    println!(
        "{}: map 30x30 {:.1} ms, {nfev} evaluations, {it} Newton iterations, {pts} final points, {bad} not converged",
        integrator.name(),
        t * 1e3
    );
}
