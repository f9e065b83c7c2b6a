"""modboat-verify: proofs, tests and a runtime guard for docked Modboats.

The public names are re-exported here; everything else is internal.
"""

__version__ = "0.1.0"

from .errors import CommandError, ControlError, DesignError, LatticeError, ModboatVerifyError
from .design import TailDesign, wrap_angle
from .lattice import Lattice, config_names, fixed_polyominoes
from .allocation import DragCoefficients, allocate, drag_coefficients, structural_matrix
from .command import BoatCommand, CycleCommand, check_command
from .waveform import boundary_angles, motor_angles
from .clearance import (
    PAIRS,
    CollisionMap,
    collides,
    collision_map,
    kernel_error_bound,
    lipschitz_constant,
    pair_offset,
    signed_clearance,
    warmup,
)
from .controller import (
    CollectiveController,
    Observation,
    Setpoint,
    amplitudes_for_forces,
    command_for_forces,
    command_for_wrench,
)
from .guard import Decision, Guard
from .audit import AuditLog, read_audit, summarize
from .proxy import GuardProxy

__all__ = [
    "__version__",
    "ModboatVerifyError",
    "DesignError",
    "LatticeError",
    "CommandError",
    "ControlError",
    "TailDesign",
    "wrap_angle",
    "Lattice",
    "config_names",
    "fixed_polyominoes",
    "DragCoefficients",
    "allocate",
    "drag_coefficients",
    "structural_matrix",
    "BoatCommand",
    "CycleCommand",
    "check_command",
    "boundary_angles",
    "motor_angles",
    "PAIRS",
    "CollisionMap",
    "collides",
    "collision_map",
    "kernel_error_bound",
    "lipschitz_constant",
    "pair_offset",
    "signed_clearance",
    "warmup",
    "CollectiveController",
    "Observation",
    "Setpoint",
    "amplitudes_for_forces",
    "command_for_forces",
    "command_for_wrench",
    "run_campaign",
    "register_target",
    "replay",
    "Simulator",
    "SimResult",
    "Plant",
    "MotionCapture",
    "Tank",
    "setpoint_schedule",
    "simulate",
    "ContactMonitor",
    "Contact",
    "run_protocol",
    "run_experiments",
    "rise_time",
    "rms_after",
    "Guard",
    "Decision",
    "AuditLog",
    "read_audit",
    "summarize",
    "GuardProxy",
]

# Fuzz campaigns (the Hypothesis strategies stay in modboat_verify.strategies: hypothesis is a test dependency).
from .fuzz import register_target, replay, run_campaign  # noqa: E402

# Closed-loop simulation, the contact monitor and the paper's experiments.
from .monitor import Contact, ContactMonitor  # noqa: E402
from .sim import MotionCapture, Plant, SimResult, Simulator, Tank, setpoint_schedule, simulate  # noqa: E402
from .experiments import rise_time, rms_after, run_experiments, run_protocol  # noqa: E402

# Certification: the proof obligations of SPEC §5 and the certificate.
from .obligations import Finding, ObligationResult, gamma_max  # noqa: E402
from .certification import Certificate, certify  # noqa: E402

__all__ += ["Finding", "ObligationResult", "gamma_max", "Certificate", "certify"]
