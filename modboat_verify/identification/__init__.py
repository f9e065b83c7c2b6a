"""Identification from tank logs: the paper's procedures on measured data.

Measurement files (:mod:`.logs`), the drag and wake fits (:mod:`.identify`)
and the plant calibration against the paper's tables (:mod:`.calibrate`).
Identification fits real logs; it is not the simulator.  It may use the
simulator (to make test logs and to calibrate the plant), never the other way
round.

May import: every layer below it (model, kernel, proof, runtime, testing, sim).
"""
