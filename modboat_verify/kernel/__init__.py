"""The geometry layer: how close two neighbours' tails come, fast and with a stated error.

The tail outline as convex sectors (:mod:`.outline`), the numba kernels
(:mod:`._kernels`, :mod:`._region`; never called directly by users), their
checked wrappers (:mod:`.clearance`), the rigorous region minimum that every
"safe" rests on (:mod:`.checker`), the independent shapely reference
(:mod:`.reference`), the kernel warm-up (:mod:`.warmup`), the on-disk caches
(:mod:`.cache`) and the kernel benchmark (:mod:`.benchmark`).

May import: :mod:`modboat_verify.model` and :mod:`modboat_verify.errors`.
"""
