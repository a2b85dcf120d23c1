"""The paper's Fig. 5 comparison: Algorithm 1's LP versus Liu's ray-shooting LP, side by side.

Cases: Liu's grasp (§3.2.1) at μ = 0.3 (not FC) and μ = 0.5 (FC), and an 18-contact glass
grasp at μ = 1 (``examples/glass_18_contacts.json``), for m ∈ {4, 8, 12, 16, 20, 30, 50}.
For each: the median wall time per test of the paper's test (condition (16) + LP (14)) and of
the ray-shooting test (rank check + LP), with the same solver (Clarabel and Clp), their ratio,
and the time of r_ball (qhull, QJ). "solve" columns time the solver call alone on the same
program. Both tests use the same solver settings (:data:`CLARABEL_OPTIONS` for Clarabel).
Then the hot path the grasp simulation uses (``force_closure(..., validate=False)``, n = 4,
m = 8, program reused) split into numpy prep (frames, edges, torques), condition (16) and the
solver call (coefficient updates, Solve, reading the result), for both LP forms and for
Clarabel with its stock settings, today's code beside main's before the issue-12 FC work
(``BEFORE``) and ea184b7's; then every FC test of short real plans (cube, mug) run by the
three, checking verdicts and Q_LP. Also reproduces Table 1 (grasp 1) and reports which
conventions do it.

    python benchmarks/fc_test.py [--quick] [--hot-only] [--headline-only]

Prints the tables and writes ``benchmarks/results/fc_test.md``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from drake_grasp.closure import CLARABEL_OPTIONS, ForceClosureLP, RayShootingLP, force_closure
from drake_grasp.contacts import primitive_wrenches
from drake_grasp.metrics import r_ball
from drake_grasp.paths import EXAMPLES_DIR

RESULTS = Path(__file__).resolve().parent / "results" / "fc_test.md"
HEADLINE = Path(__file__).resolve().parent / "results" / "fc_test_headline.md"  # --headline-only reruns
EDGES = (4, 8, 12, 16, 20, 30, 50)


def load(name: str):
    data = json.loads((EXAMPLES_DIR / name).read_text())
    return np.array(data["points"]), np.array(data["normals"]), data


def median_time(fn, budget_s: float, max_reps: int, min_reps: int = 3) -> float:
    """Median wall time of fn() [s]: repeated until the budget or max_reps is spent."""
    fn()  # warm up (builds nothing new: programs are made before)
    times = []
    spent = 0.0
    while len(times) < min_reps or (spent < budget_s and len(times) < max_reps):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
        spent += times[-1]
    return float(np.median(times))


def _load() -> list[str]:
    path = Path("/proc/loadavg")
    return path.read_text().split()[:3] if path.exists() else ["?"] * 3


def us(seconds: float) -> str:
    return f"{seconds * 1e6:.0f}"


def compare(points, normals, mu, m, center, radius, budget, reps):
    n = len(points)
    row = {}
    w = primitive_wrenches(points, normals, mu, m, center=center, radius=radius)
    for solver in ("clarabel", "clp"):
        lp = ForceClosureLP(n, m, solver, form="primal")  # the paper's LP (14)-(15)
        ray = RayShootingLP(n * m, solver, solver_options=CLARABEL_OPTIONS if solver == "clarabel" else None)
        result = lp.solve(points, normals, mu, radius=radius)
        fc_ray = ray.solve(w)
        row[f"paper_{solver}"] = median_time(lambda: lp.solve(points, normals, mu, radius=radius), budget, reps)
        row[f"ray_{solver}"] = median_time(
            lambda: ray.solve(primitive_wrenches(points, normals, mu, m, center=center, radius=radius)), budget, reps)
        if result.failed != "condition_16":  # the program holds this grasp's data
            row[f"paper_solve_{solver}"] = median_time(lambda: lp._solver.Solve(lp.prog, None, lp._options),
                                                       budget, reps)
        row[f"ray_solve_{solver}"] = median_time(lambda: ray._solver.Solve(ray.prog, None, ray._options), budget, reps)
        row["fc"], row["fc_ray"], row["q_lp"] = result.force_closure, fc_ray, result.q_lp
    big = n * m > 400
    row["r_ball"] = median_time(lambda: r_ball(w), budget * (3 if big else 1), 3 if big else reps, min_reps=1)
    row["r_ball_value"] = r_ball(w)
    row["hot_clarabel"] = median_time(
        lambda: force_closure(points, normals, mu, m, radius=radius, validate=False), budget, reps)
    row["hot_clp"] = median_time(
        lambda: force_closure(points, normals, mu, m, radius=radius, solver="clp", validate=False), budget, reps)
    return row


COLLINEAR_POINTS = np.array([[x, 0.0, 0.0] for x in (-1.0, -0.3, 0.4, 1.0)])  # fails condition (16)
COLLINEAR_NORMALS = np.array([[1, 0, 0], [0, 1, 0], [0, -1, 1], [-1, 0, 0]], dtype=float)
STOCK_CLARABEL = {"iterative_refinement_enable": True, "equilibrate_enable": True, "tol_gap_abs": 1e-8,
                  "tol_gap_rel": 1e-8, "tol_feas": 1e-8, "max_step_fraction": 0.99}


BASELINE = "ea184b7"  # the commit whose FC test the hot-path table compares against
# main just before the FC-test speed work of issue 12 (fewer numpy calls in condition (16),
# status by value, solver options held by the program), the second reference
BEFORE = "8c1e657"
# main just before the preparation (frames, W fill, condition (16)'s sector test) was compiled
# (drake_grasp/closure_kernels.py): the same LP and the same bits, in numpy
PREP = "1ed7a63"


def load_baseline(commit: str = BASELINE):
    """drake_grasp.closure as of ``commit``, importable beside today's: closure, contacts and
    metrics written by ``git show`` into a temporary package whose imports point at each other."""
    name = f"fc_baseline_{commit}"
    if name in sys.modules:
        return importlib.import_module(f"{name}.closure")
    root = Path(tempfile.mkdtemp(prefix="fc_baseline_"))
    package = root / name
    package.mkdir()
    (package / "__init__.py").write_text("")
    repo = Path(__file__).resolve().parent.parent
    for module in ("closure", "contacts", "metrics"):
        text = subprocess.run(["git", "-C", str(repo), "show", f"{commit}:drake_grasp/{module}.py"],
                              check=True, capture_output=True, text=True).stdout
        text = re.sub(r"drake_grasp\.(closure|contacts|metrics)\b", name + r".\1", text)
        (package / f"{module}.py").write_text(text)
    sys.path.insert(0, str(root))
    return importlib.import_module(f"{name}.closure")


def hot_path(lps, points, normals, mu, k, rounds, reps):
    """Medians [s] of the parts of ``lp.solve(validate=False)`` and of the whole call, per program.

    Runs the steps solve() runs, in the same order, with a clock between them: numpy prep
    (``_fill``: frames, edges, torques), condition (16), the solver call (``_run_lp``:
    coefficient updates, Solve, reading the result); ``whole`` times ``lp.solve`` itself
    (argument handling and result included). The programs in ``lps`` take turns, ``reps``
    tests each per round, so that they share the machine's load.
    """
    clock = time.perf_counter
    parts = {name: [] for name in lps}
    first = {name: lp.solve(points, normals, mu, reduction_point=k) for name, lp in lps.items()}
    for _ in range(rounds):
        for name, lp in lps.items():
            block = np.empty((reps, 4))
            for rep in range(reps):
                t0 = clock()
                F, arms = lp._fill(points, normals, mu, k, "normal", None)
                t1 = clock()
                ok = lp._condition_16(k, arms)
                t2 = clock()
                if ok:
                    lp._run_lp(k, F[k, 2], t2)
                t3 = clock()
                lp.solve(points, normals, mu, reduction_point=k, validate=False)
                t4 = clock()
                block[rep] = (t1 - t0, t2 - t1, t3 - t2, t4 - t3)
            parts[name].append(block)
    out = {}
    for name, blocks in parts.items():
        prep, c16, lp_call, whole = np.median(np.vstack(blocks), axis=0)
        out[name] = {"prep": prep, "c16": c16, "lp": lp_call, "whole": whole,
                     "fc": first[name].force_closure, "failed": first[name].failed, "q_lp": first[name].q_lp}
    return out


def hot_path_lines(cases, rounds, reps):
    codes = {"today": importlib.import_module("drake_grasp.closure"), BEFORE: load_baseline(BEFORE),
             BASELINE: load_baseline(BASELINE)}
    load_start = " ".join(_load())
    lines = [f"## Hot path: n = 4, m = 8, program reused, `validate=False`, today vs {BEFORE} and {BASELINE}", "",
             "Median per test [µs]; parts timed in sequence inside one loop (their sum differs from the whole",
             "call by the argument handling, the result object and cache effects). Today's program, main's",
             f"before this round of FC-test work ({BEFORE}) and {BASELINE}'s (their closure.py and contacts.py,",
             f"imported from `git show`) take turns in {rounds} rounds of {reps} tests, each code with the same",
             f"LP form: the dual (today's default) or the primal (the paper's, the default of {BEFORE} and",
             f"{BASELINE}), with `CLARABEL_OPTIONS` = `{CLARABEL_OPTIONS}`; stock = Clarabel's own settings.",
             "\"k\" is the reduction contact; \"sectors\": how condition (16) went (a contact's torques fill their",
             "plane, or all are pointed). LOAD", "",
             "| case | k | sectors | solver | form | code | numpy prep | condition (16) | solver call | whole test "
             f"| today / {BEFORE} | today / {BASELINE} |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    configs = [("clarabel", "dual", None, "dual (today's default)"), ("clarabel", "primal", None, "primal (the paper's)"),
               ("clarabel", "primal", STOCK_CLARABEL, "primal, stock settings"), ("clp", "dual", None, "dual"),
               ("clp", "primal", None, "primal")]
    for name, points, normals, mu, k, sectors in cases:
        for solver, form, options, label in configs:
            lps = {code: closure.ForceClosureLP(len(points), 8, solver, options, form=form)
                   for code, closure in codes.items()}
            r = hot_path(lps, points, normals, mu, k, rounds, reps)
            new = r["today"]
            for code in (BEFORE, BASELINE):
                old = r[code]
                assert (new["fc"], new["failed"]) == (old["fc"], old["failed"])
                assert new["q_lp"] == old["q_lp"] or abs(new["q_lp"] - old["q_lp"]) <= 1e-7 * abs(old["q_lp"])
            verdict = "FC" if new["fc"] else new["failed"]
            for code, row in r.items():
                ratios = (f"{new['whole'] / r[BEFORE]['whole']:.2f} | {new['whole'] / r[BASELINE]['whole']:.2f}"
                          if code == "today" else " | ")
                lines.append(f"| {name} ({verdict}) | {k} | {sectors} | {solver} | {label} | {code} | {us(row['prep'])} | "
                             f"{us(row['c16'])} | {us(row['lp'])} | {us(row['whole'])} | {ratios} |")
                print(lines[-1], flush=True)
    load = f"Load average {load_start} at the start of this table, {' '.join(_load())} at its end."
    return [line.replace("LOAD", load) for line in lines]


def headline_lines(cases, rounds, reps):
    """Issue 12's figure: one whole ``force_closure(..., validate=False)`` (n = 4, m = 8, program
    reused) with each code's default LP form and today's other form, all taking turns in every
    round so that they share the machine's load; median and 10th percentile over the rounds."""
    codes = {"today": importlib.import_module("drake_grasp.closure"), PREP: load_baseline(PREP),
             BEFORE: load_baseline(BEFORE), BASELINE: load_baseline(BASELINE)}
    runs = {("today", "dual (default)"): {}, ("today", "primal"): {"form": "primal"},
            (PREP, "dual (default)"): {}, (PREP, "primal"): {"form": "primal"},
            (BEFORE, "primal (its default)"): {}, (BASELINE, "primal (its default)"): {}}
    load_start = " ".join(_load())
    lines = ["## The FC test, n = 4, m = 8, program reused: each code's default side by side", "",
             f"`force_closure(points, normals, mu, 8, validate=False)` as the grasp simulation calls it; the",
             f"codes take turns in each of {rounds} rounds of {reps} tests. Per test [µs]: the median over the",
             "rounds of the thread's CPU time (what the test costs, whatever else runs on the 2 cores), then the",
             "median and 10th percentile of the wall time. LOAD", "",
             "| case | " + " | ".join(f"{code}, {form}" for code, form in runs)
             + f" | today's default / {PREP}'s (CPU) | today's default / {BEFORE}'s (CPU) |",
             "|---|" + "---|" * (len(runs) + 2)]
    for name, points, normals, mu in cases:
        times = {key: [] for key in runs}
        cpu = {key: [] for key in runs}
        for key, kwargs in runs.items():
            codes[key[0]].force_closure(points, normals, mu, 8, validate=False, **kwargs)  # builds the program
        clock, cpu_clock = time.perf_counter, time.thread_time
        for _ in range(rounds):
            for key, kwargs in runs.items():
                test = codes[key[0]].force_closure
                start, cpu_start = clock(), cpu_clock()
                for _ in range(reps):
                    test(points, normals, mu, 8, validate=False, **kwargs)
                times[key].append((clock() - start) / reps)
                cpu[key].append((cpu_clock() - cpu_start) / reps)
        cells = [f"{us(np.median(cpu[key]))}; wall {us(np.median(v))} ({us(np.percentile(v, 10))})"
                 for key, v in times.items()]
        today = np.median(cpu[("today", "dual (default)")])
        prep = today / np.median(cpu[(PREP, "dual (default)")])
        ratio = today / np.median(cpu[(BEFORE, "primal (its default)")])
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {prep:.2f} | {ratio:.2f} |")
        print(lines[-1], flush=True)
    load = f"Load average {load_start} at the start, {' '.join(_load())} at the end."
    return [line.replace("LOAD", load) for line in lines] + [""]


def search_contact_sets(scenes, iterations, seed):
    """The (points, normals, mu, m) of every FC test the simulation runs in short plans of ``scenes``.

    Wraps ``drake_grasp.closure.force_closure`` before the simulation imports it.
    """
    import drake_grasp.closure as closure

    calls, original = [], closure.force_closure

    def recording(points, normals, mu, edges=8, **kwargs):
        calls.append((np.array(points, dtype=float), np.array(normals, dtype=float), mu, edges))
        return original(points, normals, mu, edges, **kwargs)

    closure.force_closure = recording
    try:
        from drake_grasp.plan import PlanConfig, plan

        for scene in scenes:
            plan(PlanConfig(object=scene, iterations=iterations, seed=seed), progress=False)
    finally:
        closure.force_closure = original
    return calls


def search_lines(scenes, iterations, seed, rounds):
    """Today's FC test against main's before this work and ea184b7's on the contact sets of real
    searches: same verdicts and Q_LP, then the mean time per test, side by side."""
    import drake_grasp.closure as closure

    before, baseline = load_baseline(BEFORE), load_baseline(BASELINE)
    calls = search_contact_sets(scenes, iterations, seed)
    paths = {"a plane": 0, "pointed": 0, "all pairs": 0, "not tested": 0}
    structured = closure._structured_16

    def counting(W_flat, skew, plan, *args):
        verdict = structured(W_flat, skew, plan, *args)
        X = W_flat[plan.faces]
        h = np.vecdot(X[0], X[1]).reshape(-1, plan.m)
        eps = 1e-12 * max(float(h.max()), -float(h.min()))
        filled = ((h.min(axis=1) > eps) | (h.max(axis=1) < -eps)).any()
        paths["all pairs" if verdict is None else "a plane" if filled else "pointed"] += 1
        return verdict

    def dual(points, normals, mu, m, **kwargs):
        return force_closure(points, normals, mu, m, form="dual", **kwargs)

    def primal(points, normals, mu, m, **kwargs):
        return force_closure(points, normals, mu, m, form="primal", **kwargs)

    today = ("today", "dual (default)")
    tests = {today: dual, ("today", "primal"): primal,
             (BEFORE, "primal (its default)"): before.force_closure,
             (BASELINE, "primal (its default)"): baseline.force_closure}
    fc = 0
    worst = {key: 0.0 for key in tests}
    for points, normals, mu, m in calls:
        old = baseline.force_closure(points, normals, mu, m, validate=False)
        for key, test in tests.items():
            if key == today:  # how (16) went, counted on today's default
                closure._structured_16 = counting
            new = test(points, normals, mu, m, validate=False)
            closure._structured_16 = structured
            assert (new.force_closure, new.failed) == (old.force_closure, old.failed)
            assert new.q_lp == old.q_lp or abs(new.q_lp - old.q_lp) <= 1e-7 * abs(old.q_lp)
            if old.force_closure:
                worst[key] = max(worst[key], abs(new.q_lp - old.q_lp) / abs(old.q_lp))
            if key == today:
                fc += new.force_closure
                paths["not tested"] += new.failed == "too_few_contacts"
    load_start = " ".join(_load())
    times = {key: [] for key in tests}
    for _ in range(rounds):
        for key, test in tests.items():
            start = time.perf_counter()
            for points, normals, mu, m in calls:
                test(points, normals, mu, m, validate=False)
            times[key].append((time.perf_counter() - start) / len(calls))
    mean = {key: float(np.median(v)) for key, v in times.items()}
    sizes = np.bincount([len(c[0]) for c in calls])
    lines = [f"## The FC test on the contact sets of real searches, today vs {BEFORE} and {BASELINE}", "",
             f"Every `force_closure` call of `plan` on {', '.join(scenes)} ({iterations} SA iterations, seed {seed},",
             f"Q_LP objective): {len(calls)} contact sets, n = "
             + ", ".join(f"{n}: {c}" for n, c in enumerate(sizes) if c) + f"; {fc} FC. Same verdict and failed step",
             f"from all, Q_LP within 1e-7 of {BASELINE}'s. Condition (16) went: "
             + ", ".join(f"{k} {v}" for k, v in paths.items()) + ".",
             f"Mean per test [µs], median of {rounds} passes over the set, the codes taking turns (load average",
             f"{load_start} at the start, {' '.join(_load())} at the end):", "",
             f"| code | LP form | mean per test [µs] | / {BEFORE} | / {BASELINE} | largest Q_LP difference to {BASELINE} |",
             "|---|---|---|---|---|---|"]
    for key, value in mean.items():
        lines.append(f"| {key[0]} | {key[1]} | {us(value)} | {value / mean[(BEFORE, 'primal (its default)')]:.2f} | "
                     f"{value / mean[(BASELINE, 'primal (its default)')]:.2f} | {worst[key]:.1e} |")
    return lines + [""]


def plan_lines(scene, iterations, seed, passes):
    """The FC test's share of a whole plan: one warm Planner, its search run with today's FC test
    and with main's before this work (``drake_grasp.grasping.algorithm2.force_closure`` swapped),
    taking turns; the FC calls are timed inside the plan as the search makes them."""
    import drake_grasp.grasping.algorithm2 as algorithm2
    from drake_grasp.plan import PlanConfig, Planner

    planner = Planner(PlanConfig(object=scene, iterations=iterations, seed=seed))
    original = algorithm2.force_closure
    codes = {"today (dual)": original, f"{BEFORE} (primal)": load_baseline(BEFORE).force_closure}
    rows = {name: [] for name in codes}
    load_start = " ".join(_load())
    for _ in range(passes):
        for name, test in codes.items():
            spent = [0.0, 0]

            def timed(*args, **kwargs):
                start = time.perf_counter()
                try:
                    return test(*args, **kwargs)
                finally:
                    spent[0] += time.perf_counter() - start
                    spent[1] += 1

            algorithm2.force_closure = timed
            try:
                result = planner.plan(progress=False)
            finally:
                algorithm2.force_closure = original
            rows[name].append((result.time_s, spent[0], spent[1], result.q_lp))
    lines = [f"## The FC test inside a plan: {scene}, {iterations} SA iterations, seed {seed}", "",
             f"One warm Planner; the search run {passes} times with each FC test, taking turns (load average",
             f"{load_start} at the start, {' '.join(_load())} at the end). Median over the runs:", "",
             "| FC test | plan search [s] | FC tests | time in the FC test [s] | per test [µs] | share of the search | best Q_LP |",
             "|---|---|---|---|---|---|---|"]
    for name, runs in rows.items():
        total, fc_time, calls, q = (float(np.median([r[i] for r in runs])) for i in range(4))
        lines.append(f"| {name} | {total:.2f} | {calls:.0f} | {fc_time:.2f} | {us(fc_time / calls)} | "
                     f"{fc_time / total:.0%} | {q:.6f} |")
        print(lines[-1], flush=True)
    return lines + [""]


def table_1_lines(points, normals):
    paper_q = np.array([7.758, 12.443, 8.562, 3.109])
    lines = ["## Table 1, grasp 1 (Liu's grasp, μ = 0.5)", "",
             "Q_LP at reduction points c1..c4 (paper: 7.758, 12.443, 8.562, 3.109). Q_LP does not depend",
             "on the torque radius. Closest (m, scaling) over m = 3..40, first edge along an object axis:", "",
             "| m | scaling | c1 | c2 | c3 | c4 | max rel. error |", "|---|---|---|---|---|---|---|"]
    rows = []
    for m in range(3, 41):
        for scaling in ("normal", "unit"):
            q = np.array([force_closure(points, normals, 0.5, m, reduction_point=k, scaling=scaling, solver="clp").q_lp
                          for k in range(4)])
            rows.append((float(np.max(np.abs(q - paper_q) / paper_q)), m, scaling, q))
    rows.sort(key=lambda r: r[0])
    for err, m, scaling, q in rows[:5]:
        lines.append(f"| {m} | {scaling} | " + " | ".join(f"{x:.4f}" for x in q) + f" | {err:.1e} |")
    lines += ["", "r_ball (paper: 0.063) at m = 20 for torque origins and radii (values that round to 0.063 in bold):",
              "", "| edges | torque origin | radius r | r_ball |", "|---|---|---|---|"]
    centroid = points.mean(axis=0)
    for scaling in ("normal", "unit"):
        for origin_name, origin in (("coordinate origin o", np.zeros(3)), ("contact centroid", centroid)):
            dist = np.linalg.norm(points - origin, axis=1)
            for radius_name, radius in (("1", 1.0), ("max_i ‖c_i − origin‖", dist.max()), ("mean_i ‖c_i − origin‖", dist.mean())):
                value = r_ball(primitive_wrenches(points, normals, 0.5, 20, center=origin, radius=radius, scaling=scaling))
                text = f"{value:.4f}"
                if round(value, 3) == 0.063:
                    text = f"**{text}**"
                lines.append(f"| {scaling} | {origin_name} | {radius_name} = {radius:.3f} | {text} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="short time budgets (a smoke run)")
    parser.add_argument("--hot-only", action="store_true", help="only the hot-path table (printed, not written)")
    parser.add_argument("--headline-only", action="store_true",
                        help=f"only the headline table, written to {HEADLINE.name} (for a rerun in a quiet window)")
    args = parser.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    start_load = " ".join(_load())
    budget, reps = (0.05, 20) if args.quick else (0.4, 400)
    hot_rounds, hot_reps = (2, 100) if args.quick else (10, 300)
    liu_p, liu_n, _ = load("liu_grasp.json")
    glass_p, glass_n, glass = load("glass_18_contacts.json")
    hot_cases = [("Liu, μ = 0.5", liu_p, liu_n, 0.5, 0, "a plane"), ("Liu, μ = 0.5", liu_p, liu_n, 0.5, 2, "pointed"),
                 ("Liu, μ = 0.3", liu_p, liu_n, 0.3, 0, "pointed"),
                 ("4 collinear contacts, μ = 1", COLLINEAR_POINTS, COLLINEAR_NORMALS, 1.0, 0, "-")]
    headline = headline_lines([("Liu, μ = 0.3 (not FC: LP infeasible)", liu_p, liu_n, 0.3),
                               ("Liu, μ = 0.5 (FC)", liu_p, liu_n, 0.5)], 4 if args.quick else 30, 100 if args.quick else 200)
    print("\n".join(headline), flush=True)
    if args.headline_only:  # each rerun is added below the earlier ones: the spread is part of the figure
        earlier = HEADLINE.read_text() if HEADLINE.exists() else "# The FC test, n = 4, m = 8: reruns of fc_test.md's headline table\n"
        HEADLINE.write_text(earlier.rstrip("\n") + "\n\n" + "\n".join([
            f"Run: machine {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
            f"commit {commit}, {time.strftime('%Y-%m-%d %H:%M')} (`python benchmarks/fc_test.py --headline-only`).", "",
            *headline]))
        print(f"added a run to {HEADLINE}")
        return
    hot = hot_path_lines(hot_cases, hot_rounds, hot_reps)
    search = search_lines(("cube", "mug"), 3 if args.quick else 10, 0, 2 if args.quick else 5)
    print("\n".join(search), flush=True)
    in_plan = plan_lines("cube", 3 if args.quick else 70, 0, 1 if args.quick else 2)
    if args.hot_only:
        return
    cases = [("Liu, μ = 0.3", liu_p, liu_n, 0.3, np.zeros(3), 1.0),
             ("Liu, μ = 0.5", liu_p, liu_n, 0.5, np.zeros(3), 1.0),
             ("glass n = 18, μ = 1", glass_p, glass_n, 1.0, np.array(glass["center"]), glass["radius"])]
    header = ("| case | m | FC | paper Clarabel [µs] | ray Clarabel [µs] | ratio | paper Clp [µs] | ray Clp [µs] | ratio "
              "| solve only: paper / ray Clarabel [µs] | solve only: paper / ray Clp [µs] | r_ball [µs] |")
    lines = [header, "|" + "---|" * 12]
    ratios = {"clarabel": {}, "clp": {}}
    hot_m8 = {}
    for name, points, normals, mu, center, radius in cases:
        for m in EDGES:
            row = compare(points, normals, mu, m, center, radius, budget, reps)
            if m == 8:
                hot_m8[name] = (row["hot_clarabel"], row["hot_clp"])
            cells = [name, str(m), ("FC" if row["fc"] else "not FC") + ("" if row["fc"] == row["fc_ray"] else " (ray differs!)")]
            for solver in ("clarabel", "clp"):
                ratio = row[f"paper_{solver}"] / row[f"ray_{solver}"]
                ratios[solver].setdefault(name, []).append((m, ratio))
                cells += [us(row[f"paper_{solver}"]), us(row[f"ray_{solver}"]), f"{ratio:.2f}"]
            for solver in ("clarabel", "clp"):
                paper_solve = row.get(f"paper_solve_{solver}")
                cells.append(f"{us(paper_solve) if paper_solve else '-'} / {us(row[f'ray_solve_{solver}'])}")
            cells.append(us(row["r_ball"]))
            lines.append("| " + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
    summary = ["", "Mean ratio paper-test time / ray-shooting time for m ∈ [8, 50] (paper's claim: 0.39 for",
               "μ = 0.3, 0.57 for μ = 0.5, 0.44 for the 18-contact grasp with m ∈ [8, 20]):", "",
               "| case | Clarabel | Clp |", "|---|---|---|"]
    for name, *_ in cases:
        mean = {s: np.mean([r for m, r in ratios[s][name] if m >= 8]) for s in ratios}
        summary.append(f"| {name} | {mean['clarabel']:.2f} | {mean['clp']:.2f} |")
    summary += ["", "Hot path at m = 8 (Liu: n = 4), program reused, `force_closure(..., validate=False)` (the default",
                "dual form), median [µs]:", "",
                "| case | Clarabel | Clp |", "|---|---|---|"]
    for name, (clarabel, clp) in hot_m8.items():
        summary.append(f"| {name} | {us(clarabel)} | {us(clp)} |")
    text = "\n".join([
        "# FC-test timings (paper Fig. 5) and Table 1",
        "",
        f"Machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
        f"commit {commit}, run {time.strftime('%Y-%m-%d %H:%M')}, load average {start_load} at the start, "
        f"{' '.join(_load())} at the end; medians of repeated runs, programs built once.",
        "The machine is shared (2 cores), so absolute figures are noisy; ratios are more stable.",
        "paper = condition (16) + LP (14)-(15) in the paper's primal form (`ForceClosureLP(form=\"primal\").solve`);",
        "ray = rank check + Liu's",
        "LP (`RayShootingLP.solve`, wrenches rebuilt each call, as the paper's test rebuilds its own).",
        "",
        *headline, *in_plan, "## Fig. 5: the paper's test against ray shooting", "", *lines, *summary, "", *hot, "",
        *search,
        *table_1_lines(liu_p, liu_n), "",
    ])
    print("\n".join(summary))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
