"""A result that is not converged never looks like a number where it is shown: its repr, the
map's repr, the command line's summary and the figures (issue 17). The NaN figures themselves
are tested in test_accuracy.py; here, what a reader sees."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twolink
from twolink import cli, maps

# Collocation forced at drag ratio 1e-3 does not resolve the large strokes (rows 2, 3) of this
# grid within its 512 points: a map with both converged and failed points, in half a second.
MIXED = dict(alpha0=np.linspace(1.0, 6.2, 4), gamma=np.geomspace(0.01, 1.0, 3), drag_ratio=1e-3,
             integrator="collocation", progress=False)


@pytest.fixture(scope="module")
def mixed():
    m = twolink.efficiency_map(MIXED["alpha0"], MIXED["gamma"], **{k: v for k, v in MIXED.items()
                                                                   if k not in ("alpha0", "gamma")})
    assert m.converged.any() and not m.converged.all(), m.status
    return m


@pytest.fixture(scope="module")
def failed(mixed):
    """The mixed map's failed rows alone: no point converged."""
    rows = ~mixed.converged.any(axis=1)
    return twolink.efficiency_map(mixed.alpha0[rows], mixed.gamma, **{k: v for k, v in MIXED.items()
                                                                     if k not in ("alpha0", "gamma")})


def test_a_failed_cycle_shows_nan_and_its_status():
    c = twolink.limit_cycle(2.0, 1e-5, integrator="dopri5", max_periods=2)
    assert not c.converged
    text = repr(c)
    for name in ("theta0", "dx", "dy", "mean_speed", "efficiency", "floquet"):
        assert f"{name}=nan" in text, text
    assert "status='not converged'" in text and "message=" in text
    assert math.isfinite(c.last_iterate["efficiency"])  # kept for diagnosis, under another name
    # what needs the cycle says that it was not found (not that some argument is NaN)
    for use in (lambda: c.trajectory([0.0, 1.0]), lambda: c.enclosed_area, c.stokes_displacement):
        with pytest.raises(ValueError, match="did not converge"):
            use()


def test_the_map_figures_of_failed_points_are_nan(mixed):
    bad = ~mixed.converged
    for name in ("efficiency", "mean_speed", "dx", "dy", "theta0", "mean_power", "floquet"):
        assert np.isnan(getattr(mixed, name)[bad]).all(), name
        assert np.isfinite(getattr(mixed, name)[~bad]).all(), name
    ds = mixed.to_xarray()
    assert np.array_equal(np.isnan(ds["efficiency"].values), bad)
    assert np.array_equal(ds["converged"].values, ~bad)


def test_the_map_repr_counts_failures_and_says_when_nothing_converged(mixed, failed):
    assert f"not converged {int((~mixed.converged).sum())}" in repr(mixed)
    assert "best efficiency 0.00" in repr(mixed)
    assert not failed.converged.any()
    assert "no point converged" in repr(failed) and "nan" not in repr(failed)
    assert failed.peaks() == []


def test_maps_with_failed_points_still_draw(mixed, failed, tmp_path):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.collections import QuadMesh

    for m in (mixed, failed):
        fig = twolink.plot.efficiency_map(m)
        try:
            ax = fig.axes[0]
            assert any(isinstance(c, QuadMesh) for c in ax.collections)
            fig.savefig(tmp_path / "map.png")
        finally:
            plt.close(fig)
    assert (tmp_path / "map.png").stat().st_size > 0


def test_the_command_line_summary_never_prints_nan_figures(monkeypatch, failed, mixed, tmp_path, capsys):
    for m, expect in ((failed, "none, no point converged"), (mixed, "best efficiency E = ")):
        monkeypatch.setattr(maps, "efficiency_map", lambda *a, _m=m, **k: _m)
        code = cli.main(["map", "--alpha0", "1:6.2:4", "--gamma", "0.01:1:3:log", "--no-progress",
                         "--out", str(tmp_path / "m.png"), "--data", str(tmp_path / "m.npz")])
        out = capsys.readouterr().out
        assert code == 0, out
        assert expect in out and "nan" not in out.lower(), out
        assert f"points not converged: {int((~m.converged).sum())} of {m.converged.size}" in out
        back = twolink.EfficiencyMap.load(tmp_path / "m.npz")
        assert np.array_equal(np.isnan(back.efficiency), ~m.converged)
