"""Grasp-quality metrics on primitive wrenches: the Ferrari–Canny radius r_ball and a cheap bound on it.

``r_ball`` is the radius of the largest origin-centred ball inside conv(w_ij) (Kirkpatrick
et al.; Ferrari & Canny's "L1" metric when the edges are unit-length), computed from the
facets of the 6-D hull by qhull: ``r_ball = min_facets(-offset)`` with unit facet normals,
and 0 when the origin is not strictly inside. Its value depends on the edge scaling, the
torque origin and the torque radius used to build the wrenches
(:func:`drake_grasp.contacts.primitive_wrenches`).

**A cheap exact upper bound** (:func:`r_ball_upper_bound`). The ball of radius r_ball touches
the hull's boundary, so for every unit direction u, ``r_ball <= h(u) = max_ij w_ij · u`` (the
support function: the hull lies in the half-space u·x <= h(u)). Equivalently, for every y in
the polar polytope P° = {y : w_ij · y <= 1}, ``r_ball <= 1 / |y|``, with equality at the
vertex of P° farthest from the origin (the vertices of P° are the facets of the hull). The
bound takes the best of a fixed set of directions, then climbs |y| on P° from there: it
adds constraints (each step moves y within the active constraints, away from the origin,
to the next one) until y is a vertex, then follows the edges along which |y| grows (|y|² is
convex along an edge, so a locally increasing edge increases to its end). It stops at a
vertex no edge improves: a facet of the hull that is a local minimum of the facet distance,
usually the nearest one. Every step keeps y in P°, and the value returned is the support
function h(y / |y|) evaluated afresh, so it is an upper bound whatever the rounding.
It costs a tenth of qhull's time or less at m = 8 (much less with a threshold to get
under), and equals r_ball on about half the grasps of a real search, a local optimum above
it on the others (``benchmarks/results/r_ball_cost.md``).

**Only when it matters** (:func:`r_ball_if_above`): a search that keeps the grasp of greatest
r_ball needs r_ball exactly only for grasps that may beat a threshold; the others are ruled
out by the bound, exactly (None guarantees r_ball <= threshold). The planner goes further
(:class:`drake_grasp.quality.PostureRBall`): a posture's cost is lazy, its grasps' bounds are
tightened only as far as a decision needs, and qhull runs only where the annealer's walk or
the search's best depends on the exact value (:mod:`drake_grasp.anneal`, "Lazy costs"), with
the facet normals of the last hull (:func:`r_ball_facets`) as starting directions for the
next bounds. The walk and the best grasp are those of r_ball for every grasp, seed for seed.

``benchmarks/r_ball_cost.py`` measures what each strategy costs in real searches.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from drake_grasp.errors import InputError

__all__ = ["RBallBound", "r_ball", "r_ball_facets", "r_ball_if_above", "r_ball_upper_bound"]

#: qhull's joggle (``QJ``) moves the hull's facets by ~1e-10 (wrench units) at most here; a
#: bound on the exact hull is inflated by this, relative to the largest wrench coordinate,
#: before it rules out a joggled r_ball.
JOGGLE_SLACK = 1e-8


def _directions(count: int, seed: int = 0) -> np.ndarray:
    """(6, count) unit directions: ±e_i, then seeded uniform ones on the sphere."""
    rng = np.random.default_rng(seed)
    extra = rng.normal(size=(max(count - 12, 0), 6))
    extra /= np.linalg.norm(extra, axis=1, keepdims=True)
    return np.ascontiguousarray(np.vstack([np.eye(6), -np.eye(6), extra])[:count].T)


_DIRECTIONS = _directions(64)


def check_wrenches(wrenches) -> np.ndarray:
    """The (N, 6) float array of ``wrenches``; InputError (one line) if it is not finite (N, 6)."""
    try:
        w = np.asarray(wrenches, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"wrenches must be a finite (N, 6) array of numbers, got "
                         f"{type(wrenches).__name__}") from None
    if w.ndim != 2 or w.shape[1] != 6 or not np.all(np.isfinite(w)):
        raise InputError(f"wrenches must be a finite (N, 6) array, got shape {w.shape}")
    return w


def r_ball(wrenches, *, qhull_options: str = "QJ", tol: float = 1e-7) -> float:
    """Radius of the largest origin-centred ball inscribed in conv(w_ij).

    Args:
        wrenches: (N, 6) primitive wrenches (N >= 7 for a full-dimensional hull).
        qhull_options: passed to qhull. The default ``"QJ"`` (joggled input, simplicial
            facets) is 2-3× faster than scipy's default and never fails with QH6271 on
            degenerate cone sets. Joggling can leave a sliver of depth ~1e-9 when the
            origin lies exactly on the hull's boundary (common for n = 3).
        tol: depths up to this (wrench units) are reported as 0: the origin is then not
            *strictly* inside, within the joggle.

    Returns:
        The radius in wrench units (force units and torque / radius), 0.0 when the origin
        is not strictly inside the hull or the wrenches do not span 6-D.
    """
    return r_ball_facets(wrenches, qhull_options=qhull_options, tol=tol)[0]


def r_ball_facets(wrenches, *, nearest: int | None = None, qhull_options: str = "QJ",
                  tol: float = 1e-7, validate: bool = True) -> tuple[float, np.ndarray | None]:
    """:func:`r_ball` and the unit normals of the hull's facets, (6, F), nearest first.

    The normals are good directions for :func:`r_ball_upper_bound` on a similar wrench set
    (the next back-off step of a grasp): the support function along the nearest facets'
    normals of one hull is usually close to the other's r_ball.

    Args:
        nearest: only the normals of this many facets nearest to the origin (all if None).

    Returns:
        (r_ball, normals); normals is None when there is no hull (r_ball 0).
    """
    w = check_wrenches(wrenches) if validate else wrenches
    if w.shape[0] < 7:
        return 0.0, None
    try:
        hull = ConvexHull(w, qhull_options=qhull_options)
    except QhullError:
        return 0.0, None
    # equations: [unit normal, offset] with normal·x + offset <= 0 inside
    equations = hull.equations
    offsets = equations[:, -1]
    depth = -float(offsets.max())
    order = np.argsort(-offsets) if nearest is None or nearest >= len(offsets) else \
        np.argpartition(-offsets, nearest)[:nearest]
    order = order[np.argsort(-offsets[order], kind="stable")] if nearest is not None else order
    return (depth if depth > tol else 0.0), np.ascontiguousarray(equations[order, :6].T)


def r_ball_upper_bound(wrenches, *, threshold: float = -math.inf, directions=None, max_steps: int = 30,
                       validate: bool = True) -> float:
    """An upper bound on r_ball from the support function, usually equal to it (module docstring).

    Args:
        wrenches: (N, 6) primitive wrenches.
        threshold: stop as soon as the bound is at most this (the caller only needs to know
            that r_ball cannot exceed it); the default climbs to a local optimum.
        directions: (6, K) unit directions to start from (e.g. the facet normals of a similar
            grasp); default: ±e_i and 52 fixed random ones.
        max_steps: at most this many steps of the climb (each ~10 µs at N = 32).
        validate: check the wrenches (set False on a hot path with trusted data).

    Returns:
        b >= r_ball(wrenches) for the exact hull (qhull's joggle can exceed it by about
        :data:`JOGGLE_SLACK` × max |w|); 0.0 when the origin is not strictly inside some
        half-space through it, where r_ball is 0 as well.
    """
    return RBallBound(wrenches, directions, max_steps=max_steps, validate=validate).run(threshold)


class RBallBound:
    """:func:`r_ball_upper_bound`'s climb, resumable: each :meth:`run` goes on from where the last stopped.

    A caller that asks again with a lower threshold (a search narrowing down what a grasp must
    be below) pays only for the further steps. ``bound`` is the best bound so far, ``done``
    whether the climb has ended (a local optimum, a degenerate step, or ``max_steps``).
    """

    def __init__(self, wrenches, directions=None, *, max_steps: int = 30, validate: bool = True):
        w = check_wrenches(wrenches) if validate else wrenches
        self._w, self._steps, self.done = w, max_steps, True
        self._y = None
        if w.shape[0] < 7:
            self.bound = 0.0
            return
        D = _DIRECTIONS if directions is None else np.asarray(directions, dtype=float)
        support = (w @ D).max(axis=0)
        j = int(support.argmin())
        self.bound = float(support[j]) / math.sqrt(float(D[:, j] @ D[:, j]))
        if self.bound <= 0.0:
            self.bound = 0.0
            return
        self.done = max_steps <= 0
        self._start = (D[:, j], float(support[j]))

    def run(self, threshold: float = -math.inf) -> float:
        """The bound after climbing until it is at most ``threshold`` or the climb ends."""
        if self.done or self.bound <= threshold:
            return self.bound
        w = self._w
        if self._y is None:
            direction, support = self._start
            y = direction / support  # on the boundary of P°: max_i w_i·y = 1
            slack = np.maximum(1.0 - w @ y, 0.0)  # 1 - w_i·y >= 0; +inf for the active constraints
            i = int(slack.argmin())
            active = [i]
            slack[i] = math.inf
            q = w[i]
            P = np.eye(6) - q[:, None] * (q / float(q @ q))  # projector onto the active rows' null space (phase 1)
            B = None  # inv(w[active]) once y is a vertex (phase 2)
            ratio = np.empty_like(slack)
            yy = float(y @ y)
        else:
            y, slack, active, P, B, ratio, yy = self._y, self._slack, self._active, self._P, self._B, self._ratio, self._yy
        ended = True
        while self._steps > 0:
            self._steps -= 1
            if len(active) < 6:  # phase 1: move within the active constraints, away from 0
                g = P @ y
            else:  # phase 2: at a vertex, follow the edge along which |y| grows fastest
                if B is None:
                    try:
                        B = np.linalg.inv(w[active])
                    except np.linalg.LinAlgError:
                        break
                rate = y @ B  # -y · (edge direction -B[:, e])
                e = int(rate.argmin())
                if not rate[e] < -1e-12 * yy:
                    break  # a local optimum: no edge leads away from the origin
                g = -B[:, e]
            gg = float(g @ g)
            if not gg > 1e-24 * yy:
                break
            wg = w @ g
            ratio.fill(math.inf)
            np.divide(slack, wg, out=ratio, where=wg > 1e-12 * math.sqrt(gg))
            i = int(ratio.argmin())
            t = float(ratio[i])
            if t == math.inf:  # y can grow without bound: 0 is on the hull's boundary or outside
                self.bound, self.done = min(self.bound, max(0.0, float(wg.max()) / math.sqrt(gg))), True
                return self.bound
            y = y + t * g
            yy = float(y @ y)
            slack -= t * wg
            np.maximum(slack, 0.0, out=slack)  # rounding must not make a constraint look violated
            slack[i] = math.inf
            if len(active) < 6:
                active.append(i)
                wi = w[i]
                q = P @ wi
                qq = float(q @ q)
                if not qq > 1e-24 * float(wi @ wi):
                    break  # dependent rows: stop climbing
                P -= q[:, None] * (q / qq)
            else:  # row e leaves (its slack is now t), row i enters: rank-one update of inv(w[active])
                slack[active[e]] = t
                v = w[i] - w[active[e]]
                Be = B[:, e]
                denom = 1.0 + float(v @ Be)
                if abs(denom) < 1e-12:
                    break
                B = B - Be[:, None] * ((v @ B) / denom)
                active[e] = i
            if threshold > 0.0 and yy * threshold * threshold >= 1.0:  # 1/|y| ~ h(y/|y|) <= threshold
                ended = False
                break
        self.done = ended or self._steps <= 0
        self._y, self._slack, self._active, self._P, self._B, self._ratio, self._yy = y, slack, active, P, B, ratio, yy
        self.bound = min(self.bound, float((w @ y).max()) / math.sqrt(yy))
        return self.bound


def r_ball_if_above(wrenches, threshold: float, *, qhull_options: str = "QJ", tol: float = 1e-7,
                    validate: bool = True) -> float | None:
    """r_ball, computed (qhull) only if it can exceed ``threshold``; None when it cannot.

    Args:
        wrenches: (N, 6) primitive wrenches.
        threshold: the value to beat (e.g. the best r_ball so far).
        qhull_options, tol: as in :func:`r_ball`.
        validate: check the wrenches (set False on a hot path with trusted data).

    Returns:
        ``r_ball(wrenches)`` (exact, possibly still <= threshold), or None, which guarantees
        ``r_ball(wrenches) <= threshold``.
    """
    w = check_wrenches(wrenches) if validate else wrenches
    slack = JOGGLE_SLACK * float(np.abs(w).max()) if w.size else 0.0
    # at or below tol only r_ball = 0 can be ruled out, which the fixed directions alone do
    steps = 0 if threshold <= tol else 30
    bound = r_ball_upper_bound(w, threshold=threshold + slack, max_steps=steps, validate=False) + slack
    if bound <= threshold:
        return None
    if bound <= tol:
        return 0.0  # r_ball reports depths up to tol as 0
    return r_ball(w, qhull_options=qhull_options, tol=tol)
