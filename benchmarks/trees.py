"""Git helpers the benchmarks share: an older commit's worktree, and what a result was measured on."""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def worktree(commit: str) -> Path:
    """A detached git worktree of ``commit`` under ``$TMPDIR`` (made once, then reused)."""
    short = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", commit], check=True,
                           capture_output=True, text=True).stdout.strip()
    path = Path(tempfile.gettempdir()) / f"drake_grasp-{short}"
    if not (path / "drake_grasp").is_dir():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), short],
                       check=True, capture_output=True)
    return path


def commit_of(tree: Path = ROOT) -> str:
    """The short hash of ``tree``'s HEAD."""
    return subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip()


def dirty(tree: Path = ROOT) -> bool:
    """Whether ``tree``'s drake_grasp/ has uncommitted changes."""
    return bool(subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "drake_grasp"],
                               capture_output=True, text=True).stdout.strip())
