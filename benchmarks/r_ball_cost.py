"""What the r_ball objective costs in the search: the lazy posture costs against the strategies before.

Runs real searches (``plan`` with the r_ball objective at the paper's defaults: 70 SA
iterations, one process) and a Q_LP plan of the same seed, records every FC grasp's wrench
set with its SA evaluation, and gives:

* **lazy** (this tree, measured inside the search): each posture's cost is a
  :class:`drake_grasp.quality.PostureRBall`; qhull runs only where a decision needs the
  exact value (a possible new best, a possibly downhill Metropolis move, an uphill one the
  draw does not reject). The time is that of its wrenches, bounds and qhull, wherever the
  search or the annealer asks; the qhull calls are counted;

and, replayed in search order on the recorded wrench sets (the strategies before it):

* **exact**: qhull for every FC grasp (the search at ea184b7);
* **per run**: ``r_ball_if_above(w, best of this Algorithm 2 run so far)`` (the search at
  8c1e657: every SA evaluation gets its exact cost);
* **running best**: ``r_ball_if_above(w, best r_ball of the search so far)``: the grasps that
  cannot beat the best are never measured exactly (a search doing this would need another
  value for the annealer; a lower bound for the others).

"Search w/o r_ball" is the search's time minus the lazy work; the ratio of a strategy is
(search w/o r_ball + its time) / (search w/o r_ball). Every strategy finds the same best r_ball.

    python benchmarks/r_ball_cost.py [--scenes cube mug plane] [--seed 0] [--iterations 70]

Prints a table and writes ``benchmarks/results/r_ball_cost.md``.
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

import drake_grasp.metrics as metrics
import drake_grasp.quality as quality

RESULTS = Path(__file__).resolve().parent / "results" / "r_ball_cost.md"


class Recorder:
    """Times the lazy r_ball work (PostureRBall's methods, outermost calls only), counts qhull,
    and keeps every FC grasp's wrench set with its SA evaluation index."""

    def __init__(self):
        self.wrenches, self.evaluation, self.seconds, self.qhull, self.current = [], [], 0.0, 0, 0
        self._depth = 0
        wrenches, facets = quality._wrenches, metrics.r_ball_facets

        def recorded(grasp, setting):
            w = wrenches(grasp, setting)
            self.wrenches.append(w)
            self.evaluation.append(self.current)
            return w

        def counted(w, **kwargs):
            self.qhull += 1
            return facets(w, **kwargs)

        quality._wrenches, metrics.r_ball_facets = recorded, counted
        for name in ("__init__", "at_least", "resolve"):
            setattr(quality.PostureRBall, name, self._timed(getattr(quality.PostureRBall, name)))

    def _timed(self, f):
        def g(*args, **kwargs):
            if self._depth:
                return f(*args, **kwargs)
            self._depth += 1
            start = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start
                self._depth -= 1
        return g

    def on_step(self, iteration, grasp, best):
        self.current += 1

    def reset(self):
        self.wrenches, self.evaluation, self.seconds, self.qhull, self.current = [], [], 0.0, 0, 0


def replay(wrenches, evaluation, strategy: str):
    """(seconds, qhull calls, best r_ball) of one strategy over the recorded sets, in order."""
    best_search, best_run, run, calls = 0.0, 0.0, None, 0
    start = time.perf_counter()
    for w, e in zip(wrenches, evaluation):
        if e != run:
            run, best_run = e, 0.0
        if strategy == "exact":
            value = metrics.r_ball(w)
            calls += 1
        else:
            threshold = {"per run": best_run, "running best": best_search}[strategy]
            value = metrics.r_ball_if_above(w, threshold, validate=False)
            calls += value is not None
            value = 0.0 if value is None else value
        best_run, best_search = max(best_run, value), max(best_search, value)
    return time.perf_counter() - start, calls, best_search


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", nargs="+", default=["cube", "mug", "plane"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--iterations", type=int, default=70)
    args = parser.parse_args()
    from drake_grasp.objects import SCENES
    from drake_grasp.plan import PlanConfig, plan

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    load = " ".join(Path("/proc/loadavg").read_text().split()[:3]) if Path("/proc/loadavg").exists() else "?"
    strategies = ("exact", "per run", "running best")
    recorder = Recorder()
    rows, ratios = [], {strategy: [] for strategy in ("lazy",) + strategies}
    for scene in args.scenes:
        obj, environment = SCENES[scene]
        config = dict(object=obj, environment=tuple(environment), seed=args.seed, iterations=args.iterations)
        q_lp = plan(PlanConfig(**config, objective="q_lp"), progress=False).time_s
        recorder.reset()
        result = plan(PlanConfig(**config, objective="r_ball"), progress=False, on_step=recorder.on_step)
        base = result.time_s - recorder.seconds
        sets, evaluation = list(recorder.wrenches), list(recorder.evaluation)
        row = {"scene": scene, "q_lp_s": q_lp, "search_s": result.time_s, "base_s": base, "fc": len(sets),
               "evaluations": result.evaluations, "best": result.r_ball,
               "lazy": (recorder.seconds, recorder.qhull)}
        ratios["lazy"].append(result.time_s / base)
        values = [metrics.r_ball(w) for w in sets]
        bounds = [metrics.r_ball_upper_bound(w) for w in sets]
        row["tight"] = np.mean([abs(b - v) <= 1e-7 * max(v, 1e-12) for b, v in zip(bounds, values) if v > 0])
        for strategy in strategies:
            seconds, calls, best = replay(sets, evaluation, strategy)
            assert best == result.r_ball, (scene, strategy, best, result.r_ball)  # the same best r_ball, exactly
            row[strategy] = (seconds, calls)
            ratios[strategy].append((base + seconds) / base)
        rows.append(row)
        print({k: v for k, v in row.items()}, flush=True)
    load_after = " ".join(Path("/proc/loadavg").read_text().split()[:3]) if Path("/proc/loadavg").exists() else "?"
    lines = [
        "# The r_ball objective's cost in the search: lazy posture costs vs the strategies before",
        "",
        f"Machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
        f"commit {commit}, run {time.strftime('%Y-%m-%d %H:%M')}, load average before {load}, after "
        f"{load_after} (2 shared cores).",
        f"`plan` at the paper's defaults ({args.iterations} SA iterations, μ and m from SimulationConfig), seed "
        f"{args.seed}, one process; `python benchmarks/r_ball_cost.py`.",
        "",
        "\"lazy\" is this tree's search, timed inside it (wrenches, bounds, qhull of PostureRBall, wherever",
        "the search or the annealer asks); \"search w/o r_ball\" is the search time minus that. The others are",
        "replayed on the recorded wrench sets of every FC grasp, in search order: exact (qhull for all, as at",
        "ea184b7), per run (`r_ball_if_above(w, best of this back-off loop so far)`, as at 8c1e657) and running",
        "best (`r_ball_if_above(w, best of the search so far)`, not a strategy a search can use alone: it leaves",
        "the annealer without an exact cost). Every one finds the same best r_ball, to the bit.",
        "Ratio = (search w/o r_ball + the strategy's time) / (search w/o r_ball).",
        "",
        "| scene | Q_LP plan [s] | r_ball plan [s] | search w/o r_ball [s] | FC grasps | evaluations | "
        "climb bound = r_ball | lazy: qhull calls, time [s], ratio | exact: qhull calls, time [s], ratio | "
        "per run: qhull calls, time [s], ratio | running best: qhull calls, time [s], ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [r["scene"], f"{r['q_lp_s']:.1f}", f"{r['search_s']:.1f}", f"{r['base_s']:.1f}",
                 str(r["fc"]), str(r["evaluations"]), f"{100 * r['tight']:.0f} %"]
        for strategy in ("lazy",) + strategies:
            seconds, calls = r[strategy]
            cells.append(f"{calls} ({100 * (1 - calls / r['fc']):.0f} % avoided), {seconds:.2f}, "
                         f"{(r['base_s'] + seconds) / r['base_s']:.3f}×")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Median ratio: " + ", ".join(f"{s} {np.median(ratios[s]):.3f}×" for s in ratios) + ".",
              "",
              "Reading it:",
              "",
              "- \"climb bound = r_ball\": the share of FC grasps (r_ball > 0) whose `r_ball_upper_bound`, from the",
              "  fixed directions alone, equals qhull's r_ball (1e-7); the search starts its bounds from the last",
              "  hull's nearest facets too, and climbs only as far as a decision needs.",
              "- Lazy and per run walk alike, seed for seed (the same draws, costs where decided, best grasp);",
              "  lazy's qhull calls are about the accepted Metropolis moves and new bests, the moves whose exact",
              "  value becomes the current or the best one.",
              "- The replays run outside the search (warm caches, no simulation between calls), so they are a",
              "  little cheaper per call than inside it.",
              "- The Q_LP plan and \"search w/o r_ball\" differ because the two objectives walk to different",
              "  postures (a different number of closings and tested grasps), not because of r_ball."]
    text = "\n".join(lines) + "\n"
    print(text)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)


if __name__ == "__main__":
    main()
