"""The approach (Algorithm 2, first motion): translate the open hand along its approach axis.

The open hand moves from its starting pose along the approach direction (``palm.approach``
of the hand description, in H) until its first contact (gap ≤ ``approach_tolerance``) with the
object *or the environment* (GraspIt! stops at any contact), or until it has passed the object
without touching (``missed``).

**Conservative advancement.** The motion is a pure translation, so a translation by the
smallest signed distance d over every hand geometry is safe; each step aims at the gap
tol/2, so steps converge geometrically into [0, tol]. A first jump to where the bounding
spheres of a hand geometry and a piece first meet skips the empty travel in one step; the same
spheres give the travel after which the hand has passed the object. Each step's least
distance is exact: pairs are queried in the order of their bounding-sphere gap along the line
(closed form, :meth:`~drake_grasp.grasping.distances.DistanceEngine.approach_bounds`) until
that gap exceeds the best distance. A step that ends in penetration (FCL's GJK can
overestimate a distance, see :mod:`drake_grasp.grasping.close`) is bisected back.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from drake_grasp.grasping.types import Approach

__all__ = ["approach"]

log = logging.getLogger("drake_grasp")

_PENETRATION = 1e-6


def approach(sim, X_OH, preshape) -> Approach:
    """Translates the open hand from ``X_OH`` along its approach axis until its first contact.

    Args:
        sim: the :class:`~drake_grasp.grasping.algorithm2.GraspSimulator`.
        X_OH: (4, 4) start pose of the palm frame in O [m] (collision-free).
        preshape: (k,) preshape values.

    Returns:
        An :class:`~drake_grasp.grasping.types.Approach`; ``missed`` when the hand passes the
        object untouched.
    """
    cfg, engine, hand = sim.config, sim.engine, sim.scene.hand
    X = np.array(X_OH, dtype=float)
    o = X[:3, 3].copy()
    z = X[:3, :3] @ sim.approach_axis
    q0 = hand.open_joints(preshape, checked=True)  # checked by GraspSimulator.approach
    pos = sim.open_positions(X, q0)
    sim.scene.set_positions(pos)
    engine.use(sim.query_all)
    enter, exit_obj, bounds = engine.approach_bounds(z)
    if not math.isfinite(exit_obj):
        return Approach(X, 0.0, True, math.inf, 0)
    t, tol = max(enter, 0.0), cfg.approach_tolerance
    half = 0.5 * tol
    xyz = sim.xyz_slots
    base = sim.palm_body_translation(X) - o  # palm body origin relative to H's origin (fixed)
    t_lo, t_hi = t, None
    for step in range(1, cfg.max_approach_steps + 1):
        pos[xyz] = o + base + t * z
        sim.scene.set_positions(pos)
        gap = engine.approach_gap(t, bounds)
        if gap < -_PENETRATION:  # overshoot: bisect back
            t_hi = t
            t = 0.5 * (t_lo + t_hi)
            continue
        if gap <= tol:
            X[:3, 3] = o + t * z
            return Approach(X, t, False, gap, step)
        t_lo = t
        t = 0.5 * (t_lo + t_hi) if t_hi is not None else t + gap - half
        if t > exit_obj:
            return Approach(X, t, True, gap, step)
    log.debug("approach: no contact within %d steps (travel %.4f m); treated as missed",
              cfg.max_approach_steps, t)
    return Approach(X, t, True, math.inf, cfg.max_approach_steps)
