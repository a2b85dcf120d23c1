"""HandModel on the shipped hands: position maps, limits, the Barrett kinematics, levers, reach.

Expected Barrett fingertip positions come from an independent implementation of the BH8
manual's D-H table (Craig's modified convention) written here, not from the model; the lever
bounds and the reach are checked against the plant's forward kinematics.
"""

import importlib.util
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex, RevoluteJoint

from barrett_joints import posture as HandPosture
from drake_grasp.errors import InputError
from drake_grasp.hands.model import HandModel
from drake_grasp.paths import MODELS_DIR

BARRETT_URDF = MODELS_DIR / "barrett.urdf"
PROXIMAL_LIMIT, SPREAD_LIMIT = 0.8 * math.pi, math.pi
DISTAL_LOWER_LIMIT = math.pi / 4
DISTAL_UPPER_LIMIT = PROXIMAL_LIMIT / 3 + math.pi / 4
FINGER_NAMES = ("finger1", "finger2", "finger3")

# Published BH8-280 dimensions [m] (manual, D-H link parameters for fingers).
AW, A1, A2, A3, D3, DW = 0.025, 0.050, 0.070, 0.050, 0.0095, 0.084
R_J = {"finger1": (-1, 1), "finger2": (1, 1), "finger3": (0, -1)}


def dh(a, alpha, d, theta):
    """Craig's modified D-H transform RotX(alpha) TransX(a) RotZ(theta) TransZ(d), 4x4."""
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([
        [ct, -st, 0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0, 0, 0, 1],
    ])


def dh_fingertip_H(finger, spread, proximal, distal):
    """Fingertip position in the palm frame H (= wrist frame W shifted up by Dw) [m]."""
    r, j = R_J[finger]
    T = (dh(r * AW, 0, DW, r * spread - j * math.pi / 2) @ dh(A1, math.pi / 2, 0, proximal)
         @ dh(A2, 0, 0, distal) @ dh(A3, -math.pi / 2, D3, 0))
    return T[:3, 3] - np.array([0, 0, DW])


@pytest.fixture(scope="module")
def hand():
    plant = MultibodyPlant(0.0)
    h = HandModel.add_to(plant, "barrett")
    plant.Finalize()
    return h, plant.CreateDefaultContext()


def tips(h, ctx):
    return {f: h.plant.GetFrameByName(f"{f}_tip", h.model_instance).CalcPoseInWorld(ctx).translation()
            for f in FINGER_NAMES}


def test_urdf_is_the_generators_output():
    spec = importlib.util.spec_from_file_location("make_barrett_urdf", MODELS_DIR / "make_barrett_urdf.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert BARRETT_URDF.read_text() == module.make_urdf()


def test_urdf_parses_strictly_with_expected_joints_and_limits():
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.SetStrictParsing()  # any warning becomes an error
    (instance,) = parser.AddModels(str(BARRETT_URDF))
    plant.Finalize()
    joints = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())]
    revolute = {j.name(): j for j in joints if isinstance(j, RevoluteJoint)}
    assert len(revolute) == 8  # 2 spread + 3 proximal + 3 distal
    assert plant.num_positions() == 7 + 8  # floating palm + joints
    assert plant.GetBodyByName("palm", instance).is_floating_base_body()
    for name, joint in revolute.items():
        lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if "spread" in name:
            assert (lo, hi) == pytest.approx((0.0, math.pi))
        elif "proximal" in name:
            assert (lo, hi) == pytest.approx((0.0, 0.8 * math.pi))
        else:
            assert (lo, hi) == pytest.approx((math.pi / 4, 0.8 * math.pi / 3 + math.pi / 4))
    assert plant.num_constraints() == 0  # no <mimic>: the distal joints stay free DOF


@pytest.mark.parametrize("spread,proximal", [(0.0, (0, 0, 0)), (0.7, (0.2, 1.1, 2.0)),
                                             (math.pi, (2.5, 0.0, 1.3))])
def test_plant_positions_apply_coupling_and_spread(hand, spread, proximal):
    h, ctx = hand
    h.set(h.plant, ctx, RigidTransform(), HandPosture(spread, proximal))
    plant, inst = h.plant, h.model_instance
    angle = lambda name: plant.GetJointByName(name, inst).get_angle(ctx)  # noqa: E731
    assert angle("finger1_spread_joint") == pytest.approx(spread)
    assert angle("finger2_spread_joint") == pytest.approx(spread)
    for i, f in enumerate(h.finger_names):
        assert angle(f"{f}_proximal_joint") == pytest.approx(proximal[i])
        assert angle(f"{f}_distal_joint") == pytest.approx(proximal[i] / 3 + math.pi / 4)
    np.testing.assert_allclose(h.joints(ctx), h.check_joints(HandPosture(spread, proximal)), atol=1e-15)


@pytest.mark.parametrize("spread,proximal", [
    (0.0, (0.0, 0.0, 0.0)),  # the paper's open starting posture
    (0.0, (0.8 * math.pi,) * 3),  # fully closed
    (math.pi / 3, (1.0, 1.5, 0.4)),
    (math.pi, (0.3, 2.0, 2.4)),
])
def test_fingertips_match_published_dh_table(hand, spread, proximal):
    h, ctx = hand
    h.set(h.plant, ctx, RigidTransform(), HandPosture(spread, proximal))
    for i, (finger, p) in enumerate(tips(h, ctx).items()):
        expected = dh_fingertip_H(finger, spread, proximal[i], proximal[i] / 3 + math.pi / 4)
        assert np.linalg.norm(p - expected) < 2e-3, finger
        np.testing.assert_allclose(p, expected, atol=1e-9)


def test_open_fingertip_of_finger3_by_hand_geometry(hand):
    """At θ = 0 finger 3 lies on +y_H: 50 + 70 mm straight, then the 50 mm distal link bent 45°
    toward +z_H, and the 9.5 mm offset perpendicular to it on the palmar side."""
    h, ctx = hand
    h.set(h.plant, ctx, RigidTransform(), HandPosture())
    c = s = math.sqrt(0.5)
    expected = np.array([0.0, A1 + A2 + A3 * c - D3 * s, A3 * s + D3 * c])
    np.testing.assert_allclose(tips(h, ctx)["finger3"], expected, atol=1e-9)


def test_spread_conventions(hand):
    h, ctx = hand
    h.set(h.plant, ctx, RigidTransform(), HandPosture(0.0))
    t = tips(h, ctx)
    # spread 0: fingers 1 and 2 side by side on -y, opposite finger 3 on +y (pinch opposed)
    assert t["finger1"][1] < -0.1 and t["finger2"][1] < -0.1 and t["finger3"][1] > 0.1
    assert t["finger1"][0] == pytest.approx(-AW) and t["finger2"][0] == pytest.approx(AW)
    h.set(h.plant, ctx, RigidTransform(), HandPosture(math.pi / 2))
    t = tips(h, ctx)
    assert t["finger1"][0] < -0.1 and t["finger2"][0] > 0.1  # opposite each other along x


@pytest.mark.parametrize("spread", [0.0, 0.4, 1.3, math.pi])
def test_fingers_1_2_mirror_about_x_equals_zero(hand, spread):
    h, ctx = hand
    h.set(h.plant, ctx, RigidTransform(), HandPosture(spread, (0.9, 0.9, 0.1)))
    t = tips(h, ctx)
    np.testing.assert_allclose(t["finger1"] * (-1, 1, 1), t["finger2"], atol=1e-12)


def test_closing_moves_fingertips_toward_the_object_side(hand):
    h, ctx = hand
    h.set(h.plant, ctx, RigidTransform(), HandPosture(0.0, (0.0, 0.0, 0.0)))
    open_ = tips(h, ctx)
    h.set(h.plant, ctx, RigidTransform(), HandPosture(0.0, (1.2, 1.2, 1.2)))
    closed = tips(h, ctx)
    for f in h.finger_names:
        assert closed[f][2] > open_[f][2] + 0.03  # toward +z_H
        assert np.hypot(*closed[f][:2]) < np.hypot(*open_[f][:2])  # toward the palm axis


def test_palm_pose_moves_the_whole_hand_rigidly(hand):
    h, ctx = hand
    posture = HandPosture(0.5, (0.4, 0.9, 1.4))
    h.set(h.plant, ctx, RigidTransform(), posture)
    t_H = tips(h, ctx)
    X_OH = RigidTransform(RollPitchYaw(0.3, -1.1, 2.0), [0.1, -0.2, 0.05])
    h.set(h.plant, ctx, X_OH, posture)
    for f, p in tips(h, ctx).items():
        np.testing.assert_allclose(p, X_OH @ t_H[f], atol=1e-12)
    h.set(h.plant, ctx, X_OH.GetAsMatrix4(), posture)  # a 4x4 matrix works the same way
    for f, p in tips(h, ctx).items():
        np.testing.assert_allclose(p, X_OH @ t_H[f], atol=1e-12)
    np.testing.assert_allclose(h.pose(ctx).GetAsMatrix4(), X_OH.GetAsMatrix4(), atol=1e-12)


@pytest.mark.parametrize("R", [RotationMatrix.MakeZRotation(math.pi), RotationMatrix.MakeXRotation(math.pi),
                               RotationMatrix(RollPitchYaw(math.pi, 0.2, -math.pi / 2))])
def test_quaternion_of_4x4_near_180_degrees(hand, R):
    h, _ = hand
    X = RigidTransform(R, [0.0, 0.0, 0.1])
    q_rt = h.positions(X, h.check_joints(HandPosture()))
    q_m = h.positions(X.GetAsMatrix4(), h.check_joints(HandPosture()))
    s = h.quat_slots
    assert abs(abs(np.dot(q_rt[s], q_m[s])) - 1) < 1e-12  # same rotation (q ~ -q)
    np.testing.assert_allclose(np.delete(q_rt, s), np.delete(q_m, s))


def test_bad_pose_raises(hand):
    h, ctx = hand
    M = np.eye(4)
    M[0, 0] = 2.0
    with pytest.raises(InputError):
        h.set(h.plant, ctx, M, HandPosture())
    M = np.diag([1.0, 1.0, -1.0, 1.0])  # a reflection
    with pytest.raises(InputError):
        h.positions(M, h.check_joints(HandPosture()))
    with pytest.raises(InputError):
        h.positions(np.eye(3), h.check_joints(HandPosture()))


def test_names_and_finger_of(hand):
    h, _ = hand
    assert h.finger_names == ("finger1", "finger2", "finger3")
    bodies = {h.plant.get_body(b).name() for b in h.plant.GetBodyIndices(h.model_instance)}
    assert bodies == set(h.link_names) and h.link_names[0] == "palm"
    assert h.finger_of("palm") is None
    assert h.finger_of("finger2_distal") == "finger2"
    assert h.finger_of("barrett::finger3_proximal") == "finger3"
    assert h.finger_of(h.body("finger1_knuckle")) == "finger1"
    assert h.finger_of("finger9_distal") is None
    for j in h.joint_names:
        h.plant.GetJointByName(j, h.model_instance)  # exists


def test_add_to_rejects_finalized_plant_and_duplicate_name():
    plant = MultibodyPlant(0.0)
    HandModel.add_to(plant, "barrett")
    with pytest.raises(InputError):
        HandModel.add_to(plant, "barrett")
    other = HandModel.add_to(plant, "barrett", name="left")
    assert plant.GetModelInstanceName(other.model_instance) == "left"
    plant.Finalize()
    with pytest.raises(InputError):
        HandModel.add_to(plant, "barrett", name="right")




@pytest.mark.parametrize("kwargs", [
    dict(finger1_spread_joint=-0.1), dict(finger1_proximal_joint=2.6), dict(finger3_distal_joint=0.5),
    dict(finger2_proximal_joint=float("nan")), dict(thumb=0.1),
])
def test_joint_limits_raise_input_error(hand, kwargs):
    h, _ = hand
    with pytest.raises(InputError):
        h.check_joints(kwargs)


def test_limits_are_the_plant_s_and_the_paper_s(hand):
    h, _ = hand
    lo, hi = h.plant.GetPositionLowerLimits(), h.plant.GetPositionUpperLimits()
    np.testing.assert_allclose(lo[h.joint_slots], h.lower)
    np.testing.assert_allclose(hi[h.joint_slots], h.upper)
    limits = dict(zip(h.joint_names, zip(h.lower, h.upper)))
    assert limits["finger1_spread_joint"] == pytest.approx((0.0, SPREAD_LIMIT))
    assert limits["finger2_proximal_joint"] == pytest.approx((0.0, PROXIMAL_LIMIT))
    assert limits["finger3_distal_joint"] == pytest.approx((DISTAL_LOWER_LIMIT, DISTAL_UPPER_LIMIT))
    # the open hand: proximal 0, distal coupled at π/4 (eq. 23), spread as given
    q = h.joint_dict(h.open_joints([0.7]))
    assert q["finger1_spread_joint"] == q["finger2_spread_joint"] == 0.7
    assert q["finger3_proximal_joint"] == 0.0 and q["finger3_distal_joint"] == pytest.approx(math.pi / 4)
    with pytest.raises(InputError, match="preshape"):
        h.open_joints([3.5])


# ------------------------------------------------------------------ every shipped hand


def scene_of(name):
    from drake_grasp.objects import load_object
    from drake_grasp.scene import GraspScene

    return GraspScene(load_object("cube"), hand=name)


@pytest.fixture(scope="module", params=["barrett", "gripper", "shadow"])
def any_scene(request):
    return scene_of(request.param)


def link_points_world(scene, link):
    kin = scene.kinematics
    pts, pad = kin.link_points[link]
    X = scene.plant.EvalBodyPoseInWorld(scene.plant_context, scene.hand.body(link))
    return X.multiply(pts.T).T, pad


def test_reach_contains_every_collision_geometry_of_the_open_hand(any_scene):
    """Every collision shape's points (box corners, hull vertices, sphere/capsule centres plus
    radius) of the open hand, at random and extreme preshapes, lie within the reach of H."""
    scene = any_scene
    hand, kin = scene.hand, scene.kinematics
    rng = np.random.default_rng(0)
    lo, hi = hand.preshape_lower, hand.preshape_upper
    samples = [lo, hi] + [lo + rng.random(len(lo)) * (hi - lo) for _ in range(40)]
    worst = 0.0
    for s in samples:
        scene.set_configuration(np.eye(4), hand.open_joints(s))
        o_H = hand.pose(scene.plant_context).translation()
        for link in kin.link_points:
            p, pad = link_points_world(scene, link)
            worst = max(worst, float(np.linalg.norm(p - o_H, axis=1).max()) + pad)
    assert worst <= kin.reach
    assert kin.reach <= worst + 0.01  # and it is not loose by more than a centimetre


def test_lever_bounds_hold_for_the_plant_kinematics(any_scene):
    """|Δp| ≤ ρ_jℓ(q)·|Δq_j| for every collision point of every link a closing joint moves, when
    joint j moves toward closed from random configurations (the bounds' contract)."""
    scene = any_scene
    hand, kin = scene.hand, scene.kinematics
    rng = np.random.default_rng(1)
    drives = list(hand.drives)
    joints = [(d.joint, d.direction) for d in drives] + [
        (f.joint, f.direction) for d in drives for f in d.followers]
    checked = 0
    for _ in range(12):
        q = hand.open_joints(hand.preshape_lower + rng.random(len(hand.preshape_lower))
                             * (hand.preshape_upper - hand.preshape_lower))
        for d in drives:  # a random point of the closing
            q[d.joint] = d.open + rng.random() * (d.closed - d.open)
            for f in d.followers:
                q[f.joint] = np.clip(f.ratio * q[d.joint] + f.offset, hand.lower[f.joint], hand.upper[f.joint])
        for j, direction in joints:
            dq = direction * rng.uniform(1e-3, 0.05)
            q2 = q.copy()
            q2[j] = np.clip(q[j] + dq, hand.lower[j], hand.upper[j])
            step = abs(q2[j] - q[j])
            for link in kin.moved_by(j):
                scene.set_configuration(np.eye(4), q)
                a, _ = link_points_world(scene, link)
                scene.set_configuration(np.eye(4), q2)
                b, _ = link_points_world(scene, link)
                assert np.linalg.norm(b - a, axis=1).max() <= kin.lever(j, link).at(q) * step + 1e-12
                checked += 1
    assert checked > 20


def test_offset_palm_frame_places_H_not_the_body():
    """The Shadow palm frame H is offset from its palm body: X_OH places H exactly."""
    scene = scene_of("shadow")
    hand = scene.hand
    X_OH = RigidTransform(RollPitchYaw(0.3, -0.4, 1.0), [0.1, 0.2, -0.3])
    scene.set_configuration(X_OH, hand.open_joints(hand.preshape_lower))
    np.testing.assert_allclose(hand.pose(scene.plant_context).GetAsMatrix4(), X_OH.GetAsMatrix4(), atol=1e-12)
    X_OB = scene.plant.EvalBodyPoseInWorld(scene.plant_context, hand.palm_body)
    assert np.linalg.norm(X_OB.translation() - X_OH.translation()) > 1e-3  # really offset


def test_check_preshape_remembers_the_last_values_without_aliasing_or_hiding_errors(any_scene):
    hand = any_scene.hand
    lo, hi = hand.preshape_lower, hand.preshape_upper
    s = 0.5 * (lo + hi)
    first = hand.check_preshape(s.copy())
    first += 1.0  # the caller's copy: the remembered values must not change
    again = hand.check_preshape(s.copy())
    assert again.tolist() == s.tolist()
    with pytest.raises(InputError, match="finite"):
        hand.check_preshape(np.full(len(lo) + 1, 0.0))
    if len(lo):  # a hand without preshape values has no range to leave
        with pytest.raises(InputError, match="outside its range"):
            hand.check_preshape(hi + 1.0)
        with pytest.raises(InputError, match="finite"):
            hand.check_preshape(np.full(len(lo), np.nan))
    assert hand.check_preshape(s.copy()).tolist() == s.tolist()


def test_a_breakaway_follower_closes_from_its_open_position_toward_closed():
    from drake_grasp.hands.model import Follower

    # leader opens at 1.0: the follower opens at 1·1.0 − 0.5 = 0.5 and closes alone toward 0.0,
    # i.e. downward, although 0.0 lies above its offset −0.5
    f = Follower(0, 1.0, -0.5, True, 0.0, 0.5)
    assert f.direction == -1.0
    assert Follower(0, 1.0, -0.5, True, 0.9, 0.5).direction == 1.0
