"""The Barrett hand model and its API: URDF, joints, limits, coupling, forward kinematics.

Expected fingertip positions come from an independent implementation of the BH8 manual's
D-H table (Craig's modified convention) written here, not from drake_grasp.hand.
"""

import importlib.util
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex, RevoluteJoint

from drake_grasp.errors import InputError
from drake_grasp.hand import (
    DISTAL_LOWER_LIMIT,
    DISTAL_UPPER_LIMIT,
    PROXIMAL_LIMIT,
    SPREAD_LIMIT,
    BarrettHand,
    HandPosture,
    coupled_distal,
)
from drake_grasp.paths import BARRETT_URDF, MODELS_DIR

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
    h = BarrettHand.add_to(plant)
    plant.Finalize()
    return h, plant.CreateDefaultContext()


def tips(h, ctx):
    return {f: h.fingertip_frame(f).CalcPoseInWorld(ctx).translation() for f in h.finger_names}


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


def test_limits_constants_match_paper():
    assert PROXIMAL_LIMIT == pytest.approx(0.8 * math.pi)
    assert SPREAD_LIMIT == pytest.approx(math.pi)
    assert DISTAL_LOWER_LIMIT == pytest.approx(math.pi / 4)
    assert DISTAL_UPPER_LIMIT == pytest.approx(PROXIMAL_LIMIT / 3 + math.pi / 4)


def test_coupled_distal_vectorized():
    p = np.array([[0.0, 0.3], [1.2, 0.8 * math.pi]])
    np.testing.assert_allclose(coupled_distal(p), p / 3 + math.pi / 4)
    assert coupled_distal(0.0) == pytest.approx(math.pi / 4)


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
    assert h.posture(ctx) == HandPosture(spread, proximal)


def test_explicit_distal_is_kept_for_breakaway(hand):
    h, ctx = hand
    posture = HandPosture(0.2, (0.5, 0.5, 0.5), distal=(1.0, DISTAL_UPPER_LIMIT, 0.9))
    assert not posture.is_coupled
    h.set(h.plant, ctx, RigidTransform(), posture)
    np.testing.assert_allclose(h.posture(ctx).distal, (1.0, DISTAL_UPPER_LIMIT, 0.9))
    assert posture.coupled().is_coupled


@pytest.mark.parametrize("kwargs", [
    dict(spread=-0.1), dict(spread=math.pi + 0.01), dict(spread=float("nan")),
    dict(proximal=(0, 0, 2.6)), dict(proximal=(-0.01, 0, 0)), dict(proximal=(0, 0)),
    dict(proximal=(0, np.nan, 0)), dict(distal=(0.5, 1, 1)), dict(distal=(1, 1, 1.7)),
])
def test_posture_limits_raise_input_error(kwargs):
    with pytest.raises(InputError):
        HandPosture(**kwargs)


def test_posture_clipped_and_tolerance():
    p = HandPosture.clipped(4.0, (-1, 1, 9), distal=(0, 1, 9))
    assert p.spread == SPREAD_LIMIT
    np.testing.assert_allclose(p.proximal, (0, 1, PROXIMAL_LIMIT))
    np.testing.assert_allclose(p.distal, (DISTAL_LOWER_LIMIT, 1, DISTAL_UPPER_LIMIT))
    snapped = HandPosture(SPREAD_LIMIT + 1e-12, (PROXIMAL_LIMIT + 1e-12,) * 3)
    assert snapped.spread == SPREAD_LIMIT and snapped.proximal.max() == PROXIMAL_LIMIT
    with pytest.raises(ValueError):  # read-only arrays
        p.proximal[0] = 0.3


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
    q_rt = h.positions(X, HandPosture())
    q_m = h.positions(X.GetAsMatrix4(), HandPosture())
    s = h.position_slots["quat"]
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
        h.positions(M, HandPosture())
    with pytest.raises(InputError):
        h.positions(np.eye(3), HandPosture())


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
    BarrettHand.add_to(plant)
    with pytest.raises(InputError):
        BarrettHand.add_to(plant)
    other = BarrettHand.add_to(plant, "left")
    assert plant.GetModelInstanceName(other.model_instance) == "left"
    plant.Finalize()
    with pytest.raises(InputError):
        BarrettHand.add_to(plant, "right")


def test_hand_exposes_limits_equal_to_the_plant(hand):
    h, _ = hand
    lo, hi = h.plant.GetPositionLowerLimits(), h.plant.GetPositionUpperLimits()
    s = h.position_slots
    np.testing.assert_allclose(hi[s["spread"]], h.spread_limit)
    np.testing.assert_allclose(hi[s["proximal"]], h.proximal_limit)
    np.testing.assert_allclose(lo[s["distal"]], h.distal_lower_limit)
    np.testing.assert_allclose(hi[s["distal"]], h.distal_upper_limit)
    assert h.distal_upper_limit == pytest.approx(coupled_distal(h.proximal_limit))
