"""The Barrett BH8-280 hand in a MultibodyPlant: postures, the distal coupling, limits, names.

The paper (§5.1) drives the hand with four internal DOF: the spread θ3 of fingers 1 and 2 and
the three proximal angles θ_i1. The plant (``models/barrett.urdf``) has one position per
joint: a quaternion floating base for the palm, two spread joints, three proximal and three
distal joints. :class:`BarrettHand` maps a palm pose ``X_OH`` and a :class:`HandPosture` to those
positions; nothing here simulates dynamics.

Kinematics (the derivation is repeated in the URDF's header). The BH8 manual's D-H table
(Craig's modified convention) gives, for finger k with (r, j) = (-1, 1), (1, 1), (0, -1):

    ==========  ========  =======  ====  ===================
    joint       a_(i-1)   α_(i-1)  d_i   θ_i
    ==========  ========  =======  ====  ===================
    spread      r·Aw      0        Dw    r·θ3 − j·π/2
    proximal    A1        π/2      0     θ_k1
    distal      A2        0        0     θ_k2
    tip         A3        −π/2     D3    0
    ==========  ========  =======  ====  ===================

with Aw = 25 mm, A1 = 50 mm, A2 = 70 mm, A3 = 50 mm, D3 = 9.5 mm, Dw = 84 mm. Frame W of the
table is the wrist flange; the palm frame H of §5.1.1 is W translated by Dw along z, i.e. the
palm-surface plane that contains the proximal joint axes, z_H toward the object. θ_k2 is the
paper's θ_i2, the total bend of the distal link relative to the proximal one; the manual
splits it as θ_k3 + Φ3 with a built-in Φ3 ≈ 42°, the paper (and GraspIt!) use
θ_i2 = θ_i1/3 + π/4 (eq. 23), which we keep: at θ_i1 = 0 the distal link is already bent 45°.

Conventions checked against the paper: θ3 = 0 puts fingers 1 and 2 side by side opposite
finger 3 (both on −y_H, finger 3 on +y_H), the "pinch opposed" preshape; θ3 = π/2 points them
along ∓x_H, opposite each other; θ3 = π turns them next to finger 3. Fingers 1 and 2 turn by
−θ3 and +θ3 and are mirror images in the plane x_H = 0. θ_i1 = 0 is the link straight out in
the palm plane; closing turns it toward +z_H.

Distal joints are independent plant DOF (no URDF ``<mimic>``: in Drake 1.51 it becomes a
coupler constraint, which a continuous plant cannot evaluate and a SAP plant would enforce,
forbidding the breakaway clutch). Their range is [π/4, :data:`DISTAL_UPPER_LIMIT`]: the coupled
values at θ_i1 = 0 and at θ_i1 = 0.8π, so that the coupling never leaves the range and, after a
breakaway (the proximal link blocked), the distal link can keep closing up to the same limit.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_grasp.errors import InputError
from drake_grasp.paths import BARRETT_URDF

log = logging.getLogger("drake_grasp")

#: Upper limit of the proximal angles θ_i1 [rad] (eq. 22); the lower limit is 0.
PROXIMAL_LIMIT = 0.8 * np.pi
#: Upper limit of the spread θ3 [rad] (§5.1); the lower limit is 0.
SPREAD_LIMIT = np.pi
#: Distal coupling θ_i2 = DISTAL_RATIO·θ_i1 + DISTAL_OFFSET (eq. 23).
DISTAL_RATIO = 1.0 / 3.0
DISTAL_OFFSET = np.pi / 4
#: Range of the distal angles θ_i2 [rad]: the coupled values at θ_i1 = 0 and at θ_i1 = 0.8π.
DISTAL_LOWER_LIMIT = DISTAL_OFFSET
DISTAL_UPPER_LIMIT = DISTAL_RATIO * PROXIMAL_LIMIT + DISTAL_OFFSET

#: Published BH8-280 D-H lengths [m] (see the module docstring).
AW, A1, A2, A3, D3, DW = 0.025, 0.050, 0.070, 0.050, 0.0095, 0.084

FINGER_NAMES = ("finger1", "finger2", "finger3")
LINK_NAMES = (
    "palm",
    "finger1_knuckle", "finger1_proximal", "finger1_distal",
    "finger2_knuckle", "finger2_proximal", "finger2_distal",
    "finger3_knuckle", "finger3_proximal", "finger3_distal",
)  # fmt: skip
SPREAD_JOINTS = ("finger1_spread_joint", "finger2_spread_joint")
PROXIMAL_JOINTS = tuple(f"{f}_proximal_joint" for f in FINGER_NAMES)
DISTAL_JOINTS = tuple(f"{f}_distal_joint" for f in FINGER_NAMES)

_TOL = 1e-9  # [rad] values this far outside a limit are snapped onto it, beyond it rejected


def coupled_distal(proximal) -> np.ndarray:
    """The coupled distal angles θ_i2 = θ_i1/3 + π/4 (eq. 23), vectorized.

    Args:
        proximal: proximal angles θ_i1 [rad], any shape.

    Returns:
        Distal angles [rad], same shape, float.
    """
    return DISTAL_RATIO * np.asarray(proximal, dtype=float) + DISTAL_OFFSET


def _angles(name: str, value, lo: float, hi: float) -> np.ndarray:
    """Validated read-only (3,) float array; plain Python on 3 numbers (a few µs)."""
    try:
        vals = [float(v) for v in value] if np.ndim(value) else [float(value)] * 3
    except (TypeError, ValueError):
        raise InputError(f"{name}={value!r} must be 3 finite angles [rad], one per finger") from None
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{name}={value!r} must be 3 finite angles [rad], one per finger")
    if min(vals) < lo - _TOL or max(vals) > hi + _TOL:
        raise InputError(f"{name}={[round(v, 6) for v in vals]} is outside [{lo:.6f}, {hi:.6f}] rad; "
                         f"use HandPosture.clipped(...) to clip")
    a = np.array([min(max(v, lo), hi) for v in vals])
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class HandPosture:
    """The hand's internal DOF (§5.1): spread θ3, proximal θ_i1 and (optionally) distal θ_i2.

    Attributes:
        spread: θ3 [rad] in [0, π], shared by fingers 1 and 2.
        proximal: (3,) θ_i1 [rad] in [0, 0.8π] for fingers 1, 2, 3 (a scalar is broadcast).
        distal: (3,) θ_i2 [rad] in [π/4, DISTAL_UPPER_LIMIT], or None for the coupled values
            θ_i1/3 + π/4 (eq. 23). Set it explicitly to model the breakaway clutch.

    Raises:
        InputError: a value is not finite or outside its limits (by more than 1e-9 rad).
    """

    spread: float = 0.0
    proximal: np.ndarray = field(default_factory=lambda: np.zeros(3))
    distal: np.ndarray | None = None

    def __post_init__(self):
        try:
            spread = float(self.spread)
        except (TypeError, ValueError):
            raise InputError(f"spread={self.spread!r} must be a float angle [rad]") from None
        if not np.isfinite(spread) or not (-_TOL <= spread <= SPREAD_LIMIT + _TOL):
            raise InputError(f"spread={spread!r} is outside [0, π] rad; use HandPosture.clipped(...) to clip")
        object.__setattr__(self, "spread", min(max(spread, 0.0), SPREAD_LIMIT))
        object.__setattr__(self, "proximal", _angles("proximal", self.proximal, 0.0, PROXIMAL_LIMIT))
        if self.distal is None:
            distal = DISTAL_RATIO * self.proximal + DISTAL_OFFSET
            distal.flags.writeable = False
        else:
            distal = _angles("distal", self.distal, DISTAL_LOWER_LIMIT, DISTAL_UPPER_LIMIT)
            object.__setattr__(self, "distal", distal)
        object.__setattr__(self, "_distal_angles", distal)

    @property
    def distal_angles(self) -> np.ndarray:
        """(3,) θ_i2 [rad]: the explicit distal angles, or the coupled ones if ``distal`` is None."""
        return self._distal_angles

    @property
    def is_coupled(self) -> bool:
        """True if the distal angles follow eq. 23 (explicitly or by ``distal=None``)."""
        return self.distal is None or bool(np.allclose(self.distal, coupled_distal(self.proximal), atol=1e-12))

    def coupled(self) -> HandPosture:
        """The same spread and proximal angles with the distal ones coupled (eq. 23)."""
        return HandPosture(self.spread, self.proximal)

    @classmethod
    def clipped(cls, spread: float, proximal, distal=None) -> HandPosture:
        """A posture with every angle clipped into its limits (NaN still raises)."""
        prox = np.clip(np.broadcast_to(np.asarray(proximal, dtype=float), (3,)), 0.0, PROXIMAL_LIMIT)
        dist = None
        if distal is not None:
            dist = np.clip(np.broadcast_to(np.asarray(distal, dtype=float), (3,)),
                           DISTAL_LOWER_LIMIT, DISTAL_UPPER_LIMIT)
        return cls(float(np.clip(spread, 0.0, SPREAD_LIMIT)), prox, dist)

    def __eq__(self, other) -> bool:
        if not isinstance(other, HandPosture):
            return NotImplemented
        return (self.spread == other.spread and np.array_equal(self.proximal, other.proximal)
                and np.array_equal(self.distal_angles, other.distal_angles))

    __hash__ = None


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


def _pose_parts(X_OH):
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


class BarrettHand:
    """One Barrett hand in a MultibodyPlant, floating (the palm is a free body).

    Create it with :meth:`add_to` before ``plant.Finalize()``. The position maps are built on
    first use after finalization.

    Attributes:
        plant: the MultibodyPlant.
        model_instance: the hand's ModelInstanceIndex.
        finger_names: ("finger1", "finger2", "finger3").
        link_names: all link (body) names, palm first, then knuckle/proximal/distal per finger.
        joint_names: the hand's 8 joint names (2 spread, 3 proximal, 3 distal).
        spread_limit, proximal_limit: upper limits of θ3 and θ_i1 [rad] (lower limits 0).
        distal_lower_limit, distal_upper_limit: range of θ_i2 [rad], [π/4, 0.8π/3 + π/4].
    """

    finger_names: tuple[str, ...] = FINGER_NAMES
    link_names: tuple[str, ...] = LINK_NAMES
    joint_names: tuple[str, ...] = SPREAD_JOINTS + PROXIMAL_JOINTS + DISTAL_JOINTS
    spread_limit: float = SPREAD_LIMIT
    proximal_limit: float = PROXIMAL_LIMIT
    distal_lower_limit: float = DISTAL_LOWER_LIMIT
    distal_upper_limit: float = DISTAL_UPPER_LIMIT

    def __init__(self, plant: MultibodyPlant, model_instance):
        self.plant = plant
        self.model_instance = model_instance
        self.palm = plant.GetBodyByName("palm", model_instance)
        self._slots = None  # built lazily after Finalize
        self._q = None

    @staticmethod
    def add_to(plant: MultibodyPlant, name: str = "barrett", *, urdf: Path | str = BARRETT_URDF) -> BarrettHand:
        """Parses the hand's URDF into ``plant`` (not yet finalized) as model instance ``name``.

        Parsing is strict: any parser warning is an error. The distal joints' default angles
        are set to π/4 (the coupled value at θ_i1 = 0).

        Raises:
            InputError: the plant is finalized, ``name`` is taken, or the URDF is missing.
        """
        if plant.is_finalized():
            raise InputError("the plant is already finalized; call BarrettHand.add_to before plant.Finalize()")
        if plant.HasModelInstanceNamed(name):
            raise InputError(f"name={name!r} is already a model instance of the plant; pick another name")
        urdf = Path(urdf)
        if not urdf.is_file():
            raise InputError(f"hand URDF {str(urdf)!r} not found; pass hand_urdf=<path to barrett.urdf>")
        parser = Parser(plant)
        parser.SetStrictParsing()
        parser.SetAutoRenaming(True)
        (instance,) = parser.AddModels(str(urdf))
        if plant.GetModelInstanceName(instance) != name:
            plant.RenameModelInstance(instance, name)
        for joint in DISTAL_JOINTS:
            plant.GetJointByName(joint, instance).set_default_angle(DISTAL_LOWER_LIMIT)
        return BarrettHand(plant, instance)

    # ---- position maps -------------------------------------------------------------------
    def _build_slots(self) -> None:
        plant = self.plant
        if not plant.is_finalized():
            raise InputError("finalize the plant (plant.Finalize()) before setting hand positions")
        full = np.arange(plant.num_positions(), dtype=float)
        inst = plant.GetPositionsFromArray(self.model_instance, full).astype(int)
        slot = {int(q): k for k, q in enumerate(inst)}

        def at(joint_name: str) -> int:
            return slot[plant.GetJointByName(joint_name, self.model_instance).position_start()]

        base = slot[self.palm.floating_positions_start()]
        self._slots = {
            "quat": np.arange(base, base + 4), "xyz": np.arange(base + 4, base + 7),
            "spread": np.array([at(j) for j in SPREAD_JOINTS]),
            "proximal": np.array([at(j) for j in PROXIMAL_JOINTS]),
            "distal": np.array([at(j) for j in DISTAL_JOINTS]),
        }
        self._q = np.zeros(len(inst))
        s = self._slots
        self._i_quat, self._i_xyz, self._i_spread = s["quat"], s["xyz"], s["spread"]
        self._i_proximal, self._i_distal = s["proximal"], s["distal"]
        self.num_positions = len(inst)

    @property
    def position_slots(self) -> dict[str, np.ndarray]:
        """Indices into the hand's position vector: "quat" (4, w x y z), "xyz" (3), "spread" (2),
        "proximal" (3), "distal" (3)."""
        if self._slots is None:
            self._build_slots()
        return self._slots

    # ---- setting -------------------------------------------------------------------------
    def positions(self, X_OH, posture: HandPosture, out: np.ndarray | None = None) -> np.ndarray:
        """The hand model instance's plant positions for palm pose ``X_OH`` and ``posture``.

        Args:
            X_OH: pose of the palm frame H in the object frame O (= world), RigidTransform or
                4x4 matrix [m].
            posture: the internal DOF; distal None means coupled (eq. 23).
            out: optional (n,) buffer to write into (avoids an allocation).

        Returns:
            (n,) positions in the order of ``plant.GetPositions(context, model_instance)``:
            palm quaternion (w x y z), palm xyz [m], then the joints [rad]. n = 15.
        """
        if self._slots is None:
            self._build_slots()
        quat, xyz = _pose_parts(X_OH)
        q = np.empty(self.num_positions) if out is None else out
        q[self._i_quat] = quat
        q[self._i_xyz] = xyz
        q[self._i_spread] = posture.spread
        q[self._i_proximal] = posture.proximal
        q[self._i_distal] = posture._distal_angles
        return q

    def set(self, plant: MultibodyPlant, plant_context, X_OH, posture: HandPosture) -> None:
        """Writes ``positions(X_OH, posture)`` into ``plant_context`` (one reused buffer)."""
        if plant is not self.plant:
            raise InputError("plant is not the plant this BarrettHand was added to")
        if self._slots is None:
            self._build_slots()
        plant.SetPositions(plant_context, self.model_instance, self.positions(X_OH, posture, out=self._q))

    # ---- reading -------------------------------------------------------------------------
    def posture(self, plant_context) -> HandPosture:
        """The posture stored in ``plant_context`` (spread read from finger 2's joint)."""
        s = self.position_slots
        q = self.plant.GetPositions(plant_context, self.model_instance)
        return HandPosture(q[s["spread"][1]], q[s["proximal"]], q[s["distal"]])

    def pose(self, plant_context) -> RigidTransform:
        """X_OH, the palm frame H in O (= world) stored in ``plant_context``."""
        return self.plant.EvalBodyPoseInWorld(plant_context, self.palm)

    def fingertip_frame(self, finger: str):
        """The D-H fingertip frame ("fingerK_tip", on the distal link) of ``finger``."""
        if finger not in FINGER_NAMES:
            raise InputError(f"finger={finger!r} is not one of {FINGER_NAMES}")
        return self.plant.GetFrameByName(f"{finger}_tip", self.model_instance)

    def body(self, link_name: str):
        """The plant body of ``link_name`` (one of :attr:`link_names`)."""
        if link_name not in LINK_NAMES:
            raise InputError(f"link_name={link_name!r} is not a Barrett link; use one of {LINK_NAMES}")
        return self.plant.GetBodyByName(link_name, self.model_instance)

    def finger_of(self, body_or_link_name) -> str | None:
        """The finger ("finger1".."finger3") a body or link name belongs to; None for the palm
        and for anything that is not a hand link. Scoped names ("barrett::finger1_distal") work."""
        name = body_or_link_name if isinstance(body_or_link_name, str) else body_or_link_name.name()
        name = name.rsplit("::", 1)[-1]
        finger = name.split("_", 1)[0]
        return finger if finger in FINGER_NAMES and name in LINK_NAMES else None
