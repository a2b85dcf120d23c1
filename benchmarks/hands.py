"""Planning with each shipped hand on the eleven shipped objects, with geometric checks.

    python benchmarks/hands.py                                   # gripper and shadow, 11 objects
    python benchmarks/hands.py --hands barrett gripper --iterations 70 --contact-model patch

For every (hand, object): ``plan --hand H --object O --seed S`` (the paper's defaults otherwise:
70 iterations, Q_LP objective), then checks on every FC grasp the search tested (up to
``--check`` of them, evenly spaced, plus the best): each contact's distance to the true mesh
(exhaustive closest point), the deepest hand–object penetration (SceneGraph signed distances of
every link to every piece), and the deepest interpenetration of two hand links among the pairs
the closing checks (and, separately, among the pairs left out because they overlap by design).
Writes ``benchmarks/results/hands.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from drake_grasp.objects import closest_on_mesh  # noqa: E402
from drake_grasp.plan import PlanConfig, Planner  # noqa: E402

OBJECTS = ("cube", "cylinder", "cone", "sphere", "polyhedron", "flask", "glass", "mug", "pipe",
           "plane", "horse")


def check(planner, grasps) -> dict:
    scene, sim = planner.scene, planner.simulator
    mesh = scene.obj.mesh
    dist, pen, self_pen, design = 0.0, 0.0, 0.0, 0.0
    for g in grasps:
        pts = np.array([c.p_OC for c in g.contacts])
        dist = max(dist, float(closest_on_mesh(mesh, pts)[1].max()))
        scene.set_configuration(g.X_OH, g.joints)
        pen = min(pen, min(scene.link_object_distance(n) for n in scene.kinematics.link_points))
        sim.engine.use(scene.query_object())
        checked = {(a, b): d for a, b, d in sim.engine.self_distances()}
        every = sim.engine.self_distances(everything=True)
        if checked:
            self_pen = min(self_pen, min(checked.values()))
        left_out = [d for a, b, d in every if (a, b) not in checked]
        if left_out:
            design = min(design, min(left_out))
    return {"dist_mm": 1e3 * dist, "pen_mm": -1e3 * pen, "self_mm": -1e3 * self_pen,
            "design_mm": -1e3 * design}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hands", nargs="+", default=["gripper", "shadow"])
    p.add_argument("--objects", nargs="+", default=list(OBJECTS))
    p.add_argument("--iterations", type=int, default=70)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--contact-model", default=None, help="point or patch (default: the library's)")
    p.add_argument("--check", type=int, default=40, help="FC grasps checked per plan (default 40)")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "hands.md"))
    args = p.parse_args(argv)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    load0 = os.getloadavg()[0]
    rows = ["| hand | object | FC found | Q_LP | r_ball | time [s] | setup [s] | tested | tested/s "
            "| grasps checked | max contact–mesh [mm] | max penetration [mm] | max self-penetration [mm] "
            "| by-design overlap [mm] |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    start = time.time()
    found = {}
    for hand in args.hands:
        for obj in args.objects:
            config = PlanConfig(object=obj, hand=hand, iterations=args.iterations, seed=args.seed,
                                contact_model=args.contact_model)
            planner = Planner(config)
            fc = []
            result = planner.plan(progress=False, on_grasp=lambda g, c, x: fc.append(g))
            picks = fc[:: max(1, len(fc) // args.check)][: args.check]
            if result.best is not None:
                picks.append(result.best)
            c = check(planner, picks) if picks else {"dist_mm": 0, "pen_mm": 0, "self_mm": 0, "design_mm": 0}
            fmt = (lambda v: "—" if v is None else f"{v:.3f}")
            ok = result.best is not None
            found.setdefault(hand, []).append(ok)
            row = (f"| {hand} | {obj} | {'yes' if ok else 'no'} | {fmt(result.q_lp)} | {fmt(result.r_ball)} | "
                   f"{result.time_s:.1f} | {planner.setup_time_s:.1f} | {result.tested_grasps} | "
                   f"{result.tested_grasps / max(result.time_s, 1e-9):.0f} | {len(picks)} | {c['dist_mm']:.3f} | "
                   f"{max(c['pen_mm'], 0) + 0.0:.3f} | {max(c['self_mm'], 0) + 0.0:.3f} | {max(c['design_mm'], 0) + 0.0:.3f} |")
            rows.append(row)
            print(row, flush=True)
    summary = [f"- {hand}: an FC grasp on {sum(v)} of {len(v)} objects" for hand, v in found.items()]
    text = [f"# Planning with each hand on the shipped objects ({head})", "",
            f"`python benchmarks/hands.py --hands {' '.join(args.hands)} --iterations {args.iterations} "
            f"--seed {args.seed}{' --contact-model ' + args.contact_model if args.contact_model else ''}` on "
            f"{platform.machine()}, Python {platform.python_version()}, "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {time.time() - start:.0f} s, load "
            f"average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end (2 shared cores).", "",
            "Each row is one `plan --hand H --object O --seed S` (Q_LP objective, μ = 1, m = 8). The checks "
            "run on up to the given number of FC grasps the search tested, evenly spaced, plus the best: "
            "contact–mesh is the largest distance of a contact to the true mesh; penetration the deepest "
            "hand link into the object; self-penetration the deepest overlap of two hand links among the "
            "pairs the closing checks; by-design overlap the deepest among the pairs it leaves out "
            "(the description's exclusions and the own-chain pairs the URDF overlaps).", "",
            *rows, "", *summary, ""]
    Path(args.out).write_text("\n".join(text), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
