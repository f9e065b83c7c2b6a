"""The model layer: what a raft of Modboats is and what its controller asks of it.

Tail designs and their tables (:mod:`.design`), lattice configurations
(:mod:`.lattice`), the force allocation ``f = P+ b`` (:mod:`.allocation`), the
paper's collective controller (:mod:`.controller`), the tail waveform
(:mod:`.waveform`) and one cycle's command (:mod:`.command`).

May import: :mod:`modboat_verify.errors` and the scientific stack; no other layer.
"""
