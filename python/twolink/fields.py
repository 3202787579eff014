"""The geometric fields of the paper's Fig. 2 over the shape-orientation plane (α, θ),
computed in the Rust core (rust/fields.rs) and broadcast over numpy arrays here.

- `connection`: the rows of the local connection, (ẋ', ẏ') = (A_x', A_y') α̇ (Eq. 5), or of
  the hinge with ``frame="hinge"`` (the α̇ part of Eq. 3).
- `curl`: the curls of the rows, -∂A_x'/∂θ = cos θ·b(α) and -∂A_y'/∂θ = sin θ·b(α): over a
  loop traversed counter-clockwise in (α, θ) their area integrals are Δx', Δy' (docs/model.md).
- `buoyant_rotation`: C_θ(α, θ), the rotation rate of the buoyant couple (Eq. 3).

Angles in radians; the connection in lengths L per radian of α; C_θ in radians per 1/σ.
Scalars in give floats out; arrays broadcast against each other.

With ``hydrodynamics=`` (a `twolink.Hydrodynamics`) the coefficient functions come from that
resistance model's table (`twolink.hydrodynamics.coefficients`) instead of RFT at the drag
ratio: b(α) for the rotation-frame connection and the curls, a(α) for the hinge connection,
k(α) (the table's c) for C_θ; α must then lie in [0, 2π].
"""

from __future__ import annotations

import numpy as np

from . import _core
from ._validate import DRAG_RATIO_RANGE, GAMMA_RANGE, TWO_PI, broadcast, choice, reals, shaped

FRAMES = ("rotation", "hinge")


_NO_GAMMA = object()


def _fields(kernel, alpha, theta, drag_ratio, gamma=_NO_GAMMA):
    """``kernel(alpha, theta, *scalars)`` over the broadcast of α, θ, the drag ratio (and γ):
    the core takes one drag ratio (and γ) per call, so it is called once per distinct value."""
    named = {"alpha": reals("alpha", alpha), "theta": reals("theta", theta),
             "drag_ratio": reals("drag_ratio", drag_ratio, **DRAG_RATIO_RANGE)}
    if gamma is not _NO_GAMMA:
        named["gamma"] = reals("gamma", gamma, **GAMMA_RANGE)
    shape, scalar, (a, t, *params) = broadcast(**named)
    if a.size == 0:
        out = kernel(a, t, *(0.5 for _ in params))
    else:
        key = np.stack(params, axis=1)
        unique, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        parts = None
        for j, values in enumerate(unique):
            sel = np.nonzero(inverse == j)[0]
            got = kernel(np.ascontiguousarray(a[sel]), np.ascontiguousarray(t[sel]), *map(float, values))
            got = got if isinstance(got, tuple) else (got,)
            if parts is None:
                parts = tuple(np.empty(a.size) for _ in got)
            for p, g in zip(parts, got):
                p[sel] = g
        out = parts if len(parts) > 1 else parts[0]
    return shaped(shape, scalar, out)


def _table_fields(hydrodynamics, drag_ratio, alpha, theta, gamma=None):
    """(α, θ, γ, the table's coefficients at α), broadcast, for a resistance model's table."""
    from .hydrodynamics import as_hydrodynamics

    hyd = as_hydrodynamics(hydrodynamics)
    if not (isinstance(drag_ratio, (int, float)) and drag_ratio == 0.5):
        raise TypeError("drag_ratio is set by hydrodynamics, not a keyword (leave it at 0.5)")
    named = {"alpha": reals("alpha", alpha, lo=0.0, hi=TWO_PI, lo_open=False, hi_open=False),
             "theta": reals("theta", theta)}
    if gamma is not None:
        named["gamma"] = reals("gamma", gamma, **GAMMA_RANGE)
    shape, scalar, arrays = broadcast(**named)
    table = _core.hydro_coefficients(arrays[0], hyd.aspect_ratio, hyd.model)
    if not np.all(table["valid"]):
        from .hydrodynamics import warn_outside
        warn_outside(hyd.valid_alpha[0], hyd.aspect_ratio, "the values there are the continuation; "
                     "Hydrodynamics.valid", stacklevel=3)
    return shape, scalar, arrays, table


def _rows(shape, scalar, theta, g):
    """(-sin θ · g, cos θ · g): the rows of a connection with coefficient g(α)."""
    return shaped(shape, scalar, (-np.sin(theta) * g, np.cos(theta) * g))


def connection(alpha, theta, frame: str = "rotation", drag_ratio=0.5, hydrodynamics=None):
    """The rows (A_x, A_y) of the local connection at (α, θ), with ẋ = A_x α̇, ẏ = A_y α̇.

    frame="rotation": the centre of buoyant rotation (x', y'), paper Eq. 5:
        A_x' = -sin θ · b(α), A_y' = cos θ · b(α), b = a + r'.
    frame="hinge": the hinge (x, y), the α̇ part of Eq. 3 (the drift r C_θ comes on top):
        A_x = -sin θ · a(α), A_y = cos θ · a(α).
    alpha, theta: hinge angle and medial-line orientation (radians).
    drag_ratio: η∥/η⊥ in (0, 1]; 1/2 is the paper's (then a, r are Eq. 3-4).
    hydrodynamics: None, or a `twolink.Hydrodynamics` whose table gives a and b (module docstring).
    α, θ and the drag ratio broadcast together. Returns a pair of arrays of the broadcast
    shape (floats for scalar input), in L per radian.
    """
    frame = choice("frame", frame, FRAMES)
    if hydrodynamics is not None:
        shape, scalar, (a, t), table = _table_fields(hydrodynamics, drag_ratio, alpha, theta)
        return _rows(shape, scalar, t, table["b" if frame == "rotation" else "a"])
    return _fields(lambda a, t, r: _core.connection(a, t, frame, r), alpha, theta, drag_ratio)


def curl(alpha, theta, drag_ratio=0.5, hydrodynamics=None):
    """The curls of the rows of the rotation-frame connection (the constraint curvature
    functions): (cos θ · b(α), sin θ · b(α)) = (-∂A_x'/∂θ, -∂A_y'/∂θ).

    Over a loop traversed counter-clockwise in the (α, θ) plane (α across, θ up), Δx' and Δy'
    are the area integrals of these over the enclosed region (Stokes's theorem, docs/model.md).
    hydrodynamics: None, or a `twolink.Hydrodynamics` whose table gives b (module docstring).
    α, θ and the drag ratio broadcast together. Returns a pair of arrays of the broadcast
    shape (floats for scalar input), in L per rad².
    """
    if hydrodynamics is not None:
        shape, scalar, (a, t), table = _table_fields(hydrodynamics, drag_ratio, alpha, theta)
        return shaped(shape, scalar, (np.cos(t) * table["b"], np.sin(t) * table["b"]))
    return _fields(_core.curl, alpha, theta, drag_ratio)


def buoyant_rotation(alpha, theta, gamma, drag_ratio=0.5, hydrodynamics=None):
    """C_θ(α, θ) = γ k(α) sin(α/2 - θ), the rotation rate of the medial line under the buoyant
    couple (paper Eq. 3: k = 3 (3 + cos α)/(3 - cos α) at the paper's drag ratio), in radians
    per 1/σ. gamma: γ = m g l / (η⊥ L³ σ), finite and > 0. Zero on the equilibrium θ = α/2.
    hydrodynamics: None, or a `twolink.Hydrodynamics` whose table gives k (its c; module docstring).
    α, θ, γ and the drag ratio broadcast together (floats for scalar input).
    """
    if hydrodynamics is not None:
        shape, scalar, (a, t, g), table = _table_fields(hydrodynamics, drag_ratio, alpha, theta, gamma)
        return shaped(shape, scalar, g * table["k"] * np.sin(a / 2 - t))
    return _fields(lambda a, t, r, g: _core.buoyant_rotation(a, t, g, r), alpha, theta, drag_ratio, gamma)
