"""drake_grasp.viz against a headless Meshcat: what is drawn is read back from StaticHtml()."""

import math
import re
import socket
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
from pydrake.geometry import Role
from pydrake.math import RigidTransform, RotationMatrix
from scipy.optimize import nnls
from scipy.spatial import ConvexHull

import meshcat_html as mh
from conftest import LIU_NORMALS, LIU_POINTS
from drake_grasp.contacts import friction_cone_edges, primitive_wrenches
from drake_grasp.errors import InputError
from barrett_joints import posture as HandPosture
from drake_grasp.objects import load_environment, load_object
from drake_grasp.scene import GraspScene
from drake_grasp.viz import (GraspViewer, sample_axes_through, sample_central_axes,
                             start_meshcat, write_scene_html)

# §3.2.1: the 4-finger grasp of Fig. 2 (not FC at mu = 0.3, FC at mu = 0.5)
FIG2_C, FIG2_Z = LIU_POINTS, LIU_NORMALS

# URLs inside Meshcat's inlined JavaScript that drawing a scene never fetches: an XML
# namespace, comments, the text of WebXR error links, and WebXR controller profiles (fetched
# only on entering VR). A new URL here means Drake's page changed: check it still opens offline.
OFFLINE_OK_URLS = {
    "http://www.w3.org/1999/xhtml",
    "https://beej.us/blog/data/javascript-gamepad/",
    "https://cdn.jsdelivr.net/npm/@webxr-input-profiles/assets@1.0/dist/profiles",
    "https://developer.mozilla.org/en-US/docs/Web/Security/Secure_Contexts",
    "https://immersiveweb.dev/",
}


@pytest.fixture(scope="module")
def meshcat():
    return start_meshcat(0, quiet=True)  # ephemeral port on 127.0.0.1: never collides with a live viewer


@pytest.fixture
def viewer(meshcat):
    v = GraspViewer(meshcat)
    yield v
    v.delete()


@pytest.fixture(scope="module")
def box():
    return load_object(trimesh.creation.box((0.08, 0.06, 0.10)), name="box")


def _contacts3():
    p = np.array([[0.04, 0.0, 0.0], [-0.04, 0.01, 0.0], [0.0, 0.0, 0.05]])
    n = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -2.0]])  # not unit on purpose
    return p, n


def test_object_mesh_is_in_the_page(viewer, box):
    viewer.show_object(box)
    assert viewer.scale == pytest.approx(box.radius)
    obj = mh.objects(viewer.static_html())["/drake_grasp/object"]
    (verts,) = [a for a in mh.float32_arrays(obj) if a.size == 3 * len(box.mesh.vertices)]
    np.testing.assert_allclose(verts.reshape(-1, 3), box.mesh.vertices, atol=1e-6)


def test_environment_one_path_per_obstacle(viewer, box):
    table = trimesh.creation.box((0.4, 0.4, 0.02))
    table.apply_translation((0, 0, -0.06))
    envs = [load_environment(table, box, name="table"), load_environment(table.copy(), box, name="t2")]
    viewer.show_environment(envs)
    objs = mh.objects(viewer.static_html())
    assert {"/drake_grasp/environment/0", "/drake_grasp/environment/1"} <= set(objs)
    (verts,) = [a for a in mh.float32_arrays(objs["/drake_grasp/environment/0"]) if a.size == 24]
    assert verts.reshape(-1, 3)[:, 2].max() == pytest.approx(-0.05, abs=1e-6)  # not recentred


def test_contact_points_and_normals_are_placed_at_the_contacts(viewer):
    p, n = _contacts3()
    viewer.show_contacts(p, n, mu=0.5, edges=6)
    html = viewer.static_html()
    X = mh.transforms(html)
    length = 0.5 * viewer.scale
    for i in range(3):
        np.testing.assert_allclose(X[f"/drake_grasp/contacts/points/{i}"][:3, 3], p[i])
        # the rod (a cylinder along its z) is along n and ends at the contact
        R, c = X[f"/drake_grasp/contacts/normals/{i}"][:3, :3], X[f"/drake_grasp/contacts/normals/{i}"][:3, 3]
        u = n[i] / np.linalg.norm(n[i])
        np.testing.assert_allclose(R[:, 2], u, atol=1e-12)
        np.testing.assert_allclose(c + 0.5 * length * u, p[i], atol=1e-12)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("inward", [False, True])
def test_friction_cone_mesh_is_the_linearized_cone(viewer, inward):
    p, n = _contacts3()
    mu, m, h = 0.5, 6, 0.02
    viewer.show_friction_cones(p, n, mu, m, height=h, inward=inward)
    obj = mh.objects(viewer.static_html())["/drake_grasp/contacts/cones"]
    verts = [a for a in mh.float32_arrays(obj) if a.size == 3 * 3 * (m + 1)][0].reshape(3, m + 1, 3)
    u = n / np.linalg.norm(n, axis=1, keepdims=True)
    sign = 1.0 if inward else -1.0
    for i in range(3):
        np.testing.assert_allclose(verts[i, 0], p[i], atol=1e-6)  # apex at the contact
        d = (verts[i, 1:] - p[i]) * sign
        # every side edge makes the friction angle atan(mu) with the normal, height h along it
        np.testing.assert_allclose(d @ u[i], h, atol=1e-6)
        cos = d @ u[i] / np.linalg.norm(d, axis=1)
        np.testing.assert_allclose(np.arccos(np.clip(cos, -1, 1)), math.atan(mu), atol=1e-4)
        np.testing.assert_allclose(d / h, friction_cone_edges(u[i:i + 1], mu, m)[0], atol=1e-4)


def test_sampled_central_axes_satisfy_eq7():
    p, n = _contacts3()
    mu, m = 0.6, 8
    axes = sample_central_axes(p, n, mu, m, rng=np.random.default_rng(1), samples=100)
    assert axes.wrenches.shape == (100, 6)
    V = primitive_wrenches(p, n, mu, m)  # (n m, 6)
    for I, d, w in zip(axes.points, axes.directions, axes.wrenches):
        f, t = w[:3], w[3:]
        # Poinsot: the moment about a point of the axis is parallel to the force
        np.testing.assert_allclose(np.cross(t - np.cross(I, f), f), 0, atol=1e-12)
        np.testing.assert_allclose(d, f / np.linalg.norm(f))
        # the wrench is a nonnegative combination of the primitive wrenches (eq. 5)
        assert nnls(V.T, w)[1] < 1e-9


def test_single_contact_axes_pass_through_the_contact_inside_its_cone():
    c, z, mu = np.array([[0.3, -0.2, 0.5]]), np.array([[0.0, 0.6, -0.8]]), 0.4
    axes = sample_central_axes(c, z, mu, 8, rng=np.random.default_rng(2), samples=50)
    for I, d in zip(axes.points, axes.directions):
        np.testing.assert_allclose(np.cross(c[0] - I, d), 0, atol=1e-12)  # c on the axis
        assert math.acos(d @ z[0]) <= math.atan(mu) + 1e-9
        np.testing.assert_allclose(np.linalg.norm(axes.pitch_torques), 0, atol=1e-12)


def _positively_spans(directions) -> bool:
    """Independent test: the origin is strictly inside the convex hull of the directions."""
    return bool(np.all(ConvexHull(directions).equations[:, 3] < -1e-6))


def test_fig2_axes_through_the_origin_span_R3_iff_mu_is_large_enough():
    rng = np.random.default_rng(0)
    low = sample_axes_through(FIG2_C, FIG2_Z, 0.3, 8, rng=rng, samples=150)
    high = sample_axes_through(FIG2_C, FIG2_Z, 0.5, 8, rng=rng, samples=150)
    assert len(low) == len(high) == 150
    assert not _positively_spans(low)  # Fig. 2-a
    assert _positively_spans(high)  # Fig. 2-b
    # each sampled axis really has zero moment about o: [f; 0] is a nonnegative combination
    W = primitive_wrenches(FIG2_C, FIG2_Z, 0.5, 8)
    for d in high[:30]:
        assert nnls(W.T, np.r_[d, 0.0, 0.0, 0.0])[1] < 1e-7
    # ... and at mu = 0.3 the force opposite to the sampled ones has none (the check can fail)
    away = -low.mean(axis=0) / np.linalg.norm(low.mean(axis=0))
    assert nnls(primitive_wrenches(FIG2_C, FIG2_Z, 0.3, 8).T, np.r_[away, 0.0, 0.0, 0.0])[1] > 1e-2


def test_axes_through_a_point_off_a_single_contact_line_do_not_exist():
    c, z = np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, -1.0]])
    none = sample_axes_through(c, z, 0.5, 8, rng=np.random.default_rng(3), point=(1.0, 0, 0))
    assert none.shape == (0, 3)
    at_c = sample_axes_through(c, z, 0.5, 8, rng=np.random.default_rng(3), samples=40, point=c[0])
    assert len(at_c) == 40 and np.all(np.arccos(at_c @ z[0]) <= math.atan(0.5) + 1e-9)


def test_show_central_axes_draws_rays_from_the_point(viewer):
    p, n = _contacts3()
    o = np.array([0.0, 0.0, 0.01])
    dirs = viewer.show_central_axes(p, n, 1.0, 8, rng=np.random.default_rng(4), samples=30,
                                    through=o, length=0.1)
    axes = mh.objects(viewer.static_html())["/drake_grasp/axes"]
    (pos,) = [a for a in mh.float32_arrays(axes) if a.size == 2 * 3 * len(dirs)]
    pos = pos.reshape(-1, 2, 3)
    np.testing.assert_allclose(pos[:, 0], np.broadcast_to(o, (len(dirs), 3)), atol=1e-6)
    np.testing.assert_allclose(pos[:, 1] - pos[:, 0], 0.1 * dirs, atol=1e-6)
    segs = viewer.show_central_axes(p, n, 1.0, 8, rng=np.random.default_rng(4), samples=30,
                                    length=0.1)
    pos = mh.float32_arrays(mh.objects(viewer.static_html())["/drake_grasp/axes"])[0].reshape(-1, 2, 3)
    np.testing.assert_allclose(pos.mean(axis=1), segs.points, atol=1e-6)  # centred at I


@pytest.mark.parametrize("points, normals", [
    (np.zeros((3, 2)), np.zeros((3, 2))),
    (np.zeros((3, 3)), np.ones((2, 3))),
    (np.full((1, 3), np.nan), np.ones((1, 3))),
])
def test_bad_contacts_raise_input_error(viewer, points, normals):
    with pytest.raises(InputError, match="points|normals"):
        viewer.show_contacts(points, normals, mu=0.5)


def test_write_scene_html_is_atomic_and_self_contained(viewer, box, tmp_path):
    viewer.show_object(box)
    out = write_scene_html(tmp_path / "sub" / "scene.html", viewer.meshcat)
    assert [f.name for f in out.parent.iterdir()] == ["scene.html"]  # no temp file left
    html = out.read_text()
    assert "/drake_grasp/object" in {c.get("path") for c in mh.commands(html)}
    # nothing is loaded from the network: no tag pulls a remote script, stylesheet or image,
    # and the only URLs in the inlined code are ones it never fetches to draw a scene
    assert not re.search(r"""<(script|link|img|iframe)[^>]*(src|href)\s*=\s*["']?(https?:)?//""", html)
    urls = set(re.findall(r"https?://[^\s\"'`<>()]+", html))
    assert urls <= OFFLINE_OK_URLS, urls - OFFLINE_OK_URLS
    assert "three" in html.lower() and len(html) > 500_000  # three.js is inlined


# ---- the hand and the search replay (need the plant) ---------------------------------------


@pytest.fixture(scope="module")
def scene(box):
    return GraspScene(box)


def _grasp(x: float, close: float, n_contacts: int = 3):
    """A stand-in SimulatedGrasp: the palm on +x facing the object, fingers closed by ``close``."""
    X_OH = RigidTransform(RotationMatrix.MakeYRotation(-np.pi / 2), [x, 0.0, 0.0]).GetAsMatrix4()
    contacts = [SimpleNamespace(p_OC=np.array([0.04, 0.01 * k, 0.0]), n_OC=np.array([-1.0, 0, 0]),
                                link="palm") for k in range(n_contacts)]
    return SimpleNamespace(X_OH=X_OH, joints=HandPosture(0.3, np.full(3, close), None),
                           contacts=contacts)


def test_hand_is_drawn_from_the_plant_at_X_OH(viewer, scene):
    g = _grasp(0.12, 0.8)
    viewer.show_hand(scene, g.X_OH, g.joints)
    html = viewer.static_html()
    X, objs = mh.transforms(html), mh.objects(html)
    np.testing.assert_allclose(X["/drake_grasp/hand/palm"], g.X_OH, atol=1e-12)  # the palm is H
    plant, inspector = scene.plant, scene.scene_graph.model_inspector()
    bodies = [plant.get_body(b) for b in plant.GetBodyIndices(scene.hand.model_instance)]
    assert len(bodies) == 10
    for body in bodies:
        np.testing.assert_allclose(X[f"/drake_grasp/hand/{body.name()}"],
                                   plant.EvalBodyPoseInWorld(scene.plant_context, body).GetAsMatrix4(),
                                   atol=1e-12)
        gids = inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()), Role.kIllustration)
        drawn = [p for p in objs if p.startswith(f"/drake_grasp/hand/{body.name()}/")]
        assert len(drawn) == len(gids) > 0
        for k, gid in enumerate(gids):
            np.testing.assert_allclose(X[f"/drake_grasp/hand/{body.name()}/{k}"],
                                       inspector.GetPoseInFrame(gid).GetAsMatrix4(), atol=1e-12)
    # closing the fingers moves the distal links, not the palm
    before = X["/drake_grasp/hand/finger3_distal"]
    viewer.show_hand(scene, g.X_OH, HandPosture(0.3, np.full(3, 1.6), None))
    after = mh.transforms(viewer.static_html())
    np.testing.assert_allclose(after["/drake_grasp/hand/palm"], g.X_OH, atol=1e-12)
    assert np.abs(after["/drake_grasp/hand/finger3_distal"] - before).max() > 0.01


def test_show_grasp_draws_hand_and_contacts(viewer, scene):
    g = _grasp(0.1, 0.5)
    viewer.show_grasp(scene, g, mu=0.5, edges=4)
    paths = set(mh.objects(viewer.static_html()))
    assert {"/drake_grasp/contacts/cones", "/drake_grasp/contacts/points/2",
            "/drake_grasp/contacts/normals/2", "/drake_grasp/hand/palm/0"} <= paths


def _tracks(html):
    (anim,) = [c for c in mh.commands(html) if c["type"] == "set_animation"]
    assert anim["options"]["play"] is False
    return {(a["path"], t["name"]): {k["time"]: k["value"] for k in t["keys"]}
            for a in anim["animations"] for t in a["clip"]["tracks"]}


def test_recorder_replays_tries_and_best(viewer, scene):
    g1, g2, g3 = _grasp(0.12, 0.6, 2), _grasp(0.16, 1.0, 3), _grasp(0.11, 0.9, 4)
    rec = viewer.recorder(scene, fps=4)
    # on_step(iteration, grasp, best): nothing, a first best, a worse try, a better one
    for i, (grasp, best) in enumerate([(None, None), (g1, g1), (g2, g1), (g3, g3)]):
        rec(i, grasp, best)
    rec.finish()
    html = viewer.static_html()
    tr = _tracks(html)
    assert tr[("/drake_grasp/tried", ".visible")] == {0: False, 1: True, 2: True, 3: False}
    assert tr[("/drake_grasp/best", ".visible")] == {0: False, 1: True, 2: True, 3: True}
    assert tr[("/drake_grasp/hand", ".visible")] == {0: False, 1: False, 2: False, 3: True}
    palm = tr[("/drake_grasp/best/palm", ".position")]
    np.testing.assert_allclose([palm[k] for k in (1, 2, 3)],
                               [g1.X_OH[:3, 3], g1.X_OH[:3, 3], g3.X_OH[:3, 3]])
    np.testing.assert_allclose(tr[("/drake_grasp/tried/palm", ".position")][2], g2.X_OH[:3, 3])
    assert tr[("/drake_grasp/best_contacts/3", ".visible")] == {0: False, 1: False, 2: False, 3: True}
    # the page opens on the final best grasp, the translucent tried hand hidden
    np.testing.assert_allclose(mh.transforms(html)["/drake_grasp/best/palm"], g3.X_OH, atol=1e-12)
    hidden = [c for c in mh.commands(html) if c["type"] == "set_property"
              and c["path"] == "/drake_grasp/tried" and c["property"] == "visible"]
    assert hidden[-1]["value"] is False


def test_recorder_thins_long_searches_but_keeps_improvements(viewer, scene):
    rec = viewer.recorder(scene, max_frames=10)
    grasps = [_grasp(0.1 + 0.001 * i, 0.5) for i in range(40)]
    best = None
    for i, g in enumerate(grasps):
        best = g if i in (5, 17, 33) else best
        rec(i, g, best)
    frames = rec.frame_steps()
    assert len(frames) <= 10 and frames == sorted(set(frames))
    assert {5, 17, 33, 39} <= set(frames)
    rec.finish()
    assert max(_tracks(viewer.static_html())[("/drake_grasp/tried", ".visible")]) == len(frames) - 1


def listening_addresses(port: int) -> set[str]:
    """Local addresses with a TCP socket in LISTEN on ``port``, from /proc/net/tcp{,6} (Linux)."""
    found = set()
    for table, family in (("/proc/net/tcp", "4"), ("/proc/net/tcp6", "6")):
        try:
            lines = open(table).read().splitlines()[1:]
        except FileNotFoundError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state != "0A" or int(hex_port, 16) != port:  # 0A = TCP_LISTEN
                continue
            raw = bytes.fromhex(address)
            if family == "4":
                found.add(".".join(str(b) for b in raw[::-1]))  # little-endian 32-bit word
            else:
                words = [raw[i:i + 4][::-1] for i in range(0, 16, 4)]
                found.add(socket.inet_ntop(socket.AF_INET6, b"".join(words)))
    return found


def test_start_meshcat_listens_on_localhost_only():
    meshcat = start_meshcat(0)
    port = meshcat.port()
    assert meshcat.web_url() == f"http://127.0.0.1:{port}" and port > 0
    assert listening_addresses(port) == {"127.0.0.1"}  # not 0.0.0.0 / :: (every interface)


def test_viewer_default_and_explicit_host(caplog):
    viewer = GraspViewer()  # as the README's snippet: a server of its own
    assert listening_addresses(viewer.meshcat.port()) == {"127.0.0.1"}
    with caplog.at_level("WARNING", logger="drake_grasp"):
        remote = start_meshcat(0, host="0.0.0.0")
    assert listening_addresses(remote.port()) == {"0.0.0.0"}
    assert "anyone who can reach this machine" in caplog.text
    with pytest.raises(InputError, match="Meshcat host"):
        start_meshcat(0, host="")
