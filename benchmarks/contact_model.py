"""Contact model benchmark: point (witness) contacts vs contact patches on the same grasps.

    python benchmarks/contact_model.py                         # all twelve scenes, 60 postures each
    python benchmarks/contact_model.py --postures 20 --scenes cube cylinder --tolerances 0.0005

For each scene, ``GraspSimulator.run`` (default SimulationConfig: Q_LP objective, μ = 1,
m = 8) runs on ``--postures`` seeded uniform starting postures x_sp (eq. 21 bounds). Every
closing without environment contact is recorded (palm pose, posture, contacts). Then each is
evaluated twice at that configuration (``scene.set_configuration``):

* **point**: the simulator's contacts (one per link/piece pair), as the planner does;
* **patch**: :func:`drake_grasp.patch.expand_contacts` of those contacts (non-convex objects:
  the vertices projected onto the true mesh with the simulator's projection),

each with the FC test (Algorithm 1, torques about O / r) and, when FC, r_ball of the same
primitive wrenches. A closing is *tested* when it has n ≥ 3 contacts in that model (patches can
turn a 2-link closing into a tested grasp). Reported: tested/FC counts, best Q_LP and the r_ball
of that grasp (Table 3's pair), the best r_ball, median / 90th percentile of r_ball over FC
grasps, the paired change on closings FC in both models, and the cost per grasp
(expand_contacts incl. set_configuration; FC test and r_ball with n point vs. patch contacts).
Writes ``benchmarks/results/contact_model.md`` (``--out``).

The back-off loop and the planner's choices are those of the point model (post-processing), so
"best" here is the best among the same closings, not an SA run with patches.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from drake_grasp.closure import force_closure  # noqa: E402
from drake_grasp.contacts import primitive_wrenches  # noqa: E402
from drake_grasp.metrics import r_ball  # noqa: E402
from drake_grasp.objects import PAPER_TABLE3, SCENES, load_scene  # noqa: E402
from drake_grasp.patch import PatchConfig, expand_contacts  # noqa: E402
from drake_grasp.posture import posture_bounds  # noqa: E402
from drake_grasp.scene import GraspScene  # noqa: E402
from drake_grasp.grasping import GraspSimulator, SimulationConfig  # noqa: E402


def postures(obj, count: int, seed: int) -> np.ndarray:
    lower, upper = posture_bounds(obj.radius)
    rng = np.random.default_rng(seed)
    return lower + rng.random((count, 7)) * (upper - lower)


def closings(sim: GraspSimulator, xs) -> list:
    """(X_OH, posture, contacts) of every closing without environment contact."""
    out = []
    original = sim.close

    def keep(X_OH, spread):
        closed = original(X_OH, spread)
        if not closed.environment_contact:
            out.append((np.array(X_OH, dtype=float), closed.joints,
                        closed.contacts))
        return closed

    sim.close = keep
    try:
        for x in xs:
            sim.run(x)
    finally:
        del sim.close
    return out


def evaluate(contacts, cfg: SimulationConfig, radius: float, timing: dict) -> tuple[float, bool, float | None]:
    if len(contacts) < 3:
        return np.inf, False, None
    p = np.array([c.p_OC for c in contacts])
    n = np.array([c.n_OC for c in contacts])
    t0 = time.perf_counter()
    res = force_closure(p, n, cfg.mu, cfg.edges, reduction_point=0, radius=radius, solver=cfg.solver,
                        validate=False)
    t1 = time.perf_counter()
    timing["fc"] += t1 - t0
    timing["fc_n"] += 1
    rb = None
    if res.force_closure:
        w = primitive_wrenches(p, n, cfg.mu, cfg.edges, center=np.zeros(3), radius=radius, validate=False)
        rb = float(r_ball(w))
        timing["rb"] += time.perf_counter() - t1
        timing["rb_n"] += 1
    return float(res.q_lp), bool(res.force_closure), rb


def summarize(rows: list) -> dict:
    """rows: (q_lp, fc, r_ball, n_contacts) per closing (tested or not)."""
    tested = [r for r in rows if r[3] >= 3]
    fc = [r for r in tested if r[1]]
    out = {"tested": len(tested), "fc": len(fc), "contacts": statistics.mean([r[3] for r in tested]) if tested else 0}
    if fc:
        best = min(fc, key=lambda r: r[0])
        rbs = np.array([r[2] for r in fc])
        out.update(best_q=best[0], rb_at_best=best[2], rb_best=float(rbs.max()), rb_median=float(np.median(rbs)),
                   rb_p90=float(np.percentile(rbs, 90)), q_median=float(np.median([r[0] for r in fc])))
    return out


def run_scene(name: str, count: int, seed: int, tolerances) -> dict:
    obj, env = load_scene(name)
    scene = GraspScene(obj, environment=env)
    cfg = SimulationConfig()
    sim = GraspSimulator(scene, cfg)
    project = sim.contacts.on_mesh if sim.contacts.project else None  # the simulator's own projection
    t0 = time.perf_counter()
    recorded = closings(sim, postures(obj, count, seed))
    sim_s = time.perf_counter() - t0
    point_t = {"fc": 0.0, "fc_n": 0, "rb": 0.0, "rb_n": 0}
    point = [evaluate(c, cfg, sim.radius, point_t) + (len(c),) for _, _, c in recorded]
    result = {"scene": name, "closings": len(recorded), "sim_s": sim_s, "point": summarize(point),
              "point_t": point_t, "patch": {}}
    for tol in tolerances:
        pcfg = PatchConfig(tolerance=tol, contact_tolerance=cfg.contact_tolerance,
                           min_spacing=cfg.merge_distance)
        patch_t = {"fc": 0.0, "fc_n": 0, "rb": 0.0, "rb_n": 0, "expand": 0.0, "expand_n": 0}
        rows = []
        for X, posture, contacts in recorded:
            t1 = time.perf_counter()
            scene.set_configuration(X, posture)
            expanded = expand_contacts(scene, contacts, config=pcfg, project=project)
            patch_t["expand"] += time.perf_counter() - t1
            patch_t["expand_n"] += 1
            rows.append(evaluate(expanded, cfg, sim.radius, patch_t) + (len(expanded),))
        both = [(a, b) for a, b in zip(point, rows) if a[1] and b[1]]
        paired = {}
        if both:
            paired = {"n": len(both),
                      "rb_gain_median": float(np.median([b[2] - a[2] for a, b in both])),
                      "rb_up": float(np.mean([b[2] > a[2] + 1e-9 for a, b in both])),
                      "q_change_median": float(np.median([b[0] - a[0] for a, b in both]))}
        result["patch"][tol] = {"summary": summarize(rows), "timing": patch_t, "paired": paired,
                                "fc_lost": sum(a[1] and not b[1] for a, b in zip(point, rows)),
                                "fc_gained": sum(b[1] and not a[1] for a, b in zip(point, rows))}
    return result


def fmt(x, digits=3):
    return "—" if x is None else f"{x:.{digits}f}"


def us(t, key):
    return 1e6 * t[key] / max(t[f"{key}_n"], 1)


def report(results: list, args) -> str:
    main_tol = args.tolerances[0]
    lines = [
        "# Contact model: point (witness) contacts vs contact patches (GraspIt!-like contact regions)",
        "",
        f"`python benchmarks/contact_model.py --postures {args.postures} --seed {args.seed} --tolerances "
        f"{' '.join(str(t) for t in args.tolerances)}` on {platform.machine()}, Python {platform.python_version()}, "
        f"one thread, {time.strftime('%Y-%m-%d')} (2 shared cores: timings are noisy).",
        "",
        "Same closings in both models (Algorithm 2 with the point model, default SimulationConfig: Q_LP objective, "
        "μ = 1, m = 8; seeded uniform x_sp, not SA). *patch* = `drake_grasp.patch.expand_contacts` with "
        f"tolerance {1e3 * main_tol:g} mm (other PatchConfig defaults: ≤ 6 contacts per link, 2 mm spacing, "
        "4 mm min patch size, 1° tilt). r_ball columns: best-Q_LP grasp's r_ball (Table 3's pair), best r_ball, "
        "median and 90th percentile over the FC grasps.",
        "",
        "| scene | model | tested | FC | contacts/grasp | best Q_LP | its r_ball | best r_ball | median r_ball | "
        "p90 r_ball | paper Q_LP | paper r_ball |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    wins_point = wins_patch = wins_patch_best = wins_point_best = 0
    for r in results:
        paper = PAPER_TABLE3[r["scene"]]
        for label, s in (("point", r["point"]), ("patch", r["patch"][main_tol]["summary"])):
            lines.append(f"| {r['scene']} | {label} | {s['tested']} | {s['fc']} | {s['contacts']:.1f} | "
                         f"{fmt(s.get('best_q'))} | {fmt(s.get('rb_at_best'))} | {fmt(s.get('rb_best'))} | "
                         f"{fmt(s.get('rb_median'))} | {fmt(s.get('rb_p90'))} | {paper['Q_LP']:.3f} | "
                         f"{paper['r_ball']:.3f} |")
        sp, sq = r["point"], r["patch"][main_tol]["summary"]
        wins_point += (sp.get("rb_at_best") or 0) >= paper["r_ball"]
        wins_patch += (sq.get("rb_at_best") or 0) >= paper["r_ball"]
        wins_point_best += (sp.get("rb_best") or 0) >= paper["r_ball"]
        wins_patch_best += (sq.get("rb_best") or 0) >= paper["r_ball"]
    n = len(results)
    lines += [
        "",
        f"Scenes with r_ball ≥ the paper's ({n} scenes): r_ball of the best-Q_LP grasp: point {wins_point}, "
        f"patch {wins_patch}; best r_ball among the FC grasps: point {wins_point_best}, patch {wins_patch_best}.",
        "",
        "## Paired change on the closings FC in both models, and cost",
        "",
        "Δ = patch − point on the same closing. Cost per grasp [µs]: expand = `set_configuration` + "
        "`expand_contacts`; FC test and r_ball per call in each model (more contacts: a larger LP and hull).",
        "",
        "| scene | FC both | median Δr_ball | r_ball up | median ΔQ_LP | FC lost | FC gained | expand µs | "
        "FC µs point | FC µs patch | r_ball µs point | r_ball µs patch |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        p = r["patch"][main_tol]
        pr, t, tp = p["paired"], p["timing"], r["point_t"]
        lines.append(f"| {r['scene']} | {pr.get('n', 0)} | {fmt(pr.get('rb_gain_median'))} | "
                     f"{100 * pr.get('rb_up', 0):.0f} % | {fmt(pr.get('q_change_median'))} | {p['fc_lost']} | "
                     f"{p['fc_gained']} | {us(t, 'expand'):.0f} | {us(tp, 'fc'):.0f} | {us(t, 'fc'):.0f} | "
                     f"{us(tp, 'rb'):.0f} | {us(t, 'rb'):.0f} |")
    if len(args.tolerances) > 1:
        lines += ["", "## Patch tolerance", "",
                  "Best-Q_LP grasp's r_ball / best r_ball / contacts per tested grasp, by `PatchConfig.tolerance`.",
                  "",
                  "| scene | point | " + " | ".join(f"patch {1e3 * t:g} mm" for t in args.tolerances) + " | paper |",
                  "|---|---|" + "---|" * len(args.tolerances) + "---|"]
        for r in results:
            sp = r["point"]
            cells = [f"{fmt(sp.get('rb_at_best'))} / {fmt(sp.get('rb_best'))} / {sp['contacts']:.1f}"]
            for t in args.tolerances:
                s = r["patch"][t]["summary"]
                cells.append(f"{fmt(s.get('rb_at_best'))} / {fmt(s.get('rb_best'))} / {s['contacts']:.1f}")
            lines.append(f"| {r['scene']} | " + " | ".join(cells) + f" | {PAPER_TABLE3[r['scene']]['r_ball']:.3f} |")
    lines += ["", "Simulation time per scene (point model, recording closings): " + ", ".join(
        f"{r['scene']} {r['sim_s']:.1f} s ({r['closings']} closings)" for r in results) + "."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES), metavar="SCENE")
    parser.add_argument("--postures", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tolerances", nargs="+", type=float, default=[5e-4, 1e-4, 1e-3], metavar="M",
                        help="PatchConfig.tolerance values [m]; the first is the main one")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "contact_model.md")
    args = parser.parse_args(argv)
    results = []
    for name in args.scenes:
        r = run_scene(name, args.postures, args.seed, args.tolerances)
        s, q = r["point"], r["patch"][args.tolerances[0]]["summary"]
        print(f"{name}: closings {r['closings']}, point best r_ball {fmt(s.get('rb_best'))} "
              f"(at best Q_LP {fmt(s.get('rb_at_best'))}), patch {fmt(q.get('rb_best'))} "
              f"({fmt(q.get('rb_at_best'))}), paper {PAPER_TABLE3[name]['r_ball']:.3f}", flush=True)
        results.append(r)
    text = report(results, args)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
