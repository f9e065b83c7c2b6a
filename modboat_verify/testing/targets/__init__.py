"""The built-in fuzz targets: ``allocation``, ``kernel``, ``controller``, ``guard`` and ``general``.

Importing this package registers them with :mod:`modboat_verify.testing.campaign`.
Each target lives in a module of its own; they share nothing but the target
interface of :mod:`~modboat_verify.testing.campaign`.
"""

from ..campaign import register_target
from .allocation import AllocationTarget
from .controller import ControllerTarget
from .general import GeneralTarget
from .guard import GuardTarget
from .kernel import KernelTarget

__all__ = ["AllocationTarget", "KernelTarget", "GuardTarget", "ControllerTarget", "GeneralTarget"]

register_target("allocation", AllocationTarget, description=AllocationTarget.description)
register_target("kernel", KernelTarget, description=KernelTarget.description)
register_target("guard", GuardTarget, description=GuardTarget.description)
register_target("controller", ControllerTarget, description=ControllerTarget.description)
register_target("general", GeneralTarget, description=GeneralTarget.description)
