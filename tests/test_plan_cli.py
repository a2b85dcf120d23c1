"""The planner CLI: input validation, exit codes, the result.json layout, atomic writing.

Most tests swap ``drake_grasp.scene`` / ``drake_grasp.grasping`` for a small analytic stand-in
that honours the simulation contract (``GraspSimulator.run`` / ``evaluate_posture``), so they
test the planner's own bookkeeping (best grasp, counts, frames, Ctrl-C) in milliseconds. The
end-to-end run with the real Drake simulation is ``test_plane_end_to_end``.
"""

import dataclasses
import json
import math
import pathlib
import subprocess
import sys
import types

import numpy as np
import pytest
import trimesh

from drake_grasp import plan as plan_module
from drake_grasp.results import pose_in_object_frame, write_atomically

REPO_ROOT = pathlib.Path(__file__).resolve().parent.parent  # the clone (tests run from it)
OFFSET = np.array([0.5, -0.2, 0.1])  # the test box's centre in its file's coordinates


# ------------------------------------------------------------------ an analytic simulator


@dataclasses.dataclass(frozen=True)
class FakeConfig:
    mu: float = 1.0
    edges: int = 8
    d_back: float = 0.005
    approach_tolerance: float = 5e-4
    contact_model: str = "point"


@dataclasses.dataclass(frozen=True)
class FakeContact:
    p_OC: np.ndarray
    n_OC: np.ndarray
    link: str


def fake_joints(spread):
    return {"spread_joint": float(spread), "finger_joint": 0.3}


@dataclasses.dataclass
class FakeGrasp:
    X_OH: np.ndarray
    joints: dict
    contacts: tuple
    q_lp: float
    force_closure: bool
    r_ball: float | None = None
    preshape: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1))
    preshape_names: tuple = ("spread",)


@dataclasses.dataclass
class FakeOutcome:
    grasps: tuple
    tested: int
    fc: int
    collided: bool

    @property
    def best(self):  # the stand-in gives one grasp per posture
        return self.grasps[0]


class FakeScene:
    def __init__(self, obj, environment=(), hand=None):
        self.obj, self.environment = obj, tuple(environment)
        desc = hand if hand is not None else types.SimpleNamespace(
            name="barrett", source="barrett", palm=types.SimpleNamespace(frame="palm"))
        self.hand = types.SimpleNamespace(desc=desc, preshape_lower=np.zeros(1),
                                          preshape_upper=np.full(1, np.pi))


class FakeSimulator:
    """Grasp quality is a smooth function of the palm pose; FC where its origin has x > -0.1."""

    log: list = []  # every outcome run() returned, in order
    interrupt_at: int | None = None  # raise KeyboardInterrupt on this call (1-based)
    never_fc = False

    def __init__(self, scene, config):
        self.scene, self.config = scene, config
        from drake_grasp.posture import approach_radius
        self.radius = float(scene.obj.radius)
        self.rho_h = approach_radius(scene.obj.radius, 0.22)

    def run(self, x_sp):
        if FakeSimulator.interrupt_at == len(FakeSimulator.log) + 1:
            raise KeyboardInterrupt
        from drake_grasp.posture import palm_pose
        X_OH = palm_pose(x_sp, self.rho_h)
        grasp = self.evaluate_posture(X_OH, fake_joints(x_sp[2]))
        grasp.preshape = np.array([float(x_sp[2])])
        outcome = FakeOutcome((grasp,), tested=3, fc=int(grasp.force_closure), collided=False)
        FakeSimulator.log.append(outcome)
        return outcome

    def evaluate_posture(self, X_OH, joints):
        o = X_OH[:3, 3]
        fc = (o[0] > -0.1) and not FakeSimulator.never_fc
        q = 0.7 + float(np.sum((o / self.rho_h - [1.0, 0.0, 0.0]) ** 2)) + 0.1 * joints["spread_joint"]
        r = self.scene.obj.radius
        contacts = tuple(FakeContact(p_OC=r * X_OH[:3, k] * (1 + 0.1 * k), n_OC=-X_OH[:3, k], link=f"link{k}")
                         for k in range(3))
        return FakeGrasp(X_OH.copy(), dict(joints), contacts, q if fc else math.inf, fc)


class FakeViewer:
    """Stands in for drake_grasp.viz.GraspViewer: records what the planner asked it to draw."""

    def __init__(self, meshcat=None):
        self.calls = []

    def __getattr__(self, name):  # show_object, show_environment, show_grasp, ...
        return lambda *args, **kwargs: self.calls.append(name)

    def recorder(self, scene):
        viewer = self

        class Recorder:
            def __call__(self, iteration, grasp, best):
                viewer.calls.append("step")

            def finish(self):
                viewer.calls.append("replay")

        return Recorder()

    def static_html(self):
        return "<html>" + " ".join(self.calls) + "</html>"


@pytest.fixture
def fake_sim(monkeypatch, tmp_path):
    scene = types.ModuleType("drake_grasp.scene")
    scene.GraspScene = FakeScene
    grasping = types.ModuleType("drake_grasp.grasping")
    grasping.GraspSimulator, grasping.SimulationConfig = FakeSimulator, FakeConfig
    monkeypatch.setitem(sys.modules, "drake_grasp.scene", scene)
    monkeypatch.setitem(sys.modules, "drake_grasp.grasping", grasping)
    viz = types.ModuleType("drake_grasp.viz")
    viz.GraspViewer = FakeViewer
    viz.LOCALHOST = "127.0.0.1"
    viz.start_meshcat = lambda *args, **kwargs: None
    monkeypatch.setattr(plan_module, "_viz", lambda: viz)
    monkeypatch.setenv("DRAKE_GRASP_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(FakeSimulator, "log", [])
    monkeypatch.setattr(FakeSimulator, "interrupt_at", None)
    monkeypatch.setattr(FakeSimulator, "never_fc", False)
    return FakeSimulator


@pytest.fixture
def box(tmp_path):
    """An 80×60×50 mm box whose centre of mass sits at OFFSET in its file."""
    mesh = trimesh.creation.box(extents=[0.08, 0.06, 0.05])
    mesh.apply_translation(OFFSET)
    path = tmp_path / "box.obj"
    mesh.export(path)
    return path


def run_main(capsys, *argv):
    code = plan_module.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def error_line(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


# ------------------------------------------------------------------ bad input → exit 2


@pytest.fixture
def bad_files(tmp_path):
    (tmp_path / "empty.obj").write_bytes(b"")
    (tmp_path / "garbage.obj").write_text("this is not a mesh\n")
    mm = trimesh.creation.box(extents=[80.0, 60.0, 50.0])  # millimetres
    mm.export(tmp_path / "box_mm.obj")
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "meshes").mkdir()
    (tmp_path / "nan_face.obj").write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 nan\n")
    two = trimesh.creation.box(extents=[0.05] * 3)
    (two + two.copy().apply_translation([0.1, 0, 0])).export(tmp_path / "two_boxes.obj")
    return tmp_path


BAD = [
    (["--object", "{d}/missing.obj"], "missing.obj"),
    (["--object", "{d}/empty.obj"], "empty"),
    (["--object", "{d}/garbage.obj"], "garbage.obj"),
    (["--object", "{d}/box_mm.obj"], "--scale"),
    (["--object", "plane.obj", "--mu", "0"], "mu"),
    (["--object", "plane.obj", "--mu", "-0.5"], "mu"),
    (["--object", "plane.obj", "--mu", "nan"], "--mu"),
    (["--object", "plane.obj", "--scale", "inf"], "--scale"),
    (["--object", "plane.obj", "--scale", "0"], "scale"),
    (["--object", "plane.obj", "--edges", "2"], "edges"),
    (["--object", "plane.obj", "--edges", "8.5"], "--edges"),
    (["--object", "plane.obj", "--edges", "1000"], "[3, 64]"),
    (["--object", "plane.obj", "--mu", "1e9"], "(0, 10]"),
    (["--object", "{d}/meshes"], "is a directory"),
    (["--object", "{d}/nan_face.obj"], "cannot parse"),
    (["--object", "{d}/two_boxes.obj"], "2 separate bodies"),
    (["--object", "aeroplane"], "cube, cylinder"),
    (["--object", "plane.obj", "--meshcat-host", "0.0.0.0"], "needs --meshcat"),
    (["--object", "plane.obj", "--iterations", "0"], "iterations"),
    (["--object", "plane.obj", "--iterations", "-3"], "iterations"),
    (["--object", "plane.obj", "--iterations", "many"], "--iterations"),
    (["--object", "plane.obj", "--seed", "-1"], "seed"),
    (["--object", "plane.obj", "--objective", "volume"], "--objective"),
    (["--object", "plane.obj", "--out", "{d}/a_file/sub"], "not a directory"),
    (["--object", "plane.obj", "--out", "{d}/a_file"], "not a directory"),
    (["--scale", "1"], "--object"),
    (["--object", "plane.obj", "--time-limit", "0"], "time limit (--time-limit)"),
    (["--object", "plane.obj", "--time-limit", "nan"], "--time-limit"),
    (["--object", "plane.obj", "--evaluations", "0"], "evaluations (--evaluations)"),
]


@pytest.mark.parametrize("argv, needle", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(capsys, bad_files, argv, needle):
    out_dir = bad_files / "out"
    argv = [a.format(d=bad_files) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(out_dir)]
    before = sorted(p.name for p in bad_files.iterdir())
    code, out, err = run_main(capsys, *argv)
    assert code == 2
    line = error_line(err)
    assert line.startswith("python -m drake_grasp.plan: error: ") and needle in line, line
    assert "table" not in line.split("one of:")[-1]  # environments are not objects to grasp
    assert out == ""
    assert sorted(p.name for p in bad_files.iterdir()) == before  # no out dir, no temp files


def test_bad_input_through_python_dash_m():
    proc = subprocess.run([sys.executable, "-m", "drake_grasp.plan", "--object", "plane.obj",
                           "--edges", "1"], cwd=REPO_ROOT, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert "edges" in error_line(proc.stderr) and proc.stdout == ""


def test_help_is_the_module_docstring(capsys):
    code, out, _ = run_main(capsys, "--help")
    assert code == 0
    assert "result.json" in out and "center_of_mass" in out and "--objective" in out


def test_config_validation_names_the_field():
    with pytest.raises(plan_module.InputError, match="mu"):
        plan_module.PlanConfig("plane", mu=float("nan")).validate()
    with pytest.raises(plan_module.InputError, match="edges"):
        plan_module.PlanConfig("plane", edges=True).validate()
    with pytest.raises(plan_module.InputError, match="environment"):
        plan_module.PlanConfig("plane", environment="table").validate()
    plan_module.PlanConfig("plane", mu=0.5, edges=3, iterations=1, seed=0).validate()


def test_defaults_come_from_their_owners():
    config = plan_module.PlanConfig("plane")
    assert config.annealing_params() == plan_module.AnnealingParams()
    assert config.simulation_config(FakeConfig) == FakeConfig()
    assert plan_module.PlanConfig("plane", iterations=3).annealing_params().iterations == 3
    assert plan_module.PlanConfig("plane", mu=0.3).simulation_config(FakeConfig).mu == 0.3


# ------------------------------------------------------------------ atomic writing


def test_failed_write_leaves_existing_files_and_no_temporaries(tmp_path):
    (tmp_path / "result.json").write_text("old")

    def fail(path):
        path.write_text("partial")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write_atomically(tmp_path, {"result.json": lambda p: p.write_text("new"),
                                    "quality.png": fail})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]
    assert (tmp_path / "result.json").read_text() == "old"
    write_atomically(tmp_path, {"result.json": lambda p: p.write_text("new")})
    assert (tmp_path / "result.json").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]


# ------------------------------------------------------------------ the planner's bookkeeping


def read_result(out_dir):
    return json.loads((out_dir / "result.json").read_text())


def test_result_layout_frames_and_reevaluation(capsys, fake_sim, box, tmp_path):
    out_dir = tmp_path / "run"
    code, out, err = run_main(capsys, "--object", box, "--iterations", 6, "--seed", 11,
                              "--out", out_dir)
    assert code == 0, err
    result = read_result(out_dir)
    for key in ("object", "params", "seed", "best", "q_lp", "r_ball", "time_s",
                "tested_grasps", "fc_grasps", "history", "frame", "center_of_mass"):
        assert key in result
    assert sorted(p.name for p in out_dir.iterdir()) == ["quality.png", "result.json",
                                                         "scene.html"]
    html = (out_dir / "scene.html").read_text()  # --out alone writes the page, no --meshcat
    assert "show_object" in html and "show_grasp" in html and "replay" in html
    assert result["seed"] == 11 and result["params"]["iterations"] == 6
    assert result["params"]["mu"] == 1.0 and result["params"]["edges"] == 8
    assert result["params"]["annealing"]["iters_per_temperature"] == 5
    np.testing.assert_allclose(result["center_of_mass"], OFFSET, atol=1e-9)
    assert len(result["history"]) == 6
    assert result["evaluations"] == len(fake_sim.log) == 1 + 6 * 5
    assert result["tested_grasps"] == sum(o.tested for o in fake_sim.log)
    assert result["fc_grasps"] == sum(o.fc for o in fake_sim.log)

    # the best grasp is the best of everything simulated, first one on ties
    qs = [o.best.q_lp for o in fake_sim.log]
    best_run = fake_sim.log[int(np.argmin(qs))].best
    assert result["q_lp"] == min(qs) == result["best"]["q_lp"]
    assert [h["best"] for h in result["history"]][-1] == min(qs)

    # frames: the file's coordinates are the object's shifted by the centre of mass
    best = result["best"]
    X_OH = pose_in_object_frame(best, result["center_of_mass"])
    np.testing.assert_allclose(X_OH, best_run.X_OH, atol=1e-12)
    np.testing.assert_allclose(np.asarray(best["X_FH"])[:3, 3], best_run.X_OH[:3, 3] + OFFSET,
                               atol=1e-9)
    for c, ref in zip(best["contacts"], best_run.contacts):
        np.testing.assert_allclose(c["point"], ref.p_OC + OFFSET, atol=1e-9)
        np.testing.assert_allclose(c["normal"], ref.n_OC, atol=1e-12)
        assert c["link"] == ref.link

    # re-evaluating the recorded pose and angles reproduces Q_LP and the contacts
    sim = FakeSimulator(FakeScene(types.SimpleNamespace(radius=result["object"]["radius"])),
                        FakeConfig())
    assert best["joints"] == best_run.joints and best["preshape"] == {"spread": best_run.preshape[0]}
    assert not {"spread", "proximal", "distal"} & set(best)
    assert result["hand"] == {"name": "barrett", "description": "barrett", "palm_frame": "palm"}
    again = sim.evaluate_posture(X_OH, best["joints"])
    assert again.q_lp == pytest.approx(result["q_lp"], rel=1e-12)
    np.testing.assert_allclose([c.p_OC + OFFSET for c in again.contacts],
                               [c["point"] for c in best["contacts"]], atol=1e-9)

    # r_ball was computed at the end from the contacts (the stand-in gives none with q_lp)
    assert result["r_ball"] is not None and result["r_ball"] >= 0.0
    assert (out_dir / "quality.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = out.strip().splitlines()[-1]
    assert summary.startswith("box: Q_LP") and "tested grasps" in summary and "FC grasps" in summary


def test_same_seed_same_result(capsys, fake_sim, box, tmp_path):
    runs = []
    for name in ("a", "b"):
        code, _, err = run_main(capsys, "--object", box, "--iterations", 4, "--seed", 5,
                                "--out", tmp_path / name)
        assert code == 0, err
        r = read_result(tmp_path / name)
        for chain in r["chains"]:
            del chain["time_s"]
        runs.append({k: v for k, v in r.items() if not k.endswith("time_s")})
    assert runs[0] == runs[1]
    code, _, _ = run_main(capsys, "--object", box, "--iterations", 4, "--seed", 6,
                          "--out", tmp_path / "c")
    assert read_result(tmp_path / "c")["best"] != runs[0]["best"]


def test_json_on_stdout_matches_the_file(capsys, fake_sim, box, tmp_path):
    code, out, err = run_main(capsys, "--object", box, "--iterations", 2, "--seed", 1,
                              "--json", "--out", tmp_path / "j")
    assert code == 0, err
    printed = json.loads(out)
    assert printed == read_result(tmp_path / "j")
    assert "Q_LP" in err.strip().splitlines()[-1]  # the summary goes to stderr with --json


def test_ctrl_c_keeps_the_best_so_far(capsys, fake_sim, box, tmp_path):
    fake_sim.interrupt_at = 9
    code, out, err = run_main(capsys, "--object", box, "--seed", 2, "--out", tmp_path / "i")
    assert code == 0, err
    result = read_result(tmp_path / "i")
    assert result["interrupted"] is True and "interrupted" in out
    assert len(fake_sim.log) == 8 and result["evaluations"] == 8
    finite = [o.best.q_lp for o in fake_sim.log if o.best.force_closure]
    assert result["q_lp"] == min(finite)
    assert len(result["history"]) == 2  # level 1 complete, level 2 partial


def test_evaluation_budget_ends_the_search_with_the_best_so_far(capsys, fake_sim, box, tmp_path):
    code, out, err = run_main(capsys, "--object", box, "--seed", 2, "--evaluations", 7,
                              "--out", tmp_path / "e")
    assert code == 0, err
    result = read_result(tmp_path / "e")
    assert len(fake_sim.log) == 7 and result["evaluations"] == 7
    assert result["stopped"] == "evaluations" and result["interrupted"] is False
    assert result["params"]["max_evaluations"] == 7 and result["params"]["time_limit_s"] is None
    finite = [o.best.q_lp for o in fake_sim.log if o.best.force_closure]
    assert result["q_lp"] == min(finite)
    assert "stopped by the evaluations after 7 evaluations" in out


def test_time_limit_ends_the_search_and_the_evaluations_reproduce_it(capsys, fake_sim, box,
                                                                      tmp_path, monkeypatch):
    import time

    run = fake_sim.run

    def slow(self, x_sp):  # 20 ms per posture: a 0.3 s limit stops after ~15 of 351
        time.sleep(0.02)
        return run(self, x_sp)

    monkeypatch.setattr(fake_sim, "run", slow)
    code, _, err = run_main(capsys, "--object", box, "--seed", 4, "--time-limit", 0.3,
                            "--out", tmp_path / "t")
    assert code == 0, err
    timed = read_result(tmp_path / "t")
    assert timed["stopped"] == "time_limit" and timed["interrupted"] is False
    assert timed["params"]["time_limit_s"] == 0.3
    assert 1 <= timed["evaluations"] < 351 and len(fake_sim.log) == timed["evaluations"]
    assert 0.3 <= timed["time_s"] < 0.3 + 0.5  # stops before the first posture past the limit
    fake_sim.log.clear()
    code, _, err = run_main(capsys, "--object", box, "--seed", 4, "--evaluations",
                            timed["evaluations"], "--out", tmp_path / "r")
    assert code == 0, err
    again = read_result(tmp_path / "r")
    assert again["stopped"] == "evaluations" and again["evaluations"] == timed["evaluations"]
    assert again["best"] == timed["best"] and again["history"] == timed["history"]


def test_no_force_closure_grasp(capsys, fake_sim, box, tmp_path):
    fake_sim.never_fc = True
    code, out, err = run_main(capsys, "--object", box, "--iterations", 2, "--seed", 3,
                              "--out", tmp_path / "n")
    assert code == 0, err
    result = read_result(tmp_path / "n")
    assert result["best"] is None and result["q_lp"] is None and result["r_ball"] is None
    assert result["fc_grasps"] == 0 and result["tested_grasps"] == 3 * 11
    assert all(h["best"] is None for h in result["history"])
    assert "Q_LP —" in out


def test_r_ball_objective_maximizes_r_ball(capsys, fake_sim, box, tmp_path):
    code, _, err = run_main(capsys, "--object", box, "--iterations", 3, "--seed", 4,
                            "--objective", "r_ball", "--out", tmp_path / "r")
    assert code == 0, err
    result = read_result(tmp_path / "r")
    from drake_grasp.quality import WrenchSetting, r_ball_of

    setting = WrenchSetting(1.0, 8, result["object"]["radius"])
    rb = [r_ball_of(o.best, setting) for o in fake_sim.log if o.best.force_closure]
    assert result["params"]["objective"] == "r_ball"
    assert result["r_ball"] == max(rb) == result["history"][-1]["best"]


def test_library_call_with_progress_off_and_on_step(fake_sim, box):
    steps = []
    result = plan_module.plan(plan_module.PlanConfig(str(box), iterations=2, seed=0),
                              progress=False, on_step=lambda *a: steps.append(a))
    assert len(steps) == result.evaluations == 11
    assert [s[0] for s in steps] == [0] + [1] * 5 + [2] * 5
    assert steps[-1][2] is result.best
    stopped = plan_module.plan(plan_module.PlanConfig(str(box), iterations=5, seed=0),
                               progress=False, should_stop=lambda: len(fake_sim.log) >= 15)
    assert stopped.interrupted and stopped.evaluations == 4  # 11 from the first run


def test_non_watertight_mesh_warns_and_still_runs(capsys, fake_sim, tmp_path, monkeypatch):
    import drake_grasp.objects

    # CoACD on an open box takes ~1 min; this test is about the warning, so use the hull
    monkeypatch.setattr(drake_grasp.objects, "decompose_mesh", lambda mesh, params: [
        mesh.convex_hull])
    mesh = trimesh.creation.box(extents=[0.08, 0.06, 0.05])
    n = mesh.face_normals
    open_box = trimesh.Trimesh(mesh.vertices, mesh.faces[~((n[:, 0] > 0.9) | (n[:, 1] > 0.9))])
    open_box.export(tmp_path / "open_box.obj")
    code, _, err = run_main(capsys, "--object", tmp_path / "open_box.obj", "--iterations", 1,
                            "--seed", 0, "--out", tmp_path / "w")
    assert code == 0, err
    assert "watertight" in err
    assert (tmp_path / "w" / "result.json").exists()


def test_plane_end_to_end_reevaluates_to_the_recorded_grasp(capsys, tmp_path):
    """The real pipeline on the shipped plane: result.json replays to the same Q_LP/contacts."""
    from drake_grasp.grasping import GraspSimulator, SimulationConfig
    from drake_grasp.objects import load_object
    from drake_grasp.scene import GraspScene

    code, out, err = run_main(capsys, "--object", "plane.obj", "--iterations", 3, "--seed", 1,
                              "--out", tmp_path)
    assert code == 0, err
    assert out.startswith("plane: Q_LP ")
    result = read_result(tmp_path)
    best = result["best"]
    assert best is not None and result["q_lp"] is not None and math.isfinite(result["q_lp"])
    assert result["fc_grasps"] >= 1 and result["tested_grasps"] >= result["fc_grasps"]
    assert (tmp_path / "scene.html").stat().st_size > 10_000

    obj = load_object("plane.obj")
    sim = GraspSimulator(GraspScene(obj), SimulationConfig())
    again = sim.evaluate_posture(pose_in_object_frame(best, result["center_of_mass"]), best["joints"])
    assert again.q_lp == pytest.approx(result["q_lp"], rel=1e-6)
    got = sorted((c.link, tuple(np.asarray(c.p_OC) + result["center_of_mass"]))
                 for c in again.contacts)
    want = sorted((c["link"], tuple(c["point"])) for c in best["contacts"])
    assert [link for link, _ in got] == [link for link, _ in want]
    np.testing.assert_allclose([p for _, p in got], [p for _, p in want], atol=1e-7)


def test_load_result_reevaluates_the_best_grasp(capsys, tmp_path):
    from drake_grasp import load_result

    code, _, err = run_main(capsys, "--object", "cube", "--iterations", 2, "--seed", 3,
                            "--out", tmp_path)
    assert code == 0, err
    loaded = load_result(tmp_path / "result.json")
    assert loaded.object.name == "cube" and loaded.simulation.mu == 1.0
    again = loaded.reevaluate()
    assert again.q_lp == pytest.approx(loaded.data["q_lp"], rel=1e-6)
    assert len(again.contacts) == len(loaded.data["best"]["contacts"])


def test_load_result_rejects_a_file_that_is_not_a_result(tmp_path):
    from drake_grasp import InputError, load_result

    bad = tmp_path / "other.json"
    bad.write_text('{"points": []}')
    with pytest.raises(InputError, match="not a drake_grasp.plan result"):
        load_result(bad)
    with pytest.raises(InputError, match="does not exist"):
        load_result(tmp_path / "missing.json")


def test_cli_choices_are_the_simulation_s():
    """plan.py keeps Drake-free copies of the choices for argparse: they must not drift."""
    from drake_grasp import grasping, quality

    assert plan_module.OBJECTIVES is quality.OBJECTIVES
    assert plan_module.CONTACT_MODELS == grasping.CONTACT_MODELS


def test_patch_contact_model_from_the_cli(capsys, tmp_path):
    code, _, err = run_main(capsys, "--object", "cube", "--iterations", 1, "--seed", 0,
                            "--contact-model", "patch", "--out", tmp_path)
    assert code == 0, err
    assert read_result(tmp_path)["params"]["contact_model"] == "patch"
    code, _, err = run_main(capsys, "--object", "cube", "--contact-model", "blob")
    assert code == 2 and "--contact-model" in err


# ------------------------------------------------------------------ top K, warm API, chains


def test_top_k_grasps_are_distinct_ranked_and_start_with_the_best(capsys, fake_sim, box,
                                                                  tmp_path):
    from drake_grasp.selection import Distinctness, near, joint_vector

    code, _, err = run_main(capsys, "--object", box, "--iterations", 6, "--seed", 2, "--top", 4,
                            "--out", tmp_path)
    assert code == 0, err
    r = read_result(tmp_path)
    top = r["top"]
    assert 1 <= len(top) <= 4 and [t["rank"] for t in top] == list(range(1, len(top) + 1))
    assert top[0]["X_FH"] == r["best"]["X_FH"] and top[0]["q_lp"] == r["q_lp"]
    assert [t["q_lp"] for t in top] == sorted(t["q_lp"] for t in top)
    assert all(t["r_ball"] is not None and t["force_closure"] for t in top)
    t = Distinctness(**r["distinct"])
    X = np.array([x["X_FH"] for x in top])
    q = np.array([[x["joints"][k] for k in sorted(x["joints"])] for x in top])
    for i in range(1, len(top)):
        assert not near(X[i], q[i], X[:i], q[:i], t).any()


def test_warm_planner_plans_like_a_cold_plan(fake_sim, box):
    config = plan_module.PlanConfig(str(box), iterations=3, seed=4, top=3)
    cold = plan_module.plan(config, progress=False)
    planner = plan_module.Planner(plan_module.PlanConfig(str(box), iterations=3))
    warm = [planner.plan(seed=s, top=3, progress=False) for s in (7, 4)]
    assert warm[1].best_x_sp.tolist() == cold.best_x_sp.tolist()
    assert [r.cost for r in warm[1].top] == [r.cost for r in cold.top]
    assert warm[0].scene is warm[1].scene and warm[0].setup_time_s == warm[1].setup_time_s
    with pytest.raises(plan_module.InputError, match="mu"):
        planner.plan(mu=0.5)


def test_chain_seeds_start_with_the_seed_and_are_fixed():
    seeds = plan_module.chain_seeds(5, 4)
    assert seeds[0] == 5 and len(set(seeds)) == 4
    assert plan_module.chain_seeds(5, 2) == seeds[:2]


def test_two_workers_real_simulation(tmp_path):
    """Chain 0 is the one-process plan; the best is the best of the chains; deterministic."""
    config = plan_module.PlanConfig("cube", iterations=1, seed=3, top=3)
    one = plan_module.plan(config, progress=False)
    two = plan_module.plan(dataclasses.replace(config, workers=2), progress=False)
    assert [c.seed for c in two.chains] == plan_module.chain_seeds(3, 2)
    assert two.chains[0].best_cost == one.chains[0].best_cost
    assert two.chains[0].tested_grasps == one.tested_grasps
    assert two.tested_grasps == sum(c.tested_grasps for c in two.chains)
    assert two.q_lp == min(c.best_cost for c in two.chains) <= one.q_lp
    assert two.top[0].q_lp == two.q_lp
    again = plan_module.plan(dataclasses.replace(config, workers=2), progress=False)
    assert [r.cost for r in again.top] == [r.cost for r in two.top]


def test_r_ball_pruning_keeps_the_search_and_its_best_exact(monkeypatch):
    """Bound-pruned, lazy r_ball walks as r_ball for every FC grasp does."""
    import drake_grasp.metrics as metrics
    from drake_grasp.metrics import r_ball
    from drake_grasp.quality import RBall, WrenchSetting, _wrenches

    config = plan_module.PlanConfig("cube", iterations=3, seed=1, objective="r_ball")
    hulls = []
    original = metrics.r_ball_facets
    monkeypatch.setattr(metrics, "r_ball_facets", lambda w, **k: hulls.append(1) or original(w, **k))
    pruned = plan_module.plan(config, progress=False)
    pruned_hulls = len(hulls)
    seen = []  # an on_grasp hook needs every FC grasp's cost: r_ball for all of them
    eager = RBall.best  # and each posture's cost exact, never lazy
    monkeypatch.setattr(RBall, "best", lambda self, grasps, setting, **k: eager(self, grasps, setting))
    full = plan_module.plan(config, progress=False, on_grasp=lambda g, c, x: seen.append((g, c)))
    assert pruned_hulls < 0.5 * len(seen) <= len(hulls) - pruned_hulls
    assert [r.best_cost for r in pruned.history] == [r.best_cost for r in full.history]
    assert pruned.best_x_sp.tolist() == full.best_x_sp.tolist()
    assert pruned.r_ball == full.r_ball == -min(c for _, c in seen)
    setting = WrenchSetting(pruned.simulation.mu, pruned.simulation.edges, pruned.object.radius)
    assert pruned.r_ball == pytest.approx(r_ball(_wrenches(pruned.best, setting)), abs=1e-12)
    assert pruned.top[0].cost == -pruned.r_ball and len(seen) > 10
