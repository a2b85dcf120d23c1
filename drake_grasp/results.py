"""A planner's result: JSON conversion, the quality plot, atomic output files, reading back.

The key layout of ``result.json`` is documented in :mod:`drake_grasp.plan`. Writing is free of
Drake; a grasp is anything with the fields of ``drake_grasp.grasping.SimulatedGrasp``.
:func:`load_result` reads a result back and re-evaluates its best grasp (that needs Drake).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import InputError

FRAME = "mesh file coordinates [m] (after --scale)"
RESULT_JSON = "result.json"
QUALITY_PNG = "quality.png"


def finite_or_none(value) -> float | None:
    """A float for JSON: None for None, ±inf or NaN."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def translate(p) -> np.ndarray:
    """The (4, 4) pure translation by p (3,) [m]."""
    X = np.eye(4)
    X[:3, 3] = np.asarray(p, dtype=float)
    return X


def grasp_to_json(grasp, p_FO, x_sp=None) -> dict:
    """A grasp as JSON, in the mesh file's coordinates F (p_F = p_O + p_FO).

    Args:
        grasp: a SimulatedGrasp (X_OH, joints {name: position}, preshape, contacts, q_lp,
            force_closure, r_ball).
        p_FO: (3,) centre of mass in file coordinates [m].
        x_sp: (6 + k,) starting posture that produced the grasp, or None.

    Returns:
        {"X_FH", "X_OH", "x_sp", "joints", "preshape", "contacts", "q_lp", "r_ball",
        "force_closure"}; ``joints`` is {joint name: position} [rad or m] for every movable
        hand joint, ``preshape`` {name: value}; ``contacts`` is a list of {"point", "normal",
        "link"} with points in F and inward unit normals (frame-independent: F and O differ by
        a translation).
    """
    p_FO = np.asarray(p_FO, dtype=float)
    X_OH = np.asarray(grasp.X_OH, dtype=float)
    names = tuple(getattr(grasp, "preshape_names", ()))
    values = np.asarray(getattr(grasp, "preshape", ()), dtype=float).reshape(-1)
    return {
        "X_FH": (translate(p_FO) @ X_OH).tolist(),
        "X_OH": X_OH.tolist(),
        "x_sp": None if x_sp is None else np.asarray(x_sp, dtype=float).tolist(),
        "joints": {str(k): float(v) for k, v in grasp.joints.items()},
        "preshape": {str(n): float(v) for n, v in zip(names, values)},
        "contacts": [{"point": (np.asarray(c.p_OC, dtype=float) + p_FO).tolist(),
                      "normal": np.asarray(c.n_OC, dtype=float).tolist(),
                      "link": str(c.link)} for c in grasp.contacts],
        "q_lp": finite_or_none(grasp.q_lp),
        "r_ball": finite_or_none(grasp.r_ball),
        "force_closure": bool(grasp.force_closure),
    }


def pose_in_object_frame(best_json: dict, center_of_mass) -> np.ndarray:
    """X_OH (4, 4) back from a result's ``best["X_FH"]`` and ``center_of_mass`` (p_FO)."""
    return translate(-np.asarray(center_of_mass, dtype=float)) @ np.asarray(best_json["X_FH"])


def check_output_dir(path) -> pathlib.Path:
    """Checks that ``path`` is, or can be created as, a writable directory; creates nothing.

    Raises:
        InputError: one line naming the path and the reason.
    """
    out = pathlib.Path(path).expanduser()
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory; give a directory")
    ancestor = out
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(f"--out {str(out)!r} cannot be created: {str(ancestor)!r} is not a "
                         "directory")
    try:  # os.access says yes to root on read-only mounts; a real probe does not lie
        fd, probe = tempfile.mkstemp(prefix=".drake_grasp-probe-", dir=ancestor)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"--out {str(out)!r} is not writable ({exc.strerror} in "
                         f"{str(ancestor)!r}); choose another directory") from None
    return out


def write_atomically(out_dir, files: dict[str, Callable[[pathlib.Path], None]]) -> list[pathlib.Path]:
    """Writes several files into ``out_dir`` so that none is ever seen half-written.

    Each writer is called with a temporary path in ``out_dir``; only after all of them
    succeeded are the temporaries renamed (``os.replace``) to their names. On any error or
    interrupt the temporaries are removed and the existing files are left as they were.

    Args:
        out_dir: the directory (created if missing).
        files: file name -> function writing that file's content to the given path.

    Returns:
        The final paths.
    """
    out = pathlib.Path(out_dir).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    umask = os.umask(0o022)
    os.umask(umask)
    temps: dict[str, pathlib.Path] = {}
    try:
        for name, writer in files.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=out)
            os.close(fd)
            temps[name] = pathlib.Path(tmp)
            writer(temps[name])
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        for name, tmp in temps.items():
            os.replace(tmp, out / name)
    finally:
        for tmp in temps.values():
            tmp.unlink(missing_ok=True)
    return [out / name for name in files]


def json_text(payload: dict) -> str:
    """Strict JSON (no NaN/Infinity), indented, with a final newline."""
    return json.dumps(payload, indent=2, allow_nan=False) + "\n"


def plot_quality(path, history: Sequence[dict], *, label: str, title: str) -> None:
    """Writes the best quality versus iteration (Fig. 7/9/10 of the paper) as a PNG.

    Args:
        path: output file.
        history: the result's ``history`` list ({"iteration", "best", "current"}, None where no
            force-closure grasp).
        label: y-axis label, e.g. "Q_LP (lower is better)".
        title: the plot title.
    """
    # A bare Figure needs no backend: selecting one here would switch a notebook's backend.
    from matplotlib.figure import Figure  # no pyplot: no global state, no GUI backend

    it = [h["iteration"] for h in history]
    best = [np.nan if h["best"] is None else h["best"] for h in history]
    current = [np.nan if h["current"] is None else h["current"] for h in history]
    fig = Figure(figsize=(6.0, 3.6), dpi=110)
    ax = fig.add_subplot()
    ax.plot(it, current, "o", color="tab:gray", alpha=0.35, ms=3, label="current")
    ax.step(it, best, where="post", color="tab:blue", lw=2, label="best")
    if not np.isfinite(best).any():
        ax.text(0.5, 0.5, "no force-closure grasp found", ha="center", va="center",
                transform=ax.transAxes)
    ax.set_xlabel("iteration (temperature level)")
    ax.set_ylabel(label)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, format="png")



@dataclass(frozen=True)
class LoadedResult:
    """A result.json read back, with what it takes to re-evaluate its best grasp.

    Attributes:
        data: the JSON object as written (file coordinates, see drake_grasp.plan).
        object: the GraspObject reloaded from ``object.source`` at ``object.scale``.
        environment: the environment GraspObjects, in the object's frame O.
        simulation: the SimulationConfig of the run.
        hand: the HandDescription the result was planned with.
        X_OH: (4, 4) the best grasp's palm pose in the object's centre-of-mass frame O, or None.
        joints: the best grasp's {joint name: position}, or None when no grasp was FC.
    """

    data: dict
    object: object
    environment: tuple
    simulation: object
    hand: object
    X_OH: np.ndarray | None
    joints: dict | None

    def scene(self):
        """A GraspScene of the result's object, environment and hand."""
        from drake_grasp.scene import GraspScene

        return GraspScene(self.object, environment=self.environment, hand=self.hand)

    def reevaluate(self, scene=None):
        """Simulates the recorded best grasp again (no motion): a SimulatedGrasp."""
        from drake_grasp.grasping import GraspSimulator

        if self.joints is None:
            raise InputError("this result has no best grasp to re-evaluate (no FC grasp found)")
        scene = self.scene() if scene is None else scene
        return GraspSimulator(scene, self.simulation).evaluate_posture(self.X_OH, self.joints)


def legacy_barrett_joints(best: dict) -> dict:
    """{joint: position} of a result written before hands were described (Barrett angles)."""
    spread = float(best["spread"])
    joints = {"finger1_spread_joint": spread, "finger2_spread_joint": spread}
    for i in range(3):
        joints[f"finger{i + 1}_proximal_joint"] = float(best["proximal"][i])
        joints[f"finger{i + 1}_distal_joint"] = float(best["distal"][i])
    return joints


def load_result(path) -> LoadedResult:
    """Reads a planner result.json and reloads its object, environment, hand and best grasp.

    Args:
        path: the result.json written by ``python -m drake_grasp.plan --out DIR``.

    Raises:
        InputError: the file is missing, not JSON, or not a drake_grasp.plan result; or its
            mesh or hand description cannot be found (a result of an in-memory mesh has no
            ``source``).
    """
    from drake_grasp.grasping import SimulationConfig
    from drake_grasp.hands import DEFAULT_HAND, load_hand_description
    from drake_grasp.objects import load_environment, load_object

    path = pathlib.Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"result file '{path}' does not exist; pass the result.json "
                         "that plan --out wrote") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read result file '{path}' as JSON ({exc})") from None
    if not isinstance(data, dict) or not str(data.get("format", "")).startswith("drake_grasp.plan/"):
        raise InputError(f"'{path}' is not a drake_grasp.plan result (no 'format' key)")
    source = data["object"].get("source")
    if source is None:
        raise InputError(f"'{path}' was planned on an in-memory mesh (object.source is null); "
                         "load the mesh yourself and use GraspSimulator.evaluate_posture")
    hand_info = data.get("hand") or {}
    hand = load_hand_description(hand_info.get("description") or hand_info.get("name") or DEFAULT_HAND)
    obj = load_object(source, scale=data["object"]["scale"])
    environment = tuple(load_environment(e["source"], obj) for e in data.get("environment", []))
    fields = {f.name for f in dataclasses.fields(SimulationConfig)}
    simulation = SimulationConfig(**{k: v for k, v in data["params"].items() if k in fields})
    best = data.get("best")
    X_OH = joints = None
    if best is not None:
        X_OH = pose_in_object_frame(best, data["center_of_mass"])
        joints = best.get("joints") or legacy_barrett_joints(best)
    return LoadedResult(data, obj, environment, simulation, hand, X_OH, joints)
