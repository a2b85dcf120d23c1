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
``trimesh.triangles.closest_point``, in fewer array operations).

**Order** (deterministic): by link in the hand's link order (palm first), then by the
point's x, y, z. The first contact is the FC test's reduction point c_1.

**Cost.** A closing has a handful of pairs and a plan has thousands of closings, so
:meth:`ContactReader.read` keeps numpy calls few: one grid look-up and one closest-point
evaluation over all of a closing's candidate triangles for the projection, one array plane test
per touched piece for the normals (plain Python for a piece of at most 32 faces, e.g. a box),
plain floats for the merge. Each contact's arithmetic is the one described above, so the
contacts do not depend on how they were batched (benchmarks/contact_reading.py checks them
bit for bit against the contact-by-contact code it replaced).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

__all__ = ["Contact", "ContactReader", "PROJECTION_RADIUS"]

#: [m] contacts on a piece are projected onto mesh faces at most this far away.
PROJECTION_RADIUS = 0.005
_COPLANAR = math.cos(math.radians(1.0))  # faces closer than 1° are one face
_ON_FACE = 1e-6  # [m] a witness point this close to a face plane lies on it
_SMALL_PIECE = 32  # faces: up to this many, a piece's plane test runs in plain Python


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
        ids, start = np.unique(cid[order], return_index=True)
        end = np.append(start[1:], len(order))
        # a closing asks for a handful of points: plain Python finds their cells
        self._cells = dict(zip(ids.tolist(), zip(start.tolist(), end.tolist())))
        self._origin, self._shape = tuple(self.origin.tolist()), tuple(int(v) for v in self.shape)
        self._empty = np.zeros(0, dtype=np.int64)

    def _linear(self, ijk: np.ndarray) -> np.ndarray:
        nx, ny = int(self.shape[0]), int(self.shape[1])
        return ijk[..., 0] + nx * (ijk[..., 1] + ny * ijk[..., 2])

    def candidates(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The boxes overlapping the cell of each of (n, 3) points: (box indices, owning point),
        point by point, each point's boxes in the grid's order (none outside the grid)."""
        (ox, oy, oz), (nx, ny, nz), cell, cells = self._origin, self._shape, self.cell, self._cells
        slices, owners, counts = [], [], []
        for k, (x, y, z) in enumerate(points.tolist()):
            i, j, m = math.floor((x - ox) / cell), math.floor((y - oy) / cell), math.floor((z - oz) / cell)
            if 0 <= i < nx and 0 <= j < ny and 0 <= m < nz:
                span = cells.get(i + nx * (j + ny * m))
                if span is not None:
                    slices.append(self._tri[span[0]:span[1]])
                    owners.append(k)
                    counts.append(span[1] - span[0])
        if not slices:
            return self._empty, self._empty
        return np.concatenate(slices), np.repeat(owners, counts)


def _triangle_pack(tris: np.ndarray) -> np.ndarray:
    """(6, 3, T) the corners a, b, c and the edges b - a, c - a, c - b of triangles (T, 3, 3) [m],
    coordinate-major: the closest-point arithmetic then runs along contiguous rows of T."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    return np.ascontiguousarray(np.stack([a, b, c, b - a, c - a, c - b]).transpose(0, 2, 1))


def _closest_on_triangles(pack: np.ndarray, pT: np.ndarray) -> np.ndarray:
    """Closest points (m, 3) of triangles ``pack`` (6, 3, m) to points ``pT`` (3, m), one by one.

    Ericson's ClosestPtPointTriangle (Real-Time Collision Detection, §5.1.5): the Voronoi
    region of p (vertex a, b, c, edge ab, ac, bc or the face) decides the formula. This is
    the arithmetic of ``trimesh.triangles.closest_point`` operation for operation (the same
    bits, tests/test_contact_reader.py; its dot products are ((x + y) + z) sums), but
    branch-free and coordinate-major: every region's point is computed for every row and one
    is chosen, in a few dozen operations on rows of m numbers. Triangles with a == b are left
    to trimesh (its special case).
    """
    m = pT.shape[1]
    P = pT[None] - pack[:3]  # p - a, p - b, p - c: (3, xyz, m)
    prod = pack[3:5, None] * P[None]  # (ab, ac) x (p - a, p - b, p - c) per coordinate
    D = ((prod[:, :, 0] + prod[:, :, 1]) + prod[:, :, 2]).reshape(6, m)  # the dot products
    # D's rows: d1 d3 d5 (ab · (p - a), (p - b), (p - c)), d2 d4 d6 (the same with ac)
    G = D[_V_TERMS].reshape(4, 3, m)
    V = G[0] * G[1] - G[2] * G[3]  # vc = d1 d4 - d3 d2, vb = d5 d2 - d1 d6, va = d3 d6 - d5 d4
    E = D[[4, 2]] - D[[1, 5]]  # d4 - d3, d5 - d6
    S = np.concatenate([D, V, E, -E[1:]])  # rows d1 d3 d5 d2 d4 d6 vc vb va d43 d56 -d56
    # the regions' tests are signs of S's rows (x - y <= 0 exactly when x <= y); the first
    # region whose three tests hold is the one
    signs = np.concatenate([S <= 0.0, S >= 0.0, np.ones((1, m), dtype=bool)])[_REGION_TESTS]
    region = (signs[0] & signs[1] & signs[2]).argmax(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):  # the regions a row is not in
        num = S[[0, 3, 9]]
        t = num / (num - S[[1, 5, 11]])  # along ab, ac, bc: d1/(d1-d3), d2/(d2-d6), d43/(d43+d56)
        on_edges = pack[[0, 0, 1]] + t[:, None] * pack[3:6]  # a + t ab, a + t ac, b + t (c - b)
        denom = 1.0 / ((V[2] + V[1]) + V[0])
        face = pack[0] + pack[3] * (V[1] * denom) + pack[4] * (V[0] * denom)
    points = np.concatenate([pack[:2], on_edges[:1], pack[2:3], on_edges[1:], face[None]])
    return points[region, :, np.arange(m)]


_V_TERMS = [0, 2, 1, 4, 3, 5, 1, 0, 2, 3, 5, 4]  # D's rows for vc, vb, va: (d1 d5 d3)(d4 d2 d6) - (d3 d1 d5)(d2 d6 d4)
# rows of the sign table (0-11: S <= 0, 12-23: S >= 0, 24: true) that each region tests, in
# order: vertex a (d1 <= 0, d2 <= 0), vertex b (d3 >= 0, d4 <= d3), edge ab (vc <= 0, d1 >= 0,
# d3 <= 0), vertex c (d6 >= 0, d5 <= d6), edge ac (vb <= 0, d2 >= 0, d6 <= 0), edge bc (va <= 0,
# d4 - d3 >= 0, d5 - d6 >= 0), the face (always)
_REGION_TESTS = np.array([[0, 13, 6, 17, 7, 8, 24],
                          [3, 9, 12, 10, 15, 21, 24],
                          [24, 24, 1, 24, 5, 22, 24]])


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
        self._planes = scene.piece_planes
        # pieces of few faces: (faces as (nx, ny, nz, offset) floats, which faces are within 1° of
        # which, the normals) for the plain-Python plane test
        self._small = {k: (list(zip(*normals.T.tolist(), offsets.tolist())),
                           (normals @ normals.T >= _COPLANAR).tolist(), normals)
                       for k, (normals, offsets) in enumerate(self._planes) if len(normals) <= _SMALL_PIECE}
        self.tol, self.merge = float(contact_tolerance), float(merge_distance)
        obj = scene.obj
        self.project = bool(project and not getattr(obj, "is_convex", False))
        if self.project:
            mesh = obj.mesh
            self._tris = np.asarray(mesh.triangles, dtype=float)
            self._tri_n = np.asarray(mesh.face_normals, dtype=float)
            self._tri_off = np.einsum("ij,ij->i", self._tri_n, self._tris[:, 0])
            self._pack = _triangle_pack(self._tris)
            self._collapsed = np.all(self._pack[3] == 0.0, axis=0)  # a == b
            if not self._collapsed.any():
                self._collapsed = None
            # each triangle's box grown by PROJECTION_RADIUS
            self._tri_lo = self._tris.min(axis=1) - PROJECTION_RADIUS
            self._tri_hi = self._tris.max(axis=1) + PROJECTION_RADIUS
            # coordinate-major (10, T) for the candidate test: face normal, offset, grown box
            self._test = np.ascontiguousarray(np.vstack([self._tri_n.T, self._tri_off, self._tri_lo.T,
                                                         self._tri_hi.T]))
            # cells of PROJECTION_RADIUS: a point's cell lists every triangle whose grown box meets it
            self._grid = _TriangleGrid(self._tri_lo, self._tri_hi, PROJECTION_RADIUS)

    def read(self, pairs) -> tuple[Contact, ...]:
        """The contacts of SignedDistancePairs (hand–object; others are ignored)."""
        tol, piece_of, link_of = self.tol, self._piece_of, self._link_of
        links, dists, pieces, points, sides = [], [], [], [], []
        for pair in pairs:
            dist = pair.distance
            if dist > tol:
                continue
            id_B = pair.id_B.get_value()
            piece = piece_of.get(id_B)
            if piece is not None:  # the object is B (the distance engine asks hand first)
                k, p_OC, flip = link_of.get(pair.id_A.get_value()), pair.p_BCb, True
            else:  # SceneGraph's order is not promised: the object is A, or neither
                id_A = pair.id_A.get_value()
                piece = piece_of.get(id_A)
                if piece is None:
                    continue
                k, p_OC, flip = link_of.get(id_B), pair.p_ACa, False
            if k is None:
                continue
            links.append(k)
            dists.append(dist)
            pieces.append(piece)
            points.append(p_OC)
            sides.append((pair, flip))
        if not links:
            return ()
        p = np.array(points, dtype=float)
        if self.project:
            q, n, found = self.on_mesh_batch(p)
            if found.all():
                return self._merged(links, dists, q, n)
            rows = np.flatnonzero(~found)
            q[rows] = p[rows]  # not projected: SceneGraph's witness point
        else:
            q, n, rows = p, np.empty_like(p), np.arange(len(p))
        n[rows] = self._piece_normals(rows, pieces, p, dists, sides)
        return self._merged(links, dists, q, n)

    def _merged(self, links: list, dists: list, q: np.ndarray, n: np.ndarray) -> tuple[Contact, ...]:
        xyz = q.tolist()
        found = sorted(range(len(links)), key=lambda i: (links[i], dists[i]))
        merged, merge2 = [], self.merge ** 2
        for i in found:
            k, (x, y, z) = links[i], xyz[i]
            for j in merged:
                if links[j] == k:
                    a, b, c = xyz[j]
                    if (a - x) * (a - x) + (b - y) * (b - y) + (c - z) * (c - z) < merge2:
                        break
            else:
                merged.append(i)
        merged.sort(key=lambda i: (links[i], *xyz[i]))
        names = self.link_names
        return tuple(Contact(q[i], n[i], names[links[i]], float(dists[i])) for i in merged)

    def _piece_normals(self, rows, pieces: list, p: np.ndarray, dists: list, sides: list) -> np.ndarray:
        """Inward unit normals (len(rows), 3) at the witness points p[rows] (module docstring):
        a piece of few faces (a box: 12) is tested in plain Python, point by point; the others
        with one array test per touched piece."""
        out = np.empty((len(rows), 3))
        corners = []  # (row, the faces it lies on) at an edge or a vertex of its piece
        groups: dict[int, list] = {}
        for j, (i, (x, y, z)) in enumerate(zip(rows.tolist(), p[rows].tolist())):
            small = self._small.get(pieces[i])
            if small is None:
                groups.setdefault(pieces[i], []).append(j)
                continue
            planes, coplanar, normals = small
            s = [a * x + b * y + c * z - d for a, b, c, d in planes]  # signed distance to each face plane
            top = max(s) - _ON_FACE
            active = [f for f, v in enumerate(s) if v >= top]  # the faces the point lies on
            if all(coplanar[active[0]][f] for f in active):  # all within 1° of the first
                out[j] = -normals[active[0]]  # the interior of a face (or of coplanar faces)
            else:
                corners.append((j, normals[active]))
        for piece, at in groups.items():
            normals, offsets = self._planes[piece]
            s = p[rows[at]] @ normals.T - offsets  # (r, faces): signed distance to each face plane
            active = s >= s.max(axis=1, keepdims=True) - _ON_FACE  # the faces the point lies on
            n_face = normals[active.argmax(axis=1)]  # the first of them
            out[at] = -n_face  # the interior of a face (or of coplanar faces)
            flat = ((n_face @ normals.T >= _COPLANAR) | ~active).all(axis=1)  # all within 1° of the first
            if not flat.all():
                corners += [(at[a], normals[active[a]]) for a in (~flat).nonzero()[0].tolist()]
        if corners:
            n_w = []
            for j, _ in corners:
                pair, flip = sides[int(rows[j])]
                n_w.append(-pair.nhat_BA_W if flip else pair.nhat_BA_W)
            n_w = np.array(n_w, dtype=float)
            for c, (j, faces) in enumerate(corners):
                if not (abs(dists[int(rows[j])]) > 1e-6 and np.isfinite(n_w[c]).all()):
                    n_w[c] = -faces.sum(axis=0)  # at zero distance SceneGraph's direction is undefined
            out[[j for j, _ in corners]] = n_w / np.sqrt(np.matmul(n_w[:, None, :], n_w[:, :, None]))[:, 0]
        return out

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
        n_pts, R = len(points), PROJECTION_RADIUS
        out_q, out_n = np.full((n_pts, 3), np.nan), np.full((n_pts, 3), np.nan)
        found = np.zeros(n_pts, dtype=bool)
        tri, owner = self._grid.candidates(points)
        pT, test = points.T.take(owner, axis=1), self._test.take(tri, axis=1)
        # the candidates whose plane and grown box hold the point
        h = (test[0] * pT[0] + test[1] * pT[1]) + test[2] * pT[2] - test[3]
        keep = (np.abs(h) <= R) & ((test[4:7] <= pT) & (pT <= test[7:10])).all(axis=0)
        tri, owner, pT = tri[keep], owner[keep], pT[:, keep]
        p = pT.T
        if not len(tri):
            return out_q, out_n, found
        if self._collapsed is not None and self._collapsed[tri].any():
            q = trimesh.triangles.closest_point(self._tris[tri], np.ascontiguousarray(p))
        else:
            q = _closest_on_triangles(self._pack.take(tri, axis=2), pT)
        d = np.sqrt(((q - p) ** 2).sum(axis=1))
        # owner is sorted: one run of candidate faces per point that has any
        count = np.bincount(owner)
        pts = count.nonzero()[0]
        count = count[pts]
        start = np.cumsum(count) - count
        best = np.minimum.reduceat(d, start)
        d = d.tolist()
        has, first, near = [], [], []
        for o, a, c, b in zip(pts.tolist(), start.tolist(), count.tolist(), best.tolist()):
            if b <= R:
                run, lim = d[a:a + c], b + 1e-9
                has.append(o)
                first.append(a + run.index(b))  # the first nearest face
                near.append([a + k for k, v in enumerate(run) if v <= lim])  # the faces sharing that point
        if not has:
            return out_q, out_n, found
        n = self._tri_n[tri[[f[0] for f in near]]] + 0.0  # a sum of one face (0.0 + -0.0 is 0.0)
        for c, faces in enumerate(near):
            if len(faces) > 1:
                n[c] = self._tri_n[tri[faces]].sum(axis=0)
        n = -n
        out_q[has] = q[first]
        out_n[has] = n / np.sqrt(np.matmul(n[:, None, :], n[:, :, None]))[:, 0]  # as np.linalg.norm
        found[has] = True
        return out_q, out_n, found
