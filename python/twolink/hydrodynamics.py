"""Hydrodynamic interactions between the links: slender-body theory (SBT) beside resistive-force
theory (RFT), reduced to the same reconstruction equation (docs/model.md), so that limit cycles and
maps run with either at the same cost.

Models (``model=``):
  "sbt":   slender-body theory of two tubes of radius R = L/aspect_ratio, each link with itself
           (ends included) and with the other link (Rust: ``rust/hydrodynamics.rs``).
  "rft":   RFT with the slender-body drag per length η⊥ = 4πμ/(ln(L/R) + ½),
           η∥ = 2πμ/(ln(L/R) - ½) (what `twolink.physical` uses).
  "paper": RFT with the paper's η⊥ = 1, η∥ = ½ (independent of L/R).

Units and γ: `resistance` returns ℛ for L = 1 and μ = 1 ("sbt", "rft"), or in the paper's
η⊥ = 1 ("paper"). The coefficient functions, limit cycles and maps are in units of the drag per
length η⊥ of the model's unit (`Hydrodynamics.eta_perp`): for "sbt" and "rft" the slender-body
η⊥ = 4πμ/(ln(L/R) + ½), so γ = m g l/(η⊥ L³ σ) is the same number for the same physical
swimmer under both, and maps at equal γ compare the same swimmer; for "paper" η⊥ itself.

Where SBT stops: it needs the arms apart compared with R. `valid_alpha` is the range in which
at most a quarter of each arm lies within one radius of the other arm's surface,
sin(α/2) ≥ 6R/L. Outside it the coefficients are continued by the RFT ones scaled to join
continuously; a stroke that goes there is warned about and flagged (``hydrodynamics_valid``
False, ``hydrodynamics_outside`` the fraction of the period spent there).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _core
from ._checkpoint import write_atomic
from ._validate import TWO_PI, _number, choice, real, reals

MODELS = ("sbt", "rft", "paper")
#: L/R accepted: above e^{3/2} (so η∥ <= η⊥ with the slender-body coefficients), at most 1e20.
MIN_ASPECT = math.exp(1.5)
MAX_ASPECT = 1e20
#: ... and within [10, 1e6] for "sbt" (below 10 its valid range shrinks to nothing at L/R = 6:
#: rust/hydrodynamics.rs, MIN_SBT_ASPECT).
MIN_SBT_ASPECT = 10.0
MAX_SBT_ASPECT = 1e6

_CACHE_FORMAT = "twolink.hydrodynamics-table"


class HydrodynamicsWarning(UserWarning):
    """A stroke goes where slender-body theory does not hold (the arms within a few radii)."""


def _model(model) -> str:
    return choice("model", model, MODELS)


def _aspect(aspect_ratio, model: str = "rft") -> float:
    x = real("aspect_ratio", aspect_ratio, lo=MIN_ASPECT, hi=MAX_ASPECT, hi_open=False,
             allowed=f"finite, > e^(3/2) ≈ {MIN_ASPECT:.3f} and <= 1e20")
    if model == "sbt" and not MIN_SBT_ASPECT <= x <= MAX_SBT_ASPECT:
        raise ValueError(f"aspect_ratio must be in [10, 1e6] for model 'sbt' (below 10 its valid α range shrinks "
                         f"to nothing, at L/R = 6; above 1e6 its tables grow with ln(L/R) and RFT is within a few "
                         f"per cent), got {_number(x)}")
    return x


def cache_dir() -> Path:
    """Where tables are cached: $TWOLINK_CACHE_DIR, else the user's cache directory
    (%LOCALAPPDATA% on Windows, ~/Library/Caches on macOS, $XDG_CACHE_HOME or ~/.cache)/twolink."""
    env = os.environ.get("TWOLINK_CACHE_DIR")
    if env:
        return Path(env)
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "twolink"


def _cache_path(model: str, aspect: float, version: int) -> Path:
    return cache_dir() / f"hydro-v{version}-{model}-{aspect.hex()}.json"


def _payload(model, aspect, version, series, tow) -> dict:
    return {"format": _CACHE_FORMAT, "version": version, "model": model, "aspect_ratio": aspect.hex(),
            "series": [[float(x).hex() for x in s] for s in series], "tow": float(tow).hex()}


def _digest(d: dict) -> str:
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def _user_stacklevel() -> int:
    """The `warnings.warn` stacklevel, for its caller, of the first frame outside twolink (and
    outside code that dataclasses generate): a table is loaded from many calls, at many depths."""
    here = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(1), 1
    def ours(code) -> bool:
        return code.co_filename.startswith(here) or (code.co_filename == "<string>" and code.co_name == "__init__")

    while frame is not None and ours(frame.f_code):
        frame, level = frame.f_back, level + 1
    return level


def _load_cached(model: str, aspect: float) -> bool:
    """Registers the cached table of (model, L/R) if there is a sound one; False otherwise."""
    version = _core.hydro_table_version()
    path = _cache_path(model, aspect, version)
    try:
        d = json.loads(path.read_text())
        digest = d.pop("sha256")
        if (digest != _digest(d) or d["format"] != _CACHE_FORMAT or d["version"] != version
                or d["model"] != model or d["aspect_ratio"] != aspect.hex()):
            raise ValueError("mismatch")
        if not (isinstance(d["series"], list) and all(isinstance(s, list) and all(isinstance(x, str) for x in s)
                                                      for s in d["series"]) and isinstance(d["tow"], str)):
            raise ValueError("not series of hex floats")
        series = [[float.fromhex(x) for x in s] for s in d["series"]]
        # The core checks the values as well (a solve between the nodes and the towing drag).
        _core.hydro_register(aspect, model, version, series, float.fromhex(d["tow"]))
        return True
    except FileNotFoundError:
        return False
    except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError):
        warnings.warn(f"damaged hydrodynamics table cache {path} ignored (recomputed)", UserWarning,
                      stacklevel=_user_stacklevel())
        return False


def _save_cached(model: str, aspect: float) -> None:
    version, series, tow = _core.hydro_table_parts(aspect, model)
    d = _payload(model, aspect, version, series, tow)
    d["sha256"] = _digest(d)
    path = _cache_path(model, aspect, version)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, lambda f: f.write(json.dumps(d).encode("utf-8")))
    except OSError as e:  # a read-only or full cache is no reason to fail
        warnings.warn(f"could not cache the hydrodynamics table in {path.parent}: {e}", UserWarning,
                      stacklevel=_user_stacklevel())


def _ensure_table(model: str, aspect: float, cache: bool, progress: bool) -> None:
    if _core.hydro_is_registered(aspect, model):
        return
    if cache and model == "sbt" and _load_cached(model, aspect):
        return
    bar = None
    if progress and model == "sbt":
        from tqdm import tqdm
        bar = tqdm(desc=f"slender-body table L/R = {aspect:g}", unit="solve", dynamic_ncols=True)

    def on_progress(done):
        if bar is not None:
            bar.update(done - bar.n)

    try:
        _core.hydro_table(aspect, model, on_progress=on_progress)
    finally:
        if bar is not None:
            bar.close()
    if cache and model == "sbt":
        _save_cached(model, aspect)


@dataclass(frozen=True)
class Hydrodynamics:
    """The resistance model of a swimmer: ``Hydrodynamics(aspect_ratio, model="sbt")``.

    aspect_ratio: L/R of each link, finite, > e^{3/2} and <= 1e20 (in [10, 1e6] for "sbt").
    model: "sbt", "rft" or "paper" (module docstring).
    cache: keep the slender-body table in `cache_dir()` (computed once per L/R: 0.75 s at
        L/R = 20, 0.95 s at 100, 3-6 s at 10⁴-10⁶ on two cores; Ctrl-C stops it).
    progress: show a progress bar (tqdm, on stderr) while a slender-body table is computed.

    Pass it as ``hydrodynamics=`` to `twolink.limit_cycle` and `twolink.efficiency_map`.
    """

    aspect_ratio: float
    model: str = "sbt"
    cache: bool = field(default=True, compare=False)
    progress: bool = field(default=True, compare=False, repr=False)
    valid_alpha: tuple = field(init=False, compare=False)
    eta_perp: float = field(init=False, compare=False)
    drag_ratio: float = field(init=False, compare=False)
    towing: float = field(init=False, compare=False)

    def __post_init__(self):
        model = _model(self.model)
        aspect = _aspect(self.aspect_ratio, model)
        for name in ("cache", "progress"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise TypeError(f"{name} must be a bool, got {type(getattr(self, name)).__name__}")
        _ensure_table(model, aspect, bool(self.cache), bool(self.progress))
        lo, unit, tow, ratio = _core.hydro_info(aspect, model)
        object.__setattr__(self, "aspect_ratio", aspect)
        object.__setattr__(self, "valid_alpha", (lo, TWO_PI - lo))
        object.__setattr__(self, "eta_perp", unit)
        object.__setattr__(self, "drag_ratio", ratio)
        object.__setattr__(self, "towing", tow)

    def record(self) -> dict:
        """What a map's settings and a saved optimisation record of the model (`from_record`)."""
        return {"model": self.model, "aspect_ratio": self.aspect_ratio}

    @classmethod
    def from_record(cls, record: dict, progress: bool = True) -> "Hydrodynamics":
        """The model that `record` gave; ValueError where it is not one `record` writes."""
        if not isinstance(record, dict) or set(record) != {"model", "aspect_ratio"}:
            raise ValueError(f"a hydrodynamics record must be a dict with the keys 'aspect_ratio' and 'model', got "
                             f"{record!r}"[:300])
        try:
            return cls(record["aspect_ratio"], record["model"], progress=progress)
        except TypeError as e:
            raise ValueError(f"hydrodynamics record {record!r}: {e}") from None

    @property
    def kinematics(self) -> str:
        """The core's name of this model's table."""
        return f"hydro:{self.model}:{self.aspect_ratio!r}"

    def valid(self, alpha) -> np.ndarray:
        """Whether each α lies in the model's valid range."""
        return _inside(reals("alpha", alpha), self.valid_alpha[0])

    def outside(self, stroke) -> float:
        """The fraction of the stroke's period spent outside the valid range (with `valid`'s
        1e-12 slack), exactly: from the times α crosses the range's ends (`_core.stroke_outside`,
        which finds every crossing between the stroke's critical points, however brief)."""
        from .strokes import Fourier, Sinusoid
        if not isinstance(stroke, (Sinusoid, Fourier)):
            raise TypeError(f"stroke must be a twolink.Sinusoid or twolink.Fourier, got {type(stroke).__name__}")
        lo, hi = self.valid_alpha
        return _core.stroke_outside(stroke.kind, stroke.coefficients(), lo - 1e-12, hi + 1e-12)

    def check(self, stroke, stacklevel: int = 3) -> tuple[bool, float]:
        """(valid, outside) of a stroke; warns (`HydrodynamicsWarning`) if it leaves the range."""
        out = self.outside(stroke)
        if out > 0.0:
            lo, hi = self.valid_alpha
            warnings.warn(
                f"the stroke spends {100 * out:.3g}% of its period with α outside [{lo:.4g}, {hi:.4g}], where the "
                f"arms come within a few radii and slender-body theory (L/R = {self.aspect_ratio:g}) does not hold; "
                "there the coefficients are RFT's scaled to join continuously", HydrodynamicsWarning,
                stacklevel=stacklevel)
        return out == 0.0, out


def _inside(alpha: np.ndarray, lo: float) -> np.ndarray:
    """Whether each α lies in the valid range [lo, 2π - lo], with a slack of 1e-12."""
    return (alpha >= lo - 1e-12) & (alpha <= TWO_PI - lo + 1e-12)


def warn_outside(lo: float, aspect_ratio: float, what: str, stacklevel: int) -> None:
    """The `HydrodynamicsWarning` of values at α outside [lo, 2π - lo] (``what`` says which)."""
    warnings.warn(f"alpha outside [{lo:.4g}, {TWO_PI - lo:.4g}]: the arms come within a few radii, where "
                  f"slender-body theory (L/R = {aspect_ratio:g}) does not hold ({what})", HydrodynamicsWarning,
                  stacklevel=stacklevel + 1)


def of_kinematics(kinematics: str) -> Hydrodynamics | None:
    """The `Hydrodynamics` whose table a cycle's ``kinematics`` names ("hydro:<model>:<L/R>",
    `Hydrodynamics.kinematics`), or None for RFT ("closed_form", "rft")."""
    if not kinematics.startswith("hydro:"):
        return None
    _, model, aspect = kinematics.split(":")
    return Hydrodynamics(float(aspect), model)


def as_hydrodynamics(value, aspect_ratio=None) -> Hydrodynamics | None:
    """None, a `Hydrodynamics`, or a model name (with ``aspect_ratio``)."""
    if value is None or isinstance(value, Hydrodynamics):
        return value
    if isinstance(value, str):
        if aspect_ratio is None:
            raise TypeError(f"hydrodynamics={value!r} needs an aspect_ratio (or pass twolink.Hydrodynamics(aspect_ratio, model))")
        return Hydrodynamics(aspect_ratio, value)
    raise TypeError(f"hydrodynamics must be a twolink.Hydrodynamics, a model name or None, got {type(value).__name__}")


def _alpha(alpha, *, closed: bool) -> np.ndarray:
    return reals("alpha", alpha, lo=0.0, hi=TWO_PI, lo_open=not closed, hi_open=not closed,
                 allowed="finite real numbers in [0, 2π]" if closed else "finite real numbers in (0, 2π)")


#: α solved per call of the core by `resistance` (a progress step, and where Ctrl-C stops it).
_RESISTANCE_BLOCK = 16


def resistance(alpha, aspect_ratio, model: str = "sbt", *, theta: float = 0.0, level: int | None = None,
               progress: bool = True) -> np.ndarray:
    """ℛ(α), shape alpha.shape + (4, 4): Q = -ℛ q for q = (ẋ, ẏ, θ̇, α̇), at orientation θ.

    L = 1, μ = 1 ("sbt", "rft"); η⊥ = 1 ("paper"). alpha finite in (0, 2π). ``level`` sets the
    slender-body refinement (0-6; None: the tables' resolution). Solved in parallel, ~0.05 s
    per α for "sbt" (no table: use `coefficients` for many α), in blocks of 16 α: a progress
    bar (tqdm, stderr) over more than one block for "sbt" where ``progress``, and Ctrl-C stops
    it between blocks.
    """
    if not isinstance(progress, (bool, np.bool_)):
        raise TypeError(f"progress must be a bool, got {type(progress).__name__}")
    a = _alpha(alpha, closed=False)
    model = _model(model)
    aspect = _aspect(aspect_ratio, model)
    th = real("theta", theta)
    if level is not None:
        from ._validate import integer
        level = integer("level", level, lo=0, hi=6)
    flat = np.ascontiguousarray(a.ravel())
    lo = _core.hydro_valid_min(aspect, model)
    if not np.all(_inside(flat, lo)):
        warn_outside(lo, aspect, "the solve's figures are not physical there", stacklevel=2)
    blocks = [flat[i:i + _RESISTANCE_BLOCK] for i in range(0, flat.size, _RESISTANCE_BLOCK)] or [flat]
    bar = None
    if progress and model == "sbt" and len(blocks) > 1:
        from tqdm import tqdm
        bar = tqdm(total=flat.size, desc=f"slender-body solves L/R = {aspect:g}", unit="α", dynamic_ncols=True)
    try:
        parts = []
        for b in blocks:
            parts.append(np.asarray(_core.hydro_resistance(np.ascontiguousarray(b), aspect, model, theta=th,
                                                           level=level)).reshape(-1, 4, 4))
            if bar is not None:
                bar.update(b.size)
    finally:
        if bar is not None:
            bar.close()
    return np.concatenate(parts).reshape(a.shape + (4, 4))


def coefficients(alpha, aspect_ratio, model: str = "sbt") -> dict[str, np.ndarray]:
    """The coefficient functions at α (any shape, finite in [0, 2π]), from the model's table:
    a (hinge speed along the medial line per α̇), r (centre of buoyant rotation along the
    medial line), dr = r', b = a + r', c (θ̇ = c γ sin(α/2 - θ); the code's k), D (dissipation,
    P = D α̇² + c G² for the buoyant torque G) and valid (α in `Hydrodynamics.valid_alpha`).
    Forces in units of the model's η⊥ (module docstring)."""
    a = _alpha(alpha, closed=True)
    h = Hydrodynamics(aspect_ratio, model)
    d = _core.hydro_coefficients(np.ascontiguousarray(a.ravel()), h.aspect_ratio, h.model)
    names = {"a": "a", "r": "r", "dr": "dr", "b": "b", "c": "k", "D": "d", "valid": "valid"}
    return {k: np.asarray(d[v]).reshape(a.shape) for k, v in names.items()}


def _settings_stroke(described: dict, alpha0: float):
    from .strokes import Fourier, Sinusoid
    if described.get("kind", "sinusoid") == "sinusoid":
        return Sinusoid(alpha0)
    return Fourier(described["c0"], tuple(described["a"]), tuple(described["b"])).to_largest(alpha0)


def map_outside(settings: dict, alpha0, n_gamma: int) -> np.ndarray:
    """Per map point (alpha0 × gamma), the fraction of the period outside the valid α range of
    the map's resistance model (zeros without one): a function of alpha0 alone."""
    a = np.asarray(alpha0, dtype=float)
    h = settings.get("hydrodynamics")
    if not h:
        return np.zeros((a.size, n_gamma))
    hyd = Hydrodynamics.from_record(h)
    rows = np.array([hyd.outside(_settings_stroke(settings.get("stroke", {}), x)) for x in a])
    return np.repeat(rows[:, None], n_gamma, axis=1)


def warn_map(settings: dict, alpha0) -> None:
    """Warns if any stroke of a map leaves its resistance model's valid α range."""
    out = map_outside(settings, alpha0, 1)[:, 0]
    if np.any(out > 0):
        h = settings["hydrodynamics"]
        lo, hi = Hydrodynamics.from_record(h).valid_alpha
        warnings.warn(
            f"{int(np.sum(out > 0))} of {out.size} strokes (alpha0 rows) spend up to {100 * out.max():.3g}% of the "
            f"period with α outside [{lo:.4g}, {hi:.4g}], where slender-body theory (L/R = {h['aspect_ratio']:g}) does "
            "not hold; see EfficiencyMap.hydrodynamics_valid", HydrodynamicsWarning, stacklevel=3)
