"""Reading contacts and building the evaluated grasp, this tree against an older commit, side by side.

    python benchmarks/contact_reading.py                              # against 8c1e657: cube, mug, plane
    python benchmarks/contact_reading.py --commit 8c1e657 --postures 40 --repeats 3

The work of Algorithm 2 *after* each closing motion: :meth:`ContactReader.read` (SceneGraph's
signed-distance pairs -> contacts: normals, projection onto the true mesh, merge, order) once per
closing, and ``GraspSimulator._evaluate`` (the SimulatedGrasp around the FC test) once per tested
grasp. A git worktree of ``--commit`` is made under ``$TMPDIR`` (or reused). For each scene each
side, in its own subprocess, simulates the same seeded starting postures (Barrett, the paper's
defaults), recording every closing's signed-distance pairs and every evaluation's arguments and
FC result; then replays them: ``read`` on every recorded closing and ``_evaluate`` on every
recorded grasp with the FC test replaced by its recorded result (so only the work around it is
timed), ``--repeats`` times (the fastest pass is kept). The sides run interleaved, in alternating
order. Each side also prints a digest of everything it produced (contacts' links, points,
normals and distances; the grasps' Q_LP, FC, joints and open joints): equal digests mean
bit-identical results. Writes ``benchmarks/results/contact_reading.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import hashlib, json, sys, time
import numpy as np
from drake_grasp.objects import load_scene
from drake_grasp.posture import posture_bounds
from drake_grasp.scene import GraspScene
from drake_grasp.grasping import GraspSimulator, SimulationConfig
scene_name, n, seed, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
obj, env = load_scene(scene_name)
sim = GraspSimulator(GraspScene(obj, environment=env), SimulationConfig())
reads, evals = [], []
read, evaluate, force_closure = sim.contacts.read, sim._evaluate, sim._force_closure
def recording_read(pairs):
    out = read(pairs)
    reads.append(list(pairs))
    return out
def recording_fc(points, normals):
    out = force_closure(points, normals)
    evals[-1][1] = out
    return out
def recording_evaluate(*args):
    evals.append([args, None])
    return evaluate(*args)
sim.contacts.read, sim._force_closure, sim._evaluate = recording_read, recording_fc, recording_evaluate
lo, hi = posture_bounds(obj.radius)
xs = lo + np.random.default_rng(seed).random((n, 7)) * (hi - lo)
for x in xs:
    sim.run(x)
sim.contacts.read, sim._evaluate = read, evaluate
h = hashlib.sha256()
def digest_contacts(contacts):
    for c in contacts:
        h.update(c.link.encode())
        h.update(np.asarray(c.p_OC, dtype=float).tobytes())
        h.update(np.asarray(c.n_OC, dtype=float).tobytes())
        h.update(np.float64(c.distance).tobytes())
    h.update(b"|")
t_read = []
for r in range(repeats):
    start = time.perf_counter()
    for pairs in reads:
        read(pairs)
    t_read.append(time.perf_counter() - start)
for pairs in reads:
    digest_contacts(read(pairs))
results = iter(())
sim._force_closure = lambda points, normals: next(results)
t_eval = []
for r in range(repeats):
    results = iter([fc for _, fc in evals if fc is not None])
    start = time.perf_counter()
    for args, _ in evals:
        evaluate(*args)
    t_eval.append(time.perf_counter() - start)
results = iter([fc for _, fc in evals if fc is not None])
for args, _ in evals:
    g = evaluate(*args)
    digest_contacts(g.contacts)
    h.update(np.float64(g.q_lp).tobytes() + bytes([g.force_closure]))
    h.update(json.dumps([g.joints, g.open_joints, g.stops, list(g.touched)]).encode())
    h.update(np.asarray(g.X_OH, dtype=float).tobytes() + np.asarray(g.preshape, dtype=float).tobytes())
contacts = sum(len(read(p)) for p in reads)
print(json.dumps({"closings": len(reads), "grasps": len(evals), "contacts": contacts,
                  "read_us": 1e6 * min(t_read) / len(reads), "eval_us": 1e6 * min(t_eval) / max(len(evals), 1),
                  "digest": h.hexdigest()[:16]}))
"""

SCENES = ("cube", "mug", "plane")


def worktree(commit: str) -> Path:
    path = Path(tempfile.gettempdir()) / f"drake_grasp-{commit}"
    if not (path / "drake_grasp").is_dir():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), commit],
                       check=True, capture_output=True)
    return path


def measure(tree: Path, scene: str, n: int, seed: int, repeats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", WORKER, scene, str(n), str(seed), str(repeats)],
                         capture_output=True, text=True, env=env, cwd=str(tree))
    if out.returncode:
        raise RuntimeError(f"{tree} {scene}: {out.stderr.strip().splitlines()[-1]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--commit", default="8c1e657")
    p.add_argument("--postures", type=int, default=40)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--rounds", type=int, default=2, help="old/new measurements per scene, alternating")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", nargs="+", default=list(SCENES))
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "contact_reading.md"))
    args = p.parse_args(argv)
    old_tree = worktree(args.commit)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    load_start = os.getloadavg()
    rows = ["| scene | closings / grasps / contacts | read old [µs/closing] | read new | new/old "
            "| evaluate old [µs/grasp] | evaluate new | new/old | identical |",
            "|---|---|---|---|---|---|---|---|---|"]
    start = time.time()
    for scene in args.scenes:
        runs = {"old": [], "new": []}
        for k in range(args.rounds):
            order = [("old", old_tree), ("new", ROOT)]
            if k % 2:
                order.reverse()
            for key, tree in order:
                runs[key].append(measure(tree, scene, args.postures, args.seed, args.repeats))
        best = {k: {f: min(r[f] for r in v) for f in ("read_us", "eval_us")} for k, v in runs.items()}
        o, n = runs["old"][0], runs["new"][0]
        same = len({r["digest"] for v in runs.values() for r in v}) == 1
        row = (f"| {scene} | {o['closings']} / {o['grasps']} / {o['contacts']} | {best['old']['read_us']:.1f} | "
               f"{best['new']['read_us']:.1f} | {best['new']['read_us'] / best['old']['read_us']:.2f} | "
               f"{best['old']['eval_us']:.1f} | {best['new']['eval_us']:.1f} | "
               f"{best['new']['eval_us'] / best['old']['eval_us']:.2f} | {'yes' if same else 'NO'} |")
        rows.append(row)
        print(row, flush=True)
    load_end = os.getloadavg()
    text = [f"# Contact reading and grasp building: this tree ({head}) against {args.commit}, side by side", "",
            f"`python benchmarks/contact_reading.py --commit {args.commit} --postures {args.postures} "
            f"--repeats {args.repeats} --rounds {args.rounds} --seed {args.seed}` on {platform.machine()}, "
            f"{os.cpu_count()} cores, Python {platform.python_version()}, "
            f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {time.time() - start:.0f} s; load average "
            f"{load_start[0]:.1f} at the start, {load_end[0]:.1f} at the end (shared machine; the sides run "
            "interleaved in alternating order; each figure is the fastest of "
            f"{args.rounds} × {args.repeats} passes).", "",
            "Barrett hand, paper defaults; the same seeded postures on both sides. 'read' = "
            "ContactReader.read per closing (SceneGraph pairs -> ordered, merged contacts); 'evaluate' = "
            "GraspSimulator._evaluate per tested grasp with the FC test replaced by its recorded result. "
            "'identical': every run on both sides produced the same digest (bit-identical contacts and "
            "grasps).", "", *rows, ""]
    Path(args.out).write_text("\n".join(text), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
