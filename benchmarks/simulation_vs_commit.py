"""Algorithm 2's rate, this tree against an older commit, side by side in one run (Barrett).

    python benchmarks/simulation_vs_commit.py                      # ea184b7, 12 scenes, 60 postures
    python benchmarks/simulation_vs_commit.py --commit ea184b7 --postures 40 --repeats 3

A git worktree of ``--commit`` is made under ``$TMPDIR`` (or reused). For each scene the same
seeded uniform starting postures x_sp (the paper's 7-vector, eq. 21 bounds) are simulated by
the old code and by this tree — with hand self-collision (the default) and without — each in
its own subprocess (one process per measurement, so neither warms the other's caches), in
alternating order, ``--repeats`` times; the table gives the median tested grasps per second of
each and their ratios. Writes ``benchmarks/results/simulation_vs_commit.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

from trees import worktree

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import json, sys, time
import numpy as np
from drake_grasp.objects import load_scene
from drake_grasp.posture import posture_bounds
from drake_grasp.scene import GraspScene
scene_name, n, seed, self_collision = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "1"
try:
    from drake_grasp.grasping import GraspSimulator, SimulationConfig
    config = SimulationConfig(self_collision=self_collision)
except ImportError:  # the commit before the grasping package
    from drake_grasp.simulate import GraspSimulator, SimulationConfig
    config = SimulationConfig()
obj, env = load_scene(scene_name)
sim = GraspSimulator(GraspScene(obj, environment=env), config)
lo, hi = posture_bounds(obj.radius)
xs = lo + np.random.default_rng(seed).random((n, 7)) * (hi - lo)
sim.run(xs[0])
tested = fc = closings = 0
start = time.perf_counter()
for x in xs:
    out = sim.run(x)
    tested += out.tested
    fc += out.fc
    closings += out.closings
elapsed = time.perf_counter() - start
import drake_grasp
print(json.dumps({"tested": tested, "fc": fc, "closings": closings, "time": elapsed,
                  "module": drake_grasp.__file__}))
"""

SCENES = ("cube", "cylinder", "cone", "sphere", "polyhedron", "flask", "glass", "mug", "pipe",
          "plane", "horse on table", "glass with obstacles")


def measure(tree: Path, scene: str, n: int, seed: int, self_collision: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    # cwd: the tree itself (python -c puts the working directory first on sys.path)
    out = subprocess.run([sys.executable, "-c", WORKER, scene, str(n), str(seed),
                          "1" if self_collision else "0"], capture_output=True, text=True, env=env,
                         cwd=str(tree))
    if out.returncode:
        raise RuntimeError(f"{tree} {scene}: {out.stderr.strip().splitlines()[-1]}")
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r["rate"] = r["tested"] / r["time"]
    return r


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--commit", default="ea184b7")
    p.add_argument("--postures", type=int, default=60)
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", nargs="+", default=list(SCENES))
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "simulation_vs_commit.md"))
    args = p.parse_args(argv)
    old_tree = worktree(args.commit)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    load_start = os.getloadavg()
    rows = ["| scene | old tested/s | new tested/s (self-collision) | new/old | new tested/s (no self-collision) "
            "| new/old | tested old / new / new-no-self |", "|---|---|---|---|---|---|---|"]
    ratios, ratios_free = [], []
    start = time.time()
    for scene in args.scenes:
        runs = {"old": [], "new": [], "free": []}
        for k in range(args.repeats):
            order = [("old", old_tree, True), ("new", ROOT, True), ("free", ROOT, False)]
            if k % 2:
                order.reverse()
            for key, tree, sc in order:
                runs[key].append(measure(tree, scene, args.postures, args.seed, sc))
        med = {k: statistics.median(r["rate"] for r in v) for k, v in runs.items()}
        ratios.append(med["new"] / med["old"])
        ratios_free.append(med["free"] / med["old"])
        row = (f"| {scene} | {med['old']:.0f} | {med['new']:.0f} | {med['new'] / med['old']:.2f} | "
               f"{med['free']:.0f} | {med['free'] / med['old']:.2f} | {runs['old'][0]['tested']} / "
               f"{runs['new'][0]['tested']} / {runs['free'][0]['tested']} |")
        rows.append(row)
        print(row, flush=True)
    load_end = os.getloadavg()
    summary = (f"Median ratio new/old over the scenes: {statistics.median(ratios):.2f} with hand "
               f"self-collision, {statistics.median(ratios_free):.2f} without.")
    print(summary)
    text = [f"# Algorithm 2 rate: this tree ({head}) against {args.commit}, side by side", "",
            f"`python benchmarks/simulation_vs_commit.py --commit {args.commit} --postures {args.postures} "
            f"--repeats {args.repeats} --seed {args.seed}` on {platform.machine()}, Python "
            f"{platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
            f"{time.time() - start:.0f} s; load average {load_start[0]:.1f} at the start, {load_end[0]:.1f} at "
            "the end (2 cores shared with other jobs: rates are noisy; both sides run interleaved, "
            "in alternating order, so they see the same load).", "",
            "Barrett hand, the paper's defaults (μ = 1, m = 8, d_back = 5 mm, loop 'paper'); the same "
            "seeded postures on both sides; rate = tested grasps (≥ 3 contacts, no environment contact) "
            "per second of simulation; median over the repeats. Differences in 'tested' come from the "
            "hand's reach now derived from the URDF (ρh 26 mm smaller: shorter approaches, fewer "
            "back-offs before the start) and from fingers that now stop at each other.", "",
            *rows, "", summary, ""]
    Path(args.out).write_text("\n".join(text), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
