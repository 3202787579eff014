"""twolink: the buoyant two-link swimmer at low Reynolds number.

Burton, Hatton, Choset & Hosoi, "Two-link swimming using buoyant orientation", Physics of
Fluids 22, 091703 (2010). The model and its convention: docs/model.md. The numerical core
(model, Dormand-Prince integrator, limit cycles, parallel sweeps) is Rust (`twolink._core`).

Public API (submodules are imported on first use, so `import twolink` stays light):
limit_cycle, LimitCycle, Stroke, Sinusoid, Fourier, efficiency_map, EfficiencyMap, sweep, Sweep,
open_sweep, limit_cycles,
connection, curl, buoyant_rotation, linearized, geometry, physical, Physical, optimize_stroke,
optimize_design, plot (figures), units (the module of physical), Hydrodynamics and hydrodynamics (slender-body
theory with the links' interactions).

    >>> import twolink
    >>> c = twolink.limit_cycle(2.0, 0.3)         # α(t) = α0/2 (1 + sin t) at γ = 0.3
    >>> c.converged, round(100 * c.efficiency, 3)  # E in percent
    (True, 0.314)
    >>> m = twolink.efficiency_map([1.0, 2.0, 3.0], [0.1, 0.3, 1.0], progress=False)
    >>> m.shape, bool(m.converged.all()), m.best("efficiency")[1:]   # (value, α0, γ) of the best
    ((3, 3), True, (2.0, 0.3))
"""

from importlib import import_module

from ._core import __version__
from .cycle import STATUS, LimitCycle, limit_cycle
from .strokes import Fourier, Sinusoid, Stroke

_LAZY = {
    "efficiency_map": ("maps", "efficiency_map"),
    "EfficiencyMap": ("maps", "EfficiencyMap"),
    "sweep": ("sweeps", "sweep"),
    "open_sweep": ("sweeps", "open_sweep"),
    "limit_cycles": ("sweeps", "limit_cycles"),
    "Sweep": ("sweeps", "Sweep"),
    "connection": ("fields", "connection"),
    "curl": ("fields", "curl"),
    "buoyant_rotation": ("fields", "buoyant_rotation"),
    "physical": ("units", "physical"),
    "Physical": ("units", "Physical"),
    "optimize_stroke": ("optimize", "optimize_stroke"),
    "optimize_design": ("optimize", "optimize_design"),
    "Hydrodynamics": ("hydrodynamics", "Hydrodynamics"),
    "hydrodynamics": ("hydrodynamics", None),
    "linearized": ("linearized", None),
    "geometry": ("geometry", None),
    "plot": ("plot", None),
}

__all__ = ["__version__", "STATUS", "LimitCycle", "limit_cycle", "Stroke", "Sinusoid", "Fourier", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        module, attr = _LAZY[name]
        m = import_module(f"{__name__}.{module}")
        return m if attr is None else getattr(m, attr)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return __all__
