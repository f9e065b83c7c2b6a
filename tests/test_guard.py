"""The runtime guard: verdicts against an independent oracle, malformed input, stops, repair, state.

The oracle is the shapely reference (:func:`reference_clearance`) sampled along
the regions a released command sweeps — nothing of the guard's kernels,
cell table or checker is shared with it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _released import released_angles  # tests/_released.py
from hypothesis import given, note, strategies as st

from modboat_verify import CycleCommand, Lattice, TailDesign
from modboat_verify.model.controller import command_for_wrench
from modboat_verify.runtime.guard import Guard
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.testing.strategies import lattices

PI = math.pi
DESIGN = TailDesign.modboat()
REF_N = 720  # reference polygon vertices: coarse but its error bound is added below
REF_ERR = reference_error_bound(DESIGN, n=REF_N)


def cmd(amps, phis=None, period=1.5, ids=None):
    ids = ids if ids is not None else list(range(1, len(amps) + 1))
    phis = phis if phis is not None else [0.0] * len(amps)
    return {"period_s": period, "boats": [{"id": i, "phi0": float(p), "amplitude": float(a)}
                                          for i, p, a in zip(ids, phis, amps)]}


def _seg(kind, p, q, k):
    return min(
        reference_clearance(DESIGN, kind, p[0] + (q[0] - p[0]) * s, p[1] + (q[1] - p[1]) * s, n=REF_N)
        for s in np.linspace(0.0, 1.0, k)
    )


def oracle_least(lattice, released, previous_boundary, transition, k=17):
    """Least reference clearance over every pair's sampled cycle and cycle change (m) and where."""
    idx, phi0, amp, lo, hi = released_angles(lattice, released)
    worst = (math.inf, None)
    for kind, a, b in lattice.pairs():
        if kind.startswith("diagonal"):
            continue  # settled by the diagonal bound; test_guard_diagonal_bound checks that bound
        i, j = idx[a], idx[b]
        c = _seg(kind, (lo[i], lo[j]), (hi[i], hi[j]), k)
        p0 = (previous_boundary[i], previous_boundary[j])
        p1 = (hi[i], hi[j])
        t = _seg(kind, p0, p1, k)
        if transition == "independent":
            t = min(t, _seg(kind, p0, (p0[0], p1[1]), k), _seg(kind, p0, (p1[0], p0[1]), k),
                    _seg(kind, (p0[0], p1[1]), p1, k), _seg(kind, (p1[0], p0[1]), p1, k))
        worst = min(worst, (c, (kind, a, b, "cycle")), (t, (kind, a, b, "transition")), key=lambda x: x[0])
    return worst


# ---------------------------------------------------------------------------------------------- verdicts
@pytest.mark.parametrize("name", ["L", "T", "square", "parallel-3", "4LT"])
def test_paper_controller_commands_pass(name):
    # Theorem 1 (and docs/conventions.md §5 H/V for the paper's design): the paper's controller's commands are safe,
    # so a guard that rejects them is wrong (it would catch an over-conservative or broken check).
    # The cycle changes are claim X: synchronized motors here (the paper design's own declaration,
    # independent, is tested with staging below).
    lat = Lattice.from_file(name)
    g = Guard(lat, transition="synchronized")
    for w in [(0.5, 0.0), (0.8, 0.05), (-0.3, 0.02), (0.2, -0.04)]:
        d = g.check(command_for_wrench(lat, DESIGN, w))
        assert d.verdict == "pass", (w, d.reasons)
        assert np.all(d.cycle_clearance_m > 0)


def test_gamma_hazard_rejected_and_oracle_agrees():
    # A column pair with the rear amplitude about 4x the front's (far beyond the paper's gamma_max ~ 1.9).
    lat = Lattice.from_ascii("#\n#")
    c = cmd([0.6, 2.5])
    least, where = oracle_least(lat, c, np.zeros(2), "synchronized")
    assert least < -REF_ERR, "the test case must collide by the independent reference"
    d = Guard(lat).check(c)
    assert d.verdict == "rejected"
    assert "vertical pair (1, 2)" in d.reasons[0] and "cycle motion" in d.reasons[0]
    assert [b["amplitude"] for b in d.command["boats"]] == [0.0, 0.0]


def test_geometry_not_ratio_judged_vertical_pair_with_different_centrelines():
    # No controller of ours sends a column pair different phi0; the guard must still judge the geometry:
    # (0, pi) points the two tips at each other.
    lat = Lattice.from_ascii("#\n#")
    c = cmd([0.2, 0.2], [0.0, PI])
    assert oracle_least(lat, c, np.zeros(2), "synchronized")[0] < -REF_ERR
    assert Guard(lat).check(c).verdict == "rejected"
    # and a different-centreline pair that is geometrically fine passes: side by side, one reversed
    lat2 = Lattice.from_ascii("##")
    c2 = cmd([0.5, 0.5], [0.0, PI])
    assert oracle_least(lat2, c2, np.zeros(2), "synchronized")[0] > REF_ERR
    assert Guard(lat2).check(c2).verdict == "pass"


# A cycle change found with the reference: both cycles are safe and the synchronized slew is safe,
# but motors moving at independent timings can visit a corner of the rectangle that collides (claim X).
X_PREV = cmd([1.252, 2.173])
X_NEXT = cmd([0.211, 1.017])


def test_transition_hazard_depends_on_motor_model():
    lat = Lattice.from_ascii("#\n#")
    prev_b = np.array([1.252, 2.173])
    assert oracle_least(lat, X_NEXT, prev_b, "synchronized")[0] > REF_ERR
    least, where = oracle_least(lat, X_NEXT, prev_b, "independent")
    assert least < -REF_ERR and where[3] == "transition"
    sync = Guard(lat, transition="synchronized", initial=X_PREV).check(X_NEXT)
    assert sync.verdict == "pass"
    ind = Guard(lat, transition="independent", initial=X_PREV).check(X_NEXT)
    assert ind.verdict == "rejected"
    assert "cycle change (independent motors)" in ind.reasons[0]
    assert np.isfinite(ind.input_cycle_clearance_m).all() and ind.input_cycle_clearance_m[0] > 0


def test_planted_bug_transition_ignored_is_caught_by_oracle():
    # A guard that forgets the cycle change (planted: it judges from the new boundary) passes the
    # independent-motor hazard; the oracle used by the property below must flag what it released.
    lat = Lattice.from_ascii("#\n#")

    class Forgetful(Guard):
        def _assess(self, phi0, amp, prev_boundary=None, **kw):
            return super()._assess(phi0, amp, self._boundary(phi0, amp), **kw)  # the jump is forgotten

    g = Forgetful(lat, transition="independent", initial=X_PREV)
    prev_b = g.previous_boundary
    d = g.check(X_NEXT)
    assert d.verdict == "pass"  # the bug
    assert oracle_least(lat, d.released, prev_b, "independent")[0] < -REF_ERR  # caught


def test_guard_diagonal_bound():
    # Diagonal pairs are settled by 2 sqrt(2) r_t - 2 r_max; recompute it from the design numbers.
    lat = Lattice.from_ascii("##\n##")
    d = Guard(lat).check(cmd([2.5, 2.5, 2.5, 2.5], [0.0, PI, PI, 0.0]))
    bound = 2 * math.sqrt(2) * DESIGN.r_t - 2 * (DESIGN.r_t + DESIGN.r_p)
    diag = [k for k, p in enumerate(d.pairs) if p[0].startswith("diagonal")]
    assert diag and np.allclose(d.input_cycle_clearance_m[diag], bound)
    assert np.allclose(d.input_transition_clearance_m[diag], bound)


# ---------------------------------------------------------------------------------------------- malformed
def _good():
    return cmd([1.0, 1.0, 1.0, 1.0])


def _with(path, value):
    c = _good()
    if path[0] == "boats" and len(path) == 3:
        c["boats"][path[1]][path[2]] = value
    else:
        c[path[0]] = value
    return c


def _drop_boat():
    c = _good()
    c["boats"].pop()
    return c


def _extra_boat():
    c = _good()
    c["boats"].append({"id": 9, "phi0": 0.0, "amplitude": 0.5})
    return c


def _dup():
    c = _good()
    c["boats"][3]["id"] = 1
    return c


def _typo_top():
    c = _good()
    c["perod_s"] = c.pop("period_s")
    return c


def _typo_boat():
    c = _good()
    c["boats"][0]["amplitud"] = c["boats"][0].pop("amplitude")
    return c


def _extra_field():
    c = _good()
    c["boats"][1]["gain"] = 2.0
    return c


BAD_INPUTS = {
    "missing boat": (_drop_boat, "missing"),
    "unknown boat": (_extra_boat, "unknown"),
    "duplicate id": (_dup, "duplicated"),
    "nan amplitude": (lambda: _with(("boats", 2, "amplitude"), float("nan")), "finite"),
    "inf amplitude": (lambda: _with(("boats", 2, "amplitude"), float("inf")), "finite"),
    "negative amplitude": (lambda: _with(("boats", 0, "amplitude"), -0.1), ">= 0"),
    "amplitude above A_max": (lambda: _with(("boats", 0, "amplitude"), 2.6), "A_max"),
    "phi0 not 0 or pi": (lambda: _with(("boats", 1, "phi0"), 0.5), "0 or pi"),
    "phi0 nan": (lambda: _with(("boats", 1, "phi0"), float("nan")), "finite"),
    "phi0 string": (lambda: _with(("boats", 1, "phi0"), "0"), "number"),
    "amplitude string": (lambda: _with(("boats", 1, "amplitude"), "1.0"), "number"),
    "amplitude bool": (lambda: _with(("boats", 1, "amplitude"), True), "number"),
    "id float": (lambda: _with(("boats", 1, "id"), 2.0), "integer"),
    "id bool": (lambda: _with(("boats", 0, "id"), True), "integer"),
    "id string": (lambda: _with(("boats", 1, "id"), "2"), "integer"),
    "period zero": (lambda: _with(("period_s",), 0.0), "positive"),
    "period negative": (lambda: _with(("period_s",), -1.5), "positive"),
    "period nan": (lambda: _with(("period_s",), float("nan")), "positive"),
    "period inf": (lambda: _with(("period_s",), float("inf")), "positive"),
    "period list": (lambda: _with(("period_s",), [1.5, 1.5]), "one positive number"),
    "period string": (lambda: _with(("period_s",), "1.5"), "one positive number"),
    "typo top-level field": (_typo_top, "perod_s"),
    "typo boat field": (_typo_boat, "amplitud"),
    "extra boat field": (_extra_field, "gain"),
    "boats not a list": (lambda: _with(("boats",), {"1": 1.0}), "list"),
    "boat not an object": (lambda: _with(("boats",), [1, 2, 3, 4]), "object"),
    "command a list": (lambda: [1, 2], "CycleCommand or a dict"),
    "command a string": (lambda: "{}", "CycleCommand or a dict"),
    "command None": (lambda: None, "CycleCommand or a dict"),
    "empty dict": (lambda: {}, "missing field"),
}


@pytest.mark.parametrize("name", sorted(BAD_INPUTS))
def test_malformed_input_rejected_with_reason(name):
    make, needle = BAD_INPUTS[name]
    g = Guard(Lattice.from_ascii("##\n##"), transition="synchronized")
    assert g.check(cmd([1.0, 1.0, 1.0, 1.0], [PI, PI, PI, PI])).verdict == "pass"
    d = g.check(make())
    assert d.verdict == "rejected"
    assert d.reasons[0].startswith("malformed command:") and needle in d.reasons[0], d.reasons
    # the safe stop: amplitude 0 on each boat's previous centreline
    assert d.command["boats"] == [{"id": i, "phi0": PI, "amplitude": 0.0} for i in (1, 2, 3, 4)]
    assert np.isnan(d.input_cycle_clearance_m).all()


def test_fast_and_slow_validation_agree():
    # The fast path accepts a subset of what from_dict accepts; both must give the same arrays.
    lat = Lattice.from_ascii("##\n##")
    g = Guard(lat)
    c = cmd([0.25, 1.0, 0.0, 2.5], [0.0, PI, -0.0, PI], ids=[3, 1, 4, 2])
    fast = g._parse_fast(c)
    slow = g._parse(dict(c, period_s=1.5, boats=[dict(b) for b in c["boats"]]))
    cc = CycleCommand.from_dict(c).ordered(lat.ids)
    assert np.array_equal(fast[1], cc.phi0) and np.array_equal(fast[2], cc.amplitudes)
    assert np.array_equal(slow[1], fast[1]) and np.array_equal(slow[2], fast[2])
    # phi0 within the snapping tolerance of pi is not on the fast path but is still accepted
    c["boats"][1]["phi0"] = PI + 1e-12
    assert g._parse_fast(c) is None and g.check(c).verdict == "pass"


# ---------------------------------------------------------------------------------------------- state, stops
def test_state_advances_only_with_what_was_released():
    lat = Lattice.from_ascii("#\n#")
    g = Guard(lat)
    assert g.previous == cmd([0.0, 0.0])
    d1 = g.check(cmd([1.0, 1.2]))
    assert d1.verdict == "pass" and g.previous == d1.command and g.cycle == 1
    d2 = g.check(cmd([0.6, 2.5]))  # hazard: rejected, stop released
    assert d2.verdict == "rejected" and d2.cycle == 2
    assert g.previous == cmd([0.0, 0.0]) and g.previous == d2.command
    assert np.array_equal(g.previous_boundary, [0.0, 0.0])


def test_first_command_from_rest_and_rest_stop():
    g = Guard(Lattice.from_ascii("##"))
    d = g.safe_stop("operator")
    assert d.verdict == "stopped" and d.command == cmd([0.0, 0.0])
    assert np.all(d.cycle_clearance_m > 0)


def test_stop_executes_a_plan_the_oracle_confirms_never_a_repeat():
    # Under independent motors the one-step slew from X_PREV's boundary to the centrelines sweeps a rectangle;
    # whatever the guard releases instead is a stop plan, each command safe by the oracle from the boundary the
    # one before leaves, ending at amplitude 0 -- never X_PREV again.
    lat = Lattice.from_ascii("#\n#")
    g = Guard(lat, transition="independent", initial=X_PREV)
    prev_b = np.array([1.252, 2.173])
    d = g.check({"period_s": 1.5})
    sent = [d]
    while not g.at_rest:
        sent.append(g.safe_stop("test"))
        assert len(sent) <= g.stop_steps
    for k, s_ in enumerate(sent):
        assert s_.command != X_PREV and f"stop plan {k + 1}/{len(sent)}" in s_.reasons[-1]
        assert oracle_least(lat, s_.released, prev_b, "independent")[0] > -REF_ERR
        prev_b = released_angles(lat, s_.released)[4]
    assert all(b["amplitude"] == 0.0 for b in sent[-1].command["boats"])


def test_internal_error_ends_in_safe_stop(monkeypatch):
    g = Guard(Lattice.from_ascii("##"))
    g.check(cmd([1.0, 1.0], [PI, PI]))
    calls = {"n": 0}
    real = g._assess

    def boom(phi0, amp):
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError("planted")
        return real(phi0, amp)

    monkeypatch.setattr(g, "_assess", boom)
    d = g.check(cmd([0.5, 0.5]))
    assert d.verdict == "rejected" and "internal error" in d.reasons[0] and "planted" in d.reasons[0]
    assert d.command == cmd([0.0, 0.0], [PI, PI])


def test_undecided_fails_closed():
    # No fields, no cell table and a budget of one evaluation: nothing can be proven.
    g = Guard(Lattice.from_ascii("#\n#"), field_n=None, cell_rad=None, max_evaluations=1)
    d = g.check(cmd([1.0, 1.0]))
    assert d.verdict == "rejected"
    assert any("not proven" in r for r in d.reasons)


def test_observe_mode_releases_input_but_reports():
    lat = Lattice.from_ascii("#\n#")
    g = Guard(lat, observe=True)
    d = g.check(cmd([0.6, 2.5]))
    assert d.verdict == "rejected" and d.observe
    assert d.command == cmd([0.0, 0.0]) and d.released == cmd([0.6, 2.5])
    assert g.previous == cmd([0.6, 2.5])
    assert g.check("garbage").released is None and g.previous == cmd([0.6, 2.5])


# ---------------------------------------------------------------------------------------------- repair
def test_repair_scales_offending_amplitudes_and_result_is_safe():
    lat = Lattice.from_ascii("##\n##")
    g = Guard(lat, mode="repair", transition="independent")  # the motors this case was written for
    c = cmd([0.6, 1.0, 2.5, 1.0])  # boat 3 behind boat 1, about 4x its amplitude
    d = g.check(c)
    assert d.verdict == "repaired", d.reasons
    out = {b["id"]: b["amplitude"] for b in d.command["boats"]}
    assert out[2] == 1.0 and out[4] == 1.0  # boats in no failing pair are untouched
    assert out[3] < 2.5 and out[1] <= 0.6
    assert any("boat 3" in ch for ch in d.changes)
    assert oracle_least(lat, d.command, np.zeros(4), "synchronized")[0] > -REF_ERR


def test_repair_impossible_becomes_rejection():
    lat = Lattice.from_ascii("#\n#")
    d = Guard(lat, mode="repair").check(cmd([0.3, 0.3], [0.0, PI]))  # tips face each other even at A = 0
    assert d.verdict == "rejected" and any("no repair found" in r for r in d.reasons)
    assert d.command == cmd([0.0, 0.0])


# ---------------------------------------------------------------------------------------------- properties
amplitudes = st.floats(0.0, 2.5, allow_nan=False)
centrelines = st.sampled_from([0.0, PI])


@st.composite
def sessions(draw, max_boats=5, max_cycles=3):
    lat = draw(lattices(max_boats=max_boats))
    n = lat.n
    seq = []
    for _ in range(draw(st.integers(1, max_cycles))):
        phis = draw(st.lists(centrelines, min_size=n, max_size=n))
        amps = draw(st.lists(amplitudes, min_size=n, max_size=n))
        seq.append(cmd(amps, phis, ids=list(lat.ids)))
    return lat, seq


@pytest.mark.slow
@given(sessions(), st.sampled_from(["synchronized", "independent"]), st.sampled_from(["reject", "repair"]))
def test_guard_never_releases_what_the_reference_finds_colliding(session, transition, mode):
    # Catches: a checker or cell table that certifies a colliding region, a transition or stop that is
    # not checked, a repair that is not re-checked, state that advances with a rejected command.
    lat, seq = session
    g = Guard(lat, transition=transition, mode=mode)
    for c in seq:
        prev_b = g.previous_boundary
        d = g.check(c)
        note(f"{d.verdict}: {d.reasons[:2]}")
        least, where = oracle_least(lat, d.released, prev_b, transition, k=9)
        assert least > -REF_ERR, (d.verdict, where, least)


@given(sessions(max_boats=6, max_cycles=4))
def test_decisions_deterministic_and_table_matches_exact_checker(session):
    # Catches: hidden state (caches, buffers) leaking between calls; a cell table whose shortcut
    # changes a verdict (it may only replace an exact 'safe' with a certified 'safe').
    lat, seq = session
    a, b, exact = Guard(lat), Guard(lat), Guard(lat, cell_rad=None)
    for c in seq:
        da, db, de = a.check(c), b.check(c), exact.check(c)
        assert da.verdict == db.verdict == de.verdict
        assert da.command == db.command == de.command
        assert np.array_equal(da.input_cycle_clearance_m, db.input_cycle_clearance_m, equal_nan=True)
        # a table bound is certified too: never above the exact region's lower bound by more than the
        # slack of the exact bound itself (both are lower bounds of the same minimum)
        ok = de.input_cycle_clearance_m > 0
        assert np.all(da.input_cycle_clearance_m[ok] > 0)


def test_cell_polygons_cover_the_cycles_they_certify():
    # Every cycle segment with amplitudes in a cell lies in the union of the cell's two polygons.
    shapely = pytest.importorskip("shapely")
    from modboat_verify.runtime import _guard_kernels

    h = 2.0**-5
    q = 4
    kinds = np.array([0], dtype=np.int64)
    rows = 4 * q * q * 2
    rx, ry = np.zeros((rows, 4)), np.zeros((rows, 4))
    _guard_kernels.cell_regions(kinds, q, h, rx, ry, np.zeros(rows, dtype=np.int64))
    rng = np.random.default_rng(5)
    for c in range(4):
        pa, pb = (PI if c >= 2 else 0.0), (PI if c % 2 else 0.0)
        for qa in range(q):
            for qb in range(q):
                r0 = (((c * q + qa) * q) + qb) * 2
                polys = [shapely.Polygon(np.c_[rx[r], ry[r]]).buffer(1e-12) for r in (r0, r0 + 1)]
                for _ in range(5):
                    aa, ab = (qa + rng.random()) * h, (qb + rng.random()) * h
                    for t in np.linspace(-1, 1, 9):
                        pt = shapely.Point(pa + t * math.cos(pa) * aa, pb + t * math.cos(pb) * ab)
                        assert any(p.covers(pt) for p in polys), (c, qa, qb, aa, ab, t)
