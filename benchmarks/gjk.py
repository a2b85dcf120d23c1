"""The compiled GJK distance (drake_grasp.grasping.gjk) against SceneGraph's single-pair query.

Three pairs a closing meets: a finger box (1 × 2 × 5 cm) near face contact with a 6 cm cube
(parallel faces, gap 0.01-1 mm, random lateral offset), and the same box near a round hull of
50 and of 300 vertices (radius 4 cm, gap 0.01-10 mm, random orientation). For each pair, seeded
random poses are timed:

* ``compiled``: ``gjk_distance_transformed`` called from a compiled loop over the poses (what
  the closing kernel pays), and ``gjk_distance_warm`` along closing-like trajectories (the box
  rotating about an axis into the pose, the angle halving at each step, the warm simplex kept
  from the previous step) next to the cold call on the same trajectory poses;
* ``from Python``: one ``gjk_distance_transformed`` call from Python (numba's dispatch included);
* ``SceneGraph``: ``ComputeSignedDistancePairClosestPoints`` on a Box and a Convex on free
  bodies at the same poses, the query alone (poses written and updated before the clock).

Best of ``--repeats`` passes; prints a table and writes ``benchmarks/results/gjk.md``.

    python benchmarks/gjk.py [--poses 2000] [--repeats 5] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import Box, Convex
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import ConvexHull

from drake_grasp.compiled import njit
from drake_grasp.grasping import gjk
from trees import ROOT, commit_of, dirty

sys.path.insert(0, str(ROOT / "tests"))
from test_gjk import brute_force  # noqa: E402  (the exact reference the tests use)

RESULTS = Path(__file__).resolve().parent / "results" / "gjk.md"
FINGER_HALF = np.array([0.005, 0.01, 0.025])  # [m]
CUBE_HALF = 0.03  # [m]
HULL_RADIUS = 0.04  # [m]


def box_vertices(half):
    return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * half


def round_hull(n, rng):
    """The vertices of the hull of n points on a sphere of HULL_RADIUS (all on the hull)."""
    points = rng.normal(size=(n, 3))
    points *= HULL_RADIUS / np.linalg.norm(points, axis=1, keepdims=True)
    return np.ascontiguousarray(points[ConvexHull(points).vertices])


def random_rotation(rng):
    q = rng.normal(size=4)
    return RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()


def face_poses(n, rng):
    """Finger poses in the cube's frame: its -x face parallel to the cube's +x face, near it."""
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    for k in range(n):
        R[k] = np.eye(3)
        gap = 10 ** rng.uniform(-5, -3)
        p[k] = [CUBE_HALF + FINGER_HALF[0] + gap, *rng.uniform(-0.02, 0.02, size=2)]
    return R, p


def hull_poses(n, finger, hull, rng):
    """Random finger orientations, moved along a random direction until the gap is 0.01-10 mm."""
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    for k in range(n):
        R[k] = random_rotation(rng)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        gap = 10 ** rng.uniform(-5, -2)
        lo, hi = 0.0, 1.0  # bisect the centre distance for the gap
        for _ in range(60):
            mid = (lo + hi) / 2
            d = gjk.gjk_distance_transformed(finger, R[k], mid * u, hull)
            lo, hi = (mid, hi) if d < gap else (lo, mid)
        p[k] = hi * u
    return R, p


def trajectories(R0, p0, steps, rng):
    """Closing-like sequences from each start pose: rotation about an axis through a point 8 cm
    back from the finger, toward the object, by a shrinking fraction of the remaining angle."""
    n = len(R0)
    R = np.empty((n * steps, 3, 3))
    p = np.empty((n * steps, 3))
    for k in range(n):
        axis = rng.normal(size=3)
        axis -= axis.dot(p0[k]) * p0[k] / p0[k].dot(p0[k])  # perpendicular to the approach
        axis /= np.linalg.norm(axis)
        pivot = p0[k] * (1 + 0.08 / np.linalg.norm(p0[k]))
        angle = 0.3
        for s in range(steps):
            a = angle * 0.5**s  # the finger rotates into the start pose
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            Q = np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K
            R[k * steps + s] = Q @ R0[k]
            p[k * steps + s] = Q @ (p0[k] - pivot) + pivot
    return R, p


@njit(cache=False)
def cold_loop(A, R, p, B, out):
    for k in range(R.shape[0]):
        out[k] = gjk.gjk_distance_transformed(A, R[k], p[k], B)


@njit(cache=False)
def warm_loop(A, R, p, B, steps, out):
    simplex = np.zeros(gjk.WARM_START_SIZE, np.int64)
    for k in range(R.shape[0]):
        if k % steps == 0:
            simplex[0] = 0  # a new trajectory: nothing to start from
        out[k] = gjk.gjk_distance_warm(A, R[k], p[k], B, simplex)


@njit(cache=False)
def cold_support_calls(A, R, p, B):
    total = 0
    for k in range(R.shape[0]):
        Rt, pt = gjk._pose(R[k], p[k])
        total += gjk._cold(A, Rt, pt, B)[2] + 1  # + the first support point
    return total / R.shape[0]


@njit(cache=False)
def warm_support_calls(A, R, p, B, steps):
    """Support calls per step after the first of each trajectory, warm."""
    total = 0
    simplex = np.zeros(gjk.WARM_START_SIZE, np.int64)
    for k in range(R.shape[0]):
        Rt, pt = gjk._pose(R[k], p[k])
        if k % steps == 0:
            result = gjk._cold(A, Rt, pt, B)
        else:
            count = simplex[0]
            s0 = gjk._point(A, Rt, pt, B, simplex[1], simplex[2])
            s1 = gjk._point(A, Rt, pt, B, simplex[3], simplex[4])
            s2 = gjk._point(A, Rt, pt, B, simplex[5], simplex[6])
            result = gjk._gjk(A, Rt, pt, B, count, s0, s1, s2)
            total += result[2]
        _, _, _, count, s0, s1, s2 = result
        simplex[:] = (count, s0[3], s0[4], s1[3], s1[4], s2[3], s2[4])
    return total / (R.shape[0] - R.shape[0] // steps)


def best_per_call(run, calls, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best / calls


def scene_graph_per_call(shape_a, shape_b, R, p, repeats):
    """µs per ComputeSignedDistancePairClosestPoints at the poses, the query alone."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    bodies, ids = [], []
    for k, shape in enumerate((shape_a, shape_b)):
        body = plant.AddRigidBody(f"body{k}", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
        ids.append(plant.RegisterCollisionGeometry(body, RigidTransform(), shape, f"g{k}", CoulombFriction(1, 1)))
        bodies.append(body)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(context)
    sgc = scene_graph.GetMyContextFromRoot(context)
    plant.SetFreeBodyPose(pc, bodies[1], RigidTransform())
    pair = scene_graph.get_query_output_port()
    clock = time.perf_counter
    best = np.inf
    distances = np.empty(len(R))
    for _ in range(repeats):
        total = 0.0
        for k in range(len(R)):
            plant.SetFreeBodyPose(pc, bodies[0], RigidTransform(RotationMatrix(R[k]), p[k]))
            query = pair.Eval(sgc)  # the pose update, outside the clock
            query.ComputeSignedDistancePairClosestPoints(ids[0], ids[1])
            t0 = clock()
            distances[k] = query.ComputeSignedDistancePairClosestPoints(ids[0], ids[1]).distance
            total += clock() - t0
        best = min(best, total)
    return best / len(R), distances


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=2000)
    parser.add_argument("--steps", type=int, default=8, help="poses per warm-start trajectory")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    commit, changed = commit_of(), dirty()
    load_before = os.getloadavg()
    finger = box_vertices(FINGER_HALF)
    cases = []
    for name, B, shape_b in (
        ("box(8) vs cube(8), parallel faces", box_vertices(np.full(3, CUBE_HALF)), Box(*np.full(3, 2 * CUBE_HALF))),
        ("box(8) vs hull(50)", round_hull(50, rng), None),
        ("box(8) vs hull(300)", round_hull(300, rng), None),
    ):
        if shape_b is None:
            shape_b = Convex(B.T.copy(), name)
            R, p = hull_poses(args.poses, finger, B, rng)
        else:
            R, p = face_poses(args.poses, rng)
        n = len(R)
        out = np.empty(n)
        cold_loop(finger, R, p, B, out)  # compile
        compiled = best_per_call(lambda: cold_loop(finger, R, p, B, out), n, args.repeats)
        ours = out.copy()

        def from_python():
            for k in range(n):
                gjk.gjk_distance_transformed(finger, R[k], p[k], B)

        python = best_per_call(from_python, n, args.repeats)
        iterations = cold_support_calls(finger, R, p, B)
        starts = max(n // args.steps, 1)
        TR, Tp = trajectories(R[:starts], p[:starts], args.steps, rng)
        tout, wout = np.empty(len(TR)), np.empty(len(TR))
        warm_loop(finger, TR, Tp, B, args.steps, wout)
        cold_loop(finger, TR, Tp, B, tout)
        traj_cold = best_per_call(lambda: cold_loop(finger, TR, Tp, B, tout), len(TR), args.repeats)
        traj_warm = best_per_call(lambda: warm_loop(finger, TR, Tp, B, args.steps, wout), len(TR), args.repeats)
        warm_diff = np.max(np.abs(tout - wout))
        warm_calls = warm_support_calls(finger, TR, Tp, B, args.steps)
        sg, sg_d = scene_graph_per_call(Box(*(2 * FINGER_HALF)), shape_b, R, p, args.repeats)
        agree = np.abs(ours - sg_d) <= 1e-9 + 1e-9 * np.abs(sg_d)
        # Where they disagree, the exact distance (brute force over feature pairs) arbitrates.
        exact = np.array([brute_force(np.ascontiguousarray(finger @ R[k].T + p[k]), B) for k in np.flatnonzero(~agree)])
        ours_err = float(np.max(np.abs(ours[~agree] - exact))) if len(exact) else 0.0
        sg_over = float(np.max(sg_d[~agree] - exact)) if len(exact) else 0.0
        cases.append((name, n, compiled, python, iterations, traj_cold, traj_warm, warm_calls, warm_diff, sg,
                      int(agree.sum()), ours_err, sg_over))
        print(f"{name}: compiled {1e6 * compiled:.3f} µs, from Python {1e6 * python:.3f} µs, "
              f"{iterations:.2f} support calls; trajectory cold {1e6 * traj_cold:.3f} µs, warm "
              f"{1e6 * traj_warm:.3f} µs ({warm_calls:.2f} support calls, max |cold - warm| {warm_diff:.1e} m); SceneGraph {1e6 * sg:.3f} µs "
              f"({sg / compiled:.0f}×); agree on {agree.sum()}/{n}; where not, ours - exact ≤ {ours_err:.1e} m, "
              f"SceneGraph - exact ≤ {sg_over:.1e} m",
              flush=True)
    load_after = os.getloadavg()
    lines = [
        "# GJK distance: compiled vs SceneGraph's single-pair query",
        "",
        f"`python benchmarks/gjk.py --poses {args.poses} --steps {args.steps} --repeats {args.repeats} "
        f"--seed {args.seed}` on {platform.machine()}, {os.cpu_count()} cores, CPython "
        f"{platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, commit {commit}"
        f"{' (+ uncommitted changes in drake_grasp/)' if changed else ''}, load average before "
        f"{' '.join(f'{v:.2f}' for v in load_before)}, after {' '.join(f'{v:.2f}' for v in load_after)}.",
        "",
        "µs per distance, best of the repeats. *compiled*: `gjk_distance_transformed` in a compiled "
        "loop over the poses; *from Python*: one call per pose from Python; *support calls*: GJK "
        "scans of both vertex sets per call; *trajectory*: closing-like pose sequences of "
        f"{args.steps} steps, the cold call vs `gjk_distance_warm` keeping the simplex between steps "
        "(its support calls counted on the steps after the first); *SceneGraph*: `ComputeSignedDistancePairClosestPoints` (Box and Convex on "
        "free bodies), the query alone, at the same poses; *agree*: poses where the two distances "
        "agree to 1e-9 m + 1e-9·d; on the others the exact distance (brute force over vertex–triangle "
        "and edge–edge pairs, `tests/test_gjk.py`) arbitrates: the last two columns are the largest "
        "|ours − exact| and SceneGraph − exact there.",
        "",
        "| pair | poses | compiled [µs] | from Python [µs] | support calls | trajectory cold [µs] | "
        "trajectory warm [µs] | warm support calls | max abs(cold − warm) [m] | SceneGraph [µs] | "
        "SceneGraph / compiled | agree | where not: max abs(ours − exact) [m] | max SceneGraph − exact [m] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, n, compiled, python, iterations, tc, tw, wc, wd, sg, agree, ours_err, sg_over in cases:
        lines.append(
            f"| {name} | {n} | {1e6 * compiled:.3f} | {1e6 * python:.3f} | {iterations:.2f} | {1e6 * tc:.3f} | "
            f"{1e6 * tw:.3f} | {wc:.2f} | {wd:.1e} | {1e6 * sg:.3f} | {sg / compiled:.1f} | {agree}/{n} | "
            f"{ours_err:.1e} | {sg_over:.1e} |"
        )
    RESULTS.write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
