"""`decision-nav places`, `route` and `bench planner`: output formats and one-line errors (exit code 2)."""

from __future__ import annotations

import json

import pytest

from stack.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_places_table_and_json(capsys):
    code, out, _ = run(capsys, "places")
    assert code == 0 and out.startswith("34 places on campus (levels 1, 2)") and "Vision Lab" in out
    code, out, _ = run(capsys, "places", "--json", "--level", "2")
    doc = json.loads(out)
    rows = doc["places"]
    assert code == 0 and rows and all(set(r) >= {"name", "ref", "level", "node"} and r["level"] == 2 for r in rows)
    assert doc["map"] == "campus" and doc["levels"] == [1.0, 2.0]
    report = doc["load_report"]
    assert report["places"] == 34 and report["dropped"] == [] and report["warnings"] == []
    assert report["lost_share"] == 0.0 and len(report["pieces"]) == 1
    assert next(r for r in rows if r["ref"] == "COM1-02-15")["building"] == "COM1"


def test_route_table_json_and_png(capsys, tmp_path):
    code, out, _ = run(capsys, "route", "--from", "COM1 Lobby", "--to", "com1-02-15", "--avoid-stairs")
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith("route COM1 Lobby (level 1) -> Vision Lab (COM1-02-15) (level 2): 55.9 m")
    assert [ln.split()[1] for ln in lines[2:-2]] == ["go-forward", "turn-left", "take-elevator", "turn-left"]
    assert lines[-2].split()[1] == "-" and "arrive" in lines[-2]
    assert lines[-1] == "metres by highway: corridor 55.9"  # the elevator ride adds no horizontal metres
    png = tmp_path / "route.png"
    code, out, _ = run(capsys, "route", "--from", "COM1 Lobby", "--to", "Bus Stop COM2", "--json", "--png", str(png))
    j = json.loads(out)
    assert code == 0 and {"length_m", "eta_s", "maneuvers", "path", "metres_by_highway"} <= set(j)
    assert [m["mode"] for m in j["maneuvers"]] == ["turn-right", "turn-left", "turn-right"]
    assert set(j["metres_by_highway"]) <= {"corridor", "footway"}
    assert sum(j["metres_by_highway"].values()) == pytest.approx(j["length_m"], abs=0.05)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_route_takes_the_labels_it_prints(capsys):
    # the header's `Name (ref)` label and a candidate as the ambiguity error lists it are accepted as input
    code, out, _ = run(capsys, "route", "--from", "COM1 Lobby", "--to", "Vision Lab (COM1-02-15)")
    assert code == 0 and out.startswith("route COM1 Lobby (level 1) -> Vision Lab (COM1-02-15) (level 2): ")
    code, _, err = run(capsys, "route", "--from", "pantry", "--to", "COM1 Lobby")
    first = err.split(" places match (", 1)[1].split("; ")[0]
    assert code == 2 and first.startswith("Pantry (COM1-02-P1) [node:") and first.endswith("in COM1]")
    code, out, _ = run(capsys, "route", "--from", first, "--to", "COM1 Lobby")
    assert code == 0 and out.startswith("route Pantry (COM1-02-P1) (level 2) -> COM1 Lobby (level 1): ")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["route", "--map", "/nowhere.osm", "--from", "a", "--to", "b"], "map file not found: /nowhere.osm"),
        (["route", "--from", "pantry", "--to", "COM1 Lobby"], "ambiguous place 'pantry': 2 places match"),
        (["route", "--from", "Visoin Lab", "--to", "COM1 Lobby"], "did you mean: Vision Lab"),
        (["route", "--from", "xy:900,900", "--to", "COM1 Lobby"], "is off the map"),
        (["route", "--from", "COM3 Lobby", "--to", "COM3-02-05", "--avoid-stairs"], "without stairs"),
        (["places", "--level", "7"], "level 7 does not exist on campus; levels: 1, 2"),
    ],
)
def test_errors_are_one_line(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.startswith("decision-nav: error: ") and message in err and err.count("\n") == 1
    assert "Traceback" not in err


def test_broken_and_empty_maps(capsys, tmp_path):
    bad = tmp_path / "bad.osm"
    bad.write_text("<osm><way></osm>")
    code, _, err = run(capsys, "places", "--map", str(bad))
    assert code == 2 and "broken OSM XML" in err
    empty = tmp_path / "empty.osm"
    empty.write_text("<osm version='0.6'><node id='1' lat='1' lon='2'/></osm>")
    code, _, err = run(capsys, "places", "--map", str(empty))
    assert code == 2 and "decision-nav: error:" in err and "Traceback" not in err


def test_walk_profile_flags(capsys, tmp_path):
    code, out, _ = run(capsys, "places", "--walk-profile", "roads", "--allow-roads")
    assert code == 0 and out.startswith("34 places on campus")  # the campus has no roads: same map
    road = tmp_path / "road.osm"
    road.write_text(
        "<osm version='0.6'>"
        "<node id='1' lat='1.0' lon='103.0'><tag k='name' v='Gate A'/></node><node id='2' lat='1.0' lon='103.0001'/>"
        "<node id='3' lat='1.0' lon='103.0002'><tag k='name' v='Gate B'/></node>"
        "<way id='10'><nd ref='1'/><nd ref='2'/><nd ref='3'/><tag k='highway' v='primary'/></way></osm>"
    )
    code, out, err = run(capsys, "route", "--map", str(road), "--from", "Gate A", "--to", "Gate B")
    assert code == 2 and "left out by the walk profile" in err and "--allow-roads" in err and err.count("\n") == 1
    code, out, _ = run(capsys, "route", "--map", str(road), "--from", "Gate A", "--to", "Gate B", "--allow-roads")
    assert code == 0 and out.splitlines()[-1].startswith("metres by highway: primary 22.")


def test_bench_small(capsys, tmp_path):
    import shutil
    from pathlib import Path

    real = tmp_path / "real"  # one small committed map (the default, every map in tests/data, is the bench's)
    real.mkdir()
    shutil.copy(Path(__file__).resolve().parents[1] / "data" / "West-Oakland.osm.bz2", real)
    code, out, _ = run(capsys, "bench", "planner", "--json", "--queries", "5", "--nodes", "3000",
                       "--real-maps", str(real), "--out", str(tmp_path))  # fmt: skip
    res = json.loads(out)
    assert code == 0
    assert {"route_campus_ms", "route_real_ms", "route_100k_ms", "tracker_update_us"} <= set(res)
    assert list(res["route_real_by_map_ms"]) == ["West-Oakland"]
    assert res["tracker_update_us"] > 0 and res["route_campus_ms"] > 0
    assert json.loads((tmp_path / "planner.json").read_text())["queries"] == 5
