"""The geometry of the net motion (issue 4): the fields against finite differences of the
equations of motion, Stokes's theorem against the time integral, and the linearised theory
(paper Eq. 6-7) against the exact limit cycles. References are docs/model.md's formulas written
out here, SciPy, and the general 3×3 RFT solve, not the code under test."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import twolink
from twolink import Fourier, _core, geometry, linearized

TAU = 2 * math.pi
_trapezoid = getattr(np, "trapezoid", None) or np.trapz  # numpy < 2 has only trapz


# --- docs/model.md's closed forms at the paper's drag ratio, written out independently ---------

def a_model(al):
    return np.sin(al / 2) / (3 - np.cos(al))


def r_model(al):
    return 2 * np.cos(al / 2) / (3 + np.cos(al))


def b_model(al, h=1e-5):
    return a_model(al) + (r_model(al + h) - r_model(al - h)) / (2 * h)


def c_theta_model(al, th, gamma):
    return 3 * gamma * (3 + np.cos(al)) / (3 - np.cos(al)) * np.sin(al / 2 - th)


B_ROOTS = [brentq(b_model, 1.0, 3.0, xtol=1e-14), brentq(b_model, 3.5, 5.0, xtol=1e-14)]


def cycle(stroke, gamma, **kw):
    c = twolink.limit_cycle(stroke, gamma, rtol=1e-10, atol=1e-12, **kw)
    assert c.converged, c.message
    return c


# --- fields ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def points():
    rng = np.random.default_rng(4)
    return rng.uniform(0.05, TAU - 0.05, 40), rng.uniform(-math.pi, math.pi, 40)


@pytest.mark.parametrize("ratio", [0.5, 0.3, 1.0])
def test_connection_is_the_shape_rate_derivative_of_the_rft_velocities(points, ratio):
    # ẋ = A α̇ + drift: the derivative of the velocities in α̇ (a central difference, exact for
    # this affine dependence) from the general 3×3 RFT solve (Eq. 1-2) is the connection.
    al, th = points
    h = 1e-3
    v = {s: _core.velocities(al, th, np.full_like(al, s * h), 0.7, ratio, "rft") for s in (1, -1)}
    ax, ay = twolink.connection(al, th, frame="rotation", drag_ratio=ratio)
    np.testing.assert_allclose(ax, (v[1]["xc_dot"] - v[-1]["xc_dot"]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(ay, (v[1]["yc_dot"] - v[-1]["yc_dot"]) / (2 * h), atol=1e-8)
    hx, hy = twolink.connection(al, th, frame="hinge", drag_ratio=ratio)
    np.testing.assert_allclose(hx, (v[1]["x_dot"] - v[-1]["x_dot"]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(hy, (v[1]["y_dot"] - v[-1]["y_dot"]) / (2 * h), atol=1e-8)
    # The centre of rotation (x', y') = hinge + r e(θ): its α̇-part adds r'(α) e(θ), with r the
    # centre of a pure buoyant rotation (ẋ = r θ̇ at θ = 0) from the RFT solve.
    def r_rft(a):
        v = _core.rft_velocity(a, 0.0, 0.0, 1.0, ratio)
        return v[0] / v[2]

    rp = np.array([(r_rft(a + 1e-4) - r_rft(a - 1e-4)) / 2e-4 for a in al])
    np.testing.assert_allclose(ax, hx - rp * np.sin(th), atol=1e-6)
    np.testing.assert_allclose(ay, hy + rp * np.cos(th), atol=1e-6)


def test_connection_and_rotation_at_the_papers_ratio_are_eq_3_and_5(points):
    al, th = points
    ax, ay = twolink.connection(al, th)
    np.testing.assert_allclose(ax, -np.sin(th) * b_model(al), atol=1e-9)
    np.testing.assert_allclose(ay, np.cos(th) * b_model(al), atol=1e-9)
    hx, hy = twolink.connection(al, th, "hinge")
    np.testing.assert_allclose(hx, -np.sin(th) * a_model(al), atol=1e-14)
    np.testing.assert_allclose(hy, np.cos(th) * a_model(al), atol=1e-14)
    np.testing.assert_allclose(twolink.buoyant_rotation(al, th, 1.3), c_theta_model(al, th, 1.3), atol=1e-12)


@pytest.mark.parametrize("ratio", [0.5, 0.25])
def test_buoyant_rotation_is_the_rotation_rate_without_shape_change(points, ratio):
    al, th = points
    v = _core.velocities(al, th, np.zeros_like(al), 2.5, ratio, "rft")
    np.testing.assert_allclose(twolink.buoyant_rotation(al, th, 2.5, drag_ratio=ratio), v["theta_dot"], atol=1e-10)
    assert twolink.buoyant_rotation(1.0, 0.5, 2.0) == pytest.approx(0.0, abs=1e-15)  # θ = α/2: equilibrium


@pytest.mark.parametrize("ratio", [0.5, 0.7])
def test_curls_are_minus_the_theta_derivative_of_the_connection(ratio):
    al, th = np.meshgrid(np.linspace(0.1, 6.1, 25), np.linspace(-3.0, 3.0, 25))
    h = 1e-5
    px, py = twolink.connection(al, th + h, drag_ratio=ratio)
    mx, my = twolink.connection(al, th - h, drag_ratio=ratio)
    cx, cy = twolink.curl(al, th, drag_ratio=ratio)
    assert cx.shape == al.shape
    np.testing.assert_allclose(cx, -(px - mx) / (2 * h), atol=1e-9)
    np.testing.assert_allclose(cy, -(py - my) / (2 * h), atol=1e-9)


def test_fields_broadcast_and_scalars_give_floats():
    ax, ay = twolink.connection(np.linspace(0.1, 3, 3)[:, None], np.linspace(-1, 1, 4))
    assert ax.shape == ay.shape == (3, 4)
    assert twolink.buoyant_rotation(np.ones((2, 1)), np.zeros(5), 1.0).shape == (2, 5)
    x, y = twolink.curl(1.0, 0.25)
    assert type(x) is float and type(y) is float
    assert type(twolink.buoyant_rotation(1, 0, 1)) is float
    assert type(twolink.connection(1.0, 0.0, "hinge")[0]) is float
    assert twolink.curl([1.0, 2.0], 0.0)[0].shape == (2,)


@pytest.mark.parametrize("call, exc, word", [
    (lambda: twolink.connection(1.0, 0.0, frame="body"), ValueError, "frame"),
    (lambda: twolink.connection(1.0, 0.0, frame=1), TypeError, "frame"),
    (lambda: twolink.connection("1", 0.0), TypeError, "alpha"),
    (lambda: twolink.curl(1.0, [0.0, np.nan]), ValueError, "theta"),
    (lambda: twolink.curl(1.0 + 2j, 0.0), TypeError, "alpha"),
    (lambda: twolink.curl(np.ones(3), np.ones(4)), ValueError, "broadcast"),
    (lambda: twolink.curl(1.0, 0.0, drag_ratio=2.0), ValueError, "drag_ratio"),
    (lambda: twolink.buoyant_rotation(1.0, 0.0, 0.0), ValueError, "gamma"),
    (lambda: twolink.buoyant_rotation(1.0, 0.0, "1"), TypeError, "gamma"),
])
def test_fields_reject_bad_input_naming_the_argument(call, exc, word):
    with pytest.raises(exc, match=word):
        call()


# --- Stokes's theorem --------------------------------------------------------------------------

def _branches(c, n=400):
    """θ on the rising and the falling branch at the same α (the sinusoid: t and π - t)."""
    t = np.linspace(-math.pi / 2, math.pi / 2, n)[1:-1]
    lo = np.interp(np.mod(t, TAU), c.t, c.theta)
    hi = np.interp(np.mod(math.pi - t, TAU), c.t, c.theta)
    return c.stroke(t)[0], lo, hi


@pytest.mark.parametrize("alpha0, gamma, crossings", [
    (0.3, 1 / 6, ""),      # small stroke: both curls positive
    (1.5, 1 / 6, ""),
    (3.0, 0.3, "b"),       # α beyond the first zero of b(α)
    (5.0, 1.0, "b cos"),   # beyond both zeros of b, and across θ = π/2
    (6.0, 0.2, "b cos"),
    (6.0, 3.0, "b cos"),
])
def test_stokes_displacement_is_the_time_integral(alpha0, gamma, crossings):
    c = cycle(alpha0, gamma, samples=4001)
    al, lo, hi = _branches(c)
    # The loop runs counter-clockwise: the rising branch below the falling one.
    assert np.all(hi - lo > 0)
    # Where the curls change sign, check that it happens inside the loop.
    if "b" in crossings:
        inside = [r for r in B_ROOTS if al.min() < r < al.max()]
        assert inside, "no zero of b(α) inside the loop"
        for r in inside:
            i = np.argmin(abs(al - r))
            assert hi[i] - lo[i] > 1e-3
    if "cos" in crossings:
        assert np.any((lo < math.pi / 2 - 1e-3) & (hi > math.pi / 2 + 1e-3)), "θ = π/2 does not cross the loop"
    s = np.linspace(0.02, 0.98, 25)
    th = lo[:, None] + s[None, :] * (hi - lo)[:, None]
    cx, cy = twolink.curl(np.broadcast_to(al[:, None], th.shape), th)
    if crossings:
        assert cx.min() < 0 < cx.max() and cy.min() < 0 < cy.max(), "the curls do not change sign inside"
    else:
        assert cx.min() > 0 and cy.min() > 0, "small strokes: both curls positive inside"
    dx, dy = c.stokes_displacement()
    assert dx == pytest.approx(c.dx, rel=1e-6)
    assert dy == pytest.approx(c.dy, rel=1e-6)


@pytest.mark.parametrize("stroke, gamma", [
    (Fourier(2.0, [0.3], [1.5]), 0.5),
    (Fourier(2.5, [0.3, 0.2], [1.5, -0.4]), 0.5),   # two harmonics, still one max and one min
    (Fourier(1.5, [0.0], [-1.5]), 1 / 6),          # the paper's stroke run backwards in time
])
def test_stokes_displacement_for_general_strokes(stroke, gamma):
    c = cycle(stroke, gamma, samples=4001)
    dx, dy = c.stokes_displacement()
    assert dx == pytest.approx(c.dx, rel=1e-6)
    assert dy == pytest.approx(c.dy, rel=1e-6)
    # θ lags α whichever way α is driven: the loop is counter-clockwise.
    shoelace = geometry.shoelace_area(c.alpha[:-1], c.theta[:-1])
    assert c.enclosed_area > 0
    assert c.enclosed_area == pytest.approx(shoelace, rel=1e-4)


def test_enclosed_area_is_the_loops_signed_area():
    c = cycle(3.0, 0.3, samples=4001)
    assert c.enclosed_area == pytest.approx(geometry.shoelace_area(c.alpha[:-1], c.theta[:-1]), rel=1e-5)
    # The time integral of -θ α̇ over the period is the same area (Green's theorem, P = -θ).
    t = np.linspace(0, TAU, 4001)
    th = c.trajectory(t)["theta"]
    _, ad = c.stroke(t)
    assert c.enclosed_area == pytest.approx(_trapezoid(-th * ad, t), rel=1e-5)


def test_geometry_refuses_what_it_cannot_do():
    wiggle = Fourier(2.0, [0.0, 0.0], [0.5, 0.8])  # two maxima of α per period
    c = cycle(wiggle, 0.5)
    # The message says what is supported and what to use instead (it spoke of "the strip
    # decomposition"), for both methods, and the README lists the limit beside them.
    says = (r"stokes_displacement and enclosed_area support only strokes with one maximum and one minimum of α "
            r"per period .*; this stroke has 2 of each.* Its displacement per period is the cycle's dx, dy")
    with pytest.raises(NotImplementedError, match=says):
        c.stokes_displacement()
    with pytest.raises(NotImplementedError, match=says):
        c.enclosed_area
    readme = (Path(__file__).parent.parent / "README.md").read_text(encoding="utf-8")
    listed = readme[readme.index("c.stokes_displacement()"):]
    assert "only for strokes with one maximum and one minimum of α per period" in listed[:600]
    stuck = twolink.limit_cycle(3.0, 0.3, max_periods=2, theta_guess=3.0, rtol=1e-12)
    assert not stuck.converged
    with pytest.raises(ValueError, match="did not converge"):
        stuck.stokes_displacement()
    with pytest.raises(ValueError, match="nodes"):
        cycle(1.0, 1.0).stokes_displacement(nodes=1)


# --- the linearised theory (Eq. 6-7) -----------------------------------------------------------

def test_eq7_solves_the_linearised_equation():
    t = np.linspace(0, TAU, 201)
    for a0, g in [(0.5, 1 / 6), (2.0, 3.0)]:
        k, h = 6 * g, 1e-6
        dth = (linearized.theta(t + h, a0, g) - linearized.theta(t - h, a0, g)) / (2 * h)
        al = a0 / 2 * (1 + np.sin(t))
        np.testing.assert_allclose(dth + k * linearized.theta(t, a0, g), k * al / 2, atol=1e-8)
        assert linearized.theta(0.0, a0, g) == pytest.approx(linearized.theta(TAU, a0, g), abs=1e-14)
        # Its area (with the π) is the ellipse's, by the shoelace formula of a dense sampling.
        s = np.linspace(0, TAU, 20001)[:-1]
        area = geometry.shoelace_area(linearized.alpha(s, a0), linearized.theta(s, a0, g))
        assert linearized.area(a0, g) == pytest.approx(area, rel=1e-7)


def test_linearised_area_peaks_at_gamma_one_sixth():
    best = minimize_scalar(lambda lg: -linearized.area(1.0, math.exp(lg)), bounds=(-5, 3), method="bounded",
                           options={"xatol": 1e-10})
    assert math.exp(best.x) == pytest.approx(1 / 6, rel=1e-5)
    # The exact cycles' areas peak there too as α0 → 0.
    exact = minimize_scalar(lambda lg: -cycle(0.05, math.exp(lg)).enclosed_area, bounds=(-3.5, 0.0),
                            method="bounded", options={"xatol": 1e-4})
    assert math.exp(exact.x) == pytest.approx(1 / 6, rel=0.01)


SMALL = np.array([0.05, 0.1, 0.2, 0.4])


@pytest.mark.parametrize("gamma", [1 / 6, 1.0])
def test_eq7_error_shrinks_like_alpha0_squared_relative_to_the_cycle(gamma):
    # The exact rate γ k(α) sin(α/2 - θ) differs from 6γ (α/2 - θ) by O(α0³) (the cube of the
    # sine and the α² term of k), so |θ_exact - θ_lin| = O(α0³), O(α0²) relative to the size
    # α0 of the cycle: log(max error / α0) against log α0 has slope 2.
    rel = []
    for a0 in SMALL:
        c = twolink.limit_cycle(a0, gamma, rtol=1e-12, atol=1e-14, samples=1001)
        rel.append(np.max(np.abs(c.theta - linearized.theta(c.t, a0, gamma))) / a0)
    slope = np.polyfit(np.log(SMALL), np.log(rel), 1)[0]
    assert 1.85 < slope < 2.15, (slope, rel)
    assert rel[0] < 2e-4


@pytest.mark.parametrize("gamma", [1 / 6, 1.0])
def test_small_stroke_displacement_matches_the_exact_cycle(gamma):
    err = {"ellipse": [], "leading": []}
    for a0 in SMALL:
        c = twolink.limit_cycle(a0, gamma, rtol=1e-12, atol=1e-14)
        for name, (dx, dy) in (("ellipse", linearized.displacement(a0, gamma)),
                               ("leading", linearized.displacement_leading(a0, gamma))):
            err[name].append(max(abs(dx / c.dx - 1), abs(dy / c.dy - 1)))
    for name, e in err.items():
        slope = np.polyfit(np.log(SMALL), np.log(e), 1)[0]
        assert 1.8 < slope < 2.2, (name, slope, e)
        assert e[0] < 1e-3, (name, e)
        assert np.all(np.diff(e) > 0), (name, e)


def test_b1_is_the_slope_of_b_at_zero():
    for ratio in (0.5, 0.2, 0.9):
        b = _core.coefficients(np.array([1e-4]), ratio, "closed_form")["b"][0]
        assert linearized.b1(ratio) == pytest.approx(b / 1e-4, rel=1e-6)
    assert linearized.b1() == 0.25
    assert linearized.area(1.0, 1 / 6) == pytest.approx(math.pi / 16)
    with pytest.raises(ValueError, match="alpha0"):
        linearized.theta(0.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="gamma"):
        linearized.area(1.0, 0.0)
