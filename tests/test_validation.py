"""One validation layer (issue 11): every public Python function refuses bad input with a
ValueError or TypeError that names the argument and says what is allowed, in one wording
("NAME must be ALLOWED, got VALUE"); Python and numpy scalars, 0-d arrays included, are
accepted as numbers. One test per finding of the issue."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twolink
from twolink import Fourier, Sinusoid, _validate, linearized

TAU = 2 * math.pi


# --- the layer itself -------------------------------------------------------------------------

@pytest.mark.parametrize("value", [2, 2.0, np.float64(2), np.float32(2), np.int64(2), np.int8(2), np.uint16(2),
                                   np.array(2.0), np.array(2), np.array(2, dtype=np.float32)])
def test_python_and_numpy_scalars_and_0d_arrays_are_numbers(value):
    assert _validate.real("x", value) == 2.0 and type(_validate.real("x", value)) is float
    assert twolink.limit_cycle(value, value).converged
    assert Sinusoid(value).alpha0 == 2.0


@pytest.mark.parametrize("value", [3, np.int64(3), np.uint8(3), np.array(3), np.array(3, dtype=np.int16)])
def test_integer_arguments_take_numpy_integers_and_0d_arrays(value):
    assert _validate.integer("samples", value) == 3 and type(_validate.integer("samples", value)) is int
    for bad, exc in ((3.0, TypeError), (np.array(3.0), TypeError), (True, TypeError), (np.array([3]), TypeError),
                     (2 ** 80, ValueError)):
        with pytest.raises(exc, match="^samples must be an integer"):
            _validate.integer("samples", bad, lo=0, hi=10)


@pytest.mark.parametrize("value, exc", [
    (True, TypeError), (np.bool_(False), TypeError), (1 + 0j, TypeError), (np.complex128(1), TypeError),
    ("1.0", TypeError), (b"1", TypeError), (None, TypeError), ([1.0], TypeError), (np.array([1.0]), TypeError),
    (object(), TypeError), (math.nan, ValueError), (math.inf, ValueError), (-math.inf, ValueError),
    (np.float32("nan"), ValueError), (np.array(math.inf), ValueError),
    (10 ** 400, ValueError), (-(10 ** 400), ValueError),
])
def test_refused_scalars_name_the_argument(value, exc):
    with pytest.raises(exc, match=r"^gamma must be a finite real number > 0, got "):
        _validate.positive("gamma", value)


def test_one_wording_for_every_check():
    cases = [
        (lambda: twolink.limit_cycle(2.0, math.nan), "gamma must be a finite real number in [1e-06, 1000], got nan"),
        (lambda: twolink.limit_cycle(2.0, 1.0, drag_ratio=2), "drag_ratio must be a finite real number in [0.001, 1], got 2"),
        (lambda: twolink.limit_cycle(7.0, 1.0), "alpha0 must be a finite real number in [0.0001, 2π), got 7"),
        (lambda: twolink.limit_cycle(2.0, 1.0, samples=-1), "samples must be an integer in [0, 10000000], got -1"),
        (lambda: twolink.limit_cycle(2.0, 1.0, kinematics="x"), "kinematics must be one of 'closed_form', 'rft', got 'x'"),
        (lambda: linearized.theta([0.0, math.inf], 1.0, 1.0), "t must be finite real numbers, got inf at index 1"),
    ]
    for call, message in cases:
        with pytest.raises((ValueError, TypeError)) as info:
            call()
        assert str(info.value) == message


def test_no_doubled_finite_in_messages():
    # Was "gamma must be finite finite and > 0, got nan".
    with pytest.raises(ValueError) as info:
        twolink.limit_cycle(2.0, math.nan)
    assert "finite finite" not in str(info.value)


@pytest.mark.parametrize("x, shown", [(-3e-9, "-3e-09"), (TAU, "2π"), (1e-300, "1e-300"), (0.5, "0.5"),
                                      (10 ** 30, "10000000… (31 digits)"), (123456789, "123456789"),
                                      (5e-324, "5e-324"), (1e300, "1e+300"), (1.0000001e20, "1.0000001e+20")])
def test_values_and_ranges_are_printed_sensibly(x, shown):
    assert _validate._number(x) == shown
    assert _validate.interval(0.0, TAU) == "in (0, 2π)"
    assert _validate.interval(0.0, 1.0, hi_open=False) == "in (0, 1]"


def test_huge_integers_are_a_value_error_not_an_overflow():
    # Was OverflowError ("int too large to convert to float") for every scalar argument.
    for call in (lambda: twolink.limit_cycle(10 ** 309, 1.0), lambda: twolink.limit_cycle(2.0, 10 ** 309),
                 lambda: twolink.limit_cycle(2.0, 1.0, rtol=10 ** 400), lambda: twolink.curl(10 ** 400, 0.0),
                 lambda: linearized.area(2.0, -(10 ** 400)), lambda: Fourier(10 ** 400, [0.1], [0.1]),
                 lambda: twolink.physical(10 ** 400, 0.01, 1e-4, 1e-5, 9.81, 1e-3, 0.1),
                 lambda: twolink.limit_cycle(2.0, 1.0, samples=2 ** 80),
                 lambda: twolink.limit_cycle(2.0, 1.0, theta_guess=10 ** 400)):
        with pytest.raises(ValueError):
            call()


# --- silently accepted before -----------------------------------------------------------------

@pytest.mark.parametrize("t, exc", [(None, TypeError), (math.nan, ValueError), ("1.0", TypeError),
                                    (True, TypeError), (1j, TypeError)])
def test_linearized_theta_and_alpha_refuse_bad_times(t, exc):
    with pytest.raises(exc, match="^t must be"):
        linearized.theta(t, 2, 0.3)
    with pytest.raises(exc, match="^t must be"):
        linearized.alpha(t, 2)


def test_stroke_refuses_non_finite_times():
    for t in (math.inf, [0.0, math.nan], None, "0"):
        with pytest.raises((ValueError, TypeError), match="^t must be"):
            Sinusoid(2)(t)
    a, ad = Sinusoid(2)(0.0)
    assert type(a) is float and a == 1.0 and ad == 1.0


def test_to_si_refuses_none_and_strings():
    p = twolink.physical(1.0, 0.01, 1e-4, 1e-5, 9.81, 1e-3, 0.1)
    for bad, exc in ((None, TypeError), ("1", TypeError), (math.nan, ValueError), (True, TypeError)):
        with pytest.raises(exc, match="^value must be"):
            p.to_si("speed", bad)
    with pytest.raises(TypeError, match="^quantity must be one of"):
        p.to_si(np.array(["speed"]), 1.0)


def test_fourier_coefficients_are_real_numbers():
    with pytest.raises(TypeError, match="^a must be"):
        Fourier(2, "0.5", [0.1])
    with pytest.raises(TypeError, match="^b must be"):
        Fourier(2, [0.1], [0.1 + 0.2j])  # was: the imaginary part silently dropped
    with pytest.raises(TypeError, match="^c0 must be"):
        Fourier(2 + 0j, [0.1], [0.1])
    with pytest.raises(ValueError, match=r"^a must be a number or a 1-D sequence .* shape \(2, 1\)"):
        Fourier(2, np.ones((2, 1)), [0.1, 0.1])
    with pytest.raises(ValueError, match="^a must be"):
        Fourier(2, [0.1, math.nan], [0.1, 0.1])
    s = Fourier(np.float32(2), np.array([0.1]), (np.int64(0),))
    assert s.a == (pytest.approx(0.1),) and s.b == (0.0,)


def test_trajectory_refuses_bool_and_out_of_period_times():
    c = twolink.limit_cycle(2.0, 0.3)
    with pytest.raises(TypeError, match="^t must be"):
        c.trajectory(True)
    with pytest.raises(ValueError, match=r"^t must be finite real numbers in \[0, 2π\]"):
        c.trajectory([0.0, 7.0])
    assert c.trajectory(np.array(1.0))["theta"].shape == (1,)


@pytest.mark.parametrize("name", ["kinematics", "integrator"])
def test_array_valued_names_are_a_type_error(name):
    # Was numpy's "truth value of an array ... is ambiguous".
    with pytest.raises(TypeError, match=f"^{name} must be one of"):
        twolink.limit_cycle(2.0, 1.0, **{name: np.array(["rft", "rft"])})
    with pytest.raises(TypeError, match=f"^{name} must be one of"):
        twolink.limit_cycle(2.0, 1.0, **{name: None})


def test_frame_must_be_a_name():
    with pytest.raises(TypeError, match="^frame must be one of 'rotation', 'hinge'"):
        twolink.connection(1.0, 0.0, frame=np.array(["hinge"]))


def test_plot_efficiency_map_refuses_what_is_not_a_map():
    pytest.importorskip("matplotlib")
    from twolink.plot import efficiency_map

    with pytest.raises(TypeError, match="^m must be a twolink.EfficiencyMap"):
        efficiency_map(None)  # was AttributeError


def test_physical_extremes_are_a_value_error():
    # length=1e300 overflowed L³ (OverflowError).
    with pytest.raises(ValueError, match="gamma"):
        twolink.physical(1.0, 1e300, 1e290, 1e-5, 9.81, 1e-3, 0.1)
    p = twolink.physical(1.0, 1e110, 1e100, 1e100, 9.81, 1e-3, 0.1)  # γ fits, L³ does not
    with pytest.raises(ValueError, match="power"):
        p.scale("power")


def test_physical_density_positional_as_documented():
    # README: twolink.physical(mu, length, radius, mass, g, offset, frequency, density=1000).
    p = twolink.physical(1.0, 0.01, 1e-4, 1e-5, 9.81, 1e-3, 0.1, 1260.0)
    assert p.density == 1260.0
    assert twolink.physical(1.0, 0.01, 1e-4, 1e-5, 9.81, 1e-3, 0.1, density=1260.0) == p


def test_physical_reynolds_speed_is_checked():
    p = twolink.physical(1.0, 0.01, 1e-4, 1e-5, 9.81, 1e-3, 0.1)
    for bad, exc in ((-1.0, ValueError), (None, None), ("1", TypeError), (math.nan, ValueError)):
        if exc is None:
            assert p.reynolds(bad) > 0
            continue
        with pytest.raises(exc, match="^speed must be"):
            p.reynolds(bad)


def test_stokes_tolerances_are_checked():
    c = twolink.limit_cycle(2.0, 0.3)
    for kw, exc in (({"rtol": 0.0}, ValueError), ({"rtol": 0.5}, ValueError), ({"atol": -1.0}, ValueError),
                    ({"atol": "1"}, TypeError), ({"nodes": 1}, ValueError), ({"nodes": 2.5}, TypeError)):
        with pytest.raises(exc, match=f"^{next(iter(kw))} must be"):
            c.stokes_displacement(**kw)


def test_theta_guess_is_checked_here_and_shown_short():
    """|theta_guess| <= 1e4 (the core's DEFAULTS) is checked before the core, whose message
    printed 1e300 with 301 digits."""
    for bad, shown in ((1e300, "1e+300"), (-1e4 - 1, "-10001"), (math.inf, "inf")):
        with pytest.raises(ValueError) as info:
            twolink.limit_cycle(2.0, 0.3, theta_guess=bad)
        assert str(info.value) == f"theta_guess must be a finite real number in [-10000, 10000], got {shown}"
    with pytest.raises(TypeError, match="theta_guess must be"):
        twolink.limit_cycle(2.0, 0.3, theta_guess="1")
    twolink.limit_cycle(2.0, 0.3, theta_guess=-1e4)  # the bound itself is accepted


@pytest.mark.parametrize("value, exc, says", [
    ([], ValueError, "got 0 numbers"),  # was IndexError
    ([1.0, 2.0], ValueError, "got 2 numbers"),  # was "a and b must have the same length"
    (5.0, ValueError, "got an array of shape ()"),  # was "object of type 'float' has no len()"
    (None, TypeError, "got None (NoneType)"),
    ([[3.0, 0.0, 1.0]], ValueError, "got an array of shape (1, 3)"),
    ([3.0, math.nan, 1.0], ValueError, "got nan at index 1"),
])
def test_fourier_from_coefficients_names_its_argument(value, exc, says):
    with pytest.raises(exc) as info:
        Fourier.from_coefficients(value)
    assert str(info.value).startswith("coefficients must be a 1-D sequence of 2K + 1 finite real numbers "
                                      "(c0, a_1..a_K, b_1..b_K)") and str(info.value).endswith(says), str(info.value)
    assert Fourier.from_coefficients((3, 0, 1)) == Fourier(3.0, [0.0], [1.0])


@pytest.mark.parametrize("value, exc", [("x", TypeError), (None, TypeError), ([0.1], TypeError), (math.nan, ValueError),
                                        (-0.1, ValueError), (1.5, ValueError), (True, TypeError)])
def test_peaks_min_fraction_is_a_fraction(value, exc):
    m = twolink.efficiency_map([1.0, 2.0, 3.0], [0.2, 0.3], progress=False)
    with pytest.raises(exc, match=r"min_fraction must be a finite real number in \[0, 1\], got "):
        m.peaks(min_fraction=value)  # nan returned [] silently, the others raised numpy's TypeErrors
    assert m.peaks(0) == m.peaks(0.0) and m.peaks(np.float32(1.0)) == m.peaks(1)
