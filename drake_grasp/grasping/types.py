"""The simulation's configuration and results: what Algorithm 2 takes and returns.

:class:`SimulationConfig` holds the paper's parameters (μ, m, d_back) and the tolerances; the
motions return :class:`Approach` and :class:`ClosedHand`; the loop returns a
:class:`SimulationOutcome` with every :class:`SimulatedGrasp` it evaluated (the search, not the
simulator, chooses among them by an objective: :mod:`drake_grasp.quality`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drake_grasp.closure import SOLVERS
from drake_grasp.errors import InputError
from drake_grasp.grasping.contacts import Contact

__all__ = ["SimulationConfig", "Contact", "SimulatedGrasp", "SimulationOutcome", "Approach",
           "ClosedHand", "LOOPS", "CONTACT_MODELS", "STOP_REASONS"]

LOOPS = ("paper", "fingers_reach")
CONTACT_MODELS = ("point", "patch")
SWEEPS = ("compiled", "scenegraph")
#: Why a driven joint stopped (ClosedHand.stops): a link it moves touched something; it reached
#: its ``closed`` position; it stopped with its leader (a follower); the step cap ran out; it
#: could not move at all (the open hand already penetrated).
STOP_REASONS = ("contact", "limit", "coupled", "steps", "blocked")


@dataclass(frozen=True)
class SimulationConfig:
    """Parameters of Algorithm 2; the paper's values (μ, m, d_back) live here only.

    Attributes:
        mu: Coulomb friction coefficient (paper §6.2: 1.0).
        edges: friction-cone edges m (paper: 8).
        d_back: back-off distance along the approach axis [m] (paper §6.2: 5 mm).
        approach_tolerance: a link touches when its gap is ≤ this [m]; the approach and the
            fingers stop in [0, tol] (0.5 mm).
        contact_tolerance: hand–object pairs closer than this are contacts, hand–environment
            pairs closer than this reject the grasp [m] (1 mm; ≥ approach_tolerance).
        merge_distance: contacts of one link closer than this are merged [m] (2 mm).
        max_backoffs: at most this many back-offs after the first closing (60).
        max_approach_steps, max_close_steps: safety caps on conservative-advancement steps.
        loop: "paper" (default: Algorithm 2's "while n > 2") or "fingers_reach" (continue
            while a driven link touches the object); see :mod:`drake_grasp.grasping.algorithm2`.
        solver: the FC LP's solver, "clarabel" (interior point, as the paper) or "clp".
        rho_h: radius ρh of the approach sphere [m]; None: the object's radius + the hand's
            reach (from its URDF) + 10 mm.
        project_contacts: for a non-convex object, move each contact onto the true mesh
            (:mod:`drake_grasp.grasping.contacts`).
        contact_model: "point" (one witness point per touching link/piece pair) or "patch"
            (the vertices of each link's contact region, as GraspIt!: :mod:`drake_grasp.patch`).
        patch_tolerance: with "patch", surface points whose gap exceeds the least gap by at
            most this belong to the patch [m] (0.5 mm).
        self_collision: hand links stop at each other while closing (non-adjacent links,
            apart from the description's ``self_collision.exclude``).
        sweep: where the closing's steps get their distances: "compiled" (default; the
            compiled loop on the convex shapes, SceneGraph reads the contacts:
            :mod:`drake_grasp.grasping.sweep`) or "scenegraph" (a SceneGraph query for every
            distance of every step; also what a hand the compiled loop cannot represent uses).
    """

    mu: float = 1.0
    edges: int = 8
    d_back: float = 0.005
    approach_tolerance: float = 5e-4
    contact_tolerance: float = 1e-3
    merge_distance: float = 2e-3
    max_backoffs: int = 60
    max_approach_steps: int = 400
    max_close_steps: int = 400
    loop: str = "paper"
    solver: str = "clarabel"
    rho_h: float | None = None
    project_contacts: bool = True
    contact_model: str = "point"
    patch_tolerance: float = 5e-4
    self_collision: bool = True
    sweep: str = "compiled"

    def validate(self) -> None:
        """Raises InputError (one line) for a bad field."""
        def positive(name, value):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value <= 0:
                raise InputError(f"SimulationConfig.{name}={value!r} must be a finite number > 0")
        for name in ("mu", "d_back", "approach_tolerance", "contact_tolerance", "merge_distance",
                     "patch_tolerance"):
            positive(name, getattr(self, name))
        for name, low in (("edges", 3), ("max_backoffs", 0), ("max_approach_steps", 1),
                          ("max_close_steps", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise InputError(f"SimulationConfig.{name}={value!r} must be an integer ≥ {low}")
        if self.contact_tolerance < self.approach_tolerance:
            raise InputError(f"SimulationConfig.contact_tolerance={self.contact_tolerance!r} must be ≥ "
                             f"approach_tolerance={self.approach_tolerance!r} [m]")
        if self.contact_model not in CONTACT_MODELS:
            raise InputError(f"SimulationConfig.contact_model={self.contact_model!r} must be one of "
                             f"{CONTACT_MODELS}")
        if self.sweep not in SWEEPS:
            raise InputError(f"SimulationConfig.sweep={self.sweep!r} must be one of {SWEEPS}")
        if self.loop not in LOOPS:
            raise InputError(f"SimulationConfig.loop={self.loop!r} must be one of {LOOPS}")
        if self.solver not in SOLVERS:
            raise InputError(f"SimulationConfig.solver={self.solver!r} must be one of {sorted(SOLVERS)}")
        if self.rho_h is not None:
            positive("rho_h", self.rho_h)
        if not isinstance(self.self_collision, bool) or not isinstance(self.project_contacts, bool):
            raise InputError("SimulationConfig.self_collision and project_contacts must be True or False")


@dataclass
class SimulatedGrasp:
    """A closed hand and its evaluation.

    Attributes:
        X_OH: (4, 4) palm frame H in O [m].
        joints: {joint name: position} [rad or m] for every movable hand joint.
        preshape: (k,) the preshape values it was closed from.
        contacts: the contacts, in the documented order (the first is the reduction point).
        q_lp: Q_LP of Algorithm 1 (+inf if not FC or fewer than 3 contacts).
        force_closure: whether the FC test passed.
        stops: driven joint -> why it stopped (:data:`STOP_REASONS`); empty for
            ``evaluate_posture``.
        touched: the links that stopped at a contact (object, environment or hand).
        environment_contact: a hand body is within ``contact_tolerance`` of the environment.
        preshape_names: the hand's names of the preshape values.
        open_joints: {joint name: position} of the open hand it closed from (the pregrasp).
        r_ball: the Ferrari–Canny radius, once a quality computed it (None before).
        hand: the HandDescription.
    """

    X_OH: np.ndarray
    joints: dict
    preshape: np.ndarray
    contacts: tuple[Contact, ...]
    q_lp: float
    force_closure: bool
    stops: dict = field(default_factory=dict)
    touched: tuple[str, ...] = ()
    environment_contact: bool = False
    preshape_names: tuple[str, ...] = ()
    open_joints: dict = field(default_factory=dict)
    r_ball: float | None = None
    hand: object = None

    @property
    def joint_vector(self) -> np.ndarray:
        """(n,) the joint positions in the hand's joint order [rad or m]."""
        return np.array(list(self.joints.values()), dtype=float)

    def preshape_dict(self) -> dict[str, float]:
        """{preshape name: value}."""
        return {n: float(v) for n, v in zip(self.preshape_names, self.preshape)}


@dataclass
class SimulationOutcome:
    """Algorithm 2 for one starting posture.

    Attributes:
        grasps: every evaluated grasp of the back-off loop (n ≥ 3 contacts, no environment
            contact), in loop order; the search chooses among them.
        tested: grasps evaluated by the FC test (= len(grasps)).
        fc: of those, the force-closure ones.
        collided: some closed hand touched the environment (those grasps were rejected).
        missed: the approach passed the object without touching anything.
        closings: closings simulated (tested, rejected and those with < 3 contacts).
    """

    grasps: tuple[SimulatedGrasp, ...]
    tested: int
    fc: int
    collided: bool
    missed: bool = False
    closings: int = 0


@dataclass(frozen=True)
class Approach:
    """Result of the approach motion.

    Attributes:
        X_OH: (4, 4) palm pose at the stop (the start pose if missed) [m].
        travel: distance moved along the approach axis [m].
        missed: the hand passed the object without touching (X_OH is then meaningless).
        gap: the smallest hand–object/environment distance at the stop [m].
        steps: distance-query rounds used.
    """

    X_OH: np.ndarray
    travel: float
    missed: bool
    gap: float
    steps: int


@dataclass(frozen=True)
class ClosedHand:
    """Result of the closing motion.

    Attributes:
        joints: (n,) final joint vector [rad or m].
        stops: driven joint -> why it stopped (:data:`STOP_REASONS`).
        touched: links that stopped at a contact (with anything).
        contacts: hand–object contacts at the final configuration (documented order).
        environment_contact: a hand body within ``contact_tolerance`` of the environment.
        steps: closing iterations used.
        breakaway: the coupled joints that broke away and closed alone.
    """

    joints: np.ndarray
    stops: dict
    touched: tuple[str, ...]
    contacts: tuple[Contact, ...]
    environment_contact: bool
    steps: int
    breakaway: tuple[str, ...] = ()
