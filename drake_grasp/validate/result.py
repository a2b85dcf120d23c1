"""What a physics check returns: per direction and per grasp, as JSON and as a table.

Free of Drake. ``validation.json`` (``python -m drake_grasp.validate``) is
:meth:`ValidationResult.to_json` plus the run's context (see ``docs/validate.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drake_grasp.results import finite_or_none

__all__ = ["DirectionResult", "ValidationResult", "VALIDATION_FORMAT"]

VALIDATION_FORMAT = "drake_grasp.validate/1"


@dataclass(frozen=True)
class DirectionResult:
    """One load direction (or ``"squeeze"``: the state when the squeeze ends).

    Attributes:
        direction: the label (``"+x"``, ...).
        displacement: the largest centre-of-mass displacement from the planned pose over the
            direction's checks [m] (up to the first failing check).
        rotation: the largest rotation from the planned orientation over the same checks [rad].
        contacts: hand links touching the object at the direction's last check.
        passed: every check of the direction passed.
    """

    direction: str
    displacement: float
    rotation: float
    contacts: int
    passed: bool

    def to_json(self) -> dict:
        return {"direction": self.direction, "displacement": finite_or_none(self.displacement),
                "rotation": finite_or_none(self.rotation), "contacts": int(self.contacts),
                "passed": bool(self.passed)}


@dataclass(frozen=True)
class ValidationResult:
    """The verdict of one protocol on one grasp.

    Attributes:
        protocol: the Protocol run (every parameter, ``mu`` resolved).
        directions: one DirectionResult per load direction, in the protocol's order.
        squeeze: the state at the end of the squeeze (None when not simulated).
        mass: the object's mass used [kg].
        initial_penetration: deepest hand–object penetration of the planned grasp [m].
        reason: why every direction failed without being simulated, or a simulation failure;
            None normally.
        time_s: wall time of the check [s].
        cpu_s: CPU time of the check [s] (the process's; what "per grasp on one core" means
            on a shared machine).
        hand, object: names, for the record.
    """

    protocol: object
    directions: tuple[DirectionResult, ...]
    squeeze: DirectionResult | None
    mass: float
    initial_penetration: float
    reason: str | None
    time_s: float
    cpu_s: float = 0.0
    hand: str = ""
    object: str = ""

    @property
    def score(self) -> int:
        """Directions passed (k of k/6)."""
        return sum(d.passed for d in self.directions)

    @property
    def holds(self) -> bool:
        """Every direction passed."""
        return bool(self.directions) and self.score == len(self.directions)

    def rank_key(self) -> tuple:
        """Sort key, best first: holds, then score (the planner's quality breaks ties)."""
        return (not self.holds, -self.score)

    def to_json(self) -> dict:
        return {
            "format": VALIDATION_FORMAT,
            "protocol": self.protocol.to_json(),
            "mu": self.protocol.mu,
            "mass": self.mass,
            "hand": self.hand,
            "object": self.object,
            "score": self.score,
            "of": len(self.directions),
            "holds": self.holds,
            "initial_penetration": self.initial_penetration,
            "reason": self.reason,
            "squeeze": None if self.squeeze is None else self.squeeze.to_json(),
            "directions": [d.to_json() for d in self.directions],
            "time_s": self.time_s,
            "cpu_s": self.cpu_s,
        }

    def summary(self) -> str:
        """One line: protocol, score, verdict."""
        verdict = "holds" if self.holds else "does not hold"
        tail = f" ({self.reason})" if self.reason else ""
        return (f"{self.object} / {self.hand}: {self.protocol.name} at μ {self.protocol.mu:g}, "
                f"mass {self.mass:.3f} kg: {self.score}/{len(self.directions)}, {verdict}{tail} "
                f"[{self.time_s:.1f} s, CPU {self.cpu_s:.1f} s]")

    def table(self) -> str:
        """A terminal table: one row per direction, then the summary line."""
        rows = [f"{'direction':<10}{'displacement [mm]':>19}{'rotation [deg]':>16}"
                f"{'contacts':>10}{'pass':>6}"]
        entries = ([self.squeeze] if self.squeeze is not None else []) + list(self.directions)
        for d in entries:
            disp = "—" if not math.isfinite(d.displacement) else f"{d.displacement * 1000:.1f}"
            rot = "—" if not math.isfinite(d.rotation) else f"{math.degrees(d.rotation):.1f}"
            mark = "" if d.direction == "squeeze" else ("yes" if d.passed else "no")
            rows.append(f"{d.direction:<10}{disp:>19}{rot:>16}{d.contacts:>10}{mark:>6}")
        return "\n".join(rows + [self.summary()])
