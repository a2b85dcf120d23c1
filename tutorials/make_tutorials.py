"""Writes the tutorial notebooks of this directory, without outputs.

    python tutorials/make_tutorials.py          # rewrite every notebook
    python tutorials/make_tutorials.py --check  # exit 1 if a committed notebook differs

The notebooks are generated so that they stay short, uniform and free of outputs; edit the
cells here, not in Jupyter (``tests/test_tutorials.py`` checks that the two agree). Every
notebook reads ``DRAKE_GRASP_TUTORIAL_TEST=1`` to run small (fewer iterations and samples)
and never waits on Meshcat.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

TEST_FLAG = '''TEST = os.environ.get("DRAKE_GRASP_TUTORIAL_TEST") == "1"  # CI runs every notebook small'''


def md(text: str):
    return new_markdown_cell(text.strip("\n"))


def code(text: str):
    return new_code_cell(text.strip("\n"))


# --------------------------------------------------------------------------------------------
FORCE_CLOSURE = [
    md("""
# 1. Force closure and the paper's LP on Liu's grasp

**You will learn** to test a grasp for force closure (FC) with the paper's linear program
(Algorithm 1, eq. 13-16), read its quality $Q_{LP}$, compare it with the Ferrari-Canny radius
$r_{ball}$ and with three independent FC tests, and draw the central axes of Fig. 2.

**Paper:** §3 (contact model, central axes, the example of §3.2.1 and Fig. 2), §4.3
(Algorithm 1) and §6.1 (Table 1). Everything here is plain numpy/scipy plus Drake's solvers:
no plant, no hand.

Notation: contact $i$ has a point `p_OC` and an *inward* unit normal `n_OC` in the object
frame O; the friction cone is linearized with m edges (eq. 2).
"""),
    code(f"""
import json
import os

import matplotlib.pyplot as plt
import numpy as np

from drake_grasp.closure import (condition_16, exact_force_closure, force_closure,
                                 hull_force_closure, ray_shooting_force_closure)
from drake_grasp.contacts import primitive_wrenches
from drake_grasp.metrics import r_ball
from drake_grasp.paths import EXAMPLES_DIR
from drake_grasp.viz import GraspViewer, sample_axes_through, start_meshcat

{TEST_FLAG}
SAMPLES = 60 if TEST else 300  # central axes drawn per plot
"""),
    md("""
Liu's four-finger grasp (§3.2.1) ships as `examples/liu_grasp.json`. Its coordinates are those
of the paper (read them as metres).
"""),
    code("""
liu = json.loads((EXAMPLES_DIR / "liu_grasp.json").read_text())
p_OC = np.array(liu["points"])   # (4, 3) contact points [m]
n_OC = np.array(liu["normals"])  # (4, 3) inward unit normals
print(liu["name"])
for i, (p, n) in enumerate(zip(p_OC, n_OC), start=1):
    print(f"c{i}: p_OC = {p}, n_OC = {n}")
"""),
    md("""
Algorithm 1 with m = 8 edges. The paper says the grasp is not FC at μ = 0.3 and FC at μ = 0.5;
`failed` names the step that rejected it (`"condition_16"`: the torques about c_1 do not span
R³; `"lp_infeasible"`: no force through c_1 opposes contact 1's cone).
"""),
    code("""
for mu in (0.3, 0.5):
    result = force_closure(p_OC, n_OC, mu, edges=8)
    print(f"mu = {mu}: FC {result.force_closure}, Q_LP = {result.q_lp:.3f}, "
          f"condition (16) {result.condition_16}, failed: {result.failed}, "
          f"LP status {result.lp_status}, {result.time_s * 1e3:.2f} ms")
"""),
    md("""
$Q_{LP}$ is the LP's optimum $f^T x^*$ and depends on which contact plays $c_1$ (the
`reduction_point`), although §6.1.2 calls it independent of it. Table 1 of the paper
(7.758, 12.443, 8.562, 3.109) is reproduced to every printed digit with m = 20 **unit-length**
cone edges (`scaling="unit"`); the default (eq. 2, normal component 1) gives other values.
"""),
    code("""
paper_table1 = [7.758, 12.443, 8.562, 3.109]
print("reduction point   m=8 normal   m=20 unit   paper (Table 1)")
for k in range(4):
    q8 = force_closure(p_OC, n_OC, 0.5, 8, reduction_point=k).q_lp
    q20 = force_closure(p_OC, n_OC, 0.5, 20, reduction_point=k, scaling="unit").q_lp
    print(f"c{k + 1}                {q8:10.3f}   {q20:9.3f}   {paper_table1[k]:9.3f}")
"""),
    md("""
$r_{ball}$, the radius of the largest origin-centred ball inside the convex hull of the primitive
wrenches (eq. 4), needs a torque origin and a length to divide torques by. The paper's 0.063 is
matched by m = 20 edges of eq. 2, torques about the origin o divided by r = max |c_i|.
"""),
    code("""
r = float(np.linalg.norm(p_OC, axis=1).max())  # 2.332
for mu in (0.3, 0.5):
    w = primitive_wrenches(p_OC, n_OC, mu, 20, center=np.zeros(3), radius=r)  # (80, 6)
    print(f"mu = {mu}: r_ball = {r_ball(w):.4f}  (paper at mu = 0.5: 0.063)")
"""),
    md("""
Four tests that share no code path agree: Algorithm 1; the origin strictly inside the hull of
the wrenches (qhull); Liu's ray-shooting LP; and the exact test with the *quadratic* cones (an
SOCP). FC is monotone in μ, so each test has a threshold μ*, found here by bisection. The
linearized cones are inscribed in the quadratic ones: they need a slightly larger μ, never a
smaller one.
"""),
    code("""
def threshold(is_fc, lo=0.1, hi=1.0, tol=1e-4):
    # the smallest mu at which is_fc(mu) holds, by bisection
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if is_fc(mid) else (mid, hi)
    return hi


print(f"exact, quadratic cones: mu* = {threshold(lambda mu: exact_force_closure(p_OC, n_OC, mu)):.4f}")
for m in (4, 8, 20):
    tests = {
        "Alg. 1": lambda mu: force_closure(p_OC, n_OC, mu, m).force_closure,
        "hull": lambda mu: hull_force_closure(primitive_wrenches(p_OC, n_OC, mu, m)),
        "ray shooting": lambda mu: ray_shooting_force_closure(primitive_wrenches(p_OC, n_OC, mu, m)),
    }
    print(f"m = {m:2d} edges:          " + ", ".join(f"{k} mu* = {threshold(t):.4f}"
                                                    for k, t in tests.items()))
"""),
    md("""
**Central axes (Fig. 2).** A grasp wrench $(f, t)$ acts along its central axis (eq. 7). The axes
through the origin o with zero torque there (class Δ*) are the forces the fingers can apply *at
o* without any moment. Proposition 2 (i) asks them to positively span R³: at μ = 0.5 they do, at
μ = 0.3 they cover only part of the sphere of directions. `condition_16` (positive spanning)
checks the sampled directions.
"""),
    code("""
rng = np.random.default_rng(0)
fig = plt.figure(figsize=(9, 4.5))
for k, mu in enumerate((0.3, 0.5)):
    d = sample_axes_through(p_OC, n_OC, mu, 8, rng=rng, samples=SAMPLES, point=(0, 0, 0))
    spans = len(d) > 0 and condition_16(d)
    ax = fig.add_subplot(1, 2, k + 1, projection="3d")
    zero = np.zeros(len(d))
    ax.quiver(zero, zero, zero, d[:, 0], d[:, 1], d[:, 2], length=1.0, color="tab:green", lw=0.6)
    ax.set(xlim=(-1, 1), ylim=(-1, 1), zlim=(-1, 1), xlabel="x", ylabel="y", zlabel="z")
    ax.set_title(f"mu = {mu}: {len(d)} axes, positively span R³: {spans}", fontsize=9)
plt.tight_layout()
plt.show()
"""),
    md("""
The same picture in Meshcat, with the contacts, their inward normals and the linearized cones
(drawn outside the object, where the fingers are). Open the printed URL in a browser; the
server lives as long as this kernel.
"""),
    code("""
meshcat = start_meshcat()
print("Meshcat:", meshcat.web_url())
viewer = GraspViewer(meshcat, scale=3.0)  # marker size [m]: Liu's grasp is ~4 m across
viewer.show_contacts(p_OC, n_OC, mu=0.5, edges=8)
viewer.show_central_axes(p_OC, n_OC, 0.5, 8, rng=np.random.default_rng(1), samples=SAMPLES,
                         through=(0.0, 0.0, 0.0), length=2.0)
viewer.look_at(np.zeros(3), 2.2)
"""),
]

# --------------------------------------------------------------------------------------------
BARRETT_HAND = [
    md("""
# 2. The Barrett hand and its postures

**You will learn** how drake_grasp models the Barrett BH8-280 hand in a Drake `MultibodyPlant`
from its URDF and its description `models/barrett.yaml` (`docs/hands.md`): the preshape value
(the spread θ3), the closing joints (the proximal angles θ_i1), the distal coupling
θ_i2 = θ_i1/3 + π/4 (eq. 23) with its breakaway clutch, the joint limits (eq. 22), fingertip
positions, and how the hand closes on an object — drawn in Meshcat.

**Paper:** §5.1 (the hand), §5.1.1 (the palm frame H: z_H points at the object) and §5.1.2
(closing the fingers). Poses are `X_OH`, the palm frame H in the object frame O, in metres;
joint positions are dicts {joint name: value} [rad]. Nothing here is slow, so this notebook has
no test mode.
"""),
    code("""
import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_grasp.errors import InputError
from drake_grasp.grasping import GraspSimulator
from drake_grasp.hands import load_hand_description
from drake_grasp.objects import load_object
from drake_grasp.scene import GraspScene
from drake_grasp.viz import GraspViewer, start_meshcat
"""),
    md("""
The description: the palm frame, the fingers, the preshape (the spread sets both spread joints),
the closing joints and the couplings, checked against the URDF when it loads.
"""),
    code("""
desc = load_hand_description("barrett")
print("preshape:", [(p.name, p.joints, (p.lower, p.upper)) for p in desc.preshape])
print("closing:", [(c.joint, c.open, round(c.closed, 4)) for c in desc.closing])
print("couplings:", [(c.joint, c.follows, round(c.ratio, 4), round(c.offset, 4), c.breakaway)
                     for c in desc.couplings])
"""),
    md("""
A scene holds the floating hand and the object in one plant + SceneGraph. The shipped cube is
50 mm wide; frame O is at its centre of mass.
"""),
    code("""
cube = load_object("cube")
scene = GraspScene(cube, hand="barrett")
hand = scene.hand
print(cube)
print("joints:", hand.joint_names)
print("limits [rad]:", {j: (round(lo, 4), round(hi, 4)) for j, lo, hi in zip(hand.joint_names, hand.lower, hand.upper)})
print(f"reach (from the URDF): {scene.kinematics.reach:.4f} m")
"""),
    md("""
The open hand at a spread: proximal angles 0, distal angles coupled (eq. 23): at θ_i1 = 0 the
distal link is already bent by π/4. A posture is any {joint: value}; the joints not given keep
the open hand's values.
"""),
    code("""
def barrett(spread, theta1):
    q = hand.joint_dict(hand.open_joints([spread]))
    for f in ("finger1", "finger2", "finger3"):
        q[f"{f}_proximal_joint"] = theta1
        q[f"{f}_distal_joint"] = theta1 / 3 + np.pi / 4
    return q

print(hand.joint_dict(hand.open_joints([0.5])))
print(barrett(0.0, np.pi / 2))
"""),
    md("""
Positions outside the limits are refused with a one-line `InputError` naming the joint and the
fix.
"""),
    code("""
try:
    hand.check_joints({"finger3_proximal_joint": 3.0})
except InputError as error:
    print("InputError:", error)
"""),
    md("""
Place the palm 90 mm above the cube's centre, z_H pointing down at it (a half turn about x),
and read the fingertip positions (the D-H tip frames) for a few postures. θ3 = 0 puts fingers
1 and 2 side by side opposite finger 3; θ3 = π/2 opposes them to each other; θ3 = π turns them
next to finger 3.
"""),
    code("""
X_OH = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, 0.09])
postures = {
    "open, spread 0": barrett(0.0, 0.0),
    "open, spread pi/2": barrett(np.pi / 2, 0.0),
    "half closed, spread pi/2": barrett(np.pi / 2, 0.6),
    "spread pi, closed": barrett(np.pi, 1.2),
}
fingers = ("finger1", "finger2", "finger3")
for label, posture in postures.items():
    scene.set_configuration(X_OH, posture)
    tips = [scene.plant.GetFrameByName(f"{f}_tip", hand.model_instance)
            .CalcPoseInWorld(scene.plant_context).translation() for f in fingers]
    print(f"{label:26s}" + "  ".join(f"{f}: {np.round(p * 1000, 1)} mm" for f, p in zip(fingers, tips)))
"""),
    md("""
In Meshcat: the same postures side by side, 0.3 m apart along x (away from the cube, which
stays at the origin).
"""),
    code("""
meshcat = start_meshcat()
print("Meshcat:", meshcat.web_url())
viewer = GraspViewer(meshcat)
viewer.show_object(cube)
for k, (label, posture) in enumerate(postures.items()):
    X_k = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.3 * (k + 1), 0.0, 0.09])
    viewer.show_hand(scene, X_k, posture, name=f"gallery/{k}")
viewer.look_at([0.75, 0.0, 0.0], 0.6)
"""),
    md("""
Closing the hand as the Barrett hand does (§5.1.2, GraspIt!'s rule): all fingers turn
together; a link that touches stops the joints that move it — so a touching distal link stops
its finger, while a touching proximal link lets the breakaway clutch take the distal joint on
alone; a finger that touches nothing ends at its limit. `GraspSimulator.close` does that with
collision-free steps (`stops` says why each joint stopped, `breakaway` which clutches broke);
`evaluate_posture` then reads the contacts and runs the FC test. With the palm 2 mm above the
top face the proximal links hit the cube's edges first and every clutch breaks away; at 120 mm
and spread π/2, fingers 1 and 2 pass beside the cube and close until they meet each other.
"""),
    code("""
simulator = GraspSimulator(scene)  # mu = 1.0 and m = 8, as in the paper's §6.2
for height, spread in ((0.027, 0.0), (0.09, 0.0), (0.12, np.pi / 2)):
    X = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, height])
    closed = simulator.close(X.GetAsMatrix4(), spread)
    grasp = simulator.evaluate_posture(X, closed.joints)
    print(f"palm {height * 1000:.0f} mm above O, spread {spread:.2f}: breakaway {closed.breakaway}, "
          f"touched {closed.touched}, {len(grasp.contacts)} contacts, "
          f"FC {grasp.force_closure}, Q_LP {grasp.q_lp:.3f}")
"""),
    md("""
The second of these grasps (palm at 90 mm, spread 0) with its contacts, inward normals and
friction cones:
"""),
    code("""
X = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, 0.09])
closed = simulator.close(X.GetAsMatrix4(), 0.0)
grasp = simulator.evaluate_posture(X, closed.joints)
for c in grasp.contacts:
    print(f"{c.link:16s} p_OC = {np.round(c.p_OC * 1000, 1)} mm, n_OC = {np.round(c.n_OC, 3)}")
viewer.show_grasp(scene, grasp, mu=simulator.config.mu, edges=simulator.config.edges)
"""),
]

# --------------------------------------------------------------------------------------------
PLAN_A_GRASP = [
    md("""
# 3. Planning a grasp on a shipped object

**You will learn** to run the planner of §5 — simulated annealing (Table 2) over the hand's
starting posture x_sp (eq. 17-21), each posture simulated by Algorithm 2 and scored by $Q_{LP}$ —
on the shipped mug, plot the best quality against the iteration (Fig. 7/9/10), look at the best
grasp in Meshcat, write `result.json`, and re-evaluate the grasp from the file.

**Paper:** §5 (grasp synthesis), §6.2 (Table 3, μ = 1, m = 8, d_back = 5 mm). The same run
from a shell: `python -m drake_grasp.plan --object mug --seed 1 --out out/mug`.
"""),
    code(f"""
import dataclasses
import json
import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display

from drake_grasp.grasping import GraspSimulator, SimulationConfig
from drake_grasp.objects import PAPER_TABLE3, load_object
from drake_grasp.plan import PlanConfig, plan
from drake_grasp.scene import GraspScene
from drake_grasp.viz import GraspViewer, start_meshcat

{TEST_FLAG}
ITERATIONS = 3 if TEST else 70  # Table 2: 70 temperature levels of 5 moves each
SEED = 1
"""),
    md("""
`plan` loads the object, builds the scene and runs the search; it returns a `PlanResult`.
A seed makes the run reproducible.
"""),
    code("""
result = plan(PlanConfig(object="mug", iterations=ITERATIONS, seed=SEED))
print(result.summary())
paper = PAPER_TABLE3["mug"]
print(f"paper (Table 3, GraspIt!, 70 iterations): Q_LP {paper['Q_LP']}, r_ball {paper['r_ball']}, "
      f"time {paper['time_s']} s, tested {paper['tested']}, FC {paper['fc']}")
if result.best is None:
    raise RuntimeError("no force-closure grasp found: raise ITERATIONS or try another SEED")
"""),
    md("""
The best $Q_{LP}$ so far (lower is better) and the current point's, per temperature level;
empty where no grasp was in force closure yet.
"""),
    code("""
history = result.to_json()["history"]  # qualities, None while not FC
it = [h["iteration"] for h in history]
best = [np.nan if h["best"] is None else h["best"] for h in history]
current = [np.nan if h["current"] is None else h["current"] for h in history]
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(it, current, "o", color="tab:gray", alpha=0.4, ms=3, label="current")
ax.step(it, best, where="post", lw=2, label="best")
ax.set(xlabel="iteration (temperature level)", ylabel="Q_LP (lower is better)",
       title=f"mug, seed {SEED}")
ax.grid(alpha=0.3)
ax.legend()
plt.show()
"""),
    md("""
The best grasp: its palm pose `X_OH`, joint angles and contacts (the first is the reduction
point c_1 of the FC test).
"""),
    code("""
grasp = result.best
print("X_OH [m] =\\n", np.round(grasp.X_OH, 4))
print("preshape", grasp.preshape_dict(), "joints [rad]", {j: round(v, 3) for j, v in grasp.joints.items()})
print("stops", grasp.stops)
for c in grasp.contacts:
    print(f"{c.link:17s} p_OC = {np.round(c.p_OC * 1000, 1)} mm, n_OC = {np.round(c.n_OC, 3)}")
print(f"Q_LP = {result.q_lp:.3f}, r_ball = {result.r_ball:.3f}")
"""),
    md("""
In Meshcat (`PlanConfig(meshcat=True)` would also show the search live and record a replay):
"""),
    code("""
meshcat = start_meshcat()
print("Meshcat:", meshcat.web_url())
viewer = GraspViewer(meshcat)
viewer.show_object(result.object)
viewer.show_grasp(result.scene, grasp, mu=result.simulation.mu, edges=result.simulation.edges)
"""),
    md("""
Write `result.json` and `quality.png` (atomically), and a self-contained `scene.html` of the
Meshcat scene that opens offline. Points and poses in the file are in the mesh file's
coordinates; `center_of_mass` is p_FO.
"""),
    code("""
tmp = tempfile.TemporaryDirectory(prefix="drake_grasp_mug_")  # removed in the last cell
out = Path(tmp.name)
written = result.write(out) + [viewer.write_html(out / "scene.html")]
print("wrote", *[p.name for p in written], "in", out)
display(Image(filename=str(out / "quality.png")))
"""),
    md("""
Reload the file and rebuild the grasp: the object from its source and scale, the simulation
parameters from `params`, the joints from `joints`, the palm pose from `X_OH`.
`evaluate_posture` places the hand exactly there and re-runs the contact search and the FC
test: it must give the same $Q_{LP}$.
"""),
    code("""
data = json.loads((out / "result.json").read_text())
saved = data["best"]
obj = load_object(data["object"]["source"], scale=data["object"]["scale"])
fields = {f.name for f in dataclasses.fields(SimulationConfig)}
config = SimulationConfig(**{k: v for k, v in data["params"].items() if k in fields})
simulator = GraspSimulator(GraspScene(obj), config)
again = simulator.evaluate_posture(np.array(saved["X_OH"]), saved["joints"])
print(f"Q_LP saved {saved['q_lp']:.6f}, re-evaluated {again.q_lp:.6f}; "
      f"contacts {len(saved['contacts'])} / {len(again.contacts)}")
assert again.force_closure and np.isclose(again.q_lp, saved["q_lp"], rtol=1e-6)
"""),
    md("""
The files were written to a temporary folder; remove it (pass `out="out/mug"` to `PlanConfig`
to keep them).
"""),
    code("""
tmp.cleanup()
"""),
]

# --------------------------------------------------------------------------------------------
YOUR_OWN_MESH = [
    md("""
# 4. Planning on your own mesh, with obstacles

**You will learn** to bring your own part: a mesh in millimetres (here an L-shaped bracket made
with trimesh and written to an STL file), loaded with `scale=0.001`; its convex decomposition;
obstacles around it given in the same file coordinates; a plan; and the checks that the grasp's
contacts are on the part and that no hand body touches the obstacles.

**Paper:** §5.2.2 (grasps touching the environment are rejected), §6.2 (the horse on a table,
the glass among obstacles). Same run from a shell:
`python -m drake_grasp.plan --object bracket_mm.stl --scale 0.001 --environment posts_mm.stl`.
"""),
    code(f"""
import os
import tempfile
from pathlib import Path

import numpy as np
import trimesh

from drake_grasp.errors import UnitsError
from drake_grasp.objects import load_environment, load_object
from drake_grasp.plan import PlanConfig, plan
from drake_grasp.viz import GraspViewer, start_meshcat

{TEST_FLAG}
ITERATIONS = 3 if TEST else 70
SEED = 0
tmp = tempfile.TemporaryDirectory(prefix="drake_grasp_bracket_")  # removed in the last cell
work = Path(tmp.name)
"""),
    md("""
The part: an L profile (a 90 × 20 mm foot and an 80 mm upright, 20 mm thick) in the x-z plane,
extruded 40 mm, in **millimetres**, as a CAD export would be.
"""),
    code("""
profile = np.array([[0, 0], [90, 0], [90, 20], [20, 20], [20, 80], [0, 80]], float)  # [mm]
triangles = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
bracket = trimesh.creation.extrude_triangulation(profile, triangles, 40.0)
bracket.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # stand up
part_path = work / "bracket_mm.stl"
bracket.export(part_path)
print(part_path, "extents [mm]:", bracket.extents, "watertight:", bracket.is_watertight)
"""),
    md("""
Read in metres by mistake, the part would be 90 m long: `load_object` refuses it with a
`UnitsError` that suggests the scale.
"""),
    code("""
try:
    load_object(part_path)
except UnitsError as error:
    print("UnitsError:", error)
part = load_object(part_path, scale=0.001)
print(part)
print("centre of mass in the file's frame, p_FO [mm]:", np.round(part.p_FO * 1000, 2))
print("convex pieces (CoACD, cached on disk):", len(part.pieces))
"""),
    md("""
Obstacles: two posts of a fixture beside the part, in the same file coordinates (mm). The
planner loads them with the part's scale and moves them into the part's frame O.
"""),
    code("""
posts = []
for x in (-70.0, 160.0):
    post = trimesh.creation.cylinder(radius=15.0, height=200.0, sections=32)
    post.apply_translation([x, -20.0, 40.0])
    posts.append(post)
posts_path = work / "posts_mm.stl"
trimesh.util.concatenate(posts).export(posts_path)
env = load_environment(posts_path, part)
print(env)
"""),
    md("""
Plan with the obstacles. Starting postures whose closed hand touches a post are rejected
(§5.2.2), so fewer grasps are tested than without them.
"""),
    code("""
config = PlanConfig(object=str(part_path), scale=0.001, environment=(str(posts_path),),
                    iterations=ITERATIONS, seed=SEED)
result = plan(config)
print(result.summary())
if result.best is None:
    raise RuntimeError("no force-closure grasp found: raise ITERATIONS or try another SEED")
"""),
    md("""
The contacts, back in the file's millimetres (p_F = p_O + p_FO): each point lies on the part's
surface (distance to the mesh ≈ 0, within the 1 mm contact tolerance).
"""),
    code("""
grasp = result.best
triangles = part.mesh.triangles  # (F, 3, 3) in O [m]


def surface_gap(p_OC):  # distance [m] from a point to the nearest triangle of the part
    q = trimesh.triangles.closest_point(triangles, np.tile(p_OC, (len(triangles), 1)))
    return float(np.linalg.norm(q - p_OC, axis=1).min())


for c in grasp.contacts:
    gap = surface_gap(c.p_OC)
    p_F = (c.p_OC + part.p_FO) * 1000
    print(f"{c.link:17s} p_F = {np.round(p_F, 1)} mm, n_OC = {np.round(c.n_OC, 3)}, "
          f"off the surface {gap * 1000:.2f} mm")
print(f"Q_LP = {result.q_lp:.3f}, r_ball = {result.r_ball:.3f}")
"""),
    md("""
No hand body touches the obstacles: the simulator's flag, and an independent check — the
smallest signed distance between any hand geometry and any post, from SceneGraph.
"""),
    code("""
scene = result.scene
scene.set_configuration(grasp.X_OH, grasp.joints)
env_ids = set(scene.environment_geometry_ids)
hand_ids = {g for ids in scene.link_geometry_ids.values() for g in ids}
pairs = scene.query_object().ComputeSignedDistancePairwiseClosestPoints(0.5)
gaps = [p.distance for p in pairs if {p.id_A, p.id_B} & env_ids and {p.id_A, p.id_B} & hand_ids]
nearest = min(gaps, default=np.inf)
print(f"environment contact flag: {grasp.environment_contact}; "
      f"nearest hand-post distance: {nearest * 1000:.1f} mm")
assert not grasp.environment_contact and not scene.hand_in_collision_with_environment()
assert nearest > result.simulation.contact_tolerance  # 1 mm
"""),
    md("""
The part, the posts and the grasp in Meshcat:
"""),
    code("""
meshcat = start_meshcat()
print("Meshcat:", meshcat.web_url())
viewer = GraspViewer(meshcat)
viewer.show_object(result.object)
viewer.show_environment(result.environment)
viewer.show_grasp(scene, grasp, mu=result.simulation.mu, edges=result.simulation.edges)
"""),
    md("""
The meshes were written to a temporary folder; remove it.
"""),
    code("""
tmp.cleanup()
"""),
]

# --------------------------------------------------------------------------------------------
YOUR_OWN_HAND = [
    md("""
# 5. Your own hand: a URDF and a YAML file, no code change

**You will learn** to describe a hand you made (or downloaded) so that the planner, the
viewer and the physics check use it: write its URDF, write the small YAML file of
`docs/hands.md` (palm frame, approach direction, fingers, closing joints), let the loader check
it, plan a grasp with it and look at the result.

**Paper:** §5.1 says the method "can easily be adapted to other hands"; this is how. The
simulation of Algorithm 2 reads everything hand-specific from the description: the starting
posture x_sp gets the hand's preshape values in place of Barrett's spread θ3, the approach goes
along the approach direction, and each closing joint moves at its speed until a link it moves
touches something (GraspIt!'s rule).
"""),
    code(f"""
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

from drake_grasp import InputError
from drake_grasp.hands import load_hand_description, shipped_hands
from drake_grasp.plan import PlanConfig, plan
from drake_grasp.viz import GraspViewer, start_meshcat

{TEST_FLAG}
ITERATIONS = 5 if TEST else 40
SEED = 0
tmp = tempfile.TemporaryDirectory(prefix="drake_grasp_claw_")  # removed in the last cell
work = Path(tmp.name)
print("shipped hands:", shipped_hands())
"""),
    md("""
The shipped hands are descriptions like the one you will write. The parallel gripper has no
preshape and two prismatic closing joints; the Barrett hand has one preshape value (the
spread) and distal joints coupled to the proximal ones with the breakaway clutch.
"""),
    code("""
for name in shipped_hands():
    d = load_hand_description(name)
    print(f"{name:8s} {len(d.joint_names):2d} joints, fingers {list(d.fingers)}, "
          f"preshape {list(d.preshape_names)}, closing {[c.joint for c in d.closing][:4]}"
          f"{' ...' if len(d.closing) > 4 else ''}, couplings {len(d.couplings)}")
"""),
    md("""
**The URDF.** A two-finger claw: a palm box and two fingers on revolute joints 100 mm apart,
each a 90 mm box. The palm frame H is the base link's frame: its origin on the palm face,
+z pointing out between the fingers. Joint limits live here, and only here.
"""),
    code("""
URDF = \'\'\'<?xml version="1.0"?>
<robot name="claw">
  <link name="base">
    <inertial><mass value="0.5"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.02"/><geometry><box size="0.12 0.04 0.04"/></geometry></visual>
    <collision><origin xyz="0 0 -0.02"/><geometry><box size="0.12 0.04 0.04"/></geometry></collision>
  </link>
  <link name="left">
    <inertial><origin xyz="0 0 0.045"/><mass value="0.05"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 FINGER_MID"/><geometry><box size="0.012 0.02 FINGER"/></geometry></visual>
    <collision><origin xyz="0 0 FINGER_MID"/><geometry><box size="0.012 0.02 FINGER"/></geometry></collision>
  </link>
  <link name="right">
    <inertial><origin xyz="0 0 0.045"/><mass value="0.05"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 FINGER_MID"/><geometry><box size="0.012 0.02 FINGER"/></geometry></visual>
    <collision><origin xyz="0 0 FINGER_MID"/><geometry><box size="0.012 0.02 FINGER"/></geometry></collision>
  </link>
  <joint name="left_joint" type="revolute">
    <parent link="base"/><child link="left"/><origin xyz="-0.05 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.8" effort="2" velocity="2"/>
  </joint>
  <joint name="right_joint" type="revolute">
    <parent link="base"/><child link="right"/><origin xyz="0.05 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="0.8" effort="2" velocity="2"/>
  </joint>
</robot>
\'\'\'


def write_urdf(finger_length, effort=2.0):  # [m], [N·m]
    text = URDF.replace("FINGER_MID", f"{finger_length / 2:g}").replace("FINGER", f"{finger_length:g}")
    (work / "claw.urdf").write_text(text.replace('effort="2"', f'effort="{effort:g}"'))


write_urdf(0.09)
"""),
    md("""
**The YAML.** Which link is the palm (and which frame is H), the approach direction in H, the
fingers' links, and the joints that close the hand: both fingers from −0.6 rad (open, splayed
out) toward 0.8 rad at the same speed. Nothing else is needed: no preshape, no couplings.
"""),
    code("""
description = {
    "format": "drake_grasp.hand/1",
    "name": "claw",
    "urdf": "claw.urdf",  # relative to the YAML file
    "palm": {"body": "base", "frame": "base", "approach": [0, 0, 1]},
    "fingers": {"left": ["left"], "right": ["right"]},
    "closing": [{"joint": "left_joint", "open": -0.6, "closed": 0.8, "speed": 1.0},
                {"joint": "right_joint", "open": -0.6, "closed": 0.8, "speed": 1.0}],
}
hand_yaml = work / "claw.yaml"
hand_yaml.write_text(yaml.safe_dump(description, sort_keys=False))
print(hand_yaml.read_text())
"""),
    md("""
The loader checks every name and number against the URDF before anything is simulated. A
closed position beyond the URDF's limit, a misspelt key or a joint that does not exist is one
line that names the field and the fix (on the command line: exit code 2).
"""),
    code("""
for field, value in [("closed", 1.2), ("jont", "left_joint")]:
    bad = json.loads(json.dumps(description))
    bad["closing"][0][field] = value
    (work / "bad.yaml").write_text(yaml.safe_dump(bad))
    try:
        load_hand_description(work / "bad.yaml")
    except InputError as error:
        print("InputError:", str(error).replace(str(work), "<tmp>"))

claw = load_hand_description(hand_yaml)
print("joints:", claw.joint_names, "limits:", claw.joint_limits)
print("open hand:", claw.open_joints())
"""),
    md("""
**Plan** with it, exactly as with a shipped hand: `PlanConfig(hand=<yaml path>)`, or on the
command line `python -m drake_grasp.plan --hand claw.yaml --object cylinder`. result.json
names the hand and gives every joint's position by name.
"""),
    code("""
out = work / "out"
result = plan(PlanConfig(object="cylinder", hand=str(hand_yaml), iterations=ITERATIONS,
                         seed=SEED, out=str(out)))
print(result.summary())
saved = json.loads((out / "result.json").read_text())
print("hand:", saved["hand"]["name"], "| palm frame:", saved["hand"]["palm_frame"])
if saved["best"] is None:
    raise RuntimeError("no force-closure grasp: raise ITERATIONS or try another SEED")
print("joints [rad]:", {k: round(v, 4) for k, v in saved["best"]["joints"].items()})
print("contacts on links:", [c["link"] for c in saved["best"]["contacts"]])
"""),
    md("""
**Change the hand, not the code.** Make the fingers 30 mm longer in the URDF and plan again
with the same seed: the longer finger links close on the cylinder elsewhere, so the contacts
move.
"""),
    code("""
best = result.best
before = {c.link: np.round(c.p_OC, 4) for c in best.contacts}
write_urdf(0.12)
longer = plan(PlanConfig(object="cylinder", hand=str(hand_yaml), iterations=ITERATIONS, seed=SEED))
print(longer.summary())
if longer.best is not None:
    after = {c.link: np.round(c.p_OC, 4) for c in longer.best.contacts}
    print("contacts with 90 mm fingers: ", before)
    print("contacts with 120 mm fingers:", after)
"""),
    md("""
**Look at it** in Meshcat (on localhost): the viewer draws the hand's own visual geometry from
the URDF, the contacts, inward normals and friction cones.
"""),
    code("""
meshcat = start_meshcat()
print("Meshcat:", meshcat.web_url())
viewer = GraspViewer(meshcat)
viewer.show_object(result.object)
viewer.show_grasp(result.scene, result.best, mu=result.simulation.mu, edges=result.simulation.edges)
"""),
    md("""
**Does it hold in physics?** The same description drives the physics check (a discrete SAP
plant with PD drives within the URDF's effort limits; protocols in `docs/validate.md`):
`python -m drake_grasp.validate out/result.json --protocol dexgraspbench`.
"""),
    code("""
from drake_grasp.validate.cli import validate_result

verdict, _ = validate_result(out / "result.json", "dexgraspbench")
print(verdict.summary())
for d in verdict.directions:
    print(f"  {d.direction:4s} moved {d.displacement * 1000:6.1f} mm, turned "
          f"{np.degrees(d.rotation):5.1f} deg, {'pass' if d.passed else 'fail'}")
"""),
    md("""
The joints squeeze with at most the URDF's `effort` (2 N·m here: about 20 N at the fingertip),
so a grasp that is force-closed on paper can still slip. `plan --validate` checks the 10 best
distinct force-closure candidates and returns the best one that holds; give the claw stronger
drives in its URDF and ask again.
"""),
    code("""
write_urdf(0.12, effort=10.0)
checked = plan(PlanConfig(object="cylinder", hand=str(hand_yaml), iterations=ITERATIONS,
                          seed=SEED, validate_protocol="dexgraspbench"))
print(checked.summary())
"""),
    md("""
The files were written to a temporary folder; remove it.
"""),
    code("""
tmp.cleanup()
"""),
]

NOTEBOOKS = {
    "01_force_closure.ipynb": FORCE_CLOSURE,
    "02_barrett_hand.ipynb": BARRETT_HAND,
    "03_plan_a_grasp.ipynb": PLAN_A_GRASP,
    "04_your_own_mesh.ipynb": YOUR_OWN_MESH,
    "05_your_own_hand.ipynb": YOUR_OWN_HAND,
}


def build(name: str) -> nbformat.NotebookNode:
    """The notebook ``name`` (a key of NOTEBOOKS), without outputs."""
    nb = new_notebook(cells=[nbformat.from_dict(c) for c in NOTEBOOKS[name]])
    nb.metadata = {
        "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
        "language_info": {"name": "python"},
    }
    for k, cell in enumerate(nb.cells):
        cell["id"] = f"cell-{k:02d}"  # stable ids: regenerating changes nothing
    return nb


def text(name: str) -> str:
    """The notebook file's exact content."""
    return nbformat.writes(build(name)) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only compare, write nothing")
    args = parser.parse_args(argv)
    stale = []
    for name in NOTEBOOKS:
        path = HERE / name
        if path.is_file() and path.read_text(encoding="utf-8") == text(name):
            continue
        stale.append(name)
        if not args.check:
            path.write_text(text(name), encoding="utf-8")
    verb = "differ" if args.check else "written"
    print(f"{len(stale)} notebook(s) {verb}: {', '.join(stale) or '-'}")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
