"""Where the repository's data lives: the hand model and the object library."""

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = REPO_ROOT / "models"
OBJECTS_DIR = REPO_ROOT / "objects"
EXAMPLES_DIR = REPO_ROOT / "examples"
BARRETT_URDF = MODELS_DIR / "barrett.urdf"
