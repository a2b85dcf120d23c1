"""A normal (non-editable) install works: the wheel carries the models, objects and pieces.

The wheel is built from this clone, installed with ``--no-deps`` into a fresh venv whose only
other entry on ``sys.path`` is this interpreter's site-packages (for Drake, trimesh, ...:
installing them again would download ~300 MB per run), and the planner runs from another
directory on a shipped object and on a user STL in millimetres. Nothing may be written inside
the installed package; the user mesh's pieces go to the user's cache.
"""

from __future__ import annotations

import os
import pathlib
import re
import shutil
import subprocess
import sys
import sysconfig

import numpy as np
import trimesh

REPO_ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_pyproject_lists_every_subpackage():
    """packages is an explicit list (mapped data folders cannot be found): it must be complete."""
    text = (REPO_ROOT / "pyproject.toml").read_text()
    listed = set(re.findall(r'"(drake_grasp[\w.]*)"', re.search(r"^packages = \[(.*?)\]", text,
                                                                 re.M | re.S).group(1)))
    found = {".".join(p.relative_to(REPO_ROOT).parts) for p in (REPO_ROOT / "drake_grasp").rglob("*")
             if p.is_dir() and (p / "__init__.py").is_file()} | {"drake_grasp"}
    data = {"drake_grasp._models", "drake_grasp._objects", "drake_grasp._examples"}
    assert listed == found | data


def _files(root: pathlib.Path) -> dict[str, int]:
    return {str(p.relative_to(root)): p.stat().st_size for p in root.rglob("*") if p.is_file()}


def _l_bracket_stl_mm(path: pathlib.Path) -> None:
    """A non-convex L bracket, 80 x 20 x 70 mm, written in millimetres (needs decomposing)."""
    outline = np.array([[-40, 0], [40, 0], [40, 20], [-20, 20], [-20, 70], [-40, 70]], float)
    mesh = trimesh.creation.extrude_triangulation(
        outline, np.array([[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]]), height=20.0)
    mesh.export(path)


def test_wheel_installs_and_plans_from_another_directory(tmp_path):
    dist, venv, work = tmp_path / "dist", tmp_path / "venv", tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "DRAKE_GRASP_CACHE", "VIRTUAL_ENV")}
    env.update(HOME=str(tmp_path / "home"), XDG_CACHE_HOME=str(tmp_path / "xdg"),
               PIP_DISABLE_PIP_VERSION_CHECK="1")

    def run(*cmd, cwd=work, timeout=600):
        proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True,
                              text=True, timeout=timeout)
        assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
        return proc

    # build from a copy of the files git knows (as a fresh clone has them): an in-tree build
    # would leave build/ and *.egg-info in the clone
    clone = tmp_path / "clone"
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=REPO_ROOT, capture_output=True)
    if listed.returncode == 0:
        for name in filter(None, listed.stdout.decode().split("\0")):
            if (REPO_ROOT / name).is_file():
                (clone / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(REPO_ROOT / name, clone / name)
    else:  # not a git checkout (an unpacked archive): everything but the build by-products
        shutil.copytree(REPO_ROOT, clone, ignore=shutil.ignore_patterns(
            ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
            ".cache", "out"))
    run(sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", dist, clone)
    (wheel,) = dist.glob("drake_grasp-*.whl")
    run(sys.executable, "-m", "venv", venv)
    python = venv / "bin" / "python"
    run(python, "-m", "pip", "install", "-q", "--no-deps", wheel)
    site = pathlib.Path(run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])")
                        .stdout.strip())
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "_drake_grasp_test_deps.pth").write_text("\n".join(sorted(deps)) + "\n")
    package = site / "drake_grasp"
    where = run(python, "-c", "import drake_grasp.paths as p; print(p.__file__); "
                "print(p.BARRETT_URDF.is_file(), (p.OBJECTS_DIR / 'scenes.json').is_file())")
    assert where.stdout.split() == [str(package / "paths.py"), "True", "True"]
    before = _files(site)

    shipped = run(python, "-m", "drake_grasp.plan", "--object", "plane.obj", "--iterations", "2",
                  "--seed", "0", timeout=300)
    assert shipped.stdout.startswith("plane: Q_LP")
    stl = work / "bracket_mm.stl"
    _l_bracket_stl_mm(stl)
    user = run(python, "-m", "drake_grasp.plan", "--object", stl, "--scale", "0.001",
               "--iterations", "2", "--seed", "0", timeout=300)
    assert user.stdout.startswith("bracket_mm: Q_LP")
    assert "decomposing" in user.stderr  # said what it was doing
    cached = list((tmp_path / "xdg" / "drake_grasp").glob("*.npz"))
    assert len(cached) == 1  # the bracket's pieces, in the user's cache
    assert _files(site) == before  # nothing written into site-packages
