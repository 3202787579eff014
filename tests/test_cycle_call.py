"""The fast path of `twolink.limit_cycle` (plain floats and ints in range) gives what the full
checks give, and every field of LimitCycle is set."""

import dataclasses

import numpy as np
import pytest

import twolink
from twolink import cycle


def _values(c):
    return {f.name: getattr(c, f.name) for f in dataclasses.fields(c)}


@pytest.mark.parametrize("samples", [0, 5])
def test_fast_and_checked_paths_agree(samples):
    fast = twolink.limit_cycle(2.0, 0.5, rtol=1e-8, atol=1e-10, samples=samples)
    # numpy scalars and ints miss the fast test and take the full checks.
    slow = twolink.limit_cycle(np.float64(2.0), np.float64(0.5), rtol=np.float64(1e-8), atol=1e-10,
                               samples=np.int64(samples), drag_ratio=np.float32(0.5))
    assert set(_values(fast)) == cycle._FIELDS and fast.__dict__.keys() == cycle._FIELDS
    for k, v in _values(fast).items():
        w = getattr(slow, k)
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(v, w)
        else:
            assert v == w or (v != v and w != w), k
    assert fast.stroke == twolink.Sinusoid(2.0) and fast.converged
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.theta0 = 0.0
    assert dataclasses.replace(fast, status=1).status == 1


@pytest.mark.parametrize("kw, name", [(dict(gamma=float("nan")), "gamma"), (dict(rtol=1.0), "rtol"),
                                      (dict(atol=0.0), "atol"), (dict(samples=-1), "samples"),
                                      (dict(max_periods=1), "max_periods"), (dict(alpha0=7.0), "alpha0"),
                                      (dict(drag_ratio=2.0), "drag_ratio"), (dict(integrator="rk4"), "integrator")])
def test_bad_plain_values_are_named(kw, name):
    args = dict(alpha0=1.0, gamma=1.0) | kw
    with pytest.raises(ValueError, match=name):
        twolink.limit_cycle(args.pop("alpha0"), args.pop("gamma"), **args)
