"""The hand's starting posture x_sp (paper §5.1.1, eq. 17-21), for any hand.

The planner searches over the 6 + k numbers

    x_sp = [θ1 θ2 s_1 … s_k θ4 q1 q2 ρs]                                    (eq. 20)

(for the Barrett hand k = 1 and s_1 = θ3, the spread: the paper's seven numbers exactly; a
parallel gripper has k = 0):

- θ1, θ2 [rad]: azimuth and polar angle of the palm origin o_h on a sphere of radius ρh
  about the object's centre of mass o (eq. 17);
- q1, q2 [rad], ρs [m]: spherical coordinates of the point o_s inside the object at which the
  palm normal z_h points (eq. 18, 19);
- θ4 [rad]: roll of the palm about z_h;
- s_1 … s_k: the hand's preshape values (``preshape`` of its description), which do not move
  while closing (Barrett: θ3 [rad], the spread; the proximal angles start at 0).

All are bounded by [0 0 s_lo 0 0 0 0] ≤ x_sp ≤ [2π π s_hi 2π 2π π r] (eq. 21, with the
preshape ranges for θ3's [0, π]), r being the object's radius about o. θ1, θ4 and q1 are
periodic (period 2π); see :func:`periodic`. The palm pose depends on θ1 θ2 θ4 q1 q2 ρs only;
its z axis is the approach axis (the hand model turns it onto the hand's own approach axis).

**The roll reference (not specified by the paper).** The paper says only that x_h, y_h follow
"a basic rotation about z_h by θ4". We fix the reference x axis as the azimuthal unit vector
of the palm position, e_φ(θ1) = [-sin θ1, cos θ1, 0], projected onto the plane normal to z_h:

    x_ref = normalize(e_φ - (e_φ·z_h) z_h),   x_h = cos θ4 x_ref + sin θ4 (z_h × x_ref),
    y_h = z_h × x_h,                          R_OH = [x_h y_h z_h].

e_φ is a unit vector for every θ1, θ2 (also at the poles, where z_h ∥ z_o), and it is
orthogonal to o_h; so z_h ∥ e_φ would require o_s = o_h + t e_φ, a point at distance
≥ ρh > r from o, which no o_s can be. Hence x_ref is defined (and smooth) everywhere on the
domain, whenever ρh > ρs. With o_s = o (ρs = 0) the frame is the spherical frame of o_h:
x_ref = e_φ, z_h = -o_h/ρh.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass

import numpy as np

from drake_grasp.errors import InputError

TWO_PI = 2.0 * np.pi

#: Which of the Barrett hand's seven x_sp coordinates are periodic angles (θ1, θ4, q1).
PERIODIC = np.array([True, False, False, True, True, False, False])

#: Extra gap [m] between the open hand and the object's bounding sphere at the start.
APPROACH_MARGIN = 0.01


@dataclass(frozen=True)
class StartingPosture:
    """x_sp of eq. 20, named. Angles [rad], ``rho_s`` [m]."""

    theta1: float
    theta2: float
    theta3: float
    theta4: float
    q1: float
    q2: float
    rho_s: float

    @classmethod
    def from_array(cls, x_sp) -> StartingPosture:
        """Builds a posture from a (7,) array in the order of eq. 20."""
        return cls(*(float(v) for v in _as_x_sp(x_sp)))

    def as_array(self) -> np.ndarray:
        """The (7,) array x_sp in the order of eq. 20."""
        return np.array(astuple(self), dtype=float)

    @property
    def spread(self) -> float:
        """The Barrett spread angle θ3 [rad]."""
        return self.theta3


def periodic(k: int = 1) -> np.ndarray:
    """(6 + k,) which x_sp coordinates are periodic angles (θ1, θ4, q1), period 2π."""
    out = np.zeros(6 + int(k), dtype=bool)
    out[[0, 2 + k, 3 + k]] = True
    return out


def split_x_sp(x_sp) -> tuple[np.ndarray, np.ndarray]:
    """(pose part [θ1 θ2 θ4 q1 q2 ρs] (6,), preshape part [s_1 … s_k] (k,)) of an x_sp."""
    x = _as_x_sp(x_sp)
    k = len(x) - 6
    return np.concatenate([x[:2], x[2 + k:]]), x[2:2 + k].copy()


def posture_bounds(radius: float, preshape_lower=(0.0,), preshape_upper=(np.pi,)
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds of x_sp, eq. 21: [0 0 s_lo 0 0 0 0] ≤ x_sp ≤ [2π π s_hi 2π 2π π r].

    Args:
        radius: r [m], the largest distance from the centre of mass to the object's surface.
        preshape_lower, preshape_upper: (k,) the preshape ranges (default: Barrett's spread
            θ3 ∈ [0, π]); ``HandModel.preshape_lower`` / ``preshape_upper``.

    Returns:
        (lower, upper), two (6 + k,) float arrays.
    """
    r = float(radius)
    if not np.isfinite(r) or r <= 0.0:
        raise InputError(f"object radius must be a finite positive length [m], got {radius!r}")
    lo = np.asarray(preshape_lower, dtype=float).reshape(-1)
    hi = np.asarray(preshape_upper, dtype=float).reshape(-1)
    if lo.shape != hi.shape or not np.all(lo < hi):
        raise InputError(f"preshape ranges {lo.tolist()}..{hi.tolist()} must be lower < upper")
    lower = np.concatenate([[0.0, 0.0], lo, np.zeros(4)])
    upper = np.concatenate([[TWO_PI, np.pi], hi, [TWO_PI, TWO_PI, np.pi, r]])
    return lower, upper


def approach_radius(obj_radius: float, clearance: float, margin: float = APPROACH_MARGIN) -> float:
    """ρh [m] such that the open hand starts clear of the object's bounding sphere.

    Every point of the hand lies within ``clearance`` of the palm origin o_h, and |o_h| = ρh,
    so the hand is at least ρh - clearance = r + margin from o: outside the sphere of radius r
    that contains the object, whatever the orientation.

    Args:
        obj_radius: r [m], the object's radius about its centre of mass.
        clearance: radius [m] of a ball about the palm origin containing the open hand: the
            hand's reach (``HandKinematics.reach``, from its URDF).
        margin: extra gap [m].
    """
    for name, value in (("obj_radius", obj_radius), ("clearance", clearance), ("margin", margin)):
        if not np.isfinite(value) or value < 0.0:
            raise InputError(f"{name} must be a finite non-negative length [m], got {value!r}")
    return float(obj_radius) + float(clearance) + float(margin)


def palm_position(x_sp, rho_h: float) -> np.ndarray:
    """o_h [m], eq. 17: the palm origin on the sphere of radius ρh, (3,) in frame O."""
    t1, t2 = _as_x_sp(x_sp)[:2]
    return rho_h * _unit_spherical(t1, t2)


def target_point(x_sp) -> np.ndarray:
    """o_s [m], eq. 18: the point the palm normal aims at, (3,) in frame O."""
    x = split_x_sp(x_sp)[0]
    return x[5] * _unit_spherical(x[3], x[4])


def palm_pose(x_sp, rho_h: float) -> np.ndarray:
    """X_OH: the palm frame H in the object frame O at the starting posture (eq. 17-19).

    Args:
        x_sp: (6 + k,) starting posture, eq. 20.
        rho_h: ρh [m], radius of the approach sphere; must exceed ρs.

    Returns:
        (4, 4) homogeneous transform; its z column is z_h (eq. 19), its origin o_h (eq. 17),
        its x column the θ4-rotated reference described in the module docstring.
    """
    x = split_x_sp(x_sp)[0]  # [θ1 θ2 θ4 q1 q2 ρs], validated once (the search calls this per posture)
    rho_h = float(rho_h)
    if not np.isfinite(rho_h) or rho_h <= x[5]:
        raise InputError(f"rho_h must exceed rho_s = {x[5]:.6g} m, got {rho_h!r}; "
                         "use approach_radius(object radius, hand reach)")
    o_h = rho_h * _unit_spherical(x[0], x[1])  # palm_position (eq. 17)
    z_h = x[5] * _unit_spherical(x[3], x[4]) - o_h  # target_point (eq. 18) - o_h
    z_h /= np.linalg.norm(z_h)
    e_phi = np.array([-np.sin(x[0]), np.cos(x[0]), 0.0])
    x_ref = e_phi - (e_phi @ z_h) * z_h
    x_ref /= np.linalg.norm(x_ref)
    x_h = np.cos(x[2]) * x_ref + np.sin(x[2]) * _cross(z_h, x_ref)
    y_h = _cross(z_h, x_h)
    X_OH = np.eye(4)
    X_OH[:3, 0], X_OH[:3, 1], X_OH[:3, 2], X_OH[:3, 3] = x_h, y_h, z_h, o_h
    return X_OH


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors, as numpy's cross computes it (the same products and differences:
    the same bits) without its generic machinery (~15 µs a call)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _unit_spherical(azimuth: float, polar: float) -> np.ndarray:
    return np.array([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth),
                     np.cos(polar)])


def _as_x_sp(x_sp) -> np.ndarray:
    x = np.asarray(x_sp, dtype=float)
    if x.ndim != 1 or len(x) < 6:
        raise InputError(f"x_sp must have shape (6 + k,) [θ1 θ2 s_1..s_k θ4 q1 q2 ρs] (Barrett: 7), "
                         f"got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"x_sp must be finite, got {x.tolist()}")
    return x
