"""The compiled closing next to the SceneGraph closing, on the same recorded closings.

    python benchmarks/sweep.py [--scenes cube mug plane ...] [--closings 300] [--iterations 30]

For each scene the first ``--closings`` closings (palm pose, preshape) of a seed-0 plan (Barrett
hand, the paper's defaults) are recorded, then replayed in one process through two simulators on
the same scene: ``SimulationConfig(sweep="compiled")`` (the default: the steps in the compiled
loop, :mod:`drake_grasp.grasping.sweep`) and ``sweep="scenegraph"`` (a SceneGraph query for every
distance of every step). Interleaved, best of three passes, CPU time per closing (contacts
read included). Agreement: the share of closings with the same stops, the same touched links,
joints equal within 1e-3 rad/m and the same number of contacts; "apart" counts the closings
whose closed hands have no two checked links within the contact tolerance (where they do,
the closing is redone with hand pairs and which finger reaches which first is a race the two
closings may decide differently).

Writes ``benchmarks/results/sweep.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from trees import commit_of, dirty

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "sweep.md"
SCENES = ("cube", "sphere", "mug", "plane", "pipe", "glass with obstacles", "horse on table")


def record(scene: str, iterations: int, closings: int):
    """(planner, [(X_OH, preshape)]): the first closings of a seed-0 plan."""
    import drake_grasp.grasping.close as close_module
    from drake_grasp.objects import SCENES as SHIPPED
    from drake_grasp.plan import PlanConfig, Planner

    obj, envs = SHIPPED[scene]
    planner = Planner(PlanConfig(object=obj, environment=tuple(envs), mu=1.0, iterations=iterations, seed=0))
    got, original = [], close_module.Closer.close

    def spy(self, X_OH, preshape, hand_pairs=None):
        if len(got) < closings:
            got.append((np.array(X_OH), np.array(preshape)))
        return original(self, X_OH, preshape, hand_pairs=hand_pairs)

    close_module.Closer.close = spy
    try:
        planner.plan(progress=False)
    finally:
        close_module.Closer.close = original
    return planner, got


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", nargs="+", default=list(SCENES))
    parser.add_argument("--closings", type=int, default=300)
    parser.add_argument("--iterations", type=int, default=30)
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from drake_grasp.grasping import GraspSimulator

    load0 = os.getloadavg()
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    rows = []
    for scene in args.scenes:
        planner, got = record(scene, args.iterations, args.closings)
        base = planner.simulator.config
        sims = {"compiled": GraspSimulator(planner.scene, dataclasses.replace(base, sweep="compiled"))}
        sims["scenegraph"] = GraspSimulator(planner.scene, dataclasses.replace(base, sweep="scenegraph"))
        assert sims["compiled"].closer.sweep is not None
        best = {name: np.inf for name in sims}
        outs = {}
        for _ in range(3):
            for name, sim in sims.items():
                t = time.process_time()
                outs[name] = [sim.close(X, p) for X, p in got]
                best[name] = min(best[name], (time.process_time() - t) / len(got))
        a, b = outs["compiled"], outs["scenegraph"]
        engine, scene_ = sims["compiled"].engine, planner.scene
        query = scene_.query_object()
        apart = same_stops = same_touched = same_joints = same_n = 0
        for (X, _), x, y in zip(got, a, b):
            touching = False
            for closed in (x, y):
                scene_.set_configuration(X, closed.joints)
                engine.use(query)
                touching |= min((v for _, _, v in engine.self_distances()), default=1.0) <= base.contact_tolerance
            if touching:
                continue
            apart += 1
            same_stops += x.stops == y.stops
            same_touched += x.touched == y.touched
            same_joints += float(np.abs(x.joints - y.joints).max()) <= 1e-3
            same_n += len(x.contacts) == len(y.contacts)
        rows.append((scene, len(got), 1e6 * best["compiled"], 1e6 * best["scenegraph"],
                     best["scenegraph"] / best["compiled"], apart, same_stops, same_touched, same_joints, same_n))
        print(rows[-1], flush=True)
    load1 = os.getloadavg()
    lines = [
        "# The compiled closing next to the SceneGraph closing",
        "",
        f"`python benchmarks/sweep.py --closings {args.closings} --iterations {args.iterations}` on "
        f"{platform.machine()}, {os.cpu_count()} cores, CPython {platform.python_version()}, {started}, commit "
        f"{commit_of(ROOT)}{' (dirty)' if dirty(ROOT) else ''}, load average before "
        f"{' '.join(f'{v:.2f}' for v in load0)}, after {' '.join(f'{v:.2f}' for v in load1)}.",
        "",
        "Barrett hand, paper defaults; the first closings of a seed-0 plan replayed through "
        "`SimulationConfig(sweep=\"compiled\")` (the default) and `sweep=\"scenegraph\"` on the same "
        "scene, interleaved, best of three passes (CPU time per closing, contacts read from SceneGraph "
        "included in both). Agreement is counted over the closings whose closed hands have no two "
        "checked links within the contact tolerance (\"apart\"); where fingers end at each other the "
        "closing is redone with hand pairs and which finger reaches which first may differ.",
        "",
        "The kernels are compiled (or loaded from numba's cache) when the first planner is built, before "
        "any timing (a first process on a machine compiles them: 20-40 s).",
        "",
        "| scene | closings | compiled [µs] | scenegraph [µs] | speed-up | apart | same stops | same touched "
        "| joints within 1e-3 | same contact count |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scene, n, a_us, b_us, ratio, apart, ss, st, sj, sn in rows:
        pct = (lambda k: f"{k} ({100 * k / apart:.0f} %)") if apart else (lambda k: str(k))
        lines.append(f"| {scene} | {n} | {a_us:.0f} | {b_us:.0f} | {ratio:.2f}× | {apart} | {pct(ss)} | {pct(st)} "
                     f"| {pct(sj)} | {pct(sn)} |")
    RESULTS.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS}", file=sys.stderr)


if __name__ == "__main__":
    main()
