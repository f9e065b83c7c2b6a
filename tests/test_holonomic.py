"""The holonomic controller (model/holonomic.py) and its simulation (sim/holonomic.py).

The averaged wrench is judged by the test's own numeric average of an
instantaneous force over a sampled cycle (the tail's thrust along its
instantaneous heading, opposite the tip as docs/conventions.md tabulates it,
strength following the tail speed squared, scaled so the mean thrust is the
design's thrust map), not by the controller's formula.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from modboat_verify.errors import ControlError
from modboat_verify.model.design import TailDesign
from modboat_verify.model.lattice import Lattice
from modboat_verify.model.holonomic import HolonomicController, HolonomicSetpoint
from modboat_verify.sim.holonomic import holonomic_controller

D = TailDesign.modboat()


@pytest.fixture(scope="module")
def ctl_l():
    return holonomic_controller(Lattice.from_file("L"))


def _numeric_wrench(lattice, command, samples=4000):
    """Cycle average of surge, sway and yaw from sampled instantaneous forces."""
    cmd = command.ordered(lattice.ids)
    th = 2 * math.pi * (np.arange(samples) + 0.5) / samples
    total = np.zeros(3)
    for i, b in enumerate(cmd.boats):
        phi = b.phi0 + b.amplitude * np.cos(th + b.phase)
        tip = np.stack([np.sin(phi), -np.cos(phi)], 1)  # phi = 0: aft (-y); phi = pi/2: starboard (+x)
        g = np.sin(th + b.phase) ** 2  # tail speed squared
        k = lattice.k[i]
        thrust = D.thrust_slope * D.alpha_of(int(k)) * max(b.amplitude - D.amplitude_deadzone, 0.0)
        along = np.array([-math.sin(b.phi0), math.cos(b.phi0)])
        raw = -tip * g[:, None]
        mean_along = float((raw @ along).mean())
        f = raw * (thrust / mean_along if mean_along > 0 else 0.0)
        fx, fy = f[:, 0].mean(), f[:, 1].mean()
        x, y = lattice.x[i], lattice.y[i]
        total += [fy, fx, x * fy - y * fx]
    return total


@pytest.mark.parametrize("wrench", [(0.02, 0.0, 0.0), (0.0, 0.015, 0.0), (0.008, -0.01, 0.0), (0.0, -0.02, 0.0)])
def test_averaged_wrench_matches_a_feasible_request(ctl_l, wrench):
    ctl_l.reset()
    cmd = ctl_l.solve(wrench)
    got = _numeric_wrench(ctl_l.lattice, cmd)
    assert ctl_l.admissible(cmd.phi0)
    assert np.all(cmd.amplitudes <= ctl_l.amplitude_max + 1e-12)
    assert len({b.phase for b in cmd.boats}) == 1  # in step: the zero-phase class
    np.testing.assert_allclose(got[:2], wrench[:2], atol=4e-4)
    assert abs(got[2] - wrench[2]) <= 4e-4 * ctl_l.lattice.pitch


def test_an_infeasible_request_gets_the_nearest_admissible(ctl_l):
    ctl_l.reset()
    cmd = ctl_l.solve((1.0, 0.0, 0.0))
    lat = ctl_l.lattice
    most = sum(D.thrust_slope * D.alpha_of(int(k)) * (ctl_l.amplitude_max - D.amplitude_deadzone) for k in lat.k)
    got = _numeric_wrench(lat, cmd)
    assert got[0] >= 0.98 * most
    assert abs(got[1]) < 0.02 * most


def test_no_random_admissible_command_is_nearer(ctl_l):
    """For an infeasible mixed request, random admissible commands never beat the solver by more than 2 %."""
    rng = np.random.default_rng(3)
    lat = ctl_l.lattice
    req = np.array([0.0, 0.2, 0.02])
    scale = np.array([1.0, 1.0, 1.0 / lat.pitch])
    ctl_l.reset()
    cmd = ctl_l.solve(req)
    mine = np.linalg.norm((_numeric_wrench(lat, cmd) - req) * scale)
    from modboat_verify.model.general import GeneralCommand

    tried = 0
    for _ in range(3000):
        # most admissible commands have similar centrelines: a common one, spread
        phi = np.clip(rng.uniform(-math.pi, math.pi) + rng.normal(0.0, rng.choice([0.1, 0.4, 1.5]), lat.n),
                      -math.pi, math.pi)
        if not ctl_l.admissible(phi):
            continue
        amp = rng.uniform(D.amplitude_deadzone, ctl_l.amplitude_max, lat.n)
        c = GeneralCommand.from_arrays(lat.ids, phi, amp, [0.0] * lat.n, D.period_s)
        other = np.linalg.norm((_numeric_wrench(lat, c, samples=400) - req) * scale)
        assert other >= mine * 0.98 - 1e-9
        tried += 1
        if tried >= 150:
            break
    assert tried >= 20


@pytest.mark.parametrize("bad, word", [((math.nan, 0, 0), "surge"), ((0, math.inf, 0), "sway"), ((0, 0), "3"),
                                       ("abc", "wrench"), ((0, 0, True), "yaw")])
def test_bad_wrench_names_field_and_value(ctl_l, bad, word):
    with pytest.raises(ValueError, match=word):
        ctl_l.solve(bad)


def test_bad_parameters(ctl_l):
    lat = Lattice.from_file("L")
    with pytest.raises(ValueError, match="amplitude_max"):
        holonomic_controller(lat, amplitude_max=0.5)
    with pytest.raises(ValueError, match="weights"):
        HolonomicController(lat, ctl_l.tables, weights=(1, 1))
    with pytest.raises(ValueError, match="max_step_rad"):
        HolonomicController(lat, ctl_l.tables, max_step_rad=math.nan)
    for name, bad in (("library_size", -1), ("library_size", 2.5), ("max_iterations", 0),
                      ("max_iterations", True), ("time_budget_s", math.nan), ("time_budget_s", -1.0)):
        with pytest.raises(ValueError, match=name):
            HolonomicController(lat, ctl_l.tables, **{name: bad})
    with pytest.raises(ControlError, match="3"):
        HolonomicController(Lattice.from_ascii("##"), {})
    with pytest.raises(ValueError, match="horizontal"):
        HolonomicController(lat, {})
    with pytest.raises(ValueError, match="velocity"):
        HolonomicSetpoint(0.0, velocity=(0.0, math.nan))
    with pytest.raises(ValueError, match="one, not both"):
        HolonomicSetpoint(0.0, velocity=(0.0, 0.0), position=(0.0, 0.0))


def test_planted_wrong_table_is_caught():
    """A table for a smaller amplitude than planned is refused (it covers less motion)."""
    from modboat_verify.proof.admissible import admissible_sets

    small = admissible_sets(D, "vertical", 1.0, n=8)
    with pytest.raises(ValueError, match="vertical"):
        big = admissible_sets(D, "horizontal", 1.5, n=8)
        HolonomicController(Lattice.from_file("L"), {"vertical": small, "horizontal": big})


def _short_compare(name, seconds):
    from modboat_verify.sim.holonomic import holonomic_experiments

    out = holonomic_experiments((name,), seconds=seconds, settle_s=seconds / 2)
    return out["configs"][name]


def test_short_turn_in_place_no_contact_less_drift(ctl_l):
    """Fast variant: four cycles of the L turning by pi, holonomic against the paper's, ideal water."""
    from modboat_verify.model.controller import Setpoint
    from modboat_verify.sim.holonomic import GeneralSimulator
    from modboat_verify.sim.simulator import Simulator

    lat = ctl_l.lattice
    ctl_l.reset()
    rh = GeneralSimulator(lat, controller=ctl_l, seed=0).run(HolonomicSetpoint(math.pi, position=(0.0, 0.0)), 6.0)
    rp = Simulator(lat, seed=0).run(Setpoint(None, math.pi), 6.0)
    assert rh.contacts == [] and rp.contacts == []
    assert rh.monitor["least_clearance_m"] > 0
    assert all(d.applied["boats"] for d in rh.decisions) and len(rh.decisions) >= 3
    drift = lambda r: float(np.hypot(*(r.state[-1, :2] - r.state[0, :2])))  # noqa: E731
    assert drift(rh) < drift(rp)
    assert rh.state[-1, 2] > 0.1  # it does turn


@pytest.mark.slow
def test_short_simulation_no_contact_less_drift():
    row = _short_compare("L", 9.0)
    for task in ("yaw-hold", "sway"):
        for who in ("holonomic", "paper"):
            assert row[task][who]["contacts"] == 0
    assert row["yaw-hold"]["holonomic"]["final_drift_m"] < row["yaw-hold"]["paper"]["final_drift_m"]
    assert row["sway"]["holonomic"]["sway_rms_error_m_s"] < row["sway"]["paper"]["sway_rms_error_m_s"]


@pytest.mark.slow
def test_3x3_simulation_no_contact_less_drift():
    row = _short_compare("3x3", 45.0)
    for task in ("yaw-hold", "sway"):
        assert row[task]["holonomic"]["contacts"] == 0
    assert row["yaw-hold"]["holonomic"]["final_drift_m"] < row["yaw-hold"]["paper"]["final_drift_m"]
    assert row["sway"]["holonomic"]["sway_rms_error_m_s"] < row["sway"]["paper"]["sway_rms_error_m_s"]


@pytest.mark.slow
def test_cli_writes_json_and_figure(tmp_path):
    import json

    from modboat_verify.cli import main

    rc = main(["experiments", "holonomic", "--configs", "L", "--holonomic-seconds", "4.5", "--holonomic-plant",
               "ideal", "--out", str(tmp_path)])
    assert rc == 0
    out = json.loads((tmp_path / "experiments.json").read_text())
    row = out["configs"]["L"]
    assert set(row) == {"yaw-hold", "sway"}
    assert row["sway"]["holonomic"]["contacts"] == 0 and row["sway"]["paper"]["sway_mean_m_s"] == 0.0
    assert (tmp_path / "holonomic.png").stat().st_size > 10_000


def test_every_output_is_admissible_and_bounded(ctl_l):
    """Any finite request, in any order (warm starts carried over): the command stays in the tables' cells,
    amplitudes in {0} or (A_dz, amplitude_max], one phase; judged by the tables' own lookup per pair."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    mag = st.floats(-1.0, 1.0, allow_nan=False) | st.sampled_from([0.0, -0.0, 1e-12, -1e-12])

    @settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(st.lists(st.tuples(mag, mag, mag), min_size=1, max_size=3))
    def run(requests):
        ctl_l.reset()
        for s_, w_, y_ in requests:
            cmd = ctl_l.solve((0.2 * s_, 0.2 * w_, 0.02 * y_))
            p = cmd.ordered(ctl_l.lattice.ids).phi0
            for kind, a, b in ctl_l.pairs:
                assert ctl_l.tables[kind].lookup(p[a], p[b]) in ("every-phase", "zero-phase")
            amp = cmd.amplitudes
            assert np.all((amp == 0) | ((amp > D.amplitude_deadzone) & (amp <= ctl_l.amplitude_max)))
            assert len({b.phase for b in cmd.boats}) == 1

    run()


# ---------------------------------------------------------------------- solve quality, judged independently
@pytest.fixture(scope="module")
def ctl_3x3(ctl_l):
    # the same pair kinds as the L's (vertical and horizontal neighbours): its tables serve
    return HolonomicController(Lattice.from_ascii("###\n###\n###"), ctl_l.tables)


def _random_admissible(ctl, rng):
    """A random admissible command (by the tables' own lookup), drawn by the test, not from the controller."""
    from modboat_verify.model.general import GeneralCommand

    lat = ctl.lattice
    for _ in range(20000):
        phi = np.clip(rng.uniform(-math.pi, math.pi) + rng.normal(0.0, rng.choice([0.05, 0.2, 0.5]), lat.n),
                      -math.pi, math.pi)
        if all(ctl.tables[k].lookup(phi[a], phi[b]) in ("every-phase", "zero-phase") for k, a, b in ctl.pairs):
            amp = rng.uniform(D.amplitude_deadzone + 0.05, ctl.amplitude_max, lat.n)
            return GeneralCommand.from_arrays(lat.ids, phi, amp, [ctl.phase] * lat.n, D.period_s)
    raise AssertionError("no admissible command drawn")


@pytest.mark.parametrize("which", ["L", "3x3"])
def test_a_reachable_request_is_met_from_any_warm_start(ctl_l, ctl_3x3, which):
    """Requests that some admissible command produces (the test's own numeric average of that command): the
    solve, warm-started from the previous request's answer, meets each within 2 % of the raft's largest force."""
    ctl = ctl_l if which == "L" else ctl_3x3
    lat = ctl.lattice
    rng = np.random.default_rng(7)
    top = sum(D.thrust_slope * D.alpha_of(int(k)) * (ctl.amplitude_max - D.amplitude_deadzone) for k in lat.k)
    scale = np.array([1.0, 1.0, 1.0 / lat.pitch])
    ctl.reset()
    misses = []
    for _ in range(6):
        req = _numeric_wrench(lat, _random_admissible(ctl, rng), samples=600)
        cmd = ctl.solve(req)
        got = _numeric_wrench(lat, cmd, samples=600)
        p = cmd.ordered(lat.ids).phi0
        assert all(ctl.tables[k].lookup(p[a], p[b]) in ("every-phase", "zero-phase") for k, a, b in ctl.pairs)
        misses.append(float(np.linalg.norm((got - req) * scale)) / top)
    assert max(misses) <= 0.02, misses


def test_vectorised_admissibility_agrees_with_the_tables_lookup(ctl_3x3):
    """The library's filter uses the tables' own rule: points on cell edges, multiples of pi/4 and +-pi too."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    edges = np.asarray(next(iter(ctl_3x3.tables.values())).edges)
    special = st.sampled_from(sorted(set(edges.tolist()) | {k * math.pi / 4 for k in range(-4, 5)}))
    nudged = special.flatmap(lambda v: st.sampled_from([v, math.nextafter(v, -9.0), math.nextafter(v, 9.0)]))
    ang = st.floats(-math.pi, math.pi, allow_nan=False) | nudged
    n = ctl_3x3.lattice.n

    @settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(st.lists(ang, min_size=n, max_size=n))
    def run(phi):
        p = np.clip(np.array(phi), -math.pi, math.pi)
        want = all(ctl_3x3.tables[k].lookup(p[a], p[b]) in ("every-phase", "zero-phase") for k, a, b in ctl_3x3.pairs)
        assert bool(ctl_3x3._admissible_many(p[None, :])[0]) == want

    run()


def test_boundary_angles_are_the_centrelines(ctl_l):
    """The default common phase pi/2: an amplitude change never moves a motor at a cycle change."""
    ctl_l.reset()
    cmd = ctl_l.solve((0.01, 0.005, 0.001))
    assert np.all(np.abs(cmd.boundary - cmd.phi0) <= 1e-12)


# ---------------------------------------------------------------------- the guard's screen
def test_screened_commands_pass_the_guard(ctl_3x3):
    """Each command planned with the guard's screen is then passed by the guard itself (its real check)."""
    from modboat_verify.runtime.guard import Guard
    from modboat_verify.sim.holonomic import guard_screen

    lat = ctl_3x3.lattice
    guard = Guard(lat, D, waveform="general")
    screen = guard_screen(guard)
    rng = np.random.default_rng(11)
    ctl_3x3.reset()
    ctl_3x3.applied(_rest(lat))  # the guard starts at rest on 0
    top = sum(D.thrust_slope * D.alpha_of(int(k)) * (ctl_3x3.amplitude_max - D.amplitude_deadzone) for k in lat.k)
    verdicts = []
    w = np.zeros(3)
    for _ in range(12):
        w = 0.7 * w + rng.normal(0.0, 0.2 * top, 3) * np.array([1.0, 1.0, lat.pitch])
        cmd = ctl_3x3.solve(w, screen=screen)
        dec = guard.check(cmd)
        verdicts.append(str(dec.verdict))
        if str(dec.verdict) != "pass":
            ctl_3x3.applied(dec.released_command())
    assert verdicts.count("pass") == len(verdicts), verdicts


def _rest(lat):
    from modboat_verify.model.general import GeneralCommand

    return GeneralCommand.from_arrays(lat.ids, [0.0] * lat.n, [0.0] * lat.n, [0.0] * lat.n, D.period_s)


def test_a_screen_is_obeyed_and_a_refusing_one_gets_the_fallback(ctl_l):
    """Planted: a screen that passes only commands with every centreline within 0.2 rad of 0."""
    lat = ctl_l.lattice
    calls = []

    def near_zero(cmd):
        calls.append(cmd)
        return bool(np.all(np.abs(cmd.phi0) <= 0.2))

    ctl_l.reset()
    ctl_l.applied(_rest(lat))
    cmd = ctl_l.solve((0.0, 0.02, 0.0), screen=near_zero)  # sway wants centrelines near -pi/2
    assert calls and (np.all(np.abs(cmd.phi0) <= 0.2) or ctl_l.last["fallback"] is not None)

    ctl_l.reset()
    ctl_l.applied(_rest(lat))
    cmd = ctl_l.solve((0.02, 0.0, 0.0), screen=lambda c: False)
    assert ctl_l.last["fallback"] is not None
    assert np.all(cmd.amplitudes == 0.0) or np.all(cmd.phi0 == 0.0)
    with pytest.raises(ValueError, match="screen"):
        ctl_l.solve((0.0, 0.0, 0.0), screen=3)


def test_without_a_library_the_solve_still_meets_a_request(ctl_l):
    """library_size=0 (only the uniform centrelines): a sideways request is still met (the test's own average)."""
    c = HolonomicController(ctl_l.lattice, ctl_l.tables, library_size=0)
    cmd = c.solve((0.0, 0.015, 0.0))
    got = _numeric_wrench(c.lattice, cmd)
    assert c.admissible(cmd.phi0)
    np.testing.assert_allclose(got, (0.0, 0.015, 0.0), atol=4e-4)


def test_guard_screen_of_a_paper_guard_is_none():
    from modboat_verify.runtime.guard import Guard
    from modboat_verify.sim.holonomic import guard_screen

    assert guard_screen(Guard(Lattice.from_file("L"), D)) is None


def test_short_3x3_turn_every_command_passes(ctl_3x3):
    """Fast variant of the 3 x 3 turn by pi in place: every proposal passes the guard, no contact."""
    from modboat_verify.sim.holonomic import GeneralSimulator

    lat = ctl_3x3.lattice
    r = GeneralSimulator(lat, controller=ctl_3x3, seed=0).run(HolonomicSetpoint(math.pi, position=(0.0, 0.0)), 9.0)
    assert r.contacts == [] and r.monitor["least_clearance_m"] > 0
    assert len(r.decisions) >= 5
    assert [d.verdict for d in r.decisions] == ["pass"] * len(r.decisions)
    assert r.state[-1, 2] > 0.1


@pytest.mark.slow
def test_3x3_turn_by_pi_no_rejection_little_drift():
    """The issue's case: the 3 x 3 turning by pi in place in the tank, 60 s: no rejection, no contact."""
    from modboat_verify.sim.holonomic import holonomic_experiments

    m = holonomic_experiments(("3x3",), seconds=60.0)["configs"]["3x3"]["yaw-hold"]["holonomic"]
    assert m["contacts"] == 0 and m["guard_interventions"] == 0
    assert m["final_drift_m"] < 0.05 and abs(m["final_yaw_rad"] - math.pi) < 0.3


def test_guard_screen_agrees_with_the_guards_decision():
    """From the same state, the screen says pass exactly when the guard then passes (random general commands,
    some far from the present state, some in contact), and screening changes nothing the guard decides."""
    from modboat_verify.model.general import GeneralCommand
    from modboat_verify.runtime.guard import Guard
    from modboat_verify.sim.holonomic import guard_screen

    lat = Lattice.from_file("L")
    guard = Guard(lat, D, waveform="general")
    screen = guard_screen(guard)
    rng = np.random.default_rng(5)
    seen = set()
    for _ in range(10):
        base = rng.uniform(-math.pi, math.pi)
        phi = np.clip(base + rng.normal(0.0, rng.choice([0.05, 0.4, 1.5]), lat.n), -math.pi, math.pi)
        amp = rng.uniform(0.0, 1.5, lat.n)
        cmd = GeneralCommand.from_arrays(lat.ids, phi, amp, [rng.choice([0.0, math.pi / 2])] * lat.n, D.period_s)
        said = screen(cmd)
        assert screen(cmd) == said  # no state change from screening
        verdict = str(guard.check(cmd).verdict)
        assert said == (verdict == "pass"), (said, verdict)
        seen.add(said)
    assert seen == {True, False}
