"""The package ships its type hints (py.typed) and the main entry points are annotated throughout."""

from __future__ import annotations

import inspect
import typing
from pathlib import Path

import pytest

import modboat_verify as mv
from modboat_verify.model.design import TailDesign
from modboat_verify.model.lattice import Lattice

ANNOTATED = [
    mv.signed_clearance, mv.collides, mv.collision_map, mv.kernel_error_bound, mv.lipschitz_constant,
    mv.pair_offset, mv.wrap_angle, TailDesign.from_toml, TailDesign.piecewise_linear, TailDesign.radius,
    Lattice.__init__, Lattice.from_cells, Lattice.from_ascii, Lattice.from_file, mv.allocate, mv.drag_coefficients,
    mv.Guard.check, mv.read_audit, mv.summarize, mv.certify, mv.gamma_max, mv.replay, mv.run_campaign,
    mv.certificate_schema,
]


def test_py_typed_is_shipped():
    assert (Path(mv.__file__).parent / "py.typed").exists()


@pytest.mark.parametrize("fn", ANNOTATED, ids=lambda f: f.__qualname__)
def test_entry_point_is_annotated(fn):
    """Catches a public function whose parameters or result a type checker cannot see."""
    sig = inspect.signature(fn)
    missing = [p.name for p in sig.parameters.values()
               if p.name not in ("self", "cls") and p.annotation is inspect.Parameter.empty]
    assert not missing, f"{fn.__qualname__}: {missing} unannotated"
    if fn.__name__ != "__init__":
        assert sig.return_annotation is not inspect.Signature.empty, f"{fn.__qualname__}: no return annotation"
    # and the annotations resolve (names imported only for type checkers are supplied here)
    from modboat_verify.proof.executor import Executor

    ns = {**vars(inspect.getmodule(fn)), "TailDesign": TailDesign, "Lattice": Lattice, "Executor": Executor}
    typing.get_type_hints(fn, globalns=ns)
