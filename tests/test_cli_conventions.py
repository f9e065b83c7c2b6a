"""Conventions every command keeps: margins in mm, plugin targets, progress bars, budgets, pipes, foreign files."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from modboat_verify import cli
from modboat_verify.commands._options import _NoBar, progress_bar
from modboat_verify.testing.campaign import Target, Violation, register_target
from modboat_verify.testing.fuzz import run_campaign

ROOT = Path(__file__).resolve().parents[1]


def _run(capsys, argv):
    try:
        rc = cli.main(argv)
    except SystemExit as exc:  # argparse's own exit for a bad argument
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


# ------------------------------------------------------------------ one unit for margins
MARGIN_COMMANDS = [
    ["certify"],
    ["map", "--pair", "vertical", "--out", "d"],
    ["fuzz"],
    ["sim", "L", "--protocol", "velocity-step"],
    ["guard", "serve", "--config", "L", "--boats", "b.toml", "--listen", "127.0.0.1:0"],
]


@pytest.mark.parametrize("argv", MARGIN_COMMANDS, ids=lambda a: " ".join(a[:2]))
def test_every_command_takes_its_margin_in_mm(argv):
    """Catches a command that reads --margin-mm in m, or one without --margin-mm."""
    args = cli.build_parser().parse_args(argv + ["--margin-mm", "2.5"])
    assert args.margin_mm == 2.5


@pytest.mark.parametrize("argv", [["fuzz"], ["sim", "L", "--protocol", "velocity-step"]])
def test_the_old_metres_flag_is_a_deprecated_alias(argv, capsys):
    args = cli.build_parser().parse_args(argv + ["--margin", "0.002"])
    assert args.margin_mm == pytest.approx(2.0)
    assert "deprecated" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "1e400", "two"])
def test_bad_margins_exit_2_naming_the_flag(value, capsys):
    rc, _, err = _run(capsys, ["fuzz", "--margin-mm", value, "--seconds", "0.1"])
    assert rc == 2 and "--margin-mm" in err and value in err


def test_fuzz_margin_reaches_the_campaign_in_m(monkeypatch, capsys):
    seen = {}

    def fake(target, **kw):
        seen.update(kw)
        raise KeyboardInterrupt  # stop before any work

    monkeypatch.setattr("modboat_verify.testing.fuzz.run_campaign", fake)
    assert cli.main(["fuzz", "--target", "allocation", "--margin-mm", "3", "--quiet"]) == 130
    assert seen["margin"] == pytest.approx(0.003)


# ------------------------------------------------------------------ targets registered by plugins
PLUGIN = textwrap.dedent(
    '''
    from modboat_verify.testing.campaign import Target, Violation, register_target

    class Odd(Target):
        def draw(self, rng):
            return {"n": int(rng.integers(0, 100))}

        def check(self, ex):
            return Violation("odd", f"n={ex['n']} is odd", 1.0, "count") if ex["n"] % 2 else None

    register_target("plugin-odd", Odd)
    '''
)


def test_a_target_registered_by_a_plugin_module_is_selectable(tmp_path, monkeypatch, capsys):
    """Catches argparse choices fixed before --plugin modules register their targets."""
    (tmp_path / "my_fuzz_plugin.py").write_text(PLUGIN, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    rc, out, err = _run(capsys, ["fuzz", "--plugin", "my_fuzz_plugin", "--target", "plugin-odd", "--seconds", "0.5",
                                 "--seed", "4", "--quiet", "--json"])
    assert rc == 1, err  # the planted property fails, so the target really ran
    d = json.loads(out)
    assert list(d["per_target"]) == ["plugin-odd"] and d["counterexamples"][0]["property"] == "odd"


def test_an_unknown_target_is_refused_with_the_known_names(capsys):
    rc, _, err = _run(capsys, ["fuzz", "--target", "no-such-target", "--seconds", "0.1"])
    assert rc == 2 and "'no-such-target'" in err and "allocation" in err


# ------------------------------------------------------------------ the budget
class _SlowStart(Target):
    """Start-up 0.6 s, 0.05 s per example: the budget must pay for both."""

    def prepare(self):
        time.sleep(0.6)

    def draw(self, rng):
        return {"x": float(rng.uniform())}

    def check(self, ex):
        time.sleep(0.05)
        return None


register_target("test-slow-start", _SlowStart)


def test_the_budget_includes_a_targets_start_up():
    """Catches a campaign that adds start-up on top of --seconds (it took 1.6 s for a 1 s budget)."""
    t0 = time.monotonic()
    res = run_campaign("test-slow-start", seconds=1.0, seed=1, hypothesis_share=0.0)
    wall = time.monotonic() - t0
    st = res.per_target["test-slow-start"]
    assert st["startup_s"] >= 0.6
    assert st["startup_s"] + st["elapsed_s"] <= 1.0 + 0.05 + 0.25  # one example's overrun and scheduling slack
    assert wall < 1.0 + 0.05 + 0.5


def test_closed_loop_guards_do_not_build_the_cell_table():
    """The table cost seconds per design and set of pair kinds and overran the target's share."""
    pytest.importorskip("modboat_verify.sim")
    from modboat_verify import Lattice, TailDesign
    from modboat_verify.sim.target import ClosedLoopTarget
    from modboat_verify.testing.campaign import Context

    d = TailDesign.modboat()
    ctx = Context(design=d, seed=0, max_boats=4, margin=0.0, transition="synchronized", hooks={})
    g = ClosedLoopTarget(ctx).guard_factory(Lattice.from_ascii("##\n##"), d, 0.0, "synchronized")
    assert g._q == 0  # no amplitude cells: every cycle checked exactly


# ------------------------------------------------------------------ progress bars
class _TTY(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_shows_the_time_left_and_quiet_shows_nothing():
    s = _TTY()
    bar = progress_bar(total=4.0, desc="fuzz", unit="s", stream=s)
    bar.update(1.0)
    bar.close()
    text = s.getvalue()
    assert "fuzz" in text and "/4.0 s" in text and "<" in text  # elapsed<remaining
    assert isinstance(progress_bar(total=4.0, quiet=True), _NoBar)
    s2 = io.StringIO()  # not a terminal: no bar in a CI log
    b2 = progress_bar(total=4.0, stream=s2)
    b2.update(1)
    b2.close()
    assert s2.getvalue() == ""


@pytest.mark.parametrize("argv", [["certify"], ["fuzz"], ["experiments"]])
def test_long_commands_take_quiet(argv):
    assert cli.build_parser().parse_args(argv + ["--quiet"]).quiet is True


# ------------------------------------------------------------------ pipes and foreign files
def test_a_closed_pipe_ends_quietly():
    """``modboat-verify config L --json | head`` must not print a trace or an error."""
    r, w = os.pipe()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen([sys.executable, "-m", "modboat_verify", "config", "L", "--json"], stdout=w,
                         stderr=subprocess.PIPE, env=env)
    os.close(w)
    os.close(r)  # no reader left: the first write fails with EPIPE
    _, err = p.communicate(timeout=120)
    assert p.returncode == cli.EXIT_BROKEN_PIPE, err
    assert b"Traceback" not in err and b"Broken pipe" not in err and b"BrokenPipe" not in err, err


def test_audit_of_an_unrelated_jsonl_file_fails(tmp_path, capsys):
    """Catches ``audit`` summarising 0 decisions from a file no guard wrote, and exiting 0."""
    p = tmp_path / "events.jsonl"
    p.write_text('{"user": "a", "clicks": 3}\n{"user": "b", "clicks": 5}\n', encoding="utf-8")
    rc, _, err = _run(capsys, ["audit", str(p)])
    assert rc == 2 and "not a guard audit log" in err and "2 line(s)" in err
    (tmp_path / "empty.jsonl").write_text("", encoding="utf-8")
    assert _run(capsys, ["audit", str(tmp_path / "empty.jsonl")])[0] == 2
    (tmp_path / "text.jsonl").write_text("hello\nworld\n", encoding="utf-8")
    assert _run(capsys, ["audit", str(tmp_path / "text.jsonl"), "--json"])[0] == 2


@pytest.mark.slow
def test_certify_reports_every_step_to_its_bar():
    """Catches a bar whose total is wrong (it would stop short of 100 % or overflow)."""
    from modboat_verify import certify

    seen = []
    certify(configurations=["L", "parallel-2"], on_step=lambda done, total: seen.append((done, total)))
    totals = {t for _, t in seen}
    assert len(totals) == 1 and [d for d, _ in seen] == list(range(1, len(seen) + 1))
    assert seen[-1][0] == seen[-1][1] == 1 + 8 + 2  # the fields, eight claims, two configurations


def test_experiments_report_every_run_to_their_bar():
    from modboat_verify.sim.experiments import run_experiments

    seen = []
    run_experiments(repeats=1, configs=("parallel-2",), variants=False, on_run=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1][0] == seen[-1][1] and [d for d, _ in seen] == list(range(1, len(seen) + 1))
