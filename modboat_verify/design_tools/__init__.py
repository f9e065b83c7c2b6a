"""Design tools built on the proof layer: parameter sweeps, maps and hints.

Tail parameters and their ranges (:mod:`.parameters`), one sweep point's
rigorous check (:mod:`.sweep_point`), the sweep itself (:mod:`.sweep`) and its
map figure (:mod:`.sweep_map`), and the hints that ``certify`` prints
(:mod:`.hints`).  They are users of the proof layer, not part of it: nothing
in :mod:`modboat_verify.proof` depends on them, except that ``certify`` asks
:func:`.hints.design_hints` for its hints (one lazy call, made only when hints
are asked for).

May import: :mod:`modboat_verify.model`, :mod:`modboat_verify.kernel`,
:mod:`modboat_verify.proof`.
"""
