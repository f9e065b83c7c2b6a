"""The fuzz engine and its CLI: exit codes, JSON, files, replay determinism, shrinking, the example database."""

from __future__ import annotations

import json
import math

import pytest

from modboat_verify import cli
from modboat_verify.testing.campaign import COUNTEREXAMPLE_FORMAT, Target, Violation, register_target, target_names
from modboat_verify.testing.shrink import decode_json, encode_json, shrink
from modboat_verify.testing.fuzz import replay, run_campaign


class _Threshold(Target):
    """Toy target with a known answer: fails when x > 0.5 and the list has >= 2 items (simplest: x ~ 0.6, [0, 0])."""

    name = "toy-threshold"

    def draw(self, rng):
        return {"x": float(rng.uniform(0, 1)), "items": [int(v) for v in rng.integers(0, 100, int(rng.integers(0, 6)))]}

    def check(self, ex):
        if ex["x"] > 0.5 and len(ex["items"]) >= 2:
            return Violation("x-too-big", f"x={ex['x']!r} > 0.5 with {len(ex['items'])} items", ex["x"] - 0.5, "1")
        return None


register_target("toy-threshold", _Threshold)


def _run(capsys, argv):
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


# ------------------------------------------------------------------ shrinking
def test_shrink_finds_the_simplest_failing_example():
    ex = {"x": 0.87654321, "items": [17, 42, 3, 99, 5]}
    small, checks = shrink(ex, lambda e: _Threshold(None).check(e) is not None)
    assert small["items"] == [0, 0] and 0.5 < small["x"] <= 0.6
    assert checks > 0


def test_shrink_leaves_a_non_shrinkable_example_alone():
    ex = {"x": 1.0, "items": [0, 0]}
    assert shrink(ex, lambda e: e == ex)[0] == ex


def test_json_round_trips_non_finite_floats():
    v = {"a": [math.nan, math.inf, -math.inf, 1.5], "b": "s"}
    enc = encode_json(v)
    json.dumps(enc, allow_nan=False)  # strict JSON
    back = decode_json(json.loads(json.dumps(enc)))
    assert math.isnan(back["a"][0]) and back["a"][1:] == [math.inf, -math.inf, 1.5] and back["b"] == "s"


# ------------------------------------------------------------------ campaigns
def test_builtin_targets_are_registered():
    assert {"allocation", "kernel", "guard", "controller", "general"} <= set(target_names())


def test_campaign_is_seeded_and_shrinks(tmp_path):
    res = run_campaign("toy-threshold", seconds=0.3, seed=7, out=tmp_path, hypothesis_share=0.0)
    assert res.seed == 7 and res.examples > 0
    (cx,) = res.counterexamples
    assert cx.input["items"] == [0, 0] and 0.5 < cx.input["x"] <= 0.6 and len(repr(cx.input["x"])) <= 4
    assert cx.violation.property == "x-too-big" and cx.violation.amount == pytest.approx(cx.input["x"] - 0.5)
    data = json.loads(open(cx.path).read())
    assert data["format"] == COUNTEREXAMPLE_FORMAT and data["seed"] == 7 and data["input"] == cx.input


@pytest.mark.parametrize("target", ["allocation", "kernel", "guard", "controller", "general"])
def test_real_targets_find_nothing_in_a_short_campaign(target):
    """Our own code, briefly: a counterexample here is a finding to fix, reported with its input."""
    res = run_campaign(target, seconds=1.5, seed=11)
    assert res.per_target[target]["examples"] > 0
    assert res.counterexamples == [], [c.to_dict()["message"] for c in res.counterexamples]


class _PassEverything:
    """Planted bug: a general guard that releases every well-formed command unchecked."""

    def __init__(self, lattice, design, *, margin, transition):
        from modboat_verify.runtime.guard import Guard

        self.real = Guard(lattice, design, margin=margin, transition=transition, waveform="general")
        self.lattice, self.design = lattice, design

    def check(self, cmd):
        from types import SimpleNamespace

        from modboat_verify.errors import CommandError
        from modboat_verify.model.general import GeneralCommand

        try:
            rel = GeneralCommand.from_dict(cmd, design=self.design, lattice=self.lattice)
        except CommandError:
            return self.real.check(cmd)
        return SimpleNamespace(verdict="pass", released_command=rel)

    def check_trajectory(self, *args, **kwargs):
        return self.real.check_trajectory(*args, **kwargs)


@pytest.mark.slow
def test_the_general_target_catches_a_guard_that_passes_everything():
    res = run_campaign("general", seconds=4.0, seed=5, hooks={"general_guard_factory": _PassEverything},
                       hypothesis_share=0.0)
    assert res.counterexamples, "a guard that checks nothing went unnoticed"
    assert res.counterexamples[0].violation.property == "general-emitted-collision"


def test_bad_campaign_arguments():
    with pytest.raises(ValueError, match="target='nope'"):
        run_campaign("nope", seconds=1)
    with pytest.raises(ValueError, match="seconds=0"):
        run_campaign("allocation", seconds=0)
    with pytest.raises(ValueError, match="max_boats=1"):
        run_campaign("allocation", seconds=1, max_boats=1)
    with pytest.raises(ValueError, match="transition='sideways'"):
        run_campaign("allocation", seconds=1, transition="sideways")


def test_example_database_replays_what_was_found(tmp_path):
    db = tmp_path / "db"
    first = run_campaign("toy-threshold", seconds=0.2, seed=1, db=db, hypothesis_share=0.0)
    assert first.counterexamples[0].found_by == "random-search"
    again = run_campaign("toy-threshold", seconds=0.2, seed=2, db=db, hypothesis_share=0.0)
    assert again.counterexamples[0].found_by == "example-database"
    assert again.counterexamples[0].input == first.counterexamples[0].input


# ------------------------------------------------------------------ CLI
def test_cli_exit_0_and_seed_printed(capsys):
    rc, out, err = _run(capsys, ["fuzz", "--target", "allocation", "--seconds", "0.5", "--seed", "42"])
    assert rc == 0
    assert "seed 42" in err and "seed 42" in out


def test_cli_exit_1_with_json_and_files(capsys, tmp_path):
    rc, out, err = _run(capsys, ["fuzz", "--target", "toy-threshold", "--seconds", "0.3", "--seed", "3",
                                 "--out", str(tmp_path), "--json"])
    assert rc == 1
    d = json.loads(out)
    assert {"seed", "target", "seconds", "examples", "counterexamples"} <= set(d)
    assert d["seed"] == 3 and d["target"] == "toy-threshold" and d["seconds"] == 0.3 and d["examples"] > 0
    (c,) = d["counterexamples"]
    assert c["input"]["items"] == [0, 0] and 0.5 < c["input"]["x"] <= 0.6 and c["property"] == "x-too-big"
    assert c["violated_by"] == pytest.approx(c["input"]["x"] - 0.5) and c["message"]
    assert c["file"] and (tmp_path / c["file"].split("/")[-1]).exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["fuzz", "--target", "nope"],
        ["fuzz", "--seconds", "0"],
        ["fuzz", "--seconds", "inf"],
        ["fuzz", "--seed", "-1"],
        ["fuzz", "--seed", "x"],
        ["fuzz", "--max-boats", "1"],
        ["fuzz", "--plugin", "no.such.module", "--seconds", "0.1"],
        ["replay", "/no/such/file.json"],
    ],
)
def test_cli_bad_arguments_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as e:
        rc = cli.main(argv)
        raise SystemExit(rc)
    assert e.value.code == 2
    assert capsys.readouterr().err.strip()


def test_replay_is_deterministic_and_exits_1_while_failing(capsys, tmp_path):
    res = run_campaign("toy-threshold", seconds=0.2, seed=5, out=tmp_path, hypothesis_share=0.0)
    path = res.counterexamples[0].path
    outs = []
    for _ in range(2):
        rc, out, _ = _run(capsys, ["replay", path, "--json"])
        assert rc == 1
        outs.append(json.loads(out))
    assert outs[0] == outs[1] and outs[0]["reproduced"] is True
    assert outs[0]["violation"]["amount"] == pytest.approx(res.counterexamples[0].violation.amount)


def test_replay_exits_0_once_fixed(capsys, tmp_path):
    res = run_campaign("toy-threshold", seconds=0.2, seed=5, out=tmp_path, hypothesis_share=0.0)
    path = res.counterexamples[0].path
    data = json.loads(open(path).read())
    data["input"]["x"] = 0.1  # what the code now does with this input: no violation
    fixed = tmp_path / "fixed.json"
    fixed.write_text(json.dumps(data))
    rc, out, _ = _run(capsys, ["replay", str(fixed)])
    assert rc == 0 and "no longer fails" in out


def test_replay_rejects_foreign_files(capsys, tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"format": "something-else"}')
    rc, _, err = _run(capsys, ["replay", str(p)])
    assert rc == 2 and "not a counterexample file" in err
    p.write_text("not json")
    rc, _, err = _run(capsys, ["replay", str(p)])
    assert rc == 2 and "not JSON" in err


def test_replay_of_a_real_target_round_trips(tmp_path):
    """A hand-made allocation counterexample file replays (here: not reproduced, the real allocate is sound)."""
    from modboat_verify import TailDesign

    rec = {
        "format": COUNTEREXAMPLE_FORMAT, "target": "allocation", "property": "column-sign-sharing", "seed": 0,
        "input": {"cells": [[0, 0], [0, 1], [1, 0]], "wrench": [1e-3, -2e-4]},
        "context": {"design": TailDesign.modboat().to_sections(), "margin_m": 0.0, "transition": "synchronized"},
    }
    p = tmp_path / "a.json"
    p.write_text(json.dumps(rec))
    r1, r2 = replay(p), replay(p)
    assert not r1.reproduced and r1.to_dict() == r2.to_dict()
