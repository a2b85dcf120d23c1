"""The shipped gripper and Shadow hand models: files, kinematics, geometry, descriptions.

Independent references: the gripper's numbers from Franka's datasheet written here; the
Shadow hand's kinematics, masses, inertias, tendon ratios and actuator limits computed by
MuJoCo from gymnasium-robotics' original MJCF (``mujoco`` and ``gymnasium-robotics`` are in
the ``test`` extra for this). A missing gymnasium-robotics fails these tests, never skips them.
"""

from __future__ import annotations

import importlib.util
import itertools
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.geometry import Box, Convex
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import JointIndex, PrismaticJoint, RevoluteJoint
from pydrake.systems.framework import DiagramBuilder

from drake_grasp.hands.description import load_hand_description, shipped_hands
from drake_grasp.paths import MODELS_DIR

GRIPPER_URDF = MODELS_DIR / "gripper.urdf"
SHADOW_DIR = MODELS_DIR / "shadow"
SHADOW_URDF = SHADOW_DIR / "shadow.urdf"
TIPS = ("fftip", "mftip", "rftip", "lftip", "thtip")


def _generator(name: str):
    spec = importlib.util.spec_from_file_location(name, MODELS_DIR / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _strict_plant(urdf, *, weld: str | None = None, scene: bool = False):
    """A finalized plant of the URDF parsed in strict mode (any parser warning is an error)."""
    builder = DiagramBuilder()
    if scene:
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    else:
        plant, scene_graph = MultibodyPlant(0.0), None
    parser = Parser(plant)
    parser.SetStrictParsing()
    (instance,) = parser.AddModels(str(urdf))
    if weld:
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(weld))
    plant.Finalize()
    if scene:
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        return plant, scene_graph, instance, diagram, context
    return plant, instance


def _joints(plant, instance):
    return [plant.get_joint(j) for j in plant.GetJointIndices(instance)]


def _urdf_limits(urdf) -> dict[str, dict[str, float]]:
    """{joint: {lower, upper, effort, velocity}} read from the URDF text itself."""
    out = {}
    for joint in ET.parse(urdf).getroot().iter("joint"):
        limit = joint.find("limit")
        if limit is not None:
            out[joint.get("name")] = {k: float(v) for k, v in limit.attrib.items()}
    return out


def _geometries(plant, scene_graph, instance, role: str = "proximity"):
    """[(link name, geometry id, shape)] of the model's geometries with the given role."""
    inspector = scene_graph.model_inspector()
    out = []
    for body in plant.GetBodyIndices(instance):
        body = plant.get_body(body)
        ids = (plant.GetCollisionGeometriesForBody(body) if role == "proximity"
               else plant.GetVisualGeometriesForBody(body))
        out += [(body.name(), g, inspector.GetShape(g)) for g in ids]
    return out


def _overlapping_pairs(plant, scene_graph, diagram, context, joints: dict) -> dict:
    """{(link, link): deepest signed distance [m]} of every penetrating link pair."""
    plant_context = plant.GetMyContextFromRoot(context)
    for name, q in joints.items():
        joint = plant.GetJointByName(name)
        (joint.set_angle if isinstance(joint, RevoluteJoint) else joint.set_translation)(plant_context, q)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    inspector = scene_graph.model_inspector()
    out = {}
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.0):
        a, b = (plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name() for g in (pair.id_A, pair.id_B))
        key = tuple(sorted((a, b)))
        out[key] = min(out.get(key, 0.0), pair.distance)
    return {k: v for k, v in out.items() if v < 0}


# =========================================================================== gripper
def test_gripper_urdf_is_the_generators_output():
    assert GRIPPER_URDF.read_text() == _generator("make_gripper_urdf").make_urdf()


def test_gripper_parses_strictly_with_two_prismatic_fingers_of_the_datasheet():
    plant, instance = _strict_plant(GRIPPER_URDF)
    movable = [j for j in _joints(plant, instance) if j.num_positions() == 1]
    assert sorted(j.name() for j in movable) == ["left_finger_joint", "right_finger_joint"]
    assert all(isinstance(j, PrismaticJoint) for j in movable)
    for joint in movable:
        assert (joint.position_lower_limits()[0], joint.position_upper_limits()[0]) == (0.0, 0.04)
    limits = _urdf_limits(GRIPPER_URDF)
    # Franka Hand: 70 N continuous grasping force, 80 mm travel, 0.73 kg, 50 mm/s
    assert {j: limits[j]["effort"] for j in limits} == {"left_finger_joint": 70.0, "right_finger_joint": 70.0}
    assert 2 * limits["left_finger_joint"]["upper"] == pytest.approx(0.080)
    assert plant.CalcTotalMass(plant.CreateDefaultContext()) == pytest.approx(0.73)
    assert plant.GetBodyByName("hand").is_floating_base_body()
    assert plant.num_constraints() == 0


def _box_corners_in(plant, pc, scene_graph, link, geometry, frame):
    """(8, 3) corners of a collision box, expressed in ``frame``."""
    shape = scene_graph.model_inspector().GetShape(geometry)
    X_FG = plant.GetBodyByName(link).body_frame().CalcPose(pc, frame).multiply(
        scene_graph.model_inspector().GetPoseInFrame(geometry))
    return np.array([X_FG.multiply(np.multiply(shape.size() / 2, s))
                     for s in itertools.product((-1, 1), repeat=3)])


@pytest.mark.parametrize("q_left, q_right", [(0.0, 0.0), (0.04, 0.04), (0.013, 0.031), (0.04, 0.0)])
def test_gripper_pad_faces_are_the_openings_apart(q_left, q_right):
    """Pad separation = left + right opening (no pad offset: the pads touch when closed),
    from the pad frames and, separately, from the pad collision boxes' corners."""
    plant, scene_graph, instance, diagram, context = _strict_plant(GRIPPER_URDF, weld="hand", scene=True)
    pc = plant.GetMyContextFromRoot(context)
    plant.GetJointByName("left_finger_joint").set_translation(pc, q_left)
    plant.GetJointByName("right_finger_joint").set_translation(pc, q_right)
    H = plant.GetFrameByName("palm")
    # the pads face each other across the approach axis z_H, at the TCP height (45 mm)
    np.testing.assert_allclose(plant.GetFrameByName("left_pad").CalcPose(pc, H).translation(),
                               [0, q_left, 0.045], atol=1e-12)
    np.testing.assert_allclose(plant.GetFrameByName("right_pad").CalcPose(pc, H).translation(),
                               [0, -q_right, 0.045], atol=1e-12)
    inspector = scene_graph.model_inspector()
    pads = {inspector.GetName(g).split("::")[-1]: (link, g) for link, g, _ in _geometries(plant, scene_graph, instance)}
    left = _box_corners_in(plant, pc, scene_graph, *pads["left_pad_collision"], H)
    right = _box_corners_in(plant, pc, scene_graph, *pads["right_pad_collision"], H)
    assert left[:, 1].min() - right[:, 1].max() == pytest.approx(q_left + q_right, abs=1e-12)
    # the gripping faces overlap fully when seen along y_H (they are opposite each other)
    np.testing.assert_allclose(np.sort(left[:, [0, 2]], axis=0), np.sort(right[:, [0, 2]], axis=0), atol=1e-12)
    if q_left + q_right == 0:  # closed: the pads touch, SceneGraph agrees
        query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
        d = query.ComputeSignedDistancePairClosestPoints(pads["left_pad_collision"][1], pads["right_pad_collision"][1])
        assert d.distance == pytest.approx(0.0, abs=1e-9)


def test_gripper_palm_frame_is_on_the_face_between_the_fingers():
    plant, scene_graph, instance, diagram, context = _strict_plant(GRIPPER_URDF, weld="hand", scene=True)
    pc = plant.GetMyContextFromRoot(context)
    H = plant.GetFrameByName("palm")
    for link, g, shape in _geometries(plant, scene_graph, instance):
        assert isinstance(shape, Box)
        corners = _box_corners_in(plant, pc, scene_graph, link, g, H)
        if link == "hand":  # the body lies behind the face z_H = 0, centred on H
            assert corners[:, 2].max() == pytest.approx(0.0, abs=1e-12)
            np.testing.assert_allclose(corners[:, :2].mean(axis=0), 0.0, atol=1e-12)
        else:  # the fingers stand on it, in front
            assert corners[:, 2].min() >= -1e-12
    # the TCP, between the fingertips, lies on the approach axis
    np.testing.assert_allclose(plant.GetFrameByName("tcp").CalcPose(pc, H).translation(), [0, 0, 0.045], atol=1e-12)


def test_gripper_description_loads():
    assert {"barrett", "gripper", "shadow"} <= set(shipped_hands())
    desc = load_hand_description("gripper")
    assert desc.palm.body == "hand" and desc.palm.frame == "palm"
    np.testing.assert_allclose(desc.palm.approach, [0, 0, 1])
    assert desc.preshape == ()
    assert {(c.joint, c.open, c.closed) for c in desc.closing} == {
        ("left_finger_joint", 0.04, 0.0), ("right_finger_joint", 0.04, 0.0)}
    assert set(desc.joint_types.values()) == {"prismatic"}
    assert desc.open_joints(()) == {"left_finger_joint": 0.04, "right_finger_joint": 0.04}


# =========================================================================== Shadow
@pytest.fixture(scope="module")
def mjcf():
    """gymnasium-robotics' assets folder and the MuJoCo model of its Shadow hand."""
    try:
        import mujoco

        source = _generator("make_shadow_urdf").source_dir()
    except ImportError as exc:  # fail, never skip: the Shadow model is checked against it
        pytest.fail(f"the Shadow hand tests need gymnasium-robotics and mujoco "
                    f"(pip install -e '.[test]'): {exc}")
    model = mujoco.MjModel.from_xml_path(str(source / "hand" / "reach.xml"))
    return source, model


@pytest.fixture(scope="module")
def shadow():
    return _strict_plant(SHADOW_URDF, weld="palm", scene=True)


def _mj_to_shadow(name: str) -> str:
    return _generator("make_shadow_urdf").shadow_joint_name(name)


def test_shadow_files_are_the_generators_output(mjcf):
    source, _ = mjcf
    import hashlib
    import re

    recorded = re.findall(r"^    (\S+)  sha256 ([0-9a-f]{64})$", SHADOW_URDF.read_text(), re.M)
    assert len(recorded) >= 5
    changed = [rel for rel, digest in recorded if hashlib.sha256((source / rel).read_bytes()).hexdigest() != digest]
    assert not changed, (f"gymnasium-robotics' Shadow assets {changed} differ from those models/shadow/ was "
                         "made from (see the URDF header); regenerate with models/make_shadow_urdf.py and review")
    files = _generator("make_shadow_urdf").convert(source)
    committed = sorted(str(p.relative_to(SHADOW_DIR)) for p in SHADOW_DIR.rglob("*") if p.is_file())
    assert committed == sorted(files)
    for rel, text in files.items():
        assert (SHADOW_DIR / rel).read_text() == text, f"models/shadow/{rel} differs: rerun models/make_shadow_urdf.py"


def test_shadow_is_small_and_carries_its_licence(mjcf):
    source, _ = mjcf
    total = sum(p.stat().st_size for p in SHADOW_DIR.rglob("*") if p.is_file())
    assert total < 5e6
    assert (SHADOW_DIR / "LICENSE.md").read_text() == (source / "LICENSE.md").read_text()
    assert "Apache License, Version 2.0" in SHADOW_URDF.read_text()


def test_shadow_parses_strictly_with_convex_collision_everywhere(shadow):
    plant, scene_graph, instance, _, _ = shadow
    movable = [j for j in _joints(plant, instance) if j.num_positions() == 1]
    assert all(isinstance(j, RevoluteJoint) for j in movable)
    assert len(movable) == 22 >= 16  # 24 of the real hand minus the two wrist joints
    shapes = _geometries(plant, scene_graph, instance)
    assert shapes and all(isinstance(s, Convex) for _, _, s in shapes)
    links_with_collision = {link for link, _, _ in shapes}
    meshless = {"thbase", "thhub"}  # massive but geometry-free links between two thumb joints
    assert links_with_collision == {plant.get_body(b).name() for b in plant.GetBodyIndices(instance)} - meshless


def test_shadow_collision_hulls_are_convex_and_contain_the_visual_meshes(shadow):
    import trimesh

    root = ET.parse(SHADOW_URDF).getroot()
    for link in root.iter("link"):
        hulls = [trimesh.load(SHADOW_DIR / c.find("geometry/mesh").get("filename"), force="mesh")
                 for c in link.findall("collision")]
        if not hulls:
            continue
        assert all(h.is_convex for h in hulls), link.get("name")
        for visual in link.findall("visual"):
            mesh = trimesh.load(SHADOW_DIR / visual.find("geometry/mesh").get("filename"), force="mesh")
            p = np.array([float(t) for t in visual.find("origin").get("xyz").split()])
            assert visual.find("origin").get("rpy") == "0 0 0"
            v = mesh.vertices + p
            # every visual vertex lies inside (or on) one of the link's hulls
            inside = np.zeros(len(v), bool)
            for h in hulls:
                normals, offsets = h.face_normals, np.einsum("ij,ij->i", h.face_normals, h.triangles[:, 0])
                inside |= np.all(v @ normals.T - offsets <= 2e-6, axis=1)
            assert inside.all(), link.get("name")


def _set_shadow_and_mujoco(plant, pc, model, data, rng=None):
    import mujoco

    data.qpos[:] = 0
    for j in range(model.njnt):
        name = model.joint(j).name
        if "WRJ" in name:
            continue  # the wrist joints are not in the URDF (held at 0 in MuJoCo)
        lo, hi = model.jnt_range[j]
        q = 0.0 if rng is None else rng.uniform(lo, hi)
        data.qpos[model.jnt_qposadr[j]] = q
        plant.GetJointByName(_mj_to_shadow(name)).set_angle(pc, q)
    mujoco.mj_kinematics(model, data)


def test_shadow_fingertips_match_mujoco_on_the_original_mjcf(mjcf, shadow):
    import mujoco

    _, model = mjcf
    plant, _, _, _, context = shadow
    pc = plant.GetMyContextFromRoot(context)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for trial in range(6):
        _set_shadow_and_mujoco(plant, pc, model, data, None if trial == 0 else rng)
        palm = model.body("robot0:palm").id
        R_WP, p_WP = data.xmat[palm].reshape(3, 3), data.xpos[palm]
        for tip in TIPS:
            p_P_mj = R_WP.T @ (data.site(f"robot0:S_{tip}").xpos - p_WP)
            p_P = plant.GetFrameByName(tip).CalcPoseInWorld(pc).translation()
            assert np.linalg.norm(p_P - p_P_mj) < 1e-3, (trial, tip)
            assert np.linalg.norm(p_P - p_P_mj) < 1e-9, (trial, tip)  # in fact exact


def test_shadow_masses_inertias_and_efforts_are_the_mjcfs(mjcf, shadow):
    _, model = mjcf
    plant, _, instance, _, context = shadow
    pc = plant.GetMyContextFromRoot(context)
    for b in plant.GetBodyIndices(instance):
        body = plant.get_body(b)
        mj = model.body(f"robot0:{body.name()}")
        M = body.CalcSpatialInertiaInBodyFrame(pc)  # about the link origin
        assert M.get_mass() == pytest.approx(mj.mass[0])
        np.testing.assert_allclose(M.get_com(), mj.ipos, atol=1e-12)
        # rotational inertia about the COM, from MuJoCo's principal moments and axes
        w, x, y, z = mj.iquat
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        I_com = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(I_com, R @ np.diag(mj.inertia) @ R.T, atol=1e-9)
    assert plant.CalcTotalMass(pc) == pytest.approx(0.611)
    limits = _urdf_limits(SHADOW_URDF)
    for a in range(model.nu):
        joint = _mj_to_shadow(model.joint(model.actuator_trnid[a, 0]).name)
        if "WRJ" in joint:
            continue
        assert limits[joint]["effort"] == pytest.approx(model.actuator_forcerange[a, 1])
        assert (limits[joint]["lower"], limits[joint]["upper"]) == pytest.approx(
            tuple(model.jnt_range[model.actuator_trnid[a, 0]]))
    for finger in ("FF", "MF", "RF", "LF"):  # J1 has no actuator: its tendon partner J2's limit
        assert limits[f"{finger}J1"]["effort"] == limits[f"{finger}J2"]["effort"]


@pytest.fixture(scope="module")
def shadow_desc():
    return load_hand_description("shadow")


def test_shadow_description_names_every_joint_and_link(shadow_desc, shadow):
    plant, _, instance, _, _ = shadow
    desc = shadow_desc
    named = ([j for p in desc.preshape for j in p.joints] + [c.joint for c in desc.closing]
             + [c.joint for c in desc.couplings])
    yaml_fixed = {"LFJ5", "THJ3"}
    assert sorted(named + sorted(yaml_fixed)) == sorted(desc.joint_names)  # each joint once, by name
    assert set(desc.fixed) == yaml_fixed
    assert len(desc.fingers) == 5
    links = {plant.get_body(b).name() for b in plant.GetBodyIndices(instance)}
    assert {v for vs in desc.fingers.values() for v in vs} == links - {"palm"}
    assert desc.palm.frame == "palm_H"


def test_shadow_couplings_are_the_mjcf_tendons(mjcf, shadow_desc):
    _, model = mjcf
    ratios = {}
    for t in range(model.ntendon):
        name = model.tendon(t).name
        if name.endswith("J1c"):  # T_FFJ1c: c0 * q(J0) + c1 * q(J1) held at 0
            adr = model.tendon_adr[t]
            (j0, c0), (j1, c1) = ((model.wrap_objid[adr + k], model.wrap_prm[adr + k]) for k in range(2))
            ratios[_mj_to_shadow(model.joint(j0).name)] = (_mj_to_shadow(model.joint(j1).name), -c1 / c0)
    assert len(ratios) == 4
    got = {c.joint: (c.follows, c.ratio) for c in shadow_desc.couplings}
    assert set(got) == set(ratios)
    for joint, (leader, ratio) in ratios.items():
        assert got[joint][0] == leader and got[joint][1] == pytest.approx(ratio, rel=1e-12)
        assert all(c.offset == 0.0 for c in shadow_desc.couplings)


def test_shadow_open_hand_overlaps_only_in_the_excluded_pairs(shadow, shadow_desc):
    """Over a grid of the preshape box, the open hand's penetrating link pairs are exactly
    the YAML's exclusions, and each of those overlaps at every preshape (by design)."""
    plant, scene_graph, _, diagram, context = shadow
    desc = shadow_desc
    exclude = set(desc.self_collision_exclude)
    grid = [np.linspace(p.lower, p.upper, 4) for p in desc.preshape]
    for s in itertools.product(*grid):
        overlaps = _overlapping_pairs(plant, scene_graph, diagram, context, desc.open_joints(s))
        assert set(overlaps) == exclude, (s, overlaps)


def test_shadow_palm_frame_faces_the_closing_fingers(shadow, shadow_desc):
    """z_H points out of the palm: the palm slab lies behind H's plane, the open fingers lie
    in it, and the closed fingertips are in front of it, toward +z_H."""
    import trimesh

    plant, _, _, _, context = shadow
    pc = plant.GetMyContextFromRoot(context)
    H = plant.GetFrameByName("palm_H")
    X_HP = plant.GetFrameByName("palm").CalcPose(pc, H)
    slab = trimesh.load(SHADOW_DIR / "meshes" / "palm_hull0.obj", force="mesh")
    z = (X_HP.rotation().matrix() @ slab.vertices.T).T[:, 2] + X_HP.translation()[2]
    assert z.max() == pytest.approx(0.0, abs=1e-6)
    desc = shadow_desc
    spread, rotation, abduction = 0.1, 0.0, 1.0
    q = desc.open_joints([spread, rotation, abduction])

    def tips(q):
        for name, value in q.items():
            plant.GetJointByName(name).set_angle(pc, value)
        return {t: plant.GetFrameByName(t).CalcPose(pc, H).translation() for t in TIPS}

    open_tips = tips(q)
    for t in TIPS[:4]:
        assert abs(open_tips[t][2]) < 0.02 and open_tips[t][1] > 0.1  # straight out along y_H
    for c in desc.closing:
        q[c.joint] = c.closed
    for c in desc.couplings:
        q[c.joint] = c.ratio * q[c.follows] + c.offset
    closed_tips = tips(q)
    for t in TIPS[:4]:  # the fingers curl toward +z_H, in front of the palm, and back toward it
        assert closed_tips[t][2] > open_tips[t][2] + 0.02, t
        assert closed_tips[t][1] < open_tips[t][1] - 0.05, t
    assert closed_tips["thtip"][2] > 0.02  # the opposed thumb closes in front of the palm
    # with the thumb opposed, closing brings its tip toward the fingers' side (+y_H, -x_H)
    assert closed_tips["thtip"][0] < open_tips["thtip"][0] - 0.02
    assert closed_tips["thtip"][1] > open_tips["thtip"][1]
