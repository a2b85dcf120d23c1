"""The grasp simulation (Algorithm 2) for any described hand, one job per module.

=================  ==============================================================
``types``          SimulationConfig and the results (SimulatedGrasp, ClosedHand, ...)
``distances``      the one pruned distance engine (approach, closing, patches)
``approach``       the approach motion along the hand's approach axis
``close``          the closing motion: chains, GraspIt!'s stop rule, certified steps
``sweep``          the closing's loop compiled on the same convex shapes (the default)
``gjk``            compiled convex distance (GJK; hull-graph supports for large hulls)
``contacts``       contacts from distance pairs, projection onto the true mesh
``projection``     the contact reading's compiled arithmetic
``algorithm2``     GraspSimulator: the back-off loop, FC evaluation, evaluate_posture
=================  ==============================================================
"""

from drake_grasp.grasping.algorithm2 import GraspSimulator
from drake_grasp.grasping.contacts import Contact
from drake_grasp.grasping.types import (CONTACT_MODELS, LOOPS, STOP_REASONS, SWEEPS, Approach, ClosedHand,
                                        SimulatedGrasp, SimulationConfig, SimulationOutcome)

__all__ = ["GraspSimulator", "SimulationConfig", "SimulatedGrasp", "SimulationOutcome", "Contact",
           "Approach", "ClosedHand", "LOOPS", "CONTACT_MODELS", "STOP_REASONS", "SWEEPS"]
