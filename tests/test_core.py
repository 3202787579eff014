"""The Python API and physics cross-checks of issue 2 against an independent implementation:
the SciPy peer (benches/scipy_peer.py: the paper's closed form with scalar math calls, the
general RFT solve in numpy, solve_ivp). docs/model.md has the model and its convention."""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import twolink
from twolink import _core

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
import scipy_peer as peer  # noqa: E402

TAU = 2.0 * math.pi
# twolink at these tolerances against SciPy at rtol 1e-12 (issue 2).
RTOL, ATOL = 1e-10, 1e-12
REF = dict(rtol=1e-12, atol=1e-14, method="DOP853")

# Points across α0 ∈ (0, 6], γ ∈ [0.1, 10] (log), including the paper's γ = 1/6.
POINTS = [(0.2, 0.1), (1.0, 1 / 6), (2.5, 0.5), (3.5, 3.0), (5.0, 0.2), (6.0, 10.0), (6.0, 0.1)]


def random_states(rng, n, alpha_lo=0.01, alpha_hi=TAU - 0.01):
    alpha = rng.uniform(alpha_lo, alpha_hi, n)
    theta = rng.uniform(-math.pi, math.pi, n)
    alpha_dot = rng.uniform(-3.0, 3.0, n)
    return alpha, theta, alpha_dot


def rft_dr(alpha, ratio, h=1e-3):
    """r'(α) from the numpy RFT solve by a 5-point central difference (error ~h⁴)."""
    r = lambda x: peer.rft_centre(x, ratio)[0]  # noqa: E731
    return (r(alpha - 2 * h) - 8 * r(alpha - h) + 8 * r(alpha + h) - r(alpha + 2 * h)) / (12 * h)


def close(got, want, tol, scale=1.0):
    """|got - want| <= tol · max(|want|, scale), elementwise."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    return np.all(np.abs(got - want) <= tol * np.maximum(np.abs(want), scale))


@functools.lru_cache(maxsize=None)
def cycle(alpha0, gamma, **kw):
    return twolink.limit_cycle(alpha0, gamma, rtol=RTOL, atol=ATOL, **kw)


@functools.lru_cache(maxsize=None)
def reference(alpha0, gamma):
    return peer.limit_cycle(alpha0, gamma, **REF)


# --- Kinematics ---------------------------------------------------------------------------

def test_peer_closed_form_is_the_rft_solve_at_one_half():
    """The paper's Eq. 3 written out with math calls equals the numpy 3×3 RFT solve: the peer
    is right before anything is checked against it."""
    rng = np.random.default_rng(11)
    for al, th, ad in zip(*random_states(rng, 300)):
        g = 10 ** rng.uniform(-1, 1)
        want = peer.rft_velocity(al, th, ad, g, 0.5)
        assert close(peer.hinge_velocity(al, ad, th, g), want, 1e-12)
        # The forces and moments by quadrature of the force density balance.
        (fb, mb, _), (fd, md, _) = peer.rft_link_loads(al, th, ad, want, 0.5)
        assert np.abs(fb + fd).max() < 1e-12
        assert abs(mb + md + g * math.sin(al / 2 - th)) < 1e-12 * max(1.0, g)
        r, k = peer.rft_centre(al, 0.5)
        assert abs(r - peer.r(al)) < 1e-12
        assert abs(g * k * math.sin(al / 2 - th) - peer.c_theta(al, th, g)) < 1e-12 * max(1.0, g)


def test_closed_form_equals_rft_solve_at_one_half():
    rng = np.random.default_rng(1)
    for g in np.geomspace(0.1, 10.0, 8):
        alpha, theta, alpha_dot = random_states(rng, 40)
        v = _core.velocities(alpha, theta, alpha_dot, g, 0.5, "closed_form")
        for i, (al, th, ad) in enumerate(zip(alpha, theta, alpha_dot)):
            want = peer.rft_velocity(al, th, ad, g, 0.5)
            got = (v["x_dot"][i], v["y_dot"][i], v["theta_dot"][i])
            assert close(got, want, 1e-12), (al, th, ad, g, got, want)
            assert close(got, peer.hinge_velocity(al, ad, th, g), 1e-12)
            assert close(_core.rft_velocity(al, th, ad, g, 0.5), want, 1e-12)
            assert close((v["xc_dot"][i], v["yc_dot"][i]), peer.centre_velocity(al, ad, th), 1e-12)
            diss, _, hinge_power = peer.rft_power(al, th, ad, g, 0.5)
            assert close(v["power"][i], diss, 1e-12)
            assert close(v["power"][i], peer.power(al, ad, th, g), 1e-12)
            assert close(v["hinge_power"][i], hinge_power, 1e-12)
    al = rng.uniform(0.01, TAU - 0.01, 100)
    co = _core.coefficients(al, 0.5, "closed_form")
    for i, x in enumerate(al):
        assert close([co["a"][i], co["r"][i], co["dr"][i], co["b"][i], co["k"][i]],
                     [peer.a(x), peer.r(x), peer.dr(x), peer.b(x), 3 * (3 + math.cos(x)) / (3 - math.cos(x))],
                     1e-13)


@pytest.mark.parametrize("ratio", [0.05, 0.2, 0.3, 0.77, 1.0, *np.random.default_rng(5).uniform(0.01, 1.0, 3)])
def test_closed_form_equals_rft_solve_at_other_drag_ratios(ratio):
    rng = np.random.default_rng(int(ratio * 1e6))
    g = 10 ** rng.uniform(-1, 1)
    alpha, theta, alpha_dot = random_states(rng, 60)
    cf = _core.velocities(alpha, theta, alpha_dot, g, ratio, "closed_form")
    rft = _core.velocities(alpha, theta, alpha_dot, g, ratio, "rft")
    for i, (al, th, ad) in enumerate(zip(alpha, theta, alpha_dot)):
        want = peer.rft_velocity(al, th, ad, g, ratio)
        for v in (cf, rft):
            assert close((v["x_dot"][i], v["y_dot"][i], v["theta_dot"][i]), want, 1e-12), (ratio, al, th, ad)
        assert close(_core.rft_velocity(al, th, ad, g, ratio), want, 1e-12)
        diss, _, hinge_power = peer.rft_power(al, th, ad, g, ratio)
        assert close(cf["power"][i], diss, 1e-12)
        assert close(cf["hinge_power"][i], hinge_power, 1e-12)
        # The rft path takes r' by finite differences: 1e-9.
        assert close((rft["xc_dot"][i], rft["yc_dot"][i]), (cf["xc_dot"][i], cf["yc_dot"][i]), 1e-9)
    co = _core.coefficients(alpha, ratio, "closed_form")
    for i, al in enumerate(alpha):
        r, k = peer.rft_centre(al, ratio)
        a = peer.rft_velocity(al, 0.0, 1.0, 0.0, ratio)[1]  # hinge speed along the medial line
        assert close([co["a"][i], co["r"][i], co["k"][i]], [a, r, k], 1e-12)
        assert close(co["dr"][i], rft_dr(al, ratio), 1e-8)


def test_eq5_is_eq3_shifted_to_the_centre_of_rotation():
    """x' = x - r sin θ, y' = y + r cos θ differentiated with the peer's r(α), r'(α) (derived
    by hand) gives Eq. 5 from Eq. 3, and Eq. 5 carries no buoyant term."""
    rng = np.random.default_rng(2)
    for g in (0.1, 1.0, 10.0):
        alpha, theta, alpha_dot = random_states(rng, 100)
        v = _core.velocities(alpha, theta, alpha_dot, g, 0.5, "closed_form")
        for i, (al, th, ad) in enumerate(zip(alpha, theta, alpha_dot)):
            td = v["theta_dot"][i]
            r, dr = peer.r(al), peer.dr(al)
            xc = v["x_dot"][i] - dr * ad * math.sin(th) - r * td * math.cos(th)
            yc = v["y_dot"][i] + dr * ad * math.cos(th) - r * td * math.sin(th)
            assert close((v["xc_dot"][i], v["yc_dot"][i]), (xc, yc), 1e-12)
            assert close((xc, yc), (-math.sin(th) * peer.b(al) * ad, math.cos(th) * peer.b(al) * ad), 1e-12)
    # The peer's r' is the derivative of r.
    for al in np.linspace(0.05, TAU - 0.05, 50):
        assert abs((peer.r(al + 1e-5) - peer.r(al - 1e-5)) / 2e-5 - peer.dr(al)) < 1e-9
    # At another drag ratio, with r from the RFT solve and r' by finite differences.
    alpha, theta, alpha_dot = random_states(rng, 30)
    v = _core.velocities(alpha, theta, alpha_dot, 1.3, 0.3, "closed_form")
    for i, (al, th, ad) in enumerate(zip(alpha, theta, alpha_dot)):
        r, dr = peer.rft_centre(al, 0.3)[0], rft_dr(al, 0.3)
        xc = v["x_dot"][i] - dr * ad * math.sin(th) - r * v["theta_dot"][i] * math.cos(th)
        yc = v["y_dot"][i] + dr * ad * math.cos(th) - r * v["theta_dot"][i] * math.sin(th)
        assert close((v["xc_dot"][i], v["yc_dot"][i]), (xc, yc), 1e-9)


# --- The limit cycle ------------------------------------------------------------------------

@pytest.mark.parametrize("alpha0,gamma", [(0.5, 0.1), (2.0, 1 / 6), (3.5, 0.5), (5.5, 2.0), (6.0, 10.0), (6.0, 0.1)])
def test_limit_cycle_is_periodic_stable_and_independent_of_the_guess(alpha0, gamma):
    c = cycle(alpha0, gamma)
    assert c.converged and c.success, c.message
    assert abs(c.residual) < 10 * (RTOL * max(abs(c.theta0), 1.0) + ATOL)
    # One more period with SciPy from theta0 comes back to theta0.
    (back,), _ = peer.period_map(c.theta0, alpha0, gamma, **REF)
    assert abs(back - c.theta0) < 1e-9
    # Stable; the multiplier against SciPy's variational equation and a finite difference
    # of SciPy's period map.
    assert 0.0 < c.floquet < 1.0
    (_, mu), _ = peer.period_map(c.theta0, alpha0, gamma, variational=True, **REF)
    assert abs(c.floquet - mu) <= 1e-6 * mu + 1e-14
    h = 1e-5
    (up,), _ = peer.period_map(c.theta0 + h, alpha0, gamma, **REF)
    (down,), _ = peer.period_map(c.theta0 - h, alpha0, gamma, **REF)
    assert abs((up - down) / (2 * h) - c.floquet) < 1e-6
    # Any starting guess short of the unstable cycle (about θ0 + π) finds the same cycle.
    for d in (-2.8, -1.2, -0.3, 0.4, 1.0, 2.8):
        other = twolink.limit_cycle(alpha0, gamma, rtol=RTOL, atol=ATOL, theta_guess=c.theta0 + d)
        assert other.converged, other.message
        assert abs(other.theta0 - c.theta0) < 1e-8, (d, other.theta0, c.theta0)
    for guess in (0.0, -20.0, 50.0):
        assert abs(twolink.limit_cycle(alpha0, gamma, rtol=RTOL, atol=ATOL, theta_guess=guess).theta0 - c.theta0) < 1e-8


@pytest.mark.parametrize("alpha0,gamma", [(1.0, 1 / 6), (2.5, 0.5), (5.0, 0.2), (6.0, 10.0)])
def test_hinge_displacement_equals_centre_displacement(alpha0, gamma):
    c = cycle(alpha0, gamma, samples=64)
    disp = math.hypot(c.dx, c.dy)
    assert abs(c.hinge_dx - c.dx) < 1e-8 * disp and abs(c.hinge_dy - c.dy) < 1e-8 * disp
    # The hinge integrated with SciPy (Eq. 3, with the buoyant drift r C_θ) over the cycle.
    sol = peer.one_period(c.theta0, alpha0, gamma, full=True, **REF)
    assert close(sol.y[4, -1], c.dx, 1e-8, disp) and close(sol.y[5, -1], c.dy, 1e-8, disp)
    # Along the way hinge - centre is the shift by r(α): x - x' = r sin θ, y - y' = -r cos θ,
    # less its value at t = 0; it returns to zero at 2π because r(α) and θ do.
    r = np.array([peer.r(a) for a in c.alpha])
    r0 = peer.r(alpha0 / 2)
    np.testing.assert_allclose(c.hinge_x - c.x, r * np.sin(c.theta) - r0 * math.sin(c.theta0), rtol=0, atol=1e-9)
    np.testing.assert_allclose(c.hinge_y - c.y, -(r * np.cos(c.theta) - r0 * math.cos(c.theta0)), rtol=0, atol=1e-9)


@pytest.mark.parametrize("alpha0,gamma", POINTS)
def test_agrees_with_scipy_solve_ivp(alpha0, gamma):
    """θ0, Δx', Δy', ⟨P⟩ and E against solve_ivp (DOP853, rtol 1e-12) to 1e-7 relative, each
    quantity on its own scale, with twolink at rtol 1e-10, atol 1e-12."""
    c, ref = cycle(alpha0, gamma), reference(alpha0, gamma)
    assert c.converged and ref["converged"]
    for key in ("theta0", "dx", "dy", "mean_speed", "mean_power", "efficiency"):
        got, want = getattr(c, key), ref[key]
        assert abs(got - want) <= 1e-7 * abs(want), (key, got, want, abs(got - want) / abs(want))


def test_agrees_with_scipy_for_a_tiny_stroke():
    """α0 = 0.05: Δy' is only 1.3% of |Δ| and the net of a y' swing ~10⁵ times larger, so its
    own relative accuracy is at the reference's error level (~1e-7); on the scale of |Δ| the
    agreement is as good as anywhere."""
    c, ref = cycle(0.05, 0.1), reference(0.05, 0.1)
    disp = math.hypot(ref["dx"], ref["dy"])
    assert close(c.theta0, ref["theta0"], 1e-7)
    assert close(c.efficiency, ref["efficiency"], 1e-7)
    assert abs(c.dx - ref["dx"]) < 1e-8 * disp and abs(c.dy - ref["dy"]) < 1e-8 * disp


@pytest.mark.parametrize("alpha0,gamma", [(0.5, 0.1), (2.5, 0.5), (4.0, 0.7), (6.0, 10.0)])
def test_energy_balance(alpha0, gamma):
    """⟨P⟩ equals the time average of the hinge torque times α̇: the buoyant couple does no
    net work over a cycle."""
    c = cycle(alpha0, gamma)
    assert abs(c.work - c.hinge_work) <= 1e-8 * c.work
    assert abs(c.mean_power - c.work / TAU) <= 1e-15 * c.mean_power
    # τ α̇ integrated by SciPy with the peer's τ = -(drag moment on the drag arm).
    sol = peer.one_period(c.theta0, alpha0, gamma, full=True, **REF)
    assert abs(sol.y[6, -1] / TAU - c.mean_power) <= 1e-8 * c.mean_power
    assert abs(sol.y[3, -1] / TAU - c.mean_power) <= 1e-8 * c.mean_power


def test_hinge_torque_from_the_numpy_rft_solve():
    """The core's hinge power τ α̇ at sample states of a cycle, against τ from the quadrature of
    the drag on the drag arm (numpy RFT solve), at the paper's ratio and at 0.3."""
    for ratio in (0.5, 0.3):
        c = twolink.limit_cycle(3.0, 0.4, drag_ratio=ratio, rtol=RTOL, atol=ATOL, samples=17)
        _, alpha_dot = c.stroke(c.t)
        v = _core.velocities(c.alpha, c.theta, alpha_dot, 0.4, ratio, "closed_form")
        for i in range(len(c.t)):
            diss, tau, hp = peer.rft_power(c.alpha[i], c.theta[i], alpha_dot[i], 0.4, ratio)
            assert close(v["hinge_power"][i], tau * alpha_dot[i], 1e-12)
            assert close(v["power"][i], diss, 1e-12)
            assert close(c.power[i], diss, 1e-12)


@pytest.mark.parametrize("ratio", [0.5, 0.3, 1.0])
def test_efficiency_is_towing_power_over_mean_power(ratio):
    c = twolink.limit_cycle(3.0, 0.3, drag_ratio=ratio, rtol=RTOL, atol=ATOL)
    speed = math.hypot(c.dx, c.dy) / TAU
    assert abs(c.mean_speed - speed) <= 1e-14 * speed
    p_tow = 2.0 * ratio * speed ** 2  # η⊥ = 1: tow 2L along the axis at ŝ
    assert abs(c.efficiency - p_tow / c.mean_power) <= 1e-13 * c.efficiency
    if ratio == 0.5:
        assert abs(c.efficiency - speed ** 2 / c.mean_power) <= 1e-13 * c.efficiency


@pytest.mark.parametrize("n", [1, 2, 9, 200])
def test_samples(n):
    alpha0, gamma = 2.5, 0.5
    c = twolink.limit_cycle(alpha0, gamma, rtol=RTOL, atol=ATOL, samples=n)
    plain = cycle(alpha0, gamma)
    for key in ("theta0", "dx", "dy", "work", "efficiency", "floquet"):
        assert getattr(c, key) == getattr(plain, key), key  # sampling does not change the run
    for key in ("t", "alpha", "theta", "x", "y", "hinge_x", "hinge_y", "power"):
        assert isinstance(getattr(c, key), np.ndarray) and getattr(c, key).shape == (n,), key
    np.testing.assert_allclose(c.t, np.linspace(0.0, TAU, n) if n > 1 else [0.0], rtol=0, atol=4e-16 * TAU)
    assert c.t[0] == 0.0 and (n == 1 or c.t[-1] == TAU)
    assert c.theta[0] == c.theta0
    np.testing.assert_allclose(c.alpha, alpha0 / 2 * (1 + np.sin(c.t)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(c.alpha, c.stroke(c.t)[0], rtol=0, atol=1e-15)
    # Against a SciPy dense solution from the same θ(0).
    sol = peer.one_period(c.theta0, alpha0, gamma, dense_output=True, **REF)
    ys = sol.sol(c.t)
    np.testing.assert_allclose(c.theta, ys[0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(c.x, ys[1], rtol=0, atol=1e-8)
    np.testing.assert_allclose(c.y, ys[2], rtol=0, atol=1e-8)
    if n > 1:
        assert abs(c.x[-1] - c.dx) < 1e-12 and abs(c.y[-1] - c.dy) < 1e-12
        assert abs(c.theta[-1] - c.theta0) < 1e-8
    # LimitCycle.trajectory re-integrates the period (from its own first step, so not the
    # same step sequence): the same to the integration tolerance.
    tr = c.trajectory(c.t)
    for key in ("theta", "x", "y", "hinge_x", "hinge_y"):
        np.testing.assert_allclose(tr[key], getattr(c, key), rtol=0, atol=1e-9)
    none = twolink.limit_cycle(alpha0, gamma, rtol=RTOL, atol=ATOL)
    assert none.t.shape == (0,) and none.theta.shape == (0,)


@pytest.mark.parametrize("ratio", [0.5, 0.3])
def test_rft_path_gives_the_same_cycle(ratio):
    a = twolink.limit_cycle(3.0, 0.4, drag_ratio=ratio, rtol=RTOL, atol=ATOL, kinematics="closed_form")
    b = twolink.limit_cycle(3.0, 0.4, drag_ratio=ratio, rtol=RTOL, atol=ATOL, kinematics="rft")
    assert a.converged and b.converged
    for key in ("theta0", "dx", "dy", "mean_power", "efficiency", "floquet", "hinge_work"):
        assert close(getattr(b, key), getattr(a, key), 1e-9), key


def test_other_drag_ratio_agrees_with_scipy_and_the_numpy_rft_solve():
    """At η∥/η⊥ = 0.3 the closed forms against solve_ivp on the numpy RFT solve (hinge frame)."""
    c = twolink.limit_cycle(2.5, 0.5, drag_ratio=0.3, rtol=RTOL, atol=ATOL)
    ref = peer.limit_cycle_rft(2.5, 0.5, 0.3, rtol=1e-11, atol=1e-13)
    for key in ("theta0", "dx", "dy", "mean_power", "efficiency"):
        assert close(getattr(c, key), ref[key], 1e-7), (key, getattr(c, key), ref[key])


def test_peer_iterations_agree():
    """The peer's secant and plain fixed-point iterations find the same θ0."""
    s = peer.fixed_point(4.0, 0.2, rtol=1e-10, atol=1e-12, method="DOP853")
    f = peer.fixed_point(4.0, 0.2, rtol=1e-10, atol=1e-12, method="DOP853", iteration="fixed")
    assert s[3] and f[3] and s[1] <= f[1]
    assert abs(s[0] - f[0]) < 1e-8


# --- Bad input -------------------------------------------------------------------------------

def _raises(exc, name, call, allowed=None):
    with pytest.raises(exc) as info:
        call()
    msg = str(info.value)
    assert name in msg, msg
    if allowed is not None:
        assert allowed in msg, msg


@pytest.mark.parametrize("bad", [0, 0.0, 1e-5, TAU, 7.0, -1, -1e-300, 1e-300, math.nan, math.inf, -math.inf])
def test_bad_alpha0(bad):
    _raises(ValueError, "alpha0", lambda: twolink.limit_cycle(bad, 1.0), "in [0.0001, 2π)")
    _raises(ValueError, "alpha0", lambda: twolink.Sinusoid(bad), "in [0.0001, 2π)")
    # The core checks too (the sweep and direct callers of _core rely on it).
    _raises(ValueError, "alpha0", lambda: _core.limit_cycle("sinusoid", [float(bad)], 1.0, drag_ratio=0.5,
                                                            kinematics_name="closed_form", rtol=1e-8, atol=1e-10,
                                                            samples=0, theta_guess=None, max_periods=60),
            "in [1e-4, 2π)")
    _raises(ValueError, "alpha0", lambda: _core.map_points(np.array([2.0, float(bad)]), np.array([1.0, 1.0]),
                                                           "sinusoid", [], drag_ratio=0.5, kinematics_name="closed_form",
                                                           rtol=1e-8, atol=1e-10, max_periods=60))


@pytest.mark.parametrize("bad", ["2", None, [2.0], True, 2j])
def test_alpha0_of_the_wrong_type(bad):
    _raises(TypeError, "alpha0", lambda: twolink.limit_cycle(bad, 1.0))


@pytest.mark.parametrize("bad", [0, 0.0, -1.0, 1e-7, 2e3, 1e300, math.nan, math.inf])
def test_bad_gamma(bad):
    _raises(ValueError, "gamma", lambda: twolink.limit_cycle(2.0, bad), "in [1e-06, 1000]")
    _raises(ValueError, "gamma", lambda: _core.map_points(np.array([2.0]), np.array([float(bad)]), "sinusoid", [],
                                                          drag_ratio=0.5, kinematics_name="closed_form",
                                                          rtol=1e-8, atol=1e-10, max_periods=60))
    _raises(ValueError, "gamma", lambda: _core.velocities(np.array([1.0]), np.array([0.0]), np.array([1.0]),
                                                          float(bad), 0.5, "closed_form"))


@pytest.mark.parametrize("bad", [0, 0.0, 1e-20, 9e-4, -0.5, 1.0 + 1e-12, 2.0, math.nan, math.inf])
def test_bad_drag_ratio(bad):
    _raises(ValueError, "drag_ratio", lambda: twolink.limit_cycle(2.0, 1.0, drag_ratio=bad), "in [0.001, 1]")
    _raises(ValueError, "drag_ratio", lambda: _core.rft_velocity(1.0, 0.0, 1.0, 1.0, float(bad)), "in [1e-3, 1]")


def test_drag_ratio_one_is_allowed():
    assert twolink.limit_cycle(2.0, 1.0, drag_ratio=1.0).converged


@pytest.mark.parametrize("name", ["rtol", "atol"])
@pytest.mark.parametrize("bad", [0, 0.0, -1e-8, 1.0, 1e300, math.nan, math.inf])
def test_bad_tolerances(name, bad):
    """The valid tolerances are those on which the accuracy contract holds (issue 9): rtol = 1
    converged with E off 20×, rtol = atol = 1e300 were accepted."""
    _raises(ValueError, name, lambda: twolink.limit_cycle(2.0, 1.0, **{name: bad}),
            "in [1e-13, 0.001]" if name == "rtol" else "in [1e-300, 0.001]")


@pytest.mark.parametrize("name", ["gamma", "drag_ratio", "rtol", "atol"])
def test_reals_of_the_wrong_type(name):
    kw = {"gamma": 1.0}
    kw[name] = "0.5"
    _raises(TypeError, name, lambda: twolink.limit_cycle(2.0, **kw))


def test_rtol_below_round_off():
    _raises(ValueError, "rtol", lambda: twolink.limit_cycle(2.0, 1.0, rtol=1e-16))


@pytest.mark.parametrize("bad,exc", [(-1, ValueError), (2.5, TypeError), ("3", TypeError), (True, TypeError),
                                     (None, TypeError)])
def test_bad_samples(bad, exc):
    _raises(exc, "samples", lambda: twolink.limit_cycle(2.0, 1.0, samples=bad))


def test_other_bad_options():
    _raises(ValueError, "theta_guess", lambda: twolink.limit_cycle(2.0, 1.0, theta_guess=math.nan))
    # Was accepted, returning θ0 = 1e15 and E = 1.4e-24 as converged (issue 9).
    _raises(ValueError, "theta_guess", lambda: twolink.limit_cycle(2.0, 1.0, theta_guess=1e15))
    _raises(ValueError, "kinematics", lambda: twolink.limit_cycle(2.0, 1.0, kinematics="exact"))
    _raises(ValueError, "max_periods", lambda: twolink.limit_cycle(2.0, 1.0, max_periods=1))


def test_numpy_scalars_are_accepted():
    c = twolink.limit_cycle(np.float64(2.0), np.int64(1), drag_ratio=np.float32(0.5), samples=np.int64(3))
    assert c.converged and c.t.shape == (3,)


@pytest.mark.parametrize("alpha0,gamma", [(2.0, 50.0), (3.0, 1000.0)])
def test_strongly_buoyant_cycle_converges(alpha0, gamma):
    """γ is valid for any finite γ > 0. Above γ ≈ 20 the Floquet multiplier
    exp(-∫ γ k cos(α/2 - θ) dt) underflows to 0.0: a super-stable cycle, which the core at
    commit 8a5081a rejected (`mu > 0.0`) and so never converged."""
    c = twolink.limit_cycle(alpha0, gamma)
    assert abs(c.residual) < 1e-7
    assert c.converged, c.message
    assert 0.0 <= c.floquet < 1.0
