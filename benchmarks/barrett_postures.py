"""Barrett postures for the benchmarks: (spread θ3, proximal θ_i1) as the hand's joint dict."""

import numpy as np

PROXIMAL_LIMIT, SPREAD_LIMIT = 0.8 * np.pi, np.pi


def HandPosture(spread=0.0, proximal=0.0):  # noqa: N802 (reads as the old constructor)
    prox = np.broadcast_to(np.asarray(proximal, dtype=float), (3,))
    q = {"finger1_spread_joint": float(spread), "finger2_spread_joint": float(spread)}
    for k, p in enumerate(prox, start=1):
        q[f"finger{k}_proximal_joint"] = float(p)
        q[f"finger{k}_distal_joint"] = float(p) / 3 + np.pi / 4
    return q
