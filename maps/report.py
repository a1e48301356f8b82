"""What the loader used of a map file and what it could not: `LoadReport`, logged on load.

`load_map` attaches one to every `CampusMap` (`campus_map.report`) and logs its `warnings()`: places
dropped (counted by reason), levels left out (only elevator stops), disconnected pieces, and, loudly,
a map that lost most of its mapped features. `places --json` prints `to_json()`.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field

from maps.levels import format_level

log = logging.getLogger(__name__)

MOST_LOST = 0.5  # more than this share of the mapped features unused: the loud warning
_SHOWN = 3  # examples named per warning


@dataclass(frozen=True)
class Dropped:
    """A mapped feature the loader could not use: what (`label`, `osm_id`) and why (`reason`).

    `kind` groups reasons for counting: "too far", "no walkable level", "unsupported", "broken".
    """

    label: str
    osm_id: str
    kind: str
    reason: str

    def to_json(self) -> dict:
        """`{"label", "osm_id", "kind", "reason"}`."""
        return {"label": self.label, "osm_id": self.osm_id, "kind": self.kind, "reason": self.reason}


@dataclass(frozen=True)
class Piece:
    """One weakly connected piece of the walkable graph: node count, metres of way, levels."""

    nodes: int
    length_m: float
    levels: tuple[float, ...]

    def to_json(self) -> dict:
        """`{"nodes", "length_m", "levels"}`."""
        return {"nodes": self.nodes, "length_m": round(self.length_m, 1), "levels": list(self.levels)}

    def text(self) -> str:
        """`12 nodes / 340 m on level 0`."""
        lv = ", ".join(format_level(v) for v in self.levels)
        return f"{self.nodes} nodes / {self.length_m:.0f} m on level{'s' if len(self.levels) > 1 else ''} {lv}"


@dataclass(frozen=True)
class LeftOutLevel:
    """A level the file names but the graph does not have (only elevator stops, nothing walkable)."""

    level: float
    reason: str

    def to_json(self) -> dict:
        """`{"level", "reason"}`."""
        return {"level": self.level, "reason": self.reason}


@dataclass
class LoadReport:
    """What `load_map` used and what it could not, for one file.

    features / features_used: mapped features of the file (ways tagged highway or indoor, and named
    nodes, ways and relations) and how many of them ended up in the graph or as places.
    """

    map_name: str
    osm_nodes: int = 0
    osm_ways: int = 0
    osm_relations: int = 0
    walkable_ways: int = 0
    ways_left_out: dict[str, int] = field(default_factory=dict)
    places: int = 0
    dropped: list[Dropped] = field(default_factory=list)
    levels: tuple[float, ...] = ()
    left_out_levels: list[LeftOutLevel] = field(default_factory=list)
    pieces: list[Piece] = field(default_factory=list)
    features: int = 0
    features_used: int = 0

    @property
    def lost_share(self) -> float:
        """The share of mapped features not used (0 when the file has none)."""
        return 0.0 if self.features <= 0 else 1.0 - self.features_used / self.features

    def warnings(self) -> list[str]:
        """One line per kind of problem (counted, a few examples named), the loud one first."""
        out = []
        if self.features and self.lost_share > MOST_LOST:
            out.append(
                f"MOST OF THE MAP IS UNUSED: {self.map_name} uses {self.features_used} of its {self.features} "
                f"mapped features ({100 * self.lost_share:.0f} % lost); routes and places cover only the rest "
                "(see `decision-nav places --json`, load_report)"
            )
        by_kind: dict[str, list[Dropped]] = {}
        for d in self.dropped:
            by_kind.setdefault(d.kind, []).append(d)
        for kind, items in by_kind.items():
            shown = "; ".join(f"{d.label} ({d.osm_id}): {d.reason}" for d in items[:_SHOWN])
            more = f"; and {len(items) - _SHOWN} more" if len(items) > _SHOWN else ""
            out.append(f"{self.map_name}: {len(items)} place(s) dropped, {kind}: {shown}{more}")
        for lv in self.left_out_levels:
            out.append(f"{self.map_name}: level {format_level(lv.level)} left out: {lv.reason}")
        if len(self.pieces) > 1:
            sizes = ", ".join(p.text() for p in self.pieces[:4]) + (", ..." if len(self.pieces) > 4 else "")
            out.append(
                f"{self.map_name}: the walkable graph is in {len(self.pieces)} disconnected pieces ({sizes}); "
                "no route joins two pieces"
            )
        return out

    def log(self) -> None:
        """Log `warnings()` (WARNING) and a one-line summary (INFO)."""
        for line in self.warnings():
            log.warning("%s", line)
        log.info(
            "%s: %d walkable ways of %d, %d places (%d dropped), levels %s",
            self.map_name, self.walkable_ways, self.osm_ways, self.places, len(self.dropped),
            ", ".join(format_level(v) for v in self.levels) or "none",
        )  # fmt: skip

    def dropped_counts(self) -> dict[str, int]:
        """Dropped places counted by kind of reason."""
        return dict(Counter(d.kind for d in self.dropped))

    def to_json(self) -> dict:
        """Everything above as plain JSON types (with `warnings`)."""
        return {
            "map": self.map_name,
            "osm": {"nodes": self.osm_nodes, "ways": self.osm_ways, "relations": self.osm_relations},
            "walkable_ways": self.walkable_ways,
            "ways_left_out": dict(self.ways_left_out),
            "places": self.places,
            "dropped": [d.to_json() for d in self.dropped],
            "dropped_counts": self.dropped_counts(),
            "levels": list(self.levels),
            "left_out_levels": [lv.to_json() for lv in self.left_out_levels],
            "pieces": [p.to_json() for p in self.pieces],
            "features": self.features,
            "features_used": self.features_used,
            "lost_share": round(self.lost_share, 3),
            "warnings": self.warnings(),
        }
