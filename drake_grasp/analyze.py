"""Force-closure analysis of a contact set: the paper's LP test and its baselines.

    python -m drake_grasp.analyze CONTACTS.json [--mu MU] [--edges M]
        [--edge-scaling normal|unit] [--reduction-point K] [--radius R]
        [--solver clarabel|clp] [--json]

CONTACTS.json holds ``{"points": [[x, y, z], ...], "normals": [[x, y, z], ...]}`` (object
frame, metres; normals point into the object) and optionally ``mu``, ``edges``, ``center``
(torque origin [m], default the coordinate origin) and ``radius`` (torque radius [m],
default 1). Flags override the file. K is a 0-based contact index (0 = the paper's c_1).

Prints a readable summary, or with ``--json`` exactly one JSON object: ``force_closure``
(the paper's Algorithm 1), ``q_lp`` (null when not FC), ``q_lp_per_reduction_point``,
``r_ball`` (0 when not FC), ``condition_16``, ``failed``, ``lp_status``,
``hull_force_closure``, ``ray_shooting_force_closure``, ``exact_force_closure``,
``solver``, ``time_s`` (the paper's test with its program already built) and the settings
used. Bad input: a one-line message, exit code 2. At most MAX_WRENCHES = 512 primitive
wrenches (n contacts × m edges, e.g. 64 contacts at m = 8) are analysed, so that a run takes
seconds: r_ball and the hull test build the 6-D convex hull of the n·m wrenches, whose cost
grows about as (n·m)^2.5 and most with few contacts and many edges (qhull alone: 1.5 s at
32 contacts × 16 edges, 2.5-11 s at 4-8 × 64, 8 s at 125 × 8, no answer in 300 s at 500 × 8),
and Q_LP per reduction point solves n LPs of n·m columns. Larger sets are refused up front.

Example: ``python -m drake_grasp.analyze examples/liu_grasp.json --mu 0.3``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from drake_grasp.cli import OneLineParser
from drake_grasp.closure import (
    SOLVERS,
    exact_force_closure,
    force_closure,
    ray_shooting_force_closure,
)
from drake_grasp.contacts import EDGE_SCALINGS, MAX_EDGES, MAX_MU, primitive_wrenches, validate_contacts
from drake_grasp.errors import DrakeGraspError, InputError
from drake_grasp.metrics import r_ball

__all__ = ["AnalysisConfig", "MAX_WRENCHES", "load_config", "main", "run"]

MAX_WRENCHES = 512  # n contacts × m edges; see the module docstring


@dataclasses.dataclass
class AnalysisConfig:
    """One analysis: contacts plus settings.

    Attributes:
        points: (n, 3) contact points p_OC [m].
        normals: (n, 3) inward normals n_OC.
        mu: Coulomb friction coefficient.
        edges: cone edges m.
        scaling: ``"normal"`` (eq. 2) or ``"unit"``.
        reduction_point: 0-based index of the contact playing c_1.
        center: (3,) torque origin [m] for the wrenches (r_ball, hull, ray shooting, exact).
        radius: torque radius [m].
        solver: LP solver, ``"clarabel"`` or ``"clp"``.
        name: a label for the summary.
    """

    points: np.ndarray
    normals: np.ndarray
    mu: float
    edges: int = 8
    scaling: str = "normal"
    reduction_point: int = 0
    center: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    radius: float = 1.0
    solver: str = "clarabel"
    name: str = ""


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{what} must be a number, got {value!r}")
    return float(value)


def _integer(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{what} must be an integer, got {value!r}")
    return value


def load_config(path, *, mu=None, edges=None, scaling=None, reduction_point=None, radius=None,
                solver=None) -> AnalysisConfig:
    """Reads CONTACTS.json and applies overrides (None = keep the file's value or the default).

    Raises:
        InputError: unreadable file, bad JSON, missing keys, bad shapes or values.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"contacts file {str(path)!r} does not exist; pass a JSON file with points and normals") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read contacts file {str(path)!r}: {error}") from None
    except json.JSONDecodeError as error:
        raise InputError(f"{str(path)!r} is not valid JSON ({error.msg} at line {error.lineno}); fix the file") from None
    if not isinstance(data, dict):
        raise InputError(f"{str(path)!r} must hold a JSON object with 'points' and 'normals'")
    for key in ("points", "normals"):
        if key not in data:
            raise InputError(f"{str(path)!r} has no {key!r}; add a list of [x, y, z] per contact")
    try:
        points = np.array(data["points"], dtype=float)
        normals = np.array(data["normals"], dtype=float)
        center = np.array(data.get("center", [0.0, 0.0, 0.0]), dtype=float)
    except (TypeError, ValueError):
        raise InputError("points, normals and center must be lists of numbers [x, y, z]") from None
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise InputError(f"center must be 3 finite numbers [m], got {data.get('center')!r}")
    if mu is None:
        if "mu" not in data:
            raise InputError("no friction coefficient: give --mu or a 'mu' key in the file")
        mu = _number(data["mu"], "mu")
    edges = edges if edges is not None else _integer(data.get("edges", 8), "edges")
    radius = radius if radius is not None else _number(data.get("radius", 1.0), "radius")
    config = AnalysisConfig(
        points=points, normals=normals, mu=float(mu), edges=int(edges), scaling=scaling or "normal",
        reduction_point=0 if reduction_point is None else int(reduction_point), center=center,
        radius=float(radius), solver=solver or "clarabel", name=str(data.get("name", path.stem)),
    )
    validate(config)
    return config


def validate(config: AnalysisConfig) -> None:
    """Checks a config; raises InputError naming the first bad value."""
    config.points, config.normals = validate_contacts(config.points, config.normals, config.mu, config.edges,
                                                      radius=config.radius)
    n = config.points.shape[0]
    if n == 0:
        raise InputError("no contacts given; 'points' and 'normals' must not be empty")
    if n * config.edges > MAX_WRENCHES:
        raise InputError(f"{n} contacts × {config.edges} edges = {n * config.edges} wrenches is more than "
                         f"the analysis handles ({MAX_WRENCHES}: its 6-D hull grows ~(n·m)^2.5, minutes "
                         f"at 4000); use at most {MAX_WRENCHES // config.edges} contacts at m = "
                         f"{config.edges} (merge nearby ones) or fewer --edges")
    if not isinstance(config.reduction_point, (int, np.integer)) or isinstance(config.reduction_point, bool):
        raise InputError(f"reduction point K must be an integer, got {config.reduction_point!r}")
    if not 0 <= config.reduction_point < n:
        raise InputError(f"reduction point K={config.reduction_point} is out of range; use 0..{n - 1} (0-based)")
    if config.scaling not in EDGE_SCALINGS:
        raise InputError(f"edge scaling must be one of {EDGE_SCALINGS}, got {config.scaling!r}")
    if not isinstance(config.solver, str) or config.solver not in SOLVERS:
        raise InputError(f"solver must be one of {sorted(SOLVERS)}, got {config.solver!r}")


def _finite_or_none(value: float):
    return None if not math.isfinite(value) else float(value)


def run(config: AnalysisConfig) -> dict:
    """Runs every test on one contact set and returns the JSON-ready report."""
    validate(config)
    c = config
    # every reduction point first: this also builds the program, so time_s is a reused-program time
    per_point = [force_closure(c.points, c.normals, c.mu, c.edges, reduction_point=k, radius=c.radius,
                               scaling=c.scaling, solver=c.solver).q_lp for k in range(len(c.points))]
    paper = force_closure(c.points, c.normals, c.mu, c.edges, reduction_point=c.reduction_point,
                          radius=c.radius, scaling=c.scaling, solver=c.solver)
    w = primitive_wrenches(c.points, c.normals, c.mu, c.edges, center=c.center, radius=c.radius,
                           scaling=c.scaling)
    radius_ball = float(r_ball(w))  # the hull test is r_ball > 0: one qhull run for both
    return {
        "name": c.name,
        "n": int(len(c.points)),
        "mu": c.mu,
        "edges": c.edges,
        "edge_scaling": c.scaling,
        "reduction_point": c.reduction_point,
        "radius": c.radius,
        "center": [float(x) for x in c.center],
        "force_closure": bool(paper.force_closure),
        "q_lp": _finite_or_none(paper.q_lp),
        "q_lp_per_reduction_point": [_finite_or_none(q) for q in per_point],
        "condition_16": bool(paper.condition_16),
        "failed": paper.failed,
        "lp_status": paper.lp_status,
        "r_ball": radius_ball,
        "hull_force_closure": radius_ball > 0.0,
        "ray_shooting_force_closure": bool(ray_shooting_force_closure(w, solver=c.solver)),
        "exact_force_closure": bool(exact_force_closure(c.points, c.normals, c.mu, center=c.center,
                                                        radius=c.radius)),
        "solver": paper.solver,
        "time_s": paper.time_s,
    }


def _yes(flag: bool) -> str:
    return "FC" if flag else "not FC"


def summary(report: dict) -> str:
    """A readable multi-line summary of :func:`run`'s report."""
    k = report["reduction_point"]
    q = report["q_lp"]
    why = {None: "", "too_few_contacts": " (n < 3)", "condition_16": " (condition (16) fails)",
           "lp_infeasible": " (LP (14) infeasible)"}[report["failed"]]
    per = "  ".join(f"c{i + 1} {'inf' if v is None else f'{v:.3f}'}"
                    for i, v in enumerate(report["q_lp_per_reduction_point"]))
    return "\n".join([
        f"{report['name']}: n = {report['n']} contacts, mu = {report['mu']:g}, m = {report['edges']} edges "
        f"({report['edge_scaling']} scaling), torque radius r = {report['radius']:g} m",
        f"Paper's FC test (Algorithm 1, reduction point c{k + 1}, {report['solver']}): "
        f"{_yes(report['force_closure'])}{why}"
        + (f", Q_LP = {q:.4f}" if q is not None else "")
        + f"  [LP {report['lp_status']}, {report['time_s'] * 1e6:.0f} us]",
        f"Q_LP per reduction point: {per}",
        f"Hull test (origin strictly inside conv(w_ij)): {_yes(report['hull_force_closure'])}, "
        f"r_ball = {report['r_ball']:.4f}",
        f"Liu's ray shooting: {_yes(report['ray_shooting_force_closure'])}",
        f"Exact Coulomb cones (SOCP): {_yes(report['exact_force_closure'])}",
    ])


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="python -m drake_grasp.analyze", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("contacts", metavar="CONTACTS.json", help="points and inward normals [m]")
    parser.add_argument("--mu", type=float, metavar="MU", help=f"Coulomb friction coefficient in (0, {MAX_MU:g}]")
    parser.add_argument("--edges", type=int, metavar="M", help=f"friction-cone edges m in [3, {MAX_EDGES}] (default 8)")
    parser.add_argument("--edge-scaling", choices=EDGE_SCALINGS, help="normal: s·z = 1 (eq. 2, default); unit")
    parser.add_argument("--reduction-point", type=int, metavar="K", help="0-based contact index (default 0 = c_1)")
    parser.add_argument("--radius", type=float, metavar="R", help="torque radius [m] (default 1)")
    parser.add_argument("--solver", choices=sorted(SOLVERS), help="LP solver (default clarabel)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    return parser


def main(argv=None) -> int:
    """CLI entry point; returns the exit code (2 on bad input)."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    try:
        config = load_config(args.contacts, mu=args.mu, edges=args.edges, scaling=args.edge_scaling,
                             reduction_point=args.reduction_point, radius=args.radius, solver=args.solver)
        report = run(config)
    except InputError as error:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
        return 2
    except DrakeGraspError as error:
        print(f"{parser.prog}: failed: {error}", file=sys.stderr)
        return 1
    print(json.dumps(report) if args.json else summary(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
