"""The contact reader (drake_grasp.grasping.contacts): normals, projection, merge and order.

The reader is fed hand-made signed-distance pairs (no plant), so every expected value is
independent of SceneGraph: a box's face normals, a straightforward contact-by-contact
implementation of the documented normal rule, and brute-force closest points over all the
true mesh's triangles (``trimesh.triangles.closest_point`` on every face).
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from drake_grasp.grasping.contacts import PROJECTION_RADIUS, ContactReader
from drake_grasp.objects import load_object
from drake_grasp.scene import face_planes

LINKS = ("palm", "finger1_distal", "finger2_distal")
TOL, MERGE = 1e-3, 2e-3


class Gid:
    """A stand-in GeometryId: hashable, with get_value()."""

    def __init__(self, value):
        self.value = value

    def get_value(self):
        return self.value


def pair(piece_id, hand_id, p_O, n_in, dist, *, object_is_a=True):
    """A SignedDistancePair between an object piece and a hand geometry: the object's witness
    point p_O, its inward normal n_in (nhat_BA_W points from B into A), the signed distance."""
    n_in = np.asarray(n_in, dtype=float)
    p_hand = np.asarray(p_O, dtype=float) - dist * n_in  # the hand's witness point
    if object_is_a:  # nhat_BA_W points from the hand (B) into the object (A): inward
        return SimpleNamespace(id_A=piece_id, id_B=hand_id, p_ACa=np.asarray(p_O, dtype=float),
                               p_BCb=p_hand, nhat_BA_W=n_in, distance=dist)
    return SimpleNamespace(id_A=hand_id, id_B=piece_id, p_ACa=p_hand, p_BCb=np.asarray(p_O, dtype=float),
                           nhat_BA_W=-n_in, distance=dist)


def reader(mesh, pieces, *, convex):
    piece_ids = [Gid(100 + k) for k in range(len(pieces))]
    hand_ids = [Gid(k) for k in range(len(LINKS))]
    scene = SimpleNamespace(hand=SimpleNamespace(link_names=LINKS),
                            piece_of={g: k for k, g in enumerate(piece_ids)},
                            piece_planes=[face_planes(p) for p in pieces],
                            obj=SimpleNamespace(mesh=mesh, is_convex=convex))
    r = ContactReader(scene, {g: k for k, g in enumerate(hand_ids)}, contact_tolerance=TOL,
                      merge_distance=MERGE, project=True)
    return r, piece_ids, hand_ids


@pytest.fixture(scope="module")
def box():
    mesh = trimesh.creation.box((0.1, 0.1, 0.1))
    return (mesh,) + reader(mesh, [mesh], convex=True)


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def test_face_edge_and_corner_normals(box):
    _, r, (piece,), hand = box
    slanted = unit([-1.0, -2.0, 0.0])  # SceneGraph's direction at an edge: anything in the cone
    cases = [
        ([0.05, 0.01, -0.02], [-1, 0, 0], 3e-4, [-1, 0, 0]),  # face interior (two coplanar triangles)
        ([0.05, 0.05, 0.01], slanted, 4e-4, slanted),  # edge, apart: SceneGraph's direction
        ([0.05, 0.05, 0.01], [np.nan] * 3, 0.0, unit([-1, -1, 0])),  # edge, touching: mean of faces
        ([-0.05, 0.05, 0.05], [np.nan] * 3, -1e-7, unit([1, -1, -1])),  # corner, touching
    ]
    for p, n_w, dist, expected in cases:
        (c,) = r.read([pair(piece, hand[1], p, n_w, dist)])
        np.testing.assert_allclose(c.n_OC, expected, atol=1e-12)
        np.testing.assert_array_equal(c.p_OC, p)  # a convex object: the witness point itself
        assert c.link == LINKS[1] and c.distance == dist


def test_pair_order_does_not_matter(box):
    _, r, (piece,), hand = box
    args = (piece, hand[2], [0.02, 0.05, 0.05], unit([0.0, -1.0, -1.0]), 5e-4)
    (a,) = r.read([pair(*args)])
    (b,) = r.read([pair(*args, object_is_a=False)])
    np.testing.assert_array_equal(a.p_OC, b.p_OC)
    np.testing.assert_allclose(a.n_OC, b.n_OC, atol=1e-15)
    np.testing.assert_allclose(a.n_OC, unit([0.0, -1.0, -1.0]), atol=1e-12)


def test_tolerance_unknown_geometries_merge_and_order(box):
    _, r, (piece,), hand = box
    face = [-1.0, 0.0, 0.0]
    pairs = [
        pair(piece, hand[2], [0.05, 0.00, 0.0], face, 8e-4),
        pair(piece, hand[2], [0.05, 0.001, 0.0], face, 2e-4),  # 1 mm from the first: merged, kept (closer)
        pair(piece, hand[2], [0.05, -0.01, 0.0], face, 5e-4),  # 10 mm away: its own contact
        pair(piece, hand[0], [0.05, 0.0005, 0.0], face, 9e-4),  # another link: never merged
        pair(piece, hand[1], [0.05, 0.02, 0.0], face, 1.5e-3),  # beyond contact_tolerance
        pair(Gid(7), hand[1], [0.05, 0.02, 0.0], face, 0.0),  # neither side a piece (hand-hand)
        pair(piece, Gid(55), [0.05, 0.02, 0.0], face, 0.0),  # an unknown (environment) geometry
    ]
    got = [(c.link, c.p_OC[1], c.distance) for c in r.read(pairs)]
    # by link in the hand's order, then by x, y, z
    assert got == [("palm", 0.0005, 9e-4), ("finger2_distal", -0.01, 5e-4), ("finger2_distal", 0.001, 2e-4)]
    assert r.read(pairs[4:]) == ()


def rule_normal(normals, offsets, p, n_w, dist):
    """The documented normal rule, one contact at a time (independent of the reader's code)."""
    s = normals @ p - offsets
    on = [f for f in range(len(s)) if s[f] >= s.max() - 1e-6]
    if all(normals[f] @ normals[on[0]] >= math.cos(math.radians(1.0)) for f in on):
        return -normals[on[0]]
    if abs(dist) > 1e-6 and np.all(np.isfinite(n_w)):
        return unit(n_w)
    return unit(-normals[on].sum(axis=0))


def test_batched_normals_equal_the_rule_contact_by_contact():
    """Points on the faces, edges and vertices of two random polytopes, read all at once."""
    rng = np.random.default_rng(7)
    hulls = [trimesh.convex.convex_hull(rng.normal(size=(40, 3)) * 0.03 + c) for c in ([0, 0, 0], [0.1, 0, 0])]
    r, pieces, hand = reader(trimesh.util.concatenate(hulls), hulls, convex=True)
    pairs, expected = [], []
    for k, hull in enumerate(hulls):
        normals, offsets = face_planes(hull)
        v, f = hull.vertices, hull.faces
        for _ in range(30):
            tri = v[f[rng.integers(len(f))]]
            kind = rng.integers(3)
            w = rng.dirichlet([1, 1, 1]) if kind == 0 else (np.r_[rng.random(1), 0.0, 0.0] if kind == 1
                                                            else np.array([1.0, 0, 0]))
            if kind == 1:
                w[1] = 1 - w[0]  # on an edge
            p = w @ tri
            dist = float(rng.choice([0.0, 3e-4, -2e-4]))
            n_w = unit(rng.normal(size=3)) if dist else np.full(3, np.nan)
            pairs.append(pair(pieces[k], hand[len(pairs) % 3], p, n_w, dist, object_is_a=bool(rng.integers(2))))
            expected.append(rule_normal(normals, offsets, p, n_w, dist))
    # merging aside (the points are far apart per link), every pair is one contact
    alone = [r.read([q])[0] for q in pairs]
    for c, e in zip(alone, expected):
        np.testing.assert_allclose(c.n_OC, e, atol=1e-12)
    first = {}
    for c in alone:  # a repeated pair (one vertex, one link, one distance) merges into its first
        first.setdefault((c.link, tuple(c.p_OC), c.distance), c)
    batch = r.read(pairs)
    assert len(batch) >= 0.8 * len(pairs)  # only contacts of one link within 2 mm merge
    for c in batch:  # the same contact, whatever else was read with it
        np.testing.assert_array_equal(c.n_OC, first[(c.link, tuple(c.p_OC), c.distance)].n_OC)


@pytest.fixture(scope="module")
def mug():
    obj = load_object("mug")
    return obj, reader(obj.mesh, obj.pieces, convex=False)[0]


def test_projection_equals_brute_force_over_all_faces(mug):
    obj, r = mug
    mesh = obj.mesh
    rng = np.random.default_rng(3)
    surface, face = trimesh.sample.sample_surface(mesh, 200, seed=3)
    offset = rng.uniform(-1.0, 1.0, size=(200, 1)) * rng.choice([2e-3, 4.5e-3, 8e-3], size=(200, 1))
    points = surface + offset * mesh.face_normals[face]
    q, n, found = r.on_mesh_batch(points)
    tris = np.asarray(mesh.triangles)
    for i, p in enumerate(points):
        near = trimesh.triangles.closest_point(tris, np.repeat(p[None], len(tris), axis=0))
        d = np.linalg.norm(near - p, axis=1)
        best = d.min()
        assert found[i] == (best <= PROJECTION_RADIUS)
        if not found[i]:
            assert np.isnan(q[i]).all() and np.isnan(n[i]).all()
            continue
        assert np.linalg.norm(q[i] - p) == pytest.approx(best, abs=1e-12)
        np.testing.assert_allclose(q[i], near[d.argmin()], atol=1e-12)
        np.testing.assert_allclose(n[i], unit(-mesh.face_normals[d <= best + 1e-9].sum(axis=0)), atol=1e-9)
    assert 0.3 * len(points) < found.sum() < len(points)  # both outcomes exercised
    for i in range(0, len(points), 7):  # one point alone gives the same answer
        qi, ni = r.on_mesh(points[i])
        if found[i]:
            np.testing.assert_allclose(qi, q[i], atol=1e-15)
            np.testing.assert_array_equal(ni, n[i])
        else:
            assert qi is None and ni is None


def test_closest_points_are_trimesh_bit_for_bit():
    """The compiled closest points equal trimesh.triangles.closest_point exactly, also for
    points at vertices, on edges, in the plane, and for slivers and zero-area triangles
    (a == b: trimesh's segment case)."""
    from drake_grasp.grasping.projection import closest_points

    rng = np.random.default_rng(11)
    for trial in range(60):
        m = int(rng.integers(1, 200))
        tris = rng.normal(size=(m, 3, 3)) * rng.uniform(1e-3, 0.1, size=(m, 1, 1))
        p = rng.normal(size=(m, 3)) * 0.05
        k = m // 4
        p[:k] = tris[:k, trial % 3]  # at a vertex
        p[k:2 * k] = 0.3 * tris[k:2 * k, 0] + 0.7 * tris[k:2 * k, 2]  # on an edge
        if trial % 5 == 0:
            tris[-1, 2] = 0.5 * (tris[-1, 0] + tris[-1, 1])  # zero area (a, b, c on a line)
            tris[-2, 1] = tris[-2, 2]  # b == c
        if trial % 5 == 1 and m >= 3:
            tris[-1, 1] = tris[-1, 0]  # a == b
            tris[-2, 1] = tris[-2, 2] = tris[-2, 0]  # a == b == c
            p[-3] = tris[-3, 1]
            tris[-3, 0] = tris[-3, 1]  # a == b, the point there
        expected = trimesh.triangles.closest_point(tris, p)
        tri = np.hstack([tris.reshape(m, 9), np.zeros((m, 10))])  # the MeshTables.tri layout
        got = closest_points(tri, np.arange(m), p)
        assert got.tobytes() == expected.tobytes()
