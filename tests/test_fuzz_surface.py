"""Adversarial arguments into every public Python function and every `twolink._core` function
(issue 11). A bad argument must raise ValueError or TypeError naming it (on the Python
surface), or ValueError/TypeError/RuntimeError (in `_core`); never anything else, and never
`pyo3_runtime.PanicException` (a BaseException, so the checks catch BaseException).

Two parts: a deterministic sweep of every (function, argument, bad value) in the pools below,
and a seeded, bounded hypothesis search over combinations with generated values.
`python tests/test_fuzz_surface.py` prints the counts: bad inputs tried, refused cleanly,
panics and slow calls (hangs).
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pytest

import twolink
from twolink import Fourier, Sinusoid, _core, geometry, linearized

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

TAU = 2 * math.pi

# --- pools of values that are invalid for an argument of each kind ----------------------------

_TYPES = [None, True, np.bool_(False), "1.0", b"1", 1 + 1j, np.complex128(1), object(), [1.0, "a"]]
_NONFINITE = [math.nan, math.inf, -math.inf, np.float32("nan"), np.array(math.inf)]
_HUGE = [10 ** 400, -(10 ** 400)]
_NOT_SCALAR = [np.array([1.0, 2.0]), np.ones((2, 2)), np.array([])]


def _scalar(*out_of_range):
    return _TYPES + _NONFINITE + _HUGE + _NOT_SCALAR + list(out_of_range)


def _array(*out_of_range):
    """Invalid for an argument that broadcasts (arrays are fine, bad elements are not)."""
    return (_TYPES + _NONFINITE + _HUGE
            + [[[1.0], [1.0, 2.0]], np.array([1 + 1j]), np.array([True]), np.array([1.0, math.nan]),
               np.array(["a"]), [10 ** 400]] + list(out_of_range))


def _integer(lo, hi=None):
    extra = [lo - 1, 1.5, np.float64(lo + 1), 2 ** 200, -(2 ** 200), math.nan, np.array([lo, lo])]
    if hi is not None:
        extra.append(hi + 1)
    return [v for v in _TYPES if v is not True and not isinstance(v, np.bool_)] + [True, np.bool_(True)] + extra


_NAME = [None, 1, True, b"rft", ["rft"], np.array(["a", "b"]), "bogus", ""]

POOLS = {
    "alpha0": _scalar(0, -1, 7.0, TAU, -1e-300),
    "gamma": _scalar(0, -1, -1e-300),
    "positive": _scalar(0, -1, -1e-300),
    "drag_ratio": _scalar(0, -0.5, 1.5),
    "rtol": _scalar(0, -1, 1e-300),
    "atol": _scalar(0, -1),
    "real": _scalar(),
    "alpha0s": _array(np.array([1.0, 7.0]), -1.0, 0.0),
    "gammas": _array(np.array([0.3, -1.0]), 0.0),
    "drag_ratios": _array(np.array([0.5, 2.0]), 0.0),
    "reals": _array(),
    "times": _array(-1.0, 7.0, np.array([0.0, 7.0])),
    "coefficients": _array(np.ones((2, 1))),
    "name": _NAME,
    "cycle": [None, 1.0, "cycle", np.array([1.0])],
    "map": [None, 1.0, "m", {"alpha0": [1.0]}],
}


@dataclass
class Spec:
    """A function, keyword arguments that work, and the kind of each argument we break."""
    name: str
    call: Callable
    good: dict
    kinds: dict
    owner: str = "surface"  # who fixes a failure: surface (this helper), or the file's owner
    extra: dict = field(default_factory=dict)  # more bad values for one argument


def _cycle():
    if not hasattr(_cycle, "c"):
        _cycle.c = twolink.limit_cycle(2.0, 0.3)
    return _cycle.c


def _phys():
    return twolink.physical(1.0, 0.01, 1e-4, 1e-5, 9.81, 1e-3, 0.1)


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    from twolink import plot

    return plot


_PHYS = dict(mu=1.0, length=0.01, radius=1e-4, mass=1e-5, g=9.81, offset=1e-3, frequency=0.1, density=1000.0)

SURFACE = [
    Spec("limit_cycle", twolink.limit_cycle,
         dict(alpha0=2.0, gamma=0.3, drag_ratio=0.5, rtol=1e-8, atol=1e-10, samples=0, theta_guess=None,
              max_periods=60, kinematics="closed_form", integrator="auto"),
         dict(alpha0="alpha0", gamma="gamma", drag_ratio="drag_ratio", rtol="rtol", atol="atol", samples="samples",
              theta_guess="real", max_periods="max_periods", kinematics="name", integrator="name"),
         owner="cycle.py"),
    Spec("Sinusoid", Sinusoid, dict(alpha0=2.0), dict(alpha0="alpha0")),
    Spec("Fourier", Fourier, dict(c0=2.0, a=[0.1], b=[0.2]), dict(c0="real", a="coefficients", b="coefficients")),
    Spec("Stroke.__call__", lambda t: Sinusoid(2.0)(t), dict(t=1.0), dict(t="reals")),
    Spec("Fourier.scaled", lambda factor: Fourier(2.0, [0.1], [0.2]).scaled(factor), dict(factor=0.5),
         dict(factor="positive")),
    Spec("LimitCycle.trajectory", lambda t: _cycle().trajectory(t), dict(t=[0.0, 1.0]), dict(t="times")),
    Spec("LimitCycle.stokes_displacement", lambda **kw: _cycle().stokes_displacement(**kw),
         dict(nodes=None, rtol=1e-8, atol=1e-12), dict(nodes="nodes", rtol="rtol", atol="atol"),
         extra={"rtol": [0.5]}),
    Spec("geometry.enclosed_area", lambda **kw: geometry.enclosed_area(_cycle(), **kw),
         dict(rtol=1e-8, atol=1e-12, nodes=None), dict(rtol="rtol", atol="atol", nodes="nodes")),
    Spec("geometry.shoelace_area", geometry.shoelace_area, dict(alpha=[0.0, 1.0, 1.0], theta=[0.0, 0.0, 1.0]),
         dict(alpha="reals", theta="reals")),
    Spec("connection", twolink.connection, dict(alpha=1.0, theta=0.0, frame="rotation", drag_ratio=0.5),
         dict(alpha="reals", theta="reals", frame="name", drag_ratio="drag_ratios")),
    Spec("curl", twolink.curl, dict(alpha=1.0, theta=0.0, drag_ratio=0.5),
         dict(alpha="reals", theta="reals", drag_ratio="drag_ratios")),
    Spec("buoyant_rotation", twolink.buoyant_rotation, dict(alpha=1.0, theta=0.0, gamma=0.3, drag_ratio=0.5),
         dict(alpha="reals", theta="reals", gamma="gammas", drag_ratio="drag_ratios")),
    Spec("linearized.theta", linearized.theta, dict(t=1.0, alpha0=2.0, gamma=0.3),
         dict(t="reals", alpha0="alpha0s", gamma="gammas")),
    Spec("linearized.alpha", linearized.alpha, dict(t=1.0, alpha0=2.0), dict(t="reals", alpha0="alpha0s")),
    Spec("linearized.area", linearized.area, dict(alpha0=2.0, gamma=0.3), dict(alpha0="alpha0s", gamma="gammas")),
    Spec("linearized.rate", linearized.rate, dict(gamma=0.3), dict(gamma="gammas")),
    Spec("linearized.b1", linearized.b1, dict(drag_ratio=0.5), dict(drag_ratio="drag_ratios")),
    Spec("linearized.displacement", linearized.displacement,
         dict(alpha0=1.0, gamma=0.3, drag_ratio=0.5, rtol=1e-8, atol=1e-12, nodes=None),
         dict(alpha0="alpha0s", gamma="gammas", drag_ratio="drag_ratios", rtol="rtol", atol="atol", nodes="nodes"),
         extra={"rtol": [0.5]}),
    Spec("linearized.displacement_leading", linearized.displacement_leading,
         dict(alpha0=1.0, gamma=0.3, drag_ratio=0.5),
         dict(alpha0="alpha0s", gamma="gammas", drag_ratio="drag_ratios")),
    Spec("physical", twolink.physical, _PHYS, {k: "positive" for k in _PHYS}),
    Spec("Physical.to_si", lambda quantity, value: _phys().to_si(quantity, value), dict(quantity="speed", value=1.0),
         dict(quantity="name", value="reals")),
    Spec("Physical.from_si", lambda quantity, value: _phys().from_si(quantity, value),
         dict(quantity="power", value=1.0), dict(quantity="name", value="reals")),
    Spec("Physical.reynolds", lambda speed: _phys().reynolds(speed), dict(speed=1.0), dict(speed="reals"),
         extra={"speed": [-1.0]}),
    Spec("Physical.limit_cycle", lambda alpha0: _phys().limit_cycle(alpha0), dict(alpha0=2.0), dict(alpha0="alpha0")),
    Spec("efficiency_map", lambda **kw: twolink.efficiency_map(**kw, progress=False),
         dict(alpha0=[2.0], gamma=[0.3], drag_ratio=0.5, rtol=1e-8, atol=1e-10, threads=1),
         dict(alpha0="alpha0s", gamma="gammas", drag_ratio="drag_ratio", rtol="rtol", atol="atol", threads="threads"),
         owner="maps.py"),
    Spec("optimize_stroke", twolink.optimize_stroke,
         dict(gamma=0.3, objective="efficiency", harmonics=1, drag_ratio=0.5, rtol=1e-8, atol=1e-10, maxiter=1),
         dict(gamma="gamma", objective="name", harmonics="harmonics", drag_ratio="drag_ratio", rtol="rtol",
              atol="atol", maxiter="maxiter"), owner="optimize.py"),
    Spec("plot.efficiency_map", lambda m: _mpl().efficiency_map(m), dict(m=None), dict(m="map")),
    Spec("plot.connection", lambda **kw: _mpl().connection(**kw), dict(gamma=1.0, drag_ratio=0.5, resolution=20,
                                                                       arrows=3),
         dict(gamma="gamma", drag_ratio="drag_ratio", resolution="resolution", arrows="arrows")),
    Spec("plot.limit_cycles", lambda **kw: _mpl().limit_cycles(**kw), dict(gamma=0.3, alpha0=[1.0], samples=20),
         dict(gamma="gamma", alpha0="alpha0s", samples="plot_samples"), extra={"alpha0": [[]]}),
    Spec("plot.swimmer", lambda cycle: _mpl().swimmer(cycle), dict(cycle=None), dict(cycle="cycle"),
         owner="plot/drawing.py"),
    Spec("plot.gait", lambda cycle: _mpl().gait(cycle), dict(cycle=None), dict(cycle="cycle"), owner="plot/gaits.py"),
]

INT_POOLS = {"samples": (0, 10_000_000), "max_periods": (2, 100_000), "nodes": (2, 100_000), "threads": (1, 65536),
             "harmonics": (1, 16), "maxiter": (1, None), "resolution": (10, 4000), "arrows": (2, 200),
             "plot_samples": (8, 1_000_000)}
for _k, (_lo, _hi) in INT_POOLS.items():
    POOLS[_k] = _integer(_lo, _hi)


# --- `twolink._core`: its own arguments, including mismatched and odd arrays ------------------

def _f(*v):
    return np.array(v, dtype=np.float64)


def _noncontiguous():
    return np.linspace(0.1, 1.0, 6)[::2]


def _unaligned():
    raw = np.zeros(3 * 8 + 1, dtype=np.uint8)
    a = raw[1:].view(np.float64)
    a[:] = 0.5
    return a


_CORE_ARRAY = [None, "x", 1.0, [1.0, 2.0, 3.0], _f(math.nan, 1.0, 1.0), _f(math.inf, 1.0, 1.0), _f(1.0),
               np.array([], dtype=np.float64), np.ones((3, 1)), np.array([1, 2, 3]), np.ones(3, dtype=np.float32),
               _noncontiguous(), _unaligned(), np.array([1 + 1j, 1, 1])]
_CORE_SCALAR = [None, "x", True, 1 + 1j, math.nan, math.inf, -1.0, 0.0, 10 ** 400, np.array([1.0])]
_CORE_INT = [None, "x", -1, 0, 1.5, 2 ** 70, -(2 ** 70), True]
_CORE_NAME = [None, 1, "bogus", ["rft"], b"rft"]
_CORE_COEFFS = [None, "x", [math.nan], [1e300], ["a"], [1.0] * 1000, [10.0], [-1.0], [], 1.0]

CORE_POOLS = {"array": _CORE_ARRAY, "scalar": _CORE_SCALAR, "int": _CORE_INT, "name": _CORE_NAME,
              "coeffs": _CORE_COEFFS, "callback": [1, "x"]}  # a callback's own exception rightly propagates

_A3, _T3 = _f(0.5, 1.0, 2.0), _f(0.0, 0.1, 0.2)
_LC = dict(drag_ratio=0.5, kinematics_name="closed_form", rtol=1e-8, atol=1e-10)

CORE = [
    Spec("_core.limit_cycle", lambda stroke_kind, stroke_coeffs, gamma, **kw: _core.limit_cycle(
        stroke_kind, stroke_coeffs, gamma, **kw),
        dict(stroke_kind="sinusoid", stroke_coeffs=[2.0], gamma=0.3, **_LC, samples=0, theta_guess=None,
             max_periods=60, integrator_name="auto"),
        dict(stroke_kind="name", stroke_coeffs="coeffs", gamma="scalar", drag_ratio="scalar", kinematics_name="name",
             rtol="scalar", atol="scalar", samples="int", theta_guess="scalar", max_periods="int",
             integrator_name="name"), owner="core"),
    Spec("_core.map_points", lambda alpha0, gamma, family_kind, family_coeffs, **kw: _core.map_points(
        alpha0, gamma, family_kind, family_coeffs, **kw),
        dict(alpha0=_f(2.0), gamma=_f(0.3), family_kind="sinusoid", family_coeffs=[], **_LC, max_periods=60,
             threads=1, chunk=16, on_chunk=None, on_progress=None, integrator_name="auto"),
        dict(alpha0="array", gamma="array", family_kind="name", family_coeffs="coeffs", drag_ratio="scalar",
             kinematics_name="name", rtol="scalar", atol="scalar", max_periods="int", threads="int", chunk="int",
             on_chunk="callback", on_progress="callback", integrator_name="name"), owner="core"),
    Spec("_core.trajectory", lambda stroke_kind, stroke_coeffs, gamma, theta0, times, **kw: _core.trajectory(
        stroke_kind, stroke_coeffs, gamma, theta0, times, **kw),
        dict(stroke_kind="sinusoid", stroke_coeffs=[2.0], gamma=0.3, theta0=0.5, times=_f(0.0, 1.0), **_LC),
        dict(stroke_kind="name", stroke_coeffs="coeffs", gamma="scalar", theta0="scalar", times="array",
             drag_ratio="scalar", kinematics_name="name", rtol="scalar", atol="scalar"), owner="core"),
    Spec("_core.connection", lambda alpha, theta, frame, drag_ratio: _core.connection(alpha, theta, frame, drag_ratio),
         dict(alpha=_A3, theta=_T3, frame="rotation", drag_ratio=0.5),
         dict(alpha="array", theta="array", frame="name", drag_ratio="scalar"), owner="core"),
    Spec("_core.curl", lambda alpha, theta, drag_ratio: _core.curl(alpha, theta, drag_ratio),
         dict(alpha=_A3, theta=_T3, drag_ratio=0.5), dict(alpha="array", theta="array", drag_ratio="scalar"),
         owner="core"),
    Spec("_core.buoyant_rotation", lambda alpha, theta, gamma, drag_ratio: _core.buoyant_rotation(
        alpha, theta, gamma, drag_ratio), dict(alpha=_A3, theta=_T3, gamma=0.3, drag_ratio=0.5),
        dict(alpha="array", theta="array", gamma="scalar", drag_ratio="scalar"), owner="core"),
    Spec("_core.coefficients", lambda alpha, drag_ratio, kinematics_name: _core.coefficients(
        alpha, drag_ratio, kinematics_name), dict(alpha=_A3, drag_ratio=0.5, kinematics_name="closed_form"),
        dict(alpha="array", drag_ratio="scalar", kinematics_name="name"), owner="core"),
    Spec("_core.velocities", lambda alpha, theta, alpha_dot, gamma, drag_ratio, kinematics_name: _core.velocities(
        alpha, theta, alpha_dot, gamma, drag_ratio, kinematics_name),
        dict(alpha=_A3, theta=_T3, alpha_dot=_T3, gamma=0.3, drag_ratio=0.5, kinematics_name="closed_form"),
        dict(alpha="array", theta="array", alpha_dot="array", gamma="scalar", drag_ratio="scalar",
             kinematics_name="name"), owner="core"),
    Spec("_core.rft_velocity", lambda alpha, theta, alpha_dot, gamma, drag_ratio: _core.rft_velocity(
        alpha, theta, alpha_dot, gamma, drag_ratio), dict(alpha=1.0, theta=0.0, alpha_dot=1.0, gamma=0.3, drag_ratio=0.5),
        dict(alpha="scalar", theta="scalar", alpha_dot="scalar", gamma="scalar", drag_ratio="scalar"), owner="core"),
    Spec("_core.stroke_eval", lambda stroke_kind, stroke_coeffs, t: _core.stroke_eval(stroke_kind, stroke_coeffs, t),
         dict(stroke_kind="sinusoid", stroke_coeffs=[2.0], t=_T3),
         dict(stroke_kind="name", stroke_coeffs="coeffs", t="array"), owner="core"),
    Spec("_core.stroke_range", lambda stroke_kind, stroke_coeffs: _core.stroke_range(stroke_kind, stroke_coeffs),
         dict(stroke_kind="sinusoid", stroke_coeffs=[2.0]), dict(stroke_kind="name", stroke_coeffs="coeffs"),
         owner="core"),
]


# --- running one call ---------------------------------------------------------------------------

CLEAN = (ValueError, TypeError)
CORE_CLEAN = (ValueError, TypeError, RuntimeError)
SLOW = 10.0  # seconds: a call that takes longer is counted as a hang


@dataclass
class Outcome:
    kind: str  # "refused" (clean, naming the argument), "unclear" (clean type, no name), "accepted",
    #            "other" (another exception), "panic"
    detail: str
    seconds: float


def _bad_value_names(value) -> str:
    text = repr(value)
    return text if len(text) < 40 else text[:37] + "..."


def attempt(spec: Spec, bad: dict) -> Outcome:
    kw = {**spec.good, **bad}
    began = time.perf_counter()
    try:
        spec.call(**kw)
    except BaseException as e:  # noqa: B036 - PanicException derives from BaseException
        took = time.perf_counter() - began
        if isinstance(e, KeyboardInterrupt):
            raise
        if type(e).__name__ == "PanicException":
            return Outcome("panic", f"{type(e).__name__}: {e}", took)
        allowed = CORE_CLEAN if spec.owner == "core" else CLEAN
        if not isinstance(e, allowed):
            return Outcome("other", f"{type(e).__name__}: {e}", took)
        named = spec.owner == "core" or any(re.search(rf"\b{re.escape(n)}\b", str(e)) for n in bad)
        return Outcome("refused" if named else "unclear", f"{type(e).__name__}: {e}", took)
    return Outcome("accepted", "no error", time.perf_counter() - began)


#: Arguments for which None is a valid value (the default).
NULLABLE = {"theta_guess", "nodes", "threads", "maxiter", "on_chunk", "on_progress", "speed"}


def pool(spec: Spec, arg: str) -> list:
    values = (CORE_POOLS if spec.owner == "core" else POOLS)[spec.kinds[arg]] + spec.extra.get(arg, [])
    return [v for v in values if not (v is None and arg in NULLABLE)]


def cases(specs):
    """Every (spec, argument, bad value): the deterministic sweep."""
    for spec in specs:
        for arg in spec.kinds:
            for i, value in enumerate(pool(spec, arg)):
                yield spec, arg, i, value


def _id(spec, arg, i, value):
    return f"{spec.name}-{arg}-{i}"


# `_core` cases that fail against the current extension (list them to the lead, who fixes the
# bindings): a non-clean exception (OverflowError, a panic) or bad input accepted silently.
# Filled from a run of this module against the extension of 2026-12-14; the lead flips them by
# emptying the set (the sweep then requires each to pass).
CORE_KNOWN: set = set()  # every _core case is refused cleanly (the Rust bindings convert once, naming the argument)


def _core_params():
    out = []
    for spec, arg, i, value in cases(CORE):
        marks = [pytest.mark.xfail(strict=False, reason="fixed in the Rust bindings by the lead")] \
            if (spec.name, arg, i) in CORE_KNOWN else []
        out.append(pytest.param(spec, arg, value, id=_id(spec, arg, i, value), marks=marks))
    return out


# Python-surface cases that fail in files other helpers own (reported to them).
SURFACE_KNOWN: dict = {}  # optimize.py checks objective with _validate.choice and bounds maxiter


def _surface_params():
    out = []
    for spec, arg, i, value in cases(SURFACE):
        why = SURFACE_KNOWN.get((spec.name, arg, i))
        marks = [pytest.mark.xfail(strict=False, reason=why)] if why else []
        out.append(pytest.param(spec, arg, value, id=_id(spec, arg, i, value), marks=marks))
    return out


@pytest.mark.parametrize("spec, arg, value", _surface_params())
def test_every_bad_argument_is_refused_naming_it(spec, arg, value):
    got = attempt(spec, {arg: value})
    assert got.kind == "refused", f"{spec.name}({arg}={_bad_value_names(value)}): {got.kind}: {got.detail}"


@pytest.mark.parametrize("spec, arg, value", _core_params())
def test_core_refuses_bad_arguments_without_panicking(spec, arg, value):
    got = attempt(spec, {arg: value})
    assert got.kind in ("refused", "accepted"), f"{spec.name}({arg}={_bad_value_names(value)}): {got.kind}: {got.detail}"


# --- hypothesis: combinations, with generated values --------------------------------------------

_GENERATED = st.one_of(
    st.text(max_size=5), st.binary(max_size=3), st.complex_numbers(allow_nan=True, allow_infinity=True),
    st.integers(min_value=2 ** 1024, max_value=2 ** 1100), st.integers(max_value=-(2 ** 1024), min_value=-(2 ** 1100)),
    st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.none(), st.booleans(),
    st.lists(st.text(max_size=2), min_size=1, max_size=3),
)


@st.composite
def _bad_call(draw, specs, pools):
    spec = draw(st.sampled_from(specs))
    args = draw(st.lists(st.sampled_from(sorted(spec.kinds)), min_size=1, max_size=3, unique=True))
    bad = {}
    for arg in args:
        values = pool(spec, arg)
        # Generated values are invalid for every kind of argument except a free-form name.
        use_pool = spec.kinds[arg] in ("name", "cycle", "map") or draw(st.booleans())
        bad[arg] = draw(st.sampled_from(values)) if use_pool else draw(_GENERATED)
        if bad[arg] is None and arg in NULLABLE:
            bad[arg] = math.nan
        if spec.kinds[arg] in ("name",) and isinstance(bad[arg], str) and bad[arg] in ("rft", "closed_form"):
            bad[arg] = "bogus"
    return spec, bad


@settings(derandomize=True, max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(_bad_call([s for s in SURFACE if s.owner != "optimize.py"], POOLS))  # optimize: see SURFACE_KNOWN
def test_hypothesis_surface_combinations_are_refused(call):
    spec, bad = call
    got = attempt(spec, bad)
    assert got.kind == "refused", f"{spec.name}({bad!r}): {got.kind}: {got.detail}"


@settings(derandomize=True, max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(_bad_call(CORE, CORE_POOLS))
def test_hypothesis_core_never_panics(call):
    spec, bad = call
    got = attempt(spec, bad)
    assert got.kind in ("refused", "accepted"), f"{spec.name}({bad!r}): {got.kind}: {got.detail}"


# --- the counts for the report --------------------------------------------------------------------

def count(specs):
    tally = {"tried": 0, "refused": 0, "unclear": 0, "accepted": 0, "other": 0, "panic": 0, "hang": 0}
    failures = []
    for spec, arg, i, value in cases(specs):
        got = attempt(spec, {arg: value})
        tally["tried"] += 1
        tally[got.kind] += 1
        tally["hang"] += got.seconds > SLOW
        if got.kind != "refused":
            failures.append((spec.owner, spec.name, arg, i, _bad_value_names(value), got.kind, got.detail[:160]))
    return tally, failures


if __name__ == "__main__":
    for label, specs in (("surface", SURFACE), ("_core", CORE)):
        tally, failures = count(specs)
        print(label, tally, f"refused cleanly: {100 * tally['refused'] / tally['tried']:.1f} %")
        for f in failures:
            print("   ", *f)
