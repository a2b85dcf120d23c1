"""Hand–object contacts from signed-distance pairs: witness point, inward normal, projection.

One contact per (link, object piece) pair within ``contact_tolerance``; contacts of one link
closer than ``merge_distance`` to each other (overlapping convex pieces of a non-convex
object) are merged, keeping the closest pair. The normal at a witness point interior to one
face (or to coplanar faces) of the piece is that face's normal; at an edge or vertex of the
piece it is SceneGraph's witness direction.

A non-convex object is simulated with its convex pieces, whose hulls deviate from the true
surface by up to ~1-2 mm and 30° in normal (CoACD); with ``project`` each contact is moved to
the nearest point of the true mesh within :data:`PROJECTION_RADIUS` and takes the mesh's
normal there (the mean over the faces sharing that point). Candidate triangles come from a
uniform grid over their boxes; the closest points are ``trimesh.triangles.closest_point``.

**Order** (deterministic): by link in the hand's link order (palm first), then by the
point's x, y, z. The first contact is the FC test's reduction point c_1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from drake_grasp.scene import object_side

__all__ = ["Contact", "ContactReader", "PROJECTION_RADIUS"]

#: [m] contacts on a piece are projected onto mesh faces at most this far away.
PROJECTION_RADIUS = 0.005
_COPLANAR = math.cos(math.radians(1.0))  # faces closer than 1° are one face
_ON_FACE = 1e-6  # [m] a witness point this close to a face plane lies on it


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
        """Indices of the boxes that overlap the cell containing point p (empty outside)."""
        ijk = np.floor((p - self.origin) / self.cell).astype(np.int64)
        if np.any(ijk < 0) or np.any(ijk >= self.shape):
            return self._empty
        cid = int(self._linear(ijk))
        i = int(np.searchsorted(self._ids, cid))
        if i == len(self._ids) or self._ids[i] != cid:
            return self._empty
        return self._tri[self._start[i]:self._end[i]]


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
        self._link_of = link_of
        self._piece_of = scene.piece_of
        self._planes = scene.piece_planes
        self.tol, self.merge = float(contact_tolerance), float(merge_distance)
        obj = scene.obj
        self.project = bool(project and not getattr(obj, "is_convex", False))
        if self.project:
            mesh = obj.mesh
            self._tris = np.asarray(mesh.triangles, dtype=float)
            self._tri_n = np.asarray(mesh.face_normals, dtype=float)
            self._tri_off = np.einsum("ij,ij->i", self._tri_n, self._tris[:, 0])
            self._tri_lo = self._tris.min(axis=1) - PROJECTION_RADIUS
            self._tri_hi = self._tris.max(axis=1) + PROJECTION_RADIUS
            self._grid = _TriangleGrid(self._tri_lo, self._tri_hi, 2.0 * PROJECTION_RADIUS)

    def read(self, pairs) -> tuple[Contact, ...]:
        """The contacts of SignedDistancePairs (hand–object; others are ignored)."""
        raw = []
        tol, piece_of, link_of = self.tol, self._piece_of, self._link_of
        for pair in pairs:
            dist = pair.distance
            if dist > tol:
                continue
            side = object_side(pair, piece_of)
            if side is None:
                continue
            piece, other, p_OC, n_w = side
            k = link_of.get(other)
            if k is None:
                continue
            raw.append((k, dist, np.array(p_OC), piece, n_w))
        if not raw:
            return ()
        found = []
        if self.project:
            qs, ns = self.on_mesh_batch(np.array([r[2] for r in raw]))
        for i, (k, dist, p_OC, piece, n_w) in enumerate(raw):
            if self.project and qs[i] is not None:
                found.append((k, dist, qs[i], ns[i]))
            else:
                found.append((k, dist, p_OC, self.normal(piece, p_OC, n_w, dist)))
        return self._merged(found)

    def _merged(self, found: list) -> tuple[Contact, ...]:
        found.sort(key=lambda c: (c[0], c[1]))
        merged, merge2 = [], self.merge ** 2
        for c in found:
            if not any(m[0] == c[0] and float(np.sum((m[2] - c[2]) ** 2)) < merge2 for m in merged):
                merged.append(c)
        merged.sort(key=lambda c: (c[0], c[2][0], c[2][1], c[2][2]))
        names = self.link_names
        return tuple(Contact(p, n, names[k], float(dist)) for k, dist, p, n in merged)

    def normal(self, piece: int, p_OC: np.ndarray, n_witness: np.ndarray, dist: float) -> np.ndarray:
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

    def on_mesh(self, p: np.ndarray):
        """Nearest point of the true mesh to p within PROJECTION_RADIUS and its inward normal,
        or (None, None)."""
        q, n = self.on_mesh_batch(np.asarray(p, dtype=float).reshape(1, 3))
        return q[0], n[0]

    def on_mesh_batch(self, points: np.ndarray) -> tuple[list, list]:
        """(nearest points, inward normals) for (n, 3) points; None where no face lies within
        PROJECTION_RADIUS. The normal is the mean of the faces sharing the nearest point."""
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
        q = trimesh.triangles.closest_point(self._tris[tri], p)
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
