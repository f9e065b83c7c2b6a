"""``modboat-verify check-proof DIR/STEM.json``: re-check a certificate's proof with the independent checker.

The command itself lives in :mod:`modboat_verify.independent.cli`, and
:func:`modboat_verify.cli.main` dispatches ``check-proof`` there before it
builds the rest of the command line, so the check runs in a process that has
loaded nothing it checks.  This module only lists it in ``--help``.

Exit codes: 0 verified, 1 the proof fails (each problem named), 2 a file
that is missing or cannot be read (one line on stderr).
"""

from __future__ import annotations

from ..independent.cli import add_check_proof, run_check_proof

__all__ = ["register", "run"]

run = run_check_proof


def register(subparsers) -> None:
    add_check_proof(subparsers)
