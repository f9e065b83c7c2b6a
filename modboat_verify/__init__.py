"""modboat-verify: proofs, tests and a runtime guard for docked Modboats.

The package is layered; each layer may import only the layers before it:

=================  ======================================================
``model``          tail designs, lattices, allocation, controller, waveform,
                   one cycle's command
``kernel``         tail outlines, the numba clearance kernels, the rigorous
                   region checker, the shapely reference
``proof``          the paper's claims as obligations, ``certify``, certificates
``design_tools``   parameter sweeps, sweep maps, certify's hints
``runtime``        the guard, its audit log and the UDP proxy
``testing``        fuzz campaigns, targets and Hypothesis strategies
``sim``            the simulated tank, the contact monitor, the experiments
``identification`` fits of tank logs: drag, wake factors, calibration
``commands``       the command line
=================  ======================================================

Apart from the layers, :mod:`modboat_verify.independent` is the independent
checker of certificates, proof files and audit logs: it imports only
:mod:`modboat_verify.errors` of the package.

The public names are re-exported here, each imported on first use (PEP 562):
``import modboat_verify`` loads only the error types, so the independent
checker (:mod:`modboat_verify.independent`) runs in a process that has loaded
nothing it checks.  Everything else is internal.
"""

from ._version import __version__
from .errors import CommandError, ControlError, DataError, DesignError, LatticeError, ModboatVerifyError, ProofError

#: public name -> the module that defines it (imported on first use, PEP 562)
_LAZY = {
    "write_proof": ".proof.evidence",
    "check_proof": ".independent.check_proof",
    "ProofCheck": ".independent.check_proof",
    "cover_region": ".kernel.evidence",
    "Cover": ".kernel.evidence",
    "TailDesign": ".model.design",
    "MOTOR_MODELS": ".model.design",
    "check_motor_model": ".model.design",
    "wrap_angle": ".model.design",
    "Lattice": ".model.lattice",
    "config_names": ".model.lattice",
    "fixed_polyominoes": ".model.lattice",
    "DragCoefficients": ".model.allocation",
    "allocate": ".model.allocation",
    "drag_coefficients": ".model.allocation",
    "structural_matrix": ".model.allocation",
    "BoatCommand": ".model.command",
    "CycleCommand": ".model.command",
    "check_command": ".model.command",
    "screen_input": ".model.command",
    "GeneralBoatCommand": ".model.general",
    "GeneralCommand": ".model.general",
    "HolonomicController": ".model.holonomic",
    "HolonomicObservation": ".model.holonomic",
    "HolonomicSetpoint": ".model.holonomic",
    "boundary_angles": ".model.waveform",
    "motor_angles": ".model.waveform",
    "PAIRS": ".kernel.clearance",
    "CollisionMap": ".kernel.clearance",
    "collides": ".kernel.clearance",
    "collision_map": ".kernel.clearance",
    "kernel_error_bound": ".kernel.clearance",
    "lipschitz_constant": ".kernel.clearance",
    "pair_offset": ".kernel.clearance",
    "signed_clearance": ".kernel.clearance",
    "warmup": ".kernel.warmup",
    "transition_path": ".kernel.checker",
    "equal_speed_corner": ".kernel.checker",
    "CurveResult": ".kernel.curve",
    "curve_min": ".kernel.curve",
    "PLANT_MOTORS": ".sim.plant",
    "MotorCase": ".sim.motor_study",
    "MOTOR_CASES": ".sim.motor_study",
    "motor_study": ".sim.motor_study",
    "timing_sweep": ".sim.timing_sweep",
    "draw_timing": ".sim.plant",
    "CollectiveController": ".model.controller",
    "Observation": ".model.controller",
    "Setpoint": ".model.controller",
    "amplitudes_for_forces": ".model.controller",
    "command_for_forces": ".model.controller",
    "command_for_wrench": ".model.controller",
    "run_campaign": ".testing.fuzz",
    "register_target": ".testing.campaign",
    "replay": ".testing.fuzz",
    "Simulator": ".sim.simulator",
    "GeneralSimulator": ".sim.holonomic",
    "holonomic_controller": ".sim.holonomic",
    "SimResult": ".sim.simulator",
    "Plant": ".sim.plant",
    "MotionCapture": ".sim.plant",
    "Tank": ".sim.plant",
    "setpoint_schedule": ".sim.simulator",
    "simulate": ".sim.simulator",
    "ContactMonitor": ".sim.monitor",
    "Contact": ".sim.monitor",
    "run_protocol": ".sim.experiments",
    "run_experiments": ".sim.experiments",
    "rise_time": ".sim.metrics",
    "rms_after": ".sim.metrics",
    "fit_drag": ".identification.identify",
    "fit_alpha": ".identification.identify",
    "fit_thrust": ".identification.identify",
    "simulate_impulse": ".identification.identify",
    "read_mocap_csv": ".identification.logs",
    "read_thrust_csv": ".identification.logs",
    "calibrated_plant": ".identification.calibrate",
    "TankVariation": ".sim.variation",
    "Guard": ".runtime.guard",
    "Decision": ".runtime.decision",
    "AuditLog": ".runtime.audit",
    "read_audit": ".runtime.audit",
    "summarize": ".runtime.audit",
    "GuardProxy": ".runtime.proxy",
    "Finding": ".proof.results",
    "ObligationResult": ".proof.results",
    "gamma_max": ".proof.gamma",
    "Certificate": ".proof.certificate",
    "certificate_schema": ".proof.certificate",
    "certify": ".proof.certification",
    "make_executor": ".proof.executor",
    "run_sweep": ".design_tools.sweep",
    "SweepResult": ".design_tools.sweep",
}

__all__ = [
    "__version__",
    "ModboatVerifyError",
    "DesignError",
    "LatticeError",
    "CommandError",
    "ControlError",
    "DataError",
    "ProofError",
    "write_proof",
    "check_proof",
    "ProofCheck",
    "cover_region",
    "Cover",
    "TailDesign",
    "MOTOR_MODELS",
    "check_motor_model",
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
    "screen_input",
    "GeneralBoatCommand",
    "GeneralCommand",
    "HolonomicController",
    "HolonomicObservation",
    "HolonomicSetpoint",
    "boundary_angles",
    "motor_angles",
    "PAIRS",
    "CollisionMap",
    "CurveResult",
    "curve_min",
    "collides",
    "collision_map",
    "kernel_error_bound",
    "lipschitz_constant",
    "pair_offset",
    "signed_clearance",
    "warmup",
    "transition_path",
    "equal_speed_corner",
    "PLANT_MOTORS",
    "MotorCase",
    "MOTOR_CASES",
    "motor_study",
    "timing_sweep",
    "draw_timing",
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
    "GeneralSimulator",
    "holonomic_controller",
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
    "fit_drag",
    "fit_alpha",
    "fit_thrust",
    "simulate_impulse",
    "read_mocap_csv",
    "read_thrust_csv",
    "calibrated_plant",
    "TankVariation",
    "Guard",
    "Decision",
    "AuditLog",
    "read_audit",
    "summarize",
    "GuardProxy",
    "Finding",
    "ObligationResult",
    "gamma_max",
    "Certificate",
    "certificate_schema",
    "certify",
    "make_executor",
    "run_sweep",
    "SweepResult",
]


def __getattr__(name: str):
    try:
        module = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    import importlib

    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
