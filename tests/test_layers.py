"""The package's layers: imports flow one way and no module imports itself back.

Read from the source with ``ast`` (function-level imports included), so a lazy
import inside a function cannot hide a cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG_DIR = Path(__file__).resolve().parents[1] / "modboat_verify"

#: each layer may import the layers listed before it (and the shared base modules)
LAYERS = ("model", "kernel", "proof", "runtime", "testing", "sim", "commands")
BASE = {"errors", "_version"}
#: proof and runtime sit side by side: neither may import the other
SIBLINGS = {("proof", "runtime"), ("runtime", "proof")}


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
    files = {p: _module_name(p) for p in PKG_DIR.rglob("*.py")}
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
        graph[mod] = deps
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
            if dl is None or dl in BASE:
                continue
            if dl == "cli" or dl not in allowed or (layer, dl) in SIBLINGS:
                bad.append(f"{mod} -> {d}")
    assert bad == [], f"layer {layer!r} imports upward: {bad}"


def test_base_modules_import_no_layer():
    g = import_graph()
    for name in BASE:
        deps = g[f"modboat_verify.{name}"]
        assert not {d for d in deps if _layer(d) in LAYERS}, (name, deps)


def test_every_subpackage_says_what_it_may_import():
    for layer in LAYERS:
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


@pytest.mark.parametrize("old, new, name", [
    ("modboat_verify.checker", "modboat_verify.kernel.checker", "region_min"),
    ("modboat_verify.guard", "modboat_verify.runtime.guard", "Guard"),
    ("modboat_verify.obligations", "modboat_verify.proof.gamma", "gamma_max"),
    ("modboat_verify.fuzz", "modboat_verify.testing.campaign", "register_target"),
    ("modboat_verify.clearance", "modboat_verify.kernel.warmup", "warmup"),
])
def test_flat_module_paths_still_import(old, new, name):
    """Users' scripts written against the flat layout keep working: the old path gives the same objects."""
    import importlib

    old_mod = importlib.import_module(old)
    new_mod = importlib.import_module(new)
    assert getattr(old_mod, name) is getattr(new_mod, name)
    assert new_mod.__spec__.name == new  # the alias does not relabel the real module


def test_unknown_old_path_still_fails():
    import importlib

    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("modboat_verify.no_such_module")
