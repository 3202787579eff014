"""Maps on Dask with real separate worker processes (issue 15): arrays that arrive as Dask ships
them, a LocalCluster of processes, a cluster started as a user starts one across hosts
(`dask scheduler` and `dask worker` on 127.0.0.1 over TCP), a worker killed mid-map and a client
killed mid-run, each giving a map bitwise identical to the local one."""

import concurrent.futures as cf
import os
import pickle
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import twolink
from twolink import _core, maps

from test_maps import A0, G, Counting, assert_same

distributed = pytest.importorskip("distributed")

KW = dict(drag_ratio=0.5, kinematics_name="closed_form", rtol=1e-8, atol=1e-10, max_periods=60)
PACKAGE_DIR = str(Path(twolink.__file__).resolve().parents[1])  # so subprocesses import this twolink


@pytest.fixture(scope="module")
def small():
    return twolink.efficiency_map(A0, G, progress=False)


def _unaligned(x):
    buf = bytearray(x.nbytes + 1)
    out = np.frombuffer(buf, dtype=np.float64, count=x.size, offset=1)
    out[:] = x
    assert not out.flags.aligned
    return out


def test_core_takes_any_float64_convertible_array():
    a, g = np.array([1.0, 2.0, 3.0]), np.array([0.3, 1.0, 3.0])
    ref = _core.map_points(a, g, "sinusoid", [], **KW)
    readonly = g.copy()
    readonly.flags.writeable = False
    # Dask ships arrays as out-of-band pickle buffers: C-contiguous, unaligned, read-only.
    shipped = pickle.loads(pickle.dumps(a, protocol=5), buffers=[])
    variants = [(_unaligned(a), g), (a, readonly), (a.astype(">f8"), g), (np.repeat(a, 2)[::2], g),
                ([1.0, 2.0, 3.0], g), (np.array([1, 2, 3]), g), (a.astype(np.float32), g), (shipped, g)]
    for x, y in variants:
        out = _core.map_points(x, y, "sinusoid", [], **KW)
        for k in ("theta0", "efficiency", "status", "message_code"):
            assert np.array_equal(out[k], ref[k]), k
    for bad, match in ((np.array([True, False, True]), "alpha0 must be a 1-D array of real numbers"),
                       (np.ones((3, 1)), "alpha0 must be a 1-D array of real numbers, got 2-D"), (np.array(["1", "2", "3"]), "alpha0"),
                       (np.ones(3, complex), "alpha0")):
        with pytest.raises((TypeError, ValueError), match=match):
            _core.map_points(bad, g, "sinusoid", [], **KW)
    # The other array functions read unaligned arrays too.
    r1 = _core.connection(_unaligned(a), _unaligned(g), "rotation", 0.5)
    r2 = _core.connection(a, g, "rotation", 0.5)
    assert all(np.array_equal(u, v) for u, v in zip(r1, r2))


def test_worker_entry_point_aligns_its_arrays(small):
    out = maps._tile(_unaligned(np.repeat(A0, G.size)), _unaligned(np.tile(G, A0.size)), "sinusoid", [],
                     dict(KW, threads=1, integrator_name="auto"))
    assert np.array_equal(out["efficiency"].reshape(small.shape), small.efficiency, equal_nan=True)


def test_local_cluster_of_processes(small):
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  env={"PYTHONPATH": PACKAGE_DIR}) as cluster, distributed.Client(cluster) as client:
        assert len(set(client.run(os.getpid).values()) - {os.getpid()}) == 2  # two other processes
        m = twolink.efficiency_map(A0, G, progress=False, executor=client.get_executor(), tile=4, threads=1)
    assert_same(m, small)


# --------------------------------------------------------------------------------------------
# A cluster as started across hosts: `dask scheduler` and `dask worker` processes over TCP


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    """Terminate a process group started by the tests, then kill it if it lingers."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=10)
        except (subprocess.TimeoutExpired, ProcessLookupError):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=10)


@pytest.fixture(scope="module")
def cli_cluster():
    """(address, client) of a scheduler and two single-threaded worker processes started with
    the `dask` command line, torn down afterwards."""
    if sys.platform == "win32":
        pytest.skip("process groups")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [PACKAGE_DIR, os.environ.get("PYTHONPATH")])))
    opts = dict(env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    procs = []
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                                       "--port", str(port), "--no-dashboard"], **opts))
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nworkers", "2",
                                       "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"], **opts))
        with distributed.Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            yield address, client
    finally:
        for p in reversed(procs):
            _stop(p)


def test_cli_cluster(small, cli_cluster):
    _, client = cli_cluster
    m = twolink.efficiency_map(A0, G, progress=False, executor=client.get_executor(), tile=3, threads=1)
    assert_same(m, small)


class _KillOnFirstResult(cf.Executor):
    """Passes tasks to ``inner``; when the first one finishes, kills the worker process ``pid``
    (which has tiles of its own in flight then)."""

    def __init__(self, inner, pid):
        self.inner, self.pid, self.killed = inner, pid, threading.Event()

    def submit(self, fn, /, *args, **kwargs):
        f = self.inner.submit(fn, *args, **kwargs)
        f.add_done_callback(self._kill)
        return f

    def _kill(self, _):
        if not self.killed.is_set():
            self.killed.set()
            os.kill(self.pid, signal.SIGKILL)


def test_worker_killed_mid_map_costs_only_its_tiles(cli_cluster):
    _, client = cli_cluster
    # Dormand-Prince at rtol 1e-10 (ms a point): 30 tiles keep both workers busy when one dies.
    a, g, kw = np.linspace(0.5, 6.0, 12), np.geomspace(0.1, 10.0, 10), dict(rtol=1e-10, integrator="dopri5")
    ref = twolink.efficiency_map(a, g, progress=False, **kw)
    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    ex = _KillOnFirstResult(client.get_executor(), victim)
    m = twolink.efficiency_map(a, g, progress=False, executor=ex, tile=4, threads=1, **kw)
    assert ex.killed.is_set()
    assert victim not in client.run(os.getpid).values()
    assert_same(m, ref)
    client.wait_for_workers(2, timeout=60)  # the nanny starts a new worker process


CLIENT_SCRIPT = textwrap.dedent("""
    import sys
    import numpy as np
    import distributed
    import twolink
    with distributed.Client(sys.argv[1], timeout=30) as client:
        twolink.efficiency_map(np.linspace(0.2, 6.0, {n}), np.geomspace(0.1, 10.0, {n}), rtol={rtol},
                               integrator="dopri5", progress=False, executor=client.get_executor(),
                               tile=8, threads=1, checkpoint=sys.argv[2])
    print("finished")
""")


def test_client_killed_mid_run_resumes_from_checkpoint(cli_cluster, tmp_path, monkeypatch):
    address, _ = cli_cluster
    n, rtol = 32, 1e-10
    ck = tmp_path / "run"
    script = tmp_path / "client.py"
    script.write_text(CLIENT_SCRIPT.format(n=n, rtol=rtol))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [PACKAGE_DIR, os.environ.get("PYTHONPATH")])))
    proc = subprocess.Popen([sys.executable, str(script), address, str(ck)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        done = 0
        while time.monotonic() < deadline and proc.poll() is None and done == 0:
            if (ck / "checkpoint.npz").exists():
                done = maps.checkpoint_status(ck)[0]
            time.sleep(0.02)
        assert proc.poll() is None, f"the client ended before it could be killed: {proc.communicate()}"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    done, total = maps.checkpoint_status(ck)
    assert total == n * n and 0 < done < total

    a, g = np.linspace(0.2, 6.0, n), np.geomspace(0.1, 10.0, n)
    count = Counting()
    monkeypatch.setattr(maps._core, "map_points", count)
    resumed = twolink.efficiency_map(a, g, rtol=rtol, integrator="dopri5", progress=False, checkpoint=ck)
    assert count.points == total - done  # only what was not saved
    monkeypatch.undo()
    assert_same(resumed, twolink.efficiency_map(a, g, rtol=rtol, integrator="dopri5", progress=False))


def test_sweep_into_a_store_from_dask_workers(cli_cluster, tmp_path):
    pytest.importorskip("zarr")
    _, client = cli_cluster
    kw = dict(alpha0=A0, gamma=G, drag_ratio=[0.4, 0.6], progress=False)
    ds = twolink.sweep(**kw, store=tmp_path / "s.zarr", chunk=4, executor=client.get_executor(), threads=1)
    s = twolink.sweep(**kw)
    for k in ("efficiency", "theta0", "floquet_exponent", "status", "integrator_used", "message_code"):
        assert np.array_equal(ds[k].values, getattr(s, k), equal_nan=True), k
