"""One limit cycle of the buoyant two-link swimmer and its figures of merit (docs/model.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import lru_cache

import numpy as np

from . import _core
from ._validate import TWO_PI, drag_ratio as _check_ratio, gamma as _check_gamma, integer, integrator as _check_integrator
from ._validate import kinematics as _check_kinematics, reals, tolerances
from ._validate import ALPHA0_MIN, ATOL_MAX, ATOL_MIN, DRAG_RATIO_RANGE, GAMMA_RANGE, INTEGRATORS, KINEMATICS
from ._validate import MAX_PERIODS_MAX, MAX_PERIODS_MIN, RTOL_MAX, RTOL_MIN, max_periods as _check_max_periods
from ._validate import theta_guess as _check_theta_guess
from .strokes import Sinusoid, Stroke, as_stroke


#: Status codes of a limit cycle (as in the Rust core).
STATUS = {0: "converged", 1: "not converged", 2: "integration failed", 3: "unstable"}


# Not slots: the core fills the instance's __dict__ in one call (a frozen dataclass's
# __init__ sets its 36 fields one by one, ~10 µs), and leaves out the fields that have their
# class-level defaults (`_AT_DEFAULT`, set below the class).
@dataclass(frozen=True, eq=False)
class LimitCycle:
    """The stable periodic solution of θ̇ = C_θ(α(t), θ) and one period on it.

    Lengths in L, time in 1/σ, power in η⊥ L³ σ² (dimensionless; see `twolink.physical`, in twolink/units.py).
    ``dx``, ``dy`` are Δx', Δy' per period of the centre of rotation (paper Eq. 5); the hinge
    moves by the same amount (``hinge_dx``, ``hinge_dy``) since r(α) returns to its start.
    """

    stroke: Stroke
    gamma: float
    drag_ratio: float
    rtol: float
    atol: float
    kinematics: str
    theta0: float
    residual: float
    dx: float
    dy: float
    hinge_dx: float
    hinge_dy: float
    work: float
    hinge_work: float
    mean_speed: float
    mean_power: float
    efficiency: float
    floquet: float
    floquet_exponent: float
    iterations: int
    periods: int
    points: int
    nfev: int
    accepted: int
    rejected: int
    status: int
    message: str
    integrator: str
    last_iterate: dict | None = field(repr=False)
    t: np.ndarray = field(repr=False)
    alpha: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    hinge_x: np.ndarray = field(repr=False)
    hinge_y: np.ndarray = field(repr=False)
    power: np.ndarray = field(repr=False)
    #: False if the stroke leaves the valid α range of the resistance model (`twolink.hydrodynamics`).
    hydrodynamics_valid: bool = True
    #: The fraction of the period spent outside it.
    hydrodynamics_outside: float = 0.0

    @property
    def converged(self) -> bool:
        return self.status == 0

    @property
    def success(self) -> bool:
        """Alias of `converged`, as SciPy's results."""
        return self.converged

    @property
    def alpha0(self) -> float:
        """The stroke's largest hinge angle (α0 of the paper's sinusoid)."""
        if isinstance(self.stroke, Sinusoid):
            return self.stroke.alpha0
        return self.stroke.amplitude

    @property
    def displacement(self) -> tuple[float, float]:
        return (self.dx, self.dy)

    def trajectory(self, t) -> dict[str, np.ndarray]:
        """The state over one period at the times t (sorted, in [0, 2π]) from dense output:
        theta, x, y (x', y'), hinge_x, hinge_y, work, hinge_work."""
        if not self.converged:  # θ0 is NaN: there is no cycle to integrate along
            raise ValueError(f"the limit cycle did not converge ({self.message}); it has no trajectory")
        t = np.ascontiguousarray(reals("t", t, lo=0.0, hi=TWO_PI, lo_open=False, hi_open=False).ravel())
        return _core.trajectory(self.stroke.kind, self.stroke.coefficients(), self.gamma, self.theta0, t,
                                drag_ratio=self.drag_ratio, kinematics_name=self.kinematics,
                                rtol=self.rtol, atol=self.atol)

    @property
    def enclosed_area(self) -> float:
        """Signed area of the (α, θ) loop, rad² (counter-clockwise positive; `twolink.geometry`).
        Only for strokes with one maximum and one minimum of α per period (NotImplementedError
        otherwise)."""
        from .geometry import enclosed_area
        return enclosed_area(self)

    def stokes_displacement(self, nodes: int | None = None, **tolerances) -> tuple[float, float]:
        """(Δx', Δy') as the area integrals of the curls over the enclosed region (Stokes's
        theorem; adaptive to ``rtol``, ``atol`` keywords, or a fixed rule with `nodes`;
        `twolink.geometry.stokes_displacement`). Only for strokes with one maximum and one
        minimum of α per period (NotImplementedError otherwise; ``dx``, ``dy`` hold any
        stroke's displacement)."""
        from .geometry import stokes_displacement
        return stokes_displacement(self, nodes=nodes, **tolerances)

    def __repr__(self) -> str:
        return (f"LimitCycle({self.stroke!r}, gamma={self.gamma:g}, theta0={self.theta0:.6g}, "
                f"dx={self.dx:.6g}, dy={self.dy:.6g}, mean_speed={self.mean_speed:.4g}, "
                f"efficiency={self.efficiency:.4g}, floquet={self.floquet:.3g}, "
                f"status={STATUS.get(self.status, self.status)!r}"
                + (f", message={self.message!r}" if self.message else "") + ")")


# What the core leaves out of a LimitCycle's __dict__ when it has its default here, the class
# attribute: the samples when none were asked for (one shared, read-only empty array), the
# last iterate when there is none (None), and RFT's hydrodynamic validity (the dataclass's
# defaults). Every field reads the same either way; a stored instance keeps what it has.
_NO_SAMPLES = np.zeros(0)
_NO_SAMPLES.setflags(write=False)
_AT_DEFAULT = {"last_iterate": None, **dict.fromkeys(("t", "alpha", "theta", "x", "y", "hinge_x", "hinge_y", "power"),
                                                     _NO_SAMPLES),
               "hydrodynamics_valid": True, "hydrodynamics_outside": 0.0}
for _name, _value in _AT_DEFAULT.items():
    setattr(LimitCycle, _name, _value)


_D = _core.DEFAULTS
# The keywords' defaults, named so that the fast test below knows them by identity.
_DRAG_RATIO, _SAMPLES, _MAX_PERIODS = _D["paper_drag_ratio"], 0, _D["max_periods"]
_KINEMATICS, _INTEGRATOR = KINEMATICS[0], INTEGRATORS[0]


def limit_cycle(alpha0, gamma, *, drag_ratio: float = _DRAG_RATIO, rtol: float = _D["rtol"],
                atol: float = _D["atol"], samples: int = _SAMPLES, theta_guess: float | None = None,
                max_periods: int = _MAX_PERIODS, kinematics: str = _KINEMATICS,
                integrator: str = _INTEGRATOR, hydrodynamics=None) -> LimitCycle:
    """The limit cycle of the swimmer for the stroke ``alpha0`` at buoyancy ratio ``gamma``.

    alpha0: the paper's stroke amplitude, α(t) = α0/2 (1 + sin t), in [1e-4, 2π); or any
        `twolink.Stroke` (e.g. `twolink.Fourier`).
    gamma: γ = m g l / (η⊥ L³ σ), in [1e-6, 1e3].
    drag_ratio: η∥/η⊥ in [1e-3, 1]; 1/2 is the paper's.
    rtol, atol: tolerances, rtol in [1e-13, 1e-3], atol in [1e-300, 1e-3] (the contract below).
    samples: if N > 0, also sample the final period at N times t_i = 2π i/(N-1), t_0 = 0 and
        t_{N-1} = 2π exactly (t, alpha, theta, x, y, hinge_x, hinge_y, power arrays).
    theta_guess: θ(0) to start Newton's method from, |theta_guess| <= 1e4 (default: the
        linearised cycle, Eq. 7).
    max_periods: the most periods Dormand-Prince integrates (Newton's iterations on the
        period map and the final period), in [2, 100000]. Collocation integrates no period
        and does not use it: its work is bounded by its own grids (at most 512 points, 30
        Newton steps a grid).
    kinematics: "closed_form" (fast) or "rft" (the general 3×3 RFT solve at every step).
    integrator: "dopri5" (Newton on the period map, Dormand-Prince 5(4) time integration),
        "collocation" (Fourier collocation of the periodic problem), or "auto" (collocation,
        measured faster for every stroke and γ, with the closed-form kinematics or a
        ``hydrodynamics`` table; Dormand-Prince with "rft" and wherever collocation does not
        vouch for its result, which ``message`` then says). A solver named explicitly never gives way.
    hydrodynamics: None (RFT at ``drag_ratio``) or a `twolink.Hydrodynamics` (slender-body theory
        with the links' interactions, or RFT with slender-body coefficients), which then sets
        the coefficients, the drag ratio and the towing power (leave drag_ratio and kinematics
        at their defaults). A stroke leaving its valid α range is warned about and flagged
        (``hydrodynamics_valid``, ``hydrodynamics_outside``).

    **The accuracy contract.** When ``converged`` is True, every figure lies within
    K·(rtol·s + atol) of the exact limit cycle of the model, K = 10 (``_core.DEFAULTS
    ["contract_k"]``), with the scale s of each figure: θ0 and the sampled θ: max(1, |θ|);
    dx, dy: the deviation path length D = ∫|e(θ(t)) − e(θ0)|·|b(α)α̇| dt (≥ |Δ|: the back-
    and-forth the net displacement is the remainder of), hinge_dx, hinge_dy: the hinge's own
    deviation path length D_h = ∫|v(t) − a(α)α̇ e(θ0)| dt (v its velocity, turning about the
    centre of rotation included), mean_speed: D/2π; work, mean_power, floquet_exponent: their own magnitude; the
    sampled (x, y) and (hinge_x, hinge_y): their largest distance from the start over the
    period (as vectors), the sampled power: its largest value. The
    efficiency and the Floquet multiplier carry the relative error that follows (2 δŝ/ŝ +
    δP/⟨P⟩, and δ ln μ). ``residual`` is the estimated error in θ0; θ0 is reported within
    half a turn of the stroke's equilibrium θ = ᾱ/2 on every path.

    A cycle that is not found comes back with ``converged == False``, a ``status``, a
    ``message`` and NaN figures (``last_iterate`` keeps where the solver stopped, for
    diagnosis only); bad input raises ValueError or TypeError naming the argument.

        >>> c = limit_cycle(2.0, 0.3)
        >>> c.converged, round(c.dx, 4), round(c.dy, 4), round(100 * c.efficiency, 3)
        (True, 0.0856, 0.0462, 0.314)
        >>> c = limit_cycle(2.0, 1e-5, integrator="dopri5", max_periods=2)   # too few periods
        >>> c.converged, c.efficiency, sorted(c.last_iterate)
        (False, nan, ['dx', 'dy', 'efficiency', 'theta0'])
        >>> limit_cycle(7.0, 0.3)
        Traceback (most recent call last):
        ...
        ValueError: alpha0 must be ...
    """
    if not (type(gamma) is float and _G_LO <= gamma <= _G_HI
            and type(rtol) is float and RTOL_MIN <= rtol <= RTOL_MAX
            and type(atol) is float and ATOL_MIN <= atol <= ATOL_MAX
            and (drag_ratio is _DRAG_RATIO or type(drag_ratio) is float and _R_LO <= drag_ratio <= 1.0)
            and (samples is _SAMPLES or type(samples) is int and 0 <= samples <= _MAX_SAMPLES)
            and (max_periods is _MAX_PERIODS or type(max_periods) is int and MAX_PERIODS_MIN <= max_periods <= MAX_PERIODS_MAX)
            and (kinematics is _KINEMATICS or type(kinematics) is str and kinematics in KINEMATICS)
            and (integrator is _INTEGRATOR or type(integrator) is str and integrator in INTEGRATORS)
            and (theta_guess is None or type(theta_guess) is float)):
        # Anything but plain values in range takes the full checks, which name the argument
        # and its range (the fast test above only ever lets valid values through; a keyword
        # left at its default, the very object, passes by identity).
        gamma = _check_gamma(gamma)
        drag_ratio = _check_ratio(drag_ratio)
        rtol, atol = tolerances(rtol, atol)
        samples = integer("samples", samples, lo=0, hi=_MAX_SAMPLES)
        max_periods = _check_max_periods(max_periods)
        kinematics = _check_kinematics(kinematics)
        integrator = _check_integrator(integrator)
    if theta_guess is not None:
        theta_guess = _check_theta_guess(theta_guess)
    stroke = _sinusoid(alpha0) if type(alpha0) is float and ALPHA0_MIN <= alpha0 < TWO_PI else as_stroke(alpha0)
    flags = None
    if hydrodynamics is not None:
        from .hydrodynamics import as_hydrodynamics
        hyd = as_hydrodynamics(hydrodynamics)
        if kinematics != "closed_form" or drag_ratio != 0.5:
            raise TypeError("limit_cycle: drag_ratio and kinematics are set by hydrodynamics, not keywords")
        kinematics, drag_ratio = hyd.kinematics, hyd.drag_ratio
        valid, outside = hyd.check(stroke)
        flags = {"hydrodynamics_valid": valid, "hydrodynamics_outside": outside}
    # The core builds the LimitCycle, every field of it (the inputs echoed included) in its
    # __dict__; the arguments go by position, the cheapest call.
    c = _core.limit_cycle(stroke.kind, stroke.coefficients(), gamma, drag_ratio, kinematics, rtol, atol,
                          samples, theta_guess, max_periods, integrator, stroke, LimitCycle)
    if flags is not None:
        c.__dict__.update(flags)
    return c


_G_LO, _G_HI = GAMMA_RANGE["lo"], GAMMA_RANGE["hi"]
_R_LO = DRAG_RATIO_RANGE["lo"]
_MAX_SAMPLES = _D["max_samples"]
_FIELDS = frozenset(f.name for f in fields(LimitCycle))

# The paper's stroke by α0: a frozen value, so one instance serves every call with that α0.
_sinusoid = lru_cache(maxsize=4096)(Sinusoid)
