"""The proof layer: the paper's safety claims as obligations, and the certificate.

Results and findings (:mod:`.results`), the sets of motor angles each claim
covers (:mod:`.regions`), the obligations H, V, A, D, K, X, R
(:mod:`.obligations`) and B (:mod:`.gamma`), the configuration sweep
(:mod:`.configurations`), ``certify`` (:mod:`.certification`), the certificate
(:mod:`.certificate`) and its Markdown report and figures (:mod:`.report`).

May import: :mod:`modboat_verify.model`, :mod:`modboat_verify.kernel`.
"""
