"""Reading OSM XML (plain or .bz2) into plain node, way and relation records, with clear errors.

A truncated or corrupt file, or one in a format this reader does not take (PBF, gzip), is a one-line
MapError naming the file, never a traceback.
"""

from __future__ import annotations

import bz2
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from maps.errors import MapError


@dataclass(frozen=True)
class OsmNode:
    """One OSM node: WGS84 position and its tags."""

    id: int
    lat: float
    lon: float
    tags: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class OsmWay:
    """One OSM way: its node ids in order and its tags."""

    id: int
    nodes: tuple[int, ...]
    tags: dict[str, str] = field(default_factory=dict)

    @property
    def closed(self) -> bool:
        """True for a ring (first node == last node, at least 4 refs)."""
        return len(self.nodes) >= 4 and self.nodes[0] == self.nodes[-1]


@dataclass(frozen=True)
class OsmRelation:
    """One OSM relation: its members as (type, ref, role) and its tags (read for the load report)."""

    id: int
    members: tuple[tuple[str, int, str], ...]
    tags: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class OsmData:
    """All nodes, ways and relations of one OSM XML file."""

    nodes: dict[int, OsmNode]
    ways: dict[int, OsmWay]
    relations: dict[int, OsmRelation] = field(default_factory=dict)


_MAGIC = {
    b"\x1f\x8b": "gzip-compressed (decompress it, or recompress as .osm.bz2)",
    b"PK\x03\x04": "a zip archive (extract the .osm file from it)",
}


def check_map_path(path: str | Path) -> Path:
    """The path as a Path; MapError when it does not exist or is not a file."""
    p = Path(path)
    if not p.exists():
        raise MapError(f"map file not found: {p}")
    if not p.is_file():
        raise MapError(f"map path is not a file: {p}")
    return p


def read_osm(path: str | Path) -> OsmData:
    """Parse an OSM XML file (`.osm`, `.xml`, or bz2-compressed `.osm.bz2`).

    Raises MapError for a missing file, broken XML, or a document that is not OSM XML.
    """
    p = check_map_path(path)
    _check_format(p)
    try:
        if p.suffix == ".bz2":
            with bz2.open(p, "rb") as fh:
                root = ET.parse(fh).getroot()
        else:
            root = ET.parse(p).getroot()
    except ET.ParseError as err:
        raise MapError(f"broken OSM XML in {p} (truncated or corrupt?): {err}") from None
    except EOFError:
        raise MapError(f"truncated map file {p}: the bz2 stream ends early (download it again)") from None
    except (OSError, ValueError) as err:  # bz2: "Invalid data stream"; a directory or permission error
        raise MapError(f"cannot read map file {p}: {err}") from None
    if root.tag != "osm":
        raise MapError(f"{p} is not OSM XML: root element is <{root.tag}>, expected <osm>")
    nodes: dict[int, OsmNode] = {}
    ways: dict[int, OsmWay] = {}
    relations: dict[int, OsmRelation] = {}
    for el in root:
        if el.tag == "node":
            try:
                nid = int(el.attrib["id"])
                lat = float(el.attrib["lat"])
                lon = float(el.attrib["lon"])
            except (KeyError, ValueError) as err:
                raise MapError(f"broken OSM XML in {p}: node without valid id/lat/lon ({err})") from None
            tags = {t.attrib["k"]: t.attrib.get("v", "") for t in el if t.tag == "tag" and "k" in t.attrib}
            nodes[nid] = OsmNode(nid, lat, lon, tags)
        elif el.tag == "way":
            try:
                wid = int(el.attrib["id"])
                refs = tuple(int(nd.attrib["ref"]) for nd in el if nd.tag == "nd")
            except (KeyError, ValueError) as err:
                raise MapError(f"broken OSM XML in {p}: way without valid id/refs ({err})") from None
            tags = {t.attrib["k"]: t.attrib.get("v", "") for t in el if t.tag == "tag" and "k" in t.attrib}
            ways[wid] = OsmWay(wid, refs, tags)
        elif el.tag == "relation":
            try:
                rid = int(el.attrib["id"])
                members = tuple(
                    (m.attrib.get("type", ""), int(m.attrib["ref"]), m.attrib.get("role", ""))
                    for m in el
                    if m.tag == "member"
                )
            except (KeyError, ValueError) as err:
                raise MapError(f"broken OSM XML in {p}: relation without valid id/members ({err})") from None
            tags = {t.attrib["k"]: t.attrib.get("v", "") for t in el if t.tag == "tag" and "k" in t.attrib}
            relations[rid] = OsmRelation(rid, members, tags)
    return OsmData(nodes, ways, relations)


def _check_format(p: Path) -> None:
    """MapError for a file that is not (bz2-compressed) OSM XML: PBF, gzip, zip, empty."""
    try:
        with p.open("rb") as fh:
            head = fh.read(64)
    except OSError as err:
        raise MapError(f"cannot read map file {p}: {err}") from None
    if not head:
        raise MapError(f"empty map file {p}")
    if p.name.endswith(".pbf") or b"OSMHeader" in head:
        raise MapError(
            f"{p} is OSM PBF, which this loader does not read; convert it to XML first "
            f"(`osmium cat {p.name} -o {p.name.removesuffix('.pbf').removesuffix('.osm')}.osm`)"
        )
    for magic, what in _MAGIC.items():
        if head.startswith(magic):
            raise MapError(f"{p} is {what}; the loader reads .osm and .osm.bz2")
    if p.suffix != ".bz2" and head.startswith(b"BZh"):
        raise MapError(f"{p} is bz2-compressed: name it {p.name}.bz2 (or decompress it)")
    if p.suffix == ".bz2" and not head.startswith(b"BZh"):
        raise MapError(f"{p} is not bz2-compressed (no bz2 header): rename it to .osm if it is plain XML")
