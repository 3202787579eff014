"""Efficiency maps (issue 3): values against the per-point API, coordinates, threads,
checkpoints (interrupt and resume), executors (Dask), saving, and the Fig. 4 features."""

import concurrent.futures as cf
import multiprocessing
import dataclasses
import os
import re
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import twolink
from _files import resave
from twolink import _core
from twolink import maps

A0 = np.linspace(0.5, 6.0, 6)
G = np.geomspace(0.1, 10.0, 5)
MAP_POINTS = twolink._core.map_points  # the real one, before any monkeypatching
FIELDS = ("efficiency", "mean_speed", "dx", "dy", "theta0", "mean_power", "floquet", "residual",
          "periods", "nfev", "status", "message")


def assert_same(m1, m2):
    """Bit-for-bit equality of two maps (NaN equal to NaN)."""
    assert np.array_equal(m1.alpha0, m2.alpha0) and np.array_equal(m1.gamma, m2.gamma)
    for k in FIELDS:
        x, y = getattr(m1, k), getattr(m2, k)
        assert x.shape == y.shape == m1.shape, k
        assert x.dtype == y.dtype, k
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.int64), y.view(np.int64)), k
        else:
            assert (x == y).all(), k
    assert m1.settings == m2.settings


@pytest.fixture(scope="module")
def small():
    return twolink.efficiency_map(A0, G, progress=False)


class Counting:
    """Wraps `_core.map_points` to count the points actually computed; can raise
    KeyboardInterrupt (as Ctrl-C does) after some chunks were handed back."""

    def __init__(self, interrupt_after=None):
        self.real = MAP_POINTS
        self.points = 0
        self.interrupt_after = interrupt_after

    def __call__(self, alpha0, gamma, *args, on_chunk=None, **kw):
        self.points += alpha0.size
        if self.interrupt_after is None or on_chunk is None:
            return self.real(alpha0, gamma, *args, on_chunk=on_chunk, **kw)
        seen = [0]

        def chunk(start, cols):
            on_chunk(start, cols)
            seen[0] += 1
            if seen[0] == self.interrupt_after:
                raise KeyboardInterrupt
        return self.real(alpha0, gamma, *args, on_chunk=chunk, **kw)


# --------------------------------------------------------------------------------------------
# Values


def test_values_equal_limit_cycle(small):
    m = small
    assert m.shape == (6, 5)
    for i, a in enumerate(A0):
        for j, g in enumerate(G):
            c = twolink.limit_cycle(a, g)
            for k in FIELDS:
                assert getattr(m, k)[i, j] == getattr(c, k), (k, a, g)
            assert m.converged[i, j] == c.converged


def test_points_that_do_not_converge_are_kept():
    # Whether a point converges is the core's business; the map keeps every point with the
    # status and message that limit_cycle gives, converged or not.
    a, g = np.array([1.0, 3.0]), np.array([0.3, 100.0])
    m = twolink.efficiency_map(a, g, progress=False)
    assert m.shape == (2, 2) and m.message.dtype == object
    for i in range(2):
        for j in range(2):
            c = twolink.limit_cycle(a[i], g[j])
            assert (m.status[i, j], m.message[i, j], m.converged[i, j]) == (c.status, c.message, c.converged)
            assert m.efficiency[i, j] == c.efficiency or (np.isnan(m.efficiency[i, j]) and np.isnan(c.efficiency))


def test_fourier_shape_is_scaled_to_alpha0():
    shape = twolink.Fourier(1.0, [0.2, 0.0], [0.8, 0.1])
    a, g = np.array([1.0, 2.5]), np.array([0.2, 1.0])
    m = twolink.efficiency_map(a, g, stroke=shape, progress=False)
    hi = shape.range()[1]
    for i in range(2):
        for j in range(2):
            c = twolink.limit_cycle(shape.scaled(a[i] / hi), g[j])
            assert m.efficiency[i, j] == c.efficiency and m.theta0[i, j] == c.theta0
    assert m.settings["stroke"] == {"kind": "fourier", "c0": 1.0, "a": [0.2, 0.0], "b": [0.8, 0.1]}
    # the sinusoid as a shape is the paper's family
    assert_same(twolink.efficiency_map(a, g, stroke=twolink.Sinusoid(1.0), progress=False),
                twolink.efficiency_map(a, g, progress=False))


def test_threads_and_chunks_do_not_change_results(small):
    one = twolink.efficiency_map(A0, G, threads=1, tile=1, progress=False)
    two = twolink.efficiency_map(A0, G, threads=2, tile=7, progress=False)
    assert_same(one, two)
    assert_same(one, small)


def test_lent_cores_change_no_result(small):
    """A sweep while cores are lent (`twolink map` lends one to its figure's warm-up) gives the
    same bits (that it computes on fewer workers at once is tested in Rust, sweep.rs); the loans
    add up and each ends with its block, even by an error."""
    assert _core.LentCores.now() == 0
    with _core.LentCores(1):
        with _core.LentCores(2):
            assert _core.LentCores.now() == 3
        assert _core.LentCores.now() == 1
        lent = twolink.efficiency_map(A0, G, threads=2, tile=7, progress=False)
    assert _core.LentCores.now() == 0
    assert_same(lent, small)
    with pytest.raises(RuntimeError, match="inside"), _core.LentCores(64):
        assert _core.LentCores.now() == 64
        raise RuntimeError("inside")
    assert _core.LentCores.now() == 0


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")
def test_a_forked_child_lends_no_core_of_its_parent():
    """The parent's loan, made before the fork, is not the child's: the child starts with none
    lent, and its own loans come and go as the parent's do."""
    with _core.LentCores(1):
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: report and leave at once
            try:
                seen = [_core.LentCores.now()]
                with _core.LentCores(1):
                    seen.append(_core.LentCores.now())
                seen.append(_core.LentCores.now())
                os.write(write, repr(seen).encode())
            finally:
                os._exit(0)
        os.close(write)
        with os.fdopen(read) as f:
            seen = f.read()
        os.waitpid(pid, 0)
        assert _core.LentCores.now() == 1
    assert seen == "[0, 1, 0]"


@pytest.mark.parametrize("cores, exc", [(0, ValueError), (-1, ValueError), (1.5, TypeError), ("1", TypeError)])
def test_lent_cores_are_counted(cores, exc):
    with pytest.raises(exc, match="cores"):
        _core.LentCores(cores)


def test_other_settings_are_passed_on():
    m = twolink.efficiency_map([2.0], [0.5], drag_ratio=0.7, rtol=1e-6, atol=1e-9, progress=False)
    c = twolink.limit_cycle(2.0, 0.5, drag_ratio=0.7, rtol=1e-6, atol=1e-9)
    assert m.efficiency[0, 0] == c.efficiency and m.nfev[0, 0] == c.nfev
    assert {k: m.settings[k] for k in ("drag_ratio", "rtol", "atol")} == {"drag_ratio": 0.7, "rtol": 1e-6, "atol": 1e-9}
    assert m.settings["version"] == twolink.__version__


# --------------------------------------------------------------------------------------------
# Coordinates and arguments


def test_coordinates_lists_and_single_points():
    m = twolink.efficiency_map([1, 2, 3], (0.5,), progress=False)
    assert m.shape == (3, 1) and m.efficiency.shape == (3, 1) and m.alpha0.dtype == np.float64
    assert m.gamma.tolist() == [0.5]


@pytest.mark.parametrize("alpha0, gamma, exc, match", [
    ([], [0.5], ValueError, "alpha0 must not be empty"),
    ([1.0], np.array([]), ValueError, "gamma must not be empty"),
    ([[1.0, 2.0]], [0.5], ValueError, r"alpha0 must be 1-D, got shape \(1, 2\)"),
    (1.0, [0.5], ValueError, r"alpha0 must be 1-D.*\[value\]"),
    ([2.0, 1.0], [0.5], ValueError, "alpha0 must be strictly increasing"),
    ([1.0], [0.5, 0.2, 0.3], ValueError, "gamma must be strictly increasing"),
    ([1.0, 1.0], [0.5], ValueError, "alpha0 has a duplicate value 1 at indices 0 and 1"),
    ([1.0], [0.5, 0.5], ValueError, "gamma has a duplicate value"),
    ([0.0, 1.0], [0.5], ValueError, r"alpha0 must be finite real numbers in \[0.0001, 2π\), got 0 at index 0"),
    ([1.0, 2 * np.pi], [0.5], ValueError, r"alpha0 must be finite real numbers in \[0.0001, 2π\), got 2π at index 1"),
    ([1.0, np.nan], [0.5], ValueError, "alpha0 must be finite"),
    ([1.0], [0.0], ValueError, r"gamma must be finite real numbers in \[1e-06, 1000\], got 0 at index 0"),
    ([1.0], [0.1, np.inf], ValueError, r"gamma must be finite real numbers in \[1e-06, 1000\], got inf at index 1"),
    # The model's ranges, checked here (they were the core's, after a checkpoint was made).
    ([5e-5, 1.0], [0.5], ValueError, r"alpha0 must be finite real numbers in \[0.0001, 2π\), got 5e-05 at index 0"),
    ([1.0], [1e-8], ValueError, r"gamma must be finite real numbers in \[1e-06, 1000\], got 1e-08 at index 0"),
    ([1.0], [0.5, 1001.0], ValueError, r"gamma must be .*, got 1001 at index 1"),
    (["a"], [0.5], TypeError, "alpha0 must be a 1-D array of real numbers"),
    ([1.0], [True], TypeError, "gamma must be a 1-D array of real numbers"),
    ([1.0], [1j], TypeError, "gamma must be a 1-D array of real numbers"),
])
def test_bad_coordinates_are_refused(alpha0, gamma, exc, match):
    with pytest.raises(exc, match=match):
        twolink.efficiency_map(alpha0, gamma, progress=False)


@pytest.mark.parametrize("alpha0, gamma", [([2.0], [1e-8]), ([5e-5], [0.3]), ([2.0], [5e-324])])
def test_coordinates_out_of_the_model_are_refused_before_a_checkpoint_is_made(tmp_path, alpha0, gamma):
    for path in (tmp_path / "ck.npz", tmp_path / "ckdir"):
        with pytest.raises(ValueError, match=r"(alpha0|gamma) must be finite real numbers in") as info:
            twolink.efficiency_map(alpha0, gamma, progress=False, checkpoint=path)
        assert len(str(info.value)) < 100, str(info.value)  # 5e-324 was printed with ~330 digits
        assert not path.exists()


@pytest.mark.parametrize("kw, exc, match", [
    (dict(threads=0), ValueError, "threads"),
    (dict(threads=1.5), TypeError, "threads"),
    (dict(drag_ratio=1.5), ValueError, "drag_ratio"),
    (dict(rtol=0.0), ValueError, "rtol"),
    (dict(atol=-1.0), ValueError, "atol"),
    (dict(tile=0), ValueError, "tile"),
    (dict(stroke="sine"), TypeError, "stroke"),
    (dict(executor=object()), TypeError, "executor"),
    (dict(checkpoint=3.5), TypeError, "checkpoint"),
])
def test_bad_arguments_are_refused(kw, exc, match):
    with pytest.raises(exc, match=match):
        twolink.efficiency_map([1.0], [0.5], progress=False, **kw)


def test_progress_bar(capsys, monkeypatch):
    from twolink import _engine

    monkeypatch.setattr(_engine, "BAR_DELAY", 0.0)
    twolink.efficiency_map([1.0, 2.0], [0.5], progress=True)
    assert "2/2" in capsys.readouterr().err
    twolink.efficiency_map([1.0, 2.0], [0.5], progress=False)
    assert capsys.readouterr().err == ""


def test_progress_bar_appears_only_for_longer_work(capsys, monkeypatch):
    """As tqdm's delay: work quicker than BAR_DELAY shows no bar (and imports no tqdm); a bar
    that appears later shows the count reached, its rate from the points done here (not the
    ``initial`` ones resumed) and its elapsed time from the work's start."""
    import types

    from twolink import _engine

    clock = [100.0]
    monkeypatch.setattr(_engine, "time", types.SimpleNamespace(monotonic=lambda: clock[0]))
    b = _engine.bar(True, 10, 2, "work")
    b.update(3)
    assert b.n == 5 and b._shown is None
    clock[0] += _engine.BAR_DELAY
    b.update(1)
    shown = b._shown.format_dict
    assert (shown["n"], shown["initial"]) == (6, 2) and shown["elapsed"] >= _engine.BAR_DELAY
    b.update(4)
    b.close()
    assert b.n == 10 and "10/10" in capsys.readouterr().err
    # the rate: 500 points in the first BAR_DELAY (1000 a second), then 10 more in 0.12 s
    b = _engine.bar(True, 1000, 0, "work")
    b.update(400)
    clock[0] += _engine.BAR_DELAY
    b.update(100)
    time.sleep(0.12)
    b.update(10)
    assert b._shown.format_dict["rate"] < 1500  # not the 500 points as if done since it appeared
    b.close()
    capsys.readouterr()
    quick = _engine.bar(True, 10, 0, "work")
    quick.update(10)
    quick.close()
    assert capsys.readouterr().err == ""
    r = subprocess.run([sys.executable, "-c", "import sys, twolink; twolink.efficiency_map([1.0, 2.0], [0.5]); "
                        "print('tqdm' in sys.modules)"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.split() == ["False"] and r.stderr == "", r.stderr


def test_progress_bar_appears_while_an_executor_computes(capsys, monkeypatch):
    """With an executor, the bar appears while tiles are still being computed, not at the
    first tile's end."""
    import threading

    from twolink import _engine

    monkeypatch.setattr(_engine, "BAR_DELAY", 0.05)
    release = threading.Event()
    seen = []

    class Slow(cf.ThreadPoolExecutor):
        def submit(self, fn, *args, **kw):
            def late(*a, **k):
                release.wait(10)
                return fn(*a, **k)
            return super().submit(late, *args, **kw)

    original = _engine.Bar.update

    def update(self, k):
        original(self, k)
        if self._shown is not None and not release.is_set():
            seen.append(self.n)
            release.set()

    monkeypatch.setattr(_engine.Bar, "update", update)
    with Slow(1) as ex:
        twolink.efficiency_map([1.0, 2.0], [0.5], executor=ex, tile=1)
    assert seen == [0]  # it appeared with no tile finished
    assert "2/2" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# Saving


def test_save_load_round_trip(small, tmp_path):
    path = small.save(tmp_path / "m.npz")
    back = twolink.EfficiencyMap.load(path)
    assert_same(small, back)
    assert back.message.dtype == object and isinstance(back.message[0, 0], str)
    assert np.array_equal(back.converged, small.converged)
    assert not list(tmp_path.glob(".*.tmp"))


def test_load_refuses_other_files(small, tmp_path):
    data = (small.save(tmp_path / "m.npz")).read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="cut.npz is truncated or corrupt"):
        twolink.EfficiencyMap.load(tmp_path / "cut.npz")
    np.savez(tmp_path / "other.npz", x=np.arange(3))
    with pytest.raises(ValueError, match="other.npz is not a twolink efficiency map"):
        twolink.EfficiencyMap.load(tmp_path / "other.npz")


def test_a_damaged_compression_field_is_corrupt_by_name(small, tmp_path):
    # One byte: zipfile raised a bare NotImplementedError ("That compression method is not supported").
    import struct
    b = bytearray(small.save(tmp_path / "m.npz").read_bytes())
    c = b.find(b"PK\x01\x02")  # the first central-directory entry: its compression method
    b[c + 10:c + 12] = struct.pack("<H", 99)
    (tmp_path / "m.npz").write_bytes(bytes(b))
    with pytest.raises(ValueError, match="m.npz is truncated or corrupt"):
        twolink.EfficiencyMap.load(tmp_path / "m.npz")


def test_a_value_changed_since_it_was_written_is_refused(small, tmp_path):
    # np.savez recomputes zip's CRC, so an edited value loaded as if computed.
    d = dict(np.load(small.save(tmp_path / "m.npz")))
    d["efficiency"] = d["efficiency"].copy()
    d["efficiency"][0, 0] = 0.5
    np.savez(tmp_path / "edited.npz", **d)
    with pytest.raises(ValueError, match="edited.npz does not match its checksum"):
        twolink.EfficiencyMap.load(tmp_path / "edited.npz")
    ck = tmp_path / "run.npz"
    twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
    d = dict(np.load(ck))
    d["efficiency"] = d["efficiency"] * 2
    np.savez(ck, **d)
    with pytest.raises(ValueError, match="run.npz does not match its checksum"):
        twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
    # Nor does taking the checksum out pass (it used to, as a file from before checksums).
    d = dict(np.load(small.save(tmp_path / "m.npz")))
    del d["sha256"]
    d["efficiency"] = d["efficiency"] * 100
    np.savez(tmp_path / "bare.npz", **d)
    with pytest.raises(ValueError, match="bare.npz has no checksum"):
        twolink.EfficiencyMap.load(tmp_path / "bare.npz")
    d = dict(np.load(ck))
    del d["sha256"]
    np.savez(ck, **d)
    with pytest.raises(ValueError, match="run.npz has no checksum"):
        twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)


def test_figures_must_agree_with_the_status(small, tmp_path):
    # A converged point with a NaN figure, or a failed one with numbers, loaded (and best() gave NaN).
    d = dict(np.load(small.save(tmp_path / "m.npz")))
    i = np.argwhere(small.converged)[0]
    e = d["efficiency"].copy()
    e[tuple(i)] = np.nan
    resave(tmp_path / "bad.npz", {**d, "efficiency": e})
    with pytest.raises(ValueError, match="converged point .* not finite"):
        twolink.EfficiencyMap.load(tmp_path / "bad.npz")
    st = d["status"].copy()
    st[tuple(i)] = 1  # not converged, its figures left as they were
    resave(tmp_path / "bad.npz", {**d, "status": st})
    with pytest.raises(ValueError, match="not converged holds a figure"):
        twolink.EfficiencyMap.load(tmp_path / "bad.npz")


def test_a_hard_kills_old_temporaries_of_a_file_are_removed(small, tmp_path):
    import os
    import time
    old, new, other = (tmp_path / f".twolink-{n}.123.abcdef.tmp" for n in ("m.npz", "m.npz", "x.npz"))
    for f in (old, other):
        f.write_bytes(b"x" * 100)
        os.utime(f, (time.time() - 7200, time.time() - 7200))
    new = tmp_path / ".twolink-m.npz.456.abcdef.tmp"
    new.write_bytes(b"x")  # another writer's, perhaps: kept
    small.save(tmp_path / "m.npz")
    assert not old.exists() and new.exists() and other.exists()


def test_to_xarray(small):
    pytest.importorskip("xarray")
    ds = small.to_xarray()
    assert ds["efficiency"].dims == ("alpha0", "gamma")
    assert np.array_equal(ds["efficiency"].values, small.efficiency)
    assert np.array_equal(ds["converged"].values, small.converged)
    assert np.array_equal(ds["gamma"].values, G)
    assert ds.attrs["rtol"] == 1e-8 and '"sinusoid"' in ds.attrs["stroke"]


def test_to_xarray_without_xarray(small, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ImportError, match=r"pip install 'twolink\[xarray\]'"):
        small.to_xarray()


# --------------------------------------------------------------------------------------------
# Checkpoints


@pytest.mark.parametrize("name", ["run.npz", "run"])
def test_checkpoint_then_resume_computes_nothing(small, tmp_path, monkeypatch, name):
    ck = tmp_path / name
    m = twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
    assert_same(m, small)
    assert ck.is_file() == name.endswith(".npz")
    assert maps.checkpoint_status(ck) == (30, 30)
    count = Counting()
    monkeypatch.setattr(maps._core, "map_points", count)
    assert_same(twolink.efficiency_map(A0, G, progress=False, checkpoint=ck), small)
    assert count.points == 0


def test_saving_to_an_odd_path_names_the_path(small, tmp_path):
    """A directory, '' or a path below a file: ValueError naming path (they were IsADirectoryError,
    OSError and FileExistsError); a path that is no path, a TypeError."""
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("")
    for bad, says in ((tmp_path / "adir", "which is a directory"), ("", "got ''"),
                      (tmp_path / "afile" / "x.npz", "is a file")):
        with pytest.raises(ValueError, match=f"^path must .*{says}"):
            small.save(bad)
    with pytest.raises(TypeError, match="path must be a path"):
        small.save(None)
    assert small.save(tmp_path / "new" / "m.npz").is_file()  # a missing directory is made, as before


def test_checkpoint_status_checks_each_part_as_resuming_does(tmp_path):
    """A part whose index is outside the grid (or of another checkpoint) is refused by name, as
    resuming refuses it: checkpoint_status raised IndexError."""
    from twolink._checkpoint import atomic_savez, read_npz
    ck = tmp_path / "run"
    twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
    part = sorted(ck.glob("part-*.npz"))[0]
    d = read_npz(part, "checkpoint part")
    d.pop("sha256", None)
    d["index"] = d["index"] + 1000
    atomic_savez(part, d)
    for call in (lambda: maps.checkpoint_status(ck),
                 lambda: twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)):
        with pytest.raises(ValueError, match=r"checkpoint part .*part-.* is not valid \(its indices are outside the "
                                             r"grid\); delete it"):
            call()
    d["index"] = d["index"] - 1000
    d["fingerprint"] = np.array("another")
    atomic_savez(part, d)
    with pytest.raises(ValueError, match="belongs to another checkpoint"):
        maps.checkpoint_status(ck)
    with pytest.raises(TypeError, match="checkpoint must be a path"):
        maps.checkpoint_status(None)


@pytest.mark.parametrize("name", ["run.npz", "run"])
def test_interrupted_checkpoint_resumes_the_missing_points(small, tmp_path, monkeypatch, name):
    ck = tmp_path / name
    monkeypatch.setattr(maps._core, "map_points", Counting(interrupt_after=1))
    with pytest.raises(KeyboardInterrupt):
        twolink.efficiency_map(A0, G, progress=False, checkpoint=ck, tile=4, threads=1)
    done, total = maps.checkpoint_status(ck)
    assert total == 30 and 4 <= done < 30
    count = Counting()
    monkeypatch.setattr(maps._core, "map_points", count)
    assert_same(twolink.efficiency_map(A0, G, progress=False, checkpoint=ck), small)
    assert count.points == total - done


@pytest.mark.parametrize("name", ["run.npz", "run"])
@pytest.mark.parametrize("change, match", [
    (dict(alpha0=A0[:-1]), "alpha0: 6 points 0.5..6 there, 5 points"),
    (dict(gamma=G * 1.01), "gamma"),
    (dict(rtol=1e-7), "rtol: 1e-08 there, 1e-07 here"),
    (dict(atol=1e-9), "atol"),
    (dict(drag_ratio=0.6), "drag_ratio"),
    (dict(stroke=twolink.Fourier(1.0, [0.0], [1.0])), "stroke"),
])
def test_checkpoint_from_other_arguments_is_refused(tmp_path, name, change, match):
    ck = tmp_path / name
    base = dict(alpha0=A0, gamma=G)
    twolink.efficiency_map(**base, progress=False, checkpoint=ck)
    args = {**base, **change}
    with pytest.raises(ValueError, match="was made with other arguments") as e:
        twolink.efficiency_map(args.pop("alpha0"), args.pop("gamma"), progress=False, checkpoint=ck, **args)
    assert name in str(e.value)
    assert re.search(match, str(e.value))


def test_truncated_checkpoint_file_is_detected(tmp_path):
    ck = tmp_path / "run.npz"
    twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
    data = ck.read_bytes()
    ck.write_bytes(data[: len(data) // 3])
    with pytest.raises(ValueError, match=r"run.npz is truncated or corrupt"):
        twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
    ck.write_bytes(b"")
    with pytest.raises(ValueError, match=r"run.npz is truncated or corrupt"):
        twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)


def test_truncated_checkpoint_part_is_detected(tmp_path):
    ck = tmp_path / "run"
    twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
    part = sorted(ck.glob("part-*.npz"))[0]
    part.write_bytes(part.read_bytes()[:100])
    with pytest.raises(ValueError, match=f"checkpoint part .*{part.name} is truncated or corrupt"):
        twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)


def test_checkpoint_refuses_foreign_files(tmp_path):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("mine")
    with pytest.raises(ValueError, match="not a twolink checkpoint"):
        twolink.efficiency_map([1.0], [0.5], progress=False, checkpoint=tmp_path / "notes")
    np.savez(tmp_path / "x.npz", x=np.arange(2))
    with pytest.raises(ValueError, match="not a twolink checkpoint"):
        twolink.efficiency_map([1.0], [0.5], progress=False, checkpoint=tmp_path / "x.npz")
    assert (tmp_path / "notes" / "a.txt").read_text() == "mine"


SIGINT_SCRIPT = textwrap.dedent("""
    import signal
    import sys
    import numpy as np
    import twolink
    # A child started from a shell's background job inherits SIGINT ignored; Ctrl-C must work.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    a, g = np.linspace(0.2, 6.0, {n}), np.geomspace(0.1, 10.0, {n})
    twolink.efficiency_map(a, g, rtol={rtol}, threads=1, progress=False, checkpoint=sys.argv[1],
                           integrator="dopri5")
    print("finished")
""")


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_sigint_then_resume_equals_uninterrupted(tmp_path, monkeypatch):
    # Dormand-Prince at rtol 1e-10 (a few ms a point) so the map runs for seconds: long enough
    # to be interrupted after its first checkpoint write, whatever the machine.
    n, rtol = 56, 1e-10
    ck = tmp_path / "run.npz"
    script = tmp_path / "run_map.py"
    script.write_text(SIGINT_SCRIPT.format(n=n, rtol=rtol))
    proc = subprocess.Popen([sys.executable, str(script), str(ck)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        done = 0
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                done = maps.checkpoint_status(ck)[0] if ck.exists() else 0
            except ValueError:  # never expected: writes are atomic
                raise
            if done > 0:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the map finished before it could be interrupted"
        assert done > 0
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=10)
        elapsed = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "KeyboardInterrupt" in err and "finished" not in out
    assert proc.returncode != 0
    assert elapsed < 3.0, f"took {elapsed:.2f} s to stop"
    done, total = maps.checkpoint_status(ck)
    assert total == n * n and 0 < done < total
    assert not list(tmp_path.glob(".twolink-*.tmp"))

    a, g = np.linspace(0.2, 6.0, n), np.geomspace(0.1, 10.0, n)
    count = Counting()
    monkeypatch.setattr(maps._core, "map_points", count)
    resumed = twolink.efficiency_map(a, g, rtol=rtol, threads=2, progress=False, checkpoint=ck, integrator="dopri5")
    assert count.points == total - done
    monkeypatch.undo()
    assert_same(resumed, twolink.efficiency_map(a, g, rtol=rtol, threads=2, progress=False, integrator="dopri5"))


# --------------------------------------------------------------------------------------------
# Executors


def test_thread_pool_executor(small, tmp_path):
    with cf.ThreadPoolExecutor(2) as ex:
        assert_same(twolink.efficiency_map(A0, G, progress=False, executor=ex, tile=4, threads=1), small)
        ck = tmp_path / "run"
        assert_same(twolink.efficiency_map(A0, G, progress=False, executor=ex, tile=7, checkpoint=ck), small)
    assert maps.checkpoint_status(ck) == (30, 30)
    assert_same(twolink.efficiency_map(A0, G, progress=False, checkpoint=ck), small)


@pytest.mark.parametrize("method", ["spawn", "fork"])
def test_process_pool_executor(small, method):
    # "fork" after the parent has swept (the `small` fixture): the Rust thread pools are kept
    # per process, so a child builds its own instead of using the parent's, whose threads it lacks.
    ctx = multiprocessing.get_context(method)
    with cf.ProcessPoolExecutor(2, mp_context=ctx) as ex:
        for threads in (None, 1, 2):
            fut = ex.submit(_core.map_points, np.array([2.0]), np.array([0.3]), "sinusoid", [], drag_ratio=0.5,
                            kinematics_name="closed_form", rtol=1e-8, atol=1e-10, max_periods=60, threads=threads)
            assert fut.result(timeout=60)["status"][0] == 0
        assert_same(twolink.efficiency_map(A0, G, progress=False, executor=ex, tile=8), small)


def test_dask_executor(small):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        m = twolink.efficiency_map(A0, G, progress=False, executor=client.get_executor(), tile=5)
    assert_same(m, small)


# --------------------------------------------------------------------------------------------
# The paper's Fig. 4


@pytest.fixture(scope="module")
def fig4_map():
    return twolink.efficiency_map(np.linspace(0.25, 6.0, 24), np.geomspace(0.1, 10.0, 24), rtol=1e-6,
                                  progress=False)


def test_fig4_features(fig4_map):
    m = fig4_map
    assert m.converged.all()
    peaks = m.peaks()
    # three efficiency peaks, all for γ between 0.1 and 1 (the paper's Fig. 4)
    assert len(peaks) == 3, peaks
    assert all(0.1 < p.gamma < 1.0 for p in peaks)
    first, *_, last = peaks
    # the first, at small strokes (α0 < π), is the most efficient ...
    assert first.alpha0 < np.pi
    assert first.efficiency == m.best("efficiency")[0]
    # ... and near the γ maximising the linearised enclosed area π α0² k/(8(1+k²)), k = 6γ,
    # i.e. γ = 1/6: on this grid the peak is at γ ≈ 0.27 (the peak drifts up with α0)
    assert 0.5 < first.gamma / (1 / 6) < 2.0
    # where the linearisation holds (small α0), E peaks at γ ≈ 1/6 itself
    for i in np.flatnonzero((m.alpha0 >= 0.5) & (m.alpha0 <= 1.25)):
        g_best = m.gamma[np.argmax(m.efficiency[i])]
        assert 0.8 < g_best / (1 / 6) < 1.25, (m.alpha0[i], g_best)
    # the third, at the largest strokes, has the greatest mean speed of the peaks
    assert last.alpha0 > np.pi
    assert last.mean_speed == max(p.mean_speed for p in peaks)


def test_fig4_plot(fig4_map):
    import matplotlib.pyplot as plt
    from matplotlib.collections import QuadMesh
    from matplotlib.figure import Figure

    fig = twolink.plot.efficiency_map(fig4_map)
    try:
        assert isinstance(fig, Figure)
        main = fig.axes[0]
        assert main.get_xscale() == "log" and main.get_xlabel() == "γ" and main.get_ylabel().startswith("α0")
        assert any(isinstance(c, QuadMesh) for c in main.collections)          # colour gradient of ŝ
        assert main.texts and all(t.get_text().endswith("%") for t in main.texts if "%" in t.get_text())
        stars = [ln for ln in main.get_lines() if ln.get_marker() == "*"]
        assert len(stars) == 1 and len(stars[0].get_xdata()) == 3              # the peaks
        labels = [ln.get_label() for ax in fig.axes for ln in ax.get_lines()]
        assert "linearised area (scaled)" in labels and "E (%)" in labels and "ŝ" in labels
        assert any(ax.get_ylabel().startswith("mean speed") for ax in fig.axes)  # the colour bar
        fig.savefig(os.devnull, format="png")
    finally:
        plt.close(fig)


def test_fig4_labels_gamma_in_plain_numbers(fig4_map):
    """The log γ axis is labelled 0.1, 1, 10 (plain text, no mathtext) on the decades in view."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = twolink.plot.efficiency_map(fig4_map)
    FigureCanvasAgg(fig).draw()
    main = fig.axes[0]
    lo, hi = main.get_xlim()
    shown = [(t.get_loc(), t.label1.get_text()) for t in main.xaxis.get_major_ticks()
             if lo <= t.get_loc() <= hi and t.label1.get_text()]
    assert shown == [(pytest.approx(0.1), "0.1"), (pytest.approx(1.0), "1"), (pytest.approx(10.0), "10")]


@pytest.mark.parametrize("alpha0, offset", [((2.0, 3.0), False), ((1e-3, 2e-3), True)])
def test_fig4_top_title_stays_clear_of_an_offset_text(alpha0, offset):
    """The top panel's title sits on the panel unless the E axis writes a multiplier there
    (E tiny, at strokes of 1e-3 rad): then it is lifted above it, as matplotlib places titles."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    m = twolink.efficiency_map(np.array(alpha0), np.geomspace(0.1, 10.0, 5), progress=False)
    assert m.converged.all()
    fig = twolink.plot.efficiency_map(m)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    top = fig.axes[1]
    title, multiplier = top._left_title, top.yaxis.offsetText
    assert title.get_text().startswith("at α0")
    assert bool(multiplier.get_text()) == offset
    if offset:
        assert title.get_window_extent(renderer).y0 >= multiplier.get_window_extent(renderer).y1 - 0.5
    else:
        assert title.get_position()[1] == 1.0  # on the panel's top edge


def _png(fig) -> np.ndarray:
    from PIL import Image

    from twolink.plot._render import save

    with tempfile.TemporaryDirectory() as d:
        save(fig, Path(d) / "f.png", dpi=60)
        with Image.open(Path(d) / "f.png") as image:
            return np.asarray(image)


def test_fig4_frame_built_ahead_gives_the_same_picture(small):
    """`build_ahead` builds the frame of the next Fig. 4 over that grid, which the figure then
    fills: the same picture to the pixel; a frame for another grid is left unused."""
    import matplotlib.pyplot as plt

    from twolink.plot import fig4

    figs = [fig4.efficiency_map(small)]
    try:
        fig4.build_ahead(small.alpha0, small.gamma)
        frame = next(iter(fig4._AHEAD.values())).fig
        figs.append(fig4.efficiency_map(small))
        assert figs[-1] is frame and not fig4._AHEAD  # filled, and used once
        assert np.array_equal(_png(figs[0]), _png(figs[-1]))
        for grid, size in (((small.alpha0[1:], small.gamma), fig4.FIGSIZE),
                           ((small.alpha0, small.gamma), (8.0, 7.0))):
            fig4.build_ahead(*grid, figsize=size)
            figs.append(fig4.efficiency_map(small))
            assert figs[-1] is not next(iter(fig4._AHEAD.values())).fig  # not for this map
            assert np.array_equal(_png(figs[0]), _png(figs[-1]))
        fig4.build_ahead(small.alpha0, small.gamma)
        with matplotlib.rc_context({"figure.facecolor": "black"}):
            figs.append(fig4.efficiency_map(small))
        assert fig4._AHEAD and figs[-1].get_facecolor() == (0.0, 0.0, 0.0, 1.0)  # built in another style
    finally:
        fig4._AHEAD.clear()
        for f in figs:
            plt.close(f)


def test_fig4_frame_built_ahead_leaves_the_limits_to_the_data(small):
    """The frame's limits are only for its ticks: more drawn on the figure widens them."""
    import matplotlib.pyplot as plt

    from twolink.plot import fig4

    fig4.build_ahead(small.alpha0, small.gamma)
    fig = fig4.efficiency_map(small)
    try:
        ax = fig.axes[0]
        hi = ax.get_xlim()[1]
        ax.plot([3 * hi], [1.0])
        assert ax.get_xlim()[1] > 3 * hi
    finally:
        plt.close(fig)


def test_the_map_command_fills_the_frame_its_warm_up_built(tmp_path, monkeypatch):
    from twolink import cli
    from twolink.plot import fig4

    built = []
    frame = fig4._frame
    monkeypatch.setattr(fig4, "_frame", lambda *a: built.append(a) or frame(*a))
    assert cli.main(["map", "--alpha0", "0.5:3:4", "--gamma", "0.1:10:5:log", "--no-progress",
                     "--out", str(tmp_path / "m.png"), "--data", str(tmp_path / "m.npz")]) == 0
    assert len(built) == 1 and not fig4._AHEAD


def test_the_map_command_builds_no_frame_for_a_grid_it_refuses(tmp_path, capfd):
    from twolink import cli
    from twolink.plot import fig4

    assert cli.main(["map", "--alpha0", "0.5:3:4", "--gamma", "1:1:3", "--no-progress",
                     "--out", str(tmp_path / "m.png"), "--data", str(tmp_path / "m.npz")]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and "Warning" not in err and not fig4._AHEAD


def test_fig4_with_nothing_converged_has_no_second_scales(small):
    import matplotlib.pyplot as plt

    m = dataclasses.replace(small, status=np.ones_like(small.status))
    fig = twolink.plot.efficiency_map(m)
    try:
        assert len(fig.axes) == 4  # main, top, side, colour bar: no twins for curves there are not
        _png(fig)
    finally:
        plt.close(fig)


def test_fig4_plot_masks_non_converged(small):
    import matplotlib.pyplot as plt

    status = small.status.copy()
    status[2, 1] = 1
    m = dataclasses.replace(small, status=status)
    fig = twolink.plot.efficiency_map(m)
    try:
        mesh = next(c for c in fig.axes[0].collections if hasattr(c, "get_array"))
        arr = mesh.get_array()
        assert np.ma.is_masked(arr) and np.ma.getmaskarray(arr).reshape(m.shape)[2, 1]
    finally:
        plt.close(fig)


def test_deeply_nested_or_huge_json_is_refused_by_name(small, tmp_path):
    from twolink.optimize import OptimizeResult
    d = dict(np.load(small.save(tmp_path / "m.npz")))
    d["settings"] = np.array("[" * 100000)
    resave(tmp_path / "deep.npz", d)
    with pytest.raises(ValueError, match="deep.npz is not a valid twolink efficiency map"):
        twolink.EfficiencyMap.load(tmp_path / "deep.npz")
    (tmp_path / "deep.json").write_text("[" * 100000)
    (tmp_path / "digits.json").write_text('{"format": 1, "x": ' + "1" * 5000 + "}")
    for name in ("deep.json", "digits.json"):
        with pytest.raises(ValueError, match=f"{name}' is not a twolink gait file"):
            OptimizeResult.load(tmp_path / name)
    ck = tmp_path / "run.npz"
    twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
    d = dict(np.load(ck))
    d["settings"] = np.array("[" * 100000)
    resave(ck, d)
    with pytest.raises(ValueError, match="is not a valid twolink checkpoint"):
        twolink.efficiency_map(A0, G, progress=False, checkpoint=ck)
