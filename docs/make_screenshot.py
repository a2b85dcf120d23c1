"""Regenerate docs/screenshot.png: a planned grasp in Meshcat, photographed by headless Chromium.

Usage::

    python docs/make_screenshot.py                      # plan on the horse (seed 1) and shoot
    python docs/make_screenshot.py --object cube --iterations 10 --seed 3
    python docs/make_screenshot.py --hand-set           # no planning: a grasp set by hand

Writes ``docs/screenshot.png`` (1000x700; the page itself goes to a temporary directory).
Needs Debian's ``chromium``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from drake_grasp.viz import GraspViewer, screenshot_html, write_scene_html

REPO_ROOT = Path(__file__).resolve().parent.parent
OUT = REPO_ROOT / "docs" / "screenshot.png"


def hand_set(viewer: GraspViewer, mu: float) -> None:
    """The cylinder with the hand closed on it from the side (no planner needed)."""
    from pydrake.math import RigidTransform, RotationMatrix

    from drake_grasp.objects import load_object
    from drake_grasp.scene import GraspScene

    obj = load_object("cylinder")
    scene = GraspScene(obj)
    X_OH = RigidTransform(RotationMatrix.MakeYRotation(-np.pi / 2), [0.022 + 0.04, 0, 0])
    posture = {f"finger{k}_proximal_joint": 1.42 for k in (1, 2, 3)}
    posture.update({f"finger{k}_distal_joint": 1.42 / 3 + np.pi / 4 for k in (1, 2, 3)})
    scene.set_configuration(X_OH, posture)
    touching = [d for d in scene.hand_object_signed_distances(0.005) if d.distance > -1e-3]
    grasp = SimpleNamespace(X_OH=X_OH.GetAsMatrix4(), joints=posture,
                            contacts=[SimpleNamespace(p_OC=d.p_OC, n_OC=d.n_OC) for d in touching])
    viewer.show_object(obj)
    viewer.show_grasp(scene, grasp, mu=mu)


def planned(args) -> GraspViewer:
    from drake_grasp.plan import PlanConfig, plan

    result = plan(PlanConfig(object=args.object, iterations=args.iterations, seed=args.seed,
                             meshcat=True), progress=True)
    if result.best is None:
        sys.exit(f"no force-closure grasp of {args.object} in {args.iterations} iterations; "
                 "try more --iterations or another --seed")
    print(result.summary())
    return result.viewer


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--object", default="horse")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--hand-set", action="store_true", help="a grasp set by hand, no planning")
    p.add_argument("--out", type=Path, default=OUT)
    args = p.parse_args()
    if args.hand_set:
        viewer = GraspViewer()
        hand_set(viewer, mu=0.5)
    else:
        viewer = planned(args)
    with tempfile.TemporaryDirectory() as tmp:
        html = write_scene_html(Path(tmp) / "scene.html", viewer.meshcat)
        screenshot_html(html, args.out, size=(1000, 700))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
