"""A described hand in a MultibodyPlant: position maps, closing drives, kinematic bounds, reach.

:class:`HandModel` adds the URDF of a :class:`~drake_grasp.hands.HandDescription` to any
``MultibodyPlant`` (continuous or discrete, floating or welded) and maps a palm pose ``X_OH``
(the pose of the palm frame H, which may be offset from the palm body B: X_OB = X_OH·X_HB)
and a **joint vector** q — one position per movable hand joint, in ``desc.joint_names``
order, [rad] or [m] — to the plant's positions. Nothing here simulates dynamics.

**Drives.** Each closing joint c is a drive: it moves from ``open`` toward ``closed`` at its
``speed``, carrying its coupled followers (q_f = ratio·q_c + offset). A drive *moves* the
links below c and below its followers. GraspIt!'s rule, used by the closing motion: a link
that touches stops every drive that moves it, except that a breakaway follower whose own
links have not touched detaches and goes on alone to its ``closed``.

**Kinematic bounds** (:class:`HandKinematics`, from the URDF's collision geometry): every
collision shape is a point set with a padding (:mod:`drake_grasp.hands.shapes`). A point of
link ℓ moves by at most ρ_jℓ·|Δq_j| when joint j turns by Δq_j, ρ_jℓ the largest distance of
ℓ's points from j's axis (1 m/m for a prismatic joint). With no movable joint between j and
ℓ, ρ_jℓ is a constant; with one (k, e.g. the Barrett distal joint below the proximal one) it
is tabulated over q_k (64 cells, each cell's value covering the whole cell and every later
cell in k's closing direction, since k only moves that way while closing); with more, it is
the triangle inequality through the joint origins. The **reach** is the radius of a ball
about H's origin containing every collision geometry of the open hand at any preshape in
range: a grid over the preshape values that move each link plus the bound of how far its
points move within a grid cell; it replaces the Barrett-only ``HAND_CLEARANCE``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint

from drake_grasp.errors import InputError
from drake_grasp.hands.description import HandDescription, load_hand_description
from drake_grasp.hands.shapes import shape_points

__all__ = ["HandModel", "HandKinematics", "Drive", "Follower", "pose_parts"]

log = logging.getLogger("drake_grasp")

_TOL = 1e-9  # [rad or m] joint values this far outside a limit are snapped onto it
_CELLS = 64  # cells of a tabulated lever bound


@dataclass(frozen=True)
class Follower:
    """A coupled joint of a drive: q = ratio·q_leader + offset (indices into the joint vector)."""

    joint: int
    ratio: float
    offset: float
    breakaway: bool
    closed: float
    open: float  # its position in the open hand: ratio·(the leader's open) + offset

    @property
    def direction(self) -> float:
        """+1 or -1: the way the follower moves when it closes alone (from open toward closed)."""
        return 1.0 if self.closed >= self.open else -1.0


@dataclass(frozen=True)
class Drive:
    """A closing joint with its followers (indices into the joint vector).

    Attributes:
        joint: the closing joint's index; name: its name.
        open, closed: its positions [rad or m]; speed: relative closing speed (> 0).
        direction: +1 if closing increases it, else -1.
        followers: its coupled joints.
    """

    joint: int
    name: str
    open: float
    closed: float
    speed: float
    direction: float
    followers: tuple[Follower, ...]


def _quaternion_wxyz(R) -> list[float]:
    """Unit quaternion (w, x, y, z) of a 3x3 rotation given as nested lists (Shepperd's method)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    tr = r00 + r11 + r22
    if tr > max(r00, r11, r22):
        s = 2.0 * math.sqrt(1.0 + tr)
        return [0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s]
    if r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        return [(r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s]
    if r11 >= r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        return [(r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s]
    s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
    return [(r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s]


def as_matrix(X) -> np.ndarray:
    """(4, 4) float copy of a RigidTransform or 4x4 matrix (not validated)."""
    if isinstance(X, RigidTransform):
        return X.GetAsMatrix4()
    return np.array(X, dtype=float)


def pose_parts(X_OH):
    """(wxyz quaternion, translation) of a RigidTransform or a 4x4 homogeneous matrix.

    Raises:
        InputError: a matrix that is not 4x4, not finite, or not a proper rigid transform
            (rotation orthonormal to 1e-6, determinant +1, last row [0 0 0 1]).
    """
    if isinstance(X_OH, RigidTransform):
        return X_OH.rotation().ToQuaternion().wxyz(), X_OH.translation()
    X = np.asarray(X_OH, dtype=float)
    if X.shape != (4, 4):
        raise InputError(f"X_OH must be a RigidTransform or a 4x4 matrix, got shape {X.shape}")
    rows = X.tolist()
    R = [r[:3] for r in rows[:3]]
    a, b, c = R
    cross = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    err = max(abs(sum(u * v for u, v in zip(x, y)) - (1.0 if i == j else 0.0))
              for i, x in enumerate(R) for j, y in enumerate(R) if j >= i)
    err = max(err, max(abs(u - v) for u, v in zip(cross, c)), max(abs(u - v) for u, v in zip(rows[3], (0, 0, 0, 1))))
    if not err <= 1e-6:  # also catches NaN
        raise InputError("X_OH is not a rigid transform (rotation not orthonormal/right-handed or last "
                         "row not [0 0 0 1]); orthonormalize it or pass a RigidTransform")
    return _quaternion_wxyz(R), [rows[0][3], rows[1][3], rows[2][3]]


class HandModel:
    """One described hand in a MultibodyPlant.

    Create it with :meth:`add_to` before ``plant.Finalize()``; the position maps are built on
    first use after finalization.

    Attributes:
        desc: the HandDescription.
        plant, model_instance: where the hand lives.
        joint_names: the joint vector's order (``desc.joint_names``).
        link_names: the hand's links, palm body first (``desc.link_names``).
        finger_names: the described fingers.
        drives: one :class:`Drive` per closing joint, in YAML order.
        lower, upper: (n,) joint limits from the plant [rad or m].
    """

    def __init__(self, plant: MultibodyPlant, model_instance, desc: HandDescription):
        self.plant, self.model_instance, self.desc = plant, model_instance, desc
        self.joint_names = tuple(desc.joint_names)
        self.link_names = tuple(desc.link_names)
        self.finger_names = tuple(desc.fingers)
        self._index = {name: i for i, name in enumerate(self.joint_names)}
        self.palm_body = plant.GetBodyByName(desc.palm.body, model_instance)
        self.palm_frame = plant.GetFrameByName(desc.palm.frame, model_instance)
        self.lower = np.array([desc.joint_limits[j][0] for j in self.joint_names], dtype=float)
        self.upper = np.array([desc.joint_limits[j][1] for j in self.joint_names], dtype=float)
        followers: dict[str, list[Follower]] = {}
        for c in desc.couplings:
            lead_open = float(desc.closing_spec(c.follows).open)
            followers.setdefault(c.follows, []).append(
                Follower(self._index[c.joint], float(c.ratio), float(c.offset), bool(c.breakaway), float(c.closed),
                         float(c.ratio) * lead_open + float(c.offset)))
        self.drives = tuple(
            Drive(self._index[c.joint], c.joint, float(c.open), float(c.closed), float(c.speed),
                  1.0 if c.closed >= c.open else -1.0, tuple(followers.get(c.joint, ())))
            for c in desc.closing)
        n, k = len(self.joint_names), len(desc.preshape)
        base = np.array([desc.fixed.get(j, 0.0) for j in self.joint_names], dtype=float)
        for d in self.drives:
            base[d.joint] = d.open
            for f in d.followers:
                base[f.joint] = f.open
        gains = np.zeros((n, k))
        for i, p in enumerate(desc.preshape):
            for joint, gain in p.joints.items():
                gains[self._index[joint], i] = gain
                base[self._index[joint]] = 0.0
        self._open_base, self._gains = base, gains
        self.preshape_lower = np.array([p.lower for p in desc.preshape], dtype=float)
        self.preshape_upper = np.array([p.upper for p in desc.preshape], dtype=float)
        self._slots = None
        self._kinematics = None

    # ---- construction ----------------------------------------------------------------------
    @staticmethod
    def add_to(plant: MultibodyPlant, hand="barrett", name: str | None = None) -> HandModel:
        """Parses the hand's URDF into ``plant`` (not yet finalized).

        Parsing is strict (any warning is an error). The hand's joints get their open
        positions (at the lower end of each preshape range) as defaults.

        Args:
            plant: any MultibodyPlant, continuous or discrete; weld the palm yourself before
                ``Finalize()`` for a fixed hand (the palm is floating otherwise).
            hand: a HandDescription, a shipped hand name or a hand YAML path.
            name: the model instance's name (default: the description's name).

        Raises:
            InputError: the plant is finalized, the name is taken, or the description is bad.
        """
        desc = load_hand_description(hand)
        name = desc.name if name is None else name
        if plant.is_finalized():
            raise InputError("the plant is already finalized; call HandModel.add_to before plant.Finalize()")
        if plant.HasModelInstanceNamed(name):
            raise InputError(f"name={name!r} is already a model instance of the plant; pick another name")
        if not Path(desc.urdf).is_file():
            raise InputError(f"hand URDF {str(desc.urdf)!r} not found; fix the 'urdf' field of {desc.yaml_path}")
        parser = Parser(plant)
        parser.SetStrictParsing()
        parser.SetAutoRenaming(True)
        (instance,) = parser.AddModels(str(desc.urdf))
        if plant.GetModelInstanceName(instance) != name:
            plant.RenameModelInstance(instance, name)
        hand_model = HandModel(plant, instance, desc)
        q0 = hand_model.open_joints(hand_model.preshape_lower)
        for i, joint_name in enumerate(hand_model.joint_names):
            joint = plant.GetJointByName(joint_name, instance)
            if isinstance(joint, RevoluteJoint):
                joint.set_default_angle(float(q0[i]))
            elif isinstance(joint, PrismaticJoint):
                joint.set_default_translation(float(q0[i]))
        return hand_model

    # ---- joint vectors ------------------------------------------------------------------------
    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def joint_index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise InputError(f"{name!r} is not a movable joint of hand {self.desc.name!r}; "
                             f"use one of {list(self.joint_names)}") from None

    def check_preshape(self, preshape) -> np.ndarray:
        """(k,) preshape values, validated (clipped within 1e-9 of the range)."""
        # the back-off loop asks for the same values at every closing: remember the last
        key = None
        if isinstance(preshape, np.ndarray) and preshape.ndim == 1 and preshape.dtype.kind == "f":
            key = tuple(preshape.tolist())
        last = self.__dict__.get("_last_preshape")
        if key is not None and last is not None and key == last[0]:
            return last[1].copy()
        k = len(self.preshape_lower)
        try:
            s = np.asarray(preshape, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            s = np.full(k + 1, np.nan)
        if s.shape != (k,) or not np.all(np.isfinite(s)):
            raise InputError(f"preshape={preshape!r} must be {k} finite numbers "
                             f"{list(self.desc.preshape_names)} for hand {self.desc.name!r}")
        if np.any(s < self.preshape_lower - _TOL) or np.any(s > self.preshape_upper + _TOL):
            raise InputError(f"preshape={s.tolist()} is outside its range "
                             f"{list(zip(self.preshape_lower.tolist(), self.preshape_upper.tolist()))} "
                             f"for hand {self.desc.name!r}")
        s = np.clip(s, self.preshape_lower, self.preshape_upper)
        if key is not None:
            self._last_preshape = (key, s.copy())
        return s

    def open_joints(self, preshape=(), *, checked: bool = False) -> np.ndarray:
        """(n,) joint vector of the open hand at the preshape values (k,) (docs/hands.md);
        ``checked``: the values come from :meth:`check_preshape` (not validated again)."""
        s = np.asarray(preshape, dtype=float) if checked else self.check_preshape(preshape)
        return self._open_base + self._gains @ s

    def preshape_of(self, q) -> np.ndarray:
        """(k,) the preshape values a joint vector was set to (from each value's first joint)."""
        q = np.asarray(q, dtype=float)
        out = []
        for i in range(self._gains.shape[1]):
            j = int(np.flatnonzero(self._gains[:, i])[0])
            out.append(q[j] / self._gains[j, i])
        return np.clip(np.array(out, dtype=float), self.preshape_lower, self.preshape_upper)

    def check_joints(self, q) -> np.ndarray:
        """(n,) a validated joint vector (a dict {name: value} is completed by the open hand)."""
        if isinstance(q, dict):
            unknown = sorted(set(q) - set(self.joint_names))
            if unknown:
                raise InputError(f"joints {unknown} are not movable joints of hand {self.desc.name!r}; "
                                 f"use {list(self.joint_names)}")
            base = self.open_joints(self.preshape_lower).copy()
            for name, v in q.items():
                base[self._index[name]] = v
            q = base
        try:
            a = np.asarray(q, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            a = np.full(self.num_joints + 1, np.nan)
        if a.shape != (self.num_joints,) or not np.all(np.isfinite(a)):
            raise InputError(f"joints must be {self.num_joints} finite positions {list(self.joint_names)} "
                             f"[rad or m], got {q!r}")
        bad = np.flatnonzero((a < self.lower - _TOL) | (a > self.upper + _TOL))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"joint {self.joint_names[i]} = {a[i]!r} is outside its limits "
                             f"[{self.lower[i]:.6g}, {self.upper[i]:.6g}]; clip it")
        return np.clip(a, self.lower, self.upper)

    def joint_dict(self, q) -> dict[str, float]:
        """{joint name: position} of a joint vector."""
        return {name: float(v) for name, v in zip(self.joint_names, np.asarray(q, dtype=float))}

    # ---- position maps ------------------------------------------------------------------------
    def _build_slots(self) -> None:
        plant = self.plant
        if not plant.is_finalized():
            raise InputError("finalize the plant (plant.Finalize()) before setting hand positions")
        full = np.arange(plant.num_positions(), dtype=float)
        inst = plant.GetPositionsFromArray(self.model_instance, full).astype(int)
        slot = {int(q): k for k, q in enumerate(inst)}
        self.floating = bool(self.palm_body.is_floating_base_body())
        if self.floating:
            base = slot[self.palm_body.floating_positions_start()]
            self.quat_slots = np.arange(base, base + 4)
            self.xyz_slots = np.arange(base + 4, base + 7)
        else:
            self.quat_slots = self.xyz_slots = None
        self.joint_slots = np.array(
            [slot[plant.GetJointByName(j, self.model_instance).position_start()] for j in self.joint_names],
            dtype=int)
        self.num_positions = len(inst)
        X_BH = self.palm_frame.GetFixedPoseInBodyFrame()
        self.X_HB = X_BH.inverse().GetAsMatrix4()
        self._identity_HB = bool(np.allclose(self.X_HB, np.eye(4), atol=0.0))
        self._buffer = np.zeros(self.num_positions)
        self._slots = True

    def _ensure(self) -> None:
        if self._slots is None:
            self._build_slots()

    def palm_body_pose(self, X_OH) -> np.ndarray:
        """X_OB (4, 4): the palm body's pose for the palm frame's pose X_OH."""
        self._ensure()
        X = as_matrix(X_OH)
        return X if self._identity_HB else X @ self.X_HB

    def positions(self, X_OH, q, out: np.ndarray | None = None) -> np.ndarray:
        """The hand model instance's plant positions for palm pose ``X_OH`` and joints ``q``.

        Args:
            X_OH: pose of the palm frame H in O (= world), RigidTransform or 4x4 [m]; ignored
                (pass None) when the palm is welded.
            q: (n,) joint vector (``joint_names`` order) [rad or m]; not validated here
                (:meth:`check_joints` does that).
            out: optional buffer to write into.

        Returns:
            (num_positions,) in the order of ``plant.GetPositions(context, model_instance)``.
        """
        self._ensure()
        p = np.empty(self.num_positions) if out is None else out
        if self.floating:
            X = X_OH if (self._identity_HB or X_OH is None) else self.palm_body_pose(X_OH)
            if X is None:
                raise InputError("X_OH is required: the hand's palm is a floating body")
            if isinstance(X, np.ndarray) and X.shape == (4, 4) and np.isfinite(X[:3, 3]).all():
                # the back-off loop moves the palm along its axis: one rotation, many closings
                key = X[:3, :3].tobytes() + X[3].tobytes()
                last = self.__dict__.get("_last_rotation")
                if last is None or last[0] != key:
                    last = self._last_rotation = (key, pose_parts(X)[0])
                p[self.quat_slots] = last[1]
                p[self.xyz_slots] = X[:3, 3]
            else:
                quat, xyz = pose_parts(X)
                p[self.quat_slots] = quat
                p[self.xyz_slots] = xyz
        p[self.joint_slots] = q
        return p

    def set(self, plant: MultibodyPlant, plant_context, X_OH, q) -> None:
        """Writes ``positions(X_OH, check_joints(q))`` into ``plant_context``."""
        if plant is not self.plant:
            raise InputError("plant is not the plant this HandModel was added to")
        self._ensure()
        plant.SetPositions(plant_context, self.model_instance,
                           self.positions(X_OH, self.check_joints(q), out=self._buffer))

    def joints(self, plant_context) -> np.ndarray:
        """(n,) the joint vector stored in ``plant_context``."""
        self._ensure()
        return np.asarray(self.plant.GetPositions(plant_context, self.model_instance))[self.joint_slots]

    def pose(self, plant_context) -> RigidTransform:
        """X_OH, the palm frame H in O (= world) stored in ``plant_context``."""
        return self.palm_frame.CalcPoseInWorld(plant_context)

    def body(self, link_name: str):
        """The plant body of a hand link."""
        if link_name not in self.link_names:
            raise InputError(f"link_name={link_name!r} is not a link of hand {self.desc.name!r}; "
                             f"use one of {list(self.link_names)}")
        return self.plant.GetBodyByName(link_name, self.model_instance)

    def finger_of(self, body_or_link_name) -> str | None:
        """The finger a link belongs to (``desc.fingers``), None for the palm or other links."""
        name = body_or_link_name if isinstance(body_or_link_name, str) else body_or_link_name.name()
        name = name.rsplit("::", 1)[-1]
        for finger, links in self.desc.fingers.items():
            if name in links:
                return finger
        return None

    # ---- kinematics -------------------------------------------------------------------------
    def kinematics(self, inspector) -> HandKinematics:
        """The bounds of the closing motion and the reach (cached; needs the SceneGraph inspector)."""
        if self._kinematics is None:
            self._kinematics = HandKinematics(self, inspector)
        return self._kinematics


class _Lever:
    """ρ_jℓ as a function of the joint vector (module docstring)."""

    __slots__ = ("const", "k", "lo", "width", "table", "max")

    def __init__(self, const=None, k=None, lo=0.0, width=1.0, table=None):
        self.const, self.k, self.lo, self.width = const, k, lo, width
        self.table = None if table is None else [float(v) for v in table]
        self.max = float(const) if const is not None else float(max(self.table))

    def at(self, q) -> float:
        if self.const is not None:
            return self.const
        i = int((q[self.k] - self.lo) / self.width)
        return self.table[min(max(i, 0), len(self.table) - 1)]


class HandKinematics:
    """Per-link points, which joints move which link, lever bounds and the reach.

    Attributes:
        hand: the HandModel.
        link_points: link -> (points (k, 3) in the link's body frame, pad) [m], the union of
            its collision shapes (links without collision geometry are absent).
        ancestors: link -> joint indices of the movable joints from the palm to it.
        reach: radius [m] of a ball about H's origin containing the open hand at any preshape.
    """

    def __init__(self, hand: HandModel, inspector):
        self.hand = hand
        plant, inst = hand.plant, hand.model_instance
        hand._ensure()
        self._ctx = plant.CreateDefaultContext()
        self._q = hand.open_joints(hand.preshape_lower)
        self.link_points: dict[str, tuple[np.ndarray, float]] = {}
        for link in hand.link_names:
            body = plant.GetBodyByName(link, inst)
            pts, pad = [], 0.0
            for gid in plant.GetCollisionGeometriesForBody(body):
                sp = shape_points(inspector.GetShape(gid), where=f"{hand.desc.name}:{link}")
                X_BG = inspector.GetPoseInFrame(gid)
                pts.append(X_BG.multiply(sp.points.T).T)
                pad = max(pad, sp.pad)
            if pts:
                self.link_points[link] = (np.vstack(pts), pad)
        # joint tree
        parent_joint = {}
        for j in plant.GetJointIndices(inst):
            joint = plant.get_joint(j)
            parent_joint[joint.child_body().name()] = joint
        self._parent_joint = parent_joint
        self.ancestors: dict[str, tuple[int, ...]] = {}
        for link in hand.link_names:
            chain, body = [], link
            while body in parent_joint and body != hand.desc.palm.body:
                joint = parent_joint[body]
                if joint.name() in hand._index:
                    chain.append(hand._index[joint.name()])
                body = joint.parent_body().name()
            self.ancestors[link] = tuple(reversed(chain))
        self._joints = [plant.GetJointByName(n, inst) for n in hand.joint_names]
        self._directions = self._closing_directions()
        self._levers: dict[tuple[int, str], _Lever] = {}
        self.reach = self._reach()

    def _closing_directions(self) -> dict[int, float]:
        out = {}
        for d in self.hand.drives:
            out[d.joint] = d.direction
            for f in d.followers:
                out[f.joint] = f.direction if f.breakaway else math.copysign(1.0, f.ratio * d.direction)
        return out

    def is_prismatic(self, j: int) -> bool:
        return isinstance(self._joints[j], PrismaticJoint)

    def _set(self, q) -> None:
        self.hand.plant.SetPositions(self._ctx, self.hand.model_instance,
                                     self.hand.positions(np.eye(4) if self.hand.floating else None, q))

    def _axis_in(self, j: int):
        """(origin, unit axis) of revolute joint j in its child body frame."""
        joint = self._joints[j]
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        return X_CM.translation(), X_CM.rotation().multiply(joint.revolute_axis())

    def _points_in(self, link: str, frame_body) -> np.ndarray:
        """The link's points in ``frame_body``'s frame at the scratch configuration."""
        plant = self.hand.plant
        pts, _ = self.link_points[link]
        X = plant.CalcRelativeTransform(self._ctx, frame_body.body_frame(),
                                        self.hand.body(link).body_frame())
        return X.multiply(pts.T).T

    def lever(self, j: int, link: str) -> _Lever:
        """ρ_jℓ: a bound on the speed [m per rad or m/m] of link ℓ's points per unit of joint j."""
        key = (j, link)
        lev = self._levers.get(key)
        if lev is None:
            lev = self._levers[key] = self._make_lever(j, link)
        return lev

    def _make_lever(self, j: int, link: str) -> _Lever:
        if self.is_prismatic(j):
            return _Lever(const=1.0)
        pad = self.link_points[link][1]
        chain = self.ancestors[link]
        if j not in chain:
            return _Lever(const=0.0)
        between = list(chain[chain.index(j) + 1:])
        child = self._joints[j].child_body()
        o, a = self._axis_in(j)

        def radius(points):
            rel = points - o
            return float(np.linalg.norm(rel - np.outer(rel @ a, a), axis=1).max()) + pad

        q = self._q.copy()
        if not between:
            self._set(q)
            return _Lever(const=radius(self._points_in(link, child)))
        if len(between) == 1:
            k = between[0]
            lo, hi = float(self.hand.lower[k]), float(self.hand.upper[k])
            edges = np.linspace(lo, hi, _CELLS + 1)
            at = np.empty(_CELLS + 1)
            for i, v in enumerate(edges):
                q[k] = v
                self._set(q)
                at[i] = radius(self._points_in(link, child))
            step = self.lever(k, link).max * (edges[1] - edges[0])
            table = np.maximum(at[:-1], at[1:]) + step
            direction = self._directions.get(k)
            if direction is not None and direction > 0:
                table = np.maximum.accumulate(table[::-1])[::-1]
            elif direction is not None:
                table = np.maximum.accumulate(table)
            return _Lever(k=k, lo=lo, width=(hi - lo) / _CELLS, table=table)
        # triangle inequality through the origins of the joints between j and the link
        self._set(q)
        plant = self.hand.plant
        origins = []
        for k in between:
            joint = self._joints[k]
            X = plant.CalcRelativeTransform(self._ctx, child.body_frame(), joint.frame_on_parent())
            origins.append((X.translation(), k))
        o0 = origins[0][0]
        rel = o0 - o
        bound = float(np.linalg.norm(rel - (rel @ a) * a))
        R = 0.0
        for (p1, k1), (p2, _) in zip(origins, origins[1:]):
            R += float(np.linalg.norm(p2 - p1)) + self._travel(k1)
        last = origins[-1][1]
        pts = self._points_in(link, child)
        R += float(np.linalg.norm(pts - origins[-1][0], axis=1).max()) + self._travel(last) + pad
        return _Lever(const=bound + R)

    def _travel(self, k: int) -> float:
        if not self.is_prismatic(k):
            return 0.0
        return float(max(abs(self.hand.lower[k]), abs(self.hand.upper[k])))

    def ancestors_of_joint(self, j: int) -> tuple[int, ...]:
        """Movable joints above joint j (toward the palm)."""
        body = self._joints[j].parent_body().name()
        return self.ancestors.get(body, ())

    def moved_by(self, j: int) -> tuple[str, ...]:
        """Links with collision geometry below joint j."""
        return tuple(link for link in self.link_points if j in self.ancestors[link])

    def swept(self, link: str):
        """A region containing every position of ``link`` while the hand closes, or None for a
        link no drive moves: (top driven joint's parent body, o_P (3,) a point on its axis and
        a_P (3,) its unit axis, both in that body's frame, R [m], slab), the region being the
        ball of radius R about o ∩ (when ``slab`` = (lo, hi) is not None) the slab
        lo ≤ a·(p − o) ≤ hi. R is the triangle inequality through the joint origins below the
        top joint; the slab holds when every joint below it is revolute about a parallel
        axis (rotations about parallel axes keep the coordinate along them)."""
        key = ("swept", link)
        if key in self._levers:
            return self._levers[key]
        out = self._make_swept(link)
        self._levers[key] = out
        return out

    def driven_joints(self) -> frozenset:
        out = set()
        for d in self.hand.drives:
            out.add(d.joint)
            out.update(f.joint for f in d.followers)
        return frozenset(out)

    def _make_swept(self, link: str):
        if link not in self.link_points:
            return None
        driven = self.driven_joints()
        chain = self.ancestors[link]
        top = next((i for i, j in enumerate(chain) if j in driven), None)
        if top is None:
            return None
        j = chain[top]
        below = chain[top + 1:]
        joint = self._joints[j]
        parent = joint.parent_body()
        plant = self.hand.plant
        self._set(self._q)
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        o = X_PF.translation()
        if self.is_prismatic(j):
            a = X_PF.rotation().multiply(joint.translation_axis())
        else:
            a = X_PF.rotation().multiply(joint.revolute_axis())
        a = a / np.linalg.norm(a)
        pts_P = self._points_in(link, parent)
        pad = self.link_points[link][1]
        # R: |p − o| over every configuration, through the origins of the joints below
        origins = [(o, j)]
        for k in below:
            X = plant.CalcRelativeTransform(self._ctx, parent.body_frame(), self._joints[k].frame_on_parent())
            origins.append((X.translation(), k))
        R = 0.0
        for (p1, k1), (p2, _) in zip(origins, origins[1:]):
            R += float(np.linalg.norm(p2 - p1)) + self._travel(k1)
        R += float(np.linalg.norm(pts_P - origins[-1][0], axis=1).max()) + self._travel(origins[-1][1]) + pad
        slab = None
        parallel = not self.is_prismatic(j) and all(
            k in driven and not self.is_prismatic(k) and abs(abs(float(
                plant.CalcRelativeTransform(self._ctx, parent.body_frame(), self._joints[k].frame_on_parent())
                .rotation().multiply(self._joints[k].revolute_axis()) @ a)) - 1.0) < 1e-9
            for k in below)
        if parallel:
            t = (pts_P - o) @ a
            slab = (float(t.min()) - pad, float(t.max()) + pad)
        return parent, o, a, R, slab

    def _reach(self) -> float:
        hand = self.hand
        plant = hand.plant
        gains = hand._gains
        k = gains.shape[1]
        X_BH = hand.palm_frame.GetFixedPoseInBodyFrame()
        best = 0.0
        for link, (pts, pad) in self.link_points.items():
            coords = [i for i in range(k) if any(gains[j, i] != 0 for j in self.ancestors[link])]
            n = {0: 1, 1: 64, 2: 12, 3: 5}.get(len(coords), 3)
            grids = [np.linspace(hand.preshape_lower[i], hand.preshape_upper[i], n) for i in coords]
            margin = 0.0
            for i, g in zip(coords, grids):
                h = (g[1] - g[0]) if len(g) > 1 else 0.0
                speed = sum(abs(gains[j, i]) * self.lever(j, link).max
                            for j in self.ancestors[link] if gains[j, i] != 0)
                margin += 0.5 * h * speed
            s = 0.5 * (hand.preshape_lower + hand.preshape_upper)
            for values in (np.array(np.meshgrid(*grids, indexing="ij")).reshape(len(coords), -1).T
                           if coords else [np.zeros(0)]):
                s = s.copy()
                s[coords] = values
                self._set(hand.open_joints(s))
                X = plant.CalcRelativeTransform(self._ctx, hand.palm_body.body_frame(),
                                                hand.body(link).body_frame())
                p = X.multiply(pts.T).T - X_BH.translation()
                best = max(best, float(np.linalg.norm(p, axis=1).max()) + pad + margin)
        return best
