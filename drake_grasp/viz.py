"""Meshcat drawing of grasps: object, environment, hand, contacts, friction cones, central axes.

Everything is drawn in the object frame O, which is Meshcat's world frame (the object sits at
the origin, its centre of mass at O). Paths live under ``/drake_grasp``:

- ``object``, ``environment/<i>``: the meshes of :class:`~drake_grasp.objects.GraspObject`;
- ``hand/<link>/<k>``: the hand's illustration geometry, taken from the scene's SceneGraph and
  posed from the plant (one Meshcat path per link, so a new grasp is ten ``SetTransform``);
- ``contacts/points``, ``contacts/normals``, ``contacts/cones``: contact points, inward normals
  and the linearized m-sided friction cones of eq. (2);
- ``axes``: central axes of the grasp wrench (eq. 7) for forces sampled inside the cones (§3.2);
- ``tried``, ``best``, ``best_contacts``: the hands of a recorded search (:class:`SearchRecorder`).

A viewer works with a live server (:func:`start_meshcat` logs its URL) and with a headless one
in tests (``start_meshcat(0, quiet=True)``). Every server the project starts listens on
127.0.0.1 only (Drake's default is every interface, so anyone on the network could open the
viewer); ``host=`` (``plan --meshcat-host``) opts in to remote viewing. :func:`write_scene_html` writes a self-contained page (three.js,
the meshes and the replay embedded) that opens offline, and :func:`screenshot_html` takes a
picture of such a page with headless Chromium.
"""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import (Convex, Cylinder, Mesh, Meshcat, MeshcatAnimation, MeshcatParams,
                              Rgba, Role, Sphere)
from pydrake.math import RigidTransform, RotationMatrix
from scipy.optimize import linprog

from drake_grasp.contacts import central_axis, friction_cone_edges, primitive_wrenches
from drake_grasp.errors import InputError

log = logging.getLogger("drake_grasp")

PREFIX = "/drake_grasp"
OBJECT_RGBA = Rgba(0.72, 0.76, 0.84, 1.0)
ENVIRONMENT_RGBA = Rgba(0.62, 0.52, 0.42, 1.0)
CONTACT_RGBA = Rgba(0.85, 0.1, 0.1, 1.0)
NORMAL_RGBA = Rgba(0.1, 0.2, 0.9, 1.0)
CONE_RGBA = Rgba(1.0, 0.55, 0.0, 0.45)
AXIS_RGBA = Rgba(0.0, 0.6, 0.2, 1.0)
TRIED_RGBA = Rgba(0.3, 0.6, 1.0, 0.3)
#: The camera frames a grasp with this fraction of the hand's reach beyond the palm.
FRAMING = 0.25


LOCALHOST = "127.0.0.1"
_LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")


def start_meshcat(port: int | None = None, *, host: str = LOCALHOST, quiet: bool = False,
                  ) -> Meshcat:
    """Starts a Meshcat server, by default reachable from this machine only, and logs its URL.

    Args:
        port: TCP port; None takes the first free one in Drake's range 7000-7999, 0 an
            ephemeral one.
        host: the address to listen on: ``"127.0.0.1"`` (default), or e.g. ``"0.0.0.0"`` /
            ``"*"`` to let other machines connect (anyone who can reach the port can then
            see and change the scene; a warning says so).
        quiet: log nothing (also not Drake's "listening" line): a server only used to record
            a scene for :meth:`GraspViewer.static_html`.

    Returns:
        The server; ``meshcat.web_url()`` is the page to open.
    """
    if not isinstance(host, str) or not host.strip():
        raise InputError(f"Meshcat host must be an address such as {LOCALHOST!r}, got {host!r}")
    if port is not None and (isinstance(port, bool) or not isinstance(port, int)
                             or not 0 <= port <= 65535):
        raise InputError(f"Meshcat port must be an integer in 0..65535 (0: any free), got {port!r}")
    params = MeshcatParams(host=host, port=port)
    if host == "::1":
        params.web_url_pattern = "http://[{host}]:{port}"
    drake_log = logging.getLogger("drake")
    level = drake_log.level
    if quiet:
        drake_log.setLevel(logging.WARNING)  # not "listening at <url>": nobody is meant to connect
    try:
        meshcat = Meshcat(params)
    except RuntimeError as exc:  # a bad address or a port in use
        raise InputError(f"cannot start Meshcat on {host}:{port} ({exc}); choose another "
                         "--meshcat-host or free the port") from None
    finally:
        drake_log.setLevel(level)
    if not quiet:
        log.info("Meshcat serving at %s", meshcat.web_url())
        if host not in _LOCAL_HOSTS:
            log.warning("Meshcat listens on %s port %d: anyone who can reach this machine can "
                        "view and change the scene", host, meshcat.port())
    return meshcat


def _points(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and arr.size == 3:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite (n, 3) array, got shape {np.shape(value)}; "
                         "pass one row per contact in the object frame [m]")
    return arr


def _contacts(points, normals) -> tuple[np.ndarray, np.ndarray]:
    p, n = _points(points, "points"), _points(normals, "normals")
    if p.shape != n.shape:
        raise InputError(f"points {p.shape} and normals {n.shape} differ in shape; "
                         "pass one inward normal per contact point")
    return p, n


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _cols(a: np.ndarray) -> np.ndarray:
    """(k, 3) rows -> the (3, k) Fortran-ordered columns Meshcat wants."""
    return np.asfortranarray(np.asarray(a, dtype=float).T)


@dataclass(frozen=True)
class CentralAxes:
    """Sampled central axes of grasp wrenches (eq. 7).

    Attributes:
        points: (k, 3) [m] the point I of each axis (the point on it nearest to the
            reference point).
        directions: (k, 3) unit directions of the resultant forces f_g.
        pitch_torques: (k, 3) [N m] the torque about each axis, eq. (8).
        wrenches: (k, 6) the sampled grasp wrenches [f_g; t_g/O] (eq. 5, torque about O).
    """

    points: np.ndarray
    directions: np.ndarray
    pitch_torques: np.ndarray
    wrenches: np.ndarray


def sample_central_axes(points, normals, mu: float, edges: int = 8, *,
                        rng: np.random.Generator, samples: int = 200) -> CentralAxes:
    """Central axes of random grasp wrenches, as in §3.2 (Fig. 2 before selection).

    Each sample draws, for every contact, a random amplitude and a random orientation inside
    its linearized cone (eq. 2: ``a_ij = u_i * v_ij`` with ``u_i, v_ij ~ U(0, 1)``), sums the
    primitive wrenches (eq. 5, torques about O, unnormalized) and takes the axis of eq. (7).

    Args:
        points: (n, 3) [m] contact points in O. normals: (n, 3) inward unit normals.
        mu: friction coefficient. edges: m, sides of the linearized cones.
        rng: random generator. samples: number of wrenches k.

    Returns:
        The k axes (samples with f_g = 0, of zero measure, are dropped).
    """
    p, n = _contacts(points, normals)
    W = primitive_wrenches(p, _unit(n), mu, edges).reshape(len(p), edges, 6)
    a = rng.random((samples, len(p), 1)) * rng.random((samples, len(p), edges))
    wrenches = np.einsum("sij,ijk->sk", a, W)
    wrenches = wrenches[np.linalg.norm(wrenches[:, :3], axis=1) > 1e-12]
    axes = [central_axis(w) for w in wrenches]
    return CentralAxes(np.array([ax.point for ax in axes]).reshape(-1, 3),
                       np.array([ax.direction for ax in axes]).reshape(-1, 3),
                       np.array([ax.pitch_torque for ax in axes]).reshape(-1, 3),
                       wrenches.reshape(-1, 6))


def sample_axes_through(points, normals, mu: float, edges: int = 8, *,
                        rng: np.random.Generator, samples: int = 200,
                        point=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Directions of the central axes through ``point`` with zero torque (class Δ*, Fig. 2).

    Fig. 2 shows "the central axes that pass through the origin o". Random forces (as in
    :func:`sample_central_axes`) give such an axis with probability zero, so we sample the set
    itself: the resultants f_g = F a of the combinations a >= 0 whose moment about ``point``
    vanishes (T a = 0), a convex cone (the paper's Δ*, §4.1). Its extreme directions come from
    LPs max d·F a over {a >= 0, T a = 0, sum a = 1} for random unit d; the rest of the samples
    are random convex combinations of these. A grasp in force closure gives directions that
    positively span R^3 (§3.2, Prop. 2 (i)).

    Args:
        points, normals, mu, edges, rng, samples: as in :func:`sample_central_axes`.
        point: (3,) [m] the reference point (o in Fig. 2, c_1 in §4.3).

    Returns:
        (k, 3) unit directions, k <= samples; (0, 3) when no nonzero force has zero moment
        about ``point``.
    """
    p, n = _contacts(points, normals)
    W = primitive_wrenches(p - _points(point, "point")[0], _unit(n), mu, edges)  # (n*m, 6)
    F, T = W[:, :3].T, W[:, 3:].T
    k = W.shape[0]
    A_eq = np.vstack([T, np.ones((1, k))])
    b_eq = np.r_[np.zeros(3), 1.0]
    vertices = []
    for d in _unit(rng.normal(size=(min(samples, 48), 3))):
        res = linprog(-(d @ F), A_eq=A_eq, b_eq=b_eq, bounds=(0, None), method="highs")
        if res.status == 0:
            vertices.append(res.x)
        elif res.status == 2:  # infeasible: no zero-moment combination at all
            return np.zeros((0, 3))
    if not vertices:
        return np.zeros((0, 3))
    V = np.array(vertices)
    mix = rng.dirichlet(np.full(len(V), 0.3), size=max(samples - len(V), 0))
    f = np.vstack([V, mix @ V]) @ F.T
    f = f[np.linalg.norm(f, axis=1) > 1e-9 * max(1.0, np.abs(F).max())]
    return _unit(f) if len(f) else np.zeros((0, 3))


class GraspViewer:
    """Draws objects, grasps and wrench geometry in one Meshcat scene (frame O = world).

    Args:
        meshcat: a server, e.g. ``start_meshcat(0, quiet=True)`` (headless until a browser
            connects); None starts one on 127.0.0.1 with :func:`start_meshcat`.
        scale: [m] characteristic length for markers (contact spheres, normal and cone
            lengths); :meth:`show_object` sets it to the object's radius.
    """

    def __init__(self, meshcat: Meshcat | None = None, *, scale: float = 0.05):
        self.meshcat = meshcat if meshcat is not None else start_meshcat()
        self.scale = float(scale)
        self._hands: dict[str, list[tuple[object, str]]] = {}  # path -> [(FrameId, path)]

    def path(self, name: str) -> str:
        """The Meshcat path of ``name`` under ``/drake_grasp``."""
        return f"{PREFIX}/{name.strip('/')}"

    def delete(self, name: str = "") -> None:
        """Removes ``name`` (everything of ours when empty) from the scene."""
        self.meshcat.Delete(self.path(name) if name else PREFIX)
        n = name.strip("/")
        self._hands = {k: v for k, v in self._hands.items()
                       if n and k != n and not k.startswith(n + "/")}

    def set_visible(self, name: str, visible: bool) -> None:
        """Shows or hides ``name`` (and everything under it)."""
        self.meshcat.SetProperty(self.path(name), "visible", bool(visible))

    # ---- object and environment -------------------------------------------------------
    def _mesh(self, name: str, mesh, rgba: Rgba) -> None:
        self.meshcat.SetTriangleMesh(self.path(name), _cols(mesh.vertices),
                                     np.asfortranarray(np.asarray(mesh.faces, np.int32).T), rgba)

    def show_object(self, obj, *, rgba: Rgba = OBJECT_RGBA, camera: bool = True) -> None:
        """Draws a GraspObject's mesh at O, sets the marker scale, and aims the camera at it."""
        self._mesh("object", obj.mesh, rgba)
        self.scale = float(obj.radius)
        if camera:
            self.look_at(np.zeros(3), self.scale)

    def look_at(self, target, radius: float, *, direction=(1.7, -2.4, 1.4),
                tidy: bool = True) -> None:
        """Aims the camera at ``target`` (3,) [m] from ``radius`` [m] times ``direction`` (3,).

        ``tidy`` hides Meshcat's 10 m grid and world axes, out of scale for hand-sized scenes.
        """
        target = np.asarray(target, float)
        self.meshcat.SetCameraPose(target + radius * np.asarray(direction, float), target)
        if tidy:
            self.meshcat.SetProperty("/Grid", "visible", False)
            self.meshcat.SetProperty("/Axes", "visible", False)

    def look_at_grasp(self, X_OH, target=(0.0, 0.0, 0.0), *, reach: float = 0.2) -> None:
        """Aims the camera at a grasp from the side, a little above and ahead of the palm.

        The view direction is horizontal, 35° from the perpendicular to the approach axis z_H
        toward the fingertips, raised by 25°; the distance fits the object and the palm, plus
        ``FRAMING`` of the hand's ``reach`` [m] (``scene.kinematics.reach``).
        """
        X = X_OH.GetAsMatrix4() if isinstance(X_OH, RigidTransform) else np.asarray(X_OH, float)
        z_H, up = X[:3, 2], np.array([0.0, 0.0, 1.0])
        side = np.cross(z_H, up)
        side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-6 else np.array([1.0, 0, 0])
        ahead = z_H - (z_H @ up) * up
        ahead = ahead / np.linalg.norm(ahead) if np.linalg.norm(ahead) > 1e-6 else np.zeros(3)
        d = np.cos(np.radians(35)) * side + np.sin(np.radians(35)) * ahead
        d = np.cos(np.radians(25)) * d / np.linalg.norm(d) + np.sin(np.radians(25)) * up
        target = 0.5 * (np.asarray(target, float) + 0.5 * X[:3, 3])
        reach = max(self.scale, np.linalg.norm(X[:3, 3] - target)) + FRAMING * reach
        self.look_at(target, 2.4 * reach, direction=d)

    def show_environment(self, environment, *, rgba: Rgba = ENVIRONMENT_RGBA) -> None:
        """Draws obstacles (GraspObjects whose meshes are already in frame O)."""
        self.meshcat.Delete(self.path("environment"))
        for i, env in enumerate(environment):
            self._mesh(f"environment/{i}", env.mesh, rgba)

    # ---- contacts -----------------------------------------------------------------------
    def show_contacts(self, points, normals, *, mu: float | None = None, edges: int = 8,
                      name: str = "contacts", radius: float | None = None) -> None:
        """Draws contact points, their inward normals and (if ``mu`` is given) their cones.

        Args:
            points: (n, 3) [m] contact points in O. normals: (n, 3) inward normals.
            mu: friction coefficient, or None to draw no cones. edges: m.
            name: path under /drake_grasp. radius: [m] of the contact spheres.
        """
        p, n = _contacts(points, normals)
        self.meshcat.Delete(self.path(name))
        r = 0.04 * self.scale if radius is None else radius
        for i, p_OC in enumerate(p):
            self.meshcat.SetObject(self.path(f"{name}/points/{i}"), Sphere(r), CONTACT_RGBA)
            self.meshcat.SetTransform(self.path(f"{name}/points/{i}"), RigidTransform(p_OC))
        self.show_normals(p, n, name=f"{name}/normals")
        if mu is not None:
            self.show_friction_cones(p, n, mu, edges, name=f"{name}/cones")

    def show_normals(self, points, normals, *, length: float | None = None,
                     name: str = "contacts/normals") -> None:
        """Draws each inward normal as a thin rod ending at its contact (the finger's push).

        Rods, not lines: WebGL draws lines one pixel wide whatever the requested width.
        """
        p, n = _contacts(points, normals)
        length = 0.5 * self.scale if length is None else length
        self.meshcat.Delete(self.path(name))
        rod = Cylinder(0.012 * self.scale, length)
        for i, (p_OC, n_OC) in enumerate(zip(p, _unit(n))):
            path = self.path(f"{name}/{i}")
            self.meshcat.SetObject(path, rod, NORMAL_RGBA)
            # the cylinder's axis is its z: align z with n and centre the rod at p - n L / 2
            X = RigidTransform(RotationMatrix.MakeFromOneVector(n_OC, 2), p_OC - 0.5 * length * n_OC)
            self.meshcat.SetTransform(path, X)

    def show_friction_cones(self, points, normals, mu: float, edges: int = 8, *,
                            height: float | None = None, inward: bool = False,
                            name: str = "contacts/cones") -> None:
        """Draws the linearized cones of eq. (2) as semi-transparent m-sided pyramids.

        The apex is the contact point and the side edges are the cone edges v_ij, scaled so
        that their normal component is ``height``. The forces lie in the inward cone; by
        default (``inward=False``) its mirror image -v_ij is drawn instead, outside the object
        where the finger is (GraspIt!'s convention): the same lines of action, but visible.

        Args:
            points: (n, 3) [m]. normals: (n, 3) inward normals. mu: friction coefficient.
            edges: m. height: [m] cone height. inward: draw inside the object.
        """
        p, n = _contacts(points, normals)
        height = 0.35 * self.scale if height is None else height
        v = friction_cone_edges(_unit(n), mu, edges)  # (n, m, 3), v·z = 1
        tips = p[:, None, :] + (height if inward else -height) * v
        verts = np.concatenate([p[:, None, :], tips], axis=1).reshape(-1, 3)
        j = np.arange(edges)
        fan = np.stack([np.zeros(edges, int), 1 + j, 1 + (j + 1) % edges], axis=1)
        faces = (fan[None] + (edges + 1) * np.arange(len(p))[:, None, None]).reshape(-1, 3)
        self.meshcat.SetTriangleMesh(self.path(name), _cols(verts),
                                     np.asfortranarray(faces.T.astype(np.int32)), CONE_RGBA)
        self.meshcat.SetTriangleMesh(self.path(name + "_edges"), _cols(verts),
                                     np.asfortranarray(faces.T.astype(np.int32)),
                                     Rgba(0.8, 0.35, 0.0, 1.0), wireframe=True)

    def show_central_axes(self, points, normals, mu: float, edges: int = 8, *,
                          rng: np.random.Generator, samples: int = 100,
                          through=None, length: float | None = None,
                          name: str = "axes") -> np.ndarray | CentralAxes:
        """Draws central axes of grasp wrenches for forces sampled inside the cones (§3.2).

        Args:
            points, normals, mu, edges: the contacts, as in :meth:`show_friction_cones`.
            rng: random generator. samples: number of axes.
            through: None draws every sampled axis as a segment of eq. (7) centred at its
                point I; a point (3,) [m] draws Fig. 2 instead, the zero-torque axes through
                that point as rays from it (:func:`sample_axes_through`).
            length: [m] half-length of a segment / length of a ray.
            name: path under /drake_grasp.

        Returns:
            The sampled :class:`CentralAxes`, or the (k, 3) ray directions when ``through``.
        """
        length = 1.5 * self.scale if length is None else length
        self.meshcat.Delete(self.path(name))
        if through is None:
            axes = sample_central_axes(points, normals, mu, edges, rng=rng, samples=samples)
            start, end = axes.points - length * axes.directions, axes.points + length * axes.directions
        else:
            axes = sample_axes_through(points, normals, mu, edges, rng=rng, samples=samples,
                                       point=through)
            start = np.broadcast_to(_points(through, "through"), axes.shape)
            end = start + length * axes
        if len(start):
            self.meshcat.SetLineSegments(self.path(name), _cols(start), _cols(end), 2.0, AXIS_RGBA)
        return axes

    # ---- the hand -----------------------------------------------------------------------
    def _add_hand(self, scene, name: str, rgba: Rgba | None) -> list[tuple[object, str]]:
        """SetObject's each illustration geometry of the hand once, under name/<frame>."""
        inspector = scene.scene_graph.model_inspector()
        plant = scene.plant
        frames = []
        for body in _hand_bodies(scene):
            frame_id = plant.GetBodyFrameIdIfExists(body.index())
            if frame_id is None:
                continue
            gids = inspector.GetGeometries(frame_id, Role.kIllustration)
            if not gids:
                continue
            frame_path = self.path(f"{name}/{body.name()}")
            for k, gid in enumerate(gids):
                color = rgba or inspector.GetIllustrationProperties(gid).GetPropertyOrDefault(
                    "phong", "diffuse", Rgba(0.35, 0.35, 0.38, 1.0))
                geo_path = f"{frame_path}/{k}"
                _set_shape(self.meshcat, geo_path, inspector.GetShape(gid), color)
                self.meshcat.SetTransform(geo_path, inspector.GetPoseInFrame(gid))
            frames.append((body, frame_path))
        self._hands[name] = frames
        return frames

    def show_hand(self, scene, X_OH, joints, *, name: str = "hand",
                  rgba: Rgba | None = None) -> None:
        """Draws the hand's real geometry (from the plant) at palm pose X_OH and joints.

        Args:
            scene: a GraspScene (any hand); its configuration is changed to (X_OH, joints).
            X_OH: (4, 4) or RigidTransform, the palm frame H in O [m].
            joints: {joint name: position} (others: the open hand) or the (n,) joint vector.
            name: path under /drake_grasp; several hands may be shown at once.
            rgba: one colour for the whole hand, or None for the model's colours (used when
                ``name`` is first drawn).
        """
        scene.set_configuration(X_OH, joints)
        frames = self._hands.get(name) or self._add_hand(scene, name, rgba)
        plant, context = scene.plant, _plant_context(scene)
        for body, frame_path in frames:
            self.meshcat.SetTransform(frame_path, plant.EvalBodyPoseInWorld(context, body))
        self.meshcat.SetProperty(self.path(name), "visible", True)

    def show_grasp(self, scene, grasp, *, mu: float = 1.0, edges: int = 8,
                   name: str = "hand", camera: bool = True) -> None:
        """Draws a SimulatedGrasp: the hand, its contacts, normals and friction cones.

        ``camera`` aims the camera at it with :meth:`look_at_grasp`.
        """
        self.show_hand(scene, grasp.X_OH, grasp.joints, name=name)
        if camera:
            self.look_at_grasp(grasp.X_OH, reach=_reach(scene))
        if grasp.contacts:
            self.show_contacts([c.p_OC for c in grasp.contacts], [c.n_OC for c in grasp.contacts],
                               mu=mu, edges=edges)
        else:
            self.meshcat.Delete(self.path("contacts"))

    # ---- search replay and export -------------------------------------------------------
    def recorder(self, scene, **kwargs) -> SearchRecorder:
        """A :class:`SearchRecorder` drawing into this viewer (for ``plan(on_step=...)``)."""
        return SearchRecorder(self, scene, **kwargs)

    def static_html(self) -> str:
        """The self-contained page of the current scene (and published replay)."""
        return self.meshcat.StaticHtml()

    def write_html(self, path) -> Path:
        """Writes :meth:`static_html` to ``path`` atomically; returns the path."""
        return write_scene_html(path, self.meshcat)


class SearchRecorder:
    """Shows a planner's search live and records it for replay: each tried grasp, the best so far.

    Call it as ``on_step(iteration, grasp, best)`` after each simulated starting posture
    (``grasp`` the try's grasp or None when it produced none, ``best`` the best grasp so far or
    None), then :meth:`finish` once. Live, the tried hand is drawn translucent under ``tried``
    and the best one (with its contact points) under ``best``. :meth:`finish` publishes a
    replay (a Meshcat animation, paused; play it from the controls) of at most ``max_frames``
    frames, one per try (evenly thinned, always keeping the tries that improved the best), and
    leaves the final best on screen. In the replay, ``hand`` and ``contacts`` (the final grasp
    that :meth:`GraspViewer.show_grasp` draws) are hidden until the last frame.

    Args:
        viewer: where to draw. scene: the GraspScene that poses the hands.
        fps: replay speed [frames/s]. max_frames: bound on the replay's length (and size:
            about 3 kB a frame). max_contacts: contact markers for the best grasp.
    """

    def __init__(self, viewer: GraspViewer, scene, *, fps: float = 8.0, max_frames: int = 300,
                 max_contacts: int = 12):
        if not (fps > 0 and max_frames >= 2 and max_contacts >= 0):
            raise InputError(f"fps={fps}, max_frames={max_frames}, max_contacts={max_contacts}: "
                             "need fps > 0, max_frames >= 2, max_contacts >= 0")
        self.viewer, self.scene = viewer, scene
        self.fps, self.max_frames = float(fps), int(max_frames)
        self.steps: list[tuple[object, object]] = []  # (tried grasp or None, best or None)
        self._improved: list[int] = []
        viewer._add_hand(scene, "tried", TRIED_RGBA)
        viewer._add_hand(scene, "best", None)
        r = 0.04 * viewer.scale
        self._contact_paths = [viewer.path(f"best_contacts/{i}") for i in range(max_contacts)]
        for p in self._contact_paths:
            viewer.meshcat.SetObject(p, Sphere(r), CONTACT_RGBA)
        self._show(None, None, visible_best=False)

    def __call__(self, iteration: int, grasp, best) -> None:
        last_best = self.steps[-1][1] if self.steps else None
        if best is not None and best is not last_best:
            self._improved.append(len(self.steps))
        self.steps.append((grasp, best))
        self._show(grasp, best if best is not last_best else None, visible_best=best is not None)

    def _show(self, grasp, new_best, *, visible_best: bool) -> None:
        """Live drawing: the tried hand, and the best one when it changed."""
        v = self.viewer
        if grasp is not None:
            v.show_hand(self.scene, grasp.X_OH, grasp.joints, name="tried")
        v.set_visible("tried", grasp is not None)
        if new_best is not None:
            v.show_hand(self.scene, new_best.X_OH, new_best.joints, name="best")
            points = _contact_points(new_best)
            for i, p in enumerate(self._contact_paths):
                if i < len(points):
                    v.meshcat.SetTransform(p, RigidTransform(points[i]))
                v.meshcat.SetProperty(p, "visible", i < len(points))
        v.set_visible("best", visible_best)
        if not visible_best:
            for p in self._contact_paths:
                v.meshcat.SetProperty(p, "visible", False)

    def frame_steps(self) -> list[int]:
        """The step indices the replay shows, in order (all of them if few enough)."""
        n = len(self.steps)
        if n <= self.max_frames:
            return list(range(n))
        keep = set(self._improved[-(self.max_frames // 2):]) | {n - 1}
        even = np.linspace(0, n - 1, self.max_frames - len(keep)).round().astype(int)
        return sorted(keep | set(even.tolist()))  # at most max_frames

    def finish(self) -> MeshcatAnimation:
        """Publishes the replay and leaves the final best grasp shown; returns the animation."""
        v, mc = self.viewer, self.viewer.meshcat
        animation = MeshcatAnimation(self.fps)
        frames = self.frame_steps()
        poses: dict[int, list] = {}  # id(grasp) -> [(path, X_OF)], each grasp posed once

        def pose(grasp, name):
            key = (id(grasp), name)
            if key not in poses:
                self.scene.set_configuration(grasp.X_OH, grasp.joints)
                ctx = _plant_context(self.scene)
                poses[key] = [(path, self.scene.plant.EvalBodyPoseInWorld(ctx, body))
                              for body, path in v._hands[name]]
            return poses[key]

        last = len(frames) - 1
        for k, step in enumerate(frames):
            grasp, best = self.steps[step]
            animation.SetProperty(k, v.path("tried"), "visible", grasp is not None and k < last)
            animation.SetProperty(k, v.path("best"), "visible", best is not None)
            for name in ("hand", "contacts"):
                animation.SetProperty(k, v.path(name), "visible", k == last)
            if grasp is not None:
                for path, X in pose(grasp, "tried"):
                    animation.SetTransform(k, path, X)
            points = _contact_points(best) if best is not None else np.zeros((0, 3))
            if best is not None:
                for path, X in pose(best, "best"):
                    animation.SetTransform(k, path, X)
            for i, path in enumerate(self._contact_paths):
                if i < len(points):
                    animation.SetTransform(k, path, RigidTransform(points[i]))
                animation.SetProperty(k, path, "visible", i < len(points))
        animation.set_autoplay(False)
        animation.set_clamp_when_finished(True)
        animation.set_loop_mode(MeshcatAnimation.LoopMode.kLoopOnce)
        mc.SetAnimation(animation)
        final = self.steps[-1][1] if self.steps else None
        v.set_visible("tried", False)
        if final is not None:  # the static page shows the last frame
            self._show(None, final, visible_best=True)
        log.info("replay of the search: %d frames for %d tries (%d improvements)",
                 len(frames), len(self.steps), len(self._improved))
        return animation


def _contact_points(grasp) -> np.ndarray:
    return np.array([np.asarray(c.p_OC, float) for c in grasp.contacts]).reshape(-1, 3)


def write_scene_html(path, meshcat: Meshcat) -> Path:
    """Writes ``meshcat.StaticHtml()`` to ``path`` atomically (temp file + os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    html = meshcat.StaticHtml()
    fd, tmp = tempfile.mkstemp(prefix=".scene-", suffix=".html", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(html)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-sync",
    "--disable-quic", "--disable-background-networking", "--disable-component-update",
    # WebGL in software: SwiftShader through ANGLE (plain --use-gl=swiftshader renders blank)
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    # no DNS: proves that the page needs no network
    "--host-resolver-rules=MAP * ~NOTFOUND",
)


def find_chromium() -> str | None:
    """The headless-capable Chromium: $CHROMIUM, else chromium / chromium-browser on PATH."""
    return os.environ.get("CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot_html(html_path, png_path, *, size: tuple[int, int] = (800, 600),
                    chromium: str | None = None, wait_ms: int = 10000,
                    timeout: float = 120.0) -> Path:
    """Opens a page from disk in headless Chromium (offline) and saves a PNG screenshot.

    Args:
        html_path: the page, e.g. a written ``scene.html``. png_path: where the PNG goes.
        size: window (width, height) [px]. chromium: the executable (default
            :func:`find_chromium`). wait_ms: virtual time given to the page to render.

    Raises:
        FileNotFoundError: no Chromium (install Debian's ``chromium``).
        RuntimeError: Chromium failed or wrote no PNG.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("no chromium executable; `apt-get install chromium` or set $CHROMIUM")
    html_path, png_path = Path(html_path).resolve(), Path(png_path).resolve()
    png_path.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="drake_grasp-chromium-") as profile:
        cmd = [exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", f"--screenshot={png_path}",
               f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={wait_ms}",
               html_path.as_uri()]
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                             stdin=subprocess.DEVNULL)
    if run.returncode != 0 or not png_path.is_file():
        tail = (run.stderr or "").strip().splitlines()[-3:]
        raise RuntimeError(f"chromium exited {run.returncode} without {png_path}: {tail}")
    return png_path


# ---- plant helpers ----------------------------------------------------------------------
def _reach(scene) -> float:
    """The scene's hand reach [m] (0.2 m for a stand-in scene without one)."""
    kin = getattr(scene, "kinematics", None)
    return float(getattr(kin, "reach", 0.2))


def _hand_bodies(scene):
    """The plant bodies of the scene's hand (its model instance)."""
    plant = scene.plant
    return [plant.get_body(b) for b in plant.GetBodyIndices(scene.hand.model_instance)]


def _plant_context(scene):
    """The plant's context inside the scene's diagram context."""
    for attr in ("plant_context", "context"):
        ctx = getattr(scene, attr, None)
        if ctx is not None:
            return ctx if attr == "plant_context" else scene.plant.GetMyContextFromRoot(ctx)
    raise InputError("scene has neither plant_context nor context; pass a drake_grasp GraspScene")


def _set_shape(meshcat: Meshcat, path: str, shape, rgba: Rgba) -> None:
    """SetObject for a SceneGraph shape; meshes go through trimesh (any format, scaled)."""
    if isinstance(shape, (Mesh, Convex)) and shape.source().is_path():
        import trimesh

        mesh = trimesh.load(str(shape.source().path()), force="mesh")
        verts = np.asarray(mesh.vertices) * np.asarray(shape.scale3())
        meshcat.SetTriangleMesh(path, _cols(verts),
                                np.asfortranarray(np.asarray(mesh.faces, np.int32).T), rgba)
    else:
        meshcat.SetObject(path, shape, rgba)
