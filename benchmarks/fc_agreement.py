"""Agreement of the paper's FC test (Algorithm 1) with the hull test, Liu's ray shooting and the exact SOCP.

Seeded random grasps: n = 3..8 contacts at points in [-1, 1]³, inward normals aimed at a
random point near the centre and tilted by noise, μ ∈ [0.1, 1.5], m ∈ {4, 8, 16}. Prints a
table and writes ``benchmarks/results/fc_agreement.md``.

    python benchmarks/fc_agreement.py [--grasps 10000] [--seed 0] [--exact 1000]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

from drake_grasp.closure import (
    DEFAULT_FORM,
    FORMS,
    exact_force_closure,
    force_closure,
    hull_force_closure,
    ray_shooting_force_closure,
)
from drake_grasp.contacts import primitive_wrenches
from drake_grasp.metrics import r_ball

RESULTS = Path(__file__).resolve().parent / "results" / "fc_agreement.md"


def random_grasp(rng: np.random.Generator):
    """One random grasp: (points (n, 3), normals (n, 3), mu, m)."""
    n = int(rng.integers(3, 9))
    points = rng.uniform(-1.0, 1.0, size=(n, 3))
    aim = rng.normal(scale=0.3, size=3)
    normals = aim - points
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals += rng.normal(scale=0.4, size=(n, 3))
    mu = float(rng.uniform(0.1, 1.5))
    m = int(rng.choice([4, 8, 16]))
    return points, normals, mu, m


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grasps", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--exact", type=int, default=2000, help="how many of the grasps also get the exact SOCP")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    load_start = " ".join(f"{x:.2f}" for x in os.getloadavg())
    counts = {"fc": 0, "paper_vs_hull": 0, "paper_vs_ray": 0, "lin_fc_not_exact": 0, "exact_checked": 0,
              "cond16": 0, "lp_infeasible": 0, "too_few": 0, "forms_differ": 0}
    other = next(form for form in FORMS if form != DEFAULT_FORM)
    q_gap = 0.0  # largest relative Q_LP difference between the two LP forms
    disagreements = []
    start = time.perf_counter()
    for index in range(args.grasps):
        points, normals, mu, m = random_grasp(rng)
        paper = force_closure(points, normals, mu, m)
        second = force_closure(points, normals, mu, m, form=other)
        if (second.force_closure, second.failed) != (paper.force_closure, paper.failed):
            counts["forms_differ"] += 1
        elif paper.force_closure:
            q_gap = max(q_gap, abs(second.q_lp - paper.q_lp) / paper.q_lp)
        w = primitive_wrenches(points, normals, mu, m)
        hull = hull_force_closure(w)
        ray = ray_shooting_force_closure(w)
        counts["fc"] += paper.force_closure
        if paper.failed == "condition_16":
            counts["cond16"] += 1
        elif paper.failed == "lp_infeasible":
            counts["lp_infeasible"] += 1
        if paper.force_closure != hull:
            counts["paper_vs_hull"] += 1
            disagreements.append((index, len(points), m, mu, paper.force_closure, hull, ray, r_ball(w), paper.failed))
        if paper.force_closure != ray:
            counts["paper_vs_ray"] += 1
        if index < args.exact:
            counts["exact_checked"] += 1
            if paper.force_closure and not exact_force_closure(points, normals, mu):
                counts["lin_fc_not_exact"] += 1
    elapsed = time.perf_counter() - start
    lines = [
        f"# FC-test agreement on {args.grasps} seeded random grasps (seed {args.seed})",
        "",
        f"Machine: {platform.machine()}, {platform.python_implementation()} {platform.python_version()}, commit {commit},",
        f"run {time.strftime('%Y-%m-%d %H:%M')}, load average {load_start} at the start, "
        f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end.",
        "",
        f"n = 3..8, μ ∈ [0.1, 1.5], m ∈ {{4, 8, 16}}; paper = Algorithm 1 (Clarabel, the LP in its {DEFAULT_FORM} form,",
        f"the default; also run in its {other} form), hull = origin strictly inside conv(w_ij) (qhull QJ,",
        "margin 1e-7), ray = Liu's ray shooting (Clarabel, margin 1e-7).",
        "",
        "| quantity | count |",
        "|---|---|",
        f"| grasps | {args.grasps} |",
        f"| FC by the paper's test | {counts['fc']} |",
        f"| not FC: condition (16) failed | {counts['cond16']} |",
        f"| not FC: LP (14) infeasible | {counts['lp_infeasible']} |",
        f"| paper ≠ hull | {counts['paper_vs_hull']} |",
        f"| paper ≠ ray shooting | {counts['paper_vs_ray']} |",
        f"| {DEFAULT_FORM} ≠ {other} form (verdict or failed step) | {counts['forms_differ']} |",
        f"| largest relative Q_LP difference, {DEFAULT_FORM} vs {other} form | {q_gap:.1e} |",
        f"| exact SOCP checked (first grasps) | {counts['exact_checked']} |",
        f"| linearized FC but exact not FC (must be 0) | {counts['lin_fc_not_exact']} |",
        f"| wall time [s] | {elapsed:.1f} |",
    ]
    if disagreements:
        lines += ["", "Disagreements (index, n, m, μ, paper, hull, ray, r_ball, failed):", ""]
        lines += [f"- {d}" for d in disagreements]
    text = "\n".join(lines) + "\n"
    print(text)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)


if __name__ == "__main__":
    main()
