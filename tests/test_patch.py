"""Contact patches (drake_grasp.patch): flat pads on faces, edges, a sphere, the palm cap.

A hand link is placed exactly (its collision box's pose chosen in O) against the shipped cube
(50 mm, faces at ±25 mm) and sphere (⌀75 mm). Expected regions come from the box geometry and
the cube's faces directly: the overlap rectangle of a pad lying flat, the strip of width
tolerance / sin α of a pad tilted by α, the segment of an edge under a pad.
"""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from drake_grasp.errors import InputError
from barrett_joints import posture as HandPosture
from drake_grasp.objects import load_object
from drake_grasp.patch import ContactPatcher, PatchConfig, contact_patch, expand_contacts
from drake_grasp.scene import GraspScene
from drake_grasp.grasping import GraspSimulator, SimulationConfig

LINK = "finger3_distal"
POSTURE = HandPosture(0.0, [0.5, 0.5, 0.5])
#: Maps the distal box's axes (x along the link, +y palmar, z across) to O: x -> x, y -> -z,
#: z -> y, so its palmar face (+y, 50 x 20 mm) looks down onto the cube's top face z = 25 mm.
R_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
HALF_DEPTH = 0.0115  # [m] half of the distal box's 23 mm (its y extent)


@pytest.fixture(scope="module")
def cube_scene():
    return GraspScene(load_object("cube"))


@pytest.fixture(scope="module")
def sphere_scene():
    return GraspScene(load_object("sphere"))


def place(scene, link, R_OG, p_OG, posture=POSTURE):
    """Poses the hand so that ``link``'s collision geometry G has pose (R_OG, p_OG) in O."""
    scene.set_configuration(np.eye(4), posture)
    g = scene.link_geometry_ids[link][0]
    X_GH = scene.query_object().GetPoseInWorld(g).inverse()
    X_OH = RigidTransform(RotationMatrix(np.asarray(R_OG, dtype=float)), np.asarray(p_OG, dtype=float))
    scene.set_configuration(X_OH.multiply(X_GH), posture)
    return g


_PATCHERS = {}


def pairs(scene, link):
    patcher = _PATCHERS.setdefault(id(scene), ContactPatcher(scene))
    return patcher.link_pairs(link)


def patch_of(scene, link, config=None):
    (g, piece, d, p, n), = pairs(scene, link)
    return contact_patch(scene, link, p, n, piece=piece, distance=d, config=config), p, d


def test_pad_flat_on_a_face_gives_the_overlap_rectangle(cube_scene):
    centre = np.array([0.02, 0.01, 0.025 + 2e-4 + HALF_DEPTH])  # 0.2 mm above, overhanging +x and +y
    place(cube_scene, LINK, R_DOWN, centre)
    pts, _, d = patch_of(cube_scene, LINK)
    assert d == pytest.approx(2e-4, abs=1e-9)
    P = np.array([p for p, _ in pts])
    assert len(P) >= 3
    assert np.all(np.abs(P[:, 2] - 0.025) < 1e-4)  # on the face
    for _, n in pts:
        assert n == pytest.approx([0.0, 0.0, -1.0], abs=1e-9)  # inward face normal
    # overlap of the pad (x ± 25 mm, y ± 10 mm about the centre) with the face [-25, 25]^2 mm
    lo = np.maximum(centre[:2] - [0.025, 0.010], -0.025)
    hi = np.minimum(centre[:2] + [0.025, 0.010], 0.025)
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    assert len(P) == 4
    for c in corners:
        assert np.min(np.linalg.norm(P[:, :2] - c, axis=1)) < 1e-9
    assert ConvexHull(P[:, :2]).volume == pytest.approx(np.prod(hi - lo), rel=1e-9)


@pytest.mark.parametrize("tilt_deg", [2.0, 4.0])
def test_tilted_pad_gives_a_strip_of_width_tolerance_over_sine(cube_scene, tilt_deg):
    cfg = PatchConfig()
    R = Rotation.from_euler("x", tilt_deg, degrees=True).as_matrix() @ R_DOWN
    # lowest edge of the pad 0.3 mm above the face, the pad entirely over the face
    place(cube_scene, LINK, R, [0.0, 0.0, 0.0])
    g = cube_scene.link_geometry_ids[LINK][0]
    X = cube_scene.query_object().GetPoseInWorld(g)
    face_corners = X.multiply(np.array([[sx * 0.025, HALF_DEPTH, sz * 0.010] for sx in (-1, 1)
                                        for sz in (-1, 1)]).T).T
    lift = 0.025 + 3e-4 - face_corners[:, 2].min()
    place(cube_scene, LINK, R, [0.0, 0.0, lift])
    pts, _, d = patch_of(cube_scene, LINK, cfg)
    P = np.array([p for p, _ in pts])
    assert len(P) == 4
    assert np.all(np.abs(P[:, 2] - 0.025) < 1e-9)
    width = np.ptp(P[:, 1])
    # the gap grows by sin(α) per metre across the pad (measured along its normal)
    assert width == pytest.approx(cfg.tolerance / math.sin(math.radians(tilt_deg)), rel=1e-6)
    assert np.ptp(P[:, 0]) == pytest.approx(0.05, abs=1e-9)


def test_pad_touching_a_sphere_is_one_point(sphere_scene):
    rng = np.random.default_rng(3)
    for _ in range(25):
        R = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        u = R[:, 2]
        place(sphere_scene, LINK, R @ R_DOWN, u * (0.0375 + 3e-4 + HALF_DEPTH))
        pts, p, d = patch_of(sphere_scene, LINK)
        assert len(pts) == 1
        assert np.linalg.norm(pts[0][0] - p) < 1e-3


@pytest.mark.parametrize("angle_deg", [45.0, 60.0])
def test_pad_on_a_cube_edge_gives_points_along_the_edge(cube_scene, angle_deg):
    R = Rotation.from_euler("x", -angle_deg, degrees=True).as_matrix() @ R_DOWN
    m = R @ np.array([0.0, 1.0, 0.0])  # the pad's outward normal
    on_edge = np.array([0.005, 0.025, 0.025])  # the edge y = z = 25 mm, pad centre above x = 5 mm
    place(cube_scene, LINK, R, on_edge - m * (HALF_DEPTH + 2e-4))
    pts, p, d = patch_of(cube_scene, LINK)
    P = np.array([q for q, _ in pts])
    assert len(P) == 2
    assert np.all(np.abs(P[:, 1:] - 0.025) < 1e-6)  # on the edge line
    # the pad spans x in [5 - 25, 5 + 25] mm, the edge [-25, 25] mm
    assert sorted(P[:, 0]) == pytest.approx([-0.020, 0.025], abs=1e-6)


def test_nothing_when_not_touching(cube_scene):
    place(cube_scene, LINK, R_DOWN, [0.0, 0.0, 0.025 + 5e-3 + HALF_DEPTH])
    assert pairs(cube_scene, LINK) == []
    assert contact_patch(cube_scene, LINK, [0.0, 0.0, 0.025], [0.0, 0.0, -1.0], distance=5e-3) == []
    assert expand_contacts(cube_scene, ()) == ()


def test_palm_cap_on_a_face_lies_in_the_square_and_the_disc(cube_scene):
    # the palm cylinder's cap (z_H = 0 plane, radius 44.5 mm) flat on the top face, centre offset
    place(cube_scene, "palm", np.diag([1.0, -1.0, -1.0]), [0.03, 0.0, 0.025 + 3e-4 + 0.04])
    pts, _, _ = patch_of(cube_scene, "palm")
    P = np.array([p for p, _ in pts])
    assert 3 <= len(P) <= PatchConfig().max_points
    assert np.all(np.abs(P[:, 2] - 0.025) < 1e-9)
    assert np.all(np.abs(P[:, :2]) <= 0.025 + 1e-9)
    assert np.all(np.linalg.norm(P[:, :2] - [0.03, 0.0], axis=1) <= 0.0445 + 1e-9)


def test_expand_contacts_on_simulated_grasps_stays_on_the_cube(cube_scene):
    cfg = SimulationConfig()
    sim = GraspSimulator(cube_scene, cfg)
    pcfg = PatchConfig()
    rng = np.random.default_rng(0)
    expanded_any = False
    for _ in range(6):
        # palm straight down onto the top face, random spread/roll: pads tend to land flat
        x = np.array([0.0, 0.0, rng.uniform(0, np.pi), rng.uniform(0, 2 * np.pi), 0.0, 0.0, 0.0])
        out = sim.run(x)
        if not out.grasps:
            continue
        g = out.grasps[0]
        cube_scene.set_configuration(g.X_OH, g.joints)
        new = expand_contacts(cube_scene, g.contacts, config=pcfg)
        assert {c.link for c in new} == {c.link for c in g.contacts}
        expanded_any |= len(new) > len(g.contacts)
        for link in {c.link for c in new}:
            assert sum(c.link == link for c in new) <= pcfg.max_points
        for c in new:
            p = np.abs(c.p_OC)
            assert abs(p.max() - 0.025) < 1e-4  # on the cube's surface
            assert np.linalg.norm(c.n_OC) == pytest.approx(1.0)
    assert expanded_any  # the palm cap on the top face is a patch


def test_bad_input_raises(cube_scene):
    with pytest.raises(InputError, match="tolerance"):
        ContactPatcher(cube_scene, PatchConfig(tolerance=-1.0))
    with pytest.raises(InputError, match="max_points"):
        PatchConfig(max_points=0).validate()
    with pytest.raises(InputError, match="link"):
        contact_patch(cube_scene, "thumb", [0, 0, 0.025], [0, 0, -1])
