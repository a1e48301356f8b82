"""Pictures: one panel per level, titles that fit the figure, labels that never overlap."""

from __future__ import annotations

import itertools

import pytest

from planner.draw import draw_map, figure_map, figure_route, fit_title, place_labels


def _visible(fig):
    return [ax for ax in fig.axes if ax.get_visible()]


def _no_overlap(ax) -> bool:
    renderer = ax.figure.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer=renderer) for t in ax.texts]
    return not any(a.overlaps(b) for a, b in itertools.combinations(boxes, 2))


def _title_fits(fig) -> bool:
    fig.canvas.draw()
    box = fig._suptitle.get_window_extent(renderer=fig.canvas.get_renderer())
    return box.x0 >= 0 and box.x1 <= fig.bbox.width


def test_map_picture_has_one_panel_per_level(campus, tmp_path):
    import matplotlib.pyplot as plt

    fig, labels = figure_map(campus)
    axes = _visible(fig)
    assert [ax.get_title() for ax in axes] == ["level 1 (21 places)", "level 2 (13 places)"]
    assert len(labels) == 2 and all(lb.drawn for lb in labels)
    assert all(_no_overlap(ax) for ax in axes) and _title_fits(fig)
    plt.close(fig)
    png = draw_map(campus, tmp_path / "map.png", levels=(2,))
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_many_levels_in_rows(real_map):
    import matplotlib.pyplot as plt

    m = real_map("Berlin_Hbf_indoor.osm")
    fig, labels = figure_map(m)
    axes = _visible(fig)
    assert len(axes) == len(m.levels) >= 5
    assert len({round(ax.get_position().y0, 3) for ax in axes}) == 2  # two rows of at most three
    assert all(_no_overlap(ax) for ax in axes)
    assert sum(lb.skipped for lb in labels) > 0  # the station is dense: some labels had to go
    plt.close(fig)


def test_route_picture_per_route_level_with_a_long_title(planner):
    import matplotlib.pyplot as plt

    route = planner.plan("COM1 Lobby", "Vision Lab", avoid_stairs=True)
    title = "A route from the main lobby of COM1 to the Vision Lab on level 2 " * 3
    fig, labels = figure_route(planner.map, route, title=title)
    axes = _visible(fig)
    assert [ax.get_title() for ax in axes] == ["level 1", "level 2"]
    assert "\n" in fig._suptitle.get_text() and _title_fits(fig)
    assert all(_no_overlap(ax) for ax in axes)
    assert any(t.startswith("E ") for t in labels[0].drawn)  # the elevator maneuver is labelled first
    plt.close(fig)


def test_fit_title_wraps_and_shortens():
    assert fit_title("short", 6.5) == "short"
    text = "word " * 200
    lines = fit_title(text, 6.5, fontsize=12).splitlines()
    width = int(6.5 * 72 / (0.55 * 12))
    assert len(lines) == 3 and all(len(ln) <= width for ln in lines) and lines[-1].endswith("...")


def test_place_labels_skip_overlaps():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4, 4))
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 100)
    fig.canvas.draw()
    piled = place_labels(ax, [(50.0, 50.0, f"Room {i}") for i in range(10)])
    assert piled.drawn == ["Room 0"] and piled.skipped == 9
    spread = place_labels(ax, [(5.0, 10.0 * i, f"R{i}") for i in range(1, 9)], taken=[])
    assert len(spread.drawn) == 8 and spread.skipped == 0
    outside = place_labels(ax, [(500.0, 500.0, "far away")])
    assert outside.drawn == [] and outside.skipped == 0
    plt.close(fig)


@pytest.mark.parametrize("level", [None, "2"])
def test_places_png_cli(tmp_path, capsys, level):
    from stack.cli import main

    out = tmp_path / "places.png"
    argv = ["places", "--png", str(out)] + (["--level", level] if level else [])
    assert main(argv) == 0
    assert out.read_bytes()[:4] == b"\x89PNG" and f"drawn to {out}" in capsys.readouterr().out
