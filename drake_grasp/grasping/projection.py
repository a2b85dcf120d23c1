"""The per-closing arithmetic of contact reading, compiled: projection, piece normals, merge order.

:class:`~drake_grasp.grasping.contacts.ContactReader` turns a closing's few signed-distance
pairs into contacts (its docstring has the rules). Their numbers are computed here, in one
numba call per closing (:func:`read_kernel`); the reader only reads SceneGraph's pairs (the
pybind11 accessors) and builds the Contact objects. A closing has a handful of pairs, so as
numpy code the reading was a few dozen small array operations whose per-call overhead was
most of its cost.

**Projection onto the true mesh** (:func:`project_points`). Each triangle's box grown by the
projection radius R is listed in the cells of a uniform grid of cell size R
(:class:`MeshTables`); a point's candidates are the triangles listed in its cell whose plane is
within R of it and whose grown box holds it. The closest point on each candidate is Ericson's
ClosestPtPointTriangle (Real-Time Collision Detection, §5.1.5) with the arithmetic of
``trimesh.triangles.closest_point`` operation for operation, its special case for a == b
included. The nearest point is that of the first candidate (in the mesh's face order) at the
least distance ``sqrt((dx² + dy²) + dz²)``, if within R; its normal the negated sum of the
candidates within 1e-9 m of that distance (the faces sharing the point), normalised.

**Piece normals** (:func:`_piece_normal`), for a contact not projected: the faces whose plane is
within 1e-6 m of the largest signed distance hold the point; if all lie within 1° of the first
of them the normal is that face's (inward); else the point is on an edge or a vertex and the
normal is SceneGraph's direction ``nhat_BA_W`` turned inward, or where that is undefined
(|distance| <= 1e-6 m, or not finite) the negated sum of those faces, normalised.

**Merge and order** (:func:`_merge_order`): by (link, distance), a contact closer than the
merge distance to a kept one of its link is dropped, and the kept ones are ordered by (link, x,
y, z), both sorts stable (as Python's ``sorted``).

**The arithmetic, to the rounding** (the same bits as the numpy code this replaced;
tests/test_contact_reader.py checks them against trimesh and the rules, benchmarks/
contact_reading.py against the older code). Every sum keeps its association, ((x + y) + z), and
a sum of normals starts at +0.0, as numpy's do; numba fuses no multiply and add without
``fastmath`` (not used), so products and sums round as numpy's elementwise ones. Where the numpy
code's dot product went through BLAS (``np.matmul`` of a row by a column: OpenBLAS's ``ddot``),
it was ``fma(x2, y2, fma(x1, y1, x0 y0))``, which :func:`_dot_fma` computes (fma rounds once, on
every machine): the normalisations ``n / sqrt(n · n)``, and the signed distances and 1° tests of
pieces of more than :data:`SMALL_PIECE` faces (OpenBLAS's matrix product of two or more rows;
for a single row it sums in another order, which could matter only for a plane within an ulp of
the 1e-6 m or 1° thresholds). Smaller pieces' signed distances are ((a x + b y) + c z) - d and
their 1° tests a table made by numpy. Divisions by zero give IEEE infinities and NaN, as numpy's
(``error_model="numpy"``).
"""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.compiled import fma as _fma, njit

__all__ = ["MeshTables", "PieceTables", "project_points", "read_kernel", "closest_points", "SMALL_PIECE",
           "ON_FACE", "COPLANAR", "SAME_POINT", "UNDEFINED"]

ON_FACE = 1e-6  #: [m] a witness point this close to a face plane lies on it
COPLANAR = math.cos(math.radians(1.0))  #: faces closer than 1° are one face
SAME_POINT = 1e-9  #: [m] faces this much farther than the nearest one share its point
UNDEFINED = 1e-6  #: [m] at |distance| up to this, SceneGraph's witness direction is not used
SMALL_PIECE = 32  #: faces: up to this many, a piece's 1° table is precomputed

# columns of MeshTables.tri: corners a, b, c, the face normal, its plane offset, the grown box
_A, _B, _C, _N, _OFF, _LO, _HI, _TRI_COLS = 0, 3, 6, 9, 12, 13, 16, 19




@njit(inline="always")
def _dot_fma(x0, x1, x2, y0, y1, y2):
    """The dot product as OpenBLAS's ddot on three numbers: fma(x2, y2, fma(x1, y1, x0 y0))."""
    return _fma(x2, y2, _fma(x1, y1, x0 * y0))


class MeshTables:
    """The true mesh's triangles and their grid, as the compiled projection reads them.

    Args:
        triangles: (T, 3, 3) corners [m].
        normals: (T, 3) outward unit face normals.
        radius: the projection radius R [m] (boxes grow by R; cells are R wide).

    Attributes:
        tri: (T, 19) float per triangle: a, b, c, normal, plane offset n·a, box corners − R, + R.
        grid: (5,) float: the grid's origin (the least grown-box corner), cell size, R.
        index: int64: nx, ny, nz (cells along x, y, z), the most triangles in a cell, K (the
            non-empty cells), their sorted linear ids i + nx (j + ny k) (K), where each cell's
            run starts in the triangle list (K + 1), the triangle list (each cell's in
            increasing index). :func:`_grid_parts` takes it apart.
    """

    def __init__(self, triangles: np.ndarray, normals: np.ndarray, radius: float):
        tris = np.asarray(triangles, dtype=float).reshape(-1, 3, 3)
        normals = np.asarray(normals, dtype=float).reshape(-1, 3)
        offsets = np.einsum("ij,ij->i", normals, tris[:, 0])
        lo, hi = tris.min(axis=1) - radius, tris.max(axis=1) + radius
        self.tri = np.ascontiguousarray(np.hstack([tris.reshape(-1, 9), normals, offsets[:, None], lo, hi]))
        if not len(tris):
            self.grid, self.index = np.array([0.0, 0.0, 0.0, radius, radius]), np.zeros(6, dtype=np.int64)
            return
        origin, cell = lo.min(axis=0), float(radius)
        a = np.floor((lo - origin) / cell).astype(np.int64)
        b = np.floor((hi - origin) / cell).astype(np.int64)
        shape = b.max(axis=0) + 1
        span = b - a + 1
        count = span.prod(axis=1)
        tri = np.repeat(np.arange(len(lo)), count)
        local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        sx, sy = span[tri, 0], span[tri, 1]
        ijk = a[tri] + np.stack([local % sx, (local // sx) % sy, local // (sx * sy)], axis=1)
        cid = ijk[:, 0] + shape[0] * (ijk[:, 1] + shape[1] * ijk[:, 2])
        order = np.argsort(cid, kind="stable")  # each cell's triangles in increasing index
        ids, start = np.unique(cid[order], return_index=True)
        start = np.append(start, len(order))
        self.grid = np.array([*origin, cell, radius])
        self.index = np.concatenate([shape, [np.diff(start).max(), len(ids)], ids, start,
                                     tri[order]]).astype(np.int64)


@njit(inline="always")
def _grid_parts(index):
    """MeshTables.index apart: (nx, ny, nz, most per cell, cell ids, run starts, triangles)."""
    k = index[4]
    return (index[0], index[1], index[2], index[3], index[5:5 + k], index[5 + k:6 + 2 * k],
            index[6 + 2 * k:])


class PieceTables:
    """The convex pieces' face planes, concatenated, and the small pieces' 1° tables.

    Args:
        planes: per piece, (outward unit normals (F, 3), offsets (F,)) (``scene.face_planes``).

    Attributes:
        planes: (ΣF, 4) float: each face's normal and offset (n·p <= offset inside).
        index: int64: P (pieces), the most faces of a piece, where each piece's faces start
            (P + 1), where its 1° table starts in ``table`` or -1 (P). :func:`_piece_parts`.
        table: the 1° tables (``normals @ normals.T >= COPLANAR``) of the pieces of at most
            SMALL_PIECE faces, flattened row by row.
    """

    def __init__(self, planes):
        rows, starts, tables, table_start, size = [np.zeros((0, 4))], [0], [], [], 0
        for normals, offsets in planes:
            normals = np.asarray(normals, dtype=float)
            rows.append(np.hstack([normals, np.asarray(offsets, dtype=float)[:, None]]))
            starts.append(starts[-1] + len(normals))
            if len(normals) <= SMALL_PIECE:
                tables.append((normals @ normals.T >= COPLANAR).ravel())
                table_start.append(size)
                size += len(normals) ** 2
            else:
                table_start.append(-1)
        self.planes = np.ascontiguousarray(np.vstack(rows))
        most = int(np.diff(starts).max()) if len(starts) > 1 else 0
        self.index = np.array([len(table_start), most, *starts, *table_start], dtype=np.int64)
        self.table = np.concatenate(tables).astype(np.bool_) if tables else np.zeros(0, dtype=np.bool_)


@njit(inline="always")
def _piece_parts(index):
    """PieceTables.index apart: (most faces, face starts, table starts)."""
    p = index[0]
    return index[1], index[2:3 + p], index[3 + p:3 + 2 * p]


@njit(inline="always")
def _closest(t, row, px, py, pz):
    """Ericson's closest point of triangle ``t[row]`` to p, as trimesh.triangles.closest_point."""
    ax, ay, az = t[row, _A], t[row, _A + 1], t[row, _A + 2]
    bx, by, bz = t[row, _B], t[row, _B + 1], t[row, _B + 2]
    cx, cy, cz = t[row, _C], t[row, _C + 1], t[row, _C + 2]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    if abx == 0.0 and aby == 0.0 and abz == 0.0:  # a == b: the segment ac (trimesh's special case)
        length2 = (acx * acx + acy * acy) + acz * acz
        f = 0.0
        if length2 > 0.0:
            f = ((apx * acx + apy * acy) + apz * acz) / length2
        if f < 0.0:
            f = 0.0
        elif f > 1.0:
            f = 1.0
        return ax + f * acx, ay + f * acy, az + f * acz
    d1 = (abx * apx + aby * apy) + abz * apz
    d2 = (acx * apx + acy * apy) + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:  # vertex a
        return ax, ay, az
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = (abx * bpx + aby * bpy) + abz * bpz
    d4 = (acx * bpx + acy * bpy) + acz * bpz
    if d3 >= 0.0 and d4 <= d3:  # vertex b
        return bx, by, bz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:  # edge ab
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = (abx * cpx + aby * cpy) + abz * cpz
    d6 = (acx * cpx + acy * cpy) + acz * cpz
    if d6 >= 0.0 and d5 <= d6:  # vertex c
        return cx, cy, cz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:  # edge ac
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:  # edge bc
        d43 = d4 - d3
        w = d43 / (d43 + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
    denom = 1.0 / ((va + vb) + vc)  # the face, by barycentric coordinates
    v, w = vb * denom, vc * denom
    return (ax + abx * v) + acx * w, (ay + aby * v) + acy * w, (az + abz * v) + acz * w


@njit(error_model="numpy")
def closest_points(tri, rows, points):
    """Closest points (m, 3) of triangles ``tri[rows]`` (MeshTables.tri layout) to (m, 3) points."""
    out = np.empty((len(rows), 3))
    for i in range(len(rows)):
        out[i, 0], out[i, 1], out[i, 2] = _closest(tri, rows[i], points[i, 0], points[i, 1], points[i, 2])
    return out


@njit(inline="always")
def _normalize(out, i):
    """out[i] /= sqrt(out[i] · out[i]) (the dot product as BLAS's)."""
    x, y, z = out[i, 0], out[i, 1], out[i, 2]
    norm = math.sqrt(_dot_fma(x, y, z, x, y, z))
    out[i, 0], out[i, 1], out[i, 2] = x / norm, y / norm, z / norm


@njit(error_model="numpy")
def _project_one(i, px, py, pz, tri, grid, index, buf_t, buf_q, buf_d, out_q, out_n):
    """Project point i onto the mesh (module docstring); True if a face lies within the radius,
    with the nearest point in out_q[i] and the inward unit normal in out_n[i]."""
    nx, ny, nz, _, cell_ids, cell_start, cell_tri = _grid_parts(index)
    cell, radius = grid[3], grid[4]
    fi = np.floor((px - grid[0]) / cell)
    fj = np.floor((py - grid[1]) / cell)
    fk = np.floor((pz - grid[2]) / cell)
    if not (fi >= 0.0 and fi < nx and fj >= 0.0 and fj < ny and fk >= 0.0 and fk < nz):
        return False  # outside the grid (or NaN)
    cid = int(fi) + nx * (int(fj) + ny * int(fk))
    c = np.searchsorted(cell_ids, cid)
    if c == len(cell_ids) or cell_ids[c] != cid:
        return False
    count, best, nan = 0, np.inf, False
    for s in range(cell_start[c], cell_start[c + 1]):
        t = cell_tri[s]
        h = ((tri[t, _N] * px + tri[t, _N + 1] * py) + tri[t, _N + 2] * pz) - tri[t, _OFF]
        if not (abs(h) <= radius and tri[t, _LO] <= px <= tri[t, _HI] and tri[t, _LO + 1] <= py <= tri[t, _HI + 1]
                and tri[t, _LO + 2] <= pz <= tri[t, _HI + 2]):
            continue
        qx, qy, qz = _closest(tri, t, px, py, pz)
        dx, dy, dz = qx - px, qy - py, qz - pz
        d = math.sqrt((dx * dx + dy * dy) + dz * dz)
        buf_t[count], buf_d[count] = t, d
        buf_q[count, 0], buf_q[count, 1], buf_q[count, 2] = qx, qy, qz
        count += 1
        if d != d:
            nan = True  # the least distance is NaN (as np.minimum's)
        elif d < best:
            best = d
    if count == 0 or nan or not best <= radius:
        return False
    first, lim = -1, best + SAME_POINT
    sx = sy = sz = 0.0  # the sum starts at +0.0, as numpy's (a sum of -0.0s is 0.0)
    for s in range(count):
        if first < 0 and buf_d[s] == best:
            first = s
        if buf_d[s] <= lim:  # a face sharing the nearest point: the normals' sum, in order
            t = buf_t[s]
            sx, sy, sz = sx + tri[t, _N], sy + tri[t, _N + 1], sz + tri[t, _N + 2]
    out_q[i, 0], out_q[i, 1], out_q[i, 2] = buf_q[first, 0], buf_q[first, 1], buf_q[first, 2]
    out_n[i, 0], out_n[i, 1], out_n[i, 2] = -sx, -sy, -sz
    _normalize(out_n, i)
    return True


@njit(error_model="numpy")
def project_points(points, tri, grid, index):
    """Nearest points of the mesh (MeshTables' arrays) to (n, 3) points within its radius and
    the inward normals there: (q (n, 3), normals (n, 3), found (n,)), NaN where not found."""
    n = len(points)
    out_q, out_n = np.full((n, 3), np.nan), np.full((n, 3), np.nan)
    found = np.zeros(n, dtype=np.bool_)
    most = index[3]
    buf_t, buf_q, buf_d = np.empty(most, dtype=np.int64), np.empty((most, 3)), np.empty(most)
    for i in range(n):
        found[i] = _project_one(i, points[i, 0], points[i, 1], points[i, 2], tri, grid, index, buf_t, buf_q,
                                buf_d, out_q, out_n)
    return out_q, out_n, found


@njit(error_model="numpy")
def _piece_normal(i, x, y, z, piece, planes, start, table, table_start, s, out):
    """The inward normal of piece ``piece`` at (x, y, z) into out[i] (module docstring); False
    at an edge or a vertex, where out[i] is the negated sum of the faces there, unnormalised."""
    f0, f1 = start[piece], start[piece + 1]
    small = table_start[piece] >= 0
    top = -np.inf
    for f in range(f0, f1):  # signed distance to each face plane
        if small:  # as the plain-Python test: ((a x + b y) + c z) - d
            v = ((planes[f, 0] * x + planes[f, 1] * y) + planes[f, 2] * z) - planes[f, 3]
        else:  # as the matrix product p @ normals.T - offsets
            v = _dot_fma(x, y, z, planes[f, 0], planes[f, 1], planes[f, 2]) - planes[f, 3]
        s[f - f0] = v
        if v > top:
            top = v
    top -= ON_FACE
    first = -1
    flat = True
    for f in range(f0, f1):
        if not s[f - f0] >= top:
            continue
        if first < 0:
            first = f
        if small:  # every face there within 1° of the first (the first too: a zero normal is not)
            flat = table[table_start[piece] + (first - f0) * (f1 - f0) + (f - f0)]
        else:
            flat = _dot_fma(planes[first, 0], planes[first, 1], planes[first, 2],
                            planes[f, 0], planes[f, 1], planes[f, 2]) >= COPLANAR
        if not flat:
            break
    if first < 0:  # no plane compares (a NaN point)
        out[i, 0] = out[i, 1] = out[i, 2] = np.nan
        return True
    if flat:  # the interior of a face (or of coplanar faces)
        out[i, 0], out[i, 1], out[i, 2] = -planes[first, 0], -planes[first, 1], -planes[first, 2]
        return True
    nx = ny = nz = 0.0
    for f in range(first, f1):  # the faces there, summed in order from +0.0 (as numpy's sum)
        if s[f - f0] >= top:
            nx, ny, nz = nx + planes[f, 0], ny + planes[f, 1], nz + planes[f, 2]
    out[i, 0], out[i, 1], out[i, 2] = -nx, -ny, -nz
    return False


@njit(inline="always")
def _before(a, b, links, keys):
    """Row a sorts before row b by (links, keys[:, 0], keys[:, 1], ...) (Python's tuple order)."""
    if links[a] != links[b]:
        return links[a] < links[b]
    for c in range(keys.shape[1]):
        if keys[a, c] != keys[b, c]:
            return keys[a, c] < keys[b, c]
    return False


@njit(inline="always")
def _sort(rows, links, keys):
    """Stable insertion sort of rows (a closing has a handful)."""
    for k in range(1, len(rows)):
        r = rows[k]
        j = k - 1
        while j >= 0 and _before(r, rows[j], links, keys):
            rows[j + 1] = rows[j]
            j -= 1
        rows[j + 1] = r


@njit(error_model="numpy")
def _merge_order(links, dists, q, merge2):
    """The rows kept by the merge, in the contacts' order (module docstring)."""
    n = len(links)
    rows = np.arange(n)
    _sort(rows, links, dists.reshape(n, 1))
    kept = np.empty(n, dtype=np.int64)
    m = 0
    for r in rows:
        x, y, z = q[r, 0], q[r, 1], q[r, 2]
        alone = True
        for k in range(m):
            j = kept[k]
            if links[j] == links[r]:
                a, b, c = q[j, 0], q[j, 1], q[j, 2]
                if ((a - x) * (a - x) + (b - y) * (b - y)) + (c - z) * (c - z) < merge2:
                    alone = False
                    break
        if alone:
            kept[m] = r
            m += 1
    kept = kept[:m]
    _sort(kept, links, q)
    return kept


@njit(error_model="numpy")
def read_kernel(vectors, ints, dists, out, merge2, tri, grid, mesh_index, planes, piece_index, table):
    """One closing's contacts from its n pairs.

    Args:
        vectors: (2n, 3) per pair the witness point on the object [m] and SceneGraph's
            ``nhat_BA_W``.
        ints: (3n,) per pair its link, its piece, and 1 if the object is the pair's B.
        dists: (n,) the signed distances [m].
        out: (2n, 3) written: the points q (rows 0..n-1) and the inward unit normals (rows
            n..2n-1; of the kept rows, the others are not computed). q is the point on the true
            mesh, or the witness point where no face is within the radius (or no projection).
        merge2: the merge distance squared [m²].
        tri, grid, mesh_index: MeshTables' arrays (no triangle: no projection).
        planes, piece_index, table: PieceTables' arrays.

    Returns:
        The kept rows in the contacts' order.
    """
    n = len(dists)
    rows = ints.reshape(n, 3)
    links = rows[:, 0]
    q, normals = out[:n], out[n:]
    found = np.zeros(n, dtype=np.bool_)
    if len(tri):
        most = mesh_index[3]
        buf_t, buf_q, buf_d = np.empty(most, dtype=np.int64), np.empty((most, 3)), np.empty(most)
        for i in range(n):
            p = 2 * i
            found[i] = _project_one(i, vectors[p, 0], vectors[p, 1], vectors[p, 2], tri, grid, mesh_index,
                                    buf_t, buf_q, buf_d, q, normals)
    for i in range(n):
        if not found[i]:  # SceneGraph's witness point
            q[i, 0], q[i, 1], q[i, 2] = vectors[2 * i, 0], vectors[2 * i, 1], vectors[2 * i, 2]
    kept = _merge_order(links, dists, q, merge2)
    most, start, table_start = _piece_parts(piece_index)
    s = np.empty(most)
    for i in kept:
        if found[i] or _piece_normal(i, q[i, 0], q[i, 1], q[i, 2], rows[i, 1], planes, start, table, table_start,
                                     s, normals):
            continue
        # an edge or a vertex of the piece: SceneGraph's direction, unless undefined
        w = 2 * i + 1
        wx, wy, wz = vectors[w, 0], vectors[w, 1], vectors[w, 2]
        if rows[i, 2]:  # nhat_BA_W points into A, the hand
            wx, wy, wz = -wx, -wy, -wz
        if abs(dists[i]) > UNDEFINED and np.isfinite(wx) and np.isfinite(wy) and np.isfinite(wz):
            normals[i, 0], normals[i, 1], normals[i, 2] = wx, wy, wz
        _normalize(normals, i)
    return kept
