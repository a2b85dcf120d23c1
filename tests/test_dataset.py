"""The dataset runner: process pool and Ray agree byte for byte, resume after a kill, a bad
mesh is recorded and skipped, grasps are distinct, the DexGraspBench export reads back.

Small on purpose (1 SA iteration, 2 seeds, 2 real objects): the whole module takes ~30 s,
most of it Ray's start-up (one cluster for the module).
"""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_grasp import dataset
from drake_grasp.selection import Distinctness, near

K = 4
SEEDS = ("0", "1")


@pytest.fixture(scope="module")
def objects(tmp_path_factory):
    d = tmp_path_factory.mktemp("objects")
    (d / "broken.obj").write_text("this is not a mesh\n")
    return ["cube", "sphere", str(d / "broken.obj")]


def argv(objects, out, *extra):
    return ["--objects", *objects, "--grasps-per-object", str(K), "--seeds", *SEEDS,
            "--iterations", "1", "--out", str(out), "--no-progress", *extra]


@pytest.fixture(scope="module")
def reference(objects, tmp_path_factory):
    """The process-pool dataset (2 workers), with the DexGraspBench export."""
    out = tmp_path_factory.mktemp("pool")
    assert dataset.main(argv(objects, out, "--workers", "2", "--dexgraspbench")) == 0
    return out


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")  # the [test] extra installs it; see pyproject.toml
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def files(out):
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.jsonl"))}


def test_pool_writes_ranked_distinct_grasps_and_records_the_bad_mesh(reference, capsys):
    assert sorted(files(reference)) == ["cube.jsonl", "sphere.jsonl"]
    error = json.loads((reference / "broken.error.json").read_text())
    assert "broken.obj" in error["reason"]
    summary = json.loads((reference / "summary.json").read_text())
    assert summary["done"] == 2 and [f["object"] for f in summary["failed"]] == ["broken"]
    assert summary["grasps"] == summary["fc_grasps"] > 0
    assert not (reference / dataset.PARTIAL_DIR).exists()
    t = Distinctness()
    for name in ("cube", "sphere"):
        header, grasps = dataset.read_object_file(reference / f"{name}.jsonl")
        assert header["grasps"] == len(grasps) and 1 <= len(grasps) <= K
        assert (header["reason"] is None) == (len(grasps) == K)
        assert [g["rank"] for g in grasps] == list(range(1, len(grasps) + 1))
        assert [g["q_lp"] for g in grasps] == sorted(g["q_lp"] for g in grasps)
        assert grasps[0]["q_lp"] == min(s["best"] for s in header["seeds"])  # the best is kept
        X = np.array([g["X_OH"] for g in grasps])
        q = np.array([[g["joints"][k] for k in sorted(g["joints"])] for g in grasps])
        for i in range(1, len(grasps)):
            assert not near(X[i], q[i], X[:i], q[:i], t).any()
        for g in grasps:
            assert g["force_closure"] and g["r_ball"] > 0
            assert all(abs(v) < 1e-12 for k, v in g["pregrasp_joints"].items() if "proximal" in k)
            for k, v in g["joints"].items():
                if "proximal" in k:
                    assert g["squeeze_joints"][k] == pytest.approx(
                        min(v + dataset.SQUEEZE["revolute"], 0.8 * np.pi))
                if "distal" in k:  # follows its proximal joint by 1/3 (eq. 23)
                    step = g["squeeze_joints"][k.replace("distal", "proximal")] - \
                        g["joints"][k.replace("distal", "proximal")]
                    assert g["squeeze_joints"][k] == pytest.approx(
                        min(v + step / 3, np.pi / 4 + 0.8 * np.pi / 3))
                    assert g["pregrasp_joints"][k] == pytest.approx(np.pi / 4)


def test_ray_matches_the_process_pool_byte_for_byte(reference, objects, ray_cluster, tmp_path):
    assert dataset.main(argv(objects, tmp_path, "--ray")) == 0
    assert files(tmp_path) == files(reference)
    assert json.loads((tmp_path / "summary.json").read_text())["backend"] == "ray"


def test_rerun_skips_finished_objects(reference, objects, capsys):
    before = {p.name: p.stat().st_mtime_ns for p in reference.glob("*.jsonl")}
    assert dataset.main(argv(objects, reference, "--workers", "1")) == 0
    assert {p.name: p.stat().st_mtime_ns for p in reference.glob("*.jsonl")} == before
    out = capsys.readouterr().out
    assert "2 already done" in out and "broken" in out  # the bad mesh is tried again


def test_resume_after_kill_gives_the_same_dataset(reference, objects, tmp_path):
    cmd = [sys.executable, "-m", "drake_grasp.dataset", *argv(objects, tmp_path, "--workers", "1")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".partial/*/seed-*.json")) and time.monotonic() < deadline:
            assert proc.poll() is None, "the run finished before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the run and its worker
        proc.wait()
    assert list(tmp_path.glob(".partial/*/seed-*.json")), "killed before any seed finished"
    assert not list(tmp_path.glob(".*.tmp"))  # nothing half-written under a final name
    assert dataset.main(argv(objects, tmp_path, "--workers", "2")) == 0
    assert files(tmp_path) == files(reference)


def test_settings_mismatch_is_refused(reference, objects, capsys):
    code = dataset.main(argv(objects, reference, "--workers", "1", "--iterations", "2"))
    assert code == 2
    assert "other settings" in capsys.readouterr().err


def test_dexgraspbench_export_reads_back(reference):
    header, grasps = dataset.read_object_file(reference / "cube.jsonl")
    for g in grasps:
        data = np.load(reference / "dexgraspbench" / "cube" / f"{g['rank']}.npy",
                       allow_pickle=True).item()
        assert data["obj_path"] == header["object"]["source"] and data["obj_scale"] == 1.0
        assert data["obj_pose"].tolist() == [0, 0, 0, 1, 0, 0, 0]
        X = np.array(g["X_FH"])
        pose = data["grasp_pose"]
        assert np.allclose(pose[:3], X[:3, 3])
        w, x, y, z = pose[3:]
        assert np.allclose(Rotation.from_quat([x, y, z, w]).as_matrix(), X[:3, :3], atol=1e-9)
        names = data["joint_names"]
        assert data["grasp_qpos"].tolist() == [g["joints"][n] for n in names]
        assert data["squeeze_qpos"].tolist() == [g["squeeze_joints"][n] for n in names]
        assert data["pregrasp_qpos"].tolist() == [g["pregrasp_joints"][n] for n in names]


def test_bad_settings_are_one_line(capsys, tmp_path):
    assert dataset.main(["--objects", "cube", "--grasps-per-object", "0", "--out",
                         str(tmp_path)]) == 2
    assert "--grasps-per-object" in capsys.readouterr().err
    assert dataset.main(["--objects", "cube", "--seeds", "1", "1", "--out", str(tmp_path)]) == 2
    assert "repeats" in capsys.readouterr().err


def test_validate_records_the_physics_verdict_of_every_grasp(tmp_path, capsys):
    assert dataset.main(["--objects", "cube", "--grasps-per-object", "2", "--iterations", "1",
                         "--out", str(tmp_path), "--workers", "1", "--validate", "gravity6",
                         "--no-progress"]) == 0
    header, grasps = dataset.read_object_file(tmp_path / "cube.jsonl")
    assert header["settings"]["validate"] == "gravity6" and grasps
    for g in grasps:
        v = g["validation"]
        assert v["protocol"] == "gravity6" and v["check"]["holds"] == v["holds"]
        assert v["score"] == sum(d["passed"] for d in v["check"]["directions"])
        assert "time_s" not in v["check"]  # the file does not depend on the machine
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["validated"] == sum(g["validation"]["holds"] for g in grasps)
    assert "hold in physics" in capsys.readouterr().out
    assert dataset.main(["--objects", "cube", "--out", str(tmp_path), "--validate",
                         "nonsense"]) == 2


def test_pregrasp_and_squeeze_of_a_prismatic_gripper():
    from drake_grasp.hands import load_hand_description

    desc = load_hand_description("gripper")
    closing = {c.joint: c for c in desc.closing}
    joints = {j: 0.5 * (closing[j].open + closing[j].closed) if j in closing else 0.0
              for j in desc.joint_names}
    pre = dataset.pregrasp_joints(joints, desc)
    squeeze = dataset.squeeze_joints(joints, desc)
    for j, c in closing.items():
        assert pre[j] == c.open
        assert abs(squeeze[j] - joints[j]) == pytest.approx(dataset.SQUEEZE["prismatic"])
        assert (squeeze[j] - joints[j]) * (c.closed - c.open) > 0  # toward closed
        near_closed = dict(joints, **{j: c.closed})
        assert dataset.squeeze_joints(near_closed, desc)[j] == c.closed  # never past closed
