"""The shake rig: a discrete SAP MultibodyPlant in which a planned grasp is squeezed and loaded.

Set-up (the full definition is ``docs/validate.md``):

* The world frame W is the palm frame H of the planned grasp: the hand's palm body is welded
  so that H coincides with W (the hand is fixed in space and gravity-compensated; plant
  gravity is off in every protocol). The object is a free body whose frame is the object's
  centre-of-mass frame O, starting at ``X_WO = X_HO = X_OH⁻¹`` at rest. Because only the
  object's start pose depends on the grasp, one rig serves every candidate grasp of an object.
* Collision geometry: the hand's URDF collision shapes and the object's convex pieces
  (``GraspObject.pieces``, as ``Convex`` shapes). Point contact, discrete step
  ``protocol.time_step``, SAP solver with the lagged contact approximation. Every geometry gets
  the same proximity properties (μ, stiffness, Hunt–Crossley dissipation), so the effective μ is
  the protocol's. Hand–hand contact is on, except between parent and child links (Drake's
  default), bodies welded together, and the pairs the hand YAML excludes.
* Drives: every movable hand joint gets a PD-controlled ``JointActuator`` (kept if the URDF
  declares one) with its URDF ``<limit effort>``; ``kp = effort / squeeze``, ``kd = kp ·
  damping_time``; Drake clamps the PD torque to the effort limit. Targets: closing joints (and
  the joints coupled to them) go ``squeeze`` past their planned position along their closing
  direction, in a linear ramp; every other joint holds its planned position.
* Load: an ``ExternallyAppliedSpatialForce`` ``mass · acceleration · d`` at the object's centre
  of mass, d a unit axis of W (= the axes of O at the start, i.e. of the mesh file).
"""

from __future__ import annotations

import logging
import math
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import (AddContactMaterial, CollisionFilterDeclaration, Convex, GeometrySet,
                              InMemoryMesh, Mesh, ProximityProperties, RoleAssign)
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (AddMultibodyPlant, CoulombFriction,
                                     ExternallyAppliedSpatialForce, MultibodyPlantConfig)
from pydrake.multibody.tree import PdControllerGains, RotationalInertia, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_grasp.errors import InputError
from drake_grasp.validate.protocols import AXES, Protocol
from drake_grasp.validate.result import DirectionResult, ValidationResult

log = logging.getLogger("drake_grasp")

__all__ = ["ShakeRig", "PlannedGrasp", "closing_directions", "effort_limits", "object_inertia"]

_OBJECT_RGBA = (0.85, 0.55, 0.25, 1.0)
_HOLD_FOREVER = 1.0e6  # [s] the squeeze target's last knot: constant after the ramp


@dataclass(frozen=True)
class PlannedGrasp:
    """What the planner hands over: the palm pose and every hand joint's position.

    Attributes:
        X_OH: (4, 4) pose of the palm frame H (``desc.palm.frame``) in the object's
            centre-of-mass frame O [m].
        joints: joint name -> planned position [rad or m], for every movable hand joint.
    """

    X_OH: np.ndarray
    joints: Mapping[str, float]


def closing_directions(desc) -> dict[str, float]:
    """+1 / -1 for every joint that closes (closing joints and joints coupled to them), 0 else.

    A closing joint's direction is sign(closed - open); a coupled joint's is the sign of
    ``ratio`` times its leader's (for a breakaway follower: sign(closed - its coupled value at
    the leader's open position), which is the same for a well-formed YAML).
    """
    out = {j: 0.0 for j in desc.joint_names}
    lead = {c.joint: c.direction for c in desc.closing}
    out.update(lead)
    for c in desc.couplings:
        if c.breakaway and math.isfinite(c.closed):
            start = c.ratio * desc.closing_spec(c.follows).open + c.offset
            sign = math.copysign(1.0, c.closed - start) if c.closed != start else 0.0
        else:
            sign = math.copysign(1.0, c.ratio) * lead[c.follows] if c.ratio != 0 else 0.0
        out[c.joint] = sign
    return out


def effort_limits(urdf, joint_names) -> dict[str, float]:
    """The ``<limit effort>`` of each named joint in the URDF [N·m or N].

    Raises:
        InputError: a joint without a positive, finite effort limit (the drives need one).
    """
    root = ET.parse(str(urdf)).getroot()
    found = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("effort") is not None:
            try:
                found[joint.get("name")] = float(limit.get("effort"))
            except ValueError:
                pass
    out = {}
    for name in joint_names:
        value = found.get(name)
        if value is None or not math.isfinite(value) or value <= 0:
            raise InputError(f"{urdf}: joint {name!r} has no positive <limit effort=...>; the "
                             "physics check drives every joint with its effort limit, add one")
        out[name] = value
    return out


def object_inertia(obj, *, mass: float | None, density: float) -> SpatialInertia:
    """The object's spatial inertia about its centre of mass (the origin of O).

    From the mesh when it is watertight, else from the union of its convex pieces (each
    watertight; overlaps counted twice). With ``mass`` given the inertia is scaled to it.
    """
    import trimesh

    body = obj.mesh if obj.is_watertight else trimesh.util.concatenate(list(obj.pieces))
    volume = float(abs(body.volume))
    if not (volume > 0 and math.isfinite(volume)):
        raise InputError(f"object {obj.name!r} has no volume; the physics check needs a closed mesh")
    unit = np.asarray(body.moment_inertia, dtype=float) / max(float(body.mass), 1e-300) * volume
    # ``unit`` is the inertia at density 1 about the mesh's centre of mass (≈ the origin of O).
    m = float(mass) if mass is not None else density * volume
    I = unit * (m / volume)
    I = 0.5 * (I + I.T)
    return SpatialInertia.MakeFromCentralInertia(
        m, np.zeros(3), RotationalInertia(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))


def _proximity(protocol: Protocol, mu: float) -> ProximityProperties:
    props = ProximityProperties()
    AddContactMaterial(dissipation=protocol.contact_dissipation,
                       point_stiffness=protocol.contact_stiffness,
                       friction=CoulombFriction(mu, mu), properties=props)
    return props


def _obj_text(mesh) -> str:
    v = np.asarray(mesh.vertices, dtype=float)
    f = np.asarray(mesh.faces, dtype=np.int64) + 1
    return ("".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in v)
            + "".join(f"f {a} {b} {c}\n" for a, b, c in f))


def _angle(R: np.ndarray) -> float:
    """The rotation angle of a 3×3 rotation matrix [rad], in [0, π]."""
    c = (np.trace(R) - 1.0) / 2.0
    return float(math.acos(min(1.0, max(-1.0, c))))


class ShakeRig:
    """One plant for one (hand, object, protocol, μ): runs the protocol on planned grasps.

    Args:
        desc: the hand's HandDescription (``drake_grasp.hands.description``).
        obj: the GraspObject (mesh and convex pieces in O).
        protocol: the protocol; its ``mu`` must be set (resolve None before).
        meshcat: a pydrake Meshcat to draw the shake in (optional; costs time).

    Attributes:
        mass: the object's mass [kg].
        plant, diagram, simulator, context: the Drake systems.
    """

    def __init__(self, desc, obj, protocol: Protocol, *, meshcat=None):
        protocol.validate()
        if protocol.mu is None:
            raise InputError("the protocol's mu is unset; pass the planned μ (--mu)")
        self.desc, self.obj, self.protocol = desc, obj, protocol
        mu = float(protocol.mu)
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(time_step=protocol.time_step, contact_model="point",
                                      discrete_contact_approximation="lagged")
        plant, scene_graph = AddMultibodyPlant(config, builder)
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
        hand = Parser(plant).AddModels(str(desc.urdf))[0]
        self.hand_instance = hand
        palm = plant.GetBodyByName(desc.palm.body, hand)
        X_BH = plant.GetFrameByName(desc.palm.frame, hand).GetFixedPoseInBodyFrame()
        plant.WeldFrames(plant.world_frame(), palm.body_frame(), X_BH.inverse())

        inertia = object_inertia(obj, mass=protocol.mass, density=protocol.density)
        self.mass = float(inertia.get_mass())
        instance = plant.AddModelInstance("object")
        self.body = plant.AddRigidBody("object", instance, inertia)
        props = _proximity(protocol, mu)
        for k, piece in enumerate(obj.pieces):
            vertices = np.asarray(piece.vertices, dtype=float)
            plant.RegisterCollisionGeometry(self.body, RigidTransform(),
                                            Convex(vertices.T.copy(), f"piece{k}"), f"piece{k}",
                                            props)
        if meshcat is not None:
            shape = Mesh(InMemoryMesh(mesh_file=MemoryFile(_obj_text(obj.mesh), ".obj", "object")))
            plant.RegisterVisualGeometry(self.body, RigidTransform(), shape, "object_visual",
                                         np.array(_OBJECT_RGBA))

        # The same contact material on every hand geometry.
        source = plant.get_source_id()
        hand_bodies = [plant.get_body(b) for b in plant.GetBodyIndices(hand)]
        link_geometries = {}
        for b in hand_bodies:
            ids = plant.GetCollisionGeometriesForBody(b)
            link_geometries[b.name()] = ids
            for gid in ids:
                scene_graph.AssignRole(source, gid, props, RoleAssign.kReplace)
        pairs = getattr(desc, "self_collision_exclude", ())
        declaration = CollisionFilterDeclaration()
        for a, b in pairs:
            declaration.ExcludeBetween(GeometrySet(list(link_geometries.get(a, []))),
                                       GeometrySet(list(link_geometries.get(b, []))))
        scene_graph.collision_filter_manager().Apply(declaration)

        # One PD drive per movable joint.
        self.effort = {j: protocol.effort_scale * e
                       for j, e in effort_limits(desc.urdf, desc.joint_names).items()}
        self.direction = closing_directions(desc)
        existing = {plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(i)
                    for i in plant.GetJointActuatorIndices(hand)}
        self.squeeze = {}
        for name in desc.joint_names:
            joint = plant.GetJointByName(name, hand)
            actuator = existing.get(name)
            if actuator is None:
                actuator = plant.AddJointActuator(f"{name}_drive", joint, self.effort[name])
            else:
                actuator.set_effort_limit(self.effort[name])
            delta = (protocol.squeeze_prismatic if desc.joint_type(name) == "prismatic"
                     else protocol.squeeze_revolute)
            self.squeeze[name] = delta
            kp = self.effort[name] / delta
            actuator.set_controller_gains(PdControllerGains(p=kp, d=kp * protocol.damping_time))
        plant.Finalize()

        # Desired states in actuator order (the order of the desired-state input port).
        self.actuated = [plant.get_joint_actuator(i).joint()
                         for i in plant.GetJointActuatorIndices(hand)]
        n = len(self.actuated)
        self.source = builder.AddSystem(TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.zeros((2 * n, 2)))))
        builder.Connect(self.source.get_output_port(), plant.get_desired_state_input_port(hand))
        if meshcat is not None:
            from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

            self.visualizer = MeshcatVisualizer.AddToBuilder(
                builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
        else:
            self.visualizer = None
        self.meshcat = meshcat
        self.plant, self.scene_graph = plant, scene_graph
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.sg_context = scene_graph.GetMyContextFromRoot(self.context)
        plant.get_actuation_input_port(hand).FixValue(self.plant_context, np.zeros(n))
        self.force_port = plant.get_applied_spatial_force_input_port()
        self.hand_bodies = {b.index() for b in hand_bodies}
        self.object_geometries = set(plant.GetCollisionGeometriesForBody(self.body))
        self.hand_geometries = {g for ids in link_geometries.values() for g in ids}
        self._set_force(np.zeros(3))

    # ------------------------------------------------------------------ state
    def _set_force(self, f_W: np.ndarray) -> None:
        force = ExternallyAppliedSpatialForce()
        force.body_index = self.body.index()
        force.p_BoBq_B = np.zeros(3)
        force.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(f_W, dtype=float))
        self.force_port.FixValue(self.plant_context, [force])

    def _targets(self, joints: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        q0 = np.array([float(joints[j.name()]) for j in self.actuated])
        step = np.array([self.direction[j.name()] * self.squeeze[j.name()] for j in self.actuated])
        return q0, q0 + step

    def set_grasp(self, grasp: PlannedGrasp) -> None:
        """Puts the plant in the planned state (hand joints, object at X_OH⁻¹, at rest, t = 0)."""
        plant, ctx = self.plant, self.plant_context
        missing = [j for j in self.desc.joint_names if j not in grasp.joints]
        if missing:
            raise InputError(f"the grasp gives no position for hand joints {missing}")
        self.context.SetTime(0.0)
        q = plant.GetPositions(ctx).copy()
        for name in self.desc.joint_names:
            joint = plant.GetJointByName(name, self.hand_instance)
            q[joint.position_start()] = float(grasp.joints[name])
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, np.zeros(plant.num_velocities()))
        X_OH = np.asarray(grasp.X_OH, dtype=float)
        plant.SetFreeBodyPose(ctx, self.body, RigidTransform(X_OH).inverse())
        q0, q1 = self._targets(grasp.joints)
        ramp = self.protocol.squeeze_ramp
        knots = np.column_stack([np.concatenate([q0, 0 * q0]), np.concatenate([q1, 0 * q1]),
                                 np.concatenate([q1, 0 * q1])])
        self.source.UpdateTrajectory(
            PiecewisePolynomial.FirstOrderHold([0.0, ramp, _HOLD_FOREVER], knots))
        self._set_force(np.zeros(3))

    def object_pose(self) -> RigidTransform:
        """X_WO now."""
        return self.plant.EvalBodyPoseInWorld(self.plant_context, self.body)

    def penetration(self) -> float:
        """The deepest hand–object penetration now [m] (0 when none)."""
        query = self.scene_graph.get_query_output_port().Eval(self.sg_context)
        deepest = 0.0
        for pair in query.ComputePointPairPenetration():
            ids = {pair.id_A, pair.id_B}
            if ids & self.object_geometries and ids & self.hand_geometries:
                deepest = max(deepest, float(pair.depth))
        return deepest

    def contact_links(self) -> int:
        """Hand links touching the object now (from the plant's contact results)."""
        results = self.plant.get_contact_results_output_port().Eval(self.plant_context)
        links = set()
        body = self.body.index()
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = info.bodyA_index(), info.bodyB_index()
            if a == body and b in self.hand_bodies:
                links.add(b)
            elif b == body and a in self.hand_bodies:
                links.add(a)
        return len(links)

    def _measure(self, X_WO0: RigidTransform) -> tuple[float, float]:
        X = self.object_pose()
        displacement = float(np.linalg.norm(X.translation() - X_WO0.translation()))
        R = X_WO0.rotation().matrix().T @ X.rotation().matrix()
        return displacement, _angle(R)

    # ------------------------------------------------------------------ running
    def run(self, grasp: PlannedGrasp, *, record: bool = False) -> ValidationResult:
        """Runs the protocol on one planned grasp (see the module docstring and docs/validate.md).

        Args:
            grasp: the planned palm pose and joint positions.
            record: with a Meshcat, also record a replay of the shake: a second run in which
                the reset directions follow each other in time (the verdict is the first run's,
                where every reset direction restarts at the same instant, exactly).
        """
        result = self._simulate(grasp, replay=False)
        if record and self.visualizer is not None and result.squeeze is not None:
            p_WO = np.linalg.inv(np.asarray(grasp.X_OH, dtype=float))[:3, 3]
            target, reach = 0.5 * p_WO, float(self.obj.radius) + 0.06
            self.meshcat.SetCameraPose(target + 2.2 * reach * np.array([0.55, -0.7, 0.45]),
                                       target)
            self.meshcat.SetProperty("/Grid", "visible", False)
            self.meshcat.SetProperty("/Axes", "visible", False)
            self.visualizer.DeleteRecording()
            self.visualizer.StartRecording()
            try:
                self._simulate(grasp, replay=True)
            finally:
                self.visualizer.StopRecording()
                self.visualizer.PublishRecording()
        return result

    def _simulate(self, grasp: PlannedGrasp, *, replay: bool) -> ValidationResult:
        protocol, start, cpu = self.protocol, time.perf_counter(), time.process_time()
        self.set_grasp(grasp)
        X_WO0 = self.object_pose()
        depth = self.penetration()
        labels = protocol.directions
        common = dict(protocol=protocol, mass=self.mass, initial_penetration=depth,
                      hand=self.desc.name, object=self.obj.name)
        limit = protocol.max_initial_penetration
        if limit is not None and depth > limit:
            directions = tuple(DirectionResult(d, 0.0, 0.0, self.contact_links(), False)
                               for d in labels)
            return ValidationResult(directions=directions, squeeze=None,
                                    reason=f"initial penetration {depth * 1000:.1f} mm > "
                                           f"{limit * 1000:.1f} mm",
                                    time_s=time.perf_counter() - start,
                                    cpu_s=time.process_time() - cpu, **common)
        results, squeeze, reason = [], None, None
        checks = int(round(protocol.load_duration / protocol.check_interval))
        try:
            self.simulator.Initialize()
            self.simulator.AdvanceTo(protocol.squeeze_time)
            disp, rot = self._measure(X_WO0)
            squeeze = DirectionResult("squeeze", disp, rot, self.contact_links(),
                                      protocol.passes(disp, rot))
            saved = self.context.Clone()
            for label in labels:
                if protocol.reset:  # every direction starts from the same state and instant
                    clock = self.context.get_time()
                    self.context.SetTimeStateAndParametersFrom(saved)
                    if replay:
                        self.context.SetTime(clock)
                    self.simulator.Initialize()
                t0 = self.context.get_time()
                self._set_force(self.mass * protocol.acceleration * np.asarray(AXES[label]))
                worst_d = worst_r = 0.0
                ok = True
                for i in range(1, checks + 1):
                    self.simulator.AdvanceTo(t0 + min(i * protocol.check_interval,
                                                      protocol.load_duration))
                    disp, rot = self._measure(X_WO0)
                    worst_d, worst_r = max(worst_d, disp), max(worst_r, rot)
                    if not protocol.passes(disp, rot):
                        ok = False
                        if protocol.reset and not replay:
                            break
                results.append(DirectionResult(label, worst_d, worst_r, self.contact_links(), ok))
        except RuntimeError as exc:  # a solver failure: the grasp is not shown to hold
            log.warning("physics check failed to simulate (%s); counting it as not holding", exc)
            results += [DirectionResult(d, math.inf, math.inf, 0, False)
                        for d in labels[len(results):]]
            reason = f"simulation failed: {str(exc).splitlines()[0]}"
        finally:
            self._set_force(np.zeros(3))
        return ValidationResult(directions=tuple(results), squeeze=squeeze, reason=reason,
                                time_s=time.perf_counter() - start,
                                cpu_s=time.process_time() - cpu, **common)
