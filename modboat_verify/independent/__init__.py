"""The independent checker: re-checks certificates, proof files and audit logs.

It stands apart from what it checks.  Its modules import only the standard
library, numpy, shapely and :mod:`modboat_verify.errors`; importing it (or
running ``check-proof`` and ``audit --check``) loads nothing else of the
package: no kernel, no region code, no obligation, no guard, no numba.  Its
own outline and polygon distance (:mod:`.check_outline`), the proof checker
(:mod:`.check_proof`) and the audit-log checker (:mod:`.check_audit`) are the
whole trusted base; ``docs/proofcheck.md`` states it.

May import: :mod:`modboat_verify.errors` (and nothing else of the package).
"""
