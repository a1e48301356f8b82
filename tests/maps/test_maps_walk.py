"""The walking profile: which OSM ways Spot may walk (tags, a synthetic map, the campus, real maps)."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.config import ConfigError
from maps import WALK_PROFILES, MapConfig, MapError, WalkProfile, get_walk_profile, load_map
from maps.loader import WALKABLE_HIGHWAYS
from maps.walk import PATHS, ROADS

# way id -> tags; each way has its own two nodes, ~110 m from the next
WAYS: dict[int, dict[str, str]] = {
    10: {"highway": "primary"},  # a carriageway without a sidewalk
    11: {"highway": "primary", "sidewalk": "both"},
    12: {"highway": "footway"},
    13: {"highway": "path", "foot": "no"},
    14: {"highway": "cycleway"},
    15: {"highway": "cycleway", "foot": "yes"},
    16: {"highway": "residential", "sidewalk:right": "yes"},
    17: {"highway": "secondary", "sidewalk": "separate"},  # its sidewalk is a footway of its own
    18: {"highway": "footway", "access": "private"},
    19: {"highway": "service", "access": "private", "foot": "yes"},
    20: {"highway": "tertiary", "foot": "designated"},
    21: {"highway": "motorway", "sidewalk": "both"},
    22: {"highway": "residential"},
}
SPOT = {11, 12, 15, 16, 19, 20}


def _osm(ways: dict[int, dict[str, str]]) -> str:
    parts = ["<osm version='0.6'>"]
    for i, (wid, tags) in enumerate(sorted(ways.items())):
        lon = 103.0 + i * 1e-3
        parts.append(f"<node id='{2 * i + 1}' lat='1.0' lon='{lon:.4f}'/>")
        parts.append(f"<node id='{2 * i + 2}' lat='1.0002' lon='{lon:.4f}'/>")
        tag_xml = "".join(f"<tag k='{k}' v='{v}'/>" for k, v in tags.items())
        parts.append(f"<way id='{wid}'><nd ref='{2 * i + 1}'/><nd ref='{2 * i + 2}'/>{tag_xml}</way>")
    parts.append("</osm>")
    return "".join(parts)


def _way_ids(m) -> set[int]:
    out = set()
    for _, _, d in m.graph.edges(data=True):
        oid = d["osmid"]
        out |= {int(o) for o in (oid if isinstance(oid, list) else [oid])}
    return out


@pytest.fixture
def tagged_map(tmp_path: Path) -> Path:
    f = tmp_path / "tags.osm"
    f.write_text(_osm(WAYS))
    return f


def test_default_profile_keeps_spot_off_roads_without_sidewalks(tagged_map):
    m = load_map(tagged_map)
    assert _way_ids(m) == SPOT
    hw = {int(d["osmid"]): d["highway"] for _, _, d in m.graph.edges(data=True)}
    assert hw[11] == "primary" and hw[16] == "residential"


@pytest.mark.parametrize(
    ("walk", "want"),
    [
        ("spot", SPOT),
        ("streets", SPOT | {22}),  # residential streets too; main roads still need a sidewalk
        ("roads", SPOT | {10, 17, 22}),  # every carriageway; never foot=no, private, cycleways without foot
        (WalkProfile(allow_roads=True), SPOT | {10, 17, 22}),
    ],
)
def test_named_profiles_and_allow_roads(tagged_map, walk, want):
    assert _way_ids(load_map(tagged_map, MapConfig(walk=walk))) == want


def test_the_old_flat_walkable_set_is_still_available(tagged_map):
    m = load_map(tagged_map, MapConfig(walkable_highways=WALKABLE_HIGHWAYS))
    assert _way_ids(m) == {10, 11, 12, 14, 15, 16, 17, 19, 20, 22}


def test_walkable_tags():
    p = WalkProfile()
    assert p.walkable({"highway": "primary", "sidewalk:both": "yes"})
    assert p.walkable({"highway": "secondary", "sidewalk": "left"})
    assert not p.walkable({"highway": "secondary", "sidewalk": "no"})
    assert not p.walkable({"highway": "secondary", "sidewalk:left": "separate"})
    assert not p.walkable({"highway": "primary", "sidewalk": "both", "foot": "use_sidepath"})
    assert not p.walkable({"highway": "primary", "sidewalk": "both", "access": "no"})
    assert p.walkable({"highway": "footway", "footway": "sidewalk"})
    assert p.walkable({"highway": "steps"}) and p.walkable({"highway": "living_street"})
    assert not p.walkable({"highway": "construction"}) and not p.walkable({"building": "yes"})
    assert p.excluded_road({"highway": "primary"}) and not p.excluded_road({"highway": "primary", "access": "no"})
    assert not p.excluded_road({"highway": "footway"})


def test_profiles_are_validated():
    with pytest.raises(ConfigError, match=r"unknown walk profile 'bogus'; valid: roads, spot, streets"):
        get_walk_profile("bogus")
    with pytest.raises(ConfigError, match=r"MapConfig.walk: unknown walk profile 'car'; valid: roads, spot, streets"):
        MapConfig(walk="car")
    with pytest.raises(ConfigError, match=r"highway 'footway' is in both paths and roads"):
        WalkProfile(paths=("footway",), roads=("footway",))
    with pytest.raises(ConfigError, match=r"WalkProfile.paths must be a tuple of highway values, got 'footway'"):
        WalkProfile(paths="footway")
    with pytest.raises(ConfigError, match=r"WalkProfile.allow_roads must be a bool, got 'yes'"):
        WalkProfile(allow_roads="yes")
    with pytest.raises(ConfigError, match=r"MapConfig.walkable_highways must be a tuple of highway values"):
        MapConfig(walkable_highways="footway")
    assert MapConfig(walk="roads").walk is WALK_PROFILES["roads"] and MapConfig().walk == WALK_PROFILES["spot"]


def test_a_map_of_roads_only_says_how_to_walk_them(tmp_path: Path):
    f = tmp_path / "roads.osm"
    f.write_text(_osm({10: {"highway": "primary"}, 11: {"highway": "motorway"}}))
    with pytest.raises(MapError, match=r"highway values found: motorway, primary; 1 road/cycleway way\(s\) without "
                       r"a sidewalk or foot tag left out .*MapConfig\(walk='roads'\) or --allow-roads"):  # fmt: skip
        load_map(f)
    assert _way_ids(load_map(f, MapConfig(walk="roads"))) == {10}


def test_the_campus_graph_is_the_same_as_with_the_old_set(campus):
    old = load_map(config=MapConfig(walkable_highways=WALKABLE_HIGHWAYS))
    assert set(campus.graph.edges(keys=True)) == set(old.graph.edges(keys=True))
    assert {d["highway"] for _, _, d in campus.graph.edges(data=True)} <= set(PATHS)
    assert [p.label for p in campus.places] == [p.label for p in old.places]


def test_real_maps_default_profile_has_no_untagged_roads(real_map):
    from maps.osm import read_osm
    from maps.walk import foot_allowed, has_sidewalk

    for name in ("MC_Rockville_campus.osm", "West-Oakland.osm.bz2"):
        m = real_map(name)
        ways = read_osm(m.path).ways
        for _, _, d in m.graph.edges(data=True):
            if d["highway"] in ROADS:
                oids = d["osmid"] if isinstance(d["osmid"], list) else [d["osmid"]]
                for oid in oids:
                    tags = ways[int(oid)].tags
                    assert has_sidewalk(tags) or foot_allowed(tags), (name, oid, tags)
        roads = load_map(m.path, MapConfig(walk="roads"))
        primary = {d["highway"] for _, _, d in roads.graph.edges(data=True)} & {"primary", "secondary"}
        assert primary, f"{name}: the roads profile keeps its main roads"
        assert roads.graph.number_of_edges() > m.graph.number_of_edges()
    rockville = {d["highway"] for _, _, d in real_map("MC_Rockville_campus.osm").graph.edges(data=True)}
    assert not rockville & {"primary", "secondary", "tertiary", "residential"}  # none has a sidewalk tag
    oakland = real_map("West-Oakland.osm.bz2").graph
    assert {d["highway"] for _, _, d in oakland.edges(data=True)} & set(ROADS) == {"secondary"}  # sidewalk=right
