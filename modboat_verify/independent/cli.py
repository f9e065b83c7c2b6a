"""The checker's own command line: ``check-proof`` and ``audit --check``, with nothing else loaded.

``modboat-verify check-proof ...`` and ``modboat-verify audit --check ...``
are dispatched here before the rest of the command line is built, and
``python -m modboat_verify.independent check-proof ...`` runs the same code
from a checkout with only numpy and shapely installed.  Either way the
process loads, of this package, only :mod:`modboat_verify.errors` and the
checker's own modules (``tests/test_independent_process.py`` runs it in a
subprocess and reads ``sys.modules``).

Exit codes: 0 verified, 1 a check failed (each problem named), 2 bad input
(one line on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import ModboatVerifyError

__all__ = ["main", "build_parser", "wants_checker", "CHECKER_COMMANDS"]

#: the commands this module runs: check-proof, and audit only with --check
CHECKER_COMMANDS = ("check-proof", "audit")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def wants_checker(argv) -> bool:
    """Whether ``argv`` (without the program name) is a command of the independent checker."""
    if not argv:
        return False
    head = argv[0]
    if head == "check-proof":
        return True
    return head == "audit" and "--check" in argv[1:]


def add_check_proof(sub) -> argparse.ArgumentParser:
    """Register ``check-proof`` on an argparse sub-parser collection (also used by the full command line)."""
    p = sub.add_parser(
        "check-proof",
        help="re-check a certificate's leaf evidence with code independent of the kernels and the search",
        description=(
            "Re-check DIR/STEM.json against DIR/STEM.proof.npz (written by certify --out): hash the certificate's "
            "design, rebuild every region of H, V, B, X, D and R from it, check that the leaves cover them, "
            "recompute the clearance at every leaf with an own polygon evaluator, and re-derive the verdict, "
            "every obligation's holds and the stated figures; what it cannot re-derive it lists as not checked. "
            "Loads nothing of the kernels, the region code or the branch and bound. Exit 0 verified, 1 failed, "
            "2 bad input."
        ),
    )
    p.add_argument("certificate", metavar="DIR/STEM.json", help="the certificate; its proof is STEM.proof.npz beside it")
    p.add_argument("--proof", metavar="FILE", help="the proof file, if not beside the certificate")
    p.add_argument("--design", metavar="TOML",
                   help="also require the certificate to be about this design file, compared in full (motor model "
                        "included), sections it omits taking the paper's values as a design file's do")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes that share the leaf evaluations (default: the machine's cores, at most 8)")
    p.add_argument("--json", action="store_true", help="print the answer as JSON")
    p.set_defaults(func=run_check_proof)
    return p


def run_check_proof(args) -> int:
    from .check_proof import check_proof

    res = check_proof(args.certificate, proof=args.proof, design_file=args.design, workers=args.workers)
    if args.json:
        print(json.dumps({"verified": res.verified, "problems": res.problems, "obligations": {k: {kk: vv for kk, vv in o.items() if kk != "lowest"}
                                                                  for k, o in res.obligations.items()},
                          "statements": res.statements, "leaves": res.leaves, "seconds": round(res.seconds, 3),
                          "checker": res.checker}, indent=2, allow_nan=False))
    else:
        print(res.summary())
    if not res.verified:
        print(f"check-proof: FAILED: {res.problems[0]}", file=sys.stderr)
    return 0 if res.verified else 1


def run_audit_check(args) -> int:
    from .check_audit import check_audit

    if not args.check:
        raise ModboatVerifyError("the independent checker runs audit only with --check (a log's summary: "
                                 "modboat-verify audit FILE)")
    res = check_audit(args.file)
    if args.json:
        print(json.dumps({"verified": res.verified, "problems": res.problems, "decisions": res.decisions,
                          "proven": res.proven, "proven_by_checker": res.proven_by_checker,
                          "unproven_stops": res.unproven_stops, "leaves": res.leaves,
                          "seconds": round(res.seconds, 3)}, indent=2, allow_nan=False))
    else:
        print(res.summary())
    return 0 if res.verified else 1


def build_parser(prog: str = "modboat-verify") -> argparse.ArgumentParser:
    parser = _Parser(prog=prog, description="The independent checker of certificates, proofs and audit logs.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    add_check_proof(sub)
    a = sub.add_parser("audit", help="re-verify a guard session logged with proofs (needs --check)")
    a.add_argument("file", metavar="FILE")
    a.add_argument("--check", action="store_true", help="re-verify every released command (required here)")
    a.add_argument("--json", action="store_true", help="print JSON (SI units in the key names)")
    a.set_defaults(func=run_audit_check)
    return parser


def main(argv=None, prog: str = "modboat-verify") -> int:
    parser = build_parser(prog)
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()
        return rc
    except BrokenPipeError:
        return 141
    except (ModboatVerifyError, ValueError, TypeError, OSError) as exc:
        print(f"{prog} {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
