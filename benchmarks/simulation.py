"""Grasp-simulation benchmark: Algorithm 2 rate per scene, profile, and the geometric sweep.

    python benchmarks/simulation.py                     # all twelve scenes, 200 postures each
    python benchmarks/simulation.py --postures 50 --scenes cube mug --no-sweep
    python benchmarks/simulation.py --profile mug       # cProfile split for one scene

For each of the paper's twelve scenes (Table 3) the script simulates ``--postures`` seeded
uniform starting postures x_sp (eq. 21 bounds) with Algorithm 2 and reports tested grasps per
second on one core next to the paper's rate (Table 3: tested grasps / time, 1.7 GHz Pentium-M,
GraspIt!). The time split comes from timing the simulator's parts in the same run
(SceneGraph queries, FC LP, the rest: Python). The sweep checks, on every object, every
reported contact against the true mesh (exhaustive ``trimesh.triangles.closest_point``): distance to the surface,
penetration of the hand bodies, environment contacts, and normal agreement with the face
normal where the nearest point lies on a face away from sharp edges. Writes
``benchmarks/results/simulation.md`` (``--out``).
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import platform
import pstats
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from drake_grasp import closure  # noqa: E402
from drake_grasp.objects import PAPER_TABLE3, SCENES, closest_on_mesh, load_scene  # noqa: E402
from drake_grasp.posture import posture_bounds  # noqa: E402
from drake_grasp.grasping import GraspSimulator, SimulationConfig  # noqa: E402
from drake_grasp.scene import GraspScene  # noqa: E402

SHARP = np.radians(10.0)  # mesh edges with a dihedral angle above this are "edges"
EDGE_CLEARANCE = 0.003  # [m] normals are compared only this far from a sharp edge


def postures(obj, count: int, seed: int) -> np.ndarray:
    lower, upper = posture_bounds(obj.radius)
    rng = np.random.default_rng(seed)
    return lower + rng.random((count, len(lower))) * (upper - lower)


class Timed:
    """Wraps a callable and accumulates its wall time."""

    def __init__(self, fn):
        self.fn, self.total, self.calls = fn, 0.0, 0

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.total += time.perf_counter() - start
            self.calls += 1


def rate(scene_name: str, count: int, seed: int, config: SimulationConfig) -> dict:
    obj, env = load_scene(scene_name)
    scene = GraspScene(obj, environment=env)
    sim = GraspSimulator(scene, config)
    xs = postures(obj, count, seed)
    sim.run(xs[0])  # warm the LP cache
    tested = fc = closings = missed = collided = 0
    start = time.perf_counter()
    for x in xs:
        out = sim.run(x)
        tested += out.tested
        fc += out.fc
        closings += out.closings
        missed += out.missed
        collided += out.collided
    elapsed = time.perf_counter() - start
    # the split, in a second run with the parts timed (the wrappers add ~1 µs per call)
    query = Timed(None)
    lp = Timed(closure.force_closure)
    real = {"query_all": sim.query_all, "query_close": sim.query_close}
    real_lp = closure.force_closure

    class Q:  # a QueryObject with its distance query timed
        def __init__(self, inner):
            self.inner = inner

        def ComputeSignedDistancePairwiseClosestPoints(self, max_distance):
            query.fn = self.inner.ComputeSignedDistancePairwiseClosestPoints
            return query(max_distance)

        def ComputeSignedDistancePairClosestPoints(self, id_A, id_B):
            query.fn = self.inner.ComputeSignedDistancePairClosestPoints
            return query(id_A, id_B)

        def __getattr__(self, name):
            return getattr(self.inner, name)

    import drake_grasp.grasping.algorithm2 as simulate_module
    for name, q in real.items():
        setattr(sim, name, Q(q))
    simulate_module.force_closure = lp
    start = time.perf_counter()
    try:
        for x in xs:
            sim.run(x)
    finally:
        for name, q in real.items():
            setattr(sim, name, q)
        simulate_module.force_closure = real_lp
    split_total = time.perf_counter() - start
    paper = PAPER_TABLE3[scene_name]
    return {"scene": scene_name, "postures": count, "tested": tested, "fc": fc, "closings": closings,
            "missed": missed, "collided": collided, "time": elapsed, "rate": tested / elapsed,
            "paper_rate": paper["tested"] / paper["time_s"], "queries": query.calls,
            "query_s": query.total / split_total, "lp_s": lp.total / split_total,
            "us_per_query": 1e6 * query.total / max(query.calls, 1),
            "us_per_lp": 1e6 * lp.total / max(lp.calls, 1)}


def sharp_edge_segments(mesh: trimesh.Trimesh) -> np.ndarray:
    """(k, 2, 3) segments of the mesh edges whose dihedral angle exceeds SHARP."""
    angles = mesh.face_adjacency_angles
    edges = mesh.face_adjacency_edges[angles > SHARP]
    return mesh.vertices[edges]


def segment_distance(p: np.ndarray, seg: np.ndarray) -> float:
    if len(seg) == 0:
        return np.inf
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-30), 0, 1)
    return float(np.linalg.norm(a + t[:, None] * ab - p, axis=1).min())


def sweep(object_name: str, count: int, seed: int, config: SimulationConfig) -> dict:
    """Geometric checks of every grasp the back-off loops report, on the true mesh."""
    scene_name = next(s for s, (o, e) in SCENES.items() if o == object_name)
    obj, env = load_scene(scene_name)
    scene = GraspScene(obj, environment=env)
    sim = GraspSimulator(scene, config)
    mesh = obj.mesh
    segments = sharp_edge_segments(mesh)
    contacts, dist, angle, checked, env_reported, penetration = 0, [], [], 0, 0, []
    samples = {}
    for x in postures(obj, count, seed):
        for g in sim.run(x).grasps:
            env_reported += g.environment_contact
            # hand penetration of the object: signed distances of every link to every piece
            scene.set_configuration(g.X_OH, g.joints)
            pen = min((p.distance for p in scene.hand_object_signed_distances(0.0)), default=0.0)
            penetration.append(min(pen, 0.0))
            if not g.contacts:
                continue
            pts = np.array([c.p_OC for c in g.contacts])
            closest, d, face = closest_on_mesh(mesh, pts)
            for c, q, dd, f in zip(g.contacts, closest, d, face):
                contacts += 1
                dist.append(dd)
                tri = mesh.triangles[f]
                bary = trimesh.triangles.points_to_barycentric(tri[None], q[None])[0]
                interior = bool(np.all(bary > 1e-3))
                if interior and segment_distance(q, segments) > EDGE_CLEARANCE:
                    checked += 1
                    n_face = -mesh.face_normals[f]
                    angle.append(np.degrees(np.arccos(np.clip(n_face @ c.n_OC, -1, 1))))
                    if angle[-1] > 10:
                        samples.setdefault("normal", (c, q, dd, angle[-1]))
    dist, angle = np.array(dist), np.array(angle)
    return {"object": object_name, "postures": count, "contacts": contacts,
            "max_dist_mm": 1e3 * dist.max() if dist.size else 0.0,
            "p99_dist_mm": 1e3 * np.percentile(dist, 99) if dist.size else 0.0,
            "over_1mm": int((dist > 1e-3).sum()),
            "max_pen_mm": max(0.0, -1e3 * min(penetration, default=0.0)),
            "env_reported": env_reported, "normals_checked": checked,
            "max_angle": float(angle.max()) if angle.size else 0.0,
            "p99_angle": float(np.percentile(angle, 99)) if angle.size else 0.0,
            "over_10deg": int((angle > 10).sum())}


def annealing_rates(scenes, iterations: int, seed: int) -> list[str]:
    """Table 3's own measure: a planner run (SA, Table 2) per scene, tested grasps / search time."""
    from drake_grasp.plan import PlanConfig, plan

    rows = ["| scene | SA iterations | postures | tested | FC | time [s] | tested/s | paper tested/s | ratio "
            "| best Q_LP | paper Q_LP | r_ball | paper r_ball |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in scenes:
        obj_name, env = SCENES[name]
        res = plan(PlanConfig(object=obj_name, environment=tuple(env), iterations=iterations, seed=seed),
                   progress=False)
        paper = PAPER_TABLE3[name]
        rate_ = res.tested_grasps / res.time_s
        paper_rate = paper["tested"] / paper["time_s"]
        fmt = (lambda v: "—" if v is None else f"{v:.3f}")
        rows.append(f"| {name} | {iterations} | {res.evaluations} | {res.tested_grasps} | {res.fc_grasps} | "
                    f"{res.time_s:.1f} | {rate_:.0f} | {paper_rate:.1f} | {rate_ / paper_rate:.0f}× | "
                    f"{fmt(res.q_lp)} | {paper['Q_LP']:.3f} | {fmt(res.r_ball)} | {paper['r_ball']:.3f} |")
        print(rows[-1], flush=True)
    return rows


def profile(scene_name: str, count: int, seed: int, config: SimulationConfig) -> str:
    obj, env = load_scene(scene_name)
    sim = GraspSimulator(GraspScene(obj, environment=env), config)
    xs = postures(obj, count, seed)
    sim.run(xs[0])
    prof = cProfile.Profile()
    prof.enable()
    for x in xs:
        sim.run(x)
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(18)
    return out.getvalue()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--postures", type=int, default=200, help="starting postures per scene (default 200)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", nargs="+", default=list(SCENES), help="scene names (default: all twelve)")
    p.add_argument("--solver", default="clarabel", help="FC LP solver: clarabel (default) or clp")
    p.add_argument("--no-sweep", action="store_true", help="skip the geometric sweep")
    p.add_argument("--profile", metavar="SCENE", help="print a cProfile of one scene and exit")
    p.add_argument("--sa", type=int, metavar="ITERATIONS",
                   help="instead: one planner run (SA) per scene with this many iterations (paper: 70), "
                        "written to --out (default results/simulation_sa.md)")
    p.add_argument("--out", default=None, help="output markdown (default benchmarks/results/simulation.md)")
    args = p.parse_args(argv)
    config = SimulationConfig(solver=args.solver)
    results = ROOT / "benchmarks" / "results"
    if args.sa:
        out = Path(args.out or results / "simulation_sa.md")
        lines = ["# Planner runs (SA, Table 2) per scene: Table 3's tested grasps per second", "",
                 f"`python benchmarks/simulation.py --sa {args.sa} --seed {args.seed}` on {platform.machine()}, "
                 f"Python {platform.python_version()}, one thread, {time.strftime('%Y-%m-%d')} (2 shared cores: "
                 "noisy). Each row is `drake_grasp.plan.plan` with the defaults (Q_LP objective, μ = 1, m = 8, "
                 "d_back = 5 mm); rate = tested grasps / search time, as Table 3's tested grasps / time.", ""]
        lines += annealing_rates(args.scenes, args.sa, args.seed)
        out.write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"wrote {out}")
        return 0
    args.out = args.out or str(results / "simulation.md")
    if args.profile:
        print(profile(args.profile, args.postures, args.seed, config))
        return 0
    lines = [f"# Grasp simulation (Algorithm 2): rate per scene and geometric checks",
             "",
             f"`python benchmarks/simulation.py --postures {args.postures} --seed {args.seed}"
             f"{' --solver ' + args.solver if args.solver != 'clarabel' else ''}` on {platform.machine()}, "
             f"Python {platform.python_version()}, one thread, {time.strftime('%Y-%m-%d')}; the machine's 2 "
             "cores are shared with other jobs, so rates are noisy (±20 %).",
             f"SimulationConfig defaults (μ = {config.mu}, m = {config.edges}, d_back = {config.d_back * 1e3:g} mm, "
             f"tolerance {config.approach_tolerance * 1e3:g} mm, contacts within {config.contact_tolerance * 1e3:g} mm, "
             f"single-pair distance queries, LP solver {config.solver}); uniform x_sp in the "
             "eq. 21 box, seeded.",
             "",
             "A *tested grasp* is a closed hand with ≥ 3 contacts and no environment contact, evaluated "
             "by the FC LP (Table 3's \"tested grasps\"); the rate is tested grasps / wall time of all "
             "simulations, including missed approaches, rejected and < 3-contact closings. Paper rate = "
             "Table 3 tested grasps / time (GraspIt!, 1.7 GHz Pentium-M).",
             "",
             "| scene | tested | FC | closings | missed | collided | tested/s | paper tested/s | ratio "
             "| pair queries / tested | µs / query | µs / LP | time in queries | in LP | in Python |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rates = []
    for name in args.scenes:
        r = rate(name, args.postures, args.seed, config)
        rates.append(r["rate"])
        row = (f"| {name} | {r['tested']} | {r['fc']} | {r['closings']} | {r['missed']} | {r['collided']} | "
               f"{r['rate']:.0f} | {r['paper_rate']:.1f} | {r['rate'] / r['paper_rate']:.0f}× | "
               f"{r['queries'] / max(r['tested'], 1):.1f} | {r['us_per_query']:.0f} | {r['us_per_lp']:.0f} | "
               f"{100 * r['query_s']:.0f} % | {100 * r['lp_s']:.0f} % | "
               f"{100 * (1 - r['query_s'] - r['lp_s']):.0f} % |")
        lines.append(row)
        print(row, flush=True)
    median = statistics.median(rates)
    lines += ["", f"**Median over the scenes: {median:.0f} tested grasps per second** (target ≥ 500).", ""]
    print(lines[-2])
    if not args.no_sweep:
        lines += ["## Geometric checks on the true meshes", "",
                  f"{args.postures} postures per object; every grasp the back-off loops evaluated (tested or "
                  "FC). Distances of the contact points to `obj.mesh` (exhaustive `trimesh.triangles.closest_point`; `trimesh.proximity` needs rtree, not installed), the "
                  "deepest penetration of any hand body into any object piece, environment contacts among "
                  "evaluated grasps (must be 0), and the angle between `n_OC` and the inward normal of the "
                  f"nearest mesh face where the nearest point is interior to that face and more than "
                  f"{EDGE_CLEARANCE * 1e3:g} mm from any mesh edge sharper than {np.degrees(SHARP):g}°.", "",
                  "| object | contacts | max dist [mm] | 99 % [mm] | > 1 mm | max penetration [mm] "
                  "| env. contacts | normals checked | max angle [°] | 99 % [°] | > 10° |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        objects = []
        for name in args.scenes:
            o = SCENES[name][0]
            if o not in objects:
                objects.append(o)
        raw_rows = []
        for o in objects:
            s = sweep(o, args.postures, args.seed, config)
            if not load_scene(next(n for n, (ob, e) in SCENES.items() if ob == o))[0].is_convex:
                r = sweep(o, args.postures, args.seed, dataclasses.replace(config, project_contacts=False))
                raw_rows.append(f"| {o} | {r['contacts']} | {r['max_dist_mm']:.3f} | {r['p99_dist_mm']:.3f} | "
                                f"{r['over_1mm']} | {r['max_angle']:.1f} | {r['p99_angle']:.1f} | {r['over_10deg']} |")
            row = (f"| {o} | {s['contacts']} | {s['max_dist_mm']:.3f} | {s['p99_dist_mm']:.3f} | {s['over_1mm']} | "
                   f"{s['max_pen_mm']:.3f} | {s['env_reported']} | {s['normals_checked']} | "
                   f"{s['max_angle']:.2f} | {s['p99_angle']:.2f} | {s['over_10deg']} |")
            lines.append(row)
            print(row, flush=True)
    if not args.no_sweep and raw_rows:
        lines += ["", "Without the projection onto the true mesh (`project_contacts=False`): contacts and normals "
                  "on the CoACD pieces, i.e. the decomposition's own deviation from the mesh.", "",
                  "| object | contacts | max dist [mm] | 99 % [mm] | > 1 mm | max angle [°] | 99 % [°] | > 10° |",
                  "|---|---|---|---|---|---|---|---|"] + raw_rows
    Path(args.out).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
