"""Origins and destinations: place name or ref, node id, `lat,lon`, or local `x,y[,level]`."""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass

from maps import CampusMap, MapError, Place, format_level
from planner.errors import AmbiguousPlaceError, OffMapError, PlaceError, UnknownPlaceError

_NUM = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_COORDS = re.compile(rf"^\s*({_NUM})\s*,\s*({_NUM})\s*(?:[,@]\s*({_NUM})\s*)?$")
_NODE = re.compile(r"^\s*(?:node\s*[:#]?|#)\s*(-?\d+)\s*$", re.IGNORECASE)

Spec = "str | int | tuple | Place | Endpoint"


@dataclass(frozen=True)
class Endpoint:
    """A resolved origin or destination on the walkable graph.

    Either exactly at `node`, or on `edge` (u, v, key) at `along_m` metres from u (node is None).
    """

    x: float
    y: float
    level: float
    node: int | None
    edge: tuple[int, int, int] | None
    along_m: float
    label: str
    place: Place | None = None

    def to_json(self) -> dict:
        """`{"label", "x", "y", "level", "node"}` (+ `"ref"` for places)."""
        out = {"label": self.label, "x": round(self.x, 3), "y": round(self.y, 3), "level": self.level,
               "node": self.node}  # fmt: skip
        if self.place is not None:
            out["name"], out["ref"] = self.place.name, self.place.ref
        return out


def _norm(text: str) -> str:
    return " ".join(text.casefold().split())


class PlaceResolver:
    """Turns user specs into `Endpoint`s on one map; `max_snap_m` bounds coordinate snapping."""

    def __init__(self, campus_map: CampusMap, max_snap_m: float = 25.0) -> None:
        self.map = campus_map
        self.max_snap_m = max_snap_m
        self._index: dict[str, list[Place]] = {}
        for p in campus_map.places:
            for key in {p.name, p.ref} - {None}:
                self._index.setdefault(_norm(key), []).append(p)

    def find_place(self, query: str) -> Place:
        """The one place whose name or ref equals `query` (case-insensitive).

        Raises UnknownPlaceError (with suggestions) or AmbiguousPlaceError (listing the matches).
        """
        matches = self._index.get(_norm(query), [])
        if len(matches) == 1:
            return matches[0]
        if len(matches) > 1:
            listed = "; ".join(f"{p.label} at level {format_level(p.level)}" for p in matches[:8])
            hint = " use its ref" if all(p.ref for p in matches) else " give a ref or node id"
            raise AmbiguousPlaceError(f"ambiguous place {query!r}: {len(matches)} places match ({listed});{hint}")
        raise UnknownPlaceError(f"unknown place {query!r} on {self.map.name}{self._suggest(query)}")

    def _suggest(self, query: str) -> str:
        q = _norm(query)
        keys = list(self._index)
        close = difflib.get_close_matches(q, keys, n=5, cutoff=0.5)
        close += [k for k in keys if q and q in k and k not in close][: 5 - len(close)]
        labels = []
        for k in close:
            for p in self._index[k]:
                if p.label not in labels:
                    labels.append(p.label)
        if not labels:
            return f"; run `decision-nav places` to list the {len(self.map.places)} places"
        return "; did you mean: " + ", ".join(labels[:5]) + "?"

    def resolve(self, spec: object) -> Endpoint:
        """An `Endpoint` for a place name/ref, node id, `lat,lon[,level]`, `x,y[,level]`, or tuple.

        Strings: a place name or ref first; then `node:ID`/`#ID`/`ID`; then two or three numbers:
        `lat,lon` when they fall on the map as WGS84, else local `x,y` metres (prefix `xy:` or `geo:`
        forces one reading). A third number is the level.
        """
        if isinstance(spec, Endpoint):
            return spec
        if isinstance(spec, Place):
            return self._at_node(spec.node, spec.label, spec)
        if isinstance(spec, bool):
            raise PlaceError(f"not a place: {spec!r}")
        if isinstance(spec, int) or (hasattr(spec, "dtype") and getattr(spec, "ndim", 1) == 0):
            return self._node(int(spec))
        if isinstance(spec, (tuple, list)):
            if len(spec) not in (2, 3):
                raise PlaceError(f"a coordinate needs (x, y) or (x, y, level), got {spec!r}")
            try:
                vals = [float(v) for v in spec]
            except (TypeError, ValueError):
                raise PlaceError(f"a coordinate needs numbers, got {spec!r}") from None
            return self._local(vals[0], vals[1], vals[2] if len(vals) == 3 else None, f"xy {vals[0]:g},{vals[1]:g}")
        if not isinstance(spec, str):
            raise PlaceError(f"cannot read a place from {type(spec).__name__} {spec!r}")
        text = spec.strip()
        if not text:
            raise PlaceError("empty place: give a place name or ref, a node id, `lat,lon` or `x,y`")
        if _norm(text) in self._index:
            place = self.find_place(text)
            return self._at_node(place.node, place.label, place)
        m = _NODE.match(text)
        if m:
            return self._node(int(m.group(1)))
        if re.fullmatch(r"-?\d+", text) and int(text) in self.map.graph:
            return self._node(int(text))
        lower = text.lower()
        for prefix in ("xy:", "geo:"):
            if lower.startswith(prefix):
                c = _COORDS.match(text[len(prefix) :])
                if c is None:
                    raise PlaceError(f"cannot read coordinates from {spec!r}: expected {prefix}A,B[,level]")
                a, b = float(c.group(1)), float(c.group(2))
                lv = float(c.group(3)) if c.group(3) else None
                if prefix == "geo:":
                    return self._geo(a, b, lv, text)
                return self._local(a, b, lv, text)
        c = _COORDS.match(text)
        if c:
            a, b = float(c.group(1)), float(c.group(2))
            lv = float(c.group(3)) if c.group(3) else None
            if abs(a) <= 90 and abs(b) <= 180 and self._near_map(*self.map.to_local(a, b)):
                return self._geo(a, b, lv, text)
            if self._near_map(a, b):
                return self._local(a, b, lv, text)
            if abs(a) <= 90 and abs(b) <= 180:
                return self._geo(a, b, lv, text)
            return self._local(a, b, lv, text)
        raise UnknownPlaceError(f"unknown place {spec!r} on {self.map.name}{self._suggest(text)}")

    # -- helpers -----------------------------------------------------------------------------------
    def _near_map(self, x: float, y: float) -> bool:
        xmin, ymin, xmax, ymax = self.map.bounds()
        m = self.max_snap_m
        return xmin - m <= x <= xmax + m and ymin - m <= y <= ymax + m

    def _node(self, nid: int) -> Endpoint:
        if nid not in self.map.graph:
            raise UnknownPlaceError(f"node {nid} is not on the walkable graph of {self.map.name}")
        return self._at_node(nid, f"node {nid}")

    def _at_node(self, nid: int, label: str, place: Place | None = None) -> Endpoint:
        d = self.map.graph.nodes[nid]
        return Endpoint(float(d["x"]), float(d["y"]), float(d["level"]), nid, None, 0.0, label, place)

    def _geo(self, lat: float, lon: float, level: float | None, label: str) -> Endpoint:
        if not (abs(lat) <= 90 and abs(lon) <= 180):
            raise PlaceError(f"{label!r}: latitude must be in [-90, 90] and longitude in [-180, 180]")
        x, y = self.map.to_local(lat, lon)
        return self._local(x, y, level, label)

    def _local(self, x: float, y: float, level: float | None, label: str) -> Endpoint:
        if not (math.isfinite(x) and math.isfinite(y)):
            raise PlaceError(f"{label!r}: coordinates must be finite")
        lv = None if level is None else self.map.check_level(level)
        try:
            near = self.map.nearest_walkable(x, y, lv)
        except MapError as err:
            raise OffMapError(f"{label!r}: {err}") from None
        if near.distance_m > self.max_snap_m:
            where = "" if lv is None else f" of level {format_level(lv)}"
            raise OffMapError(
                f"{label!r} is off the map: {near.distance_m:.1f} m from the nearest walkable way{where} "
                f"of {self.map.name} (limit {self.max_snap_m:g} m)"
            )
        u, v, k = near.edge
        length = float(self.map.graph.edges[u, v, k]["length"])
        if near.along_m <= 1e-3:
            return self._snapped_node(u, near, label)
        if near.along_m >= length - 1e-3:
            return self._snapped_node(v, near, label)
        return Endpoint(near.x, near.y, near.level, None, (u, v, k), near.along_m, label)

    def _snapped_node(self, nid: int, near, label: str) -> Endpoint:
        d = self.map.graph.nodes[nid]
        return Endpoint(float(d["x"]), float(d["y"]), float(d["level"]), nid, None, 0.0, label)
