"""The grasp scene: filters, collisions, signed distances, witness points and normals.

Objects are trimesh primitives loaded through drake_grasp.objects.load_object, so the
expected distances and normals are analytic (box faces, a sphere's radius).
"""

import dataclasses
import math

import numpy as np
import pytest
import trimesh
from pydrake.math import RigidTransform, RotationMatrix

from drake_grasp.errors import InputError
from barrett_joints import posture as HandPosture
from drake_grasp.objects import load_object
from drake_grasp.scene import GraspScene

HALF = 0.05  # the test cube is 0.1 m wide, centred at O


def palm_facing(n_out, centre, gap):
    """X_OH with z_H = -n_out and the palm surface `gap` outside the face through `centre`."""
    n = np.asarray(n_out, dtype=float)
    return RigidTransform(RotationMatrix.MakeFromOneVector(-n, 2), np.asarray(centre) + gap * n)


@pytest.fixture(scope="module")
def cube():
    return load_object(trimesh.creation.box((2 * HALF,) * 3), name="cube")


@pytest.fixture(scope="module")
def cube_scene(cube):
    return GraspScene(cube)


def palm_entries(scene, max_distance):
    return [d for d in scene.hand_object_signed_distances(max_distance) if d.link_name == "palm"]


FACES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]


@pytest.mark.parametrize("n_out", FACES)
@pytest.mark.parametrize("gap", [0.012, -0.003])
def test_palm_near_a_face_gives_inward_normal_and_face_point(cube_scene, n_out, gap):
    s = cube_scene
    s.set_configuration(palm_facing(n_out, HALF * np.array(n_out), gap), HandPosture())
    (d,) = palm_entries(s, 0.05)
    assert d.distance == pytest.approx(gap, abs=1e-9)
    np.testing.assert_allclose(d.n_OC, -np.array(n_out), atol=1e-9)  # minus the face's outward normal
    assert np.dot(d.p_OC, n_out) == pytest.approx(HALF, abs=1e-9)  # on that face
    assert np.dot(d.p_OL, n_out) == pytest.approx(HALF + gap, abs=1e-9)  # on the palm surface
    assert s.link_object_distance("palm") == pytest.approx(gap, abs=1e-9)
    assert s.hand_object_collision() == (gap < 0)


def test_touching_pair_gets_a_finite_normal(cube_scene):
    """SceneGraph gives NaN normals at exactly zero distance; the scene substitutes the face's."""
    s = cube_scene
    s.set_configuration(palm_facing((0, 0, 1), (0, 0, HALF), 0.0), HandPosture())
    (d,) = palm_entries(s, 0.01)
    assert d.distance == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(d.n_OC, (0, 0, -1), atol=1e-9)
    for e in s.hand_object_signed_distances(0.01):
        assert np.all(np.isfinite(e.n_OC)) and np.linalg.norm(e.n_OC) == pytest.approx(1.0)


def test_far_pose_has_no_collision_and_overlap_has(cube_scene):
    s = cube_scene
    s.set_configuration(RigidTransform([1.0, 0.5, 0.0]), HandPosture(0.3, (0.5, 0.5, 0.5)))
    assert not s.hand_object_collision()
    assert not s.query_object().HasCollisions()
    assert s.hand_object_signed_distances(0.01) == []
    assert min(s.link_object_distance(n) for n in s.hand.link_names) > 0.5
    s.set_configuration(RigidTransform([0.0, 0.0, -0.02]).GetAsMatrix4(), HandPosture())  # palm inside
    assert s.hand_object_collision()
    assert s.query_object() is s.query_object()
    assert s.query_object().HasCollisions()
    assert s.link_object_distance("palm") < 0


def test_link_distance_is_min_over_reported_pairs(cube_scene):
    s = cube_scene
    X = RigidTransform(RotationMatrix.MakeFromOneVector((-0.3, -0.5, -0.8), 2), [0.06, 0.09, 0.13])
    s.set_configuration(X, HandPosture(0.9, (0.8, 1.1, 0.3)))
    entries = s.hand_object_signed_distances(1.0)  # every pair
    assert len(entries) == len(s.link_geometry_ids) * len(s.object_geometry_ids)
    for link in s.hand.link_names:
        mine = [e.distance for e in entries if e.link_name == link]
        assert s.link_object_distance(link) == pytest.approx(min(mine), abs=1e-12)
    for e in entries:  # the witness points are `distance` apart along the normal
        if e.distance > 1e-6:
            np.testing.assert_allclose(e.p_OC - e.p_OL, e.distance * e.n_OC, atol=1e-8)


def test_sphere_normals_point_to_the_centre():
    ball = load_object(trimesh.creation.icosphere(subdivisions=4, radius=0.04), name="ball")
    s = GraspScene(ball)
    rng = np.random.default_rng(7)
    for _ in range(5):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        s.set_configuration(palm_facing(u, 0.04 * u, 0.01), HandPosture())
        (d,) = palm_entries(s, 0.03)
        assert d.distance == pytest.approx(0.01, abs=2e-4)  # facets sag < 0.2 mm
        assert np.dot(d.n_OC, -u) > 0.995
        assert np.linalg.norm(d.p_OC) == pytest.approx(0.04, abs=2e-4)


def test_union_of_pieces_reports_each_piece(cube):
    a = trimesh.creation.box((0.1, 0.1, 0.1))
    b = a.copy()
    b.apply_translation((0.1, 0, 0))
    union = dataclasses.replace(cube, name="bar", pieces=(a, b), is_convex=False)
    s = GraspScene(union)
    assert len(s.object_geometry_ids) == 2
    s.set_configuration(palm_facing((1, 0, 0), (0.15, 0, 0), 0.01), HandPosture())
    by_piece = {d.piece: d for d in palm_entries(s, 0.2)}
    assert by_piece[1].distance == pytest.approx(0.01, abs=1e-9)
    assert by_piece[0].distance == pytest.approx(0.11, abs=1e-9)
    assert s.link_object_distance("palm") == pytest.approx(0.01, abs=1e-9)
    np.testing.assert_allclose(by_piece[1].n_OC, (-1, 0, 0), atol=1e-9)


def test_filters_hand_hand_and_object_environment(cube):
    table = load_object(trimesh.creation.box((0.6, 0.6, 0.02)), name="table", check_units=True)
    table = dataclasses.replace(table, mesh=table.mesh.copy().apply_translation((0, 0, -0.06)),
                                pieces=(table.pieces[0].copy().apply_translation((0, 0, -0.06)),))
    s = GraspScene(cube, [table])
    inspector = s.query_object().inspector()
    hand_ids = [g for ids in s.link_geometry_ids.values() for g in ids]
    assert len(hand_ids) == len(s.hand.link_names)
    assert all(inspector.CollisionFiltered(g, h) for g in hand_ids for h in hand_ids if g != h)
    assert all(inspector.CollisionFiltered(o, e) for o in s.object_geometry_ids for e in s.environment_geometry_ids)
    assert not any(inspector.CollisionFiltered(g, o) for g in hand_ids for o in s.object_geometry_ids)
    assert not any(inspector.CollisionFiltered(g, e) for g in hand_ids for e in s.environment_geometry_ids)

    # the fully closed hand alone: its links overlap each other, yet nothing is reported
    s.set_configuration(RigidTransform([0.0, 0.0, 0.5]), HandPosture(0.0, (0.8 * math.pi,) * 3))
    assert not s.query_object().HasCollisions()
    assert not s.hand_in_collision_with_environment() and not s.hand_object_collision()

    # palm sunk into the table beside the cube: environment collision only
    s.set_configuration(RigidTransform([0.3, 0.0, -0.06]), HandPosture())
    assert s.hand_in_collision_with_environment()
    assert not s.hand_object_collision()
    assert all(d.piece == 0 and d.distance > 0 for d in s.hand_object_signed_distances(0.5))


def test_scene_ids_and_bad_input(cube_scene, cube):
    s = cube_scene
    assert set(s.link_geometry_ids) == set(s.hand.link_names)
    assert s.environment_geometry_ids == ()
    assert not s.hand_in_collision_with_environment()
    with pytest.raises(InputError):
        s.link_object_distance("thumb")
    with pytest.raises(InputError):
        s.hand_object_signed_distances(-1.0)
    with pytest.raises(InputError):
        GraspScene(object())
    with pytest.raises(InputError):
        GraspScene(dataclasses.replace(cube, pieces=()))


def test_pair_order_does_not_change_the_result(cube_scene, monkeypatch):
    """SceneGraph's (A, B) order is unspecified: swapping it must give the same point and normal."""
    s = cube_scene
    X = RigidTransform(RotationMatrix.MakeFromOneVector((0.2, -0.4, -0.9), 2), [0.01, 0.04, 0.09])
    s.set_configuration(X, HandPosture(0.4, (0.6, 0.2, 1.0)))
    direct = sorted(s.hand_object_signed_distances(0.2), key=lambda d: d.link_name)
    real = s.query_object()

    class Swapped:
        def __init__(self, p):
            self.id_A, self.id_B, self.distance = p.id_B, p.id_A, p.distance
            self.p_ACa, self.p_BCb, self.nhat_BA_W = p.p_BCb, p.p_ACa, -p.nhat_BA_W

    class SwappingQuery:
        def ComputeSignedDistancePairwiseClosestPoints(self, max_distance):
            return [Swapped(p) for p in real.ComputeSignedDistancePairwiseClosestPoints(max_distance)]

    monkeypatch.setattr(s, "_query", SwappingQuery())
    swapped = sorted(s.hand_object_signed_distances(0.2), key=lambda d: d.link_name)
    assert len(direct) == len(swapped) > 3
    for d, e in zip(direct, swapped):
        assert (d.link_name, d.piece, d.distance) == (e.link_name, e.piece, e.distance)
        for u, v in ((d.p_OC, e.p_OC), (d.n_OC, e.n_OC), (d.p_OL, e.p_OL)):
            np.testing.assert_allclose(u, v, atol=1e-12)


def test_link_distance_on_many_pieces_equals_brute_force():
    mug = load_object("mug")
    s = GraspScene(mug)
    rng = np.random.default_rng(3)
    query = s.query_object()
    for _ in range(12):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        X = RigidTransform(RotationMatrix.MakeFromOneVector(-u, 2), rng.uniform(0.2, 1.3) * mug.radius * u)
        s.set_configuration(X, HandPosture(rng.uniform(0, math.pi), rng.uniform(0, 2.5, 3)))
        for link in ("palm", "finger1_distal", "finger3_proximal"):
            brute = min(query.ComputeSignedDistancePairClosestPoints(g, o).distance
                        for g in s.link_geometry_ids[link] for o in s.object_geometry_ids)
            assert s.link_object_distance(link) == pytest.approx(brute, abs=1e-12)
