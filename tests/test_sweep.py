"""The compiled closing (drake_grasp.grasping.sweep) against the SceneGraph closing.

The two run the same motion rules on the same convex shapes; the compiled loop's distances are
exact where the SceneGraph closing may stop at a lower bound, so stopping configurations agree
within the step tolerance, not to the bit. The references here are SceneGraph's own queries
and the plant's kinematics.
"""

import dataclasses

import numpy as np
import pytest

from drake_grasp.grasping import GraspSimulator, SimulationConfig
from drake_grasp.grasping.sweep import _fk
from drake_grasp.objects import load_object, load_scene
from drake_grasp.posture import posture_bounds
from drake_grasp.scene import GraspScene

CFG = SimulationConfig()


def _pair(obj, hand, scene_name=None):
    if scene_name:
        scene = GraspScene(*load_scene(scene_name), hand=hand)
    else:
        scene = GraspScene(load_object(obj), hand=hand)
    compiled = GraspSimulator(scene, CFG)
    reference = GraspSimulator(scene, dataclasses.replace(CFG, sweep="scenegraph"))
    assert compiled.closer.sweep is not None, compiled.closer.sweep
    assert reference.closer.sweep is None
    return compiled, reference


def _starts(sim, n, seed):
    """(X_OH at the first contact, preshape) of n random starting postures that reach the object."""
    hand = sim.hand
    lower, upper = posture_bounds(sim.radius, hand.preshape_lower, hand.preshape_upper)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        X, pre = sim.start_pose(lower + rng.random(len(lower)) * (upper - lower))
        app = sim.approach(X, pre)
        if not app.missed:
            for k in range(3):  # the first closings of the back-off loop
                Xk = app.X_OH.copy()
                Xk[:3, 3] -= k * CFG.d_back * (Xk[:3, :3] @ sim.approach_axis)
                out.append((Xk, pre))
    return out[:n]


@pytest.mark.parametrize("hand, obj", [("barrett", "cube"), ("barrett", "mug"), ("gripper", "cylinder"),
                                       ("shadow", "sphere")])
def test_forward_kinematics_matches_the_plant(hand, obj):
    sim, _ = _pair(obj, hand)
    sweep, scene = sim.closer.sweep, sim.scene
    rng = np.random.default_rng(0)
    plant, ctx = scene.plant, scene.plant_context
    nb = len(sweep.bodies)
    R, p = np.empty((nb + 1, 3, 3)), np.empty((nb + 1, 3))
    for _ in range(5):
        q = scene.hand.lower + rng.random(scene.hand.num_joints) * (scene.hand.upper - scene.hand.lower)
        X = np.eye(4)
        Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        X[:3, :3] = Q * np.sign(np.linalg.det(Q))
        X[:3, 3] = rng.normal(size=3)
        scene.set_configuration(X, q)
        X_WP = scene.hand.palm_body_pose(X)
        _fk(q, X_WP, *sweep._fk, R, p, np.arange(nb))
        for b, name in enumerate(sweep.bodies):
            ref = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(name, scene.hand.model_instance)).GetAsMatrix4()
            np.testing.assert_allclose(R[b + 1], ref[:3, :3], atol=1e-12)
            np.testing.assert_allclose(p[b + 1], ref[:3, 3], atol=1e-12)


@pytest.mark.parametrize("hand, obj, env", [("barrett", "cube", None), ("barrett", "mug", None),
                                            ("barrett", "glass", "glass with obstacles"),
                                            ("barrett", "horse", "horse on table"),
                                            ("gripper", "cylinder", None), ("shadow", "sphere", None)])
def test_compiled_closing_follows_the_scenegraph_closing(hand, obj, env):
    """Where the fingers end apart from each other, the same stops and touched links on nearly
    every closing and the same joints to 1e-3 on most (elsewhere the hands stop within the
    tolerance band of each other: the compiled loop's distances are exact, the SceneGraph
    closing's are sometimes bounds). Where fingers end at each other (the closing redone with
    hand pairs), which finger reaches which first is a race the two may decide differently:
    there, both hands must be free of interpenetration. Always: the same driven joints stop,
    every driven link is clear of the object and the environment by SceneGraph's own distance,
    and every contact is within the tolerance."""
    compiled, reference = _pair(obj, hand, env)
    starts = _starts(compiled, 18 if hand == "shadow" else 30, seed=1)
    apart = same_stops = same_touched = same_joints = 0
    scene, engine = compiled.scene, compiled.engine
    query = scene.query_object()
    tol = CFG.contact_tolerance
    for X, pre in starts:
        a, b = compiled.close(X, pre), reference.close(X, pre)
        assert set(a.stops) == set(b.stops)
        touching = False
        for closed in (a, b):
            scene.set_configuration(X, closed.joints)
            engine.use(query)
            hand_gaps = [v for _, _, v in engine.self_distances()]
            assert min(hand_gaps, default=1.0) >= -1e-6
            touching |= min(hand_gaps, default=1.0) <= tol
        scene.set_configuration(X, a.joints)
        for h in compiled.closer.moving_geoms:  # clear of everything fixed, by SceneGraph
            for gid in engine.fixed_ids:
                assert query.ComputeSignedDistancePairClosestPoints(engine.geoms[h], gid).distance >= -1e-6
        assert all(c.distance <= tol + 1e-12 for c in a.contacts)
        if not touching:
            apart += 1
            same_stops += a.stops == b.stops
            same_touched += a.touched == b.touched
            same_joints += np.abs(a.joints - b.joints).max() <= 1e-3
    assert apart >= 0.3 * len(starts), apart
    assert same_stops >= 0.9 * apart, (same_stops, apart)
    assert same_touched >= 0.9 * apart, (same_touched, apart)
    assert same_joints >= 0.6 * apart, (same_joints, apart)


def test_a_hand_with_a_cylinder_finger_closes_on_scenegraph(tmp_path):
    """The compiled loop represents shapes exactly or not at all: a driven Cylinder link sends
    the hand to the SceneGraph closing, and it still closes."""
    from drake_grasp.paths import MODELS_DIR

    urdf = (MODELS_DIR / "barrett.urdf").read_text()
    head, box, tail = urdf.partition('<box size="0.05 0.023 0.02"/>')
    assert box
    (tmp_path / "barrett.urdf").write_text(head + '<cylinder radius="0.01" length="0.05"/>' + tail)
    yaml = (MODELS_DIR / "barrett.yaml").read_text().replace("barrett.urdf", str(tmp_path / "barrett.urdf"))
    (tmp_path / "hand.yaml").write_text(yaml)
    sim = GraspSimulator(GraspScene(load_object("cube"), hand=str(tmp_path / "hand.yaml")), CFG)
    assert sim.closer.sweep is None
    (X, pre), = _starts(sim, 1, seed=0)
    assert sim.close(X, pre).stops


@pytest.mark.parametrize("hand", ["barrett", "gripper", "shadow"])
def test_open_hand_pairs_match_the_distance_engine(hand):
    """The kernel's choice of the hand pairs a closing checks (Sweep.open_pairs) is
    DistanceEngine.open_hand's, on random preshapes: pairs no closing brings together, pairs
    whose swept regions are disjoint, pairs overlapping in the open hand are left out."""
    sim = GraspSimulator(GraspScene(load_object("cube"), hand=hand), CFG)
    engine, model = sim.engine, sim.hand
    rng = np.random.default_rng(0)
    X = np.eye(4)
    X[:3, 3] = [0.0, 0.0, 1.0]
    for t in range(25):
        s = model.preshape_lower + rng.random(len(model.preshape_lower)) * (model.preshape_upper - model.preshape_lower)
        q0 = model.open_joints(s)
        sim.scene.set_positions(sim.open_positions(X, q0))
        engine.use(sim.query_all)
        engine.sphere_gaps(range(len(engine.geoms)))
        engine.open_hand(("test", t))
        reference = np.ones(len(engine.self_pairs), dtype=bool)
        reference[list(engine.pair_off)] = False
        active, unsure = sim.closer.sweep.open_pairs(q0, model.palm_body_pose(X))
        assert not unsure  # every shipped hand's closing links are represented exactly
        np.testing.assert_array_equal(active, reference)
