"""The geometric fields of the paper's Fig. 2 over the shape-orientation plane (α, θ),
computed in the Rust core (rust/fields.rs) and broadcast over numpy arrays here.

- `connection`: the rows of the local connection, (ẋ', ẏ') = (A_x', A_y') α̇ (Eq. 5), or of
  the hinge with ``frame="hinge"`` (the α̇ part of Eq. 3).
- `curl`: the curls of the rows, -∂A_x'/∂θ = cos θ·b(α) and -∂A_y'/∂θ = sin θ·b(α): over a
  loop traversed counter-clockwise in (α, θ) their area integrals are Δx', Δy' (MODEL.md).
- `buoyant_rotation`: C_θ(α, θ), the rotation rate of the buoyant couple (Eq. 3).

Angles in radians; the connection in lengths L per radian of α; C_θ in radians per 1/σ.
Scalars in give floats out; arrays broadcast against each other.
"""

from __future__ import annotations

import numpy as np

from . import _core
from ._validate import drag_ratio as _check_ratio, positive

FRAMES = ("rotation", "hinge")


def _angles(**named):
    """The named angle arguments as float arrays broadcast to one shape; TypeError for
    non-real input, ValueError for non-finite values or shapes that do not broadcast."""
    arrays = []
    for name, value in named.items():
        if isinstance(value, (bool, np.bool_, str, bytes)):
            raise TypeError(f"{name} must be a real number or an array of them, got {type(value).__name__}")
        try:
            arr = np.asarray(value)
        except Exception as e:  # ragged sequences and the like
            raise TypeError(f"{name} must be a real number or an array of them: {e}") from None
        if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
            raise TypeError(f"{name} must be real (integer or float), got an array of dtype {arr.dtype}")
        arr = arr.astype(float)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {arr[~np.isfinite(arr)].ravel()[0]}")
        arrays.append(arr)
    try:
        out = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in zip(named, arrays))
        raise ValueError(f"the shapes do not broadcast: {shapes}") from None
    scalar = all(a.ndim == 0 for a in arrays)
    return out[0].shape, scalar, [np.ascontiguousarray(a.ravel(), dtype=np.float64) for a in out]


def _shape(shape, scalar, values):
    if scalar:
        return tuple(float(v[0]) for v in values) if isinstance(values, tuple) else float(values[0])
    if isinstance(values, tuple):
        return tuple(v.reshape(shape) for v in values)
    return values.reshape(shape)


def connection(alpha, theta, frame: str = "rotation", drag_ratio: float = 0.5):
    """The rows (A_x, A_y) of the local connection at (α, θ), with ẋ = A_x α̇, ẏ = A_y α̇.

    frame="rotation": the centre of buoyant rotation (x', y'), paper Eq. 5:
        A_x' = -sin θ · b(α), A_y' = cos θ · b(α), b = a + r'.
    frame="hinge": the hinge (x, y), the α̇ part of Eq. 3 (the drift r C_θ comes on top):
        A_x = -sin θ · a(α), A_y = cos θ · a(α).
    alpha, theta: hinge angle and medial-line orientation (radians), broadcast together.
    drag_ratio: η∥/η⊥ in (0, 1]; 1/2 is the paper's (then a, r are Eq. 3-4).
    Returns a pair of arrays of the broadcast shape (floats for scalar input), in L per radian.
    """
    if not isinstance(frame, str):
        raise TypeError(f"frame must be a string, 'rotation' or 'hinge', got {type(frame).__name__}")
    if frame not in FRAMES:
        raise ValueError(f"frame must be 'rotation' or 'hinge', got {frame!r}")
    ratio = _check_ratio(drag_ratio)
    shape, scalar, (a, t) = _angles(alpha=alpha, theta=theta)
    return _shape(shape, scalar, _core.connection(a, t, frame, ratio))


def curl(alpha, theta, drag_ratio: float = 0.5):
    """The curls of the rows of the rotation-frame connection (the constraint curvature
    functions): (cos θ · b(α), sin θ · b(α)) = (-∂A_x'/∂θ, -∂A_y'/∂θ).

    Over a loop traversed counter-clockwise in the (α, θ) plane (α across, θ up), Δx' and Δy'
    are the area integrals of these over the enclosed region (Stokes's theorem, MODEL.md).
    Returns a pair of arrays of the broadcast shape (floats for scalar input), in L per rad².
    """
    ratio = _check_ratio(drag_ratio)
    shape, scalar, (a, t) = _angles(alpha=alpha, theta=theta)
    return _shape(shape, scalar, _core.curl(a, t, ratio))


def buoyant_rotation(alpha, theta, gamma, drag_ratio: float = 0.5):
    """C_θ(α, θ) = γ k(α) sin(α/2 - θ), the rotation rate of the medial line under the buoyant
    couple (paper Eq. 3: k = 3 (3 + cos α)/(3 - cos α) at the paper's drag ratio), in radians
    per 1/σ. gamma: γ = m g l / (η⊥ L³ σ), finite and > 0. Zero on the equilibrium θ = α/2.
    """
    g = positive("gamma", gamma)
    ratio = _check_ratio(drag_ratio)
    shape, scalar, (a, t) = _angles(alpha=alpha, theta=theta)
    return _shape(shape, scalar, _core.buoyant_rotation(a, t, g, ratio))
