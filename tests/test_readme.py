"""The README's examples and the docstrings' examples run, so an example that stops working
fails CI (issue 17).

Every fenced ```python block of README.md is executed, in order, in one namespace (as a reader
would paste them one after another), in a temporary working directory with matplotlib's
non-interactive Agg backend. A block fenced as ```python no-run is skipped: only commands that
need a cluster (a Dask scheduler on other hosts) may be marked so, and at most `MAX_NO_RUN` of
them. The `>>>` examples of the public modules run under doctest.
"""

from __future__ import annotations

import doctest
import importlib
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
MAX_NO_RUN = 2
#: A fence opening at the start of a line: ```python, optionally followed by words (no-run).
_FENCE = re.compile(r"^```python(?P<info>[^\n`]*)\n(?P<code>.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)


def readme_blocks(text: str) -> list[tuple[int, str, bool]]:
    """(line, code, run) for every fenced python block of ``text``; run is False for no-run."""
    out = []
    for m in _FENCE.finditer(text):
        words = m.group("info").split()
        unknown = set(words) - {"no-run"}
        if unknown:
            raise ValueError(f"README.md line {text.count(chr(10), 0, m.start()) + 1}: unknown fence "
                             f"words {sorted(unknown)} (only 'no-run')")
        out.append((text.count("\n", 0, m.start()) + 1, m.group("code"), "no-run" not in words))
    return out


def test_block_extraction():
    text = ("intro\n```python\nx = 1\n```\ntext ```python inline``` here\n"
            "```python no-run\nClient('host:8786')\n```\n    indented\n```\nnot python\n```\n")
    blocks = readme_blocks(text)
    assert [(line, run) for line, _, run in blocks] == [(2, True), (6, False)]
    assert blocks[0][1] == "x = 1\n"
    with pytest.raises(ValueError, match="unknown fence words"):
        readme_blocks("```python norun\nx\n```\n")


def test_readme_blocks_run(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    blocks = readme_blocks(README.read_text(encoding="utf-8"))
    assert blocks, "README.md has no python blocks"
    skipped = [line for line, _, run in blocks if not run]
    assert len(skipped) <= MAX_NO_RUN, f"too many no-run blocks, at lines {skipped}: only cluster commands may be"
    monkeypatch.chdir(tmp_path)  # blocks that write files (checkpoints, saved maps) write here
    namespace: dict = {"__name__": "__readme__"}
    try:
        for line, code, run in blocks:
            if not run:
                continue
            try:
                exec(compile(code, f"README.md:{line}", "exec"), namespace)
            except Exception as e:
                raise AssertionError(f"the README block at line {line} fails: {type(e).__name__}: {e}") from e
    finally:
        plt.close("all")


#: The public modules whose docstrings' examples run.
MODULES = ("twolink", "twolink.cycle", "twolink.strokes", "twolink.maps", "twolink.fields", "twolink.geometry",
           "twolink.linearized", "twolink.units", "twolink.optimize", "twolink.plot", "twolink.plot.fig4",
           "twolink.plot.geometry", "twolink.plot.drawing", "twolink.plot.gaits", "twolink.cli")


def test_docstring_examples_exist():
    """At least the core's entry points carry examples."""
    finder = doctest.DocTestFinder()
    found = sum(len(t.examples) for name in MODULES for t in finder.find(importlib.import_module(name)))
    assert found >= 10, found


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(name)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    runner = doctest.DocTestRunner(optionflags=flags)
    try:
        for test in doctest.DocTestFinder().find(module, name):
            if test.examples:
                runner.run(test)
    finally:
        plt.close("all")
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} docstring examples of {name} fail (see above)"


# --------------------------------------------------------------------------------------------
# The README's numbers are those benches/readme_figures.py computes now


def _figures_script():
    import importlib.util

    path = README.parent / "benches" / "readme_figures.py"
    spec = importlib.util.spec_from_file_location("readme_figures", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("section", ["fig4", "collocation", "physical", "accuracy"])
def test_readme_quotes_the_figures_script(section):
    """Every phrase in which the README quotes a figure of ``section`` is what the script
    computes today: after a change that moves a figure, rerun `python benches/readme_figures.py
    --out docs/readme-figures.md` and update the README."""
    script = _figures_script()
    compute = {"fig4": script.fig4, "collocation": script.collocation, "physical": script.physical,
               "accuracy": script.accuracy}[section]
    text = " ".join(README.read_text(encoding="utf-8").split())
    missing = [p for p in script.PHRASES[section](compute()) if " ".join(p.split()) not in text]
    assert not missing, f"README.md does not say (rerun benches/readme_figures.py): {missing}"


def test_scan_summary_reads_the_accuracy_scan():
    script = _figures_script()
    s = script.scan_summary(script.SCAN.read_text(encoding="utf-8"))
    assert s["K"] == 10 and s["wrong"] == 0 and s["nan_ok"] is True
    assert set(s["counts"]) == {"auto→collocation", "auto→dopri5", "collocation", "dopri5"}
    assert s["worst"][0] >= s["worst_scalar"][0] > 0
    with pytest.raises(ValueError, match="not the output"):
        script.scan_summary("nothing here")


# --------------------------------------------------------------------------------------------
# What the README points to exists


_PATH = re.compile(r"\]\((?!https?:)([^)#\s]+)\)|`((?:\.ci|benches|docs|examples|python|rust|scripts|tests)/[^`\s]*)`")


def test_readme_paths_exist():
    root = README.parent
    paths = {a or b for a, b in _PATH.findall(README.read_text(encoding="utf-8"))}
    assert paths, "no paths found"
    missing = sorted(p for p in paths if not ((root / p).exists() or ("*" in p and any(root.glob(p)))))
    assert not missing, f"README.md cites files that are not in the repository: {missing}"


def test_nothing_cites_a_model_file_outside_the_repository():
    """The model is docs/model.md; the old citations of an upper-case model file, which the
    repository does not contain, are gone."""
    import subprocess

    root = README.parent
    old = "MODEL" + ".md"
    try:
        files = subprocess.run(["git", "-C", str(root), "ls-files"], capture_output=True, text=True,
                               check=True, timeout=30).stdout.split()
    except (OSError, subprocess.SubprocessError):
        pytest.skip("not a git checkout")
    hits = []
    for name in files:
        if name.endswith((".py", ".pyi", ".rs", ".md", ".toml", ".sh")) and (root / name).is_file():
            if old in (root / name).read_text(encoding="utf-8", errors="replace"):
                hits.append(name)
    assert not hits, f"{old} cited in {hits}: cite docs/model.md"


def test_readme_figures_script_writes_its_report(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "figures.md"
    r = subprocess.run([sys.executable, str(README.parent / "benches" / "readme_figures.py"), "--only", "physical",
                        "accuracy", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    text = out.read_text(encoding="utf-8")
    assert text == r.stdout
    assert text.startswith("# The README's figures") and " UTC, commit " in text and "logical cores" in text
    assert "## Physical units" in text and "at the fastest shape change" in text
    assert "## Accuracy" in text and "converged but wrong: 0" in text


def test_the_documented_physical_signature_is_the_real_one():
    import inspect

    import twolink

    text = " ".join(README.read_text(encoding="utf-8").split())
    m = re.search(r"`twolink\.physical\(([^`]*)\)`", text)
    assert m, "README.md no longer documents twolink.physical(...)"
    documented = [p.strip() for p in m.group(1).split(",")]
    real = []
    for name, p in inspect.signature(twolink.physical).parameters.items():
        if p.kind is inspect.Parameter.KEYWORD_ONLY and "*" not in real:
            real.append("*")
        real.append(name if p.default is inspect.Parameter.empty else f"{name}={p.default!r}")
    assert documented == real, f"README.md documents physical({', '.join(documented)}), the code has ({', '.join(real)})"
