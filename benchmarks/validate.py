"""Do planned grasps hold in physics? The planner's grasps under each shake protocol.

For every object of Table 3 (the 11 objects, each alone: the horse without its table), every
seed and both objectives, one search keeps its K = 10 best distinct FC grasps
(``PlanConfig(top=10)``). Then, for each (protocol, μ) setting:

* **without** ``--validate``: the planner's best grasp (``top[0]``) is checked;
* **with** ``--validate``: :func:`drake_grasp.validate.select.select_holding` checks the
  candidates in quality order and returns the first that holds (exactly what
  ``plan --validate PROTOCOL --validate-mu MU`` does after the same search; the first
  check is shared with the "without" column).

Settings: each protocol at the planned μ (1.0) and at μ 0.5, and dexgraspbench at its own
μ 0.6 (the acceptance setting). Writes ``benchmarks/results/validate.md`` (and
``validate.json``, every check's score and time) with the machine, the load and the commit.

Usage::

    python benchmarks/validate.py                       # 11 objects x 3 seeds x 2 objectives
    python benchmarks/validate.py --iterations 10 --seeds 0 --objects cube mug --jobs 1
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
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
RESULTS = ROOT / "benchmarks" / "results"
OBJECTS = ("cube", "cylinder", "cone", "sphere", "polyhedron", "flask", "glass", "mug", "pipe",
           "plane", "horse")
OBJECTIVES = ("q_lp", "r_ball")
#: (protocol, μ override): None = the protocol's own (dexgraspbench: 0.6)
SETTINGS = (("dexgraspbench", None), ("dexgraspbench", 1.0), ("dexgraspbench", 0.5),
            ("gravity6", 1.0), ("gravity6", 0.5), ("push", 1.0), ("push", 0.5))
ACCEPTANCE = {("dexgraspbench", None): 0.95, ("gravity6", 0.5): 0.90}
#: The issue's independent shake test (70 iterations, its own validator), for comparison.
BASELINE = (("planned grasps, μ 1.0 (as planned)", "94 %"), ("same grasps, μ 0.5", "83 %"),
            ("same grasps, 10× density", "76 %"), ("random FC grasps (no search)", "64 %"),
            ("random non-FC grasps", "17 %"))


def label(setting) -> str:
    name, mu = setting
    return f"{name} μ {0.6 if mu is None else mu:g}" + (" (own)" if mu is None else "")


def run_task(task) -> list[dict]:
    """One (object, objective, hand): plans every seed, checks every setting."""
    obj_name, objective, seeds, iterations, hand, settings = task
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from drake_grasp.hands.description import load_hand_description
    from drake_grasp.plan import PlanConfig, Planner
    from drake_grasp.validate.cli import resolve_protocol
    from drake_grasp.validate.inputs import planned_from_grasp
    from drake_grasp.validate.physics import ShakeRig
    from drake_grasp.validate.select import VALIDATE_CANDIDATES

    desc = load_hand_description(hand)
    planner = Planner(PlanConfig(object=obj_name, hand=hand, iterations=iterations,
                                 objective=objective, top=VALIDATE_CANDIDATES))
    rigs = {}
    rows = []
    from drake_grasp.errors import DrakeGraspError

    for seed in seeds:
        try:
            planned = planner.plan(seed=seed, progress=False)
        except DrakeGraspError as exc:  # a planner failure is a plan that holds nothing
            print(f"{obj_name} {objective} seed {seed}: planning failed ({exc})", file=sys.stderr)
            rows.append({"object": obj_name, "objective": objective, "seed": seed, "hand": hand,
                         "plan_time_s": float("nan"), "candidates": 0, "error": str(exc),
                         "checks": {label(s): {"best_score": None, "best_holds": False,
                                               "validated_holds": False, "validated_score": None,
                                               "tried": 0, "times": [], "cpu": [], "full_cpu": [],
                                               "validation_time_s": 0.0} for s in settings}})
            continue
        candidates = [planned_from_grasp(r.grasp, desc) for r in planned.top]
        row = {"object": obj_name, "objective": objective, "seed": seed, "hand": hand,
               "plan_time_s": planned.time_s, "candidates": len(candidates), "checks": {}}
        for setting in settings:
            if setting not in rigs:
                proto = resolve_protocol(setting[0], mu=setting[1],
                                         planned_mu=planner.simulation.mu)
                rigs[setting] = ShakeRig(desc, planner.object, proto)
            rig = rigs[setting]
            results = []
            for grasp in candidates:
                results.append(rig.run(grasp))
                if results[-1].holds:
                    break
            first = results[0] if results else None
            chosen = (min(range(len(results)), key=lambda i: (results[i].rank_key(), i))
                      if results else None)
            row["checks"][label(setting)] = {
                "best_score": None if first is None else first.score,
                "best_holds": bool(first is not None and first.holds),
                "validated_holds": bool(chosen is not None and results[chosen].holds),
                "validated_score": None if chosen is None else results[chosen].score,
                "tried": len(results),
                "times": [r.time_s for r in results],
                "cpu": [r.cpu_s for r in results],
                "full_cpu": [r.cpu_s for r in results if r.holds],
                "validation_time_s": sum(r.time_s for r in results),
            }
        rows.append(row)
        print(f"{obj_name} {objective} seed {seed}: " + ", ".join(
            f"{k}: {v['best_score']}/{v['validated_score']}" for k, v in row["checks"].items()),
            file=sys.stderr, flush=True)
    return rows


def pct(values) -> str:
    values = list(values)
    return "—" if not values else f"{100.0 * sum(values) / len(values):.0f} % ({sum(values)}/{len(values)})"


def current_commit() -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip()


def report(rows, args, load_before, load_after, wall) -> str:
    settings, commit = args.settings, args.commit
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                if line.startswith("model name")), platform.processor())
    lines = [
        "# Planned grasps in physics (`drake_grasp.validate`)",
        "",
        f"Generated by `python benchmarks/validate.py {' '.join(sys.argv[1:])}` at commit "
        f"`{commit}`, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        f"Machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"{args.jobs} worker process(es). Load average before: {load_before}; after: "
        f"{load_after}. Wall time {wall / 60:.1f} min.",
        "",
        f"Scale: hand `{args.hand}`, objects {', '.join(args.objects)} (each alone), seeds "
        f"{', '.join(map(str, args.seeds))}, objectives {', '.join(args.objectives)}, "
        f"**{args.iterations} SA iterations** per plan (the paper's 70 did not fit the "
        "shared 2-core machine), K = 10 distinct candidates per plan. Protocol parameters: "
        "`docs/validate.md` (time step 2 ms, point contact, SAP).",
        "",
        "## Holds all six directions",
        "",
        "| setting | objective | without --validate | with --validate | candidates tried (mean) |",
        "|---|---|---|---|---|",
    ]
    for setting in settings:
        key = label(setting)
        for objective in list(args.objectives) + ["both"]:
            sel = [r for r in rows if objective == "both" or r["objective"] == objective]
            checks = [r["checks"][key] for r in sel]
            tried = statistics.mean(c["tried"] for c in checks) if checks else 0
            lines.append(f"| {key} | {objective} | {pct(c['best_holds'] for c in checks)} | "
                         f"{pct(c['validated_holds'] for c in checks)} | {tried:.1f} |")
    lines += ["", "## Acceptance (issue 11)", ""]
    for setting, target in ACCEPTANCE.items():
        if setting not in settings:
            continue
        key = label(setting)
        for objective in ("q_lp", "both"):
            sel = [r for r in rows if objective == "both" or r["objective"] == objective]
            held = [r["checks"][key]["validated_holds"] for r in sel]
            rate = sum(held) / len(held) if held else 0.0
            lines.append(f"- `plan --validate`, {key}, {objective} "
                         f"({len(held)} plans): {100 * rate:.0f} % hold all six — target ≥ "
                         f"{100 * target:.0f} %: **{'met' if rate >= target else 'not met'}**")
    lines += ["", "## Time per check", "",
              "CPU time of the checking process (on this shared machine the wall time is "
              "larger by the load; `validate.json` has both).", "",
              "| setting | median CPU [s] | max CPU [s] | median, grasps that hold (all six simulated) [s] | max, same [s] | median wall [s] |",
              "|---|---|---|---|---|---|"]
    for setting in settings:
        key = label(setting)
        walls = [t for r in rows for t in r["checks"][key]["times"]]
        times = [t for r in rows for t in r["checks"][key]["cpu"]]
        full = [t for r in rows for t in r["checks"][key]["full_cpu"]]
        med = lambda v: f"{statistics.median(v):.2f}" if v else "—"  # noqa: E731
        mx = lambda v: f"{max(v):.2f}" if v else "—"  # noqa: E731
        lines.append(f"| {key} | {med(times)} | {mx(times)} | {med(full)} | {mx(full)} | "
                     f"{med(walls)} |")
    failed = [f"{r['object']} {r['objective']} seed {r['seed']}" for r in rows if "error" in r]
    plan_times = [r["plan_time_s"] for r in rows if "error" not in r]
    val_times = [r["checks"][label(("dexgraspbench", None))]["validation_time_s"] for r in rows]
    # both wall times, measured in the same worker
    if failed:
        lines += ["", f"Planning failed (counted as not holding): {', '.join(failed)} — "
                  + "; ".join(sorted({r['error'] for r in rows if 'error' in r}))]
    lines += ["", f"Search time per plan: median {statistics.median(plan_times):.1f} s; "
              f"`--validate dexgraspbench` adds median {statistics.median(val_times):.1f} s "
              f"(max {max(val_times):.1f} s).", "",
              "## Per object (q_lp objective): seeds holding without / with --validate", "",
              "| object | " + " | ".join(label(s) for s in ACCEPTANCE) + " |",
              "|---|" + "---|" * len(ACCEPTANCE)]
    for obj in args.objects:
        sel = [r for r in rows if r["object"] == obj and r["objective"] == "q_lp"]
        cells = []
        for setting in ACCEPTANCE:
            c = [r["checks"][label(setting)] for r in sel]
            cells.append(f"{sum(x['best_holds'] for x in c)} / {sum(x['validated_holds'] for x in c)} of {len(c)}")
        lines.append(f"| {obj} | " + " | ".join(cells) + " |")
    lines += ["", "## The issue's baseline (an independent shake test, 70 iterations)", "",
              "| | holds 6/6 |", "|---|---|"] + [f"| {a} | {b} |" for a, b in BASELINE]
    lines += ["", "That test used 1.5 N·m / 0.75 N·m drive limits, 500 kg/m³, 1 s loads of "
              "m·9.81 N after a 0.3 s squeeze and 1 ms steps; its μ 1.0 row corresponds to "
              "our gravity6 μ 1.0 without --validate, its μ 0.5 row to gravity6 μ 0.5.", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--iterations", type=int, default=20)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--objects", nargs="+", default=list(OBJECTS))
    p.add_argument("--objectives", nargs="+", default=list(OBJECTIVES))
    p.add_argument("--hand", default="barrett")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--acceptance-only", action="store_true",
                   help="only the two acceptance settings (dexgraspbench μ 0.6, gravity6 μ 0.5)")
    p.add_argument("--out", default=str(RESULTS / "validate.md"))
    args = p.parse_args(argv)
    args.settings = tuple(ACCEPTANCE) if args.acceptance_only else SETTINGS
    load_before = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    args.commit = current_commit()  # the code that runs (taken before the run starts)
    tasks = [(o, obj, args.seeds, args.iterations, args.hand, args.settings) for o in args.objects
             for obj in args.objectives]
    start = time.perf_counter()
    rows = []
    if args.jobs == 1:
        for t in tasks:
            rows += run_task(t)
    else:
        import multiprocessing

        with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as ex:
            for part in ex.map(run_task, tasks):
                rows += part
    wall = time.perf_counter() - start
    load_after = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    out = Path(args.out)
    out.write_text(report(rows, args, load_before, load_after, wall), encoding="utf-8")
    out.with_suffix(".json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    print(out.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
