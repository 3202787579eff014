"""The error-controlled Stokes displacement (issue 9, item 6): `stokes_displacement` and
`linearized.displacement` meet a tolerance by default instead of using a fixed node count.
References: the cycle's own time integral of Eq. 5 (Dormand-Prince, a different computation:
a line integral in t, not an area integral over the loop) and, for the linearised ellipse, the
line integral ∮ -sin θ b(α) dα, ∮ cos θ b(α) dα by a dense periodic trapezoid rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twolink
from twolink import Fourier, geometry, linearized

_trapezoid = getattr(np, "trapezoid", None) or np.trapz

# (stroke, γ, drag ratio): the reproducer of issue 9 first, then small drag ratios, stiff and
# soft γ, large and small strokes, and a Fourier stroke.
CASES = [
    (5.6, 0.3, 1e-3),
    (6.2, 0.05, 1e-3),
    (4.5, 0.01, 3e-3),
    (6.28, 0.0231, 3e-3),
    (3.0, 1.0, 1e-2),
    (2.0, 5.0, 0.1),
    (1.0, 0.2, 0.5),
    (0.1, 1 / 6, 0.5),
    (Fourier(3.0, [0.4, 0.0], [2.0, 0.3]), 0.5, 2e-3),
]


def _cycle(stroke, gamma, ratio):
    # Tight: at γ = 0.01 the time integral at rtol 1e-11 is itself off by 2e-8 relative.
    c = twolink.limit_cycle(stroke, gamma, drag_ratio=ratio, rtol=1e-13, atol=1e-15, integrator="dopri5")
    assert c.converged, c.message
    return c


@pytest.mark.parametrize("stroke, gamma, ratio", CASES)
def test_stokes_displacement_is_the_time_integral(stroke, gamma, ratio):
    c = _cycle(stroke, gamma, ratio)
    sx, sy = c.stokes_displacement()
    scale = math.hypot(c.dx, c.dy)
    assert abs(sx - c.dx) <= 1e-9 * scale, (sx, c.dx)
    assert abs(sy - c.dy) <= 1e-9 * scale, (sy, c.dy)


def test_a_fixed_rule_was_wrong_at_small_drag_ratio():
    # Why the default changed: b(α) peaks ≈ 1/(32 ε) high and ≈ 7√ε wide just below α = π.
    c = _cycle(5.6, 0.3, 1e-3)
    fixed = c.stokes_displacement(nodes=64)
    assert abs(fixed[1] - c.dy) > 1.0  # (-0.93, -29.9) against (0.68, -0.11)
    assert c.stokes_displacement(nodes=512) == pytest.approx((c.dx, c.dy), abs=1e-3)  # slowly, at last
    b = twolink.curl(np.linspace(3.0, math.pi, 20001), 0.0, drag_ratio=1e-3)[0]
    assert 0.8 / (32e-3) < b.max() < 1.2 / (32e-3)


@pytest.mark.parametrize("rtol", [1e-4, 1e-7])
def test_looser_tolerances_are_still_met(rtol):
    c = _cycle(5.6, 0.3, 1e-3)
    sx, sy = c.stokes_displacement(rtol=rtol, atol=1e-14)
    scale = math.hypot(c.dx, c.dy)
    assert abs(sx - c.dx) <= 10 * rtol * scale and abs(sy - c.dy) <= 10 * rtol * scale


def test_enclosed_area_is_error_controlled_too():
    c = twolink.limit_cycle(5.6, 0.3, drag_ratio=1e-3, rtol=1e-11, atol=1e-13, samples=20001, integrator="dopri5")
    assert c.enclosed_area == pytest.approx(geometry.shoelace_area(c.alpha, c.theta), rel=1e-6)


def test_unreachable_tolerance_is_a_clear_runtime_error(monkeypatch):
    c = _cycle(5.6, 0.3, 1e-3)
    monkeypatch.setattr(geometry, "MAX_INTERVALS", 12)
    with pytest.raises(RuntimeError, match="did not reach rtol=1e-10"):
        c.stokes_displacement(rtol=1e-10)


def _ellipse_line_integral(alpha0, gamma, ratio, n=400_000):
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    al, th = linearized.alpha(t, alpha0), linearized.theta(t, alpha0, gamma)
    ad = alpha0 / 2 * np.cos(t)
    b = twolink.curl(al, 0.0, drag_ratio=ratio)[0]  # cos 0 · b(α)
    return _trapezoid(-np.sin(th) * b * ad, t), _trapezoid(np.cos(th) * b * ad, t)


@pytest.mark.parametrize("alpha0, gamma, ratio", [(5.6, 0.3, 1e-3), (1.0, 1 / 6, 0.5), (3.0, 2.0, 1e-2)])
def test_linearized_displacement_is_the_line_integral_over_the_ellipse(alpha0, gamma, ratio):
    dx, dy = linearized.displacement(alpha0, gamma, drag_ratio=ratio)
    rx, ry = _ellipse_line_integral(alpha0, gamma, ratio)
    scale = math.hypot(rx, ry)
    assert abs(dx - rx) <= 1e-8 * scale and abs(dy - ry) <= 1e-8 * scale, ((dx, dy), (rx, ry))


def test_gauss_kronrod_rule():
    # The (7, 15) pair integrates polynomials of degree 13 (Gauss) and 22 (Kronrod) exactly.
    x = geometry.GK_NODES
    for k in range(23):
        exact = 0.0 if k % 2 else 2.0 / (k + 1)
        assert geometry.GK_WEIGHTS @ x ** k == pytest.approx(exact, abs=1e-15)
        if k <= 13:
            assert geometry.G7_WEIGHTS @ x ** k == pytest.approx(exact, abs=1e-15)


def test_issue_9_reproducer_at_default_settings():
    # limit_cycle(5.6, 0.3, drag_ratio=1e-3, samples=...).stokes_displacement() was (-0.93, -29.9).
    c = twolink.limit_cycle(5.6, 0.3, drag_ratio=1e-3, samples=500)
    assert c.stokes_displacement() == pytest.approx((c.dx, c.dy), abs=1e-6)
    assert c.stokes_displacement() == pytest.approx((0.68055634, -0.11141955), abs=1e-7)
