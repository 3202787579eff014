//! The Dormand-Prince 5(4) Butcher tableau with its FSAL seventh stage, the embedded error
//! weights and Shampine's dense-output polynomial.
//!
//! Source: J. R. Dormand & P. J. Prince, "A family of embedded Runge-Kutta formulae",
//! J. Comput. Appl. Math. 6 (1980) 19-26; error weights E = b5 - b4 and the dense output
//! matrix P as in L. F. Shampine, "Some practical Runge-Kutta formulas", Math. Comp. 46 (1986)
//! 135-150 (the same numbers as SciPy's `RK45`).

/// Number of stages, counting the FSAL stage k7 = f(t + h, y_new).
pub const STAGES: usize = 7;

/// Nodes c_i.
pub const C: [f64; STAGES] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];

/// Runge-Kutta matrix a_ij (lower triangular; row 6 equals B, which makes the method FSAL).
pub const A: [[f64; 6]; STAGES] = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];

/// Fifth-order weights b_i (the propagated solution).
pub const B: [f64; 6] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0];

/// Error weights E = b5 - b4 over all seven stages; they sum to zero.
pub const E: [f64; STAGES] =
    [-71.0 / 57600.0, 0.0, 71.0 / 16695.0, -71.0 / 1920.0, 17253.0 / 339200.0, -22.0 / 525.0, 1.0 / 40.0];

/// Dense output: y(t + x h) = y + h Σ_i k_i Σ_j P[i][j] x^(j+1), a 4th-order continuous extension.
pub const P: [[f64; 4]; STAGES] = [
    [1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0, -12715105075.0 / 11282082432.0],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0, 87487479700.0 / 32700410799.0],
    [0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0, -10690763975.0 / 1880347072.0],
    [0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0, 701980252875.0 / 199316789632.0],
    [0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0, -1453857185.0 / 822651844.0],
    [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0],
];

/// Order of the error estimator (the embedded 4th-order solution); step control uses 1/(q+1).
pub const ERROR_ORDER: i32 = 4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_sum_to_nodes() {
        for i in 0..STAGES {
            let s: f64 = A[i].iter().sum();
            assert!((s - C[i]).abs() < 1e-14, "row {i}: {s} vs {}", C[i]);
        }
    }

    #[test]
    fn weights_sum_to_one_and_errors_to_zero() {
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        assert!(E.iter().sum::<f64>().abs() < 1e-15);
        // FSAL: the last row of A is B.
        assert_eq!(&A[6][..], &B[..]);
    }

    #[test]
    fn fifth_order_conditions() {
        // Σ b_i c_i^(q-1) = 1/q for q = 1..5 (the bushy-tree conditions).
        for q in 1..=5 {
            let s: f64 = (0..6).map(|i| B[i] * C[i].powi(q - 1)).sum();
            assert!((s - 1.0 / q as f64).abs() < 1e-14, "q = {q}");
        }
    }

    #[test]
    fn dense_output_ends_at_the_step() {
        // At x = 1 the interpolant's weights equal b (k7 weight zero).
        for i in 0..STAGES {
            let w: f64 = P[i].iter().sum();
            let b = if i < 6 { B[i] } else { 0.0 };
            assert!((w - b).abs() < 1e-12, "stage {i}: {w} vs {b}");
        }
    }
}
