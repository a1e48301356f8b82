"""`CampusMap.corridors_within`: the walkable area inside a box, merged from the edges near it only."""

import pytest
from shapely.geometry import box


def test_corridors_within_equals_the_clipped_level():
    from maps.synthetic import street_grid

    m = street_grid(30 * 30, spacing_m=40.0, seed=1)
    b = (-100.0, -80.0, 60.0, 90.0)
    local = m.corridors_within(0.0, b)  # few of the level's edges: merged locally (nothing cached yet)
    assert 0.0 not in m._corridors
    clipped = m.corridors(0.0).intersection(box(*b))
    assert local.area == pytest.approx(clipped.area, rel=1e-9)
    assert local.symmetric_difference(clipped).area < 1e-6
    assert box(*b).buffer(1e-9).contains(local)
    again = m.corridors_within(0.0, b)  # now the merged level is there: clipped from it
    assert again.symmetric_difference(clipped).area < 1e-6


def test_corridors_within_off_the_map_is_empty(campus):
    _, _, xmax, ymax = campus.bounds()
    assert campus.corridors_within(campus.levels[0], (xmax + 100, ymax + 100, xmax + 200, ymax + 200)).is_empty


def test_a_generated_campus_grid_loads_with_its_places(tmp_path):
    from maps import load_map
    from maps.synthetic import campus_grid_osm

    path = tmp_path / "grid.osm"
    path.write_text(campus_grid_osm(400.0, spacing_m=40.0))
    m = load_map(path)
    xmin, ymin, xmax, ymax = m.bounds()
    assert m.levels == (0.0,) and m.graph.number_of_nodes() == 11 * 11
    assert xmax - xmin == pytest.approx(400.0, abs=1.0) and ymax - ymin == pytest.approx(400.0, abs=1.0)
    assert sorted(p.name for p in m.places) == ["Centre", "Corner NE", "Corner NW", "Corner SE", "Corner SW"]
    with pytest.raises(ValueError, match="0 < spacing_m <= side_m"):
        campus_grid_osm(10.0, spacing_m=40.0)
