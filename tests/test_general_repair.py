"""Guard(waveform="general", mode="repair"): amplitudes scaled down until the full check passes; the repaired
commands judged by the dense shapely reference at clock offsets (never by the guard), and re-proven by
audit --check from their logged leaves."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from modboat_verify import Guard, Lattice
from modboat_verify.independent.check_audit import check_audit

PAIR = Lattice.from_ascii("##")
#: safe in step, in contact at a clock offset under the declared 10 ms (see test_general_evidence.py)
OFFSET_CONTACT = ((-1.1543, 1.5994, -2.1484), (-0.9692, 0.925, 2.6781))


def _cmd(wa, wb, period=1.5):
    return {"period_s": period, "boats": [{"id": 1, "phi0": wa[0], "amplitude": wa[1], "phase": wa[2]},
                                          {"id": 2, "phi0": wb[0], "amplitude": wb[1], "phase": wb[2]}]}


def _reference_clear(cmd, delta=0.010, n=360, k=5):
    """Least shapely distance of the pair's cycle at ``k`` clock offsets in ``[-w delta, w delta]``."""
    from _dense_ref import reference_curve

    b = {x["id"]: x for x in cmd["boats"]}
    wa, wb = ((b[i]["phi0"], b[i]["amplitude"], b[i]["phase"]) for i in (1, 2))
    e = 2 * math.pi / cmd["period_s"] * delta
    return reference_curve("horizontal", wa, wb, n=n, offsets=np.linspace(-e, e, k))[0]


@pytest.fixture(scope="module")
def repaired_log(tmp_path_factory):
    log = tmp_path_factory.mktemp("general-repair") / "audit.jsonl"
    g = Guard(PAIR, waveform="general", mode="repair", proofs=True, audit_log=str(log), cell_rad=None)
    assert g.transition == "phase-locked"
    want = _cmd(*OFFSET_CONTACT, period=1.0)
    d = g.check(want)
    g.safe_stop("end")
    g.close()
    return log, want, d


def test_a_command_in_contact_at_a_clock_offset_is_repaired_by_its_amplitudes(repaired_log):
    log, want, d = repaired_log
    from _dense_ref import reference_distances

    # the controller's command touches with boat 2's clock 10 ms early, near w t = 1.61 rad (shapely)
    th = np.linspace(1.55, 1.68, 40)
    e = 2 * math.pi / 1.0 * 0.010
    (pa, aa, fa), (pb, ab, fb) = OFFSET_CONTACT
    assert reference_distances("horizontal", pa + aa * np.cos(th + fa), pb + ab * np.cos(th - e + fb)).min() == 0.0
    assert d.verdict == "repaired" and d.changes and "scaled by" in d.changes[0]
    out = d.command
    for got, asked in zip(out["boats"], want["boats"]):
        assert (got["phi0"], got["phase"]) == (asked["phi0"], asked["phase"])  # centrelines and phases kept
        assert got["amplitude"] <= asked["amplitude"]
    assert out["boats"][0]["amplitude"] > 0.9 * want["boats"][0]["amplitude"]  # not uselessly small
    assert _reference_clear(out, n=180, k=3) > 0.0


def test_a_repaired_general_log_is_re_proven_and_its_tampers_fail(repaired_log, tmp_path):
    log, want, _ = repaired_log
    r = check_audit(log)
    assert r.verified, r.problems
    recs = [json.loads(x) for x in log.read_text().splitlines()]
    rec = next(x for x in recs if x.get("verdict") == "repaired")
    assert rec["proof"]["format"] == "modboat-verify.general-proof/2" and rec["stop_plan_proof"]
    for edit in ("the controller's command released", "no proof"):
        bad = json.loads(json.dumps(recs))
        x = next(y for y in bad if y.get("verdict") == "repaired")
        if edit == "no proof":
            del x["proof"]
        else:
            x["output"] = want
        path = tmp_path / "t.jsonl"
        path.write_text("".join(json.dumps(y) + "\n" for y in bad))
        assert not check_audit(path).verified, edit


def _random_commands(seed, n):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        p = rng.uniform(-1.6, 1.6, 2)
        a = rng.uniform(0.2, 2.0, 2)
        f = rng.uniform(-math.pi, math.pi, 2)
        yield _cmd((float(p[0]), float(a[0]), float(f[0])), (float(p[1]), float(a[1]), float(f[1])),
                   period=float(rng.choice([1.0, 1.5, 3.0])))


@pytest.fixture(scope="module")
def repair_guard():
    return Guard(PAIR, waveform="general", mode="repair", cell_rad=None)


def _no_false_repair(g, seed, n, ref_n=360, ref_k=5):
    verdicts = {}
    for cmd in _random_commands(seed, n):
        d = g.check(cmd)
        verdicts[d.verdict] = verdicts.get(d.verdict, 0) + 1
        if d.verdict in ("pass", "repaired"):
            assert _reference_clear(d.command, n=ref_n, k=ref_k) > 0.0, (cmd, d.command, d.changes)
        if d.verdict == "repaired":
            for got, asked in zip(d.command["boats"], cmd["boats"]):
                assert (got["phi0"], got["phase"]) == (asked["phi0"], asked["phase"])
                assert got["amplitude"] <= asked["amplitude"]
        g.safe_stop("between commands")  # each command from (towards) rest, as a controller's first
        g.safe_stop("between commands")
    return verdicts


def test_repaired_random_commands_have_no_contact_by_the_dense_reference(repair_guard):
    verdicts = _no_false_repair(repair_guard, 5, 2, ref_n=120, ref_k=3)
    assert verdicts.get("repaired", 0) >= 1, verdicts


@pytest.mark.slow
def test_repaired_random_commands_have_no_contact_by_the_dense_reference_many(repair_guard):
    verdicts = _no_false_repair(repair_guard, 6, 40, ref_n=240, ref_k=3)
    assert verdicts.get("repaired", 0) >= 5, verdicts
