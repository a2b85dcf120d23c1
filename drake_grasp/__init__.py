"""drake_grasp: multifingered grasp analysis and synthesis on Drake.

Implements Bounab, Labed & Sidobre, *Stochastic Optimization Based Approach for Multifingered
Grasps Synthesis*: the central-axis force-closure LP (Algorithm 1), its quality Q_LP, the
Barrett-hand grasp simulation (Algorithm 2) and the simulated-annealing planner.
"""

from drake_grasp.errors import DrakeGraspError, InputError, MeshError, UnitsError

__all__ = ["DrakeGraspError", "InputError", "MeshError", "UnitsError"]
