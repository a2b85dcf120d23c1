"""Write ``models/barrett.urdf``: the Barrett BH8-280 hand from its published D-H table.

Usage::

    python models/make_barrett_urdf.py          # rewrites models/barrett.urdf
    python models/make_barrett_urdf.py --check  # exit 1 if the committed file differs

The URDF is generated so that the kinematic numbers (the D-H table), the collision
primitives and the inertias live in one place; ``tests/test_hand.py`` checks that the
committed file equals this script's output. Dimensions are metres, angles radians.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

# --- Published BH8-series D-H parameters (Barrett BH8 user's manual, "Kinematics",
# Table "D-H Link Parameters for Fingers", Craig's modified convention) -------------
AW = 0.025  # spread axis of fingers 1, 2: distance from the palm axis along x_W
A1 = 0.050  # knuckle: spread axis -> proximal joint axis, radial
A2 = 0.070  # proximal link: proximal joint -> distal joint
A3 = 0.050  # distal link: distal joint -> fingertip (along the link)
D3 = 0.0095  # fingertip offset, perpendicular to the distal link, toward the palmar side
DW = 0.084  # wrist frame W (mounting flange) -> plane of the proximal joint axes

# Paper eq. 22-23: proximal limit and the distal coupling (theta_i2 = theta_i1 / 3 + pi / 4).
PROXIMAL_UPPER = 0.8 * math.pi
DISTAL_LOWER = math.pi / 4
DISTAL_UPPER = PROXIMAL_UPPER / 3 + math.pi / 4
SPREAD_UPPER = math.pi

# --- Collision primitives, sized like the real links -----------------------------------
PALM_RADIUS = 0.0445  # palm ~ dia. 89 mm
PALM_DEPTH = 0.080  # palm ~ 80 mm deep, below the palm surface z_H = 0
PROX_SIZE = (A2, 0.019, 0.027)  # length x thickness (palmar direction y) x width (axis z)
DIST_SIZE = (A3, 0.023, 0.020)  # length x thickness x width
KNUCKLE_SIZE = (0.040, 0.027, 0.022)  # radial x tangential x height
KNUCKLE_CENTER = (A1 - 0.010, 0.0, -0.0175)  # under the proximal joint, below the link

MASS = {"palm": 0.60, "knuckle": 0.07, "proximal": 0.045, "distal": 0.030}  # [kg], approximate

# spread sign r and offset j of the manual's table (theta_k1 = r * theta_3 - j * pi / 2)
FINGERS = {"finger1": (-1, 1), "finger2": (1, 1), "finger3": (0, -1)}

GREY = "0.62 0.64 0.67 1"
DARK = "0.22 0.23 0.25 1"
PAD = "0.08 0.08 0.09 1"


def _f(x: float) -> str:
    """Format a float compactly and exactly enough (1e-12 m)."""
    s = f"{x:.12f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _box_inertia(m: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    return m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12


def _inertial(m: float, com: tuple[float, float, float], ixx: float, iyy: float, izz: float) -> str:
    return (
        f'    <inertial>\n      <origin xyz="{_v(*com)}"/>\n      <mass value="{_f(m)}"/>\n'
        f'      <inertia ixx="{ixx:.4e}" iyy="{iyy:.4e}" izz="{izz:.4e}" ixy="0" ixz="0" iyz="0"/>\n'
        f"    </inertial>\n"
    )


def _geom(kind: str, name: str, xyz, rpy, shape: str, material: str | None = None) -> str:
    mat = f'      <material name="{material}"/>\n' if material else ""
    return (
        f'    <{kind} name="{name}">\n      <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>\n'
        f"      <geometry>{shape}</geometry>\n{mat}    </{kind}>\n"
    )


def _box(size) -> str:
    return f'<box size="{_v(*size)}"/>'


def _cyl(r: float, length: float) -> str:
    return f'<cylinder radius="{_f(r)}" length="{_f(length)}"/>'


def _palm() -> str:
    ixy = MASS["palm"] * (3 * PALM_RADIUS**2 + PALM_DEPTH**2) / 12
    izz = MASS["palm"] * PALM_RADIUS**2 / 2
    com = (0.0, 0.0, -PALM_DEPTH / 2)
    out = '  <link name="palm">\n'
    out += _inertial(MASS["palm"], com, ixy, ixy, izz)
    # The dark body stops where the grey face plate begins, so no two visual faces are
    # coplanar (coplanar faces flicker in Meshcat).
    plate = 0.004
    body_com = (0.0, 0.0, -(PALM_DEPTH + plate) / 2)
    out += _geom("visual", "palm_visual", body_com, (0, 0, 0),
                 _cyl(PALM_RADIUS, PALM_DEPTH - plate), "dark")
    out += _geom("visual", "palm_plate_visual", (0, 0, -plate / 2), (0, 0, 0),
                 _cyl(PALM_RADIUS + 0.001, plate), "grey")
    out += _geom("collision", "palm_collision", com, (0, 0, 0), _cyl(PALM_RADIUS, PALM_DEPTH))
    out += "  </link>\n"
    return out


def _knuckle(finger: str) -> str:
    m = MASS["knuckle"]
    out = f'  <link name="{finger}_knuckle">\n'
    out += _inertial(m, KNUCKLE_CENTER, *_box_inertia(m, *KNUCKLE_SIZE))
    out += _geom("visual", f"{finger}_knuckle_visual", KNUCKLE_CENTER, (0, 0, 0), _box(KNUCKLE_SIZE), "grey")
    # the housing of the proximal joint: a cylinder around its axis (y of the knuckle frame)
    out += _geom("visual", f"{finger}_knuckle_hub_visual", (A1, 0, 0), (math.pi / 2, 0, 0),
                 _cyl(0.0095, KNUCKLE_SIZE[1]), "grey")
    out += _geom("collision", f"{finger}_knuckle_collision", KNUCKLE_CENTER, (0, 0, 0), _box(KNUCKLE_SIZE))
    out += "  </link>\n"
    return out


def _proximal(finger: str) -> str:
    m = MASS["proximal"]
    c = (A2 / 2, 0.0, 0.0)
    out = f'  <link name="{finger}_proximal">\n'
    out += _inertial(m, c, *_box_inertia(m, *PROX_SIZE))
    out += _geom("visual", f"{finger}_proximal_visual", c, (0, 0, 0), _box(PROX_SIZE), "grey")
    out += _geom("visual", f"{finger}_proximal_hub_visual", (A2, 0, 0), (0, 0, 0),
                 _cyl(PROX_SIZE[1] / 2, PROX_SIZE[2]), "grey")
    out += _geom("collision", f"{finger}_proximal_collision", c, (0, 0, 0), _box(PROX_SIZE))
    out += "  </link>\n"
    return out


def _distal(finger: str) -> str:
    m = MASS["distal"]
    # Palmar face through the D-H fingertip point (A3, D3): the box spans y in [D3 - t, D3].
    c = (A3 / 2, D3 - DIST_SIZE[1] / 2, 0.0)
    out = f'  <link name="{finger}_distal">\n'
    out += _inertial(m, c, *_box_inertia(m, *DIST_SIZE))
    body = (A3 - 0.004, DIST_SIZE[1], DIST_SIZE[2])
    out += _geom("visual", f"{finger}_distal_visual", (body[0] / 2, c[1], 0), (0, 0, 0), _box(body), "grey")
    pad = (A3 * 0.7, 0.002, DIST_SIZE[2] * 0.9)
    out += _geom("visual", f"{finger}_distal_pad_visual", (A3 - pad[0] / 2, D3 - 0.001, 0), (0, 0, 0),
                 _box(pad), "pad")
    out += _geom("visual", f"{finger}_distal_tip_visual", (A3 - 0.004, c[1], 0), (0, 0, 0),
                 _cyl(0.004, DIST_SIZE[2]), "pad")
    out += _geom("collision", f"{finger}_distal_collision", c, (0, 0, 0), _box(DIST_SIZE))
    out += "  </link>\n"
    return out


def _joint(name: str, kind: str, parent: str, child: str, xyz, rpy, axis=None, lim=None) -> str:
    out = f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    out += f'    <origin xyz="{_v(*xyz)}" rpy="{_v(*rpy)}"/>\n'
    if axis is not None:
        out += f'    <axis xyz="{_v(*axis)}"/>\n'
    if lim is not None:
        out += f'    <limit lower="{_f(lim[0])}" upper="{_f(lim[1])}" effort="5" velocity="2"/>\n'
    return out + "  </joint>\n"


HEADER = f"""<?xml version="1.0"?>
<!--
  Barrett BH8-280 hand, generated by models/make_barrett_urdf.py (edit that script, not this file).

  KINEMATICS. From the D-H table of the BH8 user's manual (Craig's modified convention,
  T_(i-1,i) = RotX(alpha_(i-1)) TransX(a_(i-1)) RotZ(theta_i) TransZ(d_i)), for finger k:
      joint 1 (spread):   a = r*Aw, alpha = 0,     d = Dw, theta = r*theta_3 - j*pi/2
      joint 2 (proximal): a = A1,   alpha = pi/2,  d = 0,  theta = theta_k1   (Phi2 = 0)
      joint 3 (distal):   a = A2,   alpha = 0,     d = 0,  theta = theta_k2
      tip:                a = A3,   alpha = -pi/2, d = D3, theta = 0
  with (r, j) = (-1, 1), (1, 1), (0, -1) for fingers 1, 2, 3 and Aw = {AW * 1e3:g} mm, A1 = {A1 * 1e3:g} mm,
  A2 = {A2 * 1e3:g} mm, A3 = {A3 * 1e3:g} mm, D3 = {D3 * 1e3:g} mm, Dw = {DW * 1e3:g} mm.
  theta_k2 here is the paper's theta_i2: the TOTAL bend of the distal link relative to the
  proximal link (the manual writes it as theta_k3 + Phi3, with a built-in Phi3 of about 42 deg;
  the paper and GraspIt! use theta_i2 = theta_i1 / 3 + pi / 4, eq. 23).

  FRAMES. The palm body's frame is the paper's palm frame H (5.1.1): origin at the centre of the
  palm surface, which is the plane of the proximal joint axes (Dw above the wrist frame W, so
  W = H translated by -Dw along z); z_H is the palm normal pointing toward the object; x_H joins
  the spread axes of fingers 1 (at x = -Aw) and 2 (x = +Aw); finger 3 lies on +y_H.
  The URDF joint origins are the D-H transforms: spread joint = TransX(r*Aw) RotZ(-j*pi/2) with
  axis r*z (fingers 1, 2; finger 3's knuckle is welded); proximal joint = TransX(A1) RotX(pi/2),
  axis z; distal joint = TransX(A2), axis z; frame fingerK_tip = TransX(A3) RotX(-pi/2) TransZ(D3)
  = the point (A3, D3, 0) of the distal frame. In every link frame x runs along the link and
  +y points to the palmar side (the side the finger closes toward).

  ANGLES. spread theta_3 in [0, pi]: fingers 1 and 2 turn by -theta_3 and +theta_3 about their
  axes, mirror images in the plane x_H = 0; at theta_3 = 0 both point along -y_H, opposite
  finger 3 (the paper's spread 0). Proximal theta_i1 in [0, 0.8 pi] (eq. 22), 0 = link straight
  out in the palm plane, closing turns it toward +z_H. Distal theta_i2 in [pi/4, {DISTAL_UPPER:.6f}]:
  the lower limit is the coupled value at theta_i1 = 0, the upper one the coupled value at
  theta_i1 = 0.8 pi, so the coupling of eq. 23 never leaves the range; after a breakaway the
  distal joint keeps closing up to that same limit.

  NO <mimic>. Drake 1.51 parses <mimic> into a coupler constraint. A continuous plant
  (time_step = 0) then refuses to evaluate its dynamics ("Continuous time does not support
  constraints"), and a discrete SAP plant would enforce theta_i2 = theta_i1/3 + pi/4 at all times,
  which rules out the breakaway clutch of 5.1. So the distal joints are independent DOF and
  drake_grasp.hand applies the coupling when it sets positions.

  GEOMETRY. Collision: one primitive per link (palm cylinder dia. {PALM_RADIUS * 2e3:g} x {PALM_DEPTH * 1e3:g} mm
  below z_H = 0; knuckle box; proximal box {PROX_SIZE[0] * 1e3:g} x {PROX_SIZE[2] * 1e3:g} x {PROX_SIZE[1] * 1e3:g} mm (length x width x
  thickness); distal box {DIST_SIZE[0] * 1e3:g} x {DIST_SIZE[2] * 1e3:g} x {DIST_SIZE[1] * 1e3:g} mm whose palmar face passes through the fingertip
  point). Masses are approximate (total about 1 kg), for completeness only.
-->
<robot name="barrett">
  <material name="grey"><color rgba="{GREY}"/></material>
  <material name="dark"><color rgba="{DARK}"/></material>
  <material name="pad"><color rgba="{PAD}"/></material>
"""


def make_urdf() -> str:
    """Return the URDF text."""
    out = HEADER + _palm()
    out += '  <frame name="wrist_W" link="palm" xyz="' + _v(0, 0, -DW) + '" rpy="0 0 0"/>\n'
    for finger, (r, j) in FINGERS.items():
        out += f"\n  <!-- {finger}: r = {r}, j = {j} -->\n"
        out += _knuckle(finger) + _proximal(finger) + _distal(finger)
        xyz, rpy = (r * AW, 0.0, 0.0), (0.0, 0.0, -j * math.pi / 2)
        if r == 0:
            out += _joint(f"{finger}_knuckle_joint", "fixed", "palm", f"{finger}_knuckle", xyz, rpy)
        else:
            out += _joint(f"{finger}_spread_joint", "revolute", "palm", f"{finger}_knuckle", xyz, rpy,
                          (0, 0, r), (0.0, SPREAD_UPPER))
        out += _joint(f"{finger}_proximal_joint", "revolute", f"{finger}_knuckle", f"{finger}_proximal",
                      (A1, 0, 0), (math.pi / 2, 0, 0), (0, 0, 1), (0.0, PROXIMAL_UPPER))
        out += _joint(f"{finger}_distal_joint", "revolute", f"{finger}_proximal", f"{finger}_distal",
                      (A2, 0, 0), (0, 0, 0), (0, 0, 1), (DISTAL_LOWER, DISTAL_UPPER))
        out += (f'  <frame name="{finger}_tip" link="{finger}_distal" xyz="{_v(A3, D3, 0)}" '
                f'rpy="{_v(-math.pi / 2, 0, 0)}"/>\n')
    return out + "</robot>\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only compare with the committed file")
    args = parser.parse_args(argv)
    path = Path(__file__).resolve().parent / "barrett.urdf"
    text = make_urdf()
    if args.check:
        same = path.exists() and path.read_text() == text
        print(f"{path}: {'up to date' if same else 'differs from the generator'}")
        return 0 if same else 1
    path.write_text(text)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
