"""The hand description loader (drake_grasp.hands.description): schema, strictness, errors."""

import math
import shutil

import numpy as np
import pytest
import yaml

from drake_grasp.errors import InputError
from drake_grasp.hands import load_hand_description, shipped_hands
from drake_grasp.paths import MODELS_DIR


def test_barrett_description_is_the_papers_hand():
    d = load_hand_description("barrett")
    assert d.name == "barrett" and d.source == "barrett" and d.palm.frame == "palm"
    assert d.urdf == (MODELS_DIR / "barrett.urdf").resolve()
    assert list(d.fingers) == ["finger1", "finger2", "finger3"]
    assert d.preshape_names == ("spread",)
    assert d.preshape_lower.tolist() == [0.0] and d.preshape_upper[0] == pytest.approx(math.pi)
    assert [c.joint for c in d.closing] == [f"finger{i}_proximal_joint" for i in (1, 2, 3)]
    for c in d.closing:  # eq. 22: 0 <= θ_i1 <= 0.8π, limits from the URDF agree
        assert (c.open, c.closed) == (0.0, pytest.approx(0.8 * math.pi))
        assert d.joint_limits[c.joint][1] == pytest.approx(0.8 * math.pi, abs=1e-11)
    for c in d.couplings:  # eq. 23
        assert (c.ratio, c.offset, c.breakaway) == (pytest.approx(1 / 3), pytest.approx(math.pi / 4), True)
        assert c.closed == pytest.approx(0.8 * math.pi / 3 + math.pi / 4)
    assert d.joint_type("finger1_spread_joint") == "revolute" and d.fixed == {}
    q = d.open_joints([0.7])
    assert q["finger1_spread_joint"] == q["finger2_spread_joint"] == 0.7
    assert q["finger3_distal_joint"] == pytest.approx(math.pi / 4) and q["finger2_proximal_joint"] == 0.0
    assert set(q) == set(d.joint_names) and len(q) == 8


def test_shipped_hands_include_barrett_and_load_by_path(tmp_path):
    assert "barrett" in shipped_hands()
    d = load_hand_description(str(MODELS_DIR / "barrett.yaml"))
    assert d.source.endswith("barrett.yaml") and d.yaml_path.is_absolute()


@pytest.mark.parametrize("value", [[-0.1], [3.2], [math.nan], [0.1, 0.2], "x"])
def test_open_joints_refuses_bad_preshape(value):
    with pytest.raises(InputError, match="preshape"):
        load_hand_description("barrett").open_joints(value)


@pytest.fixture
def hand_copy(tmp_path):
    """A copy of the Barrett YAML + URDF in tmp, and a function to write a modified YAML."""
    shutil.copy(MODELS_DIR / "barrett.urdf", tmp_path / "barrett.urdf")
    base = yaml.safe_load((MODELS_DIR / "barrett.yaml").read_text())

    def write(edit):
        data = yaml.safe_load(yaml.safe_dump(base))
        edit(data)
        path = tmp_path / "hand.yaml"
        path.write_text(yaml.safe_dump(data))
        return path
    return write


def _set(key, value):
    def edit(d):
        d[key] = value
    return edit


BAD = [
    ("unknown joint", lambda d: d["closing"][0].update(joint="finger9_proximal_joint"), r"closing\[0\]\.joint .*finger9"),
    ("unknown link", lambda d: d["fingers"]["finger1"].append("finger7_distal"), r"fingers\.finger1 .*finger7_distal"),
    ("coupling leader missing", lambda d: d["couplings"][0].update(follows="nope_joint"), r"couplings\[0\]\.follows .*nope_joint"),
    ("closed outside limits", lambda d: d["closing"][1].update(closed=3.0), r"closing\[1\]\.closed .*outside"),
    ("no closing joints", _set("closing", []), r"closing is empty"),
    ("unknown key", _set("fingerz", {}), r"unknown key.*fingerz"),
    ("misspelt nested key", lambda d: d["palm"].update(bodyy="palm"), r"palm has unknown key.*bodyy"),
    ("bad format", _set("format", "drake_grasp.hand/9"), r"format"),
    ("missing urdf", _set("urdf", "nothere.urdf"), r"urdf 'nothere.urdf' not found"),
    ("joint twice", lambda d: d["closing"].append(dict(d["closing"][0])), r"already used"),
    ("fixed joint driven", lambda d: d["closing"][0].update(joint="finger3_knuckle_joint"), r"is a weld joint; only revolute and prismatic"),
    ("preshape range outside", lambda d: d["preshape"][0].update(range=[0, 4]), r"preshape\[0\]\.range"),
    ("palm frame", lambda d: d["palm"].update(frame="nowhere"), r"palm\.frame"),
    ("palm not root", lambda d: d["palm"].update(body="finger1_distal"), r"palm\.body"),
    ("zero speed", lambda d: d["closing"][0].update(speed=0), r"speed must be > 0"),
    ("nan", lambda d: d["closing"][0].update(open=float("nan")), r"open must be a finite number"),
]


@pytest.mark.parametrize("edit, pattern", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_descriptions_give_one_line_naming_the_field(hand_copy, edit, pattern):
    path = hand_copy(edit)
    with pytest.raises(InputError, match=pattern) as info:
        load_hand_description(str(path))
    message = str(info.value)
    assert "\n" not in message and str(path) in message and ";" in message  # field; fix


@pytest.mark.parametrize("name", ["nohand", "", None, 42])
def test_unknown_hand_names_list_the_shipped_ones(name):
    with pytest.raises(InputError, match="barrett"):
        load_hand_description(name)


def test_missing_file_directory_and_broken_yaml(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_hand_description(str(tmp_path / "x.yaml"))
    with pytest.raises(InputError, match="is a directory"):
        load_hand_description(str(tmp_path) + "/")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(InputError, match="not valid YAML at line"):
        load_hand_description(str(bad))


def test_defaults_fill_fixed_joints_and_coupling_limits(hand_copy):
    def edit(d):
        del d["preshape"]  # the spread joints become fixed at 0 (inside their limits)
        del d["couplings"][0]["closed"]
    d = load_hand_description(str(hand_copy(edit)))
    assert d.fixed == {"finger1_spread_joint": 0.0, "finger2_spread_joint": 0.0}
    assert d.couplings[0].closed == pytest.approx(d.joint_limits["finger1_distal_joint"][1])
    assert d.open_joints([])["finger1_spread_joint"] == 0.0
    assert np.isclose(np.linalg.norm(d.palm.approach), 1.0)
