"""The runtime layer: every command checked before it reaches a boat.

The guard (:mod:`.guard`), its staged cycle changes (:mod:`.staging`) and its decisions (:mod:`.decision`), the guard's
numba kernels (:mod:`._guard_kernels`), the append-only audit log
(:mod:`.audit`) and the UDP proxy in front of the boats (:mod:`.proxy`).

May import: :mod:`modboat_verify.model`, :mod:`modboat_verify.kernel`.
"""
