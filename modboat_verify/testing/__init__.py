"""The testing layer: fuzz campaigns and Hypothesis strategies for users' test suites.

The target interface and registry (:mod:`.campaign`), the shrinker and JSON
encoding of counterexamples (:mod:`.shrink`), the campaign runner and replay
(:mod:`.fuzz`), the built-in targets (:mod:`.targets`) and the strategies
(:mod:`.strategies`, which need Hypothesis).

May import: :mod:`modboat_verify.model`, :mod:`modboat_verify.kernel`,
:mod:`modboat_verify.proof`, :mod:`modboat_verify.runtime`.
"""
