"""drake_grasp: multifingered grasp analysis and synthesis on Drake.

Implements Bounab, Labed & Sidobre, *Stochastic Optimization Based Approach for Multifingered
Grasps Synthesis*: the central-axis force-closure LP (Algorithm 1) and its quality Q_LP, the
grasp simulation (Algorithm 2) for any hand described by a URDF and a YAML file (the Barrett
hand, a parallel gripper, the Shadow hand ship), and the simulated-annealing planner.

The public API is re-exported here; submodules are imported on first use, so
``import drake_grasp`` stays cheap and the analysis core never loads the plant.

Data flows one way: mesh -> :func:`load_object` -> :class:`GraspScene` (a described hand +
object in a MultibodyPlant/SceneGraph) -> :class:`GraspSimulator` (contacts) -> :func:`force_closure`
/ :func:`r_ball` (wrench analysis) -> ``drake_grasp.plan.plan`` (search) -> JSON, plot,
:class:`GraspViewer`. (The planner is not re-exported: ``drake_grasp.plan`` is its module, the
``python -m drake_grasp.plan`` CLI.)
"""

import importlib

from drake_grasp.errors import DrakeGraspError, InputError, MeshError, SolverError, UnitsError

_EXPORTS = {
    "primitive_wrenches": "contacts",
    "friction_cone_edges": "contacts",
    "central_axis": "contacts",
    "force_closure": "closure",
    "ForceClosureResult": "closure",
    "r_ball": "metrics",
    "load_object": "objects",
    "load_environment": "objects",
    "GraspObject": "objects",
    "load_hand_description": "hands",
    "HandDescription": "hands",
    "HandModel": "hands.model",
    "GraspScene": "scene",
    "GraspSimulator": "grasping",
    "SimulationConfig": "grasping",
    "get_quality": "quality",
    "load_result": "results",
    "GraspViewer": "viz",
}

__all__ = sorted(_EXPORTS) + ["DrakeGraspError", "InputError", "MeshError", "SolverError",
                              "UnitsError"]


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'drake_grasp' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"drake_grasp.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
