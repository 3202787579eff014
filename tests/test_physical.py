"""Physical units (issue 6): SI inputs to γ and the drag ratio by slender-body theory, and the
model's results back to SI."""

import dataclasses
import math
import warnings

import numpy as np
import pytest

import twolink
from twolink.units import MIN_ASPECT, QUANTITIES, Physical, physical

# The worked example: a 1 cm swimmer in glycerol, flapping slowly.
#   μ = 1.0 Pa s, L = 1 cm = 0.01 m, R = 0.1 mm = 1e-4 m, m = 1e-5 kg (10 mg),
#   g = 9.81 m/s², l = 1 mm = 1e-3 m, σ = 0.1 rad/s (period 2π/σ = 62.8 s), ρ = 1260 kg/m³.
EXAMPLE = dict(mu=1.0, length=0.01, radius=1e-4, mass=1e-5, g=9.81, offset=1e-3, frequency=0.1)
# By hand:
#   L/R = 100, ln(L/R) = 4.605170186
#   η⊥ = 4π μ / (ln(L/R) + 1/2) = 12.566370614 / 5.105170186 = 2.461498864 Pa s
#   η∥ = 2π μ / (ln(L/R) - 1/2) =  6.283185307 / 4.105170186 = 1.530554160 Pa s
#   η∥/η⊥ = 5.105170186 / (2 · 4.105170186) = 0.621797630
#   γ = m g l / (η⊥ L³ σ) = (1e-5 · 9.81 · 1e-3) / (2.461498864 · 1e-6 · 0.1)
#     = 9.81e-8 / 2.461498864e-7 = 0.398537661
#   speed unit L σ = 1e-3 m/s; power unit η⊥ L³ σ² = 2.461498864e-8 W;
#   energy unit η⊥ L³ σ = 2.461498864e-7 J; time unit 1/σ = 10 s;
#   Re at L σ = ρ L² σ / μ = 1260 · 1e-4 · 0.1 / 1 = 0.0126.
HAND = dict(eta_perp=2.461498864, eta_par=1.530554160, drag_ratio=0.621797630, gamma=0.398537661)


def test_hand_computed_example():
    p = physical(**EXAMPLE, density=1260.0)
    for name, value in HAND.items():
        assert getattr(p, name) == pytest.approx(value, rel=1e-9), name
    assert p.aspect_ratio == pytest.approx(100.0)
    assert p.period == pytest.approx(62.83185307, rel=1e-9)
    assert p.frequency_hz == pytest.approx(0.01591549431, rel=1e-9)
    assert p.speed(1.0) == pytest.approx(1e-3, rel=1e-14)
    assert p.power(1.0) == pytest.approx(2.461498864e-8, rel=1e-9)
    assert p.energy(1.0) == pytest.approx(2.461498864e-7, rel=1e-9)
    assert p.time(1.0) == pytest.approx(10.0, rel=1e-14)
    assert p.displacement(0.5) == pytest.approx(5e-3, rel=1e-14)
    assert p.reynolds() == pytest.approx(0.0126, rel=1e-12)
    assert p.reynolds(2e-3) == pytest.approx(0.0252, rel=1e-12)


def test_formulas_at_other_inputs():
    # The closed forms, independently of the hand example.
    mu, L, R, m, g, l, s = 2.5e-3, 0.02, 3e-5, 4e-4, 9.81, 2e-3, 7.0
    p = physical(mu, L, R, m, g, l, s)
    ln = math.log(L / R)
    eta_perp = 4 * math.pi * mu / (ln + 0.5)
    eta_par = 2 * math.pi * mu / (ln - 0.5)
    assert p.eta_perp == pytest.approx(eta_perp, rel=1e-15)
    assert p.eta_par == pytest.approx(eta_par, rel=1e-15)
    assert p.drag_ratio == pytest.approx((ln + 0.5) / (2 * ln - 1), rel=1e-14)
    assert p.gamma == pytest.approx(m * g * l / (eta_perp * L ** 3 * s), rel=1e-14)
    assert p.density == 1000.0  # water unless told otherwise


def test_units_round_trip():
    p = physical(**EXAMPLE)
    x = np.array([0.0, 1e-3, 0.25, 3.0, 1e4])
    for q in QUANTITIES:
        for v in (0.37, x):
            si = p.to_si(q, v)
            back = p.from_si(q, si)
            assert np.allclose(back, v, rtol=1e-15, atol=0), q
        assert isinstance(p.to_si(q, 2), float)
        assert p.to_si(q, 1.0) == p.scale(q)
    # The named converters are the same scales.
    assert p.speed(0.02) == p.to_si("speed", 0.02)
    assert p.power(0.1) == p.to_si("power", 0.1)
    assert p.displacement(0.1) == p.to_si("length", 0.1)
    assert p.time(math.pi) == p.to_si("time", math.pi)
    # SI → dimensionless → SI too, and the units are consistent: power = force · speed,
    # energy = power · time, torque = force · length.
    assert p.to_si("power", 1) == pytest.approx(p.to_si("force", 1) * p.to_si("speed", 1), rel=1e-15)
    assert p.to_si("energy", 1) == pytest.approx(p.to_si("power", 1) * p.to_si("time", 1), rel=1e-15)
    assert p.to_si("torque", 1) == pytest.approx(p.to_si("force", 1) * p.to_si("length", 1), rel=1e-15)
    v_si = 3.2e-6
    assert p.speed(p.from_si("speed", v_si)) == pytest.approx(v_si, rel=1e-15)
    with pytest.raises(ValueError, match="quantity"):
        p.to_si("velocity", 1.0)


def test_gamma_is_the_buoyant_couple_over_the_normal_drag_torque():
    # γ is the ratio of the buoyant couple m g l to the viscous torque scale η⊥ L³ σ, so
    # γ · (torque unit) = m g l exactly.
    p = physical(**EXAMPLE)
    assert p.gamma * p.to_si("torque", 1.0) == pytest.approx(p.mass * p.g * p.offset, rel=1e-15)


def test_limit_cycle_in_si():
    p = physical(**EXAMPLE, density=1260.0)
    c, si = p.limit_cycle(2.5, samples=50)
    assert c.converged and c.gamma == p.gamma and c.drag_ratio == p.drag_ratio
    assert c.t.size == 50  # keywords pass through
    assert si["dx"] == pytest.approx(c.dx * p.length, rel=1e-15)
    assert si["dy"] == pytest.approx(c.dy * p.length, rel=1e-15)
    assert si["mean_speed"] == pytest.approx(c.mean_speed * p.length * p.frequency, rel=1e-15)
    assert si["mean_power"] == pytest.approx(c.mean_power * p.eta_perp * p.length ** 3 * p.frequency ** 2, rel=1e-15)
    assert si["work"] == pytest.approx(c.work * p.eta_perp * p.length ** 3 * p.frequency, rel=1e-15)
    assert si["period"] == pytest.approx(2 * math.pi / p.frequency)
    # Mean speed = displacement per period over the period, in SI as in the model.
    assert si["mean_speed"] == pytest.approx(math.hypot(si["dx"], si["dy"]) / si["period"], rel=1e-12)
    assert si["mean_power"] == pytest.approx(si["work"] / si["period"], rel=1e-12)
    # The efficiency from SI quantities alone: towing the straightened body (length 2L) along
    # its axis at the mean speed costs η∥ · 2L · U².
    e_si = p.eta_par * 2 * p.length * si["mean_speed"] ** 2 / si["mean_power"]
    assert e_si == pytest.approx(c.efficiency, rel=1e-12) and si["efficiency"] == c.efficiency
    # Low Reynolds number, as the model assumes.
    assert si["reynolds"] == pytest.approx(1260 * si["mean_speed"] * p.length / p.mu, rel=1e-12)
    assert si["reynolds"] < si["reynolds_stroke"] < 0.1
    with pytest.raises(TypeError, match="gamma"):
        p.limit_cycle(2.5, gamma=1.0)
    with pytest.raises(TypeError, match="drag_ratio"):
        p.limit_cycle(2.5, drag_ratio=0.5)


def test_a_fourier_stroke_in_si():
    p = physical(**EXAMPLE)
    c, si = p.limit_cycle(twolink.Fourier(2.0, [0.0, 0.2], [1.5, 0.1]))
    assert c.converged and si["mean_speed"] > 0 and si["mean_power"] > 0


@pytest.mark.parametrize("name", list(EXAMPLE) + ["density"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_every_argument_is_checked(name, bad):
    kw = dict(EXAMPLE, density=1000.0)
    kw[name] = bad
    with pytest.raises(ValueError, match=name):
        physical(**kw)


@pytest.mark.parametrize("bad", ["1", None, True, [1.0]])
def test_non_numbers_are_refused(bad):
    with pytest.raises(TypeError, match="mu"):
        physical(**dict(EXAMPLE, mu=bad))


def test_stubby_links_are_refused_or_warned():
    # L/R <= e^{3/2}: the slender-body drag ratio would exceed 1 (η∥ > η⊥), outside the model.
    for aspect in (1.0, 1.5, math.exp(0.5), 3.0, MIN_ASPECT):
        with pytest.raises(ValueError, match="radius"):
            physical(**dict(EXAMPLE, radius=EXAMPLE["length"] / aspect))
    # e^{3/2} < L/R < 10: accepted, with a warning that slender-body theory is poor there.
    with pytest.warns(UserWarning, match="slender-body"):
        p = physical(**dict(EXAMPLE, radius=EXAMPLE["length"] / 5.0))
    assert 0.5 < p.drag_ratio <= 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        physical(**dict(EXAMPLE, radius=EXAMPLE["length"] / 10.0))  # no warning from 10 on


def test_drag_ratio_tends_to_the_papers_one_half():
    # η∥/η⊥ = (ln(L/R) + 1/2)/(2 ln(L/R) - 1) = 1/2 + 1/(2 ln(L/R) - 1): slowly, from above.
    aspects = (10, 1e2, 1e4, 1e8, 1e30)
    ratios = [physical(**dict(EXAMPLE, radius=EXAMPLE["length"] / a)).drag_ratio for a in aspects]
    assert all(0.5 < r <= 1 for r in ratios)
    assert ratios == sorted(ratios, reverse=True)
    for a, r in zip(aspects, ratios):
        assert r - 0.5 == pytest.approx(1 / (2 * math.log(a) - 1), rel=1e-12)
    with pytest.warns(UserWarning):
        p = physical(**dict(EXAMPLE, radius=EXAMPLE["length"] / (MIN_ASPECT * 1.0001)))
    assert p.drag_ratio < 1 and p.drag_ratio == pytest.approx(1, abs=1e-3)


def test_physical_is_frozen_and_validated_on_construction():
    p = Physical(**EXAMPLE)
    assert p == physical(**EXAMPLE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.gamma = 1.0
    with pytest.raises(TypeError):
        Physical(**EXAMPLE, gamma=1.0)  # derived, not an input
    assert twolink.Physical is Physical


def test_twolink_physical_stays_the_function():
    import twolink.units  # noqa: F401  (what any `from twolink.units import ...` does)

    assert twolink.physical is physical
