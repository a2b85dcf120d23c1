"""Where a SceneGraph closing's time goes, and the floor its Drake calls put under a plan.

The closing measured is ``SimulationConfig(sweep="scenegraph")``, every step's distances from
SceneGraph queries (the default compiled closing is compared with it in ``sweep.py``).

    python benchmarks/closing_costs.py [--scenes cube mug plane "glass with obstacles"]
                                       [--closings 400] [--iterations 30]

For each scene the closings of a seed-0 plan (the Barrett hand, the paper's defaults, the first
``--closings`` of an ``--iterations``-iteration search) are recorded, then replayed twice in the
same process: once plain (CPU time per closing, best of three passes), once with counters on the
engine (SceneGraph pair queries, pose reads, plant writes = closing iterations, chain steps). The
per-call costs of the Drake calls are measured on the same scene: a pair query right after
another one (no pose update), a plant write followed by one query (the pose update SceneGraph
does on the first query after a write, plus the query), a pose read. From these:

* **in Drake calls**: the time inside the pair queries, pose reads and plant writes, each call
  timed in a second, instrumented replay (the timer's own cost per call, measured on an empty
  call, subtracted): what a closing would
  still cost if everything around the calls were free;
* **Python etc.** = the plain closing time − that (the stepping logic, bounds, contacts).

Writes ``benchmarks/results/closing_costs.md``.
"""

from __future__ import annotations

import argparse
import collections
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from trees import commit_of, dirty

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "closing_costs.md"
SCENES = ("cube", "mug", "plane", "glass with obstacles")


def record(scene: str, iterations: int, closings: int):
    """(planner, [(X_OH, preshape)] of the first closings of a seed-0 plan, its closings per
    evaluated starting posture)."""
    import drake_grasp.grasping.close as close_module
    from drake_grasp.objects import SCENES as SHIPPED
    from drake_grasp.plan import PlanConfig, Planner

    obj, envs = SHIPPED[scene]
    planner = Planner(PlanConfig(object=obj, environment=tuple(envs), mu=1.0, iterations=iterations, seed=0))
    got = []
    original = close_module.Closer.close

    def spy(self, X_OH, preshape, hand_pairs=None):
        if len(got) < closings:
            got.append((np.array(X_OH), np.array(preshape)))
        return original(self, X_OH, preshape, hand_pairs=hand_pairs)

    close_module.Closer.close = spy
    count = [0]

    def counting(self, X_OH, preshape, hand_pairs=None):
        count[0] += 1
        return spy(self, X_OH, preshape, hand_pairs=hand_pairs)

    close_module.Closer.close = counting
    try:
        result = planner.plan(progress=False)
    finally:
        close_module.Closer.close = original
    return planner, got, count[0] / result.evaluations


def timed(sim, got, passes: int = 3) -> float:
    """Best CPU time per closing [s] over ``passes`` replays."""
    best = np.inf
    for _ in range(passes):
        t = time.process_time()
        for X, p in got:
            sim.close(X, p)
        best = min(best, (time.process_time() - t) / len(got))
    return best


def counted(sim, got, passes: int = 3) -> dict:
    """Per closing: pair queries (the first after a plant write apart: it includes SceneGraph's
    pose update), pose reads, plant writes, chain steps, and the time [s] inside each kind of call
    (the least over ``passes`` replays, less the timer's own cost per call)."""
    import drake_grasp.grasping.close as close_module

    n = collections.Counter()
    written = [False]
    clock = time.perf_counter
    engine = sim.engine
    original_use, original_set = engine.use, sim.set_close
    original_advance = close_module.Closer._advance

    def use(query):
        original_use(query)
        pair, pose = engine._pair, engine._pose

        def counted_pair(a, b):
            first = written[0]  # SceneGraph updates the poses on the first query after a write
            written[0] = False
            t = clock()
            try:
                return pair(a, b)
            finally:
                if first:
                    n["update s"] += clock() - t
                    n["updates"] += 1
                else:
                    n["query s"] += clock() - t
                    n["queries"] += 1

        def counted_pose(g):
            t = clock()
            out = pose(g)
            n["pose s"] += clock() - t
            n["pose reads"] += 1
            return out

        engine._pair, engine._pose = counted_pair, counted_pose

    def set_close(pos):
        t = clock()
        original_set(pos)
        n["write s"] += clock() - t
        n["plant writes"] += 1
        written[0] = True

    def advance(self, st, s_new, q):
        n["chain steps"] += 1
        return original_advance(self, st, s_new, q)

    engine.use, sim.set_close = use, set_close
    close_module.Closer._advance = advance
    best = None
    try:
        for _ in range(passes):  # the least time of each kind over the passes (counts are equal)
            n.clear()
            for X, p in got:
                sim.close(X, p)
            best = dict(n) if best is None else {k: min(v, best[k]) for k, v in n.items()}
    finally:
        engine.use, sim.set_close = original_use, original_set
        close_module.Closer._advance = original_advance
        engine.use(sim.query_all)
    n = collections.Counter(best)
    # the timer's own share of each timed call, measured on a call that does nothing
    idle = collections.Counter()

    def nothing(a, b):
        return None

    def timed_nothing(a, b):
        t = clock()
        try:
            return nothing(a, b)
        finally:
            idle["s"] += clock() - t
            idle["n"] += 1

    for _ in range(20000):
        timed_nothing(0, 0)
    timer = idle["s"] / idle["n"]
    for key, count in (("query s", "queries"), ("update s", "updates"), ("pose s", "pose reads"),
                       ("write s", "plant writes")):
        n[key] = max(n[key] - timer * n[count], 0.0)
    return {k: v / len(got) for k, v in n.items()}


def call_costs(sim, got, repeats: int = 2000) -> dict:
    """[s] per call in tight loops: the cheapest pair query of a fingertip geometry (over the
    pieces), a plant write + the first query after it, a pose read."""
    X, p = got[len(got) // 2]
    sim.close(X, p)
    engine = sim.engine
    query = sim.query_close
    pair = query.ComputeSignedDistancePairClosestPoints
    h = sim.closer.moving_geoms[-1]  # a fingertip link's geometry
    g, piece = engine.geoms[h], engine.fixed_ids[0]
    pos = sim.scene.plant.GetPositions(sim._plant_close, sim.hand.model_instance).copy()

    def per_call(fn) -> float:
        t = time.process_time()
        for _ in range(repeats):
            fn()
        return (time.process_time() - t) / repeats

    # the cheapest query of this geometry: over every piece, the best of 3 loops
    out = {"query": min(per_call(lambda: pair(g, f)) for f in engine.fixed_ids for _ in range(3)),
           "pose read": min(per_call(lambda: query.GetPoseInWorld(g)) for _ in range(3))}
    flip = [0]

    def write_and_query():
        flip[0] ^= 1
        pos[-1] += 1e-9 if flip[0] else -1e-9  # a new configuration every time
        sim.set_close(pos)
        pair(g, piece)

    out["write + pose update + query"] = min(per_call(write_and_query) for _ in range(3))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", default=list(SCENES))
    parser.add_argument("--closings", type=int, default=400)
    parser.add_argument("--iterations", type=int, default=30)
    args = parser.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    commit, changed = commit_of(), dirty()
    load_before = os.getloadavg()
    rows = []
    for scene in args.scenes:
        planner, got, per_posture = record(scene, args.iterations, args.closings)
        # the SceneGraph closing's anatomy (the default compiled closing makes few Drake calls:
        # benchmarks/sweep.py compares the two)
        from dataclasses import replace

        from drake_grasp.grasping import GraspSimulator

        sim = GraspSimulator(planner.scene, replace(planner.simulator.config, sweep="scenegraph"))
        t = timed(sim, got)
        c = counted(sim, got)
        cost = call_costs(sim, got)
        drake = c.get("query s", 0.0) + c.get("update s", 0.0) + c.get("pose s", 0.0) + c.get("write s", 0.0)
        # the least the Drake calls can cost: every call at its tight-loop cost
        least = (c.get("plant writes", 0.0) * cost["write + pose update + query"]
                 + c.get("queries", 0.0) * cost["query"] + c.get("pose reads", 0.0) * cost["pose read"])
        rows.append((scene, len(got), t, c, cost, drake, least, per_posture))
        print(f"{scene}: {1e6 * t:.0f} µs per closing, in Drake calls {1e6 * drake:.0f} µs "
              f"({100 * drake / t:.0f} %); per closing {c.get('plant writes', 0):.1f} iterations, "
              f"{c.get('chain steps', 0):.1f} chain steps, {c.get('updates', 0):.1f} pose updates + query "
              f"({1e6 * c.get('update s', 0) / max(c.get('updates', 0), 1e-9):.2f} µs each), "
              f"{c.get('queries', 0):.1f} other queries "
              f"({1e6 * c.get('query s', 0) / max(c.get('queries', 0), 1e-9):.2f} µs each), "
              f"{c.get('pose reads', 0):.1f} pose reads", flush=True)
    load_after = os.getloadavg()
    lines = [
        "# A closing's time: the Drake calls and the Python around them",
        "",
        f"`python benchmarks/closing_costs.py --closings {args.closings} --iterations {args.iterations}` on "
        f"{platform.machine()}, {os.cpu_count()} cores, CPython {platform.python_version()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, commit {commit}"
        f"{' (+ uncommitted changes in drake_grasp/)' if changed else ''}, load average before "
        f"{' '.join(f'{v:.2f}' for v in load_before)}, after {' '.join(f'{v:.2f}' for v in load_after)}.",
        "",
        "Barrett hand, paper defaults; the first closings of a seed-0 plan replayed in one process "
        "(µs per closing: CPU time, best of 3 plain passes, contacts read included). The Drake "
        "columns come from a second, instrumented pass that times every pair query (the first query "
        "after a plant write includes SceneGraph's pose update), pose read and plant write; "
        "\"Python etc.\" is the plain time minus those. The last two columns are single-call "
        "costs on the same scene, in a tight loop: a query right after another, a plant write plus "
        "the query after it.",
        "",
        "| scene | closings | µs per closing | iterations (writes) | chain steps | pose update + query [µs each] "
        "| other queries | µs per query | in updates [µs] | in other queries [µs] | in pose reads [µs] | "
        "in writes [µs] | Drake share | Python etc. [µs] | query alone [µs] | write + update + query [µs] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scene, n, t, c, cost, drake, least, per_posture in rows:
        nq, nu = max(c.get("queries", 0.0), 1e-9), max(c.get("updates", 0.0), 1e-9)
        lines.append(
            f"| {scene} | {n} | {1e6 * t:.0f} | {c.get('plant writes', 0):.1f} | {c.get('chain steps', 0):.1f} | "
            f"{1e6 * c.get('update s', 0) / nu:.1f} | {c.get('queries', 0):.1f} | {1e6 * c.get('query s', 0) / nq:.2f} | "
            f"{1e6 * c.get('update s', 0):.0f} | {1e6 * c.get('query s', 0):.0f} | {1e6 * c.get('pose s', 0):.0f} | "
            f"{1e6 * c.get('write s', 0):.0f} | {100 * drake / t:.0f} % | {1e6 * (t - drake):.0f} | "
            f"{1e6 * cost['query']:.2f} | {1e6 * cost['write + pose update + query']:.2f} |")
    evaluations = 1 + 70 * 5  # the paper's search: 70 iterations of 5 moves
    lines += ["", "What the Drake calls alone cost a 70-iteration plan (351 starting postures × the "
              "closings per posture of the recorded search × the Drake time per closing): "
              "\"measured\" with the calls' in-situ times above, \"least\" with every call at its "
              "tight-loop cost (query alone, write + update + query, pose read), a bound no Python "
              "rewrite around the same calls can beat.", "",
              "| scene | closings per posture | Drake calls per plan, measured [s] | least [s] | "
              "whole closings per plan [s] |", "|---|---|---|---|---|"]
    for scene, n, t, c, cost, drake, least, per_posture in rows:
        k = evaluations * per_posture
        lines.append(f"| {scene} | {per_posture:.1f} | {k * drake:.1f} | {k * least:.1f} | {k * t:.1f} |")
    RESULTS.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
