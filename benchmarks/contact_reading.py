"""Reading contacts and building the evaluated grasp, this tree against an older commit, side by side.

    python benchmarks/contact_reading.py              # against bf0ae03: cube, mug, plane, glass with obstacles
    python benchmarks/contact_reading.py --commit bf0ae03 --postures 40 --rounds 10 --plans

The work of Algorithm 2 *after* each closing motion: :meth:`ContactReader.read` (SceneGraph's
signed-distance pairs -> contacts: normals, projection onto the true mesh, merge, order) once per
closing, and ``GraspSimulator._evaluate`` (the SimulatedGrasp around the FC test) once per tested
grasp. For each scene this tree simulates seeded starting postures (Barrett, the paper's
defaults), recording every closing's signed-distance pairs and every evaluation's arguments and
FC result. The old commit's ``grasping/contacts.py`` (with its ``grasping/projection.py``, the
compiled part, where it has one) and ``_evaluate`` (read with ``git show``) then replay them in the same process beside this tree's: ``read`` on every recorded closing and
``_evaluate`` on every recorded grasp with the FC test replaced by its recorded result (only the
work around it is timed), the sides alternating pass by pass, ``--rounds`` times (and, a third
of them, each read after flushing the caches with a 32 MB sum, as in a plan); the figure is
the least CPU time (``time.process_time``: the machine is shared, and wall time counts the other
jobs' turns) per closing or grasp. The sides' outputs are compared bit for bit (points,
normals, distances, links; Q_LP, FC, joints, open joints), and digested.

With ``--plans`` a git worktree of ``--commit`` is made under ``$TMPDIR`` (or reused) and each
side runs a whole plan per scene (the paper's defaults: 70 iterations, Q_LP, seed 0) in its
own subprocess; the table compares tested grasps, Q_LP, the best grasp (a digest of its pose,
joints and contacts), the search time and the CPU time inside read (the first call, which
loads compiled code, apart) and evaluate during the plan (``--plan-commit``: another commit for
this part, e.g. main before a merge, when other parts of the plan changed since ``--commit``). Writes
``benchmarks/results/contact_reading.md``.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import importlib.util
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from trees import worktree

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("cube", "mug", "plane", "glass with obstacles")

PLAN_WORKER = r"""
import hashlib, json, sys, time
import numpy as np
from drake_grasp.grasping.algorithm2 import GraspSimulator
from drake_grasp.grasping.contacts import ContactReader
from drake_grasp.objects import SCENES
from drake_grasp.plan import PlanConfig, plan
cpu = {"read": 0.0, "reads": 0, "read_first": 0.0, "evaluate": 0.0, "fc": 0.0, "grasps": 0}
def timed(f, key, count=None):
    def wrapper(*args):
        start = time.process_time()
        out = f(*args)
        spent = time.process_time() - start
        if count:
            cpu[count] += 1
            if cpu[count] == 1:  # the first call: one-off costs (compiled code loaded from numba's cache)
                cpu[key + "_first"] = spent
                return out
        cpu[key] += spent
        return out
    return wrapper
ContactReader.read = timed(ContactReader.read, "read", "reads")
GraspSimulator._evaluate = timed(GraspSimulator._evaluate, "evaluate", "grasps")
GraspSimulator._force_closure = timed(GraspSimulator._force_closure, "fc")
obj, envs = SCENES[sys.argv[1]]
start = time.process_time()
r = plan(PlanConfig(object=obj, environment=tuple(envs), mu=1.0, iterations=70, seed=0, objective="q_lp"),
         progress=False)
total = time.process_time() - start
h = hashlib.sha256(np.asarray(r.best.X_OH, dtype=float).tobytes() + json.dumps(r.best.joints).encode())
for c in r.best.contacts:
    h.update(c.link.encode() + np.asarray(c.p_OC, dtype=float).tobytes() + np.asarray(c.n_OC, dtype=float).tobytes())
print(json.dumps({"time": r.time_s, "tested": r.tested_grasps, "q_lp": repr(r.q_lp), "best": h.hexdigest()[:16],
                  "cpu": total, "read": cpu["read"] + cpu["read_first"], "read_first": cpu["read_first"],
                  "read_us": 1e6 * cpu["read"] / (cpu["reads"] - 1),
                  "evaluate": cpu["evaluate"] - cpu["fc"]}))
"""


def old_module(commit: str, path: str, name: str, deps: dict | None = None):
    """The file ``path`` of ``commit`` imported as module ``name`` (its imports: this tree's,
    except the modules ``deps`` names (module -> path), which are ``commit``'s too when it has them)."""
    def load(file_path: str, module_name: str):
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:{file_path}"], check=True,
                              capture_output=True, text=True).stdout
        file = Path(tempfile.gettempdir()) / f"{module_name}_{commit}.py"
        if not file.exists() or file.read_text(encoding="utf-8") != text:
            file.write_text(text, encoding="utf-8")
        spec = importlib.util.spec_from_file_location(module_name, file)
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        spec.loader.exec_module(module)
        return module

    saved = {}
    for dep, dep_path in (deps or {}).items():
        exists = subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e", f"{commit}:{dep_path}"],
                                capture_output=True).returncode == 0
        if exists:
            importlib.import_module(dep.rpartition(".")[0])  # the parent package, then swap the module
            saved[dep] = sys.modules.get(dep)
            sys.modules[dep] = load(dep_path, f"{name}_{dep.rpartition('.')[2]}")
    try:
        return load(path, name)
    finally:
        for dep, module in saved.items():
            if module is None:
                sys.modules.pop(dep, None)
            else:
                sys.modules[dep] = module


#: this tree's modules that contacts.py imports and an older commit may have its own version of
CONTACT_DEPS = {"drake_grasp.grasping.projection": "drake_grasp/grasping/projection.py"}


def record(scene: str, n: int, seed: int):
    """This tree's simulator on n seeded postures: (simulator, recorded pairs, [(args, FC result)])."""
    from drake_grasp.grasping import GraspSimulator, SimulationConfig
    from drake_grasp.objects import load_scene
    from drake_grasp.posture import posture_bounds
    from drake_grasp.scene import GraspScene

    obj, env = load_scene(scene)
    sim = GraspSimulator(GraspScene(obj, environment=env), SimulationConfig())
    reads, evals = [], []
    read, evaluate, force_closure = sim.contacts.read, sim._evaluate, sim._force_closure

    def recording_read(pairs):
        reads.append(list(pairs))
        return read(pairs)

    def recording_fc(points, normals):
        out = force_closure(points, normals)
        evals[-1][1] = out
        return out

    def recording_evaluate(*args):
        evals.append([tuple(np.array(a) if isinstance(a, np.ndarray) else a for a in args), None])
        return evaluate(*args)

    sim.contacts.read, sim._force_closure, sim._evaluate = recording_read, recording_fc, recording_evaluate
    lo, hi = posture_bounds(obj.radius)
    for x in lo + np.random.default_rng(seed).random((n, 7)) * (hi - lo):
        sim.run(x)
    del sim.contacts.read, sim._force_closure, sim._evaluate
    return sim, reads, evals


def digest(contact_sets) -> str:
    """A short sha256 of contacts (links, distances, points, normals), in order."""
    h = hashlib.sha256()
    for contacts in contact_sets:
        h.update(b"|")
        for c in contacts:
            h.update(c.link.encode() + np.float64(c.distance).tobytes() + np.asarray(c.p_OC, dtype=float).tobytes()
                     + np.asarray(c.n_OC, dtype=float).tobytes())
    return h.hexdigest()[:16]


def same_contacts(a, b) -> bool:
    return len(a) == len(b) and all(
        x.link == y.link and x.distance == y.distance and np.asarray(x.p_OC).tobytes() == np.asarray(y.p_OC).tobytes()
        and np.asarray(x.n_OC).tobytes() == np.asarray(y.n_OC).tobytes() for x, y in zip(a, b))


def same_grasp(a, b) -> bool:
    return (same_contacts(a.contacts, b.contacts) and repr(a.q_lp) == repr(b.q_lp) and a.force_closure == b.force_closure
            and json.dumps([a.joints, a.open_joints, a.stops, list(a.touched)])
            == json.dumps([b.joints, b.open_joints, b.stops, list(b.touched)])
            and a.X_OH.tobytes() == b.X_OH.tobytes() and a.preshape.tobytes() == b.preshape.tobytes()
            and a.preshape_names == b.preshape_names)


def compare(scene: str, n: int, seed: int, rounds: int, old_contacts, old_evaluate) -> dict:
    sim, reads, evals = record(scene, n, seed)
    new_reader = sim.contacts
    cfg, engine = sim.config, sim.engine
    link_of = {gid: int(engine.link_of[i]) for i, gid in enumerate(engine.geoms)}
    old_reader = old_contacts.ContactReader(sim.scene, link_of, contact_tolerance=cfg.contact_tolerance,
                                            merge_distance=cfg.merge_distance, project=cfg.project_contacts)
    fc = [r for _, r in evals if r is not None]
    results = iter(())
    sim._force_closure = lambda points, normals: next(results)

    def read_pass(reader):
        start = time.process_time()
        for pairs in reads:
            reader.read(pairs)
        return time.process_time() - start

    junk = np.ones(4_000_000)  # 32 MB: more than the caches

    def cold_pass(reader):  # each read after the caches were flushed (as a plan's closing does)
        spent = 0.0
        for pairs in reads:
            junk.sum()
            start = time.process_time()
            reader.read(pairs)
            spent += time.process_time() - start
        return spent

    def eval_pass(evaluate):
        nonlocal results
        results = iter(fc)
        start = time.process_time()
        for args, _ in evals:
            evaluate(*args)
        return time.process_time() - start

    new_eval = sim._evaluate
    old_eval = old_evaluate.__get__(sim)
    best = {"read_old": [], "read_new": [], "cold_old": [], "cold_new": [], "eval_old": [], "eval_new": []}
    for k in range(rounds):
        sides = [("old", old_reader, old_eval), ("new", new_reader, new_eval)]
        for side, reader, evaluate in (sides if k % 2 == 0 else sides[::-1]):
            best[f"read_{side}"].append(read_pass(reader))
            best[f"eval_{side}"].append(eval_pass(evaluate))
            if k < max(rounds // 3, 1):
                best[f"cold_{side}"].append(cold_pass(reader))
    identical_reads = all(same_contacts(old_reader.read(p), new_reader.read(p)) for p in reads)
    results = iter(fc)
    old_grasps = [old_eval(*args) for args, _ in evals]
    results = iter(fc)
    identical_grasps = all(same_grasp(a, new_eval(*args)) for a, (args, _) in zip(old_grasps, evals))
    out = {k: 1e6 * min(v) / max(len(evals) if k.startswith("eval") else len(reads), 1) for k, v in best.items()}
    out.update(closings=len(reads), grasps=len(evals), contacts=sum(len(new_reader.read(p)) for p in reads),
               identical=identical_reads and identical_grasps,
               digest_old=digest(old_reader.read(p) for p in reads), digest_new=digest(new_reader.read(p) for p in reads))
    return out


def run_plan(tree: Path, scene: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", PLAN_WORKER, scene], capture_output=True, text=True, env=env,
                         cwd=str(tree))
    if out.returncode:
        raise RuntimeError(f"{tree} {scene}: {out.stderr.strip().splitlines()[-1]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--commit", default="bf0ae03", help="the old side (default: main before the compiled read)")
    p.add_argument("--postures", type=int, default=40)
    p.add_argument("--rounds", type=int, default=10, help="timed passes per side, alternating")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", nargs="+", default=list(SCENES))
    p.add_argument("--plans", action="store_true", help="also compare whole seed-0 plans (70 iterations)")
    p.add_argument("--plan-commit", help="the old side of --plans (default: --commit)")
    p.add_argument("--plan-rounds", type=int, default=1, help="plans per side and scene, alternating")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "contact_reading.md"))
    args = p.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    old_contacts = old_module(args.commit, "drake_grasp/grasping/contacts.py", "old_contacts", CONTACT_DEPS)
    old_evaluate = old_module(args.commit, "drake_grasp/grasping/algorithm2.py", "old_algorithm2").GraspSimulator._evaluate
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    load_start = os.getloadavg()
    start = time.time()
    rows = ["| scene | closings / grasps / contacts | read old [µs/closing] | read new | new/old "
            "| read after a cache flush old [µs/closing] | new | new/old "
            "| evaluate old [µs/grasp] | evaluate new | new/old | bit-identical | contacts digest old / new |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for scene in args.scenes:
        r = compare(scene, args.postures, args.seed, args.rounds, old_contacts, old_evaluate)
        row = (f"| {scene} | {r['closings']} / {r['grasps']} / {r['contacts']} | {r['read_old']:.1f} | "
               f"{r['read_new']:.1f} | {r['read_new'] / r['read_old']:.2f} | {r['cold_old']:.0f} | "
               f"{r['cold_new']:.0f} | {r['cold_new'] / r['cold_old']:.2f} | {r['eval_old']:.1f} | "
               f"{r['eval_new']:.1f} | {r['eval_new'] / r['eval_old']:.2f} | {'yes' if r['identical'] else 'NO'} | "
               f"{r['digest_old']} / {r['digest_new']} |")
        rows.append(row)
        print(row, flush=True)
    plan_rows = []
    if args.plans:
        old_tree = worktree(args.plan_commit or args.commit)
        plan_rows = ["| scene | tested old / new | Q_LP old | Q_LP new | best grasp old / new | search old [s] "
                     "| search new [s] | plan CPU old / new [s] | read in the plan old / new [s] "
                     "| µs/closing old / new | first read old / new [ms] "
                     "| evaluate w/o FC old / new [s] |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for k, scene in enumerate(args.scenes):
            runs = {"old": [], "new": []}
            for j in range(args.plan_rounds):
                order = [("old", old_tree), ("new", ROOT)]
                for key, tree in (order if (k + j) % 2 == 0 else order[::-1]):
                    runs[key].append(run_plan(tree, scene))
            for key, rs in runs.items():  # the same plan every round; the least of each time
                assert len({(r["tested"], r["q_lp"], r["best"]) for r in rs}) == 1, f"{scene} {key}: plans differ"
            o, n = ({f: (min(r[f] for r in rs) if isinstance(rs[0][f], float) else rs[0][f]) for f in rs[0]}
                    for rs in (runs["old"], runs["new"]))
            row = (f"| {scene} | {o['tested']} / {n['tested']} | {o['q_lp']} | {n['q_lp']} | {o['best']} / "
                   f"{n['best']} | {o['time']:.1f} | {n['time']:.1f} | {o['cpu']:.1f} / {n['cpu']:.1f} | "
                   f"{o['read']:.2f} / {n['read']:.2f} | {o['read_us']:.0f} / {n['read_us']:.0f} | "
                   f"{1e3 * o['read_first']:.0f} / {1e3 * n['read_first']:.0f} | "
                   f"{o['evaluate']:.3f} / {n['evaluate']:.3f} |")
            plan_rows.append(row)
            print(row, flush=True)
    load_end = os.getloadavg()
    text = [f"# Contact reading and grasp building: this tree ({head}) against {args.commit}, side by side", "",
            f"`python benchmarks/contact_reading.py --commit {args.commit} --postures {args.postures} "
            f"--rounds {args.rounds} --seed {args.seed}{' --plans' if args.plans else ''}"
            f"{' --plan-commit ' + args.plan_commit if args.plan_commit else ''}"
            f"{' --plan-rounds ' + str(args.plan_rounds) if args.plans else ''}` on "
            f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy "
            f"{np.__version__}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {time.time() - start:.0f} s; "
            f"load average {load_start[0]:.1f} at the start, {load_end[0]:.1f} at the end (shared machine).", "",
            "Barrett hand, paper defaults, the same recorded closings for both sides, replayed in one process, "
            "the sides alternating pass by pass; each figure is the least CPU time per closing (read) or per "
            "tested grasp (evaluate, the FC test replaced by its recorded result) over the passes. "
            "'after a cache flush': each read follows the sum of a 32 MB array (not timed), as a plan's "
            "read follows a closing motion that evicts its code and data; a third of the passes. "
            "'bit-identical': every contact (link, point, normal, distance) and every grasp (Q_LP, FC, "
            "pose, joints, open joints, stops) of the two sides are equal bit for bit; the digest is a sha256 of "
            "every replayed closing's contacts (link, distance, point, normal bytes) in order.", "", *rows, ""]
    if plan_rows:
        text += [f"Whole plans against {args.plan_commit or args.commit} (Barrett, μ = 1, 70 iterations, Q_LP, "
                 f"seed 0), each in its own subprocess, the sides in alternating order, {args.plan_rounds} "
                 "round(s); every figure is the least over the rounds (wall-clock search times on the shared "
                 "machine are noisy: the read and evaluate ratios above are the measurement). 'read in the plan' and "
                 "'evaluate w/o FC' are the CPU time inside ContactReader.read and GraspSimulator._evaluate "
                 "(less the FC test) during the plan, timed by wrappers: there the caches are cold, so a "
                 "closing's read costs more than in the replay. 'µs/closing' leaves out the first read, "
                 "given apart (it loads the compiled code from numba's on-disk cache once per process).",
                 "", *plan_rows, ""]
    Path(args.out).write_text("\n".join(text), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
