"""PNGs of a map and of a route: one panel per level, titles wrapped to fit, labels that do not overlap.

`draw_route` draws the levels a route uses; `draw_map` every level of a map (`places --png`). Panels
are laid out in rows of at most `MAX_COLUMNS`. Place labels are placed greedily (maneuvers, start and
goal first, then places by kind: buildings, elevator halls, lobbies, rooms) and a label whose box would
overlap one already drawn is skipped.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

from core.modes import Mode
from maps import CampusMap, format_level
from planner.route import Route

_STYLE = {
    Mode.TURN_LEFT: ("<", "tab:green", "L"),
    Mode.TURN_RIGHT: (">", "tab:orange", "R"),
    Mode.TAKE_ELEVATOR: ("s", "tab:purple", "E"),
}
MAX_COLUMNS = 3
PANEL_IN = (6.5, 6.0)  # inches per panel
_KIND_RANK = {"building": 0, "elevator_hall": 1, "lobby": 2, "lab": 3, "room": 4}


@dataclass
class Labels:
    """What `place_labels` did on one panel: the texts drawn and the number skipped as overlapping."""

    drawn: list[str]
    skipped: int


def fit_title(text: str, width_in: float, fontsize: float = 12.0) -> str:
    """`text` wrapped to lines that fit `width_in` inches at `fontsize` (about 0.55 em a character)."""
    chars = max(12, int(width_in * 72.0 / (0.55 * fontsize)))
    lines = textwrap.wrap(text, width=chars, break_long_words=True, break_on_hyphens=False)
    if len(lines) > 3:  # never more than three lines: shorten the last
        lines = [*lines[:2], textwrap.shorten(" ".join(lines[2:]), width=chars, placeholder=" ...")]
    return "\n".join(lines)


def place_labels(ax, items: list[tuple[float, float, str]], *, fontsize: float = 6.0, pad_px: float = 2.0,
                 taken: list | None = None, **text_kw) -> Labels:  # fmt: skip
    """Annotate `items` (x, y, text) in order, skipping any whose box overlaps one drawn before.

    Call after the axis limits are set. `taken`: boxes (display coordinates) already occupied, shared
    between calls on the same axis; the boxes drawn here are appended to it.
    """
    from matplotlib.transforms import Bbox

    renderer = ax.figure.canvas.get_renderer()
    boxes = taken if taken is not None else []
    drawn, skipped = [], 0
    x0, x1 = sorted(ax.get_xlim())
    y0, y1 = sorted(ax.get_ylim())
    for x, y, text in items:
        if not text or not (x0 <= x <= x1 and y0 <= y <= y1):
            continue
        t = ax.annotate(text, (x, y), xytext=(3, 3), textcoords="offset points", fontsize=fontsize, **text_kw)
        b = t.get_window_extent(renderer=renderer)
        box = Bbox.from_extents(b.x0 - pad_px, b.y0 - pad_px, b.x1 + pad_px, b.y1 + pad_px)
        if any(box.overlaps(b) for b in boxes):
            t.remove()
            skipped += 1
            continue
        boxes.append(box)
        drawn.append(text)
    return Labels(drawn, skipped)


def _panels(n: int):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = min(n, MAX_COLUMNS)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(PANEL_IN[0] * cols, PANEL_IN[1] * rows + 0.6), squeeze=False)
    flat = [ax for row in axes for ax in row]
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def _save(fig, out: str | Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _place_items(campus_map: CampusMap, level: float) -> list[tuple[float, float, str]]:
    here = [p for p in campus_map.places if abs(p.level - level) < 1e-6]
    here.sort(key=lambda p: (_KIND_RANK.get(p.kind, 5), len(p.ref or p.name or "")))
    return [(p.x, p.y, p.ref or p.name or "") for p in here]


def figure_route(campus_map: CampusMap, route: Route, title: str | None = None):
    """The matplotlib Figure of `draw_route` (one panel per level the route uses) and its `Labels`."""
    levels = route.levels or campus_map.levels[:1]
    fig, axes = _panels(len(levels))
    xs = [p[0] for p in route.polyline]
    ys = [p[1] for p in route.polyline]
    labels = []
    for ax, lv in zip(axes, levels):
        _draw_level(ax, campus_map, lv)
        for i in range(len(route.polyline) - 1):
            (x0, y0, l0), (x1, y1, l1) = route.polyline[i], route.polyline[i + 1]
            on = route.seg_levels[i][0] <= lv <= route.seg_levels[i][1]
            ax.plot([x0, x1], [y0, y1], color="tab:blue" if on else "0.6", lw=3 if on else 1,
                    ls="-" if on else ":", zorder=3, solid_capstyle="round")  # fmt: skip
        pad = 15.0
        ax.set_xlim(min(xs) - pad, max(xs) + pad)
        ax.set_ylim(min(ys) - pad, max(ys) + pad)
        ax.set_aspect("equal")
        notes = []
        for m in route.maneuvers:
            if abs(m.level - lv) > 1e-6 and not (m.mode == Mode.TAKE_ELEVATOR and abs(m.to_level - lv) < 1e-6):
                continue
            marker, color, letter = _STYLE[m.mode]
            x, y = route.point_at(m.at_m)
            ax.scatter([x], [y], marker=marker, s=160, color=color, edgecolor="k", zorder=5)
            notes.append((x, y, f"{letter} {m.at_m:.0f} m" + (f" -> L{format_level(m.to_level)}" if letter == "E" else "")))
        (x0, y0, l0), (x1, y1, l1) = route.polyline[0], route.polyline[-1]
        if abs(l0 - lv) < 1e-6:
            ax.scatter([x0], [y0], marker="o", s=120, color="tab:green", edgecolor="k", zorder=6, label="start")
        if abs(l1 - lv) < 1e-6:
            ax.scatter([x1], [y1], marker="*", s=260, color="tab:red", edgecolor="k", zorder=6, label="goal")
        ax.set_title(f"level {format_level(lv)}")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        fig.canvas.draw()  # axis limits and aspect in force before measuring label boxes
        taken: list = []
        first = place_labels(ax, notes, fontsize=8, taken=taken, zorder=6,
                             bbox={"boxstyle": "round", "fc": "white", "alpha": 0.8})  # fmt: skip
        rest = place_labels(ax, _place_items(campus_map, lv), fontsize=5.5, taken=taken, color="0.35", zorder=4)
        labels.append(Labels(first.drawn + rest.drawn, first.skipped + rest.skipped))
    head = title or f"{route.origin.label} -> {route.destination.label}"
    text = f"{head}: {route.length_m:.0f} m, ETA {route.eta_s:.0f} s  (L/R turn, E elevator)"
    fig.suptitle(fit_title(text, fig.get_figwidth()))
    return fig, labels


def draw_route(campus_map: CampusMap, route: Route, out: str | Path, title: str | None = None) -> Path:
    """Write a PNG of `route` on `campus_map` to `out` (one panel per level the route uses)."""
    fig, _ = figure_route(campus_map, route, title)
    return _save(fig, out)


def figure_map(campus_map: CampusMap, levels=None, title: str | None = None):
    """The matplotlib Figure of `draw_map` (one panel per level, all levels by default) and its `Labels`."""
    levels = tuple(campus_map.check_level(lv) for lv in levels) if levels else campus_map.levels
    fig, axes = _panels(len(levels))
    xmin, ymin, xmax, ymax = campus_map.bounds()
    labels = []
    for ax, lv in zip(axes, levels):
        _draw_level(ax, campus_map, lv)
        pad = 10.0
        ax.set_xlim(xmin - pad, xmax + pad)
        ax.set_ylim(ymin - pad, ymax + pad)
        ax.set_aspect("equal")
        n = sum(1 for p in campus_map.places if abs(p.level - lv) < 1e-6)
        ax.set_title(f"level {format_level(lv)} ({n} place{'' if n == 1 else 's'})")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        fig.canvas.draw()
        labels.append(place_labels(ax, _place_items(campus_map, lv), fontsize=6, color="0.25", zorder=4))
    text = title or (f"{campus_map.name}: {len(campus_map.places)} places on levels {campus_map.levels_text()}, "
                     f"{len(campus_map.elevators)} elevators")  # fmt: skip
    fig.suptitle(fit_title(text, fig.get_figwidth()))
    return fig, labels


def draw_map(campus_map: CampusMap, out: str | Path, levels=None, title: str | None = None) -> Path:
    """Write a PNG of the map to `out`: one panel per level, walkable area, rooms, places, elevators."""
    fig, _ = figure_map(campus_map, levels, title)
    return _save(fig, out)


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
            ax.scatter([p.x], [p.y], s=6, color="0.4", zorder=4)
    for e in campus_map.elevators:
        if level in e.nodes:
            ax.scatter([e.x], [e.y], marker="s", s=40, facecolor="none", edgecolor="tab:purple", zorder=4)
