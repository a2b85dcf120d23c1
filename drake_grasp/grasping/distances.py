"""One pruned distance engine for the approach, the closing motion and the contact patches.

Every distance is a single-pair SceneGraph query (``ComputeSignedDistancePairClosestPoints``,
~1.5-4 µs; it ignores collision filters), never the all-pairs broadphase (5-70 µs per call on
decomposed objects even when nothing is in range). Targets of a hand geometry h are the
anchored pieces (object, then environment) and, for hand self-collision, the other hand
geometries it may meet (:attr:`DistanceEngine.self_pairs`).

**Cached lower bounds.** Per (h, piece) a lower bound is kept as ``key[h, k] − moved[h]``: the
key is a bounding-sphere gap or a distance queried earlier, plus the geometry's displacement
bound ``moved[h]`` [m] at that time (a point that moved by ≤ δ is ≤ δ nearer to anything).
Pieces are queried nearest bound first until the next bound reaches the best distance so far
or the distance the caller needs (``need``: a lower bound ≥ need is as good as the exact value
for the step being taken); each query refreshes its key. After two queries for one geometry,
if it moved since its last sphere gaps, every key is raised to the current sphere gap. Hand
pairs keep ``key − moved[a] − moved[b]``.

**Hand pairs that both move.** The closing loop writes every chain's joints into the plant
once per iteration, then lets the chains step one after the other; a distance queried for
chain B after chain A has stepped was measured with A where it was. The engine therefore
keeps ``moved_at_set`` (each geometry's ``moved`` when the plant was last written): a pair's
key is its queried distance plus both geometries' ``moved_at_set``, its bound the key minus
both ``moved`` now — a lower bound of the distance to where A is now. So the chains' steps in
one iteration are a sequence of safe motions, each against the others at rest. When such a
bound is small (below 2·tol) it says nothing exact (no touch, no penetration): the engine
raises ``waiting`` and the chain waits for the next iteration's measurement. A pair that
overlaps in the open hand (by design, e.g. knuckles at some spread) or whose swept regions
are disjoint is left out of that closing (:meth:`DistanceEngine.open_hand`).

**The approach** orders every (hand geometry, piece) pair by the gap of their bounding spheres
along the approach line, in closed form (:meth:`DistanceEngine.approach_bounds`).
"""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.scene import piece_spheres

__all__ = ["DistanceEngine", "sphere_sweep"]

#: After this many pair queries for one geometry, its bounds are tightened by sphere gaps.
_REFRESH = 2
#: [m] a hand pair this deep in the open hand is left out of that closing.
OPEN_OVERLAP = 1e-6


def sphere_sweep(c: np.ndarray, rc: np.ndarray, z: np.ndarray, C: np.ndarray, R: np.ndarray
                 ) -> tuple[float, float]:
    """Spheres (c, rc) moving along c + t z (t ≥ 0) against fixed spheres (C, R).

    Returns:
        (first t at which any pair overlaps, last t at which any pair overlaps); (inf, inf)
        when no pair ever overlaps for t ≥ 0.
    """
    if len(C) == 0:
        return math.inf, math.inf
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


class DistanceEngine:
    """Pruned signed distances between the hand's geometries and everything else.

    Args:
        scene: the GraspScene.
        self_collision: check hand pairs (non-adjacent links, minus the description's
            exclusions, at least one of them moved by a closing drive).

    Attributes:
        geoms: hand GeometryIds, in link order; link_of: (G,) their link indices.
        link_geoms: per link index, its geometry indices.
        fixed_ids: anchored GeometryIds (object pieces first, then environment); n_obj.
        self_pairs: (a, b) geometry-index pairs checked against each other.
        moved: (G,) displacement bounds [m] (the closing motion adds to them).
        moved_at_set: (G,) ``moved`` when the plant positions were last written.
    """

    def __init__(self, scene, *, self_collision: bool = True):
        self.scene = scene
        hand = scene.hand
        self.link_names = tuple(hand.link_names)
        geoms, link_of, centres, radii = [], [], [], []
        for k, name in enumerate(self.link_names):
            for gid in scene.link_geometry_ids[name]:
                geoms.append(gid)
                link_of.append(k)
                c, r = scene.geometry_sphere[gid]
                centres.append(c)
                radii.append(r)
        self.geoms, self.link_of = geoms, np.array(link_of, dtype=int)
        self.link_geoms = [[i for i, k in enumerate(link_of) if k == link] for link in range(len(self.link_names))]
        self.hand_index = {gid: i for i, gid in enumerate(geoms)}
        self.centre_G = np.array(centres, dtype=float).reshape(-1, 3)
        self._offset = [bool(np.any(c != 0.0)) for c in self.centre_G]
        self._offset_any = any(self._offset)
        self.radius = np.array(radii, dtype=float)
        self.fixed_ids = list(scene.object_geometry_ids) + list(scene.environment_geometry_ids)
        self.n_obj = len(scene.object_geometry_ids)
        env_c, env_r = piece_spheres([p for env in scene.environment for p in env.pieces])
        self.fixed_c = np.vstack([scene.piece_centres, env_c])
        self.fixed_r = np.concatenate([scene.piece_radii, env_r])
        self.one = len(self.fixed_ids) == 1
        G, P = len(geoms), len(self.fixed_ids)
        self.key = np.full((G, P), -math.inf)
        self.moved = np.zeros(G)
        self.moved_at_set = np.zeros(G)
        self._refreshed = np.zeros(G)
        self.sure = 0.0  # set by the closing motion: distances below are always exact
        self.waiting = False  # set when a small distance is a bound through a partner's step
        self.pairs_enabled = True  # hand partners count in distance()
        # hand pairs
        kin = scene.kinematics
        driven = set()
        for d in hand.drives:
            driven.update(kin.moved_by(d.joint))
            for f in d.followers:
                driven.update(kin.moved_by(f.joint))
        self.driven_links = frozenset(driven)
        adjacent = set()
        plant, inst = hand.plant, hand.model_instance
        for j in plant.GetJointIndices(inst):
            joint = plant.get_joint(j)
            adjacent.add(frozenset((joint.parent_body().name(), joint.child_body().name())))
        exclude = {frozenset(p) for p in hand.desc.self_collision_exclude}
        pairs = []
        if self_collision:
            for a in range(G):
                for b in range(a + 1, G):
                    la, lb = self.link_names[link_of[a]], self.link_names[link_of[b]]
                    if la == lb or frozenset((la, lb)) in adjacent or frozenset((la, lb)) in exclude:
                        continue
                    if la in driven or lb in driven:
                        pairs.append((a, b))
        self.self_pairs = pairs
        self.pairs_of: list[list[tuple[int, int]]] = [[] for _ in range(G)]  # h -> [(other, pair index)]
        for i, (a, b) in enumerate(pairs):
            self.pairs_of[a].append((b, i))
            self.pairs_of[b].append((a, i))
        self.pair_key = np.full(len(pairs), -math.inf)
        # per geometry: its shape's points (in its frame) and padding, for the slab test
        inspector = scene.query_object().inspector()
        from drake_grasp.hands.shapes import shape_points

        boxes = []  # per geometry: the centre and half extents (+ padding) of its points' box in G
        for g in geoms:
            pts, pad = shape_points(inspector.GetShape(g))
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            boxes.append((0.5 * (lo + hi), 0.5 * (hi - lo) + pad))
        self._box_G = boxes
        self._slab: dict[int, tuple] = {}  # geometry -> (o_W, a_W, lo, hi) of its link's swept slab
        self._slab_skip: dict[tuple[int, int], tuple] = {}  # (h, g) -> (moved[g], gap) when apart
        self._pair_off: set[int] = set()
        self.never: set[int] = set()  # pairs no closing can bring together (Closer._never_meet)
        self._open_cache: tuple | None = None
        self._query = None
        self._pair = None
        self._pose = None

    def geoms_key(self, h: int) -> tuple[str, int]:
        """(link name, index among the link's geometries) of geometry h: stable across scenes."""
        k = int(self.link_of[h])
        return self.link_names[k], self.link_geoms[k].index(h)

    # ------------------------------------------------------------------ queries
    def use(self, query) -> None:
        """Queries go to ``query`` (a QueryObject) from now on."""
        self._query = query
        self._pair = query.ComputeSignedDistancePairClosestPoints
        self._pose = query.GetPoseInWorld

    def centre(self, h: int) -> np.ndarray:
        """World position of geometry h's bounding-sphere centre (current query's poses)."""
        X = self._pose(self.geoms[h])
        return X.multiply(self.centre_G[h]) if self._offset[h] else X.translation()

    def centres(self, hs) -> np.ndarray:
        return np.array([self.centre(h) for h in hs]).reshape(-1, 3)

    def sphere_gaps(self, hs) -> None:
        """Sets the piece keys of geometries ``hs`` to their bounding-sphere gaps at the current
        poses and their ``moved`` to 0 (the start of a closing)."""
        hs = list(hs)
        if not hs:
            return
        self.moved[hs] = 0.0
        self.moved_at_set[hs] = 0.0
        self._refreshed[hs] = 0.0
        c_all = self.centres(range(len(self.geoms))) if self.self_pairs else None
        c = self.centres(hs) if c_all is None else c_all[hs]
        diff = c[:, None, :] - self.fixed_c
        rows = np.sqrt(np.einsum("kpi,kpi->kp", diff, diff))
        rows -= self.fixed_r
        rows -= self.radius[hs][:, None]
        self.key[hs] = rows
        if self.self_pairs:
            a = np.array([p[0] for p in self.self_pairs])
            b = np.array([p[1] for p in self.self_pairs])
            self.pair_key[:] = (np.linalg.norm(c_all[a] - c_all[b], axis=1) - self.radius[a] - self.radius[b])

    def open_hand(self, preshape_key) -> None:
        """At the open hand (after :meth:`sphere_gaps`): leaves out of this closing the hand
        pairs that overlap there and those whose swept regions are disjoint
        (``HandKinematics.swept``: they cannot meet however the hand closes). The pairs are
        cached per preshape (the open hand's shape depends on it only); the swept slabs, in the
        world, follow the palm at every closing (a cache of them kept the first closing's palm
        pose for the back-off loop's later ones: exact for the Barrett fingers, whose axes are
        perpendicular to the approach axis along which the palm backs off; not in general)."""
        if not self.self_pairs:
            return
        regions = self._regions()  # in the world: the palm moves between closings of one preshape
        self._slab = {h: (regions[int(self.link_of[h])][0], regions[int(self.link_of[h])][1])
                      + tuple(regions[int(self.link_of[h])][3])
                      for h in range(len(self.geoms))
                      if int(self.link_of[h]) in regions and regions[int(self.link_of[h])][3] is not None}
        self._slab_skip = {}
        if self._open_cache is not None and self._open_cache[0] == preshape_key:
            self._pair_off = self._open_cache[1]
            return
        off = set(self.never)
        for i, (a, b) in enumerate(self.self_pairs):
            if i in off:
                continue
            if not self._may_meet(a, b, regions):
                off.add(i)
            elif self.pair_key[i] < 0.0:
                if self.overlapping(i):
                    off.add(i)
        self._pair_off = off
        self._open_cache = (preshape_key, off)

    def overlapping(self, i: int) -> bool:
        """Whether hand pair i interpenetrates by more than OPEN_OVERLAP (SceneGraph's distance at
        the current query's poses; FCL's GJK failing on overlapping boxes counts as yes)."""
        a, b = self.self_pairs[i]
        try:
            return self._pair(self.geoms[a], self.geoms[b]).distance < -OPEN_OVERLAP
        except RuntimeError:
            return True

    def _regions(self) -> dict:
        """link index -> (o_W, a_W, R, slab) of the region the link sweeps (HandKinematics.swept)
        at the open hand in the scene's context."""
        scene = self.scene
        kin, plant, ctx = scene.kinematics, scene.plant, scene.plant_context
        regions = {}
        for k, name in enumerate(self.link_names):
            sw = kin.swept(name)
            if sw is None:
                continue
            P, o, a, R, slab = sw
            X = plant.EvalBodyPoseInWorld(ctx, P)
            regions[k] = (X.multiply(o), X.rotation().multiply(a), R, slab)
        return regions

    @property
    def pair_off(self) -> frozenset:
        """Indices of the hand pairs left out of this closing (:meth:`open_hand`)."""
        return frozenset(self._pair_off)

    def _may_meet(self, a: int, b: int, regions: dict) -> bool:
        """False when the swept regions of geometries a and b (a static geometry's region is
        its bounding sphere now) are disjoint."""
        def region(h):
            r = regions.get(int(self.link_of[h]))
            return r if r is not None else (self.centre(h), None, float(self.radius[h]), None)

        A, B = region(a), region(b)
        if float(np.linalg.norm(A[0] - B[0])) > A[2] + B[2]:
            return False
        for X, Y in ((A, B), (B, A)):
            if X[3] is None:
                continue
            o, ax = X[0], X[1]
            c = float(ax @ (Y[0] - o))
            if Y[3] is not None and abs(abs(float(ax @ Y[1])) - 1.0) < 1e-9:
                lo, hi = Y[3] if ax @ Y[1] > 0 else (-Y[3][1], -Y[3][0])
                lo, hi = c + lo, c + hi
            else:
                lo, hi = c - Y[2], c + Y[2]
            if hi < X[3][0] or lo > X[3][1]:
                return False
        return True

    def distance(self, h: int, need: float) -> float:
        """Signed distance [m] of geometry h to the pieces and its hand partners: exact if below
        ``need``, else a lower bound ≥ ``need`` (module docstring)."""
        best = self._piece_distance(h, need)
        partners = self.pairs_of[h]
        if partners and self.pairs_enabled:
            moved, at_set, key, off = self.moved, self.moved_at_set, self.pair_key, self._pair_off
            m_h = moved[h]
            slab = self._slab.get(h)
            for g, i in partners:
                if i in off:
                    continue
                m_g = moved[g]
                bound = key[i] - m_h - m_g
                if bound >= best or bound >= need:
                    continue
                if slab is not None and self._apart(h, g, slab, m_g):
                    continue
                try:
                    k = self._pair(self.geoms[h], self.geoms[g]).distance + at_set[h] + at_set[g]
                except RuntimeError:  # FCL's GJK fails on some touching boxes: call it touching
                    k = at_set[h] + at_set[g]
                key[i] = k
                v = k - m_h - m_g  # measured where g was when the plant was written
                if v < best:
                    best = v
                    if m_g > at_set[g] and v < self.sure:
                        self.waiting = True  # g stepped since: only a bound, wait for it
        return best

    def moving_g(self, g: int) -> bool:
        return self.link_names[self.link_of[g]] in self.driven_links

    def _apart(self, h: int, g: int, slab, m_g: float) -> bool:
        """Whether g, where it is now, lies outside the slab that h's link sweeps by more than
        half the step tolerance: h's chain then cannot bring h to g however it moves (its
        joints turn about parallel axes, which keep the coordinate along them); the answer holds
        until g has moved by the gap found (its ``moved`` grows by at least that)."""
        skip = self._slab_skip
        seen = skip.get((h, g))
        if seen is not None and m_g - seen[0] < seen[1]:  # g moved less than the gap since
            return True
        o, a, lo, hi = slab
        c_G, half = self._box_G[g]
        M = self._pose(self.geoms[g]).GetAsMatrix4()
        R = M[:3, :3]
        along = a @ R  # the box's axes projected on the slab's axis
        t = float(a @ (R @ c_G + M[:3, 3] - o))
        r = float(np.abs(along) @ half)
        gap = max(t - r - hi, lo - t - r) - 0.25 * self.sure
        if gap > 0.0:
            skip[(h, g)] = (m_g, gap)
            return True
        return False

    def hand_contact(self, tol: float) -> bool:
        """Whether two checked hand links (this closing's) are within ``tol`` at the current
        poses: bounding spheres first, exact distances for the pairs they cannot rule out."""
        pairs = [i for i in range(len(self.self_pairs)) if i not in self._pair_off]
        if not pairs:
            return False
        c = self.centres(range(len(self.geoms)))
        a = np.array([self.self_pairs[i][0] for i in pairs])
        b = np.array([self.self_pairs[i][1] for i in pairs])
        gaps = np.linalg.norm(c[a] - c[b], axis=1) - self.radius[a] - self.radius[b]
        pair, geoms = self._pair, self.geoms
        for k in np.flatnonzero(gaps <= tol).tolist():
            try:
                if pair(geoms[a[k]], geoms[b[k]]).distance <= tol:
                    return True
            except RuntimeError:  # FCL's GJK on deeply overlapping boxes: in contact anyway
                return True
        return False

    def partner_moved(self, hs, since: np.ndarray) -> float:
        """The most any active hand partner of geometries ``hs`` moved since the snapshot
        ``since`` of ``moved`` [m] (for certificates of steps taken before they moved)."""
        out, moved, off = 0.0, self.moved, self._pair_off
        for h in hs:
            for g, i in self.pairs_of[h]:
                if i not in off:
                    delta = moved[g] - since[g]
                    if delta > out:
                        out = delta
        return out

    def _piece_distance(self, h: int, need: float) -> float:
        ids = self.fixed_ids
        g = self.geoms[h]
        pair = self._pair
        if self.one:  # one piece: its cached bound, else the query
            m = self.moved[h]
            bound = self.key[h, 0] - m
            if bound >= need:
                return float(bound)
            v = pair(g, ids[0]).distance
            self.key[h, 0] = v + m
            return v
        key, m, best = self.key[h], float(self.moved[h]), math.inf
        refresh = m > self._refreshed[h]  # sphere gaps would be tighter than the decayed bounds
        while True:
            bounds, queried = key.tolist(), 0
            for k in key.argsort().tolist():
                bound = bounds[k] - m
                if bound >= best:
                    return best
                if bound >= need:
                    return bound
                if queried == _REFRESH and refresh:
                    break
                v = pair(g, ids[k]).distance
                key[k] = v + m
                queried += 1
                if v < best:
                    best = v
            else:
                return best
            # many candidates: tighten every piece's bound by its bounding-sphere gap now
            diff = self.fixed_c - self.centre(h)
            gaps = np.sqrt(np.einsum("pi,pi->p", diff, diff))
            gaps += m - self.radius[h]
            gaps -= self.fixed_r
            np.maximum(key, gaps, out=key)
            self._refreshed[h], refresh = m, False

    def pairs_within(self, hs, tol: float) -> tuple[list, bool]:
        """The hand–object SignedDistancePairs within ``tol`` of geometries ``hs`` (pieces pruned
        by the cached bounds), and whether any of them is within ``tol`` of the environment."""
        out, env = [], False
        ids, geoms, n_obj, pair = self.fixed_ids, self.geoms, self.n_obj, self._pair
        for h in hs:
            g = geoms[h]
            ks = np.flatnonzero(self.key[h] <= tol + self.moved[h]).tolist()
            for k in ks:
                r = pair(g, ids[k])
                if r.distance <= tol:
                    if k < n_obj:
                        out.append(r)
                    else:
                        env = True
        return out, env

    def all_pairs_within(self, tol: float, hs=None) -> tuple[list, bool]:
        """:meth:`pairs_within` for every hand geometry (or those in ``hs``), pruned by sphere
        gaps at the current poses (no cached state used or changed)."""
        out, env = [], False
        hs = list(range(len(self.geoms))) if hs is None else list(hs)
        if not hs:
            return out, env
        c = self.centres(hs)
        gaps = (np.linalg.norm(c[:, None, :] - self.fixed_c[None], axis=2)
                - self.radius[hs][:, None] - self.fixed_r[None])
        pair, geoms, ids = self._pair, self.geoms, self.fixed_ids
        for r, k in zip(*np.nonzero(gaps <= tol)):
            h = hs[r]
            r = pair(geoms[h], ids[k])
            if r.distance <= tol:
                if k < self.n_obj:
                    out.append(r)
                else:
                    env = True
        return out, env

    def self_distances(self, *, everything: bool = False) -> list[tuple[str, str, float]]:
        """(link, link, signed distance [m]) of every hand pair the closing checks (not the
        pairs of :attr:`never`: apart whatever the closing, or overlapping by design), or with
        ``everything`` of every non-adjacent, non-excluded pair, at the current poses (exact;
        for tests and benchmarks)."""
        def exact(a, b):
            try:
                return self._pair(self.geoms[a], self.geoms[b]).distance
            except RuntimeError:  # FCL's GJK on overlapping boxes: report it as overlapping
                return -math.inf

        return [(self.link_names[self.link_of[a]], self.link_names[self.link_of[b]], exact(a, b))
                for i, (a, b) in enumerate(self.self_pairs) if everything or i not in self.never]

    # ------------------------------------------------------------------ the approach
    def approach_bounds(self, z: np.ndarray):
        """For a rigid translation along z from the current poses: (first entry, last exit of the
        object, a function t -> (order, lower bounds) of all (geometry, piece) pairs)."""
        c = self.centres(range(len(self.geoms)))
        enter, exit_obj = sphere_sweep(c, self.radius, z, self.fixed_c[:self.n_obj], self.fixed_r[:self.n_obj])
        if len(self.fixed_ids) > self.n_obj:
            enter = min(enter, sphere_sweep(c, self.radius, z, self.fixed_c[self.n_obj:],
                                            self.fixed_r[self.n_obj:])[0])
        w = c[:, None, :] - self.fixed_c[None, :, :]
        ww, wz = np.einsum("gpi,gpi->gp", w, w).ravel(), (w @ z).ravel()
        reach = (self.radius[:, None] + self.fixed_r[None, :]).ravel()
        return enter, exit_obj, (ww, wz, reach)

    def approach_gap(self, t: float, bounds) -> float:
        """The exact least distance of the hand translated by t (poses already set): pairs in
        order of their sphere gap along the line until a sphere gap exceeds the best."""
        ww, wz, reach = bounds
        lb = np.sqrt(np.maximum(ww + (2.0 * t) * wz + t * t, 0.0)) - reach
        order = np.argsort(lb)
        P = len(self.fixed_ids)
        gap = math.inf
        pair, geoms, ids = self._pair, self.geoms, self.fixed_ids
        for k, bound in zip(order.tolist(), lb[order].tolist()):
            if bound >= gap:
                break
            v = pair(geoms[k // P], ids[k % P]).distance
            if v < gap:
                gap = v
        return gap
