"""The package's layers: imports flow one way and no module imports itself back.

Read from the source with ``ast`` (function-level imports included), so a lazy
import inside a function cannot hide a cycle.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

PKG_DIR = Path(__file__).resolve().parents[1] / "modboat_verify"

#: each layer may import the layers listed before it (and the shared base modules)
LAYERS = ("model", "kernel", "proof", "design_tools", "runtime", "testing", "sim", "identification", "commands")
BASE = {"errors", "_version"}
#: proof and runtime sit side by side, and so do the design tools and runtime: neither may import the other
SIBLINGS = {("proof", "runtime"), ("runtime", "proof"), ("design_tools", "runtime"), ("runtime", "design_tools")}
#: the independent checker stands apart: of the package it may import only the base modules
CHECKER = "independent"
#: the one declared call upward: certify asks the design tools for its hints (lazily, only when asked)
UPWARD_EXCEPTIONS = {("modboat_verify.proof.certification", "modboat_verify.design_tools.hints")}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG_DIR.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(mod: str, is_pkg: bool, node: ast.ImportFrom) -> list[str]:
    if node.level == 0:
        base = node.module or ""
        if not base.startswith("modboat_verify"):
            return []
        targets = [base]
    else:
        pkg = mod.split(".") if is_pkg else mod.split(".")[:-1]
        pkg = pkg[: len(pkg) - (node.level - 1)]
        base = ".".join(pkg + ([node.module] if node.module else []))
        targets = [base]
    # "from pkg import name": name may be a submodule
    return targets + [f"{base}.{a.name}" for a in node.names]


def import_graph() -> dict[str, set[str]]:
    return {m: set(d) for m, d in _import_graph(PKG_DIR).items()}


@functools.cache
def _import_graph(pkg_dir: Path) -> dict[str, frozenset[str]]:
    files = {p: _module_name(p) for p in pkg_dir.rglob("*.py")}
    known = set(files.values())
    graph: dict[str, set[str]] = {}
    for path, mod in files.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                deps.update(t for t in _resolve(mod, path.name == "__init__.py", node) if t in known)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name in known)
        deps.discard(mod)
        graph[mod] = frozenset(deps)
    return graph


def _layer(mod: str) -> str | None:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else None


def test_graph_is_not_empty():
    g = import_graph()
    assert "modboat_verify.kernel.checker" in g
    assert "modboat_verify.kernel.clearance" in g["modboat_verify.kernel.checker"]


def test_no_import_cycles():
    g = import_graph()
    # the root package only re-exports: it imports everything and nothing imports it
    g = {m: {d for d in deps if d != "modboat_verify"} for m, deps in g.items() if m != "modboat_verify"}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(g.get(m, ())):
            if state.get(d) == 1:
                cycle = stack[stack.index(d):] + [d]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m)


def test_nothing_imports_the_root_package():
    g = import_graph()
    offenders = sorted(m for m, deps in g.items() if "modboat_verify" in deps and m != "modboat_verify")
    assert offenders == []


@pytest.mark.parametrize("layer", LAYERS)
def test_layer_imports_only_lower_layers(layer):
    g = import_graph()
    allowed = set(LAYERS[: LAYERS.index(layer) + 1])
    bad = []
    for mod, deps in g.items():
        if _layer(mod) != layer:
            continue
        for d in deps:
            dl = _layer(d)
            if dl is None or dl in BASE or (mod, d) in UPWARD_EXCEPTIONS:
                continue
            if dl == CHECKER:
                continue  # may be used by anything above the model (commands run it); checked below
            if dl == "cli" or dl not in allowed or (layer, dl) in SIBLINGS:
                bad.append(f"{mod} -> {d}")
    assert bad == [], f"layer {layer!r} imports upward: {bad}"


def test_the_checker_imports_nothing_it_checks():
    """The independent checker's modules import, of the package, only the base modules and each other."""
    g = import_graph()
    mods = [m for m in g if _layer(m) == CHECKER]
    assert len(mods) >= 4, mods  # the package and its three checkers
    bad = [f"{m} -> {d}" for m in mods for d in g[m] if _layer(d) not in (CHECKER, *BASE)]
    assert bad == []


def test_only_declared_exceptions_import_upward():
    """The exception list is not a blanket: each entry is a real import, and nothing else uses one."""
    g = import_graph()
    for mod, dep in UPWARD_EXCEPTIONS:
        assert dep in g[mod], f"{mod} no longer imports {dep}: drop the exception"


def test_base_modules_import_no_layer():
    g = import_graph()
    for name in BASE:
        deps = g[f"modboat_verify.{name}"]
        assert not {d for d in deps if _layer(d) in LAYERS}, (name, deps)


def test_every_subpackage_says_what_it_may_import():
    for layer in (*LAYERS, CHECKER):
        doc = ast.get_docstring(ast.parse((PKG_DIR / layer / "__init__.py").read_text()))
        assert doc and "May import" in doc, layer


def test_planted_cycle_is_found(tmp_path, monkeypatch):
    """The cycle detector itself: a two-module cycle in a scratch package must be reported."""
    pkg = tmp_path / "modboat_verify"
    (pkg / "model").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "model" / "__init__.py").write_text('"""May import: nothing."""')
    (pkg / "model" / "a.py").write_text("def f():\n    from .b import g\n")
    (pkg / "model" / "b.py").write_text("from .a import f\n")
    monkeypatch.setattr(__import__(__name__), "PKG_DIR", pkg)
    with pytest.raises(pytest.fail.Exception, match="import cycle"):
        test_no_import_cycles()


@pytest.mark.parametrize("old", ["modboat_verify.checker", "modboat_verify.guard", "modboat_verify.obligations",
                                 "modboat_verify.proof.check_proof", "modboat_verify.sim.identify"])
def test_old_module_paths_are_gone(old):
    """The flat layout's paths and the moved modules' old homes no longer import: one path per module."""
    import importlib

    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(old)


def test_unknown_old_path_still_fails():
    import importlib

    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("modboat_verify.no_such_module")
