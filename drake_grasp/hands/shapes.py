"""Collision shapes of a hand as point sets: the numbers every conservative bound is built on.

A shape S is summarized by a finite point set P (in the shape's frame G) and a padding radius
ρ such that S ⊆ conv(P) ⊕ ball(ρ): a box by its 8 corners, a cylinder by the 8 corners of its
bounding box, a capsule by the two centres of its caps padded by its radius, a sphere by its
centre padded by its radius, a convex or mesh shape by the vertices of its convex hull
(Drake's proximity queries use that hull too). Every quantity the simulation bounds is a
convex function of the point (distance from a joint axis, distance from the palm origin,
displacement under a rotation), so its maximum over S is at most its maximum over P plus ρ.

A ``Mesh`` that is not convex is simulated as its convex hull (SceneGraph's signed distance
does the same); :func:`shape_points` says so once per file with a warning.
"""

from __future__ import annotations

import logging
import math
from typing import NamedTuple

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

from drake_grasp.errors import InputError

__all__ = ["ShapePoints", "shape_points", "bounding_sphere", "SUPPORTED_SHAPES"]

log = logging.getLogger("drake_grasp")

SUPPORTED_SHAPES = ("Box", "Cylinder", "Capsule", "Sphere", "Ellipsoid", "Convex", "Mesh")
_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
_warned: set[str] = set()


class ShapePoints(NamedTuple):
    """S ⊆ conv(points) ⊕ ball(pad), in the shape's frame G.

    Attributes:
        points: (k, 3) [m].
        pad: [m] ≥ 0.
    """

    points: np.ndarray
    pad: float


def _hull_vertices(shape) -> np.ndarray:
    hull = shape.GetConvexHull()
    v = np.array([hull.vertex(i) for i in range(hull.num_vertices())], dtype=float)
    return v.reshape(-1, 3)


def _mesh_is_convex(shape) -> bool:
    """Whether a Mesh file's own volume fills its hull (within 1 %); True if unreadable."""
    source = shape.source()
    if not source.is_path():
        return True
    try:
        import trimesh

        mesh = trimesh.load(str(source.path()), force="mesh")
        if not mesh.is_watertight or mesh.volume <= 0:
            return bool(mesh.is_convex)
        return float(mesh.volume) >= 0.99 * float(mesh.convex_hull.volume)
    except Exception:  # unreadable for trimesh: Drake read it, nothing more to say
        return True


def shape_points(shape, *, where: str = "") -> ShapePoints:
    """The point set and padding of a SceneGraph shape (module docstring).

    Args:
        shape: a pydrake.geometry shape.
        where: what owns it (e.g. the link name), for the messages.

    Raises:
        InputError: a shape the simulation cannot bound (e.g. HalfSpace, MeshcatCone).
    """
    if isinstance(shape, Box):
        return ShapePoints(_CORNERS * (0.5 * np.array([shape.width(), shape.depth(), shape.height()])), 0.0)
    if isinstance(shape, Cylinder):
        r = shape.radius()
        return ShapePoints(_CORNERS * np.array([r, r, 0.5 * shape.length()]), 0.0)
    if isinstance(shape, Capsule):
        half = 0.5 * shape.length()
        return ShapePoints(np.array([[0.0, 0.0, -half], [0.0, 0.0, half]]), shape.radius())
    if isinstance(shape, Sphere):
        return ShapePoints(np.zeros((1, 3)), shape.radius())
    if isinstance(shape, Ellipsoid):
        return ShapePoints(_CORNERS * np.array([shape.a(), shape.b(), shape.c()]), 0.0)
    if isinstance(shape, (Convex, Mesh)):
        points = _hull_vertices(shape)
        if isinstance(shape, Mesh):
            key = str(shape.source().path()) if shape.source().is_path() else where
            if key not in _warned and not _mesh_is_convex(shape):
                _warned.add(key)
                log.warning("%s: collision mesh %s is not convex; it is simulated as its convex hull",
                            where or "hand", key)
        return ShapePoints(points, 0.0)
    raise InputError(f"{where or 'hand'}: collision shape {type(shape).__name__} is not supported; "
                     f"use one of {', '.join(SUPPORTED_SHAPES)} in the URDF")


def bounding_sphere(shape, *, where: str = "") -> tuple[np.ndarray, float]:
    """A ball containing the shape: (centre (3,) in G, radius) [m], centred on its points' box."""
    pts, pad = shape_points(shape, where=where)
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = float(np.linalg.norm(pts - centre, axis=1).max()) + pad
    if isinstance(shape, Sphere):  # exact
        return np.zeros(3), shape.radius()
    if isinstance(shape, Cylinder):
        return np.zeros(3), math.hypot(shape.radius(), 0.5 * shape.length())
    return centre, radius
