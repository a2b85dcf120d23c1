"""Algorithm 2 for hands other than the paper's: the parallel gripper (prismatic joints), the
Shadow hand (meshes, series closing joints, an offset palm frame), hand self-collision, and a
hand that is not shipped. Expected values come from the cube's geometry and SceneGraph's exact
distances, not from the simulator."""

import math
import shutil

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from drake_grasp.grasping import GraspSimulator, SimulationConfig
from drake_grasp.objects import closest_on_mesh, load_object
from drake_grasp.paths import MODELS_DIR
from drake_grasp.posture import posture_bounds
from drake_grasp.scene import GraspScene

CFG = SimulationConfig()
TOL = CFG.approach_tolerance


def down_onto(height, roll=0.0):
    """X_OH with z_H pointing down (-z_O) and the palm origin `height` above O."""
    R = RotationMatrix.MakeXRotation(np.pi).multiply(RotationMatrix.MakeZRotation(roll))
    return RigidTransform(R, [0.0, 0.0, height]).GetAsMatrix4()


def self_distances(sim, X_OH, joints):
    sim.scene.set_configuration(X_OH, joints)
    sim.engine.use(sim.scene.query_object())
    return sim.engine.self_distances()


@pytest.fixture(scope="module")
def gripper_cube():
    return GraspSimulator(GraspScene(load_object("cube"), hand="gripper"), CFG)


@pytest.mark.parametrize("roll", [0.0, np.pi / 2, 0.3])
def test_gripper_closes_on_the_cube_with_both_pads_on_opposite_faces(gripper_cube, roll):
    """Face-on from above: the palm stops on the top face, then both prismatic fingers close
    until their pads are within the tolerance of two opposite faces (50 mm apart)."""
    sim = gripper_cube
    app = sim.approach(down_onto(0.3, roll), [])
    assert not app.missed
    closed = sim.close(app.X_OH, [])
    assert closed.stops == {"left_finger_joint": "contact", "right_finger_joint": "contact"}
    scene = sim.scene
    scene.set_configuration(app.X_OH, closed.joints)
    for link in ("left_finger", "right_finger"):
        assert -1e-9 <= scene.link_object_distance(link) <= TOL
    pads = [c for c in closed.contacts if c.link in ("left_finger", "right_finger")]
    assert {c.link for c in pads} == {"left_finger", "right_finger"}
    n = {c.link: c.n_OC for c in pads}
    assert n["left_finger"] @ n["right_finger"] == pytest.approx(-1.0, abs=1e-6)  # opposite faces
    for c in pads:  # on a side face, normal = minus that face's outward normal
        assert abs(c.n_OC[2]) < 1e-6 and np.max(np.abs(c.p_OC[:2])) == pytest.approx(0.025, abs=1e-6)
    q = scene.hand.joint_dict(closed.joints)
    # symmetric: each jaw travelled the same distance to its face (within the step tolerance),
    # and the pads closed from 40 mm to about half the cube's width plus the pad offset
    assert q["left_finger_joint"] == pytest.approx(q["right_finger_joint"], abs=2 * TOL)
    assert 0.0 < q["left_finger_joint"] < 0.04


def test_gripper_fingers_stop_at_each_other_in_free_space(gripper_cube):
    """Nothing between the jaws: they close until the pads meet (hand self-collision), never
    through each other; without self-collision they run to their closed position."""
    sim = gripper_cube
    X = down_onto(1.0)  # far above the cube
    closed = sim.close(X, [])
    d = {(a, b): v for a, b, v in self_distances(sim, X, closed.joints)}
    assert min(d.values()) >= -1e-6
    assert min(v for (a, b), v in d.items() if {a, b} == {"left_finger", "right_finger"}) <= TOL
    assert set(closed.touched) == {"left_finger", "right_finger"}
    free = GraspSimulator(sim.scene, SimulationConfig(self_collision=False)).close(X, [])
    assert free.stops == {"left_finger_joint": "limit", "right_finger_joint": "limit"}
    np.testing.assert_array_equal(free.joints[sim.hand.joint_slots.argsort()], [0.0, 0.0][:len(free.joints)])


def test_barrett_fingers_meet_instead_of_passing_through_each_other():
    """Spread π/2 in free space: fingers 1 and 2 close toward each other (and finger 3 curls
    between them). With self-collision their distal links stop at another finger and no pair
    interpenetrates; without, fingers 1 and 2's distal links overlap."""
    sim = GraspSimulator(GraspScene(load_object("cube")), CFG)
    X = down_onto(1.0)
    closed = sim.close(X, [np.pi / 2])
    dist = self_distances(sim, X, closed.joints)
    assert min(v for _, _, v in dist) >= -1e-6
    assert {"finger1_distal", "finger2_distal"} <= set(closed.touched)
    for link in ("finger1_distal", "finger2_distal"):  # each stopped at another finger's link
        assert min(v for a, b, v in dist if link in (a, b) and a[:7] != b[:7]) <= TOL
    free = GraspSimulator(sim.scene, SimulationConfig(self_collision=False)).close(X, [np.pi / 2])
    overlap = min(v for a, b, v in self_distances(sim, X, free.joints)
                  if {a, b} == {"finger1_distal", "finger2_distal"})
    assert overlap < -0.005  # the old behaviour: 5+ mm deep


@pytest.fixture(scope="module")
def shadow_mug():
    return GraspSimulator(GraspScene(load_object("mug"), hand="shadow"), CFG)


def test_shadow_grasps_keep_contacts_on_the_mesh_and_links_apart(shadow_mug):
    sim = shadow_mug
    scene, mesh = sim.scene, sim.scene.obj.mesh
    hand = scene.hand
    lower, upper = posture_bounds(scene.obj.radius, hand.preshape_lower, hand.preshape_upper)
    rng = np.random.default_rng(3)
    grasps = 0
    for x in lower + rng.random((6, len(lower))) * (upper - lower):
        for g in sim.run(x).grasps:
            grasps += 1
            pts = np.array([c.p_OC for c in g.contacts])
            assert closest_on_mesh(mesh, pts)[1].max() <= 1e-3
            dist = self_distances(sim, g.X_OH, g.joints)
            assert min(v for _, _, v in dist) >= -1e-4  # no two checked links interpenetrate
            scene.set_configuration(g.X_OH, g.joints)
            assert min(scene.link_object_distance(n) for n in scene.kinematics.link_points) >= -1e-3
    assert grasps > 0


# ------------------------------------------------------------------ a hand that is not shipped


def test_a_hand_that_is_not_shipped_plans_from_its_yaml(tmp_path, capsys):
    """Copy the Barrett YAML and URDF, lengthen finger 3's proximal link by 20 mm in the URDF,
    plan with --hand that.yaml: it works with no code change, the result names that file, and
    the same grasp pose re-evaluated on both hands puts finger 3's contacts elsewhere."""
    import json

    from drake_grasp import load_result
    from drake_grasp.plan import main
    from drake_grasp.results import pose_in_object_frame

    shutil.copy(MODELS_DIR / "barrett.yaml", tmp_path / "long.yaml")
    urdf = (MODELS_DIR / "barrett.urdf").read_text()
    joint = urdf.index('<joint name="finger3_distal_joint"')
    at = urdf.index('<origin xyz="0.07 0 0"', joint)
    urdf = urdf[:at] + '<origin xyz="0.09 0 0"' + urdf[at + len('<origin xyz="0.07 0 0"'):]
    (tmp_path / "barrett.urdf").write_text(urdf)
    out = tmp_path / "run"
    code = main(["--hand", str(tmp_path / "long.yaml"), "--object", "cylinder", "--iterations", "2",
                 "--seed", "0", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    data = json.loads((out / "result.json").read_text())
    assert data["hand"]["description"] == str(tmp_path / "long.yaml")
    assert data["best"] is not None
    loaded = load_result(out / "result.json")
    assert loaded.hand.urdf == (tmp_path / "barrett.urdf").resolve()
    again = loaded.reevaluate()
    assert again.q_lp == pytest.approx(data["q_lp"], rel=1e-6)
    # the shipped hand at the same pose and joints: the 20 mm difference shows in finger 3
    X_OH = pose_in_object_frame(data["best"], data["center_of_mass"])
    scene = GraspScene(loaded.object, hand="barrett")
    scene.set_configuration(X_OH, data["best"]["joints"])
    tip_short = scene.plant.GetFrameByName("finger3_tip", scene.hand.model_instance).CalcPoseInWorld(
        scene.plant_context).translation()
    scene_long = loaded.scene()
    scene_long.set_configuration(X_OH, data["best"]["joints"])
    tip_long = scene_long.plant.GetFrameByName("finger3_tip", scene_long.hand.model_instance).CalcPoseInWorld(
        scene_long.plant_context).translation()
    assert np.linalg.norm(tip_long - tip_short) == pytest.approx(0.02, abs=1e-9)
    short = GraspSimulator(scene, CFG).evaluate_posture(X_OH, data["best"]["joints"])
    f3 = lambda g: sorted(tuple(np.round(c.p_OC, 4)) for c in g.contacts if c.link.startswith("finger3"))  # noqa: E731
    assert f3(short) != f3(again)


def test_bad_hand_descriptions_exit_2_with_one_line(tmp_path, capsys):
    from drake_grasp.plan import main

    text = (MODELS_DIR / "barrett.yaml").read_text()
    shutil.copy(MODELS_DIR / "barrett.urdf", tmp_path / "barrett.urdf")
    (tmp_path / "bad.yaml").write_text(text.replace("follows: finger1_proximal_joint", "follows: nope"))
    for hand in (str(tmp_path / "bad.yaml"), "no_such_hand", str(tmp_path / "missing.yaml")):
        code = main(["--hand", hand, "--object", "cube", "--iterations", "1"])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and err.startswith("python -m drake_grasp.plan: error:")
    code = main(["--list-hands"])
    assert code == 0 and capsys.readouterr().out.split() == ["barrett", "gripper", "shadow"]


def test_self_collision_off_in_a_fresh_process():
    """SimulationConfig(self_collision=False) builds without the per-hand pair analysis (a
    fresh process: nothing cached)."""
    import subprocess
    import sys

    code = ("from drake_grasp.objects import load_object; from drake_grasp.scene import GraspScene; "
            "from drake_grasp.grasping import GraspSimulator, SimulationConfig; "
            "s = GraspSimulator(GraspScene(load_object('cube')), SimulationConfig(self_collision=False)); "
            "print(len(s.engine.self_pairs), s.closer.never_meet, s.closer.by_design)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0", "[]", "[]"]


def test_gripper_result_reevaluates_and_draws(tmp_path, capsys):
    """plan --hand gripper writes joints for its two fingers; load_result re-evaluates to the
    same Q_LP; the viewer draws the gripper's own illustration geometry."""
    import json

    from pydrake.geometry import Meshcat

    from drake_grasp import load_result
    from drake_grasp.plan import main
    from drake_grasp.viz import GraspViewer

    code = main(["--hand", "gripper", "--object", "cube", "--iterations", "2", "--seed", "0",
                 "--out", str(tmp_path)])
    assert code == 0, capsys.readouterr().err
    data = json.loads((tmp_path / "result.json").read_text())
    assert set(data["best"]["joints"]) == {"left_finger_joint", "right_finger_joint"}
    assert data["best"]["preshape"] == {} and len(data["best"]["x_sp"]) == 6
    loaded = load_result(tmp_path / "result.json")
    scene = loaded.scene()
    again = loaded.reevaluate(scene)
    assert again.q_lp == pytest.approx(data["q_lp"], rel=1e-6)
    viewer = GraspViewer(Meshcat(port=0))
    viewer.show_grasp(scene, again)
    import meshcat_html as mh

    drawn = mh.objects(viewer.static_html())
    for link in ("hand", "left_finger", "right_finger"):
        assert any(p.startswith(f"/drake_grasp/hand/{link}/") for p in drawn), link


def test_shadow_hand_draws_its_meshes():
    from pydrake.geometry import Meshcat

    from drake_grasp.viz import GraspViewer

    scene = GraspScene(load_object("cube"), hand="shadow")
    viewer = GraspViewer(Meshcat(port=0))
    viewer.show_hand(scene, np.eye(4), scene.hand.open_joints(scene.hand.preshape_lower))
    import meshcat_html as mh

    drawn = mh.objects(viewer.static_html())
    for link in ("thdistal", "ffdistal", "palm"):  # meshes, drawn through trimesh
        assert any(p.startswith(f"/drake_grasp/hand/{link}/") for p in drawn), link
