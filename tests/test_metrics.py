"""The Ferrari–Canny radius r_ball (drake_grasp.metrics)."""

import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import LIU_NORMALS, LIU_POINTS
from drake_grasp.contacts import contact_frames, primitive_wrenches
from drake_grasp.errors import InputError
from drake_grasp.metrics import r_ball



def test_cross_polytope_inradius():
    # conv(±e_i) in 6-D: facets x·(±1, ..., ±1)/√6 = 1/√6
    w = np.vstack([np.eye(6), -np.eye(6)])
    assert r_ball(w) == pytest.approx(1 / math.sqrt(6), rel=1e-7)
    assert r_ball(w, qhull_options="Qt") == pytest.approx(1 / math.sqrt(6), rel=1e-9)


def test_hypercube_inradius_and_scaling():
    cube = np.array(list(itertools.product([-1.0, 1.0], repeat=6)))
    assert r_ball(cube) == pytest.approx(1.0, rel=1e-7)
    assert r_ball(0.25 * cube) == pytest.approx(0.25, rel=1e-7)
    assert r_ball(cube + [0.4, 0, 0, 0, 0, 0]) == pytest.approx(0.6, rel=1e-7)  # nearest facet moved


def test_origin_outside_or_on_the_boundary_gives_zero():
    cube = np.array(list(itertools.product([-1.0, 1.0], repeat=6)))
    assert r_ball(cube + [3, 0, 0, 0, 0, 0]) == 0.0
    assert r_ball(cube + [1, 0, 0, 0, 0, 0]) == 0.0  # origin on a facet: not strictly inside
    assert r_ball(np.vstack([np.eye(6)[:5], -np.eye(6)[:5]])) == 0.0  # flat: only 5-D
    assert r_ball(np.eye(6)) == 0.0  # too few points


def test_table_1_grasp_1_r_ball():
    # Paper Table 1: r_ball = 0.063 for Liu's grasp at mu = 0.5. Reproduced with m = 20
    # s·z = 1 edges, torques about the coordinate origin divided by r = max |c_i| = 2.332
    # (the largest radius from the wrench-space origin, as §4.3 describes). Only two digits
    # are printed, so other conventions also round to 0.063 (see benchmarks/results/fc_test.md).
    r = np.linalg.norm(LIU_POINTS, axis=1).max()
    assert r == pytest.approx(math.hypot(1.2, 2.0))
    w = primitive_wrenches(LIU_POINTS, LIU_NORMALS, 0.5, 20, radius=r)
    assert round(r_ball(w), 3) == 0.063
    # not FC at mu = 0.3
    assert r_ball(primitive_wrenches(LIU_POINTS, LIU_NORMALS, 0.3, 20, radius=r)) == 0.0


def test_r_ball_invariant_under_rigid_motion():
    rng = np.random.default_rng(2)
    R = Rotation.random(random_state=rng).as_matrix()
    p = rng.normal(size=3)
    center = LIU_POINTS.mean(axis=0)
    base = r_ball(primitive_wrenches(LIU_POINTS, LIU_NORMALS, 0.5, 8, center=center, radius=2.0))
    moved = r_ball(primitive_wrenches(LIU_POINTS @ R.T + p, LIU_NORMALS @ R.T, 0.5, 8, center=center @ R.T + p,
                                      radius=2.0, frames=R @ contact_frames(LIU_NORMALS)))
    assert base > 0.01
    assert moved == pytest.approx(base, rel=1e-6)


def test_qj_agrees_with_the_default_options_on_a_generic_set():
    rng = np.random.default_rng(1)
    w = rng.normal(size=(40, 6))
    assert r_ball(w) == pytest.approx(r_ball(w, qhull_options="Qx"), rel=1e-6)


def test_bad_wrenches_raise():
    with pytest.raises(InputError):
        r_ball(np.zeros((10, 5)))
    with pytest.raises(InputError):
        r_ball(np.full((10, 6), np.nan))
