"""The contact reader (drake_grasp.grasping.contacts): normals, projection, merge and order.

The reader is fed hand-made signed-distance pairs (no plant), and the pairs of real closings,
and every expected value is independent of its compiled code: a box's face normals, a
straightforward contact-by-contact implementation of the documented rules, and brute-force
closest points over all the true mesh's triangles (``trimesh.triangles.closest_point`` on every
face). The projection and the contacts of real closings are compared bit for bit: the rules'
arithmetic is specified to the rounding (sums ((x + y) + z) from +0.0, and ``n / sqrt(n · n)``
with the dot product fma(z, z, fma(y, y, x x)), here in exact rational arithmetic).
"""

import math
from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from drake_grasp.grasping.contacts import PROJECTION_RADIUS, ContactReader
from drake_grasp.objects import SCENES, load_object, load_scene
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
    pairs, expected, exact = [], [], []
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
            exact.append(rule_normal_exact(normals, offsets, p, n_w, dist))
    # merging aside (the points are far apart per link), every pair is one contact
    alone = [r.read([q])[0] for q in pairs]
    for c, e, x in zip(alone, expected, exact):
        np.testing.assert_allclose(c.n_OC, e, atol=1e-12)
        assert c.n_OC.tobytes() == x.tobytes()  # with the documented arithmetic: the same bits
    first = {}
    for c in alone:  # a repeated pair (one vertex, one link, one distance) merges into its first
        first.setdefault((c.link, tuple(c.p_OC), c.distance), c)
    batch = r.read(pairs)
    assert len(batch) >= 0.8 * len(pairs)  # only contacts of one link within 2 mm merge
    for c in batch:  # the same contact, whatever else was read with it
        np.testing.assert_array_equal(c.n_OC, first[(c.link, tuple(c.p_OC), c.distance)].n_OC)


def fma(a, b, c):
    """a b + c rounded once (exact rationals; float(Fraction) rounds correctly)."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def unit_exact(v):
    """v / sqrt(v · v) with the documented dot product fma(z, z, fma(y, y, x x))."""
    x, y, z = (float(c) for c in v)
    norm = math.sqrt(fma(z, z, fma(y, y, x * x)))
    return np.array([x / norm, y / norm, z / norm])


def brute_projection(mesh, p):
    """The documented projection by brute force over every face: the closest point of the first
    face at the least distance, within PROJECTION_RADIUS, and the normalised negated sum (from
    +0.0, in face order) of the faces within 1e-9 m of that distance; or (None, None)."""
    tris = np.asarray(mesh.triangles)
    near = trimesh.triangles.closest_point(tris, np.repeat(p[None], len(tris), axis=0))
    e = (near - p) ** 2
    d = np.sqrt((e[:, 0] + e[:, 1]) + e[:, 2])
    best = d.min()
    if not best <= PROJECTION_RADIUS:
        return None, None
    total = np.zeros(3)
    for f in np.flatnonzero(d <= best + 1e-9):
        total = total + mesh.face_normals[f]
    return near[np.flatnonzero(d == best)[0]], unit_exact(-total)


NON_CONVEX = sorted({name for name, _ in SCENES.values() if not load_object(name).is_convex})


@pytest.mark.parametrize("name", NON_CONVEX)
def test_projection_equals_brute_force_over_all_faces_bit_for_bit(name):
    """Points near every shipped non-convex object (on faces, near vertices and edges, up to
    8 mm off the surface), read in batches and alone, against the brute-force projection."""
    obj = load_object(name)
    r = reader(obj.mesh, obj.pieces, convex=False)[0]
    mesh = obj.mesh
    rng = np.random.default_rng(3)
    surface, face = trimesh.sample.sample_surface(mesh, 120, seed=3)
    offset = rng.uniform(-1.0, 1.0, size=(120, 1)) * rng.choice([0.0, 1e-6, 2e-3, 4.5e-3, 8e-3], size=(120, 1))
    vertices = mesh.vertices[rng.integers(len(mesh.vertices), size=30)]
    edges = mesh.vertices[mesh.edges_unique[rng.integers(len(mesh.edges_unique), size=30)]].mean(axis=1)
    points = np.vstack([surface + offset * mesh.face_normals[face], vertices, edges,
                        vertices + rng.normal(size=vertices.shape) * 1e-3])
    q, n, found = r.on_mesh_batch(points)
    for i, p in enumerate(points):
        q_ref, n_ref = brute_projection(mesh, p)
        assert found[i] == (q_ref is not None)
        if q_ref is None:
            assert np.isnan(q[i]).all() and np.isnan(n[i]).all()
            continue
        assert q[i].tobytes() == q_ref.tobytes() and n[i].tobytes() == n_ref.tobytes(), (name, i)
    assert 0.3 * len(points) < found.sum() < len(points)  # both outcomes exercised
    for i in range(0, len(points), 7):  # one point alone gives the same answer
        qi, ni = r.on_mesh(points[i])
        if found[i]:
            assert qi.tobytes() == q[i].tobytes() and ni.tobytes() == n[i].tobytes()
        else:
            assert qi is None and ni is None


def rule_normal_exact(normals, offsets, p, n_w, dist, seen=None):
    """The documented normal rule with its documented arithmetic: signed distances ((a x + b y)
    + c z) - d for a piece of at most 32 faces, fma(z, c, fma(y, b, x a)) - d above; the 1°
    test on normals @ normals.T (small pieces) or the fma dot product; a normalised negated sum
    of the faces, or SceneGraph's direction, at an edge or a vertex."""
    x, y, z = (float(c) for c in p)
    small = len(normals) <= 32
    table = normals @ normals.T >= math.cos(math.radians(1.0))
    s = [((a * x + b * y) + c * z) - d if small else fma(z, c, fma(y, b, x * a)) - d
         for (a, b, c), d in zip(normals.tolist(), offsets.tolist())]
    on = [f for f in range(len(s)) if s[f] >= max(s) - 1e-6]
    f0 = on[0]
    dots = [table[f0, f] if small else fma(normals[f0, 2], normals[f, 2], fma(normals[f0, 1], normals[f, 1],
                                                                             normals[f0, 0] * normals[f, 0]))
            >= math.cos(math.radians(1.0)) for f in on]
    seen = {} if seen is None else seen
    if all(dots):
        seen["face"] = seen.get("face", 0) + 1
        return -normals[f0]
    if abs(dist) > 1e-6 and np.all(np.isfinite(n_w)):
        seen["edge, SceneGraph's direction"] = seen.get("edge, SceneGraph's direction", 0) + 1
        return unit_exact(n_w)
    seen["edge, the faces' sum"] = seen.get("edge, the faces' sum", 0) + 1
    total = np.zeros(3)
    for f in on:
        total = total + normals[f]
    return unit_exact(-total)


def reference_read(scene, link_of, project, pairs, seen):
    """The documented reading, contact by contact: side, projection or piece normal, merge by
    (link, distance), order by (link, x, y, z)."""
    piece_of = {g.get_value(): k for g, k in scene.piece_of.items()}
    link_of = {g.get_value(): k for g, k in link_of.items()}
    rows = []
    for pair in pairs:
        if pair.distance > TOL_SIM:
            continue
        a, b = pair.id_A.get_value(), pair.id_B.get_value()
        if b in piece_of:
            piece, link, p, n_w = piece_of[b], link_of.get(a), np.array(pair.p_BCb), -np.array(pair.nhat_BA_W)
        elif a in piece_of:
            piece, link, p, n_w = piece_of[a], link_of.get(b), np.array(pair.p_ACa), np.array(pair.nhat_BA_W)
        else:
            continue
        if link is None:
            continue
        q, n = brute_projection(scene.obj.mesh, p) if project else (None, None)
        if q is None:
            q, n = p, rule_normal_exact(*scene.piece_planes[piece], p, n_w, pair.distance, seen)
        else:
            seen["projected"] = seen.get("projected", 0) + 1
        rows.append((link, pair.distance, q, n))
    kept = []
    for row in sorted(rows, key=lambda r: (r[0], r[1])):
        if all(k[0] != row[0] or np.sum((k[2] - row[2]) ** 2) >= MERGE_SIM ** 2 for k in kept):
            kept.append(row)
    return sorted(kept, key=lambda r: (r[0], *r[2].tolist()))


TOL_SIM = MERGE_SIM = None  # the simulator's, set by closings()


@pytest.fixture(scope="module", params=["cube", "cylinder", "mug", "glass with obstacles"])
def closings(request):
    """The signed-distance pairs of real closings (Barrett, seeded postures) and their reader."""
    global TOL_SIM, MERGE_SIM
    from drake_grasp.grasping import GraspSimulator, SimulationConfig
    from drake_grasp.posture import posture_bounds
    from drake_grasp.scene import GraspScene

    obj, env = load_scene(request.param)
    cfg = SimulationConfig()
    TOL_SIM, MERGE_SIM = cfg.contact_tolerance, cfg.merge_distance
    sim = GraspSimulator(GraspScene(obj, environment=env), cfg)
    reads, read = [], sim.contacts.read
    sim.contacts.read = lambda pairs: (reads.append(list(pairs)), read(pairs))[1]
    lo, hi = posture_bounds(obj.radius)
    postures = 80 if env else 6  # most postures among the obstacles stop at the approach
    for x in lo + np.random.default_rng(1).random((postures, 7)) * (hi - lo):
        sim.run(x)
    del sim.contacts.read
    link_of = {gid: int(sim.engine.link_of[i]) for i, gid in enumerate(sim.engine.geoms)}
    return sim, link_of, reads


def test_contacts_of_real_closings_equal_the_rules_bit_for_bit(closings):
    sim, link_of, reads = closings
    names = sim.contacts.link_names
    total, seen = 0, {}
    for pairs in reads:
        got = sim.contacts.read(pairs)
        expected = reference_read(sim.scene, link_of, sim.contacts.project, pairs, seen)
        assert [(c.link, c.distance) for c in got] == [(names[k], d) for k, d, _, _ in expected]
        for c, (_, _, q, n) in zip(got, expected):
            assert c.p_OC.tobytes() == np.asarray(q, dtype=float).tobytes()
            assert c.n_OC.tobytes() == np.asarray(n, dtype=float).tobytes()
        total += len(got)
    assert len(reads) >= 20 and total >= 50  # the closings touched the object
    if sim.contacts.project:
        assert seen["projected"] >= 50
    else:  # a cube's 12 faces, a cylinder's 380
        assert seen["face"] >= 10 and seen["edge, SceneGraph's direction"] >= 10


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
