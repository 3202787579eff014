"""The map findings of issue 11: concurrent users of one checkpoint, the umask, threads and
memory bounded up front, and `EfficiencyMap.load` refusing every file it did not write."""

import concurrent.futures as cf
import hashlib
import json
import os
import stat
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import twolink
from _files import resave
from twolink import _checkpoint, _engine, maps

from test_maps import A0, G, assert_same

PACKAGE_DIR = str(Path(twolink.__file__).resolve().parents[1])


@pytest.fixture(scope="module")
def small():
    return twolink.efficiency_map(A0, G, progress=False)


# --------------------------------------------------------------------------------------------
# Concurrent writers of one checkpoint


@pytest.mark.parametrize("name", ["run", "run.npz"])
def test_threads_sharing_a_checkpoint(small, tmp_path, name):
    ck = tmp_path / name

    def one(_):
        return twolink.efficiency_map(A0, G, progress=False, threads=1, checkpoint=ck, tile=2)

    with cf.ThreadPoolExecutor(4) as ex:
        maps_ = list(ex.map(one, range(4)))
    for m in maps_:
        assert_same(m, small)
    assert maps.checkpoint_status(ck) == (30, 30)
    assert_same(twolink.efficiency_map(A0, G, progress=False, checkpoint=ck), small)


# The writers wait for each other (a file each in a sibling directory) before they open the
# checkpoint: started one after another, a writer that starts late may find the whole map done
# by the others (the map takes ~0.2 s, a Python start with numpy ~0.3 s) and have nothing to
# write, and the test would not be testing writers that share the directory at the same time.
PROCESS_SCRIPT = textwrap.dedent("""
    import hashlib, os, sys, time
    from pathlib import Path
    import numpy as np
    import twolink
    ready = Path(sys.argv[1] + "-ready")
    ready.mkdir(exist_ok=True)
    (ready / str(os.getpid())).touch()
    deadline = time.monotonic() + 60
    while len(list(ready.iterdir())) < int(sys.argv[2]) and time.monotonic() < deadline:
        time.sleep(0.001)
    m = twolink.efficiency_map(np.linspace(0.5, 6.0, 16), np.geomspace(0.1, 10.0, 16), rtol=1e-10,
                               integrator="dopri5", threads=1, progress=False, checkpoint=sys.argv[1])
    print(hashlib.sha256(m.efficiency.tobytes() + m.theta0.tobytes() + m.status.tobytes()).hexdigest())
""")


def test_processes_sharing_a_checkpoint_directory(tmp_path):
    script = tmp_path / "run.py"
    script.write_text(PROCESS_SCRIPT)
    ck = tmp_path / "shared"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [PACKAGE_DIR, os.environ.get("PYTHONPATH")])))
    procs = [subprocess.Popen([sys.executable, str(script), str(ck), "3"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    try:
        outs = [p.communicate(timeout=120) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    assert [p.returncode for p in procs] == [0, 0, 0], [err[-400:] for _, err in outs]
    m = twolink.efficiency_map(np.linspace(0.5, 6.0, 16), np.geomspace(0.1, 10.0, 16), rtol=1e-10,
                               integrator="dopri5", progress=False)
    want = hashlib.sha256(m.efficiency.tobytes() + m.theta0.tobytes() + m.status.tobytes()).hexdigest()
    assert [out.strip() for out, _ in outs] == [want] * 3
    assert maps.checkpoint_status(ck) == (256, 256)
    assert len({part.name.split("-")[1] for part in ck.glob("part-*.npz")}) == 3  # each writer its own parts


def test_other_writers_temporary_files_are_left_alone(tmp_path):
    ck = tmp_path / "run"
    twolink.efficiency_map([1.0], [0.5], progress=False, checkpoint=ck)
    fresh = ck / ".twolink-part-x.npz.123.abc.tmp"  # another writer's, mid-write
    old = ck / ".twolink-part-y.npz.456.def.tmp"  # a hard kill's, long ago
    fresh.write_bytes(b"partial")
    old.write_bytes(b"partial")
    long_ago = time.time() - 2 * _checkpoint._STALE
    os.utime(old, (long_ago, long_ago))
    twolink.efficiency_map([1.0], [0.5], progress=False, checkpoint=ck)
    assert fresh.exists() and not old.exists()


def test_files_are_written_without_touching_the_umask(small, tmp_path, monkeypatch):
    mask = os.umask(0o027)
    os.umask(mask)

    def no(*_):
        raise AssertionError("os.umask called: it changes the umask of every thread")

    monkeypatch.setattr(os, "umask", no)
    path = small.save(tmp_path / "m.npz")
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    twolink.efficiency_map(A0[:1], G[:1], progress=False, checkpoint=tmp_path / "ck")


# --------------------------------------------------------------------------------------------
# Limits up front


def test_threads_are_capped():
    cap = _engine.THREADS_PER_CORE * os.cpu_count()
    with pytest.warns(RuntimeWarning, match=f"threads=10000 is more than .* using {cap}"):
        m = twolink.efficiency_map([1.0], [0.5], progress=False, threads=10000)
    assert m.converged.all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        twolink.efficiency_map([1.0], [0.5], progress=False, threads=cap)
    with pytest.raises(ValueError, match=r"threads must be an integer in \[1, 65536\]"):
        twolink.efficiency_map([1.0], [0.5], progress=False, threads=65537)


def test_a_map_too_large_for_memory_is_refused_up_front(monkeypatch):
    # 20000 x 20000 points is ~56 GB; refused before anything is allocated, whatever the machine.
    monkeypatch.setattr(_engine, "available_memory", lambda: 8 * 10**9)
    a, g = np.linspace(0.01, 6.0, 20000), np.geomspace(0.1, 10.0, 20000)
    t = time.monotonic()
    with pytest.raises(ValueError, match=r"efficiency_map of 400,000,000 points needs about 5\d GB .* 8 GB available"):
        twolink.efficiency_map(a, g, progress=False)
    assert time.monotonic() - t < 5
    twolink.efficiency_map([1.0], [0.5], progress=False)  # small maps still fit


# --------------------------------------------------------------------------------------------
# EfficiencyMap.load refuses what it did not write


def _damaged(small, tmp_path):
    """(name, arrays) of files like a saved map but wrong in one field each."""
    base = dict(np.load(small.save(tmp_path / "good.npz")))
    s = json.loads(str(base["settings"]))

    def w(**change):
        d = dict(base)
        for k, v in change.items():
            if v is None:
                d.pop(k)
            else:
                d[k] = v
        return d

    st = base["status"].copy()
    st[0, 0] = 100  # would wrap in int8 as 1000 does
    per = base["periods"].copy()
    per[0, 0] = -1
    return {
        "decreasing alpha0": w(alpha0=base["alpha0"][::-1].copy()),
        "alpha0 out of range": w(alpha0=base["alpha0"] + 10),
        "alpha0 as int": w(alpha0=np.arange(1, 7)),
        "2-D gamma": w(gamma=base["gamma"][None, :]),
        "settings a list": w(settings=np.array(json.dumps([1, 2]))),
        "settings not JSON": w(settings=np.array("{")),
        "settings missing a key": w(settings=np.array(json.dumps({k: v for k, v in s.items() if k != "rtol"}))),
        "settings extra key": w(settings=np.array(json.dumps(dict(s, extra=1)))),
        "settings wrong type": w(settings=np.array(json.dumps(dict(s, rtol="1e-8")))),
        "settings bool": w(settings=np.array(json.dumps(dict(s, max_periods=True)))),
        "settings as bytes": w(settings=np.frombuffer(b"abcd", dtype=np.uint8)),
        "status out of range": w(status=st),
        "status as int64": w(status=base["status"].astype(np.int64)),
        "negative periods": w(periods=per),
        "periods as float": w(periods=base["periods"].astype(float)),
        "efficiency as float32": w(efficiency=base["efficiency"].astype(np.float32)),
        "efficiency wrong shape": w(efficiency=base["efficiency"][:, :2]),
        "message as numbers": w(message=np.zeros(small.shape)),
        "missing column": w(dx=None),
        "missing gamma": w(gamma=None),
        "missing settings": w(settings=None),
        "extra field": w(extra=np.arange(3)),
        "other format": w(format=np.array("twolink.EfficiencyMap/0")),
        "no format": w(format=None),
    }


def test_load_refuses_every_damaged_file(small, tmp_path):
    cases = _damaged(small, tmp_path)
    assert len(cases) == 24
    for name, arrays in cases.items():
        path = tmp_path / "bad.npz"
        resave(path, arrays)
        with pytest.raises(ValueError, match="bad.npz is not a (valid )?twolink efficiency map"):
            twolink.EfficiencyMap.load(path)
            pytest.fail(f"{name}: loaded")
    assert_same(twolink.EfficiencyMap.load(tmp_path / "good.npz"), small)


def test_a_map_with_hydrodynamics_saves_and_loads(tmp_path):
    from twolink.hydrodynamics import Hydrodynamics, HydrodynamicsWarning

    with pytest.warns(HydrodynamicsWarning):
        m = twolink.efficiency_map(np.array([1.0, 3.0]), np.array([0.3, 2.0]), hydrodynamics=Hydrodynamics(100.0),
                                   progress=False)
    back = twolink.EfficiencyMap.load(m.save(tmp_path / "h.npz"))
    assert_same(back, m)
    assert back.settings["hydrodynamics"] == {"model": "sbt", "aspect_ratio": 100.0}
