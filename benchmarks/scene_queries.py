"""Per-configuration cost of the grasp scene's queries on the shipped objects.

For each object, seeded random hand configurations are drawn with the palm on a shell around
the object (centre distance uniform in [0.3 r, r + 0.12 m], z_H toward the centre, random
roll, spread and proximal angles), so that a mix of collision-free, near and penetrating
configurations is timed. Each query is timed right after ``set_configuration`` (so the time
includes SceneGraph's pose update, as in the grasp simulation). Prints a table and writes
``benchmarks/results/scene_queries.md``.

    python benchmarks/scene_queries.py [--configs 2000] [--seed 0] [--objects cube mug plane]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from barrett_postures import PROXIMAL_LIMIT, SPREAD_LIMIT, HandPosture  # noqa: E402
from drake_grasp.objects import load_scene
from drake_grasp.scene import GraspScene

RESULTS = Path(__file__).resolve().parent / "results" / "scene_queries.md"
MAX_DISTANCE = 0.005  # [m] the "small max distance" of the signed-distance query


def random_configurations(radius: float, n: int, rng: np.random.Generator):
    """n (X_OH, HandPosture) pairs with the palm on a shell around the object, facing it."""
    out = []
    for _ in range(n):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        rho = rng.uniform(0.3 * radius, radius + 0.12)
        R = RotationMatrix.MakeFromOneVector(-u, 2) @ RotationMatrix.MakeZRotation(rng.uniform(0, 2 * np.pi))
        posture = HandPosture(rng.uniform(0, SPREAD_LIMIT), rng.uniform(0, PROXIMAL_LIMIT, 3))
        out.append((RigidTransform(R, rho * u), posture))
    return out


def time_queries(scene: GraspScene, configs) -> dict[str, np.ndarray]:
    """Seconds per call for each query, each call right after set_configuration."""
    query = scene.query_object()
    queries = {
        "HasCollisions": query.HasCollisions,
        "hand_object_collision": scene.hand_object_collision,
        f"SignedDistancePairwise({MAX_DISTANCE * 1e3:g} mm)":
            lambda: query.ComputeSignedDistancePairwiseClosestPoints(MAX_DISTANCE),
        f"hand_object_signed_distances({MAX_DISTANCE * 1e3:g} mm)":
            lambda: scene.hand_object_signed_distances(MAX_DISTANCE),
        "hand_object_signed_distances(20 mm)": lambda: scene.hand_object_signed_distances(0.02),
        "link_object_distance(palm)": lambda: scene.link_object_distance("palm"),
    }
    if scene.environment_geometry_ids:
        queries["hand_in_collision_with_environment"] = scene.hand_in_collision_with_environment
    clock = time.perf_counter
    times = {"set_configuration": np.empty(len(configs))}
    for k, (X, posture) in enumerate(configs):
        t = clock()
        scene.set_configuration(X, posture)
        times["set_configuration"][k] = clock() - t
    for name, fn in queries.items():
        ts = np.empty(len(configs))
        for k, (X, posture) in enumerate(configs):
            scene.set_configuration(X, posture)
            t = clock()
            fn()
            ts[k] = clock() - t
        times[name] = ts
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--objects", nargs="+", default=["cube", "mug", "plane", "horse on table"],
                        help="scene names of objects/scenes.json")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)

    rows, masks, meta = {}, {}, []
    for name in args.objects:
        obj, env = load_scene(name)
        t = time.perf_counter()
        scene = GraspScene(obj, env)
        build = time.perf_counter() - t
        configs = random_configurations(obj.radius, args.configs, rng)
        for X, posture in configs[:3]:  # warm up
            scene.set_configuration(X, posture)
            scene.hand_object_signed_distances(MAX_DISTANCE)
        colliding = np.empty(len(configs), dtype=bool)
        for k, (X, posture) in enumerate(configs):
            scene.set_configuration(X, posture)
            colliding[k] = scene.query_object().HasCollisions()
        masks[name] = colliding
        times = time_queries(scene, configs)
        n_env = len(scene.environment_geometry_ids)
        meta.append(f"| {name} | {len(obj.pieces)} | {n_env} | {build * 1e3:.0f} | "
                    f"{100 * colliding.mean():.0f} % |")
        for q, ts in times.items():
            rows.setdefault(q, {})[name] = ts
        print(f"{name}: {len(obj.pieces)} pieces, {n_env} environment pieces, built in {build * 1e3:.0f} ms")

    def table(select: str) -> str:
        head = f"| query [µs per configuration, median (90th pct.)], {select} | " + " | ".join(args.objects) + " |"
        lines = [head, "|---|" + "---|" * len(args.objects)]
        for q, per in rows.items():
            cells = []
            for o in args.objects:
                m = masks[o] if select == "in collision" else ~masks[o]
                ts = per.get(o, np.empty(0))[m] * 1e6 if o in per else np.empty(0)
                cells.append(f"{np.median(ts):.1f} ({np.percentile(ts, 90):.0f})" if len(ts) else "–")
            lines.append(f"| {q} | " + " | ".join(cells) + " |")
        return "\n".join(lines)

    tables = table("collision-free") + "\n\n" + table("in collision")
    print(tables)

    text = f"""# Scene query cost per configuration ({args.configs} seeded configurations per object, seed {args.seed})

`python benchmarks/scene_queries.py --configs {args.configs} --seed {args.seed}` on {platform.processor() or platform.machine()},
Python {platform.python_version()}, one thread, other processes sharing the 2 cores (so the 90th
percentiles include scheduler noise). Objects are the shipped meshes (`objects/`), their convex
pieces registered as in-memory `Convex` shapes; the palm is placed on a shell around the object
(centre distance in [0.3 r, r + 0.12 m]), facing it, with random roll, spread and proximal angles.
Every query is timed right after `set_configuration`, so it includes SceneGraph's pose update.
Configurations are split by `HasCollisions()`: penetrating pairs cost more (EPA).

| object | pieces | environment pieces | scene build [ms] | configurations in collision |
|---|---|---|---|---|
""" + "\n".join(meta) + f"""

{tables}

Reference figures from the issue: ≈ 10 µs for `HasCollisions`, 11–106 µs for signed distances
with a small max distance, 1–30 object pieces. `hand_object_signed_distances` is the raw
`ComputeSignedDistancePairwiseClosestPoints` plus the Python loop that keeps hand–object pairs
and orients the normals.
"""
    RESULTS.write_text(text)
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
