"""The fast path of `twolink.limit_cycle` (plain floats and ints in range) gives what the full
checks give, and every field of LimitCycle is set."""

import dataclasses

import numpy as np
import pytest

import twolink
from twolink import cycle


def _values(c):
    return {f.name: getattr(c, f.name) for f in dataclasses.fields(c)}


def _assert_stored_or_default(c):
    """Every field is in the instance's __dict__, or left out at its class-level default."""
    stored = c.__dict__.keys()
    assert stored | cycle._AT_DEFAULT.keys() == cycle._FIELDS
    for k in cycle._FIELDS - stored:
        assert getattr(c, k) is cycle._AT_DEFAULT[k], k


@pytest.mark.parametrize("samples", [0, 5])
def test_fast_and_checked_paths_agree(samples):
    fast = twolink.limit_cycle(2.0, 0.5, rtol=1e-8, atol=1e-10, samples=samples)
    # numpy scalars and ints miss the fast test and take the full checks.
    slow = twolink.limit_cycle(np.float64(2.0), np.float64(0.5), rtol=np.float64(1e-8), atol=1e-10,
                               samples=np.int64(samples), drag_ratio=np.float32(0.5))
    assert set(_values(fast)) == cycle._FIELDS
    _assert_stored_or_default(fast)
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


def test_fields_left_at_their_defaults():
    import pickle
    from twolink import _core

    c = twolink.limit_cycle(2.0, 0.5)
    # Converged, no samples, RFT: the core stores neither the samples nor the last iterate
    # nor the validity flags; they read as the class's defaults.
    assert {"t", "power", "last_iterate", "hydrodynamics_valid"}.isdisjoint(c.__dict__)
    assert c.t.size == 0 and not c.t.flags.writeable and c.last_iterate is None and c.hydrodynamics_valid
    # Asked for, or there to report, they are stored.
    s = twolink.limit_cycle(2.0, 0.5, samples=7)
    assert s.__dict__["t"].shape == (7,) and s.power.shape == (7,)
    f = twolink.limit_cycle(2.0, 1e-5, integrator="dopri5", max_periods=2)
    assert not f.converged and sorted(f.__dict__["last_iterate"]) == ["dx", "dy", "efficiency", "theta0"]
    for x in (c, s, f):
        _assert_stored_or_default(x)
        y = pickle.loads(pickle.dumps(x))
        for k, v in _values(x).items():
            w = getattr(y, k)
            if isinstance(v, np.ndarray):
                np.testing.assert_array_equal(v, w)
            elif k != "stroke":
                assert v == w or (v != v and w != w), k
        r = dataclasses.replace(x, status=x.status)
        assert r.__dict__.keys() == cycle._FIELDS
    # The core's plain dict (no result type) is the complete record.
    d = _core.limit_cycle("sinusoid", [2.0], 0.5, 0.5, "closed_form", 1e-8, 1e-10, 0, None, 60)
    assert d.keys() == cycle._FIELDS
    assert d["t"].size == 0 and d["last_iterate"] is None and d["hydrodynamics_valid"] is True
