"""drake_grasp.grasping.gjk against Drake's SceneGraph, a certified convex program and brute force.

Three independent references:

* ``certified``: the distance as the second-order cone program min ‖Aᵀλ - Bᵀμ‖ over the two
  simplices (Drake's MathematicalProgram, Clarabel), polished by least squares on the
  solution's support, and bracketed by a certificate: the upper bound is ‖x - y‖ of a feasible
  pair, the lower bound min_i u·a_i - max_j u·b_j for a unit vector u (valid for any u). The
  truth lies in [lower, upper]; where the bracket is tight it is known.
* ``brute_force``: for disjoint sets, the least vertex–triangle, triangle–vertex and edge–edge
  distance in closed form: exact to rounding, also for (nearly) parallel faces and edges at
  tiny gaps, where the SOCP's bracket is loose.
* SceneGraph's ``ComputeSignedDistancePairClosestPoints`` on ``Box`` and ``Convex`` geometries
  of free bodies at random poses (FCL's GJK); where it disagrees, the two above arbitrate.

The safety contract (a returned distance never exceeds the truth by more than 1e-12 m) is
checked on every pair whose truth is known.
"""

import itertools

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import Box, Convex
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import SpatialInertia
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import ConvexHull

from conftest import tries
from drake_grasp.compiled import njit
from drake_grasp.errors import InputError
from drake_grasp.grasping.gjk import (
    WARM_START_SIZE,
    gjk_distance,
    gjk_distance_transformed,
    gjk_distance_warm,
    vertex_array,
)

SAFE = 1e-12  # [m] the most a returned distance may exceed the truth
AGREE_ABS, AGREE_REL = 1e-9, 1e-9  # [m], [-] agreement with a reference


def _agree(d, ref):
    return abs(d - ref) <= AGREE_ABS + AGREE_REL * abs(ref)


def _box(half):
    return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * half


def _random_rotation(rng):
    q = rng.normal(size=4)
    return RotationMatrix(Quaternion(q / np.linalg.norm(q)))


def _rotation_about(axis, angle):
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


# ---------------------------------------------------------------------------------------------
# The certified reference


def _lower_bound(A, B, u):
    """A certificate: every point of conv(A) - conv(B) is at least this far along unit u."""
    return float(np.min(A @ u) - np.max(B @ u))


def certified(A, B):
    """(lower, upper) bounds on the distance between conv(A) and conv(B), from an SOCP."""
    centre = B.mean(axis=0)  # the distance in coordinates centred on B: better conditioned
    A, B = A - centre, B - centre
    na, nb = len(A), len(B)
    prog = MathematicalProgram()
    lam = prog.NewContinuousVariables(na, "lam")
    mu = prog.NewContinuousVariables(nb, "mu")
    t = prog.NewContinuousVariables(1, "t")[0]
    M = np.hstack([A.T, -B.T])
    x = np.concatenate([lam, mu])
    # t >= ‖M x‖ as a Lorentz cone on (t, M x).
    prog.AddLorentzConeConstraint(
        np.vstack([np.eye(1, na + nb + 1, na + nb), np.hstack([M, np.zeros((3, 1))])]),
        np.zeros(4),
        np.concatenate([x, [t]]),
    )
    prog.AddLinearCost(t)
    prog.AddLinearEqualityConstraint(np.ones((1, na)), [1.0], lam)
    prog.AddLinearEqualityConstraint(np.ones((1, nb)), [1.0], mu)
    prog.AddBoundingBoxConstraint(0.0, 1.0, x)
    options = SolverOptions()
    for name in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        options.SetOption(ClarabelSolver.id(), name, 1e-12)
    result = ClarabelSolver().Solve(prog, None, options)
    assert result.is_success(), result.get_solution_result()
    raw = result.GetSolution(x)

    def pair_bounds(z):
        z = np.clip(z, 0.0, None)
        za, zb = z[:na], z[na:]
        if za.sum() <= 0 or zb.sum() <= 0:
            return -np.inf, np.inf
        gap = A.T @ (za / za.sum()) - B.T @ (zb / zb.sum())
        upper = float(np.linalg.norm(gap))
        lower = _lower_bound(A, B, gap / upper) if upper > 0 else -np.inf
        return lower, upper

    lower, upper = pair_bounds(raw)
    # Polish: the least-squares problem on a candidate support (the solution's, or the
    # vertices near the supporting planes normal to the best direction so far), as min over
    # affine weights of ‖(a0 - b0) + Σ λ_i (a_i - a0) - Σ μ_j (b_j - b0)‖ = ‖base + D w‖.
    # Lower bounds come from its residual's direction and from the normals of the spans of
    # both supports and of each (exact to rounding for parallel faces and for a vertex on a
    # face, however small the gap); upper bounds from its weights when they are feasible.
    scale = np.abs(A).max() + np.abs(B).max()
    for tol in (None, 1e-5, 1e-7, 1e-9, 1e-11):
        gap = M @ raw
        for _ in range(1 if tol is None else 3):
            if tol is None:
                ia, ib = np.flatnonzero(raw[:na] > 1e-7 * raw.max()), np.flatnonzero(raw[na:] > 1e-7 * raw.max())
            else:
                if np.linalg.norm(gap) == 0:
                    break
                u = gap / np.linalg.norm(gap)
                da, db = A @ u, B @ u
                ia = np.flatnonzero(da <= da.min() + tol * scale)
                ib = np.flatnonzero(db >= db.max() - tol * scale)
            if not len(ia) or not len(ib):
                break
            D = np.hstack([(A[ia[1:]] - A[ia[0]]).T, -(B[ib[1:]] - B[ib[0]]).T])
            base = A[ia[0]] - B[ib[0]]
            w = np.linalg.lstsq(D, -base, rcond=None)[0] if D.shape[1] else np.zeros(0)
            gap = base + D @ w
            directions = [gap]
            for span in (D, D[:, : len(ia) - 1], D[:, len(ia) - 1:]):  # both sets', A's, B's
                if span.shape[1] >= 2:
                    normal = np.linalg.svd(span)[0][:, -1]
                    directions.append(normal if normal @ gap >= 0 else -normal)
            for g in directions:
                if np.linalg.norm(g) > 0:
                    lower = max(lower, _lower_bound(A, B, g / np.linalg.norm(g)))
            la = np.concatenate([[1 - w[: len(ia) - 1].sum()], w[: len(ia) - 1]])
            mb = np.concatenate([[1 - w[len(ia) - 1:].sum()], w[len(ia) - 1:]])
            if la.min() >= -1e-12 and mb.min() >= -1e-12:
                z = np.zeros(na + nb)
                z[ia], z[na + ib] = la, mb
                upper = min(upper, pair_bounds(z)[1])
    return lower, upper


def _point_segment(P, S0, S1):
    """Distances from points P (k, 3) to segments [S0, S1] (k, 3), row by row."""
    d = S1 - S0
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", P - S0, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(P - S0 - t[:, None] * d, axis=1)


def _point_triangle(P, T0, T1, T2):
    """Distances from points P (k, 3) to triangles (T0, T1, T2) (k, 3), row by row."""
    edges = np.minimum.reduce([_point_segment(P, T0, T1), _point_segment(P, T1, T2), _point_segment(P, T2, T0)])
    n = np.cross(T1 - T0, T2 - T0)
    nn = np.einsum("ij,ij->i", n, n)
    # inside when P's projection is on the inner side of all three edges
    # the plane distance only where the normal is well defined (smallest angle > 1e-6 rad)
    inside = nn > 1e-12 * np.einsum("ij,ij->i", T1 - T0, T1 - T0) * np.einsum("ij,ij->i", T2 - T0, T2 - T0)
    for a, b in ((T0, T1), (T1, T2), (T2, T0)):
        inside &= np.einsum("ij,ij->i", np.cross(b - a, P - a), n) >= 0
    plane = np.abs(np.einsum("ij,ij->i", P - T0, n)) / np.sqrt(np.where(nn > 0, nn, 1.0))
    return np.where(inside, np.minimum(plane, edges), edges)


def _segment_segment(P0, P1, Q0, Q1):
    """Distances between segments [P0, P1] and [Q0, Q1] (k, 3), row by row.

    The closest parameters of the two lines clamped to the segments (Ericson, Real-Time
    Collision Detection §5.1.9), then the distance between those points: any parameters give
    a distance at or above the truth, so nearly parallel segments cannot come out too close.
    """
    ends = np.minimum.reduce([_point_segment(P0, Q0, Q1), _point_segment(P1, Q0, Q1),
                              _point_segment(Q0, P0, P1), _point_segment(Q1, P0, P1)])
    d1, d2, r = P1 - P0, Q1 - Q0, P0 - Q0
    a, e, b = (np.einsum("ij,ij->i", x, y) for x, y in ((d1, d1), (d2, d2), (d1, d2)))
    c, f = np.einsum("ij,ij->i", d1, r), np.einsum("ij,ij->i", d2, r)
    den = a * e - b * b
    ok = (den > 0) & (a > 0) & (e > 0)
    s = np.clip(np.where(ok, (b * f - c * e) / np.where(ok, den, 1.0), 0.0), 0.0, 1.0)
    t = (b * s + f) / np.where(e > 0, e, 1.0)
    low, high = t < 0, t > 1
    t = np.clip(t, 0.0, 1.0)
    s = np.where(low, np.clip(-c / np.where(a > 0, a, 1.0), 0, 1), s)
    s = np.where(high, np.clip((b - c) / np.where(a > 0, a, 1.0), 0, 1), s)
    inner = np.linalg.norm(P0 + s[:, None] * d1 - Q0 - t[:, None] * d2, axis=1)
    return np.minimum(np.where(ok, inner, np.inf), ends)


def _features(P):
    """Triangles and edges covering conv(P)'s boundary: all of them for small sets."""
    n = len(P)
    if n <= 12:
        tri = np.array(list(itertools.combinations(range(n), 3)), int).reshape(-1, 3)
    else:
        tri = ConvexHull(P).simplices
    edges = np.unique(np.sort(np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1), axis=0)
    if n == 2:
        edges = np.array([[0, 1]])
    return tri, edges


def brute_force(A, B):
    """The distance between disjoint conv(A) and conv(B) by enumerating feature pairs.

    Closest points of disjoint polytopes can be taken vertex–triangle, triangle–vertex or
    edge–edge; each distance is a closed form (plane, line or point distance), exact to
    rounding also for parallel faces. Not meaningful for overlapping sets.
    """
    centre = B.mean(axis=0)
    A, B = A - centre, B - centre
    best = np.linalg.norm(A[:, None, :] - B[None, :, :], axis=2).min()
    for P, Q in ((A, B), (B, A)):
        tri, _ = _features(Q)
        if len(tri):
            i, k = np.meshgrid(np.arange(len(P)), np.arange(len(tri)), indexing="ij")
            i, k = i.ravel(), k.ravel()
            best = min(best, _point_triangle(P[i], Q[tri[k, 0]], Q[tri[k, 1]], Q[tri[k, 2]]).min())
    ea, eb = _features(A)[1], _features(B)[1]
    if len(ea) and len(eb):
        i, k = np.meshgrid(np.arange(len(ea)), np.arange(len(eb)), indexing="ij")
        i, k = i.ravel(), k.ravel()
        best = min(best, _segment_segment(A[ea[i, 0]], A[ea[i, 1]], B[eb[k, 0]], B[eb[k, 1]]).min())
    for P, Q in ((A, B), (B, A)):  # a vertex against an edge (sets of two points have no triangle)
        _, e = _features(Q)
        if len(e):
            i, k = np.meshgrid(np.arange(len(P)), np.arange(len(e)), indexing="ij")
            best = min(best, _point_segment(P[i.ravel()], Q[e[k.ravel(), 0]], Q[e[k.ravel(), 1]]).min())
    return float(best)


def _below_allowed(A, B, exact):
    """How far below the exact distance gjk may land: ABS_TOL + REL_TOL·d, plus the rounding of
    its direction, ε·r/d (r: the coordinates' magnitude), times the sets' extent L."""
    r = max(np.abs(A).max(), np.abs(B).max())
    L = np.ptp(np.vstack([A, B]), axis=0).max()
    return 1e-12 + 1e-10 * exact + 4 * np.finfo(float).eps * r * L / exact


def _check_against_brute_force(d, A, B):
    """The contract against the exact distance: at most SAFE above it, within tolerance below."""
    exact = brute_force(A, B)
    assert d >= 0 and d <= exact + SAFE, (d, exact, d - exact)
    assert d >= exact - _below_allowed(A, B, exact), (d, exact, d - exact, _below_allowed(A, B, exact))
    return exact


def _check(A, B, tight=1e-12):
    """Compares gjk_distance with both references; returns (distance, lower, upper)."""
    d = gjk_distance(A, B)
    lower, upper = certified(A, B)
    assert d <= max(upper, 0.0) + SAFE, (d, lower, upper)
    if upper - lower <= tight:  # the truth is known to within `tight`
        assert d <= max(lower, 0.0) + SAFE, (d, lower, upper)  # the safety contract
        if upper <= 1e-12:
            assert d <= 1e-12, (d, lower, upper)
        elif lower > 1e-12:
            assert d >= 0 and _agree(d, upper), (d, lower, upper)
    if lower > 1e-9:  # disjoint beyond doubt
        _check_against_brute_force(d, A, B)
    return d, lower, upper


# ---------------------------------------------------------------------------------------------
# Small random sets, degenerate ones included, against both references

def _random_set(rng, kind, scale):
    n = int(rng.integers(1, 9))
    P = rng.normal(size=(n, 3))
    if kind == "collinear":
        P = np.outer(rng.normal(size=n), rng.normal(size=3)) + rng.normal(size=3)
    elif kind == "coplanar":
        P = rng.normal(size=(n, 2)) @ rng.normal(size=(2, 3)) + rng.normal(size=3)
    elif kind == "point":
        P = rng.normal(size=(1, 3))
    elif kind == "duplicates":
        P = np.repeat(P, rng.integers(1, 4, size=n), axis=0)
        rng.shuffle(P)
    return np.ascontiguousarray(P * scale)


KINDS = ("general", "collinear", "coplanar", "point", "duplicates")


@pytest.mark.parametrize("kind", KINDS)
def test_small_sets_match_the_references(kind):
    rng = np.random.default_rng(KINDS.index(kind))
    checked = overlapping = 0
    for _ in range(120):
        scale = 10.0 ** rng.uniform(-3, 0.3)  # 1 mm .. 2 m
        A = _random_set(rng, kind, scale)
        B = _random_set(rng, rng.choice(KINDS), scale) + rng.normal(size=3) * scale * rng.uniform(0, 3)
        d, lower, upper = _check(A, B)
        checked += upper - lower <= 1e-12
        overlapping += d < 0
        if d < 0:
            assert lower <= 1e-9 * scale, (d, lower, upper)  # overlap is not claimed falsely
    assert checked >= 100, checked  # the reference was tight on most pairs


def test_coplanar_sets_in_one_plane():
    """Both sets in the same plane: a flat Minkowski difference, overlapping or not."""
    rng = np.random.default_rng(7)
    signs = set()
    for _ in range(100):
        basis = np.linalg.qr(rng.normal(size=(3, 3)))[0][:2]
        A = rng.normal(size=(6, 2)) @ basis
        B = (rng.normal(size=(6, 2)) + rng.normal(size=2) * 2) @ basis
        d, lower, upper = _check(np.ascontiguousarray(A), np.ascontiguousarray(B))
        signs.add(d < 0)
    assert signs == {True, False}


def test_a_point_inside_and_on_a_box():
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * 0.05
    assert gjk_distance(np.zeros((1, 3)), corners) == -1.0
    assert gjk_distance(corners, np.array([[0.0, 0.02, -0.03]])) == -1.0
    assert gjk_distance(np.array([[0.05, 0.01, 0.02]]), corners) <= 1e-12  # on a face
    assert gjk_distance(np.array([[0.05, 0.05, 0.05]]), corners) <= 1e-12  # on a corner
    d = gjk_distance(np.array([[0.08, 0.09, 0.05]]), corners)
    assert abs(d - np.hypot(0.03, 0.04)) <= 1e-15


# ---------------------------------------------------------------------------------------------
# Boxes (parallel faces: the closing loop's common case) and other hard cases

@pytest.mark.parametrize("gap", [1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1])
def test_parallel_box_faces(gap):
    """A finger box closing flat onto a cube face, offset sideways, in a random common frame."""
    rng = np.random.default_rng(int(-np.log10(gap)))
    cube = _box(np.array([0.03, 0.03, 0.03]))
    finger = _box(np.array([0.005, 0.01, 0.025]))
    for _ in range(50):
        shift = np.array([0.03 + 0.005 + gap, *rng.uniform(-0.03, 0.03, size=2)])
        R = _random_rotation(rng)
        p = rng.uniform(-1, 1, size=3)
        A = np.ascontiguousarray((finger + shift) @ R.matrix().T + p)
        B = np.ascontiguousarray(cube @ R.matrix().T + p)
        d = gjk_distance(A, B)
        assert d <= gap + SAFE and _agree(d, gap), (d, gap)
        assert _agree(gjk_distance(B, A), gap)


def test_touching_and_overlapping_boxes():
    rng = np.random.default_rng(3)
    cube = _box(np.array([0.03, 0.03, 0.03]))
    for _ in range(100):
        R = _random_rotation(rng).matrix()
        p = rng.uniform(-1, 1, size=3)
        side = rng.uniform(-0.03, 0.03, size=2)
        touching = _box(np.array([0.01, 0.01, 0.01])) + [0.04, *side]
        overlapping = touching - [rng.uniform(1e-6, 0.02), 0.0, 0.0]
        B = np.ascontiguousarray(cube @ R.T + p)
        assert gjk_distance(np.ascontiguousarray(touching @ R.T + p), B) <= 1e-12
        assert gjk_distance(np.ascontiguousarray(overlapping @ R.T + p), B) == -1.0


@pytest.mark.parametrize("tilt", [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-2])
def test_nearly_parallel_box_faces_match_brute_force(tilt):
    """A finger face tilted by `tilt` [rad] over a cube face, gaps 0.1 µm .. 1 mm, 1 m off the origin."""
    rng = np.random.default_rng(17)
    cube = _box(np.full(3, 0.03))
    finger = _box(np.array([0.005, 0.01, 0.025]))
    for gap in (1e-7, 1e-5, 1e-3):
        for _ in range(10):
            Q = _rotation_about(rng.normal(size=3), tilt)
            A = finger @ Q.T + [0.035 + gap + 0.03 * np.sin(tilt), *rng.uniform(-0.02, 0.02, size=2)]
            R, p = _random_rotation(rng).matrix(), rng.uniform(-1, 1, size=3)
            A, B = np.ascontiguousarray(A @ R.T + p), np.ascontiguousarray(cube @ R.T + p)
            _check_against_brute_force(gjk_distance(A, B), A, B)
            _check_against_brute_force(gjk_distance(B, A), B, A)


def test_parallel_box_edges_match_brute_force():
    """Two boxes turned 45° about z: vertical edges facing each other, parallel."""
    rng = np.random.default_rng(19)
    turn = _rotation_about(np.array([0.0, 0.0, 1.0]), np.pi / 4)
    A0 = _box(np.array([0.01, 0.01, 0.03])) @ turn.T
    B0 = _box(np.array([0.02, 0.02, 0.02])) @ turn.T
    for gap in (1e-7, 1e-5, 1e-3, 1e-2):
        for _ in range(10):
            B1 = B0 + [(0.01 + 0.02) * np.sqrt(2) + gap, 0.0, rng.uniform(-0.02, 0.02)]
            R = _random_rotation(rng).matrix()
            A, B = np.ascontiguousarray(A0 @ R.T), np.ascontiguousarray(B1 @ R.T)
            exact = _check_against_brute_force(gjk_distance(A, B), A, B)
            assert abs(exact - gap) <= 1e-15 + 1e-12 * gap


def test_a_millimetre_box_near_a_two_metre_hull():
    """Scale ratio 2000, 300-vertex hull, gaps 0.1 µm .. 1 cm found by bisection."""
    rng = np.random.default_rng(23)
    points = rng.normal(size=(900, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    hull = points[ConvexHull(points).vertices][:300]
    hull = np.ascontiguousarray(hull[ConvexHull(hull).vertices])  # radius 1 m
    for _ in range(30):
        small = _box(np.full(3, 0.0005)) @ _random_rotation(rng).matrix().T
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        gap = 10 ** rng.uniform(-7, -2)
        lo, hi = 0.0, 3.0
        for _ in range(80):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if gjk_distance(small + mid * u, hull) < gap else (lo, mid)
        A = np.ascontiguousarray(small + hi * u)
        exact = _check_against_brute_force(gjk_distance(A, hull), A, hull)
        assert abs(exact - gap) <= 1e-6 * gap  # the bisection found the gap asked for


@pytest.mark.parametrize("thickness", [0.0, 1e-12, 1e-9, 1e-6])
def test_slivers_match_brute_force(thickness):
    """Nearly flat point sets (5 cm wide, `thickness` [m] thick) in crossing planes."""
    rng = np.random.default_rng(29)
    done = 0
    for _ in tries(lambda: done < 20):
        A = rng.normal(size=(8, 3)) * [0.05, 0.05, thickness] @ _random_rotation(rng).matrix().T
        B = rng.normal(size=(8, 3)) * [0.05, thickness, 0.05] + rng.normal(size=3) * 0.05
        A, B = np.ascontiguousarray(A), np.ascontiguousarray(B)
        lower, upper = certified(A, B)
        if lower <= 1e-9:
            continue  # overlapping: the small-set tests cover those
        _check_against_brute_force(gjk_distance(A, B), A, B)
        done += 1


def test_small_sets_far_from_the_origin():
    """Millimetre sets 2 m from the origin: the tolerances are absolute, rounding is not."""
    rng = np.random.default_rng(31)
    done = 0
    for _ in tries(lambda: done < 50):
        offset = rng.normal(size=3) * 2
        A = np.ascontiguousarray(rng.normal(size=(10, 3)) * 0.001 + offset)
        B = np.ascontiguousarray(rng.normal(size=(10, 3)) * 0.001 + offset + rng.normal(size=3) * 0.004)
        if certified(A, B)[0] <= 1e-9:
            continue
        _check_against_brute_force(gjk_distance(A, B), A, B)
        done += 1


# ---------------------------------------------------------------------------------------------
# The transformed variant

def test_transformed_equals_plain_on_moved_vertices():
    rng = np.random.default_rng(11)
    for _ in range(300):
        A = rng.normal(size=(int(rng.integers(1, 40)), 3)) * 0.1
        B = rng.normal(size=(int(rng.integers(1, 40)), 3)) * 0.1 + rng.normal(size=3) * 0.3
        R = _random_rotation(rng).matrix()
        p = rng.normal(size=3) * 0.2
        plain = gjk_distance(np.ascontiguousarray(A @ R.T + p), B)
        moved = gjk_distance_transformed(A, R, p, B)
        assert (plain < 0) == (moved < 0)
        assert abs(plain - moved) <= 1e-12, (plain, moved)


# ---------------------------------------------------------------------------------------------
# Against SceneGraph

def _scene_shapes(rng):
    """(shape, local vertices) for boxes and random hulls of 4..300 vertices, 1 mm .. 2 m."""
    shapes = []
    for size in (0.002, 0.02, 0.05, 0.1, 0.5, 1.5):
        half = rng.uniform(0.2, 1.0, size=3) * size / 2
        shapes.append((Box(*(2 * half)), _box(half)))
    for k, n in enumerate((4, 8, 12, 20, 50, 50, 100, 150, 300, 300)):
        size = (0.001, 0.01, 0.03, 0.05, 0.08, 0.2, 0.1, 0.4, 0.06, 2.0)[k]
        points = rng.normal(size=(n * 3, 3)) * rng.uniform(0.3, 1.0, size=3)
        if k % 2:
            points /= np.linalg.norm(points, axis=1, keepdims=True)  # round hulls
        points = points * size / 2
        hull = points[ConvexHull(points).vertices]
        shapes.append((Convex(hull.T.copy(), f"hull{k}"), np.ascontiguousarray(hull)))
    return shapes


def build_scene():
    """A plant with one free body per shape of ``_scene_shapes`` and its SceneGraph."""
    rng = np.random.default_rng(2026)
    shapes = _scene_shapes(rng)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    bodies, ids = [], []
    for k, (shape, _) in enumerate(shapes):
        body = plant.AddRigidBody(f"body{k}", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
        ids.append(plant.RegisterCollisionGeometry(body, RigidTransform(), shape, f"g{k}", CoulombFriction(1, 1)))
        bodies.append(body)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return dict(
        plant=plant,
        scene_graph=scene_graph,
        context=context,
        plant_context=plant.GetMyContextFromRoot(context),
        sg_context=scene_graph.GetMyContextFromRoot(context),
        bodies=bodies,
        ids=ids,
        vertices=[v for _, v in shapes],
    )


@pytest.fixture(scope="module")
def scene():
    return build_scene()


def _scene_graph_distance(scene, i, j, X_WA, X_WB):
    plant, pc = scene["plant"], scene["plant_context"]
    plant.SetFreeBodyPose(pc, scene["bodies"][i], X_WA)
    plant.SetFreeBodyPose(pc, scene["bodies"][j], X_WB)
    query = scene["scene_graph"].get_query_output_port().Eval(scene["sg_context"])
    return query.ComputeSignedDistancePairClosestPoints(scene["ids"][i], scene["ids"][j]).distance


def _ours(scene, i, j, X_WA, X_WB):
    X_BA = X_WB.inverse() @ X_WA
    return gjk_distance_transformed(
        scene["vertices"][i], X_BA.rotation().matrix(), X_BA.translation(), scene["vertices"][j]
    )


def test_random_pairs_match_scene_graph(scene):
    """Random shapes at random poses, from deep overlap to well apart.

    Where SceneGraph and we disagree (FCL's GJK overestimates some Box–Convex and Box–Box
    distances, flexible-collision-library/fcl#508), the certified distance arbitrates and we
    must match it.
    """
    rng = np.random.default_rng(5)
    n = len(scene["ids"])
    size = [np.ptp(v, axis=0).max() for v in scene["vertices"]]
    disjoint = overlapping = 0
    disagreements = []
    for _ in tries(lambda: disjoint < 1000 or overlapping < 100, cap=5000):
        i, j = rng.choice(n, size=2, replace=False)
        X_WA = RigidTransform(_random_rotation(rng), rng.uniform(-0.5, 0.5, size=3))
        reach = (size[i] + size[j]) / 2 * rng.uniform(0.0, 1.6)
        u = rng.normal(size=3)
        X_WB = RigidTransform(_random_rotation(rng), X_WA.translation() + reach * u / np.linalg.norm(u))
        ref = _scene_graph_distance(scene, i, j, X_WA, X_WB)
        ours = _ours(scene, i, j, X_WA, X_WB)
        if abs(ref) <= 1e-9:
            continue  # touching within SceneGraph's rounding: decided by the tests above
        disjoint += ref > 0
        overlapping += ref < 0
        agree = _agree(ours, ref) and ours <= ref + SAFE if ref > 0 else ours == -1.0
        if not agree:
            disagreements.append((i, j, X_WA, X_WB, ref, ours))
    for i, j, X_WA, X_WB, ref, ours in disagreements:
        A = np.ascontiguousarray(scene["vertices"][i] @ X_WA.rotation().matrix().T + X_WA.translation())
        B = np.ascontiguousarray(scene["vertices"][j] @ X_WB.rotation().matrix().T + X_WB.translation())
        lower, upper = certified(A, B)
        context = (i, j, ref, ours, lower, upper)
        if upper <= 1e-12:  # they overlap or touch: SceneGraph saw a gap
            assert ours <= 1e-12, context
        else:
            assert upper - lower <= 1e-9 * upper, context  # the truth is known
            assert ours <= lower + SAFE and _agree(ours, upper), context
    assert len(disagreements) <= 0.02 * disjoint, len(disagreements)


def test_box_faces_match_scene_graph(scene):
    """Two boxes of the scene face to face, parallel, at gaps 1 µm .. 10 cm."""
    boxes = [k for k, v in enumerate(scene["vertices"]) if len(v) == 8][1:5]
    rng = np.random.default_rng(9)
    for gap in (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1):
        for _ in range(10):
            i, j = rng.choice(boxes, size=2, replace=False)
            hi, hj = scene["vertices"][i].max(axis=0), scene["vertices"][j].max(axis=0)
            R = _random_rotation(rng)
            X_WA = RigidTransform(R, rng.uniform(-0.5, 0.5, size=3))
            offset = [hi[0] + hj[0] + gap, *rng.uniform(-1, 1, size=2) * hj[1:] * 0.5]
            X_WB = X_WA @ RigidTransform(offset)
            ref = _scene_graph_distance(scene, i, j, X_WA, X_WB)
            ours = _ours(scene, i, j, X_WA, X_WB)
            assert ours <= gap + SAFE and _agree(ours, gap), (gap, ours)
            assert _agree(ref, gap), (gap, ref)  # SceneGraph agrees on these too


# ---------------------------------------------------------------------------------------------
# The warm start, and calls from compiled code

@njit(cache=False)  # a cached caller would keep a stale copy of gjk's code (numba#1833)
def _closing_sweep(A, R, p, B, simplex, out_warm, out_cold):
    """Distances along a pose sequence from compiled code, warm and cold."""
    for k in range(R.shape[0]):
        out_warm[k] = gjk_distance_warm(A, R[k], p[k], B, simplex)
        out_cold[k] = gjk_distance_transformed(A, R[k], p[k], B)


def _sweep_poses(n, start, end):
    """n poses from `start` toward `end` (RigidTransforms), rotation and position interpolated."""
    q0 = start.rotation().ToQuaternion().wxyz()
    q1 = end.rotation().ToQuaternion().wxyz()
    q1 = q1 if q0 @ q1 >= 0 else -q1
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    for k, s in enumerate(1 - 0.5 ** np.arange(n)):  # halving steps, as conservative advancement
        q = (1 - s) * q0 + s * q1
        R[k] = RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()
        p[k] = (1 - s) * start.translation() + s * end.translation()
    return R, p


def test_warm_start_equals_cold_along_closing_sweeps(scene):
    """From compiled code, the warm call returns the cold call's distance at every step."""
    rng = np.random.default_rng(21)
    vertices = scene["vertices"]
    size = [np.ptp(v, axis=0).max() for v in vertices]
    simplex = np.zeros(WARM_START_SIZE, np.int64)
    signs = set()
    for _ in range(200):
        i, j = rng.choice(len(vertices), size=2, replace=False)
        reach = (size[i] + size[j]) / 2
        u0, u1 = rng.normal(size=3), rng.normal(size=3)
        start = RigidTransform(_random_rotation(rng), 2 * reach * u0 / np.linalg.norm(u0))
        end = RigidTransform(_random_rotation(rng), reach * rng.uniform(0.3, 1.2) * u1 / np.linalg.norm(u1))
        R, p = _sweep_poses(12, start, end)
        warm, cold = np.empty(len(R)), np.empty(len(R))
        if rng.uniform() < 0.5:
            simplex[:] = 0  # else: the previous pair's simplex, a wrong but valid start
        _closing_sweep(vertices[i], R, p, vertices[j], simplex, warm, cold)
        assert np.all((warm < 0) == (cold < 0)), (warm, cold)
        assert np.all(np.abs(warm - cold) <= 1e-12 + 1e-10 * np.abs(cold)), (warm, cold)
        assert 1 <= simplex[0] <= 3
        assert np.all(simplex[1:2 * simplex[0]:2] < len(vertices[i]))
        assert np.all(simplex[2:2 * simplex[0] + 1:2] < len(vertices[j]))
        signs |= set(np.sign(cold))
    assert signs == {-1.0, 1.0}


@pytest.mark.parametrize("garbage", [[5, 0, 0, 0, 0, 0, 0], [2, 0, 0, 99, 0, 0, 0], [1, -1, 0, 0, 0, 0, 0],
                                     [3, 0, 0, 1, 1, 2, 400]])
def test_an_invalid_warm_start_is_a_cold_start(garbage):
    rng = np.random.default_rng(4)
    A = rng.normal(size=(12, 3)) * 0.02
    B = rng.normal(size=(30, 3)) * 0.05
    R = _random_rotation(rng).matrix()
    p = np.array([0.2, 0.0, 0.0])
    simplex = np.array(garbage, np.int64)
    assert gjk_distance_warm(A, R, p, B, simplex) == gjk_distance_transformed(A, R, p, B)
    assert 1 <= simplex[0] <= 3


def test_vertex_array_checks_at_the_boundary():
    V = vertex_array([[0, 0, 0], [1, 2, 3]])
    assert V.dtype == np.float64 and V.flags.c_contiguous and V.shape == (2, 3)
    assert vertex_array(np.zeros((3, 5))[:, :3]).flags.c_contiguous
    for bad, words in (([], "shape"), (np.zeros((4, 2)), "shape (4, 2)"), ([[0, 0, np.nan]], "1 non-finite")):
        with pytest.raises(InputError, match=r"link box .*" + words.replace("(", r"\(").replace(")", r"\)")):
            vertex_array(bad, "link box")
