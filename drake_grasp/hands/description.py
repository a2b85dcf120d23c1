"""A hand description: a URDF plus one YAML file (schema in ``docs/hands.md``).

:func:`load_hand_description` reads the YAML strictly (an unknown or misspelt key is an
error), parses the URDF into a throw-away ``MultibodyPlant`` to learn its links, frames,
joints and limits, and checks every name and number of the YAML against it. The result, a
frozen :class:`HandDescription`, is plain data: nothing here builds the planning scene or
simulates anything (that is :mod:`drake_grasp.hands.model` and the simulation layer).

Joint limits are read from the plant, never repeated in the YAML. Positions are SI: radians
for revolute joints, metres for prismatic ones. Every error is one :class:`InputError` line
that names the file, the field and the fix.
"""

from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from drake_grasp import paths
from drake_grasp.errors import InputError

__all__ = ["FORMAT", "PalmSpec", "PreshapeSpec", "ClosingSpec", "CouplingSpec",
           "HandDescription", "load_hand_description", "shipped_hands", "DEFAULT_HAND"]

#: The schema version written at the top of every hand YAML.
FORMAT = "drake_grasp.hand/1"
#: The hand the planner uses when none is named.
DEFAULT_HAND = "barrett"

_TOP = {"format", "name", "urdf", "palm", "fingers", "preshape", "closing", "couplings", "fixed",
        "self_collision", "notes"}
_PALM = {"body", "frame", "approach"}
_PRESHAPE = {"name", "joints", "range"}
_CLOSING = {"joint", "open", "closed", "speed"}
_COUPLING = {"joint", "follows", "ratio", "offset", "breakaway", "closed"}
_SELF = {"exclude"}
_MOVABLE = ("revolute", "prismatic")
_LIMIT_TOL = 1e-9  # [rad or m] a value this far outside a URDF limit counts as on it


@dataclass(frozen=True)
class PalmSpec:
    """The palm: the floating base link, the palm frame H and the approach direction.

    Attributes:
        body: the URDF link that is the hand's floating base.
        frame: the URDF frame (a link or a ``<frame>``) that is H; ``X_OH`` places it.
        approach: (3,) unit approach direction, expressed in H.
    """

    body: str
    frame: str
    approach: np.ndarray


@dataclass(frozen=True)
class PreshapeSpec:
    """One preshape coordinate s: every joint in ``joints`` is set to gain·s; s ∈ [lower, upper]."""

    name: str
    joints: Mapping[str, float]
    lower: float
    upper: float


@dataclass(frozen=True)
class ClosingSpec:
    """A joint the hand drives while closing, from ``open`` toward ``closed`` at ``speed``."""

    joint: str
    open: float
    closed: float
    speed: float = 1.0

    @property
    def direction(self) -> float:
        """+1 if closing increases the joint's position, -1 if it decreases it."""
        return 1.0 if self.closed >= self.open else -1.0


@dataclass(frozen=True)
class CouplingSpec:
    """A joint that follows a closing joint: q = ratio·q_leader + offset.

    Attributes:
        breakaway: when a contact stops the leader but not this joint's link, this joint
            keeps closing alone (the Barrett clutch), up to ``closed``.
        closed: where the joint stops when it closes alone (resolved on load: the URDF limit
            in the closing direction when the YAML gives none).
    """

    joint: str
    follows: str
    ratio: float
    offset: float
    breakaway: bool = False
    closed: float = math.nan


@dataclass(frozen=True)
class HandDescription:
    """A validated hand description (see ``docs/hands.md``).

    Attributes:
        name: the hand's short name (written into result.json).
        source: what the user gave: a shipped name or the YAML path as typed.
        yaml_path, urdf: absolute paths of the YAML and of its URDF.
        palm: the palm body, palm frame H and approach direction.
        fingers: finger name -> its links, base to tip (YAML order).
        preshape, closing, couplings: as in the YAML, validated.
        fixed: every other movable hand joint -> the position it is held at.
        self_collision_exclude: link pairs not checked against each other (sorted pairs).
        joint_names: every movable (revolute or prismatic) joint of the URDF, in URDF order.
        joint_limits: joint name -> (lower, upper) position limits from the plant.
        joint_types: joint name -> "revolute" or "prismatic".
        link_names: every URDF link, the palm body first, then in URDF order.
        model_name: the URDF's robot name.
    """

    name: str
    source: str
    yaml_path: pathlib.Path
    urdf: pathlib.Path
    palm: PalmSpec
    fingers: Mapping[str, tuple[str, ...]]
    preshape: tuple[PreshapeSpec, ...]
    closing: tuple[ClosingSpec, ...]
    couplings: tuple[CouplingSpec, ...]
    fixed: Mapping[str, float]
    self_collision_exclude: tuple[tuple[str, str], ...]
    joint_names: tuple[str, ...]
    joint_limits: Mapping[str, tuple[float, float]]
    joint_types: Mapping[str, str]
    link_names: tuple[str, ...]
    model_name: str

    def joint_type(self, name: str) -> str:
        """"revolute" or "prismatic" for a movable hand joint."""
        try:
            return self.joint_types[name]
        except KeyError:
            raise InputError(f"{name!r} is not a movable joint of hand {self.name!r}; "
                             f"use one of {list(self.joint_names)}") from None

    @property
    def preshape_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.preshape)

    @property
    def preshape_lower(self) -> np.ndarray:
        """(k,) lower bounds of the preshape coordinates."""
        return np.array([p.lower for p in self.preshape], dtype=float)

    @property
    def preshape_upper(self) -> np.ndarray:
        """(k,) upper bounds of the preshape coordinates."""
        return np.array([p.upper for p in self.preshape], dtype=float)

    def closing_spec(self, joint: str) -> ClosingSpec | None:
        return next((c for c in self.closing if c.joint == joint), None)

    def coupling_spec(self, joint: str) -> CouplingSpec | None:
        return next((c for c in self.couplings if c.joint == joint), None)

    def open_joints(self, preshape=()) -> dict[str, float]:
        """{joint: position} of the open hand at the preshape values ``preshape`` (k,).

        Preshape joints take gain·s, closing joints their ``open`` position, coupled joints
        follow their leader, every other joint its ``fixed`` position.

        Raises:
            InputError: wrong number of preshape values, a non-finite one, or one out of range.
        """
        values = _preshape_values(self, preshape)
        q = dict(self.fixed)
        for spec, s in zip(self.preshape, values):
            for joint, gain in spec.joints.items():
                q[joint] = gain * s
        for spec in self.closing:
            q[spec.joint] = spec.open
        for spec in self.couplings:
            q[spec.joint] = spec.ratio * q[spec.follows] + spec.offset
        return {j: float(q[j]) for j in self.joint_names}


def _preshape_values(desc: HandDescription, preshape) -> np.ndarray:
    try:
        values = np.asarray(preshape, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"preshape={preshape!r} must be {len(desc.preshape)} numbers "
                         f"{list(desc.preshape_names)}") from None
    if len(values) != len(desc.preshape) or not np.all(np.isfinite(values)):
        raise InputError(f"preshape={preshape!r} must be {len(desc.preshape)} finite numbers "
                         f"{list(desc.preshape_names)} for hand {desc.name!r}")
    lo, hi = desc.preshape_lower, desc.preshape_upper
    if np.any(values < lo - _LIMIT_TOL) or np.any(values > hi + _LIMIT_TOL):
        raise InputError(f"preshape={values.tolist()} is outside its range "
                         f"{list(zip(lo.tolist(), hi.tolist()))} for hand {desc.name!r}")
    return np.clip(values, lo, hi)


# ---------------------------------------------------------------------------- loading
def shipped_hands() -> list[str]:
    """The names of the shipped hands (``models/<name>.yaml``), sorted."""
    return sorted(p.stem for p in pathlib.Path(paths.MODELS_DIR).glob("*.yaml"))


def _resolve(name_or_path) -> tuple[pathlib.Path, str]:
    if isinstance(name_or_path, HandDescription):
        raise InputError("pass the hand's name or YAML path, or use the HandDescription as it is")
    if not isinstance(name_or_path, (str, os.PathLike)) or not str(name_or_path).strip():
        raise InputError(f"hand={name_or_path!r} must be a shipped hand name ({', '.join(shipped_hands())}) "
                         "or the path of a hand YAML file")
    text = os.fspath(name_or_path)
    shipped = pathlib.Path(paths.MODELS_DIR) / f"{text}.yaml"
    if os.sep not in text and "/" not in text and not text.endswith((".yaml", ".yml")):
        if shipped.is_file():
            return shipped, text
        raise InputError(f"unknown hand {text!r}; use one of {', '.join(shipped_hands())} "
                         "or the path of a hand YAML file (docs/hands.md)")
    path = pathlib.Path(text).expanduser()
    if not path.is_file():
        if path.is_dir():
            raise InputError(f"hand description {text!r} is a directory; give its .yaml file")
        raise InputError(f"hand description {text!r} not found; give a hand YAML file (docs/hands.md) "
                         f"or one of {', '.join(shipped_hands())}")
    return path.resolve(), text


def load_hand_description(name_or_path=DEFAULT_HAND) -> HandDescription:
    """Loads and validates a hand description.

    Args:
        name_or_path: a shipped hand's name (``"barrett"``, ``"gripper"``, ...) or the path of
            a hand YAML file; a HandDescription is returned as it is.

    Returns:
        The :class:`HandDescription`.

    Raises:
        InputError: one line naming the file, the field and the fix.
    """
    if isinstance(name_or_path, HandDescription):
        return name_or_path
    path, source = _resolve(name_or_path)
    import yaml

    where = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{where}: cannot read the hand description ({exc}); check the file") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{where}: not valid YAML{at}; fix the syntax (docs/hands.md)") from None
    return _build(data, path, source)


class _Checker:
    """Field checks with one message style: '<file>: <field> ...; <fix>'."""

    def __init__(self, where: str):
        self.where = where

    def fail(self, field: str, problem: str, fix: str):
        raise InputError(f"{self.where}: {field} {problem}; {fix}")

    def mapping(self, value, field: str, keys: set | None = None, required=()) -> dict:
        if value is None:
            value = {}
        if not isinstance(value, dict):
            self.fail(field, f"must be a mapping, got {type(value).__name__}", "see docs/hands.md")
        if keys is not None:
            unknown = sorted(set(map(str, value)) - keys)
            if unknown:
                self.fail(field, f"has unknown key(s) {unknown}", f"use only {sorted(keys)}")
        for key in required:
            if key not in value:
                self.fail(f"{field}.{key}" if field else key, "is missing", "add it (docs/hands.md)")
        return value

    def seq(self, value, field: str) -> list:
        if value is None:
            return []
        if not isinstance(value, list):
            self.fail(field, f"must be a list, got {type(value).__name__}", "see docs/hands.md")
        return value

    def text(self, value, field: str) -> str:
        if not isinstance(value, str) or not value.strip():
            self.fail(field, f"must be a non-empty string, got {value!r}", "see docs/hands.md")
        return value

    def number(self, value, field: str, *, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(field, f"must be a finite number, got {value!r}", "give a number (SI: rad or m)")
        if positive and value <= 0:
            self.fail(field, f"must be > 0, got {value!r}", "give a positive number")
        return float(value)


def _plant_facts(urdf: pathlib.Path, chk: _Checker):
    """Links, frames, joints (types, limits) of the URDF, from a strict Drake parse."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    parser.SetStrictParsing()
    try:
        (instance,) = parser.AddModels(str(urdf))
    except Exception as exc:  # Drake raises RuntimeError/ValueError with a multi-line text
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        chk.fail("urdf", f"{str(urdf)!r} does not parse in Drake ({first})", "fix the URDF")
    plant.Finalize()
    links = [plant.get_body(b).name() for b in plant.GetBodyIndices(instance)]
    frames = {plant.get_frame(f).name() for f in plant.GetFrameIndices(instance)}
    joints, types, limits, parent, child, all_joints = [], {}, {}, {}, {}, {}
    for j in plant.GetJointIndices(instance):
        joint = plant.get_joint(j)
        if joint.parent_body().index() == plant.world_body().index():
            continue  # the floating base Finalize() adds
        all_joints[joint.name()] = joint.type_name()
        parent[joint.name()] = joint.parent_body().name()
        child[joint.name()] = joint.child_body().name()
        if joint.type_name() in _MOVABLE:
            joints.append(joint.name())
            types[joint.name()] = joint.type_name()
            limits[joint.name()] = (float(joint.position_lower_limits()[0]),
                                    float(joint.position_upper_limits()[0]))
    return dict(model=plant.GetModelInstanceName(instance), links=links, frames=frames,
                joints=joints, types=types, limits=limits, all_joints=all_joints,
                parent=parent, child=child)


def _build(data, path: pathlib.Path, source: str) -> HandDescription:
    chk = _Checker(str(path))
    data = chk.mapping(data, "the file", _TOP, required=("format", "name", "urdf", "palm", "closing"))
    if data["format"] != FORMAT:
        chk.fail("format", f"is {data['format']!r}", f"write 'format: {FORMAT}'")
    name = chk.text(data["name"], "name")
    urdf_text = chk.text(data["urdf"], "urdf")
    urdf = (path.parent / urdf_text).resolve()
    if not urdf.is_file():
        chk.fail("urdf", f"{urdf_text!r} not found (looked in {str(urdf.parent)!r})",
                 "give the URDF path relative to the YAML file")
    facts = _plant_facts(urdf, chk)
    links, joints, limits = facts["links"], facts["joints"], facts["limits"]

    def link(value, field):
        value = chk.text(value, field)
        if value not in links:
            chk.fail(field, f"{value!r} is not a link of {urdf.name}", f"use one of {links}")
        return value

    def movable(value, field):
        value = chk.text(value, field)
        if value not in facts["all_joints"]:
            chk.fail(field, f"{value!r} is not a joint of {urdf.name}", f"use one of {joints}")
        if value not in joints:
            chk.fail(field, f"{value!r} is a {facts['all_joints'][value]} joint",
                     "only revolute and prismatic joints can be driven")
        return value

    def inside(value, joint, field):
        lo, hi = limits[joint]
        if value < lo - _LIMIT_TOL or value > hi + _LIMIT_TOL:
            chk.fail(field, f"= {value!r} is outside {joint}'s URDF limits [{lo:.6g}, {hi:.6g}]",
                     "give a position inside the limits (or change the URDF's <limit>)")
        return min(max(value, lo), hi)

    # palm
    palm = chk.mapping(data["palm"], "palm", _PALM, required=("body",))
    body = link(palm["body"], "palm.body")
    frame = chk.text(palm.get("frame", body), "palm.frame")
    if frame not in facts["frames"]:
        chk.fail("palm.frame", f"{frame!r} is not a link or frame of {urdf.name}",
                 f"use one of {sorted(facts['frames'])}")
    approach = palm.get("approach", [0.0, 0.0, 1.0])
    if not isinstance(approach, list) or len(approach) != 3:
        chk.fail("palm.approach", f"must be 3 numbers, got {approach!r}", "e.g. [0, 0, 1] (a direction in H)")
    approach = np.array([chk.number(a, "palm.approach") for a in approach])
    norm = float(np.linalg.norm(approach))
    if norm < 1e-9:
        chk.fail("palm.approach", "is the zero vector", "give a direction in H, e.g. [0, 0, 1]")
    approach = approach / norm
    approach.flags.writeable = False
    roots = set(links) - set(facts["child"].values())
    if body not in roots:
        chk.fail("palm.body", f"{body!r} has a parent joint in {urdf.name}",
                 f"use the root link of the hand ({sorted(roots)})")

    # fingers
    fingers = {}
    for fname, flinks in chk.mapping(data.get("fingers"), "fingers").items():
        fname = chk.text(fname, "fingers")
        flinks = chk.seq(flinks, f"fingers.{fname}")
        if not flinks:
            chk.fail(f"fingers.{fname}", "has no links", "list the finger's links, base to tip")
        fingers[fname] = tuple(link(v, f"fingers.{fname}") for v in flinks)
    seen_links = [v for vs in fingers.values() for v in vs]
    dup = sorted({v for v in seen_links if seen_links.count(v) > 1})
    if dup:
        chk.fail("fingers", f"list link(s) {dup} in more than one finger", "give each link to one finger")

    used: dict[str, str] = {}

    def claim(joint, field):
        if joint in used:
            chk.fail(field, f"names {joint!r}, already used in {used[joint]}", "list each joint once")
        used[joint] = field

    # preshape
    preshape = []
    for i, item in enumerate(chk.seq(data.get("preshape"), "preshape")):
        field = f"preshape[{i}]"
        item = chk.mapping(item, field, _PRESHAPE, required=("name", "joints"))
        pname = chk.text(item["name"], f"{field}.name")
        gains = {}
        for joint, gain in chk.mapping(item["joints"], f"{field}.joints").items():
            joint = movable(joint, f"{field}.joints")
            claim(joint, f"{field}.joints")
            gains[joint] = chk.number(gain, f"{field}.joints.{joint}")
            if gains[joint] == 0:
                chk.fail(f"{field}.joints.{joint}", "has gain 0", "give a non-zero gain or drop the joint")
        if not gains:
            chk.fail(f"{field}.joints", "is empty", "name the joints this preshape value sets")
        if "range" in item:
            rng = item["range"]
            if not isinstance(rng, list) or len(rng) != 2:
                chk.fail(f"{field}.range", f"must be [lower, upper], got {rng!r}", "give two numbers")
            lo, hi = (chk.number(v, f"{field}.range") for v in rng)
        else:  # the widest range every joint's limits allow
            lo, hi = -math.inf, math.inf
            for joint, gain in gains.items():
                a, b = sorted((limits[joint][0] / gain, limits[joint][1] / gain))
                lo, hi = max(lo, a), min(hi, b)
        if not lo < hi:
            chk.fail(f"{field}.range", f"[{lo!r}, {hi!r}] is empty", "give lower < upper")
        for joint, gain in gains.items():
            for s in (lo, hi):
                inside(gain * s, joint, f"{field}.range (through {joint}, gain {gain:g})")
        if any(p.name == pname for p in preshape):
            chk.fail(f"{field}.name", f"{pname!r} is used twice", "give each preshape value its own name")
        preshape.append(PreshapeSpec(pname, dict(gains), float(lo), float(hi)))

    # closing
    closing = []
    for i, item in enumerate(chk.seq(data["closing"], "closing")):
        field = f"closing[{i}]"
        item = chk.mapping(item, field, _CLOSING, required=("joint", "open", "closed"))
        joint = movable(item["joint"], f"{field}.joint")
        claim(joint, f"{field}.joint")
        q_open = inside(chk.number(item["open"], f"{field}.open"), joint, f"{field}.open")
        q_closed = inside(chk.number(item["closed"], f"{field}.closed"), joint, f"{field}.closed")
        if q_open == q_closed:
            chk.fail(f"{field}.closed", f"equals open ({q_open!r})", "give the closed position the joint moves to")
        speed = chk.number(item.get("speed", 1.0), f"{field}.speed", positive=True)
        closing.append(ClosingSpec(joint, q_open, q_closed, speed))
    if not closing:
        chk.fail("closing", "is empty", "list at least one joint that closes the hand")
    leaders = {c.joint: c for c in closing}

    # couplings
    couplings = []
    for i, item in enumerate(chk.seq(data.get("couplings"), "couplings")):
        field = f"couplings[{i}]"
        item = chk.mapping(item, field, _COUPLING, required=("joint", "follows", "ratio"))
        joint = movable(item["joint"], f"{field}.joint")
        claim(joint, f"{field}.joint")
        follows = chk.text(item["follows"], f"{field}.follows")
        if follows not in leaders:
            chk.fail(f"{field}.follows", f"{follows!r} is not a closing joint",
                     f"follow one of {sorted(leaders)}")
        ratio = chk.number(item["ratio"], f"{field}.ratio")
        offset = chk.number(item.get("offset", 0.0), f"{field}.offset")
        breakaway = item.get("breakaway", False)
        if not isinstance(breakaway, bool):
            chk.fail(f"{field}.breakaway", f"must be true or false, got {breakaway!r}", "write true or false")
        lead = leaders[follows]
        for q in (lead.open, lead.closed):
            inside(ratio * q + offset, joint, f"{field} (at {follows} = {q:g})")
        direction = 1.0 if ratio * lead.direction >= 0 else -1.0
        if "closed" in item:
            closed = inside(chk.number(item["closed"], f"{field}.closed"), joint, f"{field}.closed")
        else:
            closed = limits[joint][1] if direction > 0 else limits[joint][0]
        couplings.append(CouplingSpec(joint, follows, ratio, offset, breakaway, float(closed)))

    # fixed
    fixed = {}
    given = chk.mapping(data.get("fixed"), "fixed")
    for joint, value in given.items():
        joint = movable(joint, "fixed")
        claim(joint, "fixed")
        fixed[joint] = inside(chk.number(value, f"fixed.{joint}"), joint, f"fixed.{joint}")
    for joint in joints:
        if joint not in used:
            lo, hi = limits[joint]
            fixed[joint] = float(min(max(0.0, lo), hi))

    # self-collision exclusions
    sc = chk.mapping(data.get("self_collision"), "self_collision", _SELF)
    exclude = set()
    for i, pair in enumerate(chk.seq(sc.get("exclude"), "self_collision.exclude")):
        field = f"self_collision.exclude[{i}]"
        if not isinstance(pair, list) or len(pair) != 2:
            chk.fail(field, f"must be a [link, link] pair, got {pair!r}", "give two link names")
        a, b = (link(v, field) for v in pair)
        if a == b:
            chk.fail(field, f"pairs {a!r} with itself", "give two different links")
        exclude.add(tuple(sorted((a, b))))

    link_names = (body,) + tuple(v for v in links if v != body)
    return HandDescription(
        name=name, source=source, yaml_path=path, urdf=urdf,
        palm=PalmSpec(body, frame, approach), fingers=fingers, preshape=tuple(preshape),
        closing=tuple(closing), couplings=tuple(couplings), fixed=fixed,
        self_collision_exclude=tuple(sorted(exclude)), joint_names=tuple(joints),
        joint_limits=dict(limits), joint_types=dict(facts["types"]), link_names=link_names,
        model_name=facts["model"])
