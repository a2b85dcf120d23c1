"""Closing the hand (paper §5.1; GraspIt!'s auto-grasp) by conservative advancement.

**Chains.** The closing drives (:class:`~drake_grasp.hands.model.Drive`: a closing joint and
its coupled followers) that move a common link form a chain — one finger, usually; a Barrett
finger, a gripper jaw, or a Shadow finger whose two flexion joints close in series. Chains
act independently, each with its own step; a :class:`ChainState` holds one chain's progress.
Within a chain every moving joint advances with one parameter s: a moving closing joint by
direction·speed·ds, an attached follower as ratio·q_leader + offset, a detached breakaway
follower alone.

**GraspIt!'s rule.** A link whose gap to the object, the environment or another hand link
falls to ``approach_tolerance`` stops every drive that moves it; a breakaway follower whose
own links have not touched detaches and keeps closing alone to its ``closed`` position (the
Barrett clutch: a blocked proximal link lets the distal one go on). A closing joint that
reaches ``closed`` stops there exactly, its followers with it.

**Conservative steps.** A point of link ℓ moves by at most L_ℓ·ds, L_ℓ = Σ_j |dq_j/ds|·ρ_jℓ
over the moving joints above it (ρ_jℓ from :class:`~drake_grasp.hands.model.HandKinematics`:
the largest distance of ℓ's points from j's axis, tabulated over the joint between them; 1
for a prismatic joint). So ds = min_ℓ (d_ℓ − aim)/L_ℓ is safe, aim = tol/4: steps converge
geometrically into [0, tol] and never land on the exact touching configuration.

**Trial steps, certified.** Conservative steps crawl when a link slides along the surface (its
gap closes at a small fraction of L). A chain whose gaps closed at the rate r·L on its last
step tries the longer step 2(d − aim)/(L(1 + r + slack)) per link. The distance is
L-Lipschitz in s, so with gaps d1 at the start and d2 at the end of a step Δ, every
configuration in between is at least (d1 + d2 − LΔ)/2 clear; a trial is accepted only if that
is ≥ min(aim, d2) for every link, otherwise it is redone as the conservative step from its
start.

**Exact only as needed.** A link's distance is only as exact as its step needs (the pruned
engine, :mod:`drake_grasp.grasping.distances`, stops at a lower bound ≥ ``need``): not beyond
the joint limit, not beyond the step a link nearer the tip already allows; always exact below
2·tol.

**Overshoot guard.** FCL's GJK can overestimate a Box–Convex distance by millimetres (seen:
3.9 mm reported, 1.0 mm exact; cf. flexible-collision-library/fcl#508), which voids the
Lipschitz argument for that step. A step that ends in penetration is bisected between the
last clear value and the penetrating one until the gap is back in [0, tol].

**Where the distances come from.** This module's loop takes every distance from SceneGraph
(``SimulationConfig(sweep="scenegraph")``). By default the same loop runs compiled
(:mod:`drake_grasp.grasping.sweep`: :meth:`Closer._compiled`) on the same convex shapes, and
SceneGraph reads the contacts of the closed hand.
"""

from __future__ import annotations

import logging
import math
import pathlib

import numpy as np

from drake_grasp.grasping.sweep import CANDIDATE_MARGIN, Sweep
from drake_grasp.grasping.types import ClosedHand

__all__ = ["Closer", "ChainState"]

#: Per hand description (files and their mtimes): the own-chain pairs found apart or overlapping.
_OWN_PAIRS: dict = {}


def _mtime(path) -> float:
    try:
        import os

        return os.path.getmtime(path)
    except OSError:
        return 0.0

log = logging.getLogger("drake_grasp")

#: [m] a reading below -_PENETRATION after a step means the step overshot (module docstring).
_PENETRATION = 1e-6
#: Trial steps: 2(d − aim)/(L(1 + rate + _SLACK)), taken when more than _BOLDER times the
#: conservative step.
_SLACK, _BOLDER = 0.1, 1.05


class _Chain:
    """The static part of a chain: its drives, joints and links."""

    def __init__(self, drives, kin, link_index, engine):
        self.drives = list(drives)
        self.joints = sorted({d.joint for d in drives} | {f.joint for d in drives for f in d.followers})
        links = set()
        for d in drives:
            links.update(kin.moved_by(d.joint))
        depth = {name: len(kin.ancestors[name]) for name in links}
        # tip first (the tip usually limits the step), then link order
        self.links = sorted(links, key=lambda name: (-depth[name], link_index[name]))
        self.link_geoms = [engine.link_geoms[link_index[name]] for name in self.links]
        self.moves = {}  # link -> joints of this chain above it
        for name in self.links:
            self.moves[name] = set(kin.ancestors[name]) & set(self.joints)


class ChainState:
    """One chain's progress through a closing (the per-finger state).

    Attributes:
        movers: [(joint, velocity dq/ds, drive)] of the joints advanced by s.
        attached: [(follower, leader joint)] of the followers riding along.
        base: joint values at s = 0 of the current mode; s: the parameter now.
        rest: s at which the first mover reaches its ``closed`` position.
        links: indices into chain.links of the links the movers move.
        acc_s, acc_d, acc_L: the last certified s, its gaps and bounds (per link).
        rate: how fast each gap closed on the last step (fraction of L), None before.
        trial: s is a trial step awaiting its certificate.
        lo, hi: bracket after an overshoot (hi None when free).
        stops: joint name -> reason.
    """

    __slots__ = ("chain", "movers", "attached", "base", "s", "rest", "limiter", "links", "acc_s",
                 "acc_d", "acc_L", "rate", "trial", "lo", "hi", "stopped", "detached", "halted", "L",
                 "moved_trial", "terms")

    def __init__(self, chain: _Chain):
        self.chain = chain
        self.detached: set[int] = set()  # follower joints going on alone
        self.halted: set[int] = set()  # joints that stopped
        self.stopped = False


class Closer:
    """The closing motion on one simulator's scene, engine and contact reader."""

    def __init__(self, sim):
        self.sim = sim
        scene = sim.scene
        hand, kin, engine = scene.hand, scene.kinematics, sim.engine
        self.hand, self.kin, self.engine = hand, kin, engine
        link_index = {name: i for i, name in enumerate(hand.link_names)}
        self._link_index = link_index
        # chains: drives connected by shared moved links
        groups: list[list] = []
        for d in hand.drives:
            mine = set(kin.moved_by(d.joint))
            hit = [g for g in groups if any(mine & set(kin.moved_by(e.joint)) for e in g)]
            merged = [d] + [e for g in hit for e in g]
            groups = [g for g in groups if g not in hit] + [merged]
        order = {d.joint: i for i, d in enumerate(hand.drives)}
        groups.sort(key=lambda g: min(order[d.joint] for d in g))
        self.chains = [_Chain(sorted(g, key=lambda d: order[d.joint]), kin, link_index, engine) for g in groups]
        driven = {name for c in self.chains for name in c.links}
        self.driven_links = frozenset(driven)
        self.static_geoms = [h for h in range(len(engine.geoms))
                             if hand.link_names[engine.link_of[h]] not in driven]
        self.moving_geoms = [h for h in range(len(engine.geoms))
                             if hand.link_names[engine.link_of[h]] in driven]
        self._leader_of = {f.joint: d for d in hand.drives for f in d.followers}
        self._follower = {f.joint: f for d in hand.drives for f in d.followers}
        self.joint_names = hand.joint_names
        self.never_meet, self.by_design = self._own_chain_pairs(sim)
        self.sweep = None
        self._active, self._active_key, self._hand_candidates = None, None, []
        self._joint_slots = hand.joint_slots
        if sim.config.sweep == "compiled":
            sweep = Sweep(self, penetration=_PENETRATION, slack=_SLACK, bolder=_BOLDER)
            if sweep.unsupported:
                log.info("hand %r: closing on SceneGraph queries (%s: not representable in the compiled "
                         "closing)", hand.desc.name, sweep.unsupported)
            else:
                self.sweep = sweep
        engine.never = set(self.never_meet) | set(self.by_design)
        if self.by_design:
            log.info("hand %r: %d link pairs overlap within their own closing range by design "
                     "(not checked while closing): %s", hand.desc.name, len(self.by_design),
                     ", ".join(f"{engine.link_names[engine.link_of[engine.self_pairs[i][0]]]}/"
                               f"{engine.link_names[engine.link_of[engine.self_pairs[i][1]]]}"
                               for i in self.by_design))

    def _own_chain_pairs(self, sim) -> tuple[list[int], list[int]]:
        """(pairs that never meet, pairs that overlap by design), cached per hand description."""
        desc = self.hand.desc
        key = (str(desc.yaml_path), str(desc.urdf), _mtime(desc.yaml_path), _mtime(desc.urdf),
               sim.config.contact_tolerance)
        engine = self.engine
        if not engine.self_pairs:  # self-collision off
            return [], []
        names = _OWN_PAIRS.get(key)
        index = {(engine.geoms_key(a), engine.geoms_key(b)): i for i, (a, b) in enumerate(engine.self_pairs)}
        if names is None:
            names = self._disk_cache(sim, None)
        if names is None:
            never, by_design = self._never_meet(sim)
            names = ([self._pair_key(i) for i in never], [self._pair_key(i) for i in by_design])
            self._disk_cache(sim, names)
        _OWN_PAIRS[key] = names
        return ([index[k] for k in names[0] if k in index], [index[k] for k in names[1] if k in index])

    def _disk_cache(self, sim, names):
        """Reads (names None) or writes the pair analysis in the user's cache, keyed by the YAML,
        the URDF and every link's collision points (so a changed mesh is a new entry)."""
        import hashlib
        import json

        from drake_grasp.objects import default_cache_dir

        desc, kin = self.hand.desc, self.kin
        try:
            h = hashlib.sha256(b"drake_grasp hand pairs v1")
            h.update(pathlib.Path(desc.yaml_path).read_bytes())
            h.update(pathlib.Path(desc.urdf).read_bytes())
            h.update(repr(float(sim.config.contact_tolerance)).encode())
            for link in sorted(kin.link_points):
                pts, pad = kin.link_points[link]
                h.update(link.encode() + np.ascontiguousarray(pts, dtype="<f8").tobytes() + repr(pad).encode())
            path = default_cache_dir() / "hand_pairs" / f"{h.hexdigest()[:20]}.json"
            if names is None:
                if not path.is_file():
                    return None
                data = json.loads(path.read_text())
                return tuple([tuple((a[0], int(a[1])) for a in pair) for pair in data[k]]
                             for k in ("never", "by_design"))
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp")
            tmp.write_text(json.dumps({"never": names[0], "by_design": names[1]}))
            tmp.replace(path)
        except (OSError, ValueError, KeyError, TypeError) as exc:  # a cache, never an error
            log.debug("hand pair cache not used: %s", exc)
        return None

    def _pair_key(self, i: int):
        a, b = self.engine.self_pairs[i]
        return self.engine.geoms_key(a), self.engine.geoms_key(b)

    def _never_meet(self, sim, cells: int = 24, budget: int = 1200) -> tuple[list[int], list[int]]:
        """Hand pairs whose relative pose depends only on the joints of one chain (a finger
        against its own knuckle, or against the palm), over the chain's whole reachable joint
        region (every leader from open to closed, every breakaway follower from its coupled
        value to its closed), sampled on a grid; between grid points a link moves by at most
        Σ ρ·h/2, which the margin covers. Returns (the pairs at least margin + tolerance apart
        everywhere: they never meet; the pairs that overlap somewhere in the range: the
        description's closing range takes them through each other by design — Barrett's boxes
        dip into its palm cylinder near θ1 = 0.8π —, so they are not checked either, as the
        paper closes each finger to its limit). Computed in the closing context.
        """
        engine, kin, hand = self.engine, self.kin, self.hand
        if not engine.self_pairs:
            return [], []
        chain_of = {}
        for c in self.chains:
            for j in c.joints:
                chain_of[j] = c
        out, by_design = [], []
        tol = sim.config.contact_tolerance
        base = hand.open_joints(hand.preshape_lower)
        pos = np.zeros(hand.num_positions)
        X = np.eye(4)
        engine_pair = sim.query_close.ComputeSignedDistancePairClosestPoints
        grids = {}
        gains = hand._gains
        for i, (a, b) in enumerate(engine.self_pairs):
            la, lb = (hand.link_names[engine.link_of[h]] for h in (a, b))
            diff = set(kin.ancestors[la]) ^ set(kin.ancestors[lb])
            pre = sorted({c for j in diff if j not in chain_of for c in np.flatnonzero(gains[j])})
            chains = {id(chain_of[j]) for j in diff if j in chain_of}
            others = [j for j in diff if j not in chain_of and not gains[j].any()]
            if not diff or len(chains) != 1 or others or len(pre) > 1:
                continue
            chain = chain_of[next(j for j in diff if j in chain_of)]
            key = (id(chain), tuple(pre))
            if key not in grids:
                grids[key] = self._region_grid(chain, cells, budget // (12 if pre else 1))
            configs, margins = grids[key]
            if configs is None:
                continue
            margin = sum(h_j * max(kin.lever(j, la).max, kin.lever(j, lb).max) for j, h_j in margins.items()
                         if j in diff)
            bases = [base]
            if pre:  # one preshape value moves the pair too: a grid over its range
                c = pre[0]
                values = np.linspace(hand.preshape_lower[c], hand.preshape_upper[c], 12)
                bases = []
                for v in values:
                    s_ = hand.preshape_lower.copy()
                    s_[c] = v
                    bases.append(hand.open_joints(s_))
                h_s = 0.5 * (values[1] - values[0])
                margin += sum(h_s * abs(gains[j, c]) * max(kin.lever(j, la).max, kin.lever(j, lb).max)
                              for j in diff if gains[j, c])
            best = math.inf
            for q0 in bases:
                for qc in configs:
                    q = q0.copy()
                    for j, v in qc.items():
                        q[j] = v
                    hand.positions(X, q, out=pos)
                    sim.set_close(pos)
                    try:
                        d = engine_pair(engine.geoms[a], engine.geoms[b]).distance
                    except RuntimeError:  # FCL's GJK on overlapping boxes
                        d = -math.inf
                    best = min(best, d)
                    if best < -1e-4:
                        break
                if best < -1e-4:
                    break
            if best > margin + tol:
                out.append(i)
            elif best < -1e-4:
                by_design.append(i)
        return out, by_design

    def _region_grid(self, chain, cells: int, budget: int):
        """Grid configurations {joint: value} over a chain's reachable closing region, and the
        half grid step per independent joint (None when the region has too many dimensions)."""
        dims = []  # (joint, lo, hi, kind): a drive's leader, or a breakaway follower
        for d in chain.drives:
            dims.append((d.joint, d.open, d.closed, d, None))
            for f in d.followers:
                if f.breakaway:
                    dims.append((f.joint, None, f.closed, d, f))
        n = max(2, int(round(budget ** (1.0 / len(dims))))) if dims else 0
        n = min(n, cells + 1)
        if n ** len(dims) > budget * 2:
            return None, {}
        axes = [np.linspace(0.0, 1.0, n) for _ in dims]
        configs = []
        for u in (np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(dims), -1).T):
            qc = {}
            for (j, lo, hi, d, f), t in zip(dims, u):
                if f is None:
                    qc[j] = lo + t * (hi - lo)
            for d in chain.drives:
                for f in d.followers:
                    qc[f.joint] = f.ratio * qc[d.joint] + f.offset
            for (j, lo, hi, d, f), t in zip(dims, u):
                if f is not None:
                    start = qc[j]
                    qc[j] = start + t * (hi - start)
            configs.append(qc)
        half = {}
        for (j, lo, hi, d, f) in dims:
            span = abs(hi - (lo if lo is not None else f.open))
            if f is not None:  # the follower's own span is largest at the leader's open end
                span = max(abs(f.closed - f.open), abs(f.closed - (f.ratio * d.closed + f.offset)))
            half[j] = 0.5 * span / (n - 1)
        # attached followers move with their leader: fold their lever into the leader's step
        for d in chain.drives:
            for f in d.followers:
                if not f.breakaway and d.joint in half:
                    half.setdefault(f.joint, abs(f.ratio) * half[d.joint])
        return configs, half

    # ------------------------------------------------------------------ modes
    def _mode(self, st: ChainState, q: list) -> None:
        """Sets the movers, attached followers and links of the chain's current mode."""
        movers, attached = [], []
        for d in st.chain.drives:
            if d.joint not in st.halted:
                movers.append((d.joint, d.direction * d.speed, d))
                for f in d.followers:
                    if f.joint not in st.halted and f.joint not in st.detached:
                        attached.append((f, d.joint))
            for f in d.followers:
                if f.joint in st.detached and f.joint not in st.halted:
                    movers.append((f.joint, f.direction * d.speed * (abs(f.ratio) or 1.0), d))
        st.movers, st.attached = movers, attached
        moving = {j for j, _, _ in movers} | {f.joint for f, _ in attached}
        st.links = [i for i, name in enumerate(st.chain.links) if st.chain.moves[name] & moving]
        st.terms = self._bound_terms(st)
        st.stopped = not movers
        st.base = {j: q[j] for j, _, _ in movers}
        st.s, st.acc_s, st.lo, st.hi, st.trial = 0.0, None, 0.0, None, False
        st.rate = None
        rest, limiter = math.inf, None
        for j, v, d in movers:
            closed = d.closed if j == d.joint else self._follower[j].closed
            r = max((closed - q[j]) / v, 0.0)
            if r < rest:
                rest, limiter = r, j
        st.rest, st.limiter = rest, limiter

    def _config(self, st: ChainState, s: float, q: list) -> None:
        """Writes the chain's joints at parameter s into q (exactly ``closed`` at s = rest)."""
        at_rest = s >= st.rest
        for j, v, d in st.movers:
            if at_rest and j == st.limiter:
                q[j] = d.closed if j == d.joint else self._follower[j].closed
            else:
                q[j] = st.base[j] + s * v
        for f, lead in st.attached:
            q[f.joint] = f.ratio * q[lead] + f.offset
        st.s = s

    def _bound_terms(self, st: ChainState) -> list:
        """Per link of the mode: (i, [(|dq_j/ds|, ρ_jℓ, [(|ratio|, ρ_fℓ) of j's attached
        followers moving ℓ])]) over the movers j that move ℓ (what :meth:`_bounds` sums)."""
        kin, chain = self.kin, st.chain
        out = []
        for i in st.links:
            name = chain.links[i]
            anc = chain.moves[name]
            terms = []
            for j, v, _ in st.movers:
                if j not in anc:
                    continue
                followers = [(abs(f.ratio), kin.lever(f.joint, name)) for f, lead in st.attached
                             if lead == j and f.joint in anc]
                terms.append((abs(v), kin.lever(j, name), followers))
            out.append((i, terms))
        return out

    def _bounds(self, st: ChainState, q: list) -> dict:
        """L per chain link index (those of the mode) at configuration q [m per unit s]."""
        out = {}
        for i, terms in st.terms:
            total = 0.0
            for speed, lever, followers in terms:
                lev = lever.at(q)
                for ratio, f_lever in followers:
                    lev += ratio * f_lever.at(q)
                total += speed * lev
            out[i] = total
        return out

    # ------------------------------------------------------------------ the motion
    def close(self, X_OH: np.ndarray, preshape, *, hand_pairs: bool | None = None) -> ClosedHand:
        """Closes the hand (module docstring), checking hand pairs only where they matter.

        The fast path closes without hand–hand pairs, then checks the closed hand: if no
        checked pair of hand links is within ``contact_tolerance`` there, that is the result;
        otherwise the closing is redone with every hand pair in the steps (a link that would
        touch another stops there). The reported hand therefore never has two checked links
        touching or interpenetrating; what the fast path cannot see is a link passing right
        through another one and out again within one closing, which the redo would have
        stopped earlier.

        Args:
            X_OH: (4, 4) palm pose in O [m]; the open hand there must not penetrate anything.
            preshape: (k,) preshape values.
            hand_pairs: True: check hand pairs in every step; False: never; None: as above.
        """
        engine = self.engine
        compiled = self.sweep is not None
        close = self._compiled if compiled else self._close
        if not engine.self_pairs or hand_pairs is False:
            return close(X_OH, preshape, False)
        if hand_pairs:
            return close(X_OH, preshape, True)
        fast = close(X_OH, preshape, False)
        if not (self._hands_touch() if compiled else engine.hand_contact(self.sim.config.contact_tolerance)):
            return fast
        return close(X_OH, preshape, True)

    def _close(self, X_OH: np.ndarray, preshape, pairs: bool) -> ClosedHand:
        """Closes the hand from the open hand at palm pose ``X_OH``, with or without hand pairs.

        Args:
            X_OH: (4, 4) palm pose in O [m]; the open hand there must not penetrate anything.
            preshape: (k,) preshape values.

        Returns:
            A :class:`~drake_grasp.grasping.types.ClosedHand`. The scene's own context is left
            with the open hand at X_OH.
        """
        sim, engine, hand = self.sim, self.engine, self.hand
        cfg = sim.config
        tol = cfg.contact_tolerance
        s_pre, q0, pos = self._open(X_OH, preshape)
        engine.use(sim.query_all)
        engine.sphere_gaps(range(len(engine.geoms)))  # the open hand = the first closing step
        engine.open_hand(tuple(s_pre.tolist()))
        static_pairs, env_contact = engine.pairs_within(self.static_geoms, tol)
        engine.use(sim.query_close)

        q = q0.tolist()
        slots = hand.joint_slots.tolist()
        stop_tol = cfg.approach_tolerance
        sure = 2.0 * stop_tol  # distances below this are always exact (stop and overshoot tests)
        engine.sure = sure
        aim = 0.25 * stop_tol
        distance, moved = engine.distance, engine.moved
        pairs_on = pairs
        engine.pairs_enabled = pairs
        states = [ChainState(c) for c in self.chains]
        stops: dict[str, str] = {}
        touched: list[str] = []
        for st in states:
            self._mode(st, q)
            st.L = self._bounds(st, q)
        set_close = sim.set_close
        steps = 0
        for steps in range(1, cfg.max_close_steps + 1):
            for j in range(len(q)):
                pos[slots[j]] = q[j]
            set_close(pos)
            if pairs_on:
                engine.moved_at_set[:] = moved
            active = False
            for st in states:
                if st.stopped:
                    continue
                active = True
                chain = st.chain
                L = st.L
                free = st.hi is None
                cap = (st.rest - st.s) if free else 0.0
                span = st.s - st.acc_s if st.trial else 0.0
                gaps = {}
                engine.waiting = False
                for i in st.links:
                    Li = L[i]
                    need = max(aim + Li * cap, sure) if free else sure
                    if st.trial:
                        need = max(need, st.acc_L[i] * span - st.acc_d[i] + 2.0 * aim)
                    d = math.inf
                    for h in chain.link_geoms[i]:
                        v = distance(h, need)
                        if v < d:
                            d = v
                    gaps[i] = d
                    if free and d > stop_tol and Li > 0.0:
                        cap = min(cap, 2.0 * (d - aim) / Li)
                    elif d <= stop_tol:
                        cap = 0.0
                if engine.waiting:  # a partner stepped into range this iteration: measure again
                    continue
                if st.trial:
                    st.trial = False
                    cert = gaps
                    if pairs_on:  # hand partners that stepped after this trial was taken
                        cert = {i: gaps[i] - engine.partner_moved(chain.link_geoms[i], st.moved_trial)
                                for i in st.links}
                    ok = all(cert[i] >= 0.0 and st.acc_d[i] + cert[i] - st.acc_L[i] * span >= 2.0 * min(aim, cert[i])
                             for i in st.links)
                    if not ok:  # redo it as the conservative step from its start
                        step = min(((st.acc_d[i] - aim) / st.acc_L[i] if st.acc_L[i] > 0 else math.inf)
                                   for i in st.links)
                        self._advance(st, st.acc_s + min(step, st.rest - st.acc_s), q)
                        st.rate = {i: 1.0 for i in st.links}
                        continue
                if any(d < -_PENETRATION for d in gaps.values()):
                    if st.acc_s is None:  # penetrating at the open hand: cannot move
                        self._halt_all(st, stops, "blocked")
                        continue
                    st.hi = st.s  # overshoot: bisect back
                    self._advance(st, 0.5 * (st.lo + st.hi), q)
                    continue
                if st.acc_s is not None and st.s > st.acc_s:  # how fast the gaps closed
                    dspan = st.s - st.acc_s
                    st.rate = {i: (min(max((st.acc_d[i] - gaps[i]) / (st.acc_L[i] * dspan), 0.0), 1.0)
                                   if st.acc_L[i] > 0 else 0.0) for i in st.links}
                st.acc_s, st.acc_d, st.acc_L = st.s, gaps, dict(L)
                hit = [chain.links[i] for i in st.links if gaps[i] <= stop_tol]
                if hit:
                    touched.extend(hit)
                    if self._touch(st, hit, q, stops):
                        if st.stopped:
                            continue
                        L, gaps = self._restart(st, q, gaps)
                        free = True
                if st.s >= st.rest:  # a mover reached its closed position
                    while not st.stopped and st.s >= st.rest:
                        self._at_limit(st, q, stops)
                    if st.stopped:
                        continue
                    L, gaps = self._restart(st, q, gaps)
                    free = True
                st.lo = st.s
                if not free:
                    self._advance(st, 0.5 * (st.lo + st.hi), q)
                    continue
                ds = min(((gaps[i] - aim) / L[i] if L[i] > 0 else math.inf) for i in st.links)
                if st.rate is not None:  # a trial step, if it promises more
                    bold = min((2.0 * (gaps[i] - aim) / (L[i] * (1.0 + st.rate[i] + _SLACK))
                                if L[i] > 0 else math.inf) for i in st.links)
                    if bold > _BOLDER * ds:
                        ds, st.trial = bold, True
                rest = st.rest - st.s
                if ds >= rest:
                    ds = rest
                    st.trial = False
                self._advance(st, st.s + ds, q)
                if st.trial and pairs_on:
                    st.moved_trial = moved.copy()
            if not active:
                break
        else:
            for st in states:
                if not st.stopped:
                    self._halt_all(st, stops, "steps")
            log.debug("close: chains still moving after %d steps", cfg.max_close_steps)
        # every driven link was last measured where it stopped (stopped links do not move)
        pairs, env_fingers = engine.pairs_within(self.moving_geoms, tol)
        contacts = sim.read_contacts(static_pairs + pairs, sim.query_close)
        broke = tuple(self.joint_names[j] for st in states for j in sorted(st.detached))
        return ClosedHand(np.array(q), stops, tuple(dict.fromkeys(touched)), contacts,
                          env_contact or env_fingers, steps, broke)

    def _open(self, X_OH: np.ndarray, preshape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(preshape, open joints, the plant positions) of the open hand at X_OH, written into
        the scene's own context (where a closing leaves it)."""
        hand, sim = self.hand, self.sim
        s_pre = hand.check_preshape(preshape)
        q0 = hand.open_joints(s_pre, checked=True)
        pos = sim.open_positions(X_OH, q0)
        sim.scene.set_positions(pos)
        return s_pre, q0, pos

    def _compiled(self, X_OH: np.ndarray, preshape, pairs: bool) -> ClosedHand:
        """:meth:`_close` with its steps in the compiled loop (:mod:`drake_grasp.grasping.sweep`),
        hand pairs (``pairs``) in every step; the contacts from SceneGraph at the closed hand.
        Sets ``_hand_candidates``: the hand pairs the loop found within the contact tolerance
        there (SceneGraph decides, :meth:`_hands_touch`)."""
        sim, engine, hand = self.sim, self.engine, self.hand
        cfg = sim.config
        tol = cfg.contact_tolerance
        s_pre, q0, pos = self._open(X_OH, preshape)
        X_WP = hand.palm_body_pose(X_OH)
        active = None
        if engine.self_pairs:
            key = tuple(s_pre.tolist())
            if self._active_key != key:  # this preshape's checked hand pairs (DistanceEngine.open_hand)
                active, unsure = self.sweep.open_pairs(q0, X_WP)
                if unsure:  # shapes the loop does not represent: SceneGraph at the open hand
                    engine.use(sim.query_all)
                    for i in unsure:
                        active[i] = not engine.overlapping(i)
                self._active, self._active_key = active, key
            active = self._active
        stop_tol = cfg.approach_tolerance
        q, stops, touched, cand, pair_cand, steps, detached = self.sweep.close(
            q0, X_WP, stop_tol, 0.25 * stop_tol, tol + CANDIDATE_MARGIN, cfg.max_close_steps, active, pairs)
        pos[self._joint_slots] = q
        sim.set_close(pos)
        query = sim.query_close
        engine.use(query)
        pair, geoms, ids, n_obj = query.ComputeSignedDistancePairClosestPoints, engine.geoms, engine.fixed_ids, \
            engine.n_obj
        found, env_contact = [], False
        for h, k in cand:  # static geometries first, as _close reads them
            r = pair(geoms[h], ids[k])
            if r.distance <= tol:
                if k < n_obj:
                    found.append(r)
                else:
                    env_contact = True
        self._hand_candidates = pair_cand
        contacts = sim.read_contacts(found, query)
        names, links = self.joint_names, hand.link_names
        broke = () if detached is None else tuple(names[j] for c in self.chains for j in sorted(c.joints)
                                                  if detached[j])
        return ClosedHand(q.copy(), {names[j]: reason for j, reason in stops},
                          tuple(dict.fromkeys(links[i] for i in touched)), contacts, env_contact, steps, broke)

    def _hands_touch(self) -> bool:
        """After :meth:`_compiled`: whether two checked hand links are within the contact
        tolerance, by SceneGraph's distance of the pairs the loop named."""
        engine, tol = self.engine, self.sim.config.contact_tolerance
        pair = self.sim.query_close.ComputeSignedDistancePairClosestPoints
        for i in self._hand_candidates:
            a, b = engine.self_pairs[i]
            try:
                if pair(engine.geoms[a], engine.geoms[b]).distance <= tol:
                    return True
            except RuntimeError:  # FCL's GJK on deeply overlapping boxes: in contact anyway
                return True
        return False

    def _restart(self, st: ChainState, q: list, gaps: dict) -> tuple[dict, dict]:
        """After a mode change (``_mode`` set s = 0 at the configuration q): the new mode's
        bounds and its links' gaps, certified as the start of its first step."""
        L = st.L = self._bounds(st, q)
        gaps = {i: gaps[i] for i in st.links}
        st.acc_s, st.acc_d, st.acc_L = 0.0, gaps, dict(L)
        return L, gaps

    def _advance(self, st: ChainState, s_new: float, q: list) -> None:
        """Moves the chain to parameter s_new, adding its displacement bounds to ``moved``."""
        s_old = st.s
        if s_new < s_old:  # bounds hold from the earlier configuration on
            self._config(st, s_new, q)
            L = self._bounds(st, q)
        else:
            L = st.L
            self._config(st, s_new, q)
        delta = abs(s_new - s_old)
        moved, chain = self.engine.moved, st.chain
        for i in st.links:
            add = L[i] * delta
            for h in chain.link_geoms[i]:
                moved[h] += add
        st.L = self._bounds(st, q) if s_new >= s_old else L

    def _halt_all(self, st: ChainState, stops: dict, reason: str) -> None:
        for j, _, d in st.movers:
            stops[self.joint_names[j]] = reason
            st.halted.add(j)
        for f, _ in st.attached:
            stops[self.joint_names[f.joint]] = "coupled"
            st.halted.add(f.joint)
        st.movers, st.attached, st.stopped = [], [], True
        st.terms = [(i, []) for i in st.links]

    def _touch(self, st: ChainState, hit: list, q: list, stops: dict) -> bool:
        """GraspIt!'s rule for the links ``hit``; True if the chain's mode changed."""
        chain = st.chain
        moves_hit = set()
        for name in hit:
            moves_hit |= chain.moves[name]
        changed = False
        for j, _, d in list(st.movers):
            if j not in moves_hit:
                continue
            changed = True
            st.halted.add(j)
            stops[self.joint_names[j]] = "contact"
            if j == d.joint:
                for f in d.followers:
                    if f.joint in st.halted or f.joint in st.detached:
                        continue
                    if f.breakaway and f.joint not in moves_hit:
                        st.detached.add(f.joint)  # the clutch breaks away
                    else:
                        st.halted.add(f.joint)
                        stops[self.joint_names[f.joint]] = "contact" if f.joint in moves_hit else "coupled"
        if changed:
            self._mode(st, q)
        return changed

    def _at_limit(self, st: ChainState, q: list, stops: dict) -> None:
        j = st.limiter
        d = next(d for jj, _, d in st.movers if jj == j)
        st.halted.add(j)
        stops[self.joint_names[j]] = "limit"
        if j == d.joint:
            for f in d.followers:
                if f.joint not in st.halted and f.joint not in st.detached:
                    st.halted.add(f.joint)
                    stops[self.joint_names[f.joint]] = "coupled"
        self._mode(st, q)
