"""Origins and destinations: place name or ref, node id, `lat,lon`, or local `x,y[,level]`."""

from __future__ import annotations

import difflib
import logging
import math
import re
import unicodedata
from dataclasses import dataclass

from maps import CampusMap, MapError, Place, format_level
from planner.errors import AmbiguousPlaceError, OffMapError, PlaceError, UnknownPlaceError

_NUM = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_COORDS = re.compile(rf"^\s*({_NUM})\s*,\s*({_NUM})\s*(?:[,@]\s*({_NUM})\s*)?$")
_NODE = re.compile(r"^\s*(?:node\s*[:#]?|#)\s*(-?\d+)\s*$", re.IGNORECASE)
_LISTED = re.compile(r"^\s*(.+?)\s*\[node:(-?\d+)(?:,[^\]]*)?\]\s*$")  # `Label [node:ID, kind, ...]`
EARTH_RADIUS_M = 6_371_008.8
FAR_KM = 10.0  # a lat,lon this far beyond the map's extent is named in km, with the `xy:` hint
PARTIAL_MIN_CHARS = 3  # a partial name needs at least this many characters
log = logging.getLogger(__name__)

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
    """Case-, accent- and spacing-free form of a name: `Café  Nero` -> `cafe nero`."""
    decomposed = unicodedata.normalize("NFKD", text.casefold())
    return " ".join("".join(c for c in decomposed if not unicodedata.combining(c)).split())


def _partial(query: str, key: str) -> bool:
    """True when `query` (normalized) is part of `key`: a substring, or each word a prefix of a word."""
    if query in key:
        return True
    words = key.split()
    return all(any(w.startswith(q) for w in words) for q in query.split())


def describe_place(p: Place) -> str:
    """What tells a place apart from others of the same name: node, kind, level, position, building."""
    where = f", in {p.building}" if getattr(p, "building", None) else ""
    return (f"{p.label} [node:{p.node}, {p.kind}, level {format_level(p.level)}, "
            f"at x {p.x:.0f} y {p.y:.0f} m{where}]")  # fmt: skip


def _listing(places: list[Place], most: int = 8) -> str:
    """Up to `most` candidates, each with what tells it apart (`describe_place`), `; `-separated."""
    return "; ".join(describe_place(p) for p in places[:most]) + ("; ..." if len(places) > most else "")


def _hint(places: list[Place]) -> str:
    """How to pick one of `places`: its ref when every one has its own, else its node id."""
    refs = [p.ref for p in places]
    return "use its ref" if all(refs) and len(set(refs)) == len(refs) else "give its node id (node:ID)"


def _great_circle_m(lat0: float, lon0: float, lat1: float, lon1: float) -> float:
    p0, p1 = math.radians(lat0), math.radians(lat1)
    dp, dl = p1 - p0, math.radians(lon1 - lon0)
    h = math.sin(dp / 2) ** 2 + math.cos(p0) * math.cos(p1) * math.sin(dl / 2) ** 2
    return 2 * EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(h)))


class PlaceResolver:
    """Turns user specs into `Endpoint`s on one map; `max_snap_m` bounds coordinate snapping."""

    def __init__(self, campus_map: CampusMap, max_snap_m: float = 25.0) -> None:
        self.map = campus_map
        self.max_snap_m = max_snap_m
        self._index: dict[str, list[Place]] = {}
        for p in campus_map.places:  # its name, its ref and the `Name (ref)` label the tool prints
            for key in {_norm(k) for k in (p.name, p.ref, p.label) if k}:
                self._index.setdefault(key, []).append(p)

    def find_place(self, query: str) -> Place:
        """The one place whose name, ref or `Name (ref)` label is `query` (ignoring case, accents and
        spacing), else the one place whose name or ref contains it (`vending` -> Vending Machine). A
        candidate as the tool lists it (`Label [node:ID, ...]`) is that place.

        Raises AmbiguousPlaceError or UnknownPlaceError (with suggestions: the partial matches when
        several, else close spellings); each lists what tells its candidates apart (`describe_place`).
        """
        listed_form = _LISTED.match(query)
        if listed_form:
            return self._listed_place(query, listed_form.group(1), int(listed_form.group(2)))
        q = _norm(query)
        matches = self._index.get(q, [])
        if not matches:
            matches = self._partial_matches(q)
            if len(matches) == 1:
                log.info("place %r: the only place that contains it is %s", query, matches[0].label)
                return matches[0]
            if matches:
                raise UnknownPlaceError(
                    f"unknown place {query!r} on {self.map.name}; {len(matches)} places contain it, did you "
                    f"mean: {_listing(matches)}? {_hint(matches)}"
                )
            raise UnknownPlaceError(f"unknown place {query!r} on {self.map.name}{self._suggest(query)}")
        if len({p.node for p in matches}) == 1:
            return matches[0]  # same name, same spot: either is the same destination
        if len(matches) > 1:
            raise AmbiguousPlaceError(
                f"ambiguous place {query!r}: {len(matches)} places match ({_listing(matches)}); {_hint(matches)}"
            )
        return matches[0]

    def _listed_place(self, query: str, label: str, node: int) -> Place:
        """The place `label` at `node`, from a candidate as `describe_place` lists it."""
        at_node = [p for p in self.map.places if p.node == node]
        for p in at_node:
            if _norm(label) in {_norm(k) for k in (p.name, p.ref, p.label) if k}:
                return p
        here = f"; at node:{node}: {', '.join(p.label for p in at_node)}" if at_node else ""
        raise UnknownPlaceError(f"unknown place {query!r} on {self.map.name}: no place {label!r} at node:{node}{here}")

    def _partial_matches(self, q: str) -> list[Place]:
        if len(q.replace(" ", "")) < PARTIAL_MIN_CHARS:
            return []
        out: list[Place] = []
        for key, places in self._index.items():
            if _partial(q, key):
                out += [p for p in places if p not in out]
        return out

    def _suggest(self, query: str) -> str:
        q = _norm(query)
        keys = list(self._index)
        close = difflib.get_close_matches(q, keys, n=5, cutoff=0.5)
        places: list[Place] = []
        for k in close:
            places += [p for p in self._index[k] if p not in places]
        if not places:
            return f"; run `decision-nav places` to list the {len(self.map.places)} places"
        if len(places) == 1:
            return f"; did you mean: {places[0].label}?"
        return f"; did you mean: {_listing(places, 5)}? {_hint(places)}"

    def resolve(self, spec: object) -> Endpoint:
        """An `Endpoint` for a place name/ref, node id, `lat,lon[,level]`, `x,y[,level]`, or tuple.

        Strings: a place name or ref first (ignoring case, accents and spacing); then `node:ID`/`#ID`/
        `ID`; then `xy:X,Y[,level]` (local metres), `geo:LAT,LON[,level]` or two bare numbers (always a
        lat,lon: OffMapError naming the distance when it is more than FAR_KM beyond the map); last,
        the one place whose name or ref contains the text. A third number is the level.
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
            if not (abs(a) <= 90 and abs(b) <= 180):
                raise PlaceError(
                    f"{text!r} is not a lat,lon (latitude in [-90, 90], longitude in [-180, 180]); "
                    f"for local metres write xy:{text}"
                )
            return self._geo(a, b, lv, text, hint=True)
        place = self.find_place(text)
        return self._at_node(place.node, place.label, place)

    def start_node(self, spec: object | None) -> int:
        """The graph node a robot starts on for `spec` (anything `resolve` takes; None: the map's first
        place): the spec's node, or for a point on a way the nearer end of that way. PlaceError when
        the spec does not resolve (`unknown start place ...: why`) or, for None, the map has no places
        (with what to pass instead)."""
        if spec is None:
            if not self.map.places:
                raise PlaceError(f"the map {self.map.name} has no named places; "
                                 "pass --start with a node id, lat,lon or xy:X,Y")
            return self.map.places[0].node
        try:
            end = self.resolve(spec)
        except PlaceError as err:
            raise type(err)(f"unknown start place {spec!r}: {err}") from None
        if end.node is not None:
            return end.node
        u, v, k = end.edge
        return u if end.along_m <= float(self.map.graph.edges[u, v, k]["length"]) / 2 else v

    # -- helpers -----------------------------------------------------------------------------------
    def _node(self, nid: int) -> Endpoint:
        if nid not in self.map.graph:
            raise UnknownPlaceError(f"node {nid} is not on the walkable graph of {self.map.name}")
        return self._at_node(nid, f"node {nid}")

    def _at_node(self, nid: int, label: str, place: Place | None = None) -> Endpoint:
        d = self.map.graph.nodes[nid]
        return Endpoint(float(d["x"]), float(d["y"]), float(d["level"]), nid, None, 0.0, label, place)

    def _geo(self, lat: float, lon: float, level: float | None, label: str, hint: bool = False) -> Endpoint:
        if not (abs(lat) <= 90 and abs(lon) <= 180):
            raise PlaceError(f"{label!r}: latitude must be in [-90, 90] and longitude in [-180, 180]")
        far_m = self._beyond_map_m(lat, lon)
        if far_m > FAR_KM * 1000.0:
            clat, clon = self.map.center
            xy = f"; for local metres write xy:{label}" if hint else ""
            raise OffMapError(
                f"{label!r} as lat,lon is {far_m / 1000.0:,.0f} km from the map {self.map.name} (around lat "
                f"{clat:.4f}, lon {clon:.4f}); give a place or a lat,lon on this map{xy}"
            )
        x, y = self.map.to_local(lat, lon)
        return self._local(x, y, level, label)

    def _beyond_map_m(self, lat: float, lon: float) -> float:
        """Great-circle metres from (lat, lon) to the map's centre, less the map's radius (>= 0)."""
        clat, clon = self.map.center
        xmin, ymin, xmax, ymax = self.map.bounds()
        radius = math.hypot(max(abs(xmin), abs(xmax)), max(abs(ymin), abs(ymax)))
        return max(0.0, _great_circle_m(clat, clon, lat, lon) - radius)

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
