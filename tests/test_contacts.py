"""Friction-cone edges, contact frames, primitive wrenches and central axes (drake_grasp.contacts)."""

import math

import numpy as np
import pytest

from drake_grasp.contacts import (
    _frame_rows_numpy,
    _frame_rows_python,
    central_axis,
    cone_template,
    contact_frames,
    cross,
    friction_cone_edges,
    primitive_wrenches,
)
from drake_grasp.errors import InputError


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def random_normals(rng, n):
    normals = rng.normal(size=(n, 3))
    # include the awkward ones: object axes, both signs
    return np.vstack([normals, np.eye(3), -np.eye(3)])


def test_frames_are_right_handed_rotations_with_z_along_the_normal(rng):
    normals = random_normals(rng, 50)
    frames = contact_frames(normals)
    for R, n in zip(frames, normals):
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], n / np.linalg.norm(n), atol=1e-12)


def test_frames_follow_the_documented_construction_in_both_code_paths(rng):
    # small n is built contact by contact in Python, large n vectorized: both must be the rule
    # "helper axis = the object axis least aligned with z (first on ties), x ⊥ z in its plane"
    normals = np.vstack([random_normals(rng, 40), [[1, 1, 0], [0, 1, 1], [1, 1, 1], [-2, 2, 2]]])
    for rows in (_frame_rows_python(normals), _frame_rows_numpy(normals)):
        for (x, y, z), n in zip(rows, normals):
            zn = n / np.linalg.norm(n)
            k = int(np.argmin(np.abs(zn)))
            helper = np.eye(3)[k] - zn[k] * zn
            np.testing.assert_allclose(z, zn, atol=1e-12)
            np.testing.assert_allclose(x, helper / np.linalg.norm(helper), atol=1e-12)
            np.testing.assert_allclose(y, np.cross(z, x), atol=1e-12)
    np.testing.assert_allclose(_frame_rows_python(normals), _frame_rows_numpy(normals), atol=1e-14)


def test_cone_template_is_eq_2_and_read_only():
    s = cone_template(6, 0.5)
    theta = 2 * np.pi * np.arange(6) / 6
    np.testing.assert_allclose(s, np.c_[0.5 * np.cos(theta), 0.5 * np.sin(theta), np.ones(6)], atol=1e-15)
    np.testing.assert_allclose(cone_template(6, 0.5, "unit"), s / math.sqrt(1.25), atol=1e-15)
    with pytest.raises(ValueError):
        s[0, 0] = 1.0  # shared by every caller: must not be writable


def test_normal_scaling_edges_satisfy_eq_2(rng):
    normals = random_normals(rng, 20)
    mu, m = 0.7, 9
    v = friction_cone_edges(normals, mu, m)
    z = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    assert v.shape == (len(normals), m, 3)
    normal_part = np.einsum("nmk,nk->nm", v, z)
    np.testing.assert_allclose(normal_part, 1.0, atol=1e-12)  # s_ij · z_i = 1
    tangential = v - normal_part[:, :, None] * z[:, None, :]
    np.testing.assert_allclose(np.linalg.norm(tangential, axis=2), mu, atol=1e-12)  # on the cone: inscribed


def test_edges_are_equally_spaced_and_the_first_lies_along_x(rng):
    normals = random_normals(rng, 10)
    m = 6
    v = friction_cone_edges(normals, 0.4, m)
    frames = contact_frames(normals)
    for i, R in enumerate(frames):
        local = v[i] @ R  # edges in the contact frame
        np.testing.assert_allclose(local[0], [0.4, 0.0, 1.0], atol=1e-12)
        angles = np.arctan2(local[:, 1], local[:, 0])
        np.testing.assert_allclose(np.mod(np.diff(angles), 2 * np.pi), 2 * np.pi / m, atol=1e-12)


def test_unit_scaling_gives_unit_edges_along_the_same_directions(rng):
    normals = random_normals(rng, 10)
    mu = 1.3
    v_normal = friction_cone_edges(normals, mu, 8, "normal")
    v_unit = friction_cone_edges(normals, mu, 8, "unit")
    np.testing.assert_allclose(np.linalg.norm(v_unit, axis=2), 1.0, atol=1e-12)
    np.testing.assert_allclose(v_unit * math.sqrt(1 + mu * mu), v_normal, atol=1e-12)


def test_given_frames_are_used(rng):
    normals = rng.normal(size=(4, 3))
    frames = contact_frames(normals)
    spin = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90° about z
    spun = frames @ spin
    v = friction_cone_edges(normals, 0.5, 3, frames=spun)
    np.testing.assert_allclose(v[:, 0], spun[:, :, 0] * 0.5 + spun[:, :, 2], atol=1e-12)
    with pytest.raises(InputError):
        friction_cone_edges(normals, 0.5, 3, frames=spun[:, :, ::-1])


def test_primitive_wrenches_against_numpy_cross(rng):
    points = rng.normal(size=(5, 3))
    normals = rng.normal(size=(5, 3))
    center = np.array([0.1, -0.2, 0.3])
    radius = 2.5
    w = primitive_wrenches(points, normals, 0.6, 7, center=center, radius=radius)
    v = friction_cone_edges(normals, 0.6, 7)
    assert w.shape == (35, 6)
    for i in range(5):
        for j in range(7):
            row = w[i * 7 + j]
            np.testing.assert_allclose(row[:3], v[i, j], atol=1e-12)
            np.testing.assert_allclose(row[3:], np.cross(points[i] - center, v[i, j]) / radius, atol=1e-12)


def test_cross_matches_numpy(rng):
    a, b = rng.normal(size=(4, 1, 3)), rng.normal(size=(4, 6, 3))
    np.testing.assert_allclose(cross(a, b), np.cross(a, b), atol=1e-12)


def test_central_axis_of_a_screw(rng):
    # a force f along a line through p plus a couple h f along it: the axis is that line, pitch h
    f, p, h = rng.normal(size=3), rng.normal(size=3), 0.37
    axis = central_axis(np.r_[f, np.cross(p, f) + h * f])
    np.testing.assert_allclose(np.cross(axis.point - p, f), 0.0, atol=1e-12)  # on the line
    assert axis.point @ f == pytest.approx(0.0, abs=1e-12)  # the point closest to the origin
    np.testing.assert_allclose(axis.direction, f / np.linalg.norm(f), atol=1e-12)
    np.testing.assert_allclose(axis.pitch_torque, h * f, atol=1e-12)  # eq. 8
    assert axis.pitch == pytest.approx(h * np.linalg.norm(f))


def test_central_axis_of_a_pure_force_has_no_pitch():
    axis = central_axis([0.0, 0.0, 2.0, 0.0, -2.0, 0.0])  # f = 2 z at (1, 0, 0)
    np.testing.assert_allclose(axis.point, [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(axis.pitch_torque, 0.0, atol=1e-12)


def test_central_axis_rejects_a_pure_couple():
    with pytest.raises(InputError, match="zero force"):
        central_axis([0, 0, 0, 1, 0, 0])


@pytest.mark.parametrize(
    "points, normals, mu, edges, match",
    [
        ([[0, 0, 0]], [[0, 0, 1]], 0.0, 8, "mu"),
        ([[0, 0, 0]], [[0, 0, 1]], -1.0, 8, "mu"),
        ([[0, 0, 0]], [[0, 0, 1]], float("nan"), 8, "mu"),
        ([[0, 0, 0]], [[0, 0, 1]], 0.5, 2, "edges"),
        ([[0, 0, 0]], [[0, 0, 0]], 0.5, 8, "zero length"),
        ([[0, 0, float("nan")]], [[0, 0, 1]], 0.5, 8, "NaN"),
        ([[0, 0]], [[0, 0, 1]], 0.5, 8, "shape"),
        ([[0, 0, 0]], [[0, 0, 1], [0, 1, 0]], 0.5, 8, "shape"),
    ],
)
def test_bad_input_raises_input_error(points, normals, mu, edges, match):
    with pytest.raises(InputError, match=match):
        primitive_wrenches(points, normals, mu, edges)


def test_bad_scaling_and_radius():
    with pytest.raises(InputError, match="scaling"):
        primitive_wrenches([[0, 0, 0]], [[0, 0, 1]], 0.5, 8, scaling="huge")
    with pytest.raises(InputError, match="radius"):
        primitive_wrenches([[0, 0, 0]], [[0, 0, 1]], 0.5, 8, radius=0.0)
