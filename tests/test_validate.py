"""The physics check: protocols as data, mass properties, the controls of issue 11, the CLI.

Controls (each is a grasp built here from geometry, not a stored plan):
- the hand far from the object: fails every direction, no contacts;
- only the palm touches the sphere: holds at most one direction (pushing into the palm);
- a three-finger opposed pinch of the cube (fingers 1+2 against finger 3, palm touching):
  holds all six under dexgraspbench and gravity6;
- the same pinch with a heavy cube: holds all six at μ 0.6, loses directions at μ 0.1.
"""

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from drake_grasp.errors import InputError
from drake_grasp.validate import PROTOCOLS, get_protocol
from drake_grasp.validate.protocols import AXES
from drake_grasp.validate.result import DirectionResult, ValidationResult
from drake_grasp.validate.select import select_holding

# ------------------------------------------------------------------ protocols (no Drake)


def test_named_protocols_carry_the_issue_parameters():
    d = PROTOCOLS["dexgraspbench"]
    assert (d.mu, d.mass, d.acceleration, d.load_duration, d.reset) == (0.6, 0.1, 10.0, 2.0, True)
    assert (d.max_displacement, d.max_initial_penetration) == (0.05, 0.01)
    assert d.max_rotation == pytest.approx(math.radians(15))
    g = PROTOCOLS["gravity6"]
    assert (g.acceleration, g.max_displacement, g.max_rotation, g.reset) == (9.81, 0.02, None, True)
    p = PROTOCOLS["push"]
    assert p.directions == ("+x", "+y", "+z", "-x", "-y", "-z")
    assert (p.acceleration, p.reset, p.inclusive, p.max_displacement) == (0.5, False, True, 0.02)
    for proto in PROTOCOLS.values():
        proto.validate()
        assert sorted(proto.directions) == sorted(AXES)
        assert json.loads(json.dumps(proto.to_json()))["name"] == proto.name


def test_protocol_thresholds_strict_or_inclusive():
    d = PROTOCOLS["dexgraspbench"]
    assert d.passes(0.049, 0.1) and not d.passes(0.05, 0.1) and not d.passes(0.0, math.radians(15))
    p = PROTOCOLS["push"]
    assert p.passes(0.02, 3.0) and not p.passes(0.0201, 0.0)  # rotation not judged


def test_protocol_errors_name_the_field():
    with pytest.raises(InputError, match="unknown protocol 'shake'"):
        get_protocol("shake")
    with pytest.raises(InputError, match="mu"):
        PROTOCOLS["gravity6"].with_overrides(mu=-1.0)
    with pytest.raises(InputError, match="density"):
        PROTOCOLS["gravity6"].with_overrides(density=0.0)
    with pytest.raises(InputError, match="directions"):
        dataclasses.replace(PROTOCOLS["push"], directions=("up",)).validate()
    heavy = PROTOCOLS["dexgraspbench"].with_overrides(density=2000.0)
    assert heavy.mass is None and heavy.density == 2000.0  # --density replaces the fixed mass


def _result(score, n=6):
    dirs = tuple(DirectionResult(f"d{i}", 0.0, 0.0, 1, i < score) for i in range(n))
    return ValidationResult(PROTOCOLS["gravity6"].with_overrides(mu=1.0), dirs, None, 0.1, 0.0, None, 0.0)


class _FakeRig:
    def __init__(self, scores):
        self.scores, self.calls = list(scores), 0

    def run(self, grasp):
        self.calls += 1
        return _result(self.scores[grasp])


def test_selection_stops_at_the_first_that_holds():
    rig = _FakeRig([3, 5, 6, 6])
    sel = select_holding([0, 1, 2, 3], rig)
    assert (sel.chosen, sel.tried, rig.calls, sel.holds, sel.candidates) == (2, 3, 3, True, 4)
    assert sel.to_json()["tried_scores"] == [3, 5, 6]


def test_selection_without_a_holding_grasp_takes_the_best_score_then_quality():
    sel = select_holding([0, 1, 2, 3], _FakeRig([2, 5, 1, 5]))
    assert (sel.chosen, sel.tried, sel.holds) == (1, 4, False)
    empty = select_holding([], _FakeRig([]))
    assert empty.chosen is None and empty.validation is None and not empty.holds


# ------------------------------------------------------------------ physics

pytest.importorskip("pydrake")

from drake_grasp.hands.description import load_hand_description  # noqa: E402
from drake_grasp.objects import load_object  # noqa: E402
from drake_grasp.validate.physics import (PlannedGrasp, ShakeRig, closing_directions,  # noqa: E402
                                          effort_limits, object_inertia)


@pytest.fixture(scope="module")
def barrett():
    return load_hand_description("barrett")


@pytest.fixture(scope="module")
def cube():
    return load_object("cube")  # 50 mm


def barrett_joints(spread, proximal):
    joints = {"finger1_spread_joint": spread, "finger2_spread_joint": spread}
    for i, theta in enumerate(proximal):
        joints[f"finger{i + 1}_proximal_joint"] = theta
        joints[f"finger{i + 1}_distal_joint"] = theta / 3 + math.pi / 4  # eq. 23
    return joints


def palm_below(height):
    """X_OH: palm frame H with z_H = z_O, its origin ``height`` below the object's centre."""
    X = np.eye(4)
    X[2, 3] = -height
    return X


def touching_angle(rig, X_OH, spread, finger):
    """The proximal angle at which ``finger`` (the others open) first touches the object."""
    lo, hi = 0.0, 2.5
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        proximal = [0.0, 0.0, 0.0]
        proximal[finger] = mid
        rig.set_grasp(PlannedGrasp(X_OH, barrett_joints(spread, proximal)))
        lo, hi = (lo, mid) if rig.penetration() > 1e-4 else (mid, hi)
    return hi


@pytest.fixture(scope="module")
def pinch(barrett, cube):
    """Fingers 1 and 2 side by side against finger 3 (spread 0), palm on the bottom face."""
    rig = ShakeRig(barrett, cube, PROTOCOLS["dexgraspbench"])
    X_OH = palm_below(0.025 + 0.0002)  # the palm 0.2 mm into the face: touching
    proximal = [touching_angle(rig, X_OH, 0.0, k) for k in range(3)]
    return PlannedGrasp(X_OH, barrett_joints(0.0, proximal))


def test_closing_directions_and_efforts_from_the_description(barrett):
    dirs = closing_directions(barrett)
    assert {dirs[f"finger{i}_proximal_joint"] for i in (1, 2, 3)} == {1.0}
    assert {dirs[f"finger{i}_distal_joint"] for i in (1, 2, 3)} == {1.0}
    assert dirs["finger1_spread_joint"] == dirs["finger2_spread_joint"] == 0.0
    assert set(effort_limits(barrett.urdf, barrett.joint_names).values()) == {5.0}


def test_missing_effort_limit_is_an_input_error(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text('<robot name="a"><link name="b"/><link name="c"/><joint name="j" '
                    'type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>'
                    '<limit lower="0" upper="1"/></joint></robot>')
    with pytest.raises(InputError, match="joint 'j' has no positive <limit effort"):
        effort_limits(urdf, ["j"])


def test_cube_inertia_is_the_analytic_one(cube):
    a = 0.05
    M = object_inertia(cube, mass=None, density=1000.0)
    m = 1000.0 * a ** 3
    assert M.get_mass() == pytest.approx(m, rel=1e-6)
    I = M.CalcRotationalInertia().CopyToFullMatrix3()
    np.testing.assert_allclose(I, np.eye(3) * m * a * a / 6, rtol=1e-6, atol=1e-12)
    fixed = object_inertia(cube, mass=0.1, density=1000.0)
    np.testing.assert_allclose(fixed.CalcRotationalInertia().CopyToFullMatrix3(),
                               np.eye(3) * 0.1 * a * a / 6, rtol=1e-6, atol=1e-12)


def test_untouched_object_fails_every_direction(barrett, cube):
    far = PlannedGrasp(palm_below(0.3), barrett_joints(0.0, [0.0, 0.0, 0.0]))
    for name in ("dexgraspbench", "gravity6", "push"):
        res = ShakeRig(barrett, cube, get_protocol(name).with_overrides(mu=0.6)).run(far)
        assert res.score == 0 and not res.holds, name
        assert all(d.contacts == 0 for d in res.directions), name
        assert min(d.displacement for d in res.directions) > 0.02, name


def test_palm_only_holds_at_most_one_direction(barrett):
    sphere = load_object("sphere")  # r = 37.5 mm: the open fingers stay clear
    touch = PlannedGrasp(palm_below(0.0375 + 0.0002), barrett_joints(0.0, [0.0, 0.0, 0.0]))
    for name in ("dexgraspbench", "gravity6"):
        res = ShakeRig(barrett, sphere, get_protocol(name).with_overrides(mu=0.6)).run(touch)
        passed = [d.direction for d in res.directions if d.passed]
        assert res.score <= 1 and set(passed) <= {"-z"}, (name, passed)  # -z: into the palm


def test_opposed_pinch_of_the_cube_holds_all_six(barrett, cube, pinch):
    for name in ("dexgraspbench", "gravity6"):
        res = ShakeRig(barrett, cube, get_protocol(name).with_overrides(mu=0.6)).run(pinch)
        assert res.holds and res.score == 6, res.table()
        assert res.initial_penetration < 0.001
        assert all(d.contacts >= 3 for d in res.directions), res.table()


def test_low_friction_loses_directions(barrett, cube, pinch):
    heavy = get_protocol("gravity6").with_overrides(density=8000.0)  # 1 kg: 9.8 N loads
    firm = ShakeRig(barrett, cube, heavy.with_overrides(mu=0.6)).run(pinch)
    slippery = ShakeRig(barrett, cube, heavy.with_overrides(mu=0.1)).run(pinch)
    assert firm.holds, firm.table()
    assert slippery.score < 6, slippery.table()


def test_deep_initial_penetration_fails_outright(barrett, cube):
    inside = PlannedGrasp(palm_below(0.025 - 0.02), barrett_joints(0.0, [0.0, 0.0, 0.0]))
    res = ShakeRig(barrett, cube, PROTOCOLS["dexgraspbench"]).run(inside)
    assert res.initial_penetration > 0.01 and res.score == 0 and res.squeeze is None
    assert "initial penetration" in res.reason


def test_reset_makes_each_direction_independent_and_the_rig_reusable(barrett, cube, pinch):
    proto = PROTOCOLS["gravity6"].with_overrides(mu=0.6, density=8000.0)
    rig = ShakeRig(barrett, cube, proto)
    full = rig.run(pinch)
    again = rig.run(pinch)
    assert [d.to_json() for d in full.directions] == [d.to_json() for d in again.directions]
    alone = ShakeRig(barrett, cube, dataclasses.replace(proto, directions=("-x",))).run(pinch)
    index = proto.directions.index("-x")
    assert alone.directions[0].displacement == pytest.approx(
        full.directions[index].displacement, abs=1e-9)


# ------------------------------------------------------------------ the CLI


def write_result(path, grasp, *, mu=1.0):
    """A minimal plan result.json for ``grasp`` on the shipped cube (centre at the origin)."""
    joints = grasp.joints
    payload = {
        "format": "drake_grasp.plan/1",
        "object": {"name": "cube", "source": "cube", "scale": 1.0, "radius": 0.0433},
        "center_of_mass": [0.0, 0.0, 0.0],
        "params": {"mu": mu},
        "best": {"X_FH": np.asarray(grasp.X_OH).tolist(),
                 "spread": joints["finger1_spread_joint"],
                 "proximal": [joints[f"finger{i}_proximal_joint"] for i in (1, 2, 3)],
                 "distal": [joints[f"finger{i}_distal_joint"] for i in (1, 2, 3)]},
    }
    path.write_text(json.dumps(payload))
    return path


def cli(*args):
    return subprocess.run([sys.executable, "-m", "drake_grasp.validate", *map(str, args)],
                          capture_output=True, text=True, timeout=600)


def test_cli_table_json_and_atomic_file(tmp_path, pinch):
    result = write_result(tmp_path / "result.json", pinch)
    run = cli(result, "--protocol", "gravity6", "--mu", "0.6")
    assert run.returncode == 0, run.stderr
    assert "6/6, holds" in run.stdout and "squeeze" in run.stdout
    data = json.loads((tmp_path / "validation.json").read_text())
    assert data["holds"] and data["score"] == 6 and data["mu"] == 0.6
    assert data["protocol"]["name"] == "gravity6" and data["protocol"]["acceleration"] == 9.81
    assert len(data["directions"]) == 6
    out = tmp_path / "elsewhere" / "v.json"
    run = cli(result, "--protocol", "push", "--json", "--out", out)
    assert run.returncode == 0, run.stderr
    printed = json.loads(run.stdout)
    assert printed == json.loads(out.read_text())
    assert printed["protocol"]["reset"] is False and printed["mu"] == 1.0  # planned μ
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere", "result.json",
                                                         "validation.json"]


@pytest.mark.parametrize("args, message", [
    (["missing.json"], "does not exist"),
    (["bad.json"], "cannot read result file"),
    (["other.json"], "is not a drake_grasp.plan result"),
    (["result.json", "--protocol", "shake"], "unknown protocol 'shake'"),
    (["result.json", "--mu", "0"], "--mu must be a finite number > 0"),
    (["result.json", "--mu", "-0.5"], "--mu must be a finite number > 0"),
    (["result.json", "--density", "0"], "--density must be a finite number > 0"),
    (["result.json", "--density", "nan"], "not a finite number"),
])
def test_cli_bad_input_is_one_line_exit_2_nothing_written(tmp_path, pinch, args, message):
    write_result(tmp_path / "result.json", pinch)
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "other.json").write_text('{"format": "something/1"}')
    before = sorted(p.name for p in tmp_path.iterdir())
    run = cli(*[tmp_path / a if a.endswith(".json") else a for a in args])
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_plan_validate_records_the_check(tmp_path):
    from drake_grasp.plan import main

    out = tmp_path / "plan"
    assert main(["--object", "cube", "--iterations", "2", "--seed", "0", "--validate",
                 "gravity6", "--validate-mu", "0.5", "--out", str(out)]) == 0
    data = json.loads((out / "result.json").read_text())
    v = data["validation"]
    assert v["protocol"] == "gravity6" and 1 <= v["tried"] <= v["candidates"] <= 10
    assert v["check"]["mu"] == 0.5 and len(v["tried_scores"]) == v["tried"]
    assert v["holds"] == (v["check"]["score"] == 6)
    best_rank = v["chosen_rank"] - 1
    assert data["best"]["X_FH"] == data["top"][best_rank]["X_FH"]


def test_cli_meshcat_writes_the_replay(tmp_path, pinch):
    result = write_result(tmp_path / "result.json", pinch)
    run = subprocess.run([sys.executable, "-m", "drake_grasp.validate", str(result),
                          "--protocol", "push", "--meshcat"], capture_output=True, text=True,
                         timeout=600, stdin=subprocess.DEVNULL)
    assert run.returncode == 0, run.stderr
    assert "Meshcat: http://localhost:" in run.stderr or "127.0.0.1" in run.stderr
    html = (tmp_path / "validation.html").read_text()
    assert "animation" in html and len(html) > 100_000  # the meshes and the recorded frames
    assert json.loads((tmp_path / "validation.json").read_text())["protocol"]["name"] == "push"


# ------------------------------------------------------------------ other hands


def test_parallel_gripper_pinch_of_the_cube_holds(cube):
    gripper = load_hand_description("gripper")  # two prismatic fingers, 70 N
    X_OH = palm_below(0.045)  # the cube's centre between the pads (45 mm above the palm face)
    touch = 0.025 - 0.0002  # each pad 0.2 mm into its face
    grasp = PlannedGrasp(X_OH, {"left_finger_joint": touch, "right_finger_joint": touch})
    assert closing_directions(gripper) == {"left_finger_joint": -1.0, "right_finger_joint": -1.0}
    for name in ("dexgraspbench", "gravity6"):
        res = ShakeRig(gripper, cube, get_protocol(name).with_overrides(mu=0.6)).run(grasp)
        assert res.holds, res.table()
    far = PlannedGrasp(palm_below(0.3), {"left_finger_joint": 0.04, "right_finger_joint": 0.04})
    assert ShakeRig(gripper, cube, PROTOCOLS["gravity6"].with_overrides(mu=0.6)).run(far).score == 0


def test_shadow_hand_rig_builds_and_an_untouched_object_falls(cube):
    shadow = load_hand_description("shadow")  # 24 joints, couplings, convex-mesh collision
    rig = ShakeRig(shadow, cube, PROTOCOLS["dexgraspbench"])
    assert len(rig.actuated) == len(shadow.joint_names)
    assert any(v != 0 for v in rig.direction.values())
    joints = shadow.open_joints([p.lower for p in shadow.preshape])
    res = rig.run(PlannedGrasp(palm_below(0.4), joints))
    assert res.score == 0 and all(d.contacts == 0 for d in res.directions)


def test_plan_validate_with_two_chains_checks_the_merged_candidates(monkeypatch):
    import drake_grasp.validate.select as select
    from drake_grasp.plan import PlanConfig, plan

    calls = []
    real = select.validate_plan
    monkeypatch.setattr(select, "validate_plan", lambda *a, **k: calls.append(1) or real(*a, **k))
    result = plan(PlanConfig(object="cube", iterations=1, seed=0, workers=2,
                             validate_protocol="push"), progress=False)
    assert calls == [1]  # once, in this process, on the merged candidates
    assert len(result.top) >= 2 and result.validation.tried >= 1
