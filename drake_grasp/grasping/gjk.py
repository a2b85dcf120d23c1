"""The Euclidean distance between two convex polytopes given by their vertices: compiled GJK.

The closing sweep advances finger links toward the object's convex pieces by conservative
advancement, which needs, thousands of times per second, the distance between a link's convex
shape and a piece, both given as vertex sets (a box's 8 corners, hulls of up to a few hundred
vertices). This module computes it with the Gilbert–Johnson–Keerthi algorithm in numba
(``nopython``; every function here can be called from other compiled functions and allocates
nothing: points are tuples of three floats).

Algorithm (Gilbert, Johnson, Keerthi 1988; the termination and the simplex sub-algorithm follow
Montanari, Petrinic, Barbieri 2017, "Improving the GJK algorithm for faster and more reliable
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
  exceeds the true distance (up to the rounding of a dot product, ~1e-16 m at metre scale);
  on convergence it is within ``ABS_TOL + REL_TOL·d`` of it (polytopes converge exactly in a
  few iterations: 1e-12 m + 1e-10·d). On the iteration cap it is still a lower bound.
* overlapping sets, or sets closer than ``TOUCH_TOL`` (1e-12 m): ``OVERLAP`` (-1.0).

Inputs are not validated here (the callers do it once, outside the hot loop): vertex arrays are
(n, 3) float64, n ≥ 1, finite; duplicate, coplanar and collinear vertices are fine. Lengths in
[m]; the tolerances are absolute, sized for objects of 1 mm to 2 m near the origin.
"""

from __future__ import annotations

import math

from drake_grasp.compiled import njit

__all__ = [
    "gjk_distance",
    "gjk_distance_transformed",
    "OVERLAP",
    "TOUCH_TOL",
    "ABS_TOL",
    "REL_TOL",
    "MAX_ITERATIONS",
]

OVERLAP = -1.0
"""Returned when the sets overlap or are closer than ``TOUCH_TOL``."""
TOUCH_TOL = 1e-12
"""[m] An upper bound on the distance at or below which the sets count as touching."""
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
_ORIGIN = (0.0, 0.0, 0.0)


@njit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit
def _volume(a, b, c, d):
    """Six times the signed volume of the tetrahedron (a, b, c, d)."""
    return _dot(_sub(b, a), _cross(_sub(c, a), _sub(d, a)))


@njit
def _argmax(V, d0, d1, d2):
    """Index of the row of V (n, 3) with the largest dot product with (d0, d1, d2)."""
    best = -math.inf
    k = 0
    for i in range(V.shape[0]):
        s = d0 * V[i, 0] + d1 * V[i, 1] + d2 * V[i, 2]
        if s > best:
            best = s
            k = i
    return k


@njit
def _support(A, R, p, B, v):
    """The point s_A(-v) - s_B(v) of C = X·A - B, X = (R, p), with the row-major 3×3 R."""
    # A's support in direction -v, searched in A's frame along -Rᵀv.
    i = _argmax(
        A,
        -(R[0] * v[0] + R[3] * v[1] + R[6] * v[2]),
        -(R[1] * v[0] + R[4] * v[1] + R[7] * v[2]),
        -(R[2] * v[0] + R[5] * v[1] + R[8] * v[2]),
    )
    j = _argmax(B, v[0], v[1], v[2])
    a0, a1, a2 = A[i, 0], A[i, 1], A[i, 2]
    return (
        R[0] * a0 + R[1] * a1 + R[2] * a2 + p[0] - B[j, 0],
        R[3] * a0 + R[4] * a1 + R[5] * a2 + p[1] - B[j, 1],
        R[6] * a0 + R[7] * a1 + R[8] * a2 + p[2] - B[j, 2],
    )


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
        return 1, b, b, b
    if t <= 0.0:
        return 1, a, a, a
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
    count, s0, s1, v = 1, c, c, c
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
    count, s0, s1, s2, v = 1, d, d, d, d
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
def _gjk(A, R, p, B, d):
    """GJK on C = X·A - B from the search direction d (a nonzero vector, roughly from B to A).

    Returns (distance, v): the distance as in the module's contract and the last closest point
    v of C (the separating direction, from B toward A).
    """
    # The simplex starts as the support point of C in direction -d.
    v = _support(A, R, p, B, d)
    count, s0, s1, s2 = 1, v, v, v
    lower = 0.0
    for _ in range(MAX_ITERATIONS):
        vv = _dot(v, v)
        if vv <= TOUCH_TOL * TOUCH_TOL:
            return OVERLAP, v
        w = _support(A, R, p, B, v)
        vw = _dot(v, w)
        norm = math.sqrt(vv)
        if vw > lower * norm:
            lower = vw / norm
        if vv - vw <= (ABS_TOL + REL_TOL * norm) * norm:
            break  # |v| - v·w/|v| within tolerance
        if w == s0 or (count > 1 and w == s1) or (count > 2 and w == s2):
            break  # no new point: converged to rounding
        if count == 1:
            count, s0, s1, u = _segment(s0, w)
            s2 = s1
        elif count == 2:
            count, s0, s1, s2, u = _triangle(s0, s1, w)
        else:
            inside, count, s0, s1, s2, u = _tetrahedron(s0, s1, s2, w)
            if inside:
                return OVERLAP, v
        if _dot(u, u) >= vv:
            break  # no progress: converged to rounding
        v = u
    if _dot(v, v) <= TOUCH_TOL * TOUCH_TOL:
        return OVERLAP, v
    return lower, v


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
    d = (A[0, 0] - B[0, 0], A[0, 1] - B[0, 1], A[0, 2] - B[0, 2])
    if d == _ORIGIN:
        d = (1.0, 0.0, 0.0)
    return _gjk(A, _IDENTITY, _ORIGIN, B, d)[0]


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
    Rt = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    pt = (p[0], p[1], p[2])
    a0 = A_local[0, 0], A_local[0, 1], A_local[0, 2]
    d = (
        Rt[0] * a0[0] + Rt[1] * a0[1] + Rt[2] * a0[2] + pt[0] - B[0, 0],
        Rt[3] * a0[0] + Rt[4] * a0[1] + Rt[5] * a0[2] + pt[1] - B[0, 1],
        Rt[6] * a0[0] + Rt[7] * a0[1] + Rt[8] * a0[2] + pt[2] - B[0, 2],
    )
    if d == _ORIGIN:
        d = (1.0, 0.0, 0.0)
    return _gjk(A_local, Rt, pt, B, d)[0]
