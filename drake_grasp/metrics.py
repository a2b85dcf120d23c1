"""Grasp-quality metrics on primitive wrenches: the Ferrari–Canny radius r_ball.

``r_ball`` is the radius of the largest origin-centred ball inside conv(w_ij) (Kirkpatrick
et al.; Ferrari & Canny's "L1" metric when the edges are unit-length), computed from the
facets of the 6-D hull by qhull: ``r_ball = min_facets(-offset)`` with unit facet normals,
and 0 when the origin is not strictly inside. Its value depends on the edge scaling, the
torque origin and the torque radius used to build the wrenches
(:func:`drake_grasp.contacts.primitive_wrenches`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from drake_grasp.errors import InputError

__all__ = ["r_ball"]


def r_ball(wrenches, *, qhull_options: str = "QJ", tol: float = 1e-7) -> float:
    """Radius of the largest origin-centred ball inscribed in conv(w_ij).

    Args:
        wrenches: (N, 6) primitive wrenches (N >= 7 for a full-dimensional hull).
        qhull_options: passed to qhull. The default ``"QJ"`` (joggled input, simplicial
            facets) is 2-3× faster than scipy's default and never fails with QH6271 on
            degenerate cone sets. Joggling can leave a sliver of depth ~1e-9 when the
            origin lies exactly on the hull's boundary (common for n = 3).
        tol: depths up to this (wrench units) are reported as 0: the origin is then not
            *strictly* inside, within the joggle.

    Returns:
        The radius in wrench units (force units and torque / radius), 0.0 when the origin
        is not strictly inside the hull or the wrenches do not span 6-D.
    """
    try:
        w = np.asarray(wrenches, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"wrenches must be a finite (N, 6) array of numbers, got "
                         f"{type(wrenches).__name__}") from None
    if w.ndim != 2 or w.shape[1] != 6 or not np.all(np.isfinite(w)):
        raise InputError(f"wrenches must be a finite (N, 6) array, got shape {w.shape}")
    if w.shape[0] < 7:
        return 0.0
    try:
        hull = ConvexHull(w, qhull_options=qhull_options)
    except QhullError:
        return 0.0
    # equations: [unit normal, offset] with normal·x + offset <= 0 inside
    depth = -float(hull.equations[:, -1].max())
    return depth if depth > tol else 0.0
