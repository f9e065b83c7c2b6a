"""The suite's safety properties as Hypothesis properties over the public strategies.

Each test's docstring names the bug it would catch.  The oracles are
independent of the code under test: bit patterns and exact sums for the
allocation, the shapely reference for geometry, re-parsing for commands.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from hypothesis import given, note, settings
from hypothesis import strategies as st

from modboat_verify import CycleCommand, TailDesign, allocate, structural_matrix
from modboat_verify.kernel.checker import cycle_region, region_min, transition_region
from modboat_verify.kernel.clearance import kernel_error_bound, signed_clearance
from modboat_verify.model.controller import CollectiveController, Observation
from modboat_verify.runtime.guard import Guard
from modboat_verify.proof.gamma import gamma_max
from modboat_verify.kernel.reference import reference_clearance, reference_error_bound
from modboat_verify.testing.strategies import commands, designs, lattices, setpoints, wrenches
from modboat_verify.model.waveform import boundary_angles

PAPER = TailDesign.modboat()
A_MAX = PAPER.amplitude_max
REF_N = 720  # reference vertices: error bound about 2 um, several times faster than the default
finite = {"allow_nan": False, "allow_infinity": False}
amplitudes = st.one_of(st.sampled_from([0.0, PAPER.amplitude_deadzone, A_MAX]), st.floats(0.0, A_MAX, **finite))
centrelines = st.sampled_from([0.0, math.pi])
lattice_and_wrench = lattices(min_columns=2).flatmap(lambda lat: wrenches(lat).map(lambda w: (lat, w)))


@functools.lru_cache(maxsize=None)
def _gamma_max_capped() -> float:
    return gamma_max(PAPER, capped=True, precision=1e-3)["gamma_max"]


def _segment(region, n):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return region[0] + t * (region[1] - region[0])


def _reference_agrees_safe(design, kind, pts, margin=0.0):
    """At the kernel's worst sample, the shapely reference must also find clearance > margin (to its error)."""
    c = signed_clearance(design, kind, pts[:, 0], pts[:, 1])
    k = int(np.argmin(c))
    ref = reference_clearance(design, kind, float(pts[k, 0]), float(pts[k, 1]), n=REF_N)
    note(f"worst sample {pts[k].tolist()} rad: kernel {c[k]!r} m, reference {ref!r} m")
    return ref > margin - reference_error_bound(design, REF_N), float(c[k]), ref


# ------------------------------------------------------------------ allocation
@given(lattice_and_wrench)
def test_column_forces_share_signs_in_floats(lw):
    """Catches a general matrix product (pinv, SVD) splitting a column across zero, so one boat swims backward."""
    lat, w = lw
    f = allocate(lat, w)
    for col in lat.columns:
        forward = {bool(f[lat.index_of(b)] >= 0.0) for b in col}
        assert len(forward) == 1, (col, f.tolist())


@given(lattice_and_wrench)
def test_p_f_equals_b(lw):
    """Catches a wrong force line (a dropped sum of x, a transposed solve): P f must reproduce the wrench."""
    lat, w = lw
    f = allocate(lat, w)
    P = structural_matrix(lat)
    exact = np.array([math.fsum(f.tolist()), math.fsum((P[1] * f).tolist())])
    scale = np.abs(P) @ np.abs(f) + np.abs(w)
    assert np.all(np.abs(exact - w) <= 1e-12 * scale + 1e-300)


# ------------------------------------------------------------------ geometry
@given(centrelines, amplitudes, centrelines, amplitudes)
def test_horizontal_neighbours_never_collide(p_a, a_a, p_b, a_b):
    """Claim H: catches a horizontal pair reaching contact under some admissible cycle (e.g. a mirrored tail)."""
    region = cycle_region(p_a, a_a, p_b, a_b)
    r = region_min(PAPER, "horizontal", region)
    assert r.status == "safe", r
    ok, k, ref = _reference_agrees_safe(PAPER, "horizontal", _segment(region, 17))
    assert ok, (k, ref)


@given(centrelines, amplitudes, st.floats(1.0, 1.0, **finite) | st.floats(1.0, 3.0, **finite))
def test_vertical_safe_below_gamma_max(p0, a_front, gamma):
    """Claim V: below the certified gamma_max a column pair never touches, and the reference agrees.

    Catches a gamma_max that is too optimistic, a cycle region with the wrong
    orientation, and a kernel that disagrees with shapely along column lines.
    """
    g_max = _gamma_max_capped()
    gamma = min(gamma, g_max * (1 - 1e-3))
    a_rear = min(gamma * a_front, A_MAX)
    region = cycle_region(p0, a_front, p0, a_rear)
    r = region_min(PAPER, "vertical", region)
    assert r.status == "safe", (r, gamma, g_max)
    ok, k, ref = _reference_agrees_safe(PAPER, "vertical", _segment(region, 17))
    assert ok, (k, ref)


@settings(max_examples=30)
@given(designs(), st.sampled_from(["vertical", "horizontal", "diagonal-right", "diagonal-left"]),
       st.floats(-math.pi, math.pi, **finite), st.floats(-math.pi, math.pi, **finite))
def test_kernel_sign_matches_reference_for_designs_near_the_boundary(design, kind, a, b):
    """Catches a kernel whose outline differs from the design's (flipped tip, wrong knot interpolation)."""
    k = signed_clearance(design, kind, a, b)
    ref = reference_clearance(design, kind, a, b, n=REF_N)
    tol = kernel_error_bound(design) + reference_error_bound(design, REF_N) + 1e-9
    assert not (k > tol and ref < -tol) and not (k < -tol and ref > tol), (k, ref)
    if k > 0 and ref > 0:
        assert abs(k - ref) <= tol


# ------------------------------------------------------------------ guard
def _episode():
    return lattices(min_boats=2, max_boats=5, min_columns=2).flatmap(
        lambda lat: st.tuples(st.just(lat), st.lists(commands(lat), min_size=1, max_size=4))
    )


def _emitted_is_safe(lat, decisions, transition, margin=0.0):
    prev = np.zeros(lat.n)
    idx = {b: i for i, b in enumerate(lat.ids)}
    for d in decisions:
        cmd = CycleCommand.from_dict(d.command, design=PAPER, lattice=lat).ordered(lat.ids)
        bnd = boundary_angles(cmd)
        for kind, ia, ib in lat.pairs():
            if kind.startswith("diagonal"):
                continue  # settled for the paper's design by claim D's bound (tested elsewhere)
            i, j = idx[ia], idx[ib]
            seg = _segment(cycle_region(cmd.phi0[i], cmd.amplitudes[i], cmd.phi0[j], cmd.amplitudes[j]), 12)
            tr = transition_region((prev[i], prev[j]), (bnd[i], bnd[j]), transition)
            jump = _segment(tr, 12) if len(tr) == 2 else np.array(
                [(x, y) for x in np.linspace(tr[0][0], tr[2][0], 5) for y in np.linspace(tr[0][1], tr[2][1], 5)])
            for pts in (seg, jump):
                ok, k, ref = _reference_agrees_safe(PAPER, kind, pts, margin)
                if not ok:
                    return False, (d.verdict, kind, ia, ib, k, ref)
        prev = bnd
    return True, None


@settings(max_examples=25)
@given(_episode(), st.sampled_from(["synchronized", "independent"]))
def test_guard_never_lets_out_a_colliding_command(episode, transition):
    """Catches a guard that skips a pair kind, a transition or the stop's own check, or fails open on bad input."""
    lat, cmds = episode
    g = Guard(lat, PAPER, transition=transition)
    decisions = [g.check(c) for c in cmds]
    ok, why = _emitted_is_safe(lat, decisions, transition)
    assert ok, why


@settings(max_examples=25)
@given(lattices(min_boats=2, max_boats=5, min_columns=2).flatmap(
    lambda lat: st.tuples(st.just(lat), st.lists(commands(lat, valid=False), min_size=1, max_size=3))))
def test_guard_rejects_every_malformed_command(episode):
    """Catches a guard that passes NaN, a missing boat, a wrong type or phi0 outside {0, pi} (docs/conventions.md §6)."""
    lat, cmds = episode
    g = Guard(lat, PAPER)
    for c in cmds:
        assert g.check(c).verdict == "rejected", c


@settings(max_examples=25)
@given(_episode())
def test_guard_decisions_are_deterministic(episode):
    """Catches hidden state (a cache keyed wrongly, time-dependent logic) that changes a decision."""
    lat, cmds = episode
    g1, g2 = Guard(lat, PAPER), Guard(lat, PAPER)
    for c in cmds:
        d1, d2 = g1.check(c), g2.check(c)
        assert d1.verdict == d2.verdict and d1.command == d2.command


# ------------------------------------------------------------------ controller
@settings(max_examples=40)
@given(lattices(min_boats=2, max_boats=6, min_columns=2), setpoints(max_length=10),
       st.lists(st.tuples(st.floats(-0.3, 0.3, **finite), st.floats(-math.pi, math.pi, **finite),
                          st.floats(-1.5, 1.5, **finite)), min_size=10, max_size=10))
def test_controller_commands_parse_as_valid_cycle_commands(lat, sps, obs):
    """Catches amplitudes above A_max, NaN amplitudes, missing boats or phi0 outside {0, pi} from the controller."""
    ctl = CollectiveController(lat, PAPER)
    for j, (sp, o) in enumerate(zip(sps, obs)):
        cmd = ctl.step(Observation(o[0], o[1], o[2], j * PAPER.period_s), sp)
        parsed = CycleCommand.from_dict(cmd.to_dict(), design=PAPER, lattice=lat)
        assert parsed == cmd
        phi = {b.id: b.phi0 for b in parsed.boats}
        for col in lat.columns:
            assert len({phi[b] for b in col}) == 1
