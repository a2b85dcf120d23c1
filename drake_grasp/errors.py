"""The exception tree of drake_grasp.

Every error raised on bad input is a :class:`DrakeGraspError`; its message is one line
that names the offending value and says how to fix it. The CLIs turn these into exit code 2.
"""


class DrakeGraspError(Exception):
    """Base class of all drake_grasp errors."""


class InputError(DrakeGraspError, ValueError):
    """An argument or a file's content is invalid (shape, NaN, range)."""


class MeshError(InputError):
    """A mesh file is missing, unreadable, empty, or unusable."""


class UnitsError(MeshError):
    """A mesh is implausibly large or small: almost surely not in metres."""


class SolverError(DrakeGraspError, RuntimeError):
    """A solver failed in a way that says nothing about the grasp (not infeasibility)."""
