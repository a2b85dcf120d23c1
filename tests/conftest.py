"""Shared test data and helpers (imported by the test modules: ``from conftest import ...``)."""

import numpy as np
import pytest

#: Liu's 4-finger grasp (the paper's Fig. 2, §3.2.1 and Table 1; examples/liu_grasp.json):
#: points [m] and inward normals. Not FC at mu = 0.3, FC at mu = 0.5.
LIU_POINTS = np.array([[2, 0, 0], [0, 1.5, 0], [0, 0, 2], [1.2, -2, 0]], dtype=float)
LIU_NORMALS = np.array([[-1, 0, 0], [0, -1, 0], [0, 0, -1], [0, 1, 0]], dtype=float)


def tries(more, cap: int = 500):
    """Yields while ``more()`` is true; fails the test after ``cap`` rounds instead of hanging.

    For loops that draw random cases until enough of them qualify (``while done < N`` with a
    ``continue`` for the unfit ones): a regression that makes every draw unfit fails fast.
    """
    for _ in range(cap):
        if not more():
            return
        yield
    pytest.fail(f"still not enough qualifying random cases after {cap} draws")
