"""The package ships its type hints (py.typed) and its public API is annotated throughout."""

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
    # proofs and their independent check
    mv.write_proof, mv.check_proof, mv.cover_region, mv.Certificate.obligation,
    # model and kernel
    mv.check_motor_model, TailDesign.replace, mv.check_command, mv.screen_input, mv.CycleCommand.from_arrays,
    mv.CycleCommand.from_dict, mv.CycleCommand.from_json, mv.CycleCommand.to_json, mv.motor_angles,
    mv.transition_path, mv.equal_speed_corner, mv.amplitudes_for_forces, mv.command_for_forces,
    mv.command_for_wrench,
    # runtime
    mv.Guard.__init__, mv.Guard.event, mv.Decision.__init__, mv.AuditLog.__init__, mv.GuardProxy.__init__,
    mv.GuardProxy.handle, mv.GuardProxy.serve, mv.GuardProxy.run_in_thread,
    # sim
    mv.motor_study, mv.Simulator.__init__, mv.Simulator.run, mv.SimResult.to_npz, mv.SimResult.to_csv, mv.simulate,
    mv.ContactMonitor.__init__, mv.ContactMonitor.observe, mv.run_protocol, mv.run_experiments, mv.rise_time,
    mv.rms_after, mv.fit_drag, mv.fit_alpha, mv.read_mocap_csv, mv.read_thrust_csv,
]

#: Public functions whose annotations are still to come (their module is being reworked); listed by
#: qualified name, each one skipped by the sweep over ``__all__`` below and by nothing else.
PENDING: set[str] = set()


def _unannotated(fn) -> list[str]:
    """Parameters without an annotation, and ``"return"`` when the result has none (``__init__`` needs none)."""
    sig = inspect.signature(fn)
    missing = [p.name for p in sig.parameters.values()
               if p.name not in ("self", "cls") and p.annotation is inspect.Parameter.empty]
    if fn.__name__ != "__init__" and sig.return_annotation is inspect.Signature.empty:
        missing.append("return")
    return missing


def _resolve(fn) -> dict:
    """``typing.get_type_hints`` of ``fn``, with the names its module imports only for type checkers supplied."""
    from modboat_verify.proof.certificate import Certificate
    from modboat_verify.proof.executor import Executor
    from modboat_verify.proof.results import ObligationResult
    from modboat_verify.runtime.decision import Decision
    from modboat_verify.runtime.guard import Guard

    only_for_checkers = {"TailDesign": TailDesign, "Lattice": Lattice, "Executor": Executor,
                         "Certificate": Certificate, "ObligationResult": ObligationResult, "Guard": Guard,
                         "Decision": Decision}
    return typing.get_type_hints(fn, globalns={**vars(inspect.getmodule(fn)), **only_for_checkers})


def _public_callables():
    """Every function in ``modboat_verify.__all__``, and every public method (and ``__init__``) of its classes."""
    for name in mv.__all__:
        obj = getattr(mv, name)
        if inspect.isfunction(obj):
            yield obj
        elif inspect.isclass(obj) and obj.__module__.startswith("modboat_verify"):
            for key, member in vars(obj).items():
                if key.startswith("_") and key != "__init__":
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                elif isinstance(member, property):
                    member = member.fget
                if inspect.isfunction(member):
                    yield member


def test_py_typed_is_shipped():
    assert (Path(mv.__file__).parent / "py.typed").exists()


@pytest.mark.parametrize("fn", ANNOTATED, ids=lambda f: f.__qualname__)
def test_entry_point_is_annotated(fn):
    """Catches a public function whose parameters or result a type checker cannot see."""
    missing = _unannotated(fn)
    assert not missing, f"{fn.__qualname__}: {missing} unannotated"
    # and the annotations resolve
    _resolve(fn)


def test_whole_public_api_is_annotated():
    """A function or method added to the public API without annotations (or with ones that do not resolve) fails here."""
    found = list(_public_callables())
    assert len(found) > 150 and mv.Simulator.run in found and mv.Certificate.obligation in found
    missing, broken = [], []
    for fn in found:
        if fn.__qualname__ in PENDING:
            continue
        gaps = _unannotated(fn)
        if gaps:
            missing.append(f"{fn.__module__}.{fn.__qualname__}: {gaps}")
        try:
            _resolve(fn)
        except Exception as exc:  # noqa: BLE001 — report every name that does not resolve, not just the first
            broken.append(f"{fn.__module__}.{fn.__qualname__}: {type(exc).__name__}: {exc}")
    assert not missing, "unannotated: " + "; ".join(missing)
    assert not broken, "annotations that do not resolve: " + "; ".join(broken)


def test_pending_names_exist():
    """Every name excused above is still a public function (a renamed one must not stay excused)."""
    names = {fn.__qualname__ for fn in _public_callables()}
    assert PENDING <= names


def test_the_check_sees_what_is_missing():
    """The check itself: an unannotated parameter, a missing result and an unresolvable name are all caught."""

    def plain(a, b: int, *args, key=None, **kw: float):
        return a

    def unknown(a: NoSuchType) -> None:  # noqa: F821 — the name is missing on purpose
        return None

    assert _unannotated(plain) == ["a", "args", "key", "return"]
    assert _unannotated(mv.Simulator.__init__) == []
    with pytest.raises(NameError):
        _resolve(unknown)
