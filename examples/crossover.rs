//! Where collocation overtakes Dormand-Prince: the cost of one limit cycle by each over γ
//! and α0 (`cargo run --release --example crossover`). `CycleOptions::method`'s choice
//! (collocation for every closed-form problem) is set from this table; the criterion benches
//! measure the chosen paths.

use std::time::Instant;

use twolink::limit_cycle::Integrator;
use twolink::{limit_cycle, CycleOptions, Stroke, Swimmer};

fn time(sw: &Swimmer, st: &Stroke, o: &CycleOptions) -> (f64, usize) {
    let reps = 20;
    let mut c = limit_cycle(sw, st, o);
    let start = Instant::now();
    for _ in 0..reps {
        c = limit_cycle(sw, st, o);
    }
    assert!(c.converged(), "{}", c.message);
    (start.elapsed().as_secs_f64() / reps as f64 * 1e6, c.stats.nfev)
}

fn main() {
    for rtol in [1e-6, 1e-8, 1e-10] {
        println!("rtol {rtol:e}: microseconds per cycle, Dormand-Prince / collocation (λ = 6γ)");
        for gamma in [0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 2.0, 5.0, 10.0, 30.0] {
            let sw = Swimmer::new(gamma, 0.5).unwrap();
            let mut line = format!("  γ = {gamma:5}:");
            for alpha0 in [0.5, 2.0, 4.0, 6.0] {
                let st = Stroke::sinusoid(alpha0).unwrap();
                let mut o = CycleOptions::new(rtol, rtol * 1e-2).unwrap();
                o.integrator = Integrator::Dopri5;
                let (te, _) = time(&sw, &st, &o);
                o.integrator = Integrator::Collocation;
                let (tc, _) = time(&sw, &st, &o);
                line += &format!("  α0={alpha0}: {te:6.0} / {tc:6.0}");
            }
            println!("{line}");
        }
    }
}
