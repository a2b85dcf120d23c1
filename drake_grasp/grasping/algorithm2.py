"""Algorithm 2 of the paper (§5.1.2) for any described hand: approach, close, contacts, back off.

For one starting posture x_sp = [θ1 θ2 s_1 … s_k θ4 q1 q2 ρs] (eq. 17-21 with the hand's k
preshape values in place of Barrett's θ3, :mod:`drake_grasp.posture`),
:meth:`GraspSimulator.run`

1. places the open hand (preshape s, closing joints open, couplings following) with its palm
   origin on the sphere of radius ρh and its approach axis pointing at o_s;
2. **approaches** along the approach axis to the first contact
   (:mod:`drake_grasp.grasping.approach`), or reports the hand passed the object (``missed``);
3. **closes** every closing joint at its speed, a touching link stopping the joints that move
   it (:mod:`drake_grasp.grasping.close`);
4. reads the **contacts** (:mod:`drake_grasp.grasping.contacts`; ``contact_model="patch"``:
   :mod:`drake_grasp.patch`); a grasp in which any hand body is within ``contact_tolerance``
   of the environment is **rejected** (§5.2.2), not evaluated;
5. **evaluates** grasps with n ≥ 3 contacts with the paper's FC test (Algorithm 1,
   :func:`drake_grasp.closure.force_closure`), torques about the centre of mass O divided by
   the object's radius r;
6. **backs off**: opens the hand, moves the palm by ``d_back`` against the approach axis,
   closes again, evaluates, and so on (below); returns *every* evaluated grasp — the search
   chooses among them by its objective (:mod:`drake_grasp.quality`).

**Where the paper is loose.** Algorithm 2 loops "while n > 2" (stop at the first grasp with
fewer than three contacts), §5.1.2 says the back-off "continues until the fingers reach the
object". We default to Algorithm 2 as written (``loop="paper"``); ``loop="fingers_reach"``
reads the prose as *continue while a driven link touches the object* (the comparison is in
``benchmarks/results/loop_variants.md``). Both stop after
``max_backoffs`` back-offs or when the palm is back at its start.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from pydrake.math import RotationMatrix

from drake_grasp.closure import force_closure
from drake_grasp.errors import InputError, SolverError
from drake_grasp.grasping.approach import approach as _approach
from drake_grasp.grasping.close import Closer
from drake_grasp.grasping.contacts import ContactReader
from drake_grasp.grasping.distances import DistanceEngine
from drake_grasp.grasping.types import SimulatedGrasp, SimulationConfig, SimulationOutcome
from drake_grasp.hands.model import as_matrix
from drake_grasp.posture import APPROACH_MARGIN, approach_radius, palm_pose, split_x_sp

__all__ = ["GraspSimulator"]

log = logging.getLogger("drake_grasp")

#: Four contacts (points [m], inward normals) the set-up runs the FC test on once.
_WARM_UP = (np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]),
            np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]))


class GraspSimulator:
    """Algorithm 2 on one :class:`~drake_grasp.scene.GraspScene`, for the scene's hand.

    Two diagram contexts are used, built once: the scene's own, for the approach, the
    contacts of the links that do not move while closing, and :meth:`evaluate_posture`; and a
    private one for the closing steps (the scene's context keeps the open hand).

    Args:
        scene: the scene (hand, object, environment); its own context's configuration is
            overwritten.
        config: the parameters (validated here).

    Attributes:
        scene, config: as given.
        hand: the scene's HandModel.
        rho_h: radius ρh of the approach sphere [m].
        radius: the object's radius r [m] (torque normalization).
        reach: the hand's reach [m] (HandKinematics.reach).
        link_names: the hand's link names, in contact order.
        engine: the pruned :class:`~drake_grasp.grasping.distances.DistanceEngine`.
        closer: the closing motion (its chains).
    """

    def __init__(self, scene, config: SimulationConfig | None = None):
        config = SimulationConfig() if config is None else config
        if not isinstance(config, SimulationConfig):
            raise InputError(f"config must be a SimulationConfig, got {type(config).__name__}")
        config.validate()
        self.scene, self.config = scene, config
        obj, hand = scene.obj, scene.hand
        self.hand = hand
        self.radius = float(obj.radius)
        self.solver_failures = 0  # grasps whose FC LP failed with both solvers (counted as not FC)
        self.reach = float(scene.kinematics.reach)
        self.rho_h = (float(config.rho_h) if config.rho_h is not None
                      else approach_radius(self.radius, self.reach, APPROACH_MARGIN))
        if self.rho_h <= self.radius:
            raise InputError(f"SimulationConfig.rho_h={self.rho_h!r} must exceed the object's radius "
                             f"{self.radius:.4g} m")
        self.link_names = tuple(hand.link_names)
        self._joint_names = tuple(hand.joint_names)
        self._preshape_names = tuple(hand.desc.preshape_names)
        self._open_key, self._open_dict = None, {}
        self.query_all = scene.query_object()
        self.engine = DistanceEngine(scene, self_collision=config.self_collision)
        self.engine.use(self.query_all)
        self._context_close = scene.diagram.CreateDefaultContext()
        self._plant_close = scene.plant.GetMyMutableContextFromRoot(self._context_close)
        sg_close = scene.scene_graph.GetMyMutableContextFromRoot(self._context_close)
        self.query_close = scene.scene_graph.get_query_output_port().Eval(sg_close)
        link_of = {gid: int(self.engine.link_of[i]) for i, gid in enumerate(self.engine.geoms)}
        self.contacts = ContactReader(scene, link_of, contact_tolerance=config.contact_tolerance,
                                      merge_distance=config.merge_distance,
                                      project=config.project_contacts)
        self._patcher = None
        if config.contact_model == "patch":
            from drake_grasp.patch import ContactPatcher, PatchConfig

            self._patcher = ContactPatcher(
                scene, PatchConfig(tolerance=config.patch_tolerance,
                                   contact_tolerance=config.contact_tolerance,
                                   min_spacing=config.merge_distance),
                project=self.contacts.on_mesh if self.contacts.project else None, engine=self.engine)
        hand._ensure()
        if not hand.floating:
            raise InputError(f"hand {hand.desc.name!r}: the grasp simulation needs a floating palm")
        self.xyz_slots = hand.xyz_slots
        self.approach_axis = np.asarray(hand.desc.palm.approach, dtype=float)
        # X_AH: the approach frame A (z along the approach axis) to H, identity for a = +z
        R_HA = RotationMatrix.MakeFromOneVector(self.approach_axis, 2).matrix()
        self._R_AH = np.eye(3) if np.allclose(self.approach_axis, [0, 0, 1]) else R_HA.T
        self._turn_approach = not np.allclose(self._R_AH, np.eye(3))
        self.closer = Closer(self)
        self.driven_links = self.closer.driven_links
        self._pos = np.zeros(hand.num_positions)
        # the FC test's compiled preparation: compiled (or loaded from numba's cache) now, at
        # set-up, not in the search's first test
        self._force_closure(0.01 * _WARM_UP[0], _WARM_UP[1])
        log.debug("GraspSimulator on %r with hand %r: rho_h %.4f m (reach %.4f m), %d chains, "
                  "%d self-collision pairs", obj.name, hand.desc.name, self.rho_h, self.reach,
                  len(self.closer.chains), len(self.engine.self_pairs))

    # ------------------------------------------------------------------ plumbing
    def open_positions(self, X_OH, q) -> np.ndarray:
        """The (reused) plant-position buffer for palm pose X_OH and joint vector q."""
        return self.hand.positions(X_OH, q, out=self._pos)

    def palm_body_translation(self, X_OH) -> np.ndarray:
        """Where the palm body's origin is for the palm frame's pose X_OH [m]."""
        return self.hand.palm_body_pose(X_OH)[:3, 3]

    def set_close(self, pos) -> None:
        self.scene.plant.SetPositions(self._plant_close, self.hand.model_instance, pos)

    def read_contacts(self, pairs, query):
        """Contacts of hand–object pairs, expanded to patches with ``contact_model="patch"``."""
        contacts = self.contacts.read(pairs)
        if self._patcher is None:
            return contacts
        return self._patcher.expand(contacts, query_object=query)

    def start_pose(self, x_sp) -> tuple[np.ndarray, np.ndarray]:
        """(X_OH (4, 4), preshape (k,)) of a starting posture x_sp (validated)."""
        k = len(self.hand.preshape_lower)
        x = np.asarray(x_sp, dtype=float)
        if x.shape != (6 + k,):
            raise InputError(f"x_sp must have {6 + k} values [θ1 θ2 {' '.join(self.hand.desc.preshape_names)}"
                             f"{' ' if k else ''}θ4 q1 q2 ρs] for hand {self.hand.desc.name!r}, got shape {x.shape}")
        preshape = split_x_sp(x)[1]
        X = palm_pose(x, self.rho_h)
        if self._turn_approach:
            X[:3, :3] = X[:3, :3] @ self._R_AH
        try:
            preshape = self.hand.check_preshape(preshape)
        except InputError as exc:
            raise InputError(f"x_sp: {exc}") from None
        return X, preshape

    # ------------------------------------------------------------------ the motions
    def approach(self, X_OH, preshape):
        """The approach from X_OH (:func:`drake_grasp.grasping.approach.approach`)."""
        return _approach(self, X_OH, self.hand.check_preshape(np.atleast_1d(np.asarray(preshape, dtype=float))))

    def close(self, X_OH, preshape, *, hand_pairs: bool | None = None):
        """The closing motion at X_OH (:meth:`drake_grasp.grasping.close.Closer.close`)."""
        return self.closer.close(np.asarray(X_OH, dtype=float),
                                 np.atleast_1d(np.asarray(preshape, dtype=float)), hand_pairs=hand_pairs)

    # ------------------------------------------------------------------ evaluation
    def _evaluate(self, X_OH, joints, preshape, contacts, stops, touched, env_contact) -> SimulatedGrasp:
        q_lp, fc = math.inf, False
        if len(contacts) >= 3:
            points = np.array([c.p_OC for c in contacts])
            normals = np.array([c.n_OC for c in contacts])
            q_lp, fc = self._force_closure(points, normals)
        preshape = np.array(preshape, dtype=float)
        joints = dict(zip(self._joint_names, np.asarray(joints, dtype=float).tolist()))
        return SimulatedGrasp(np.array(X_OH, dtype=float), joints, preshape, tuple(contacts), float(q_lp),
                              bool(fc), dict(stops), tuple(touched), bool(env_contact), self._preshape_names,
                              self._open_joint_dict(preshape), None, self.hand.desc)

    def _open_joint_dict(self, preshape: np.ndarray) -> dict[str, float]:
        """{joint name: position} of the open hand at ``preshape`` (clipped to its bounds), a
        fresh dict per grasp; the back-off loop asks for one preshape many times: computed once."""
        key = preshape.tobytes()
        if key != self._open_key:
            hand = self.hand
            q = hand.open_joints(np.clip(preshape, hand.preshape_lower, hand.preshape_upper), checked=True)
            self._open_key, self._open_dict = key, dict(zip(self._joint_names, q.tolist()))
        return dict(self._open_dict)

    def _force_closure(self, points, normals) -> tuple[float, bool]:
        """(Q_LP, FC) of Algorithm 1; a solver failure on one grasp does not end the search.

        Interior-point codes occasionally end with a numerical status (neither optimal nor
        infeasible) on a badly scaled LP. The grasp is then tested again with the other solver
        (Clp's simplex, or Clarabel after Clp); if that fails too it counts as not FC, is counted
        in ``solver_failures`` and logged once.
        """
        cfg = self.config
        for solver in (cfg.solver, "clp" if cfg.solver != "clp" else "clarabel"):
            try:
                result = force_closure(points, normals, cfg.mu, cfg.edges, reduction_point=0,
                                       radius=self.radius, solver=solver, validate=False)
            except SolverError as error:
                last = error
                continue
            return result.q_lp, result.force_closure
        self.solver_failures += 1
        if self.solver_failures == 1:
            log.warning("FC LP failed with both solvers on a grasp (%s); counted as not FC", last)
        return math.inf, False

    def evaluate_posture(self, X_OH, joints) -> SimulatedGrasp:
        """Contacts and FC test of the hand placed exactly at (X_OH, joints); nothing moves.

        Args:
            X_OH: (4, 4) or RigidTransform, palm frame pose in O [m].
            joints: (n,) joint vector or {joint name: position} (others: open hand).

        Returns:
            A :class:`~drake_grasp.grasping.types.SimulatedGrasp` (evaluated whenever n ≥ 3,
            also when ``environment_contact``); ``stops`` is empty.
        """
        X = as_matrix(X_OH)
        q = self.hand.check_joints(joints.joints if hasattr(joints, "joints") else joints)
        self.scene.set_configuration(X, q)
        self.engine.use(self.query_all)
        pairs, env_contact = self.engine.all_pairs_within(self.config.contact_tolerance)
        contacts = self.read_contacts(pairs, self.query_all)
        return self._evaluate(X, q, self.hand.preshape_of(q), contacts, {}, (), env_contact)

    def run(self, x_sp) -> SimulationOutcome:
        """Algorithm 2 for one starting posture x_sp (module docstring).

        Returns:
            A :class:`~drake_grasp.grasping.types.SimulationOutcome` with every evaluated grasp.
        """
        cfg = self.config
        X_start, preshape = self.start_pose(x_sp)
        app = self.approach(X_start, preshape)
        if app.missed:
            return SimulationOutcome((), 0, 0, False, missed=True)
        X = app.X_OH.copy()
        o, z = X[:3, 3].copy(), X[:3, :3] @ self.approach_axis
        closed_hands, collided, closings = [], False, 0
        driven = self.driven_links
        for k in range(cfg.max_backoffs + 1):
            back = k * cfg.d_back
            if back > app.travel:
                break  # back at the start of the approach
            X[:3, 3] = o - back * z
            closed = self.close(X, preshape)
            closings += 1
            contacts = closed.contacts
            if closed.environment_contact:
                collided = True
            elif len(contacts) >= 3:
                closed_hands.append((X.copy(), closed))
            if cfg.loop == "paper":
                if len(contacts) < 3:
                    break
            elif not any(c.link in driven for c in contacts):
                break
        # The FC tests after the loop, one after the other: the loop needs only the contact
        # counts, and a test run between two closings costs more than in a row (the closing
        # evicts the solver's data from the CPU caches: 216-225 against 160-185 µs per test
        # in a cube plan, side by side).
        grasps = [self._evaluate(X_k, closed.joints, preshape, closed.contacts, closed.stops,
                                 closed.touched, False) for X_k, closed in closed_hands]
        fc = sum(grasp.force_closure for grasp in grasps)
        return SimulationOutcome(tuple(grasps), len(grasps), fc, collided, missed=False, closings=closings)
