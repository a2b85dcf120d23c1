"""Convex decomposition of a new mesh: time, piece count, piece/mesh volume, cavities, side by side.

For each mesh (the shipped non-convex objects, plus any mesh files given) and each setting
(``old``: the CoACD parameters before issue 9, ``new``: :class:`DecompositionParams`'s
defaults with the simplification step), runs :func:`drake_grasp.objects.decompose_mesh` in
a fresh process with a time limit and prints one row: faces in, faces given to CoACD, wall
and CPU time (CPU is what the load of a shared machine changes least), pieces, Σ piece volume / mesh volume (against the mesh as read, so only meaningful for
a closed mesh) and, for the mug, glass and pipe, whether the cavity stays open.

    python benchmarks/decomposition.py [--settings old new] [--timeout 600] [--generated] [MESH ...]

Writes ``benchmarks/results/decomposition.md`` (with machine, load and commit).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "decomposition.md"
SHIPPED = ["flask", "glass", "mug", "pipe", "plane", "horse", "table"]
SETTINGS = {
    # before issue 9: CoACD on the full mesh, its own manifold preprocessing for open meshes
    "old": {"threshold": 0.05, "max_convex_hull": 48, "max_ch_vertex": 64, "mcts_iterations": 100,
            "seed": 0, "max_faces": 0},
    "new": {},  # DecompositionParams() defaults
}
CAVITIES = {  # a point inside each hollow, in the object frame O, from the generator's sizes
    "mug": "lambda lo, hi: [lo[0] + 0.041, 0.5 * (lo[1] + hi[1]), lo[2] + 0.06]",
    "glass": "lambda lo, hi: [0.0, 0.0, lo[2] + 0.08]",
    "pipe": "lambda lo, hi: [hi[0] - 0.08 + 0.06 * 0.7071, hi[1] - 0.08 + 0.06 * 0.7071, "
            "0.5 * (lo[2] + hi[2])]",
}

NOTES = """Times are of `decompose_mesh` alone (reading and repairing the mesh is not included: about
9 s wall for the 300k-face torus under this load). Wall times swing with the shared machine's
load (5-9 during this run, several engineers' jobs); the CPU column is the one to compare,
and it is what an idle machine's wall time approaches (CPU ≤ wall in every row: one thread).
`new` simplifies meshes over 2000 faces by quadric decimation and grows the pieces to cover
every vertex of the original mesh, which raises the pipe's ratio from 1.193 (pieces of the
decimated mesh) to 1.231. The issue's 6.5-minute non-watertight airplane was not available;
`plane_open` (the shipped airplane subdivided, with a 16 mm hole that repair cannot close) is
the stand-in, and open meshes stay the slowest case: CoACD remeshes them first (resolution 50;
30 cut the CPU to 15.9 s but remeshes on a grid of ~7 mm instead of ~4 mm for this 210 mm
part, coarser than its wings, so it was not taken). The
old setting on the 300k-face torus was stopped at 300 s (the issue measured 285 s and 1.5 GB
on its 300k-face mesh); the new path peaks at 0.47 GB (mostly trimesh reading the mesh).
"""

CHILD = r"""
import json, sys, time, dataclasses
import numpy as np
from drake_grasp import objects as dg
name, setting, cavity = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
params = dataclasses.replace(dg.DecompositionParams(), **setting)
obj = dg.load_object(name, decompose=False, check_units=False)
mesh_F = dg.read_mesh(name)
work = dg.simplified_for_decomposition(mesh_F, params)
t0, c0 = time.perf_counter(), time.process_time()
pieces = dg.decompose_mesh(mesh_F, params)
seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
volume = sum(p.volume for p in pieces)
row = {"faces": len(mesh_F.faces), "coacd_faces": len(work.faces), "time_s": seconds, "cpu_s": cpu,
       "pieces": len(pieces), "ratio": volume / mesh_F.volume if mesh_F.is_watertight else None,
       "watertight": bool(mesh_F.is_watertight), "cavity_open": None}
if cavity != "-":
    lo, hi = obj.mesh.bounds
    p = np.array(eval(cavity)(lo, hi)) + obj.p_FO
    inside = any(bool(np.all(q.face_normals @ p - np.einsum("ij,ij->i", q.face_normals,
                 q.vertices[q.faces[:, 0]]) <= 0)) for q in pieces)
    row["cavity_open"] = not inside
print(json.dumps(row))
"""


def generated_meshes(out_dir: Path) -> list[str]:
    """Three meshes not shipped: a 60 mm torus (4096 faces), the airplane subdivided (7k faces)
    with a 16 mm hole (open after repair), and a 300k-face torus (100 mm)."""
    import numpy as np
    import trimesh

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from drake_grasp.objects import read_mesh

    torus = trimesh.creation.torus(major_radius=0.024, minor_radius=0.006, major_sections=64,
                                   minor_sections=32)
    torus.export(out_dir / "torus.stl")
    plane = read_mesh("plane").subdivide()
    centres = plane.triangles_center
    keep = np.linalg.norm(centres - centres[100], axis=1) > 0.008
    trimesh.Trimesh(plane.vertices, plane.faces[keep]).export(out_dir / "plane_open.obj")
    big = trimesh.creation.torus(major_radius=0.05, minor_radius=0.015, major_sections=600,
                                 minor_sections=250)
    big.export(out_dir / "torus_300k.stl")
    return [str(out_dir / n) for n in ("torus.stl", "plane_open.obj", "torus_300k.stl")]


def run_one(mesh: str, setting: dict, timeout: float) -> dict:
    name = Path(mesh).stem
    cavity = CAVITIES.get(name, "-") if mesh in SHIPPED else "-"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parent.parent))
    try:
        proc = subprocess.run([sys.executable, "-c", CHILD, mesh, json.dumps(setting), cavity],
                              capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return {"time_s": math.inf, "error": f"> {timeout:.0f} s (stopped)"}
    if proc.returncode != 0:
        return {"time_s": math.nan, "error": proc.stderr.strip().splitlines()[-1][:80]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def fmt_row(mesh: str, label: str, r: dict) -> str:
    if "error" in r:
        return f"| {Path(mesh).stem} | {label} | | | {r['error']} | | | | |"
    ratio = "open mesh" if r["ratio"] is None else f"{r['ratio']:.3f}"
    cav = {None: "", True: "open", False: "**filled**"}[r["cavity_open"]]
    return (f"| {Path(mesh).stem} | {label} | {r['faces']} | {r['coacd_faces']} | "
            f"{r['time_s']:.1f} | {r['cpu_s']:.1f} | {r['pieces']} | {ratio} | {cav} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("meshes", nargs="*", help="extra mesh files (metres)")
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    parser.add_argument("--objects", nargs="*", default=SHIPPED)
    parser.add_argument("--timeout", type=float, default=600.0)
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--generated", action="store_true",
                        help="also the three meshes of generated_meshes()")
    args = parser.parse_args(argv)
    if args.generated:
        import tempfile

        args.meshes += generated_meshes(Path(tempfile.mkdtemp(prefix="drake_grasp_bench_")))
    header = ["| mesh | setting | faces | faces to CoACD | wall [s] | CPU [s] | pieces | Σ piece / mesh volume | cavity |",
              "|---|---|---|---|---|---|---|---|---|"]
    print("\n".join(header), flush=True)
    rows = []
    for mesh in [*args.objects, *args.meshes]:
        for label in args.settings:
            row = fmt_row(mesh, label, run_one(mesh, SETTINGS[label], args.timeout))
            rows.append(row)
            print(row, flush=True)
    if not args.no_write:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=Path(__file__).parent).stdout.strip()
        load = os.getloadavg()
        RESULTS.write_text("\n".join([
            "# Convex decomposition of a mesh on first use", "",
            f"`python benchmarks/decomposition.py {' '.join(argv or sys.argv[1:])}` on "
            f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"load {load[0]:.2f} at the end, commit {commit}, {time.strftime('%Y-%m-%d')}.", "",
            "`old`: CoACD on the full mesh (threshold 0.05, ≤ 48 pieces, ≤ 64 vertices, 100 MCTS "
            "iterations; CoACD's own manifold preprocessing for open meshes). `new`: "
            "`DecompositionParams()`.", "",
            *header, *rows, "", NOTES]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
