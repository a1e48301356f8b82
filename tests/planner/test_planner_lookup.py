"""Places a person can pick: accent-free and partial names, ambiguity that says what tells places apart."""

from __future__ import annotations

import math

import pytest

from maps import load_map
from planner import AmbiguousPlaceError, Planner, UnknownPlaceError

LAT0, LON0 = 48.137, 11.575
M_PER_DEG = 111_320.0


def _ll(x: float, y: float) -> tuple[float, float]:
    return LAT0 + y / M_PER_DEG, LON0 + x / (M_PER_DEG * math.cos(math.radians(LAT0)))


@pytest.fixture(scope="module")
def town(tmp_path_factory):
    """A footway through two buildings A and B; three places named N (in A, in B, outside), accents, two
    charging stations of one name (in A, outside)."""
    nodes = {
        1: (0, 10, {}), 2: (50, 10, {}), 3: (100, 10, {}), 4: (150, 10, {}),
        11: (10, 0, {}), 12: (40, 0, {}), 13: (40, 20, {}), 14: (10, 20, {}),
        21: (60, 0, {}), 22: (90, 0, {}), 23: (90, 20, {}), 24: (60, 20, {}),
        31: (20, 10, {"name": "N", "amenity": "vending_machine"}),
        32: (75, 10, {"name": "N", "amenity": "vending_machine"}),
        33: (140, 10, {"name": "N", "amenity": "bench"}),
        34: (30, 10, {"name": "Café Müller", "amenity": "cafe"}),
        35: (80, 10, {"name": "Hörsaal Ökonomie", "ref": "HS-1"}),
        36: (120, 10, {"name": "Zentrale Studienberatung und Immatrikulationsamt"}),
        37: (25, 10, {"name": "Ladesäule für E-Bikes", "amenity": "charging_station"}),
        38: (130, 10, {"name": "Ladesäule für E-Bikes", "amenity": "charging_station"}),
    }  # fmt: skip
    ways = [  # the named nodes are on the footway (named nodes survive simplification)
        (100, [1, 31, 37, 34, 2, 32, 35, 3, 36, 38, 33, 4], {"highway": "footway"}),
        (101, [11, 12, 13, 14, 11], {"building": "university", "name": "Building A"}),
        (102, [21, 22, 23, 24, 21], {"building": "university", "name": "Building B"}),
    ]
    out = ["<osm version='0.6'>"]
    for nid, (x, y, tags) in nodes.items():
        lat, lon = _ll(x, y)
        t = "".join(f"<tag k='{k}' v='{v}'/>" for k, v in tags.items())
        out.append(f"<node id='{nid}' lat='{lat:.9f}' lon='{lon:.9f}'>{t}</node>")
    for wid, refs, tags in ways:
        t = "".join(f"<tag k='{k}' v='{v}'/>" for k, v in tags.items())
        out.append(f"<way id='{wid}'>" + "".join(f"<nd ref='{r}'/>" for r in refs) + t + "</way>")
    out.append("</osm>")
    path = tmp_path_factory.mktemp("town") / "town.osm"
    path.write_text("".join(out), encoding="utf-8")
    return load_map(path)


def test_places_know_their_building(town):
    by_building = sorted((p.building or "-") for p in town.places if p.name == "N")
    assert by_building == ["-", "Building A", "Building B"]
    assert next(p for p in town.places if p.name == "Building A").building is None


def test_ambiguity_lists_what_tells_places_apart(town):
    with pytest.raises(AmbiguousPlaceError) as err:
        Planner(town).resolve("N")
    msg = str(err.value)
    assert msg.startswith("ambiguous place 'N': 3 places match (")
    assert "in Building A]" in msg and "in Building B]" in msg
    assert msg.count("[node:") == 3 and "vending_machine" in msg and "bench" in msg and "level 0" in msg
    assert "at x " in msg and msg.endswith("give its node id (node:ID)")
    # each candidate's node id picks it
    node = int(msg.split("in Building B]")[0].rsplit("[node:", 1)[1].split(",")[0])
    assert Planner(town).resolve(f"node:{node}").node == node


def test_ambiguity_on_the_campus_names_buildings(planner):
    with pytest.raises(AmbiguousPlaceError) as err:
        planner.resolve("pantry")
    msg = str(err.value)
    assert "Pantry (COM1-02-P1) [node:" in msg and "kitchen, level 2" in msg
    assert "in COM1]" in msg and "in COM2]" in msg and msg.endswith("use its ref")


@pytest.mark.parametrize(
    ("query", "name"),
    [
        ("cafe muller", "Café Müller"),
        ("CAFÉ MÜLLER", "Café Müller"),
        ("horsaal okonomie", "Hörsaal Ökonomie"),
        ("hs-1", "Hörsaal Ökonomie"),
        ("müller", "Café Müller"),  # a unique part of a name
        ("studienberatung", "Zentrale Studienberatung und Immatrikulationsamt"),
        ("zentrale immat", "Zentrale Studienberatung und Immatrikulationsamt"),  # word prefixes
    ],
)
def test_accent_free_and_partial_names(town, query, name):
    assert Planner(town).resolve(query).place.name == name


def test_partial_names_on_the_campus(planner):
    assert planner.resolve("vending").place.name == "Vending Machine"
    assert planner.resolve("robotics").place.ref == "COM2-01-30"
    with pytest.raises(UnknownPlaceError) as err:
        planner.resolve("lab")
    msg = str(err.value)
    assert msg.startswith("unknown place 'lab' on campus; ") and "places contain it, did you mean: " in msg
    assert "Vision Lab (COM1-02-15)" in msg and "Robotics Lab (COM2-01-30)" in msg
    with pytest.raises(UnknownPlaceError, match=r"run `decision-nav places`"):
        planner.resolve("zz")  # too short to be a part of a name


def test_same_name_on_the_same_node_is_not_ambiguous(tmp_path):
    lat, lon = _ll(0, 0)
    lat2, lon2 = _ll(30, 0)
    f = tmp_path / "twins.osm"
    f.write_text(  # node 3, 0.1 m from node 1 and off the way, snaps to node 1
        f"<osm version='0.6'><node id='1' lat='{lat}' lon='{lon}'><tag k='name' v='Gate'/></node>"
        f"<node id='2' lat='{lat2}' lon='{lon2}'/><node id='3' lat='{lat + 1e-6}' lon='{lon}'>"
        "<tag k='name' v='Gate'/><tag k='ref' v='G2'/><tag k='barrier' v='gate'/></node>"
        "<way id='10'><nd ref='1'/><nd ref='2'/><tag k='highway' v='footway'/></way></osm>"
    )
    m = load_map(f)
    assert sorted(p.label for p in m.places) == ["Gate", "Gate (G2)"] and {p.node for p in m.places} == {1}
    assert Planner(m).resolve("gate").node == 1


# -- every list of candidates says what tells them apart; every label the tool prints is accepted ------------
@pytest.mark.parametrize("query", ["ladesaule", "ladesaeule fuer e-bikes"])  # a part of the name, a close spelling
def test_partial_and_close_matches_list_what_tells_places_apart(town, query):
    with pytest.raises(UnknownPlaceError) as err:
        Planner(town).resolve(query)  # not `did you mean: Ladesäule für E-Bikes, Ladesäule für E-Bikes?`
    msg = str(err.value)
    assert msg.startswith(f"unknown place {query!r} on town; ") and "did you mean: Ladesäule für E-Bikes [node:" in msg
    assert msg.count("Ladesäule für E-Bikes [node:") == 2 and msg.count("charging_station, level 0, at x ") == 2
    assert "in Building A]" in msg and msg.endswith("give its node id (node:ID)")
    assert ("2 places contain it" in msg) == (query == "ladesaule")


def test_a_listed_candidate_picks_its_place(town):
    planner = Planner(town)
    with pytest.raises(AmbiguousPlaceError) as err:
        planner.resolve("N")
    listed = str(err.value).split(" places match (", 1)[1].rsplit("); ", 1)[0].split("; ")
    picked = [planner.resolve(text) for text in listed]  # each candidate, pasted as printed
    assert len({e.node for e in picked}) == 3 and all(e.place.name == "N" for e in picked)
    hs1 = next(p for p in town.places if p.ref == "HS-1")
    assert planner.resolve(f"{hs1.label} [node:{hs1.node}]").place == hs1
    with pytest.raises(UnknownPlaceError, match=rf"no place 'N' at node:{hs1.node}"):
        planner.resolve(f"N [node:{hs1.node}, bench]")


@pytest.mark.parametrize("query", ["Hörsaal Ökonomie (HS-1)", "horsaal okonomie (hs-1)", " Hörsaal  Ökonomie (HS-1) "])
def test_the_name_ref_label_is_accepted(town, query):
    assert Planner(town).resolve(query).place.ref == "HS-1"


def test_the_labels_printed_on_a_campus_are_accepted(planner):
    assert planner.resolve("Vision Lab (COM1-02-15)").place.ref == "COM1-02-15"
    for p in planner.map.places:  # every label the tool prints picks a place at that label's spot
        end = planner.resolve(p.label) if len([q for q in planner.map.places if q.label == p.label]) == 1 else None
        assert end is None or end.node == p.node, p.label


def test_real_map_candidates_are_told_apart_and_accepted(real_map):
    jku = Planner(real_map("JKU_Linz_campus"))
    with pytest.raises(UnknownPlaceError) as err:
        jku.resolve("ladesaule")  # the audit: two identical bare `Linz AG Ladesäule für E-Bikes/-Scooter`
    msg = str(err.value)
    assert msg.count("Linz AG Ladesäule für E-Bikes/-Scooter [node:") == 2 and "charging_station" in msg
    assert "in Keplergebäude]" in msg
    node = int(msg.split("[node:", 2)[2].split(",")[0])
    assert jku.resolve(f"node:{node}").node == node
    rockville = Planner(real_map("MC_Rockville_campus"))
    # the audit: refused as unknown with `did you mean: S Campus Dr & Campus Dr (15324)`; it is two bus stops
    with pytest.raises(AmbiguousPlaceError) as err:
        rockville.resolve("S Campus Dr & Campus Dr (15324)")
    msg = str(err.value)
    assert msg.count("S Campus Dr & Campus Dr (15324) [node:") == 2 and msg.endswith("give its node id (node:ID)")
    listed = msg.split(" places match (", 1)[1].rsplit("); ", 1)[0].split("; ")
    assert len({rockville.resolve(text).node for text in listed}) == 2  # each, pasted as printed, picks it
