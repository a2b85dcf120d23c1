"""Write ``models/shadow/``: the Shadow Dexterous Hand converted from gymnasium-robotics' MJCF.

Usage::

    python models/make_shadow_urdf.py          # rewrites models/shadow/shadow.urdf and meshes/
    python models/make_shadow_urdf.py --check  # exit 1 if a committed file differs

Source: the MJCF ``envs/assets/hand/robot.xml`` (+ ``shared.xml``, ``shared_asset.xml``) and
the STL meshes ``envs/assets/stls/hand/`` of the installed ``gymnasium-robotics`` package.
Their legal notice, ``envs/assets/LICENSE.md``, says the ShadowHand model "is based on models
provided by ShadowRobot" (sr_common, ``sr_description/hand/model``) "and on code used under
the following license: (C) Vikash Kumar, CSE, UW. Licensed under Apache License, Version 2.0";
the package itself is MIT-licensed. ``models/shadow/LICENSE.md`` is a verbatim copy of that
notice (it must be kept together with the derived files) and ``models/README.md`` says what
was changed.

What the conversion does:

* Keeps the palm and everything below it; drops the mount, the forearm, the wrist body and
  the two wrist joints (WRJ1, WRJ0). The palm becomes the root link (the hand's floating base).
* Renames bodies and joints: ``robot0:ffknuckle`` -> ``ffknuckle``; the MJCF numbers the joints
  from 0 (``FFJ0`` is the distal joint), the URDF uses Shadow's own numbering from 1
  (``FFJ1`` distal ... ``FFJ4`` abduction, ``LFJ5`` little-finger metacarpal, ``THJ1`` ...
  ``THJ5`` thumb rotation): every MJCF joint number + 1.
* Copies positions, orientations, hinge axes, ranges, masses and inertias exactly (each
  inertia tensor rotated from the MJCF's principal axes into the link frame).
* Effort limits from the MJCF position actuators' ``forcerange`` [N m]; the distal joints J1
  of FF/MF/RF/LF have no actuator of their own (a tendon couples them to J2, whose actuator
  drives both), so they get J2's limit. Velocity limits are not in the MJCF: 2 rad/s for every
  joint (a placeholder; drake_grasp does not use them).
* Visual geometry: each STL mesh (millimetres, ``scale="0.001"``) written once as a metre OBJ.
* Collision geometry: per link, the convex hull (trimesh) of that link's visual meshes, in the
  link frame, as its own OBJ declared ``<drake:declare_convex/>``, so Drake's ``Convex`` is
  exactly the hull written here. The palm mesh is split by the plane of the palm's face
  (y = PALM_FACE_Y) into the palm slab and the thenar pad, one hull each: a single hull would
  bridge the hollow between the thenar pad and the palm face.
* Fingertip frames ``fftip`` ... ``thtip`` at the MJCF's sites ``S_fftip`` ... ``S_thtip``, and
  the palm frame ``palm_H`` (see PALM_H below).
* The tendon couplings (``T_FFJ1c`` ...: 0.00705 J0 - 0.00805 J1 = 0, i.e. J1 = 1.1418 J2 in
  Shadow's numbering) are not written into the URDF (no <mimic>, see below); they are the
  couplings of ``models/shadow.yaml``, and ``tests/test_models.py`` checks the ratio there
  against the tendon coefficients.

No <mimic>: Drake 1.51 turns <mimic> into a coupler constraint, which a continuous plant
refuses; drake_grasp applies the YAML's couplings itself.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

OUT_DIR = Path(__file__).resolve().parent / "shadow"
PREFIX = "robot0:"
ROOT = "palm"  # the MJCF body that becomes the URDF's root link

# The palm's face (the side the fingers close toward) is the plane y = PALM_FACE_Y of the
# palm body (the MJCF's palm collision box C_palm0 spans y in [-0.0111, 0.0111]; the palm
# mesh's flat face is at y = -11.5 mm, the thenar pad bulges to -22.9 mm).
PALM_FACE_Y = -0.0115  # [m]
# The palm frame H: on the palm's face, midway between the middle and ring fingers (x = 0),
# at the middle of the palm's height (wrist joint z = 0 ... knuckles z = 0.095 -> 0.05);
# z_H = -y_palm (out of the palm, the approach direction), y_H = +z_palm (toward the
# fingers), x_H = +x_palm (toward the thumb): RPY = (pi/2, 0, 0).
PALM_H_XYZ = (0.0, PALM_FACE_Y, 0.05)
PALM_H_RPY = (math.pi / 2, 0.0, 0.0)

MADE_FROM = "1.4.2"  # the gymnasium-robotics release the committed files were made from
VELOCITY = 2.0  # [rad/s] placeholder velocity limit (not in the MJCF)
GREY = "0.85 0.85 0.87 1"


def source_dir() -> Path:
    """gymnasium-robotics' ``envs/assets`` folder (raises ImportError if not installed)."""
    import importlib.util

    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or spec.origin is None:
        raise ImportError("gymnasium-robotics is not installed; pip install gymnasium-robotics "
                          "(the Shadow hand is converted from its MJCF and meshes)")
    return Path(spec.origin).parent / "envs" / "assets"


# ------------------------------------------------------------------------ number formats
def _f(x: float, digits: int = 9) -> str:
    s = f"{x:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _v(xs, digits: int = 9) -> str:
    return " ".join(_f(float(x), digits) for x in xs)


def _floats(text: str | None, default) -> np.ndarray:
    return np.array([float(t) for t in text.split()]) if text else np.array(default, dtype=float)


# ------------------------------------------------------------------------ rotations
def _quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _axisangle_to_matrix(a) -> np.ndarray:
    axis, angle = np.asarray(a[:3], dtype=float), float(a[3])
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _orientation(el: ET.Element) -> np.ndarray:
    """The rotation of an MJCF body/geom/site element (quat or axisangle; radians)."""
    if el.get("euler") is not None or el.get("xyaxes") is not None or el.get("zaxis") is not None:
        raise ValueError(f"{el.get('name')}: only quat/axisangle orientations are converted")
    if el.get("axisangle") is not None:
        return _axisangle_to_matrix(_floats(el.get("axisangle"), ()))
    return _quat_to_matrix(_floats(el.get("quat"), (1, 0, 0, 0)))


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(math.cos(pitch)) < 1e-9:
        raise ValueError("gimbal lock in a converted orientation")
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


# ------------------------------------------------------------------------ names
def _strip(name: str) -> str:
    return name[len(PREFIX):] if name.startswith(PREFIX) else name


def shadow_joint_name(mjcf_name: str) -> str:
    """MJCF joint name -> Shadow's numbering: robot0:FFJ0 -> FFJ1, robot0:THJ4 -> THJ5."""
    base = _strip(mjcf_name)
    stem = base.rstrip("0123456789")
    return f"{stem}{int(base[len(stem):]) + 1}"


# ------------------------------------------------------------------------ meshes
def _obj_text(vertices: np.ndarray, faces: np.ndarray, comment: str) -> str:
    lines = [f"# {comment}"]
    lines += [f"v {_v(v, 6)}" for v in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def _load_stl(path: Path, scale: np.ndarray):
    import trimesh

    mesh = trimesh.load(path, force="mesh", process=True)  # merges duplicate STL vertices
    return np.asarray(mesh.vertices) * scale, np.asarray(mesh.faces)


def _hull(points: np.ndarray):
    import trimesh

    hull = trimesh.convex.convex_hull(np.round(points, 6))
    return np.asarray(hull.vertices), np.asarray(hull.faces)


def _split_at_y(vertices: np.ndarray, faces: np.ndarray, y: float) -> list[np.ndarray]:
    """Points of the mesh on each side of the plane y = const, with the section points."""
    tri = vertices[faces]  # (n, 3, 3)
    section = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        pa, pb = tri[:, a], tri[:, b]
        da, db = pa[:, 1] - y, pb[:, 1] - y
        cross = (da * db) < 0
        t = da[cross] / (da[cross] - db[cross])
        section.append(pa[cross] + t[:, None] * (pb[cross] - pa[cross]))
    section = np.concatenate(section)
    above = np.concatenate([vertices[vertices[:, 1] >= y], section])
    below = np.concatenate([vertices[vertices[:, 1] <= y], section])
    return [above, below]


# ------------------------------------------------------------------------ conversion
def _inertial(el: ET.Element) -> str:
    m = float(el.get("mass"))
    com = _floats(el.get("pos"), (0, 0, 0))
    R = _quat_to_matrix(_floats(el.get("quat"), (1, 0, 0, 0)))
    I = R @ np.diag(_floats(el.get("diaginertia"), ())) @ R.T
    return (
        f'    <inertial>\n      <origin xyz="{_v(com)}" rpy="0 0 0"/>\n      <mass value="{_f(m)}"/>\n'
        f'      <inertia ixx="{I[0, 0]:.6e}" ixy="{I[0, 1]:.6e}" ixz="{I[0, 2]:.6e}" '
        f'iyy="{I[1, 1]:.6e}" iyz="{I[1, 2]:.6e}" izz="{I[2, 2]:.6e}"/>\n    </inertial>\n'
    )


def convert(src: Path | None = None) -> dict[str, str]:
    """The converted model: {path relative to models/shadow/: file text}."""
    src = source_dir() if src is None else Path(src)
    robot = ET.parse(src / "hand" / "robot.xml").getroot()
    shared = ET.parse(src / "hand" / "shared.xml").getroot()
    assets = ET.parse(src / "hand" / "shared_asset.xml").getroot()
    mesh_dir = src / "stls" / "hand"

    meshes = {m.get("name"): (m.get("file"), _floats(m.get("scale"), (1, 1, 1))) for m in assets.iter("mesh")}
    effort = {}
    for act in shared.find("actuator"):
        lo, hi = _floats(act.get("forcerange"), ())
        effort[act.get("joint")] = max(abs(lo), abs(hi))
    root = next(b for b in robot.iter("body") if b.get("name") == PREFIX + ROOT)

    files: dict[str, str] = {}
    links, joints, frames = [], [], []
    stl_cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def visual_mesh(mesh_name: str) -> tuple[str, np.ndarray, np.ndarray]:
        fname, scale = meshes[mesh_name]
        if fname not in stl_cache:
            stl_cache[fname] = _load_stl(mesh_dir / fname, scale)
            v, f = stl_cache[fname]
            files[f"meshes/{Path(fname).stem}.obj"] = _obj_text(
                v, f, f"{fname} of gymnasium-robotics' Shadow hand, in metres (see ../LICENSE.md)")
        return f"meshes/{Path(fname).stem}.obj", *stl_cache[fname]

    def walk(body: ET.Element, parent: str | None):
        name = _strip(body.get("name"))
        out = f'  <link name="{name}">\n' + _inertial(body.find("inertial"))
        parts = []  # (vertices in the link frame, faces) of each visual mesh
        for geom in body.findall("geom"):
            if geom.get("class") != "robot0:D_Vizual":
                continue  # the MJCF's capsule/box collision geoms and 1 mm marker boxes
            path, v, f = visual_mesh(geom.get("mesh"))
            p, R = _floats(geom.get("pos"), (0, 0, 0)), _orientation(geom)
            out += (f'    <visual name="{_strip(geom.get("name"))}">\n'
                    f'      <origin xyz="{_v(p)}" rpy="{_v(_rpy(R))}"/>\n'
                    f'      <geometry><mesh filename="{path}"/></geometry>\n'
                    f'      <material name="grey"/>\n    </visual>\n')
            parts.append((v @ R.T + p, f))
        if parts:
            offsets = np.cumsum([0] + [len(v) for v, _ in parts])
            pts = np.concatenate([v for v, _ in parts])
            tris = np.concatenate([f + o for (_, f), o in zip(parts, offsets)])
            pieces = _split_at_y(pts, tris, PALM_FACE_Y) if name == ROOT else [pts]
            for i, piece in enumerate(pieces):
                cname = f"{name}_hull" if len(pieces) == 1 else f"{name}_hull{i}"
                hv, hf = _hull(piece)
                files[f"meshes/{cname}.obj"] = _obj_text(
                    hv, hf, f"convex hull of link {name}'s visual mesh{'' if len(pieces) == 1 else f' (piece {i})'}, "
                            "link frame, metres (made by ../make_shadow_urdf.py)")
                out += (f'    <collision name="{cname}">\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
                        f'      <geometry><mesh filename="meshes/{cname}.obj"><drake:declare_convex/></mesh></geometry>\n'
                        f'    </collision>\n')
        links.append(out + "  </link>\n")
        for site in body.findall("site"):
            if site.get("name", "").startswith(PREFIX + "S_"):
                frames.append(f'  <frame name="{_strip(site.get("name"))[2:]}" link="{name}" '
                              f'xyz="{_v(_floats(site.get("pos"), (0, 0, 0)))}" rpy="0 0 0"/>\n')
        if parent is not None:
            (joint,) = body.findall("joint")
            if joint.get("type") != "hinge" or np.any(_floats(joint.get("pos"), (0, 0, 0)) != 0):
                raise ValueError(f"{joint.get('name')}: only hinges at the body origin are converted")
            lo, hi = _floats(joint.get("range"), ())
            mj = joint.get("name")
            lead = mj[:-1] + str(int(mj[-1]) + 1)  # J0 has no actuator: its tendon's J1 does
            eff = effort.get(mj, effort.get(lead))
            R = _orientation(body)
            joints.append(
                f'  <joint name="{shadow_joint_name(mj)}" type="revolute">\n'
                f'    <parent link="{parent}"/>\n    <child link="{name}"/>\n'
                f'    <origin xyz="{_v(_floats(body.get("pos"), (0, 0, 0)))}" rpy="{_v(_rpy(R))}"/>\n'
                f'    <axis xyz="{_v(_floats(joint.get("axis"), ()))}"/>\n'
                f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(eff)}" velocity="{_f(VELOCITY)}"/>\n'
                f"  </joint>\n")
        for child in body.findall("body"):
            walk(child, name)

    walk(root, None)
    frames.append(f'  <frame name="palm_H" link="{ROOT}" xyz="{_v(PALM_H_XYZ)}" rpy="{_v(PALM_H_RPY)}"/>\n')

    digests = []
    for rel in ("LICENSE.md", "hand/robot.xml", "hand/shared.xml", "hand/shared_asset.xml",
                *(f"stls/hand/{f}" for f in sorted(stl_cache))):
        digests.append(f"    {rel}  sha256 {hashlib.sha256((src / rel).read_bytes()).hexdigest()}")
    sources = f"  made from gymnasium-robotics {MADE_FROM}; source files (relative to envs/assets/):\n"
    files["shadow.urdf"] = (HEADER.replace("@SOURCES@", sources + "\n".join(digests))
                            + "".join(links) + "\n" + "".join(joints) + "\n" + "".join(frames) + "</robot>\n")
    files["LICENSE.md"] = (src / "LICENSE.md").read_text()
    return dict(sorted(files.items()))


HEADER = f"""<?xml version="1.0"?>
<!--
  The Shadow Dexterous Hand (right hand, 5 fingers, 22 joints), converted by
  models/make_shadow_urdf.py (edit that script, not this file) from the MJCF and STL meshes
  of the gymnasium-robotics package (envs/assets/hand/robot.xml, shared*.xml, stls/hand/):
@SOURCES@
  LICENCE. gymnasium-robotics is MIT-licensed; its envs/assets/LICENSE.md, copied verbatim
  to models/shadow/LICENSE.md and to be kept with these files, says: "The model of the
  ShadowHand is based on models provided by ShadowRobot
  (https://github.com/shadow-robot/sr_common/tree/kinetic-devel/sr_description/hand/model),
  and on code used under the following license: (C) Vikash Kumar, CSE, UW. Licensed under
  Apache License, Version 2.0".

  CHANGES (Apache-2.0 section 4(b)). Converted from MJCF to URDF; the mount, forearm, wrist
  and the wrist joints WRJ1/WRJ0 removed (the palm is the root link); joints renamed to
  Shadow's numbering (MJCF J0..J4 -> J1..J5: FFJ1 distal ... FFJ4 abduction, LFJ5, THJ1 ...
  THJ5); meshes converted from STL (mm) to OBJ (m); collision geometry replaced by the convex
  hulls of the visual meshes (the palm: two hulls, split at its face y = {PALM_FACE_Y * 1e3:g} mm);
  effort limits from the MJCF actuators' forcerange [N m] (J1 of FF/MF/RF/LF: J2's, the
  tendon-coupled pair shares one actuator); velocity limits {VELOCITY:g} rad/s (placeholder, not in the
  MJCF); fingertip frames at the MJCF sites S_*tip; palm frame palm_H added. Masses, inertias,
  positions, axes and ranges are the MJCF's.

  FRAMES. palm: the MJCF palm body (z from the wrist toward the fingers, x toward the thumb
  side and the first finger, -y out of the palm's face). palm_H: the palm frame H on the palm's
  face (z_H = -y_palm, the approach direction; y_H = +z_palm toward the fingers).
-->
<robot name="shadow_hand" xmlns:drake="http://drake.mit.edu">
  <material name="grey"><color rgba="{GREY}"/></material>
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only compare with the committed files")
    args = parser.parse_args(argv)
    files = convert()
    if args.check:
        stale = [rel for rel, text in files.items()
                 if not (OUT_DIR / rel).exists() or (OUT_DIR / rel).read_text() != text]
        extra = sorted(str(p.relative_to(OUT_DIR)) for p in OUT_DIR.rglob("*")
                       if p.is_file() and str(p.relative_to(OUT_DIR)) not in files)
        for rel in stale:
            print(f"{OUT_DIR / rel}: differs from the generator")
        for rel in extra:
            print(f"{OUT_DIR / rel}: not made by the generator")
        print(f"{OUT_DIR}: {'up to date' if not stale and not extra else 'out of date'}")
        return 0 if not stale and not extra else 1
    (OUT_DIR / "meshes").mkdir(parents=True, exist_ok=True)
    for rel, text in files.items():
        (OUT_DIR / rel).write_text(text)
    total = sum((OUT_DIR / rel).stat().st_size for rel in files)
    print(f"wrote {len(files)} files to {OUT_DIR} ({total / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
