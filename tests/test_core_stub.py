"""The typed stub `twolink/_core.pyi` declares exactly what the compiled core exports, each
function with the core's own parameter names (from the signatures pyo3 records)."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from twolink import _core

STUB = Path(_core.__file__).with_name("_core.pyi")


def _declared() -> dict[str, ast.AST]:
    out: dict[str, ast.AST] = {}
    for node in ast.parse(STUB.read_text(encoding="utf-8")).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out.setdefault(node.name, node)  # an @overload's first signature
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
        elif isinstance(node, ast.Assign):
            out.update({t.id: node for t in node.targets if isinstance(t, ast.Name)})
    return {k: v for k, v in out.items() if not k.startswith("_") or k == "__version__"}


def _exported() -> set[str]:
    return {k for k in vars(_core) if not k.startswith("_") or k == "__version__"}


def test_the_stub_declares_what_the_core_exports():
    assert set(_declared()) == _exported()


def _shape(node: ast.FunctionDef) -> list[tuple[str, bool, bool]]:
    """(name, keyword-only, has a default) of each parameter of a stubbed function."""
    a = node.args
    positional = [*a.posonlyargs, *a.args]
    defaults = [False] * (len(positional) - len(a.defaults)) + [True] * len(a.defaults)
    out = [(p.arg, False, d) for p, d in zip(positional, defaults)]
    out += [(p.arg, True, d is not None) for p, d in zip(a.kwonlyargs, a.kw_defaults)]
    return [o for o in out if o[0] != "self"]


@pytest.mark.parametrize("name", sorted(k for k, v in _declared().items() if isinstance(v, ast.FunctionDef)))
def test_each_function_has_the_cores_parameters(name):
    """Names, order, keyword-only or not, and which have defaults."""
    runtime = [(p.name, p.kind is p.KEYWORD_ONLY, p.default is not p.empty)
               for p in inspect.signature(getattr(_core, name)).parameters.values()]
    assert _shape(_declared()[name]) == runtime


def _runtime_shape(f) -> list[tuple[str, bool, bool]]:
    return [(p.name, p.kind is p.KEYWORD_ONLY, p.default is not p.empty)
            for p in inspect.signature(f).parameters.values() if p.name not in ("self", "slf")]


@pytest.mark.parametrize("name", sorted(k for k, v in _declared().items() if isinstance(v, ast.ClassDef)))
def test_each_class_has_the_cores_methods(name):
    """Every public method (and the context manager's) is stubbed, each with the core's
    parameters, the constructor's included."""
    cls, node = getattr(_core, name), _declared()[name]
    stubbed = {n.name: n for n in node.body if isinstance(n, ast.FunctionDef)}
    public = {k for k in vars(cls) if not k.startswith("_") or k in ("__enter__", "__exit__")}
    assert public <= set(stubbed)
    assert _shape(stubbed["__init__"]) == _runtime_shape(cls)
    for method in public:
        assert _shape(stubbed[method]) == _runtime_shape(getattr(cls, method)), method
