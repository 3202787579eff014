"""twolink: the buoyant two-link swimmer at low Reynolds number.

Burton, Hatton, Choset & Hosoi, "Two-link swimming using buoyant orientation", Physics of
Fluids 22, 091703 (2010). The model and its convention: MODEL.md. The numerical core
(model, Dormand-Prince integrator, limit cycles, parallel sweeps) is Rust (`twolink._core`).
"""

from ._core import __version__
from .cycle import STATUS, LimitCycle, limit_cycle
from .strokes import Fourier, Sinusoid, Stroke

__all__ = [
    "__version__",
    "STATUS",
    "LimitCycle",
    "limit_cycle",
    "Stroke",
    "Sinusoid",
    "Fourier",
]
