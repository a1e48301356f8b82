"""OSM XML -> `CampusMap`: walkable ways only, levels, elevators, stairs, metres, named places.

Pipeline: read the XML (for tags and places) -> `osmnx.graph_from_xml` (unsimplified) -> keep
walkable ways -> resolve node levels -> project to a local metric plane -> add the walk graph of
Simple Indoor Tagging polygons (`maps.indoor`) -> split elevator nodes into one node per level and
link them -> simplify (keeping doors, places, level and kind changes) -> drop elevator stops with
nothing walkable beside them -> places -> the `LoadReport` (logged).
"""

from __future__ import annotations

import logging
import math
import threading
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path

import networkx as nx
import numpy as np
from pyproj import Transformer

from core.config import ConfigError
from maps.errors import MapError
from maps.indoor import IndoorSpaces, is_space_way
from maps.levels import feature_levels, parse_levels
from maps.model import CampusMap, Elevator
from maps.osm import OsmData, OsmWay, check_map_path, read_osm
from maps.places import find_places
from maps.report import Dropped, LeftOutLevel, LoadReport, Piece
from maps.walk import WalkProfile, get_walk_profile

log = logging.getLogger(__name__)

# The flat walkable set used before `WalkProfile` (every street, sidewalk or not): pass it as
# `MapConfig(walkable_highways=WALKABLE_HIGHWAYS)` to get the old graphs back.
WALKABLE_HIGHWAYS: tuple[str, ...] = (
    "footway", "pedestrian", "path", "steps", "corridor", "elevator", "living_street", "residential",
    "service", "track", "unclassified", "tertiary", "tertiary_link", "secondary", "secondary_link",
    "primary", "primary_link", "road", "cycleway", "bridleway", "platform",
)  # fmt: skip

DEFAULT_WIDTHS: dict[str, float] = {
    "corridor": 2.0, "footway": 2.0, "path": 1.5, "steps": 1.5, "elevator": 1.5, "pedestrian": 6.0,
    "cycleway": 2.0, "living_street": 5.0, "service": 4.0, "residential": 7.0, "track": 3.0,
    "unclassified": 7.0, "tertiary": 8.0, "secondary": 10.0, "primary": 12.0, "platform": 3.0,
}  # fmt: skip

WAY_TAGS = ("highway", "level", "indoor", "width", "name", "ref", "door", "access", "foot", "area", "conveying")
NODE_TAGS = ("highway", "level", "indoor", "name", "ref", "door", "entrance")
_OSMNX_LOCK = threading.Lock()


@dataclass(frozen=True)
class MapConfig:
    """How a map file is turned into a walkable graph.

    default_level: level of ways and nodes with no `level` tag.
    walkable_highways: None (default): `walk` decides. A tuple: the old flat rule instead, every
      way with one of these `highway` values is walkable unless closed to pedestrians.
    elevator_link_m: an elevator node not on any way of a level it serves is linked to the nearest
      walkable node of that level within this distance.
    place_snap_m: a named node or area off the graph becomes a place at the nearest walkable node
      within this distance (farther ones are dropped).
    simplify: merge chains of degree-2 nodes into single edges (keeping doors, places, level changes).
    walk: the walking profile (`maps.walk`), or the name of one in `WALK_PROFILES` ("spot" default:
      no carriageways without a sidewalk or foot tag).
    """

    default_level: float = 0.0
    walkable_highways: tuple[str, ...] | None = None
    elevator_link_m: float = 20.0
    place_snap_m: float = 30.0
    simplify: bool = True
    walk: WalkProfile = field(default_factory=WalkProfile)

    def __post_init__(self) -> None:
        if not math.isfinite(self.default_level):
            raise ConfigError(f"MapConfig.default_level must be finite, got {self.default_level!r}")
        hw = self.walkable_highways
        if hw is not None and not hw:
            raise ConfigError("MapConfig.walkable_highways must not be empty")
        if hw is not None and (isinstance(hw, str) or not all(isinstance(v, str) and v for v in hw)):
            raise ConfigError(f"MapConfig.walkable_highways must be a tuple of highway values, got {hw!r}")
        if isinstance(self.walk, str):
            try:
                object.__setattr__(self, "walk", get_walk_profile(self.walk))
            except ValueError as err:
                raise ConfigError(f"MapConfig.walk: {err}") from None
        elif not isinstance(self.walk, WalkProfile):
            raise ConfigError(f"MapConfig.walk must be a WalkProfile or a profile name, got {self.walk!r}")
        for name in ("elevator_link_m", "place_snap_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"MapConfig.{name} must be >= 0, got {value!r}")

    @property
    def profile(self) -> WalkProfile:
        """The walking rule in force: `walk`, or the flat `walkable_highways` set when one is given."""
        if self.walkable_highways is None:
            return self.walk
        return WalkProfile(paths=tuple(self.walkable_highways), foot_only=(), roads=())


def bundled_map_path() -> Path:
    """The path of the bundled campus map (maps/data/campus.osm)."""
    return Path(str(resources.files("maps") / "data" / "campus.osm"))


def load_map(path: str | Path | None = None, config: MapConfig | None = None) -> CampusMap:
    """Load an OSM XML map (`.osm` or `.osm.bz2`) into a walkable `CampusMap` in metres.

    `path=None` loads the bundled campus map. Raises MapError for a missing file, broken XML,
    or a map with no walkable ways.
    """
    cfg = config or MapConfig()
    p = bundled_map_path() if path is None else check_map_path(path)
    osm = read_osm(p)
    builder = _Builder(osm, nx.MultiDiGraph(), cfg, p)
    if not any(builder.walkable(w) for w in osm.ways.values()) and not builder.indoor:
        builder.no_walkable()
    missing = {r for w in osm.ways.values() for r in w.nodes if r not in osm.nodes}
    if missing:  # osmnx refuses any such way
        raise MapError(
            f"{p} is a clipped extract: {len(missing)} node(s) of its ways are missing from the file; "
            "export it with complete ways (`osmium extract --strategy complete_ways`, or Overpass `(._;>;);`)"
        )
    builder.raw = _osmnx_graph(p)
    return builder.run()


def _import_osmnx():
    """osmnx, imported without scikit-learn: osmnx takes sklearn's BallTree only for nearest-node
    queries on unprojected graphs, which the loader never makes, and importing sklearn doubles the
    start-up of every map command (2.4 -> 1.2 s here). sklearn stays importable afterwards."""
    import sys

    if "osmnx" in sys.modules or "sklearn" in sys.modules:
        import osmnx

        return osmnx
    sys.modules["sklearn"] = None  # `import sklearn` raises ImportError while this is set
    try:
        import osmnx
    finally:
        del sys.modules["sklearn"]
    return osmnx


@contextmanager
def _osmnx_tags():
    ox = _import_osmnx()

    with _OSMNX_LOCK:
        old_way, old_node = list(ox.settings.useful_tags_way), list(ox.settings.useful_tags_node)
        ox.settings.useful_tags_way = sorted(set(old_way) | set(WAY_TAGS))
        ox.settings.useful_tags_node = sorted(set(old_node) | set(NODE_TAGS))
        try:
            yield ox
        finally:
            ox.settings.useful_tags_way, ox.settings.useful_tags_node = old_way, old_node


def _osmnx_graph(path: Path) -> nx.MultiDiGraph:
    with _osmnx_tags() as ox:
        try:
            return ox.graph_from_xml(path, bidirectional=True, simplify=False, retain_all=True)
        except (ValueError, KeyError, OSError, ox._errors.InsufficientResponseError) as err:
            raise MapError(f"cannot build a graph from {path}: {err}") from None


def _way_kind(tags: dict[str, str]) -> str:
    hw = tags.get("highway", "")
    if hw == "steps":
        return "stairs"
    if hw == "elevator":
        return "elevator"
    return "walk"


def _parse_width(value: str | None, highway: str) -> float:
    if value:
        text = value.strip().lower().replace(",", ".").removesuffix("m").strip()
        try:
            w = float(text)
            if 0.2 <= w <= 100:
                return w
        except ValueError:
            pass
    return DEFAULT_WIDTHS.get(highway, 2.0)


@dataclass
class _Builder:
    osm: OsmData
    raw: nx.MultiDiGraph
    cfg: MapConfig
    path: Path
    ways: dict[int, OsmWay] = field(default_factory=dict)
    indoor_stats: object = None

    @cached_property
    def profile(self) -> WalkProfile:
        return self.cfg.profile

    @cached_property
    def indoor(self) -> IndoorSpaces:
        return IndoorSpaces(self.osm, self.cfg.default_level, self.cfg.elevator_link_m)

    def walkable(self, way: OsmWay) -> bool:
        """A walkable way under the profile; SIT polygons (a closed elevator way...) are `maps.indoor`'s."""
        return self.profile.walkable(way.tags) and not is_space_way(way)

    def no_walkable(self) -> None:
        """Raise the MapError for a map without walkable ways, naming the highway values it has."""
        found = sorted({w.tags["highway"] for w in self.osm.ways.values() if "highway" in w.tags})
        roads = sum(1 for w in self.osm.ways.values() if self.profile.excluded_road(w.tags))
        hint = (
            f"; {roads} road/cycleway way(s) without a sidewalk or foot tag left out by the walk profile "
            "(MapConfig(walk='roads') or --allow-roads walks on them)"
            if roads
            else ""
        )
        raise MapError(
            f"no walkable ways in {self.path}: {len(self.osm.ways)} ways, highway values found: "
            f"{', '.join(found) if found else 'none'}{hint}"
        )

    def run(self) -> CampusMap:
        g = self.raw
        self.ways = {wid: w for wid, w in self.osm.ways.items() if self.walkable(w)}
        left_out = sum(1 for w in self.osm.ways.values() if self.profile.excluded_road(w.tags))
        if left_out:
            log.info("%s: %d road/cycleway ways without sidewalk or foot tags left out by the walk profile",
                     self.path.name, left_out)  # fmt: skip
        drop = [(u, v, k) for u, v, k, d in g.edges(keys=True, data=True) if _osmid(d) not in self.ways]
        g.remove_edges_from(drop)
        g.remove_nodes_from([n for n in list(g.nodes) if g.degree(n) == 0])
        if g.number_of_edges() == 0 and not self.indoor:
            self.no_walkable()
        self._edge_attrs()
        self._node_levels()
        center = self._project()
        if self.indoor:
            self.indoor_stats = self.indoor.build(g, self._local, self._geo)
            log.info("%s: indoor (Simple Indoor Tagging) %s", self.path.name, self.indoor_stats)
            if g.number_of_edges() == 0:
                self.no_walkable()
        self._split_elevator_nodes()
        self._lengths()
        if self.cfg.simplify:
            self._simplify()
        self._finish_edges()
        left_out_levels = self._prune_elevator_stubs()
        elevators = self._elevators()
        dropped: list[Dropped] = []
        places, areas = find_places(self.graph, self.osm, self._local, self.cfg.default_level, self.cfg.place_snap_m,
                                    dropped, self._geo)  # fmt: skip
        name = self.path.name.split(".")[0]
        report = self._report(name, places, dropped, left_out_levels)
        report.log()
        return CampusMap(
            self.graph, places=places, elevators=elevators, center=center, name=name, path=self.path, areas=areas,
            report=report,
        )  # fmt: skip

    # -- what was used and what not ----------------------------------------------------------------
    def _prune_elevator_stubs(self) -> list[LeftOutLevel]:
        """Remove elevator stops with nothing walkable beside them; the levels made only of them.

        A stop whose every edge is an elevator edge (a level the elevator lists but no way of that
        level reaches it within `elevator_link_m`) cannot be walked from: it is removed, and a level
        left with no node at all is reported (it is not a level of the map).
        """
        g = self.graph
        before: dict[float, list[str]] = defaultdict(list)
        removed_any = True
        while removed_any:
            stubs = [n for n in g.nodes if all(d.get("kind") == "elevator" for _, _, d in g.in_edges(n, data=True))
                     and all(d.get("kind") == "elevator" for _, _, d in g.out_edges(n, data=True))]  # fmt: skip
            removed_any = bool(stubs)
            for n in stubs:
                before[float(g.nodes[n]["level"])].append(str(g.nodes[n].get("elevator") or f"node/{n}"))
            g.remove_nodes_from(stubs)
        if g.number_of_nodes() == 0:
            self.no_walkable()
        have = {float(d["level"]) for _, d in g.nodes(data=True)}
        out = []
        for lv, stops in sorted(before.items()):
            if lv in have:
                log.debug("%s: %d elevator stop(s) on level %s with nothing walkable beside them left out",
                          self.path.name, len(stops), lv)  # fmt: skip
                continue
            names = ", ".join(sorted(set(stops))[:4])
            out.append(LeftOutLevel(lv, f"only elevator stops ({names}), nothing walkable within "
                                        f"{self.cfg.elevator_link_m:g} m of them on that level"))  # fmt: skip
        return out

    def _report(self, name: str, places, dropped: list[Dropped], left_out_levels: list[LeftOutLevel]) -> LoadReport:
        g, osm = self.graph, self.osm
        used_ways: set[int] = set()
        for _, _, d in g.edges(data=True):
            oid = d.get("osmid")
            for v in oid if isinstance(oid, list) else [oid]:
                if isinstance(v, (int, np.integer)) and v > 0:
                    used_ways.add(int(v))
        left_out: dict[str, int] = defaultdict(int)
        for w in osm.ways.values():
            hw = w.tags.get("highway")
            if hw and w.id not in self.ways:
                why = " (no sidewalk or foot tag)" if self.profile.excluded_road(w.tags) else ""
                left_out[f"highway={hw}{why}"] += 1
        features: set[str] = set()
        for w in osm.ways.values():
            if "highway" in w.tags or "indoor" in w.tags or w.tags.get("name") or w.tags.get("ref"):
                features.add(f"way/{w.id}")
        for n in osm.nodes.values():
            if n.tags.get("name") or n.tags.get("ref"):
                features.add(f"node/{n.id}")
        for r in osm.relations.values():
            if r.tags.get("name") or r.tags.get("ref"):
                features.add(f"relation/{r.id}")
        used = {f"way/{w}" for w in used_ways} | {p.osm_id for p in places}
        pieces = []
        for comp in nx.weakly_connected_components(g):
            length = sum(float(d.get("length", 0.0)) for _, _, d in g.subgraph(comp).edges(data=True)) / 2.0
            levels = tuple(sorted({float(g.nodes[n]["level"]) for n in comp}))
            pieces.append(Piece(len(comp), length, levels))
        pieces.sort(key=lambda p: (-p.nodes, -p.length_m))
        return LoadReport(
            map_name=name, osm_nodes=len(osm.nodes), osm_ways=len(osm.ways), osm_relations=len(osm.relations),
            walkable_ways=len(self.ways), ways_left_out=dict(sorted(left_out.items(), key=lambda kv: -kv[1])),
            places=len(places), dropped=dropped,
            levels=tuple(sorted({float(d["level"]) for _, d in g.nodes(data=True)})),
            left_out_levels=left_out_levels, pieces=pieces, features=len(features),
            features_used=len(features & used),
        )  # fmt: skip

    # -- edges and levels --------------------------------------------------------------------------
    def _edge_attrs(self) -> None:
        for _, _, d in self.raw.edges(data=True):
            way = self.ways[_osmid(d)]
            hw = way.tags.get("highway", "")
            d["kind"] = _way_kind(way.tags)
            d["width"] = _parse_width(way.tags.get("width"), hw)
            d["highway"] = hw
            d["way_levels"] = parse_levels(way.tags.get("level"))
            if d["kind"] == "elevator":
                d["elevator"] = f"way/{way.id}"

    def _node_levels(self) -> None:
        """Each node's level: its own tag, else its single-level ways, else untagged ways, else propagation."""
        g, default = self.raw, float(self.cfg.default_level)
        tagged: dict[int, set[float]] = defaultdict(set)
        untagged: set[int] = set()
        for u, v, d in g.edges(data=True):
            lv = d["way_levels"]
            for n in (u, v):
                if d["kind"] == "walk" and len(lv) == 1:
                    tagged[n].add(lv[0])
                elif not lv:
                    untagged.add(n)
        level: dict[int, float] = {}
        for n, data in g.nodes(data=True):
            own = parse_levels(data.get("level"))
            if len(own) == 1:
                level[n] = own[0]
            elif tagged.get(n):
                level[n] = min(tagged[n])
            elif n in untagged:
                level[n] = default
        # multi-level ways (stairs, elevators, ramps): endpoints take the way's extreme levels
        for way in self.ways.values():
            lv = parse_levels(way.tags.get("level"))
            nodes = [n for n in way.nodes if n in g]
            if len(lv) < 2 or len(nodes) < 2:
                continue
            lo, hi = lv[0], lv[-1]
            a, b = nodes[0], nodes[-1]
            if a in level and b not in level:
                level[b] = hi if abs(level[a] - lo) <= abs(level[a] - hi) else lo
            elif b in level and a not in level:
                level[a] = hi if abs(level[b] - lo) <= abs(level[b] - hi) else lo
            elif a not in level and b not in level:
                level[a], level[b] = lo, hi
            for i, n in enumerate(nodes[1:-1], start=1):
                if n not in level:
                    level[n] = level[a] if i < len(nodes) / 2 else level[b]
        for n in g.nodes:
            g.nodes[n]["level"] = float(level.get(n, default))

    def _project(self) -> tuple[float, float]:
        g = self.raw
        lats = np.array([g.nodes[n]["y"] for n in g.nodes])
        lons = np.array([g.nodes[n]["x"] for n in g.nodes])
        ext = [self.osm.nodes[n] for n in self.indoor.node_ids()] if self.indoor else []
        all_lats = np.concatenate([lats, [n.lat for n in ext]])
        all_lons = np.concatenate([lons, [n.lon for n in ext]])
        center = (
            round(float((all_lats.min() + all_lats.max()) / 2), 7),
            round(float((all_lons.min() + all_lons.max()) / 2), 7),
        )
        self.center = center
        crs = f"+proj=aeqd +lat_0={center[0]:.9f} +lon_0={center[1]:.9f} +datum=WGS84 +units=m +no_defs"
        self.transformer = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        xs, ys = self.transformer.transform(lons, lats)
        for n, x, y, lat, lon in zip(g.nodes, xs, ys, lats, lons):
            d = g.nodes[n]
            d["lat"], d["lon"], d["x"], d["y"] = float(lat), float(lon), float(x), float(y)
        g.graph["crs"] = crs
        return center

    def _local(self, node_id: int) -> tuple[float, float]:
        n = self.osm.nodes[node_id]
        x, y = self.transformer.transform(n.lon, n.lat)
        return float(x), float(y)

    def _geo(self, x: float, y: float) -> tuple[float, float]:
        lon, lat = self.transformer.transform(x, y, direction="INVERSE")
        return float(lat), float(lon)

    def _split_elevator_nodes(self) -> None:
        """An elevator node serving several levels becomes one node per level, joined by elevator edges."""
        g = self.raw
        next_id = max(max(self.osm.nodes, default=0), max(g.nodes, default=0)) + 1
        for nid, node in self.osm.nodes.items():
            if node.tags.get("highway") != "elevator" and node.tags.get("elevator") != "yes":
                continue
            served = set(feature_levels(node.tags))
            incident = (
                list(g.in_edges(nid, keys=True, data=True)) + list(g.out_edges(nid, keys=True, data=True))
                if nid in g
                else []
            )
            for u, v, _, d in incident:
                other = v if u == nid else u
                served.add(float(g.nodes[other]["level"]) if len(d["way_levels"]) != 1 else d["way_levels"][0])
            if len(served) < 2:
                if nid in g:
                    g.nodes[nid]["elevator"] = f"node/{nid}"
                    g.nodes[nid]["keep"] = True
                continue
            levels = sorted(served)
            x, y = self._local(nid)
            copies: dict[float, int] = {}
            for i, lv in enumerate(levels):
                cid = nid if (i == 0 and nid in g) else next_id
                if cid == next_id:
                    next_id += 1
                copies[lv] = cid
                g.add_node(cid)
                g.nodes[cid].update(x=x, y=y, lat=node.lat, lon=node.lon, level=lv, highway="elevator",
                                    elevator=f"node/{nid}", keep=True, osm_node=nid)  # fmt: skip
                for tag in ("name", "ref"):
                    if tag in node.tags:
                        g.nodes[cid][tag] = node.tags[tag]
            for u, v, k, d in incident:
                other = v if u == nid else u
                lv_edge = d["way_levels"][0] if len(d["way_levels"]) == 1 else float(g.nodes[other]["level"])
                target = copies[min(levels, key=lambda lv, le=lv_edge: abs(lv - le))]
                if target == nid:
                    continue
                g.remove_edge(u, v, k)
                g.add_edge(target if u == nid else u, target if v == nid else v, **d)
            for lv, cid in copies.items():
                if g.degree(cid) == 0:
                    self._link_to_level(cid, lv, x, y)
            for ca in copies.values():
                for cb in copies.values():
                    if ca != cb:
                        g.add_edge(ca, cb, kind="elevator", width=1.5, highway="elevator", way_levels=(),
                                   elevator=f"node/{nid}", osmid=-nid, length=0.0)  # fmt: skip
            self.raw.graph.setdefault("elevator_nodes", []).append(nid)

    def _link_to_level(self, cid: int, level: float, x: float, y: float) -> None:
        g = self.raw
        best, best_d = None, self.cfg.elevator_link_m
        for n, d in g.nodes(data=True):
            if n == cid or d.get("elevator") or abs(d["level"] - level) > 1e-6:
                continue
            dist = math.hypot(d["x"] - x, d["y"] - y)
            if dist <= best_d and g.degree(n) > 0:
                best, best_d = n, dist
        if best is None:
            log.debug(
                "elevator node %s: nothing walkable within %.0f m on level %s", cid, self.cfg.elevator_link_m, level
            )
            return
        for a, b in ((cid, best), (best, cid)):
            g.add_edge(a, b, kind="walk", width=1.5, highway="footway", way_levels=(level,), osmid=-cid, link=True)

    def _lengths(self) -> None:
        g = self.raw
        for u, v, d in g.edges(data=True):
            a, b = g.nodes[u], g.nodes[v]
            d["length"] = float(math.hypot(a["x"] - b["x"], a["y"] - b["y"]))

    def _simplify(self) -> None:
        import osmnx as ox

        g = self.raw
        for _, d in g.nodes(data=True):
            if any(t in d for t in ("door", "entrance", "name", "ref", "elevator")):
                d["keep"] = True
        for _, _, d in g.edges(data=True):
            d["level_key"] = round(float(d["way_levels"][0]) if len(d["way_levels"]) == 1 else -999.0, 3)
            d.pop("way_levels", None)
        g.graph.pop("simplified", None)
        self.raw = ox.simplify_graph(
            g, node_attrs_include=["keep"], edge_attrs_differ=["kind", "level_key", "width", "highway", "name"],
            remove_rings=False,
        )  # fmt: skip

    def _finish_edges(self) -> None:
        g = self.raw
        for u, v, d in g.edges(data=True):
            for key in list(d):
                if isinstance(d[key], list) and key not in ("osmid",):
                    d[key] = d[key][0]
            d.pop("way_levels", None)
            d.pop("level_key", None)
            d.pop("reversed", None)
            d.pop("oneway", None)
            lu, lv = float(g.nodes[u]["level"]), float(g.nodes[v]["level"])
            d["level"] = min(lu, lv)
            d["length"] = float(d.get("length", 0.0))
            d["width"] = float(d.get("width", 2.0))
        for _, d in g.nodes(data=True):
            d.pop("street_count", None)
        self.graph = g

    # -- elevators and places ----------------------------------------------------------------------
    def _elevators(self) -> tuple[Elevator, ...]:
        g = self.graph
        groups: dict[str, dict[float, int]] = defaultdict(dict)
        for u, v, d in g.edges(data=True):
            if d.get("kind") != "elevator":
                continue
            eid = str(d.get("elevator", f"edge/{u}-{v}"))
            for n in (u, v):
                groups[eid].setdefault(float(g.nodes[n]["level"]), n)
        out = []
        for eid, nodes in sorted(groups.items()):
            if len(nodes) < 2:
                continue
            xs = [g.nodes[n]["x"] for n in nodes.values()]
            ys = [g.nodes[n]["y"] for n in nodes.values()]
            for n in nodes.values():
                g.nodes[n]["elevator"] = eid
            out.append(Elevator(eid, float(np.mean(xs)), float(np.mean(ys)), dict(sorted(nodes.items()))))
        return tuple(out)


def _osmid(d: dict) -> int:
    oid = d.get("osmid")
    if isinstance(oid, list):
        oid = oid[0]
    return int(oid)
