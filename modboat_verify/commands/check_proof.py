"""``modboat-verify check-proof DIR/STEM.json``: re-check a certificate's proof with the independent checker.

Exit codes: 0 verified, 1 the proof fails (each problem named), 2 a file
that is missing or cannot be read (one line on stderr).
"""

from __future__ import annotations

import json
import sys

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "check-proof",
        help="re-check a certificate's leaf evidence with code independent of the kernels and the search",
        description=(
            "Re-check DIR/STEM.json against DIR/STEM.proof.npz (written by certify --out): rebuild every region "
            "of H, V, B, X, D and R from the design, its tables and the certificate's gamma_max brackets, check that the leaves cover them, and recompute "
            "the clearance at every leaf with an own polygon evaluator. Shares no code with the numba kernels, "
            "the region code or the branch and bound. Exit 0 verified, 1 failed, 2 bad input."
        ),
    )
    p.add_argument("certificate", metavar="DIR/STEM.json", help="the certificate; its proof is STEM.proof.npz beside it")
    p.add_argument("--proof", metavar="FILE", help="the proof file, if not beside the certificate")
    p.add_argument("--design", metavar="TOML", help="also require the proof to be about this design file")
    p.add_argument("--json", action="store_true", help="print the answer as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..independent.check_proof import check_proof

    res = check_proof(args.certificate, proof=args.proof, design_file=args.design)
    if args.json:
        print(json.dumps({"verified": res.verified, "problems": res.problems, "obligations": res.obligations,
                          "leaves": res.leaves, "seconds": round(res.seconds, 3), "checker": res.checker},
                         indent=2, allow_nan=False))
    else:
        print(res.summary())
    if not res.verified:
        print(f"check-proof: FAILED: {res.problems[0]}", file=sys.stderr)
    return 0 if res.verified else 1
