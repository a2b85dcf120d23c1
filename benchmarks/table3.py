"""Table 3 of the paper, reproduced: the planner on the twelve scenes, side by side.

Runs ``drake_grasp.plan.plan`` (Q_LP objective, μ = 1.0, 70 SA iterations, d_back = 5 mm,
the library's SA defaults) on every scene of ``drake_grasp.objects.SCENES`` for several seeds
and writes ``benchmarks/results/table3.md``: per scene the median (and min–max over seeds) of
the best Q_LP, its r_ball, the search time, the tested and the FC grasps, beside the paper's
row (``PAPER_TABLE3``), and a summary against the targets (an FC grasp on every scene, median
time ≤ 5 s per scene, best r_ball ≥ the paper's on ≥ 9 of 12 scenes).

``--study`` instead runs the SA-parameter study (initial temperature, step size, the step
while no finite cost has been found) on five scenes and writes
``benchmarks/results/sa_study.json``; ``table3.md`` then includes its table.

Usage::

    python benchmarks/table3.py                  # 12 scenes x 3 seeds, writes table3.md
    python benchmarks/table3.py --seeds 5 --jobs 2
    python benchmarks/table3.py --study --jobs 2 # the SA study (~15 min on 2 cores)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
RESULTS = ROOT / "benchmarks" / "results"
STUDY_JSON = RESULTS / "sa_study.json"
STUDY_SCENES = ("cube", "mug", "plane", "horse on table", "glass with obstacles")
#: (label, initial_temperature, step_size, infeasible_step_size)
STUDY_CONFIGS = (
    ("T0 0.1, step 0.1, walk while ∞ (old default)", 0.1, 0.1, 0.1),
    ("T0 0.1, step 0.1, uniform while ∞", 0.1, 0.1, 1.0),
    ("T0 0.02, step 0.1, uniform while ∞", 0.02, 0.1, 1.0),
    ("T0 0.5, step 0.1, uniform while ∞", 0.5, 0.1, 1.0),
    ("T0 0.1, step 0.05, uniform while ∞", 0.1, 0.05, 1.0),
    ("T0 0.1, step 0.25, uniform while ∞", 0.1, 0.25, 1.0),
)


OBJECTIVE_TEXT = {"q_lp": "Q_LP objective", "r_ball": "r_ball objective"}


def run_one(task: tuple) -> dict:
    """One planner run: (scene, seed, annealing overrides or None) -> a row of figures."""
    scene, seed, overrides, objective = (*task, "q_lp")[:4]
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import dataclasses

    from drake_grasp.anneal import AnnealingParams
    from drake_grasp.objects import SCENES
    from drake_grasp.plan import PlanConfig, plan

    obj, envs = SCENES[scene]
    params = AnnealingParams() if not overrides else dataclasses.replace(AnnealingParams(),
                                                                         **overrides)
    result = plan(PlanConfig(object=obj, environment=tuple(envs), mu=1.0, iterations=70,
                             seed=seed, annealing=params, objective=objective), progress=False)
    return {"scene": scene, "seed": seed, "overrides": overrides, "q_lp": result.q_lp,
            "r_ball": result.r_ball, "time_s": result.time_s, "tested": result.tested_grasps,
            "fc": result.fc_grasps, "evaluations": result.evaluations,
            "d_back": result.simulation.d_back}


def _map(tasks, jobs):
    if jobs <= 1:
        return [run_one(t) for t in tasks]
    with ProcessPoolExecutor(jobs) as pool:
        return list(pool.map(run_one, tasks))


def _med(values):
    v = [x for x in values if x is not None]
    return (float(np.median(v)), float(min(v)), float(max(v))) if v else (None, None, None)


def _fmt(stat, digits=3):
    med, lo, hi = stat
    if med is None:
        return "—"
    if digits == 0:
        return f"{med:.0f} ({lo:.0f}–{hi:.0f})"
    return f"{med:.{digits}f} ({lo:.{digits}f}–{hi:.{digits}f})"


def _machine() -> str:
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    commit = subprocess.run(["git", "-C", str(ROOT), "log", "-1", "--format=%h %s"],
                            capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--short", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.split()
    return (f"{platform.machine()}, Python {platform.python_version()}, {os.cpu_count()} cores "
            f"(shared); `uptime` at the end: `{uptime}`; commit `{commit}`"
            + (f" with uncommitted changes in {', '.join(dirty[1::2])}" if dirty else ""))


def table3(rows, seeds, jobs, elapsed) -> tuple[str, dict]:
    from drake_grasp.objects import PAPER_TABLE3, SCENES

    lines = ["| scene | Q_LP | paper | r_ball | paper | time [s] | paper | tested | paper "
             "| FC | paper |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    summary = {"fc_everywhere": [], "time_ok": [], "rball_ok": []}
    for scene in [sc for sc in SCENES if any(r["scene"] == sc for r in rows)]:
        mine = [r for r in rows if r["scene"] == scene]
        paper = PAPER_TABLE3[scene]
        q, rb = _med([r["q_lp"] for r in mine]), _med([r["r_ball"] for r in mine])
        t, n, fc = (_med([r[k] for r in mine]) for k in ("time_s", "tested", "fc"))
        every = all(r["q_lp"] is not None for r in mine)
        summary["fc_everywhere"].append((scene, every))
        summary["time_ok"].append((scene, t[0] <= 5.0))
        summary["rball_ok"].append((scene, rb[0] is not None and rb[0] >= paper["r_ball"]))
        lines.append(f"| {scene} | {_fmt(q)} | {paper['Q_LP']:.3f} | {_fmt(rb)} | "
                     f"{paper['r_ball']:.3f} | {_fmt(t, 1)} | {paper['time_s']:.0f} | "
                     f"{_fmt(n, 0)} | {paper['tested']} | {_fmt(fc, 0)} | {paper['fc']} |")
    return "\n".join(lines), summary


def study_table(study) -> str:
    lines = ["| configuration | " + " | ".join(STUDY_SCENES) + " | median rank |",
             "|---|" + "---|" * (len(STUDY_SCENES) + 1)]
    cells, scores = {}, {}
    for label, *_ in STUDY_CONFIGS:
        for scene in STUDY_SCENES:
            mine = [r for r in study if r["label"] == label and r["scene"] == scene]
            cells[label, scene] = (_med([r["q_lp"] for r in mine])[0],
                                   _med([r["r_ball"] for r in mine])[0],
                                   sum(r["q_lp"] is not None for r in mine), len(mine))
    ranks = {label: [] for label, *_ in STUDY_CONFIGS}
    for scene in STUDY_SCENES:  # rank by median r_ball per scene (higher is better)
        order = sorted(ranks, key=lambda lb: -(cells[lb, scene][1] or -1.0))
        for i, lb in enumerate(order):
            ranks[lb].append(i + 1)
    for label, *_ in STUDY_CONFIGS:
        row = []
        for scene in STUDY_SCENES:
            q, rb, ok, n = cells[label, scene]
            row.append("—" if q is None else f"{q:.3f} / {rb:.3f}" + ("" if ok == n else
                                                                        f" ({ok}/{n} FC)"))
        scores[label] = float(np.median(ranks[label]))
        lines.append(f"| {label} | " + " | ".join(row) + f" | {scores[label]:.0f} |")
    return "\n".join(lines)


def write_markdown(rows, seeds, jobs, elapsed, objective="q_lp") -> str:
    body, s = table3(rows, seeds, jobs, elapsed)
    n = len(s["fc_everywhere"])
    fc_ok = sum(ok for _, ok in s["fc_everywhere"])
    t_ok = sum(ok for _, ok in s["time_ok"])
    rb_ok = sum(ok for _, ok in s["rball_ok"])
    miss = lambda key: ", ".join(sc for sc, ok in s[key] if not ok) or "none"  # noqa: E731
    text = [
        "# Table 3: the planner on the paper's twelve scenes",
        "",
        f"`python benchmarks/table3.py --seeds {seeds} --jobs {jobs} --objective {objective}`: "
        f"`drake_grasp.plan.plan` with the library defaults ({OBJECTIVE_TEXT[objective]}, "
        f"μ = 1.0, m = 8, d_back = 5 mm, 70 SA "
        f"iterations = 351 simulated starting postures), seeds 0–{seeds - 1}. Each cell is the "
        "median over seeds (min–max); r_ball is that of the best grasp (torques / r, as "
        "in the paper). The paper's times are GraspIt! on a 1.7 GHz Pentium-M; ours are the "
        f"search time of one process (wall time of the whole benchmark {elapsed:.0f} s with "
        f"{jobs} parallel runs; with several runs per core, or other load, the times are "
        "inflated: compare benchmarks/results/simulation_sa.md for single-run times).",
        "",
        f"Machine: {_machine()}.",
        "",
        body,
        "",
        "## Summary against the targets",
        "",
        f"- FC grasp found on every seed: {fc_ok} of {n} scenes (missing: {miss('fc_everywhere')}).",
        f"- Median time ≤ 5 s: {t_ok} of {n} scenes (over: {miss('time_ok')}).",
        f"- Median best r_ball ≥ the paper's: {rb_ok} of {n} scenes, target ≥ 9 "
        f"(below: {miss('rball_ok')}).",
        "",
        ("Note: the planner minimizes Q_LP (the paper's cost), not r_ball; r_ball is reported for "
         "the best-Q_LP grasp, as in the paper's Table 3." if objective == "q_lp" else
         "Note: here the planner maximizes r_ball (`--objective r_ball`), Q_LP is that of the "
         "best-r_ball grasp: the paper's table is for the Q_LP objective (table3.md)."),
    ]
    if STUDY_JSON.exists() and objective == "q_lp":
        study = json.loads(STUDY_JSON.read_text())
        text += ["", "## SA parameter study (issue 5)", "", study["header"], "",
                 study_table(study["rows"]), "", study["conclusion"]]
    return "\n".join(text) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 per scene (default 3)")
    p.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    p.add_argument("--study", action="store_true", help="run the SA study instead")
    p.add_argument("--scenes", nargs="+", help="only these scenes (for a quick look)")
    p.add_argument("--out", metavar="STEM", help="write benchmarks/results/STEM.md and .json "
                   "instead of table3 / table3_r_ball (keeps an earlier commit's table)")
    p.add_argument("--objective", choices=tuple(OBJECTIVE_TEXT), default="q_lp",
                   help="the planner's objective (default q_lp, the paper's; r_ball writes "
                        "table3_r_ball.md)")
    args = p.parse_args(argv)
    from drake_grasp.objects import SCENES

    start = time.perf_counter()
    if args.study:
        tasks = [(sc, seed, {"initial_temperature": t0, "step_size": st,
                             "infeasible_step_size": inf})
                 for _, t0, st, inf in STUDY_CONFIGS for sc in (args.scenes or STUDY_SCENES)
                 for seed in range(args.seeds)]
        rows = _map(tasks, args.jobs)
        labels = {(t0, st, inf): lb for lb, t0, st, inf in STUDY_CONFIGS}
        for r in rows:
            o = r["overrides"]
            r["label"] = labels[o["initial_temperature"], o["step_size"], o["infeasible_step_size"]]
        elapsed = time.perf_counter() - start
        header = (f"`python benchmarks/table3.py --study --seeds {args.seeds} --jobs {args.jobs}` "
                  f"({elapsed:.0f} s). Machine: {_machine()}. Each cell: median over seeds "
                  "0–{} of the best Q_LP / its r_ball, 351 evaluations per run for every "
                  "configuration (the uniform proposals while infeasible are ordinary, counted "
                  "evaluations). Median rank: of the median r_ball among the configurations, "
                  "per scene (1 = best).".format(args.seeds - 1))
        RESULTS.mkdir(exist_ok=True)
        STUDY_JSON.write_text(json.dumps({"header": header, "rows": rows,
                                          "conclusion": "(conclusion: see anneal.py)"},
                                         indent=1))
        print(study_table(rows))
        return 0
    scenes = args.scenes or list(SCENES)
    tasks = [(sc, seed, None, args.objective) for sc in scenes for seed in range(args.seeds)]
    rows = _map(tasks, args.jobs)
    elapsed = time.perf_counter() - start
    text = write_markdown(rows, args.seeds, args.jobs, elapsed, args.objective)
    if not args.scenes:
        stem = args.out or ("table3" if args.objective == "q_lp" else "table3_r_ball")
        (RESULTS / f"{stem}.md").write_text(text)
        (RESULTS / f"{stem}.json").write_text(json.dumps(rows, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
