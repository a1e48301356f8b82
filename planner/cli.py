"""CLI subcommands of the planner layer: `places`, `route`, and `bench planner`."""

from __future__ import annotations

import argparse
import json

from maps import WALK_PROFILES, MapError, format_level
from planner.errors import PlanError

USER_ERRORS = (MapError, PlanError)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `places` and `route` to `decision-nav`."""
    p = sub.add_parser(
        "places",
        help="list the named places of a map (rooms, labs, lobbies, elevator halls...)",
        description="List the named places of a map with their level, kind and graph node. Places are "
        "what `route --from/--to` accept by name or ref (ignoring case and accents; a unique part of a name "
        "works too). Places the loader could not use are logged as warnings and listed with the reason "
        "in --json (load_report).",
    )
    p.add_argument("--map", metavar="FILE", help="OSM XML map (.osm or .osm.bz2); default: the bundled campus map")
    _walk_args(p)
    p.add_argument("--level", type=float, help="only the places of this level")
    p.add_argument("--png", metavar="OUT", help="also draw the map to this PNG, one panel per level (or --level)")
    p.add_argument("--json", action="store_true",
                   help='print JSON: {"map", "levels", "places": [{"name", "ref", "level", "node", "kind", "x", "y", '
                   '"osm_id", "building"}], "load_report": what the loader used and dropped, and why}')  # fmt: skip
    p.set_defaults(func=_places)

    r = sub.add_parser(
        "route",
        help="plan a route between two places and print its maneuvers",
        description="Plan the fastest route and list the intentions along it (turn-left/turn-right at "
        "junctions, take-elevator at elevators, go-forward elsewhere). PLACE is a place name or ref (or "
        "the `Name (ref)` label, or a candidate as an error lists it), a node id (`node:123`), `lat,lon[,level]` (two bare numbers are always a lat,lon; negative values "
        "work as written: --from -34.60,-58.38), or local metres `xy:X,Y[,level]`.",
    )
    r.add_argument("--map", metavar="FILE", help="OSM XML map (.osm or .osm.bz2); default: the bundled campus map")
    _walk_args(r)
    r.add_argument("--from", dest="origin", required=True, metavar="PLACE", help="where the route starts")
    r.add_argument("--to", dest="destination", required=True, metavar="PLACE", help="where the route ends")
    r.add_argument("--avoid-stairs", action="store_true", help="use elevators only to change levels")
    r.add_argument("--json", action="store_true", help="print the route as JSON (length_m, eta_s, maneuvers, path)")
    r.add_argument("--png", metavar="OUT", help="also draw the map, the route and its maneuvers to this PNG")
    r.set_defaults(func=_route)


def register_bench(bench_sub: argparse._SubParsersAction) -> None:
    """Add `decision-nav bench planner`."""
    b = bench_sub.add_parser(
        "planner",
        help="route search and tracker update speed",
        description="Median route-planning time on the campus map, on each real map (the ones committed in "
        "tests/data, plus any other in ../shared/maps), and on a generated 100k-node street-like graph, plus "
        "the tracker update time.",
    )
    b.add_argument("--json", action="store_true", help="print the results as JSON")
    b.add_argument("--out", metavar="PATH", help="write JSON (and .md) here: a directory or a .json file")
    b.add_argument("--queries", type=int, default=200, help="route queries per map (default 200)")
    b.add_argument("--real-maps", metavar="DIR",
                   help="folder of real OSM maps, every .osm / .osm.bz2 in it (default: tests/data and ../shared/maps)")
    b.add_argument("--nodes", type=int, default=100_000, help="size of the generated graph (default 100000)")
    b.set_defaults(func=_bench)


def _walk_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--walk-profile", choices=sorted(WALK_PROFILES), default="spot",
                   help="which ways the robot may walk: spot (default: no roads without a sidewalk or foot "
                   "tag), streets (also residential streets), roads (every carriageway)")  # fmt: skip
    p.add_argument("--allow-roads", action="store_true",
                   help="also walk on carriageways without sidewalk or foot tags (the chosen profile with "
                   "allow_roads)")  # fmt: skip


def _load(path: str | None, args: argparse.Namespace | None = None):
    from dataclasses import replace

    from maps import MapConfig, get_walk_profile, load_map

    walk = get_walk_profile(getattr(args, "walk_profile", "spot"))
    if getattr(args, "allow_roads", False):
        walk = replace(walk, allow_roads=True)
    return load_map(path, MapConfig(walk=walk))


def _places(args: argparse.Namespace) -> int:
    m = _load(args.map, args)
    places = list(m.places)
    if args.level is not None:
        lv = m.check_level(args.level)
        places = [p for p in places if p.level == lv]
    if args.png:
        from planner.draw import draw_map

        draw_map(m, args.png, levels=None if args.level is None else (args.level,))
    if args.json:
        report = m.report.to_json() if m.report is not None else None
        out = {"map": m.name, "levels": list(m.levels), "places": [p.to_json() for p in places], "load_report": report}
        print(json.dumps(out, indent=1))
        return 0
    print(f"{len(places)} places on {m.name} (levels {m.levels_text()})")
    print(f"{'level':>5}  {'name':<28} {'ref':<14} {'kind':<16} {'node':>12}  building")
    for p in places:
        print(f"{format_level(p.level):>5}  {(p.name or '-'):<28} {(p.ref or '-'):<14} {p.kind:<16} {p.node:>12}  "
              f"{p.building or '-'}")  # fmt: skip
    if m.report is not None and m.report.dropped:
        counts = ", ".join(f"{n} {kind}" for kind, n in m.report.dropped_counts().items())
        print(f"{len(m.report.dropped)} mapped places left out ({counts}): see `places --json` (load_report)")
    if args.png:
        print(f"drawn to {args.png}")
    return 0


def _route(args: argparse.Namespace) -> int:
    from planner.planner import Planner

    m = _load(args.map, args)
    planner = Planner(m)
    route = planner.plan(args.origin, args.destination, avoid_stairs=args.avoid_stairs)
    if args.png:
        from planner.draw import draw_route

        draw_route(m, route, args.png)
    if args.json:
        print(json.dumps(route.to_json(), indent=1))
        return 0
    print(format_route(route))
    if args.png:
        print(f"drawn to {args.png}")
    return 0


def format_route(route) -> str:
    """The route as a table of its maneuvers."""
    o, d = route.origin, route.destination
    lines = [
        f"route {o.label} (level {format_level(o.level)}) -> {d.label} (level {format_level(d.level)}): "
        f"{route.length_m:.1f} m, ETA {route.eta_s:.0f} s{', no stairs' if route.avoid_stairs else ''}",
        f"{'at_m':>7}  {'mode':<14} {'node':>12}  {'level':>5}  note",
        f"{0.0:7.1f}  {'go-forward':<14} {str(route.nodes[0]) if route.nodes else '-':>12}  "
        f"{format_level(o.level):>5}  start",
    ]
    for m in route.maneuvers:
        lines.append(f"{m.at_m:7.1f}  {m.mode.label:<14} {m.node:>12}  {format_level(m.level):>5}  {m.describe()}")
    stairs = sum(1 for k in route.seg_kind if k == "stairs")
    end_note = "arrive" + (f" (route uses stairs over {stairs} segment(s), in go-forward)" if stairs else "")
    lines.append(f"{route.length_m:7.1f}  {'-':<14} {str(route.nodes[-1]) if route.nodes else '-':>12}  "
                 f"{format_level(d.level):>5}  {end_note}")  # fmt: skip
    by_hw = route.metres_by_highway()
    if by_hw:
        lines.append("metres by highway: " + ", ".join(f"{hw} {m:.1f}" for hw, m in by_hw.items()))
    return "\n".join(lines)


def _bench(args: argparse.Namespace) -> int:
    from planner.bench import run_bench, write_results

    results = run_bench(queries=args.queries, real_maps=args.real_maps, nodes=args.nodes)
    if args.out:
        write_results(results, args.out)
    if args.json:
        print(json.dumps(results, indent=1))
    else:
        for k, v in results.items():
            print(f"{k}: {v}")
    return 0
