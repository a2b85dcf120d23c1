"""Where the package's data lives: hand models, the object library, example contact files.

The repository keeps the data at its top level (``models/barrett.urdf``, ``objects/*.obj``,
``examples/*.json``); ``pyproject.toml`` maps those folders into the package as
``drake_grasp._models``, ``drake_grasp._objects`` and ``drake_grasp._examples``, so a wheel
or ``pip install .`` carries them inside site-packages and an editable install points at the
repository's folders. They are found through :mod:`importlib.resources`, never relative to
the working directory. A source tree used without installing (``PYTHONPATH=<clone>``) has no
such subpackages; then the clone's top-level folders are used.

The data is read-only: nothing is ever written here (new convex pieces go to the user's
cache, :func:`drake_grasp.objects.default_cache_dir`).
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

__all__ = ["MODELS_DIR", "OBJECTS_DIR", "EXAMPLES_DIR", "BARRETT_URDF", "data_dir"]


def data_dir(package: str, folder: str) -> Path:
    """The directory of a data subpackage on disk.

    Args:
        package: the subpackage, e.g. ``"drake_grasp._models"``.
        folder: the repository's top-level folder it is built from (``"models"``), used when
            the package runs from a source tree that is not installed.

    Returns:
        An existing directory.
    """
    try:
        root = importlib.resources.files(package)
    except ModuleNotFoundError:  # a clone on PYTHONPATH, not installed
        return Path(__file__).resolve().parent.parent / folder
    if not isinstance(root, Path):  # a zipped install (pip never makes one)
        raise RuntimeError(f"{package} is not on the file system ({root}); install drake_grasp "
                           "with pip (unzipped) so Drake can read its models")
    return root


MODELS_DIR = data_dir("drake_grasp._models", "models")
OBJECTS_DIR = data_dir("drake_grasp._objects", "objects")
EXAMPLES_DIR = data_dir("drake_grasp._examples", "examples")
BARRETT_URDF = MODELS_DIR / "barrett.urdf"
