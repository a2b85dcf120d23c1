"""Hard-finger contacts: friction-cone linearization, primitive wrenches, central axes.

This is §3 of Bounab, Labed & Sidobre. A contact C_i has a point ``p_OC`` and an *inward*
unit normal ``n_OC`` (the paper's ``z_i``), both in the object frame O. Its Coulomb cone
``sqrt(f_x² + f_y²) <= mu f_z`` (eq. 1) is replaced by the m inscribed edges (eq. 2)

    s_ij = (mu cos θ_j, mu sin θ_j, 1),   θ_j = 2π j / m,   j = 0 .. m-1,

in the contact frame ``(x_i, y_i, z_i)``, so the first edge lies along ``x_i``. Two edge
scalings are offered:

* ``"normal"`` (default): ``s_ij · z_i = 1`` exactly as eq. 2 states; the sum of the
  coefficients ``a_ij`` is then the normal force.
* ``"unit"``: the same directions, scaled to unit length (``s_ij / sqrt(1 + mu²)``); the
  sum of the coefficients bounds the force magnitude (the Ferrari–Canny "L1" convention).

The primitive wrenches (eq. 4) are ``w_ij = [v_ij, (p_i - center) × v_ij / radius]`` with
``v_ij = R_OC_i s_ij``. Torques are divided by ``radius`` (the object's largest radius from
its centre of mass) so that the wrench space is scale-free.

Contact-frame convention (the paper does not give ``T_i``): ``z = n_OC / |n_OC|``; the helper
axis is the object-frame axis ``e_k`` with the smallest ``|z_k|`` (first one on ties);
``x = normalize(e_k - (e_k · z) z)``; ``y = z × x``. For normals along object axes, x is
therefore an object axis, and for ``m`` divisible by 4 the edge set does not depend on which.

Every function here takes plain arrays and needs only numpy. Shapes are given as
``(n, 3)``; units are SI (points in metres, forces in newtons per unit coefficient).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_grasp.errors import InputError

__all__ = [
    "EDGE_SCALINGS",
    "MAX_EDGES",
    "MAX_MU",
    "CentralAxis",
    "central_axis",
    "check_edges",
    "check_mu",
    "cone_template",
    "contact_frames",
    "cross",
    "friction_cone_edges",
    "primitive_wrenches",
    "validate_contacts",
]

EDGE_SCALINGS = ("normal", "unit")

#: Largest number m of cone edges accepted. At m = 64 the inscribed m-gon is within 0.12 % of
#: the circular cone (1 - cos(π/m)); beyond it only the cost grows: r_ball's 6-D hull of the
#: n·m primitive wrenches takes 2.5 s at 4 contacts × 64 edges, 35 s at 4 × 128, and its
#: memory has no bound (m = 1000 grew a plan to 14.9 GB).
MAX_EDGES = 64
#: Largest friction coefficient accepted. Physical coefficients stay below about 2 (rubber on
#: rough surfaces) and at μ = 10 the cone is within 6° of the tangent plane. Larger μ scales
#: the LP's edge coefficients (eq. 2) until Clarabel stops converging: on 60 simulated mug
#: grasps it failed on none up to μ = 10³, on 2 at 10⁴ and 5 at 10⁶ (plan --mu 1e9 aborted
#: mid-search), so the bound leaves two orders of magnitude of margin.
MAX_MU = 10.0

# Row c of the skew table is a × e_c for a = (a0, a1, a2): component l equals
# _SKEW_SIGN[c, l] * a[_SKEW_INDEX[c, l]]. Used for z × e_k (the y axis) and for the rows
# d × x, d × y, d × z that turn edges into torques.
_SKEW_INDEX = np.array([[0, 2, 1], [2, 0, 0], [1, 0, 0]])
_SKEW_SIGN = np.array([[0.0, 1.0, -1.0], [-1.0, 0.0, 1.0], [1.0, -1.0, 0.0]])
_EYE = np.eye(3)
_SKEW_MAP = np.zeros((3, 9))  # a @ _SKEW_MAP = the three rows a × e_c, flattened
for _c in range(3):
    for _l in range(3):
        _SKEW_MAP[_SKEW_INDEX[_c, _l], 3 * _c + _l] += _SKEW_SIGN[_c, _l]
del _c, _l
_ROWS: dict[int, np.ndarray] = {}
_TEMPLATES: dict[tuple[int, float, str], np.ndarray] = {}
_PY_FRAMES_MAX = 12  # up to this many contacts, frames are built in plain Python (fewer numpy calls)


def _rows(n: int) -> np.ndarray:
    rows = _ROWS.get(n)
    if rows is None:
        rows = _ROWS[n] = np.arange(n)
    return rows


def cone_template(edges: int, mu: float, scaling: str = "normal") -> np.ndarray:
    """Returns the m edges s_j of eq. 2 in the contact frame, cached per (m, mu, scaling).

    Args:
        edges: number m of edges (>= 3).
        mu: friction coefficient (> 0).
        scaling: ``"normal"`` (s_j · z = 1) or ``"unit"`` (|s_j| = 1).

    Returns:
        (m, 3) read-only array, row j = (mu cos θ_j, mu sin θ_j, 1) [/ sqrt(1 + mu²)].
    """
    key = (int(edges), float(mu), scaling)
    s = _TEMPLATES.get(key)
    if s is None:
        theta = 2.0 * np.pi * np.arange(key[0]) / key[0]
        s = np.empty((key[0], 3))
        s[:, 0] = mu * np.cos(theta)
        s[:, 1] = mu * np.sin(theta)
        s[:, 2] = 1.0
        if scaling == "unit":
            s /= math.sqrt(1.0 + mu * mu)
        s.flags.writeable = False
        if len(_TEMPLATES) > 256:  # many distinct mu: keep the cache bounded
            _TEMPLATES.clear()
        _TEMPLATES[key] = s
    return s


def validate_contacts(points, normals=None, mu=None, edges=None, *, radius=None):
    """Checks contact data at the API boundary and returns it as float arrays.

    Args:
        points: (n, 3) contact points p_OC [m].
        normals: (n, 3) inward normals n_OC (any nonzero length), or None to skip.
        mu: friction coefficient in (0, MAX_MU], or None to skip.
        edges: number m of cone edges, an integer in [3, MAX_EDGES], or None to skip.
        radius: torque radius [m], finite and > 0, or None to skip.

    Returns:
        (points, normals) as float64 arrays (normals None if not given).

    Raises:
        InputError: naming the first bad value and how to fix it.
    """
    p = _float_array(points, "points")
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"points must have shape (n, 3), got {p.shape}; pass one [x, y, z] per contact")
    if not np.all(np.isfinite(p)):
        raise InputError("points contain NaN or inf; every contact point must be finite")
    nrm = None
    if normals is not None:
        nrm = _float_array(normals, "normals")
        if nrm.shape != p.shape:
            raise InputError(f"normals must have the shape of points {p.shape}, got {nrm.shape}; pass one normal per contact")
        if not np.all(np.isfinite(nrm)):
            raise InputError("normals contain NaN or inf; every normal must be finite")
        lengths = np.linalg.norm(nrm, axis=1)
        bad = np.flatnonzero(lengths < 1e-12)
        if bad.size:
            raise InputError(f"normal {int(bad[0])} has zero length; give a nonzero inward normal for each contact")
    if mu is not None:
        check_mu(mu)
    if edges is not None:
        check_edges(edges)
    if radius is not None:
        if not isinstance(radius, (int, float, np.floating, np.integer)) or not math.isfinite(radius) or radius <= 0:
            raise InputError(f"radius must be a finite number > 0 [m], got {radius!r}")
    return p, nrm


def check_mu(mu, name: str = "mu") -> float:
    """The friction coefficient as a float; InputError unless a number in (0, MAX_MU]."""
    if (isinstance(mu, bool) or not isinstance(mu, (int, float, np.floating, np.integer))
            or not math.isfinite(mu) or not 0 < mu <= MAX_MU):
        raise InputError(f"{name} must be a number in (0, {MAX_MU:g}] (the Coulomb friction "
                         f"coefficient; the paper uses 1.0, physical values stay below ~2), "
                         f"got {mu!r}")
    return float(mu)


def check_edges(edges, name: str = "edges (m)") -> int:
    """The number of cone edges as an int; InputError unless an integer in [3, MAX_EDGES]."""
    if isinstance(edges, bool) or not isinstance(edges, (int, np.integer)) or not 3 <= edges <= MAX_EDGES:
        raise InputError(f"{name} must be an integer in [3, {MAX_EDGES}] (friction-cone sides; the "
                         f"paper uses 8; {MAX_EDGES} is within 0.12 % of the circular cone and more only "
                         f"makes r_ball's 6-D hull explode), got {edges!r}")
    return int(edges)


def _float_array(value, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers, (n, 3) [x, y, z] per contact; got "
                         f"{type(value).__name__} {str(value)[:40]}") from None


def _check_scaling(scaling: str) -> None:
    if scaling not in EDGE_SCALINGS:
        raise InputError(f"scaling must be one of {EDGE_SCALINGS}, got {scaling!r}")


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis with broadcasting; several times faster than np.cross on small arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _frame_rows_python(normals: np.ndarray) -> np.ndarray:
    """The rows (x, y, z) of each contact frame, one contact at a time (fast for small n)."""
    flat = []
    add = flat.extend  # one flat list: np.array converts it faster than a list of tuples
    for a, b, c in normals.tolist():
        s = 1.0 / math.sqrt(a * a + b * b + c * c)
        a, b, c = a * s, b * s, c * s
        aa, bb, cc = abs(a), abs(b), abs(c)
        if aa <= bb and aa <= cc:  # helper axis e_0 (first on ties, as argmin)
            q = 1.0 / math.sqrt(1.0 - a * a)
            add(((1.0 - a * a) * q, -a * b * q, -a * c * q, 0.0, c * q, -b * q, a, b, c))
        elif bb <= cc:  # e_1
            q = 1.0 / math.sqrt(1.0 - b * b)
            add((-b * a * q, (1.0 - b * b) * q, -b * c * q, -c * q, 0.0, a * q, a, b, c))
        else:  # e_2
            q = 1.0 / math.sqrt(1.0 - c * c)
            add((-c * a * q, -c * b * q, (1.0 - c * c) * q, b * q, -a * q, 0.0, a, b, c))
    return np.array(flat).reshape(-1, 3, 3)


def _frame_rows_numpy(normals: np.ndarray) -> np.ndarray:
    """The rows (x, y, z) of each contact frame, vectorized (fast for large n)."""
    z = normals / np.sqrt(np.einsum("ij,ij->i", normals, normals))[:, None]
    rows = _rows(z.shape[0])
    k = np.abs(z).argmin(axis=1)
    zk = z[rows, k]
    F = np.empty((z.shape[0], 3, 3))
    np.multiply(z, -zk[:, None], out=F[:, 0])
    F[:, 0] += _EYE[k]  # e_k - z_k z
    np.multiply(z[rows[:, None], _SKEW_INDEX[k]], _SKEW_SIGN[k], out=F[:, 1])  # z × e_k
    F[:, :2] *= (1.0 / np.sqrt(1.0 - zk * zk))[:, None, None]  # both have length sqrt(1 - z_k²)
    F[:, 2] = z
    return F


def _frame_rows(normals: np.ndarray) -> np.ndarray:
    """(n, 3, 3) frames as rows (x_i, y_i, z_i), i.e. R_OC_iᵀ, for (n, 3) float normals."""
    if normals.shape[0] <= _PY_FRAMES_MAX:
        return _frame_rows_python(normals)
    return _frame_rows_numpy(normals)


def contact_frames(normals) -> np.ndarray:
    """Returns the contact frames R_OC_i, one rotation per contact.

    Args:
        normals: (n, 3) inward normals n_OC, nonzero (normalized here).

    Returns:
        (n, 3, 3) rotation matrices whose columns are (x_i, y_i, z_i) in O, with
        z_i = n_OC_i / |n_OC_i| and x_i built from the object axis least aligned with z_i
        (see the module docstring). With k that axis, x_i = (e_k - z_k z_i) / sqrt(1 - z_k²)
        and y_i = z_i × x_i = (z_i × e_k) / sqrt(1 - z_k²).
    """
    return _frame_rows(np.asarray(normals, dtype=float)).transpose(0, 2, 1)


def _skew_rows(a: np.ndarray) -> np.ndarray:
    """(n, 3, 3) with row c of block i equal to a_i × e_c, so that v @ block = a_i × v."""
    return (a @ _SKEW_MAP).reshape(-1, 3, 3)


def _wrenches_into(out: np.ndarray, s: np.ndarray, frame_rows: np.ndarray, arm: np.ndarray) -> np.ndarray:
    """Fills out (n, m, 6) with [v_ij, arm_i × v_ij], v_ij = R_i s_j: two batched matmuls."""
    v = out[:, :, :3]
    np.matmul(s, frame_rows, out=v)  # v_i = S R_iᵀ
    np.matmul(v, _skew_rows(arm), out=out[:, :, 3:])
    return out


def _check_frames(frames, normals) -> np.ndarray:
    R = np.asarray(frames, dtype=float)
    n = normals.shape[0]
    if R.shape != (n, 3, 3) or not np.all(np.isfinite(R)):
        raise InputError(f"frames must be a finite (n, 3, 3) array with n={n}, got shape {R.shape}")
    if not np.allclose(np.matmul(R.transpose(0, 2, 1), R), np.eye(3), atol=1e-9):
        raise InputError("frames must be rotation matrices (orthonormal columns x, y, z)")
    z = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    if not np.allclose(R[:, :, 2], z, atol=1e-9):
        raise InputError("each frame's z column must be the unit inward normal n_OC")
    return R


def friction_cone_edges(
    normals, mu: float, edges: int = 8, scaling: str = "normal", *, frames=None, validate: bool = True
) -> np.ndarray:
    """Returns the inscribed edges v_ij = R_OC_i s_ij of the linearized Coulomb cones (eq. 2).

    Args:
        normals: (n, 3) inward normals n_OC.
        mu: Coulomb friction coefficient (> 0).
        edges: number m of edges per cone (>= 3); the first is along the frame's x axis.
        scaling: ``"normal"`` (s_ij · z_i = 1, eq. 2) or ``"unit"`` (unit-length edges).
        frames: optional (n, 3, 3) contact frames R_OC_i (columns x, y, z with z the unit
            inward normal) to use instead of :func:`contact_frames`; pass frames that move
            with the grasp to make the edges follow a rigid motion exactly.
        validate: check the inputs (set False on a hot path with trusted data).

    Returns:
        (n, m, 3) edge vectors in the object frame O.
    """
    if validate:
        _, normals = validate_contacts(np.zeros_like(np.asarray(normals, dtype=float)), normals, mu, edges)
        _check_scaling(scaling)
        if frames is not None:
            frames = _check_frames(frames, normals)
    if frames is None:
        F = _frame_rows(np.asarray(normals, dtype=float))
    else:
        F = np.asarray(frames, dtype=float).transpose(0, 2, 1)
    return np.matmul(cone_template(edges, mu, scaling), F)  # v_i = S R_iᵀ, (n, m, 3)


def primitive_wrenches(
    points,
    normals,
    mu: float,
    edges: int = 8,
    *,
    center=None,
    radius: float = 1.0,
    scaling: str = "normal",
    frames=None,
    validate: bool = True,
) -> np.ndarray:
    """Returns the primitive contact wrenches w_ij (eq. 4) about ``center``.

    Args:
        points: (n, 3) contact points p_OC [m].
        normals: (n, 3) inward normals n_OC.
        mu: Coulomb friction coefficient (> 0).
        edges: number m of cone edges (>= 3).
        center: (3,) torque origin [m] (the object's centre of mass); None means the origin
            of the coordinates.
        radius: torques are divided by this length [m] (the object's largest radius from the
            centre of mass; 1 for a bare contact set).
        scaling: ``"normal"`` or ``"unit"``, see :func:`friction_cone_edges`.
        frames: optional (n, 3, 3) contact frames, see :func:`friction_cone_edges`.
        validate: check the inputs (set False on a hot path with trusted data).

    Returns:
        (n*m, 6) wrenches [force; torque / radius], row i*m + j for contact i, edge j.
    """
    if validate:
        points, normals = validate_contacts(points, normals, mu, edges, radius=radius)
        _check_scaling(scaling)
        if frames is not None:
            frames = _check_frames(frames, normals)
    else:
        points = np.asarray(points, dtype=float)
    normals = np.asarray(normals, dtype=float)
    F = _frame_rows(normals) if frames is None else np.asarray(frames, dtype=float).transpose(0, 2, 1)
    arm = points if center is None else points - np.asarray(center, dtype=float)
    if radius != 1.0:
        arm = arm / radius
    n, m = points.shape[0], int(edges)
    w = _wrenches_into(np.empty((n, m, 6)), cone_template(m, mu, scaling), F, arm)
    return w.reshape(n * m, 6)


@dataclasses.dataclass(frozen=True)
class CentralAxis:
    """The central axis of a wrench (Poinsot; eq. 7-8), in the frame the wrench is given in.

    Attributes:
        point: (3,) the point I = f × t / |f|² of the axis closest to the torque origin [m].
        direction: (3,) unit vector along the force f.
        pitch_torque: (3,) torque about the axis, t_I = (f · t) f / |f|² (eq. 8).
    """

    point: np.ndarray
    direction: np.ndarray
    pitch_torque: np.ndarray

    @property
    def pitch(self) -> float:
        """Pitch (f · t) / |f|² [m]: the torque along the axis per unit force."""
        return float(np.dot(self.pitch_torque, self.direction))


def central_axis(wrench) -> CentralAxis:
    """Returns the central axis Δ of a wrench (eq. 7-8).

    Args:
        wrench: (6,) [f; t], force and torque about the frame's origin (unscaled torque for
            the point to be in metres).

    Returns:
        The :class:`CentralAxis` ``{I + λ f}``.

    Raises:
        InputError: the wrench is not 6 finite numbers, or its force is zero (a pure couple
            has no central axis).
    """
    w = np.asarray(wrench, dtype=float)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise InputError(f"wrench must be 6 finite numbers [f; t], got shape {w.shape}")
    f, t = w[:3], w[3:]
    ff = float(f @ f)
    if ff <= 1e-300:
        raise InputError("wrench has zero force; a pure couple has no central axis")
    return CentralAxis(point=cross(f, t) / ff, direction=f / math.sqrt(ff), pitch_torque=(f @ t) / ff * f)
