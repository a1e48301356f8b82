"""A PNG of a route: one panel per level with corridors, rooms, the route and its maneuvers."""

from __future__ import annotations

from pathlib import Path

from maps import CampusMap, format_level
from planner.route import Route
from stack.modes import Mode

_STYLE = {
    Mode.TURN_LEFT: ("<", "tab:green", "L"),
    Mode.TURN_RIGHT: (">", "tab:orange", "R"),
    Mode.TAKE_ELEVATOR: ("s", "tab:purple", "E"),
}


def draw_route(campus_map: CampusMap, route: Route, out: str | Path, title: str | None = None) -> Path:
    """Write a PNG of `route` on `campus_map` to `out` (one panel per level the route uses)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    levels = route.levels or campus_map.levels[:1]
    fig, axes = plt.subplots(1, len(levels), figsize=(7 * len(levels), 6.5), squeeze=False)
    xs = [p[0] for p in route.polyline]
    ys = [p[1] for p in route.polyline]
    for ax, lv in zip(axes[0], levels):
        _draw_level(ax, campus_map, lv)
        for i in range(len(route.polyline) - 1):
            (x0, y0, l0), (x1, y1, l1) = route.polyline[i], route.polyline[i + 1]
            on = route.seg_levels[i][0] <= lv <= route.seg_levels[i][1]
            ax.plot([x0, x1], [y0, y1], color="tab:blue" if on else "0.6", lw=3 if on else 1,
                    ls="-" if on else ":", zorder=3, solid_capstyle="round")  # fmt: skip
        for m in route.maneuvers:
            if abs(m.level - lv) > 1e-6 and not (m.mode == Mode.TAKE_ELEVATOR and abs(m.to_level - lv) < 1e-6):
                continue
            marker, color, letter = _STYLE[m.mode]
            x, y = route.point_at(m.at_m)
            ax.scatter([x], [y], marker=marker, s=160, color=color, edgecolor="k", zorder=5)
            note = f"{letter} {m.at_m:.0f} m" + (f" -> L{format_level(m.to_level)}" if letter == "E" else "")
            ax.annotate(note, (x, y), xytext=(6, 6), textcoords="offset points", fontsize=8, zorder=6,
                        bbox={"boxstyle": "round", "fc": "white", "alpha": 0.8})  # fmt: skip
        (x0, y0, l0), (x1, y1, l1) = route.polyline[0], route.polyline[-1]
        if abs(l0 - lv) < 1e-6:
            ax.scatter([x0], [y0], marker="o", s=120, color="tab:green", edgecolor="k", zorder=6, label="start")
        if abs(l1 - lv) < 1e-6:
            ax.scatter([x1], [y1], marker="*", s=260, color="tab:red", edgecolor="k", zorder=6, label="goal")
        pad = 15.0
        ax.set_xlim(min(xs) - pad, max(xs) + pad)
        ax.set_ylim(min(ys) - pad, max(ys) + pad)
        ax.set_aspect("equal")
        ax.set_title(f"level {format_level(lv)}")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
    head = title or f"{route.origin.label} -> {route.destination.label}"
    fig.suptitle(f"{head}: {route.length_m:.0f} m, ETA {route.eta_s:.0f} s  (L/R turn, E elevator)")
    fig.tight_layout()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _draw_level(ax, campus_map: CampusMap, level: float) -> None:
    try:
        area = campus_map.corridors(level)
    except Exception:
        area = None
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath
    from shapely.geometry.polygon import orient

    for geom in getattr(area, "geoms", [area]) if area is not None else []:
        if geom is None or geom.is_empty:
            continue
        geom = orient(geom, 1.0)  # exterior counter-clockwise, holes clockwise: holes stay empty
        verts, codes = [], []
        for ring in (geom.exterior, *geom.interiors):
            xy = list(ring.coords)
            verts += xy
            codes += [MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY]
        ax.add_patch(PathPatch(MplPath(verts, codes), facecolor="0.88", edgecolor="none", zorder=1))
    for lv, poly, kind in campus_map.areas:
        if lv is not None and abs(lv - level) > 1e-6:
            continue
        ax.plot(*poly.exterior.xy, color="0.45" if kind == "building" else "0.7", lw=1.2 if kind == "building" else 0.7,
                zorder=2)  # fmt: skip
    for p in campus_map.places:
        if abs(p.level - level) < 1e-6:
            ax.annotate(p.ref or p.name or "", (p.x, p.y), fontsize=5.5, color="0.35", zorder=4)
    for e in campus_map.elevators:
        if level in e.nodes:
            ax.scatter([e.x], [e.y], marker="s", s=40, facecolor="none", edgecolor="tab:purple", zorder=4)
