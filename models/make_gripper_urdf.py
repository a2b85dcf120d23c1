"""Write ``models/gripper.urdf``: a parallel-jaw gripper of the Franka Hand class.

Usage::

    python models/make_gripper_urdf.py          # rewrites models/gripper.urdf
    python models/make_gripper_urdf.py --check  # exit 1 if the committed file differs

The numbers below are the single source of the model: ``tests/test_models.py`` checks that
the committed URDF equals this script's output and that its forward kinematics give the
fingertip separation 2 * opening. Dimensions are metres, masses kilograms, forces newtons.

Sources (the header of the URDF repeats them):

* Franka Emika, *Franka Hand* technical data (the Panda / FR3 product datasheet and
  docs.franka.de, "Robot and interface specifications"): parallel gripper, travel 80 mm
  (0-40 mm per finger), grasping force 70 N continuous and 140 N maximum, finger speed up to
  50 mm/s, hand mass about 0.73 kg.
* franka_description (Franka's URDF, Apache-2.0) for the kinematics: the finger joints sit
  58.4 mm above the flange and the TCP (centre of the fingertip pads) 103.4 mm above it.
* The outline of the hand body and of the fingers is approximate (rounded from the published
  drawings: a body about 200 x 60 mm, fingertip pads about 18 mm square). It is our geometry,
  not Franka's meshes; no Franka file is copied.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

# --- Datasheet and kinematics ------------------------------------------------------------
STROKE = 0.040  # [m] travel of each finger: 0 = closed (pads touch), 0.04 = open (80 mm apart)
FINGER_BASE_Z = 0.0584  # [m] finger joint frames above the flange (franka_description)
TCP_Z = 0.1034  # [m] centre of the fingertip pads above the flange (franka_description)
FORCE_CONTINUOUS = 70.0  # [N] continuous grasping force (datasheet): the URDF effort limit
FORCE_MAX = 140.0  # [N] maximum grasping force (datasheet), stated in the header only
FINGER_SPEED = 0.05  # [m/s] per finger (datasheet)
MASS_HAND = 0.70  # [kg] hand body; with the two fingers about the datasheet's 0.73 kg
MASS_FINGER = 0.015  # [kg] each finger (franka_description)

# --- Geometry (approximate outline, see the module docstring) ----------------------------
# Hand body: a box from the flange (z = 0) up to the hand's face z = FINGER_BASE_Z, long
# along y (the stroke direction), narrow along x.
BODY_SIZE = (0.060, 0.200, FINGER_BASE_Z)  # x, y, z [m]
# Each finger, in its own frame (origin on the hand's face at the finger's joint; +y points
# away from the other finger, so the inner, gripping side is -y; z up, out of the face):
#   pad:   the gripping pad whose inner face is the plane y = 0 (it touches the other pad
#          at opening 0) and whose centre is at the TCP height;
#   stem:  the finger body behind the pad, from the face up to the fingertip.
PAD_SIZE = (0.0175, 0.008, 0.0185)  # x (width), y (thickness), z (height) [m]
PAD_CENTER = (0.0, PAD_SIZE[1] / 2, TCP_Z - FINGER_BASE_Z)
STEM_SIZE = (0.020, 0.012, TCP_Z - FINGER_BASE_Z + PAD_SIZE[2] / 2)
STEM_CENTER = (0.0, PAD_SIZE[1] + STEM_SIZE[1] / 2, STEM_SIZE[2] / 2)

GREY = "0.85 0.85 0.87 1"
DARK = "0.18 0.18 0.20 1"
PAD = "0.08 0.08 0.09 1"


def _f(x: float) -> str:
    """Format a float compactly and exactly enough (1e-12 m)."""
    s = f"{x:.12f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _box_inertia(m: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    return m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12


def _inertial(m: float, com, ixx: float, iyy: float, izz: float) -> str:
    return (
        f'    <inertial>\n      <origin xyz="{_v(*com)}"/>\n      <mass value="{_f(m)}"/>\n'
        f'      <inertia ixx="{ixx:.4e}" iyy="{iyy:.4e}" izz="{izz:.4e}" ixy="0" ixz="0" iyz="0"/>\n'
        f"    </inertial>\n"
    )


def _box(kind: str, name: str, center, size, material: str | None = None) -> str:
    mat = f'      <material name="{material}"/>\n' if material else ""
    return (
        f'    <{kind} name="{name}">\n      <origin xyz="{_v(*center)}" rpy="0 0 0"/>\n'
        f'      <geometry><box size="{_v(*size)}"/></geometry>\n{mat}    </{kind}>\n'
    )


def _hand() -> str:
    center = (0.0, 0.0, BODY_SIZE[2] / 2)
    out = '  <link name="hand">\n'
    out += _inertial(MASS_HAND, center, *_box_inertia(MASS_HAND, *BODY_SIZE))
    # The visual body stops 1 mm short of the face, where a dark face plate begins, so no
    # two visual faces are coplanar (they would flicker in Meshcat).
    plate = 0.001
    body = (BODY_SIZE[0], BODY_SIZE[1], BODY_SIZE[2] - plate)
    out += _box("visual", "hand_visual", (0, 0, body[2] / 2), body, "grey")
    out += _box("visual", "hand_face_visual", (0, 0, BODY_SIZE[2] - plate / 2),
                (BODY_SIZE[0] - 0.004, BODY_SIZE[1] - 0.004, plate), "dark")
    out += _box("collision", "hand_collision", center, BODY_SIZE)
    return out + "  </link>\n"


def _finger(side: str) -> str:
    m = MASS_FINGER
    out = f'  <link name="{side}_finger">\n'
    out += _inertial(m, STEM_CENTER, *_box_inertia(m, *STEM_SIZE))
    out += _box("visual", f"{side}_finger_visual", STEM_CENTER, STEM_SIZE, "grey")
    # the visual pad is 0.5 mm thinner than its collision box, on the stem's side
    pad_vis = (PAD_SIZE[0], PAD_SIZE[1] - 0.0005, PAD_SIZE[2])
    out += _box("visual", f"{side}_pad_visual", (0, pad_vis[1] / 2, PAD_CENTER[2]), pad_vis, "pad")
    out += _box("collision", f"{side}_finger_collision", STEM_CENTER, STEM_SIZE)
    out += _box("collision", f"{side}_pad_collision", PAD_CENTER, PAD_SIZE)
    return out + "  </link>\n"


def _joint(side: str, yaw: float) -> str:
    return (
        f'  <joint name="{side}_finger_joint" type="prismatic">\n'
        f'    <parent link="hand"/>\n    <child link="{side}_finger"/>\n'
        f'    <origin xyz="{_v(0, 0, FINGER_BASE_Z)}" rpy="{_v(0, 0, yaw)}"/>\n'
        f'    <axis xyz="0 1 0"/>\n'
        f'    <limit lower="0" upper="{_f(STROKE)}" effort="{_f(FORCE_CONTINUOUS)}" '
        f'velocity="{_f(FINGER_SPEED)}"/>\n'
        f"  </joint>\n"
    )


HEADER = f"""<?xml version="1.0"?>
<!--
  Parallel-jaw gripper of the Franka Hand class, generated by models/make_gripper_urdf.py
  (edit that script, not this file). Described for drake_grasp by models/gripper.yaml.

  SOURCES. Franka Emika, "Franka Hand" technical data (Panda / FR3 product datasheet,
  docs.franka.de "Robot and interface specifications"): travel {2 * STROKE * 1e3:g} mm ({STROKE * 1e3:g} mm per finger),
  grasping force {FORCE_CONTINUOUS:g} N continuous / {FORCE_MAX:g} N maximum, finger speed up to {FINGER_SPEED * 1e3:g} mm/s, hand
  about 0.73 kg. Kinematics as in Franka's franka_description URDF (Apache-2.0): finger joints
  {FINGER_BASE_Z * 1e3:g} mm above the flange, TCP {TCP_Z * 1e3:g} mm above it. The outline of the body and the
  fingers is approximate (rounded from the published drawings) and is our own geometry; no
  Franka mesh or file is copied. Licence of this file: the project's (BSD-3-Clause).

  FRAMES. Link "hand": origin at the centre of the flange, z out of the flange toward the
  fingertips, y along the stroke (left finger on +y, right finger on -y). Frame "palm" is the
  palm frame H: on the hand's face (z = {FINGER_BASE_Z * 1e3:g} mm) midway between the fingers, z_H = the
  approach direction, out between the fingertips. Frame "tcp": the centre between the pads,
  {(TCP_Z - FINGER_BASE_Z) * 1e3:g} mm above H. Frames "left_pad" / "right_pad": the centre of each pad's gripping face.

  JOINTS. left_finger_joint and right_finger_joint, prismatic, 0 (closed: the pads touch) to
  {STROKE:g} m (open), each moving its finger away from the other as it opens. The right finger's
  frame is the left one's turned by pi about z_H, so both fingers share one geometry and one
  axis (+y of the finger frame). Fingertip separation = left + right opening. effort = the
  continuous grasping force {FORCE_CONTINUOUS:g} N (the maximum, {FORCE_MAX:g} N, is not a sustained limit).
  NO <mimic>: the real hand drives both fingers with one motor, but Drake turns <mimic> into
  a constraint that a continuous plant refuses; drake_grasp closes both joints at one speed.

  GEOMETRY. Collision boxes: hand body {BODY_SIZE[1] * 1e3:g} x {BODY_SIZE[0] * 1e3:g} x {BODY_SIZE[2] * 1e3:g} mm (stroke x depth x height);
  each finger a stem {STEM_SIZE[0] * 1e3:g} x {STEM_SIZE[1] * 1e3:g} x {STEM_SIZE[2] * 1e3:g} mm and a pad {PAD_SIZE[0] * 1e3:g} x {PAD_SIZE[1] * 1e3:g} x {PAD_SIZE[2] * 1e3:g} mm (width x thickness x
  height) whose gripping face is the plane y = 0 of the finger frame, centred at the TCP
  height. Masses: hand body {MASS_HAND:g} kg, fingers {MASS_FINGER:g} kg each; inertias of uniform boxes.
-->
<robot name="gripper">
  <material name="grey"><color rgba="{GREY}"/></material>
  <material name="dark"><color rgba="{DARK}"/></material>
  <material name="pad"><color rgba="{PAD}"/></material>
"""


def make_urdf() -> str:
    """Return the URDF text."""
    out = HEADER + _hand()
    out += f'  <frame name="palm" link="hand" xyz="{_v(0, 0, FINGER_BASE_Z)}" rpy="0 0 0"/>\n'
    out += f'  <frame name="tcp" link="hand" xyz="{_v(0, 0, TCP_Z)}" rpy="0 0 0"/>\n'
    for side, yaw in (("left", 0.0), ("right", math.pi)):
        out += f"\n  <!-- {side} finger -->\n" + _finger(side) + _joint(side, yaw)
        out += (f'  <frame name="{side}_pad" link="{side}_finger" '
                f'xyz="{_v(0, 0, PAD_CENTER[2])}" rpy="0 0 0"/>\n')
    return out + "</robot>\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only compare with the committed file")
    args = parser.parse_args(argv)
    path = Path(__file__).resolve().parent / "gripper.urdf"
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
