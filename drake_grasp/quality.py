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


def _wrenches(grasp, setting: WrenchSetting) -> np.ndarray:
    """(n·m, 6) primitive wrenches of a grasp's contacts (about O, torques / r)."""
    from drake_grasp.contacts import primitive_wrenches

    points = np.array([c.p_OC for c in grasp.contacts], dtype=float).reshape(-1, 3)
    normals = np.array([c.n_OC for c in grasp.contacts], dtype=float).reshape(-1, 3)
    return primitive_wrenches(points, normals, setting.mu, setting.edges, center=np.zeros(3),
                              radius=setting.radius, validate=False)


def _cache(grasp, value: float) -> None:
    try:
        grasp.r_ball = value
    except AttributeError:  # a frozen stand-in: no cache
        pass


def r_ball_of(grasp, setting: WrenchSetting) -> float:
    """The Ferrari–Canny r_ball of a grasp's contacts (about O, torques / r), cached on it."""
    if getattr(grasp, "r_ball", None) is not None:
        return float(grasp.r_ball)
    from drake_grasp.metrics import r_ball

    if len(grasp.contacts) == 0:
        return 0.0
    value = float(r_ball(_wrenches(grasp, setting)))
    _cache(grasp, value)
    return value


class RBall(Quality):
    """The Ferrari–Canny radius r_ball of the primitive wrenches: higher is better.

    :meth:`best` needs r_ball exactly only for a grasp that may beat the best of the list so
    far: it asks :func:`drake_grasp.metrics.r_ball_if_above` with that threshold, which rules
    the others out by an exact upper bound (no qhull) and runs qhull for the rest. The best
    grasp and its value are those of r_ball for every grasp (first on ties), so a search that
    minimizes this cost walks the same way, seed for seed; only the grasps it computed carry
    a cached ``r_ball``.
    """

    name, sense, label = "r_ball", "max", "r_ball (higher is better)"

    def value(self, grasp, setting: WrenchSetting) -> float | None:
        if not grasp.force_closure:
            return None
        return r_ball_of(grasp, setting)

    def best(self, grasps: Sequence, setting: WrenchSetting):
        from drake_grasp.metrics import r_ball_if_above

        best, best_value = None, -math.inf
        for g in grasps:
            if not g.force_closure:
                continue
            v = getattr(g, "r_ball", None)
            if v is None:
                if len(g.contacts) == 0:
                    v = 0.0
                else:
                    # the first FC grasp: -inf, so r_ball_if_above always answers (0.0 cheaply
                    # when the bound is 0); later ones: None means r_ball <= best, no change
                    v = r_ball_if_above(_wrenches(g, setting), best_value, validate=False)
                    if v is None:
                        continue
                    _cache(g, float(v))
            if v > best_value:
                best, best_value = g, float(v)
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
