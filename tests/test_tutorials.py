"""The tutorial notebooks: committed without outputs, in sync with their generator, and each one
runs top to bottom in its small test mode (DRAKE_GRASP_TUTORIAL_TEST=1) without error.

The kernel is Jupyter's "python3". Its spec in this environment (ipykernel's, under
``sys.prefix/share/jupyter/kernels``) launches ``python``, which jupyter_client replaces by
``sys.executable``; a spec elsewhere on the Jupyter path (e.g. ``~/.local/share/jupyter``) could
shadow it and start another interpreter, so a first cell injected here asserts that the kernel
runs this interpreter. ``PYTHONPATH`` gets the repository so that an uninstalled checkout works.
"""

import importlib.util
import os
import pathlib
import sys

import nbformat
import pytest
from nbclient import NotebookClient
from nbformat.v4 import new_code_cell


REPO_ROOT = pathlib.Path(__file__).resolve().parent.parent  # the clone (tests run from it)
TUTORIALS = REPO_ROOT / "tutorials"
EXPECTED = ["01_force_closure.ipynb", "02_barrett_hand.ipynb", "03_plan_a_grasp.ipynb",
            "04_your_own_mesh.ipynb", "05_your_own_hand.ipynb"]


def _generator():
    spec = importlib.util.spec_from_file_location("make_tutorials", TUTORIALS / "make_tutorials.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_tutorial_is_listed():
    assert sorted(p.name for p in TUTORIALS.glob("*.ipynb")) == EXPECTED
    index = (TUTORIALS / "README.md").read_text(encoding="utf-8")
    for name in EXPECTED:
        assert name in index, f"tutorials/README.md does not list {name}"


@pytest.mark.parametrize("name", EXPECTED)
def test_committed_without_outputs(name):
    nb = nbformat.read(TUTORIALS / name, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, f"{name} has no code cell"
    for k, cell in enumerate(code):
        assert cell.execution_count is None, f"{name}: code cell {k} has an execution count"
        assert cell.outputs == [], f"{name}: code cell {k} has outputs; clear them"
    assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.startswith("# ")


@pytest.mark.parametrize("name", EXPECTED)
def test_generator_in_sync(name):
    expected = _generator().text(name)
    assert (TUTORIALS / name).read_text(encoding="utf-8") == expected, (
        f"{name} differs from tutorials/make_tutorials.py; edit the generator and run it")


@pytest.mark.parametrize("name", EXPECTED)
def test_tutorial_runs(name, monkeypatch, tmp_path):
    monkeypatch.setenv("DRAKE_GRASP_TUTORIAL_TEST", "1")
    monkeypatch.setenv("DRAKE_GRASP_CACHE", str(tmp_path / "cache"))  # user meshes' pieces
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # what the notebooks write goes here
    path = os.environ.get("PYTHONPATH")
    monkeypatch.setenv("PYTHONPATH", str(REPO_ROOT) + (os.pathsep + path if path else ""))
    nb = nbformat.read(TUTORIALS / name, as_version=4)
    nb.cells.insert(0, new_code_cell(
        f"import sys\nassert sys.executable == {sys.executable!r}, "
        f"f'the python3 kernel runs {{sys.executable}}, not the test interpreter'"))
    client = NotebookClient(nb, timeout=300, kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(TUTORIALS)}})
    client.execute()  # raises CellExecutionError naming the failing cell
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors
    left = sorted(p.name for p in tmp_path.glob("drake_grasp_*"))
    assert not left, f"{name} leaves temporary folders behind: {left}"
