//! The geometric fields of the paper's Fig. 2 over the shape-orientation plane (α, θ): the
//! local connection (ẋ', ẏ') = A(α, θ) α̇, its curls (the constraint curvature functions, whose
//! area integral over a cycle is the net displacement), and the buoyant rotation field C_θ.

use crate::model::{closed_form, Coefficients, Swimmer};

/// In which frame the connection is expressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// The centre of buoyant rotation (x', y'), where translation comes only from α̇ (Eq. 5).
    CentreOfRotation,
    /// The hinge (x, y): the α̇ part of Eq. 3 (the buoyant drift r C_θ comes on top).
    Hinge,
}

/// The rows of the connection at (α, θ): (A_x, A_y) with ẋ = A_x α̇, ẏ = A_y α̇.
#[inline]
pub fn connection(alpha: f64, theta: f64, frame: Frame, ratio: f64) -> (f64, f64) {
    let co: Coefficients = closed_form(alpha, ratio);
    let g = match frame {
        Frame::CentreOfRotation => co.b,
        Frame::Hinge => co.a,
    };
    let (s, c) = theta.sin_cos();
    (-s * g, c * g)
}

/// The curls -∂A_x'/∂θ = cos θ · b(α) and -∂A_y'/∂θ = sin θ · b(α) (docs/model.md): over a loop
/// traversed counter-clockwise in (α, θ), Δx' and Δy' are their integrals over the region.
#[inline]
pub fn curl(alpha: f64, theta: f64, ratio: f64) -> (f64, f64) {
    let b = closed_form(alpha, ratio).b;
    let (s, c) = theta.sin_cos();
    (c * b, s * b)
}

/// C_θ(α, θ), the buoyant rotation rate (Eq. 3).
#[inline]
pub fn buoyant_rotation(alpha: f64, theta: f64, swimmer: &Swimmer) -> f64 {
    swimmer.buoyant_rotation(alpha, theta).0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curl_is_minus_the_theta_derivative_of_the_connection() {
        for i in 0..30 {
            let (al, th) = (0.2 * i as f64 + 0.05, 0.37 * i as f64 - 3.0);
            let h = 1e-6;
            let (xp, yp) = connection(al, th + h, Frame::CentreOfRotation, 0.5);
            let (xm, ym) = connection(al, th - h, Frame::CentreOfRotation, 0.5);
            let (cx, cy) = curl(al, th, 0.5);
            assert!((-(xp - xm) / (2.0 * h) - cx).abs() < 1e-8);
            assert!((-(yp - ym) / (2.0 * h) - cy).abs() < 1e-8);
        }
    }
}
