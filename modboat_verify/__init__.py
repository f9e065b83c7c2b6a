"""modboat-verify: proofs, tests and a runtime guard for docked Modboats.

The package is layered; each layer may import only the layers before it:

==============  =========================================================
``model``       tail designs, lattices, allocation, controller, waveform,
                one cycle's command
``kernel``      tail outlines, the numba clearance kernels, the rigorous
                region checker, the shapely reference
``proof``       the paper's claims as obligations, ``certify``, certificates
``runtime``     the guard, its audit log and the UDP proxy
``testing``     fuzz campaigns, targets and Hypothesis strategies
``sim``         the simulated tank, the contact monitor, the experiments
``commands``    the command line
==============  =========================================================

The public names are re-exported here; everything else is internal.
"""

import importlib as _importlib
import importlib.abc as _abc
import importlib.util as _util
import sys as _sys
import types as _types

from ._version import __version__
from .errors import CommandError, ControlError, DataError, DesignError, LatticeError, ModboatVerifyError, ProofError
from .model.design import MOTOR_MODELS, TailDesign, check_motor_model, wrap_angle
from .model.lattice import Lattice, config_names, fixed_polyominoes
from .model.allocation import DragCoefficients, allocate, drag_coefficients, structural_matrix
from .model.command import BoatCommand, CycleCommand, check_command, screen_input
from .model.waveform import boundary_angles, motor_angles
from .kernel.clearance import (
    PAIRS,
    CollisionMap,
    collides,
    collision_map,
    kernel_error_bound,
    lipschitz_constant,
    pair_offset,
    signed_clearance,
)
from .kernel.warmup import warmup
from .kernel.checker import equal_speed_corner, transition_path
from .model.controller import (
    CollectiveController,
    Observation,
    Setpoint,
    amplitudes_for_forces,
    command_for_forces,
    command_for_wrench,
)
from .proof.results import Finding, ObligationResult
from .proof.gamma import gamma_max
from .proof.certificate import Certificate, certificate_schema
from .proof.certification import certify
from .proof.executor import make_executor
from .proof.sweep import SweepResult, run_sweep
from .proof.evidence import write_proof
from .proof.check_proof import ProofCheck, check_proof
from .kernel.evidence import Cover, cover_region
from .runtime.decision import Decision
from .runtime.guard import Guard
from .runtime.audit import AuditLog, read_audit, summarize
from .runtime.proxy import GuardProxy
from .testing.fuzz import replay, run_campaign
from .testing.campaign import register_target
from .sim.monitor import Contact, ContactMonitor
from .sim.plant import PLANT_MOTORS, MotionCapture, Plant, Tank
from .sim.motor_study import MOTOR_CASES, MotorCase, motor_study
from .sim.simulator import SimResult, Simulator, setpoint_schedule, simulate
from .sim.metrics import rise_time, rms_after
from .sim.experiments import run_experiments, run_protocol
from .sim.identify import fit_alpha, fit_drag, simulate_impulse
from .sim.logs import read_mocap_csv, read_thrust_csv
from .sim.calibrate import calibrated_plant
from .sim.variation import TankVariation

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
    "transition_path",
    "equal_speed_corner",
    "PLANT_MOTORS",
    "MotorCase",
    "MOTOR_CASES",
    "motor_study",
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
    "fit_drag",
    "fit_alpha",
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

# Module paths of the flat layout before the layers (``modboat_verify.checker`` and so on) keep
# working for users' scripts: each resolves to its new module, or, where one module became
# several, to a read-only module that holds the public and private names of all of them.
_OLD_MODULES = {
    "design": ('model.design',),
    "lattice": ('model.lattice',),
    "allocation": ('model.allocation',),
    "controller": ('model.controller',),
    "waveform": ('model.waveform',),
    "command": ('model.command',),
    "outline": ('kernel.outline',),
    "_kernels": ('kernel._kernels',),
    "_region": ('kernel._region',),
    "clearance": ('kernel.clearance', 'kernel.warmup'),
    "checker": ('kernel.checker',),
    "reference": ('kernel.reference',),
    "benchmark": ('kernel.benchmark',),
    "obligations": ('proof.obligations', 'proof.gamma', 'proof.regions', 'proof.results'),
    "certification": ('proof.certification', 'proof.certificate', 'proof.configurations'),
    "report": ('proof.report',),
    "guard": ('runtime.guard', 'runtime.decision'),
    "_guard_kernels": ('runtime._guard_kernels',),
    "audit": ('runtime.audit',),
    "proxy": ('runtime.proxy',),
    "strategies": ('testing.strategies',),
    "fuzz": ('testing.fuzz', 'testing.campaign', 'testing.shrink'),
    "_fuzz_targets": ('testing.targets.guard', 'testing.targets.allocation', 'testing.targets.controller', 'testing.targets.kernel'),
    "monitor": ('sim.monitor',),
    "experiments": ('sim.experiments', 'sim.metrics'),
    "sim_fuzz": ('sim.target',),
}


class _OldPathFinder(_abc.MetaPathFinder, _abc.Loader):
    _specs: dict = {}

    def find_spec(self, fullname, path=None, target=None):
        head, _, tail = fullname.partition(".")
        if head != __name__ or tail not in _OLD_MODULES:
            return None
        return _util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        parts = [_importlib.import_module(f"{__name__}.{m}") for m in _OLD_MODULES[spec.name.partition(".")[2]]]
        if len(parts) == 1:
            # the import system stamps the alias's spec on the module it gets; exec_module puts the real one back
            self._specs[spec.name] = parts[0].__spec__
            return parts[0]
        merged = _types.ModuleType(spec.name, parts[0].__doc__)
        for part in reversed(parts):
            merged.__dict__.update({k: v for k, v in vars(part).items() if not k.startswith("__")})
        merged.__all__ = [n for part in parts for n in getattr(part, "__all__", ())]
        return merged

    def exec_module(self, module):
        real = self._specs.pop(module.__spec__.name, None)
        if real is not None:
            module.__spec__ = real


if not any(isinstance(f, _OldPathFinder) for f in _sys.meta_path):
    _sys.meta_path.append(_OldPathFinder())
