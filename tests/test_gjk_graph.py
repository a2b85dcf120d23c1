"""Support points climbed over a hull's edge graph (gjk.hull_graph, gjk.gjk_distance_graph)
against the scanned GJK, which tests/test_gjk.py checks against SceneGraph and exact references."""

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from drake_grasp.grasping.gjk import (GRAPH_MIN_VERTICES, NO_GRAPH, OVERLAP, WARM_START_SIZE, gjk_distance_graph,
                                      gjk_distance_warm, hull_graph)

BOX = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * [0.025, 0.01, 0.013]


def _rotation(rng):
    Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    return Q * np.sign(np.linalg.det(Q))


def _sets():
    rng = np.random.default_rng(0)
    yield "icosphere", np.ascontiguousarray(trimesh.creation.icosphere(subdivisions=4, radius=0.04).vertices)
    cloud = rng.normal(size=(3000, 3)) * [0.05, 0.02, 0.03]  # most points inside: not hull vertices
    yield "cloud", np.ascontiguousarray(cloud)
    flat = np.c_[rng.random((600, 2)) * 0.05, np.zeros(600)]  # coplanar: qhull fails, scanned
    yield "flat", np.ascontiguousarray(flat)


@pytest.mark.parametrize("name, V", list(_sets()))
def test_hull_graph_links_the_hull_vertices(name, V):
    start, nbr = hull_graph(V)
    if name == "flat":
        assert start is NO_GRAPH and nbr is NO_GRAPH
        return
    n = len(V)
    assert start.shape == (n + 2,) and start[n] == len(nbr)
    on_hull = set(ConvexHull(V).vertices.tolist())
    for j in range(n):
        mine = set(nbr[start[j]:start[j + 1]].tolist())
        assert bool(mine) == (j in on_hull)
        assert mine <= on_hull and j not in mine
        for k in mine:  # symmetric
            assert j in nbr[start[k]:start[k + 1]]
    assert start[n + 1] in on_hull
    assert hull_graph(V[:GRAPH_MIN_VERTICES - 1])[0] is NO_GRAPH  # small sets are scanned


@pytest.mark.parametrize("name, V", list(_sets()))
def test_climbed_distance_equals_the_scanned_one(name, V):
    """Random poses of a box about each set, each pair's warm start carried over a sequence of
    small motions (as in a closing) and over jumps: the same distance to 1e-12 m, the same
    overlap verdicts."""
    start, nbr = hull_graph(V)
    rng = np.random.default_rng(1)
    overlaps = 0
    for _ in range(60):
        R = _rotation(rng)
        direction = rng.normal(size=3)
        p = direction / np.linalg.norm(direction) * rng.uniform(0.0, 0.12)
        w_scan = np.zeros(WARM_START_SIZE, dtype=np.int64)
        w_graph = np.zeros(WARM_START_SIZE, dtype=np.int64)
        for _ in range(8):
            p = p + rng.normal(size=3) * 2e-3
            a = gjk_distance_warm(BOX, R, p, V, w_scan)
            b = gjk_distance_graph(BOX, NO_GRAPH, NO_GRAPH, R, p, V, start, nbr, w_graph)
            if a == OVERLAP or b == OVERLAP:
                assert a == b
                overlaps += 1
            else:
                assert abs(a - b) <= 1e-12 + 1e-10 * a
            # the graph on A's side too (the set as the moving one)
            c = gjk_distance_graph(V, start, nbr, R, p, BOX, NO_GRAPH, NO_GRAPH,
                                   np.zeros(WARM_START_SIZE, dtype=np.int64))
            d = gjk_distance_warm(V, R, p, BOX, np.zeros(WARM_START_SIZE, dtype=np.int64))
            assert (c == d == OVERLAP) or abs(c - d) <= 1e-12 + 1e-10 * max(d, 0.0)
    assert overlaps < 480  # some disjoint poses were tested
