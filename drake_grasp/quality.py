"""Grasp qualities as objects: the one place objective names and their senses live.

A :class:`Quality` has a ``name`` (the CLI's ``--objective`` value and result.json's), a
``sense`` ("min": lower is better, as the paper's Q_LP; "max": higher is better, as the
Ferrari–Canny r_ball), a ``label`` for plots, and turns a simulated grasp into a value and the
value into the cost the simulated annealing minimizes. A grasp that is not in force closure
has no value (None) and cost +inf, whatever the quality. The simulator evaluates Q_LP (the FC
test, Algorithm 1) for every grasp it closes; a search picks its best grasp with
:meth:`Quality.best`, the first best in loop order on ties.

Add a metric by subclassing :class:`Quality` and listing an instance in :data:`QUALITIES`.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import InputError

__all__ = ["Quality", "QLP", "RBall", "WrenchSetting", "QUALITIES", "OBJECTIVES", "get_quality"]


@dataclass(frozen=True)
class WrenchSetting:
    """How contacts become wrenches: friction μ, cone edges m, torque radius r [m] (about O)."""

    mu: float
    edges: int
    radius: float


class Quality(abc.ABC):
    """A grasp quality (module docstring)."""

    name: str = ""
    sense: str = "min"
    label: str = ""

    @abc.abstractmethod
    def value(self, grasp, setting: WrenchSetting) -> float | None:
        """The grasp's value; None when it is not in force closure."""

    def cost(self, value: float | None) -> float:
        """The SA cost of a value: the value ("min") or its negative ("max"); +inf for None."""
        if value is None or not math.isfinite(value):
            return math.inf
        return float(value) if self.sense == "min" else -float(value)

    def from_cost(self, cost: float) -> float | None:
        """The value of an SA cost (None for +inf)."""
        if cost is None or not math.isfinite(cost):
            return None
        return float(cost) if self.sense == "min" else -float(cost)

    def best(self, grasps: Sequence, setting: WrenchSetting):
        """(grasp, cost) of the best FC grasp (first on ties), or (None, +inf)."""
        best, best_cost = None, math.inf
        for g in grasps:
            if not g.force_closure:
                continue
            c = self.cost(self.value(g, setting))
            if c < best_cost:
                best, best_cost = g, c
        return best, best_cost

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, sense={self.sense!r})"


class QLP(Quality):
    """The paper's Q_LP (Algorithm 1, eq. 14-15): lower is better; computed by the simulator."""

    name, sense, label = "q_lp", "min", "Q_LP (lower is better)"

    def value(self, grasp, setting: WrenchSetting) -> float | None:
        if not grasp.force_closure or not math.isfinite(grasp.q_lp):
            return None
        return float(grasp.q_lp)


def r_ball_of(grasp, setting: WrenchSetting) -> float:
    """The Ferrari–Canny r_ball of a grasp's contacts (about O, torques / r), cached on it."""
    if getattr(grasp, "r_ball", None) is not None:
        return float(grasp.r_ball)
    from drake_grasp.contacts import primitive_wrenches
    from drake_grasp.metrics import r_ball

    points = np.array([c.p_OC for c in grasp.contacts], dtype=float).reshape(-1, 3)
    normals = np.array([c.n_OC for c in grasp.contacts], dtype=float).reshape(-1, 3)
    if len(points) == 0:
        return 0.0
    w = primitive_wrenches(points, normals, setting.mu, setting.edges, center=np.zeros(3),
                           radius=setting.radius, validate=False)
    value = float(r_ball(w))
    try:
        grasp.r_ball = value
    except AttributeError:  # a frozen stand-in: no cache
        pass
    return value


class RBall(Quality):
    """The Ferrari–Canny radius r_ball of the primitive wrenches: higher is better.

    :meth:`best` computes it only for FC grasps and, when ``drake_grasp.metrics`` offers an
    exact upper bound (``r_ball_upper_bound``), skips the grasps whose bound cannot beat the
    best so far: the best is the same, at a fraction of the qhull calls.
    """

    name, sense, label = "r_ball", "max", "r_ball (higher is better)"

    def value(self, grasp, setting: WrenchSetting) -> float | None:
        if not grasp.force_closure:
            return None
        return r_ball_of(grasp, setting)

    def best(self, grasps: Sequence, setting: WrenchSetting):
        from drake_grasp import metrics

        bound = getattr(metrics, "r_ball_upper_bound", None)
        best, best_value = None, -math.inf
        for g in grasps:
            if not g.force_closure:
                continue
            if best is not None and bound is not None and getattr(g, "r_ball", None) is None:
                from drake_grasp.contacts import primitive_wrenches

                points = np.array([c.p_OC for c in g.contacts], dtype=float)
                normals = np.array([c.n_OC for c in g.contacts], dtype=float)
                w = primitive_wrenches(points, normals, setting.mu, setting.edges,
                                       center=np.zeros(3), radius=setting.radius, validate=False)
                if float(bound(w)) <= best_value:
                    continue
            v = r_ball_of(g, setting)
            if v > best_value:
                best, best_value = g, v
        return best, self.cost(best_value if best is not None else None)


#: Every quality, by name.
QUALITIES: dict[str, Quality] = {q.name: q for q in (QLP(), RBall())}
#: The objective names (``--objective``).
OBJECTIVES: tuple[str, ...] = tuple(QUALITIES)


def get_quality(name) -> Quality:
    """The quality called ``name`` (a Quality is returned as it is).

    Raises:
        InputError: an unknown name.
    """
    if isinstance(name, Quality):
        return name
    try:
        return QUALITIES[name]
    except (KeyError, TypeError):
        raise InputError(f"objective={name!r} is not a quality; use one of {OBJECTIVES}") from None
