"""What the r_ball objective costs in the search: exact r_ball for every FC grasp versus bound-pruned.

Records the FC grasps of real searches (``plan`` with the r_ball objective at the paper's
defaults: 70 SA iterations, one process), then replays, in search order, on the recorded
wrench sets:

* **exact**: qhull for every FC grasp (what the search does at ea184b7);
* **per run**: ``r_ball_if_above(w, best of this Algorithm 2 run so far)``: exact-preserving,
  every SA evaluation still gets its exact cost (the best r_ball of its back-off loop);
* **Metropolis threshold** (an estimate): ``r_ball_if_above(w, max(run best, r_cur + K T ln u))``
  with u drawn by the annealer before the evaluation: exact for the Metropolis chain (see
  :func:`replay`);
* **running best**: ``r_ball_if_above(w, best r_ball of the search so far)``: the grasps that
  cannot beat the best are never measured exactly (the search must then give the annealer
  another value for them, see ``benchmarks/results/r_ball_cost.md``).

The recording wraps ``drake_grasp.metrics.r_ball`` before the simulation imports it (so every
call the search makes is seen and timed) and counts evaluations with ``plan``'s ``on_step``.
"Search without r_ball" is the recorded search's wall time minus the time spent in those
r_ball calls; the ratio of a strategy is (search without r_ball + the strategy's replay time)
/ (search without r_ball). A plan with the Q_LP objective and the same seed is timed too.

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

RESULTS = Path(__file__).resolve().parent / "results" / "r_ball_cost.md"


class Recorder:
    """Wraps metrics.r_ball: keeps every wrench set with its SA evaluation index, and the time spent."""

    def __init__(self):
        self.original = metrics.r_ball
        self.wrenches, self.evaluation, self.seconds, self.current = [], [], 0.0, 0

    def __call__(self, wrenches, **kwargs):
        start = time.perf_counter()
        value = self.original(wrenches, **kwargs)
        self.seconds += time.perf_counter() - start
        self.wrenches.append(np.array(wrenches, dtype=float))
        self.evaluation.append(self.current)
        return value

    def on_step(self, iteration, grasp, best):
        self.current += 1

    def reset(self):
        self.wrenches, self.evaluation, self.seconds, self.current = [], [], 0.0, 0


def replay(wrenches, evaluation, strategy: str, seed: int = 0):
    """(seconds, qhull calls, best r_ball) of one strategy over the recorded sets, in order.

    ``"metropolis"`` estimates the exact lazy-Metropolis scheme: before each evaluation the
    annealer would draw u and pass the acceptance threshold r_cur + K T ln u (Table 2's K = 1,
    T from T_INITIAL = 0.1 and MU_T = 1.01 per 5 evaluations); r_ball is needed exactly only
    above max(that, the run's best so far). The recorded evaluations were proposed by the
    exact chain, so this is an estimate of the qhull calls, not a replay of that chain.
    """
    rng = np.random.default_rng(seed)
    best_search, best_run, run, calls, current, accept_at = 0.0, 0.0, None, 0, None, 0.0
    start = time.perf_counter()
    for w, e in zip(wrenches, evaluation):
        if e != run:
            if strategy == "metropolis" and run is not None and (current is None or best_run >= accept_at):
                current = best_run  # accepted (infinite -> finite always is)
            run, best_run = e, 0.0
            if strategy == "metropolis" and current is not None:
                level = 0 if e == 0 else (e - 1) // 5 + 1
                temperature = 0.1 / 1.01 ** max(level - 1, 0)
                accept_at = current + temperature * float(np.log(rng.uniform()))
        if strategy == "exact":
            value = metrics.r_ball(w)
            calls += 1
        else:
            threshold = {"per run": best_run, "running best": best_search,
                         "metropolis": max(best_run, accept_at) if current is not None else best_run}[strategy]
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
    recorder = Recorder()
    metrics.r_ball = recorder  # before drake_grasp.simulate (and whatever else) imports it
    from drake_grasp.objects import SCENES
    from drake_grasp.plan import PlanConfig, plan
    import drake_grasp.simulate  # noqa: F401  (binds the recorder if it imports r_ball by name)

    metrics.r_ball = recorder.original

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else ["?"] * 3
    strategies = ("per run", "metropolis", "running best")
    rows, ratios = [], {strategy: [] for strategy in strategies}
    for scene in args.scenes:
        obj, environment = SCENES[scene]
        config = dict(object=obj, environment=tuple(environment), seed=args.seed, iterations=args.iterations)
        q_lp = plan(PlanConfig(**config, objective="q_lp"), progress=False).time_s
        recorder.reset()
        metrics.r_ball = recorder
        result = plan(PlanConfig(**config, objective="r_ball"), progress=False, on_step=recorder.on_step)
        metrics.r_ball = recorder.original  # the replays call the real one
        base = result.time_s - recorder.seconds
        sets, evaluation = recorder.wrenches, recorder.evaluation
        exact_s, _, exact_best = replay(sets, evaluation, "exact")
        values = [metrics.r_ball(w) for w in sets]
        bounds = [metrics.r_ball_upper_bound(w) for w in sets]
        tight = np.mean([abs(b - v) <= 1e-7 * max(v, 1e-12) for b, v in zip(bounds, values) if v > 0])
        row = {"scene": scene, "q_lp_s": q_lp, "search_s": result.time_s, "rball_s": recorder.seconds, "base_s": base,
               "fc": len(sets), "evaluations": result.evaluations, "tight": tight, "exact_s": exact_s,
               "best": result.r_ball}
        for strategy in strategies:
            seconds, calls, best = replay(sets, evaluation, strategy, args.seed)
            assert best == exact_best, (scene, strategy, best, exact_best)  # the same best r_ball, exactly
            row[strategy] = (seconds, calls)
            ratios[strategy].append((base + seconds) / base)
        rows.append(row)
        print(row, flush=True)
    lines = [
        "# The r_ball objective's cost in the search: exact for every FC grasp vs bound-pruned",
        "",
        f"Machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
        f"commit {commit}, run {time.strftime('%Y-%m-%d %H:%M')}, load average {' '.join(load)} (2 shared cores).",
        f"`plan` at the paper's defaults ({args.iterations} SA iterations, μ and m from SimulationConfig), seed "
        f"{args.seed}, one process; `python benchmarks/r_ball_cost.py`.",
        "",
        "Recorded: the r_ball search's FC grasps (every one gets r_ball at ea184b7); \"r_ball in search\" is",
        "the time those qhull calls took inside the search, \"search w/o r_ball\" the search time minus it.",
        "Replayed on the recorded wrench sets in search order: exact (qhull for all), per run",
        "(`r_ball_if_above(w, best of this back-off loop so far)`, exact-preserving) and running best",
        "(`r_ball_if_above(w, best of the search so far)`). Every strategy finds the same best r_ball.",
        "Ratio = (search w/o r_ball + replay) / (search w/o r_ball); the exact ratio is the recorded search's own.",
        "",
        "| scene | Q_LP plan [s] | r_ball plan [s] | r_ball in search [s] | search w/o r_ball [s] | FC grasps | "
        "bound = r_ball | exact: replay [s], ratio | per run: qhull calls, replay [s], ratio | "
        "Metropolis threshold (estimate): qhull calls, replay [s], ratio | running best: qhull calls, replay [s], ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [r["scene"], f"{r['q_lp_s']:.1f}", f"{r['search_s']:.1f}", f"{r['rball_s']:.2f}", f"{r['base_s']:.1f}",
                 str(r["fc"]), f"{100 * r['tight']:.0f} %",
                 f"{r['exact_s']:.2f}, {r['search_s'] / r['base_s']:.2f}×"]
        for strategy in strategies:
            seconds, calls = r[strategy]
            cells.append(f"{calls} ({100 * (1 - calls / r['fc']):.0f} % avoided), {seconds:.2f}, "
                         f"{(r['base_s'] + seconds) / r['base_s']:.2f}×")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Median ratio: " + ", ".join(f"{s} {np.median(ratios[s]):.2f}×" for s in strategies) + ".",
              "",
              "Reading it:",
              "",
              "- \"bound = r_ball\": the share of FC grasps whose `r_ball_upper_bound` equals qhull's r_ball (1e-7).",
              "- Per run is exact-preserving (the annealer sees the same costs, the same grasps come out seed",
              "  for seed); it still runs qhull about once per SA evaluation that has an FC grasp.",
              "- The Metropolis threshold needs the annealer to draw its uniform number before the evaluation and",
              "  pass r_cur + K·T·ln u down (same chain, another random stream); the figures are an estimate on",
              "  the recorded evaluations (`replay`).",
              "- Running best prunes the most but leaves the annealer without an exact cost for runs it rules out.",
              "- The Q_LP plan and \"search w/o r_ball\" differ because the two objectives walk to different",
              "  postures (a different number of closings and tested grasps), not because of r_ball."]
    text = "\n".join(lines) + "\n"
    print(text)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)


if __name__ == "__main__":
    main()
