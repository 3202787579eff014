"""The command line's failures (issue 11): every one is a single line on stderr and exit status
2, never a traceback; output paths are checked before any work starts; values that start
with '-' parse, and out-of-range ones get the library's range message."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from twolink import cli

SMALL = ["--alpha0", "1:2:2", "--gamma", "0.5:1:2", "--no-progress"]


def run(argv, capsys):
    try:
        rc = cli.main(argv)
    except SystemExit as e:  # argparse's errors
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line(rc, err, *says):
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("twolink"), err
    assert "Traceback" not in err
    for s in says:
        assert s in err, err


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a map or an optimisation starts."""
    import twolink.maps
    import twolink.optimize
    import twolink.sweeps

    def refuse(*a, **k):
        raise AssertionError("work started before the arguments were checked")

    monkeypatch.setattr(twolink.maps, "efficiency_map", refuse)
    monkeypatch.setattr(twolink.optimize, "optimize_stroke", refuse)
    monkeypatch.setattr(twolink.sweeps, "sweep", refuse)


@pytest.mark.parametrize("option", ["--data", "--out"])
def test_output_path_that_is_a_directory_is_refused_before_work(tmp_path, capsys, no_work, option):
    suffix = ".npz" if option == "--data" else ".png"
    target = tmp_path / f"here{suffix}"
    target.mkdir()
    other = "--out" if option == "--data" else "--data"
    rc, _, err = run(["map", *SMALL, option, str(target), other, str(tmp_path / f"x{'.png' if other == '--out' else '.npz'}")],
                     capsys)
    assert_one_line(rc, err, option, "is a directory")


@pytest.mark.parametrize("option", ["--data", "--out"])
def test_output_path_below_a_file_is_refused_before_work(tmp_path, capsys, no_work, option):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    path = blocker / ("d.npz" if option == "--data" else "f.png")
    rc, _, err = run(["map", *SMALL, option, str(path)], capsys)
    assert_one_line(rc, err, option, "is a file")


def test_missing_output_directories_are_made_before_work(tmp_path, capsys, no_work):
    data = tmp_path / "new" / "deeper" / "d.npz"
    rc, _, err = run(["map", *SMALL, "--data", str(data), "--out", str(tmp_path / "f.png")], capsys)
    assert rc == 2 and "work started" in err  # the check passed; the (refused) work came next
    assert data.parent.is_dir()


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_directory_is_refused_before_work(tmp_path, capsys, no_work):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        rc, _, err = run(["map", *SMALL, "--data", str(ro / "d.npz")], capsys)
    finally:
        ro.chmod(0o700)
    assert_one_line(rc, err, "--data", "writable")


def test_figures_dir_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "f"
    f.write_text("x")
    rc, _, err = run(["figures", str(f)], capsys)
    assert_one_line(rc, err, "DIR must be a directory")


@pytest.mark.parametrize("sub, argv", [
    ("animate", ["--out", "DIR"]),
    ("swimmer", ["--out", "DIR"]),
    ("fig2", ["--out", "DIR"]),
    ("optimize", ["--out", "DIR"]),
])
def test_every_subcommand_checks_its_output_first(tmp_path, capsys, no_work, sub, argv):
    d = tmp_path / ("x.gif" if sub == "animate" else "x.png")
    d.mkdir()
    rc, _, err = run([sub, *[str(d) if a == "DIR" else a for a in argv]], capsys)
    assert_one_line(rc, err, "--out", "is a directory")


@pytest.mark.parametrize("argv", [["--alpha0", "-1:2:3"], ["--alpha0=-1:2:3"], ["--alpha0", "-.5:2:3"]])
def test_negative_grid_parses_and_gets_the_range_error(capsys, argv):
    rc, _, err = run(["map", *argv], capsys)
    assert_one_line(rc, err, "--alpha0", "alpha0 must be finite real numbers in [0.0001, 2π)")
    assert "expected one argument" not in err


@pytest.mark.parametrize("sub, argv, says", [
    ("swimmer", ["--gamma", "-0.5"], "gamma must be a finite real number in [1e-06, 1000], got -0.5"),
    ("swimmer", ["--alpha0", "-3"], "alpha0 must be a finite real number in [0.0001, 2π), got -3"),
    ("map", ["--drag-ratio", "-1"], "drag_ratio must be a finite real number in [0.001, 1], got -1"),
    ("map", ["--rtol", "-inf"], "rtol must be"),
    ("map", ["--threads", "-2"], "threads must be an integer in [1, 65536], got -2"),
    ("map", ["--threads", str(10 ** 30)], "threads must be an integer in [1, 65536]"),
    ("fig2", ["--gamma", "1e400"], "gamma must be a finite real number in [1e-06, 1000], got inf"),
    ("fig3", ["--alpha0", "1,nan"], "alpha0 must be finite real numbers in [0.0001, 2π), got nan at index 1"),
    ("animate", ["--fps", "0"], "fps must be an integer in [1, 100], got 0"),
    ("optimize", ["--harmonics", "99"], "harmonics must be an integer in [1, 16], got 99"),
    ("optimize", ["--objective", "nope"], "invalid choice"),
    # An empty field was skipped ("1,,2" drew α0 = 1 and 2).
    ("fig3", ["--alpha0", "1,,2"], "expected numbers separated by commas (A,B,...), got '1,,2'"),
    ("fig3", ["--alpha0", "1,"], "expected numbers separated by commas"),
    # The direction and the hinge range go through optimize_stroke's own checks.
    ("optimize", ["--direction", "1,nan"], "direction must be a finite real number, got nan"),
    ("optimize", ["--direction", "inf"], "direction must be a finite real number, got inf"),
    ("optimize", ["--alpha-range", "1:1"], "alpha_range must be (lo, hi) with 0 <= lo < hi < 2π"),
    ("optimize", ["--alpha-range", "0:1e-7"], "at least 1e-6 of it within [0.001,"),
    # The API's bound (it said 1000 where optimize_stroke takes 10000).
    ("optimize", ["--starts", "10001"], "starts must be an integer in [1, 10000], got 10001"),
    # sweep's --chunk has its own name and the API's range (it said "threads must be ... [1, 65536]").
    ("sweep", ["--chunk", "0"], "argument --chunk: chunk must be an integer in [1, 16777216], got 0"),
    ("sweep", ["--chunk", "16777217"], "chunk must be an integer in [1, 16777216], got 16777217"),
    # --max-periods is refused unless an integer (1.5 was truncated to 1, 2.5 ran as 2, inf an OverflowError).
    ("sweep", ["--max-periods", "2.5"], "argument --max-periods: max_periods must be an integer in [2, 100000], got 2.5"),
    ("sweep", ["--max-periods", "1.5"], "max_periods must be an integer in [2, 100000], got 1.5"),
    ("sweep", ["--max-periods", "inf"], "argument --max-periods: max_periods must be an integer in [2, 100000], got inf"),
    ("sweep", ["--max-periods", "nan"], "argument --max-periods: max_periods must be an integer in [2, 100000], got nan"),
    ("sweep", ["--max-periods", "10,20.5"], "max_periods must be an integer in [2, 100000], got 20.5"),
    ("sweep", ["--max-periods", "1"], "max_periods must be an integer in [2, 100000], got 1"),
    # Empty items are refused, as fig3's (they were dropped: "1,,2" swept α0 = 1 and 2).
    ("sweep", ["--alpha0", "1,,2"], "argument --alpha0: expected numbers separated by commas (A,B,...), got '1,,2'"),
    ("sweep", ["--integrator", "auto,"], "argument --integrator: expected names separated by commas (A,B,...), got 'auto,'"),
    ("sweep", ["--kinematics", ",rft"], "argument --kinematics: expected names separated by commas"),
])
def test_bad_values_get_the_librarys_wording(capsys, no_work, sub, argv, says):
    rc, _, err = run([sub, *argv, *(["--store", "never-made.zarr"] if sub == "sweep" else [])], capsys)
    assert_one_line(rc, err, says)


def test_optimize_at_a_gamma_out_of_range_is_one_line(capsys):
    # Was a RuntimeError traceback.
    rc, _, err = run(["optimize", "--gamma", "1e-300"], capsys)
    assert_one_line(rc, err, "gamma must be a finite real number in [1e-06, 1000], got 1e-300")


def test_any_failure_inside_a_command_is_one_line(tmp_path, capsys, monkeypatch):
    def boom(args):
        raise OSError("disk full\nsecond line")

    monkeypatch.setattr(cli, "cmd_fig2", boom)
    parser = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: _with(parser(), "fig2", boom))
    rc, _, err = run(["fig2", "--out", str(tmp_path / "f.png")], capsys)
    assert_one_line(rc, err, "OSError: disk full second line")


def _with(parser, sub, func):
    for action in parser._actions:
        if hasattr(action, "choices") and isinstance(action.choices, dict) and sub in action.choices:
            action.choices[sub].set_defaults(func=func)
    return parser


def test_no_traceback_from_a_real_process(tmp_path):
    r = subprocess.run([sys.executable, "-m", "twolink", "map", "--alpha0", "-1:2:3"], capture_output=True,
                       text=True, timeout=60, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stderr.count("\n") == 1, r.stderr


@pytest.mark.parametrize("below", [True, False])
def test_sweep_store_at_or_below_a_file_is_one_line(tmp_path, capsys, no_work, below):
    # Was "FileExistsError: ..." for a store below a file.
    (tmp_path / "afile").write_text("")
    store = tmp_path / "afile" / "x.zarr" if below else tmp_path / "afile"
    rc, _, err = run(["sweep", "--alpha0", "1,2", "--gamma", "0.3", "--no-progress", "--store", str(store)], capsys)
    assert_one_line(rc, err, "--store must", "is a file")
    assert "FileExistsError" not in err


@pytest.mark.parametrize("argv", [["map", "--alpha0", "1:2:1000000000", "--gamma", "0.1:1:3"],
                                  ["sweep", "--alpha0", "1:2:3", "--gamma", "0.3:1:100000000:log"]])
def test_an_axis_too_large_is_refused_before_its_array_is_made(capsys, no_work, argv, monkeypatch):
    # 1e9 points made an 8 GB array while the arguments were parsed: a MemoryError traceback,
    # or the out-of-memory killer. The arrays themselves must not be asked for.
    import numpy as np

    def refusing(make):
        def made(start, stop, n, *a, **k):
            assert n <= 1000, "the large axis was made"
            return make(start, stop, n, *a, **k)
        return made

    monkeypatch.setattr(np, "linspace", refusing(np.linspace))
    monkeypatch.setattr(np, "geomspace", refusing(np.geomspace))
    assert_one_line(*run(argv, capsys)[::2], "N must be at most 10,000,000 points an axis")
