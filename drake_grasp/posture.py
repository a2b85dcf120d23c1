"""The hand's starting posture x_sp (paper §5.1.1, eq. 17-21).

The planner searches over the seven numbers

    x_sp = [θ1 θ2 θ3 θ4 q1 q2 ρs]                                           (eq. 20)

- θ1, θ2 [rad]: azimuth and polar angle of the palm origin o_h on a sphere of radius ρh
  about the object's centre of mass o (eq. 17);
- q1, q2 [rad], ρs [m]: spherical coordinates of the point o_s inside the object at which the
  palm normal z_h points (eq. 18, 19);
- θ4 [rad]: roll of the palm about z_h;
- θ3 [rad]: the Barrett spread angle (the proximal angles start at 0).

All are non-negative and bounded by [2π π π 2π 2π π r] (eq. 21), r being the object's radius
about o. θ1, θ4 and q1 are periodic (period 2π); see :data:`PERIODIC`.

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

#: Which of the seven x_sp coordinates are periodic angles (θ1, θ4, q1), period 2π.
PERIODIC = np.array([True, False, False, True, True, False, False])

#: Radius [m] of a ball about the palm frame origin H (on the palm surface) containing the open
#: Barrett hand at any spread and finger angle: no point of a finger is farther from H than the
#: sum of the D-H lengths Aw + A1 + A2 + A3 + D3 = 0.2045 m (see drake_grasp.hand), plus ~15 mm
#: of link thickness; the palm's back reaches ~0.1 m. The simulation may refine it from the URDF.
HAND_CLEARANCE = 0.22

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


def posture_bounds(radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds of x_sp, eq. 21: 0 ≤ x_sp ≤ [2π π π 2π 2π π r].

    Args:
        radius: r [m], the largest distance from the centre of mass to the object's surface.

    Returns:
        (lower, upper), two (7,) float arrays.
    """
    r = float(radius)
    if not np.isfinite(r) or r <= 0.0:
        raise InputError(f"object radius must be a finite positive length [m], got {radius!r}")
    lower = np.zeros(7)
    upper = np.array([TWO_PI, np.pi, np.pi, TWO_PI, TWO_PI, np.pi, r])
    return lower, upper


def approach_radius(obj_radius: float, clearance: float = HAND_CLEARANCE,
                    margin: float = APPROACH_MARGIN) -> float:
    """ρh [m] such that the open hand starts clear of the object's bounding sphere.

    Every point of the hand lies within ``clearance`` of the palm origin o_h, and |o_h| = ρh,
    so the hand is at least ρh - clearance = r + margin from o: outside the sphere of radius r
    that contains the object, whatever the orientation.

    Args:
        obj_radius: r [m], the object's radius about its centre of mass.
        clearance: radius [m] of a ball about the palm origin containing the open hand.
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
    x = _as_x_sp(x_sp)
    return x[6] * _unit_spherical(x[4], x[5])


def palm_pose(x_sp, rho_h: float) -> np.ndarray:
    """X_OH: the palm frame H in the object frame O at the starting posture (eq. 17-19).

    Args:
        x_sp: (7,) starting posture, eq. 20.
        rho_h: ρh [m], radius of the approach sphere; must exceed ρs.

    Returns:
        (4, 4) homogeneous transform; its z column is z_h (eq. 19), its origin o_h (eq. 17),
        its x column the θ4-rotated reference described in the module docstring.
    """
    x = _as_x_sp(x_sp)
    rho_h = float(rho_h)
    if not np.isfinite(rho_h) or rho_h <= x[6]:
        raise InputError(f"rho_h must exceed rho_s = {x[6]:.6g} m, got {rho_h!r}; "
                         "use approach_radius(object radius)")
    o_h = palm_position(x, rho_h)
    z_h = target_point(x) - o_h
    z_h /= np.linalg.norm(z_h)
    e_phi = np.array([-np.sin(x[0]), np.cos(x[0]), 0.0])
    x_ref = e_phi - (e_phi @ z_h) * z_h
    x_ref /= np.linalg.norm(x_ref)
    x_h = np.cos(x[3]) * x_ref + np.sin(x[3]) * np.cross(z_h, x_ref)
    y_h = np.cross(z_h, x_h)
    X_OH = np.eye(4)
    X_OH[:3, 0], X_OH[:3, 1], X_OH[:3, 2], X_OH[:3, 3] = x_h, y_h, z_h, o_h
    return X_OH


def _unit_spherical(azimuth: float, polar: float) -> np.ndarray:
    return np.array([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth),
                     np.cos(polar)])


def _as_x_sp(x_sp) -> np.ndarray:
    x = np.asarray(x_sp, dtype=float)
    if x.shape != (7,):
        raise InputError(f"x_sp must have shape (7,) [θ1 θ2 θ3 θ4 q1 q2 ρs], got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"x_sp must be finite, got {x.tolist()}")
    return x
