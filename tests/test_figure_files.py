"""Figure files are written atomically: a failed write leaves the old file, and no temporary."""

from __future__ import annotations

import pytest

matplotlib = pytest.importorskip("matplotlib")
from matplotlib.figure import Figure  # noqa: E402

from twolink.plot._render import save  # noqa: E402


def _figure():
    fig = Figure(figsize=(3, 2))
    fig.add_subplot().plot([0, 1], [1, 0])
    fig.subplots_adjust(left=0.3, right=0.8, bottom=0.3, top=0.8)  # a margin: the PNG is cropped in one render
    return fig


@pytest.mark.parametrize("name", ["f.png", "f.svg", "f.pdf"])
def test_a_figure_is_written_whole(tmp_path, name):
    path = save(_figure(), tmp_path / name, dpi=50)
    assert path.stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]  # no temporary left beside it


@pytest.mark.parametrize("name", ["f.png", "f.svg"])
def test_a_failed_write_leaves_the_old_file(tmp_path, name, monkeypatch):
    path = tmp_path / name
    path.write_bytes(b"old")
    fig = _figure()

    def broken(target, *args, **kwargs):
        # Half a file, then the failure (as a full disk or a drawing error would leave it).
        if hasattr(target, "write"):
            target.write(b"half")
        else:
            with open(target, "wb") as f:
                f.write(b"half")
        raise RuntimeError("disk full")

    monkeypatch.setattr(fig, "savefig", broken)  # every format but a cropped PNG
    monkeypatch.setattr("PIL.Image.Image.save", lambda image, target, *a, **k: broken(target))  # the cropped PNG
    with pytest.raises(RuntimeError, match="disk full"):
        save(fig, path, dpi=50)
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
