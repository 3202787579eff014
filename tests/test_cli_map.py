"""`twolink map` end to end: figure, data, summary, resume, and one-line errors."""

import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import twolink
from twolink.cli import main

SMALL = ["--alpha0", "0.5:6:6", "--gamma", "0.1:10:5:log"]


def run(argv, capsys):
    """(exit status, stdout, stderr) of `twolink ARGV` run in this process."""
    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


def test_map_end_to_end(tmp_path, capsys):
    fig, data = tmp_path / "fig" / "map.png", tmp_path / "map.npz"
    rc, out, err = run(["map", *SMALL, "--out", str(fig), "--data", str(data), "--no-progress"], capsys)
    assert rc == 0, err
    assert err == ""
    assert fig.stat().st_size > 1000 and fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    m = twolink.EfficiencyMap.load(data)
    ref = twolink.efficiency_map(np.linspace(0.5, 6, 6), np.geomspace(0.1, 10, 5), progress=False)
    assert m.shape == (6, 5)
    assert np.array_equal(m.efficiency, ref.efficiency) and np.array_equal(m.status, ref.status)
    e, ea, eg = ref.best("efficiency")
    s, sa, sg = ref.best("mean_speed")
    assert f"best efficiency E = {100 * e:.4g} % at α0 = {ea:.4g}, γ = {eg:.4g}" in out
    assert f"best mean speed ŝ = {s:.4g} L σ at α0 = {sa:.4g}, γ = {sg:.4g}" in out
    assert "points not converged: 0 of 30" in out


@pytest.mark.parametrize("suffix, magic", [(".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_map_other_figure_formats(tmp_path, capsys, suffix, magic):
    fig = tmp_path / f"map{suffix}"
    rc, _, err = run(["map", "--alpha0", "1:3:3", "--gamma", "0.2:1:3:log", "--out", str(fig),
                      "--data", str(tmp_path / "d.npz"), "--no-progress"], capsys)
    assert rc == 0, err
    assert fig.read_bytes()[: len(magic)] == magic


def test_map_progress_bar_and_resume(tmp_path, capsys, monkeypatch):
    from twolink import _engine

    monkeypatch.setattr(_engine, "BAR_DELAY", 0.0)  # a bar even for this quick map
    data = tmp_path / "map.npz"
    argv = ["map", *SMALL, "--out", str(tmp_path / "map.png"), "--data", str(data), "--resume",
            "--threads", "1", "--rtol", "1e-6"]
    rc, out, err = run(argv, capsys)
    assert rc == 0, err
    assert "30/30" in err  # the bar
    assert not (tmp_path / "map.npz.partial").exists()  # the data file holds everything now
    m = twolink.EfficiencyMap.load(data)
    assert m.settings["rtol"] == 1e-6


def test_ctrl_c_while_the_figure_is_drawn_keeps_the_checkpoint(tmp_path, capsys, monkeypatch):
    # The checkpoint was deleted once the data file was written, so Ctrl-C while the figure was
    # drawn lost it: the same command again recomputed every point.
    from twolink import cli

    data = tmp_path / "map.npz"
    argv = ["map", *SMALL, "--out", str(tmp_path / "map.png"), "--data", str(data), "--resume", "--no-progress"]

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    with monkeypatch.context() as mp:
        mp.setattr(cli, "_save", interrupted)
        rc, out, err = run(argv, capsys)
    assert rc == 130 and err.count("\n") == 1, err
    assert err.startswith("interrupted: every point is kept in") and "map.npz.partial" in err
    assert (tmp_path / "map.npz.partial").exists() and not (tmp_path / "map.png").exists()
    rc, out, err = run(argv, capsys)
    assert rc == 0, err
    assert (tmp_path / "map.png").exists() and not (tmp_path / "map.npz.partial").exists()
    ref = twolink.efficiency_map(np.linspace(0.5, 6, 6), np.geomspace(0.1, 10, 5), progress=False)
    assert np.array_equal(twolink.EfficiencyMap.load(data).efficiency, ref.efficiency, equal_nan=True)


def test_ctrl_c_during_the_map_is_one_line_with_what_is_kept(tmp_path, capsys, monkeypatch):
    from twolink import maps

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(maps, "efficiency_map", interrupted)
    data = tmp_path / "map.npz"
    rc, out, err = run(["map", *SMALL, "--out", str(tmp_path / "m.png"), "--data", str(data), "--resume",
                        "--no-progress"], capsys)
    assert rc == 130 and err.count("\n") == 1, err
    assert err == f"interrupted: finished points are kept in {data}.partial; run the same command again to resume\n"
    rc, out, err = run(["map", *SMALL, "--out", str(tmp_path / "m.png"), "--data", str(data), "--no-progress"], capsys)
    assert rc == 130 and err == "interrupted\n"


def test_resume_refuses_a_checkpoint_from_other_arguments(tmp_path, capsys):
    data = tmp_path / "map.npz"
    twolink.efficiency_map([1.0, 2.0], [0.5], progress=False, checkpoint=tmp_path / "map.npz.partial")
    rc, out, err = run(["map", *SMALL, "--out", str(tmp_path / "m.png"), "--data", str(data), "--resume",
                        "--no-progress"], capsys)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("twolink map: error: checkpoint")
    assert "other arguments" in err and not data.exists()


@pytest.mark.parametrize("bad, says", [
    (["--alpha0", "1:2"], "expected START:STOP:N"),
    (["--alpha0", "0.5:3:4:log"], "expected START:STOP:N"),
    (["--gamma", "0:1:4:log"], "log grid needs START, STOP > 0"),
    (["--gamma", "0.1:1:x"], "N must be an integer"),
    (["--alpha0", "0:3:4"], "alpha0 must be finite real numbers in [0.0001, 2π)"),
    (["--alpha0", "3:1:4"], "alpha0 must be strictly increasing"),
    (["--gamma=-1:1:3"], "gamma must be finite real numbers in [1e-06, 1000]"),
    (["--threads", "0"], "--threads"),
    (["--rtol=-1"], "--rtol"),
    (["--drag-ratio", "2"], "--drag-ratio"),
    (["--out", "map.jpg"], "--out must end in .png, .pdf or .svg"),
    (["--data", "map.csv"], "--data must end in .npz"),
    (["--bogus"], "unrecognized arguments"),
])
def test_bad_option_is_one_line_and_exit_2(tmp_path, capsys, bad, says):
    argv = ["map", "--alpha0", "1:2:2", "--gamma", "0.5:1:2", "--out", str(tmp_path / "f.png"),
            "--data", str(tmp_path / "d.npz"), "--no-progress", *bad]
    rc, out, err = run(argv, capsys)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("twolink"), err
    assert says in err
    assert not (tmp_path / "f.png").exists() and not (tmp_path / "d.npz").exists()


def test_help(capsys):
    rc, out, _ = run(["map", "--help"], capsys)
    assert rc == 0
    for opt in ("--alpha0", "--gamma", "--drag-ratio", "--rtol", "--atol", "--threads", "--out", "--data",
                "--resume", "--no-progress"):
        assert opt in out
    rc, out, _ = run(["--help"], capsys)
    assert rc == 0 and "map" in out


def test_python_dash_m(tmp_path):
    fig, data = tmp_path / "map.png", tmp_path / "map.npz"
    r = subprocess.run([sys.executable, "-m", "twolink", "map", "--alpha0", "1:3:3", "--gamma", "0.2:1:3:log",
                        "--out", str(fig), "--data", str(data)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert fig.stat().st_size > 0 and twolink.EfficiencyMap.load(data).shape == (3, 3)
    assert "best efficiency" in r.stdout and "9/9" not in r.stderr  # no bar for work this quick
    # Through the console entry, which freezes what is alive before the exit: every file is
    # whole and every line out.
    from PIL import Image

    with Image.open(fig) as image:
        image.load()
        assert image.mode == "RGB" and image.info["Software"].startswith("Matplotlib")
    assert r.stdout.endswith("points not converged: 0 of 9\n")
    assert "Axes3D" not in r.stderr  # the command's process goes without matplotlib's 3-D toolkit, silently


_WITHOUT_3D = """
import sys, warnings
import matplotlib
from twolink.cli import _No3dAxes
matplotlib.__version_info__ = {version}
sys.meta_path.insert(0, _No3dAxes)
warnings.simplefilter("error")
warnings.filterwarnings("ignore", "Unable to import Axes3D", UserWarning)
from matplotlib.projections import get_projection_names
print("mpl_toolkits.mplot3d.axes3d" in sys.modules, "3d" in get_projection_names())
"""


@pytest.mark.parametrize("version, imported", [((3, 11, 2), False), ((3, 8, 0), True)])
def test_the_command_goes_without_the_3d_toolkit_where_matplotlib_can(version, imported):
    """The console entry's import hook stops matplotlib's 3-D toolkit only where matplotlib
    carries on without it (3.8.1 on); before that the toolkit is imported as usual."""
    r = subprocess.run([sys.executable, "-c", _WITHOUT_3D.format(version=version)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [str(imported), str(imported)]


_EXIT = """
import atexit, sys
from twolink import cli
def main(argv=None):
    atexit.register(print, "a handler registered by the command ran", flush=True)
    print("buffered, not flushed", end="")
    return {status}
cli.main = main
cli.console()
"""


#: The environment with stdout buffered, as a command's is by default (not PYTHONUNBUFFERED).
_BUFFERED = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}


@pytest.mark.parametrize("status", [0, 2])
def test_the_console_entry_ends_after_every_exit_handler_with_the_status(status):
    """The console entry ends the process itself, without the interpreter's teardown, but only
    after every other exit handler, with the output flushed and the command's status."""
    r = subprocess.run([sys.executable, "-c", _EXIT.format(status=status)], capture_output=True, text=True,
                       timeout=120, env=_BUFFERED)
    assert r.returncode == status, r.stderr
    assert r.stdout == "buffered, not flusheda handler registered by the command ran\n"


def test_the_console_entry_says_so_when_its_output_is_lost():
    """Output that cannot be flushed at the end (here into a pipe whose reader has gone) gives
    status 120, as the interpreter's own exit does, not the command's 0."""
    proc = subprocess.Popen([sys.executable, "-c", _EXIT.format(status=0)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, env=_BUFFERED)
    proc.stdout.close()  # long before the command has written anything
    assert proc.wait(timeout=120) == 120
