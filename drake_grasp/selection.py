"""Many distinct grasps from one search: the K best force-closure grasps that differ.

A search tests thousands of FC grasps (Table 3: 936-5374 per plan) and many of them are the
same grasp seen twice: the back-off loop of one starting posture (Algorithm 2) moves the palm
by d_back = 5 mm between closings, and annealing revisits its best region. A dataset wants K
*different* grasps, not K copies of one.

**Distance.** Two grasps a and b, with palm poses X_OH (frame H in the object frame O) and
hand joint vectors q, are *near* when all three of

- the palm translation ‖p_OHa − p_OHb‖ < ``translation`` [m] (default 10 mm, two back-off steps),
- the palm rotation angle(R_OHaᵀ R_OHb) < ``rotation`` [rad] (default 0.25 rad, ≈ 14°),
- the joint distance max_j |qa_j − qb_j| < ``joints`` [rad or m] (default 0.2 rad, ≈ 11°)

hold; they are *distinct* otherwise, i.e. when they differ by at least the palm-pose threshold
in translation or in rotation, or by the joint threshold in some joint. The max-norm makes the
joint threshold read per joint and independent of the number of joints; it mixes radians and
metres only for a hand that has both, where the pose thresholds still separate grasps.

**Selection** (:func:`select_diverse`): greedy by quality. Sort the candidates by cost
(lower is better: Q_LP, or −r_ball), ties by arrival order; walk the list and keep a grasp if it
is distinct from every grasp kept so far; stop at K. So the best grasp is always kept, no two
kept grasps are near, each kept grasp is the best of those not near a better kept one, and the
result depends only on the candidates and their order (deterministic). Greedy is the standard
choice (the maximum-quality K-subset with pairwise distances is a max-weight independent set,
NP-hard) and keeps the best grasp, which a dispersion objective would not.

:class:`DiverseCollector` is the search's side of it: a callback receiving each FC grasp with
its cost (``collector(grasp, cost)``), that keeps them all (a few thousand small records) and
selects at the end.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import InputError


@dataclass(frozen=True)
class Distinctness:
    """Thresholds under which two grasps count as the same grasp (module docstring).

    Attributes:
        translation: palm-origin distance [m] (10 mm).
        rotation: palm rotation angle [rad] (0.25 rad ≈ 14°).
        joints: largest joint-position difference [rad, or m for prismatic joints] (0.2).
    """

    translation: float = 0.01
    rotation: float = 0.25
    joints: float = 0.2

    def validate(self) -> None:
        for name in ("translation", "rotation", "joints"):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float, np.floating))
                    or not math.isfinite(value) or value < 0):
                raise InputError(f"Distinctness.{name}={value!r} must be a finite number ≥ 0")

    def to_dict(self) -> dict:
        return {"translation": float(self.translation), "rotation": float(self.rotation),
                "joints": float(self.joints)}


def joint_vector(grasp) -> np.ndarray:
    """The hand's joint positions of a grasp as a flat vector [rad or m].

    The grasp's ``joints`` mapping (joint name -> position) gives its values in name order.
    """
    joints = grasp.joints
    return np.array([float(joints[k]) for k in sorted(joints)], dtype=float)


def pose_distances(X_a: np.ndarray, X_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation [m] and rotation angle [rad] from one pose to each of several.

    Args:
        X_a: (4, 4) a palm pose.
        X_b: (k, 4, 4) poses.

    Returns:
        ((k,) ‖p_a − p_b‖, (k,) angle(R_aᵀ R_b) in [0, π]).
    """
    X_b = np.asarray(X_b, dtype=float).reshape(-1, 4, 4)
    dp = np.linalg.norm(X_b[:, :3, 3] - X_a[:3, 3], axis=1)
    # trace(R_aᵀ R_b) = Σ_ij R_a[i, j] R_b[i, j]
    trace = np.einsum("ij,kij->k", X_a[:3, :3], X_b[:, :3, :3])
    angle = np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))
    return dp, angle


def near(X_a, q_a, X_b, q_b, thresholds: Distinctness) -> np.ndarray:
    """(k,) bool: is grasp a near each of the grasps b (all three distances under threshold)?

    Args:
        X_a: (4, 4) palm pose; q_a: (d,) joints. X_b: (k, 4, 4); q_b: (k, d).
    """
    dp, angle = pose_distances(np.asarray(X_a, dtype=float), X_b)
    q_b = np.asarray(q_b, dtype=float).reshape(len(dp), -1)
    if q_b.shape[1] != np.size(q_a):
        dq = np.full(len(dp), math.inf)  # different hands: never the same grasp
    else:
        dq = np.abs(q_b - np.asarray(q_a, dtype=float)).max(axis=1, initial=0.0)
    return ((dp < thresholds.translation) & (angle < thresholds.rotation)
            & (dq < thresholds.joints))


def select_diverse(candidates: Sequence, costs: Sequence[float], k: int,
                   thresholds: Distinctness = Distinctness()) -> list[int]:
    """Greedy diverse top-k: indices of the kept candidates, best first.

    Args:
        candidates: grasps with ``X_OH`` (4, 4) and joints (see :func:`joint_vector`).
        costs: (n,) cost of each (lower is better); +inf or NaN candidates are never kept.
        k: at most this many are kept (≥ 1).
        thresholds: what counts as near.

    Returns:
        Indices into ``candidates``, in increasing cost (ties: lower index first); fewer than
        k when fewer distinct finite-cost candidates exist.
    """
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise InputError(f"the number of grasps to keep must be an integer ≥ 1, got {k!r}")
    thresholds.validate()
    costs = np.asarray(costs, dtype=float)
    if len(costs) != len(candidates):
        raise InputError(f"{len(candidates)} candidates but {len(costs)} costs")
    order = [int(i) for i in np.argsort(costs, kind="stable") if np.isfinite(costs[i])]
    kept: list[int] = []
    X_kept = np.empty((0, 4, 4))
    q_kept: list[np.ndarray] = []
    for i in order:
        X = np.asarray(candidates[i].X_OH, dtype=float)
        q = joint_vector(candidates[i])
        if kept and near(X, q, X_kept, _stack(q_kept, q), thresholds).any():
            continue
        kept.append(i)
        X_kept = np.concatenate([X_kept, X[None]])
        q_kept.append(q)
        if len(kept) == k:
            break
    return kept


def _stack(q_kept: list[np.ndarray], q: np.ndarray) -> np.ndarray:
    if all(len(v) == len(q) for v in q_kept):
        return np.array(q_kept)
    return np.full((len(q_kept), len(q) + 1), math.inf)  # mixed hands: never near


class DiverseCollector:
    """Receives every FC grasp of a search with its cost and selects the diverse top-k.

    Call it as ``collector(grasp, cost, x_sp=None)`` (the search's grasp callback); the grasp
    is kept by reference, with the starting posture x_sp that produced it. Grasps with an
    infinite cost (not FC) are ignored.

    Attributes:
        k: how many distinct grasps :meth:`best` returns at most.
        thresholds: the :class:`Distinctness` thresholds.
        seen: number of finite-cost grasps received.
    """

    def __init__(self, k: int, thresholds: Distinctness = Distinctness()):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise InputError(f"top (--top) must be an integer ≥ 1, got {k!r}")
        thresholds.validate()
        self.k, self.thresholds = int(k), thresholds
        self._grasps: list = []
        self._costs: list[float] = []
        self._x_sp: list = []

    @property
    def seen(self) -> int:
        return len(self._grasps)

    def __call__(self, grasp, cost: float, x_sp=None) -> None:
        if not math.isfinite(cost):
            return
        self._grasps.append(grasp)
        self._costs.append(float(cost))
        self._x_sp.append(None if x_sp is None else np.array(x_sp, dtype=float))

    def extend(self, items: Iterable[tuple]) -> None:
        """Adds (grasp, cost, x_sp) triples in order (e.g. another chain's selection)."""
        for grasp, cost, x_sp in items:
            self(grasp, cost, x_sp)

    def best(self) -> list[tuple]:
        """The kept (grasp, cost, x_sp) triples, best first (:func:`select_diverse`)."""
        kept = select_diverse(self._grasps, self._costs, self.k, self.thresholds)
        return [(self._grasps[i], self._costs[i], self._x_sp[i]) for i in kept]
