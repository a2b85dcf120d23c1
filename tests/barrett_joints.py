"""Barrett postures for tests: the paper's (spread θ3, proximal θ_i1, distal θ_i2) as the hand's
joint dict, written from §5.1 independently of models/barrett.yaml."""

import numpy as np

FINGERS = ("finger1", "finger2", "finger3")


def posture(spread=0.0, proximal=0.0, distal=None) -> dict:
    """{joint: position} of the Barrett hand; distal None follows θ_i2 = θ_i1/3 + π/4 (eq. 23)."""
    prox = np.broadcast_to(np.asarray(proximal, dtype=float), (3,))
    dist = prox / 3.0 + np.pi / 4 if distal is None else np.broadcast_to(np.asarray(distal, float), (3,))
    q = {"finger1_spread_joint": float(spread), "finger2_spread_joint": float(spread)}
    for f, p, d in zip(FINGERS, prox, dist):
        q[f"{f}_proximal_joint"] = float(p)
        q[f"{f}_distal_joint"] = float(d)
    return q
