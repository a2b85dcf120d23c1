"""Named shake protocols: every number a physics verdict depends on, in one frozen dataclass.

A protocol says what load the grasped object must survive and what counts as holding. The
physics that runs it is :mod:`drake_grasp.validate.physics`; the full definition, written so
that a second implementation can be made from it alone, is ``docs/validate.md``. Nothing
here imports Drake.

The three named protocols follow the benchmarks they are named after:

* ``dexgraspbench`` (DexGraspBench ``main``, MuJoCo): object mass fixed at 0.1 kg, μ 0.6,
  gravity off, a force 10·m [N] at the centre of mass along −x, +x, −y, +y, −z, +z, the
  state reset (squeeze re-done) before each, 2 s each; a direction passes when at every
  check (every 0.2 s) the centre of mass has moved < 5 cm and the object turned < 15° from
  its planned pose. An initial hand–object penetration deeper than 1 cm fails every direction.
* ``gravity6`` (DexGraspNet): the object's own weight m·9.81 [N] at the centre of mass along
  +x, −x, +y, −y, +z, −z (gravity in six orientations of the hand), reset before each, 1 s
  each; passes when the displacement stays < 2 cm. Mass from the mesh at 500 kg/m³.
* ``push`` (D(R,O)): m·0.5 [N] along +x, +y, +z, −x, −y, −z in turn WITHOUT reset, 1 s each;
  a direction passes when the total displacement from the planned pose is ≤ 2 cm at every
  check of its interval (so a grasp holds when it never drifts more than 2 cm).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from drake_grasp.errors import InputError

__all__ = ["Protocol", "PROTOCOLS", "PROTOCOL_NAMES", "get_protocol", "AXES"]

#: Direction labels -> unit vectors in the object frame O (the mesh file's axes).
AXES = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0),
        "-y": (0.0, -1.0, 0.0), "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0)}


@dataclass(frozen=True)
class Protocol:
    """One shake protocol. Units: SI ([m], [rad], [s], [kg], [N], [N·m]).

    Load and verdict:
        name: the protocol's name (written into every result).
        directions: the load directions in order, labels of :data:`AXES` (axes of the object
            frame O at the start, fixed in space while the object moves).
        acceleration: the load is a force ``mass · acceleration`` [N] at the centre of mass
            along each direction [m/s²].
        load_duration: how long each direction's force acts [s].
        reset: True: before each direction the object and hand return to the state at the end
            of the squeeze; False: the directions follow each other without reset.
        check_interval: displacement and rotation are checked every this long during a
            direction's load (and at its end) [s]; a direction fails at its first failing
            check (with ``reset`` the simulation of that direction stops there).
        max_displacement: a check passes while the centre of mass is less than this far from
            its planned position (``push``: at most this far) [m].
        max_rotation: ... and the object has turned less than this from its planned
            orientation [rad]; None: rotation is reported but not judged.
        max_initial_penetration: a planned grasp whose deepest hand–object penetration exceeds
            this fails every direction without simulation [m]; None: not checked.
        inclusive: the pass test is ``≤`` (True) or ``<`` (False) the thresholds.

    Object and contact:
        mu: the effective Coulomb friction coefficient of every contact (set on the hand's and
            the object's geometries alike, so Drake's combination 2μ₁μ₂/(μ₁+μ₂) gives it);
            None: the μ the grasp was planned with.
        mass: the object's mass [kg], its inertia scaled from the mesh's; None: from ``density``.
        density: uniform density giving the mass and inertia from the mesh [kg/m³] (used when
            ``mass`` is None).
        contact_stiffness: point-contact stiffness of every geometry [N/m]; two touching
            geometries combine in series, so the effective stiffness is half of it.
        contact_dissipation: Hunt–Crossley dissipation of every geometry [s/m].

    Hand drives (one PD actuator per movable joint, torque clamped to the URDF's effort limit):
        squeeze_revolute, squeeze_prismatic: how far past the planned posture each closing
            joint's target goes, along its closing direction [rad], [m]; the gain is
            ``kp = effort_limit / squeeze`` so a joint held at the planned posture pushes with
            exactly its effort limit. Joints that do not close hold their planned position
            with the same gain.
        damping_time: ``kd = kp · damping_time`` [s].
        squeeze_ramp: the targets move linearly from the planned posture to the squeeze
            targets over this time [s] (no load meanwhile) ...
        squeeze_hold: ... and then stay there this long before the first load [s].

    Simulation:
        time_step: the discrete plant's step (SAP solver, lagged contact approximation) [s].
    """

    name: str
    directions: tuple[str, ...]
    acceleration: float
    load_duration: float
    reset: bool
    check_interval: float
    max_displacement: float
    max_rotation: float | None
    max_initial_penetration: float | None
    inclusive: bool = False
    mu: float | None = None
    mass: float | None = None
    density: float = 500.0
    contact_stiffness: float = 2.0e5
    contact_dissipation: float = 10.0
    squeeze_revolute: float = 0.15
    squeeze_prismatic: float = 0.01
    damping_time: float = 0.01
    effort_scale: float = 1.0
    squeeze_ramp: float = 0.2
    squeeze_hold: float = 0.1
    time_step: float = 2.0e-3

    def validate(self) -> None:
        """Checks every field; raises InputError naming the field and the fix."""
        if not self.directions or any(d not in AXES for d in self.directions):
            raise InputError(f"protocol {self.name!r}: directions {self.directions!r} must be "
                             f"labels from {list(AXES)}")
        positive = ["acceleration", "load_duration", "check_interval", "max_displacement",
                    "density", "contact_stiffness", "squeeze_revolute", "squeeze_prismatic",
                    "time_step", "squeeze_ramp", "effort_scale"]
        non_negative = ["contact_dissipation", "damping_time", "squeeze_hold"]
        optional_positive = ["mu", "mass", "max_rotation", "max_initial_penetration"]
        for name in positive + optional_positive + non_negative:
            value = getattr(self, name)
            if value is None and name in optional_positive:
                continue
            low_ok = value >= 0 if name in non_negative else value > 0
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value) or not low_ok:
                sign = "≥ 0" if name in non_negative else "> 0"
                raise InputError(f"protocol {self.name!r}: {name} must be a finite number "
                                 f"{sign}, got {value!r}")
        if self.check_interval < self.time_step or self.load_duration < self.check_interval:
            raise InputError(f"protocol {self.name!r}: need time_step ≤ check_interval ≤ "
                             f"load_duration, got {self.time_step}, {self.check_interval}, "
                             f"{self.load_duration}")

    def with_overrides(self, *, mu: float | None = None, density: float | None = None) -> Protocol:
        """A copy with ``--mu`` / ``--density`` applied (``density`` clears a fixed ``mass``)."""
        changes = {}
        if mu is not None:
            changes["mu"] = float(mu)
        if density is not None:
            changes["density"], changes["mass"] = float(density), None
        out = dataclasses.replace(self, **changes)
        out.validate()
        return out

    def passes(self, displacement: float, rotation: float) -> bool:
        """The check of one instant: displacement [m] and rotation [rad] within the thresholds."""
        below = (lambda v, t: v <= t) if self.inclusive else (lambda v, t: v < t)
        if not below(displacement, self.max_displacement):
            return False
        return self.max_rotation is None or below(rotation, self.max_rotation)

    @property
    def squeeze_time(self) -> float:
        """Ramp plus hold [s]: when the first load starts."""
        return self.squeeze_ramp + self.squeeze_hold

    def to_json(self) -> dict:
        """Every parameter, JSON-ready (directions as a list)."""
        data = dataclasses.asdict(self)
        data["directions"] = list(self.directions)
        return data


PROTOCOLS: dict[str, Protocol] = {
    "dexgraspbench": Protocol(
        name="dexgraspbench", directions=("-x", "+x", "-y", "+y", "-z", "+z"),
        acceleration=10.0, load_duration=2.0, reset=True, check_interval=0.2,
        max_displacement=0.05, max_rotation=math.radians(15.0), max_initial_penetration=0.01,
        mu=0.6, mass=0.1),
    "gravity6": Protocol(
        name="gravity6", directions=("+x", "-x", "+y", "-y", "+z", "-z"),
        acceleration=9.81, load_duration=1.0, reset=True, check_interval=0.1,
        max_displacement=0.02, max_rotation=None, max_initial_penetration=None),
    "push": Protocol(
        name="push", directions=("+x", "+y", "+z", "-x", "-y", "-z"),
        acceleration=0.5, load_duration=1.0, reset=False, check_interval=0.1,
        max_displacement=0.02, max_rotation=None, max_initial_penetration=None, inclusive=True),
}
PROTOCOL_NAMES = tuple(PROTOCOLS)


def get_protocol(name) -> Protocol:
    """The named protocol, or a Protocol returned as is.

    Raises:
        InputError: an unknown name (the message lists the known ones).
    """
    if isinstance(name, Protocol):
        name.validate()
        return name
    try:
        return PROTOCOLS[str(name)]
    except KeyError:
        raise InputError(f"unknown protocol {name!r}; use one of {', '.join(PROTOCOL_NAMES)}") from None
