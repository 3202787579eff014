"""Physical units: a swimmer given in SI mapped to the model's γ and drag ratio, and the
model's dimensionless results mapped back to metres, seconds and watts (docs/model.md, "Beyond the
paper").

The model is dimensionless: lengths in L, time in 1/σ, forces per length in η⊥ L σ. So

    length L [m],  time 1/σ [s],  speed L σ [m/s],  force η⊥ L² σ [N],
    torque and energy η⊥ L³ σ [N m = J],  power η⊥ L³ σ² [W],

with η⊥ the normal drag coefficient per unit length (Pa s = N s/m²). Power is force per length
times velocity integrated over length: (η⊥ L σ)(L σ)(L) = η⊥ L³ σ².
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._validate import TWO_PI, choice, positive, reals
# L/R at and below MIN_ASPECT the slender-body drag ratio η∥/η⊥ exceeds 1 (ln(L/R) <= 3/2):
# refused, since the model takes η∥ <= η⊥ (and below e^{1/2}, η∥ would be negative).
from .hydrodynamics import MIN_ASPECT
#: L/R below which slender-body theory is poor (its error is O(1/ln(L/R)) and the ends, ignored
#: by it, matter): accepted with a warning.
WARN_ASPECT = 10.0

#: The SI scale of each dimensionless quantity, as a function of (L, σ, η⊥).
_SCALES = {
    "length": lambda L, s, e: L,
    "displacement": lambda L, s, e: L,
    "time": lambda L, s, e: 1.0 / s,
    "speed": lambda L, s, e: L * s,
    "rate": lambda L, s, e: s,
    "force": lambda L, s, e: e * L * L * s,
    "torque": lambda L, s, e: e * L * L * L * s,
    "energy": lambda L, s, e: e * L * L * L * s,
    "power": lambda L, s, e: e * L * L * L * s * s,
}
#: Quantities `Physical.to_si` and `Physical.from_si` convert.
QUANTITIES = tuple(_SCALES)


@dataclass(frozen=True)
class Physical:
    """A two-link swimmer in SI units, with its dimensionless parameters.

    Inputs (all finite and > 0):
      mu: dynamic viscosity of the fluid μ [Pa s].
      length: link length L [m] (both links).
      radius: link radius R [m]; the links must be slender, L/R > e^{3/2} ≈ 4.48 (refused
          otherwise) and preferably L/R >= 10 (a warning otherwise).
      mass: mass m of the buoyant arm [kg] (the drag arm is massless); with the buoyancy of
          the neutrally buoyant body it makes the couple m g l sin(α/2 - θ).
      g: gravitational acceleration [m/s²].
      offset: l, how far the buoyant arm's centre of buoyancy lies beyond its centre of mass,
          along the arm [m].
      frequency: σ, the *angular* frequency of the stroke [rad/s]: one stroke period (2π in
          the model's time) takes 2π/σ seconds (see `period`, `frequency_hz`).
      density: fluid density ρ [kg/m³], only for Reynolds numbers (default 1000, water).

    Derived (resistive-force theory with slender-body drag coefficients per length for a rod
    of radius R, Lighthill/Cox to leading order in 1/ln(L/R)):
      eta_perp: η⊥ = 4πμ / (ln(L/R) + 1/2) [Pa s], drag per length of motion across the link.
      eta_par:  η∥ = 2πμ / (ln(L/R) - 1/2) [Pa s], along the link.
      drag_ratio: η∥/η⊥ = (ln(L/R) + 1/2) / (2 ln(L/R) - 1) = 1/2 + 1/(2 ln(L/R) - 1), in
          (1/2, 1) for L/R > e^{3/2}; it tends to the paper's 1/2 only logarithmically as
          L/R → ∞ (0.62 at L/R = 100, 0.53 at 10^8).
      gamma: γ = m g l / (η⊥ L³ σ), with η = η⊥: docs/model.md writes γ = m g l/(η L³ σ) with η
          the normal drag coefficient per length, the unit of the model's dimensionless drag.

    Validity: the links slender (L ≫ R), the flow Stokes flow (Reynolds number
    Re = ρ U L/μ ≪ 1 at the stroke's speeds U ~ L σ; see `reynolds`), the two links far apart
    compared with R (RFT ignores their hydrodynamic interaction, poor near α = 0 or 2π), and
    inertia of the body negligible (its Stokes number m σ/(η⊥ L) ≪ 1).
    """

    mu: float
    length: float
    radius: float
    mass: float
    g: float
    offset: float
    frequency: float
    density: float = 1000.0
    eta_perp: float = field(init=False)
    eta_par: float = field(init=False)
    drag_ratio: float = field(init=False)
    gamma: float = field(init=False)

    def __post_init__(self):
        for name in ("mu", "length", "radius", "mass", "g", "offset", "frequency", "density"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        aspect = self.length / self.radius
        if not aspect > MIN_ASPECT:
            raise ValueError(
                f"radius: slender-body drag needs length/radius > e^(3/2) ≈ {MIN_ASPECT:.3f} for a drag ratio "
                f"η∥/η⊥ <= 1 (the model's range), got length/radius = {aspect:.4g}")
        if not math.isfinite(aspect):  # an overflow of length/radius
            raise ValueError(f"radius: length/radius must be finite, got length/radius = {aspect:.4g} "
                             f"(length {self.length:g}, radius {self.radius:g})")
        if aspect < WARN_ASPECT:
            warnings.warn(f"length/radius = {aspect:.3g} < {WARN_ASPECT:g}: slender-body drag coefficients are "
                          "poor for such stubby links (errors of order 1/ln(L/R))", UserWarning, stacklevel=3)
        ln = math.log(aspect)
        eta_perp = 4.0 * math.pi * self.mu / (ln + 0.5)
        eta_par = 2.0 * math.pi * self.mu / (ln - 0.5)
        if not (math.isfinite(eta_perp) and math.isfinite(eta_par) and eta_par > 0.0):
            raise ValueError(f"mu: the drag per length 4πμ/(ln(L/R) + 1/2) must be finite and > 0, got "
                             f"{eta_perp:.4g} from mu = {self.mu:g}")
        ratio = eta_par / eta_perp
        if not 0.0 < ratio <= 1.0:  # guaranteed by the aspect check; kept as the model's contract
            raise ValueError(f"radius: the drag ratio η∥/η⊥ must be in (0, 1], got {ratio}")
        # In logarithms: the products overflow or underflow long before γ itself does.
        log_gamma = (math.log(self.mass) + math.log(self.g) + math.log(self.offset)
                     - math.log(eta_perp) - 3.0 * math.log(self.length) - math.log(self.frequency))
        gamma = math.exp(log_gamma) if log_gamma < 709.0 else math.inf
        if not (math.isfinite(gamma) and gamma > 0.0):
            raise ValueError(f"gamma = m g l / (η⊥ L³ σ) must be finite and > 0, but these inputs give "
                             f"e^{log_gamma:.6g} (check the units of mass, g, offset, length and frequency)")
        object.__setattr__(self, "eta_perp", eta_perp)
        object.__setattr__(self, "eta_par", eta_par)
        object.__setattr__(self, "drag_ratio", ratio)
        object.__setattr__(self, "gamma", gamma)

    @property
    def aspect_ratio(self) -> float:
        """L/R."""
        return self.length / self.radius

    @property
    def period(self) -> float:
        """One stroke period, 2π/σ [s]."""
        return TWO_PI / self.frequency

    @property
    def frequency_hz(self) -> float:
        """Strokes per second, σ/2π [Hz]."""
        return self.frequency / TWO_PI

    def scale(self, quantity: str) -> float:
        """The SI value of one model unit of ``quantity`` (one of `QUANTITIES`)."""
        f = _SCALES[choice("quantity", quantity, QUANTITIES)]
        with np.errstate(over="ignore", under="ignore"):
            value = f(self.length, self.frequency, self.eta_perp)
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"the SI unit of {quantity} is {value:g} for this swimmer, out of the float range "
                             "(its length, frequency or viscosity is extreme)")
        return value

    def to_si(self, quantity: str, value):
        """A dimensionless ``value`` (number or array) of ``quantity`` in SI units."""
        return _times(value, self.scale(quantity))

    def from_si(self, quantity: str, value):
        """An SI ``value`` (number or array) of ``quantity`` in the model's units."""
        return _times(value, 1.0 / self.scale(quantity))

    def speed(self, s_hat):
        """Speed [m/s] of a dimensionless speed ŝ (in L σ): ŝ L σ."""
        return self.to_si("speed", s_hat)

    def power(self, p):
        """Power [W] of a dimensionless power (in η⊥ L³ σ²): P η⊥ L³ σ²."""
        return self.to_si("power", p)

    def energy(self, w):
        """Energy or work [J] of a dimensionless one (in η⊥ L³ σ), e.g. the work per period."""
        return self.to_si("energy", w)

    def displacement(self, d):
        """Length [m] of a dimensionless length (in L)."""
        return self.to_si("length", d)

    def time(self, t):
        """Time [s] of a dimensionless time (in 1/σ): t/σ."""
        return self.to_si("time", t)

    def reynolds(self, speed=None):
        """Reynolds number Re = ρ U L / μ at the speed U [m/s] (default L σ, the speed scale
        of the stroke). The model assumes Re ≪ 1; at U = L σ that is ρ L² σ / μ ≪ 1."""
        u = self.length * self.frequency if speed is None else reals("speed", speed, lo=0.0, lo_open=False)
        return _times(u, self.density * self.length / self.mu)

    def limit_cycle(self, alpha0, **kw):
        """`twolink.limit_cycle` of ``alpha0`` (an amplitude or a `Stroke`) at this swimmer's γ and
        drag ratio (``kw``: the other keywords, e.g. rtol, samples, kinematics;
        ``hydrodynamics="sbt"`` for slender-body theory with the links' interactions at this
        swimmer's L/R, or "rft", the default's model).

        Returns (cycle, si): si holds the cycle's figures in SI units: dx, dy (m, per period,
        Δx' and Δy'), mean_speed (m/s), mean_power (W), work (J per period), period (s),
        efficiency (a fraction, unitless), reynolds (at the mean speed) and reynolds_stroke
        (at the fastest shape change, L σ max|α̇|).
        """
        for name in ("gamma", "drag_ratio"):
            if name in kw:
                raise TypeError(f"limit_cycle: {name} is set by the physical parameters, not a keyword")
        from .cycle import limit_cycle

        if kw.get("hydrodynamics") is not None:
            # "sbt", "rft" or "paper" at this swimmer's L/R; γ keeps the slender-body η⊥ for
            # "sbt" and "rft" (the unit of `twolink.hydrodynamics`), so the SI figures agree.
            from .hydrodynamics import as_hydrodynamics
            hyd = as_hydrodynamics(kw.pop("hydrodynamics"), self.aspect_ratio)
            if hyd.model == "paper" or hyd.aspect_ratio != self.aspect_ratio:
                raise ValueError("hydrodynamics must be 'sbt' or 'rft' at this swimmer's aspect ratio "
                                 f"{self.aspect_ratio:g} (its γ and units use the slender-body η⊥)")
            c = limit_cycle(alpha0, self.gamma, hydrodynamics=hyd, **kw)
        else:
            c = limit_cycle(alpha0, self.gamma, drag_ratio=self.drag_ratio, **kw)
        _, alpha_dot = c.stroke(np.linspace(0.0, TWO_PI, 512))
        stroke_speed = self.speed(float(np.max(np.abs(alpha_dot))))
        # Scaled directly, not through to_si: a cycle that did not converge has NaN figures.
        speed = c.mean_speed * self.scale("speed")
        si = {
            "dx": c.dx * self.scale("length"),
            "dy": c.dy * self.scale("length"),
            "mean_speed": speed,
            "mean_power": c.mean_power * self.scale("power"),
            "work": c.work * self.scale("energy"),
            "period": self.period,
            "efficiency": c.efficiency,
            "reynolds": self.reynolds(abs(speed)) if math.isfinite(speed) else math.nan,
            "reynolds_stroke": self.reynolds(stroke_speed),
        }
        return c, si


def physical(mu, length, radius, mass, g, offset, frequency, density: float = 1000.0) -> Physical:
    """The swimmer of `Physical` from SI inputs: viscosity μ [Pa s], link length L [m], link
    radius R [m], buoyant-arm mass m [kg], gravity g [m/s²], centre-of-buoyancy offset l [m],
    angular stroke frequency σ [rad/s]; fluid density ρ [kg/m³] for Reynolds numbers.

    γ = m g l / (η⊥ L³ σ) with the slender-body η⊥ = 4πμ/(ln(L/R) + 1/2), and the drag ratio
    η∥/η⊥ with η∥ = 2πμ/(ln(L/R) - 1/2). Example (glycerol, a 1 cm swimmer):

        >>> p = physical(mu=1.0, length=0.01, radius=1e-4, mass=1e-5, g=9.81, offset=1e-3, frequency=0.1)
        >>> round(p.gamma, 4), round(p.drag_ratio, 4)
        (0.3985, 0.6218)
    """
    return Physical(mu, length, radius, mass, g, offset, frequency, density)


def _times(value, factor: float):
    arr = reals("value", value)
    with np.errstate(over="ignore"):
        out = arr * factor
    if not np.all(np.isfinite(out)):
        raise ValueError(f"value must give a finite SI value, got {value!r} × {factor:g} beyond the float range")
    return float(out) if arr.ndim == 0 else out
