"""The ``modboat-verify`` command line.

Each command group lives in its own module under ``modboat_verify.commands``
and registers its sub-commands through a ``register(subparsers)`` function.
Every command returns an exit code: 0 success, 1 a failed check (or a finding
with ``--strict``), 2 bad input with a one-line reason on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from .errors import ModboatVerifyError

__all__ = ["main", "build_parser", "EXIT_BROKEN_PIPE"]

# Command modules, in the order their commands are listed in --help.
_COMMAND_MODULES = (
    "geometry",   # map, clearance, bench
    "config",     # config
    "certify",    # certify
    "sweep",      # sweep
    "check_proof",  # check-proof
    "guard",      # guard serve, audit
    "fuzz",       # fuzz, replay
    "sim",        # sim, experiments
    "identify",   # identify drag, alpha, impulse, calibrate
    "cache",      # cache info, cache clear
)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="modboat-verify",
        description=(
            "Prove, test and enforce the safety of docked Modboats. Angles are in rad unless a command "
            "offers --deg; lengths print in mm, everything inside is SI."
        ),
    )
    from ._version import __version__

    parser.add_argument("--version", action="version", version=f"modboat-verify {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in _COMMAND_MODULES:
        try:
            mod = importlib.import_module(f"modboat_verify.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"modboat_verify.commands.{name}":
                continue
            raise
        mod.register(sub)
    return parser


#: Exit code when the reader of stdout went away (128 + SIGPIPE, what a shell reports for ``cmd | head``).
EXIT_BROKEN_PIPE = 141


def _stdout_gone() -> int:
    """The reader closed the pipe (``modboat-verify config L --json | head``): stop quietly.

    Python's own flush at exit would raise again on the dead pipe and print a
    trace, so stdout is pointed at /dev/null first.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout without a file descriptor
        pass
    return EXIT_BROKEN_PIPE


def _command_parser(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.ArgumentParser:
    """The (sub-)command parser that ``argv`` reaches: ``guard serve ...`` -> the parser of ``guard serve``."""
    p = parser
    for tok in argv:
        subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        if subs and tok in subs[0].choices:
            p = subs[0].choices[tok]
    return p


def _unknown_options(parser: argparse.ArgumentParser, argv: list[str], extras: list[str]) -> str:
    """One line for arguments no parser took: the closest valid options, then all of the command's."""
    import difflib

    p = _command_parser(parser, argv)
    opts = sorted({o for a in p._actions for o in a.option_strings if a.help is not argparse.SUPPRESS})
    close: list[str] = []
    for e in extras:
        if e.startswith("-"):
            close += [c for c in difflib.get_close_matches(e.split("=", 1)[0], opts, n=2, cutoff=0.6)
                      if c not in close]
    hint = f"; did you mean {' or '.join(close)}?" if close else ""
    return f"{p.prog}: error: unrecognized arguments: {' '.join(extras)}{hint} (valid options: {', '.join(opts)})\n"


def main(argv=None) -> int:
    args_in = sys.argv[1:] if argv is None else list(argv)
    from .independent.cli import wants_checker

    if wants_checker(args_in):
        # check-proof and audit --check run with the checker alone: no command module (and so nothing the
        # checker checks: kernels, regions, obligations, the guard, numba) is imported in this process
        from .independent.cli import main as checker_main

        return checker_main(args_in)
    words = [a for a in args_in if not a.startswith("-")][:2]
    if words == ["guard", "serve"]:  # signal handlers before the slow imports of build_parser
        from .commands import _early

        _early.install()
    parser = build_parser()
    try:
        args, extras = parser.parse_known_args(args_in)
        if extras:
            parser.exit(2, _unknown_options(parser, args_in, extras))
    except BrokenPipeError:  # --help into a closed pipe
        return _stdout_gone()
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()  # a dead reader shows here, not at interpreter exit
        return rc
    except BrokenPipeError:
        return _stdout_gone()
    except ModboatVerifyError as exc:
        print(f"modboat-verify {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError, OSError) as exc:
        print(f"modboat-verify {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("modboat-verify: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
