"""From a planner's result.json (or its in-memory grasp) to what the shake rig takes.

A result names its hand (``hand.description``: a shipped name or a YAML path) and gives the
best grasp's palm pose ``best.X_FH`` (the palm frame H in the mesh file's frame F) and every
hand joint's position (``best.joints``). Results written before hands became data have no
``hand`` key and give the Barrett angles as ``spread``/``proximal``/``distal``; they are read as
the shipped ``barrett`` hand.
"""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np

from drake_grasp.errors import InputError

__all__ = ["read_result", "hand_of", "planned_from_json", "planned_from_grasp"]


def read_result(path) -> dict:
    """The JSON of a drake_grasp.plan result.json, checked enough to validate its best grasp.

    Raises:
        InputError: missing, unreadable, not JSON, not a plan result, or without a best grasp.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise InputError(f"'{path}' is a directory; pass its result.json")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"result file '{path}' does not exist; pass the result.json that "
                         "plan --out wrote") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read result file '{path}' as JSON ({exc}); pass the "
                         "result.json that plan --out wrote") from None
    if not isinstance(data, dict) or not str(data.get("format", "")).startswith("drake_grasp.plan/"):
        raise InputError(f"'{path}' is not a drake_grasp.plan result (no 'format' key); pass "
                         "the result.json that plan --out wrote")
    if data.get("best") is None:
        raise InputError(f"'{path}' has no best grasp (the search found no force-closure "
                         "grasp); nothing to validate")
    try:
        source = data["object"]["source"]
        float(data["object"]["scale"])
        np.asarray(data["center_of_mass"], dtype=float).reshape(3)
        X = np.asarray(data["best"]["X_FH"], dtype=float).reshape(4, 4)
    except (KeyError, TypeError, ValueError):
        raise InputError(f"'{path}' is malformed (object, center_of_mass or best.X_FH missing "
                         "or not numbers); re-run plan --out") from None
    if not np.all(np.isfinite(X)):
        raise InputError(f"'{path}': best.X_FH is not finite; re-run plan --out")
    if source is None:
        raise InputError(f"'{path}' was planned on an in-memory mesh (object.source is null); "
                         "use drake_grasp.validate.ShakeRig with the mesh yourself")
    return data


def hand_of(data: dict):
    """The HandDescription a result was planned with (``barrett`` for results without one)."""
    from drake_grasp.hands.description import load_hand_description

    hand = data.get("hand") or {}
    if not isinstance(hand, dict):
        raise InputError("result.json 'hand' must be an object {name, description, palm_frame}")
    desc = load_hand_description(hand.get("description") or hand.get("name") or "barrett")
    frame = hand.get("palm_frame")
    if frame is not None and frame != desc.palm.frame:
        raise InputError(f"result.json places palm frame {frame!r} but hand {desc.name!r} "
                         f"has palm frame {desc.palm.frame!r}; use the hand it was planned with")
    return desc


def _checked_joints(joints, desc, where: str) -> dict[str, float]:
    out = {}
    for name in desc.joint_names:
        if name not in joints:
            if name in desc.fixed:
                out[name] = float(desc.fixed[name])
                continue
            raise InputError(f"{where} gives no position for joint {name!r} of hand "
                             f"{desc.name!r}; re-run plan --out")
        value = float(joints[name])
        if not math.isfinite(value):
            raise InputError(f"{where}: joint {name!r} = {value!r} is not finite")
        out[name] = value
    return out


def planned_from_json(data: dict, desc):
    """The result's best grasp as a :class:`~drake_grasp.validate.physics.PlannedGrasp`."""
    from drake_grasp.results import legacy_barrett_joints, pose_in_object_frame
    from drake_grasp.validate.physics import PlannedGrasp

    best = data["best"]
    try:
        joints = best.get("joints") or legacy_barrett_joints(best)
    except (KeyError, TypeError, ValueError):
        raise InputError("result.json best has neither 'joints' nor the Barrett angles "
                         "(spread, proximal, distal); re-run plan --out") from None
    X_OH = pose_in_object_frame(best, data["center_of_mass"])
    return PlannedGrasp(X_OH, _checked_joints(joints, desc, "result.json best.joints"))


def planned_from_grasp(grasp, desc):
    """A planner's in-memory grasp (``SimulatedGrasp``: ``X_OH`` and ``joints``) as a PlannedGrasp."""
    from drake_grasp.validate.physics import PlannedGrasp

    joints = grasp.joints
    X_OH = np.asarray(getattr(grasp.X_OH, "GetAsMatrix4", lambda: grasp.X_OH)(), dtype=float)
    return PlannedGrasp(X_OH, _checked_joints(dict(joints), desc, "the grasp"))
