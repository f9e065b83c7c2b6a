"""The simulation layer: the paper's controller swimming in a simulated tank.

The plant, motion capture and tank (:mod:`.plant`), the closed-loop
simulator (:mod:`.simulator`), the independent contact monitor
(:mod:`.monitor`), step-response metrics (:mod:`.metrics`), the paper's
experiments (:mod:`.experiments`), the motor-model study (:mod:`.motor_study`), the timing sweep against the
certified tolerances (:mod:`.timing_sweep`) and the ``closed-loop`` fuzz target
(:mod:`.target`).  Fits of tank logs live in :mod:`modboat_verify.identification`.

May import: every layer below it (model, kernel, proof, runtime, testing).
"""

from .plant import PLANT_MOTORS, TIMING_DISTRIBUTIONS, WAKE_MODELS, MotionCapture, Plant, Tank, draw_timing
from .simulator import DEFAULT_DT, Decision, SimResult, Simulator, setpoint_schedule, simulate
from . import target as _target  # noqa: F401  (registers the "closed-loop" fuzz target)

__all__ = ["Plant", "MotionCapture", "Tank", "Simulator", "SimResult", "Decision", "setpoint_schedule", "simulate",
           "DEFAULT_DT", "WAKE_MODELS", "PLANT_MOTORS", "TIMING_DISTRIBUTIONS", "draw_timing"]
