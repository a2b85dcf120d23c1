"""Contact patches: the vertices of the contact region between a hand link and the object.

The grasp simulation reports one contact per touching (hand link, object piece) pair, the
signed-distance witness point. GraspIt! (used by the paper, Table 3) reports the contact
*region*: a flat fingertip pad lying on a flat face touches along a polygon, and each vertex of
that polygon is a contact with the face's normal. For the wrench-space metrics this is exact
rather than an approximation: with equal normals, the friction cone at any point of the
polygon is a convex combination of the cones at its vertices (the torque p × f is linear in
p), so the vertices span the same grasp wrench space as the whole region.

**What a patch is.** For a pair with witness C on piece P (distance d), the link's collision
face F_L that faces the object (the box face, or palm cap, whose outward normal m is closest to
n_OC) and the object's *feature* at C (the faces of P whose planes pass within
``feature_tolerance`` of C):

* **face** (C inside one face, or on coplanar ones, at any tilt; also each face of an edge or
  vertex that is within ``max_tilt`` of F_L): the face polygon of P, clipped to the prism swept by F_L
  along m and to the slab where the gap m·(x − c_L) exceeds its least value on that region by
  at most ``tolerance``. A pad lying flat on a face gives the overlap polygon; a pad tilted by
  α gives a strip of width ≈ tolerance / sin α along its lowest edge. Normal: the face's.
* **edge** (C on the edge of two faces neither of which is within ``max_tilt`` of F_L, e.g.
  a pad resting across the edge of a cube): the edge segment, clipped in the same way; its two
  end points, with the witness normal.
* **point** (C at a vertex of P, a curved link surface, a sphere or capsule): C alone.

A region of diameter below ``min_size`` collapses to C; vertices closer than ``min_spacing``
are merged; a polygon with more than ``max_points`` vertices is reduced by repeatedly removing the
vertex whose triangle with its two neighbours has the least area (Visvalingam), which keeps the
outline. So a sphere (a polytope whose closest feature to a pad is a vertex) gives one point,
a cube edge under a pad gives two points along the edge, a pad on a face 3–6 points.

**Link shapes.** Boxes use their six faces. The palm cylinder uses its caps (approximated by
inscribed regular polygons, :data:`CAP_SIDES` sides) or, when n_OC is closer to radial, the
strip of its side within ``tolerance`` of the tangent plane (a generatrix, width
2·sqrt(2·r·tolerance)). Spheres and capsules are point contacts.

**Non-convex objects.** Patches are computed on the convex pieces (as the witness). Pass
``project`` (a function p_OC -> (p, n) or (None, None), e.g. the simulator's projection onto
the true mesh) to move each patch vertex onto the true surface with the mesh normal there, as
the simulation does for its witness points. Overlapping pieces can give overlapping patches on
one link; they are merged and capped per link.

**Accuracy caveat.** The feature at C is classified from the witness point; FCL's GJK can be
off by millimetres on some Box–Convex pairs (see :mod:`drake_grasp.grasping.close`), in which case no
face passes near C and the contact stays a point (the simulation's behaviour).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, Cylinder

from drake_grasp.errors import InputError
from drake_grasp.scene import object_side

__all__ = ["PatchConfig", "ContactPatcher", "contact_patch", "expand_contacts", "CAP_SIDES"]

log = logging.getLogger("drake_grasp")

#: Sides of the regular polygon inscribed in the palm cylinder's caps.
CAP_SIDES = 16
_COPLANAR = math.cos(math.radians(1.0))  # face planes closer than 1° are one face
_PLANE_EPS = 1e-7  # [m] hull vertices this close to a face plane lie on it

Projector = Callable[[np.ndarray], tuple]


@dataclass(frozen=True)
class PatchConfig:
    """Parameters of the contact-patch model.

    Attributes:
        tolerance: [m] a point of the object's feature is in the patch when its gap to the link
            face exceeds the least gap on the feature by at most this (0.5 mm, the simulation's
            approach tolerance; 1 mm would be its contact tolerance).
        contact_tolerance: [m] (link, piece) pairs closer than this are contacts (1 mm, as
            ``SimulationConfig.contact_tolerance``).
        max_points: at most this many contacts per link (6).
        min_spacing: [m] patch vertices closer than this are merged (2 mm, as
            ``SimulationConfig.merge_distance``).
        min_size: [m] a patch whose diameter is below this is the witness alone (4 mm: larger
            than the facets of the shipped sphere, ~3 mm, which a pad can meet within 1°).
        max_tilt: [rad] an object face within this angle of the link face (anti-parallel
            normals) is a face contact even when the witness lies on its edge or vertex (1°: a tessellated
            sphere's facets around a vertex witness are tilted by a few degrees and stay a point).
        feature_tolerance: [m] the witness lies on the face planes passing this close (10 µm).
    """

    tolerance: float = 5e-4
    contact_tolerance: float = 1e-3
    max_points: int = 6
    min_spacing: float = 2e-3
    min_size: float = 4e-3
    max_tilt: float = math.radians(1.0)
    feature_tolerance: float = 1e-5

    def validate(self) -> None:
        """Raises InputError (one line) for a bad field."""
        for name in ("tolerance", "contact_tolerance", "min_spacing", "min_size", "max_tilt",
                     "feature_tolerance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value <= 0:
                raise InputError(f"PatchConfig.{name}={value!r} must be a finite number > 0")
        if isinstance(self.max_points, bool) or not isinstance(self.max_points, (int, np.integer)) \
                or self.max_points < 1:
            raise InputError(f"PatchConfig.max_points={self.max_points!r} must be an integer ≥ 1")
        if self.max_tilt >= math.pi / 2:
            raise InputError(f"PatchConfig.max_tilt={self.max_tilt!r} must be below π/2 rad")


# ---------------------------------------------------------------------------- small geometry
def _hull_2d(pts: np.ndarray) -> np.ndarray:
    """Indices of the 2-D convex hull of (k, 2) points, counter-clockwise (monotone chain)."""
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    if len(order) < 3:
        return order

    def half(idx):
        out = []
        for i in idx:
            while len(out) >= 2:
                a, b = pts[out[-2]], pts[out[-1]]
                c = pts[i]
                if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > 1e-18:
                    break
                out.pop()
            out.append(i)
        return out

    lower, upper = half(order), half(order[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _clip(poly: list, a: float, b: float, c: float, s: float) -> list:
    """Sutherland–Hodgman: the part of the convex polygon (list of (u, v, g)) where
    a·u + b·v + c·g ≤ s."""
    out = []
    n = len(poly)
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        fp = a * p[0] + b * p[1] + c * p[2] - s
        fq = a * q[0] + b * q[1] + c * q[2] - s
        if fp <= 0.0:
            out.append(p)
        if (fp < 0.0 < fq) or (fq < 0.0 < fp):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2])))
    return out


def _reduce(points: list, cap: float, spacing: float) -> list:
    """Merges cyclically ordered polygon vertices closer than ``spacing`` and drops the vertex
    of least triangle area until at most ``cap`` remain."""
    pts = [np.asarray(p, dtype=float) for p in points]
    s2 = spacing * spacing
    merged = []
    for p in pts:
        if not any(float((p - q) @ (p - q)) < s2 for q in merged):
            merged.append(p)
    while len(merged) > cap:
        n = len(merged)
        areas = [float(np.linalg.norm(np.cross(merged[i] - merged[i - 1], merged[(i + 1) % n] - merged[i - 1])))
                 for i in range(n)]
        merged.pop(int(np.argmin(areas)))
    return merged


class _Face:
    """One link face: centre c (3,), outward normal m, in-plane axes e1, e2 (all in O), and the
    2-D polygon as half-planes (a, b, s): a·u + b·v ≤ s in (e1, e2) coordinates about c."""

    __slots__ = ("c", "m", "e1", "e2", "halfplanes")

    def __init__(self, c, m, e1, e2, halfplanes):
        self.c, self.m, self.e1, self.e2, self.halfplanes = c, m, e1, e2, halfplanes


def _rect(hu: float, hv: float):
    return ((1.0, 0.0, hu), (-1.0, 0.0, hu), (0.0, 1.0, hv), (0.0, -1.0, hv))


_CAP = tuple((math.cos(2 * math.pi * (k + 0.5) / CAP_SIDES), math.sin(2 * math.pi * (k + 0.5) / CAP_SIDES))
             for k in range(CAP_SIDES))


class ContactPatcher:
    """Contact patches on one :class:`~drake_grasp.scene.GraspScene` (see the module docstring).

    Piece faces (coplanar hull triangles merged into polygons) are computed once per piece, on
    first use.

    Args:
        scene: the scene.
        config: the parameters (validated here).
        project: optional p_OC -> (p, n) or (None, None): moves a patch vertex onto the true
            mesh of a non-convex object (None: vertices stay on the piece).
        engine: the simulator's :class:`~drake_grasp.grasping.distances.DistanceEngine`
            (default: one of this scene's), which finds each link's pairs in range.
    """

    def __init__(self, scene, config: PatchConfig | None = None, *, project: Projector | None = None,
                 engine=None):
        config = PatchConfig() if config is None else config
        if not isinstance(config, PatchConfig):
            raise InputError(f"config must be a PatchConfig, got {type(config).__name__}")
        config.validate()
        self.scene, self.config, self.project = scene, config, project
        if engine is None:
            from drake_grasp.grasping.distances import DistanceEngine

            engine = DistanceEngine(scene, self_collision=False)
        self.engine = engine
        self._inspector = scene.scene_graph.model_inspector()
        self._pieces = scene.obj.pieces
        self._faces: dict[int, tuple] = {}
        self._shape = {g: self._inspector.GetShape(g)
                       for ids in scene.link_geometry_ids.values() for g in ids}

    # ------------------------------------------------------------------ piece faces
    def _piece_faces(self, piece: int):
        """(normals (T, 3), offsets (T,), group (T,) per hull triangle, polygons per group: (k, 3))."""
        cached = self._faces.get(piece)
        if cached is not None:
            return cached
        mesh = self._pieces[piece]
        hull = mesh if getattr(mesh, "is_convex", False) else mesh.convex_hull
        normals = np.asarray(hull.face_normals, dtype=float)
        verts = np.asarray(hull.vertices, dtype=float)
        offsets = np.einsum("ij,ij->i", normals, verts[hull.faces[:, 0]])
        areas = np.asarray(hull.area_faces)
        group = np.full(len(normals), -1)
        reps = []
        for t in np.argsort(-areas):  # the largest ungrouped triangle starts a group, gives its plane
            if group[t] >= 0:
                continue
            same = (group < 0) & (normals @ normals[t] >= _COPLANAR) & (np.abs(offsets - offsets[t]) <= 1e-6)
            group[same] = len(reps)
            reps.append(t)
        polygons = []
        for r in reps:
            n, d = normals[r], offsets[r]
            on = verts[np.abs(verts @ n - d) <= max(_PLANE_EPS, 1e-6)]
            on = on - np.outer(on @ n - d, n)  # onto the plane
            a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
            a /= np.linalg.norm(a)
            b = np.cross(n, a)
            polygons.append(on[_hull_2d(np.column_stack([on @ a, on @ b]))])
        out = (normals, offsets, group, np.asarray(normals[reps]), polygons)
        self._faces[piece] = out
        return out

    # ------------------------------------------------------------------ link faces
    def _link_face(self, gid, X_OG, n_OC: np.ndarray) -> _Face | None:
        """The face of link geometry ``gid`` (pose X_OG) facing along n_OC, or None (point)."""
        shape = self._shape.get(gid)
        if shape is None:
            shape = self._shape[gid] = self._inspector.GetShape(gid)
        R = X_OG.rotation().matrix()
        p = X_OG.translation()
        if isinstance(shape, Box):
            h = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
            along = R.T @ n_OC  # n_OC in G
            i = int(np.argmax(np.abs(along)))
            s = 1.0 if along[i] > 0 else -1.0
            j, k = (i + 1) % 3, (i + 2) % 3
            return _Face(p + s * h[i] * R[:, i], s * R[:, i], R[:, j], R[:, k], _rect(h[j], h[k]))
        if isinstance(shape, Cylinder):
            r, half = shape.radius(), 0.5 * shape.length()
            z = R[:, 2]
            cz = float(z @ n_OC)
            radial = n_OC - cz * z
            nr = float(np.linalg.norm(radial))
            if abs(cz) >= nr:  # a cap
                s = 1.0 if cz > 0 else -1.0
                hp = tuple((cu, sv, r * math.cos(math.pi / CAP_SIDES)) for cu, sv in _CAP)
                return _Face(p + s * half * z, s * z, R[:, 0], R[:, 1], hp)
            rho = radial / nr
            strip = math.sqrt(2.0 * r * self.config.tolerance)
            return _Face(p + r * rho, rho, z, np.cross(rho, z), _rect(half, strip))
        return None

    # ------------------------------------------------------------------ one pair
    def patch(self, gid, piece: int, p_OC, n_OC, distance: float = 0.0, *, query_object=None) -> list:
        """The patch of one (link geometry, object piece) pair with witness (p_OC, n_OC).

        Args:
            gid: the hand link's collision GeometryId.
            piece: index of the object piece in ``scene.obj.pieces``.
            p_OC: (3,) witness point on the piece, in O [m].
            n_OC: (3,) the object's inward unit normal at the witness.
            distance: the pair's signed distance [m] (only checked against contact_tolerance).
            query_object: a QueryObject at the grasp configuration (default: the scene's).

        Returns:
            A list of (p_OC (3,), n_OC (3,)): the patch vertices on the piece (not projected),
            or [(p_OC, n_OC)] for a point contact; [] if ``distance`` exceeds
            ``contact_tolerance``.
        """
        cfg = self.config
        p = np.asarray(p_OC, dtype=float)
        n = np.asarray(n_OC, dtype=float)
        if distance > cfg.contact_tolerance:
            return []
        witness = [(p, n)]
        if not np.all(np.isfinite(n)) or not np.all(np.isfinite(p)):
            return witness
        query = self.scene.query_object() if query_object is None else query_object
        face = self._link_face(gid, query.GetPoseInWorld(gid), n)
        if face is None:
            return witness
        normals, offsets, group, g_normals, polygons = self._piece_faces(piece)
        s = normals @ p - offsets
        active = np.unique(group[s >= s.max() - cfg.feature_tolerance])
        if abs(float(s.max())) > cfg.feature_tolerance:
            return witness  # the witness is not on the piece's surface (GJK error)
        cos_tilt = math.cos(cfg.max_tilt)
        best = []
        for gi in active:  # face contacts
            n_out = g_normals[gi]
            if len(active) > 1 and -float(n_out @ face.m) < cos_tilt:
                continue  # a face of an edge/vertex witness counts only when (nearly) parallel
            pts = self._clip_polygon(polygons[gi], face)
            if len(pts) > len(best):
                best = [(q, -n_out) for q in pts]
        if len(best) >= 2:
            return best
        if len(active) == 2:  # an edge
            seg = self._clip_edge(p, g_normals[active[0]], g_normals[active[1]], normals, offsets, face)
            if len(seg) == 2:
                return [(q, n) for q in seg]
        return witness

    def _to_face(self, X: np.ndarray, face: _Face) -> list:
        d = X - face.c
        return list(zip((d @ face.e1).tolist(), (d @ face.e2).tolist(), (d @ face.m).tolist()))

    def _from_face(self, uvg, face: _Face) -> np.ndarray:
        uvg = np.asarray(uvg, dtype=float).reshape(-1, 3)
        return face.c + uvg[:, :1] * face.e1 + uvg[:, 1:2] * face.e2 + uvg[:, 2:] * face.m

    def _clip_polygon(self, polygon: np.ndarray, face: _Face) -> list:
        """Vertices (list of (3,)) of the face polygon ∩ the link face's prism ∩ the gap slab."""
        cfg = self.config
        poly = self._to_face(polygon, face)
        for a, b, s in face.halfplanes:
            poly = _clip(poly, a, b, 0.0, s)
            if not poly:
                return []
        g_min = min(q[2] for q in poly)
        if g_min > cfg.contact_tolerance:
            return []
        poly = _clip(poly, 0.0, 0.0, 1.0, g_min + cfg.tolerance)
        if len(poly) < 2:
            return []
        pts = _reduce(list(self._from_face(poly, face)), cfg.max_points, cfg.min_spacing)
        if len(pts) < 2 or max(float(np.linalg.norm(a - b)) for a in pts for b in pts) < cfg.min_size:
            return []
        return pts

    def _clip_edge(self, p, n1, n2, normals, offsets, face: _Face) -> list:
        """End points of the piece's edge through p (faces n1, n2) ∩ prism ∩ gap slab."""
        cfg = self.config
        u = np.cross(n1, n2)
        nu = float(np.linalg.norm(u))
        if nu < 1e-9:
            return []
        u /= nu
        lo, hi = -math.inf, math.inf
        a_all = normals @ u
        b_all = offsets - normals @ p  # a·t ≤ b
        for a, b in ((a_all, b_all),):
            pos, neg = a > 1e-12, a < -1e-12
            if pos.any():
                hi = min(hi, float((b[pos] / a[pos]).min()))
            if neg.any():
                lo = max(lo, float((b[neg] / a[neg]).max()))
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
            return []
        q0, q1 = self._to_face(np.array([p + lo * u, p + hi * u]), face)
        seg = [q0, q1]
        for a, b, s in face.halfplanes:
            seg = _clip_segment(seg, a, b, 0.0, s)
            if not seg:
                return []
        g_min = min(seg[0][2], seg[1][2])
        if g_min > cfg.contact_tolerance:
            return []
        seg = _clip_segment(seg, 0.0, 0.0, 1.0, g_min + cfg.tolerance)
        if not seg:
            return []
        ends = self._from_face(seg, face)
        if float(np.linalg.norm(ends[1] - ends[0])) < max(cfg.min_spacing, cfg.min_size):
            return []
        return [ends[0], ends[1]]

    # ------------------------------------------------------------------ contacts
    def link_pairs(self, link: str, *, query_object=None) -> list:
        """(geometry id, piece, distance, p_OC, n_OC) of the link's pairs within contact_tolerance."""
        query = self.scene.query_object() if query_object is None else query_object
        tol = self.config.contact_tolerance
        scene, engine = self.scene, self.engine
        engine.use(query)
        hs = [engine.hand_index[g] for g in scene.link_geometry_ids[link]]
        pairs, _ = engine.all_pairs_within(tol, hs)
        out = []
        for pair in pairs:
            piece, g, p, n = object_side(pair, scene.piece_of)
            p, n = np.asarray(p, dtype=float), np.asarray(n, dtype=float)
            if not np.all(np.isfinite(n)):  # touching exactly: the nearest face's normal
                n = scene.touching_normal(int(piece), p)
            out.append((g, int(piece), float(pair.distance), p, n))
        out.sort(key=lambda t: (engine.hand_index[t[0]], t[1]))
        return out

    def expand(self, contacts: Sequence, *, query_object=None) -> tuple:
        """Replaces point contacts by patch vertices (see :func:`expand_contacts`)."""
        cfg = self.config
        by_link: dict[str, list] = {}
        for c in contacts:
            by_link.setdefault(c.link, []).append(c)
        order = {name: i for i, name in enumerate(self.scene.hand.link_names)}
        out = []
        for link, originals in by_link.items():
            patches, used = [], set()
            for g, k, dist, p, n in self.link_pairs(link, query_object=query_object):
                pts = self.patch(g, k, p, n, dist, query_object=query_object)
                if len(pts) < 2:
                    continue
                i = int(np.argmin([float(np.linalg.norm(c.p_OC - p)) for c in originals]))
                used.add(i)
                for q, nq in pts:
                    if self.project is not None:
                        qp, np_ = self.project(q)
                        if qp is not None:
                            q, nq = qp, np_
                    patches.append(dataclasses.replace(originals[i], p_OC=np.asarray(q), n_OC=np.asarray(nq),
                                                       distance=dist))
            if not patches:
                out += originals
                continue
            keep = [c for i, c in enumerate(originals) if i not in used] + patches
            out += _cap(keep, cfg.max_points, cfg.min_spacing)
        out.sort(key=lambda c: (order.get(c.link, len(order)), float(c.p_OC[0]), float(c.p_OC[1]),
                                float(c.p_OC[2])))
        return tuple(out)


def _clip_segment(seg: list, a: float, b: float, c: float, s: float) -> list:
    p, q = seg
    fp = a * p[0] + b * p[1] + c * p[2] - s
    fq = a * q[0] + b * q[1] + c * q[2] - s
    if fp > 0.0 and fq > 0.0:
        return []
    if fp <= 0.0 and fq <= 0.0:
        return seg
    t = fp / (fp - fq)
    x = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2]))
    return [p, x] if fp <= 0.0 else [x, q]


def _cap(contacts: list, cap: int, spacing: float) -> list:
    """Merges contacts of one link closer than ``spacing`` (earlier first) and keeps at most
    ``cap`` by farthest-point selection (starting from the first)."""
    s2 = spacing * spacing
    kept = []
    for c in contacts:
        if not any(float(np.sum((c.p_OC - k.p_OC) ** 2)) < s2 for k in kept):
            kept.append(c)
    if len(kept) <= cap:
        return kept
    pts = np.array([c.p_OC for c in kept])
    chosen = [0]
    d = np.linalg.norm(pts - pts[0], axis=1)
    while len(chosen) < cap:
        i = int(np.argmax(d))
        chosen.append(i)
        d = np.minimum(d, np.linalg.norm(pts - pts[i], axis=1))
    return [kept[i] for i in sorted(chosen)]


_PATCHERS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _patcher(scene, config, project) -> ContactPatcher:
    config = PatchConfig() if config is None else config
    per_scene = _PATCHERS.setdefault(scene, {})
    key = (config, project)
    patcher = per_scene.get(key)
    if patcher is None:
        patcher = per_scene[key] = ContactPatcher(scene, config, project=project)
    return patcher


def contact_patch(scene, link: str, p_OC, n_OC, *, piece: int | None = None, distance: float = 0.0,
                  query_object=None, config: PatchConfig | None = None) -> list:
    """The contact-region vertices of one link's witness contact (module docstring).

    Args:
        scene: the :class:`~drake_grasp.scene.GraspScene`, with the hand at the grasp
            configuration in ``query_object`` (default ``scene.query_object()``).
        link: the hand link ("finger1_distal", "palm", ...).
        p_OC: (3,) witness point on the object piece, in O [m].
        n_OC: (3,) the object's inward unit normal there.
        piece: the piece's index in ``scene.obj.pieces``; None: the piece whose surface passes
            nearest p_OC.
        distance: the pair's signed distance [m]; above ``config.contact_tolerance`` nothing
            is returned.
        query_object: a QueryObject reflecting the grasp configuration.
        config: a :class:`PatchConfig` (default values if None).

    Returns:
        list of (p_OC (3,), n_OC (3,)): at most ``config.max_points`` patch vertices on the
        piece with the object's inward normal, or [(p_OC, n_OC)] for a point contact.
    """
    patcher = _patcher(scene, config, None)
    ids = scene.link_geometry_ids.get(link)
    if ids is None:
        raise InputError(f"link={link!r} is not a hand link; use one of {scene.hand.link_names}")
    p = np.asarray(p_OC, dtype=float)
    if piece is None:
        res = [abs(float(np.max(patcher._piece_faces(k)[0] @ p - patcher._piece_faces(k)[1])))
               for k in range(len(scene.obj.pieces))]
        piece = int(np.argmin(res))
    if not 0 <= piece < len(scene.obj.pieces):
        raise InputError(f"piece={piece!r} is not an index of the object's {len(scene.obj.pieces)} pieces")
    query = scene.query_object() if query_object is None else query_object
    gid = ids[0]
    if len(ids) > 1:  # the link geometry nearest the witness
        gid = min(ids, key=lambda g: query.ComputeSignedDistancePairClosestPoints(
            scene.object_geometry_ids[piece], g).distance)
    return patcher.patch(gid, piece, p, n_OC, distance, query_object=query)


def expand_contacts(scene, contacts: Sequence, *, query_object=None, config: PatchConfig | None = None,
                    project: Projector | None = None) -> tuple:
    """Replaces each link's witness contacts by the vertices of its contact patches.

    For every link with contacts, the (link, piece) pairs within ``config.contact_tolerance``
    are queried again (``ComputeSignedDistancePairClosestPoints``, which ignores collision
    filters, so the simulator's closing QueryObject works too) and patched. A link all of whose
    pairs are point contacts keeps its contacts unchanged; otherwise a patched pair's original
    contact (the one nearest its witness) is replaced by the patch vertices, and the link's
    contacts are merged (``min_spacing``) and capped (``max_points``, farthest-point selection).
    Order: as the simulator's (link order, then x, y, z of the point).

    Args:
        scene: the scene; ``query_object`` (default ``scene.query_object()``) must reflect the
            grasp configuration (e.g. ``scene.set_configuration(grasp.X_OH, grasp.joints)``).
        contacts: Contact-like frozen dataclasses with ``p_OC``, ``n_OC``, ``link`` and
            ``distance`` (``drake_grasp.grasping.Contact``); new ones are made with
            ``dataclasses.replace``.
        query_object: a QueryObject at the grasp configuration.
        config: a :class:`PatchConfig` (default values if None).
        project: optional p -> (p, n) or (None, None) onto the true mesh (non-convex objects).

    Returns:
        The expanded contacts (tuple of the same type as the input's).
    """
    return _patcher(scene, config, project).expand(contacts, query_object=query_object)
