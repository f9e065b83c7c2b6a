"""``modboat-verify fuzz`` and ``modboat-verify replay``: seeded campaigns and their counterexamples.

Exit codes: 0 nothing found (replay: the counterexample no longer fails),
1 counterexamples (replay: it still fails), 2 bad arguments.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys

from ._options import add_margin_mm, add_quiet, progress_bar

__all__ = ["register", "run_fuzz", "run_replay"]


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive finite number of seconds")
    return v


def _seed(text: str) -> int:
    try:
        v = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seed {text!r} is not a non-negative integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"seed {text!r} must be >= 0")
    return v


def _boats(text: str) -> int:
    try:
        v = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--max-boats {text!r} is not an integer") from None
    if v < 2:
        raise argparse.ArgumentTypeError(f"--max-boats {text!r} must be >= 2 (control needs two columns)")
    return v


def register(subparsers) -> None:
    from ..testing.campaign import target_names

    names = list(target_names())
    p = subparsers.add_parser(
        "fuzz",
        help="seeded, time-budgeted fuzz campaign; shrunk counterexamples as replayable JSON files",
        description=(
            "Search for counterexamples to the suite's properties for a time budget. Targets: "
            + ", ".join(names)
            + ", those that --plugin modules or installed packages (entry-point group "
            "modboat_verify.fuzz_targets) register, or all. The seed is always printed. Exit 0 when nothing was "
            "found, 1 with counterexamples, 2 on bad arguments."
        ),
    )
    # No argparse choices: targets that --plugin modules register exist only after the arguments are read.
    p.add_argument("--target", default="all", metavar="NAME",
                   help="what to fuzz: a registered target or all (default all)")
    p.add_argument("--seconds", type=_positive_float, default=10.0, metavar="S", help="search budget in s (default 10)")
    p.add_argument("--seed", type=_seed, default=None, metavar="N", help="seed (default: random, printed)")
    p.add_argument("--max-boats", type=_boats, default=6, metavar="M", help="largest lattice drawn (default 6)")
    p.add_argument("--out", metavar="DIR", help="write one JSON file per counterexample here")
    p.add_argument("--db", metavar="DIR", help="Hypothesis example database directory (keep it in a CI cache)")
    p.add_argument("--design", metavar="D", help="design file (TOML); default the paper's Modboat")
    add_margin_mm(p, what="required clearance", metres_alias=True)
    p.add_argument("--transition", choices=("synchronized", "equal-speed", "independent", "phase-locked"),
                   default=None,
                   help="motor model of the cycle-boundary jump (default: the design's [motors] model)")
    p.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                   help="import MODULE first (it may call modboat_verify.register_target, defined in "
                        "modboat_verify.testing.campaign); repeatable")
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    add_quiet(p)
    p.set_defaults(func=run_fuzz)

    r = subparsers.add_parser(
        "replay",
        help="re-run a counterexample file written by fuzz --out",
        description=(
            "Re-run a counterexample deterministically against the installed code. Exit 1 when it still "
            "violates the recorded property, 0 when it no longer does, 2 for a bad file."
        ),
    )
    r.add_argument("file", metavar="FILE")
    r.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                   help="import MODULE first, the one that registers the counterexample's target (fuzz prints "
                        "the replay command with it); repeatable")
    r.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    r.set_defaults(func=run_replay)


def _import_plugins(mods) -> None:
    """Import each ``--plugin`` module; the current directory is searched too, as ``python -m`` does."""
    import os

    if mods and os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.append(os.getcwd())  # after the installed packages: a local file never shadows one
    for m in mods:
        try:
            importlib.import_module(m)
        except ImportError as exc:
            raise ValueError(f"--plugin {m!r} cannot be imported: {exc}") from None


class _Progress:
    """A tqdm bar over the campaign's budget (s), with the current target and counts as its postfix."""

    def __init__(self, seconds: float, quiet: bool):
        self.bar = progress_bar(total=round(seconds, 1), desc="fuzz", unit="s", quiet=quiet)
        self.done = 0.0  # s of earlier targets
        self.target = None
        self.shown = 0.0
        self.last = 0.0

    def __call__(self, p: dict) -> None:
        if p["target"] != self.target:
            if self.target is not None:
                self.done += self.last
            self.target = p["target"]
        self.last = min(p["elapsed_s"], p["budget_s"])
        now = min(round(self.done + self.last, 1), self.bar.total or 0.0)
        if now > self.shown:
            self.bar.update(now - self.shown)
            self.shown = now
        self.bar.set_postfix_str(f"{p['target']}: {p['examples']} examples, {p['counterexamples']} found")

    def close(self) -> None:
        self.bar.close()


def _format_cx(c: dict) -> str:
    lines = [
        f"counterexample [{c['target']}] {c['property']}: violated by {c['violated_by']:.6g} {c['unit']}",
        f"  {c['message']}",
        f"  input: {json.dumps(c['input'], separators=(',', ':'))}",
    ]
    if c.get("file"):
        plugin = f"--plugin {c['plugin']} " if c.get("plugin") else ""
        lines.append(f"  replay: modboat-verify replay {plugin}{c['file']}")
    return "\n".join(lines)


def run_fuzz(args) -> int:
    from ..model.design import TailDesign
    from ..testing.fuzz import run_campaign

    _import_plugins(args.plugin)
    design = TailDesign.from_toml(args.design) if args.design else None
    import os

    from ..testing.campaign import target_names

    names = target_names()
    if args.target != "all" and args.target not in names:
        raise ValueError(f"--target {args.target!r} is not a registered target; choose one of "
                         f"{', '.join(names)} or all")
    seed = args.seed if args.seed is not None else int.from_bytes(os.urandom(4), "little")
    # The seed first, before any work, so a crash or a kill still leaves it in the log.
    shown = design if design is not None else TailDesign.modboat()
    print(f"fuzz: target {args.target}, seed {seed}, budget {args.seconds:g} s, motors "
          f"{shown.motor_summary(args.transition)}", file=sys.stderr, flush=True)
    progress = _Progress(args.seconds, args.quiet)
    try:
        res = run_campaign(
            args.target, seconds=args.seconds, seed=seed, max_boats=args.max_boats, out=args.out, db=args.db,
            design=design, margin=args.margin_mm / 1e3, transition=args.transition, progress=progress,
        )
    finally:
        progress.close()
    d = res.to_dict()
    if args.json:
        print(json.dumps(d, indent=2, allow_nan=False))
    else:
        for name, st in d["per_target"].items():
            rate = st["examples"] / st["elapsed_s"] if st["elapsed_s"] > 0 else 0.0
            start = f", start-up {st['startup_s']:.1f} s" if st.get("startup_s", 0.0) >= 0.05 else ""
            print(f"{name:<12} {st['examples']:>9} examples in {st['elapsed_s']:.1f} s ({rate:.0f}/s{start})")
        for name, why in d["skipped"].items():
            print(f"{name:<12} skipped: {why}")
        for c in d["counterexamples"]:
            print(_format_cx(c))
        print(f"seed {seed}: {res.examples} examples, {len(res.counterexamples)} counterexample(s)")
    return 1 if res.found else 0


def run_replay(args) -> int:
    from ..testing.fuzz import replay

    _import_plugins(args.plugin)
    r = replay(args.file)
    if args.json:
        print(json.dumps(r.to_dict(), indent=2, allow_nan=False))
    else:
        rec = r.recorded
        print(f"replay [{rec['target']}] {rec['property']} (seed {rec.get('seed')})")
        if r.violation is None:
            print("  no longer fails: the recorded property holds for this input")
        else:
            v = r.violation
            print(f"  {v.property}: violated by {v.amount:.6g} {v.unit}")
            print(f"  {v.message}")
        print("reproduced" if r.reproduced else "not reproduced")
    return 1 if r.reproduced else 0
