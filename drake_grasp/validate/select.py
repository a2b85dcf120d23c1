"""``plan --validate``: of the search's distinct force-closure candidates, the best that holds.

The planner keeps the K best *distinct* FC grasps of the search (:mod:`drake_grasp.selection`,
greedy by quality with palm-pose and joint thresholds). With ``--validate PROTOCOL`` it keeps
at least :data:`VALIDATE_CANDIDATES` of them and runs the protocol on them in quality order.
The rank is: holds, then score (directions passed), then the planner's quality. Because the
candidates arrive in quality order, the first one that holds is the best-ranked, so the
checks stop there; when none holds, the one with the highest score wins (the best quality
among equal scores). At about 1–2 s per check against 5–20 s per search (70 iterations),
K = 10 keeps the worst case near the cost of the search and the usual case (an early
candidate holds) far below it.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

from drake_grasp.validate.result import ValidationResult

log = logging.getLogger("drake_grasp")

__all__ = ["VALIDATE_CANDIDATES", "Selection", "select_holding", "validate_plan"]

#: K: how many distinct FC candidates ``plan --validate`` checks at most.
VALIDATE_CANDIDATES = 10


@dataclass(frozen=True)
class Selection:
    """The outcome of checking ranked candidates.

    Attributes:
        chosen: index of the chosen candidate in the ranked list (None: no candidates).
        results: the validations run, in candidate order (``len(results)`` were tried).
        candidates: how many candidates were available.
    """

    chosen: int | None
    results: tuple[ValidationResult, ...]
    candidates: int

    @property
    def tried(self) -> int:
        return len(self.results)

    @property
    def validation(self) -> ValidationResult | None:
        """The chosen candidate's validation."""
        return None if self.chosen is None else self.results[self.chosen]

    @property
    def holds(self) -> bool:
        return self.validation is not None and self.validation.holds

    def to_json(self) -> dict:
        """The ``validation`` key of result.json."""
        v = self.validation
        return {
            "protocol": None if v is None else v.protocol.name,
            "holds": self.holds,
            "score": None if v is None else v.score,
            "candidates": self.candidates,
            "tried": self.tried,
            "chosen_rank": None if self.chosen is None else self.chosen + 1,
            "tried_scores": [r.score for r in self.results],
            "check": None if v is None else v.to_json(),
        }


def select_holding(planned_grasps, rig) -> Selection:
    """Checks candidates in order until one holds; picks by (holds, score, order).

    Args:
        planned_grasps: PlannedGrasps, best quality first.
        rig: the :class:`~drake_grasp.validate.physics.ShakeRig` of the object and protocol.
    """
    results = []
    for grasp in planned_grasps:
        results.append(rig.run(grasp))
        log.info("candidate %d: %s", len(results), results[-1].summary())
        if results[-1].holds:
            break
    if not results:
        return Selection(None, (), 0)
    chosen = min(range(len(results)), key=lambda i: (results[i].rank_key(), i))
    return Selection(chosen, tuple(results), len(planned_grasps))


def validate_plan(planned, protocol, *, mu=None, desc=None):
    """A PlanResult whose best grasp is the best of its ``top`` candidates that holds.

    Args:
        planned: a drake_grasp.plan.PlanResult (``top`` = its ranked distinct FC grasps).
        protocol: a protocol name or Protocol.
        mu: the protocol's μ override (None: the protocol's, or the planned μ).
        desc: the HandDescription (None: the plan's hand, ``barrett`` by default).

    Returns:
        ``planned`` with ``best``, ``best_x_sp``, ``q_lp``, ``r_ball`` of the chosen candidate
        and ``validation`` = the :class:`Selection`; unchanged but for ``validation`` when the
        search found no FC grasp.
    """
    from drake_grasp.hands.description import load_hand_description
    from drake_grasp.validate.cli import resolve_protocol
    from drake_grasp.validate.inputs import planned_from_grasp
    from drake_grasp.validate.physics import ShakeRig

    proto = resolve_protocol(protocol, mu=mu, planned_mu=planned.simulation.mu)
    if desc is None:
        desc = load_hand_description(getattr(planned.config, "hand", None) or "barrett")
    top = list(planned.top)[:VALIDATE_CANDIDATES]
    if not top:
        return dataclasses.replace(planned, validation=Selection(None, (), 0))
    rig = ShakeRig(desc, planned.object, proto)
    selection = select_holding([planned_from_grasp(r.grasp, desc) for r in top], rig)
    pick = top[selection.chosen]
    out = dataclasses.replace(planned, best=pick.grasp, best_x_sp=pick.x_sp, q_lp=pick.q_lp,
                              r_ball=pick.r_ball, validation=selection)
    if out.viewer is not None:
        out.viewer.show_grasp(out.scene, pick.grasp, mu=out.simulation.mu,
                              edges=out.simulation.edges)
    return out
