"""Fourier strokes and drag ratios other than the paper's 1/2 (issue 6): the Fourier stroke
that is the paper's sinusoid, strokes refused for leaving [0, 2π), many harmonics, the general
RFT path against the closed forms, and the energy balance of every cycle."""

import math

import numpy as np
import pytest

import twolink

TWO_PI = 2 * math.pi


def assert_balanced(c, what=""):
    """The checks every converged cycle must pass (docs/model.md): the dissipated work equals the
    work done at the hinge (the buoyant couple does no net work over a period), the hinge
    moves as much as the centre of rotation (r(α) returns to its start), and the figures of
    merit follow from the displacement and the work."""
    assert c.converged, (what, c.message)
    assert c.work > 0
    assert abs(c.work - c.hinge_work) <= 1e-8 * c.work, what
    assert abs(c.hinge_dx - c.dx) <= 1e-8 and abs(c.hinge_dy - c.dy) <= 1e-8, what
    assert c.mean_speed == pytest.approx(math.hypot(c.dx, c.dy) / TWO_PI, rel=1e-12, abs=1e-300)
    assert c.mean_power == pytest.approx(c.work / TWO_PI, rel=1e-12)
    # The towing drag matches the cycle's drag ratio: P_tow = η∥ · 2L · ŝ² with η⊥ = 1.
    assert c.efficiency == pytest.approx(2 * c.drag_ratio * c.mean_speed ** 2 / c.mean_power, rel=1e-12, abs=1e-300)


# --- the Fourier series that is the paper's sinusoid ---------------------------------------

@pytest.mark.parametrize("alpha0", [1.0, 2.0, 4.0])
@pytest.mark.parametrize("gamma", [0.3, 1.0, 4.0])
def test_sinusoid_as_fourier_is_bit_identical_from_the_same_guess(alpha0, gamma):
    # For α0 a power of two, 0.5·α0·(1 + sin t) (the sinusoid's arithmetic) and
    # α0/2 + 0·cos t + (α0/2)·sin t (the Fourier series') round identically, and so do the
    # rates 0.5·α0·cos t and 1·((α0/2)·cos t - 0·sin t). From the same Newton start the whole
    # computation is then the same arithmetic: equal to the last bit.
    s = twolink.Sinusoid(alpha0)
    f = twolink.Fourier(alpha0 / 2, [0.0], [alpha0 / 2])
    assert f == s.as_fourier()
    t = np.linspace(0, TWO_PI, 777)
    assert np.array_equal(s(t)[0], f(t)[0]) and np.array_equal(s(t)[1], f(t)[1])
    guess = twolink.limit_cycle(s, gamma).theta0
    a = twolink.limit_cycle(s, gamma, theta_guess=guess)
    b = twolink.limit_cycle(f, gamma, theta_guess=guess)
    for name in ("theta0", "dx", "dy", "work", "mean_speed", "efficiency", "floquet", "nfev"):
        assert getattr(a, name) == getattr(b, name), name


@pytest.mark.parametrize("alpha0", [0.7, 2.5, 3.0, 5.5])
@pytest.mark.parametrize("gamma", [0.3, 2.0])
def test_sinusoid_as_fourier_agrees_to_round_off(alpha0, gamma):
    s = twolink.Sinusoid(alpha0)
    f = twolink.Fourier(alpha0 / 2, [0], [alpha0 / 2])
    # For other α0 the rounding of (1 + sin t) makes α differ by up to an ulp at some t, so
    # from the same start the results differ at round-off (about 1e-15).
    t = np.linspace(0, TWO_PI, 777)
    assert np.max(np.abs(s(t)[0] - f(t)[0])) <= 4 * np.finfo(float).eps * alpha0
    guess = twolink.limit_cycle(s, gamma).theta0
    a = twolink.limit_cycle(s, gamma, theta_guess=guess)
    b = twolink.limit_cycle(f, gamma, theta_guess=guess)
    for name in ("theta0", "dx", "dy", "efficiency"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-12, abs=1e-14), name
    # From their default starts they differ more: the core starts Newton from Eq. 7 for the
    # sinusoid but from half the mean angle for a Fourier stroke, and Newton stops once
    # |θ(2π) - θ(0)| is below 10 (rtol |θ0| + atol); the two converged iterates then agree
    # to about 1e-12, not to the last bit.
    d = twolink.limit_cycle(f, gamma)
    assert d.theta0 == pytest.approx(a.theta0, abs=1e-9)
    assert d.efficiency == pytest.approx(a.efficiency, rel=1e-9)
    assert (d.dx, d.dy) == pytest.approx((a.dx, a.dy), abs=1e-9)


# --- strokes leaving [0, 2π) are refused; many harmonics work -------------------------------

@pytest.mark.parametrize("c0, a, b", [
    (0.5, [0.0], [0.6]),               # dips below 0
    (6.0, [0.3], [0.0]),               # reaches 2π
    (3.0, [0.0], [3.2]),               # both
    (math.pi, [0.0, 0.0], [0.0, 3.2]),  # a higher harmonic that leaves the range
    (-0.1, [], []),                    # a constant stroke below 0
    (TWO_PI, [], []),                  # ... and at 2π
])
def test_strokes_leaving_the_range_are_refused(c0, a, b):
    with pytest.raises(ValueError, match="within \\[0, 2π\\)"):
        twolink.Fourier(c0, a, b)


def test_bad_fourier_coefficients_are_refused():
    with pytest.raises(ValueError, match="same length"):
        twolink.Fourier(1.0, [0.1, 0.2], [0.5])
    with pytest.raises(ValueError):
        twolink.Fourier(1.0, [float("nan")], [0.5])
    with pytest.raises(ValueError):
        twolink.Fourier(float("inf"), [0.0], [0.5])
    for alpha0 in (0.0, TWO_PI, -1.0, float("nan")):
        with pytest.raises(ValueError):
            twolink.Sinusoid(alpha0)
        with pytest.raises(ValueError):
            twolink.limit_cycle(alpha0, 0.3)


def test_touching_zero_is_allowed():
    f = twolink.Fourier(1.5, [0.0], [1.5])  # the paper's stroke closes the hinge at t = 3π/2
    lo, hi = f.range()
    assert lo == pytest.approx(0.0, abs=1e-14) and hi == pytest.approx(3.0, abs=1e-14)


def _eight_harmonics():
    k = np.arange(1, 9)
    a = 0.12 * np.cos(1.3 * k) / k
    b = 0.25 * np.sin(0.7 * k + 0.4) / k
    b[0] = 1.0
    return twolink.Fourier(2.4, a, b)


def test_eight_harmonics_work_and_balance():
    f = _eight_harmonics()
    assert f.harmonics == 8
    t = np.linspace(0, TWO_PI, 4001)
    alpha, alpha_dot = f(t)
    lo, hi = f.range()
    assert 0 < lo <= alpha.min() + 1e-12 and alpha.max() - 1e-12 <= hi < TWO_PI
    # α̇ is the derivative of α (central differences on the periodic samples).
    h = t[1] - t[0]
    fd = (np.roll(alpha[:-1], -1) - np.roll(alpha[:-1], 1)) / (2 * h)
    assert np.max(np.abs(fd - alpha_dot[:-1])) < 1e-4
    for gamma in (0.3, 2.0):
        c = twolink.limit_cycle(f, gamma, samples=200)
        assert_balanced(c, f"K=8, γ={gamma}")
        assert abs(c.floquet) < 1
        # The samples of the final period are periodic in θ and follow the stroke.
        assert c.theta[-1] == pytest.approx(c.theta[0], abs=1e-7)
        assert np.allclose(c.alpha, f(c.t)[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("stroke", [
    twolink.Fourier(1.3, [0.0, 0.2], [1.0, -0.15]),
    twolink.Fourier(3.0, [0.3, 0.0, 0.1], [1.4, 0.2, 0.0]),
    twolink.Fourier(4.0, [0.5], [-1.2]),  # mostly beyond α = π
])
@pytest.mark.parametrize("ratio", [0.5, 0.3, 0.8])
def test_fourier_cycles_balance(stroke, ratio):
    for gamma in (0.2, 1.0, 2.0):
        assert_balanced(twolink.limit_cycle(stroke, gamma, drag_ratio=ratio), f"{stroke}, γ={gamma}, ε={ratio}")
    # The balance is an integration-accuracy check: its error scales with rtol and grows with
    # the stiffness γ (about 2e-8 relative at γ = 6 with rtol = 1e-8); at rtol = 1e-10 it is
    # about 1e-10 there.
    c = twolink.limit_cycle(stroke, 6.0, drag_ratio=ratio, rtol=1e-10, atol=1e-12)
    assert_balanced(c, f"{stroke}, γ=6, ε={ratio}")


def test_a_time_shift_of_the_stroke_changes_no_figure_of_merit():
    # The limit cycle of α(t + τ) is that of α(t) shifted: displacement, work and efficiency
    # agree (to the integration tolerance); optimize_stroke relies on this to fix a_1 = 0.
    f = twolink.Fourier(2.0, [0.3, 0.1], [1.1, -0.2])
    tau = 0.9
    a, b = [], []
    for k, (ak, bk) in enumerate(zip(f.a, f.b), start=1):
        a.append(ak * math.cos(k * tau) + bk * math.sin(k * tau))
        b.append(bk * math.cos(k * tau) - ak * math.sin(k * tau))
    g = twolink.Fourier(f.c0, a, b)
    t = np.linspace(0, TWO_PI, 50)
    assert np.allclose(g(t)[0], f(t + tau)[0], atol=1e-14)
    c, d = twolink.limit_cycle(f, 0.5), twolink.limit_cycle(g, 0.5)
    assert d.efficiency == pytest.approx(c.efficiency, rel=1e-7)
    assert d.mean_speed == pytest.approx(c.mean_speed, rel=1e-7)
    assert d.work == pytest.approx(c.work, rel=1e-7)


# --- drag ratios: the general RFT solve against the closed forms ---------------------------

STROKES = [2.0, 4.0, twolink.Fourier(2.0, [0.3, 0.1], [1.2, -0.2])]


@pytest.mark.parametrize("stroke", STROKES, ids=["a0=2", "a0=4", "fourier"])
def test_rft_path_equals_the_closed_form_at_one_half(stroke):
    # Both paths integrate with Dormand-Prince: they differ only by the 3x3 solve's round-off
    # and r' from a 5-point difference (error O(h⁴), h = 1e-3), ~1e-12.
    for gamma in (0.15, 0.4):
        cf = twolink.limit_cycle(stroke, gamma, drag_ratio=0.5, integrator="dopri5")
        rft = twolink.limit_cycle(stroke, gamma, drag_ratio=0.5, kinematics="rft", integrator="dopri5")
        assert rft.kinematics == "rft" and rft.drag_ratio == 0.5
        assert_balanced(rft, "rft 0.5")
        assert rft.theta0 == pytest.approx(cf.theta0, rel=1e-11, abs=1e-12)
        assert (rft.dx, rft.dy) == pytest.approx((cf.dx, cf.dy), rel=1e-10, abs=1e-12)
        assert rft.work == pytest.approx(cf.work, rel=1e-11)
        assert rft.efficiency == pytest.approx(cf.efficiency, rel=1e-10)
    # Stiffer: the closed form may take another integrator (collocation), so the two agree to
    # the integration tolerance rather than to round-off.
    cf = twolink.limit_cycle(stroke, 2.0, drag_ratio=0.5)
    rft = twolink.limit_cycle(stroke, 2.0, drag_ratio=0.5, kinematics="rft")
    assert_balanced(rft, "rft 0.5, γ=2")
    assert rft.theta0 == pytest.approx(cf.theta0, abs=1e-7)
    assert (rft.dx, rft.dy) == pytest.approx((cf.dx, cf.dy), rel=1e-6, abs=1e-8)
    assert rft.efficiency == pytest.approx(cf.efficiency, rel=1e-6)


@pytest.mark.parametrize("ratio", [0.3, 0.8, 1.0])
@pytest.mark.parametrize("stroke", STROKES, ids=["a0=2", "a0=4", "fourier"])
def test_rft_path_and_closed_form_agree_at_other_ratios(ratio, stroke):
    gamma = 0.4
    cf = twolink.limit_cycle(stroke, gamma, drag_ratio=ratio, integrator="dopri5")
    rft = twolink.limit_cycle(stroke, gamma, drag_ratio=ratio, kinematics="rft", integrator="dopri5")
    for c in (cf, rft):
        assert c.drag_ratio == ratio
        assert_balanced(c, f"{c.kinematics} {ratio}")
    assert rft.theta0 == pytest.approx(cf.theta0, rel=1e-11, abs=1e-12)
    assert (rft.dx, rft.dy) == pytest.approx((cf.dx, cf.dy), rel=1e-10, abs=1e-11)
    assert rft.work == pytest.approx(cf.work, rel=1e-11)
    assert rft.efficiency == pytest.approx(cf.efficiency, rel=1e-9, abs=1e-20)


def test_isotropic_drag_does_not_swim():
    # With η∥ = η⊥ resistive-force theory has no propulsion (b(α) ≡ 0): the body turns and
    # the hinge wobbles, but no stroke gets anywhere; the work is still positive.
    for stroke in STROKES:
        for kin in ("closed_form", "rft"):
            c = twolink.limit_cycle(stroke, 0.4, drag_ratio=1.0, kinematics=kin)
            assert c.converged and c.work > 0
            assert abs(c.dx) < 1e-12 and abs(c.dy) < 1e-12 and c.efficiency < 1e-20


def test_the_drag_ratio_changes_the_cycle():
    # Sanity: the ratio is not ignored; less tangential drag than the paper's swims farther
    # per period for this stroke, and the towing power uses the same ratio.
    e = {r: twolink.limit_cycle(3.0, 0.4, drag_ratio=r) for r in (0.3, 0.5, 0.8)}
    speeds = [e[r].mean_speed for r in (0.3, 0.5, 0.8)]
    assert speeds[0] > speeds[1] > speeds[2] > 0
    for r, c in e.items():
        assert c.efficiency == pytest.approx(2 * r * c.mean_speed ** 2 / c.mean_power, rel=1e-12)


@pytest.mark.parametrize("ratio", [0.0, -0.5, 1.0000001, float("nan")])
def test_drag_ratio_out_of_range_is_refused(ratio):
    with pytest.raises(ValueError, match="drag_ratio"):
        twolink.limit_cycle(2.0, 0.3, drag_ratio=ratio)
