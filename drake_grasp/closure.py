"""Force-closure tests: the paper's LP (Algorithm 1), Liu's ray shooting, the hull test, the exact SOCP.

**The paper's test** (§4.3, Algorithm 1). With a reduction contact k (the paper's c_1),
``d_i = (p_i - p_k) / r`` and ``t_ij = d_i × v_ij``:

1. n < 3: not FC (two hard fingers cannot resist a torque about the line through them).
2. Condition (16), "c_1 ∈ H(t_ij)": read as *the origin of torque space lies strictly inside
   the convex hull of the torques t_ij about p_k*, i.e. the t_ij positively span R³. Whether
   the hull includes contact k's torques (all zero, since d_k = 0) does not matter for a
   strict test: 0 ∈ int conv(T ∪ {0}) ⇔ 0 ∈ int conv(T) ⇔ cone(T) = R³. We exclude them.
   The check is exact and qhull-free: cone(T) ≠ R³ iff some plane through 0 has every t on
   one side, and if one exists then one exists that contains two of the t (an extreme ray
   of {u : T u <= 0} is t_a × t_b); so we try u = ±t_a × t_b over pairs. The program first
   reads each contact's torques as the cone seen along d_i (:func:`_structured_16`): from
   the sides of d_i on the cone's faces, they either fill the plane ⊥ d_i (then (16) is one
   plane test, u = d_i) or span a pointed sector, replaced by its two bounding torques
   (then only pairs of those are candidates); a degenerate sector (a half plane, a
   vanishing arm) falls back to the pairs of all torques. "Strictly": a candidate plane with
   ``max_k u·t_k <= tol16 · scale · |u|`` fails it, scale = the largest torque component
   |t_kc| and tol16 = 1e-9 (pairs with |t_a × t_b| <= 1e-12 scale² are skipped as parallel).
3. The LP (14)-(15): ``min fᵀx  s.t.  A x = [-z_k; 0], x >= 0`` with ``A = [v_ij; t_ij]``,
   weights ``f = n`` on contact k's coefficients and 1 elsewhere. Infeasible → not FC,
   Q_LP = +inf; otherwise FC and Q_LP = fᵀx*. By default its dual ``max bᵀy  s.t.  Aᵀy <= f``
   is solved (6 variables instead of n·m: the same optimum by LP duality, a cheaper solve,
   and the same verdicts as the primal on 10,000 random grasps and on every FC test of real
   searches, ``benchmarks/results/fc_test.md``); the primal as the paper writes it is
   ``form="primal"`` (:class:`ForceClosureLP`). The torque rows are scaled to O(1) (Q_LP does
   not depend on it).

Algorithm 1 is exactly equivalent to force closure of the linearized cones (no counter-
examples beyond tolerances): LP feasibility says the pure forces through p_k (zero torque
about p_k) fill R³, since ``-z_k = f_k + f_r`` puts ``f_r`` strictly inside contact k's
negated cone; (16) says the torques fill R³; together every wrench (f, t) = (f', t) + (f - f', 0)
is reachable. Note Q_LP does not depend on r (the torque rows equal zero) but does depend on
the edge scaling (``"unit"`` multiplies it by sqrt(1 + mu²)), on m, on the contact frames
and on k.

**Table 1 of the paper** (grasp 1 = Liu's grasp, μ = 0.5) is reproduced to all printed
digits by m = 20, ``scaling="unit"``: Q_LP(c1..c4) = 7.7584, 12.4434, 8.5620, 3.1086 (paper
7.758, 12.443, 8.562, 3.109). Its r_ball = 0.063 is matched by m = 20, ``"normal"`` edges,
torques about the coordinate origin divided by r = max |c_i| = 2.332 (0.0631); with two
printed digits other conventions round to 0.063 too (``benchmarks/results/fc_test.md``).

**Where the paper is loose.** §6.1 checks the LP before (16), Algorithm 1 the reverse (same
answer; we test (16) first, it is cheaper). §6.1.2 cites "(17)", meaning (16). It calls
Q_LP "independent of the chosen point c_i" while its Table 1 shows 3.1 to 12.4 for one
grasp: Q_LP depends on the reduction point. Dividing torques by r does not change Q_LP.

**Baselines.** :func:`hull_force_closure` (origin strictly inside conv(w_ij), qhull),
:func:`ray_shooting_force_closure` (Liu 2000: an LP in 6 variables with nm inequalities),
and :func:`exact_force_closure` (true quadratic cones, an SOCP): FC iff the grasp matrix has
rank 6 and an internal force lies strictly inside every Coulomb cone.

Programs are built once per (n, m, solver) and updated in place; the module caches are
not thread-safe (use one :class:`ForceClosureLP` per thread).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.sparse
from pydrake.solvers import (
    Binding,
    ClarabelSolver,
    ClpSolver,
    EvaluatorBase,
    MathematicalProgram,
    MathematicalProgramResult,
    SolutionResult,
    SolverOptions,
)

from drake_grasp.closure_kernels import FILL_MAX, fill_small, structured_16
from drake_grasp.contacts import (
    _SKEW_MAP,
    _check_frames,
    _check_scaling,
    _frame_rows,
    check_edges,
    check_mu,
    cone_template,
    contact_frames,
    cross,
    friction_cone_edges,
    validate_contacts,
)
from drake_grasp.errors import InputError, SolverError
from drake_grasp.metrics import check_wrenches

__all__ = [
    "CLARABEL_OPTIONS",
    "DEFAULT_FORM",
    "FORMS",
    "SOLVERS",
    "ForceClosureLP",
    "ForceClosureResult",
    "RayShootingLP",
    "condition_16",
    "exact_force_closure",
    "force_closure",
    "hull_force_closure",
    "ray_shooting_force_closure",
]

SOLVERS = {"clarabel": ClarabelSolver, "clp": ClpSolver}
TOL16 = 1e-9  # relative margin of condition (16), see the module docstring
_INFEASIBLE = (SolutionResult.kInfeasibleConstraints, SolutionResult.kInfeasibleOrUnbounded)
_UNBOUNDED = (SolutionResult.kUnbounded, SolutionResult.kDualInfeasible, SolutionResult.kInfeasibleOrUnbounded)
# The same, by the enums' integer values: comparing or naming a pybind11 enum costs 1-7 us, .value 0.1 us
_INFEASIBLE_VALUES = frozenset(s.value for s in _INFEASIBLE)
_UNBOUNDED_VALUES = frozenset(s.value for s in _UNBOUNDED)
_STATUS_NAMES = {member.value: name for name, member in SolutionResult.__members__.items()}
_PAIRS: dict = {}  # candidate-pair index arrays, see _pair_indices
_DIRECT_MAX = 60  # above this many torques, prune each contact's sector first (measured crossover)
_STRUCTURED_MAX = 200_000  # above this many torque-candidate products, pointed sectors take the pruned path
_ARM_MAP_MAX = 16  # up to this many contacts, the arms' skew rows come from one matmul (_Plan16.arm_map)


FORMS = ("primal", "dual")
DEFAULT_FORM = "dual"  # the LP form force_closure and ForceClosureLP solve unless told (see ForceClosureLP)
# Clarabel settings for these tiny, well-scaled LPs (6 x n*m). Iterative refinement and
# equilibration cost ~40 % of the solve and are not needed; without them the stopping test at
# Clarabel's 1e-8 left Q_LP off by up to 8e-6 (relative), so the gap/feasibility tolerances are
# 1e-9. A step fraction of 0.99999 (Clarabel's default 0.99) saves about one of ~9 iterations
# and lands the last step closer to the optimum than 0.999 did (Q_LP within 1.4e-8 of HiGHS on
# 400 random grasps against 1.5e-8). Checked on the 10,000 grasps of benchmarks/fc_agreement.py:
# the same verdicts as the hull test. Infeasibility tolerances stay at Clarabel's defaults.
CLARABEL_OPTIONS = {
    "iterative_refinement_enable": False,
    "equilibrate_enable": False,
    "tol_gap_abs": 1e-9,
    "tol_gap_rel": 1e-9,
    "tol_feas": 1e-9,
    "max_step_fraction": 0.99999,
}


def _solver_options(instance, values: dict) -> SolverOptions | None:
    """One SolverOptions object for ``{name: value}``, built once per program (None if empty)."""
    if not values:
        return None
    if not isinstance(values, dict) or not all(isinstance(k, str) for k in values):
        raise InputError(f"solver_options must be a dict {{name: value}}, got {values!r}")
    options = SolverOptions()
    try:
        for name, value in values.items():
            options.SetOption(instance.solver_id(), name, value)
        # Drake checks option names and types only when solving: try them on a 1-variable LP
        # here, so a typo is an InputError at construction, not a RuntimeError mid-search.
        trial = MathematicalProgram()
        x = trial.NewContinuousVariables(1)
        trial.AddLinearConstraint(x[0] >= 0)
        trial.AddLinearCost(x[0])
        instance.Solve(trial, None, options)
    except (RuntimeError, TypeError) as exc:
        raise InputError(f"bad solver_options for {instance.solver_id().name()}: "
                         f"{str(exc).splitlines()[0]}") from None
    return options


def _make_solver(solver: str):
    cls = SOLVERS.get(solver)
    if cls is None:
        raise InputError(f"solver must be one of {sorted(SOLVERS)}, got {solver!r}")
    instance = cls()
    if not instance.available():
        raise SolverError(f"solver {solver!r} is not available in this Drake build; use another --solver")
    return instance


def _status_name(status) -> str:
    name = _STATUS_NAMES.get(getattr(status, "value", None))
    if name is not None:
        return name
    return status.name if hasattr(status, "name") else str(status).split(".")[-1]


# --------------------------------------------------------------------------- condition (16)


def _flat_cross_indices(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Flat indices into t.ravel() (t of shape (N, 3)) giving t_a × t_b for the pairs (a, b).

    Component c of t_a × t_b is t_a[c+1] t_b[c+2] - t_a[c+2] t_b[c+1] (indices mod 3); the four
    (3, P) arrays index those factors, so one gather per factor builds every candidate normal.
    """
    c = np.arange(3)[:, None]
    c1, c2 = (c + 1) % 3, (c + 2) % 3
    return 3 * a + c1, 3 * b + c2, 3 * a + c2, 3 * b + c1


def _pair_indices(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_flat_cross_indices` for all pairs a < b of ``count`` vectors, cached."""
    pair = _PAIRS.get(count)
    if pair is None:
        pair = _PAIRS[count] = _flat_cross_indices(*np.triu_indices(count, 1))
    return pair


def _contact_pair_indices(contacts: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Candidate pairs for torques grouped by contact (m each): same planes as all pairs, fewer.

    Two torques of one contact i span the plane ⊥ d_i (t_a × t_b = d_i (d_i · (v_a × v_b))),
    so all of that contact's C(m, 2) pairs give one candidate plane; three pairs of edges a
    third of the cone apart stand for it (their v_a × v_b form a basis, so they cannot all
    vanish unless d_i = 0). Pairs from different contacts are all kept.
    """
    key = (-contacts, m)  # negative: never clashes with _pair_indices' keys
    pair = _PAIRS.get(key)
    if pair is None:
        first, second = [], []
        spread = (0, m // 3, (2 * m) // 3)
        for i in range(contacts):
            for j in range(3):
                first.append(i * m + spread[j])
                second.append(i * m + spread[(j + 1) % 3])
            rest = np.arange((i + 1) * m, contacts * m)
            first += [i * m + e for e in range(m) for _ in rest]
            second += [r for _ in range(m) for r in rest]
        pair = _PAIRS[key] = _flat_cross_indices(np.array(first, dtype=int), np.array(second, dtype=int))
    return pair


def _positively_span(t: np.ndarray, tol: float, pairs=None) -> bool:
    """True iff the (N, 3) vectors t positively span R³ with relative margin ``tol``.

    Tries every plane through 0 spanned by two of the t (normal u = t_a × t_b, skipped when
    |u| <= 1e-12 scale², i.e. t_a ∥ t_b) and fails if every t lies on one side of one of them:
    ``max_k ±u·t_k <= tol · scale · |u|`` with scale = max_k,c |t_kc| (largest component).
    ``pairs`` (from :func:`_contact_pair_indices`) replaces all pairs by an equivalent subset.
    """
    if not (isinstance(t, np.ndarray) and t.dtype == float and t.flags.c_contiguous):
        t = np.ascontiguousarray(t, dtype=float)
    tf = t.reshape(-1)
    if tf.size == 0:
        return False
    scale = float(np.abs(tf).max())
    if scale == 0.0:
        return False
    i1, j1, i2, j2 = _pair_indices(t.shape[0]) if pairs is None else pairs
    u = tf[i1] * tf[j1]  # (3, pairs): candidate plane normals t_a × t_b
    u -= tf[i2] * tf[j2]
    norm = np.sqrt(np.einsum("ij,ij->j", u, u))
    keep = norm > 1e-12 * scale * scale
    proj = t @ u  # (N, pairs); reductions along axis 0 are the fast ones here
    # the less-occupied side of each plane: all torques on one side (within the margin) refutes (16)
    side = np.minimum(proj.max(axis=0), -proj.min(axis=0))
    if np.any((side <= norm * (tol * scale)) & keep):
        return False
    return bool(keep.any())  # no plane kept: all torques collinear


def _sector_extremes(t: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Replaces each contact's planar torque set by a few vectors with the same positive hull.

    The torques t_ij = d_i × v_ij of contact i lie in the plane ⊥ d_i. If their largest
    angular gap exceeds π they span a pointed sector, kept as its two bounding torques; if it
    is below π they span the whole plane, kept as ±e1, ±e2 of that plane; otherwise (a half
    plane, or a vanishing torque) all m are kept.

    Args:
        t: (c, m, 3) torques of c contacts.
        d: (c, 3) lever arms d_i.

    Returns:
        (K, 3) torques with the same positive hull as t.
    """
    m = t.shape[1]
    dn = np.linalg.norm(d, axis=1)
    live = dn > 1e-12 * max(float(dn.max()), 1e-300)
    t, d, dn = t[live], d[live], dn[live]
    if t.shape[0] == 0:
        return np.zeros((0, 3))
    e3 = d / dn[:, None]
    e1 = contact_frames(e3)[:, :, 0]  # any unit vector ⊥ d_i
    e2 = cross(e3, e1)
    alpha = np.einsum("cmk,ck->cm", t, e1)
    beta = np.einsum("cmk,ck->cm", t, e2)
    length = np.hypot(alpha, beta)
    sphi = np.sort(np.arctan2(beta, alpha), axis=1)
    gaps = np.diff(np.concatenate((sphi, sphi[:, :1] + 2 * np.pi), axis=1), axis=1)
    big = np.argmax(gaps, axis=1)
    widest = gaps[np.arange(len(big)), big]
    clean = length.min(axis=1) > 1e-9 * length.max(axis=1)
    pointed = clean & (widest > np.pi + 1e-9)
    plane = clean & (widest < np.pi - 1e-9)
    kept = [t[~(pointed | plane)].reshape(-1, 3)]
    if pointed.any():
        order = np.argsort(np.arctan2(beta[pointed], alpha[pointed]), axis=1)
        rows = np.arange(int(pointed.sum()))
        tp = t[pointed]
        kept.append(tp[rows, order[rows, big[pointed]]])  # the ray before the gap
        kept.append(tp[rows, order[rows, (big[pointed] + 1) % m]])  # the ray after it
    if plane.any():
        size = length[plane].max(axis=1)[:, None]
        a, b = e1[plane] * size, e2[plane] * size
        kept += [a, -a, b, -b]
    return np.concatenate(kept, axis=0)


class _Plan16:
    """Index arrays for :func:`_structured_16` with n contacts, m edges, reduction contact k.

    Attributes:
        others: (c,) the contacts other than k, c = n - 1.
        arm_map: (3n, 9n) maps the points to the skew rows of the arms d_i = p_i - p_k.
        arms: (n, 3) where d_i sits in those rows.
        torques: (c*m*3,) flat indices into W (n, m, 6) of their torques t_ij.
        faces: (2, c*m, 3) flat indices into W of t_ij and of the next edge's force v_i,j+1.
        previous: (c*m,) index of edge j-1 of the same contact, for every (i, j).
        extreme_pairs: (2c(2c - 1),) indices into the (2c, 2c, 3) array of all cross products
            e_a × e_b of the 2c bounding torques (two per contact, in contact order) that pick
            the pairs a != b: every candidate normal, with both signs; None when testing every
            torque against them would be too big (many contacts and edges: the all-pairs test
            then prunes on its own, see :func:`condition_16`).
    """

    __slots__ = ("m", "others", "arm_map", "arms", "torques", "faces", "previous", "extreme_pairs")

    def __init__(self, n: int, m: int, k: int):
        self.m = m
        self.others = np.r_[0:k, k + 1:n]
        # points.ravel() @ arm_map = the rows d_i × e_c (flattened (n, 3, 3)) of d_i = p_i - p_k;
        # one small matmul for few contacts, None (two steps) for many (the map grows as n²)
        self.arm_map = None
        if n <= _ARM_MAP_MAX:
            self.arm_map = np.zeros((3 * n, 9 * n))
            for i in range(n):
                self.arm_map[3 * i:3 * i + 3, 9 * i:9 * i + 9] += _SKEW_MAP
                self.arm_map[3 * k:3 * k + 3, 9 * i:9 * i + 9] -= _SKEW_MAP
        self.arms = 9 * np.arange(n)[:, None] + np.array([5, 6, 1])  # d_i from those rows
        c = len(self.others)
        edge = np.arange(m)
        rows = (self.others[:, None] * m + edge).reshape(-1)
        following = (self.others[:, None] * m + (edge + 1) % m).reshape(-1)
        self.torques = (6 * rows[:, None] + np.arange(3, 6)).reshape(-1)
        self.faces = np.stack([self.torques.reshape(-1, 3), 6 * following[:, None] + np.arange(3)])
        flat = np.arange(c * m)
        self.previous = flat - flat % m + (flat - 1) % m
        extremes = 2 * c
        self.extreme_pairs = np.flatnonzero(~np.eye(extremes, dtype=bool))
        if c * m * extremes * (extremes - 1) // 2 > _STRUCTURED_MAX:  # every torque against every candidate: too big
            self.extreme_pairs = None


def _structured_16(W_flat: np.ndarray, skew: np.ndarray, plan: _Plan16, tol: float, bound: float) -> bool | None:
    """Condition (16) from each contact's torque sector; None when a sector is degenerate.

    The torques of contact i, t_ij = d_i × v_ij, are the cone's edges seen along d_i: they lie
    in the plane ⊥ d_i and fill it when ±d_i is inside the (linearized) cone, else span a
    pointed sector bounded by the two silhouette edges. Both follow from the sides of d_i on
    the cone's faces, h_ij = d_i · (v_ij × v_i,j+1) = t_ij · v_i,j+1: all of one sign = the
    whole plane; otherwise edge j bounds the sector iff faces j-1 and j have opposite signs.

    * If some contact's torques fill its plane, cone(T) = R³ iff the others' torques lie
      strictly on both sides of that plane: one candidate normal, u = d_i.
    * If every sector is pointed, cone(T) is spanned by the 2c bounding torques, so the
      candidate planes are those through two of them (u = e_a × e_b): C(2c, 2) normals
      instead of the all-pairs test's 3c + m²·C(c, 2).

    Each candidate is tested on every torque with the margin of :func:`_positively_span`, so
    the verdict is that of the all-pairs test. That margin, tol · scale · |u| with scale the
    largest torque component, is bounded by ``bound`` >= scale (known before the torques:
    :meth:`ForceClosureLP._fill`), and |e_a × e_b| <= 3 scale²: a plane that the torques
    (for pointed sectors, already the bounding ones) pass by more than the bounded margin
    passes, and one with no torque on a side fails, without computing scale or |u|; only
    the cases in between take the exact margin (compiled: :func:`closure_kernels.structured_16`,
    the same arithmetic as the numpy code it replaced). ``skew`` holds the arms d_i as the flattened
    rows d_i × e_c. A sector with a face within 1e-12 (relative) of d_i (d_i on the cone's
    boundary: a half plane, or a vanishing arm) returns None: the caller then runs the
    all-pairs test.
    """
    code, r, side, scale = structured_16(W_flat.reshape(-1, plan.m, 6), skew, plan.others, plan.arms, tol,
                                         3.0 * tol * bound ** 3, plan.extreme_pairs is not None)
    if code == 2:  # contact others[r]'s torques fill the plane ⊥ d_r: one plane, u = d_r
        norm = math.hypot(*skew[plan.arms[plan.others[r]]].tolist())
        if side > norm * (tol * bound):
            return True
        if not side > 0.0:
            return False
        return side > norm * (tol * scale)
    return None if code < 0 else code == 1


def condition_16(torques: np.ndarray, arms: np.ndarray | None = None, tol: float = TOL16) -> bool:
    """Condition (16): the origin lies strictly inside conv(t_ij), i.e. the t_ij span R³ positively.

    Args:
        torques: (c, m, 3) torques t_ij = d_i × v_ij of the contacts other than the
            reduction contact (or (N, 3) for an unstructured set).
        arms: (c, 3) the d_i, needed to prune large structured sets; None disables pruning.
        tol: relative margin, see the module docstring.

    Returns:
        True iff no plane through the origin has every torque on one side (within tol).
    """
    t = np.asarray(torques, dtype=float)
    if t.ndim == 3 and arms is not None and t.shape[0] * t.shape[1] > _DIRECT_MAX:
        t = _sector_extremes(t, np.asarray(arms, dtype=float))
    return _positively_span(t.reshape(-1, 3), tol)


# --------------------------------------------------------------------------- the paper's LP


@dataclasses.dataclass
class ForceClosureResult:
    """Outcome of the paper's FC test (Algorithm 1).

    Attributes:
        force_closure: True iff the grasp is FC (for the linearized cones).
        q_lp: Q_LP = fᵀx* (dimensionless with ``"normal"`` edges); +inf when not FC.
        condition_16: whether (16) holds (False also when n < 3, where it is not tested).
        failed: None, or which step failed: ``"too_few_contacts"``, ``"condition_16"``,
            ``"lp_infeasible"``.
        lp_status: the solver's status (a ``SolutionResult`` name), or ``"not_solved"``.
        solver: ``"clarabel"`` or ``"clp"``.
        time_s: wall time of the whole test [s].
        x: (n*m,) optimal coefficients x* (row i*m + j), or None when not solved or infeasible.
    """

    force_closure: bool
    q_lp: float
    condition_16: bool
    failed: str | None
    lp_status: str
    solver: str
    time_s: float
    x: np.ndarray | None = None


class ForceClosureLP:
    """The LP (14)-(15) for n contacts and m edges, built once and updated in place.

    Two equivalent programs are offered (``form``):

    * ``"dual"`` (default, :data:`DEFAULT_FORM`): ``max bᵀy  s.t.  Aᵀy <= f`` with
      ``b = [-z_k; 0]``, 6 variables and n·m inequalities. y = 0 is strictly feasible (f > 0),
      so by LP duality the primal (14) is feasible iff this is bounded, with the same optimum
      Q_LP; x* is read from the multipliers of ``Aᵀy <= f``. An unbounded dual is reported as
      the primal's ``lp_status = "kInfeasibleConstraints"``. Clarabel's KKT system is about
      half the primal's, so each solve is cheaper; the verdicts are the primal's (10,000
      random grasps, every FC test of real searches) and Q_LP agrees with it and with HiGHS
      to ~1e-8 (``benchmarks/results/fc_test.md``). It has the shape of Liu's ray-shooting
      LP, so it is not the paper's formulation.
    * ``"primal"``: (14)-(15) exactly as the paper writes them,
      ``min fᵀx  s.t.  A x = b, x >= 0``, n·m variables and 6 equalities: the formulation
      whose interior-point solution the paper compares with ray shooting (Fig. 5, which
      ``benchmarks/fc_test.py`` times with it).

    Args:
        n: number of contacts (>= 1).
        m: number of cone edges (>= 3).
        solver: ``"clarabel"`` (interior point, as in the paper; default) or ``"clp"``.
        solver_options: optional ``{name: value}`` passed to the solver, on top of
            :data:`CLARABEL_OPTIONS` for Clarabel (pass ``{"iterative_refinement_enable":
            True, "equilibrate_enable": True}`` for Clarabel's own defaults).
        form: ``"dual"`` (default) or ``"primal"``, see above.

    Attributes:
        prog: the ``MathematicalProgram`` that is solved.
        x: its decision variables (n*m coefficients for ``"primal"``, the 6 dual variables
            y for ``"dual"``).
    """

    def __init__(self, n: int, m: int, solver: str = "clarabel", solver_options: dict | None = None, *,
                 form: str = DEFAULT_FORM):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"ForceClosureLP needs an integer n >= 1 contacts, got n={n!r}")
        check_edges(m, "m (cone edges)")
        if form not in FORMS:
            raise InputError(f"form must be one of {FORMS}, got {form!r}")
        self.n, self.m, self.solver, self.form = int(n), int(m), solver, form
        self._solver = _make_solver(solver)
        defaults = CLARABEL_OPTIONS if solver == "clarabel" else {}
        options = _solver_options(self._solver, {**defaults, **(solver_options or {})})
        size = self.n * self.m
        # W[i, j] = [v_ij, t_ij], the columns of A; filled in place by every solve
        self._W = np.zeros((self.n, self.m, 6))
        self._W_flat = self._W.reshape(-1)
        # G[i] = [[x_i, d_i × x_i], [y_i, d_i × y_i], [z_i, d_i × z_i]]: W[i] = S G[i] in one matmul
        self._G = np.zeros((self.n, 3, 6))
        self._F = np.zeros((self.n, 3, 3))  # the frame rows and the arms' skew rows, filled by fill_small
        self._skew = np.zeros(9 * self.n)
        self._bound = 0.0  # an upper bound on every torque component |t_ijc| (see _fill)
        self._weights = {}  # reduction contact k -> cost weights f (n on contact k, 1 elsewhere)
        self._plans = {}  # reduction contact k -> _Plan16
        self._template, self._template_key = None, (None, None)  # the last cone template and its (mu, scaling)
        self.prog = MathematicalProgram()
        # Options held by the program: passing them to every Solve call copies them (~2 µs)
        if options is not None:
            self.prog.SetSolverOptions(options)
        self._options = None  # what Solve is passed on top of the program's own
        self._result = MathematicalProgramResult()  # filled in place by every solve
        if form == "primal":
            self.x = self.prog.NewContinuousVariables(size, "x")
            self._eq = self.prog.AddLinearEqualityConstraint(np.zeros((6, size)), np.zeros(6), self.x).evaluator()
            if solver == "clarabel":
                # x >= 0 as one linear constraint: Drake gives Clarabel one nonnegative cone of size
                # n*m instead of n*m cones of size 1 (one per bounded variable): ~5 us less per solve.
                # Sparse, so that the program does not hold a dense (n*m)² identity.
                self.prog.AddLinearConstraint(scipy.sparse.identity(size, format="csc"), np.zeros(size),
                                              np.full(size, np.inf), self.x)
            else:  # Clp takes bounds as column bounds, cheaper than rows
                self.prog.AddBoundingBoxConstraint(np.zeros(size), np.full(size, np.inf), self.x)
            self._cost = self.prog.AddLinearCost(np.ones(size), 0.0, self.x).evaluator()
            self._b = np.zeros(6)
            self._k = None
        else:
            self.x = self.prog.NewContinuousVariables(6, "y")
            self._lower = np.full(size, -np.inf)
            binding = self.prog.AddLinearConstraint(np.zeros((size, 6)), self._lower, np.ones(size), self.x)
            self._con = binding.evaluator()
            # GetDualSolution takes a Binding[EvaluatorBase]; converting once saves ~6 µs per call
            self._con_binding = Binding[EvaluatorBase](self._con, binding.variables())
            self._cost = self.prog.AddLinearCost(np.zeros(6), 0.0, self.x).evaluator()
            self._c = np.zeros(6)

    def _weights_for(self, k: int) -> np.ndarray:
        f = self._weights.get(k)
        if f is None:
            f = np.ones(self.n * self.m)
            f[k * self.m:(k + 1) * self.m] = self.n
            f.flags.writeable = False
            self._weights[k] = f
        return f

    def _plan(self, k: int) -> "_Plan16":
        plan = self._plans.get(k)
        if plan is None:
            plan = self._plans[k] = _Plan16(self.n, self.m, k)
        return plan

    def _condition_16(self, k: int, skew: np.ndarray) -> bool:
        """Condition (16) on the torques in W of every contact but k (see :func:`_structured_16`)."""
        plan = self._plan(k)
        verdict = _structured_16(self._W_flat, skew, plan, TOL16, self._bound)
        if verdict is not None:
            return verdict
        n, m = self.n, self.m  # a contact's sector is degenerate (a half plane, a vanishing arm): all pairs
        if (n - 1) * m > _DIRECT_MAX:
            return condition_16(self._W[plan.others, :, 3:], skew[plan.arms[plan.others]])
        return _positively_span(self._W_flat[plan.torques].reshape(-1, 3), TOL16, _contact_pair_indices(n - 1, m))

    def solve(
        self,
        points,
        normals,
        mu: float,
        *,
        reduction_point: int = 0,
        radius: float = 1.0,
        scaling: str = "normal",
        frames=None,
        validate: bool = True,
    ) -> ForceClosureResult:
        """Runs Algorithm 1 on one contact set.

        Args:
            points: (n, 3) contact points p_OC [m].
            normals: (n, 3) inward normals n_OC.
            mu: Coulomb friction coefficient (> 0).
            reduction_point: index k of the contact playing c_1 (0-based).
            radius: torque radius r [m]. It changes nothing: the result does not depend on
                it, and the torque rows are rescaled internally (to largest |d_i| = 1) for
                the solver's sake. Kept for the symmetry with ``primitive_wrenches``.
            scaling: edge scaling, ``"normal"`` (eq. 2) or ``"unit"``.
            frames: optional (n, 3, 3) contact frames (see ``friction_cone_edges``).
            validate: check the inputs (set False on a hot path with trusted data).

        Returns:
            A :class:`ForceClosureResult`.

        Raises:
            InputError: bad input (when ``validate``).
            SolverError: the solver ended neither optimal nor infeasible.
        """
        start = time.perf_counter()
        n, m = self.n, self.m
        if validate:
            points, normals = validate_contacts(points, normals, mu, m, radius=radius)
            _check_scaling(scaling)
            if points.shape[0] != n:
                raise InputError(f"this ForceClosureLP is for n={n} contacts, got {points.shape[0]}")
            if not (isinstance(reduction_point, (int, np.integer)) and 0 <= reduction_point < n):
                raise InputError(f"reduction_point must be an integer in [0, {n - 1}], got {reduction_point!r}")
            if frames is not None:
                frames = _check_frames(frames, normals)
        else:
            points = np.asarray(points, dtype=float)
            normals = np.asarray(normals, dtype=float)
        k = int(reduction_point)
        if n < 3:
            return ForceClosureResult(False, math.inf, False, "too_few_contacts", "not_solved", self.solver,
                                      time.perf_counter() - start)
        F, skew = self._fill(points, normals, mu, k, scaling, frames)
        if not self._condition_16(k, skew):
            return ForceClosureResult(False, math.inf, False, "condition_16", "not_solved", self.solver,
                                      time.perf_counter() - start)
        return self._run_lp(k, F[k, 2], start)

    # The three steps of solve(), separate so that benchmarks/fc_test.py can time each one.

    def _fill(self, points, normals, mu, k, scaling, frames) -> tuple[np.ndarray, np.ndarray]:
        """Fills W with [v_ij, t_ij] (torques about p_k, scaled); returns the frame rows (n, 3, 3)
        and the flattened skew rows (9n,) of the scaled arms d_i (see :class:`_Plan16`).

        Up to FILL_MAX contacts without given frames, one compiled call
        (:func:`closure_kernels.fill_small`: the same bits as the numpy steps, which serve the
        rest); its two arrays are the program's buffers, overwritten by the next solve."""
        if mu != self._template_key[0] or scaling != self._template_key[1]:  # skip the cache lookup
            self._template, self._template_key = cone_template(self.m, mu, scaling), (mu, scaling)
            # |t_ijc| <= |d_i| |v_ij| <= sqrt(3) max_j |s_j| (the arms' components are <= 1 now)
            self._bound = math.sqrt(3.0) * float(np.sqrt((self._template ** 2).sum(axis=1)).max()) * (1.0 + 1e-9)
        if frames is None and self.n <= FILL_MAX:  # compiled, the same bits as the numpy steps below
            fill_small(points, normals, k, self._template, self._F, self._skew, self._G, self._W)
            return self._F, self._skew
        return self._fill_numpy(points, normals, k, frames)

    def _fill_numpy(self, points, normals, k, frames) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_fill` in numpy (given frames, or more than FILL_MAX contacts); the cone template is set."""
        F = _frame_rows(normals) if frames is None else np.asarray(frames, dtype=float).transpose(0, 2, 1)
        arm_map = self._plan(k).arm_map
        if arm_map is not None:
            skew = points.reshape(-1) @ arm_map
        else:
            skew = ((points - points[k]) @ _SKEW_MAP).reshape(-1)
        # Scaling the torque rows changes neither the LP's optimum nor (16); scale them to O(1)
        # whatever the units and r, so that Clarabel needs no equilibration. Every |d_ic| is in
        # the skew rows with both signs, so their max is the largest |d_ic|.
        size = float(skew.max())
        if size > 0.0:
            skew *= 1.0 / size
        # v_ij = s_j R_iᵀ = Σ_l s_jl F_il and t_ij = d_i × v_ij = Σ_l s_jl (d_i × F_il): W[i] = S G[i]
        G = self._G
        G[:, :, :3] = F
        np.matmul(F, skew.reshape(-1, 3, 3), out=G[:, :, 3:])  # rows d_i × F_il (0 for k)
        np.matmul(self._template, G, out=self._W)
        return F, skew

    def _run_lp(self, k: int, z: np.ndarray, start: float) -> ForceClosureResult:
        """Updates the program for reduction contact k (unit inward normal z) and solves it."""
        result = self._result
        if self.form == "primal":
            np.negative(z, out=self._b[:3])
            self._eq.UpdateCoefficients(self._W_flat.reshape(-1, 6).T, self._b)
            if k != self._k:
                self._cost.UpdateCoefficients(self._weights_for(k), 0.0)
                self._k = k
            self._solver.Solve(self.prog, None, self._options, result)
            if result.is_success():
                return ForceClosureResult(True, result.get_optimal_cost(), True, None, "kSolutionFound", self.solver,
                                          time.perf_counter() - start, result.get_x_val())
            status = result.get_solution_result()
            infeasible = status.value in _INFEASIBLE_VALUES
            name = _status_name(status)
        else:
            self._con.UpdateCoefficients(self._W_flat.reshape(-1, 6), self._lower, self._weights_for(k))
            self._c[:3] = z  # min z·y_f = -max bᵀy
            self._cost.UpdateCoefficients(self._c, 0.0)
            self._solver.Solve(self.prog, None, self._options, result)
            if result.is_success():
                return ForceClosureResult(True, -result.get_optimal_cost(), True, None, "kSolutionFound", self.solver,
                                          time.perf_counter() - start, -result.GetDualSolution(self._con_binding))
            status = result.get_solution_result()
            infeasible = status.value in _UNBOUNDED_VALUES
            name = "kInfeasibleConstraints"
        if infeasible:
            return ForceClosureResult(False, math.inf, True, "lp_infeasible", name, self.solver,
                                      time.perf_counter() - start)
        raise SolverError(f"{self.solver} ended with {_status_name(status)} on the FC LP (n={self.n}, m={self.m}, "
                          f"form={self.form!r}); try solver='clp', form='primal' or another m")


_LP_CACHE: dict[tuple[int, int, str, str], ForceClosureLP] = {}


def force_closure(
    points,
    normals,
    mu: float,
    edges: int = 8,
    *,
    reduction_point: int = 0,
    radius: float = 1.0,
    scaling: str = "normal",
    solver: str = "clarabel",
    frames=None,
    validate: bool = True,
    form: str = DEFAULT_FORM,
) -> ForceClosureResult:
    """The paper's FC test (Algorithm 1) with a program cached per (n, m, solver, form).

    Args:
        points: (n, 3) contact points p_OC [m].
        normals: (n, 3) inward normals n_OC.
        mu: Coulomb friction coefficient (> 0).
        edges: number m of cone edges (>= 3).
        reduction_point: index k of the contact playing c_1 (0-based; default the first).
        radius: torque radius r [m]; the result does not depend on it (see
            :meth:`ForceClosureLP.solve`).
        scaling: ``"normal"`` (eq. 2, default) or ``"unit"``.
        solver: ``"clarabel"`` (default) or ``"clp"``.
        frames: optional (n, 3, 3) contact frames (see ``friction_cone_edges``).
        validate: check the inputs (set False on a hot path with trusted data).
        form: ``"dual"`` (default) or ``"primal"`` (the paper's LP as written), see :class:`ForceClosureLP`.

    Returns:
        A :class:`ForceClosureResult`.
    """
    if validate:
        check_mu(mu)
        check_edges(edges)
        points, normals = validate_contacts(points, normals, mu, edges, radius=radius)
    n = len(points)
    key = (n, int(edges), solver, form)
    lp = _LP_CACHE.get(key)
    if lp is None:
        if n == 0:
            raise InputError("no contacts given; pass at least one point and normal")
        lp = _LP_CACHE[key] = ForceClosureLP(n, int(edges), solver, form=form)
    return lp.solve(points, normals, mu, reduction_point=reduction_point, radius=radius, scaling=scaling,
                    frames=frames, validate=validate)


# --------------------------------------------------------------------------- baselines


def hull_force_closure(wrenches, *, tol: float = 1e-7) -> bool:
    """The standard test: the origin lies strictly inside conv(w_ij) (qhull, ``QJ``).

    Args:
        wrenches: (N, 6) primitive wrenches.
        tol: the origin must be more than this far inside every facet (wrench units);
            well above qhull's joggle (~1e-9).

    Returns:
        True iff r_ball(wrenches) > tol.
    """
    from drake_grasp.metrics import r_ball

    return r_ball(wrenches, tol=tol) > 0.0


class RayShootingLP:
    """Liu's ray-shooting LP (Liu 2000) for N primitive wrenches, built once and updated in place.

    With P the centroid of the w_ij (an interior point of their hull when they span R⁶),
    solve ``max (-P)·y  s.t.  (w_ij - P)·y <= 1`` (6 variables, N inequalities). The optimum
    z* is the gauge of the origin O in conv(w_ij) - P, so O is strictly inside the hull iff
    z* < 1. A rank check (rank W = 6) comes first, as in Liu; an unbounded LP means not FC.

    Args:
        count: number N = n*m of wrenches.
        solver: ``"clarabel"`` (default) or ``"clp"``.
        tol: FC iff z* < 1 - tol.
        solver_options: optional ``{name: value}`` for the solver (default: the solver's own
            settings; pass :data:`CLARABEL_OPTIONS` to time it like :class:`ForceClosureLP`).
    """

    def __init__(self, count: int, solver: str = "clarabel", tol: float = 1e-7, solver_options: dict | None = None):
        self.count, self.solver, self.tol = int(count), solver, tol
        self._solver = _make_solver(solver)
        options = _solver_options(self._solver, solver_options or {})
        self.prog = MathematicalProgram()
        if options is not None:  # held by the program, as in ForceClosureLP
            self.prog.SetSolverOptions(options)
        self._options = None
        self.y = self.prog.NewContinuousVariables(6, "y")
        self._ub = np.ones(self.count)
        self._lb = np.full(self.count, -np.inf)
        self._con = self.prog.AddLinearConstraint(np.zeros((self.count, 6)), self._lb, self._ub, self.y).evaluator()
        self._cost = self.prog.AddLinearCost(np.zeros(6), 0.0, self.y).evaluator()
        self.last_status = "not_solved"

    def solve(self, wrenches) -> bool:
        """Returns True iff the (N, 6) wrenches are in force closure."""
        w = np.asarray(wrenches, dtype=float)
        if np.linalg.matrix_rank(w) < 6:
            self.last_status = "rank_deficient"
            return False
        center = w.mean(axis=0)
        self._con.UpdateCoefficients(w - center, self._lb, self._ub)
        self._cost.UpdateCoefficients(center, 0.0)  # min P·y = -max (-P)·y
        result = self._solver.Solve(self.prog, None, self._options)
        status = result.get_solution_result()
        self.last_status = _status_name(status)
        if status == SolutionResult.kSolutionFound:
            return -result.get_optimal_cost() < 1.0 - self.tol
        if status in _UNBOUNDED:
            return False
        raise SolverError(f"{self.solver} ended with {self.last_status} on the ray-shooting LP (N={self.count})")


_RAY_CACHE: dict[tuple[int, str], RayShootingLP] = {}


def ray_shooting_force_closure(wrenches, solver: str = "clarabel") -> bool:
    """Liu's ray-shooting qualitative test (see :class:`RayShootingLP`), cached per (N, solver).

    Args:
        wrenches: (N, 6) primitive wrenches.
        solver: ``"clarabel"`` (default) or ``"clp"``.
    """
    w = check_wrenches(wrenches)
    key = (w.shape[0], solver)
    lp = _RAY_CACHE.get(key)
    if lp is None:
        lp = _RAY_CACHE[key] = RayShootingLP(w.shape[0], solver)
    return lp.solve(w)


def exact_force_closure(
    points,
    normals,
    mu: float,
    *,
    center=None,
    radius: float = 1.0,
    tol: float = 1e-7,
    return_margin: bool = False,
):
    """Force closure with the true quadratic Coulomb cones (eq. 1), as an SOCP (Clarabel).

    FC iff the grasp matrix G (6 × 3n) has rank 6 and an internal force exists strictly
    inside every cone: ``max s  s.t.  G f = 0, Σ f_iz = 1, |(f_ix, f_iy)| <= mu f_iz - s``
    has s* > tol (forces in contact-frame coordinates).

    Args:
        points: (n, 3) contact points p_OC [m].
        normals: (n, 3) inward normals n_OC.
        mu: Coulomb friction coefficient (> 0).
        center: (3,) torque origin [m], default the coordinate origin.
        radius: torque radius [m].
        tol: margin s* must exceed this.
        return_margin: also return s* (-inf when infeasible).

    Returns:
        bool, or (bool, s*) with ``return_margin``.
    """
    points, normals = validate_contacts(points, normals, mu, radius=radius)
    n = points.shape[0]
    frames = contact_frames(normals)  # (n, 3, 3)
    arm = points if center is None else points - np.asarray(center, dtype=float)
    arm = arm / radius
    G = np.zeros((6, 3 * n))
    for i in range(n):
        G[:3, 3 * i:3 * i + 3] = frames[i]
        G[3:, 3 * i:3 * i + 3] = cross(arm[i], frames[i].T).T  # columns p × x, p × y, p × z
    if n < 3 or np.linalg.matrix_rank(G) < 6:
        return (False, -math.inf) if return_margin else False
    prog = MathematicalProgram()
    f = prog.NewContinuousVariables(3 * n, "f")
    s = prog.NewContinuousVariables(1, "s")
    prog.AddLinearEqualityConstraint(G, np.zeros(6), f)
    prog.AddLinearEqualityConstraint(np.tile([0.0, 0.0, 1.0], n)[None, :], [1.0], f)
    for i in range(n):
        # (mu f_z - s, f_x, f_y) in the Lorentz cone
        A = np.array([[0.0, 0.0, mu, -1.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
        prog.AddLorentzConeConstraint(A, np.zeros(3), np.r_[f[3 * i:3 * i + 3], s])
    prog.AddLinearCost(-s[0])
    result = ClarabelSolver().Solve(prog, None, None)
    status = result.get_solution_result()
    if status == SolutionResult.kSolutionFound:
        margin = float(result.GetSolution(s)[0])
    elif status in _INFEASIBLE:
        margin = -math.inf
    else:
        raise SolverError(f"clarabel ended with {_status_name(status)} on the exact FC SOCP (n={n})")
    ok = margin > tol
    return (ok, margin) if return_margin else ok

