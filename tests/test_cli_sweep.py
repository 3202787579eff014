"""`twolink sweep` and `twolink plot` (issue 16): dims in command-line order, resume, a slice
in the Fig. 4 layout, one-line errors."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import twolink
from twolink.cli import main

pytest.importorskip("zarr")


def test_sweep_then_plot_a_slice(tmp_path, capsys):
    store = tmp_path / "s.zarr"
    argv = ["sweep", "--gamma", "0.1:10:4:log", "--alpha0", "0.5:6:5", "--drag-ratio", "0.3,0.5", "--integrator",
            "dopri5", "--store", str(store), "--no-progress", "--chunk", "7"]
    assert main(argv) == 0
    assert "gamma 4 × alpha0 5 × drag_ratio 2 = 40 points" in capsys.readouterr().out
    ds = twolink.open_sweep(store)
    assert ds["efficiency"].dims == ("gamma", "alpha0", "drag_ratio")
    s = twolink.sweep(gamma=np.geomspace(0.1, 10, 4), alpha0=np.linspace(0.5, 6, 5), drag_ratio=[0.3, 0.5],
                      integrator="dopri5", progress=False)
    assert np.array_equal(ds["efficiency"].values, s.efficiency)
    assert main(argv) == 0  # again: everything is there, nothing computed
    out = tmp_path / "slice.png"
    assert main(["plot", str(store), "--slice", "drag_ratio=0.31", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert "(drag_ratio = 0.3)" in capsys.readouterr().out
    m = twolink.sweeps.slice_map(ds, drag_ratio=0.5)
    assert np.array_equal(m.efficiency, s.efficiency[:, :, 1].T) and m.settings["drag_ratio"] == 0.5


@pytest.mark.parametrize("argv, match", [
    (["plot", "{store}", "--out", "x.png"], "give drag_ratio=VALUE"),
    (["plot", "{store}", "--slice", "rtol=1", "--out", "x.png"], "cannot slice along rtol"),
    (["plot", "{store}", "--slice", "drag_ratio", "--out", "x.png"], "--slice must be AXIS=VALUE"),
    (["plot", "{store}", "--slice", "drag_ratio=0.5", "--out", "x.txt"], "--out must end in"),
    (["plot", "{tmp}/none.zarr", "--out", "x.png"], "is not a sweep store"),
    (["sweep", "--alpha0", "0.5:6:3", "--gamma", "1", "--store", "{tmp}/file.txt"],
     "--store must be a directory path, got .*file.txt', which is a file"),
    (["sweep", "--alpha0", "0.5:6:3", "--gamma", "1", "--drag-ratio", "0.5,2", "--store", "{tmp}/b.zarr"],
     r"drag_ratio must be .*got 2"),
])
def test_errors_are_one_line(tmp_path, capsys, argv, match):
    store = tmp_path / "s.zarr"
    (tmp_path / "file.txt").write_text("mine")
    main(["sweep", "--alpha0", "1,2", "--gamma", "0.3,1", "--drag-ratio", "0.3,0.5", "--store", str(store),
          "--no-progress"])
    capsys.readouterr()
    argv = [a.format(store=store, tmp=tmp_path) for a in argv]
    assert main(argv + (["--no-progress"] if argv[0] == "sweep" else [])) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"twolink {argv[0]}: error:"), err
    assert __import__("re").search(match, err), err


def test_sweep_over_the_aspect_ratio(tmp_path, capsys):
    store = tmp_path / "h.zarr"
    assert main(["sweep", "--alpha0", "1,2", "--gamma", "0.5", "--hydrodynamics", "sbt", "--aspect-ratio", "20,100",
                 "--store", str(store), "--no-progress"]) == 0
    ds = twolink.open_sweep(store)
    assert ds["efficiency"].dims == ("alpha0", "aspect_ratio")
    s = twolink.sweep(alpha0=[1.0, 2.0], gamma=0.5, hydrodynamics="sbt", aspect_ratio=[20.0, 100.0], progress=False)
    assert np.array_equal(ds["efficiency"].values, s.efficiency)


def test_ctrl_c_is_one_line_saying_what_is_kept(tmp_path, capsys, monkeypatch):
    # It was two lines: the hint, then "interrupted".
    from twolink import sweeps

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweeps, "sweep", interrupted)
    store = tmp_path / "s.zarr"
    rc = main(["sweep", "--store", str(store), "--alpha0", "1,2", "--gamma", "0.5,1", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 130
    assert err == f"interrupted: finished chunks are kept in {store}; run the same command again to resume\n"
