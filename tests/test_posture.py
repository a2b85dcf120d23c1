"""The starting posture x_sp (eq. 17-21): geometry of the palm frame, bounds, clearance."""

import numpy as np
import pytest

from drake_grasp.errors import InputError
from drake_grasp.posture import (APPROACH_MARGIN, PERIODIC, StartingPosture, approach_radius,
                                 palm_pose, palm_position, periodic, posture_bounds, split_x_sp,
                                 target_point)

R_OBJ = 0.12
HAND_CLEARANCE = 0.2  # [m] a hand's reach (the hands' own: tests/test_hand_model.py)
RHO_H = approach_radius(R_OBJ, HAND_CLEARANCE)


def random_postures(n, seed=0, radius=R_OBJ):
    rng = np.random.default_rng(seed)
    lower, upper = posture_bounds(radius)
    return rng.uniform(lower, upper, size=(n, 7))


def test_bounds_are_eq_21():
    lower, upper = posture_bounds(0.3)
    np.testing.assert_array_equal(lower, np.zeros(7))
    np.testing.assert_allclose(upper, [2 * np.pi, np.pi, np.pi, 2 * np.pi, 2 * np.pi, np.pi, 0.3])
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(InputError):
            posture_bounds(bad)


def test_palm_origin_on_sphere_and_z_axis_aims_at_target():
    for x in random_postures(200):
        X_OH = palm_pose(x, RHO_H)
        o_h, z_h = X_OH[:3, 3], X_OH[:3, 2]
        assert np.linalg.norm(o_h) == pytest.approx(RHO_H, rel=1e-12)
        # eq. 17 written out independently
        t1, t2 = x[0], x[1]
        np.testing.assert_allclose(o_h, RHO_H * np.array(
            [np.sin(t2) * np.cos(t1), np.sin(t2) * np.sin(t1), np.cos(t2)]), atol=1e-12)
        # o_s lies on the ray from o_h along +z_h (eq. 19)
        o_s = target_point(x)
        d = o_s - o_h
        np.testing.assert_allclose(np.cross(z_h, d), 0.0, atol=1e-12)
        assert z_h @ d > 0.0
        assert np.linalg.norm(o_s) == pytest.approx(x[6], abs=1e-12)


def test_pose_is_a_proper_rigid_transform():
    for x in random_postures(200, seed=1):
        X_OH = palm_pose(x, RHO_H)
        R = X_OH[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_array_equal(X_OH[3], [0.0, 0.0, 0.0, 1.0])


def test_theta4_rolls_the_palm_about_z_h():
    for x in random_postures(50, seed=2):
        for angle in (0.3, 1.7, 4.0):
            x0, xa = x.copy(), x.copy()
            x0[3], xa[3] = 0.0, angle
            R0, Ra = palm_pose(x0, RHO_H)[:3, :3], palm_pose(xa, RHO_H)[:3, :3]
            np.testing.assert_allclose(Ra[:, 2], R0[:, 2], atol=1e-12)  # z_h unchanged
            c, s = np.cos(angle), np.sin(angle)
            Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            np.testing.assert_allclose(Ra, R0 @ Rz, atol=1e-12)
            # right-handed about z_h: x_h(0) × x_h(a) = sin(a) z_h
            np.testing.assert_allclose(np.cross(R0[:, 0], Ra[:, 0]), s * R0[:, 2], atol=1e-12)


def test_periodic_coordinates_have_period_two_pi():
    for x in random_postures(30, seed=3):
        X = palm_pose(x, RHO_H)
        for i in np.flatnonzero(PERIODIC):
            shifted = x.copy()
            shifted[i] += 2 * np.pi
            np.testing.assert_allclose(palm_pose(shifted, RHO_H), X, atol=1e-12)
    np.testing.assert_array_equal(np.flatnonzero(PERIODIC), [0, 3, 4])  # θ1, θ4, q1


@pytest.mark.parametrize("theta2", [0.0, np.pi])
def test_well_defined_when_z_h_is_parallel_to_z_o(theta2):
    # palm at a pole aiming at the centre: z_h = ∓z_o, the case a z_o reference would break
    for theta1 in np.linspace(0.0, 2 * np.pi, 7):
        x = np.array([theta1, theta2, 0.5, 0.0, 0.0, 0.0, 0.0])
        X_OH = palm_pose(x, RHO_H)
        assert np.all(np.isfinite(X_OH))
        np.testing.assert_allclose(X_OH[:3, 2], [0.0, 0.0, -np.cos(theta2)], atol=1e-12)
        np.testing.assert_allclose(X_OH[:3, 0], [-np.sin(theta1), np.cos(theta1), 0.0],
                                   atol=1e-12)


def test_aiming_at_the_centre_gives_the_spherical_frame():
    x = np.array([0.8, 1.1, 0.0, 0.0, 2.0, 1.0, 0.0])  # ρs = 0: o_s = o
    X_OH = palm_pose(x, RHO_H)
    np.testing.assert_allclose(X_OH[:3, 2], -palm_position(x, RHO_H) / RHO_H, atol=1e-12)
    np.testing.assert_allclose(X_OH[:3, 0], [-np.sin(0.8), np.cos(0.8), 0.0], atol=1e-12)


def test_open_hand_starts_outside_the_bounding_sphere():
    assert approach_radius(R_OBJ, HAND_CLEARANCE) == pytest.approx(R_OBJ + HAND_CLEARANCE + APPROACH_MARGIN)
    rng = np.random.default_rng(4)
    for x in random_postures(100, seed=5):
        X_OH = palm_pose(x, RHO_H)
        # points of a ball of radius HAND_CLEARANCE about the palm origin
        u = rng.normal(size=(50, 3))
        u *= (HAND_CLEARANCE * rng.uniform(size=(50, 1)) ** (1 / 3)) / np.linalg.norm(
            u, axis=1, keepdims=True)
        p = X_OH[:3, 3] + u
        assert np.linalg.norm(p, axis=1).min() >= R_OBJ + APPROACH_MARGIN - 1e-12
    with pytest.raises(InputError):
        approach_radius(-0.1, HAND_CLEARANCE)


def test_input_errors():
    x = random_postures(1)[0]
    with pytest.raises(InputError, match="rho_h"):
        palm_pose(x, x[6] * 0.5)
    with pytest.raises(InputError, match="shape"):
        palm_pose(x[:5], RHO_H)
    bad = x.copy()
    bad[2] = np.nan
    with pytest.raises(InputError, match="finite"):
        palm_pose(bad, RHO_H)


def test_starting_posture_round_trip():
    x = random_postures(1, seed=6)[0]
    sp = StartingPosture.from_array(x)
    np.testing.assert_array_equal(sp.as_array(), x)
    assert sp.spread == x[2] and sp.rho_s == x[6]


@pytest.mark.parametrize("k", [0, 1, 3])
def test_any_number_of_preshape_values(k):
    """x_sp = [θ1 θ2 s_1..s_k θ4 q1 q2 ρs]: the pose ignores the preshape values, which sit
    between θ2 and θ4; k = 1 is the paper's vector."""
    rng = np.random.default_rng(7)
    lower, upper = posture_bounds(R_OBJ, np.full(k, -0.5), np.full(k, 0.5))
    assert lower.shape == upper.shape == (6 + k,)
    np.testing.assert_array_equal(periodic(k), np.r_[True, False, np.zeros(k, bool), True, True, False, False])
    for _ in range(20):
        x = rng.uniform(lower, upper)
        pose, pre = split_x_sp(x)
        np.testing.assert_array_equal(pre, x[2:2 + k])
        barrett = np.r_[pose[:2], 0.3, pose[2:]]  # the same pose with one (other) preshape value
        np.testing.assert_allclose(palm_pose(x, RHO_H), palm_pose(barrett, RHO_H), atol=1e-15)
    np.testing.assert_array_equal(periodic(1), PERIODIC)
