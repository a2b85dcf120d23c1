"""Grasp simulation (Algorithm 2) on the Barrett hand: approach, closing, breakaway, contacts,
environment, back-off (tests/test_grasping_hands.py covers the gripper, Shadow and self-collision).

Analytic cases use the shipped cube (50 mm) and sphere (⌀75 mm) and trimesh boxes; every
claim is checked by an independent computation: the scene's exact per-link distances
(``GraspScene.link_object_distance``), box geometry, the plant's forward kinematics, and
``trimesh.proximity`` on the true mesh for the sweep over all shipped objects.
"""

import dataclasses
import math

import numpy as np
import pytest
import trimesh

from drake_grasp.closure import force_closure
from drake_grasp.contacts import primitive_wrenches
from drake_grasp.errors import InputError
from drake_grasp.grasping import GraspSimulator, SimulationConfig
from drake_grasp.metrics import r_ball
from drake_grasp.objects import SCENES, closest_on_mesh, load_object, load_scene
from drake_grasp.posture import palm_pose, posture_bounds
from drake_grasp.quality import QLP, RBall, WrenchSetting, get_quality
from drake_grasp.scene import GraspScene

CFG = SimulationConfig()
TOL = CFG.approach_tolerance
# The paper's Barrett numbers (§5.1, eq. 22-23), written here independently of models/barrett.yaml
PROXIMAL_LIMIT = 0.8 * np.pi
DISTAL_RATIO, DISTAL_OFFSET = 1.0 / 3.0, np.pi / 4
DISTAL_UPPER_LIMIT = DISTAL_RATIO * PROXIMAL_LIMIT + DISTAL_OFFSET
FINGERS = ("finger1", "finger2", "finger3")
AXES = [(0.0, np.pi / 2), (np.pi, np.pi / 2), (np.pi / 2, np.pi / 2), (3 * np.pi / 2, np.pi / 2),
        (0.0, 0.0), (0.0, np.pi)]  # (θ1, θ2): o_h on +x, -x, +y, -y, +z, -z


def axis_posture(t1, t2, spread=0.0, roll=0.0):
    """x_sp with o_s = O (ρs = 0): z_h points at the centre along a coordinate axis."""
    return np.array([t1, t2, spread, roll, 0.0, 0.0, 0.0])


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def angle_deg(a, b):
    return math.degrees(math.acos(np.clip(unit(a) @ unit(b), -1.0, 1.0)))


@pytest.fixture(scope="module")
def cube_sim():
    return GraspSimulator(GraspScene(load_object("cube")), CFG)


@pytest.fixture(scope="module")
def box_sim():
    box = load_object(trimesh.creation.box((0.1, 0.1, 0.1)), name="box100")
    return GraspSimulator(GraspScene(box), CFG)


@pytest.fixture(scope="module")
def rod_sim():
    rod = load_object(trimesh.creation.box((0.02, 0.02, 0.16)), name="rod")
    return GraspSimulator(GraspScene(rod), CFG)


@pytest.fixture(scope="module")
def sphere_sim():
    return GraspSimulator(GraspScene(load_object("sphere")), CFG)


def approach_and_close(sim, x):
    app = sim.approach(palm_pose(x, sim.rho_h), x[2])
    assert not app.missed
    return app, sim.close(app.X_OH, x[2])


def link_distances(sim, X_OH, closed, spread=None):
    """Exact distance of every link at the closed configuration (the scene's own code path)."""
    scene = sim.scene
    scene.set_configuration(X_OH, closed.joints)
    return {name: scene.link_object_distance(name) for name in scene.hand.link_names}


def angles(sim, closed):
    """(proximal (3,), distal (3,)) angles of the closed Barrett hand [rad]."""
    q = sim.hand.joint_dict(closed.joints)
    return (np.array([q[f"{f}_proximal_joint"] for f in FINGERS]),
            np.array([q[f"{f}_distal_joint"] for f in FINGERS]))


def finger_stops(closed):
    """Per Barrett finger, the paper's stop reason from the per-joint ones: "distal_contact"
    (stopped coupled by a touch), "breakaway_contact" / "breakaway_limit" (the proximal link
    blocked, the distal went on alone to a touch / its limit), "limit" (touched nothing)."""
    out = []
    for f in FINGERS:
        prox, dist = closed.stops[f"{f}_proximal_joint"], closed.stops[f"{f}_distal_joint"]
        if prox == "limit":
            out.append("limit")
        elif f"{f}_distal_joint" in closed.breakaway:
            out.append("breakaway_contact" if dist == "contact" else "breakaway_limit")
        else:
            out.append("distal_contact")
    return tuple(out)


def best_of(sim, out, quality=QLP()):
    return quality.best(out.grasps, WrenchSetting(sim.config.mu, sim.config.edges, sim.radius))[0]


# ------------------------------------------------------------------------------ approach


@pytest.mark.parametrize("t1, t2", AXES)
def test_face_on_approach_stops_at_the_cube_face(cube_sim, t1, t2):
    x = axis_posture(t1, t2)
    start = palm_pose(x, cube_sim.rho_h)
    app = cube_sim.approach(start, 0.0)
    assert not app.missed
    axis = unit(start[:3, 3])
    # the palm surface is the palm frame's x-y plane: its gap to the face at 25 mm
    gap = app.X_OH[:3, 3] @ axis - 0.025
    assert 0.0 <= gap <= TOL
    assert app.gap == pytest.approx(gap, abs=1e-9)
    assert app.travel == pytest.approx(cube_sim.rho_h - 0.025 - gap, abs=1e-9)
    np.testing.assert_allclose(app.X_OH[:3, :3], start[:3, :3])  # translation only
    cube_sim.scene.set_configuration(app.X_OH, cube_sim.hand.open_joints([0.0]))
    assert 0.0 <= cube_sim.scene.link_object_distance("palm") <= TOL


def test_approach_that_passes_beside_the_object_is_missed(cube_sim):
    X = palm_pose(axis_posture(np.pi / 2, np.pi / 2), cube_sim.rho_h)
    X[:3, 3] += [0.3, 0.0, 0.0]  # same direction (-y), 0.3 m to the side
    app = cube_sim.approach(X, 0.0)
    assert app.missed


# ------------------------------------------------------------------------------ closing


def test_contacts_on_box_faces_have_the_face_normals(box_sim):
    x = axis_posture(0.0, np.pi / 2, spread=np.pi / 2)
    app, closed = approach_and_close(box_sim, x)
    assert len(closed.contacts) >= 3
    for c in closed.contacts:
        p = np.asarray(c.p_OC)
        k = int(np.argmax(np.abs(p)))
        assert abs(p[k]) == pytest.approx(0.05, abs=1e-6)  # on the surface
        inward = np.zeros(3)
        inward[k] = -np.sign(p[k])
        others = np.delete(np.abs(p), k)
        if np.all(others < 0.05 - 1e-3):  # interior of the face
            assert angle_deg(c.n_OC, inward) < 2.0
        assert np.linalg.norm(c.n_OC) == pytest.approx(1.0)


def test_cube_contacts_lie_on_faces_or_edges_with_normals_in_their_cone(cube_sim):
    for spread in (0.0, np.pi / 2, np.pi):
        app, closed = approach_and_close(cube_sim, axis_posture(0.0, np.pi / 2, spread))
        # at spread π/2 all three fingertips meet behind the 50 mm cube: with self-collision
        # two of them stop at each other (without it they interpenetrate, 4 contacts)
        assert len(closed.contacts) >= (2 if spread == np.pi / 2 else 4)
        for c in closed.contacts:
            p = np.asarray(c.p_OC)
            on = np.flatnonzero(np.abs(np.abs(p) - 0.025) < 1e-6)  # faces the point lies on
            assert on.size >= 1 and np.all(np.abs(p) <= 0.025 + 1e-6)
            inward = [-np.sign(p[k]) * np.eye(3)[k] for k in on]
            if on.size == 1:
                assert angle_deg(c.n_OC, inward[0]) < 2.0
            else:  # an edge or corner: the normal lies in the cone of its faces' normals
                assert all(c.n_OC @ n >= -1e-9 for n in inward)
                assert c.n_OC @ sum(inward) > 0


def test_palm_contact_on_the_cube_face_is_the_face_centre(cube_sim):
    app, closed = approach_and_close(cube_sim, axis_posture(0.0, np.pi / 2))
    palm = [c for c in closed.contacts if c.link == "palm"]
    assert len(palm) == 1
    np.testing.assert_allclose(palm[0].p_OC, [0.025, 0.0, 0.0], atol=1e-6)
    assert angle_deg(palm[0].n_OC, [-1.0, 0.0, 0.0]) < 1e-6


def test_patch_contact_model_gives_the_palm_s_contact_polygon_on_the_cube_face(cube_sim):
    """contact_model="patch": the palm flat on a 50 mm face touches the whole face (its corners)."""
    sim = GraspSimulator(cube_sim.scene, dataclasses.replace(CFG, contact_model="patch"))
    app, closed = approach_and_close(sim, axis_posture(0.0, np.pi / 2))
    palm = np.array([c.p_OC for c in closed.contacts if c.link == "palm"])
    assert len(palm) >= 3
    np.testing.assert_allclose(palm[:, 0], 0.025, atol=1e-6)  # on the +x face
    assert np.all(np.abs(palm[:, 1:]) <= 0.025 + 1e-6)
    assert np.ptp(palm[:, 1]) > 0.04 and np.ptp(palm[:, 2]) > 0.04  # spans the face
    for c in closed.contacts:
        if c.link == "palm":
            assert angle_deg(c.n_OC, [-1.0, 0.0, 0.0]) < 1e-6
    point = [c for c in approach_and_close(cube_sim, axis_posture(0.0, np.pi / 2))[1].contacts]
    assert len(closed.contacts) > len(point)  # the point model has one palm contact


def facet_bound_deg(mesh):
    """Largest angle between a face normal and the radial direction at its vertices [deg]."""
    v = mesh.vertices[mesh.faces]
    u = v / np.linalg.norm(v, axis=2, keepdims=True)
    return float(np.degrees(np.arccos(np.clip(np.einsum("fj,fkj->fk", mesh.face_normals, u), -1, 1))).max())


@pytest.fixture(scope="module")
def fine_sphere_sim():
    ball = load_object(trimesh.creation.icosphere(subdivisions=5, radius=0.0375), name="ball")
    return GraspSimulator(GraspScene(ball), CFG)


SPHERE_POSTURES = [(t1, t2, spread, roll) for t1, t2 in [(0.0, np.pi / 2), (0.7, 1.1), (2.0, 2.5)]
                   for spread, roll in [(0.0, 0.0), (np.pi / 2, 0.0), (np.pi, 0.3), (1.0, 1.0)]]


@pytest.mark.parametrize("t1, t2, spread, roll", SPHERE_POSTURES)
def test_sphere_contact_normals_point_at_its_centre(fine_sphere_sim, t1, t2, spread, roll):
    """Within 2° on a 20480-face icosphere (its facets are ≤ 1.37° off radial)."""
    assert facet_bound_deg(fine_sphere_sim.scene.obj.mesh) < 1.4
    app, closed = approach_and_close(fine_sphere_sim, axis_posture(t1, t2, spread, roll))
    assert len(closed.contacts) >= 3
    for c in closed.contacts:
        p = np.asarray(c.p_OC)
        assert np.linalg.norm(p) == pytest.approx(0.0375, abs=2e-4)
        assert angle_deg(c.n_OC, -p) < 2.0


@pytest.mark.parametrize("t1, t2, spread, roll", SPHERE_POSTURES[::2])
def test_shipped_sphere_normals_are_its_facet_normals(sphere_sim, t1, t2, spread, roll):
    """The shipped sphere (5120 faces) has facets up to 2.73° off radial: the normals are the
    facets' own (or between adjacent facets'), so they point at the centre within that bound."""
    mesh = sphere_sim.scene.obj.mesh
    bound = facet_bound_deg(mesh)
    app, closed = approach_and_close(sphere_sim, axis_posture(t1, t2, spread, roll))
    for c in closed.contacts:
        p = np.asarray(c.p_OC)
        assert angle_deg(c.n_OC, -p) <= bound + 1e-6
        _, _, face = closest_on_mesh(mesh, p[None])
        assert angle_deg(c.n_OC, -mesh.face_normals[face[0]]) < 2 * bound


def test_a_finger_that_misses_ends_at_its_joint_limits(rod_sim):
    app, closed = approach_and_close(rod_sim, axis_posture(0.0, np.pi / 2, spread=0.0))
    stops = finger_stops(closed)
    missed = [i for i, s in enumerate(stops) if s == "limit"]
    assert missed, stops
    dist = link_distances(rod_sim, app.X_OH, closed, 0.0)
    prox, distal = angles(rod_sim, closed)
    for i in missed:
        assert prox[i] == PROXIMAL_LIMIT  # exactly
        assert distal[i] == DISTAL_UPPER_LIMIT
        for link in ("proximal", "distal"):
            assert dist[f"finger{i + 1}_{link}"] > TOL  # it touches nothing
            assert not any(c.link == f"finger{i + 1}_{link}" for c in closed.contacts)


def test_breakaway_proximal_blocked_distal_keeps_closing(cube_sim, box_sim):
    cases = 0
    for sim in (cube_sim, box_sim):
        for spread in (0.0, np.pi):
            app, closed = approach_and_close(sim, axis_posture(0.0, np.pi / 2, spread))
            dist = link_distances(sim, app.X_OH, closed, spread)
            prox, distal = angles(sim, closed)
            for i, stop in enumerate(finger_stops(closed)):
                if not stop.startswith("breakaway"):
                    continue
                cases += 1
                coupled = DISTAL_RATIO * prox[i] + DISTAL_OFFSET
                assert distal[i] > coupled + 1e-3  # the distal went on alone
                assert prox[i] < PROXIMAL_LIMIT
                assert -1e-6 <= dist[f"finger{i + 1}_proximal"] <= TOL  # blocked by a touch
                if stop == "breakaway_contact":
                    assert -1e-6 <= dist[f"finger{i + 1}_distal"] <= TOL
                else:
                    assert distal[i] == pytest.approx(DISTAL_UPPER_LIMIT, abs=1e-12)
                    assert dist[f"finger{i + 1}_distal"] > TOL
    assert cases >= 6


def test_coupled_finger_stops_when_its_distal_link_touches(box_sim):
    app, closed = approach_and_close(box_sim, axis_posture(0.0, np.pi / 2, spread=np.pi / 2))
    dist = link_distances(box_sim, app.X_OH, closed, np.pi / 2)
    touched = [i for i, s in enumerate(finger_stops(closed)) if s == "distal_contact"]
    assert touched
    prox, distal = angles(box_sim, closed)
    for i in touched:
        assert distal[i] == pytest.approx(DISTAL_RATIO * prox[i] + DISTAL_OFFSET)
        assert -1e-6 <= dist[f"finger{i + 1}_distal"] <= TOL
        assert dist[f"finger{i + 1}_proximal"] > TOL


def test_closing_bounds_hold_for_the_plant_kinematics(cube_sim):
    """|Δp| ≤ L·Δθ for every corner of the finger link boxes (forward kinematics of the plant)."""
    sim, scene = cube_sim, cube_sim.scene
    plant, ctx = scene.plant, scene.plant_context
    inspector = scene.query_object().inspector()
    rng = np.random.default_rng(4)
    X = np.eye(4)

    def corners(link):
        (gid,) = scene.link_geometry_ids[link]
        shape = inspector.GetShape(gid)
        h = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        X_BG = inspector.GetPoseInFrame(gid)
        X_WB = plant.EvalBodyPoseInWorld(ctx, scene.hand.body(link))
        return X_WB.multiply(X_BG.multiply(local.T)).T

    kin, hand = scene.kinematics, scene.hand
    jp, jd = hand.joint_index("finger1_proximal_joint"), hand.joint_index("finger1_distal_joint")

    def posture(t1, phi):
        q = hand.open_joints([0.4])
        q[[hand.joint_index(f"{f}_proximal_joint") for f in FINGERS]] = t1
        q[[hand.joint_index(f"{f}_distal_joint") for f in FINGERS]] = phi
        return q

    for _ in range(40):
        t1 = rng.uniform(0, PROXIMAL_LIMIT - 0.05)
        dt = rng.uniform(1e-3, 0.05)
        phi = DISTAL_RATIO * t1 + DISTAL_OFFSET
        q = posture(t1, phi)
        scene.set_configuration(X, q)
        a = {k: corners(f"finger1_{k}") for k in ("proximal", "distal")}
        scene.set_configuration(X, posture(t1 + dt, phi + DISTAL_RATIO * dt))
        b = {k: corners(f"finger1_{k}") for k in ("proximal", "distal")}
        L_p = kin.lever(jp, "finger1_proximal").at(q)
        L_dc = kin.lever(jp, "finger1_distal").at(q) + DISTAL_RATIO * kin.lever(jd, "finger1_distal").at(q)
        assert np.linalg.norm(b["proximal"] - a["proximal"], axis=1).max() <= L_p * dt
        assert np.linalg.norm(b["distal"] - a["distal"], axis=1).max() <= L_dc * dt
        assert kin.lever(jp, "finger1_distal").at(q) <= kin.lever(jp, "finger1_distal").max + 1e-12
        # the distal alone (breakaway)
        phi2 = min(phi + dt, DISTAL_UPPER_LIMIT)
        scene.set_configuration(X, posture(t1, phi2))
        c = corners("finger1_distal")
        assert np.linalg.norm(c - a["distal"], axis=1).max() <= kin.lever(jd, "finger1_distal").at(q) * (phi2 - phi) + 1e-12


# ------------------------------------------------------------------------------ contacts and order


def test_contacts_are_ordered_by_link_then_position(cube_sim):
    app, closed = approach_and_close(cube_sim, axis_posture(0.0, np.pi / 2))
    names = cube_sim.link_names
    keys = [(names.index(c.link), *np.round(c.p_OC, 12)) for c in closed.contacts]
    assert keys == sorted(keys)
    assert closed.contacts[0].link == "palm"


def test_evaluate_posture_reproduces_the_run(cube_sim):
    out = cube_sim.run(axis_posture(0.3, 1.2, spread=0.8, roll=0.4))
    assert out.grasps
    for g in out.grasps:
        again = cube_sim.evaluate_posture(g.X_OH, g.joints)
        assert [c.link for c in again.contacts] == [c.link for c in g.contacts]
        for a, b in zip(again.contacts, g.contacts):
            np.testing.assert_allclose(a.p_OC, b.p_OC, atol=1e-9)
            np.testing.assert_allclose(a.n_OC, b.n_OC, atol=1e-9)
        assert again.q_lp == pytest.approx(g.q_lp, rel=1e-6)
        assert again.force_closure == g.force_closure
        assert again.joints == g.joints


def test_q_lp_is_the_analysis_core_s_with_the_first_contact_as_reduction_point(cube_sim):
    out = cube_sim.run(axis_posture(0.0, np.pi / 2, spread=0.0))
    g = best_of(cube_sim, out)
    assert g is not None and g.force_closure
    pts = np.array([c.p_OC for c in g.contacts])
    nrm = np.array([c.n_OC for c in g.contacts])
    ref = force_closure(pts, nrm, 1.0, 8, reduction_point=0, radius=load_object("cube").radius)
    assert g.q_lp == pytest.approx(ref.q_lp, rel=1e-6)
    assert math.isfinite(g.q_lp) and g.r_ball is None  # r_ball only when a quality asks


def test_a_solver_failure_on_one_grasp_falls_back_to_the_other_solver(cube_sim, monkeypatch):
    import drake_grasp.grasping.algorithm2 as algorithm2
    from drake_grasp.errors import SolverError

    x_sp = axis_posture(0.0, np.pi / 2, spread=0.0)
    reference = [(g.q_lp, g.force_closure) for g in cube_sim.run(x_sp).grasps]
    calls = []

    def failing(*args, solver, **kwargs):  # Clarabel ends with a numerical status every time
        calls.append(solver)
        if solver == "clarabel":
            raise SolverError("clarabel ended with kSolverSpecificError on the FC LP")
        return force_closure(*args, solver=solver, **kwargs)

    monkeypatch.setattr(algorithm2, "force_closure", failing)
    again = [(g.q_lp, g.force_closure) for g in cube_sim.run(x_sp).grasps]
    assert "clp" in calls and cube_sim.solver_failures == 0
    assert [fc for _, fc in again] == [fc for _, fc in reference]
    for (q, _), (q_ref, _) in zip(again, reference):
        assert q == pytest.approx(q_ref, rel=1e-6)

    def both_fail(*args, solver, **kwargs):
        raise SolverError(f"{solver} failed")

    monkeypatch.setattr(algorithm2, "force_closure", both_fail)
    out = cube_sim.run(x_sp)  # the search goes on: the grasps count as not FC
    assert out.grasps and not any(g.force_closure for g in out.grasps)
    assert cube_sim.solver_failures == len(out.grasps)
    cube_sim.solver_failures = 0


def test_r_ball_quality_is_the_metric_s_and_picks_the_largest(cube_sim):
    obj = cube_sim.scene.obj
    out = cube_sim.run(axis_posture(0.0, np.pi / 2, spread=0.0))
    setting = WrenchSetting(1.0, 8, obj.radius)
    fc = [g for g in out.grasps if g.force_closure]
    assert len(fc) >= 2
    refs = []
    for g in fc:
        pts = np.array([c.p_OC for c in g.contacts])
        nrm = np.array([c.n_OC for c in g.contacts])
        refs.append(r_ball(primitive_wrenches(pts, nrm, 1.0, 8, center=np.zeros(3), radius=obj.radius)))
    g, cost = RBall().best(out.grasps, setting)
    assert g is fc[int(np.argmax(refs))] and -cost == pytest.approx(max(refs), rel=1e-9)
    assert g.r_ball == pytest.approx(max(refs), rel=1e-9)
    q, qcost = QLP().best(out.grasps, setting)
    assert qcost == min(h.q_lp for h in fc) and q.q_lp == qcost
    assert get_quality("r_ball").sense == "max" and get_quality("q_lp").sense == "min"
    with pytest.raises(InputError, match="objective"):
        get_quality("force")


# ------------------------------------------------------------------------------ Algorithm 2


def test_back_off_loop_moves_the_palm_by_d_back_and_counts(cube_sim):
    x = axis_posture(0.0, np.pi / 2, spread=0.0)
    app = cube_sim.approach(palm_pose(x, cube_sim.rho_h), x[2])
    out = cube_sim.run(x)
    assert out.closings >= 2 and 0 < out.fc <= out.tested <= out.closings
    assert len(out.grasps) == out.tested
    z = app.X_OH[:3, 2]
    for g in out.grasps:
        back = (app.X_OH[:3, 3] - g.X_OH[:3, 3]) @ z
        k = back / CFG.d_back
        assert k == pytest.approx(round(k), abs=1e-9) and round(k) >= 0
        np.testing.assert_allclose(g.X_OH[:3, :3], app.X_OH[:3, :3])
    # every grasp of the loop is returned, in order: re-simulate every back-off
    qs = []
    for j in range(out.closings):
        X = app.X_OH.copy()
        X[:3, 3] -= j * CFG.d_back * z
        closed = cube_sim.close(X, x[2])
        if len(closed.contacts) >= 3:
            pts = np.array([c.p_OC for c in closed.contacts])
            nrm = np.array([c.n_OC for c in closed.contacts])
            qs.append(force_closure(pts, nrm, 1.0, 8, radius=cube_sim.radius).q_lp)
    assert len(qs) == out.tested
    assert sum(math.isfinite(q) for q in qs) == out.fc
    np.testing.assert_allclose([g.q_lp for g in out.grasps], qs, rtol=1e-9)
    assert best_of(cube_sim, out).q_lp == pytest.approx(min(qs), rel=1e-9)


def test_paper_loop_stops_at_the_first_grasp_with_fewer_than_three_contacts():
    obj = load_object("cylinder")
    paper = GraspSimulator(GraspScene(obj), CFG)  # the default is Algorithm 2's loop
    assert CFG.loop == "paper"
    reach = GraspSimulator(GraspScene(obj), SimulationConfig(loop="fingers_reach"))
    lower, upper = posture_bounds(obj.radius)
    rng = np.random.default_rng(2)
    fewer = 0
    for x in lower + rng.random((12, 7)) * (upper - lower):
        a, b = paper.run(x), reach.run(x)
        assert a.closings <= b.closings and a.tested <= b.tested
        fewer += a.closings < b.closings
    assert fewer > 0


def test_grasps_touching_the_environment_are_rejected():
    obj, env = load_scene("horse on table")
    scene = GraspScene(obj, environment=env)
    sim = GraspSimulator(scene, CFG)
    # from straight below, through the table: the hand meets the table, never the horse
    out = sim.run(axis_posture(0.0, np.pi))
    assert out.collided and out.tested == 0 and not out.grasps
    lower, upper = posture_bounds(obj.radius)
    rng = np.random.default_rng(5)
    reported = 0
    env_ids = set(scene.environment_geometry_ids)
    for x in lower + rng.random((25, 7)) * (upper - lower):
        out = sim.run(x)
        for g in out.grasps:
            reported += 1
            scene.set_configuration(g.X_OH, g.joints)
            near = [p for p in scene.query_object().ComputeSignedDistancePairwiseClosestPoints(CFG.contact_tolerance)
                    if p.id_A in env_ids or p.id_B in env_ids]
            assert not near and not g.environment_contact
    assert reported > 0


def test_config_validation():
    for bad in (dict(mu=0.0), dict(edges=2), dict(d_back=-1.0), dict(self_collision="yes"),
                dict(loop="forever"), dict(contact_tolerance=1e-4), dict(solver="glpk"),
                dict(patch_tolerance=float("nan")), dict(contact_model="mesh")):
        with pytest.raises(InputError):
            GraspSimulator(GraspScene(load_object("cube")), SimulationConfig(**bad))
    with pytest.raises(InputError):
        GraspSimulator(GraspScene(load_object("cube")), CFG).run(np.zeros(6))


# ------------------------------------------------------------------------------ the sweep

SWEEP_POSTURES = 12  # per object here; benchmarks/simulation.py runs 200 per object
OBJECTS = sorted({o for o, _ in SCENES.values()})


def sharp_edges(mesh):
    return mesh.vertices[mesh.face_adjacency_edges[mesh.face_adjacency_angles > np.radians(10.0)]]


def distance_to_segments(p, seg):
    if len(seg) == 0:
        return np.inf
    a, ab = seg[:, 0], seg[:, 1] - seg[:, 0]
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-30), 0, 1)
    return float(np.linalg.norm(a + t[:, None] * ab - p, axis=1).min())


@pytest.mark.parametrize("name", OBJECTS)
def test_sweep_contacts_on_the_true_mesh(name):
    scene_name = next(s for s, (o, e) in SCENES.items() if o == name)  # the horse is on its table
    obj, env = load_scene(scene_name)
    scene = GraspScene(obj, environment=env)
    sim = GraspSimulator(scene, CFG)
    mesh, edges = obj.mesh, sharp_edges(obj.mesh)
    lower, upper = posture_bounds(obj.radius)
    rng = np.random.default_rng(11)
    contacts, worst = 0, 0.0
    bound = 1e-3
    for x in lower + rng.random((SWEEP_POSTURES, 7)) * (upper - lower):
        app = sim.approach(palm_pose(x, sim.rho_h), x[2])
        if app.missed:
            continue
        for k in range(40):
            X = app.X_OH.copy()
            X[:3, 3] -= k * CFG.d_back * X[:3, 2]
            closed = sim.close(X, x[2])
            if not any(c.link in sim.driven_links for c in closed.contacts):
                break
            if closed.environment_contact:
                continue  # rejected, never reported (test_grasps_touching_the_environment_are_rejected)
            scene.set_configuration(X, closed.joints)
            deepest = min(d.distance for d in scene.hand_object_signed_distances(0.0)) \
                if scene.hand_object_collision() else 0.0
            assert deepest >= -1e-3
            if not closed.contacts:
                continue
            pts = np.array([c.p_OC for c in closed.contacts])
            near, dist, face = closest_on_mesh(mesh, pts)
            assert dist.max() <= bound, (name, dist.max())
            worst = max(worst, dist.max())
            for c, q, f in zip(closed.contacts, near, face):
                contacts += 1
                bary = trimesh.triangles.points_to_barycentric(mesh.triangles[f][None], q[None])[0]
                if np.all(bary > 1e-3) and distance_to_segments(q, edges) > 3e-3:
                    assert angle_deg(c.n_OC, -mesh.face_normals[f]) <= 10.0, (name, c)
    assert contacts > 0


# ------------------------------------------------------------------------------ pruned queries


@pytest.fixture(scope="module")
def mug_sim():
    obj, env = load_scene("mug")
    return GraspSimulator(GraspScene(obj, environment=env), CFG)


def test_pruned_closing_on_many_pieces_agrees_with_exact_distances(mug_sim):
    """The mug's 27 overlapping pieces exercise the cached bounds, the lazy sphere gaps and the
    trial steps: every stop reason must match the exact per-link distances of the scene (all
    pieces, no pruning), no link may penetrate, and the links with contacts must be exactly
    the links that the all-pairs query finds within contact_tolerance."""
    sim, scene = mug_sim, mug_sim.scene
    lower, upper = posture_bounds(scene.obj.radius)
    rng = np.random.default_rng(8)
    fingers_checked = 0
    for x in lower + rng.random((10, 7)) * (upper - lower):
        app = sim.approach(palm_pose(x, sim.rho_h), x[2])
        if app.missed:
            continue
        closed = sim.close(app.X_OH, x[2])
        dist = link_distances(sim, app.X_OH, closed, x[2])
        assert min(dist.values()) >= -1e-6
        sim.engine.use(scene.query_object())
        hand = {name: math.inf for name in dist}  # least distance to a checked hand link
        for a, b, d in sim.engine.self_distances():
            hand[a], hand[b] = min(hand[a], d), min(hand[b], d)
        assert min(hand.values()) >= -1e-6  # no two checked hand links interpenetrate
        prox, distal = angles(sim, closed)
        for i, stop in enumerate(finger_stops(closed)):
            fingers_checked += 1
            dp, dd = dist[f"finger{i + 1}_proximal"], dist[f"finger{i + 1}_distal"]
            # a link stopped by another finger (which may have moved on) has no object gap to check
            by_hand = {f"finger{i + 1}_{k}" for k in ("proximal", "distal")
                       if hand[f"finger{i + 1}_{k}"] < 0.02}
            if stop == "distal_contact":
                # the distal link touched (the proximal may have touched in the same step)
                assert dd <= TOL or f"finger{i + 1}_distal" in by_hand or dp <= TOL
            elif stop == "breakaway_contact":
                assert dp <= TOL + 1e-9 or f"finger{i + 1}_proximal" in by_hand
                assert dd <= TOL or f"finger{i + 1}_distal" in by_hand
            elif stop == "breakaway_limit":
                assert (dp <= TOL + 1e-9 or f"finger{i + 1}_proximal" in by_hand) and dd > TOL and distal[i] == pytest.approx(DISTAL_UPPER_LIMIT, abs=1e-12)
            else:
                assert stop == "limit" and dp > TOL and dd > TOL
        near = {d.link_name for d in scene.hand_object_signed_distances(CFG.contact_tolerance)
                if d.distance <= CFG.contact_tolerance}
        assert {c.link for c in closed.contacts} == near
    assert fingers_checked >= 15
