"""The paper's figures and more, drawn with matplotlib (imported only here).

- `efficiency_map(m)`: Fig. 4, efficiency contours over the mean-speed colour map.
- `connection(gamma=1.0)`: Fig. 2, connection fields, their curls and C_θ.
- `limit_cycles(gamma=1/6, alpha0=...)`: Fig. 3, exact cycles against linearised ellipses.
- `swimmer(cycle, n=8)`: the two links drawn along the path; `animate(cycle, path)`: a GIF.
- `gait(cycle_or_result)`: a cycle's (α, θ) loop over the curl colour maps; for an
  `OptimizeResult`, also the swimmer's path against the best sinusoid's.
"""

from importlib import import_module

_WHERE = {
    "efficiency_map": "fig4",
    "connection": "geometry",
    "limit_cycles": "geometry",
    "swimmer": "drawing",
    "animate": "drawing",
    "gait": "gaits",
}

__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        return getattr(import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return __all__
