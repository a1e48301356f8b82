"""Coordinates west and south of zero on every CLI, and the rule for bare `A,B` (always a lat,lon)."""

from __future__ import annotations

import json
import math

import pytest

from core.argtypes import NavArgumentParser, is_number_list
from maps import load_map
from planner import OffMapError, PlaceError, Planner
from stack.cli import build_parser, main

# a small square of footways in Buenos Aires (south and west of zero)
LAT0, LON0 = -34.6037, -58.3816
M_PER_DEG = 111_320.0


def _ll(x: float, y: float) -> tuple[float, float]:
    return LAT0 + y / M_PER_DEG, LON0 + x / (M_PER_DEG * math.cos(math.radians(LAT0)))


@pytest.fixture(scope="module")
def baires(tmp_path_factory):
    pts = {1: (0, 0), 2: (80, 0), 3: (80, 60), 4: (0, 60)}
    names = {1: "Plaza de Mayo", 3: "Cabildo"}
    out = ["<osm version='0.6'>"]
    for nid, (x, y) in pts.items():
        lat, lon = _ll(x, y)
        tag = f"<tag k='name' v='{names[nid]}'/>" if nid in names else ""
        out.append(f"<node id='{nid}' lat='{lat:.8f}' lon='{lon:.8f}'>{tag}</node>")
    out.append("<way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/><nd ref='4'/><nd ref='1'/>"
               "<tag k='highway' v='footway'/></way></osm>")  # fmt: skip
    path = tmp_path_factory.mktemp("baires") / "baires.osm"
    path.write_text("".join(out))
    return path


def _geo(x: float, y: float) -> str:
    lat, lon = _ll(x, y)
    return f"{lat:.6f},{lon:.6f}"


def test_route_from_negative_coordinates_both_spellings(baires, capsys):
    start = _geo(40, 0)
    for argv in (["--from", start, "--to", "Cabildo"], [f"--from={start}", "--to", "Cabildo"]):
        code = main(["route", "--map", str(baires), *argv, "--json"])
        out = capsys.readouterr()
        assert code == 0, out.err
        j = json.loads(out.out)
        assert j["length_m"] == pytest.approx(40 + 60, abs=0.5)  # 40 m along the south side, 60 m north
    code = main(["route", "--map", str(baires), "--from", "Plaza de Mayo", "--to", _geo(80, 30)])
    assert code == 0 and "Plaza de Mayo" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "dest", "value"),
    [
        (["route", "--from", "-34.60,-58.38", "--to", "-1.5,-2.5,1"], "origin", "-34.60,-58.38"),
        (["route", "--from", "a", "--to", "-1.5,-2.5,1"], "destination", "-1.5,-2.5,1"),
        (["run", "--goal", "-34.60,-58.38"], "goal", "-34.60,-58.38"),
        (["run", "--start", "-3,-4"], "start", "-3,-4"),
        (["demo", "--start", "-34.6,-58.3", "--goal", "-34.7,-58.4"], "goal", "-34.7,-58.4"),
        (["goto", "-34.60,-58.38"], "place", "-34.60,-58.38"),
        (["goto", "-3e1,-4.5@2"], "place", "-3e1,-4.5@2"),
    ],
)
def test_every_place_option_takes_negative_coordinates(argv, dest, value):
    args = build_parser().parse_args(argv)
    assert getattr(args, dest) == value


def test_number_lists_only():
    assert is_number_list("-34.60,-58.38") and is_number_list("-63.48,2.1,0.5,1") and is_number_list("-.5, -1")
    assert not is_number_list("-5") and not is_number_list("--from") and not is_number_list("-v,x")
    p = NavArgumentParser(prog="t")
    p.add_argument("--init-pose")
    p.add_argument("-v", action="store_true")
    a = p.parse_args(["--init-pose", "-63.480000,-2.100000,0.5,1", "-v"])
    assert a.init_pose == "-63.480000,-2.100000,0.5,1" and a.v
    with pytest.raises(SystemExit):
        p.parse_args(["--init-pose", "-x"])  # still an unknown option, as argparse would say


def test_lat_lon_of_another_continent_is_refused(campus, capsys):
    p = Planner(campus)
    with pytest.raises(OffMapError) as err:
        p.resolve("-34.60,-58.38")
    msg = str(err.value)
    assert msg.startswith("'-34.60,-58.38' as lat,lon is 15,8")  # Singapore to Buenos Aires
    assert "km from the map campus (around lat 1.2949, lon 103.7737)" in msg
    assert msg.endswith("for local metres write xy:-34.60,-58.38")
    # the CLI: one line, exit 2 (before: a 167 m route from local metres -34.6, -58.38)
    code = main(["route", "--from", "-34.60,-58.38", "--to", "COM1 Lobby"])
    err_text = capsys.readouterr().err
    assert code == 2 and "km from the map campus" in err_text and err_text.count("\n") == 1


def test_bare_numbers_are_a_lat_lon(campus):
    p = Planner(campus)
    lab = next(pl for pl in campus.places if pl.ref == "COM1-02-15")
    with pytest.raises(OffMapError, match=r"'72,33' as lat,lon is [\d,]+ km from the map campus"):
        p.resolve("72,33")  # local metres need xy:
    with pytest.raises(PlaceError, match=r"'120,33' is not a lat,lon .*; for local metres write xy:120,33"):
        p.resolve("120,33")
    e = p.resolve(f"xy:{lab.x:.2f},{lab.y:.2f},2")
    assert e.level == 2.0 and abs(e.x - lab.x) < 0.01
    # a few km away: the usual off-the-map message in metres
    with pytest.raises(OffMapError, match=r"off the map: \d+\.\d m from the nearest walkable way"):
        p.resolve("1.30,103.80")


def test_far_lat_lon_on_a_southern_map(baires):
    m = load_map(baires)
    p = Planner(m)
    assert p.resolve(_geo(40, 0.5)).level == 0.0
    with pytest.raises(OffMapError, match=r"as lat,lon is [\d,]+ km from the map baires \(around lat -34\.60"):
        p.resolve("1.2949,103.7737")
