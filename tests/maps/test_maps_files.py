"""Truncated, corrupt or foreign map files: one MapError line naming the file, never a traceback."""

from __future__ import annotations

import bz2
import gzip

import pytest

from maps import MapError, bundled_map_path, load_map
from stack.cli import main


def _campus_bytes() -> bytes:
    return bundled_map_path().read_bytes()


def _cases(tmp_path):
    data = _campus_bytes()
    packed = bz2.compress(data)
    files = {
        "truncated.osm": data[: len(data) // 2],
        "cut-in-a-tag.osm": data[: data.index(b"<tag", 2000) + 7],
        "truncated.osm.bz2": packed[: len(packed) // 2],
        "corrupt.osm.bz2": b"BZh91AY&SY" + bytes(range(256)) * 8,
        "plain-named.osm.bz2": data,
        "packed-named.osm": packed,
        "map.osm.pbf": b"\x00\x00\x00\x0d\x0a\x09OSMHeader\x18\x7f" + bytes(64),
        "map.osm.gz": gzip.compress(data),
        "empty.osm": b"",
        "binary.osm": bytes(range(256)) * 4,
    }
    out = {}
    for name, content in files.items():
        p = tmp_path / name
        p.write_bytes(content)
        out[name] = p
    return out


EXPECTED = {
    "truncated.osm": "broken OSM XML in",
    "cut-in-a-tag.osm": "broken OSM XML in",
    "truncated.osm.bz2": "truncated map file",
    "corrupt.osm.bz2": "cannot read map file",
    "plain-named.osm.bz2": "is not bz2-compressed",
    "packed-named.osm": "is bz2-compressed: name it packed-named.osm.bz2",
    "map.osm.pbf": "is OSM PBF, which this loader does not read",
    "map.osm.gz": "is gzip-compressed",
    "empty.osm": "empty map file",
    "binary.osm": "broken OSM XML in",
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_map_file_is_one_line_error(tmp_path, name):
    path = _cases(tmp_path)[name]
    with pytest.raises(MapError) as err:
        load_map(path)
    msg = str(err.value)
    assert EXPECTED[name] in msg and name in msg and "\n" not in msg


@pytest.mark.parametrize("name", ["truncated.osm.bz2", "map.osm.pbf", "truncated.osm"])
def test_cli_reports_bad_map_file_in_one_line(tmp_path, capsys, name):
    path = _cases(tmp_path)[name]
    code = main(["places", "--map", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("decision-nav: error: ") and err.count("\n") == 1
    assert name in err and "Traceback" not in err


def test_clipped_extract_says_how_to_export_it(tmp_path):
    """An extract clipped at its border: walkable ways refer to nodes the file does not have."""
    f = tmp_path / "clipped.osm"
    f.write_text(
        "<osm version='0.6'>"
        "<node id='1' lat='1.0' lon='103.0'/><node id='2' lat='1.0' lon='103.0005'/>"
        "<way id='10'><nd ref='1'/><nd ref='2'/><nd ref='99'/><tag k='highway' v='footway'/></way>"
        "</osm>"
    )
    with pytest.raises(MapError, match=r"clipped\.osm is a clipped extract: 1 node\(s\) of its ways are missing "
                       r"from the file; export it with complete ways"):  # fmt: skip
        load_map(f)


def test_room_with_missing_nodes_is_the_same_error(tmp_path):
    f = tmp_path / "room.osm"
    f.write_text(
        "<osm version='0.6'>"
        "<node id='1' lat='1.0' lon='103.0'/><node id='2' lat='1.0' lon='103.0005'/>"
        "<node id='3' lat='1.0003' lon='103.0005'/>"
        "<way id='10'><nd ref='1'/><nd ref='2'/><tag k='highway' v='footway'/></way>"
        "<way id='11'><nd ref='2'/><nd ref='3'/><nd ref='98'/><nd ref='97'/><nd ref='2'/><tag k='indoor' v='room'/>"
        "<tag k='name' v='Clipped Room'/></way>"
        "</osm>"
    )
    with pytest.raises(MapError, match=r"room\.osm is a clipped extract: 2 node\(s\) of its ways are missing"):
        load_map(f)
