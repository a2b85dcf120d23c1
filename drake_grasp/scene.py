"""The grasp scene: one MultibodyPlant + SceneGraph with a floating hand, the object and obstacles.

The object frame O is the world frame: the object's convex pieces and the environment's are
anchored to the world body with the identity pose, so every point and normal a query returns is
already in O. The hand's palm is a free body whose pose is X_OH. The diagram is built once;
:meth:`GraspScene.set_configuration` writes positions into the one plant context and the
distance/collision queries read the one QueryObject (SceneGraph updates poses lazily).

The hand is any described hand (:mod:`drake_grasp.hands`, default ``"barrett"``), added by
:class:`~drake_grasp.hands.model.HandModel`. Filtered pairs: hand-hand (the links overlap at
the joints by design; the closing motion checks the pairs that matter itself, with
single-pair queries, which ignore filters), object-object (pieces of a decomposition touch)
and object-environment. Only proximity roles (no hydroelastic properties) are assigned.

Geometry. Every object piece is a ``Convex`` built in memory from the piece's vertices;
SceneGraph's signed distance to a Convex uses the piece's convex hull (exact for the pieces of a
convex decomposition). On a union of pieces, a query reports the witness point on each piece
within range; the closest point of the union is that of the nearest piece.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import (
    Box,
    Capsule,
    CollisionFilterDeclaration,
    Convex,
    Cylinder,
    GeometrySet,
    InMemoryMesh,
    Mesh,
    QueryObject,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.systems.framework import DiagramBuilder

from drake_grasp.errors import InputError
from drake_grasp.hands.model import HandModel
from drake_grasp.hands.shapes import bounding_sphere

log = logging.getLogger("drake_grasp")

OBJECT_RGBA = np.array([0.85, 0.55, 0.25, 1.0])
ENVIRONMENT_RGBA = np.array([0.55, 0.58, 0.62, 1.0])


class ObjectDistance(NamedTuple):
    """The signed distance between one hand geometry and one convex piece of the object.

    Attributes:
        link_name: the hand link ("palm", "finger2_distal", ...).
        distance: signed distance [m]; negative is penetration depth.
        p_OC: (3,) witness point C on the object's surface, in O [m].
        n_OC: (3,) unit inward normal of the object's surface at C, in O (points into the
            object; for a penetration, the direction that pushes the hand out is -n_OC).
        piece: index of the piece in ``obj.pieces``.
    """

    link_name: str
    distance: float
    p_OC: np.ndarray
    n_OC: np.ndarray
    piece: int

    @property
    def p_OL(self) -> np.ndarray:
        """(3,) witness point on the hand link's surface, in O [m]: p_OC - distance·n_OC."""
        return self.p_OC - self.distance * self.n_OC


def _check_grasp_object(obj, what: str) -> None:
    for attr in ("name", "pieces"):
        if not hasattr(obj, attr):
            raise InputError(f"{what} {obj!r} has no {attr!r}; pass a GraspObject from drake_grasp.objects.load_object")
    if len(obj.pieces) == 0:
        raise InputError(f"{what} {obj.name!r} has no convex pieces; rebuild it with drake_grasp.objects")


def face_planes(piece) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (m, 3) and offsets (m,) of a convex piece's faces: n·p <= d inside."""
    hull = piece if getattr(piece, "is_convex", False) else piece.convex_hull
    normals = np.ascontiguousarray(hull.face_normals, dtype=float)
    offsets = np.einsum("ij,ij->i", normals, np.asarray(hull.vertices)[hull.faces[:, 0]])
    return normals, offsets


def piece_spheres(pieces) -> tuple[np.ndarray, np.ndarray]:
    """Bounding spheres of meshes: centres (k, 3) (their boxes' centres) and radii (k,) [m]."""
    centres, radii = [], []
    for piece in pieces:
        v = np.asarray(piece.vertices, dtype=float)
        c = 0.5 * (v.min(axis=0) + v.max(axis=0))
        centres.append(c)
        radii.append(float(np.linalg.norm(v - c, axis=1).max()))
    return np.array(centres).reshape(-1, 3), np.array(radii)


def object_side(pair, piece_of: dict):
    """The object's side of a SignedDistancePair, whichever order SceneGraph gave it.

    Args:
        pair: a ``SignedDistancePair``; ``nhat_BA_W`` points from B into A.
        piece_of: object geometry id -> piece index.

    Returns:
        (piece, the other geometry's id, p_OC the witness point on the object, n_OC the
        object's inward normal), or None when neither geometry is an object piece.
    """
    piece = piece_of.get(pair.id_A)
    if piece is not None:
        return piece, pair.id_B, pair.p_ACa, pair.nhat_BA_W
    piece = piece_of.get(pair.id_B)
    if piece is None:
        return None
    return piece, pair.id_A, pair.p_BCb, -pair.nhat_BA_W


def _obj_text(mesh) -> str:
    v = np.asarray(mesh.vertices, dtype=float)
    f = np.asarray(mesh.faces, dtype=np.int64) + 1
    return "".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in v) + "".join(
        f"f {a} {b} {c}\n" for a, b, c in f
    )


class GraspScene:
    """A plant and SceneGraph holding a floating hand, one object and its environment.

    Args:
        obj: the grasped object (a ``drake_grasp.objects.GraspObject``): ``name``, ``mesh``
            (in O, for illustration) and ``pieces`` (convex meshes in O, for proximity).
        environment: obstacles (GraspObjects) already expressed in the object's frame O.
        hand: a shipped hand name, a hand YAML path or a HandDescription (default "barrett").

    Attributes:
        plant, scene_graph, diagram: the Drake systems (the plant is continuous, time_step 0;
            nothing is simulated).
        context, plant_context, scene_graph_context: the one diagram context and its parts.
        hand: the :class:`~drake_grasp.hands.model.HandModel`.
        kinematics: its :class:`~drake_grasp.hands.model.HandKinematics` (bounds, reach).
        object_geometry_ids: (n_pieces,) GeometryIds of the object's pieces, in piece order.
        environment_geometry_ids: GeometryIds of all environment pieces.
        link_geometry_ids: link name -> tuple of that link's collision GeometryIds.
        piece_of: object GeometryId -> piece index.
        piece_planes: per piece, its face planes (:func:`face_planes`).
        piece_centres, piece_radii: (n_pieces, 3), (n_pieces,) bounding spheres of the pieces [m].
        geometry_radius: hand GeometryId -> radius of a ball about its frame containing it [m].
        geometry_sphere: hand GeometryId -> (centre (3,) in the geometry's frame, radius) of
            a ball containing it [m].
    """

    def __init__(self, obj, environment: Sequence = (), *, hand="barrett"):
        _check_grasp_object(obj, "obj")
        environment = tuple(environment)
        for env in environment:
            _check_grasp_object(env, "environment object")
        self.obj = obj
        self.environment = environment

        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        self.hand = HandModel.add_to(plant, hand)
        world = plant.world_body()
        friction = CoulombFriction(1.0, 1.0)  # the paper's μ; unused by the queries

        def register(item, prefix: str, rgba) -> list:
            ids = []
            for k, piece in enumerate(item.pieces):
                vertices = np.asarray(piece.vertices, dtype=float)
                if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) < 4:
                    raise InputError(f"{prefix} piece {k} has {len(vertices)} vertices; a convex piece needs >= 4")
                shape = Convex(vertices.T.copy(), f"{prefix}{k}")
                ids.append(plant.RegisterCollisionGeometry(world, RigidTransform(), shape, f"{prefix}{k}", friction))
            mesh = getattr(item, "mesh", None)
            if mesh is not None and len(mesh.faces):
                shape = Mesh(InMemoryMesh(mesh_file=MemoryFile(_obj_text(mesh), ".obj", f"{prefix}visual")))
                plant.RegisterVisualGeometry(world, RigidTransform(), shape, f"{prefix}visual", rgba)
            return ids

        self.object_geometry_ids = tuple(register(obj, f"object::{obj.name}::", OBJECT_RGBA))
        env_ids = []
        for i, env in enumerate(environment):
            env_ids += register(env, f"environment{i}::{env.name}::", ENVIRONMENT_RGBA)
        self.environment_geometry_ids = tuple(env_ids)
        plant.Finalize()

        # Collision filters: within the hand, and among all anchored geometry.
        hand_bodies = [plant.get_body(b) for b in plant.GetBodyIndices(self.hand.model_instance)]
        fixed = GeometrySet(list(self.object_geometry_ids) + env_ids)
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration()
            .ExcludeWithin(plant.CollectRegisteredGeometries(hand_bodies))
            .ExcludeWithin(fixed)
        )

        self.link_geometry_ids = {
            name: tuple(plant.GetCollisionGeometriesForBody(self.hand.body(name)))
            for name in self.hand.link_names
        }
        self._link_of = {gid: name for name, ids in self.link_geometry_ids.items() for gid in ids}
        self.piece_of = {gid: k for k, gid in enumerate(self.object_geometry_ids)}
        self._env = frozenset(self.environment_geometry_ids)
        self.piece_planes = [face_planes(piece) for piece in obj.pieces]
        self.piece_centres, self.piece_radii = piece_spheres(obj.pieces)

        self.plant, self.scene_graph = plant, scene_graph
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.scene_graph_context = scene_graph.GetMyContextFromRoot(self.context)
        self._query = scene_graph.get_query_output_port().Eval(self.scene_graph_context)
        inspector = self._query.inspector()
        self.geometry_sphere = {g: bounding_sphere(inspector.GetShape(g), where=self._link_of[g])
                                for g in self._link_of}
        self.geometry_radius = {g: float(np.linalg.norm(c)) + r for g, (c, r) in self.geometry_sphere.items()}
        self.kinematics = self.hand.kinematics(inspector)
        log.debug("GraspScene: %d object pieces, %d environment pieces, %d hand geometries",
                  len(self.object_geometry_ids), len(env_ids), len(self._link_of))

    # ---- configuration -------------------------------------------------------------------
    def set_configuration(self, X_OH, joints) -> None:
        """Places the palm frame H at ``X_OH`` (RigidTransform or 4x4, [m]) in O with the hand's
        joint vector ``joints`` ((n,) in ``hand.joint_names`` order, or {name: value})."""
        self.hand.set(self.plant, self.plant_context, X_OH, joints)

    def set_positions(self, q: np.ndarray) -> None:
        """Writes the hand model instance's positions (as from :meth:`HandModel.positions`) directly."""
        self.plant.SetPositions(self.plant_context, self.hand.model_instance, q)

    def query_object(self) -> QueryObject:
        """The scene's QueryObject, evaluated once; it reflects the current configuration."""
        return self._query

    # ---- queries ---------------------------------------------------------------------------
    def hand_object_signed_distances(self, max_distance: float) -> list[ObjectDistance]:
        """Signed distances of every (hand geometry, object piece) pair closer than ``max_distance``.

        Args:
            max_distance: [m] pairs farther apart are not reported (a small value is fast).

        Returns:
            One :class:`ObjectDistance` per pair within range, in no particular order.
        """
        if not np.isfinite(max_distance) or max_distance < 0:
            raise InputError(f"max_distance={max_distance!r} must be a finite distance >= 0 [m]")
        piece_of, link_of = self.piece_of, self._link_of
        out = []
        for pair in self._query.ComputeSignedDistancePairwiseClosestPoints(max_distance):
            side = object_side(pair, piece_of)
            if side is None:
                continue
            piece, other, p_OC, n_OC = side
            link = link_of.get(other)
            if link is None:
                continue
            if n_OC[0] != n_OC[0]:  # NaN: a touching pair (distance exactly 0)
                n_OC = self.touching_normal(piece, p_OC)
            out.append(ObjectDistance(link, pair.distance, p_OC, n_OC, piece))
        return out

    def touching_normal(self, piece: int, p_OC: np.ndarray) -> np.ndarray:
        """Inward normal at a witness point of a zero-distance (touching) pair.

        SceneGraph returns a NaN normal when a Box or Cylinder touches a Convex at exactly zero
        distance; the normal of the piece's face whose plane passes closest to C replaces it.
        """
        normals, offsets = self.piece_planes[piece]
        return -normals[int(np.argmax(normals @ p_OC - offsets))]

    def link_object_distance(self, link_name: str) -> float:
        """Minimum signed distance [m] between the link ``link_name`` and the object (negative:
        penetration depth), exact over all of the link's geometries and the object's pieces.

        Pieces are visited nearest bounding sphere first; a piece whose bounding-sphere gap
        exceeds both 0 and the best distance so far cannot be closer and is skipped.
        """
        ids = self.link_geometry_ids.get(link_name)
        if ids is None:
            raise InputError(f"link_name={link_name!r} is not a hand link; use one of {self.hand.link_names}")
        query, pieces = self._query, self.object_geometry_ids
        best = math.inf
        for g in ids:
            if len(pieces) == 1:
                best = min(best, query.ComputeSignedDistancePairClosestPoints(g, pieces[0]).distance)
                continue
            centre, radius = self.geometry_sphere[g]
            c = query.GetPoseInWorld(g).multiply(centre)
            gaps = np.linalg.norm(self.piece_centres - c, axis=1) - self.piece_radii - radius
            for k in np.argsort(gaps):
                if gaps[k] > best and gaps[k] > 0.0:
                    break
                best = min(best, query.ComputeSignedDistancePairClosestPoints(g, pieces[k]).distance)
        return best

    def hand_object_collision(self) -> bool:
        """True if any hand geometry penetrates the object."""
        if not self._query.HasCollisions():
            return False
        if not self._env:
            return True
        piece_of = self.piece_of
        return any(p.id_A in piece_of or p.id_B in piece_of for p in self._query.ComputePointPairPenetration())

    def hand_in_collision_with_environment(self) -> bool:
        """True if any hand geometry penetrates an environment object (False without one)."""
        if not self._env or not self._query.HasCollisions():
            return False
        env = self._env
        return any(p.id_A in env or p.id_B in env for p in self._query.ComputePointPairPenetration())
