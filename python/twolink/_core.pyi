"""Typed stub of the compiled core `twolink._core` (rust/bindings.rs)."""

from typing import Any, Callable, TypeVar, overload

import numpy as np
import numpy.typing as npt

__version__: str
#: The core's defaults and valid ranges, written once in Rust (rtol, atol, their ranges,
#: max_periods, gamma_range, drag_ratio_range, alpha0_min, max_harmonics, ...).
DEFAULTS: dict[str, Any]

_F = npt.NDArray[np.float64]
_T = TypeVar("_T")

@overload
def limit_cycle(
    stroke_kind: str,
    stroke_coeffs: list[float],
    gamma: float,
    drag_ratio: float,
    kinematics_name: str,
    rtol: float,
    atol: float,
    samples: int,
    theta_guess: float | None,
    max_periods: int,
    integrator_name: str = "auto",
    stroke: object | None = None,
    result_type: None = None,
) -> dict[str, Any]: ...
@overload
def limit_cycle(
    stroke_kind: str,
    stroke_coeffs: list[float],
    gamma: float,
    drag_ratio: float,
    kinematics_name: str,
    rtol: float,
    atol: float,
    samples: int,
    theta_guess: float | None,
    max_periods: int,
    integrator_name: str,
    stroke: object | None,
    result_type: type[_T],
) -> _T: ...
def map_points(
    alpha0: npt.ArrayLike,  # any float64-convertible 1-D array (unaligned, strided, other byte order)
    gamma: npt.ArrayLike,
    family_kind: str,
    family_coeffs: list[float],
    *,
    drag_ratio: float,
    kinematics_name: str,
    rtol: float,
    atol: float,
    max_periods: int,
    threads: int | None = None,
    chunk: int = 16,
    on_chunk: Callable[[int, dict[str, Any]], object] | None = None,
    on_progress: Callable[[int], object] | None = None,
    integrator_name: str = "auto",
) -> dict[str, Any]: ...  # float64 figures, int64 periods/nfev, int8 status/integrator, int32 message_code, messages
class LentCores:
    """``with LentCores(n):`` lends n of this process's cores to the block's work: sweeps
    running meanwhile leave them free, computing on at most max(1, cores - n) of their
    workers at once."""

    def __init__(self, cores: int) -> None: ...
    def __enter__(self) -> LentCores: ...
    def __exit__(self, kind: object, value: object, traceback: object) -> bool: ...
    @staticmethod
    def now() -> int: ...  # how many cores this process has lent now

def trajectory(
    stroke_kind: str,
    stroke_coeffs: list[float],
    gamma: float,
    theta0: float,
    times: _F,
    *,
    drag_ratio: float,
    kinematics_name: str,
    rtol: float,
    atol: float,
) -> dict[str, _F]: ...
def connection(alpha: _F, theta: _F, frame: str, drag_ratio: float) -> tuple[_F, _F]: ...
def curl(alpha: _F, theta: _F, drag_ratio: float) -> tuple[_F, _F]: ...
def buoyant_rotation(alpha: _F, theta: _F, gamma: float, drag_ratio: float) -> _F: ...
def coefficients(alpha: _F, drag_ratio: float, kinematics_name: str) -> dict[str, _F]: ...
def velocities(
    alpha: _F, theta: _F, alpha_dot: _F, gamma: float, drag_ratio: float, kinematics_name: str
) -> dict[str, _F]: ...
def rft_velocity(alpha: float, theta: float, alpha_dot: float, gamma: float, drag_ratio: float) -> tuple[float, float, float]: ...
def stroke_eval(stroke_kind: str, stroke_coeffs: list[float], t: _F) -> tuple[_F, _F]: ...
def stroke_range(stroke_kind: str, stroke_coeffs: list[float]) -> tuple[float, float]: ...
def trig_extremes(c0: float, a: npt.ArrayLike, b: npt.ArrayLike) -> tuple[float, float, float, float]: ...  # min, t_min, max, t_max
def critical_times(a: npt.ArrayLike, b: npt.ArrayLike) -> _F: ...
def linearised_theta(t: npt.ArrayLike, alpha0: npt.ArrayLike, gamma: npt.ArrayLike) -> _F: ...
def stroke_outside(stroke_kind: str, stroke_coeffs: list[float], lo: float, hi: float) -> float: ...

# twolink.hydrodynamics (rust/hydro_bindings.rs)
def hydro_resistance(alpha: _F, aspect_ratio: float, model_name: str, theta: float = ..., level: int | None = ...) -> _F: ...
def hydro_table(aspect_ratio: float, model_name: str, on_progress: Callable[[int], object] | None = None) -> bool: ...
def hydro_table_parts(aspect_ratio: float, model_name: str) -> tuple[int, list[list[float]], float]: ...
def hydro_register(aspect_ratio: float, model_name: str, version: int, series: list[list[float]], tow: float) -> None: ...
def hydro_coefficients(alpha: _F, aspect_ratio: float, model_name: str) -> dict[str, _F]: ...
def hydro_info(aspect_ratio: float, model_name: str) -> tuple[float, float, float, float]: ...
def hydro_valid_min(aspect_ratio: float, model_name: str) -> float: ...
def hydro_table_version() -> int: ...
def hydro_is_registered(aspect_ratio: float, model_name: str) -> bool: ...
