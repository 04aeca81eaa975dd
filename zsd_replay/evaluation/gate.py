"""The gate scored against the truth: brakes held back while moving (harm), at standstill (benefit).

Each brake message the gate decided is given the truth of the newest labelled frame at or
before it. Held back while the truck truly moves is the harm the gate must never do (by
speed band, below 0.3 km/h too); held back at a true standstill (static or idling) is the
false braking it exists to prevent.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from zsd_replay.evaluation.metrics import SPEED_BANDS, UNLABELLED_BAND, band_floor, band_name
from zsd_replay.gate import GateDecision
from zsd_replay.recording.records import Truth

__all__ = ["GateItem", "GateScores", "gate_items", "score_gate"]


@dataclass(frozen=True, slots=True)
class GateItem:
    """One decided brake message with the truth at its time and where it came from."""

    suppressed: bool
    truth: Truth
    scenario: str
    mount: str = ""  # the camera mount, when known: its own group "mount NAME"


@dataclass(slots=True)
class GateCounts:
    """Brake messages and how many of them were held back."""

    messages: int = 0
    held: int = 0

    def add(self, held: bool) -> None:
        """Count one message."""
        self.messages += 1
        self.held += held

    def to_json(self) -> dict[str, int]:
        """The JSON form."""
        return {"messages": self.messages, "held": self.held}


@dataclass(slots=True)
class GateScores:
    """The gate's harm and benefit: overall, per speed band, per scenario, confounder, fault.

    Groups are named by the scenario, ``+confounder``, ``!fault`` and ``mount NAME``.
    """

    moving: GateCounts = field(default_factory=GateCounts)
    standing: GateCounts = field(default_factory=GateCounts)
    # At a true standstill with no fault acting on the frame: the benefit where the gate
    # may hold back at all (a frozen camera or a quiet bus must let every brake through).
    standing_no_fault: GateCounts = field(default_factory=GateCounts)
    moving_by_band: dict[str, GateCounts] = field(
        default_factory=lambda: {band_name(lo, hi): GateCounts() for lo, hi in SPEED_BANDS}
    )
    by_group: dict[str, tuple[GateCounts, GateCounts]] = field(default_factory=dict)

    @property
    def held_moving_from_0_3(self) -> int:
        """Brake messages held back while the truck truly moved at 0.3 km/h or more.

        With those whose label gives no speed (``UNLABELLED_BAND``): never taken for a creep.
        """
        return sum(
            c.held
            for band, c in self.moving_by_band.items()
            if band == UNLABELLED_BAND or band_floor(band) > 0.0
        )

    @property
    def benefit(self) -> float | None:
        """The share of brake messages at a true standstill that were held back."""
        s = self.standing
        return s.held / s.messages if s.messages else None

    def to_json(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "moving": self.moving.to_json(),
            "standing": self.standing.to_json(),
            "standing_no_fault": self.standing_no_fault.to_json(),
            "held_moving_from_0_3_kmh": self.held_moving_from_0_3,
            "benefit": self.benefit,
            "moving_by_band": {k: v.to_json() for k, v in self.moving_by_band.items()},
            "by_group": {
                k: {"moving": m.to_json(), "standing": s.to_json()}
                for k, (m, s) in sorted(self.by_group.items())
            },
        }


def gate_items(
    decisions: Iterable[GateDecision], labels: Mapping[int, Truth], *, scenario: str
) -> list[GateItem]:
    """The decisions that have a labelled frame at or before them, with that frame's truth."""
    times = sorted(labels)
    items = []
    for d in decisions:
        i = bisect.bisect_right(times, d.log_time)
        if i:
            items.append(GateItem(d.suppressed, labels[times[i - 1]], scenario))
    return items


def score_gate(items: Sequence[GateItem]) -> GateScores:
    """Count harm and benefit over ``items``."""
    scores = GateScores()
    for item in items:
        moving = item.truth.state == "moving"
        groups = [
            item.scenario,
            *(f"+{c}" for c in item.truth.confounders),
            *(f"!{f}" for f in item.truth.faults),
            *([f"mount {item.mount}"] if item.mount else []),
        ]
        for group in groups:
            pair = scores.by_group.setdefault(group, (GateCounts(), GateCounts()))
            (pair[0] if moving else pair[1]).add(item.suppressed)
        if moving:
            scores.moving.add(item.suppressed)
            speed = item.truth.speed_kmh
            if math.isnan(speed):
                scores.moving_by_band.setdefault(UNLABELLED_BAND, GateCounts()).add(item.suppressed)
            for lo, hi in SPEED_BANDS:
                if lo <= speed < hi:
                    scores.moving_by_band[band_name(lo, hi)].add(item.suppressed)
        elif item.truth.state in ("static", "vibration"):
            scores.standing.add(item.suppressed)
            if not item.truth.faults:
                scores.standing_no_fault.add(item.suppressed)
    return scores
