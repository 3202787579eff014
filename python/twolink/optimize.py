"""Gaits that go where you ask: the Fourier stroke of best efficiency or speed along a chosen
direction, within the hinge's range and rate, at one γ (`optimize_stroke`) or over γ as well
(`optimize_design`).

The paper explores one family, the sinusoid α(t) = α0/2 (1 + sin t); its conclusion names other
strokes as future work (docs/model.md, "Beyond the paper"). Here the stroke is a Fourier series

    α(t) = c0 + Σ_{k=1..K} (a_k cos kt + b_k sin kt),

and the figures of merit are measured along a unit vector d: the directed speed
ŝ_d = (Δx', Δy')·d / 2π and the directed efficiency E_d = 2 η∥ ŝ_d |ŝ_d| / ⟨P⟩ (the towing power
at the directed speed over the mean power, its sign kept), so a stroke that swims the wrong
way scores negatively. Local searches are SciPy's SLSQP with gradients by central differences
of the Rust limit-cycle evaluation (in parallel threads: the core releases the GIL), from
several starts. SciPy is an optional extra (``pip install twolink[optimize]``).
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._checkpoint import write_atomic
from ._validate import ALPHA0_MIN, ALPHA0_RANGE, DEFAULTS, GAMMA_RANGE, TWO_PI, choice, drag_ratio as _check_ratio, gamma as _check_gamma, integer, real, reals, tolerances
from ._validate import writable as _writable
from .cycle import LimitCycle, limit_cycle
from .strokes import critical_times, trig_extremes
from .strokes import Fourier, Sinusoid, Stroke

#: The figures of merit that can be maximised.
OBJECTIVES = ("efficiency", "speed")
#: Named directions, unit vectors in the inertial frame (x right, y up against gravity).
DIRECTIONS = {"up": (0.0, 1.0), "down": (0.0, -1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}

# The returned stroke keeps this far (rad, and rad per unit time) inside every bound, so that
# any honest evaluation of its extremes (the core's, a dense sampling) agrees it is inside.
_SLACK = 1e-11
# The core's own domain is [0, 2π); strokes reaching the top are kept this far below it.
_TOP = TWO_PI - 1e-9
# Hinge angles are kept this far (rad) from 0 and 2π, where the links overlap, so that the
# finite differences of a stroke on its bounds (steps <= _EDGE / 2) stay inside the model.
_EDGE = 1e-3
# The smallest central-difference step (rad) taken: below it the differences of cycles computed
# to rtol >= 1e-13 are round-off (1e-13 / 1e-8 = 1e-5 of the gradient, and growing as 1/step).
_FD_STEP_MIN = 1e-8
#: The largest number of Fourier harmonics K, of local searches and of SLSQP iterations per
#: search that `optimize_stroke` takes (the CLI's bounds too).
MAX_HARMONICS = 16
MAX_STARTS = 10_000
MAX_ITERATIONS = 100_000
# Points per side of the (c, A) scan that seeds the search for the best sinusoid, and of the
# (c, β) scans that seed the single-higher-harmonic starts.
_SCAN = 14
# An SLSQP step out of the core's domain is scored at the nearest stroke inside, less this
# penalty per unit of distance (in units of the objective's scale).
_PENALTY = 10.0
# Rounds of the exchange method in `_Problem.local` (each adds the times of the extremes).
_EXCHANGES = 4
# A restart of a local search that gains less than this (relative) ends it.
_RESTART_GAIN = 1e-4
# Saved files: what they say they are.
_FORMAT = "twolink-gait"
_VERSION = 1


def stroke_limits(stroke: Fourier) -> tuple[float, float, float]:
    """(smallest α, largest α, largest |α̇|) of a Fourier stroke, exactly (`trig_extremes`)."""
    lo, _, hi, _ = trig_extremes(stroke.c0, stroke.a, stroke.b)
    k = np.arange(1, stroke.harmonics + 1, dtype=float)
    rlo, _, rhi, _ = trig_extremes(0.0, k * np.asarray(stroke.b), -k * np.asarray(stroke.a))
    return lo, hi, max(-rlo, rhi)


# --------------------------------------------------------------------------------------------
# Arguments


def unit_direction(direction) -> tuple[float, float] | None:
    """The unit vector of ``direction``: None; "up" (+y, against gravity), "down", "left",
    "right"; an angle in radians measured from +x counter-clockwise (so π/2 is up; note that
    docs/model.md's body angles θ, α are measured from the vertical instead); or a vector (dx, dy)."""
    if direction is None:
        return None
    if isinstance(direction, str):
        if direction not in DIRECTIONS:
            raise ValueError(f"direction must be None, 'up', 'down', 'left', 'right', an angle in radians "
                             f"(from +x, counter-clockwise) or a vector (dx, dy), got {direction!r}")
        return DIRECTIONS[direction]
    if isinstance(direction, numbers.Real) and not isinstance(direction, (bool, np.bool_)):
        phi = real("direction", direction)
        return (math.cos(phi), math.sin(phi))
    try:
        v = [real("direction", x) for x in direction]
    except TypeError:
        raise TypeError(f"direction must be None, a name, an angle or a vector (dx, dy), "
                        f"got {type(direction).__name__}") from None
    if len(v) != 2:
        raise ValueError(f"direction as a vector must have 2 components (dx, dy), got {len(v)}")
    norm = math.hypot(*v)
    if not norm > 0:
        raise ValueError("direction must be a non-zero vector (dx, dy), got (0, 0)")
    return (v[0] / norm, v[1] / norm)


def _check_max_rate(max_rate) -> float | None:
    """None, or a bound on |α̇| at least ALPHA0_MIN: a stroke's swing of α is at least that
    (as the sinusoid's α0), and the one-harmonic strokes the search starts from swing twice
    their largest rate."""
    if max_rate is None:
        return None
    return real("max_rate", max_rate, lo=ALPHA0_MIN, lo_open=False,
                allowed=f"None or a finite real number >= {ALPHA0_MIN:g} (a stroke swings α by at least that)")


def _check_range(alpha_range, valid=(0.0, TWO_PI)) -> tuple[float, float]:
    """The hinge range imposed: ``alpha_range`` within [0, 2π), kept `_EDGE` from its ends and
    from the ends of ``valid``, the resistance model's valid α range (`Hydrodynamics.valid_alpha`)."""
    inner = (valid[0] + _EDGE, valid[1] - _EDGE)
    if alpha_range is None:
        return inner
    try:
        lo, hi = alpha_range
    except (TypeError, ValueError):
        raise TypeError("alpha_range must be None or a pair (lo, hi) of hinge angles") from None
    lo = real("alpha_range", lo, lo=0.0, hi=TWO_PI, lo_open=False)
    hi = real("alpha_range", hi, lo=0.0, hi=TWO_PI)
    if valid != (0.0, TWO_PI) and not (lo >= valid[0] and hi <= valid[1]):
        # A stroke there is outside the model (the arms within a few radii): no optimum to find.
        raise ValueError(f"alpha_range must lie within the resistance model's valid α range "
                         f"[{valid[0]:.6g}, {valid[1]:.6g}] (Hydrodynamics.valid_alpha), got {tuple(alpha_range)}")
    lo, hi = max(lo, inner[0]), min(hi, inner[1])
    if not hi - lo >= 1e-6:
        raise ValueError(f"alpha_range must be (lo, hi) with 0 <= lo < hi < 2π and at least 1e-6 of it "
                         f"within [{inner[0]:.6g}, {inner[1]:.6g}], got {tuple(alpha_range)}")
    return lo, hi


def _check_ratio_swims(value) -> float:
    ratio = _check_ratio(value)
    if ratio == 1.0:
        raise ValueError("drag_ratio must be in (0, 1) to optimise a stroke: at drag_ratio = 1 (isotropic drag) "
                         "no stroke swims (b(α) = a(α) + r'(α) ≡ 0, so Δx' = Δy' = 0), got 1.0")
    return ratio


def _cycle_options(hydrodynamics, drag_ratio: float) -> tuple[dict, float, object]:
    """(the keywords of every `limit_cycle` call, the drag ratio η∥/η⊥ in force, the
    `Hydrodynamics` or None): the resistance model is chosen once, here."""
    if hydrodynamics is None:
        return {"drag_ratio": drag_ratio}, drag_ratio, None
    from .hydrodynamics import as_hydrodynamics

    hyd = as_hydrodynamics(hydrodynamics)
    if drag_ratio != 0.5:
        raise TypeError("drag_ratio is set by hydrodynamics, not a keyword (leave it at 0.5)")
    return {"hydrodynamics": hyd}, hyd.drag_ratio, hyd


def _scipy(name: str):
    """scipy.optimize.<name>, or an ImportError that says how to install it."""
    try:
        import scipy.optimize
    except ImportError as e:
        raise ImportError("twolink's stroke optimisation needs SciPy (>= 1.10): "
                          "pip install 'twolink[optimize]' (or pip install scipy)") from e
    return getattr(scipy.optimize, name)


# --------------------------------------------------------------------------------------------
# Scoring


def score(cycle: LimitCycle, objective: str, direction: tuple[float, float] | None) -> float:
    """The figure of merit of a converged cycle: E or ŝ (direction None, |Δ| as in the paper),
    or along the unit vector d, ŝ_d = Δ·d / 2π and E_d = E · ŝ_d |ŝ_d| / ŝ²
    (= 2 η∥ ŝ_d |ŝ_d| / ⟨P⟩, docs/model.md "Figures of merit"), negative for the wrong way."""
    if direction is None:
        return cycle.efficiency if objective == "efficiency" else cycle.mean_speed
    s_d = (cycle.dx * direction[0] + cycle.dy * direction[1]) / TWO_PI
    if objective == "speed":
        return s_d
    s = cycle.mean_speed
    return cycle.efficiency * s_d * abs(s_d) / (s * s) if s > 0 else 0.0


# --------------------------------------------------------------------------------------------
# The problem: x = (c0, b_1, a_2, b_2, ..., a_K, b_K); a_1 = 0 fixes the phase (a shift in
# time changes no figure of merit), and with b_1 free in sign this loses no stroke.


def _unpack(x, k: int):
    x = np.asarray(x, dtype=float)
    a = np.zeros(k)
    b = np.zeros(k)
    b[0] = x[1]
    a[1:] = x[2::2]
    b[1:] = x[3::2]
    return float(x[0]), a, b


def _pack(s: Fourier, k: int) -> np.ndarray:
    """x of the stroke shifted in time so that a_1 = 0, padded to k harmonics."""
    s = _phase_fixed(s)
    a = list(s.a) + [0.0] * (k - s.harmonics)
    b = list(s.b) + [0.0] * (k - s.harmonics)
    if not a:
        a, b = [0.0] * k, [0.0] * k
    return np.array([s.c0, b[0], *[v for pair in zip(a[1:], b[1:]) for v in pair]], dtype=float)


def _phase_fixed(s: Fourier) -> Fourier:
    """The same stroke shifted in time, α(t + τ), so that a_1 = 0 (then b_1 >= 0)."""
    if s.harmonics == 0 or s.a[0] == 0.0:
        return s
    tau = math.atan2(-s.a[0], s.b[0])
    a, b = [], []
    for j, (ak, bk) in enumerate(zip(s.a, s.b), start=1):
        c, sn = math.cos(j * tau), math.sin(j * tau)
        a.append(ak * c + bk * sn)
        b.append(bk * c - ak * sn)
    a[0] = 0.0
    return Fourier(s.c0, a, b)


def _basis(t: float, k: int, derivative: int) -> np.ndarray:
    """∂α/∂x (or ∂α̇/∂x) at time t: a row of the sampled bounds (α and α̇ are linear in x)."""
    j = np.arange(2, k + 1, dtype=float)
    if derivative == 0:
        rest = np.column_stack([np.cos(j * t), np.sin(j * t)]).ravel()
        return np.concatenate([[1.0, math.sin(t)], rest])
    rest = np.column_stack([-j * np.sin(j * t), j * np.cos(j * t)]).ravel()
    return np.concatenate([[0.0, math.cos(t)], rest])


class _Problem:
    """One optimisation: the settings, the evaluation of a stroke (cached, in parallel), the
    constraints, and the best feasible stroke seen so far."""

    def __init__(self, gamma, objective, direction, k, lo, hi, max_rate, ratio, rtol, atol, options, workers, fd_step,
                 domain=(0.0, _TOP)):
        self.gamma, self.objective, self.direction, self.k = gamma, objective, direction, k
        # Where strokes are evaluated: the core's [0, 2π), or the resistance model's valid range.
        self.domain = domain
        self.lo, self.hi, self.max_rate = lo, hi, max_rate
        self.ratio, self.rtol, self.atol, self.options = ratio, rtol, atol, options
        self.workers = workers
        self.fd_step = fd_step
        self.scale = 1.0
        self.nfev = 0
        self.cache: dict = {}
        self.best = None  # (value, x, stroke, cycle, gamma)
        self._lock = threading.Lock()
        self._limits: dict = {}
        self.pool = ThreadPoolExecutor(workers) if workers > 1 else None
        # (γ_lo, γ_hi) while `local` searches over log γ too: every γ evaluated is kept inside.
        self.gamma_bounds = None

    def close(self):
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)

    # -- the limit cycle and the figure of merit

    def cycle(self, stroke: Stroke, gamma: float) -> LimitCycle:
        """The limit cycle of ``stroke``: the one call of `limit_cycle` (hydrodynamics goes in
        ``options``)."""
        return limit_cycle(stroke, gamma, rtol=self.rtol, atol=self.atol, **self.options)

    def limits(self, x) -> tuple:
        """(min α, t, max α, t, min α̇, t, max α̇, t) of x, exactly (cached)."""
        key = np.asarray(x, dtype=float).tobytes()
        hit = self._limits.get(key)
        if hit is None:
            hit = self._limits[key] = self._exact_limits(x)
        return hit

    def _exact_limits(self, x) -> tuple:
        c0, a, b = _unpack(x, self.k)
        lo, tlo, hi, thi = trig_extremes(c0, a, b)
        kk = np.arange(1, self.k + 1, dtype=float)
        rlo, trlo, rhi, trhi = trig_extremes(0.0, kk * b, -kk * a)
        return lo, tlo, hi, thi, rlo, trlo, rhi, trhi

    def feasible(self, x) -> bool:
        lo, _, hi, _, rlo, _, rhi, _ = self.limits(x)
        ok = lo >= self.lo + _SLACK and hi <= self.hi - _SLACK
        if self.max_rate is not None:
            ok = ok and max(-rlo, rhi) <= self.max_rate - _SLACK
        return bool(ok)

    def repair(self, x, lo=None, hi=None, max_rate="same") -> np.ndarray:
        """The nearby x that keeps [lo, hi] and the rate bound with the slack: the
        oscillation scaled down just enough, then the mean shifted inside."""
        lo = self.lo if lo is None else lo
        hi = self.hi if hi is None else hi
        rate = self.max_rate if max_rate == "same" else max_rate
        x = np.array(x, dtype=float)
        for attempt in range(20):
            c0, a, b = _unpack(x, self.k)
            m, _, big, _ = trig_extremes(0.0, a, b)
            kk = np.arange(1, self.k + 1, dtype=float)
            rlo, _, rhi, _ = trig_extremes(0.0, kk * b, -kk * a)
            shrink = 1.0 - 1e-12 * (1 + 1000 * attempt)
            s = 1.0
            # Aim twice the slack inside, so round-off cannot undo it.
            room = hi - lo - 4 * _SLACK
            if big - m > room * shrink:
                s = room / (big - m) * shrink
            peak = max(-rlo, rhi)
            if rate is not None and peak * s > (rate - 2 * _SLACK) * shrink:
                s = (rate - 2 * _SLACK) / peak * shrink
            c0 = min(max(c0, lo + 2 * _SLACK - s * m), hi - 2 * _SLACK - s * big)
            x = np.concatenate([[c0], x[1:] * s])
            if self.inside(x, lo, hi, rate):
                return x
        raise RuntimeError("could not bring a stroke inside the bounds")  # not reached in practice

    def inside(self, x, lo, hi, rate) -> bool:
        l, _, h, _, rlo, _, rhi, _ = self.limits(x)
        return bool(l >= lo + _SLACK and h <= hi - _SLACK and (rate is None or max(-rlo, rhi) <= rate - _SLACK))

    def value(self, x, gamma=None) -> float:
        """The figure of merit of x (cached); strokes outside the domain (the core's [0, 2π), or
        the resistance model's valid α range) are scored at the nearest stroke inside, less a
        penalty; -inf where no cycle converges."""
        g = self.gamma if gamma is None else gamma
        x = np.asarray(x, dtype=float)
        key = (x.tobytes(), g)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        lo, _, hi, _, _, _, _, _ = self.limits(x)
        if lo < self.domain[0] or hi >= self.domain[1]:
            y = self.repair(x, self.domain[0], self.domain[1], None)
            v = self.value(y, g) - _PENALTY * abs(self.scale) * float(np.linalg.norm(x - y))
        else:
            c0, a, b = _unpack(x, self.k)
            with self._lock:
                self.nfev += 1
            try:
                stroke = Fourier(c0, a, b)
            except ValueError:  # the core reads the extremes a round-off differently
                stroke = None
            if stroke is None:
                v = -math.inf
            else:
                c = self.cycle(stroke, g)
                v = score(c, self.objective, self.direction) if c.converged else -math.inf
                if not math.isfinite(v):
                    v = -math.inf
                elif self.feasible(x):
                    with self._lock:
                        if self.best is None or v > self.best[0]:
                            self.best = (v, x.copy(), stroke, c, g)
        self.cache[key] = v
        return v

    def values(self, xs, gammas=None) -> list[float]:
        """Many values, in parallel threads when there are workers."""
        gammas = [None] * len(xs) if gammas is None else gammas
        # Out-of-domain points recurse into value(); evaluating the cached or cheap ones in the
        # pool is still safe, since each call only adds to the cache and compares with best.
        if self.pool is None or len(xs) < 2:
            return [self.value(x, g) for x, g in zip(xs, gammas)]
        return list(self.pool.map(self.value, xs, gammas))

    # -- SLSQP's view: cost, gradient, constraints

    def split(self, y, with_gamma: bool):
        """(x, γ) of SLSQP's y; γ = exp(y[-1]) clamped into ``gamma_bounds``, which the
        round trip through log and SLSQP's own round-off may leave by an ulp or so."""
        if not with_gamma:
            return y, None
        lo, hi = self.gamma_bounds
        return y[:-1], min(max(math.exp(y[-1]), lo), hi)

    def cost(self, y, with_gamma: bool) -> float:
        v = self.value(*self.split(y, with_gamma))
        return -v / self.scale if math.isfinite(v) else 1e3

    def gradient(self, y, with_gamma: bool) -> np.ndarray:
        """Central differences, all 2n points at once (one-sided where a cycle is not found).
        A feasible x is at least `_EDGE` inside [0, 2π) and the step at most half that, so
        the points stay inside the model; the steps in log γ stop at ``gamma_bounds``
        (one-sided there), so every γ evaluated is inside them."""
        y = np.asarray(y, dtype=float)
        n = len(y)
        h = np.full(n, self.fd_step)  # the coefficients are all angles: one absolute step
        pts = [y + h[i] * np.eye(n)[i] for i in range(n)] + [y - h[i] * np.eye(n)[i] for i in range(n)]
        if with_gamma:
            lo, hi = self.gamma_bounds
            pts[n - 1][-1] = min(pts[n - 1][-1], math.log(hi))
            pts[2 * n - 1][-1] = max(pts[2 * n - 1][-1], math.log(lo))
        split = [self.split(p, with_gamma) for p in pts]
        vals = self.values([p for p, _ in split], [g for _, g in split])
        f0 = self.cost(y, with_gamma)
        grad = np.empty(n)
        for i in range(n):
            up, down = vals[i], vals[n + i]
            hu, hd = pts[i][i] - y[i], y[i] - pts[n + i][i]  # h, but for log γ at a bound
            fu = -up / self.scale if math.isfinite(up) and hu > 0 else None
            fd = -down / self.scale if math.isfinite(down) and hd > 0 else None
            if fu is not None and fd is not None:
                grad[i] = (fu - fd) / (hu + hd)
            elif fu is not None:
                grad[i] = (fu - f0) / hu
            elif fd is not None:
                grad[i] = (f0 - fd) / hd
            else:
                grad[i] = 0.0
        return grad

    def constraints(self, t_alpha, t_rate, with_gamma: bool) -> list[dict]:
        """lo <= α(t) <= hi at the times t_alpha and |α̇(t)| <= max_rate at t_rate (with the
        slack): linear inequalities G y >= h for SLSQP. Sampled, so smooth where the extremes
        of α jump from one time to another; `local` adds the exact extremes' times."""
        pa = np.array([_basis(t, self.k, 0) for t in t_alpha])
        rows, rhs = [pa, -pa], [np.full(len(t_alpha), self.lo + _SLACK), np.full(len(t_alpha), -(self.hi - _SLACK))]
        if self.max_rate is not None:
            pr = np.array([_basis(t, self.k, 1) for t in t_rate])
            rows += [-pr, pr]
            rhs += [np.full(2 * len(t_rate), -(self.max_rate - _SLACK))]
        G, h = np.vstack(rows), np.concatenate(rhs)
        if with_gamma:
            G = np.hstack([G, np.zeros((G.shape[0], 1))])
        return [{"type": "ineq", "fun": lambda y: G @ y - h, "jac": lambda y: G}]

    def extreme_times(self, x) -> tuple[np.ndarray, np.ndarray]:
        """The times of every local extreme of α and of α̇ for x (`critical_times`)."""
        c0, a, b = _unpack(x, self.k)
        kk = np.arange(1, self.k + 1, dtype=float)
        return critical_times(a, b), critical_times(kk * b, -kk * a)

    def local(self, x0, maxiter: int, ftol: float, gamma_bounds=None):
        """One SLSQP search from x0 (over log γ too when ``gamma_bounds`` is given), then its
        final x made exactly feasible and evaluated. The bounds are imposed at 32 times per
        period of the highest harmonic; each time SLSQP stops with a stroke that leaves them
        between those times, the times of its extremes are added and the search goes on
        (an exchange method, for a semi-infinite constraint). Returns SciPy's last result
        with ``nit`` counting all rounds."""
        minimize = _scipy("minimize")
        with_gamma = gamma_bounds is not None
        y = np.asarray(x0, dtype=float)
        bounds = None
        if with_gamma:
            self.gamma_bounds = tuple(float(g) for g in gamma_bounds)
            y = np.concatenate([y, [math.log(self.gamma)]])
            bounds = [(None, None)] * self.k * 2 + [tuple(math.log(g) for g in gamma_bounds)]
        grid = np.arange(32 * self.k) * (TWO_PI / (32 * self.k))
        ta, tr = self.extreme_times(x0)
        ta, tr = np.concatenate([grid, ta]), np.concatenate([grid, tr])
        nit, left = 0, maxiter
        for _ in range(_EXCHANGES):
            res = minimize(self.cost, y, args=(with_gamma,), jac=self.gradient, method="SLSQP", bounds=bounds,
                           constraints=self.constraints(ta, tr, with_gamma), options={"maxiter": left, "ftol": ftol})
            nit += res.nit
            left = maxiter - nit
            y = res.x
            xf = y[:-1] if with_gamma else y
            if self.inside(xf, self.lo - _SLACK, self.hi + _SLACK, None if self.max_rate is None
                           else self.max_rate + _SLACK) or left < 1:
                break
            more_a, more_r = self.extreme_times(xf)
            ta, tr = np.concatenate([ta, more_a]), np.concatenate([tr, more_r])
        res.nit = nit
        self.value(self.repair(xf), self.split(y, with_gamma)[1])
        return res


# --------------------------------------------------------------------------------------------
# Results


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """The outcome of `optimize_stroke`, as SciPy's results: named fields plus ``status``,
    ``message``, ``success``, ``nit`` and ``nfev``.

    stroke, cycle: the best stroke found (a `Fourier` with K harmonics, a_1 = 0 fixing the
        phase) and its limit cycle. It keeps ``alpha_range`` and ``max_rate`` exactly (its
        extremes, found from the roots of α̇ and α̈, are inside by at least 1e-11).
    value: its figure of merit (`score`): E (a fraction) or ŝ (L σ), along ``direction``.
    objective, direction: as asked; direction is the unit vector (dx, dy) or None (|Δ|).
    sinusoid, sinusoid_cycle, sinusoid_value: the best sinusoidal stroke α = c + A sin t that
        keeps the same bounds, scored the same way (c and A free: the paper's sinusoid has
        c = A), as a one-harmonic `Fourier`.
    improvement: value / sinusoid_value - 1 (NaN when no sinusoid scores above zero); the
        result is never worse than the sinusoid.
    status, message: SciPy SLSQP's exit mode and message of the local search that ended at
        the result (0: "Optimization terminated successfully"); success: that, a converged
        cycle and the bounds verified.
    nit: SLSQP iterations (all searches); nfev: limit cycles computed (all, with the scans
        and the finite differences).
    starts: (label, value reached, SLSQP status) of each local search.
    hydrodynamics: the `twolink.Hydrodynamics` every cycle was computed under, or None (RFT at
        ``drag_ratio``); then ``drag_ratio`` is the model's.
    """

    stroke: Fourier
    cycle: LimitCycle
    value: float
    objective: str
    direction: tuple | None
    gamma: float
    drag_ratio: float
    harmonics: int
    alpha_range: tuple
    max_rate: float | None
    rtol: float
    atol: float
    sinusoid: Fourier
    sinusoid_cycle: LimitCycle
    sinusoid_value: float
    improvement: float
    status: int
    message: str
    success: bool
    nit: int
    nfev: int
    starts: tuple = field(repr=False)
    hydrodynamics: object = field(default=None, repr=False)

    @property
    def ratio(self) -> float:
        """value / sinusoid_value (NaN when the sinusoid does not score above zero)."""
        return self.improvement + 1.0

    def __repr__(self) -> str:
        return (f"OptimizeResult(objective={self.objective!r}, direction={self.direction}, gamma={self.gamma:g}, "
                f"value={self.value:.6g}, sinusoid_value={self.sinusoid_value:.6g}, "
                f"improvement={self.improvement:.4g}, stroke={self.stroke!r}, status={self.status}, "
                f"success={self.success}, message={self.message!r}, nit={self.nit}, nfev={self.nfev})")

    # -- files

    def save(self, path) -> Path:
        """Write the result to ``path`` as JSON (atomically: a temporary file in the same
        directory, then os.replace), with a SHA-256 of its content; `load` recomputes the
        cycles from it."""
        return _save(path, "stroke", _payload(self))

    @classmethod
    def load(cls, path) -> "OptimizeResult":
        """Read a result written by `save`: refuses a file of another kind, of another
        version, whose checksum does not match, or whose stored figures the recomputed limit
        cycles do not reproduce (ValueError naming the file)."""
        return _from_payload(_read(Path(path), "stroke"), Path(path))


def _save(path, kind: str, payload: dict) -> Path:
    body = {"format": _FORMAT, "version": _VERSION, "kind": kind, "result": payload}
    body["sha256"] = _digest(payload)
    return _write_atomic(path, json.dumps(body, indent=1, allow_nan=True))


def _payload(r: OptimizeResult) -> dict:
    def stroke(s: Fourier):
        return {"c0": s.c0, "a": list(s.a), "b": list(s.b)}

    return {"objective": r.objective, "direction": None if r.direction is None else list(r.direction),
            "gamma": r.gamma, "drag_ratio": r.drag_ratio, "harmonics": r.harmonics,
            "alpha_range": list(r.alpha_range), "max_rate": r.max_rate, "rtol": r.rtol, "atol": r.atol,
            "stroke": stroke(r.stroke), "value": r.value, "sinusoid": stroke(r.sinusoid),
            "sinusoid_value": r.sinusoid_value, "status": r.status, "message": r.message,
            "success": r.success, "nit": r.nit, "nfev": r.nfev,
            "starts": [[lab, v, s] for lab, v, s in r.starts],
            # The resistance model: the cycles are recomputed under it on load.
            "hydrodynamics": None if r.hydrodynamics is None else r.hydrodynamics.record()}


def _digest(payload: dict) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, allow_nan=True).encode()).hexdigest()


def _write_atomic(path, text: str) -> Path:
    """``text`` into the file ``path``, whose directory must exist (ValueError naming ``path``
    otherwise, as for a directory or a path below a file)."""
    path = _writable("path", path, make=False)
    return write_atomic(path, lambda f: f.write(text.encode("utf-8")))


def _read(path: Path, kind: str) -> dict:
    try:
        body = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as e:  # JSONDecodeError is a ValueError
        raise ValueError(f"{str(path)!r} is not a twolink gait file (unreadable JSON: {type(e).__name__}: {e})") from None
    if not isinstance(body, dict) or body.get("format") != _FORMAT:
        raise ValueError(f"{str(path)!r} is not a twolink gait file (no format {_FORMAT!r})")
    if body.get("version") != _VERSION:
        raise ValueError(f"{str(path)!r}: gait file version {body.get('version')!r}, this twolink reads {_VERSION}")
    if body.get("kind") != kind:
        raise ValueError(f"{str(path)!r} holds a {body.get('kind')!r} result, not a {kind!r} one")
    payload = body.get("result")
    if not isinstance(payload, dict) or body.get("sha256") != _digest(payload):
        raise ValueError(f"{str(path)!r} is damaged: its checksum does not match its content")
    return payload


def _from_payload(p: dict, path: Path) -> OptimizeResult:
    where = f"{str(path)!r}"
    try:
        objective = p["objective"]
        direction = None if p["direction"] is None else unit_direction(tuple(p["direction"]))
        g = _check_gamma(p["gamma"])
        ratio = _check_ratio_swims(p["drag_ratio"])
        k = integer("harmonics", p["harmonics"], lo=1, hi=MAX_HARMONICS)
        lo, hi = (real("alpha_range", v) for v in p["alpha_range"])
        max_rate = _check_max_rate(p["max_rate"])
        r, a = tolerances(p["rtol"], p["atol"])
        stroke = Fourier(p["stroke"]["c0"], p["stroke"]["a"], p["stroke"]["b"])
        sine = Fourier(p["sinusoid"]["c0"], p["sinusoid"]["a"], p["sinusoid"]["b"])
        value, sine_value = float(p["value"]), float(p["sinusoid_value"])
        starts = tuple((str(lab), float(v), int(s)) for lab, v, s in p["starts"])
        status, nit, nfev = (integer(name, p[name], lo=least, hi=most) for name, least, most in
                             (("status", -10, 100), ("nit", 0, None), ("nfev", 0, None)))
        message, success = p["message"], p["success"]
        if not isinstance(message, str) or not isinstance(success, bool):
            raise TypeError(f"message must be a str and success a bool, got {type(message).__name__} and "
                            f"{type(success).__name__}")
        h = p.get("hydrodynamics")  # absent in files written before issue 13
        if h is not None:
            from .hydrodynamics import Hydrodynamics

            h = Hydrodynamics.from_record(h)
        options, in_force, _ = _cycle_options(h, ratio if h is None else 0.5)
        if in_force != ratio:
            raise ValueError(f"drag_ratio {ratio!r} is not the model's {in_force!r}")
        if _check_range((lo, hi), (0.0, TWO_PI) if h is None else h.valid_alpha) != (lo, hi):
            raise ValueError(f"alpha_range {(lo, hi)!r} is not a range optimize_stroke imposes (within the "
                             "model's valid α range, 1e-3 from its ends)")
    except (KeyError, TypeError, ValueError, RecursionError) as e:
        raise ValueError(f"{where} is not a valid twolink gait file ({e})") from None
    if objective not in OBJECTIVES or stroke.harmonics != k or sine.harmonics != 1:
        raise ValueError(f"{where} is not a valid twolink gait file (objective or harmonics)")
    for s, name in ((stroke, "stroke"), (sine, "sinusoid")):
        smin, smax, srate = stroke_limits(s)
        if smin < lo or smax > hi or (max_rate is not None and srate > max_rate):
            raise ValueError(f"{where}: the stored {name} leaves the stored bounds")
    cycles = []
    for s, v in ((stroke, value), (sine, sine_value)):
        c = limit_cycle(s, g, rtol=r, atol=a, **options)
        got = score(c, objective, direction) if c.converged else math.nan
        if not abs(got - v) <= 1e-9 * abs(v) + 1e-15:
            raise ValueError(f"{where}: the stored value {v!r} is not reproduced by its stroke (got {got!r})")
        cycles.append(c)
    return OptimizeResult(stroke=stroke, cycle=cycles[0], value=value, objective=objective, direction=direction,
                          gamma=g, drag_ratio=ratio, harmonics=k, alpha_range=(lo, hi), max_rate=max_rate,
                          rtol=r, atol=a, sinusoid=sine, sinusoid_cycle=cycles[1], sinusoid_value=sine_value,
                          improvement=_improvement(value, sine_value), status=status, message=message,
                          success=success, nit=nit, nfev=nfev, starts=starts, hydrodynamics=h)


def _improvement(value: float, reference: float) -> float:
    return value / reference - 1.0 if reference > 0 else math.nan


# --------------------------------------------------------------------------------------------
# The public functions


def _setup(gamma, objective, direction, harmonics, alpha_range, max_rate, drag_ratio, rtol, atol,
           hydrodynamics, workers, fd_step):
    objective = choice("objective", objective, OBJECTIVES)
    g = _check_gamma(gamma)
    d = unit_direction(direction)
    k = integer("harmonics", harmonics, lo=1, hi=MAX_HARMONICS)
    options, ratio, hyd = _cycle_options(hydrodynamics, _check_ratio_swims(drag_ratio))
    valid = (0.0, TWO_PI) if hyd is None else hyd.valid_alpha
    lo, hi = _check_range(alpha_range, valid)
    domain = (0.0, _TOP) if hyd is None else (valid[0], min(valid[1], _TOP))
    rate = _check_max_rate(max_rate)
    r, a = tolerances(rtol, atol)
    w = _default_workers() if workers is None else integer("workers", workers, lo=1, hi=256)
    h = min(0.1 * r ** (1 / 3), _EDGE / 2) if fd_step is None else real("fd_step", fd_step, lo=_FD_STEP_MIN,
                                                                       hi=_EDGE / 2, lo_open=False, hi_open=False)
    _scipy("minimize")
    return _Problem(g, objective, d, k, lo, hi, rate, ratio, r, a, options, w, h, domain)


def _default_workers() -> int:
    return max(1, min(4, os.cpu_count() or 1))


def _sinusoid_seeds(p: _Problem) -> list[np.ndarray]:
    """x = (c, A) of a triangle of sinusoids c + A sin t inside the bounds."""
    top = (p.hi - p.lo) / 2 - 2 * _SLACK
    if p.max_rate is not None:
        top = min(top, p.max_rate - 2 * _SLACK)
    out = []
    for amp in np.linspace(top / _SCAN, top, _SCAN):
        n = max(2, int(round(_SCAN * amp / top)))
        if p.hi - p.lo - 2 * amp <= 4 * _SLACK:
            n = 1  # the widest sinusoid has one place only
        for c in np.linspace(p.lo + amp + _SLACK, p.hi - amp - _SLACK, n):
            out.append(np.array([c, amp]))
    return out


def _best_sinusoid(p1: _Problem, maxiter: int, ftol: float):
    """The best c + A sin t of a one-harmonic problem: the scan, then SLSQP from its best
    three points. Returns (x, value, nit, status)."""
    seeds = _sinusoid_seeds(p1)
    vals = p1.values(seeds)
    order = np.argsort(vals)[::-1]
    if not math.isfinite(vals[order[0]]):
        raise RuntimeError(f"no sinusoidal stroke inside the bounds has a converged limit cycle at gamma={p1.gamma}")
    p1.scale = max(abs(vals[order[0]]), 1e-300)
    nit = 0
    for i in order[:3]:
        nit += p1.local(seeds[i], maxiter, ftol).nit
    return p1.best[1], p1.best[0], nit


def _harmonic_seeds(p: _Problem, j: int) -> list[np.ndarray]:
    """x of strokes c + β sin jt (j >= 2) inside the bounds, on a coarse (c, β) grid."""
    top = (p.hi - p.lo) / 2 - 2 * _SLACK
    if p.max_rate is not None:
        top = min(top, (p.max_rate - 2 * _SLACK) / j)
    out = []
    for beta in np.linspace(top / 8, top, 8):
        for c in np.linspace(p.lo + beta + _SLACK, p.hi - beta - _SLACK, 6):
            x = np.zeros(2 * p.k)
            x[0] = c
            x[2 * j - 1] = beta
            out.append(x)
    return out


def _random_seed(p: _Problem, rng) -> np.ndarray:
    """A random stroke with harmonics decaying as 1/k, scaled to a random share of the room."""
    x = np.zeros(2 * p.k)
    kk = np.repeat(np.arange(1, p.k + 1), 2)[1:]
    x[1:] = rng.normal(size=2 * p.k - 1) / kk
    x[0] = rng.uniform(p.lo, p.hi)
    big = p.repair(np.concatenate([[x[0]], x[1:] * 1e3]))  # as large as the bounds allow
    return p.repair(np.concatenate([[x[0]], big[1:] * rng.uniform(0.3, 1.0)]))


def optimize_stroke(gamma, *, objective: str = "efficiency", direction=None, harmonics: int = 3,
                    alpha_range=None, max_rate=None, hydrodynamics=None, drag_ratio: float = 0.5,
                    rtol: float = DEFAULTS["rtol"], atol: float = DEFAULTS["atol"], starts: int = 8, restarts: int = 3,
                    maxiter: int = 100, ftol: float = 1e-10, start=None, seed: int = 0, workers: int | None = None,
                    fd_step: float | None = None, progress: bool = False) -> OptimizeResult:
    """The Fourier stroke with K = ``harmonics`` harmonics of best efficiency (or speed) along
    ``direction`` at buoyancy ratio ``gamma``, within the hinge's range and rate.

    gamma: γ = m g l / (η⊥ L³ σ), in [1e-6, 1e3].
    objective: "efficiency" (E = 2 η∥ ŝ²/⟨P⟩) or "speed" (ŝ, in L σ).
    direction: None (the size of the displacement, |Δ|, as in the paper); "up" (+y, against
        gravity), "down", "left", "right"; an angle in radians from +x counter-clockwise; or a
        vector (dx, dy). The figure is then measured along it (`score`): a stroke that swims
        the wrong way scores negatively.
    harmonics: K in [1, 16].
    alpha_range: (lo, hi) with 0 <= lo < hi < 2π, the hinge's range (default: all of it). The
        range imposed (the result's ``alpha_range``) keeps 1e-3 rad from 0 and 2π, where the
        links overlap, so that finite differences of a stroke on its bounds stay in the model.
    max_rate: the largest |α̇| allowed (in units of σ: a sinusoid of amplitude A has A), or None.
    hydrodynamics: None (RFT at ``drag_ratio``) or a `twolink.Hydrodynamics` (e.g. slender-body
        theory with the links' interactions), passed on to every `limit_cycle`; it sets the drag
        ratio (leave drag_ratio at 0.5). Strokes are then kept inside its valid α range
        (`Hydrodynamics.valid_alpha`, by 1e-3 rad): the default ``alpha_range`` is that range,
        and one reaching outside it is refused. The best sinusoid is the best under the same model.
    drag_ratio: η∥/η⊥ in (0, 1). At 1 (isotropic drag) nothing swims: b(α) = a(α) + r'(α) ≡ 0
        (the drag of every element is then -η v, zero net force fixes the links' centroid),
        so Δx' = Δy' = 0 for every stroke, and 1 is refused.
    rtol, atol: the limit-cycle tolerances.
    starts: local searches, in this order: ``start`` (if given), the best sinusoid, the best
        c + β sin jt for j = 2..K, then random strokes (seeded by ``seed``).
    restarts: further SLSQP searches from a search's best stroke, each with a fresh
        quasi-Newton matrix, while one gains more than 1e-4 (relative).
    maxiter, ftol: SLSQP's iterations per search and its tolerance on the objective scaled by
        the best sinusoid's.
    workers: threads evaluating finite differences and scans (default: up to 4 cores).
    fd_step: the central-difference step in rad, in [1e-8, 5e-4] (default min(0.1·rtol^(1/3), 5e-4)).
    progress: a progress bar over the local searches (tqdm, on stderr).

    start: a stroke to search from first: a number α0 (the paper's sinusoid), a `Sinusoid` or
        a `Fourier` with at most K harmonics, keeping the bounds.
    seed: the seed of the random starts.

    The search is over x = (c0, b_1, a_2, b_2, ..., a_K, b_K) (a_1 = 0: a shift in time changes
    no figure of merit). The bounds are linear SLSQP inequalities on α and α̇ at sampled times
    plus the times of the stroke's exact extremes (`_Problem.local`). Every limit cycle
    evaluated whose stroke keeps the bounds exactly (`trig_extremes`, inside by 1e-11) is a
    candidate and the best is returned, so the result keeps them and is never worse than the
    best sinusoid (computed first, the same way with K = 1). Raises ImportError without
    SciPy, ValueError/TypeError on bad arguments.
    """
    p = _setup(gamma, objective, direction, harmonics, alpha_range, max_rate, drag_ratio, rtol, atol,
               hydrodynamics, workers, fd_step)
    try:
        return _optimize(p, hydrodynamics, integer("starts", starts, lo=1, hi=MAX_STARTS),
                         integer("restarts", restarts, lo=0, hi=1000),
                         integer("maxiter", maxiter, lo=1, hi=MAX_ITERATIONS), real("ftol", ftol, lo=0.0), start,
                         integer("seed", seed, lo=0), progress)
    finally:
        p.close()


def _optimize(p: _Problem, hydrodynamics, starts, restarts, maxiter, ftol, start, seed, progress) -> OptimizeResult:
    x_start = None
    if start is not None:
        x_start = _pack(_as_fourier(start, p.k), p.k)
        if not p.feasible(x_start):
            # A start on a bound (a previous result, shifted in time) is brought inside.
            near = 1e-9
            if not p.inside(x_start, p.lo - _SLACK - near, p.hi + _SLACK + near,
                            None if p.max_rate is None else p.max_rate + _SLACK + near):
                raise ValueError("start: the start stroke must keep alpha_range and max_rate")
            x_start = p.repair(x_start)

    # The best sinusoid under the same bounds, scored the same way: K = 1 of the same problem.
    p1 = _Problem(p.gamma, p.objective, p.direction, 1, p.lo, p.hi, p.max_rate, p.ratio, p.rtol, p.atol,
                  p.options, p.workers, p.fd_step, p.domain)
    try:
        xs, vs, nit1 = _best_sinusoid(p1, maxiter, ftol)
        sine_cycle, nfev1 = p1.best[3], p1.nfev
    finally:
        p1.close()
    sine = Fourier(xs[0], [0.0], [xs[1]])
    p.scale = max(abs(vs), 1e-300)

    seeds = []
    if x_start is not None:
        seeds.append(("start", x_start))
    x_sine = _pack(sine, p.k)
    seeds.append(("sinusoid", x_sine))
    p.value(x_sine)  # so the result is never worse than the sinusoid
    for j in range(2, p.k + 1):
        cand = _harmonic_seeds(p, j)
        vals = p.values(cand)
        i = int(np.argmax(vals))
        if math.isfinite(vals[i]):
            seeds.append((f"harmonic {j}", cand[i]))
    rng = np.random.default_rng(seed)
    while len(seeds) < starts:
        seeds.append((f"random {len(seeds)}", _random_seed(p, rng)))
    seeds = seeds[:starts]

    runs, nit = [], nit1
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(seeds), desc="local searches", unit="search", leave=False)
    try:
        for label, x0 in seeds:
            before = p.best
            res = p.local(x0, maxiter, ftol)
            nit += res.nit
            # SLSQP's quasi-Newton matrix degrades along the bounds: restart from the best
            # stroke with a fresh one while that still gains.
            for _ in range(restarts):
                if p.best is before:
                    break  # this search found nothing new to polish
                prev = p.best
                res = p.local(prev[1], maxiter, ftol)
                nit += res.nit
                if p.best[0] <= prev[0] + _RESTART_GAIN * abs(prev[0]):
                    break
            if p.best is not before:
                reached = p.best[0]
            else:
                reached = -res.fun * p.scale if np.isfinite(res.fun) else -math.inf
            runs.append((label, float(reached), int(res.status), res, p.best is not before))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()

    value, x, stroke, cycle, g = p.best
    # The search that last improved the best is the one that ended there; if none did, the
    # result is the sinusoid, where the search labelled so began.
    owner = next((r for r in reversed(runs) if r[4]), None)
    if owner is None:
        owner = next((r for r in runs if r[0] == "sinusoid"), runs[-1])
    res = owner[3]
    smin, smax, srate = stroke_limits(stroke)
    kept = smin >= p.lo and smax <= p.hi and (p.max_rate is None or srate <= p.max_rate)
    sine_value = vs
    return OptimizeResult(
        stroke=stroke, cycle=cycle, value=value, objective=p.objective, direction=p.direction, gamma=g,
        drag_ratio=p.ratio, harmonics=p.k, alpha_range=(p.lo, p.hi), max_rate=p.max_rate, rtol=p.rtol,
        atol=p.atol, sinusoid=sine, sinusoid_cycle=sine_cycle, sinusoid_value=sine_value,
        improvement=_improvement(value, sine_value), status=int(res.status), message=str(res.message),
        success=bool(res.success) and cycle.converged and kept, nit=nit, nfev=p.nfev + nfev1,
        starts=tuple((lab, v, s) for lab, v, s, _, _ in runs), hydrodynamics=p.options.get("hydrodynamics"))


def best_sinusoid(gamma, *, objective: str = "efficiency", direction=None, alpha_range=None, max_rate=None,
                  hydrodynamics=None, drag_ratio: float = 0.5, rtol: float = DEFAULTS["rtol"], atol: float = DEFAULTS["atol"],
                  maxiter: int = 200, ftol: float = 1e-10, workers: int | None = None,
                  fd_step: float | None = None) -> tuple[Fourier, LimitCycle, float]:
    """The sinusoid α = c + A sin t (c, A free within the bounds; the paper's has c = A) of
    best efficiency or speed along ``direction``: a scan of the (c, A) triangle inside the
    bounds, then SLSQP from its best three points. Arguments as `optimize_stroke`. Returns
    (stroke as a one-harmonic `Fourier`, its cycle, its value)."""
    p = _setup(gamma, objective, direction, 1, alpha_range, max_rate, drag_ratio, rtol, atol,
               hydrodynamics, workers, fd_step)
    try:
        x, v, _ = _best_sinusoid(p, integer("maxiter", maxiter, lo=1, hi=MAX_ITERATIONS), real("ftol", ftol, lo=0.0))
        return Fourier(x[0], [0.0], [x[1]]), p.best[3], v
    finally:
        p.close()


@dataclass(frozen=True, eq=False)
class DesignResult:
    """The outcome of `optimize_design`: the best (stroke, γ) and the curve behind it.

    best: the `OptimizeResult` at the best γ (its sinusoid is the best at that γ).
    gammas, values, sinusoid_values: the γ grid, the best objective found at each (the curve of
        the best objective against γ) and the best sinusoid's there.
    results: the `OptimizeResult` at each grid point.
    polished: whether a joint SLSQP search over (stroke, log γ) refined the best grid point.
    """

    best: OptimizeResult
    gammas: np.ndarray
    values: np.ndarray
    sinusoid_values: np.ndarray
    results: tuple = field(repr=False)
    polished: bool = False

    @property
    def gamma(self) -> float:
        return self.best.gamma

    @property
    def stroke(self) -> Fourier:
        return self.best.stroke

    @property
    def value(self) -> float:
        return self.best.value

    def save(self, path) -> Path:
        """Write the design (every grid point's result and the best) as `OptimizeResult.save`
        does: JSON, atomically, with a checksum."""
        return _save(path, "design", {"gammas": [float(g) for g in self.gammas], "polished": bool(self.polished),
                                      "best": _payload(self.best), "results": [_payload(r) for r in self.results]})

    @classmethod
    def load(cls, path) -> "DesignResult":
        """Read a design written by `save`, validated as `OptimizeResult.load` (each result's
        cycles recomputed)."""
        path = Path(path)
        p = _read(path, "design")
        try:
            gammas = np.array([real("gammas", g, **GAMMA_RANGE) for g in p["gammas"]])
            results = tuple(_from_payload(r, path) for r in p["results"])
            best = _from_payload(p["best"], path)
            polished = p["polished"]
        except (KeyError, TypeError) as e:
            raise ValueError(f"{str(path)!r} is not a valid twolink design file ({e})") from None
        if len(results) != len(gammas) or any(r.gamma != g for r, g in zip(results, gammas)) \
                or not isinstance(polished, bool):
            raise ValueError(f"{str(path)!r} is not a valid twolink design file (the grid and its results differ)")
        return cls(best=best, gammas=gammas, values=np.array([r.value for r in results]),
                   sinusoid_values=np.array([r.sinusoid_value for r in results]), results=results,
                   polished=polished)

    def __repr__(self) -> str:
        return (f"DesignResult(gamma={self.gamma:.6g}, value={self.value:.6g}, stroke={self.stroke!r}, "
                f"grid={len(self.gammas)} γ in [{self.gammas[0]:g}, {self.gammas[-1]:g}], polished={self.polished})")


def optimize_design(gammas=None, *, objective: str = "efficiency", direction=None, harmonics: int = 3,
                    alpha_range=None, max_rate=None, hydrodynamics=None, drag_ratio: float = 0.5,
                    rtol: float = DEFAULTS["rtol"], atol: float = DEFAULTS["atol"], starts: int = 4, maxiter: int = 200,
                    ftol: float = 1e-10, seed: int = 0, workers: int | None = None,
                    fd_step: float | None = None, polish: bool = True, progress: bool = False) -> DesignResult:
    """The best stroke and γ together (γ: the flapping frequency for a given body, since the
    best γ depends on the stroke), with the curve of the best objective against γ.

    gammas: the γ grid, increasing, in [1e-6, 1e3] (default np.geomspace(0.1, 10, 9)). At each γ,
        `optimize_stroke` with ``starts`` local searches plus the best stroke of the previous
        γ as a further start (continuation along the curve).
    polish: then one SLSQP search over (stroke, log γ) from the best grid point, log γ kept
        between that point's neighbours; the best stroke is optimised once more at the γ
        found (from the polished stroke), so ``best`` is a full `OptimizeResult` there.
    Other arguments as `optimize_stroke`.
    """
    grid = np.geomspace(0.1, 10.0, 9) if gammas is None else reals("gammas", gammas, **GAMMA_RANGE).ravel()
    if grid.size < 1:
        raise ValueError("gammas must be a non-empty sequence of γ, got an empty one")
    if grid.size > 1 and not np.all(np.diff(grid) > 0):
        raise ValueError("gammas must be strictly increasing")
    if not isinstance(polish, (bool, np.bool_)):
        raise TypeError(f"polish must be True or False, got {type(polish).__name__}")
    kw = dict(objective=objective, direction=direction, harmonics=harmonics, alpha_range=alpha_range,
              max_rate=max_rate, hydrodynamics=hydrodynamics, drag_ratio=drag_ratio, rtol=rtol, atol=atol,
              maxiter=maxiter, ftol=ftol, seed=seed, workers=workers, fd_step=fd_step)
    results = []
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=grid.size, desc="γ", unit="γ", leave=False)
    try:
        for g in grid:
            prev = results[-1].stroke if results else None
            results.append(optimize_stroke(float(g), starts=starts + (prev is not None), start=prev, **kw))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    values = np.array([r.value for r in results])
    i = int(np.argmax(values))
    best, polished = results[i], False
    if polish and grid.size > 1:
        bounds = (grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)])
        p = _setup(best.gamma, objective, direction, harmonics, alpha_range, max_rate, drag_ratio, rtol, atol,
                   hydrodynamics, workers, fd_step)
        try:
            p.scale = max(abs(best.value), 1e-300)
            x0 = _pack(best.stroke, p.k)
            p.value(x0)
            p.local(x0, maxiter, ftol, gamma_bounds=bounds)
            _, _, stroke, _, g = p.best
        finally:
            p.close()
        if g != best.gamma:
            again = optimize_stroke(g, starts=2, start=stroke, **kw)
            if again.value > best.value:
                best = again
        polished = True
    return DesignResult(best=best, gammas=grid, values=values,
                        sinusoid_values=np.array([r.sinusoid_value for r in results]), results=tuple(results),
                        polished=polished)


def _as_fourier(start, k: int) -> Fourier:
    if isinstance(start, Fourier):
        s = start
    elif isinstance(start, Sinusoid):
        s = start.as_fourier()
    elif isinstance(start, Stroke):
        raise TypeError(f"start must be a number α0, a Sinusoid or a Fourier stroke, got {type(start).__name__}")
    else:
        s = Sinusoid(real("start", start, **ALPHA0_RANGE,
                          allowed="a Sinusoid, a Fourier stroke or a number α0 in [1e-4, 2π)")).as_fourier()
    if s.harmonics > k:
        raise ValueError(f"start: a stroke with at most harmonics={k} harmonics, got {s.harmonics}")
    return s
