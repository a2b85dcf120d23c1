"""The object model: a mesh in metres, framed at its centre of mass, with convex pieces.

``load_object`` reads any mesh trimesh reads (OBJ, STL, PLY, OFF, GLB), a shipped name
(``"plane"``, ``"plane.obj"``) or a ``trimesh.Trimesh``; it repairs what trimesh can repair,
refuses what it cannot (:class:`~drake_grasp.errors.MeshError`), checks the units
(:class:`~drake_grasp.errors.UnitsError` outside [5 mm, 2 m]) and moves the mesh into the
object frame O, whose origin is the centre of mass. Points in the file's coordinates F
(after ``scale``) are ``p_F = p_O + p_FO``.

Drake's pairwise SceneGraph queries treat a ``Mesh`` as its convex hull, so a non-convex
object is split into convex pieces with CoACD. That takes seconds, so the pieces are cached
on disk, keyed by a hash of the scaled mesh (vertices and faces in F) and the decomposition
parameters:

* ``objects/pieces/<name>-<key>.npz`` holds the committed pieces of the shipped objects
  (written by ``objects/make_objects.py``, installed with the package), so neither a clean
  clone nor an installed package runs CoACD for them;
* new entries go to the user's cache: ``$DRAKE_GRASP_CACHE`` if set, else
  ``$XDG_CACHE_HOME/drake_grasp`` (``~/.cache/drake_grasp``); never into the package's
  folder (site-packages). A cache that cannot be written is used read-only: one warning,
  then the pieces are recomputed on each run.

Entries are written atomically (temporary file, then ``os.replace``), so an error or an
interrupt never leaves a partial one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import pathlib
import tempfile
import time
import zipfile
from dataclasses import dataclass
from typing import Iterable

import numpy as np
import trimesh

from drake_grasp.errors import InputError, MeshError, UnitsError
from drake_grasp.paths import OBJECTS_DIR

__all__ = [
    "GraspObject", "DecompositionParams", "load_object", "load_environment", "load_scene",
    "resolve_mesh_path", "shipped_names", "read_mesh", "convex_pieces", "decompose_mesh",
    "is_convex_mesh", "pieces_key", "default_cache_dir", "write_pieces", "read_pieces",
    "SCENES", "PAPER_TABLE3", "MIN_SIZE", "MAX_SIZE", "closest_on_mesh",
]

LOGGER = logging.getLogger("drake_grasp")
#: Steps that take long enough to announce (the CLIs show its INFO lines on stderr).
PROGRESS = logging.getLogger("drake_grasp.progress")

MIN_SIZE = 0.005  # [m] smaller than this is almost surely not metres
MAX_SIZE = 2.0  # [m] larger than this is almost surely not metres
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")
PIECES_DIR = OBJECTS_DIR / "pieces"
_CACHE_FORMAT = 1  # bump when the .npz layout or the key changes
_DECOMPOSITION_TIME = "under 30 s"  # benchmarks/results/decomposition.md, with the defaults
_CONVEX_TOL = 1e-3  # a closed mesh is convex when its hull is < 0.1 % larger


@dataclass(frozen=True)
class DecompositionParams:
    """CoACD settings: a covering within 1.0–1.3× the volume, cavities kept, in seconds.

    CoACD's cost grows with the faces it cuts and with its tree search, not with the detail
    a grasp simulation needs (contacts are projected back onto the true mesh). So a mesh of
    more than ``max_faces`` faces is first simplified by quadric decimation
    (fast-simplification, through trimesh) and the pieces are grown back over the original
    vertices, and the search uses 50 iterations per cut instead of 100. On the shipped meshes
    over 2000 faces that is 2.8× (pipe) and 3.7× (horse) less CPU time, about the same on
    the smaller ones; piece/volume ratios stay within 1.01-1.23 and the mug's, glass's and
    pipe's cavities open; a 300k-face mesh costs the decimation (under a second) plus a
    2000-face decomposition (``benchmarks/results/decomposition.md``).

    Attributes:
        threshold: concavity threshold, relative to the bounding-box diagonal.
        max_convex_hull: at most this many pieces per body (-1: unlimited).
        max_ch_vertex: at most this many vertices per piece.
        mcts_iterations: Monte-Carlo tree search iterations per cut.
        seed: CoACD's random seed (the decomposition is deterministic for a given seed).
        max_faces: meshes with more faces are simplified to this many first (0: never).
        preprocess_resolution: CoACD's remeshing resolution for a mesh that is still open
            after repair (a closed mesh is not remeshed).
    """

    threshold: float = 0.05
    max_convex_hull: int = 48
    max_ch_vertex: int = 64
    mcts_iterations: int = 50
    seed: int = 0
    max_faces: int = 2000
    preprocess_resolution: int = 50

    def key_text(self) -> str:
        return json.dumps(dataclasses.asdict(self), sort_keys=True)


@dataclass(frozen=True, eq=False)
class GraspObject:
    """A graspable object (or an environment) in the object frame O.

    Attributes:
        name: the object's name (file stem for a path).
        mesh: the surface in frame O [m]; origin at the centre of mass. An environment is
            expressed in its grasped object's frame O and not recentred.
        p_FO: (3,) origin of O in the mesh file's coordinates after ``scale`` [m], so
            ``p_F = p_O + p_FO``.
        scale: factor applied to the file's coordinates to get metres.
        source: the mesh file, or None for an in-memory mesh.
        radius: largest distance of a vertex from the origin of O (the COM) [m].
        is_convex: whether the mesh is convex (then ``pieces == (mesh.convex_hull,)``).
        pieces: convex pieces in frame O covering the mesh, for SceneGraph.
        volume: enclosed volume [m³] (meaningless when not watertight).
        bounding_sphere: (centre (3,) in O [m], radius [m]) of the smallest enclosing sphere.
        is_watertight: whether the surface is closed (mass properties are reliable).
        pieces_path: the cache file the pieces came from, or None.
    """

    name: str
    mesh: trimesh.Trimesh
    p_FO: np.ndarray
    scale: float
    source: pathlib.Path | None
    radius: float
    is_convex: bool
    pieces: tuple[trimesh.Trimesh, ...]
    volume: float
    bounding_sphere: tuple[np.ndarray, float]
    is_watertight: bool
    pieces_path: pathlib.Path | None = None

    @property
    def size(self) -> float:
        """Largest extent of the axis-aligned bounding box [m]."""
        return float(np.max(self.mesh.extents))

    def __repr__(self) -> str:
        e = self.mesh.extents * 1000
        return (f"GraspObject({self.name!r}, {e[0]:.0f}x{e[1]:.0f}x{e[2]:.0f} mm, "
                f"r={self.radius * 1000:.1f} mm, {len(self.pieces)} convex piece(s))")


# ------------------------------------------------------------------ names and files


def shipped_names() -> list[str]:
    """Names of the meshes in ``objects/`` (objects and environments), sorted."""
    return sorted(p.stem for p in OBJECTS_DIR.glob("*.obj"))


def _environment_names() -> set[str]:
    return {e for _, envs in SCENES.values() for e in envs}


def resolve_mesh_path(name_or_path: str | os.PathLike) -> pathlib.Path:
    """The file of a shipped name (``"plane"``, ``"plane.obj"``) or an existing path.

    Raises:
        InputError: not a string or path.
        MeshError: neither an existing file nor a shipped name (the message lists the shipped
            objects), or a directory.
    """
    if not isinstance(name_or_path, (str, os.PathLike)) or not str(name_or_path).strip():
        raise InputError(f"expected a mesh file path, a shipped object name or a trimesh.Trimesh, "
                         f"got {_describe(name_or_path)}")
    path = pathlib.Path(name_or_path).expanduser()
    if path.is_file():
        return path.resolve()
    if path.is_dir():
        raise MeshError(f"{str(name_or_path)!r} is a directory; give one mesh file in it "
                        f"({'/'.join(s.lstrip('.').upper() for s in MESH_SUFFIXES[:5])})")
    if path.parent == pathlib.Path("."):
        for candidate in (OBJECTS_DIR / path.name, OBJECTS_DIR / f"{path.name}.obj"):
            if candidate.is_file():
                return candidate
    environments = _environment_names()
    objects = [n for n in shipped_names() if n not in environments]
    raise MeshError(f"no mesh file or shipped object named {str(name_or_path)!r}; give a path "
                    f"to an OBJ/STL/PLY/OFF/GLB file or one of: {', '.join(objects)}")


def _refuse_non_surface(source) -> None:
    if isinstance(source, (trimesh.PointCloud, trimesh.Scene)):
        raise MeshError(f"a trimesh.{type(source).__name__} is not a surface mesh; pass a "
                        "trimesh.Trimesh (from a Scene: scene.dump(concatenate=True))")


def _describe(value) -> str:
    """A short description of a bad argument: its type and, if short, its value."""
    text = repr(value)
    return f"{type(value).__name__} {text}" if len(text) <= 40 else type(value).__name__


def _load_raw(path: pathlib.Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces exactly as trimesh parses them (no processing)."""
    if path.stat().st_size == 0:
        raise MeshError(f"mesh file {str(path)!r} is empty; export the mesh again")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshError(f"{str(path)!r} is not a mesh format drake_grasp reads; convert it to "
                        f"one of {', '.join(MESH_SUFFIXES)}")
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise MeshError(f"cannot parse {str(path)!r} as {suffix[1:].upper()} "
                        f"({type(exc).__name__}: {exc}); the file is damaged or has non-numeric "
                        "entries (e.g. 'nan' in a face): export it again") from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(f"{str(path)!r} holds no triangle mesh ({type(loaded).__name__}); "
                        "give a file with faces")
    return np.asarray(loaded.vertices, dtype=float), np.asarray(loaded.faces)


def read_mesh(source: str | os.PathLike | trimesh.Trimesh, scale: float = 1.0,
              ) -> trimesh.Trimesh:
    """Read, validate and repair a mesh; return it in file coordinates times ``scale``.

    Repairs: merges duplicate vertices, drops degenerate, duplicate and unreferenced
    elements, makes the winding consistent and outward, fills simple holes. A mesh that is
    still open is returned with a warning (mass properties then are approximate).

    Args:
        source: a path, a shipped name, or a mesh.
        scale: factor to metres, > 0.

    Raises:
        MeshError: missing or unreadable file, no faces, non-finite vertices, bad indices.
        InputError: ``scale`` not a positive finite number.
    """
    if not (isinstance(scale, (int, float, np.integer, np.floating)) and not isinstance(scale, bool)
            and np.isfinite(scale) and scale > 0):
        raise InputError(f"scale={scale!r} must be a positive finite number (e.g. 0.001 for mm)")
    if isinstance(source, trimesh.Trimesh):
        label = "the given mesh"
        vertices, faces = np.array(source.vertices, float), np.array(source.faces)
    else:
        _refuse_non_surface(source)
        path = resolve_mesh_path(source)
        label = repr(str(path))
        vertices, faces = _load_raw(path)
    if len(faces) == 0 or len(vertices) == 0:
        raise MeshError(f"{label} has no faces ({len(vertices)} vertices); give a surface mesh, "
                        "not a point cloud or an empty file")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(f"{label} has faces that index missing vertices; repair the file")
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        raise MeshError(f"{label} has NaN or inf coordinates in {int(bad.sum())} vertex(es) "
                        f"(first: vertex {int(np.argmax(bad))}); repair the file")
    mesh = trimesh.Trimesh(vertices * float(scale), faces, process=True, validate=True)
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise MeshError(f"{label} has only degenerate faces; give a surface mesh")
    trimesh.repair.fix_normals(mesh, multibody=True)
    if not mesh.is_watertight:
        open_before = _open_edges(mesh)
        try:  # closes triangular and quadrilateral holes only
            trimesh.repair.fill_holes(mesh)
            trimesh.repair.fix_normals(mesh, multibody=True)
        except ImportError as exc:  # trimesh needs networkx for this; it is optional
            LOGGER.debug("not filling holes (%s)", exc)
        if mesh.is_watertight:  # the user's mesh changed: say so
            LOGGER.warning("%s was not watertight (%d open edges); filled its holes, it is "
                           "watertight now", label, open_before)
    if not mesh.is_watertight:
        LOGGER.warning("%s is not watertight (%s); the centre of mass is the surface "
                       "centroid and the volume is approximate", label, _defects(mesh))
    return mesh


def _edge_uses(mesh: trimesh.Trimesh) -> np.ndarray:
    _, n = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return n


def _open_edges(mesh: trimesh.Trimesh) -> int:
    return int((_edge_uses(mesh) == 1).sum())


def _defects(mesh: trimesh.Trimesh) -> str:
    """Why a mesh is not watertight: open edges, edges of > 2 faces, or inconsistent winding."""
    uses = _edge_uses(mesh)
    parts = []
    if (open_ := int((uses == 1).sum())):
        parts.append(f"{open_} open edges")
    if (shared := int((uses > 2).sum())):
        parts.append(f"{shared} edges shared by more than two faces")
    if not parts:
        parts.append("inconsistent face winding")
    return ", ".join(parts)


def _check_units(mesh: trimesh.Trimesh, label: str, scale: float) -> None:
    size = float(np.max(mesh.extents))
    if MIN_SIZE <= size <= MAX_SIZE:
        return
    if size > MAX_SIZE:
        guesses = [(0.001, "millimetres"), (0.01, "centimetres"), (0.0254, "inches")]
        side = f"larger than {MAX_SIZE:g} m"
    else:
        guesses = [(1000.0, "kilometres, or a scale applied twice"), (100.0, "a wrong scale")]
        side = f"smaller than {MIN_SIZE * 1000:g} mm"
    factor, unit = next(((f, u) for f, u in guesses if MIN_SIZE <= size * f <= MAX_SIZE),
                        guesses[0])
    raise UnitsError(f"{label} is {size:.4g} m across at scale {scale:g}, {side}: probably in "
                     f"{unit}; pass --scale {scale * factor:g} (scale={scale * factor:g})")


def _check_one_body(mesh: trimesh.Trimesh, label: str) -> None:
    """Refuses a grasped object made of separate bodies (an environment may have many).

    A grasp is planned on one rigid object; two parts that do not touch would be held as if
    welded together. Connected components whose bounding boxes overlap count as one body
    (CAD exports often keep touching or interpenetrating shells apart), so only parts with
    space between them are refused.
    """
    if mesh.body_count <= 1:
        return
    parts = mesh.split(only_watertight=False)
    lo = np.array([p.bounds[0] for p in parts])
    hi = np.array([p.bounds[1] for p in parts])
    group = list(range(len(parts)))

    def root(i):
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    overlap = np.all((lo[:, None] <= hi[None] + 1e-9) & (lo[None] <= hi[:, None] + 1e-9), axis=2)
    for i, j in zip(*np.nonzero(np.triu(overlap, 1))):
        group[root(i)] = root(j)
    bodies = len({root(i) for i in range(len(parts))})
    if bodies > 1:
        areas = np.array([p.area for p in parts])
        raise MeshError(f"{label} holds {bodies} separate bodies (the largest has "
                        f"{100 * areas.max() / areas.sum():.0f} % of the surface); a grasp needs "
                        "one rigid object: keep one body (trimesh: mesh.split()) and pass the "
                        "others as --environment")


def _centre_of_mass(mesh: trimesh.Trimesh) -> np.ndarray:
    if mesh.is_watertight and mesh.volume > 0:
        return np.asarray(mesh.center_mass, float)
    return np.asarray(mesh.centroid, float)  # area-weighted surface centroid


def closest_on_mesh(mesh: trimesh.Trimesh, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points on a mesh, exhaustively over its triangles: a slow, independent reference.

    ``trimesh.proximity.closest_point`` does the same faster but needs rtree; this is what the
    tests and benchmarks check the simulator's contacts against.

    Args:
        mesh: the triangle mesh.
        points: (k, 3) or (3,) query points, in the mesh's frame [m].

    Returns:
        (k, 3) closest points [m], (k,) their distances [m], (k,) the triangle indices.
    """
    tris = mesh.triangles
    out_p, out_d, out_f = [], [], []
    for p in np.atleast_2d(points):
        q = trimesh.triangles.closest_point(tris, np.broadcast_to(p, (len(tris), 3)))
        d = np.linalg.norm(q - p, axis=1)
        f = int(np.argmin(d))
        out_p.append(q[f]), out_d.append(d[f]), out_f.append(f)
    return np.array(out_p), np.array(out_d), np.array(out_f)


def is_convex_mesh(mesh: trimesh.Trimesh) -> bool:
    """Whether a closed mesh is convex: its hull is less than 0.1 % larger (False if open)."""
    if not mesh.is_watertight or mesh.volume <= 0:
        return False
    return mesh.convex_hull.volume <= mesh.volume * (1 + _CONVEX_TOL)


# ------------------------------------------------------------------ convex pieces and cache


def pieces_key(mesh_F: trimesh.Trimesh, params: DecompositionParams) -> str:
    """Cache key: a hash of the scaled mesh's vertex and face bytes and of the parameters."""
    h = hashlib.sha256()
    h.update(f"drake_grasp pieces v{_CACHE_FORMAT} {params.key_text()}".encode())
    h.update(np.ascontiguousarray(mesh_F.vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(mesh_F.faces, dtype="<i8").tobytes())
    return h.hexdigest()[:20]


def default_cache_dir(source: pathlib.Path | None = None) -> pathlib.Path:
    """Where new pieces go: ``$DRAKE_GRASP_CACHE``, else ``$XDG_CACHE_HOME/drake_grasp``.

    The same for every mesh (``source`` is accepted for compatibility and ignored): the
    package's own folder may be site-packages, which is not the user's to write.
    """
    if os.environ.get("DRAKE_GRASP_CACHE"):
        return pathlib.Path(os.environ["DRAKE_GRASP_CACHE"]).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
    return pathlib.Path(xdg) / "drake_grasp"


_UNWRITABLE_CACHES: set[pathlib.Path] = set()  # warned about once per process


def _cache_write_failed(cache_dir: pathlib.Path, exc: OSError) -> None:
    if cache_dir in _UNWRITABLE_CACHES:
        return
    _UNWRITABLE_CACHES.add(cache_dir)
    fix = ("point DRAKE_GRASP_CACHE at a writable directory" if os.environ.get("DRAKE_GRASP_CACHE")
           else "set DRAKE_GRASP_CACHE to a writable directory")
    LOGGER.warning("cannot write convex pieces to the cache %s (%s); not caching, so new "
                   "meshes are decomposed again on every run: %s", cache_dir,
                   exc.strerror or exc, fix)


def write_pieces(path: pathlib.Path, pieces: Iterable[trimesh.Trimesh], key: str) -> None:
    """Write pieces as one .npz, atomically and byte-reproducibly (fixed zip timestamps)."""
    pieces = list(pieces)
    arrays = {
        "key": np.array(key),
        "vertices": np.concatenate([p.vertices for p in pieces]).astype("<f8"),
        "faces": np.concatenate([p.faces for p in pieces]).astype("<i4"),
        "vertex_counts": np.array([len(p.vertices) for p in pieces], "<i8"),
        "face_counts": np.array([len(p.faces) for p in pieces], "<i8"),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, array in arrays.items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                with zf.open(info, "w") as entry:
                    np.lib.format.write_array(entry, array, allow_pickle=False)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a cache entry is ordinary data
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise


def read_pieces(path: pathlib.Path, key: str) -> tuple[trimesh.Trimesh, ...] | None:
    """Pieces stored by :func:`write_pieces`, or None if the file is unusable or stale."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key:
                return None
            v, f = data["vertices"], data["faces"]
            vc, fc = data["vertex_counts"], data["face_counts"]
    except Exception as exc:  # a damaged entry is a cache miss, not an error
        LOGGER.warning("ignoring unreadable pieces file %s (%s)", path, exc)
        return None
    vo, fo = np.r_[0, np.cumsum(vc)], np.r_[0, np.cumsum(fc)]
    return tuple(trimesh.Trimesh(v[vo[i]:vo[i + 1]], f[fo[i]:fo[i + 1]], process=False)
                 for i in range(len(vc)))


def simplified_for_decomposition(mesh: trimesh.Trimesh, params: DecompositionParams,
                                 ) -> trimesh.Trimesh:
    """The mesh CoACD works on: ``mesh`` itself, or its quadric decimation to max_faces."""
    if not params.max_faces or len(mesh.faces) <= params.max_faces:
        return mesh
    simple = mesh.simplify_quadric_decimation(face_count=params.max_faces)
    return simple


def _run_coacd(body: trimesh.Trimesh, params: DecompositionParams) -> list[trimesh.Trimesh]:
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(body.vertices, body.faces), threshold=params.threshold,
        max_convex_hull=params.max_convex_hull, max_ch_vertex=params.max_ch_vertex,
        mcts_iterations=params.mcts_iterations, seed=params.seed,
        preprocess_mode="off" if body.is_watertight else "auto",
        preprocess_resolution=params.preprocess_resolution)
    return [trimesh.convex.convex_hull(v) for v, _ in parts if len(v) >= 4]


def _grow_to_cover(pieces: list[trimesh.Trimesh], vertices: np.ndarray) -> list[trimesh.Trimesh]:
    """Each vertex outside every piece joins the hull of the piece it is least outside of.

    Pieces of a simplified mesh can miss the original surface where decimation cut inside it
    (a chord of a curved wall); growing them by those vertices makes every vertex of the
    original mesh lie in a piece again, and moves each piece by at most that chord.
    """
    outside = np.empty((len(vertices), len(pieces)))
    for j, piece in enumerate(pieces):
        n = piece.face_normals
        offset = np.einsum("ij,ij->i", n, piece.vertices[piece.faces[:, 0]])
        for start in range(0, len(vertices), 8192):  # bounded memory for a 300k-face mesh
            chunk = vertices[start:start + 8192]
            outside[start:start + 8192, j] = (chunk @ n.T - offset).max(axis=1)
    nearest = outside.argmin(axis=1)
    missed = outside[np.arange(len(vertices)), nearest] > 1e-9
    grown = list(pieces)
    for j in np.unique(nearest[missed]):
        extra = vertices[missed & (nearest == j)]
        grown[j] = trimesh.convex.convex_hull(np.vstack([pieces[j].vertices, extra]))
    return grown


def decompose_mesh(mesh_F: trimesh.Trimesh, params: DecompositionParams) -> list[trimesh.Trimesh]:
    """Convex pieces: each convex body's hull, CoACD on each non-convex body.

    A mesh of more than ``params.max_faces`` faces is decomposed in its simplified form and
    the pieces are then grown to cover every vertex of the original (:func:`_grow_to_cover`).
    """
    work = simplified_for_decomposition(mesh_F, params)
    pieces = _decompose_bodies(work, params)
    return pieces if work is mesh_F else _grow_to_cover(pieces, np.asarray(mesh_F.vertices))


def _decompose_bodies(mesh_F: trimesh.Trimesh, params: DecompositionParams) -> list[trimesh.Trimesh]:
    bodies = mesh_F.split(only_watertight=False) if mesh_F.body_count > 1 else [mesh_F]
    pieces: list[trimesh.Trimesh] = []
    for body in bodies:
        if is_convex_mesh(body):
            pieces.append(body.convex_hull)
            continue
        try:
            found = _run_coacd(body, params)
        except Exception as exc:
            found = []
            LOGGER.warning("CoACD failed (%s); using the convex hull of that body", exc)
        pieces.extend(found or [body.convex_hull])
    return pieces


def convex_pieces(mesh_F: trimesh.Trimesh, *, params: DecompositionParams | None = None,
                  source: pathlib.Path | None = None, cache_dir: pathlib.Path | None = None,
                  ) -> tuple[tuple[trimesh.Trimesh, ...], pathlib.Path | None]:
    """Convex pieces covering a non-convex mesh, from the cache or from CoACD.

    Args:
        mesh_F: the repaired mesh in file coordinates after scale [m].
        params: CoACD settings (part of the cache key).
        source: the mesh file (chooses the default cache directory).
        cache_dir: where to look for and write entries; default :func:`default_cache_dir`.

    Returns:
        (pieces in the coordinates of ``mesh_F``, the cache file they are stored in).
    """
    params = params or DecompositionParams()
    key = pieces_key(mesh_F, params)
    cache_dir = pathlib.Path(cache_dir) if cache_dir is not None else default_cache_dir(source)
    for path in [*sorted(PIECES_DIR.glob(f"*-{key}.npz")), cache_dir / f"{key}.npz"]:
        if path.is_file() and (found := read_pieces(path, key)) is not None:
            LOGGER.debug("convex pieces from %s", path)
            return found, path
    label = source.name if source else "the mesh"
    faces = len(mesh_F.faces)
    simplified = (f", simplified to {params.max_faces} first"
                  if params.max_faces and faces > params.max_faces else "")
    PROGRESS.info("decomposing %s (%d faces%s) into convex pieces with CoACD, once (usually "
                  "%s), cached in %s", label, faces, simplified, _DECOMPOSITION_TIME, cache_dir)
    t0 = time.perf_counter()
    pieces = tuple(decompose_mesh(mesh_F, params))
    PROGRESS.info("%s: %d convex pieces in %.1f s", label, len(pieces), time.perf_counter() - t0)
    path = cache_dir / f"{key}.npz"
    try:
        write_pieces(path, pieces, key)
    except OSError as exc:
        _cache_write_failed(cache_dir, exc)
        path = None
    return pieces, path


# ------------------------------------------------------------------ loading


def _build(name: str, mesh_F: trimesh.Trimesh, p_FO: np.ndarray, scale: float,
           source: pathlib.Path | None, decompose: bool, params: DecompositionParams | None,
           cache_dir: pathlib.Path | None) -> GraspObject:
    mesh_O = mesh_F.copy()
    mesh_O.apply_translation(-p_FO)
    is_convex = is_convex_mesh(mesh_O)
    pieces_path = None
    if is_convex or not decompose:
        pieces = (mesh_O.convex_hull,)
    else:
        pieces_F, pieces_path = convex_pieces(mesh_F, params=params, source=source,
                                              cache_dir=cache_dir)
        pieces = tuple(trimesh.Trimesh(p.vertices - p_FO, p.faces, process=False)
                       for p in pieces_F)
    centre, sphere_r = trimesh.nsphere.minimum_nsphere(mesh_O.vertices)
    return GraspObject(
        name=name, mesh=mesh_O, p_FO=np.asarray(p_FO, float).copy(), scale=float(scale),
        source=source, radius=float(np.linalg.norm(mesh_O.vertices, axis=1).max()),
        is_convex=is_convex, pieces=pieces, volume=float(mesh_O.volume),
        bounding_sphere=(np.asarray(centre, float), float(sphere_r)),
        is_watertight=bool(mesh_O.is_watertight), pieces_path=pieces_path)


def _name_and_source(name_or_path, name: str | None):
    if isinstance(name_or_path, trimesh.Trimesh):
        return name or "mesh", None
    _refuse_non_surface(name_or_path)
    if name is not None and not isinstance(name, str):
        raise InputError(f"name must be a string, got {_describe(name)}")
    source = resolve_mesh_path(name_or_path)
    return name or source.stem, source


def load_object(name_or_path: str | os.PathLike | trimesh.Trimesh, *, scale: float = 1.0,
                decompose: bool = True, name: str | None = None, check_units: bool = True,
                params: DecompositionParams | None = None,
                cache_dir: str | os.PathLike | None = None) -> GraspObject:
    """Load a graspable object in its centre-of-mass frame O.

    Args:
        name_or_path: a shipped name (``"mug"``, ``"plane.obj"``), a mesh file, or a mesh.
        scale: factor from the file's units to metres (0.001 for millimetres).
        decompose: split a non-convex mesh into convex pieces (CoACD, cached); if False the
            single piece is the convex hull.
        name: the object's name; default the file stem.
        check_units: raise :class:`UnitsError` when the object is outside [5 mm, 2 m].
        params: CoACD settings.
        cache_dir: overrides :func:`default_cache_dir`.

    Raises:
        MeshError: unknown name, unreadable/empty file, no faces, NaN vertices.
        UnitsError: the scaled object is larger than 2 m or smaller than 5 mm.
    """
    name, source = _name_and_source(name_or_path, name)
    mesh_F = read_mesh(name_or_path if source is None else source, scale)
    label = repr(str(source)) if source else f"mesh {name!r}"
    if check_units:
        _check_units(mesh_F, label, scale)
    _check_one_body(mesh_F, label)
    return _build(name, mesh_F, _centre_of_mass(mesh_F), scale, source, decompose, params,
                  cache_dir)


def load_environment(name_or_path: str | os.PathLike | trimesh.Trimesh, obj: GraspObject, *,
                     scale: float | None = None, decompose: bool = True,
                     name: str | None = None, params: DecompositionParams | None = None,
                     cache_dir: str | os.PathLike | None = None) -> GraspObject:
    """Load an environment (table, obstacles) authored in the file coordinates of ``obj``.

    The mesh is scaled (default ``obj.scale``) and shifted by ``-obj.p_FO`` into the object's
    frame O, not recentred; so ``p_FO`` is ``obj.p_FO`` and ``radius`` is measured from the
    object's centre of mass.
    """
    scale = obj.scale if scale is None else scale
    name, source = _name_and_source(name_or_path, name)
    mesh_F = read_mesh(name_or_path if source is None else source, scale)
    _check_units(mesh_F, repr(str(source)) if source else f"mesh {name!r}", scale)
    return _build(name, mesh_F, obj.p_FO, scale, source, decompose, params, cache_dir)


# ------------------------------------------------------------------ the paper's scenes


def _read_scenes() -> tuple[dict, dict]:
    table = json.loads((OBJECTS_DIR / "scenes.json").read_text())["scenes"]
    scenes = {k: (v["object"], tuple(v["environment"])) for k, v in table.items()}
    paper = {k: dict(v["paper"]) for k, v in table.items()}
    return scenes, paper


SCENES, PAPER_TABLE3 = _read_scenes()
"""SCENES: the twelve scenes of Table 3, name -> (object name, environment names).
PAPER_TABLE3: name -> the paper's figures (Q_LP, r_ball, time_s, tested, fc)."""


def load_scene(scene: str, **kwargs) -> tuple[GraspObject, tuple[GraspObject, ...]]:
    """The object and environments of one of :data:`SCENES`; kwargs go to load_object."""
    if scene not in SCENES:
        raise InputError(f"unknown scene {scene!r}; choose one of: {', '.join(SCENES)}")
    obj_name, env_names = SCENES[scene]
    obj = load_object(obj_name, **kwargs)
    return obj, tuple(load_environment(e, obj) for e in env_names)
