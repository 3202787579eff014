"""Broadcasting (issue 11): the vectorised functions follow numpy's rules over every numeric
argument, give floats for scalar input, and each element equals the scalar call. The
linearised theory (paper Eq. 6-7) is written once, in twolink.linearized, and Fig. 4 uses it.
The references are the scalar calls and the closed forms written out here."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

import twolink
from twolink import linearized

A0 = np.array([[0.5], [1.0], [2.0]])  # (3, 1)
G = np.array([0.05, 1 / 6, 1.0, 4.0])  # (4,)
E = np.array([0.3, 0.5, 1.0, 0.01])  # (4,)


def _each(fn, *arrays):
    """fn over the broadcast of ``arrays``, one scalar call per element."""
    b = np.broadcast_arrays(*arrays)
    out = [fn(*(float(x[i]) for x in b)) for i in np.ndindex(b[0].shape)]
    if isinstance(out[0], tuple):
        return tuple(np.array([o[k] for o in out]).reshape(b[0].shape) for k in range(len(out[0])))
    return np.array(out).reshape(b[0].shape)


@pytest.mark.parametrize("name", ["area", "displacement_leading"])
def test_linearized_broadcasts_over_alpha0_and_gamma(name):
    fn = getattr(linearized, name)
    got = fn(A0, G)
    want = _each(fn, A0, G)
    for g, w in zip(got if isinstance(got, tuple) else (got,), want if isinstance(want, tuple) else (want,)):
        assert g.shape == (3, 4)
        np.testing.assert_allclose(g, w, rtol=1e-15)


def test_linearized_area_is_eq7s_closed_form():
    k = 6 * G
    np.testing.assert_allclose(linearized.area(A0, G), math.pi * A0 ** 2 * k / (8 * (1 + k * k)), rtol=1e-15)
    assert type(linearized.area(1.0, 1 / 6)) is float


def test_theta_and_alpha_broadcast_over_t_alpha0_gamma():
    t = np.linspace(0, 2 * math.pi, 5)[:, None, None]  # (5, 1, 1)
    th = linearized.theta(t, A0, G)
    assert th.shape == (5, 3, 4)
    k = 6 * G
    np.testing.assert_allclose(th, A0 / 4 + A0 * k / (4 * (1 + k * k)) * (k * np.sin(t) - np.cos(t)), rtol=1e-14)
    al = linearized.alpha(t, A0)
    assert al.shape == (5, 3, 1)
    np.testing.assert_allclose(al, A0 / 2 * (1 + np.sin(t)))
    assert type(linearized.theta(0.5, np.array(1.0), np.float32(0.3))) is float


def test_rate_and_b1_broadcast():
    np.testing.assert_allclose(linearized.rate(G), 6 * G)
    np.testing.assert_allclose(linearized.b1(E), (1 / E + 1 - 2 * E) / 8)
    assert type(linearized.rate(1)) is float and type(linearized.b1()) is float


def test_displacement_broadcasts_over_alpha0_gamma_and_drag_ratio():
    a0, g, e = np.array([0.5, 1.0]), np.array([[0.3], [1.0]]), 0.5
    dx, dy = linearized.displacement(a0, g, drag_ratio=e)
    assert dx.shape == dy.shape == (2, 2)
    want = _each(lambda a, gg: linearized.displacement(a, gg, drag_ratio=e), a0, g)
    np.testing.assert_allclose(dx, want[0], rtol=1e-14)
    np.testing.assert_allclose(dy, want[1], rtol=1e-14)
    dx, dy = linearized.displacement(1.0, 0.3, drag_ratio=np.array([0.3, 0.5]))
    assert dx.shape == (2,)
    assert dx[1] == linearized.displacement(1.0, 0.3)[0]
    assert all(type(v) is float for v in linearized.displacement(1.0, 0.3))


def test_linearized_shapes_that_do_not_broadcast_name_the_arguments():
    with pytest.raises(ValueError, match=r"alpha0 \(2,\), gamma \(3,\)"):
        linearized.area([1.0, 2.0], [0.1, 0.2, 0.3])


def test_bad_elements_are_named_with_their_index():
    with pytest.raises(ValueError, match=r"^gamma must be finite real numbers in \[1e-06, 1000\], got -1 at index 2"):
        linearized.area(1.0, [0.1, 0.2, -1.0])
    with pytest.raises(ValueError, match=r"^alpha0 must be finite real numbers in \(0, 2π\), got 7 at index \(1, 0\)"):
        linearized.area([[1.0], [7.0]], 0.3)


def test_buoyant_rotation_broadcasts_over_gamma_and_drag_ratio():
    al, th = np.array([0.5, 2.0, 4.0]), 0.1
    got = twolink.buoyant_rotation(al[:, None], th, G, drag_ratio=0.5)
    assert got.shape == (3, 4)
    np.testing.assert_allclose(got, _each(lambda a, g: twolink.buoyant_rotation(a, th, g), al[:, None], G),
                               rtol=1e-15)
    # at the paper's drag ratio, Eq. 3: C_θ = 3γ (3 + cos α)/(3 - cos α) sin(α/2 - θ)
    k = 3 * (3 + np.cos(al[:, None])) / (3 - np.cos(al[:, None]))
    np.testing.assert_allclose(got, G * k * np.sin(al[:, None] / 2 - th), rtol=1e-12)
    both = twolink.buoyant_rotation(1.0, 0.0, G, drag_ratio=E)
    np.testing.assert_allclose(both, _each(lambda g, e: twolink.buoyant_rotation(1.0, 0.0, g, e), G, E), rtol=1e-15)


@pytest.mark.parametrize("fn", [twolink.curl, lambda a, t, drag_ratio: twolink.connection(a, t, "hinge", drag_ratio)])
def test_connection_and_curl_broadcast_over_drag_ratio(fn):
    al = np.linspace(0.2, 6.0, 5)[:, None]
    got = fn(al, 0.3, drag_ratio=E)
    assert got[0].shape == got[1].shape == (5, 4)
    want = _each(lambda a, e: fn(a, 0.3, drag_ratio=e), al, E)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-15)
    np.testing.assert_allclose(got[1], want[1], rtol=1e-15)
    assert all(type(v) is float for v in fn(1.0, 0.3, drag_ratio=np.array(0.5)))


def test_fields_of_empty_arrays_are_empty():
    cx, cy = twolink.curl(np.empty((0, 3)), 0.0, drag_ratio=E[:3])
    assert cx.shape == cy.shape == (0, 3)


def test_zero_d_arrays_are_scalars_everywhere():
    x = np.array(1.0)
    assert type(twolink.curl(x, x)[0]) is float
    assert type(linearized.area(x, np.array(0.3))) is float
    assert twolink.limit_cycle(np.array(2.0), np.array(0.3), drag_ratio=np.array(0.5)).converged


def test_fig4_uses_the_linearised_area():
    pytest.importorskip("matplotlib")
    from twolink.plot import fig4

    src = inspect.getsource(fig4)
    assert "linearized.area" in src and "8.0 * (1.0 + k" not in src
