"""Grasp datasets: K distinct grasps per object, many objects, every core or a Ray cluster.

For every object and every seed one search runs (``drake_grasp.plan``'s simulated annealing,
Algorithm 2 per posture) and keeps its K best distinct FC grasps (``--top K``,
:mod:`drake_grasp.selection`); the K best distinct grasps of the union over the object's seeds
(in seed order) are the object's grasps. Tasks are (object, seed) pairs: a local process pool
by default, Ray tasks with ``--ray``; every task is deterministic and the merge is in seed
order, so the same seeds give the same dataset whatever the backend and the worker count.

Examples:
  python -m drake_grasp.dataset --objects cube mug plane --grasps-per-object 10 --out d
  python -m drake_grasp.dataset --objects my_meshes/ --grasps-per-object 50 --seeds 0 1 2 \\
      --iterations 30 --out d --workers 8
  python -m drake_grasp.dataset --objects objects/ --grasps-per-object 20 --out d --ray
  python -m drake_grasp.dataset --objects cube --grasps-per-object 5 --out d --dexgraspbench
  python -m drake_grasp.dataset --objects cube mug --grasps-per-object 10 --out d \
      --validate dexgraspbench

``--objects`` takes shipped names (cube, mug, ...), mesh files and directories (every
OBJ/STL/PLY/OFF/GLB file in it, sorted by name). Each object is written to ``DIR/NAME.jsonl``
(JSON lines, layout below) atomically, once all its seeds are done; a finished seed waits in
``DIR/.partial/NAME/seed-S.json``. **Resuming**: rerunning the same command skips objects
whose file exists, reuses finished seeds of a half-finished object and redoes the rest, so no
grasp is written twice; a directory made with other settings is refused. An object that
fails (a bad mesh, a solver error) is recorded in ``DIR/NAME.error.json`` with the reason and
skipped; the run goes on, and a rerun tries it again. ``DIR/summary.json`` holds the last
run's summary, also printed at the end: objects done, already done and failed (with the
reasons), grasps written, FC, tested, wall time [s], grasps/s (also per worker), peak memory
per worker [MB] and, per object finished in the run, summed over its seeds, the search time
``time_s``, the scene-building time ``setup_time_s`` and the task wall time ``wall_s`` [s].

Tasks are submitted largest mesh file first (a proxy for the search time, so that a long
task does not start last); the output does not depend on the order.
``--workers N`` (default: all cores) runs N worker processes (forkserver: Drake objects are
not picklable, so each worker builds its own scene, and reuses it for the next seed of the
same object). ``--ray`` runs the tasks on Ray instead (``pip install drake_grasp[ray]``):
``--ray`` alone starts a local Ray with ``--workers`` CPUs, ``--ray ADDRESS`` connects to a
running cluster (``ray start --head`` prints the address; ``auto`` finds a local one). On a
cluster drake_grasp and the meshes must be installed at the same paths on every node.

``--validate PROTOCOL`` runs the physics check of :mod:`drake_grasp.validate` (protocols
``dexgraspbench``, ``gravity6``, ``push``: docs/validate.md) on every grasp a task keeps, in
the worker, and records the verdict per grasp; the grasps and their ranking stay those of the
quality search (a grasp that fails the check is still written, with ``"holds": false``).
With several seeds each seed's K grasps are checked before the merge (some of those checks are
spent on grasps the merge drops: the price of checking inside the parallel tasks).

``DIR/NAME.jsonl``, line 1, the header (``"kind": "header"``):
  format          "drake_grasp.dataset/1"
  object          {"name", "source" (mesh path), "scale", "radius" [m],
                   "center_of_mass" [x, y, z] (p_FO, in the mesh file's frame F) [m]}
  frame           "mesh file coordinates [m] (after --scale)": every pose and point below
  settings        what made the file (a rerun must match): {"grasps_per_object", "seeds",
                  "iterations", "objective", "mu", "edges", "distinct" {"translation" [m],
                  "rotation" [rad], "joints" [rad]}, "squeeze" [rad], "hand"}
  grasps          how many grasp lines follow (≤ grasps_per_object)
  reason          null, or why fewer than grasps_per_object (fewer distinct FC grasps found)
  search          summed over the seeds: {"tested_grasps", "fc_grasps", "evaluations"}
                  (no timings: the file depends only on the settings and seeds, so every
                  backend and worker count writes it byte for byte; times are in summary.json)
  seeds           per seed: {"seed", "best" (objective's value), "top" (its distinct grasps)}
Lines 2..: one grasp each (``"kind": "grasp"``), best first:
  rank            1 = best
  seed            the seed of the search that found it
  X_FH            4×4 palm pose (frame H, docs/hands.md) in the mesh file's frame F [m]
  X_OH            the same in the object's centre-of-mass frame O (X_FH = [I p_FO] X_OH)
  x_sp            the starting posture that produced it (eq. 20)
  joints          {joint name: position} of the closed hand [rad or m] (the grasp), every
                  movable joint of the hand (docs/hands.md)
  preshape        {preshape name: value} the search set before closing (Barrett: spread)
  pregrasp_joints {joint name: position}: the open hand at the same palm pose, where the
                  simulated closing started (closing joints at "open", couplings applied)
  squeeze_joints  {joint name: position}: every closing joint moved further toward closed by
                  ``settings.squeeze`` (0.1 rad revolute, 5 mm prismatic; couplings follow by
                  their ratio, limits clipped): the target that presses
  contacts        [{"point" [m] in F, "normal" inward unit, "link"}]
  q_lp, r_ball    the FC LP's Q_LP (lower is better) and the Ferrari–Canny radius
  force_closure   true (every grasp in the file is FC)
  validation      null without --validate; else {"protocol", "holds" (every load direction
                  passed), "score" (directions passed), "check" (the full verdict of
                  drake_grasp.validate, docs/validate.md, without its timings)}

``--dexgraspbench`` also writes ``DIR/dexgraspbench/NAME/RANK.npy`` per grasp (a pickled
dict, ``np.load(path, allow_pickle=True).item()``) in DexGraspBench's per-grasp layout:
``obj_path`` (our mesh file; DexGraspBench expects a MeshProcess-ed object directory),
``obj_scale`` (--scale), ``obj_pose`` [x y z qw qx qy qz] (identity: the object stays in its
file's frame, which is the world), ``grasp_pose`` = ``pregrasp_pose`` [x y z qw qx qy qz] (the
palm frame H in F: the hand is placed, open, at the grasp pose and closed there), and
``pregrasp_qpos``, ``grasp_qpos``, ``squeeze_qpos`` (the joint positions above, in the order of
``joint_names``, also written). A MuJoCo model of the hand must have its floating base at H.

Exit status: 0 done (also when some objects failed: see the summary), 2 bad input (one line).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import logging
import math
import multiprocessing
import os
import pathlib
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from drake_grasp.cli import OneLineParser
from drake_grasp.errors import DrakeGraspError, InputError
from drake_grasp.plan import PlanConfig, Planner
from drake_grasp.results import (FRAME, check_output_dir, finite_or_none, grasp_to_json,
                                 json_text, write_atomically)
from drake_grasp.selection import Distinctness, select_diverse

log = logging.getLogger("drake_grasp")

FORMAT = "drake_grasp.dataset/1"
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb")
PARTIAL_DIR = ".partial"
SUMMARY_JSON = "summary.json"
DEXGRASPBENCH_DIR = "dexgraspbench"
_HAS_HAND = "hand" in {f.name for f in dataclasses.fields(PlanConfig)}


@dataclass(frozen=True)
class DatasetConfig:
    """A dataset run. None means the planner's default, so each default lives in one place.

    Attributes:
        objects: shipped names, mesh files or directories of meshes.
        out: the output directory.
        grasps_per_object: K, distinct grasps kept per object.
        seeds: one search per object and seed.
        iterations: SA iterations per search; None: the planner's (Table 2: 70).
        objective: "q_lp" or "r_ball"; None: the planner's.
        mu, edges: friction; None: the planner's.
        scale: file units to metres, for every object.
        distinct: what counts as the same grasp (:class:`~drake_grasp.selection.Distinctness`).
        workers: processes (local pool) or CPUs of a local Ray; None: all cores.
        ray: run on Ray; ray_address: a cluster's address (None: start a local Ray).
        hand: the hand (name or YAML), passed to the planner when it supports hands.
        validate_protocol: a physics protocol (drake_grasp.validate: dexgraspbench, gravity6, push) run
            on every kept grasp; None: no check.
        dexgraspbench: also write the DexGraspBench per-grasp files.
        progress: tqdm bars on stderr.
    """

    objects: tuple[str, ...]
    out: str
    grasps_per_object: int = 10
    seeds: tuple[int, ...] = (0,)
    iterations: int | None = None
    objective: str | None = None
    mu: float | None = None
    edges: int | None = None
    scale: float = 1.0
    distinct: Distinctness = field(default_factory=Distinctness)
    workers: int | None = None
    ray: bool = False
    ray_address: str | None = None
    hand: str | None = None
    validate_protocol: str | None = None
    dexgraspbench: bool = False
    progress: bool = True

    def validate(self) -> None:
        if isinstance(self.objects, (str, os.PathLike)) or not self.objects:
            raise InputError("--objects needs at least one shipped name, mesh file or directory")
        k = self.grasps_per_object
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
            raise InputError(f"--grasps-per-object must be an integer ≥ 1, got {k!r}")
        seeds = list(self.seeds)
        if not seeds or any(isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0
                            for s in seeds):
            raise InputError(f"--seeds must be non-negative integers, got {self.seeds!r}")
        if len(set(seeds)) != len(seeds):
            raise InputError(f"--seeds {seeds} repeats a seed; each seed is one search")
        w = self.workers
        if w is not None and (isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w < 1):
            raise InputError(f"--workers must be an integer ≥ 1, got {w!r}")
        if self.hand is not None and not _HAS_HAND:
            raise InputError("--hand is not available yet (the planner has no hand option); "
                             "run without --hand (the Barrett hand)")
        self.plan_config("cube", 0).validate()  # the planner's own checks of the shared fields
        if self.validate_protocol is not None:
            from drake_grasp.validate.protocols import get_protocol

            get_protocol(self.validate_protocol)  # InputError naming the protocols
        check_output_dir(self.out)

    def plan_config(self, obj: str, seed: int) -> PlanConfig:
        extra = {"hand": self.hand} if _HAS_HAND and self.hand is not None else {}
        return PlanConfig(object=obj, scale=self.scale, mu=self.mu, edges=self.edges,
                          iterations=self.iterations, seed=int(seed), objective=self.objective,
                          top=int(self.grasps_per_object), distinct=self.distinct, **extra)

    def settings(self) -> dict:
        """What a rerun must match to reuse the files (header ``settings``)."""
        return {"grasps_per_object": int(self.grasps_per_object),
                "seeds": [int(s) for s in self.seeds], "iterations": self.iterations,
                "objective": self.objective, "mu": self.mu, "edges": self.edges,
                "scale": float(self.scale), "distinct": self.distinct.to_dict(),
                "squeeze": dict(SQUEEZE), "hand": self.hand, "validate": self.validate_protocol}

    @property
    def n_workers(self) -> int:
        return int(self.workers) if self.workers is not None else (os.cpu_count() or 1)


# ------------------------------------------------------------------ objects and files


@dataclass(frozen=True)
class ObjectSpec:
    """One object of the dataset: its output name and what to load."""

    name: str
    source: str


def resolve_objects(items: Sequence[str]) -> list[ObjectSpec]:
    """Names, files and directories -> objects, in order; directories sorted by file name.

    A name that is neither a file nor a shipped object stays in the list (it fails in its
    task, is recorded and skipped). Two objects with one output name are an InputError.
    """
    from drake_grasp.objects import resolve_mesh_path

    specs: list[ObjectSpec] = []
    for item in items:
        path = pathlib.Path(item).expanduser()
        if path.is_dir():
            files = sorted(p for p in path.iterdir()
                           if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
            if not files:
                raise InputError(f"--objects directory {str(path)!r} holds no mesh file "
                                 f"({', '.join(MESH_SUFFIXES)})")
            specs += [ObjectSpec(p.stem, str(p.resolve())) for p in files]
            continue
        try:
            source = str(resolve_mesh_path(item))
        except DrakeGraspError:
            source = str(item)
        specs.append(ObjectSpec(pathlib.Path(source).stem, source))
    seen: dict[str, str] = {}
    for s in specs:
        if s.name in seen and seen[s.name] != s.source:
            raise InputError(f"two objects named {s.name!r} ({seen[s.name]!r} and {s.source!r}) "
                             "would share one output file; rename one")
        seen[s.name] = s.source
    unique = {s.name: s for s in specs}
    return list(unique.values())


def object_file(out, name: str) -> pathlib.Path:
    return pathlib.Path(out) / f"{name}.jsonl"


def error_file(out, name: str) -> pathlib.Path:
    return pathlib.Path(out) / f"{name}.error.json"


def partial_file(out, name: str, seed: int) -> pathlib.Path:
    return pathlib.Path(out) / PARTIAL_DIR / name / f"seed-{int(seed)}.json"


def read_object_file(path) -> tuple[dict, list[dict]]:
    """(header, grasps) of a ``NAME.jsonl``."""
    lines = pathlib.Path(path).read_text(encoding="utf-8").splitlines()
    header = json.loads(lines[0])
    if header.get("format") != FORMAT:
        raise InputError(f"{str(path)!r} is not a {FORMAT} file")
    return header, [json.loads(ln) for ln in lines[1:] if ln.strip()]


# ------------------------------------------------------------------ one task: (object, seed)

_PLANNER: dict = {}  # per worker process: the last object's Planner (warm scene)
_HANDS: dict = {}  # per worker process: hand descriptions


def run_task(config: DatasetConfig, spec: ObjectSpec, seed: int) -> dict:
    """One search (in a worker): the object's K best distinct grasps for one seed, as JSON.

    Never raises for a bad object: a DrakeGraspError (bad mesh, solver) or any other error is
    returned as ``{"error": "..."}`` so the run records it and goes on.
    """
    import resource

    start = time.perf_counter()
    try:
        plan_config = config.plan_config(spec.source, seed)
        key = dataclasses.replace(plan_config, seed=None)
        planner = _PLANNER.get(key)
        if planner is None:
            _PLANNER.clear()
            planner = _PLANNER[key] = Planner(plan_config)
            setup = planner.setup_time_s
        else:
            setup = 0.0
        result = planner.plan(plan_config, progress=False)
        if result.interrupted:  # a stopped search is not this seed's result: never store it
            raise KeyboardInterrupt
        desc = _hand_description(config)
        grasps = [_grasp_record(r, result, seed, desc) for r in result.top]
        validation_s = 0.0
        if config.validate_protocol is not None:
            t = time.perf_counter()
            for record, verdict in zip(grasps, _validate(config, planner, result.top)):
                record["validation"] = verdict
            validation_s = time.perf_counter() - t
        obj = result.object
        payload = {
            "seed": int(seed), "grasps": grasps,
            "object": {"name": spec.name, "source": str(obj.source), "scale": float(obj.scale),
                       "radius": float(obj.radius),
                       "center_of_mass": np.asarray(obj.p_FO, dtype=float).tolist()},
            "best": finite_or_none(result.quality(result.chains[0].best_cost)),
            "tested_grasps": int(result.tested_grasps), "fc_grasps": int(result.fc_grasps),
            "evaluations": int(result.evaluations), "time_s": float(result.time_s),
            "setup_time_s": float(setup), "validation_s": validation_s,
        }
    except DrakeGraspError as exc:
        payload = {"seed": int(seed), "error": str(exc), "error_type": type(exc).__name__}
    except Exception as exc:  # noqa: BLE001 - one bad object must not stop a dataset run
        payload = {"seed": int(seed), "error": f"{type(exc).__name__}: {exc}",
                   "error_type": type(exc).__name__}
    payload["wall_s"] = time.perf_counter() - start
    payload["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    payload["pid"] = os.getpid()
    return payload


def _validate(config: DatasetConfig, planner, top) -> list[dict]:
    """The physics verdict of each grasp (drake_grasp.validate), without its timings (the
    file must not depend on the machine; validation time goes to the summary)."""
    from drake_grasp.validate.cli import resolve_protocol
    from drake_grasp.validate.inputs import planned_from_grasp
    from drake_grasp.validate.physics import ShakeRig

    key = ("rig", config.validate_protocol, config.hand, id(planner))
    rig = _PLANNER.get(key)
    if rig is None:
        protocol = resolve_protocol(config.validate_protocol, planned_mu=planner.simulation.mu)
        desc = _hand_description(config)
        rig = _PLANNER[key] = ShakeRig(desc, planner.object, protocol)
    out = []
    for ranked in top:
        check = rig.run(planned_from_grasp(ranked.grasp, rig.desc)).to_json()
        for k in ("time_s", "cpu_s"):
            check.pop(k, None)
        out.append({"protocol": config.validate_protocol, "holds": bool(check["holds"]),
                    "score": check["score"], "check": check})
    return out


def _hand_description(config: DatasetConfig):
    """The hand's description (docs/hands.md), loaded once per worker process."""
    from drake_grasp.hands.description import load_hand_description

    key = ("hand", config.hand)
    if key not in _HANDS:
        _HANDS[key] = load_hand_description(config.hand or "barrett")
    return _HANDS[key]


def _grasp_record(ranked, result, seed: int, desc) -> dict:
    p_FO = np.asarray(result.object.p_FO, dtype=float)
    g = grasp_to_json(ranked.grasp, p_FO, ranked.x_sp)
    joints = g["joints"]
    opened = getattr(ranked.grasp, "open_joints", None)  # where the simulated closing began
    return {"kind": "grasp", "seed": int(seed), "cost": float(ranked.cost),
            "X_FH": g["X_FH"], "X_OH": g["X_OH"], "x_sp": g["x_sp"], "joints": joints,
            "preshape": g["preshape"],
            "pregrasp_joints": ({str(k): float(v) for k, v in opened.items()} if opened
                                else pregrasp_joints(joints, desc)),
            "squeeze_joints": squeeze_joints(joints, desc),
            "contacts": g["contacts"], "q_lp": finite_or_none(ranked.q_lp),
            "r_ball": finite_or_none(ranked.r_ball), "force_closure": bool(g["force_closure"]),
            "validation": None}


# ------------------------------------------------------------------ joints by name


def joints_by_name(grasp) -> dict[str, float]:
    """{joint name: position} [rad or m] of a grasp's closed hand (``SimulatedGrasp.joints``)."""
    return {str(k): float(v) for k, v in grasp.joints.items()}


#: How far squeeze_joints moves each closing joint beyond the grasp, toward ``closed``:
#: [rad] for a revolute joint, [m] for a prismatic one.
SQUEEZE = {"revolute": 0.1, "prismatic": 0.005}


def pregrasp_joints(joints: dict[str, float], desc) -> dict[str, float]:
    """The open hand at the grasp's preshape: every closing joint at ``open``, the coupled
    joints following their leader (docs/hands.md), the other joints as in the grasp."""
    out = dict(joints)
    for c in desc.closing:
        out[c.joint] = float(c.open)
    for k in desc.couplings:
        out[k.joint] = float(k.ratio * out[k.follows] + k.offset)
    return out


def squeeze_joints(joints: dict[str, float], desc) -> dict[str, float]:
    """The grasp pressed further: every closing joint moved by :data:`SQUEEZE` toward its
    ``closed`` value (not past it), each coupled joint by its ratio times its leader's move,
    inside its limits (a breakaway follower also not past its own ``closed``)."""
    out, moved = dict(joints), {}
    for c in desc.closing:
        lo, hi = sorted((float(c.open), float(c.closed)))
        step = SQUEEZE.get(desc.joint_types.get(c.joint, "revolute"), SQUEEZE["revolute"])
        target = joints[c.joint] + math.copysign(step, c.closed - c.open)
        out[c.joint] = float(min(max(target, lo), hi))
        moved[c.joint] = out[c.joint] - joints[c.joint]
    closing_sign = {c.joint: math.copysign(1.0, c.closed - c.open) for c in desc.closing}
    for k in desc.couplings:
        lo, hi = desc.joint_limits[k.joint]
        if k.breakaway and math.isfinite(k.closed):
            if k.ratio * closing_sign[k.follows] > 0:
                hi = min(hi, k.closed)
            else:
                lo = max(lo, k.closed)
        out[k.joint] = float(min(max(joints[k.joint] + k.ratio * moved[k.follows], lo), hi))
    return out


# ------------------------------------------------------------------ merging an object's seeds


@dataclass(frozen=True)
class _Candidate:
    X_OH: np.ndarray
    joints: dict


def merge_seeds(config: DatasetConfig, spec: ObjectSpec, parts: list[dict]) -> tuple[dict, list]:
    """The object's header and its K best distinct grasps over its seeds (in seed order)."""
    parts = sorted(parts, key=lambda p: config.seeds.index(p["seed"]))
    pool = [g for p in parts for g in p["grasps"]]
    kept = select_diverse([_Candidate(np.array(g["X_OH"]), g["joints"]) for g in pool],
                          [g["cost"] for g in pool], config.grasps_per_object, config.distinct)
    grasps = []
    for rank, i in enumerate(kept, start=1):
        g = {k: v for k, v in pool[i].items() if k != "cost"}
        grasps.append({"kind": "grasp", "rank": rank, **{k: v for k, v in g.items()
                                                          if k != "kind"}})
    reason = None
    if len(grasps) < config.grasps_per_object:
        reason = (f"only {len(grasps)} distinct FC grasps among the {len(pool)} kept by "
                  f"{len(parts)} search(es) (thresholds {config.distinct.to_dict()})")
    header = {
        "kind": "header", "format": FORMAT, "object": parts[0]["object"], "frame": FRAME,
        "settings": config.settings(), "grasps": len(grasps), "reason": reason,
        "search": {k: (sum(p[k] for p in parts)) for k in
                   ("tested_grasps", "fc_grasps", "evaluations")},
        "seeds": [{"seed": p["seed"], "best": p["best"], "top": len(p["grasps"])}
                  for p in parts],
    }
    return header, grasps


def _write_object(out, spec: ObjectSpec, header: dict, grasps: list) -> None:
    text = "".join(json.dumps(row, allow_nan=False) + "\n" for row in [header, *grasps])
    write_atomically(out, {object_file(out, spec.name).name:
                           lambda p: p.write_text(text, encoding="utf-8")})


def _write_json(path: pathlib.Path, payload: dict) -> None:
    write_atomically(path.parent, {path.name: lambda p: p.write_text(json_text(payload),
                                                                     encoding="utf-8")})


# ------------------------------------------------------------------ the run


@dataclass
class DatasetSummary:
    """What a run did (``DIR/summary.json``; :meth:`lines` prints it)."""

    objects: int = 0
    done: int = 0
    skipped: int = 0
    failed: list = field(default_factory=list)
    grasps: int = 0
    fc_grasps: int = 0
    validated: int | None = None
    tested_grasps: int = 0
    tasks: int = 0
    wall_s: float = 0.0
    workers: int = 1
    backend: str = "processes"
    peak_rss_mb: float = 0.0
    times: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        rate = self.grasps / self.wall_s if self.wall_s > 0 else None
        return {"objects": self.objects, "done": self.done, "skipped": self.skipped,
                "failed": self.failed, "grasps": self.grasps, "fc_grasps": self.fc_grasps,
                "validated": self.validated, "tested_grasps": self.tested_grasps,
                "tasks": self.tasks, "wall_s": self.wall_s, "workers": self.workers,
                "backend": self.backend, "grasps_per_s": rate,
                "grasps_per_s_per_core": None if rate is None else rate / self.workers,
                "validated_per_s": (None if self.validated is None or self.wall_s <= 0
                                    else self.validated / self.wall_s),
                "peak_rss_mb_per_worker": self.peak_rss_mb,
                "times": self.times}

    def lines(self) -> list[str]:
        j = self.to_json()
        rate = "—" if j["grasps_per_s"] is None else f"{j['grasps_per_s']:.2f}"
        per_core = "—" if j["grasps_per_s_per_core"] is None else f"{j['grasps_per_s_per_core']:.2f}"
        if self.validated is None:
            held, held_rate = "validated: not run", "—"
        else:
            held = f"{self.validated} hold in physics"
            held_rate = "—" if j["validated_per_s"] is None else f"{j['validated_per_s']:.2f}"
        out = [f"objects: {self.done} done, {self.skipped} already done, "
               f"{len(self.failed)} failed (of {self.objects})",
               f"grasps: {self.grasps} written ({self.fc_grasps} FC, {held}), "
               f"{self.tested_grasps} tested in {self.tasks} searches",
               f"time: {self.wall_s:.1f} s on {self.workers} {'Ray' if self.backend == 'ray' else 'process-pool'} worker(s): "
               f"{rate} grasps/s, {per_core} grasps/s per core; validated grasps/s: "
               f"{held_rate}; peak memory per worker {self.peak_rss_mb:.0f} MB"]
        out += [f"failed: {f['object']}: {f['reason']}" for f in self.failed]
        return out


def run(config: DatasetConfig) -> DatasetSummary:
    """Makes (or resumes) the dataset; returns the summary (also written to summary.json).

    Raises:
        InputError: bad settings, or ``out`` holds files made with other settings.
    """
    config.validate()
    specs = resolve_objects(config.objects)
    out = pathlib.Path(config.out).expanduser()
    settings = config.settings()
    summary = DatasetSummary(objects=len(specs), workers=config.n_workers,
                             backend="ray" if config.ray else "processes")
    todo: dict[str, list[int]] = {}
    parts: dict[str, list[dict]] = {}
    for spec in specs:
        done_file = object_file(out, spec.name)
        if done_file.exists():
            header, _ = read_object_file(done_file)
            _check_settings(done_file, header["settings"], settings)
            summary.skipped += 1
            continue
        parts[spec.name] = []
        todo[spec.name] = []
        for seed in config.seeds:
            p = partial_file(out, spec.name, seed)
            if p.exists():
                part = json.loads(p.read_text(encoding="utf-8"))
                _check_settings(p, part.get("settings"), settings)
                parts[spec.name].append(part)
            else:
                todo[spec.name].append(int(seed))
    by_name = {s.name: s for s in specs}
    tasks = [(by_name[name], seed) for name, seeds in todo.items() for seed in seeds]
    tasks.sort(key=lambda t: -_size(t[0].source))  # largest first: a short tail (output unaffected)
    summary.tasks = len(tasks)
    bars = _Bars(len(specs), len(specs) * config.grasps_per_object, config.progress,
                 done=summary.skipped)
    remaining = {name: len(seeds) for name, seeds in todo.items()}
    failed: dict[str, str] = {}
    start = time.perf_counter()

    def finish(name: str) -> None:
        spec = by_name[name]
        if name in failed:
            _write_json(error_file(out, name), {"object": name, "source": spec.source,
                                                "reason": failed[name]})
            summary.failed.append({"object": name, "reason": failed[name]})
            bars.object_done(0)
            return
        header, grasps = merge_seeds(config, spec, parts[name])
        if config.dexgraspbench:
            export_dexgraspbench(header, grasps, out / DEXGRASPBENCH_DIR / name)
        _write_object(out, spec, header, grasps)
        error_file(out, name).unlink(missing_ok=True)
        _remove_partials(out, name)
        summary.done += 1
        summary.times[name] = {k: sum(p[k] for p in parts[name])
                               for k in ("time_s", "setup_time_s", "validation_s", "wall_s")}
        summary.grasps += len(grasps)
        summary.fc_grasps += sum(bool(g["force_closure"]) for g in grasps)
        if config.validate_protocol is not None:
            summary.validated = (summary.validated or 0) + sum(
                bool(g["validation"] and g["validation"]["holds"]) for g in grasps)
        bars.object_done(len(grasps))

    def accept(spec: ObjectSpec, part: dict) -> None:
        summary.peak_rss_mb = max(summary.peak_rss_mb, float(part.get("peak_rss_mb", 0.0)))
        if "error" in part:
            failed.setdefault(spec.name, part["error"])
        else:
            summary.tested_grasps += part["tested_grasps"]
            part = dict(part, settings=settings)
            _write_json(partial_file(out, spec.name, part["seed"]), part)
            parts[spec.name].append(part)
        remaining[spec.name] -= 1
        if remaining[spec.name] == 0:
            finish(spec.name)

    for name, left in remaining.items():
        if left == 0:  # every seed finished in an earlier run: only the merge is left
            finish(name)
    try:
        if tasks:
            backend = _run_ray if config.ray else _run_pool
            workers = backend(config, tasks, accept)
            summary.workers = workers
    finally:
        bars.close()
    summary.wall_s = time.perf_counter() - start
    _write_json(out / SUMMARY_JSON, summary.to_json())
    return summary


def _size(source: str) -> int:
    """A mesh's file size [bytes], the proxy for its task time (0 if unreadable)."""
    try:
        return os.stat(source).st_size
    except OSError:
        return 0


def _check_settings(path, found, expected) -> None:
    if found != expected:
        diff = {k: (found or {}).get(k) for k in expected if (found or {}).get(k) != expected[k]}
        raise InputError(f"{str(path)!r} was made with other settings ({diff}); rerun with "
                         "those or choose another --out")


def _remove_partials(out: pathlib.Path, name: str) -> None:
    d = out / PARTIAL_DIR / name
    if d.is_dir():
        for p in d.glob("seed-*.json"):
            p.unlink(missing_ok=True)
        try:
            d.rmdir()
            (out / PARTIAL_DIR).rmdir()
        except OSError:
            pass  # another object's partials are still there


def _died(seed: int, exc: BaseException) -> dict:
    return {"seed": int(seed), "error": f"worker process died ({type(exc).__name__}: {exc}); "
            "rerun to retry", "error_type": type(exc).__name__}


def _run_pool(config: DatasetConfig, tasks, accept) -> int:
    """A local process pool; forkserver (or spawn): Drake must not be forked. Returns the
    number of workers."""
    workers = min(config.n_workers, len(tasks))
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    with concurrent.futures.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context(method)) as pool:
        futures = {pool.submit(run_task, config, spec, seed): (spec, seed)
                   for spec, seed in tasks}
        try:
            for future in concurrent.futures.as_completed(futures):
                spec, seed = futures[future]
                try:
                    part = future.result()
                except concurrent.futures.process.BrokenProcessPool as exc:
                    # a worker died (e.g. killed, out of memory): every task still in the pool
                    # is lost with it; they are recorded as failed and a rerun retries them
                    part = _died(seed, exc)
                accept(spec, part)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return workers


def _run_ray(config: DatasetConfig, tasks, accept) -> int:
    """Ray tasks, one per (object, seed); a local Ray unless ``ray_address`` is given.
    Returns the cluster's CPU count (the workers)."""
    try:
        import ray
    except ImportError:
        raise InputError("--ray needs Ray: pip install 'drake_grasp[ray]'") from None
    started = False
    if not ray.is_initialized():
        kwargs = ({"address": config.ray_address} if config.ray_address else
                  {"num_cpus": config.n_workers, "include_dashboard": False})
        # the workers import drake_grasp from where this process does (a source checkout too)
        root = str(pathlib.Path(__file__).resolve().parent.parent)
        env = {"PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH"))
                                             if p)}
        ray.init(log_to_driver=False, runtime_env={"env_vars": env}, **kwargs)
        started = True
    try:
        workers = int(ray.cluster_resources().get("CPU", config.n_workers))
        remote = ray.remote(num_cpus=1)(run_task)
        refs = {remote.remote(config, spec, seed): (spec, seed) for spec, seed in tasks}
        waiting = list(refs)
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            for ref in ready:
                spec, seed = refs[ref]
                try:
                    part = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the worker or its node died
                    part = _died(seed, exc)
                accept(spec, part)
        return workers
    finally:
        if started:
            ray.shutdown()


class _Bars:
    """Two tqdm bars on stderr: objects and grasps."""

    def __init__(self, objects: int, grasps: int, enabled: bool, done: int):
        from tqdm import tqdm

        self.objects = tqdm(total=objects, initial=done, desc="objects", unit="obj",
                            file=sys.stderr, disable=not enabled, position=0, dynamic_ncols=True)
        self.grasps = tqdm(total=grasps, desc="grasps", unit="grasp", file=sys.stderr,
                           disable=not enabled, position=1, dynamic_ncols=True)

    def object_done(self, grasps: int) -> None:
        self.objects.update(1)
        self.grasps.update(grasps)

    def close(self) -> None:
        self.grasps.close()
        self.objects.close()


# ------------------------------------------------------------------ DexGraspBench export


def pose7(X) -> list[float]:
    """[x y z qw qx qy qz] of a (4, 4) pose (DexGraspBench's and MuJoCo's order)."""
    from scipy.spatial.transform import Rotation

    X = np.asarray(X, dtype=float)
    x, y, z, w = Rotation.from_matrix(X[:3, :3]).as_quat()
    if w < 0:
        x, y, z, w = -x, -y, -z, -w  # one of the two quaternions: w ≥ 0
    return [*X[:3, 3].tolist(), float(w), float(x), float(y), float(z)]


def export_dexgraspbench(header: dict, grasps: list, out_dir) -> list[pathlib.Path]:
    """Writes one DexGraspBench per-grasp ``RANK.npy`` per grasp (layout: module docstring)."""
    import io

    files = {}
    for g in grasps:
        names = sorted(g["joints"])
        data = {"obj_path": header["object"]["source"],
                "obj_scale": float(header["object"]["scale"]),
                "obj_pose": np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
                "grasp_pose": np.array(pose7(g["X_FH"])),
                "pregrasp_pose": np.array(pose7(g["X_FH"])),
                "joint_names": names,
                "pregrasp_qpos": np.array([g["pregrasp_joints"][n] for n in names]),
                "grasp_qpos": np.array([g["joints"][n] for n in names]),
                "squeeze_qpos": np.array([g["squeeze_joints"][n] for n in names])}
        buffer = io.BytesIO()
        np.save(buffer, data, allow_pickle=True)
        files[f"{g['rank']}.npy"] = (lambda b: (lambda p: p.write_bytes(b)))(buffer.getvalue())
    return write_atomically(out_dir, files) if files else []


# ------------------------------------------------------------------ the CLI


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m drake_grasp.dataset", description=__doc__,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--objects", nargs="+", required=True, metavar="DIR_OR_NAME",
                   help="shipped names, mesh files or directories of meshes")
    if _HAS_HAND:
        p.add_argument("--hand", metavar="NAME_OR_YAML", help="the hand (docs/hands.md)")
    p.add_argument("--grasps-per-object", type=int, default=DatasetConfig.grasps_per_object,
                   metavar="K", help="distinct grasps kept per object (default %(default)s)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes, or a local Ray's CPUs (default: all cores)")
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                   help="run on Ray: a local one, or the cluster at ADDRESS")
    p.add_argument("--validate", metavar="PROTOCOL",
                   help="check every kept grasp in physics (dexgraspbench, gravity6, push; "
                        "docs/validate.md) and record the verdict")
    p.add_argument("--seeds", type=int, nargs="+", default=list(DatasetConfig.seeds),
                   metavar="S", help="one search per object and seed (default 0)")
    p.add_argument("--iterations", type=int, metavar="N",
                   help="SA iterations per search (default: the planner's, 70)")
    p.add_argument("--objective", choices=("q_lp", "r_ball"),
                   help="what each search optimizes (default q_lp)")
    p.add_argument("--mu", type=float, metavar="MU", help="friction coefficient (default 1.0)")
    p.add_argument("--scale", type=float, default=1.0, metavar="S",
                   help="file units to metres for every mesh (default 1)")
    d = Distinctness()
    p.add_argument("--distinct-translation", type=float, default=d.translation, metavar="M",
                   help="grasps whose palm origins are this close [m] ... (default %(default)s)")
    p.add_argument("--distinct-rotation", type=float, default=d.rotation, metavar="RAD",
                   help="... and palm orientations this close [rad] ... (default %(default)s)")
    p.add_argument("--distinct-joints", type=float, default=d.joints, metavar="RAD",
                   help="... and every joint this close [rad] are the same grasp "
                        "(default %(default)s)")
    p.add_argument("--dexgraspbench", action="store_true",
                   help="also write DIR/dexgraspbench/NAME/RANK.npy per grasp")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def config_from_args(args) -> DatasetConfig:
    return DatasetConfig(objects=tuple(args.objects), out=args.out,
                         grasps_per_object=args.grasps_per_object, seeds=tuple(args.seeds),
                         iterations=args.iterations, objective=args.objective, mu=args.mu,
                         scale=args.scale, workers=args.workers,
                         distinct=Distinctness(args.distinct_translation, args.distinct_rotation,
                                               args.distinct_joints), ray=args.ray is not None,
                         ray_address=args.ray or None, hand=getattr(args, "hand", None),
                         validate_protocol=args.validate,
                         dexgraspbench=args.dexgraspbench, progress=not args.no_progress)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        summary = run(config_from_args(args))
    except InputError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted; finished objects are written, rerun to resume",
              file=sys.stderr)
        return 130
    for line in summary.lines():
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
