"""The paper's FC test (Algorithm 1) and its baselines (drake_grasp.closure)."""

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from conftest import LIU_NORMALS, LIU_POINTS, tries
from drake_grasp.closure import (
    FORMS,
    ForceClosureLP,
    _positively_span,
    condition_16,
    exact_force_closure,
    force_closure,
    hull_force_closure,
    ray_shooting_force_closure,
)
from drake_grasp.contacts import contact_frames, friction_cone_edges, primitive_wrenches
from drake_grasp.errors import InputError, SolverError

# Liu's example, paper §3.2.1 (Table 1, grasp 1)


def random_grasp(rng, n=None, edges=(4, 8, 16)):
    """Points in [-1, 1]³, normals aimed near the centre plus noise (about half are FC)."""
    n = int(rng.integers(3, 9)) if n is None else n
    points = rng.uniform(-1.0, 1.0, size=(n, 3))
    normals = rng.normal(scale=0.3, size=3) - points
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals += rng.normal(scale=0.4, size=(n, 3))
    return points, normals, float(rng.uniform(0.1, 1.5)), int(rng.choice(edges))


def linprog_q(points, normals, mu, m, k, scaling="normal"):
    """Q_LP of (14)-(15) built independently and solved by HiGHS (inf when infeasible)."""
    n = len(points)
    v = friction_cone_edges(normals, mu, m, scaling)
    d = points - points[k]
    t = np.cross(d[:, None, :], v)
    A = np.vstack([v.reshape(-1, 3).T, t.reshape(-1, 3).T])
    z = normals[k] / np.linalg.norm(normals[k])
    f = np.ones(n * m)
    f[k * m:(k + 1) * m] = n
    res = linprog(f, A_eq=A, b_eq=np.r_[-z, 0, 0, 0], bounds=(0, None), method="highs")
    return res.fun if res.status == 0 else math.inf


# ----------------------------------------------------------------- the paper's examples


@pytest.mark.parametrize("m", [8, 12, 16, 20, 50])
def test_liu_example_not_fc_at_mu_03_and_fc_at_mu_05_by_all_tests(m):
    for mu, expected in [(0.3, False), (0.5, True)]:
        w = primitive_wrenches(LIU_POINTS, LIU_NORMALS, mu, m)
        assert force_closure(LIU_POINTS, LIU_NORMALS, mu, m).force_closure is expected
        assert hull_force_closure(w) is expected
        assert ray_shooting_force_closure(w) is expected
        assert ray_shooting_force_closure(w, solver="clp") is expected
        assert exact_force_closure(LIU_POINTS, LIU_NORMALS, mu) is expected


def test_liu_example_at_mu_03_fails_in_the_lp_not_in_condition_16():
    result = force_closure(LIU_POINTS, LIU_NORMALS, 0.3, 8)
    assert (result.condition_16, result.failed, result.q_lp) == (True, "lp_infeasible", math.inf)
    assert result.lp_status == "kInfeasibleConstraints"


def test_table_1_grasp_1_q_lp_is_reproduced_with_20_unit_edges():
    # Paper Table 1: Q_LP at reduction points c1..c4. Reproduced (to all 3 printed decimals)
    # by mu = 0.5, m = 20, unit-length edges, first edge along an object axis; Q_LP does
    # not depend on the torque radius. With s·z = 1 edges the values are sqrt(1.25) smaller.
    paper = [7.758, 12.443, 8.562, 3.109]
    for k, expected in enumerate(paper):
        unit = force_closure(LIU_POINTS, LIU_NORMALS, 0.5, 20, reduction_point=k, scaling="unit").q_lp
        normal = force_closure(LIU_POINTS, LIU_NORMALS, 0.5, 20, reduction_point=k).q_lp
        assert round(unit, 3) == expected
        assert unit == pytest.approx(normal * math.sqrt(1.25), rel=1e-6)
    assert np.mean(paper) == pytest.approx(7.968, abs=5e-4)  # the table's "Average" column


# ----------------------------------------------------------------- structure of the test


def test_fewer_than_three_contacts_are_never_fc():
    points = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    normals = -points
    result = force_closure(points, normals, 1.0, 8)
    assert (result.force_closure, result.failed, result.q_lp) == (False, "too_few_contacts", math.inf)
    # the hull test agrees: two hard fingers cannot resist a torque about their common line
    assert not hull_force_closure(primitive_wrenches(points, normals, 1.0, 8))


def test_collinear_contacts_fail_condition_16():
    points = np.array([[x, 0.0, 0.0] for x in (-1.0, -0.3, 0.4, 1.0)])
    normals = np.array([[1, 0, 0], [0, 1, 0], [0, -1, 1], [-1, 0, 0]], dtype=float)
    result = force_closure(points, normals, 1.0, 8)
    assert (result.force_closure, result.condition_16, result.failed) == (False, False, "condition_16")
    assert not hull_force_closure(primitive_wrenches(points, normals, 1.0, 8))


def test_positively_span_matches_qhull_in_3d():
    rng = np.random.default_rng(3)
    for _ in range(300):
        t = rng.normal(size=(int(rng.integers(4, 15)), 3)) + rng.normal(size=3) * rng.uniform(0, 3)
        hull = ConvexHull(t)
        inside = bool(np.all(hull.equations[:, -1] < -1e-9))
        assert _positively_span(t, 1e-9) is inside


def test_condition_16_pruning_keeps_the_answer():
    # > 60 torques (n >= 5 here) triggers the per-contact sector pruning; compare with the unpruned check
    rng = np.random.default_rng(4)
    for _ in range(200):
        points, normals, mu, _ = random_grasp(rng)
        m = 16
        v = friction_cone_edges(normals, mu, m)
        d = points - points[0]
        t = np.cross(d[:, None, :], v)[1:]
        assert condition_16(t, d[1:]) is _positively_span(t.reshape(-1, 3), 1e-9)


def test_condition_16_in_the_program_matches_all_pairs():
    # ForceClosureLP tests (16) with one candidate plane per contact instead of all its pairs
    rng = np.random.default_rng(14)
    seen = {True: 0, False: 0}
    for _ in range(300):
        points, normals, mu, _ = random_grasp(rng, n=int(rng.integers(3, 6)))
        m = int(rng.choice([3, 4, 8]))
        k = int(rng.integers(len(points)))
        v = friction_cone_edges(normals, mu, m)
        t = np.cross((points - points[k])[:, None, :], v)
        expected = _positively_span(np.delete(t, k, axis=0).reshape(-1, 3), 1e-9)
        result = ForceClosureLP(len(points), m).solve(points, normals, mu, reduction_point=k)
        assert result.condition_16 is expected
        seen[expected] += 1
    assert min(seen.values()) > 30


def test_condition_16_by_sectors_matches_all_pairs_on_every_path():
    # ForceClosureLP reads each contact's torques as a filled plane or a pointed sector
    # (closure._structured_16) and falls back to all pairs on degenerate sectors: make all happen
    import drake_grasp.closure as closure

    rng = np.random.default_rng(15)
    paths = {True: 0, False: 0, None: 0}
    structured = closure._structured_16

    def counting(*args):
        verdict = structured(*args)
        paths[verdict] += 1
        return verdict

    closure._structured_16 = counting
    try:
        for trial in range(800):
            points, normals, mu, _ = random_grasp(rng, n=int(rng.integers(3, 8)))
            m = int(rng.choice([3, 4, 5, 8, 16]))
            if trial % 4 == 0:  # a normal along an arm (a sector on the cone's boundary), or two contacts at one point
                i, j = rng.choice(len(points), 2, replace=False)
                if rng.uniform() < 0.5:
                    normals[i] = points[i] - points[j]
                else:
                    points[i] = points[j]
            k = int(rng.integers(len(points)))
            t = np.cross((points - points[k])[:, None, :], friction_cone_edges(normals, mu, m))
            expected = _positively_span(np.delete(t, k, axis=0).reshape(-1, 3), 1e-9)
            result = ForceClosureLP(len(points), m).solve(points, normals, mu, reduction_point=k)
            assert result.condition_16 is expected
    finally:
        closure._structured_16 = structured
    assert min(paths.values()) > 20


def test_condition_16_shortcut_margins_change_no_verdict():
    # _structured_16 first compares each candidate plane with the margin at an upper bound of the
    # torque scale (lp._bound); with an infinite bound every plane takes the exact margin instead
    import drake_grasp.closure as closure

    rng = np.random.default_rng(16)
    structured = closure._structured_16
    exact_calls = []

    def exact(W_flat, skew, plan, tol, bound):
        exact_calls.append(1)
        return structured(W_flat, skew, plan, tol, math.inf)

    verdicts = {True: 0, False: 0}
    for trial in range(400):
        points, normals, mu, _ = random_grasp(rng, n=int(rng.integers(3, 7)))
        m = int(rng.choice([3, 4, 8, 16]))
        scaling = "unit" if trial % 3 == 0 else "normal"
        k = int(rng.integers(len(points)))
        lp = ForceClosureLP(len(points), m)
        fast = lp.solve(points, normals, mu, reduction_point=k, scaling=scaling).condition_16
        torques = lp._W[np.arange(len(points)) != k, :, 3:]
        assert np.abs(torques).max() <= lp._bound  # the bound the shortcut relies on
        closure._structured_16 = exact
        try:
            slow = lp.solve(points, normals, mu, reduction_point=k, scaling=scaling).condition_16
        finally:
            closure._structured_16 = structured
        assert fast is slow
        verdicts[fast] += 1
    assert min(verdicts.values()) > 50 and len(exact_calls) == 400


def test_condition_16_pruning_on_a_many_contact_grasp():
    # the glass grasp (18 contacts, mu = 1): most contacts' torques fill their whole plane
    from drake_grasp.paths import EXAMPLES_DIR
    import json

    data = json.loads((EXAMPLES_DIR / "glass_18_contacts.json").read_text())
    points, normals = np.array(data["points"]), np.array(data["normals"])
    v = friction_cone_edges(normals, 0.3, 8)
    for k in range(len(points)):
        d = points - points[k]
        t = np.cross(d[:, None, :], v)
        others = np.r_[0:k, k + 1:len(points)]
        assert condition_16(t[others], d[others]) is _positively_span(t[others].reshape(-1, 3), 1e-9)
    # the program: sectors at m = 8; at m = 24 pointed sectors are too many for one candidate matrix
    for m, mu, ks in ((8, 0.3, (0, 7, 17)), (8, 0.05, (0, 7, 17)), (24, 0.05, (7,))):
        v = friction_cone_edges(normals, mu, m)
        lp = ForceClosureLP(len(points), m)
        assert (lp._plan(0).extreme_pairs is None) is (m == 24)
        for k in ks:
            t = np.cross((points - points[k])[:, None, :], v)
            expected = _positively_span(np.delete(t, k, axis=0).reshape(-1, 3), 1e-9)
            assert lp.solve(points, normals, mu, reduction_point=k).condition_16 is expected


def test_result_fields_and_solvers():
    for solver in ("clarabel", "clp"):
        result = force_closure(LIU_POINTS, LIU_NORMALS, 0.5, 8, solver=solver)
        assert result.force_closure and result.condition_16 and result.failed is None
        assert result.solver == solver and result.lp_status == "kSolutionFound" and result.time_s > 0
        f = np.r_[np.full(8, 4.0), np.ones(24)]
        assert f @ result.x == pytest.approx(result.q_lp, rel=1e-6)
        assert np.all(result.x >= -1e-8)


def test_dual_multipliers_are_an_optimal_primal_solution():
    # the dual form reads x* from the multipliers of Aᵀy <= f: check it against (14)-(15) directly
    rng = np.random.default_rng(12)
    done = 0
    for _ in tries(lambda: done < 15):
        points, normals, mu, m = random_grasp(rng)
        k = int(rng.integers(len(points)))
        for solver in ("clarabel", "clp"):
            result = force_closure(points, normals, mu, m, reduction_point=k, solver=solver, form="dual")
            if not result.force_closure:
                break
            n = len(points)
            v = friction_cone_edges(normals, mu, m)
            t = np.cross((points - points[k])[:, None, :], v)
            A = np.vstack([v.reshape(-1, 3).T, t.reshape(-1, 3).T])
            z = normals[k] / np.linalg.norm(normals[k])
            np.testing.assert_allclose(A @ result.x, np.r_[-z, 0, 0, 0], atol=1e-6)
            assert np.all(result.x >= -1e-8)
            f = np.ones(n * m)
            f[k * m:(k + 1) * m] = n
            assert f @ result.x == pytest.approx(result.q_lp, rel=1e-6)
        else:
            done += 1


def test_forms_and_clarabel_settings_agree():
    # dual vs primal program, tuned vs stock Clarabel settings: same verdict, same Q_LP
    stock = {"iterative_refinement_enable": True, "equilibrate_enable": True}
    rng = np.random.default_rng(13)
    for _ in range(150):
        points, normals, mu, m = random_grasp(rng)
        n = len(points)
        results = [ForceClosureLP(n, m, solver, options, form=form).solve(points, normals, mu)
                   for solver, options, form in [("clarabel", None, "dual"), ("clarabel", stock, "dual"),
                                                 ("clarabel", None, "primal"), ("clarabel", stock, "primal"),
                                                 ("clp", None, "dual"), ("clp", None, "primal")]]
        assert len({(r.force_closure, r.failed, r.lp_status) for r in results}) == 1
        if results[0].force_closure:
            for r in results[1:]:
                assert r.q_lp == pytest.approx(results[0].q_lp, rel=1e-6)


def test_solver_options_are_passed():
    fast = ForceClosureLP(4, 8, solver_options={"iterative_refinement_enable": False})
    assert fast.solve(LIU_POINTS, LIU_NORMALS, 0.5).q_lp == pytest.approx(linprog_q(LIU_POINTS, LIU_NORMALS, 0.5, 8, 0),
                                                                         rel=1e-6)
    with pytest.raises(InputError, match="bad solver_options.*no_such_option"):
        ForceClosureLP(4, 8, solver_options={"no_such_option": 1})  # at construction, not mid-solve
    with pytest.raises(SolverError, match="kIterationLimit"):  # the program's own options reach Clarabel
        ForceClosureLP(4, 8, solver_options={"max_iter": 1}).solve(LIU_POINTS, LIU_NORMALS, 0.5)


def test_program_is_reused_and_reduction_point_switches():
    lp = ForceClosureLP(4, 12)
    prog = lp.prog
    values = [lp.solve(LIU_POINTS, LIU_NORMALS, 0.5, reduction_point=k).q_lp for k in (0, 1, 0)]
    assert lp.prog is prog
    assert values[0] == values[2] != values[1]
    with pytest.raises(InputError, match="reduction_point"):
        lp.solve(LIU_POINTS, LIU_NORMALS, 0.5, reduction_point=4)
    with pytest.raises(InputError, match="n=4"):
        lp.solve(LIU_POINTS[:3], LIU_NORMALS[:3], 0.5)
    with pytest.raises(InputError, match="solver"):
        ForceClosureLP(4, 8, solver="gurobi-ish")
    with pytest.raises(InputError, match="form"):
        ForceClosureLP(4, 8, form="both")


# ----------------------------------------------------------------- independent checks


def test_q_lp_matches_scipy_linprog():
    rng = np.random.default_rng(11)
    checked = 0
    for _ in tries(lambda: checked < 40):
        points, normals, mu, m = random_grasp(rng)
        k = int(rng.integers(len(points)))
        ref = linprog_q(points, normals, mu, m, k)
        for solver, form in itertools.product(("clarabel", "clp"), FORMS):
            result = force_closure(points, normals, mu, m, reduction_point=k, solver=solver, form=form)
            if math.isinf(ref):
                assert not result.force_closure
            else:
                assert result.q_lp == pytest.approx(ref, rel=1e-6)
        checked += not math.isinf(ref)


def test_q_lp_independent_of_torque_radius():
    for radius in (0.01, 1.0, 37.0):
        result = force_closure(LIU_POINTS, LIU_NORMALS, 0.5, 8, radius=radius)
        assert result.q_lp == pytest.approx(linprog_q(LIU_POINTS, LIU_NORMALS, 0.5, 8, 0), rel=1e-6)


def test_q_lp_invariant_under_rigid_motion():
    rng = np.random.default_rng(5)
    done = 0
    for _ in tries(lambda: done < 10):
        points, normals, mu, m = random_grasp(rng)
        base = force_closure(points, normals, mu, m)
        if not base.force_closure:
            continue
        R = Rotation.random(random_state=rng).as_matrix()
        p = rng.normal(size=3) * 5
        frames = R @ contact_frames(normals)  # the contact frames move with the grasp
        moved = force_closure(points @ R.T + p, normals @ R.T, mu, m, frames=frames)
        assert moved.q_lp == pytest.approx(base.q_lp, rel=1e-6)
        # a pure translation keeps the default frames, hence Q_LP
        shifted = force_closure(points + p, normals, mu, m)
        assert shifted.q_lp == pytest.approx(base.q_lp, rel=1e-6)
        done += 1


def test_q_lp_unchanged_by_permuting_contacts_2_to_n():
    rng = np.random.default_rng(6)
    done = 0
    for _ in tries(lambda: done < 10):
        points, normals, mu, m = random_grasp(rng, n=6)
        base = force_closure(points, normals, mu, m)
        if not base.force_closure:
            continue
        order = np.r_[0, 1 + rng.permutation(5)]
        permuted = force_closure(points[order], normals[order], mu, m)
        assert permuted.q_lp == pytest.approx(base.q_lp, rel=1e-6)
        done += 1


def test_fc_is_monotone_in_mu():
    rng = np.random.default_rng(8)
    for _ in range(40):
        points, normals, _, m = random_grasp(rng)
        flags = [force_closure(points, normals, mu, m).force_closure for mu in np.linspace(0.05, 2.0, 12)]
        assert flags == sorted(flags)  # False ... False True ... True


def test_random_grasps_agree_with_hull_and_ray_shooting():
    # a seeded subset for CI at m = 4 and 8; benchmarks/fc_agreement.py runs 10,000 with m up
    # to 16 (results/fc_agreement.md), whose qhull calls would take 90 % of this test's time
    rng = np.random.default_rng(0)
    counts = {True: 0, False: 0}
    for _ in range(1200):
        points, normals, mu, m = random_grasp(rng, edges=(4, 8))
        paper = force_closure(points, normals, mu, m).force_closure
        w = primitive_wrenches(points, normals, mu, m)
        assert paper is hull_force_closure(w) is ray_shooting_force_closure(w)
        counts[paper] += 1
    assert min(counts.values()) > 300  # both outcomes well represented


def test_linearized_fc_implies_exact_fc_and_they_converge():
    rng = np.random.default_rng(9)
    grasps = [random_grasp(rng) for _ in range(120)]
    exact = [exact_force_closure(p, n, mu) for p, n, mu, _ in grasps]
    missed = {}
    for m in (4, 8, 16, 64):
        linear = [force_closure(p, n, mu, m).force_closure for p, n, mu, _ in grasps]
        assert all(e for e, lin in zip(exact, linear) if lin)  # inscribed cones: lin FC => exact FC
        missed[m] = sum(e and not lin for e, lin in zip(exact, linear))
    assert missed[4] >= missed[8] >= missed[16] >= missed[64]  # m | 2m: the cones are nested
    assert missed[4] > 0 and missed[64] <= 1


def test_ray_shooting_rejects_rank_deficient_wrenches():
    # wrenches spanning only 5 of the 6 dimensions can never be FC
    w = np.vstack([np.eye(6)[:5], -np.eye(6)[:5]])
    assert not ray_shooting_force_closure(w)
    assert not hull_force_closure(w)


@pytest.mark.parametrize("kwargs, needle", [
    ({"edges": None}, "edges"),
    ({"edges": 1000}, "[3, 64]"),
    ({"mu": None}, "mu"),
    ({"mu": 1e9}, "(0, 10]"),
    ({"points": [["a", "b", "c"]] * 4}, "points must be numbers"),
    ({"normals": "up"}, "normals"),
])
def test_bad_api_arguments_are_input_errors(kwargs, needle):
    args = {"points": LIU_POINTS, "normals": LIU_NORMALS, "mu": 0.5, "edges": 8, **kwargs}
    with pytest.raises(InputError) as err:
        force_closure(args.pop("points"), args.pop("normals"), args.pop("mu"), args.pop("edges"))
    assert needle in str(err.value) and "\n" not in str(err.value)


# The compiled preparation (closure_kernels) against the numpy code it replaced, to the bit


def _bit_test_sets(rng, count, n_range, m_range=(4, 17)):
    """Random contact sets with the awkward cases mixed in: rounded coordinates (equal
    components, zeros, axis-aligned normals), repeated points (vanishing arms), large mu."""
    for trial in range(count):
        n, m = int(rng.integers(*n_range)), int(rng.integers(*m_range))
        points, normals, mu, _ = random_grasp(rng, n)
        mu *= float(rng.choice([0.3, 1.0, 3.0, 10.0]))
        if trial % 4 == 1:
            points, normals = np.round(points, 1), np.round(normals, 0) + 0.0
            normals[np.all(normals == 0.0, axis=1)] = [0.0, 0.0, -1.0]
        if trial % 7 == 3:
            points[int(rng.integers(1, n))] = points[0]
        yield points, normals, min(mu, 10.0), m, int(rng.integers(0, n))


def test_compiled_fill_is_bit_identical_to_numpy():
    from drake_grasp.closure_kernels import FILL_MAX

    rng, lps, compiled = np.random.default_rng(20261215), {}, 0
    for points, normals, mu, m, k in _bit_test_sets(rng, 3000, (3, FILL_MAX + 1)):
        n = len(points)
        lp = lps.get((n, m)) or lps.setdefault((n, m), ForceClosureLP(n, m))
        F, skew = (a.copy() for a in lp._fill(points, normals, mu, k, "normal", None))
        W = lp._W.copy()
        F_ref, skew_ref = lp._fill_numpy(points, normals, k, None)
        assert W.tobytes() == lp._W.tobytes()
        assert F.tobytes() == F_ref.tobytes() and skew.tobytes() == skew_ref.tobytes()
        compiled += 1
    assert compiled == 3000


def test_compiled_sector_test_decides_as_numpy_on_every_branch():
    from closure_reference import structured_16_numpy
    from drake_grasp.closure import TOL16, _structured_16
    from drake_grasp.closure_kernels import structured_16

    rng, lps, branches = np.random.default_rng(7), {}, {}
    for points, normals, mu, m, k in _bit_test_sets(rng, 4000, (3, 19)):
        n = len(points)
        lp = lps.get((n, m)) or lps.setdefault((n, m), ForceClosureLP(n, m))
        _, skew = lp._fill(points, normals, mu, k, "normal", None)
        plan = lp._plan(k)
        code, r, side, scale = structured_16(lp._W, skew, plan.others, plan.arms, TOL16, 3.0 * TOL16 * lp._bound ** 3,
                                             plan.extreme_pairs is not None)
        if code == 2:  # the one plane's side and the torques' scale, as numpy computed them
            T = lp._W_flat[plan.torques].reshape(-1, 3)
            p = (T @ skew[plan.arms[plan.others[r]]]).tolist()
            assert (side, scale) == (min(max(p), -min(p)), float(np.abs(T).max()))
            assert np.float64(side).tobytes() == np.float64(min(max(p), -min(p))).tobytes()
        verdict = _structured_16(lp._W_flat, skew, plan, TOL16, lp._bound)
        assert verdict is structured_16_numpy(lp._W_flat, skew, plan, TOL16, lp._bound)
        branches[code, verdict] = branches.get((code, verdict), 0) + 1
    # every path was taken: degenerate (-1), the fill-plane test (2) both ways, pointed sectors both ways
    assert {(-1, None), (2, True), (2, False), (1, True), (0, False)} <= set(branches), branches


@pytest.mark.parametrize("form", FORMS)
def test_solve_gives_the_numpy_path_results_exactly(form):
    from closure_reference import structured_16_numpy
    from drake_grasp.closure import TOL16

    rng, lps, seen = np.random.default_rng(11 if form == "dual" else 12), {}, set()
    for points, normals, mu, m, k in _bit_test_sets(rng, 1500, (3, 19)):
        n = len(points)
        lp = lps.get((n, m)) or lps.setdefault((n, m), ForceClosureLP(n, m, form=form))
        got = lp.solve(points, normals, mu, reduction_point=k)
        F, skew = lp._fill_numpy(points, normals, k, None)  # the reference, in numpy, into the same program
        ok = structured_16_numpy(lp._W_flat, skew, lp._plan(k), TOL16, lp._bound)
        if ok is None:
            ok = lp._condition_16(k, skew)  # the all-pairs fallback, unchanged numpy
        if not ok:
            assert (got.force_closure, got.failed, got.q_lp) == (False, "condition_16", math.inf)
            seen.add("condition_16")
            continue
        want = lp._run_lp(k, F[k, 2], 0.0)
        assert (got.force_closure, got.failed, got.lp_status) == (want.force_closure, want.failed, want.lp_status)
        assert got.q_lp == want.q_lp or (math.isnan(got.q_lp) and math.isnan(want.q_lp))
        assert (got.x is None) == (want.x is None)
        if got.x is not None:
            assert got.x.tobytes() == want.x.tobytes()
        seen.add(got.failed or "fc")
    assert seen == {"fc", "condition_16", "lp_infeasible"}


def test_openblas_length_3_products_are_the_kernels_fma_chains():
    """The assumption behind the bit identity: every numpy product the kernels replace."""
    from drake_grasp.closure_kernels import _dot3, _gemv3

    rng = np.random.default_rng(3)
    for _ in range(60):
        p, q = (int(x) for x in rng.integers(2, 40, size=2))
        A, B = rng.normal(size=(p, 3)) * 10.0 ** rng.integers(-3, 3), rng.normal(size=(q, 3))
        A[rng.random(A.shape) < 0.2] = 0.0
        A[rng.random(A.shape) < 0.2] *= -0.0
        chain = np.array([[_dot3(*a, *b) for b in B] for a in A])
        assert (A @ B.T).tobytes() == chain.tobytes()  # gemm, B transposed (U @ E.T, U @ T.T)
        assert (A @ np.ascontiguousarray(B.T)).tobytes() == chain.tobytes()  # gemm
        assert (A @ B[0]).tobytes() == np.array([_gemv3(*a, *B[0]) for a in A]).tobytes()  # gemv (T @ u)
        C = np.resize(B, A.shape)
        assert np.vecdot(A, C).tobytes() == np.array([_dot3(*a, *c) for a, c in zip(A, C)]).tobytes()
        K = rng.normal(size=(q, 3, 3))
        batched = np.array([[[_dot3(*a, *K[i][:, c]) for c in range(3)] for a in A] for i in range(q)])
        assert np.matmul(A, K).tobytes() == batched.tobytes()  # np.matmul(E, K(E)), the fill's products
