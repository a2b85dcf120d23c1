"""Barrett grasp simulation (paper §5.1.2, Algorithm 2): approach, close, contacts, back off.

For one starting posture x_sp (eq. 17-21, :mod:`drake_grasp.posture`) :meth:`GraspSimulator.run`

1. places the open hand (spread θ3, proximal angles 0, distal angles coupled, eq. 23) with
   its palm origin on the sphere of radius ρh, z_h pointing at o_s;
2. **approaches**: translates the hand along z_h until its first contact (gap ≤
   ``approach_tolerance``) with the object *or the environment* (GraspIt! stops at any
   contact), or reports the hand passed the object without touching (``missed``);
3. **closes the fingers** as the Barrett hand does (below);
4. reads the **contacts**: every hand link/object piece pair closer than ``contact_tolerance``
   gives the point ``p_OC`` on the object and the inward normal ``n_OC``; a grasp in which any
   hand body is that close to the environment is **rejected** (§5.2.2), not evaluated;
5. **evaluates** grasps with n ≥ 3 contacts with the paper's FC test (Algorithm 1,
   :func:`drake_grasp.closure.force_closure`), torques about the centre of mass O divided by
   the object's radius r;
6. **backs off**: opens the fingers, moves the palm by ``d_back`` along −z_h, closes again,
   evaluates, and so on while the fingers still reach the object; returns the best grasp.

**Conservative advancement, no fixed steps.** Both motions advance by a step that provably
cannot make any hand body pass through anything. The approach is a pure translation, so a
translation by the smallest signed distance d over every hand geometry is safe; a first jump
to where the bounding spheres of a hand geometry and an object piece first meet skips the
empty travel in one step (the same spheres give the travel after which the hand has passed
the object: "missed"). While closing, a point of the proximal link moves along an arc of
length ≤ ρ·dθ, ρ its distance from the proximal axis; a point of the distal link, which turns
with the proximal link and by a further dθ/3 about its own axis (eq. 23), moves ≤ (ρ_pd +
ρ_d/3)·dθ. So a turn dθ = d/L, L that link's bound, is safe; each finger uses its own links'
distances, and the distal bound is tabulated over the distal angle (the curled finger is
slower). Each step aims at a gap below the tolerance (``d − tol/2`` approaching, ``d − tol/4``
closing), so steps converge geometrically into [0, tol] and never land on the exact touching
configuration (where the normal is undefined).

**Trial steps, certified.** Conservative steps crawl when a link slides along the surface
(its gap closes at a small fraction of L). A finger that closed its gaps at the rate r·L on
its last step therefore tries the longer step Δ = 2(d − aim)/(L(1 + r + slack)), per link. The
distance is L-Lipschitz in θ, so with gaps d1 at the start and d2 at the end of a step Δ,
every configuration in between is at least (d1 + d2 − LΔ)/2 clear; a trial is accepted only if
that is ≥ min(aim, d2) for both links (no tunnelling, no unnoticed touch), otherwise it is
redone as the conservative step from its start.

**Queries.** Every distance is a single-pair SceneGraph query
(``ComputeSignedDistancePairClosestPoints``, ~1.5-4 µs), not the all-pairs broadphase (which
costs 5-70 µs per call on the decomposed objects even when nothing is in range). Per finger
link and piece a lower bound is cached: the bounding-sphere gap at the open hand, or a
distance queried earlier in the closing, minus the link's displacement bound since (a link
point that moved by ≤ δ is ≤ δ nearer to anything); pieces are queried nearest bound first
until the next bound exceeds the best distance, and a link's distance is only as exact as
its step needs (e.g. not the proximal link's when the distal one limits the step; always
exact below 2·tol). The approach orders all (hand geometry, piece) pairs by the
bounding-sphere gap along its line, in closed form. Closing queries run in a second diagram
context; the palm and knuckles (which do not move) are queried once, at the open hand.

**Overshoot guard.** FCL's GJK can overestimate a Box–Convex distance by millimetres (seen:
3.9 mm reported, 1.0 mm exact, against an independent QP), which voids the Lipschitz
argument for that step. A step that ends in penetration is therefore bracketed: the joint (or
the approach travel) is bisected between the last clear value and the penetrating one until
the gap is back in [0, tol]. A thin feature crossed entirely within such an overestimated step
would go unnoticed; we have not seen one.

**Closing (§5.1, the breakaway clutch).** All three fingers close together and act
independently. A moving finger turns its proximal joint with the coupled distal (θ2 =
θ1/3 + π/4). It stops entirely when its distal link touches; when its proximal link touches
(and the distal does not), the clutch breaks away: the proximal joint stays, the distal joint
alone keeps closing until it touches or reaches :data:`~drake_grasp.hand.DISTAL_UPPER_LIMIT`;
a finger that touches nothing ends at θ1 = 0.8π (eq. 22), landing exactly on the limit. Fingers
stop at the environment too (and the grasp is then rejected). Finger–finger collisions are not
checked (the scene filters hand–hand pairs), as in the paper's description.

**Contacts.** One contact per (link, object piece) pair in range; contacts of one link closer
than ``merge_distance`` to each other (overlapping convex pieces of a non-convex object) are
merged, keeping the closest pair. The normal at a witness point interior to one face (or to
coplanar faces) of the piece is that face's normal; at an edge or vertex of the piece it is
SceneGraph's witness direction. A non-convex object is simulated with its convex pieces, whose
hulls deviate from the true surface by up to ~1-2 mm and 30° in normal (CoACD); with
``project_contacts`` (default) each contact is moved to the nearest point of the true mesh
within 5 mm and takes the mesh's normal there (the mean over the faces sharing that point). **Order** (deterministic): by link in
``BarrettHand.link_names`` (palm, finger1 knuckle/proximal/distal, finger2 ..., finger3 ...),
then by the point's x, y, z. The first contact is the FC test's reduction point c_1.

**Where the paper is loose.** Algorithm 2 loops "while n > 2" (stop at the first grasp with
fewer than three contacts), §5.1.2 says the back-off "continues until the fingers reach the
object". We default to Algorithm 2 as written (``loop="paper"``); ``loop="fingers_reach"``
reads the prose as *continue while a finger link (proximal or distal) touches the object*. On
70-iteration plans (seed 0) both found the same best grasp on the cube, mug and plane, with
0-6 % more tested grasps for "fingers_reach" but 30-40 % more time (the extra closings mostly
have fewer than three contacts): cube 3.4 vs 4.8 s, mug 10.6 vs 14.7 s, plane 5.9 vs 10.0 s.
Both stop after ``max_backoffs`` back-offs or when the palm is back at its start.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Box, Capsule, CollisionFilterDeclaration, Cylinder, GeometrySet
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from drake_grasp.closure import SOLVERS, force_closure
from drake_grasp.contacts import primitive_wrenches
from drake_grasp.errors import InputError
from drake_grasp.hand import (DISTAL_JOINTS, DISTAL_OFFSET, DISTAL_RATIO, DISTAL_UPPER_LIMIT,
                              PROXIMAL_JOINTS, PROXIMAL_LIMIT, HandPosture)
from drake_grasp.metrics import r_ball as r_ball_metric
from drake_grasp.posture import approach_radius, palm_pose
from drake_grasp.scene import object_side, piece_spheres, shape_bounding_radius

__all__ = ["SimulationConfig", "Contact", "SimulatedGrasp", "SimulationOutcome", "Approach",
           "ClosedHand", "GraspSimulator", "OBJECTIVES", "LOOPS"]

log = logging.getLogger("drake_grasp")

OBJECTIVES = ("q_lp", "r_ball")
LOOPS = ("paper", "fingers_reach")
CONTACT_MODELS = ("point", "patch")

# Finger stop reasons, reported per finger in SimulatedGrasp.finger_stops.
DISTAL_CONTACT = "distal_contact"  # the distal link touched while closing coupled
BREAKAWAY_CONTACT = "breakaway_contact"  # proximal blocked, then the distal touched
BREAKAWAY_LIMIT = "breakaway_limit"  # proximal blocked, the distal reached its limit
PROXIMAL_LIMIT_STOP = "limit"  # touched nothing: θ1 = 0.8π (and θ2 at its limit)
STEP_LIMIT = "step_limit"  # ran out of ``max_close_steps`` (should not happen)

_MOVING, _BREAKAWAY, _STOPPED = 0, 1, 2
_COPLANAR = math.cos(math.radians(1.0))  # faces closer than 1° are one face
_ON_FACE = 1e-6  # [m] a witness point this close to a face plane lies on it
#: [m] A reading below -_PENETRATION after a step means the step overshot: FCL's GJK (libccd)
#: can overestimate a Box-Convex distance by millimetres (e.g. reported 3.9 mm, exact 1.0 mm on
#: the polyhedron; cf. flexible-collision-library/fcl#508), which breaks the Lipschitz
#: argument. The joint is then bisected between the last clear value and the penetrating one.
_PENETRATION = 1e-6
#: Trial steps (see GraspSimulator.close): 2(d − aim)/(L(1 + rate + _SLACK)), taken when that
#: is more than _BOLDER times the conservative step.
_SLACK, _BOLDER = 0.1, 1.05
#: Distances above 2·approach_tolerance may be this fraction short (GraspSimulator._distance).
_RELATIVE = 0.0
#: After this many pair queries for one link, _distance tightens the bounds by bounding spheres.
_REFRESH = 2
#: [m] contacts on a piece are projected onto mesh faces at most this far away.
PROJECTION_RADIUS = 0.005


@dataclass(frozen=True)
class SimulationConfig:
    """Parameters of Algorithm 2; the paper's values (μ, m, d_back) live here only.

    Attributes:
        mu: Coulomb friction coefficient (paper §6.2: 1.0).
        edges: friction-cone edges m (paper: 8).
        d_back: back-off distance along −z_h [m] (paper §6.2: 5 mm).
        approach_tolerance: a link touches when its gap is ≤ this [m]; the approach and the
            fingers stop in [0, tol] (0.5 mm).
        objective: "q_lp" (the best grasp has the least Q_LP) or "r_ball" (the greatest
            r_ball; computed for every FC grasp, which costs ~2 ms each at m = 8).
        contact_tolerance: hand–object pairs closer than this are contacts, hand–environment
            pairs closer than this reject the grasp [m] (1 mm; ≥ approach_tolerance).
        merge_distance: contacts of one link closer than this are merged [m] (2 mm).
        max_backoffs: at most this many back-offs after the first closing (60: the fingers
            reach ~0.15 m ahead of the palm, 30 back-offs of 5 mm).
        max_approach_steps, max_close_steps: safety caps on conservative-advancement steps.
        loop: "paper" (default: Algorithm 2's "while n > 2") or "fingers_reach" (continue
            while a finger touches the object); see the module docstring.
        solver: the FC LP's solver, "clarabel" (interior point, as the paper) or "clp".
        rho_h: radius ρh of the approach sphere [m]; None for
            :func:`drake_grasp.posture.approach_radius` of the object's radius.
        project_contacts: for a non-convex object (simulated with its convex pieces, which
            stand off the true surface by up to a few mm), move each contact to the nearest
            point of the true mesh within ``PROJECTION_RADIUS`` and take the mesh's normal
            there (True); False keeps the point and normal on the piece.
        contact_model: "point" (default: one witness point per touching link/piece pair) or
            "patch" (the vertices of each link's contact region, as GraspIt! reports them:
            :mod:`drake_grasp.patch`; +0.4-1.3 ms per closing,
            ``benchmarks/results/contact_model.md``).
        patch_tolerance: with "patch", surface points whose gap exceeds the least gap by at
            most this belong to the patch [m] (0.5 mm).
    """

    mu: float = 1.0
    edges: int = 8
    d_back: float = 0.005
    approach_tolerance: float = 5e-4
    objective: str = "q_lp"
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
        if self.objective not in OBJECTIVES:
            raise InputError(f"SimulationConfig.objective={self.objective!r} must be one of {OBJECTIVES}")
        if self.contact_model not in CONTACT_MODELS:
            raise InputError(f"SimulationConfig.contact_model={self.contact_model!r} must be one of "
                             f"{CONTACT_MODELS}")
        if self.loop not in LOOPS:
            raise InputError(f"SimulationConfig.loop={self.loop!r} must be one of {LOOPS}")
        if self.solver not in SOLVERS:
            raise InputError(f"SimulationConfig.solver={self.solver!r} must be one of {sorted(SOLVERS)}")
        if self.rho_h is not None:
            positive("rho_h", self.rho_h)


@dataclass(frozen=True)
class Contact:
    """One hand–object contact.

    Attributes:
        p_OC: (3,) contact point on the object's surface, in O [m].
        n_OC: (3,) inward unit normal of the object's surface at C, in O.
        link: the hand link ("palm", "finger2_distal", ...).
        distance: the pair's signed distance [m] (gap ≥ 0, penetration < 0).
    """

    p_OC: np.ndarray
    n_OC: np.ndarray
    link: str
    distance: float = 0.0


@dataclass
class SimulatedGrasp:
    """A closed hand and its evaluation.

    Attributes:
        X_OH: (4, 4) palm pose in O [m].
        posture: the joint angles (distal explicit: it differs from eq. 23 after a breakaway).
        contacts: the contacts, in the documented order (the first is the reduction point).
        q_lp: Q_LP of Algorithm 1 (+inf if not FC or fewer than 3 contacts).
        force_closure: whether the FC test passed.
        r_ball: r_ball of the primitive wrenches about O / r (only with objective "r_ball"
            and FC; else None).
        finger_stops: why each finger stopped (``"distal_contact"``, ``"breakaway_contact"``,
            ``"breakaway_limit"``, ``"limit"``), empty for :meth:`GraspSimulator.evaluate_posture`.
        environment_contact: a hand body is within ``contact_tolerance`` of the environment.
    """

    X_OH: np.ndarray
    posture: HandPosture
    contacts: tuple[Contact, ...]
    q_lp: float
    force_closure: bool
    r_ball: float | None
    finger_stops: tuple[str, ...] = ()
    environment_contact: bool = False


@dataclass
class SimulationOutcome:
    """Algorithm 2 for one starting posture.

    Attributes:
        best: the best grasp of the back-off loop by the objective among FC grasps; if none is
            FC, the first evaluated (n ≥ 3, not rejected) grasp; None if none was evaluated.
        tested: grasps evaluated by the FC test (n ≥ 3 contacts, no environment contact).
        fc: of those, the force-closure ones.
        collided: some closed hand touched the environment (those grasps were rejected).
        missed: the approach passed the object without touching anything.
        closings: closings simulated (tested, rejected and those with < 3 contacts).
        grasps: every grasp evaluated by the FC test (``tested`` of them), in back-off order:
            the search's collectors (e.g. the diverse top-K) see them all, not only ``best``.
    """

    best: SimulatedGrasp | None
    tested: int
    fc: int
    collided: bool
    missed: bool = False
    closings: int = 0
    grasps: tuple[SimulatedGrasp, ...] = ()


@dataclass(frozen=True)
class Approach:
    """Result of :meth:`GraspSimulator.approach`.

    Attributes:
        X_OH: (4, 4) palm pose at the stop (the start pose if missed) [m].
        travel: distance moved along z_h [m].
        missed: the hand passed the object without touching (X_OH is then meaningless).
        gap: the smallest hand–object/environment distance at the stop [m].
        steps: distance queries used.
    """

    X_OH: np.ndarray
    travel: float
    missed: bool
    gap: float
    steps: int


@dataclass(frozen=True)
class ClosedHand:
    """Result of :meth:`GraspSimulator.close`.

    Attributes:
        proximal, distal: (3,) final joint angles [rad].
        finger_stops: why each finger stopped.
        contacts: hand–object contacts at the final configuration (documented order).
        environment_contact: a hand body within ``contact_tolerance`` of the environment.
        steps: distance queries used.
    """

    proximal: np.ndarray
    distal: np.ndarray
    finger_stops: tuple[str, str, str]
    contacts: tuple[Contact, ...]
    environment_contact: bool
    steps: int


def _shape_radius(shape) -> float:
    """:func:`drake_grasp.scene.shape_bounding_radius`, refusing shapes it cannot bound."""
    radius = shape_bounding_radius(shape)
    if not math.isfinite(radius):
        raise InputError(f"hand collision shape {type(shape).__name__} is not supported; use Box, "
                         "Cylinder, Capsule or Sphere in the hand URDF")
    return radius


def _shape_corners(shape) -> np.ndarray:
    """(k, 3) points whose convex hull contains a centred primitive, in its frame [m]."""
    if isinstance(shape, Box):
        h = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
    elif isinstance(shape, Cylinder):
        h = np.array([shape.radius(), shape.radius(), 0.5 * shape.length()])
    elif isinstance(shape, Capsule):
        h = np.array([shape.radius(), shape.radius(), 0.5 * shape.length() + shape.radius()])
    else:
        h = np.full(3, _shape_radius(shape))
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    return signs * h


def _distance_to_axis(points: np.ndarray, origin: np.ndarray, axis: np.ndarray) -> np.ndarray:
    rel = points - origin
    return np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)


class GraspSimulator:
    """Algorithm 2 on one :class:`~drake_grasp.scene.GraspScene`.

    Two diagram contexts are used, built once: the scene's own, with every hand geometry, for
    the approach, the palm/knuckle contacts and :meth:`evaluate_posture`; and a private one in
    which the static links (palm, knuckles) are filtered against everything, for the closing
    steps (only the proximal and distal links move, so only their distances matter).

    Args:
        scene: the scene (hand, object, environment); its own context's configuration is
            overwritten.
        config: the parameters (validated here).

    Attributes:
        scene, config: as given.
        rho_h: radius ρh of the approach sphere [m].
        radius: the object's radius r [m] (torque normalization).
        link_names: the hand's link names, in contact order.
        lipschitz: the closing bounds [m/rad]: "proximal" (proximal link, per rad of θ1),
            "distal_coupled" (distal link, per rad of θ1 with the coupled distal; the largest
            over the distal range, the simulation uses a tighter bound per distal angle),
            "distal" (distal link, per rad of θ2 alone).
    """

    _CELLS = 64  # cells of the tabulated distal bound over the distal range

    def __init__(self, scene, config: SimulationConfig | None = None):
        config = SimulationConfig() if config is None else config
        if not isinstance(config, SimulationConfig):
            raise InputError(f"config must be a SimulationConfig, got {type(config).__name__}")
        config.validate()
        self.scene, self.config = scene, config
        obj = scene.obj
        self.radius = float(obj.radius)
        self.rho_h = float(config.rho_h) if config.rho_h is not None else approach_radius(self.radius)
        if self.rho_h <= self.radius:
            raise InputError(f"SimulationConfig.rho_h={self.rho_h!r} must exceed the object's radius "
                             f"{self.radius:.4g} m")
        hand, plant, scene_graph = scene.hand, scene.plant, scene.scene_graph
        self.hand = hand
        self.link_names = tuple(hand.link_names)
        self._query_all = scene.query_object()
        inspector = self._query_all.inspector()

        # Hand geometries, numbered in link order.
        geoms, geom_link = [], []
        for k, name in enumerate(self.link_names):
            for gid in scene.link_geometry_ids[name]:
                geoms.append(gid)
                geom_link.append(k)
        self._geoms, self._geom_link = geoms, np.array(geom_link)
        self._hand_index = {gid: i for i, gid in enumerate(geoms)}
        self._piece_index = scene.piece_of
        self._env_ids = frozenset(scene.environment_geometry_ids)
        self._geom_radius = np.array([_shape_radius(inspector.GetShape(g)) for g in geoms])
        moving_link = np.array([("_proximal" in n or "_distal" in n) for n in self.link_names])
        self._finger_link_mask = moving_link
        self._static = ~moving_link[self._geom_link]  # per geometry: palm or knuckle
        self._static_geoms = [int(i) for i in np.flatnonzero(self._static)]
        self._moving_geoms = [int(i) for i in np.flatnonzero(~self._static)]
        self._finger_geoms = []
        for f in hand.finger_names:
            prox = [i for i, k in enumerate(geom_link) if self.link_names[k] == f"{f}_proximal"]
            dist = [i for i, k in enumerate(geom_link) if self.link_names[k] == f"{f}_distal"]
            if len(prox) != 1 or len(dist) != 1:
                raise InputError(f"{f}: the simulator needs one collision geometry on each of the proximal "
                                 f"and distal links, found {len(prox)} and {len(dist)}")
            self._finger_geoms.append((prox[0], dist[0]))
        self._rho = self._closing_bounds(plant, inspector)
        self.lipschitz = {"proximal": self._rho["proximal"],
                          "distal_coupled": float(self._rho["table"].max() + DISTAL_RATIO * self._rho["distal"]),
                          "distal": self._rho["distal"]}

        # The closing context: static links filtered against everything.
        self._context_close = scene.diagram.CreateDefaultContext()
        self._plant_close = plant.GetMyMutableContextFromRoot(self._context_close)
        sg_close = scene_graph.GetMyMutableContextFromRoot(self._context_close)
        static_ids = [g for g, st in zip(geoms, self._static) if st]
        fixed = list(scene.object_geometry_ids) + list(scene.environment_geometry_ids)
        scene_graph.collision_filter_manager(sg_close).Apply(
            CollisionFilterDeclaration().ExcludeBetween(GeometrySet(static_ids), GeometrySet(fixed)))
        self._query_close = scene_graph.get_query_output_port().Eval(sg_close)

        self._piece_c, self._piece_r = scene.piece_centres, scene.piece_radii
        self._env_c, self._env_r = piece_spheres([p for env in scene.environment for p in env.pieces])
        # Every anchored piece (object first, then environment), for the per-pair queries.
        self._fixed_ids = list(scene.object_geometry_ids) + list(scene.environment_geometry_ids)
        self._n_obj = len(scene.object_geometry_ids)
        self._fixed_c = np.vstack([self._piece_c, self._env_c])
        self._fixed_r = np.concatenate([self._piece_r, self._env_r])
        self._key = np.full((len(geoms), len(self._fixed_ids)), -math.inf)  # see _distance
        self._moved = np.zeros(len(geoms))
        self._all_geoms = list(range(len(geoms)))
        self._refreshed = np.zeros(len(geoms))  # _moved at the last sphere gaps
        self._pose_close = self._query_close.GetPoseInWorld
        self._sure = 2.0 * config.approach_tolerance  # [m] distances below are always exact
        self._planes = scene.piece_planes
        self._project = bool(config.project_contacts and not getattr(obj, "is_convex", False))
        if self._project:
            mesh = obj.mesh
            self._tris = np.asarray(mesh.triangles, dtype=float)
            self._tri_n = np.asarray(mesh.face_normals, dtype=float)
            self._tri_off = np.einsum("ij,ij->i", self._tri_n, self._tris[:, 0])
            self._tri_lo = self._tris.min(axis=1) - PROJECTION_RADIUS
            self._tri_hi = self._tris.max(axis=1) + PROJECTION_RADIUS
            self._grid = _TriangleGrid(self._tri_lo, self._tri_hi, 2.0 * PROJECTION_RADIUS)
        self._patcher = None
        if config.contact_model == "patch":
            from drake_grasp.patch import ContactPatcher, PatchConfig

            self._patcher = ContactPatcher(
                scene, PatchConfig(tolerance=config.patch_tolerance,
                                   contact_tolerance=config.contact_tolerance,
                                   min_spacing=config.merge_distance),
                project=self._on_mesh if self._project else None)

        slots = hand.position_slots
        self._i_xyz, self._i_prox, self._i_dist = slots["xyz"], slots["proximal"], slots["distal"]
        self._q = np.zeros(hand.num_positions)
        self._n_geoms = len(geoms)
        self._d = [math.inf] * len(geoms)  # per geometry: distance to object ∪ environment [m]
        self._d_env = [math.inf] * len(geoms)  # per geometry: distance to the environment [m]
        log.debug("GraspSimulator on %r: rho_h %.4f m, Lipschitz bounds %s", obj.name, self.rho_h,
                  {k: round(v, 4) for k, v in self.lipschitz.items()})

    def _closing_bounds(self, plant, inspector) -> dict:
        """Distances of the finger links' corners from the joint axes (see the module docstring).

        Returns:
            {"proximal": ρ_p [m], the proximal link's largest distance from its axis;
            "distal": ρ_d [m], the distal link's from its axis; "table": (CELLS,) [m], for the
            distal angle in cell i of [π/4, DISTAL_UPPER_LIMIT], an upper bound on the distal
            link's distance from the proximal axis at any distal angle from that cell on.}
        """
        hand = self.hand
        lo, hi, cells = DISTAL_OFFSET, DISTAL_UPPER_LIMIT, self._CELLS
        edges = np.linspace(lo, hi, cells + 1)
        rho_p, rho_d, table = 0.0, 0.0, np.zeros(cells)
        for f, jp, jd in zip(hand.finger_names, PROXIMAL_JOINTS, DISTAL_JOINTS):
            joint_p = plant.GetJointByName(jp, hand.model_instance)
            joint_d = plant.GetJointByName(jd, hand.model_instance)
            X_PM = joint_p.frame_on_child().GetFixedPoseInBodyFrame()  # proximal axis, proximal body P
            a_P = X_PM.rotation().multiply(joint_p.revolute_axis())
            X_PF = joint_d.frame_on_parent().GetFixedPoseInBodyFrame()  # distal axis, in P
            X_DM = joint_d.frame_on_child().GetFixedPoseInBodyFrame()  # distal axis, distal body D
            a_D = X_DM.rotation().multiply(joint_d.revolute_axis())
            a_F = joint_d.revolute_axis()
            for gid in plant.GetCollisionGeometriesForBody(hand.body(f"{f}_proximal")):
                pts = inspector.GetPoseInFrame(gid).multiply(_shape_corners(inspector.GetShape(gid)).T).T
                rho_p = max(rho_p, float(_distance_to_axis(pts, X_PM.translation(), a_P).max()))
            corners = []
            for gid in plant.GetCollisionGeometriesForBody(hand.body(f"{f}_distal")):
                pts = inspector.GetPoseInFrame(gid).multiply(_shape_corners(inspector.GetShape(gid)).T).T
                rho_d = max(rho_d, float(_distance_to_axis(pts, X_DM.translation(), a_D).max()))
                corners.append(pts)
            corners = np.vstack(corners)
            at = np.empty(cells + 1)
            for i, phi in enumerate(edges):
                X_PD = X_PF.multiply(RigidTransform(RotationMatrix(AngleAxis(phi, a_F)))).multiply(X_DM.inverse())
                at[i] = _distance_to_axis(X_PD.multiply(corners.T).T, X_PM.translation(), a_P).max()
            table = np.maximum(table, np.maximum(at[:-1], at[1:]))
        # within a cell a corner moves ≤ ρ_d·width; then the envelope over later cells
        table += rho_d * (edges[1] - edges[0])
        table = np.maximum.accumulate(table[::-1])[::-1]
        return {"proximal": rho_p, "distal": rho_d, "table": table, "table_list": table.tolist(),
                "lo": lo, "width": (hi - lo) / cells}

    def _coupled_bound(self, phi: float) -> float:
        """L [m/rad] of the distal link for the coupled motion from distal angle ``phi`` on."""
        rho = self._rho
        i = min(max(int((phi - rho["lo"]) / rho["width"]), 0), self._CELLS - 1)
        return rho["table"][i] + DISTAL_RATIO * rho["distal"]

    # ------------------------------------------------------------------ queries
    def _measure(self, query, max_distance: float):
        """One query: per hand geometry, the smallest distance to object ∪ environment (max_distance
        when out of range) into the list ``self._d``, to the environment into ``self._d_env``.

        Returns:
            The query's pairs.
        """
        self._d = d = [max_distance] * self._n_geoms
        self._d_env = d_env = [math.inf] * self._n_geoms
        hand_index, env = self._hand_index, self._env_ids
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(max_distance)
        for pair in pairs:
            a = pair.id_A
            h = hand_index.get(a)
            if h is None:
                other = a
                h = hand_index.get(pair.id_B)
                if h is None:
                    continue
            elif env:
                other = pair.id_B
            dist = pair.distance
            if dist < d[h]:
                d[h] = dist
            if env and dist < d_env[h] and other in env:
                d_env[h] = dist
        return pairs

    #: Scenes with at most this many pieces are queried pair by pair without sphere pruning.
    _FEW = 1

    def _sphere_gaps(self, query, hs) -> None:
        """Sets ``self._key[h]`` to the (P,) gaps between the bounding spheres of hand geometry
        h (current pose in ``query``) and of each piece (object, then environment), and
        ``self._moved[h]`` to 0, for h in ``hs`` [m]; see :meth:`_distance`. Skipped for scenes
        of at most ``_FEW`` pieces (every pair is queried)."""
        if len(self._fixed_ids) <= self._FEW:
            return
        geoms = self._geoms
        c = np.array([query.GetPoseInWorld(geoms[h]).translation() for h in hs])
        diff = c[:, None, :] - self._fixed_c
        rows = np.sqrt(np.einsum("kpi,kpi->kp", diff, diff))
        rows -= self._fixed_r
        rows -= self._geom_radius[hs][:, None]
        self._key[hs] = rows
        self._moved[hs] = 0.0
        self._refreshed[hs] = 0.0

    def _distance(self, pair, h: int, need: float) -> float:
        """Signed distance [m] of hand geometry h to object ∪ environment: exact if below
        ``need``, else a lower bound ≥ ``need``.

        Lower bounds per piece k are cached: ``self._key[h, k] − self._moved[h]``, where the key
        is a bounding-sphere gap (:meth:`_sphere_gaps`) or a queried distance, plus the link's
        displacement bound ``self._moved[h]`` [m] at that time (a link point that moved by ≤ δ
        is ≤ δ nearer to anything). Pairs are queried in order of increasing bound until the
        next bound reaches the best distance so far (no farther piece can be nearer) or
        ``need``; each query refreshes its key. After ``_REFRESH`` queries, if the link moved since
        the last time, every key is raised to the current bounding-sphere gap. Above ``self._sure`` (2·approach_tolerance) it
        also stops once the next bound is within the fraction ``_RELATIVE`` of the way from the
        best distance down to ``self._sure`` (a lower bound that much short costs a slightly
        shorter step, not exactness near contact: any value ≤ ``self._sure`` is exact).
        """
        ids = self._fixed_ids
        g = self._geoms[h]
        if len(ids) <= self._FEW:
            return min([pair(g, f).distance for f in ids])
        key, m, best, enough = self._key[h], float(self._moved[h]), math.inf, math.inf
        sure, rel = self._sure, _RELATIVE
        refresh = m > self._refreshed[h]  # sphere gaps would be tighter than the decayed bounds
        while True:
            bounds, queried = key.tolist(), 0
            for k in key.argsort().tolist():
                bound = bounds[k] - m
                if bound >= enough:
                    return bound if bound < best else best
                if bound >= need:
                    return bound
                if queried == _REFRESH and refresh:
                    break
                v = pair(g, ids[k]).distance
                key[k] = v + m
                queried += 1
                if v < best:
                    best = v
                    enough = best - rel * (best - sure) if best > sure else best
            else:
                return best
            # many candidates: tighten every piece's bound by its bounding-sphere gap now
            diff = self._fixed_c - self._pose_close(g).translation()
            gaps = np.sqrt(np.einsum("pi,pi->p", diff, diff))
            gaps += m - self._geom_radius[h]
            gaps -= self._fixed_r
            np.maximum(key, gaps, out=key)
            self._refreshed[h], refresh = m, False

    def _pairs_within(self, query, hs, tol: float) -> tuple[list, bool]:
        """The hand–object signed-distance pairs within ``tol`` of the geometries ``hs`` (pieces
        pruned by the cached lower bounds of :meth:`_distance`), and whether any of them is
        within ``tol`` of the environment."""
        out, env = [], False
        ids, geoms, n_obj = self._fixed_ids, self._geoms, self._n_obj
        pair = query.ComputeSignedDistancePairClosestPoints
        few = len(ids) <= self._FEW
        for h in hs:
            g = geoms[h]
            for k in (range(len(ids)) if few else np.flatnonzero(self._key[h] <= tol + self._moved[h]).tolist()):
                r = pair(g, ids[k])
                if r.distance <= tol:
                    if k < n_obj:
                        out.append(r)
                    else:
                        env = True
        return out, env

    def _collect(self, pairs, found: list, static_only: bool) -> None:
        """Appends (link index, distance, p_OC, n_OC) of the hand–object pairs within
        ``contact_tolerance``; only palm/knuckle pairs if ``static_only``."""
        tol = self.config.contact_tolerance
        hand_index, piece_index, static = self._hand_index, self._piece_index, self._static
        raw = []
        for pair in pairs:
            dist = pair.distance
            if dist > tol:
                continue
            side = object_side(pair, piece_index)
            if side is None:
                continue
            piece, other, p_OC, n_w = side
            h = hand_index.get(other)
            if h is None:
                continue
            if static_only and not static[h]:
                continue
            raw.append((int(self._geom_link[h]), dist, np.array(p_OC), piece, n_w))
        if not raw:
            return
        on_mesh = self._on_mesh_batch(np.array([r[2] for r in raw])) if self._project else None
        for i, (k, dist, p_OC, piece, n_w) in enumerate(raw):
            if on_mesh is not None and on_mesh[0][i] is not None:
                found.append((k, dist, on_mesh[0][i], on_mesh[1][i]))
            else:
                found.append((k, dist, p_OC, self._normal(piece, p_OC, n_w, dist)))

    def _contacts(self, found: list) -> tuple[Contact, ...]:
        """Merges near-duplicates per link (keeping the closest) and sorts (module docstring)."""
        if not found:
            return ()
        found.sort(key=lambda c: (c[0], c[1]))
        merged, merge2 = [], self.config.merge_distance ** 2
        for c in found:
            if not any(m[0] == c[0] and float(np.sum((m[2] - c[2]) ** 2)) < merge2 for m in merged):
                merged.append(c)
        merged.sort(key=lambda c: (c[0], c[2][0], c[2][1], c[2][2]))
        names = self.link_names
        return tuple(Contact(p, n, names[k], float(dist)) for k, dist, p, n in merged)

    def _on_mesh(self, p: np.ndarray):
        """Nearest point of the true mesh to p within PROJECTION_RADIUS and its inward normal
        (mean of the faces sharing it), or (None, None)."""
        near = np.abs(self._tri_n @ p - self._tri_off) <= PROJECTION_RADIUS  # the face's plane
        cand = np.flatnonzero(near)
        box = np.all((self._tri_lo[cand] <= p) & (p <= self._tri_hi[cand]), axis=1)  # its box
        cand = cand[box]
        if cand.size == 0:
            return None, None
        q = _closest_on_triangles(self._tris[cand], p)
        d = np.linalg.norm(q - p, axis=1)
        best = float(d.min())
        if best > PROJECTION_RADIUS:
            return None, None
        share = cand[d <= best + 1e-9]
        n = -self._tri_n[share].sum(axis=0)
        return q[int(np.argmin(d))], n / np.linalg.norm(n)

    def _on_mesh_batch(self, points: np.ndarray) -> tuple[list, list]:
        """:meth:`_on_mesh` for (n, 3) points at once (the same result per point): lists of
        the nearest points and normals, None where no face lies within PROJECTION_RADIUS."""
        grid, tri_n, R = self._grid, self._tri_n, PROJECTION_RADIUS
        cand = [grid.candidates(p) for p in points]
        counts = np.array([len(c) for c in cand])
        out_q, out_n = [None] * len(points), [None] * len(points)
        if not counts.any():
            return out_q, out_n
        tri = np.concatenate(cand)
        owner = np.repeat(np.arange(len(points)), counts)
        p = points[owner]
        keep = np.abs(np.einsum("ij,ij->i", tri_n[tri], p) - self._tri_off[tri]) <= R  # the face's plane
        keep &= np.all((self._tri_lo[tri] <= p) & (p <= self._tri_hi[tri]), axis=1)  # its box
        tri, owner, p = tri[keep], owner[keep], p[keep]
        if not len(tri):
            return out_q, out_n
        q = _closest_on_triangles(self._tris[tri], p)
        d = np.sqrt(((q - p) ** 2).sum(axis=1))
        bounds = np.searchsorted(owner, np.arange(len(points) + 1))
        for i in range(len(points)):
            a, b = bounds[i], bounds[i + 1]
            if a == b:
                continue
            di = d[a:b]
            j = int(di.argmin())
            best = float(di[j])
            if best > R:
                continue
            n = -tri_n[tri[a:b][di <= best + 1e-9]].sum(axis=0)
            out_q[i], out_n[i] = q[a + j], n / np.linalg.norm(n)
        return out_q, out_n

    def _normal(self, piece: int, p_OC: np.ndarray, n_witness: np.ndarray, dist: float) -> np.ndarray:
        """Inward unit normal at the witness point p_OC of piece ``piece``."""
        normals, offsets = self._planes[piece]
        s = normals @ p_OC - offsets
        active = np.flatnonzero(s >= s.max() - _ON_FACE)
        n_face = normals[active[0]]
        if active.size == 1 or bool(np.all(normals[active] @ n_face >= _COPLANAR)):
            return -n_face  # interior of a face (or of coplanar faces)
        if abs(dist) > 1e-6 and np.all(np.isfinite(n_witness)):
            n = np.asarray(n_witness, dtype=float)
            return n / np.linalg.norm(n)
        n = -normals[active].sum(axis=0)  # edge/vertex at zero distance: mean of its faces
        return n / np.linalg.norm(n)

    def _set_all(self) -> None:
        self.scene.set_positions(self._q)

    def _set_close(self) -> None:
        self.scene.plant.SetPositions(self._plant_close, self.hand.model_instance, self._q)

    # ------------------------------------------------------------------ the motions
    def _open_positions(self, X_OH: np.ndarray, spread: float) -> None:
        self.hand.positions(X_OH, HandPosture(spread), out=self._q)

    def approach(self, X_OH, spread: float) -> Approach:
        """Translates the open hand from ``X_OH`` along its z axis until its first contact.

        Args:
            X_OH: (4, 4) start pose of the palm in O [m] (collision-free).
            spread: θ3 [rad].

        Returns:
            An :class:`Approach`; ``missed`` when the hand passes the object untouched.
        """
        cfg = self.config
        X = np.array(X_OH, dtype=float)
        o, z = X[:3, 3].copy(), X[:3, 2].copy()
        self._open_positions(X, spread)
        self._set_all()
        query = self._query_all
        c = np.array([query.GetPoseInWorld(g).translation() for g in self._geoms])
        # Bounding spheres along c + t z: first meeting with any piece, last parting from the object.
        enter, exit_obj = _sphere_sweep(c, self._geom_radius, z, self._piece_c, self._piece_r)
        if not math.isfinite(exit_obj):
            return Approach(X, 0.0, True, math.inf, 0)
        if len(self._env_r):
            enter = min(enter, _sphere_sweep(c, self._geom_radius, z, self._env_c, self._env_r)[0])
        t, tol = max(enter, 0.0), cfg.approach_tolerance
        half = 0.5 * tol
        i_xyz, q = self._i_xyz, self._q
        # Bounding-sphere gaps of every (hand geometry, piece) pair along the line, in closed form:
        # |w + t z|² = |w|² + 2t w·z + t², w = c − C.
        ids, geoms, P = self._fixed_ids, self._geoms, len(self._fixed_ids)
        w = c[:, None, :] - self._fixed_c[None, :, :]
        ww, wz = np.einsum("gpi,gpi->gp", w, w).ravel(), (w @ z).ravel()
        reach = (self._geom_radius[:, None] + self._fixed_r[None, :]).ravel()
        pair = query.ComputeSignedDistancePairClosestPoints
        set_all = self._set_all
        t_lo, t_hi = t, None
        for step in range(1, cfg.max_approach_steps + 1):
            q[i_xyz] = o + t * z
            set_all()
            lb = np.sqrt(np.maximum(ww + (2.0 * t) * wz + t * t, 0.0)) - reach
            order = np.argsort(lb)
            gap = math.inf  # the exact least distance: pairs nearest sphere first, until a sphere gap exceeds it
            for k, bound in zip(order.tolist(), lb[order].tolist()):
                if bound >= gap:
                    break
                v = pair(geoms[k // P], ids[k % P]).distance
                if v < gap:
                    gap = v
            if gap < -_PENETRATION:  # overshoot (see _PENETRATION): bisect back
                t_hi = t
                t = 0.5 * (t_lo + t_hi)
                continue
            if gap <= tol:
                X[:3, 3] = o + t * z
                return Approach(X, t, False, gap, step)
            t_lo = t
            t = 0.5 * (t_lo + t_hi) if t_hi is not None else t + gap - half
            if t > exit_obj:
                return Approach(X, t, True, gap, step)
        log.debug("approach: no contact within %d steps (travel %.4f m); treated as missed",
                  cfg.max_approach_steps, t)
        return Approach(X, t, True, math.inf, cfg.max_approach_steps)

    def close(self, X_OH, spread: float) -> ClosedHand:
        """Closes the fingers from the open posture at palm pose ``X_OH`` (see the module docstring).

        Args:
            X_OH: (4, 4) palm pose in O [m]; the open hand there must not penetrate anything.
            spread: θ3 [rad].

        Returns:
            A :class:`ClosedHand`. The scene's own context is left with the open hand at X_OH.
        """
        cfg = self.config
        tol = cfg.contact_tolerance
        self._open_positions(np.asarray(X_OH, dtype=float), spread)
        # The palm and knuckles do not move: their contacts come from the open hand.
        self._set_all()
        static = self._static_geoms
        self._sphere_gaps(self._query_all, self._all_geoms)  # the open hand = the first closing step
        static_pairs, env_contact = self._pairs_within(self._query_all, static, tol)

        q, i_prox, i_dist = self._q, self._i_prox, self._i_dist
        prox, dist = [0.0, 0.0, 0.0], [DISTAL_OFFSET] * 3
        state, stops = [_MOVING] * 3, [STEP_LIMIT] * 3
        stop_tol = cfg.approach_tolerance
        sure = 2.0 * stop_tol  # distances below this are always exact (stop and overshoot tests)
        aim = 0.25 * stop_tol  # each step aims at this gap
        rho = self._rho
        L_p, L_d, L_d3 = rho["proximal"], rho["distal"], DISTAL_RATIO * rho["distal"]
        table, lo_phi, width, last = rho["table_list"], rho["lo"], rho["width"], self._CELLS - 1
        fingers, query = self._finger_geoms, self._query_close
        pair = query.ComputeSignedDistancePairClosestPoints
        distance, set_close = self._distance, self._set_close
        steps = 0
        lo, hi = [0.0, 0.0, 0.0], [None, None, None]  # bracket of the active joint (see _PENETRATION)
        # Displacement bounds of the finger links since the closing began, for the cached lower
        # bounds (_distance): a proximal point moves ≤ ρ_p·|Δθ1|, a distal one ≤
        # table(min θ2)·|Δθ1| + ρ_d·|Δθ2| (rotation about the proximal axis, then the distal).
        moved = self._moved
        moving = self._moving_geoms
        last_p, last_d = prox[:], dist[:]
        # Trial steps: the last accepted (certified) θ1 with its gaps and distal bound, the
        # observed closing rates of the gaps (fractions of L), whether θ1 is now a trial.
        acc_t, acc_p, acc_d, acc_L = [None] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3
        rate_p, rate_d, trial = [None] * 3, [None] * 3, [False] * 3
        for steps in range(1, cfg.max_close_steps + 1):
            q[i_prox] = prox
            q[i_dist] = dist
            set_close()
            for i in range(3):
                s = state[i]
                if s == _STOPPED:
                    continue
                gp, gd = fingers[i]
                ap, ad = abs(prox[i] - last_p[i]), abs(dist[i] - last_d[i])
                if ap or ad:
                    cell = min(int((min(dist[i], last_d[i]) - lo_phi) / width), last)
                    moved[gp] += L_p * ap
                    moved[gd] += table[cell] * ap + L_d * ad
                    last_p[i], last_d[i] = prox[i], dist[i]
                if s == _MOVING:
                    # Only as exact as the step needs: beyond need_d the joint limit caps the
                    # step, beyond need_p the distal link limits it (and neither touches);
                    # after a trial step, also beyond what its certificate needs.
                    rest = PROXIMAL_LIMIT - prox[i]
                    cell = min(int((dist[i] - lo_phi) / width), last)
                    L_dc = table[cell] + L_d3
                    free = hi[i] is None
                    need_d = max(aim + L_dc * rest, sure) if free else sure
                    if trial[i]:
                        span = prox[i] - acc_t[i]
                        need_d = max(need_d, acc_L[i] * span - acc_d[i] + 2.0 * aim)
                    dd = distance(pair, gd, need_d)
                    reach = min(2.0 * (dd - aim) / L_dc, rest) if dd > stop_tol and free else 0.0
                    need_p = max(aim + L_p * reach, sure)
                    if trial[i]:
                        need_p = max(need_p, L_p * span - acc_p[i] + 2.0 * aim)
                    dp = distance(pair, gp, need_p)
                    if trial[i]:
                        # Certificate of the trial step (module docstring): both links stayed
                        # at least min(aim, final gap) clear; else redo it conservatively.
                        trial[i] = False
                        if not (dd >= 0.0 and dp >= 0.0
                                and acc_d[i] + dd - acc_L[i] * span >= 2.0 * min(aim, dd)
                                and acc_p[i] + dp - L_p * span >= 2.0 * min(aim, dp)):
                            step = min((acc_p[i] - aim) / L_p, (acc_d[i] - aim) / acc_L[i])
                            if step >= PROXIMAL_LIMIT - acc_t[i]:
                                prox[i], dist[i] = PROXIMAL_LIMIT, DISTAL_UPPER_LIMIT
                            else:
                                prox[i] = acc_t[i] + step
                                dist[i] = DISTAL_RATIO * prox[i] + DISTAL_OFFSET
                            rate_p[i] = rate_d[i] = 1.0
                            continue
                    if dd < -_PENETRATION or dp < -_PENETRATION:  # overshoot: bisect back
                        hi[i] = prox[i]
                        prox[i] = 0.5 * (lo[i] + hi[i])
                        dist[i] = DISTAL_RATIO * prox[i] + DISTAL_OFFSET
                        continue
                    if acc_t[i] is not None and prox[i] > acc_t[i]:  # how fast the gaps closed
                        span = prox[i] - acc_t[i]
                        rate_d[i] = min(max((acc_d[i] - dd) / (acc_L[i] * span), 0.0), 1.0)
                        rate_p[i] = min(max((acc_p[i] - dp) / (L_p * span), 0.0), 1.0)
                    acc_t[i], acc_p[i], acc_d[i], acc_L[i] = prox[i], dp, dd, L_dc
                    if dd <= stop_tol:
                        state[i], stops[i] = _STOPPED, DISTAL_CONTACT
                        continue
                    if dp > stop_tol:
                        if prox[i] >= PROXIMAL_LIMIT:
                            state[i], stops[i] = _STOPPED, PROXIMAL_LIMIT_STOP
                            continue
                        lo[i] = prox[i]
                        if not free:
                            prox[i] = 0.5 * (lo[i] + hi[i])
                        else:
                            dtheta = min((dp - aim) / L_p, (dd - aim) / L_dc)
                            if rate_d[i] is not None:  # a trial step, if it promises more
                                bold = min(2.0 * (dd - aim) / (L_dc * (1.0 + rate_d[i] + _SLACK)),
                                           2.0 * (dp - aim) / (L_p * (1.0 + rate_p[i] + _SLACK)))
                                if bold > _BOLDER * dtheta:
                                    dtheta, trial[i] = bold, True
                            if dtheta >= rest:
                                prox[i], dist[i] = PROXIMAL_LIMIT, DISTAL_UPPER_LIMIT
                                continue
                            prox[i] += dtheta
                        dist[i] = DISTAL_RATIO * prox[i] + DISTAL_OFFSET
                        continue
                    state[i] = _BREAKAWAY  # proximal blocked: the clutch lets the distal go on
                    lo[i], hi[i] = dist[i], None
                    # dd above is exact or a lower bound: either gives a safe step below
                else:
                    dd = distance(pair, gd, max(aim + L_d * (DISTAL_UPPER_LIMIT - dist[i]), sure)
                                  if hi[i] is None else sure)
                if dd < -_PENETRATION:
                    hi[i] = dist[i]
                    dist[i] = 0.5 * (lo[i] + hi[i])
                elif dd <= stop_tol:
                    state[i], stops[i] = _STOPPED, BREAKAWAY_CONTACT
                elif dist[i] >= DISTAL_UPPER_LIMIT:
                    state[i], stops[i] = _STOPPED, BREAKAWAY_LIMIT
                else:
                    lo[i] = dist[i]
                    if hi[i] is not None:
                        dist[i] = 0.5 * (lo[i] + hi[i])
                        continue
                    dtheta = (dd - aim) / L_d
                    dist[i] = DISTAL_UPPER_LIMIT if dtheta >= DISTAL_UPPER_LIMIT - dist[i] else dist[i] + dtheta
            if state[0] == _STOPPED and state[1] == _STOPPED and state[2] == _STOPPED:
                break
        else:
            log.debug("close: fingers %s still moving after %d steps", state, cfg.max_close_steps)
        # every finger link was last measured where it stopped (stopped links do not move)
        pairs, env_fingers = self._pairs_within(query, moving, tol)
        found = []
        self._collect(static_pairs + pairs, found, static_only=False)
        contacts = self._patched(self._contacts(found), query)
        return ClosedHand(np.array(prox), np.array(dist), tuple(stops), contacts,
                          env_contact or env_fingers, steps)

    def _patched(self, contacts, query):
        """The contacts, or with ``contact_model="patch"`` their links' patch vertices."""
        if self._patcher is None:
            return contacts
        return self._patcher.expand(contacts, query_object=query)

    # ------------------------------------------------------------------ evaluation
    def _evaluate(self, X_OH: np.ndarray, posture: HandPosture, contacts, finger_stops, env_contact
                  ) -> SimulatedGrasp:
        cfg = self.config
        q_lp, fc, rb = math.inf, False, None
        if len(contacts) >= 3:
            points = np.array([c.p_OC for c in contacts])
            normals = np.array([c.n_OC for c in contacts])
            result = force_closure(points, normals, cfg.mu, cfg.edges, reduction_point=0,
                                   radius=self.radius, solver=cfg.solver, validate=False)
            q_lp, fc = result.q_lp, result.force_closure
            if fc and cfg.objective == "r_ball":
                w = primitive_wrenches(points, normals, cfg.mu, cfg.edges, center=np.zeros(3),
                                       radius=self.radius, validate=False)
                rb = float(r_ball_metric(w))
        return SimulatedGrasp(np.array(X_OH, dtype=float), posture, tuple(contacts), float(q_lp), bool(fc),
                              rb, tuple(finger_stops), bool(env_contact))

    def evaluate_posture(self, X_OH, posture: HandPosture) -> SimulatedGrasp:
        """Contacts and FC test of the hand placed exactly at (X_OH, posture); nothing moves.

        Args:
            X_OH: (4, 4) or RigidTransform, palm pose in O [m].
            posture: the joint angles.

        Returns:
            A :class:`SimulatedGrasp` (evaluated whenever n ≥ 3, also when
            ``environment_contact``); ``finger_stops`` is empty.
        """
        X = X_OH.GetAsMatrix4() if hasattr(X_OH, "GetAsMatrix4") else np.asarray(X_OH, dtype=float)
        self.scene.set_configuration(X, posture)
        tol = self.config.contact_tolerance
        found = []
        self._collect(self._measure(self._query_all, tol), found, static_only=False)
        env_contact = min(self._d_env) <= tol
        contacts = self._patched(self._contacts(found), self._query_all)
        return self._evaluate(X, posture, contacts, (), env_contact)

    def _better(self, grasp: SimulatedGrasp, best: SimulatedGrasp | None) -> bool:
        if best is None:
            return True
        if not grasp.force_closure:
            return False
        if not best.force_closure:
            return True
        if self.config.objective == "r_ball":
            return (grasp.r_ball or 0.0) > (best.r_ball or 0.0)
        return grasp.q_lp < best.q_lp

    def run(self, x_sp) -> SimulationOutcome:
        """Algorithm 2 for one starting posture x_sp = [θ1 θ2 θ3 θ4 q1 q2 ρs] (eq. 20).

        Returns:
            A :class:`SimulationOutcome`.
        """
        cfg = self.config
        x = np.asarray(x_sp, dtype=float)
        X_start = palm_pose(x, self.rho_h)  # validates x_sp
        spread = float(x[2])
        if not 0.0 <= spread <= np.pi:
            raise InputError(f"x_sp[2] (spread θ3) = {spread!r} must be in [0, π] rad (eq. 21)")
        app = self.approach(X_start, spread)
        if app.missed:
            return SimulationOutcome(None, 0, 0, False, missed=True)
        X = app.X_OH.copy()
        o, z = X[:3, 3].copy(), X[:3, 2].copy()
        best, tested, fc, collided, closings = None, 0, 0, False, 0
        grasps = []
        finger_link = self._finger_link_mask
        for k in range(cfg.max_backoffs + 1):
            back = k * cfg.d_back
            if back > app.travel:
                break  # back at the start of the approach
            X[:3, 3] = o - back * z
            closed = self.close(X, spread)
            closings += 1
            contacts = closed.contacts
            if closed.environment_contact:
                collided = True
            elif len(contacts) >= 3:
                posture = HandPosture(spread, closed.proximal, closed.distal)
                grasp = self._evaluate(X, posture, contacts, closed.finger_stops, False)
                tested += 1
                fc += grasp.force_closure
                grasps.append(grasp)
                if self._better(grasp, best):
                    best = grasp
            if cfg.loop == "paper":
                if len(contacts) < 3:
                    break
            elif not any(finger_link[self.link_names.index(c.link)] for c in contacts):
                break
        return SimulationOutcome(best, tested, fc, collided, missed=False, closings=closings,
                                 grasps=tuple(grasps))


def _sphere_sweep(c: np.ndarray, rc: np.ndarray, z: np.ndarray, C: np.ndarray, R: np.ndarray
                  ) -> tuple[float, float]:
    """Spheres (c, rc) moving along c + t z (t ≥ 0) against fixed spheres (C, R).

    Returns:
        (first t at which any pair overlaps, last t at which any pair overlaps); (inf, inf)
        when no pair ever overlaps for t ≥ 0.
    """
    w = c[:, None, :] - C[None, :, :]  # (g, p, 3)
    b = w @ z
    s = rc[:, None] + R[None, :]
    disc = b * b - (np.einsum("gpi,gpi->gp", w, w) - s * s)
    ok = disc >= 0
    root = np.sqrt(np.where(ok, disc, 0.0))
    t_in, t_out = -b - root, -b + root
    ok &= t_out >= 0
    if not ok.any():
        return math.inf, math.inf
    return float(np.maximum(t_in[ok], 0.0).min()), float(t_out[ok].max())


class _TriangleGrid:
    """A uniform grid over boxes (one per triangle): cell -> the boxes that overlap it.

    Args:
        lo, hi: (T, 3) box corners [m].
        cell: cell size [m].
    """

    def __init__(self, lo: np.ndarray, hi: np.ndarray, cell: float):
        self.origin, self.cell = lo.min(axis=0), float(cell)
        a = np.floor((lo - self.origin) / cell).astype(np.int64)
        b = np.floor((hi - self.origin) / cell).astype(np.int64)
        self.shape = b.max(axis=0) + 1
        span = b - a + 1
        count = span.prod(axis=1)
        tri = np.repeat(np.arange(len(lo)), count)
        local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        sx, sy = span[tri, 0], span[tri, 1]
        ijk = a[tri] + np.stack([local % sx, (local // sx) % sy, local // (sx * sy)], axis=1)
        cid = self._linear(ijk)
        order = np.argsort(cid, kind="stable")
        self._tri = tri[order]
        self._ids, self._start = np.unique(cid[order], return_index=True)
        self._end = np.append(self._start[1:], len(order))
        self._empty = np.zeros(0, dtype=np.int64)

    def _linear(self, ijk: np.ndarray) -> np.ndarray:
        nx, ny = int(self.shape[0]), int(self.shape[1])
        return ijk[..., 0] + nx * (ijk[..., 1] + ny * ijk[..., 2])

    def candidates(self, p: np.ndarray) -> np.ndarray:
        """Indices of the boxes that overlap the cell containing point p (a superset of those
        containing p; empty outside the grid)."""
        ijk = np.floor((p - self.origin) / self.cell).astype(np.int64)
        if np.any(ijk < 0) or np.any(ijk >= self.shape):
            return self._empty
        cid = int(self._linear(ijk))
        i = int(np.searchsorted(self._ids, cid))
        if i == len(self._ids) or self._ids[i] != cid:
            return self._empty
        return self._tri[self._start[i]:self._end[i]]


def _closest_on_triangles(tri: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(k, 3) closest points to p on each of the (k, 3, 3) triangles (Ericson, RTCD §5.1.5)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp, cp = p - b, p - c
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        v, w = vb * denom, vc * denom
        out = a + ab * v[:, None] + ac * w[:, None]  # interior
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    out[m] = a[m] + ab[m] * t_ab[m, None]
    m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    out[m] = a[m] + ac[m] * t_ac[m, None]
    m = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
    out[m] = b[m] + (c[m] - b[m]) * t_bc[m, None]
    m = (d6 >= 0) & (d5 <= d6)
    out[m] = c[m]
    m = (d3 >= 0) & (d4 <= d3)
    out[m] = b[m]
    m = (d1 <= 0) & (d2 <= 0)
    out[m] = a[m]
    return out
