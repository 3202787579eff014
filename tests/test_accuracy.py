"""The accuracy contract (issue 9): every converged result is within K·(rtol·s + atol) of the
exact limit cycle, on every integrator, over the whole valid domain; what cannot be vouched for
is not converged and has NaN figures. The references are computed at rtol 1e-13 by a different
path (benches/accuracy.py: collocation against shooting and back), or by SciPy's DOP853 on the
independent model of benches/scipy_peer.py."""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

import twolink
from twolink import _core

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
import accuracy  # noqa: E402
import scipy_peer as peer  # noqa: E402

TAU = 2.0 * math.pi
K = _core.DEFAULTS["contract_k"]
G_LO, G_HI = _core.DEFAULTS["gamma_range"]
E_LO = _core.DEFAULTS["drag_ratio_range"][0]


def judged(c, p):
    """The contract's error/tolerance ratios of c against a reference by another path."""
    ref, _ = accuracy.reference(p, c.integrator)
    assert ref.converged, ref.message
    return accuracy.ratios(c, ref, p)


def assert_contract(c, p):
    r = judged(c, p)
    bad = {k: v for k, v in r.items() if not v <= K}
    assert not bad, f"{c.integrator} at {p}: {bad}"


# --- The property: converged means right, everywhere ---------------------------------------------

@st.composite
def problems(draw):
    kind = draw(st.sampled_from(["sinusoid", "sinusoid", "fourier", "harmonic"]))
    if kind == "sinusoid":
        stroke = draw(st.floats(_core.DEFAULTS["alpha0_min"], TAU * (1 - 1e-9)))
    elif kind == "harmonic":
        # One harmonic k (the cycle's spectra on its multiples alone), perhaps with a ripple at
        # another: the spectra collocation's resolution test could not see on coarse grids.
        c0 = draw(st.floats(0.5, TAU - 0.5))
        room = min(c0, TAU - c0) - 0.01
        k, ripple = draw(st.integers(2, 24)), draw(st.integers(1, 40))
        a, b = [0.0] * max(k, ripple), [0.0] * max(k, ripple)
        b[k - 1] = draw(st.floats(0.05, 0.9)) * room
        a[ripple - 1] += draw(st.sampled_from([0.0, 1e-3, 1e-2])) * room
        stroke = twolink.Fourier(c0, a, b)
    else:
        c0 = draw(st.floats(0.5, TAU - 0.5))
        room = min(c0, TAU - c0) - 0.01
        a1 = draw(st.floats(-1.0, 1.0)) * room * 0.6
        b1 = draw(st.floats(-1.0, 1.0)) * room * 0.6
        b2 = draw(st.floats(-1.0, 1.0)) * room * 0.35
        assume(abs(a1) + abs(b1) + abs(b2) > 0.01)  # a stroke, not a constant angle
        stroke = twolink.Fourier(c0, [a1, 0.0], [b1, b2])
    gamma = 10 ** draw(st.floats(math.log10(G_LO), math.log10(G_HI)))
    ratio = 10 ** draw(st.floats(math.log10(E_LO), 0.0))
    rtol = 10 ** draw(st.floats(-12.0, -4.0))
    integrator = draw(st.sampled_from(["auto", "dopri5", "collocation"]))
    return dict(stroke=stroke, gamma=gamma, drag_ratio=ratio, rtol=rtol, atol=rtol * 1e-2), integrator


@settings(max_examples=40, derandomize=True, deadline=None, suppress_health_check=list(HealthCheck))
@given(problems())
def test_every_converged_result_meets_the_contract(case):
    p, integrator = case
    c = twolink.limit_cycle(p["stroke"], p["gamma"], drag_ratio=p["drag_ratio"], rtol=p["rtol"], atol=p["atol"],
                            samples=9, integrator=integrator)
    if not c.converged:
        assert c.message
        assert all(math.isnan(getattr(c, f)) for f in ("theta0", "dx", "dy", "efficiency", "mean_speed", "floquet"))
        return
    if integrator != "auto":
        assert c.integrator == integrator  # a named integrator never gives way
    assert_contract(c, p)


@pytest.mark.parametrize("stroke", [
    twolink.Fourier(1.0, [0.0] * 11, [0.0] * 10 + [0.5]),  # ½ sin 11t: 32 points held no mode of it
    twolink.Fourier(1.2, [0.0] * 31, [1.0] + [0.0] * 29 + [0.01]),  # a ripple at 31, aliased to 1
    twolink.Fourier(1.0, [0.0] * 31, [0.0] * 30 + [0.5]),  # sin 31t: Δx' had the wrong sign
    twolink.Fourier(3.0, [0.0] * 8, [0.0] * 7 + [2.9]),  # a large swing at 8 times the frequency
    twolink.Fourier(2.0, [0.0, 0.4, 0.0, 0.1], [0.0] * 4),  # harmonics 2 and 4: period π
], ids=["sin11", "ripple31", "sin31", "sin8", "cos2cos4"])
@pytest.mark.parametrize("integrator", ["auto", "collocation"])
def test_strokes_of_sparse_or_high_harmonics_are_right_or_not_converged(stroke, integrator):
    """Collocation's resolution test reads the top eighth of each spectrum; for a stroke of
    harmonic k alone the cycle's spectra live on the multiples of k, so on a coarse grid that
    band held none of them (and harmonics beyond N/2 alias), and wrong cycles were vouched for
    (Δx' off by 2 % to the wrong sign). The grid now starts at `collocation::grid_floor`."""
    p = dict(stroke=stroke, gamma=0.3, drag_ratio=0.5, rtol=1e-8, atol=1e-10)
    c = twolink.limit_cycle(stroke, 0.3, rtol=1e-8, atol=1e-10, samples=9, integrator=integrator)
    if not c.converged:
        assert integrator == "collocation" and ("harmonics" in c.message or "not resolved" in c.message), c.message
        return
    assert_contract(c, p)


def test_a_ripple_whose_multiples_alias_below_the_band_is_right():
    # Seed 4242 #216 of the second independent scan: on 72 points (K = 26 at 3N/8) the bump at
    # 2K aliased below the top eighth; sampled θ 13 times its tolerance, Δx' 5.8 times (17 samples:
    # times on the reference's grid of 2001).
    s = twolink.Fourier(5.779601565166851, [-0.4806980000010852] + [0.0] * 24 + [-0.0007974692539896146],
                        [0.049467632121304776] + [0.0] * 24 + [-0.02051969566366496])
    p = dict(stroke=s, gamma=0.11027157921513434, drag_ratio=0.009276803221313525, rtol=3.919031805658507e-09,
             atol=3.919031805658507e-11)
    c = twolink.limit_cycle(s, p["gamma"], drag_ratio=p["drag_ratio"], rtol=p["rtol"], atol=p["atol"], samples=17,
                            integrator="collocation")
    assert c.converged, c.message
    assert_contract(c, p)


def test_isotropic_drag_swims_nowhere_exactly_and_the_rft_solve_says_what_it_cannot_vouch_for():
    # b = a + r' vanishes at drag ratio 1: the closed forms now give 0 to the bit (a + r' left
    # ~1e-18 of displacement, 72 times K·atol at atol 1e-20); the general solve, a difference of
    # two solves, is not converged below its round-off instead of wrong.
    for integrator in ("dopri5", "collocation", "auto"):
        c = twolink.limit_cycle(2.0, 0.3, drag_ratio=1.0, atol=1e-20, integrator=integrator)
        assert c.converged and c.dx == 0.0 and c.dy == 0.0 and c.mean_speed == 0.0
    c = twolink.limit_cycle(2.0, 0.3, drag_ratio=1.0, atol=1e-20, kinematics="rft")
    assert not c.converged and "kinematics 'rft' cannot vouch for" in c.message and math.isnan(c.dx)
    c = twolink.limit_cycle(2.0, 0.3, drag_ratio=1.0, atol=1e-16, kinematics="rft")
    assert c.converged and abs(c.dx) <= K * 1e-16


def test_the_rft_solve_is_as_accurate_as_the_closed_forms_at_tight_tolerances():
    # r' came from a 5-point difference (h = 1e-3), ~2e-7 relative near α = π at small drag
    # ratios whatever rtol asked: Δy' 30 times its tolerance at rtol 1e-10.
    s = twolink.Fourier(math.pi, [0.0], [0.1])
    p = dict(stroke=s, gamma=0.3, drag_ratio=1e-3, rtol=1e-10, atol=1e-16, kinematics="rft")
    c = twolink.limit_cycle(s, 0.3, drag_ratio=1e-3, rtol=1e-10, atol=1e-16, kinematics="rft")
    ref = twolink.limit_cycle(s, 0.3, drag_ratio=1e-3, rtol=1e-13, atol=1e-18, samples=accuracy.REF_SAMPLES,
                              max_periods=400)  # the closed forms: another path to the same model
    assert c.converged and ref.converged
    bad = {k: v for k, v in accuracy.ratios(c, ref, p).items() if not v <= K}
    assert not bad, bad


@pytest.mark.parametrize("alpha0,gamma,ratio,rtol", [(6.273380005898297, 87.37413199967452, 0.025128712044352745, 8.3e-5),
                                                     (3.7658308826501776, 38.503478367795516, 0.020462975992212196, 8.9e-5)])
def test_stiff_cycles_refined_for_their_integrands_alone_meet_the_contract(alpha0, gamma, ratio, rtol):
    """Collocation refines the figures' grid alone where θ is resolved and its interpolant is
    right to a tenth of its tolerance times the stiffest rate ∂C_θ/∂θ (rust/collocation.rs,
    `interpolable`). These stiff cycles' samples were 11-13 times their tolerance with that
    factor left out."""
    p = dict(stroke=alpha0, gamma=gamma, drag_ratio=ratio, rtol=rtol, atol=rtol * 1e-2)
    c = twolink.limit_cycle(alpha0, gamma, drag_ratio=ratio, rtol=rtol, atol=rtol * 1e-2, samples=accuracy.SAMPLES,
                            integrator="collocation")
    assert c.converged, c.message
    assert_contract(c, p)


@pytest.mark.parametrize("alpha0,gamma", [(0.5, 0.1), (2.5, 0.5), (6.0, 0.1), (3.5, 3.0)])
@pytest.mark.parametrize("integrator", ["dopri5", "collocation"])
def test_contract_against_scipy_on_the_independent_model(alpha0, gamma, integrator):
    """SciPy's DOP853 at rtol 1e-12 on the paper's closed form written separately."""
    ref = peer.limit_cycle(alpha0, gamma, rtol=1e-12, atol=1e-14, method="DOP853")
    rtol = 1e-8
    c = twolink.limit_cycle(alpha0, gamma, rtol=rtol, atol=rtol * 1e-2, integrator=integrator)
    assert c.converged, c.message
    atol = rtol * 1e-2
    assert abs(math.remainder(c.theta0 - ref["theta0"], TAU)) <= K * (rtol * max(1.0, abs(ref["theta0"])) + atol)
    scale = max(abs(ref["dx"]), abs(ref["dy"]))  # ≤ D, the contract's scale: a stricter test
    for name in ("dx", "dy"):
        assert abs(getattr(c, name) - ref[name]) <= K * (rtol * scale + atol), name
    assert abs(c.efficiency - ref["efficiency"]) <= K * 3 * (rtol + atol / scale) * ref["efficiency"]


# --- The reproducers of issue 9 -------------------------------------------------------------------

@pytest.mark.parametrize("alpha0,gamma,ratio", [(6.28, 0.0231, 0.003), (4.5, 0.01, 0.003), (6.2, 0.1, 0.01)])
def test_small_drag_ratios_are_right_or_fall_back(alpha0, gamma, ratio):
    """Collocation resolved θ and the power only, not the rates summed into Δx', Δy': E was off
    by up to 3.5e-3 relative as converged. Now every integrand is checked."""
    p = dict(stroke=alpha0, gamma=gamma, drag_ratio=ratio, rtol=1e-8, atol=1e-10)
    for integrator in ("auto", "collocation", "dopri5"):
        c = twolink.limit_cycle(alpha0, gamma, drag_ratio=ratio, samples=9, integrator=integrator)
        if c.converged:
            assert_contract(c, p)
        else:
            assert integrator == "collocation" and "not resolved" in c.message


def test_a_small_drag_ratio_map_has_no_wrong_points():
    """The 24×24 map at drag ratio 0.003 had 107 of 576 points off by more than 1e-6."""
    a0 = np.linspace(0.2, 6.28, 6)
    g = np.geomspace(0.01, 1.0, 5)
    m = twolink.efficiency_map(a0, g, drag_ratio=0.003, progress=False)
    for i, alpha0 in enumerate(a0):
        for j, gamma in enumerate(g):
            ref = twolink.limit_cycle(alpha0, gamma, drag_ratio=0.003, rtol=1e-13, atol=1e-15, integrator="dopri5")
            assert abs(m.efficiency[i, j] - ref.efficiency) <= 1e-6 * ref.efficiency, (alpha0, gamma)


@pytest.mark.parametrize("integrator", ["auto", "dopri5", "collocation"])
def test_tiny_gamma_displacement_is_linear_in_gamma(integrator):
    """Δ was off by 66 % at γ = 1e-8 (Newton stopped on |F| while μ → 1). At the smallest valid
    γ the cycle is right and Δ/γ has its limit: it is the same at γ and at 10γ."""
    d = []
    for gamma in (G_LO, 10 * G_LO):
        c = twolink.limit_cycle(5.0, gamma, integrator=integrator)
        assert c.converged, c.message
        assert_contract(c, dict(stroke=5.0, gamma=gamma, drag_ratio=0.5, rtol=1e-8, atol=1e-10))
        d.append(np.hypot(c.dx, c.dy) / gamma)
    assert abs(d[1] / d[0] - 1) < 1e-3


def test_gamma_below_the_floor_is_refused():
    for gamma in (1e-8, 1e-10, 1e-12, 1e300):
        with pytest.raises(ValueError, match="gamma"):
            twolink.limit_cycle(5.0, gamma)


def test_a_far_theta_guess_is_refused_and_a_near_one_normalised():
    with pytest.raises(ValueError, match="theta_guess"):
        twolink.limit_cycle(2.0, 0.3, theta_guess=1e15)
    base = twolink.limit_cycle(2.0, 0.3, integrator="dopri5")
    for integrator in ("dopri5", "collocation"):
        c = twolink.limit_cycle(2.0, 0.3, theta_guess=base.theta0 + TAU, integrator=integrator)
        assert c.converged and abs(c.theta0 - base.theta0) < 1e-7, (integrator, c.theta0, base.theta0)


@pytest.mark.parametrize("n", [2, 3, 14, 27, 48, 100, 1001])
@pytest.mark.parametrize("integrator", ["dopri5", "collocation"])
def test_exactly_n_samples_ending_on_two_pi(n, integrator):
    c = twolink.limit_cycle(2.0, 0.3, samples=n, integrator=integrator)
    assert c.t.shape == (n,) and c.t[0] == 0.0 and c.t[-1] == TAU
    tr = c.trajectory(c.t)  # raised for t[-1] = 2π + 9e-16
    assert np.allclose(tr["theta"], c.theta, atol=1e-6)


def test_floquet_exponent_by_quadrature_on_both_paths():
    """ln μ at γ = 10, rtol 1e-6 was -266.73 (variational ODE) against -267.106 (collocation);
    μ underflowed to 0 for γ ≳ 30."""
    e = twolink.limit_cycle(2.0, 10.0, rtol=1e-6, integrator="dopri5")
    c = twolink.limit_cycle(2.0, 10.0, rtol=1e-6, integrator="collocation")
    assert abs(e.floquet_exponent - c.floquet_exponent) <= 2 * K * 1e-6 * abs(c.floquet_exponent)
    big = twolink.limit_cycle(2.0, 300.0, integrator="collocation")
    assert big.floquet == 0.0 and -1e5 < big.floquet_exponent < -1e3


def test_no_seam_at_the_auto_switch():
    """At α0 = 5.5, rtol 1e-4, E was off by 5e-11 at γ = 0.3333 (collocation) and 2.9e-4 at
    γ = 0.3334 (dopri5): a seam in every loose-tolerance map."""
    for gamma in (0.3333, 0.3334):
        c = twolink.limit_cycle(5.5, gamma, rtol=1e-4, atol=1e-6)
        assert c.converged
        assert_contract(c, dict(stroke=5.5, gamma=gamma, drag_ratio=0.5, rtol=1e-4, atol=1e-6))


def test_fallbacks_are_reported_and_a_named_integrator_never_gives_way():
    c = twolink.limit_cycle(6.28, 0.0231, drag_ratio=0.003)
    assert c.integrator == "dopri5" and c.message.startswith("collocation gave way to dopri5: not resolved")
    f = twolink.limit_cycle(6.28, 0.0231, drag_ratio=0.003, integrator="collocation")
    assert f.integrator == "collocation" and not f.converged and "not resolved" in f.message


def test_collocation_gives_up_only_after_its_largest_grid():
    """A first grid of 48 grew 48, 96, ..., 448 and stopped there (the next, 560, was over
    the 512 allowed): 11 of the accuracy scan's 2000 problems said "not resolved with 448
    points" without trying 512, which resolves them."""
    f = twolink.limit_cycle(6.28, 0.0231, drag_ratio=0.003, integrator="collocation")
    assert "not resolved with 512 points" in f.message
    p = dict(stroke=5.084897819228991, gamma=0.00800775787351422, drag_ratio=0.022953808721343675,
             rtol=7.95629336963871e-10, atol=7.95629336963871e-12)
    c = twolink.limit_cycle(p["stroke"], p["gamma"], drag_ratio=p["drag_ratio"], rtol=p["rtol"],
                            atol=p["atol"], integrator="collocation", samples=9)
    assert c.converged, c.message
    assert_contract(c, p)


def test_not_converged_figures_are_nan_with_the_last_iterate_kept():
    """limit_cycle(2.0, 1e5, integrator='dopri5') had status 2 and efficiency 0.0134 (true
    8.5e-14); γ = 1e5 is now out of range, and a cycle that fails says so in NaN."""
    with pytest.raises(ValueError, match="gamma"):
        twolink.limit_cycle(2.0, 1e5, integrator="dopri5")
    c = twolink.limit_cycle(6.28, 0.0231, drag_ratio=0.003, integrator="collocation", samples=5)
    assert not c.converged and c.status == 1
    assert np.isnan(c.theta).all() and np.isnan(c.x).all() and not np.isnan(c.alpha).any()
    for f in ("theta0", "dx", "dy", "mean_speed", "mean_power", "efficiency", "floquet", "floquet_exponent"):
        assert math.isnan(getattr(c, f)), f
    assert c.last_iterate is not None and math.isfinite(c.last_iterate["theta0"])


@pytest.mark.parametrize("bad", [dict(rtol=1.0), dict(rtol=1e300), dict(atol=1e300), dict(rtol=1e-14)])
def test_tolerances_outside_the_contract_are_refused(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        twolink.limit_cycle(2.0, 0.3, **bad)


def test_tiny_alpha0_is_finite_or_refused():
    with pytest.raises(ValueError, match="alpha0"):
        twolink.limit_cycle(1e-300, 0.3)
    c = twolink.limit_cycle(_core.DEFAULTS["alpha0_min"], 0.3)
    assert c.converged and all(math.isfinite(getattr(c, f)) and getattr(c, f) > 0 for f in ("mean_speed", "efficiency"))
    assert_contract(c, dict(stroke=_core.DEFAULTS["alpha0_min"], gamma=0.3, drag_ratio=0.5, rtol=1e-8, atol=1e-10))


def test_stokes_and_linearised_displacement_are_error_controlled():
    """stokes_displacement() returned (-0.93, -29.9) at (5.6, 0.3, drag_ratio=1e-3) where the
    cycle moves (0.68, -0.11)."""
    c = twolink.limit_cycle(5.6, 0.3, drag_ratio=1e-3, rtol=1e-12, atol=1e-14, samples=3)
    dx, dy = c.stokes_displacement()
    assert abs(dx - c.dx) < 1e-7 and abs(dy - c.dy) < 1e-7


# --- The sampled power at large γ: θ right relative to the lag --------------------------------------

@functools.lru_cache(maxsize=None)
def lag_reference(alpha0, gamma, times):
    """The lag ψ = α/2 - θ at the times (a tuple) over the period by SciPy's DOP853 at rtol 1e-13 on
    the independent model (benches/scipy_peer.py's C_θ written in ψ, so that the tolerance is
    relative to the lag itself), a period after a start it forgets (γ k ≥ 1.5 γ), and the power
    there."""
    from scipy.integrate import solve_ivp

    t = np.array(times)

    def rhs(_, y):
        # peer.c_theta's rate in ψ itself: through θ = α/2 - ψ its round-off (ulp(α/2)) makes
        # DOP853 at rtol 1e-13 take five times the steps (60 s more for these tests).
        al, ad = peer.stroke(_, alpha0)
        ca = math.cos(al)
        return [0.5 * ad - 3.0 * gamma * (3.0 + ca) / (3.0 - ca) * math.sin(y[0])]

    sol = solve_ivp(rhs, (0.0, 2 * TAU), [0.0], method="DOP853", rtol=1e-13,
                    atol=1e-16 * alpha0 / gamma, t_eval=TAU + t)
    assert sol.success, sol.message
    psi = sol.y[0]
    al, ad = np.array([peer.stroke(x, alpha0) for x in t]).T
    return psi, np.array([peer.power(a, d, 0.5 * a - p, gamma) for a, d, p in zip(al, ad, psi)])


@pytest.mark.parametrize("integrator,alpha0,gamma,rtol,atol", [
    # θ0 reported within half a turn went through θ - ᾱ/2 + π, which rounded it by 5e-17:
    # nothing for θ (tolerance 1e-11), but the lag is 1.4e-7, so the sampled power was 15 times
    # its tolerance (the second independent accuracy check's one case beyond K).
    ("collocation", 2.7582858920800155e-4, 83.01361701036213, 9.6e-12, 1e-60),
    ("auto", 2.7582858920800155e-4, 83.01361701036213, 9.6e-12, 1e-60),
    ("dopri5", 2.7582858920800155e-4, 83.01361701036213, 1e-6, 1e-20),
    # Newton stopped at rtol times θ's swing, 2.6 times the sampled power's tolerance here
    # (within K only because its convergence overshoots); now at what the power asks. The
    # dopri5 cases guard shooting's side of that (they met it before as well).
    ("collocation", 1.4, 954.0, 9.47e-9, 1e-30),
    ("dopri5", 1.4, 954.0, 9.47e-9, 1e-14),
    # Pure relative control: dopri5 stopped at t = 0 here (its first step), and a first floor
    # on w's tolerance at θ's round-off, not its rate's, let the power through at 14 × (tiny
    # α0, where θ, and so its round-off, is small).
    ("dopri5", 8.036445519176474e-4, 200.2766969326224, 1.2766984327242726e-12, 7.8e-134),
    ("dopri5", 1.4, 954.0, 9.47e-9, 1e-300),
])
def test_the_sampled_power_at_large_gamma_holds_theta_to_the_lag(integrator, alpha0, gamma, rtol, atol):
    """P = D α̇² + k G² hangs on θ through the buoyant torque G = γ sin(α/2 - θ): where θ follows
    α/2 within a small lag, θ must be right relative to the lag, not to max(1, |θ|)."""
    c = twolink.limit_cycle(alpha0, gamma, rtol=rtol, atol=atol, samples=41, integrator=integrator)
    assert c.converged, c.message
    psi, power = lag_reference(alpha0, gamma, tuple(c.t))
    tol = rtol * np.abs(power).max() + atol
    assert np.abs(c.power - power).max() <= tol
    assert np.abs((0.5 * c.alpha - c.theta) - psi).max() <= rtol * np.abs(psi).max() + atol


@pytest.mark.parametrize("alpha0,gamma,rtol", [
    (1e-3, 30.0, 1e-10), (1.0, 300.0, 1e-6), (3.0, 1000.0, 1e-8), (6.0, 0.3, 1e-13), (0.85, 459.2, 1.1e-12),
])
def test_dopri5_at_the_smallest_atol_converges_and_meets_the_contract(alpha0, gamma, rtol):
    """atol = 1e-300 is pure relative control. Hairer's first-step estimate scales the rate by
    atol where the state starts at zero, and asked for steps far below the step floor, so
    dopri5 stopped at t = 0 at any atol below ~1e-80; at large γ, w's rate carries the lag's
    round-off times γk/σ, so where w passes through zero an atol far below rtol was never met
    and it ran out of steps (or stopped as too small). Both now converge, within the contract."""
    p = dict(stroke=alpha0, gamma=gamma, drag_ratio=0.5, rtol=rtol, atol=1e-300)
    c = twolink.limit_cycle(alpha0, gamma, rtol=rtol, atol=1e-300, samples=9, integrator="dopri5")
    assert c.converged, c.message
    assert_contract(c, p)


def test_samples_at_the_edge_of_shootings_floor_are_refused_not_vouched_for():
    """An independent check's reproducer: at atol 1e-22 this cycle needs the floor on w (its
    rate's round-off), which left θ off by 2.4e-19 where 2.1e-19 was counted, and the sampled
    power, which needs θ to 2.3e-20, was vouched for at 10.5 × its tolerance (two references).
    Shooting now counts the floor's part three times over and says why it cannot; without
    samples the same cycle converges."""
    kw = dict(drag_ratio=0.002, rtol=1.7129957091860884e-13, atol=1e-22, integrator="dopri5")
    c = twolink.limit_cycle(0.0003081051284646808, 269.1114777874952, samples=257, **kw)
    assert not c.converged and "round-off" in c.message and np.isnan(c.power).all()
    assert twolink.limit_cycle(0.0003081051284646808, 269.1114777874952, **kw).converged


@functools.lru_cache(maxsize=None)
def hinge_reference(alpha0, gamma, drag_ratio, times):
    """The hinge's positions from the start at the times (a tuple) over the period, by SciPy's
    DOP853 at rtol 1e-13 on (ψ, x, y), ψ = α/2 - θ the lag (so that the buoyant torque is right
    relative to the lag itself), a period after a start it forgets: the hinge moves at r θ̇
    across the medial line and a α̇ along it (Eq. 3), with docs/model.md's closed forms at the
    drag ratio ε, written out here: s = sin(α/2), c = cos(α/2), q = c² + ε s², p = s² + ε c²,
    a = s/(4p), r = c/(2q), k = 6q/(4q - 3c²)."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        al, ad = peer.stroke(t, alpha0)
        s, c = math.sin(0.5 * al), math.cos(0.5 * al)
        q, p = c * c + drag_ratio * s * s, s * s + drag_ratio * c * c
        theta_dot = gamma * 6.0 * q / (4.0 * q - 3.0 * c * c) * math.sin(y[0])
        across, along = c / (2.0 * q) * theta_dot, s / (4.0 * p) * ad
        st, ct = math.sin(0.5 * al - y[0]), math.cos(0.5 * al - y[0])
        return [0.5 * ad - theta_dot, ct * across - st * along, st * across + ct * along]

    psi_atol = 1e-16 * alpha0 / gamma
    warm = solve_ivp(lambda t, y: rhs(t, [y[0], 0.0, 0.0])[:1], (0.0, TAU), [0.0], method="DOP853", rtol=1e-13,
                     atol=psi_atol)
    sol = solve_ivp(rhs, (0.0, TAU), [warm.y[0, -1], 0.0, 0.0], method="DOP853", rtol=1e-13,
                    atol=[psi_atol, 1e-22, 1e-22], t_eval=np.array(times))
    assert warm.success and sol.success, sol.message
    return sol.y[1], sol.y[2]


@pytest.mark.parametrize("alpha0,gamma,drag_ratio,rtol,atol", [
    (0.0001225038314261458, 360.1596660152249, 0.5, 1e-13, 1.6339524514302433e-20),
    (0.0002264641139640427, 512.592198258365, 0.002, 1.877861821323413e-13, 4.2656687401039686e-19),
])
def test_collocations_hinge_turns_at_the_collocated_rate(alpha0, gamma, drag_ratio, rtol, atol):
    """Two independent checks' reproducers, where a small stroke swings to and fro at large γ:
    collocation moved the hinge at r C_θ(θ) across the medial line, and C_θ = γ k sin(α/2 - θ)
    carries θ's error at the nodes (its round-off and what Newton leaves) times γ k, 1500
    here, which the period's sum does not cancel: the sampled hinge positions were 22 × and
    7.9 × their tolerance (the first was then refused, as its spectrum stayed above the reach's
    tolerance at 512 points), and the net displacement 2 ×. The hinge now turns at θ's
    collocated rate (`Spectral::collocated_rate`: D θ's modes below γ k, C_θ's above), which
    has no mean and whose error is θ's error times min(mode, γ k)."""
    c = twolink.limit_cycle(alpha0, gamma, drag_ratio=drag_ratio, rtol=rtol, atol=atol, samples=257,
                            integrator="collocation")
    assert c.converged, c.message
    x, y = hinge_reference(alpha0, gamma, drag_ratio, tuple(c.t))
    tol = rtol * np.hypot(x, y).max() + atol
    assert np.abs(c.hinge_x - x).max() <= tol and np.abs(c.hinge_y - y).max() <= tol
    assert abs(c.hinge_dx - x[-1]) <= tol


def test_samples_below_collocations_round_off_are_refused_not_vouched_for():
    """An independent check's reproducer: at γ = 680, rtol 4.9e-13 collocation's θ was off by
    8ε·max|θ| at its nodes, and the sampled power, which needs θ to 1.2e-16 there, was vouched
    for at 10-18 × its tolerance. Collocation now says why it cannot; without samples the same
    cycle converges."""
    stroke = twolink.Fourier(1.506277650900088, [0.38283981965492303, 0.3985097598631399],
                             [0.9810575448749912, -0.2166843755488021])
    kw = dict(drag_ratio=0.017510526517996946, rtol=4.943859654359502e-13, atol=6.113879721919027e-28,
              integrator="collocation")
    c = twolink.limit_cycle(stroke, 679.7107090596397, samples=41, **kw)
    assert not c.converged and "round-off" in c.message and np.isnan(c.power).all()
    assert twolink.limit_cycle(stroke, 679.7107090596397, **kw).converged
