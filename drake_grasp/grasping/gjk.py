"""The Euclidean distance between two convex polytopes given by their vertices: compiled GJK.

The closing sweep advances finger links toward the object's convex pieces by conservative
advancement, which needs, thousands of times per second, the distance between a link's convex
shape and a piece, both given as vertex sets (a box's 8 corners, hulls of up to a few hundred
vertices). This module computes it with the Gilbert–Johnson–Keerthi algorithm in numba
(``nopython``; every compiled function here can be called from other compiled functions and
allocates nothing: points are tuples of three floats).

Algorithm (Gilbert, Johnson, Keerthi 1988; the termination tests and the signed-volume simplex
sub-algorithm are after Montanari, Petrinic, Barbieri 2017, "Improving the GJK algorithm for faster and more reliable
distance queries between convex objects", ACM TOG 36(3)). The distance between conv(A) and
conv(B) is the norm of the point v of their Minkowski difference C = A - B closest to the
origin. GJK keeps a simplex W of at most four points of C and its point v closest to the
origin. Each iteration takes the support point w = s_A(-v) - s_B(v) of C in direction -v (a
linear scan of both vertex sets), which gives the lower bound v·w/|v| on the distance (every
point of C lies beyond the plane through w normal to v); it adds w to W and replaces W by the
smallest face of conv(W ∪ {w}) that holds the new closest point. That sub-step uses signed
volumes (barycentric coordinates as ratios of signed areas and volumes) and, whenever the origin
projects outside a simplex, solves every face it projects beyond and keeps the closest, which
is robust to degenerate (flat, thin, repeated) simplices. Iterations stop when the gap
|v| - v·w/|v| is at most ``ABS_TOL + REL_TOL·|v|``, when w repeats a point of W or |v| stops
decreasing (converged to rounding), or after ``MAX_ITERATIONS``.

Contract (what conservative advancement relies on):

* disjoint sets: the value returned is the best lower bound v·w/|v| seen, clipped at 0. It never
  exceeds the true distance d (up to the rounding of a dot product, ~1e-16 m at metre scale).
  On convergence it is within ``ABS_TOL + REL_TOL·d`` (1e-12 m + 1e-10·d) of d, plus the
  rounding of the direction v: its points carry ε·r of rounding (r the coordinates' size), so
  its direction is off by ~ε·r/d and the bound can fall short by ~ε·r·L/d (L the sets'
  extent): 3e-12 m for 5 cm boxes with parallel edges 0.1 µm apart, under 1e-13 m at the
  closing loop's gaps (≥ 10 µm). On the iteration cap it is still a lower bound.
* overlapping sets, or sets closer than ``TOUCH_TOL`` (1e-12 m): ``OVERLAP`` (-1.0).

Warm start: :func:`gjk_distance_warm` keeps the last simplex of a pair as vertex indices and
rebuilds it at the new pose, so a small motion costs one or two support scans.

Large hulls: a support scan is linear in the vertices, and a near-smooth hull (the sphere's
2562 vertices) also needs many GJK iterations. :func:`hull_graph` gives a vertex set its hull's
edge graph, and :func:`gjk_distance_graph` then finds each support point by steepest ascent
over that graph from the last support vertex: a linear function on a convex polytope has no
local maximum on its vertex–edge graph that is not global, so the climb ends at a true support
vertex (ties aside, which change the vertex, not the support value), after a handful of
neighbour scans when the direction moved a little.

The compiled functions do not validate their inputs (callers do it once, outside the hot loop,
with :func:`vertex_array`): vertex arrays are (n, 3) float64, C-contiguous, n ≥ 1, finite;
duplicate, coplanar and collinear vertices are fine. Lengths in [m]; the tolerances are
absolute, sized for objects of 1 mm to 2 m within a few metres of the origin (express both sets
in the object's frame, not a far-off world frame).

Compiled callers: numba checks a cached function against its own file only, not the functions
of other files it inlined (numba#1833). :mod:`drake_grasp.compiled` keys its cache by this
file's source, so the callers it lists see a changed GJK; a compiled caller elsewhere (tests,
benchmarks) should use ``njit(cache=False)``.
"""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.compiled import njit
from drake_grasp.errors import InputError

__all__ = [
    "vertex_array",
    "gjk_distance",
    "gjk_distance_transformed",
    "gjk_distance_warm",
    "gjk_distance_graph",
    "hull_graph",
    "NO_GRAPH",
    "GRAPH_MIN_VERTICES",
    "WARM_START_SIZE",
    "OVERLAP",
    "TOUCH_TOL",
    "ABS_TOL",
    "REL_TOL",
    "MAX_ITERATIONS",
]

OVERLAP = -1.0
"""Returned when the sets overlap or are closer than ``TOUCH_TOL``."""
TOUCH_TOL = 1e-12
"""[m] When the upper bound |v| on the distance falls to this, the sets count as touching."""
ABS_TOL = 1e-12
"""[m] Absolute part of the gap between upper and lower bound at which GJK stops."""
REL_TOL = 1e-10
"""Relative part (times the distance) of that gap."""
MAX_ITERATIONS = 100
"""Iteration cap: on it the lower bound is returned (still safe, maybe not tight)."""

# A triangle (tetrahedron) whose sine of its smallest angle (normalized volume) is below
# this is treated as flat: its edges (faces) are searched instead of its interior.
_FLAT = 1e-10

_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def vertex_array(points, name: str = "vertices") -> np.ndarray:
    """``points`` as the (n, 3) C-contiguous float64 array the compiled functions take.

    Raises:
        InputError: not (n, 3) with n ≥ 1, or not finite; the message names ``name``.
    """
    V = np.ascontiguousarray(points, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3 or V.shape[0] < 1:
        raise InputError(f"{name} must be an (n, 3) array of points with n >= 1, got shape {V.shape}")
    if not np.isfinite(V).all():
        raise InputError(f"{name} has {int((~np.isfinite(V)).any(axis=1).sum())} non-finite points; drop or fix them")
    return V
NO_GRAPH = np.zeros(0, dtype=np.int64)
"""An empty graph: the support points by a linear scan."""
GRAPH_MIN_VERTICES = 400
"""Vertex sets smaller than this are scanned: in the closing loop, where a pair's direction
moves between queries, a climb over a hull of a few hundred vertices cost more than the
unrolled scan (mug pieces of 65-250 vertices: 366 against 258 µs per closing); the sphere's
2562 vertices: 203 against 972 µs."""


def hull_graph(points) -> tuple[np.ndarray, np.ndarray]:
    """The edge graph of the convex hull of ``points`` (n, 3), for :func:`gjk_distance_graph`.

    Returns:
        (start (n + 2,), neighbours) int64: the neighbours of vertex j are
        ``neighbours[start[j]:start[j + 1]]``; ``start[n + 1]`` is a hull vertex to climb from.
        Points that are not hull vertices have no neighbours (a climb never stays on one). The
        edges are those of qhull's triangulated facets (the polytope's edges and some face
        diagonals: more neighbours, the same maxima). (NO_GRAPH, NO_GRAPH) when the set is
        smaller than GRAPH_MIN_VERTICES or flat (qhull fails): then the support is scanned.
    """
    P = np.asarray(points, dtype=float)
    n = len(P)
    if n < GRAPH_MIN_VERTICES:
        return NO_GRAPH, NO_GRAPH
    try:
        from scipy.spatial import ConvexHull, QhullError

        hull = ConvexHull(P)
    except (QhullError, ValueError):
        return NO_GRAPH, NO_GRAPH
    tri = hull.simplices
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    both = np.concatenate([edges, edges[:, ::-1]])
    both = both[np.lexsort((both[:, 1], both[:, 0]))]
    counts = np.bincount(both[:, 0], minlength=n)
    start = np.zeros(n + 2, dtype=np.int64)
    start[1:n + 1] = np.cumsum(counts)
    start[n + 1] = int(hull.vertices[0])
    return start, np.ascontiguousarray(both[:, 1], dtype=np.int64)


_ORIGIN = (0.0, 0.0, 0.0)


@njit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit
def _xyz(a):
    return (a[0], a[1], a[2])


@njit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit
def _volume(a, b, c, d):
    """Six times the signed volume of the tetrahedron (a, b, c, d)."""
    return _dot(_sub(b, a), _cross(_sub(c, a), _sub(d, a)))


@njit
def _argmax(V, d0, d1, d2):
    """Index of the row of V (n, 3) with the largest dot product with (d0, d1, d2).

    Four interleaved running maxima (independent dependency chains) for large sets; ties go
    to the lowest index either way.
    """
    n = V.shape[0]
    b0 = b1 = b2 = b3 = -math.inf
    k0 = k1 = k2 = k3 = 0
    i = 0
    if n >= 32:
        while i + 4 <= n:
            s0 = d0 * V[i, 0] + d1 * V[i, 1] + d2 * V[i, 2]
            s1 = d0 * V[i + 1, 0] + d1 * V[i + 1, 1] + d2 * V[i + 1, 2]
            s2 = d0 * V[i + 2, 0] + d1 * V[i + 2, 1] + d2 * V[i + 2, 2]
            s3 = d0 * V[i + 3, 0] + d1 * V[i + 3, 1] + d2 * V[i + 3, 2]
            if s0 > b0:
                b0, k0 = s0, i
            if s1 > b1:
                b1, k1 = s1, i + 1
            if s2 > b2:
                b2, k2 = s2, i + 2
            if s3 > b3:
                b3, k3 = s3, i + 3
            i += 4
    while i < n:
        s0 = d0 * V[i, 0] + d1 * V[i, 1] + d2 * V[i, 2]
        if s0 > b0:
            b0, k0 = s0, i
        i += 1
    if b1 > b0 or (b1 == b0 and k1 < k0):
        b0, k0 = b1, k1
    if b2 > b0 or (b2 == b0 and k2 < k0):
        b0, k0 = b2, k2
    if b3 > b0 or (b3 == b0 and k3 < k0):
        k0 = k3
    return k0


@njit
def _point(A, R, p, B, i, j):
    """The point X·A[i] - B[j] of C, carrying its vertex indices: (x, y, z, i, j)."""
    a0, a1, a2 = A[i, 0], A[i, 1], A[i, 2]
    return (
        R[0] * a0 + R[1] * a1 + R[2] * a2 + p[0] - B[j, 0],
        R[3] * a0 + R[4] * a1 + R[5] * a2 + p[1] - B[j, 1],
        R[6] * a0 + R[7] * a1 + R[8] * a2 + p[2] - B[j, 2],
        i,
        j,
    )


@njit
def _climb(V, start, nbr, j, d0, d1, d2):
    """Index of a row of V with the largest dot product with (d0, d1, d2): steepest ascent over
    the hull graph (start, nbr) from vertex j (from the graph's root if j has no neighbours)."""
    if start[j] == start[j + 1]:
        j = start[V.shape[0] + 1]
    best = d0 * V[j, 0] + d1 * V[j, 1] + d2 * V[j, 2]
    while True:
        up = -1
        for e in range(start[j], start[j + 1]):
            k = nbr[e]
            s = d0 * V[k, 0] + d1 * V[k, 1] + d2 * V[k, 2]
            if s > best:
                best, up = s, k
        if up < 0:
            return j
        j = up


@njit
def _support_graph(A, a_start, a_nbr, R, p, B, b_start, b_nbr, v, i, j):
    """:func:`_support` with each set's support climbed over its graph from vertex i (A) and
    j (B) when it has one, else scanned."""
    d0 = -(R[0] * v[0] + R[3] * v[1] + R[6] * v[2])
    d1 = -(R[1] * v[0] + R[4] * v[1] + R[7] * v[2])
    d2 = -(R[2] * v[0] + R[5] * v[1] + R[8] * v[2])
    i = _climb(A, a_start, a_nbr, i, d0, d1, d2) if a_start.shape[0] else _argmax(A, d0, d1, d2)
    j = _climb(B, b_start, b_nbr, j, v[0], v[1], v[2]) if b_start.shape[0] else _argmax(B, v[0], v[1], v[2])
    return _point(A, R, p, B, i, j)


@njit
def _support(A, R, p, B, v):
    """The point s_A(-v) - s_B(v) of C = X·A - B, X = (R, p), with the row-major 3×3 R.

    Points of C are (x, y, z, i, j): coordinates [m] and the indices of the vertices of A and B
    they are the difference of (the warm start keeps these).
    """
    # A's support in direction -v, searched in A's frame along -Rᵀv.
    i = _argmax(
        A,
        -(R[0] * v[0] + R[3] * v[1] + R[6] * v[2]),
        -(R[1] * v[0] + R[4] * v[1] + R[7] * v[2]),
        -(R[2] * v[0] + R[5] * v[1] + R[8] * v[2]),
    )
    return _point(A, R, p, B, i, _argmax(B, v[0], v[1], v[2]))


@njit
def _segment(a, b):
    """Closest point to the origin on segment [a, b] -> (count, s0, s1, v).

    The face holding it is (s0, s1)[:count]; a point is returned as itself (b when the segment
    is a repeated point: b is the newer one).
    """
    ab = _sub(b, a)
    ll = _dot(ab, ab)
    t = -_dot(a, ab)
    if t >= ll:
        return 1, b, b, _xyz(b)
    if t <= 0.0:
        return 1, a, a, _xyz(a)
    lam = t / ll
    return 2, a, b, (a[0] + lam * ab[0], a[1] + lam * ab[1], a[2] + lam * ab[2])


@njit
def _triangle(a, b, c):
    """Closest point to the origin on triangle (a, b, c) -> (count, s0, s1, s2, v)."""
    ab = _sub(b, a)
    ac = _sub(c, a)
    n = _cross(ab, ac)
    nn = _dot(n, n)
    ua = ub = uc = 0.0  # flat triangle: search all three edges
    if nn > _FLAT * _FLAT * _dot(ab, ab) * _dot(ac, ac):
        # Project the origin onto the plane; its barycentric coordinates are the signed areas
        # (times |n|) of the sub-triangles it makes, measured along n.
        k = _dot(n, a) / nn
        p0 = (k * n[0], k * n[1], k * n[2])
        ua = _dot(n, _cross(_sub(b, p0), _sub(c, p0)))
        ub = _dot(n, _cross(_sub(c, p0), _sub(a, p0)))
        uc = _dot(n, _cross(_sub(a, p0), _sub(b, p0)))
        if ua > 0.0 and ub > 0.0 and uc > 0.0:
            return 3, a, b, c, p0
    # The origin projects beyond the edges opposite the non-positive coordinates: the closest
    # point lies on one of them.
    best = math.inf
    count, s0, s1, v = 1, c, c, _xyz(c)
    if ua <= 0.0:
        m, t0, t1, w = _segment(b, c)
        if _dot(w, w) < best:
            best, count, s0, s1, v = _dot(w, w), m, t0, t1, w
    if ub <= 0.0:
        m, t0, t1, w = _segment(c, a)
        if _dot(w, w) < best:
            best, count, s0, s1, v = _dot(w, w), m, t0, t1, w
    if uc <= 0.0:
        m, t0, t1, w = _segment(a, b)
        if _dot(w, w) < best:
            best, count, s0, s1, v = _dot(w, w), m, t0, t1, w
    return count, s0, s1, s1, v


@njit
def _tetrahedron(a, b, c, d):
    """Closest point to the origin on tetrahedron (a, b, c, d) -> (inside, count, s0, s1, s2, v).

    ``inside`` when the origin lies strictly inside (the sets overlap).
    """
    ab = _sub(b, a)
    ac = _sub(c, a)
    ad = _sub(d, a)
    det = _dot(ab, _cross(ac, ad))
    scale = math.sqrt(_dot(ab, ab) * _dot(ac, ac) * _dot(ad, ad))
    ua = ub = uc = ud = 0.0  # flat tetrahedron: search all four faces
    if abs(det) > _FLAT * scale:
        # Barycentric coordinates of the origin (times det): the signed volumes with the
        # origin in place of each vertex, given det's sign.
        ua = _volume(_ORIGIN, b, c, d) * det
        ub = _volume(a, _ORIGIN, c, d) * det
        uc = _volume(a, b, _ORIGIN, d) * det
        ud = _volume(a, b, c, _ORIGIN) * det
        if ua > 0.0 and ub > 0.0 and uc > 0.0 and ud > 0.0:
            return True, 4, a, b, c, _ORIGIN
    best = math.inf
    count, s0, s1, s2, v = 1, d, d, d, _xyz(d)
    if ua <= 0.0:
        m, t0, t1, t2, w = _triangle(b, c, d)
        if _dot(w, w) < best:
            best, count, s0, s1, s2, v = _dot(w, w), m, t0, t1, t2, w
    if ub <= 0.0:
        m, t0, t1, t2, w = _triangle(a, c, d)
        if _dot(w, w) < best:
            best, count, s0, s1, s2, v = _dot(w, w), m, t0, t1, t2, w
    if uc <= 0.0:
        m, t0, t1, t2, w = _triangle(a, b, d)
        if _dot(w, w) < best:
            best, count, s0, s1, s2, v = _dot(w, w), m, t0, t1, t2, w
    if ud <= 0.0:
        m, t0, t1, t2, w = _triangle(a, b, c)
        if _dot(w, w) < best:
            best, count, s0, s1, s2, v = _dot(w, w), m, t0, t1, t2, w
    return False, count, s0, s1, s2, v


@njit
def _gjk(A, R, p, B, count, s0, s1, s2):
    """GJK on C = X·A - B from the simplex (s0, s1, s2)[:count] of points of C.

    Returns (distance, v, iterations, count, s0, s1, s2): the distance as in the module's
    contract, the last closest point v of C (the separating vector, from B toward A), the
    support calls made and the last simplex.
    """
    if count == 1:
        v = _xyz(s0)
    elif count == 2:
        count, s0, s1, v = _segment(s0, s1)
        s2 = s1
    else:
        count, s0, s1, s2, v = _triangle(s0, s1, s2)
    lower = 0.0
    iterations = 0
    while iterations < MAX_ITERATIONS:
        vv = _dot(v, v)
        if vv <= TOUCH_TOL * TOUCH_TOL:
            return OVERLAP, v, iterations, count, s0, s1, s2
        iterations += 1
        w = _support(A, R, p, B, v)
        vw = _dot(v, w)
        norm = math.sqrt(vv)
        if vw > lower * norm:
            lower = vw / norm
        if vv - vw <= (ABS_TOL + REL_TOL * norm) * norm:
            break  # |v| - v·w/|v| within tolerance
        x = _xyz(w)
        if x == _xyz(s0) or (count > 1 and x == _xyz(s1)) or (count > 2 and x == _xyz(s2)):
            break  # no new point: converged to rounding
        if count == 1:
            count, s0, s1, u = _segment(s0, w)
            s2 = s1
        elif count == 2:
            count, s0, s1, s2, u = _triangle(s0, s1, w)
        else:
            inside, count, s0, s1, s2, u = _tetrahedron(s0, s1, s2, w)
            if inside:  # the origin is inside (s0, s1, s2, w); keep the old triangle
                return OVERLAP, v, iterations, 3, s0, s1, s2
        if _dot(u, u) >= vv:
            break  # no progress: converged to rounding
        v = u
    if _dot(v, v) <= TOUCH_TOL * TOUCH_TOL:
        return OVERLAP, v, iterations, count, s0, s1, s2
    return lower, v, iterations, count, s0, s1, s2


@njit
def _gjk_graph(A, a_start, a_nbr, R, p, B, b_start, b_nbr, count, s0, s1, s2):
    """:func:`_gjk` with each support point climbed over the sets' graphs (empty: scanned) from
    the last support's vertices. The same loop, line for line, but for the support call: kept
    apart because the extra arguments cost the scanned path ~30 % per query (measured).

    Returns (distance, v, iterations, count, s0, s1, s2): the distance as in the module's
    contract, the last closest point v of C (the separating vector, from B toward A), the
    support calls made and the last simplex.
    """
    if count == 1:
        v = _xyz(s0)
    elif count == 2:
        count, s0, s1, v = _segment(s0, s1)
        s2 = s1
    else:
        count, s0, s1, s2, v = _triangle(s0, s1, s2)
    lower = 0.0
    iterations = 0
    ia, jb = s0[3], s0[4]
    while iterations < MAX_ITERATIONS:
        vv = _dot(v, v)
        if vv <= TOUCH_TOL * TOUCH_TOL:
            return OVERLAP, v, iterations, count, s0, s1, s2
        iterations += 1
        w = _support_graph(A, a_start, a_nbr, R, p, B, b_start, b_nbr, v, ia, jb)
        ia, jb = w[3], w[4]
        vw = _dot(v, w)
        norm = math.sqrt(vv)
        if vw > lower * norm:
            lower = vw / norm
        if vv - vw <= (ABS_TOL + REL_TOL * norm) * norm:
            break  # |v| - v·w/|v| within tolerance
        x = _xyz(w)
        if x == _xyz(s0) or (count > 1 and x == _xyz(s1)) or (count > 2 and x == _xyz(s2)):
            break  # no new point: converged to rounding
        if count == 1:
            count, s0, s1, u = _segment(s0, w)
            s2 = s1
        elif count == 2:
            count, s0, s1, s2, u = _triangle(s0, s1, w)
        else:
            inside, count, s0, s1, s2, u = _tetrahedron(s0, s1, s2, w)
            if inside:  # the origin is inside (s0, s1, s2, w); keep the old triangle
                return OVERLAP, v, iterations, 3, s0, s1, s2
        if _dot(u, u) >= vv:
            break  # no progress: converged to rounding
        v = u
    if _dot(v, v) <= TOUCH_TOL * TOUCH_TOL:
        return OVERLAP, v, iterations, count, s0, s1, s2
    return lower, v, iterations, count, s0, s1, s2


@njit
def _start(A, R, p, B):
    """A first search direction: X·A[0] - B[0] (a point of C), or x if that is zero."""
    a0, a1, a2 = A[0, 0], A[0, 1], A[0, 2]
    d = (
        R[0] * a0 + R[1] * a1 + R[2] * a2 + p[0] - B[0, 0],
        R[3] * a0 + R[4] * a1 + R[5] * a2 + p[1] - B[0, 1],
        R[6] * a0 + R[7] * a1 + R[8] * a2 + p[2] - B[0, 2],
    )
    if d == _ORIGIN:
        return (1.0, 0.0, 0.0)
    return d


@njit
def _pose(R, p):
    """(R, p) arrays as the row-major tuple and the vector tuple _support takes."""
    return (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2]), (p[0], p[1], p[2])


@njit
def _cold(A, R, p, B):
    """GJK from the support point of C in the direction of X·A[0] - B[0]."""
    s = _support(A, R, p, B, _start(A, R, p, B))
    return _gjk(A, R, p, B, 1, s, s, s)


@njit
def gjk_distance(A, B):
    """Distance [m] between conv(A) and conv(B), or ``OVERLAP`` (-1.0) when they meet.

    Args:
        A: (na, 3) float64 vertices [m].
        B: (nb, 3) float64 vertices [m], in the same frame as A.

    Returns:
        A lower bound on the distance within ``ABS_TOL + REL_TOL·d`` of it (see the module's
        contract), or -1.0 when the sets overlap or are within ``TOUCH_TOL``.
    """
    return _cold(A, _IDENTITY, _ORIGIN, B)[0]


@njit
def gjk_distance_transformed(A_local, R, p, B):
    """Distance [m] between conv(X·A_local) and conv(B), X = (R, p), without moving A_local.

    Args:
        A_local: (na, 3) float64 vertices in A's frame [m].
        R: (3, 3) float64 rotation of A's frame in B's frame (a = R·a_local + p).
        p: (3,) float64 position of A's frame origin in B's frame [m].
        B: (nb, 3) float64 vertices [m].

    Returns:
        As :func:`gjk_distance` on the transformed vertices.
    """
    Rt, pt = _pose(R, p)
    return _cold(A_local, Rt, pt, B)[0]


WARM_START_SIZE = 7
"""Length of a warm-start array: the simplex size and its (A, B) vertex index pairs."""


@njit
def gjk_distance_warm(A_local, R, p, B, simplex):
    """:func:`gjk_distance_transformed` started from the simplex the last call of the pair left.

    The simplex is kept as vertex indices, so it is rebuilt exactly at the new pose: for a
    pose that moved a little since the last query of the same pair (a closing step) it holds
    the closest features already and GJK needs one or two support scans instead of ~10.

    Args:
        A_local, R, p, B: as in :func:`gjk_distance_transformed`.
        simplex: (WARM_START_SIZE,) int64, in and out: [count, i0, j0, i1, j1, i2, j2], the
            last simplex's size (1-3) and the indices of its points' vertices in A_local and B;
            zeros (or anything invalid) for a cold start. Overwritten with this call's.

    Returns:
        As :func:`gjk_distance_transformed`.
    """
    Rt, pt = _pose(R, p)
    count = simplex[0]
    valid = 1 <= count <= 3
    for k in range(1, 2 * count + 1 if valid else 1, 2):
        if not (0 <= simplex[k] < A_local.shape[0] and 0 <= simplex[k + 1] < B.shape[0]):
            valid = False
    if valid:
        s0 = _point(A_local, Rt, pt, B, simplex[1], simplex[2])
        s1 = _point(A_local, Rt, pt, B, simplex[3], simplex[4]) if count > 1 else s0
        s2 = _point(A_local, Rt, pt, B, simplex[5], simplex[6]) if count > 2 else s1
        result = _gjk(A_local, Rt, pt, B, count, s0, s1, s2)
    else:
        result = _cold(A_local, Rt, pt, B)
    distance, _, _, count, s0, s1, s2 = result
    simplex[0] = count
    simplex[1], simplex[2] = s0[3], s0[4]
    simplex[3], simplex[4] = s1[3], s1[4]
    simplex[5], simplex[6] = s2[3], s2[4]
    return distance


@njit
def gjk_distance_graph(A_local, a_start, a_nbr, R, p, B, b_start, b_nbr, simplex):
    """:func:`gjk_distance_transformed` started from the simplex the last call of the pair left,
    each support point climbed over the sets' hull graphs (module docstring).

    The simplex is kept as vertex indices, so it is rebuilt exactly at the new pose: for a
    pose that moved a little since the last query of the same pair (a closing step) it holds
    the closest features already and GJK needs one or two support scans instead of ~10.

    Args:
        A_local, R, p, B: as in :func:`gjk_distance_transformed`.
        a_start, a_nbr, b_start, b_nbr: the sets' hull graphs (:func:`hull_graph`; NO_GRAPH
            for a set scanned).
        simplex: (WARM_START_SIZE,) int64, in and out: [count, i0, j0, i1, j1, i2, j2], the
            last simplex's size (1-3) and the indices of its points' vertices in A_local and B;
            zeros (or anything invalid) for a cold start. Overwritten with this call's.

    Returns:
        As :func:`gjk_distance_transformed`.
    """
    Rt, pt = _pose(R, p)
    count = simplex[0]
    valid = 1 <= count <= 3
    for k in range(1, 2 * count + 1 if valid else 1, 2):
        if not (0 <= simplex[k] < A_local.shape[0] and 0 <= simplex[k + 1] < B.shape[0]):
            valid = False
    if valid:
        s0 = _point(A_local, Rt, pt, B, simplex[1], simplex[2])
        s1 = _point(A_local, Rt, pt, B, simplex[3], simplex[4]) if count > 1 else s0
        s2 = _point(A_local, Rt, pt, B, simplex[5], simplex[6]) if count > 2 else s1
        result = _gjk_graph(A_local, a_start, a_nbr, Rt, pt, B, b_start, b_nbr, count, s0, s1, s2)
    else:
        s = _support_graph(A_local, a_start, a_nbr, Rt, pt, B, b_start, b_nbr, _start(A_local, Rt, pt, B), 0, 0)
        result = _gjk_graph(A_local, a_start, a_nbr, Rt, pt, B, b_start, b_nbr, 1, s, s, s)
    distance, _, _, count, s0, s1, s2 = result
    simplex[0] = count
    simplex[1], simplex[2] = s0[3], s0[4]
    simplex[3], simplex[4] = s1[3], s1[4]
    simplex[5], simplex[6] = s2[3], s2[4]
    return distance
