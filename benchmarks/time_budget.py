"""What a time-limited plan gives: ``plan --time-limit S`` against the full search, per scene.

    python benchmarks/time_budget.py                 # 2 s, the 12 scenes, seed 0
    python benchmarks/time_budget.py --limits 1 2 5 --seeds 0 1 --scenes cube mug plane

Each run is one subprocess (one process, one core, OMP_NUM_THREADS=1): the Barrett hand, the
paper's defaults (μ 1, m 8, the Q_LP objective) on the 12 scenes of ``objects/scenes.json``,
once per ``--limits`` value with that search-time limit, and once with the paper's 70 iterations
and no limit. The table gives the best Q_LP of each (lower is better), the evaluations done,
and the search time. Writes ``benchmarks/results/time_budget.md``.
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

from trees import commit_of, dirty

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "time_budget.md"
SCENES = ("cube", "cylinder", "cone", "sphere", "polyhedron", "flask", "glass", "mug", "pipe",
          "plane", "horse on table", "glass with obstacles")

WORKER = r"""
import json, sys
task = json.loads(sys.argv[1])
from drake_grasp.objects import SCENES
from drake_grasp.plan import PlanConfig, plan
obj, envs = SCENES[task["scene"]]
r = plan(PlanConfig(object=obj, environment=tuple(envs), mu=1.0, seed=task["seed"],
                    time_limit=task["limit"]), progress=False)
print(json.dumps({"q_lp": r.q_lp, "time_s": r.time_s, "evaluations": r.evaluations,
                  "tested": r.tested_grasps, "stopped": r.stopped}))
"""


def run(task: dict) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-c", WORKER, json.dumps(task)], env=env, capture_output=True,
                       text=True, cwd=str(ROOT))
    if p.returncode != 0:
        raise RuntimeError(f"{task}: {p.stderr.strip().splitlines()[-1:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limits", nargs="+", type=float, default=[2.0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--scenes", nargs="+", default=list(SCENES))
    args = parser.parse_args(argv)
    commit, changed = commit_of(), dirty()
    load_before = os.getloadavg()
    limits = [*args.limits, None]
    rows = {}
    for scene in args.scenes:
        for seed in args.seeds:
            for limit in limits:
                r = run({"scene": scene, "seed": seed, "limit": limit})
                rows[scene, seed, limit] = r
                print(f"{scene} seed {seed} limit {limit}: Q_LP {r['q_lp']}, {r['evaluations']} "
                      f"evaluations, {r['time_s']:.2f} s", flush=True)
    load_after = os.getloadavg()

    def fmt(v):
        return "—" if v is None else f"{v:.3f}"

    head = " | ".join(f"Q_LP at {lim:g} s | evaluations at {lim:g} s" for lim in args.limits)
    lines = ["# A time-limited plan (`plan --time-limit S`) against the full search", "",
             f"`python benchmarks/time_budget.py --limits {' '.join(f'{v:g}' for v in args.limits)} "
             f"--seeds {' '.join(map(str, args.seeds))}` on {platform.machine()}, {os.cpu_count()} cores, "
             f"CPython {platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
             f"commit {commit}{' (+ uncommitted changes in drake_grasp/)' if changed else ''}, load average before {' '.join(f'{v:.2f}' for v in load_before)}, after "
             f"{' '.join(f'{v:.2f}' for v in load_after)}.", "",
             "Barrett hand, μ 1, m 8, Q_LP objective (lower is better), one process; the limit counts "
             "search time (set-up excluded). Medians over the seeds.", "",
             f"| scene | {head} | Q_LP, 70 iterations | evaluations | search [s] |",
             "|---|" + "---|---|" * len(args.limits) + "---|---|---|"]
    ratios = {lim: [] for lim in args.limits}
    for scene in args.scenes:
        cells = []
        full = [rows[scene, s, None] for s in args.seeds]
        q_full = statistics.median([r["q_lp"] if r["q_lp"] is not None else float("inf") for r in full])
        for lim in args.limits:
            got = [rows[scene, s, lim] for s in args.seeds]
            q = statistics.median([r["q_lp"] if r["q_lp"] is not None else float("inf") for r in got])
            ratios[lim].append(q / q_full)
            cells.append(f"{fmt(q if q != float('inf') else None)} | "
                         f"{statistics.median([r['evaluations'] for r in got]):.0f}")
        lines.append(f"| {scene} | {' | '.join(cells)} | {fmt(q_full if q_full != float('inf') else None)} | "
                     f"{statistics.median([r['evaluations'] for r in full]):.0f} | "
                     f"{statistics.median([r['time_s'] for r in full]):.2f} |")
    lines.append("")
    for lim in args.limits:
        lines.append(f"At {lim:g} s: median Q_LP / the full search's Q_LP {statistics.median(ratios[lim]):.3f} "
                     f"(max {max(ratios[lim]):.3f}) over {len(args.scenes)} scenes.")
    RESULTS.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
