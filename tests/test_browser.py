"""Real-browser test: headless Chromium opens scene.html from disk, offline, and renders it.

Needs Debian's ``chromium`` (``apt-get install chromium``; ``.ci/run`` installs it). A missing
browser fails the test with that instruction: it is never skipped, so a green run means the
page really rendered.
The screenshot is compared with one of an empty Meshcat page rendered the same way: the
scene must change a good part of the canvas, with many colours and the red/orange contact
markers and cones, which a blank page, an error page or an empty scene do not have.
"""

import json
from types import SimpleNamespace

import matplotlib.image as mpimg
import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

import meshcat_html as mh
from barrett_joints import posture as HandPosture
from drake_grasp.objects import load_object
from drake_grasp.scene import GraspScene
from drake_grasp.viz import (GraspViewer, find_chromium, screenshot_html, start_meshcat,
                             write_scene_html)

SIZE = (800, 600)
TOP_BAR = 24  # [px] Meshcat's "Open Controls" bar, not the canvas


@pytest.fixture(scope="module")
def chromium():
    exe = find_chromium()
    if exe is None:
        message = "chromium not found: `apt-get install chromium` (or set $CHROMIUM) to run the browser test"
        pytest.fail(message)
    return exe


def _canvas(png) -> np.ndarray:
    return mpimg.imread(png)[TOP_BAR:, :, :3].astype(float)


def _rendered(img: np.ndarray, empty: np.ndarray) -> dict:
    """Figures of a screenshot against the empty scene's: what the test thresholds."""
    changed = np.abs(img - empty).max(axis=-1) > 0.06
    mx, mn = img.max(axis=-1), img.min(axis=-1)
    warm = (mx - mn > 0.35) & (img[..., 0] == mx)  # saturated red/orange: contacts, cones
    q = np.round(img[changed] * 31).astype(int) @ np.array([1024, 32, 1])
    return {"changed": float(changed.mean()), "warm": float(warm.mean()),
            "colours": int(len(np.unique(q)))}


CYLINDER_RADIUS = 0.022  # [m] of the shipped cylinder (44 mm x 180 mm)


def hand_set_grasp(scene):
    """A grasp set up by hand on the shipped cylinder: the palm 40 mm from its side, the
    fingers closed until their tips touch it. Returns a SimulatedGrasp look-alike."""
    X_OH = RigidTransform(RotationMatrix.MakeYRotation(-np.pi / 2), [CYLINDER_RADIUS + 0.04, 0, 0])
    posture = HandPosture(0.0, np.full(3, 1.42), None)
    scene.set_configuration(X_OH, posture)
    touching = [d for d in scene.hand_object_signed_distances(0.005) if d.distance > -1e-3]
    contacts = [SimpleNamespace(p_OC=d.p_OC, n_OC=d.n_OC, link=d.link_name) for d in touching]
    return SimpleNamespace(X_OH=X_OH.GetAsMatrix4(), joints=posture, contacts=contacts)


@pytest.fixture(scope="module")
def cylinder():
    obj = load_object("cylinder")
    return obj, GraspScene(obj)


@pytest.fixture(scope="module")
def empty_png(chromium, cylinder, tmp_path_factory):
    """The empty scene seen by the same camera (no grid, no axes, nothing drawn)."""
    d = tmp_path_factory.mktemp("empty")
    obj, scene = cylinder
    viewer = GraspViewer(start_meshcat(0, quiet=True), scale=obj.radius)
    viewer.look_at_grasp(hand_set_grasp(scene).X_OH)
    return screenshot_html(write_scene_html(d / "scene.html", viewer.meshcat), d / "empty.png",
                           size=SIZE, chromium=chromium)


def _hand_grasp_page(path, obj, scene):
    grasp = hand_set_grasp(scene)
    assert {c.link for c in grasp.contacts} == {f"finger{k}_distal" for k in (1, 2, 3)}
    viewer = GraspViewer(start_meshcat(0, quiet=True))
    viewer.show_object(obj)
    viewer.show_grasp(scene, grasp, mu=0.5)
    return write_scene_html(path, viewer.meshcat)


def test_scene_html_renders_offline_in_chromium(chromium, cylinder, empty_png, tmp_path):
    html = _hand_grasp_page(tmp_path / "scene.html", *cylinder)
    paths = {c.get("path") for c in mh.commands(html.read_text())}
    assert "/drake_grasp/object" in paths and "/drake_grasp/hand/palm/0" in paths
    png = screenshot_html(html, tmp_path / "scene.png", size=SIZE, chromium=chromium)
    img, empty = _canvas(png), _canvas(empty_png)
    assert img.shape == empty.shape == (SIZE[1] - TOP_BAR, SIZE[0], 3)
    ours, nothing = _rendered(img, empty), _rendered(empty, empty)
    assert nothing["changed"] == 0.0 and nothing["warm"] < 1e-3  # the thresholds can fail
    assert 0.03 < ours["changed"] < 0.8, ours  # object + hand cover part of the canvas, not all
    assert ours["colours"] > 50, ours  # shaded surfaces, not a flat error page
    assert ours["warm"] > 5e-4, ours  # the contacts and cones are visible


def test_cli_scene_html_has_object_hand_contacts_and_renders(chromium, tmp_path, capsys):
    from drake_grasp import plan as plan_module

    out = tmp_path / "out"
    code = plan_module.main(["--object", "cube", "--iterations", "1", "--seed", "1",
                             "--meshcat", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    result = json.loads((out / "result.json").read_text())
    html = (out / "scene.html").read_text()
    objs = mh.objects(html)
    assert "/drake_grasp/object" in objs
    assert any(p.startswith("/drake_grasp/best/palm/") for p in objs)  # the hand
    assert result["best"] is not None, "no FC grasp in 1 iteration: pick another seed"
    n = len(result["best"]["contacts"])
    assert {f"/drake_grasp/contacts/points/{i}" for i in range(n)} <= set(objs)
    # the contact markers sit at the result's contacts (result.json is in the file's frame F)
    p_FO = np.array(result["center_of_mass"])
    X = mh.transforms(html)
    for i, c in enumerate(result["best"]["contacts"]):
        np.testing.assert_allclose(X[f"/drake_grasp/contacts/points/{i}"][:3, 3],
                                   np.array(c["point"]) - p_FO, atol=1e-9)
    assert any(c["type"] == "set_animation" for c in mh.commands(html))  # the replay
    png = screenshot_html(out / "scene.html", tmp_path / "cli.png", size=SIZE, chromium=chromium)
    img = _canvas(png)
    mx, mn = img.max(axis=-1), img.min(axis=-1)
    assert ((mx - mn > 0.35) & (img[..., 0] == mx)).mean() > 5e-4  # contacts and cones show
