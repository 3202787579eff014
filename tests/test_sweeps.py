"""N-D sweeps (issue 16): every point equals its `limit_cycle`, dimensions in the order given,
Fourier families, memory per point, scattered points, and Zarr stores (equal to memory,
interrupted and resumed bitwise, damaged chunks detected and recomputed or refused)."""

import math
import concurrent.futures as cf
import json
import os

import numpy as np
import pytest

import twolink
from twolink import _store, sweeps

from test_maps import MAP_POINTS

A0 = np.linspace(0.5, 6.0, 4)
G = np.geomspace(0.1, 10.0, 3)
D = np.array([0.3, 0.5, 1.0])
COLUMNS = ("theta0", "residual", "dx", "dy", "mean_speed", "mean_power", "efficiency", "floquet", "floquet_exponent",
           "periods", "nfev", "status", "integrator_used")


def same(x, y):
    x, y = np.asarray(x), np.asarray(y)
    if x.dtype.kind == "f":
        return x.shape == y.shape and np.array_equal(x.view(np.int64), y.astype(np.float64).view(np.int64))
    return x.shape == y.shape and np.array_equal(x, y)


def assert_point(s, index, cycle):
    for k in COLUMNS:
        want = getattr(cycle, k.removesuffix("_used"))
        if k == "integrator_used":
            want = ("dopri5", "collocation").index(want)
        assert same(getattr(s, k)[index], want), (k, index)
    assert s.message[index] == cycle.message


@pytest.fixture(scope="module")
def cube():
    return twolink.sweep(alpha0=A0, gamma=G, drag_ratio=D, progress=False)


def test_every_point_equals_its_limit_cycle(cube):
    assert cube.dims == ("alpha0", "gamma", "drag_ratio") and cube.shape == (4, 3, 3)
    for i, j, k in np.ndindex(cube.shape):
        assert_point(cube, (i, j, k), twolink.limit_cycle(A0[i], G[j], drag_ratio=D[k]))


def test_dimensions_follow_the_order_given(cube):
    s = twolink.sweep(drag_ratio=D, gamma=G, alpha0=A0, progress=False)
    assert s.dims == ("drag_ratio", "gamma", "alpha0")
    for k in COLUMNS:
        assert same(getattr(s, k), getattr(cube, k).transpose(2, 1, 0)), k
    ds = s.to_xarray()
    assert ds["efficiency"].dims == ("drag_ratio", "gamma", "alpha0")
    assert json.loads(ds.attrs["messages"])[0] == ""


def test_efficiency_map_is_the_2d_case():
    s = twolink.sweep(alpha0=A0, gamma=G, progress=False)
    m = twolink.efficiency_map(A0, G, progress=False)
    for k in COLUMNS:
        assert same(getattr(s, k), getattr(m, k.removesuffix("_used"))), k
    assert (s.message == m.message).all()


def test_other_arguments_as_axes():
    s = twolink.sweep(alpha0=2.0, gamma=G, rtol=[1e-9, 1e-7], integrator=["dopri5", "collocation"],
                      kinematics=["closed_form", "rft"], max_periods=[2, 60], progress=False)
    assert s.dims == ("gamma", "rtol", "integrator", "kinematics", "max_periods") and s.shape == (3, 2, 2, 2, 2)
    for idx in [(0, 0, 0, 0, 0), (2, 1, 1, 1, 1), (1, 0, 1, 1, 0)]:
        c = twolink.limit_cycle(2.0, G[idx[0]], rtol=[1e-9, 1e-7][idx[1]], integrator=["dopri5", "collocation"][idx[2]],
                                kinematics=["closed_form", "rft"][idx[3]], max_periods=[2, 60][idx[4]])
        assert_point(s, idx, c)
    assert not s.converged[:, :, 0, :, 0].all() and len(s.messages) >= 2  # 2 periods: not found, with a message
    for idx in zip(*np.nonzero(~s.converged)):
        c = twolink.limit_cycle(2.0, G[idx[0]], rtol=[1e-9, 1e-7][idx[1]], integrator=["dopri5", "collocation"][idx[2]],
                                kinematics=["closed_form", "rft"][idx[3]], max_periods=[2, 60][idx[4]])
        assert_point(s, idx, c)


def test_fourier_families():
    # A coefficient as an axis; the shape scaled to largest angle alpha0 at each point.
    b2 = np.array([0.0, 0.15, 0.3])
    s = twolink.sweep(alpha0=[2.0, 3.0], gamma=0.3, stroke="fourier", c0=1.5, b1=1.0, b2=b2, progress=False)
    assert s.dims == ("alpha0", "b2")
    for i, a0 in enumerate([2.0, 3.0]):
        for j, v in enumerate(b2):
            hi = twolink.Fourier(1.5, [0.0, 0.0], [1.0, v]).range()[1]
            k = a0 / hi
            assert_point(s, (i, j), twolink.limit_cycle(twolink.Fourier(1.5 * k, [0.0, 0.0], [1.0 * k, v * k]), 0.3))
    # Without alpha0 the coefficients are the stroke itself.
    a1 = np.array([-0.2, 0.0, 0.4])
    s = twolink.sweep(gamma=[0.3, 1.0], stroke="fourier", c0=2.0, a1=a1, b1=1.0, progress=False)
    for i, g in enumerate([0.3, 1.0]):
        for j, v in enumerate(a1):
            assert_point(s, (i, j), twolink.limit_cycle(twolink.Fourier(2.0, [v], [1.0]), g))
    # A Fourier object as the shape, as efficiency_map takes it.
    shape = twolink.Fourier(1.0, [0.2], [0.8])
    s = twolink.sweep(alpha0=A0, gamma=G, stroke=shape, progress=False)
    m = twolink.efficiency_map(A0, G, stroke=shape, progress=False)
    assert same(s.efficiency, m.efficiency) and same(s.status, m.status)


def test_memory_per_point_and_quantities(cube):
    assert cube.nbytes / cube.status.size <= 150  # all nine floats, counters, status, message code
    s = twolink.sweep(alpha0=A0, gamma=G, quantities=["efficiency", "mean_speed"], progress=False)
    assert set(s.data) == {"efficiency", "mean_speed", "periods", "nfev", "status", "integrator_used", "message_code"}
    assert s.nbytes / s.status.size <= 40
    with pytest.raises(AttributeError, match="no column 'dx'"):
        s.dx
    assert same(s.efficiency, cube.efficiency[:, :, 1])


def test_executor_and_threads_give_the_same(cube):
    with cf.ThreadPoolExecutor(2) as ex:
        s = twolink.sweep(alpha0=A0, gamma=G, drag_ratio=D, progress=False, executor=ex, chunk=5, threads=1)
    for k in COLUMNS:
        assert same(getattr(s, k), getattr(cube, k)), k
    assert (s.message == cube.message).all()


def test_limit_cycles_at_scattered_points():
    a = np.array([[1.0], [2.0], [3.0]])
    g = np.array([0.2, 1.0])
    s = twolink.limit_cycles(a, g, drag_ratio=0.4)
    assert s.shape == (3, 2) and same(s.alpha0, np.broadcast_to(a, (3, 2)))
    for i, j in np.ndindex(3, 2):
        assert_point(s, (i, j), twolink.limit_cycle(a[i, 0], g[j], drag_ratio=0.4))
    assert twolink.limit_cycles([2.0, 1.0, 2.0], 0.5).shape == (3,)  # any order, repeats allowed
    with pytest.raises(ValueError, match="broadcast"):
        twolink.limit_cycles([1.0, 2.0], [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"alpha0 must be .*2π\).*got nan"):
        twolink.limit_cycles([1.0, np.nan], 0.3)
    with pytest.raises(TypeError, match="unexpected argument 'samples'"):
        twolink.limit_cycles(1.0, 0.3, samples=3)


def test_scattered_points_have_a_repr_and_check_the_executor():
    """The dims dim_0, ... of `limit_cycles` have no coordinates: repr once raised KeyError
    'dim_0', and a wrong executor an AttributeError from deep in the engine."""
    assert repr(twolink.limit_cycles([1.0, 2.0], [0.3, 0.4])) == "Sweep(dim_0: 2; 2 of 2 converged)"
    assert repr(twolink.limit_cycles([[1.0], [2.0]], [0.3, 0.4, 0.5])).startswith("Sweep(dim_0: 2, dim_1: 3;")
    for call in (lambda: twolink.limit_cycles([1.0, 2.0], [0.3, 0.4], executor=1),
                 lambda: twolink.sweep(alpha0=A0, gamma=G, executor=1, progress=False),
                 lambda: twolink.efficiency_map(A0, G, executor=1, progress=False)):
        with pytest.raises(TypeError, match=r"executor must be a concurrent.futures.Executor or None, got 1"):
            call()


@pytest.mark.parametrize("kw, exc, match", [
    (dict(alpha0=A0), TypeError, "needs gamma"),
    (dict(gamma=G), TypeError, "needs alpha0"),
    (dict(alpha0=A0, gamma=G, speed=1), TypeError, "unexpected argument 'speed'"),
    (dict(alpha0=A0, gamma=G, b1=1), TypeError, "need stroke='fourier'"),
    (dict(alpha0=A0[::-1], gamma=G), ValueError, "alpha0 must be strictly increasing"),
    (dict(alpha0=A0, gamma=[[1.0]]), ValueError, "gamma must be a scalar or a non-empty 1-D array"),
    (dict(alpha0=A0, gamma=[]), ValueError, "gamma must be a scalar or a non-empty 1-D array"),
    (dict(alpha0=A0, gamma=G, drag_ratio=[0.5, 1.5]), ValueError, r"drag_ratio must be .*, got 1.5"),
    (dict(alpha0=A0, gamma=G, integrator=["dopri5", "dopri5"]), ValueError, "distinct"),
    (dict(alpha0=A0, gamma=G, stroke="fourier", c0=0.0, b1=1.0), ValueError, "within"),
    (dict(alpha0=A0, gamma=G, quantities=["speed"]), ValueError, "quantities must be"),
    (dict(alpha0=A0, gamma=G, stroke=3), TypeError, "stroke must be"),
    (dict(alpha0=A0, gamma=G, chunk=0), ValueError, "chunk must be"),
])
def test_bad_arguments_are_refused(kw, exc, match):
    with pytest.raises(exc, match=match):
        twolink.sweep(progress=False, **kw)


def test_bad_aspect_ratios_are_refused_up_front():
    # Every L/R is checked against the model's range, with the argument named (the first value
    # alone was, by float(): 'abc', None and [] gave bare float/IndexError messages).
    for value, exc, match in (("abc", TypeError, "aspect_ratio must be a finite real number or a 1-D axis"),
                              (None, TypeError, "aspect_ratio must be"), (True, TypeError, "aspect_ratio must be"),
                              ([], ValueError, "aspect_ratio must be a scalar or a non-empty 1-D array"),
                              ([20.0, 5.0], ValueError, r"aspect_ratio must be in \[10, 1e6\] for model 'sbt'"),
                              ([[20.0]], ValueError, "aspect_ratio must be a value or a 1-D axis")):
        with pytest.raises(exc, match=match):
            twolink.sweep(alpha0=2.0, gamma=0.3, hydrodynamics="sbt", aspect_ratio=value, progress=False)
    with pytest.raises(TypeError, match="hydrodynamics must be"):
        twolink.sweep(alpha0=2.0, gamma=0.3, hydrodynamics=np.array("sbt"), aspect_ratio=20.0, progress=False)
    with pytest.raises(ValueError, match="hydrodynamics must be one of 'sbt', 'rft', 'paper', got 'stokes'"):
        twolink.sweep(alpha0=2.0, gamma=0.3, hydrodynamics="stokes", aspect_ratio=20.0, progress=False)


def test_a_slice_keeps_the_model_and_its_flags():
    # A slice of a sweep under a model is the map under it: same figures, drag ratio,
    # kinematics and per-point flags (it had RFT's settings and no flags, and a slice of an
    # in-memory Sweep raised AttributeError).
    import warnings
    from twolink.hydrodynamics import Hydrodynamics, HydrodynamicsWarning
    from twolink.sweeps import slice_map
    a0, g, h = np.array([1.0, 3.0, 5.9]), np.array([0.3, 1.0]), Hydrodynamics(20.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HydrodynamicsWarning)
        for stroke, kw in ((twolink.Fourier(3.0, [0.0], [1.0]), dict(stroke="fourier", c0=3.0, a1=0.0, b1=[0.5, 1.0])),
                           (None, {})):
            ref = twolink.efficiency_map(a0, g, stroke=stroke, hydrodynamics=h, progress=False)
            s = twolink.sweep(alpha0=a0, gamma=g, hydrodynamics=h, progress=False, **kw)
            m = slice_map(s, b1=1.0) if kw else slice_map(s)
            for k in ("drag_ratio", "kinematics", "hydrodynamics", "stroke"):
                assert m.settings[k] == ref.settings[k], k
            assert same(m.efficiency, ref.efficiency)
            assert np.array_equal(m.hydrodynamics_valid, ref.hydrodynamics_valid)
    assert not slice_map(twolink.sweep(alpha0=a0, gamma=g, progress=False)).settings.get("hydrodynamics")
    with pytest.warns(HydrodynamicsWarning):
        f = twolink.sweep(alpha0=a0, gamma=g, stroke="fourier", c0=3.0, a1=0.0, b1=[0.5, 1.0], hydrodynamics=h,
                          progress=False)
    flags = slice_map(f, b1=1.0).hydrodynamics_valid[:, 0]
    assert flags.tolist() == [False, True, False]
    for bad, exc in ((math.nan, ValueError), ("abc", TypeError)):
        with pytest.raises(exc, match="b1 must be a finite real number"):
            slice_map(f, b1=bad)
    with pytest.raises(ValueError, match="cannot select gamma: alpha0 and gamma are the map's own axes"):
        slice_map(f, b1=1.0, gamma=1.0)
    for source in ("store.zarr", None, ref):
        with pytest.raises(TypeError, match="source must be a twolink Sweep or a dataset from twolink.open_sweep"):
            slice_map(source)


def test_a_sweep_warns_and_flags_each_point_as_its_limit_cycle():
    import warnings
    from twolink.hydrodynamics import Hydrodynamics, HydrodynamicsWarning
    a0, b1, ratios = [1.0, 3.0, 5.9], [0.5, 1.0], [20.0, 100.0]
    with pytest.warns(HydrodynamicsWarning, match="points have strokes that spend up to"):
        s = twolink.sweep(alpha0=a0, gamma=[0.3, 1.0], stroke="fourier", c0=3.0, a1=0.0, b1=b1,
                          hydrodynamics="sbt", aspect_ratio=ratios, progress=False)
    assert s.hydrodynamics_outside.shape == s.shape == (3, 2, 2, 2)
    for i, a in enumerate(a0):
        for k, b in enumerate(b1):
            for m, r in enumerate(ratios):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", HydrodynamicsWarning)
                    c = twolink.limit_cycle(twolink.Fourier(3.0, [0.0], [b]).scaled(a / (3.0 + b)), 1.0,
                                            hydrodynamics=Hydrodynamics(r))
                assert (s.hydrodynamics_outside[i, :, k, m] == c.hydrodynamics_outside).all()
                assert (s.hydrodynamics_valid[i, :, k, m] == c.hydrodynamics_valid).all()
    assert s.hydrodynamics_valid.any() and not s.hydrodynamics_valid.all()
    assert twolink.sweep(alpha0=a0, gamma=0.3, progress=False).hydrodynamics_valid.all()


# --------------------------------------------------------------------------------------------
# Zarr stores

zarr = pytest.importorskip("zarr")


class Counting:
    """Counts the points computed; raises KeyboardInterrupt (as Ctrl-C does) at a call."""

    def __init__(self, interrupt_at=None):
        self.points, self.calls, self.interrupt_at = 0, 0, interrupt_at

    def __call__(self, alpha0, gamma, *args, **kw):
        self.calls += 1
        if self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        self.points += len(alpha0)
        return MAP_POINTS(alpha0, gamma, *args, **kw)


def assert_store_equals(ds, s):
    assert tuple(ds["efficiency"].dims) == s.dims
    for k in COLUMNS + ("message_code",):
        assert same(ds[k].values, getattr(s, k)), k
    msgs = json.loads(ds.attrs["messages"])
    assert (np.array(msgs, dtype=object)[ds["message_code"].values] == s.message).all()


def test_store_equals_memory(cube, tmp_path):
    ds = twolink.sweep(alpha0=A0, gamma=G, drag_ratio=D, progress=False, store=tmp_path / "s.zarr", chunk=5)
    assert_store_equals(ds, cube)
    assert_store_equals(twolink.open_sweep(tmp_path / "s.zarr"), cube)
    assert ds["efficiency"].chunks is not None  # lazy (dask)
    # From an executor too (the client writes what the workers send back).
    with cf.ThreadPoolExecutor(2) as ex:
        ds = twolink.sweep(alpha0=A0, gamma=G, drag_ratio=D, progress=False, store=tmp_path / "e.zarr", chunk=4,
                           executor=ex, threads=1)
    assert_store_equals(ds, cube)


def test_store_interrupted_then_resumed_equals_uninterrupted(cube, tmp_path, monkeypatch):
    path = tmp_path / "s.zarr"
    kw = dict(alpha0=A0, gamma=G, drag_ratio=D, progress=False, store=path, chunk=6)  # layout (drag_ratio, alpha0, gamma): chunks of 1 x 2 x 3
    monkeypatch.setattr(sweeps._core, "map_points", Counting(interrupt_at=5))
    with pytest.raises(KeyboardInterrupt):
        twolink.sweep(**kw)
    with pytest.raises(ValueError, match=r"not complete \(4 of 6 chunks\)"):
        twolink.open_sweep(path)
    count = Counting()
    monkeypatch.setattr(sweeps._core, "map_points", count)
    ds = twolink.sweep(**kw)
    assert count.points == cube.status.size - 4 * 6  # only the chunks not there
    monkeypatch.undo()
    assert_store_equals(ds, cube)
    with pytest.raises(ValueError, match="other arguments"):
        twolink.sweep(**dict(kw, rtol=1e-9))


def _chunk_file(path, name, index=(0, 0, 0)):
    return path / name / "c" / "/".join(map(str, index))


def test_damaged_chunk_is_detected_refused_and_recomputed(cube, tmp_path, monkeypatch):
    path = tmp_path / "s.zarr"
    kw = dict(alpha0=A0, gamma=G, drag_ratio=D, progress=False, store=path, chunk=6)
    twolink.sweep(**kw)
    f = _chunk_file(path, "efficiency", (1, 1, 0))
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0x40
    f.write_bytes(bytes(data))
    ds = twolink.open_sweep(path)  # lazy: refused when read, never numbers
    with pytest.raises(ValueError, match="checksum"):
        ds["efficiency"].values
    _chunk_file(path, "status", (2, 0, 0)).unlink()  # a file gone would read as the fill value
    with pytest.raises(ValueError, match="1 chunk file.* of status are missing"):
        twolink.open_sweep(path)
    count = Counting()
    monkeypatch.setattr(sweeps._core, "map_points", count)
    ds = twolink.sweep(**kw)  # resume: both chunks recomputed, the others kept
    assert count.points == 12
    monkeypatch.undo()
    assert_store_equals(ds, cube)


def test_a_chunk_of_failed_points_is_stored_and_opens(tmp_path):
    # zarr skips writing a chunk equal to its fill value: a chunk whose every point failed (all
    # NaN) had no file, so the finished store counted it missing, and never opened.
    kw = dict(alpha0=[6.28], gamma=[0.1], integrator="dopri5", max_periods=2, progress=False)
    mem = twolink.sweep(**kw)
    assert not mem.converged.any()
    ds = twolink.sweep(**kw, store=tmp_path / "s.zarr")
    assert np.isnan(ds["efficiency"].values).all() and (ds["status"].values == mem.status).all()
    msgs = json.loads(ds.attrs["messages"])
    assert msgs[int(ds["message_code"].values[0, 0])] == mem.message[0, 0] != ""


def test_a_lost_chunk_file_of_a_float_column_is_recomputed(cube, tmp_path, monkeypatch):
    # A deleted efficiency chunk read back as NaN fill and counted as done: the store said
    # "run again" and running again recomputed nothing.
    path = tmp_path / "s.zarr"
    kw = dict(alpha0=A0, gamma=G, drag_ratio=D, progress=False, store=path, chunk=6)
    twolink.sweep(**kw)
    _chunk_file(path, "efficiency", (1, 1, 0)).unlink()
    with pytest.raises(ValueError, match="1 chunk file.* of efficiency are missing"):
        twolink.open_sweep(path)
    count = Counting()
    monkeypatch.setattr(sweeps._core, "map_points", count)
    ds = twolink.sweep(**kw)
    assert count.points == 6
    monkeypatch.undo()
    assert_store_equals(ds, cube)


def test_writers_of_one_store_share_its_message_table(tmp_path):
    # Each writer kept its own table and overwrote the store's: chunks written by one carried
    # codes into a table the other replaced, so points showed another point's message.
    from twolink._engine import MessageTable

    path = tmp_path / "s.zarr"
    kw = dict(alpha0=A0, gamma=G, drag_ratio=D, progress=False, store=path, chunk=6)
    monkey = pytest.MonkeyPatch()
    monkey.setattr(sweeps._core, "map_points", Counting(interrupt_at=1))
    with pytest.raises(KeyboardInterrupt):
        twolink.sweep(**kw)  # the store, created, with no chunk done
    monkey.undo()
    root = _store._open(path, mode="r+")
    floats = [k for k in root.array_keys() if root[k].dtype == np.float64 and root[k].ndim == 3]
    chunks = _store._Chunks(root["status"].shape, root["status"].chunks)
    one = _store._StoreSink(root, path, chunks, floats, MessageTable(root.attrs["messages"]))
    two = _store._StoreSink(_store._open(path, mode="r+"), path, chunks, floats, MessageTable(root.attrs["messages"]))

    class Unit:
        def __init__(self, c):
            self.index = np.arange(*chunks.range(c))

    def cols(unit, text):
        n = unit.index.size
        out = {k: np.full(n, 0.25) for k in floats}
        out.update(periods=np.ones(n, dtype=np.int64), nfev=np.ones(n, dtype=np.int64),
                   status=np.zeros(n, dtype=np.int8), integrator=np.zeros(n, dtype=np.int8),
                   message=[f"{text} {i}" for i in unit.index])
        return out

    want = {}
    for c in range(chunks.count):  # the two writers take turns, each with messages of its own
        sink, text = (one, "first") if c % 2 else (two, "second")
        u = Unit(c)
        sink.put(u, cols(u, text))
        want.update({int(i): f"{text} {i}" for i in u.index})
    # The lock is beside the store, not in it, where zarr warned of it on every open
    # ("Object at .messages.lock is not recognized as a component of a Zarr hierarchy").
    assert not (path / ".messages.lock").exists() and _store.lock_path(path).parent == tmp_path.resolve()
    assert _store.lock_path(path) == _store.lock_path(tmp_path / "." / "s.zarr")
    import warnings
    import xarray as xr
    with warnings.catch_warnings():
        warnings.filterwarnings("error", "Object at .* is not recognized")
        ds = _store.open_store(path)  # complete
        xr.open_zarr(path, consolidated=False).close()
    msgs = np.array(json.loads(ds.attrs["messages"]), dtype=object)
    got = msgs[_store._open(path)["message_code"][...].ravel()]  # in the layout's order, as the flat index
    assert list(got) == [want[i] for i in range(len(got))]


def test_a_store_below_a_file_is_refused_by_name(tmp_path):
    (tmp_path / "afile").write_text("")
    with pytest.raises(ValueError, match="store must be in a directory, got .*, but .*afile' is a file"):
        twolink.sweep(alpha0=[1.0, 2.0], gamma=0.3, store=tmp_path / "afile" / "x.zarr", progress=False)
    with pytest.raises(ValueError, match="store must be a directory path, got .*, which is a file"):
        twolink.sweep(alpha0=[1.0, 2.0], gamma=0.3, store=tmp_path / "afile", progress=False)


def test_store_with_named_and_integer_axes(tmp_path):
    kw = dict(alpha0=[1.0, 2.0], gamma=[0.3, 1.0], integrator=["dopri5", "collocation"], max_periods=[30, 60],
              progress=False)
    ds = twolink.sweep(**kw, store=tmp_path / "s.zarr", chunk=3)
    s = twolink.sweep(**kw)
    assert_store_equals(ds, s)
    assert list(ds["integrator"].values) == ["dopri5", "collocation"] and list(ds["max_periods"].values) == [30, 60]
    assert (ds["integrator_used"].sel(integrator="collocation").values == 1).all()
    m = sweeps.slice_map(ds, integrator="collocation", max_periods=60)
    assert same(m.efficiency, s.efficiency[:, :, 1, 1]) and m.settings["integrator"] == "collocation"


def test_store_refuses_other_directories(tmp_path):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("mine")
    with pytest.raises(ValueError, match="not a twolink sweep store"):
        twolink.sweep(alpha0=A0, gamma=G, progress=False, store=tmp_path / "notes")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        twolink.open_sweep(tmp_path / "nothing.zarr")
    zarr.open_group(str(tmp_path / "other.zarr"), mode="w")
    with pytest.raises(ValueError, match="not a twolink sweep store"):
        twolink.open_sweep(tmp_path / "other.zarr")


def test_chunk_shapes_are_contiguous():
    for shape, target in [((10, 200, 200), 4096), ((3, 4, 3), 5), ((7,), 3), ((2, 3), 100), ((5, 1, 9), 4)]:
        ch = _store._Chunks(shape, _store.chunk_shape(shape, target))
        covered = np.zeros(int(np.prod(shape)), dtype=int)
        for c in range(ch.count):
            lo, hi = ch.range(c)
            sub = np.zeros(shape, dtype=bool)
            sub[ch.region(c)] = True
            assert np.array_equal(np.flatnonzero(sub.ravel()), np.arange(lo, hi))
            covered[lo:hi] += 1
            assert hi - lo <= max(target, shape[-1])
        assert (covered == 1).all()


KILL_SCRIPT = """
import sys
import numpy as np
import twolink
twolink.sweep(alpha0=np.linspace(0.5, 6.0, 12), gamma=np.geomspace(0.1, 10.0, 12), drag_ratio=[0.4, 0.6],
              rtol=1e-10, integrator="dopri5", threads=1, progress=False, store=sys.argv[1], chunk=12)
print("finished")
"""


def test_store_of_a_killed_process_resumes_bitwise(tmp_path, monkeypatch):
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    path = tmp_path / "s.zarr"
    script = tmp_path / "run.py"
    script.write_text(KILL_SCRIPT)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(Path(twolink.__file__).parents[1]),
                                                                     os.environ.get("PYTHONPATH")])))
    proc = subprocess.Popen([sys.executable, str(script), str(path)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline, done = time.monotonic() + 60, 0
        while time.monotonic() < deadline and proc.poll() is None and done == 0:
            if (path / "zarr.json").exists():
                done = int(zarr.open_group(str(path), mode="r")["chunk_done"][:].sum())
            time.sleep(0.02)
        assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.communicate()}"
        os.kill(proc.pid, signal.SIGKILL)  # mid-chunk, most likely: that chunk is not flagged
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    flags = zarr.open_group(str(path), mode="r")["chunk_done"][:]
    assert 0 < flags.sum() < flags.size
    kw = dict(alpha0=np.linspace(0.5, 6.0, 12), gamma=np.geomspace(0.1, 10.0, 12), drag_ratio=[0.4, 0.6],
              rtol=1e-10, integrator="dopri5", progress=False)
    count = Counting()
    monkeypatch.setattr(sweeps._core, "map_points", count)
    ds = twolink.sweep(**kw, store=path, chunk=12)
    monkeypatch.undo()
    assert count.points == 12 * (flags.size - flags.sum())
    assert_store_equals(ds, twolink.sweep(**kw))


def test_store_with_a_killed_writers_temporary_file_opens(tmp_path):
    """zarr writes each chunk through a "<chunk>.<uuid>.partial" beside it: one left by a writer
    killed mid-write is not a chunk, so the finished store still opens (and reads the same)."""
    kw = dict(alpha0=np.linspace(0.5, 3.0, 4), gamma=np.geomspace(0.2, 2.0, 3), progress=False)
    path = tmp_path / "s.zarr"
    twolink.sweep(**kw, store=path)
    chunk = next(p for p in (path / "dx" / "c").rglob("*") if p.is_file())
    chunk.with_name(chunk.name + ".0123456789abcdef.partial").write_bytes(b"half a chunk")
    assert_store_equals(twolink.open_sweep(path), twolink.sweep(**kw))


def test_aspect_ratio_as_an_axis():
    from twolink.hydrodynamics import Hydrodynamics, HydrodynamicsWarning

    ratios = [20.0, 100.0]
    with pytest.warns(HydrodynamicsWarning, match="4 of 4 points"):
        s = twolink.sweep(alpha0=[2.0, 3.0], aspect_ratio=ratios, gamma=0.5, hydrodynamics="sbt", progress=False)
    assert s.dims == ("alpha0", "aspect_ratio")
    for i, a0 in enumerate([2.0, 3.0]):
        for j, r in enumerate(ratios):
            with pytest.warns(HydrodynamicsWarning):  # α reaches 0: the arms touch, outside SBT's range
                c = twolink.limit_cycle(a0, 0.5, hydrodynamics=Hydrodynamics(r))
            assert_point(s, (i, j), c)
    with pytest.warns(HydrodynamicsWarning):
        h = twolink.sweep(alpha0=[2.0, 3.0], gamma=0.5, hydrodynamics=Hydrodynamics(100.0), progress=False)
    assert same(h.efficiency, s.efficiency[:, 1])
    with pytest.raises(TypeError, match="drag_ratio is set by hydrodynamics"):
        twolink.sweep(alpha0=2.0, gamma=[0.5], hydrodynamics="sbt", aspect_ratio=20.0, drag_ratio=0.4)
    with pytest.raises(TypeError, match="aspect_ratio needs hydrodynamics"):
        twolink.sweep(alpha0=2.0, gamma=[0.5], aspect_ratio=20.0)


def test_flags_stay_within_the_memory_of_the_axes_they_depend_on(capsys, tmp_path, monkeypatch):
    # A store sweep under a model runs in bounded memory: the flags are computed over alpha0,
    # the aspect ratio and the stroke's coefficients, not per point (a 10⁹-point grid allocated
    # 7.5 GiB before any chunk was written).
    from twolink.sweeps import _grid
    grid = _grid(dict(alpha0=np.linspace(0.5, 6.0, 1000), gamma=np.geomspace(0.1, 10, 1000),
                      rtol=np.geomspace(1e-10, 1e-6, 1000), hydrodynamics="sbt", aspect_ratio=100.0))
    compact = grid.outside_compact()
    assert compact.size == 1000 and grid.size == 10**9
    view = grid.outside()
    assert view.shape == (1000, 1000, 1000) and not view.flags.writeable and view.base is not None
    # progress=False silences the tables the sweep builds; scattered points have no model.
    monkeypatch.setenv("TWOLINK_CACHE_DIR", str(tmp_path))
    import warnings
    from twolink.hydrodynamics import HydrodynamicsWarning
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HydrodynamicsWarning)
        twolink.sweep(alpha0=[1.0, 2.0], gamma=0.3, hydrodynamics="sbt", aspect_ratio=27.5, progress=False)
    assert capsys.readouterr().err == ""
    assert twolink.limit_cycles([1.0, 2.0], 0.3).hydrodynamics_valid.tolist() == [True, True]


def test_a_slice_saves_and_loads_as_a_map(tmp_path):
    import warnings
    from twolink.hydrodynamics import HydrodynamicsWarning
    from twolink.sweeps import slice_map
    a0, g = [1.0, 3.0, 5.0], [0.3, 1.0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HydrodynamicsWarning)
        cases = [(twolink.sweep(alpha0=a0, gamma=g, drag_ratio=[0.3, 0.5], progress=False), dict(drag_ratio=0.3)),
                 (twolink.sweep(alpha0=a0, gamma=g, hydrodynamics="sbt", aspect_ratio=[20.0, 100.0], progress=False),
                  dict(aspect_ratio=100.0)),
                 (twolink.sweep(alpha0=a0, gamma=g, stroke="fourier", c0=3.0, b1=[0.5, 1.0], progress=False),
                  dict(b1=1.0)),
                 (twolink.sweep(alpha0=a0, gamma=g, kinematics=["closed_form", "rft"], progress=False),
                  dict(kinematics="rft"))]
    for s, sel in cases:
        m = slice_map(s, **sel)
        back = twolink.EfficiencyMap.load(m.save(tmp_path / "slice.npz"))
        assert back.settings == m.settings and back.settings["selection"] == sel
        assert same(back.efficiency, m.efficiency)
        assert np.array_equal(back.hydrodynamics_valid, m.hydrodynamics_valid)


def test_a_slice_of_a_sweep_keeping_some_quantities_saves_and_loads(tmp_path):
    """The columns a sweep did not keep are NaN at its converged points: the slice records the
    quantities kept (settings["quantities"]) and `load` checks the finiteness of those only (it
    refused the file), while a figure in a column not kept is still refused."""
    from twolink.sweeps import slice_map
    from twolink._checkpoint import atomic_savez, read_npz
    for source in (twolink.sweep(alpha0=[1.0, 2.0], gamma=[0.3, 0.5], quantities=["efficiency"], progress=False),
                   twolink.sweep(alpha0=[1.0, 2.0], gamma=[0.3, 0.5], quantities=["efficiency"], progress=False,
                                 store=tmp_path / "q.zarr")):
        m = slice_map(source)
        assert m.settings["quantities"] == ["efficiency"] and np.isnan(m.dx).all() and m.converged.all()
        back = twolink.EfficiencyMap.load(m.save(tmp_path / "slice.npz"))
        assert back.settings == m.settings and same(back.efficiency, m.efficiency) and np.isnan(back.dx).all()
    assert "quantities" not in slice_map(twolink.sweep(alpha0=[1.0, 2.0], gamma=[0.3, 0.5], progress=False)).settings
    d = read_npz(tmp_path / "slice.npz", "map file")
    d.pop("sha256", None)
    d["dx"] = np.zeros_like(d["dx"])
    atomic_savez(tmp_path / "edited.npz", d)
    with pytest.raises(ValueError, match="not kept"):
        twolink.EfficiencyMap.load(tmp_path / "edited.npz")
    d = read_npz(tmp_path / "slice.npz", "map file")
    d.pop("sha256", None)
    d["settings"] = np.array(json.dumps({**json.loads(str(d["settings"])), "quantities": ["speed"]}))
    atomic_savez(tmp_path / "edited.npz", d)
    with pytest.raises(ValueError, match="quantities"):
        twolink.EfficiencyMap.load(tmp_path / "edited.npz")


def test_a_stores_settings_edited_by_hand_are_refused(tmp_path):
    # The settings a store records are its arguments: dropped or altered, the store is refused
    # (a store whose model was dropped read back as RFT's, with no points flagged).
    import json
    import shutil
    import warnings
    from twolink.hydrodynamics import HydrodynamicsWarning
    store = tmp_path / "h.zarr"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HydrodynamicsWarning)
        twolink.sweep(alpha0=[1.0, 3.0, 5.0], gamma=[0.3, 1.0], hydrodynamics="sbt", aspect_ratio=[20.0, 100.0],
                      progress=False, store=store)
    assert twolink.open_sweep(store)["efficiency"].shape == (3, 2, 2)

    def edited(change):
        copy = tmp_path / "edited.zarr"
        shutil.rmtree(copy, ignore_errors=True)
        shutil.copytree(store, copy)
        meta = json.loads((copy / "zarr.json").read_text())
        settings = json.loads(meta["attributes"]["settings"])
        change(settings["arguments"])
        meta["attributes"]["settings"] = json.dumps(settings, sort_keys=True)
        (copy / "zarr.json").write_text(json.dumps(meta))
        return copy

    for change in (lambda a: a.__setitem__("hydrodynamics", None), lambda a: a.__setitem__("hydrodynamics", "rft9"),
                   lambda a: a["coords"]["aspect_ratio"].__setitem__("values", [5.0, 100.0]),
                   lambda a: a["scalars"].__setitem__("drag_ratio", 0.3)):
        with pytest.raises(ValueError, match="edited.zarr does not record a sweep this twolink makes"):
            twolink.open_sweep(edited(change))


def test_an_edited_coordinate_is_refused(tmp_path):
    # Written through zarr (its checksum valid), it relabelled the data: points computed at
    # drag ratio 0.5 read as 0.9, on opening and on resuming.
    import zarr
    path = tmp_path / "s.zarr"
    kw = dict(alpha0=A0, gamma=G, drag_ratio=[0.3, 0.5], store=path, progress=False)
    twolink.sweep(**kw)
    zarr.open_group(str(path), mode="r+")["drag_ratio"][:] = [0.3, 0.9]
    with pytest.raises(ValueError, match="its coordinate drag_ratio is not the one its settings record"):
        twolink.open_sweep(path)
    with pytest.raises(ValueError, match="its coordinate drag_ratio is not the one its settings record"):
        twolink.sweep(**kw)
