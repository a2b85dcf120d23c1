"""Make the object library of the paper (§6.2, Table 3) deterministically.

Writes ``objects/<name>.obj`` for the eleven grasped objects (watertight, metres, origin at
the centre of mass, z up) and the two environments (``table``, ``obstacles``), which are
authored in the file coordinates of the object they surround, then the committed convex
pieces ``objects/pieces/<name>-<key>.npz`` so that a clean clone never runs CoACD for a
shipped object.

Usage::

    python objects/make_objects.py                       # meshes + pieces (about a minute)
    python objects/make_objects.py --no-pieces           # meshes only (a second)
    python objects/make_objects.py --preview objects/preview.png

Needs trimesh and manifold3d (``pip install -e .[objects]``); the pieces need coacd.
Running it twice gives byte-identical OBJ files: every random draw is seeded and every
float is written as ``%.7f`` (0.1 µm).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

OUT_DIR = Path(__file__).resolve().parent
SEED = 20240613

# ------------------------------------------------------------------ small helpers


def _union(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(list(meshes), engine="manifold")


def _from_manifold(m) -> trimesh.Trimesh:
    out = m.to_mesh()
    return trimesh.Trimesh(np.asarray(out.vert_properties[:, :3], float), np.asarray(out.tri_verts))


def _revolve(profile_rz, sections: int = 96) -> trimesh.Trimesh:
    """Solid of revolution about z of a closed (r, z) profile that starts and ends on the axis."""
    mesh = trimesh.creation.revolve(np.asarray(profile_rz, float), sections=sections)
    mesh.merge_vertices()
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _capsule(a, b, radius: float) -> trimesh.Trimesh:
    """Capsule from a to b: the convex hull of two spheres (trimesh's own fails below 5 mm)."""
    ball = trimesh.creation.icosphere(subdivisions=2, radius=radius).vertices
    return trimesh.convex.convex_hull(np.vstack([ball + a, ball + b]))


def _ellipsoid(center, semi_axes, rotation=None) -> trimesh.Trimesh:
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    mesh.apply_scale(semi_axes)
    if rotation is not None:
        mesh.apply_transform(rotation)
    mesh.apply_translation(center)
    return mesh


def _slab(planform_xy, z0: float, z1: float) -> trimesh.Trimesh:
    """Convex prism: the hull of a convex planform (x, y) between heights z0 and z1."""
    p = np.asarray(planform_xy, float)
    pts = np.vstack([np.c_[p, np.full(len(p), z0)], np.c_[p, np.full(len(p), z1)]])
    return trimesh.convex.convex_hull(pts)


def _rot(axis, angle) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(angle, axis)


# ------------------------------------------------------------------ the objects (metres)


def cube():
    return trimesh.creation.box(extents=[0.05, 0.05, 0.05])


def cylinder():
    return trimesh.creation.cylinder(radius=0.022, height=0.18, sections=96)


def cone():
    return trimesh.creation.cone(radius=0.04, height=0.10, sections=96)


def sphere():
    return trimesh.creation.icosphere(subdivisions=4, radius=0.0375)


def polyhedron():
    """Convex hull of 16 seeded points in an 80 mm ellipsoidal shell: irregular facets."""
    rng = np.random.default_rng(SEED)
    d = rng.normal(size=(16, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pts = d * np.array([0.042, 0.036, 0.030]) * rng.uniform(0.85, 1.0, size=(16, 1))
    return trimesh.convex.convex_hull(pts)


def flask():
    """Erlenmeyer flask, solid: ⌀136 base, conical body, ⌀44 neck with a lip, 207 mm tall."""
    r = [0.0, 0.064, 0.068, 0.068, 0.030, 0.020, 0.020, 0.024, 0.024, 0.0]
    z = [0.0, 0.0, 0.004, 0.012, 0.130, 0.150, 0.195, 0.198, 0.207, 0.207]
    return _revolve(np.c_[r, z])


def glass():
    """Drinking glass, hollow with an open top: ⌀76 rim, ⌀60 foot, 120 mm tall, 3 mm walls."""
    t, base = 0.003, 0.010
    profile = [
        (0.0, 0.0), (0.030, 0.0), (0.038, 0.120),  # outside
        (0.038 - t, 0.120),  # rim
        (0.030 - t, base + 0.002), (0.024, base), (0.0, base),  # inside, rounded into the floor
    ]
    return _revolve(profile)


def mug():
    """Mug: hollow cup ⌀82 × 95 mm (5 mm walls) and a C-shaped handle (half torus)."""
    ro, h, t, base = 0.041, 0.095, 0.005, 0.008
    cup = _revolve([(0.0, 0.0), (ro, 0.0), (ro, h), (ro - t, h), (ro - t, base), (0.0, base)])
    R, rr = 0.027, 0.0065
    torus = trimesh.creation.torus(R, rr, major_sections=64, minor_sections=24)
    torus.apply_transform(_rot([1, 0, 0], np.pi / 2))  # ring in the xz plane
    torus.apply_translation([ro + 0.004, 0.0, h / 2])
    keep = trimesh.creation.box(extents=[0.2, 0.2, 0.2])
    keep.apply_translation([ro - 0.002 + 0.1, 0.0, 0.0])  # the half outside the wall
    handle = trimesh.boolean.intersection([torus, keep], engine="manifold")
    return _union(cup, handle)


def pipe():
    """Bent tube: a 90° elbow (bend radius 60 mm) with two 50 mm straight legs, ⌀40/⌀30."""
    import manifold3d as m3d

    ro, ri, Rb, leg = 0.020, 0.015, 0.060, 0.050
    ring = m3d.CrossSection.circle(ro, 40) - m3d.CrossSection.circle(ri, 40)
    elbow = ring.translate((Rb, 0.0)).revolve(circular_segments=64, revolve_degrees=90.0)
    # revolve() turns the section's y axis into z: the section starts in the xz plane at
    # x = Rb and sweeps from +x towards +y.
    leg_a = ring.extrude(leg).rotate((90.0, 0.0, 0.0)).translate((Rb, 0.0, 0.0))  # along -y
    leg_b = ring.extrude(leg).rotate((0.0, -90.0, 0.0)).translate((0.0, Rb, 0.0))  # along -x
    # Small overlaps hide the seams; the union is one watertight body.
    return _from_manifold(elbow + leg_a + leg_b)


def plane():
    """Toy airplane, 200 mm long: fuselage, swept wings, tailplane, fin (a union)."""
    fuselage = _capsule([-0.085, 0, 0], [0.085, 0, 0], 0.015)
    nose = _ellipsoid([0.086, 0, -0.001], [0.022, 0.014, 0.013])
    cockpit = _ellipsoid([0.045, 0, 0.010], [0.028, 0.009, 0.010])
    wing = _slab([(0.035, 0.0), (-0.005, 0.0), (-0.035, 0.095), (-0.015, 0.095),
                  (-0.035, -0.095), (-0.015, -0.095)], -0.004, 0.002)
    tailplane = _slab([(-0.060, 0.0), (-0.090, 0.0), (-0.100, 0.038), (-0.088, 0.038),
                       (-0.100, -0.038), (-0.088, -0.038)], -0.002, 0.002)
    fin = trimesh.convex.convex_hull(np.array([
        [-0.055, -0.0025, 0.005], [-0.097, -0.0025, 0.005], [-0.102, -0.0025, 0.048],
        [-0.088, -0.0025, 0.048], [-0.055, 0.0025, 0.005], [-0.097, 0.0025, 0.005],
        [-0.102, 0.0025, 0.048], [-0.088, 0.0025, 0.048]]))
    return _union(fuselage, nose, cockpit, wing, tailplane, fin)


def horse():
    """Horse figurine, 193 mm long and 167 mm tall: body, neck, head, ears, legs, tail."""
    parts = [
        _ellipsoid([0.0, 0, 0.0], [0.058, 0.024, 0.027]),  # barrel
        _ellipsoid([0.040, 0, 0.004], [0.026, 0.022, 0.027]),  # chest
        _ellipsoid([-0.040, 0, 0.004], [0.026, 0.023, 0.026]),  # rump
        _capsule([0.050, 0, 0.012], [0.075, 0, 0.062], 0.014),  # neck
        _ellipsoid([0.087, 0, 0.060], [0.018, 0.011, 0.013], _rot([0, 1, 0], 0.9)),  # head top
        _capsule([0.085, 0, 0.063], [0.108, 0, 0.042], 0.009),  # muzzle
        _capsule([0.076, 0.005, 0.070], [0.073, 0.006, 0.082], 0.003),  # ears
        _capsule([0.076, -0.005, 0.070], [0.073, -0.006, 0.082], 0.003),
        _capsule([-0.058, 0, 0.012], [-0.085, 0, -0.030], 0.006),  # tail
    ]
    for x, y in [(0.040, 0.012), (0.040, -0.012), (-0.042, 0.012), (-0.042, -0.012)]:
        parts.append(_capsule([x, y, -0.005], [x + 0.002, y, -0.075], 0.0075))  # upper leg
        parts.append(_capsule([x + 0.002, y, -0.075], [x, y, -0.088], 0.0065))  # lower leg
        parts.append(_ellipsoid([x + 0.002, y, -0.090], [0.008, 0.007, 0.004]))  # hoof
    return _union(*parts).apply_scale(0.93)


def _horse_table(horse_mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Table under the horse, in the horse file's coordinates: top 1 mm below the hooves."""
    top_z = horse_mesh.bounds[0, 2] - 0.001
    top = trimesh.creation.box(extents=[0.40, 0.30, 0.02])
    top.apply_translation([0, 0, top_z - 0.01])
    parts = [top]
    for sx in (-1, 1):
        for sy in (-1, 1):
            leg = trimesh.creation.box(extents=[0.025, 0.025, 0.300])
            leg.apply_translation([sx * 0.17, sy * 0.12, top_z - 0.015 - 0.145])
            parts.append(leg)
    return _union(*parts)


def _glass_obstacles(glass_mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """A tray and four obstacles around the glass (Fig. 11-b), in the glass's file coordinates.

    The glass's foot stands 1 mm above a 300 × 300 × 10 mm tray; every obstacle stands 0.5 mm
    above the tray, so the environment is five separate convex bodies (no decomposition). Around
    the glass, at 120-130 mm from its axis (≥ 62 mm from its rim): two low walls 40 × 140 × 60 mm
    on the +x and −y sides, a post ⌀40 × 90 mm at 45° and a post ⌀40 × 150 mm (taller than
    the glass) at 225°. The layout is sized to the open Barrett hand (~0.36 m across, fingertips
    ~40 mm ahead of the palm, closing fingertips sweeping to ~0.15 m from the axis): a hand from
    above must pass its fingers between the obstacles, a hand from the side must keep its
    fingers off the tray and clear of the walls, and nothing reaches the glass from below.
    Measured on 200 uniform postures (``GraspSimulator.run``): 12 give an FC grasp, against 159
    for the free glass and 43 for the tray alone (benchmarks/results/table3.md).
    """
    z0 = glass_mesh.bounds[0, 2] - 0.001  # top of the tray
    tray = trimesh.creation.box(extents=[0.30, 0.30, 0.01])
    tray.apply_translation([0, 0, z0 - 0.005])
    bodies = [tray]
    for angle in (0.0, 1.5 * np.pi):  # walls on +x and -y, long side tangential
        wall = trimesh.creation.box(extents=[0.04, 0.14, 0.06])
        wall.apply_transform(_rot([0, 0, 1], angle))
        wall.apply_translation([0.12 * np.cos(angle), 0.12 * np.sin(angle), z0 + 0.0005 + 0.03])
        bodies.append(wall)
    for angle, height in ((0.25 * np.pi, 0.09), (1.25 * np.pi, 0.15)):
        post = trimesh.creation.cylinder(radius=0.02, height=height, sections=64)
        post.apply_translation([0.13 * np.cos(angle), 0.13 * np.sin(angle),
                                z0 + 0.0005 + height / 2])
        bodies.append(post)
    return trimesh.util.concatenate(bodies)


OBJECTS = {
    "cube": cube, "cylinder": cylinder, "cone": cone, "sphere": sphere,
    "polyhedron": polyhedron, "flask": flask, "glass": glass, "mug": mug, "pipe": pipe,
    "plane": plane, "horse": horse,
}
ENVIRONMENTS = {"table": ("horse", _horse_table), "obstacles": ("glass", _glass_obstacles)}

# ------------------------------------------------------------------ writing


def _round_trip(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh as the OBJ file will hold it: vertices rounded to 0.1 µm, then merged.

    Manifold leaves a few vertices 1e-9 m apart; merging them collapses sliver faces,
    which are dropped.
    """
    out = trimesh.Trimesh(np.round(mesh.vertices, 7), mesh.faces.copy(), process=True)
    out.update_faces(out.nondegenerate_faces())
    out.update_faces(out.unique_faces())
    out.remove_unreferenced_vertices()
    return out


def _clean(mesh: trimesh.Trimesh, *, recentre: bool) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    mesh.remove_unreferenced_vertices()
    trimesh.repair.fix_normals(mesh, multibody=True)
    if recentre:
        mesh.apply_translation(-mesh.center_mass)
    mesh = _round_trip(mesh)
    if not mesh.is_watertight or mesh.volume <= 0:
        raise RuntimeError("generated mesh is not a closed, positively oriented volume")
    return mesh


def write_obj(mesh: trimesh.Trimesh, path: Path, comment: str) -> None:
    """Plain OBJ with fixed float formatting, so that reruns are byte-identical."""
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    path.write_text("\n".join(lines) + "\n")


def make_meshes(out_dir: Path = OUT_DIR) -> dict[str, Path]:
    made: dict[str, trimesh.Trimesh] = {}
    paths: dict[str, Path] = {}
    for name, build in OBJECTS.items():
        mesh = _clean(build(), recentre=True)
        made[name] = mesh
        ext = mesh.extents * 1000
        paths[name] = out_dir / f"{name}.obj"
        write_obj(mesh, paths[name], f"drake_grasp object '{name}': metres, z up, origin at the "
                  f"centre of mass\nextents {ext[0]:.1f} x {ext[1]:.1f} x {ext[2]:.1f} mm; made by "
                  "objects/make_objects.py")
        logging.info("%-10s %5.0f x %5.0f x %5.0f mm  %6d faces", name, *ext, len(mesh.faces))
    for name, (owner, build) in ENVIRONMENTS.items():
        mesh = _clean(build(made[owner]), recentre=False)
        paths[name] = out_dir / f"{name}.obj"
        write_obj(mesh, paths[name], f"drake_grasp environment '{name}': metres, in the file "
                  f"coordinates of {owner}.obj (not centred)\nmade by objects/make_objects.py")
        logging.info("%-10s environment of %s, %d faces", name, owner, len(mesh.faces))
    return paths


def make_pieces(paths: dict[str, Path], out_dir: Path = OUT_DIR / "pieces") -> None:
    """Decompose every shipped non-convex mesh and commit the pieces (stale files removed).

    The file name carries the cache key of ``drake_grasp.objects``, a hash of the mesh as
    ``load_object`` reads it and of the CoACD settings, so a regenerated mesh or new settings
    invalidate it.
    """
    sys.path.insert(0, str(OUT_DIR.parent))
    from drake_grasp import objects as dg

    params = dg.DecompositionParams()
    out_dir.mkdir(exist_ok=True)
    keep = set()
    for name, path in paths.items():
        mesh = dg.read_mesh(path)
        if dg.is_convex_mesh(mesh):
            logging.info("%-10s convex: its hull is its piece", name)
            continue
        t0 = time.perf_counter()
        pieces = dg.decompose_mesh(mesh, params)
        seconds = time.perf_counter() - t0
        target = out_dir / f"{name}-{dg.pieces_key(mesh, params)}.npz"
        dg.write_pieces(target, pieces, dg.pieces_key(mesh, params))
        keep.add(target.name)
        ratio = sum(p.volume for p in pieces) / mesh.volume
        logging.info("%-10s %2d pieces, piece/mesh volume %.3f, CoACD %.1f s", name,
                     len(pieces), ratio, seconds)
    for stale in out_dir.glob("*.npz"):
        if stale.name not in keep:
            stale.unlink()


def render_preview(path: Path) -> None:
    """A contact sheet of the twelve scenes (matplotlib, shaded by a fixed light)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    sys.path.insert(0, str(OUT_DIR.parent))
    from drake_grasp import objects as dg

    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    fig = plt.figure(figsize=(16, 12))
    for i, scene in enumerate(dg.SCENES):
        obj, envs = dg.load_scene(scene)
        ax = fig.add_subplot(3, 4, i + 1, projection="3d")
        meshes = [(obj.mesh, (0.65, 0.72, 0.92))] + [(e.mesh, (0.8, 0.7, 0.55)) for e in envs]
        for mesh, colour in meshes:
            shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0, 1)
            ax.add_collection3d(Poly3DCollection(
                mesh.vertices[mesh.faces], facecolors=np.clip(np.outer(shade, colour), 0, 1),
                edgecolors="none"))
        allv = np.vstack([m.vertices for m, _ in meshes])
        c, r = (allv.min(0) + allv.max(0)) / 2, np.ptp(allv, axis=0).max() / 2
        ax.set(xlim=(c[0] - r, c[0] + r), ylim=(c[1] - r, c[1] + r), zlim=(c[2] - r, c[2] + r))
        ax.view_init(elev=22, azim=-60)
        ax.set_box_aspect((1, 1, 1))
        ax.axis("off")
        e = obj.mesh.extents * 1000
        ax.set_title(f"{scene}\n{e[0]:.0f} × {e[1]:.0f} × {e[2]:.0f} mm, "
                     f"{len(obj.pieces)} convex piece(s)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=50)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-pieces", action="store_true", help="skip the convex decomposition")
    parser.add_argument("--preview", type=Path, metavar="PNG",
                        help="also render the twelve scenes to this image")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    paths = make_meshes()
    if not args.no_pieces:
        make_pieces(paths)
    if args.preview:
        render_preview(args.preview)
    return 0


if __name__ == "__main__":
    sys.exit(main())
