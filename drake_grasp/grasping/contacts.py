"""Hand–object contacts from signed-distance pairs: witness point, inward normal, projection.

One contact per (link, object piece) pair within ``contact_tolerance``; contacts of one link
closer than ``merge_distance`` to each other (overlapping convex pieces of a non-convex
object) are merged, keeping the closest pair. The normal at a witness point interior to one
face (or to coplanar faces) of the piece is that face's normal; at an edge or vertex of the
piece it is SceneGraph's witness direction (at zero distance, where that direction is
undefined, the mean of the piece's faces there).

A non-convex object is simulated with its convex pieces, whose hulls deviate from the true
surface by up to ~1-2 mm and 30° in normal (CoACD); with ``project`` each contact is moved to
the nearest point of the true mesh within :data:`PROJECTION_RADIUS` and takes the mesh's
normal there (the mean over the faces sharing that point). Candidate triangles come from a
uniform grid over their boxes; the closest points are Ericson's (the arithmetic of
``trimesh.triangles.closest_point``).

**Order** (deterministic): by link in the hand's link order (palm first), then by the
point's x, y, z. The first contact is the FC test's reduction point c_1.

**Cost.** A closing has a handful of pairs and a plan has thousands of closings. The reader
reads SceneGraph's pairs in Python (the pybind11 accessors, ~2.5 µs a pair, most of a warm read)
and hands their witness points and directions to one compiled call
(:func:`drake_grasp.grasping.projection.read_kernel`: projection, piece normals, merge and
order), whose arithmetic is the numpy code's it replaced, bit for bit
(benchmarks/contact_reading.py compares the contacts of recorded closings with the older code's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_grasp.errors import InputError
from drake_grasp.grasping.projection import MeshTables, PieceTables, project_points, read_kernel

__all__ = ["Contact", "ContactReader", "PROJECTION_RADIUS"]

#: [m] contacts on a piece are projected onto mesh faces at most this far away.
PROJECTION_RADIUS = 0.005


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
    distance: float


def _contact(p_OC, n_OC, link, distance) -> Contact:
    """Contact(p_OC, n_OC, link, distance) without the frozen dataclass's __init__ (its four
    object.__setattr__ calls: ~1.4 µs a contact against ~0.6)."""
    c = _new(Contact)
    c.__dict__.update(p_OC=p_OC, n_OC=n_OC, link=link, distance=distance)
    return c


_new = object.__new__


class ContactReader:
    """Contacts of one scene (module docstring).

    Args:
        scene: the GraspScene.
        link_of: hand GeometryId -> link index (in ``scene.hand.link_names``).
        contact_tolerance: pairs closer than this are contacts [m].
        merge_distance: contacts of one link closer than this are merged [m].
        project: project onto the true mesh (only used for non-convex objects).
    """

    def __init__(self, scene, link_of: dict, *, contact_tolerance: float, merge_distance: float,
                 project: bool):
        self.scene = scene
        self.link_names = tuple(scene.hand.link_names)
        # keyed by GeometryId.get_value(): an int hashes and compares without calling into Drake
        self._link_of = {gid.get_value(): k for gid, k in link_of.items()}
        self._piece_of = {gid.get_value(): k for gid, k in scene.piece_of.items()}
        self.tol, self.merge = float(contact_tolerance), float(merge_distance)
        obj = scene.obj
        self.project = bool(project and not getattr(obj, "is_convex", False))
        if self.project:
            mesh = MeshTables(obj.mesh.triangles, obj.mesh.face_normals, PROJECTION_RADIUS)
        else:
            mesh = MeshTables(np.zeros((0, 3, 3)), np.zeros((0, 3)), PROJECTION_RADIUS)
        self._mesh = (mesh.tri, mesh.grid, mesh.index)
        pieces = PieceTables(scene.piece_planes)
        self._tables = (float(self.merge ** 2), *self._mesh, pieces.planes, pieces.index, pieces.table)
        # compiled (or loaded from numba's cache) now, at setup, not in a search's first closing
        read_kernel(np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros(0), np.empty((0, 3)), *self._tables)

    def read(self, pairs) -> tuple[Contact, ...]:
        """The contacts of SignedDistancePairs (hand–object; others are ignored)."""
        tol, piece_of, link_of = self.tol, self._piece_of, self._link_of
        links, dists, ints, vectors = [], [], [], []
        for pair in pairs:
            dist = pair.distance
            if dist > tol:
                continue
            id_B = pair.id_B.get_value()
            piece = piece_of.get(id_B)
            if piece is not None:  # the object is B (the distance engine asks hand first)
                k, p_OC, flip = link_of.get(pair.id_A.get_value()), pair.p_BCb, 1
            else:  # SceneGraph's order is not promised: the object is A, or neither
                id_A = pair.id_A.get_value()
                piece = piece_of.get(id_A)
                if piece is None:
                    continue
                k, p_OC, flip = link_of.get(id_B), pair.p_ACa, 0
            if k is None:
                continue
            links.append(k)
            dists.append(dist)
            ints += (k, piece, flip)
            vectors += (p_OC, pair.nhat_BA_W)  # the direction is needed only at a piece's edges
        if not links:
            return ()
        n = len(links)
        qn = np.empty((2 * n, 3))  # the points, then the normals
        kept = read_kernel(np.array(vectors, dtype=float), np.array(ints, dtype=np.int64),
                           np.array(dists, dtype=float), qn, *self._tables).tolist()
        names = self.link_names
        return tuple(_contact(qn[i], qn[n + i], names[links[i]], dists[i]) for i in kept)

    def on_mesh(self, p: np.ndarray):
        """Nearest point of the true mesh to p within PROJECTION_RADIUS and its inward normal,
        or (None, None)."""
        q, n, found = self.on_mesh_batch(np.asarray(p, dtype=float).reshape(1, 3))
        return (q[0], n[0]) if found[0] else (None, None)

    def on_mesh_batch(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest points of the true mesh to (n, 3) points within PROJECTION_RADIUS and the
        inward normals there (the mean of the faces sharing the nearest point).

        Returns:
            (q (n, 3), normals (n, 3), found (n,) bool); rows that are not ``found`` (no face
            within PROJECTION_RADIUS) hold NaN.
        """
        if not self.project:
            raise InputError("on_mesh: this reader does not project (a convex object, or project=False); "
                             "its contacts are already on the object's surface")
        points = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
        return project_points(points, *self._mesh)
