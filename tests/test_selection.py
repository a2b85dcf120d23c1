"""Diverse top-K: distances against scipy's rotations, and the greedy selection's properties."""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_grasp.errors import InputError
from drake_grasp.selection import (DiverseCollector, Distinctness, joint_vector, pose_distances,
                                   select_diverse)


@dataclass
class Posture:
    spread: float
    proximal: np.ndarray
    distal_angles: np.ndarray


@dataclass
class Grasp:
    X_OH: np.ndarray
    posture: Posture

    @property
    def joints(self) -> dict:
        """The grasp's {joint: position}, as SimulatedGrasp.joints (Barrett-like names)."""
        p = self.posture
        out = {"spread": float(p.spread)}
        out.update({f"p{i}": float(v) for i, v in enumerate(p.proximal)})
        out.update({f"d{i}": float(v) for i, v in enumerate(p.distal_angles)})
        return out


def random_grasps(rng, n, spread_m=0.03, clustered=True):
    """n grasps around a few centres, so many are near each other."""
    centres = Rotation.random(4, random_state=rng)
    out = []
    for i in range(n):
        base = centres[i % 4] if clustered else Rotation.random(random_state=rng)
        R = (base * Rotation.from_rotvec(rng.normal(scale=0.15, size=3))).as_matrix()
        X = np.eye(4)
        X[:3, :3] = R
        X[:3, 3] = rng.normal(scale=spread_m, size=3)
        q = rng.uniform(0, 0.5, size=7)
        out.append(Grasp(X, Posture(q[0], q[1:4], q[4:7])))
    return out


def distances(a, b):
    dp = np.linalg.norm(a.X_OH[:3, 3] - b.X_OH[:3, 3])
    angle = (Rotation.from_matrix(a.X_OH[:3, :3]).inv()
             * Rotation.from_matrix(b.X_OH[:3, :3])).magnitude()
    dq = np.abs(joint_vector(a) - joint_vector(b)).max()
    return dp, angle, dq


def is_near(a, b, t):
    dp, angle, dq = distances(a, b)
    return dp < t.translation and angle < t.rotation and dq < t.joints


def test_pose_distances_match_scipy():
    rng = np.random.default_rng(0)
    grasps = random_grasps(rng, 20, clustered=False)
    dp, angle = pose_distances(grasps[0].X_OH, np.array([g.X_OH for g in grasps]))
    for g, d, a in zip(grasps, dp, angle):
        ref_d, ref_a, _ = distances(grasps[0], g)
        assert d == pytest.approx(ref_d, abs=1e-12)
        assert a == pytest.approx(ref_a, abs=1e-6)
    assert dp[0] == 0.0 and angle[0] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("seed", range(5))
def test_greedy_selection_properties(seed):
    rng = np.random.default_rng(seed)
    grasps = random_grasps(rng, 300)
    costs = rng.uniform(0.7, 1.2, size=len(grasps))
    costs[rng.integers(0, len(grasps), 20)] = math.inf  # not FC: never kept
    t = Distinctness(translation=0.03, rotation=0.4, joints=0.3)
    kept = select_diverse(grasps, costs, 15, t)
    assert kept[0] == int(np.argmin(costs))  # the best is always kept
    assert all(np.isfinite(costs[i]) for i in kept)
    assert list(costs[kept]) == sorted(costs[kept])  # ranked
    for a in range(len(kept)):
        for b in range(a):
            assert not is_near(grasps[kept[a]], grasps[kept[b]], t)
    # every candidate better than the last kept one and not kept is near a better kept one
    for i in np.argsort(costs, kind="stable"):
        if costs[i] >= costs[kept[-1]] or i in kept:
            continue
        assert any(is_near(grasps[i], grasps[j], t) for j in kept if costs[j] <= costs[i])
    assert select_diverse(grasps, costs, 15, t) == kept  # deterministic


def test_fewer_distinct_than_k_and_ties():
    g = random_grasps(np.random.default_rng(1), 1)[0]
    copies = [g] * 5
    assert select_diverse(copies, [1.0] * 5, 3) == [0]  # ties: first arrival
    moved = Grasp(g.X_OH.copy(), g.posture)
    moved.X_OH[0, 3] += 0.0101  # just past 10 mm: distinct
    assert select_diverse([g, moved], [1.0, 2.0], 3) == [0, 1]
    moved.X_OH[0, 3] -= 0.0002  # 9.9 mm, same rotation and joints: near
    assert select_diverse([g, moved], [1.0, 2.0], 3) == [0]


def test_joint_threshold_alone_separates():
    g = random_grasps(np.random.default_rng(2), 1)[0]
    bent = Grasp(g.X_OH, Posture(g.posture.spread, g.posture.proximal + 0.25,
                                  g.posture.distal_angles))
    assert select_diverse([g, bent], [1.0, 1.1], 2) == [0, 1]


def test_collector_keeps_finite_and_selects():
    grasps = random_grasps(np.random.default_rng(3), 50, spread_m=0.1, clustered=False)
    c = DiverseCollector(5)
    for i, g in enumerate(grasps):
        c(g, math.inf if i % 2 else float(i), x_sp=np.full(7, i))
    assert c.seen == 25
    best = c.best()
    assert [cost for _, cost, _ in best] == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert best[1][2][0] == 2.0


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_bad_k(bad):
    with pytest.raises(InputError, match="top"):
        DiverseCollector(bad)
    with pytest.raises(InputError, match="grasps"):
        select_diverse([], [], bad)


def test_bad_threshold():
    with pytest.raises(InputError, match="translation"):
        select_diverse([], [], 1, Distinctness(translation=-1.0))
