"""The numpy implementation of closure._structured_16 before it was compiled: a test reference only.

tests/test_closure.py checks that the compiled sector test (closure_kernels.structured_16 and
its Python ending in closure._structured_16) decides every contact set as this code does.
"""

import math

import numpy as np

from drake_grasp.contacts import _SKEW_MAP


def structured_16_numpy(W_flat, skew, plan, tol, bound):
    """closure._structured_16 as numpy code (at commit 0f93cf3)."""
    X = W_flat[plan.faces]
    T = X[0]  # (c*m, 3) the others' torques
    h = np.vecdot(T, X[1])
    m, flat = plan.m, h.tolist()  # plain Python is faster than numpy on these few numbers
    rows = [flat[i:i + m] for i in range(0, len(flat), m)]
    low, high = [min(row) for row in rows], [max(row) for row in rows]
    eps = 1e-12 * max(max(high), -min(low))
    if not eps > 0.0:
        return None
    for r, (lo, hi) in enumerate(zip(low, high)):
        if lo > eps or hi < -eps:  # contact r's torques fill the plane ⊥ d_r
            u = skew[plan.arms[plan.others[r]]]  # d_r
            p = (T @ u).tolist()
            side = min(max(p), -min(p))  # the less-occupied side of the plane
            norm = math.hypot(*u.tolist())
            if side > norm * (tol * bound):
                return True
            if not side > 0.0:
                return False
            return side > norm * (tol * float(np.abs(T).max()))
        if not (lo < -eps and hi > eps):
            return None
    if plan.extreme_pairs is None:
        return None
    positive = h > 0.0  # edge j bounds contact r's sector iff faces j-1 and j have opposite signs
    E = T[positive != positive[plan.previous]]  # (2c, 3) the bounding torques, two per contact in order
    if E.shape[0] != 2 * len(rows):
        return None
    # row b of E @ K(e_a) is e_a × e_b (K: the skew rows): every ordered pair in one matmul, both signs
    U = np.matmul(E, (E @ _SKEW_MAP).reshape(-1, 3, 3)).reshape(-1, 3)[plan.extreme_pairs]
    # how far the bounding torques reach on the side each u points to: they are among the
    # torques, so a plane they pass clearly, the whole set passes
    if float((U @ E.T).max(axis=1).min()) > 3.0 * tol * bound ** 3:  # at the largest possible margin
        return True
    top = (U @ T.T).max(axis=1)  # the exact test: every torque, the margin at the true scale
    scale = float(np.abs(T).max())
    norm = np.sqrt(np.vecdot(U, U))
    keep = norm > 1e-12 * scale * scale  # two bounding torques parallel: no plane (the rule)
    if ((top <= norm * (tol * scale)) & keep).any():
        return False
    return bool(keep.any())


def numpy_intermediates(W, others, m):
    """h = t_ij · v_i,j+1 by np.vecdot, as the numpy code computed it (for the bit test)."""
    T = W[others, :, 3:].reshape(-1, 3)
    nxt = W[others][:, (np.arange(m) + 1) % m, :3].reshape(-1, 3)
    return np.vecdot(T, nxt)
