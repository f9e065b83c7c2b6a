"""The ``modboat-verify`` command line.

Each command group lives in its own module under ``modboat_verify.commands``
and registers its sub-commands through a ``register(subparsers)`` function.
Every command returns an exit code: 0 success, 1 a failed check (or a finding
with ``--strict``), 2 bad input with a one-line reason on stderr.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import ModboatVerifyError

__all__ = ["main", "build_parser"]

# Command modules, in the order their commands are listed in --help.
_COMMAND_MODULES = (
    "geometry",   # map, clearance, bench
    "config",     # config
    "certify",    # certify
    "guard",      # guard serve, audit
    "fuzz",       # fuzz, replay
    "sim",        # sim, experiments
    "identify",   # identify drag, alpha, impulse, calibrate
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


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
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
