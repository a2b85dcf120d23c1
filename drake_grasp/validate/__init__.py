"""Physics check of planned grasps: squeeze, then shake, on a discrete SAP MultibodyPlant.

``python -m drake_grasp.validate DIR/result.json`` runs a named protocol (``dexgraspbench``,
``gravity6``, ``push``: :mod:`drake_grasp.validate.protocols`) on a planned grasp;
``plan --validate`` picks the best of the search's distinct force-closure candidates that holds
(:mod:`drake_grasp.validate.select`). The definitions are in ``docs/validate.md``.
"""

from drake_grasp.validate.protocols import PROTOCOL_NAMES, PROTOCOLS, Protocol, get_protocol
from drake_grasp.validate.result import DirectionResult, ValidationResult

__all__ = ["Protocol", "PROTOCOLS", "PROTOCOL_NAMES", "get_protocol", "DirectionResult",
           "ValidationResult", "ShakeRig", "PlannedGrasp"]


def __getattr__(name):  # the Drake-side names load Drake on first use
    if name in ("ShakeRig", "PlannedGrasp"):
        from drake_grasp.validate import physics

        return getattr(physics, name)
    raise AttributeError(f"module 'drake_grasp.validate' has no attribute {name!r}")
