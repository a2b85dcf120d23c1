"""The analysis CLI: python -m drake_grasp.analyze (drake_grasp.analyze)."""

import json
import math
import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_grasp.analyze import main
from drake_grasp.paths import EXAMPLES_DIR

REPO_ROOT = pathlib.Path(__file__).resolve().parent.parent  # the clone (tests run from it)
LIU = EXAMPLES_DIR / "liu_grasp.json"
KEYS = {"force_closure", "q_lp", "r_ball", "condition_16", "lp_status", "hull_force_closure",
        "ray_shooting_force_closure", "solver", "time_s"}


def run_module(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    return subprocess.run([sys.executable, "-m", "drake_grasp.analyze", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO_ROOT, env=env, timeout=120)


def test_module_entry_point_prints_one_json_object():
    proc = run_module(LIU, "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)  # exactly one object: json.loads rejects trailing data
    assert KEYS <= report.keys()
    assert report["force_closure"] is True and report["q_lp"] > 0 and report["r_ball"] > 0
    assert report["hull_force_closure"] and report["ray_shooting_force_closure"]


def test_module_bad_input_exits_2_with_one_line():
    proc = run_module(REPO_ROOT / "no_such_file.json")
    assert proc.returncode == 2
    assert proc.stdout == "" and len(proc.stderr.strip().splitlines()) == 1
    assert "no_such_file.json" in proc.stderr


def test_not_fc_at_mu_03(capsys):
    assert main([str(LIU), "--mu", "0.3", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["force_closure"] is False and report["q_lp"] is None and report["r_ball"] == 0
    assert report["failed"] == "lp_infeasible" and report["condition_16"] is True
    assert report["hull_force_closure"] is False and report["ray_shooting_force_closure"] is False


def test_flags_override_the_file_and_reproduce_table_1(capsys):
    assert main([str(LIU), "--edges", "20", "--edge-scaling", "unit", "--reduction-point", "3", "--solver", "clp",
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["edges"] == 20 and report["solver"] == "clp" and report["reduction_point"] == 3
    assert round(report["q_lp"], 3) == 3.109
    assert [round(q, 3) for q in report["q_lp_per_reduction_point"]] == [7.758, 12.443, 8.562, 3.109]


def test_readable_summary(capsys):
    assert main([str(LIU)]) == 0
    out = capsys.readouterr().out
    assert "Q_LP" in out and "r_ball" in out and "not FC" not in out


def write(tmp_path, text):
    path = tmp_path / "contacts.json"
    path.write_text(text)
    return str(path)


GOOD_POINTS = "[[2,0,0],[0,1.5,0],[0,0,2],[1.2,-2,0]]"
GOOD_NORMALS = "[[-1,0,0],[0,-1,0],[0,0,-1],[0,1,0]]"


@pytest.mark.parametrize(
    "content, flags, fragment",
    [
        ("{not json", [], "not valid JSON"),
        ('{"normals": ' + GOOD_NORMALS + ', "mu": 0.5}', [], "'points'"),
        ('{"points": [[1,2],[3,4]], "normals": [[1,0],[0,1]], "mu": 0.5}', [], "shape"),
        ('{"points": ' + GOOD_POINTS + ', "normals": [[-1,0,0],[0,-1,0],[0,0,-1]], "mu": 0.5}', [], "shape"),
        ('{"points": [[NaN,0,0],[0,1.5,0],[0,0,2],[1.2,-2,0]], "normals": ' + GOOD_NORMALS + ', "mu": 0.5}', [],
         "NaN"),
        ('{"points": ' + GOOD_POINTS + ', "normals": [[0,0,0],[0,-1,0],[0,0,-1],[0,1,0]], "mu": 0.5}', [],
         "zero length"),
        ('{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + ', "mu": 0.5}', ["--mu", "0"], "mu"),
        ('{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + ', "mu": -1}', [], "mu"),
        ('{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + '}', [], "mu"),
        ('{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + ', "mu": 0.5}', ["--edges", "2"], "edges"),
        ('{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + ', "mu": 0.5}', ["--reduction-point", "4"],
         "reduction point"),
        ('{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + ', "mu": 0.5}', ["--radius", "-1"], "radius"),
        ('[1, 2, 3]', [], "JSON object"),
        ('{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + ', "mu": 0.5}', ["--edges", "200"],
         "[3, 64]"),
        ('{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + ', "mu": 1e9}', [], "(0, 10]"),
        ('{"points": [["a","b","c"]], "normals": [[0,0,1]], "mu": 0.5}', [], "lists of numbers"),
    ],
)
def test_bad_input_exits_2_naming_the_problem(tmp_path, capsys, content, flags, fragment):
    assert main([write(tmp_path, content), *flags, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0]


def test_file_settings_are_used(tmp_path, capsys):
    text = '{"points": ' + GOOD_POINTS + ', "normals": ' + GOOD_NORMALS + ', "mu": 0.3, "edges": 12, "radius": 2.0}'
    assert main([write(tmp_path, text), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["mu"], report["edges"], report["radius"]) == (0.3, 12, 2.0)
    assert report["force_closure"] is False and not math.isnan(report["time_s"])


def test_many_contacts_are_refused_before_any_work(tmp_path, capsys):
    rng = np.random.default_rng(0)
    u = rng.normal(size=(500, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    path = tmp_path / "many.json"
    path.write_text(json.dumps({"points": (0.05 * u).tolist(), "normals": (-u).tolist(), "mu": 0.5}))
    start = time.perf_counter()
    assert main([str(path)]) == 2
    assert time.perf_counter() - start < 1.0  # refused up front, not after minutes of qhull
    err = capsys.readouterr().err.strip()
    assert err.startswith("python -m drake_grasp.analyze: error: 500 contacts × 8 edges = 4000")
    assert "at most 64 contacts" in err and "\n" not in err


def test_usage_error_is_one_line_like_the_planner(capsys):
    assert main(["--mu"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("python -m drake_grasp.analyze: error: ")
