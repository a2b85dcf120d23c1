"""Tests of the object library (objects/) and the object model (drake_grasp/objects.py)."""

import logging
import math
import os
import pathlib

import numpy as np
import pytest
import trimesh

from drake_grasp import objects as dg
from drake_grasp.errors import InputError, MeshError, UnitsError
from drake_grasp.paths import OBJECTS_DIR

GRASPED = ["cube", "cylinder", "cone", "sphere", "polyhedron", "flask", "glass", "mug", "pipe",
           "plane", "horse"]
ENVIRONMENTS = ["table", "obstacles"]
# (min, max) of each sorted extent [mm], from the sizes.
SIZES_MM = {
    "cube": [(49.9, 50.1)] * 3,
    "cylinder": [(43.9, 44.1), (43.9, 44.1), (179.9, 180.1)],
    "cone": [(79, 80.1), (79, 80.1), (99.9, 100.1)],
    "sphere": [(70, 80)] * 3,
    "polyhedron": [(40, 100)] * 3,
    "flask": [(134, 138), (134, 138), (204, 210)],
    "glass": [(50, 100), (50, 100), (80, 160)],
    "mug": [(60, 100), (80, 110), (100, 140)],
    "pipe": [(20, 60), (80, 200), (80, 200)],
    "plane": [(20, 100), (100, 250), (150, 250)],
    "horse": [(20, 80), (120, 200), (150, 200)],
}


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    """Every test writes new cache entries to its own directory, never to the repo."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("DRAKE_GRASP_CACHE", str(cache))
    return cache


@pytest.fixture(scope="module")
def shipped():
    """Every shipped mesh, loaded once (pieces from objects/pieces/, so no CoACD run)."""
    objs = {name: dg.load_object(name) for name in GRASPED}
    objs["table"] = dg.load_environment("table", objs["horse"])
    objs["obstacles"] = dg.load_environment("obstacles", objs["glass"])
    return objs


def signed_volume_and_com(vertices, faces):
    """Volume and centre of mass by summing signed tetrahedra (independent of trimesh)."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    v = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    return v.sum(), ((a + b + c) / 4.0 * v[:, None]).sum(axis=0) / v.sum()


def inside_convex(piece, points, tol=1e-7):
    """Whether points lie in a convex piece, from its face planes."""
    n = piece.face_normals
    d = np.einsum("ij,ij->i", n, piece.vertices[piece.faces[:, 0]])
    return (points @ n.T - d <= tol).all(axis=1)


def inside_any(pieces, points):
    return np.any([inside_convex(p, points) for p in pieces], axis=0)


def winding_number(mesh, points, chunk=50):
    """Generalized winding number (Van Oosterom–Strackee solid angles / 4π): 1 inside, 0 out."""
    tris = mesh.vertices[mesh.faces]
    out = []
    for i in range(0, len(points), chunk):
        r = tris[None, :, :, :] - points[i:i + chunk, None, None, :]  # (p, f, 3, 3)
        a, b, c = r[..., 0, :], r[..., 1, :], r[..., 2, :]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        num = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("pfi,pfi->pf", a, b) * lc
               + np.einsum("pfi,pfi->pf", b, c) * la + np.einsum("pfi,pfi->pf", c, a) * lb)
        out.append(np.arctan2(num, den).sum(axis=1) / (2 * np.pi))
    return np.concatenate(out)


def contains(mesh, points):
    return winding_number(mesh, np.atleast_2d(points)) > 0.5


def points_inside(mesh, count, rng):
    lo, hi = mesh.bounds
    fill = mesh.volume / np.prod(hi - lo)
    pts = rng.uniform(lo, hi, size=(int(1.5 * count / fill), 3))
    return pts[contains(mesh, pts)][:count]


# ------------------------------------------------------------------ the library


def test_scenes_are_the_twelve_of_table_3_and_name_shipped_meshes():
    assert list(dg.SCENES) == [*GRASPED[:10], "horse on table", "glass with obstacles"]
    assert dg.SCENES["horse on table"] == ("horse", ("table",))
    assert dg.SCENES["glass with obstacles"] == ("glass", ("obstacles",))
    names = set(dg.shipped_names())
    for obj, envs in dg.SCENES.values():
        assert {obj, *envs} <= names
    assert set(dg.PAPER_TABLE3) == set(dg.SCENES)


@pytest.mark.parametrize("name", GRASPED)
def test_object_is_closed_in_metres_and_centred_at_its_com(shipped, name):
    obj = shipped[name]
    assert obj.is_watertight and obj.mesh.is_winding_consistent
    volume, com = signed_volume_and_com(obj.mesh.vertices, obj.mesh.faces)
    assert volume > 0 and volume == pytest.approx(obj.volume, rel=1e-9)
    assert np.linalg.norm(com) < 1e-6  # origin of O at the centre of mass
    assert np.linalg.norm(obj.p_FO) < 1e-6  # the file itself is centred
    extents = np.sort(obj.mesh.extents) * 1000
    for e, (lo, hi) in zip(extents, sorted(SIZES_MM[name])):
        assert lo <= e <= hi, (name, extents)
    assert obj.radius == pytest.approx(np.linalg.norm(obj.mesh.vertices, axis=1).max())
    centre, r = obj.bounding_sphere
    assert r <= obj.radius + 1e-9
    assert (np.linalg.norm(obj.mesh.vertices - centre, axis=1) <= r + 1e-6).all()


@pytest.mark.parametrize("name", ["cube", "cylinder", "cone", "sphere", "polyhedron"])
def test_basic_objects_are_convex_with_their_hull_as_the_piece(shipped, name):
    obj = shipped[name]
    assert obj.is_convex and len(obj.pieces) == 1 and obj.pieces_path is None
    assert obj.pieces[0].volume == pytest.approx(obj.volume, rel=1e-6)


def test_analytic_sizes_of_basic_objects(shipped):
    assert shipped["cube"].volume == pytest.approx(0.05**3, rel=1e-9)
    assert shipped["cube"].radius == pytest.approx(0.025 * math.sqrt(3), rel=1e-6)
    # a 96-gon prism: (n/2) r^2 sin(2π/n) h
    assert shipped["cylinder"].volume == pytest.approx(
        48 * 0.022**2 * math.sin(2 * math.pi / 96) * 0.18, rel=1e-6)
    assert shipped["sphere"].radius == pytest.approx(0.0375, abs=1e-6)
    # a cone's centre of mass is a quarter of its height above the base
    assert shipped["cone"].mesh.bounds[0, 2] == pytest.approx(-0.025, abs=1e-6)


@pytest.mark.parametrize("name", ["flask", "glass", "mug", "pipe", "plane", "horse", "table"])
def test_pieces_of_non_convex_objects_are_committed_and_cover_the_mesh(shipped, name):
    obj = shipped[name]
    assert not obj.is_convex
    assert obj.pieces_path is not None and obj.pieces_path.parent == OBJECTS_DIR / "pieces"
    ratio = sum(p.volume for p in obj.pieces) / obj.volume
    assert 1.0 <= ratio <= 1.3, ratio
    for p in obj.pieces:
        assert p.is_watertight and p.volume > 0
        assert p.convex_hull.volume == pytest.approx(p.volume, rel=1e-6)  # convex
    # just under the surface (0.3 mm in; every wall is >= 3 mm), and deep inside
    skin, face = trimesh.sample.sample_surface(obj.mesh, 400, seed=1)
    skin = skin - 3e-4 * obj.mesh.face_normals[face]
    assert contains(obj.mesh, skin[:20]).all()
    deep = points_inside(obj.mesh, 50, np.random.default_rng(1))
    assert len(deep) >= 30
    assert inside_any(obj.pieces, np.vstack([skin, deep])).mean() >= 0.99


def test_cavities_stay_empty_in_the_pieces(shipped):
    mug, glass, pipe = shipped["mug"], shipped["glass"], shipped["pipe"]
    # the mug's cup axis is 41 mm (its outer radius) from its -x side
    lo, hi = mug.mesh.bounds
    cavity = np.array([[lo[0] + 0.041, 0.5 * (lo[1] + hi[1]), lo[2] + 0.06]])
    assert not contains(mug.mesh, cavity)[0]
    assert not inside_any(mug.pieces, cavity)[0]
    lo, hi = glass.mesh.bounds
    cavity = np.array([[0.0, 0.0, lo[2] + 0.08]])
    assert not inside_any(glass.pieces, cavity)[0]
    # the pipe's bore on the elbow's centre line, at 45°
    lo, hi = pipe.mesh.bounds
    corner = np.array([hi[0] - 0.02 - 0.06, hi[1] - 0.02 - 0.06, 0.5 * (lo[2] + hi[2])])
    bore = corner + 0.06 * np.array([[math.sqrt(0.5), math.sqrt(0.5), 0.0]])
    assert not contains(pipe.mesh, bore)[0]
    assert not inside_any(pipe.pieces, bore)[0]


def test_horse_stands_on_the_table(shipped):
    horse, table = shipped["horse"], shipped["table"]
    np.testing.assert_array_equal(table.p_FO, horse.p_FO)
    gap = horse.mesh.bounds[0, 2] - table.mesh.bounds[1, 2]
    assert 0 < gap <= 0.002
    assert (table.mesh.bounds[0, :2] < horse.mesh.bounds[0, :2]).all()
    assert (table.mesh.bounds[1, :2] > horse.mesh.bounds[1, :2]).all()
    assert not inside_any(table.pieces, horse.mesh.vertices).any()


def test_obstacles_surround_the_glass_and_leave_the_top_open(shipped):
    glass, obstacles = shipped["glass"], shipped["obstacles"]
    assert obstacles.mesh.body_count == 5 and len(obstacles.pieces) == 5
    assert not inside_any(obstacles.pieces, glass.mesh.vertices).any()
    # a 70 mm column above the glass's foot, up to 0.3 m, is free
    r, t, z = np.meshgrid(np.linspace(0, 0.07, 8), np.linspace(0, 2 * np.pi, 24),
                          np.linspace(glass.mesh.bounds[0, 2], 0.3, 30))
    column = np.c_[(r * np.cos(t)).ravel(), (r * np.sin(t)).ravel(), z.ravel()]
    assert not inside_any(obstacles.pieces, column).any()


def test_generator_reproduces_the_committed_meshes(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_objects", OBJECTS_DIR / "make_objects.py")
    make_objects = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_objects)
    paths = make_objects.make_meshes(tmp_path)
    assert sorted(paths) == sorted(GRASPED + ENVIRONMENTS)
    for name, path in paths.items():
        assert path.read_bytes() == (OBJECTS_DIR / f"{name}.obj").read_bytes(), name


# ------------------------------------------------------------------ loading and frames


def test_names_resolve_with_and_without_suffix():
    assert dg.resolve_mesh_path("plane.obj") == dg.resolve_mesh_path("plane")
    assert dg.resolve_mesh_path("plane") == OBJECTS_DIR / "plane.obj"
    with pytest.raises(MeshError, match="plane") as err:
        dg.resolve_mesh_path("aeroplane")
    assert "aeroplane" in str(err.value)


def test_off_centre_file_gives_p_FO_and_environment_shares_its_frame(tmp_path):
    t = np.array([0.3, -0.2, 0.1])
    box = trimesh.creation.box(extents=[0.04, 0.06, 0.08])
    box.apply_translation(t)
    box.export(tmp_path / "box.ply")
    wall = trimesh.creation.box(extents=[0.01, 0.2, 0.2])
    wall.apply_translation(t + [0.1, 0, 0])
    wall.export(tmp_path / "wall.stl")
    obj = dg.load_object(tmp_path / "box.ply")
    np.testing.assert_allclose(obj.p_FO, t, atol=1e-7)
    np.testing.assert_allclose(obj.mesh.bounds, [[-0.02, -0.03, -0.04], [0.02, 0.03, 0.04]],
                               atol=1e-7)  # PLY stores float32
    env = dg.load_environment(tmp_path / "wall.stl", obj)
    np.testing.assert_allclose(env.mesh.bounds[:, 0], [0.095, 0.105], atol=1e-7)
    np.testing.assert_allclose(env.mesh.vertices + env.p_FO, wall.vertices[
        np.lexsort(wall.vertices.T)][np.argsort(np.lexsort(env.mesh.vertices.T))], atol=1e-7)
    assert env.is_convex and env.radius == pytest.approx(
        np.linalg.norm(env.mesh.vertices, axis=1).max())


def test_scale_applies_to_object_and_environment(tmp_path):
    box = trimesh.creation.box(extents=[40.0, 40.0, 40.0])
    box.export(tmp_path / "box_mm.obj")
    obj = dg.load_object(tmp_path / "box_mm.obj", scale=0.001)
    assert obj.scale == 0.001 and obj.volume == pytest.approx(0.04**3, rel=1e-9)
    env = dg.load_environment(tmp_path / "box_mm.obj", obj)
    assert env.scale == 0.001 and env.size == pytest.approx(0.04)


def test_accepts_a_trimesh_directly():
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.05)
    mesh.apply_translation([1.0, 2.0, 3.0])
    obj = dg.load_object(mesh, name="ball")
    assert obj.name == "ball" and obj.source is None and obj.is_convex
    np.testing.assert_allclose(obj.p_FO, [1, 2, 3], atol=1e-9)
    assert np.allclose(mesh.vertices.mean(axis=0), [1, 2, 3])  # the caller's mesh is untouched


def test_repairs_inverted_winding_and_duplicate_vertices():
    box = trimesh.creation.box(extents=[0.05, 0.05, 0.05])
    soup = box.vertices[box.faces[:, ::-1]].reshape(-1, 3)  # inside-out triangle soup
    mesh = trimesh.Trimesh(soup, np.arange(len(soup)).reshape(-1, 3), process=False)
    obj = dg.load_object(mesh)
    assert obj.is_watertight and obj.volume == pytest.approx(0.05**3)
    assert len(obj.mesh.vertices) == 8


def test_fills_a_small_hole_and_says_so(caplog):
    box = trimesh.creation.box(extents=[0.05, 0.05, 0.05])
    holed = trimesh.Trimesh(box.vertices, box.faces[:-2], process=False)  # one face missing
    with caplog.at_level("WARNING", logger="drake_grasp"):
        obj = dg.load_object(holed, decompose=False)
    assert obj.is_watertight and obj.volume == pytest.approx(0.05**3)
    assert "filled its holes" in caplog.text


# ------------------------------------------------------------------ bad input


def assert_no_cache_entry(cache):
    assert not cache.exists() or not any(cache.iterdir())


def test_millimetre_mesh_raises_units_error_naming_size_and_fix(tmp_path, private_cache):
    trimesh.creation.box(extents=[50.0, 50.0, 80.0]).export(tmp_path / "part.stl")
    with pytest.raises(UnitsError, match=r"80 m.*millimetres.*--scale 0\.001"):
        dg.load_object(tmp_path / "part.stl")
    assert_no_cache_entry(private_cache)
    assert dg.load_object(tmp_path / "part.stl", scale=0.001).size == pytest.approx(0.08)


def test_tiny_mesh_raises_units_error_suggesting_a_larger_scale(tmp_path, private_cache):
    trimesh.creation.box(extents=[5e-5, 5e-5, 5e-5]).export(tmp_path / "tiny.obj")
    with pytest.raises(UnitsError, match=r"smaller than 5 mm.*--scale 1000"):
        dg.load_object(tmp_path / "tiny.obj")
    assert_no_cache_entry(private_cache)


@pytest.mark.parametrize("filename, content, message", [
    ("empty.obj", b"", "empty"),
    ("notes.txt", b"grasp the mug by its handle\n", "not a mesh format"),
    ("face.obj", b"v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 nan\n", "cannot parse .* as OBJ"),
    ("noise.stl", b"\x00\x01 definitely not a mesh", "no faces"),
    ("points.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
     b"property float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n", "no faces"),
    ("nan.obj", b"v 0 0 0\nv 0.1 0 0\nv nan 0.1 0\nv 0 0 0.1\nf 1 2 3\nf 1 3 4\nf 1 4 2\n"
     b"f 2 4 3\n", "NaN"),
], ids=["empty", "text", "nan-face", "garbage", "point-cloud", "nan"])
def test_unusable_files_raise_mesh_error_and_leave_no_cache(tmp_path, private_cache, filename,
                                                            content, message):
    path = tmp_path / filename
    path.write_bytes(content)
    with pytest.raises(MeshError, match=message) as err:
        dg.load_object(path)
    assert "\n" not in str(err.value) and filename in str(err.value)
    assert not isinstance(err.value, UnitsError)
    assert_no_cache_entry(private_cache)


def test_bad_scale_is_an_input_error():
    for scale in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match="scale"):
            dg.load_object("cube", scale=scale)


def test_open_mesh_warns_and_still_loads(caplog):
    cyl = trimesh.creation.cylinder(radius=0.02, height=0.1, sections=32)
    top = cyl.triangles_center[:, 2] > 0.0499
    cup = trimesh.Trimesh(cyl.vertices, cyl.faces[~top])  # no lid: a 32-edge hole
    with caplog.at_level(logging.WARNING, logger="drake_grasp"):
        obj = dg.load_object(cup, decompose=False)
    assert "not watertight" in caplog.text
    assert not obj.is_watertight and len(obj.pieces) == 1
    assert obj.radius > 0.05


# ------------------------------------------------------------------ decomposition and cache


def test_coacd_decomposes_once_then_reads_the_cache(private_cache, monkeypatch):
    mesh = _l_body()
    obj = dg.load_object(mesh, name="ell")
    assert not obj.is_convex
    assert obj.pieces_path is not None and obj.pieces_path.parent == private_cache
    assert [p.name for p in private_cache.iterdir()] == [obj.pieces_path.name]
    ratio = sum(p.volume for p in obj.pieces) / obj.volume
    assert 1.0 <= ratio <= 1.3 and 2 <= len(obj.pieces) <= 6
    pts = points_inside(obj.mesh, 200, np.random.default_rng(2))
    assert inside_any(obj.pieces, pts).all()
    corner = np.array([[0.0, -0.01, 0.04]]) - obj.p_FO  # in the notch of the L
    assert not inside_any(obj.pieces, corner).any()

    def no_coacd(*args, **kwargs):
        raise AssertionError("CoACD ran although the pieces are cached")

    monkeypatch.setattr(dg, "_run_coacd", no_coacd)
    again = dg.load_object(mesh, name="ell")
    assert again.pieces_path == obj.pieces_path
    for p, q in zip(obj.pieces, again.pieces):
        np.testing.assert_array_equal(p.vertices, q.vertices)
    # a different scale is a different mesh: a new entry, not a stale hit
    monkeypatch.undo()
    monkeypatch.setenv("DRAKE_GRASP_CACHE", str(private_cache))
    bigger = dg.load_object(mesh.copy().apply_scale(1.5), name="ell")
    assert bigger.pieces_path != obj.pieces_path


def _l_body():
    """An L of two boxes as one closed body (hand-built: 12 vertices, no boolean needed)."""
    outline = np.array([[-0.04, 0.0], [0.04, 0.0], [0.04, 0.02], [-0.02, 0.02], [-0.02, 0.07],
                        [-0.04, 0.07]])  # (x, z)
    mesh = trimesh.creation.extrude_triangulation(
        outline, np.array([[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]]), height=0.02)
    # extrude goes along +z: turn the (x, y) outline into (x, z) and extrude along y
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    return mesh


def test_failed_cache_write_leaves_no_partial_entry(private_cache, monkeypatch, caplog):
    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np.lib.format, "write_array", broken)
    with caplog.at_level(logging.WARNING, logger="drake_grasp"):
        obj = dg.load_object(_l_body(), name="ell")
    assert obj.pieces_path is None and len(obj.pieces) >= 2  # still usable
    assert "cannot write convex pieces" in caplog.text
    assert_no_cache_entry(private_cache)


def test_damaged_cache_entry_is_recomputed(private_cache):
    obj = dg.load_object(_l_body(), name="ell")
    obj.pieces_path.write_bytes(b"PK\x03\x04 truncated")
    again = dg.load_object(_l_body(), name="ell")
    assert again.pieces_path == obj.pieces_path and len(again.pieces) == len(obj.pieces)


def test_decompose_false_uses_the_hull_without_coacd(monkeypatch):
    monkeypatch.setattr(dg, "_run_coacd", lambda *a, **k: pytest.fail("CoACD ran"))
    obj = dg.load_object(_l_body(), decompose=False)
    assert len(obj.pieces) == 1
    assert obj.pieces[0].volume == pytest.approx(obj.mesh.convex_hull.volume)


def test_pieces_file_round_trip_is_byte_reproducible(tmp_path):
    pieces = [trimesh.creation.box(extents=[0.01, 0.02, 0.03]), trimesh.creation.icosphere()]
    dg.write_pieces(tmp_path / "a.npz", pieces, "k")
    dg.write_pieces(tmp_path / "b.npz", pieces, "k")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    back = dg.read_pieces(tmp_path / "a.npz", "k")
    for p, q in zip(pieces, back):
        np.testing.assert_array_equal(p.vertices, q.vertices)
        np.testing.assert_array_equal(p.faces, q.faces)
    assert dg.read_pieces(tmp_path / "a.npz", "other key") is None


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".off", ".glb"])
def test_reads_every_common_format(tmp_path, suffix):
    mesh = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=24)
    mesh.apply_translation([0.01, 0.02, 0.05])
    mesh.export(tmp_path / f"can{suffix}")
    obj = dg.load_object(tmp_path / f"can{suffix}")
    assert obj.name == "can" and obj.is_convex and obj.is_watertight
    assert obj.volume == pytest.approx(mesh.volume, rel=1e-5)
    np.testing.assert_allclose(obj.p_FO, [0.01, 0.02, 0.05], atol=1e-6)


# ------------------------------------------------------------------ bad types, bodies, cache


@pytest.mark.parametrize("bad", [None, 42, "", ["mug"], trimesh.PointCloud([[0, 0, 0], [1, 1, 1]]),
                                 trimesh.Scene()],
                         ids=["None", "int", "empty", "list", "PointCloud", "Scene"])
def test_bad_types_are_input_errors_not_type_errors(bad):
    with pytest.raises(InputError) as err:
        dg.load_object(bad)
    assert "\n" not in str(err.value)


def test_a_directory_is_named_as_such(tmp_path):
    with pytest.raises(MeshError, match="is a directory; give one mesh file"):
        dg.load_object(tmp_path)


def test_separate_bodies_are_refused_but_touching_shells_are_one_object(private_cache):
    box = trimesh.creation.box(extents=[0.05] * 3)
    apart = box + box.copy().apply_translation([0.08, 0, 0])  # a 30 mm gap
    with pytest.raises(MeshError, match=r"2 separate bodies .*--environment"):
        dg.load_object(apart)
    overlapping = box + box.copy().apply_translation([0.03, 0, 0])  # two shells, one rigid part
    assert overlapping.body_count == 2
    obj = dg.load_object(overlapping, decompose=False)
    assert obj.mesh.extents[0] == pytest.approx(0.08)
    glass = dg.load_object("glass")  # environments may have many bodies (the obstacles: 5)
    assert dg.load_environment("obstacles", glass).mesh.body_count == 5


def test_non_manifold_mesh_warning_names_the_defect(caplog):
    box = trimesh.creation.box(extents=[0.05] * 3)
    fin = trimesh.Trimesh([[0.025, 0.025, 0.025], [0.025, -0.025, 0.025], [0.06, 0.0, 0.025]],
                          [[0, 1, 2]])  # a fin on an edge of the box: that edge has 3 faces
    with caplog.at_level(logging.WARNING, logger="drake_grasp"):
        dg.load_object(trimesh.util.concatenate([box, fin]), decompose=False)
    assert "(0 open edges)" not in caplog.text and "not watertight" in caplog.text


def test_read_only_cache_warns_once_and_still_loads(tmp_path, monkeypatch, caplog):
    cache = tmp_path / "ro"
    cache.mkdir()
    cache.chmod(0o555)
    if os.access(cache, os.W_OK):  # root ignores permissions: make writing fail another way
        monkeypatch.setattr(dg, "write_pieces", lambda *a, **k: (_ for _ in ()).throw(
            PermissionError(13, "Permission denied")))
    monkeypatch.setenv("DRAKE_GRASP_CACHE", str(cache))
    with caplog.at_level(logging.WARNING, logger="drake_grasp"):
        first = dg.load_object(_l_body(), name="ell")
        second = dg.load_object(_l_body().apply_scale(1.2), name="ell2")
    assert first.pieces_path is None and second.pieces_path is None and len(first.pieces) >= 2
    warnings = [r for r in caplog.records if "cannot write convex pieces" in r.getMessage()]
    assert len(warnings) == 1
    assert "point DRAKE_GRASP_CACHE at a writable directory" in warnings[0].getMessage()
    assert list(cache.iterdir()) == []


def test_default_cache_is_the_users_never_the_package(monkeypatch, tmp_path):
    monkeypatch.delenv("DRAKE_GRASP_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert dg.default_cache_dir(OBJECTS_DIR / "mug.obj") == tmp_path / "xdg" / "drake_grasp"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert dg.default_cache_dir() == pathlib.Path.home() / ".cache" / "drake_grasp"
