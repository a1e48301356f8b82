"""`decision-nav bench maps`: the record it writes (one fresh process per map and part) and its user errors."""

import json

import pytest

from core.errors import UserError

pytest.importorskip("mujoco")


def test_bench_maps_records_start_time_and_peak_memory_per_map(tmp_path):
    from stack.experiments.bench_maps import run_bench, write_result

    r = run_bench(maps=["bundled"], parts=("sim",), steps=3)
    (row,) = r["maps"]
    sim = row["sim"]
    assert "error" not in sim, sim
    assert row["map"] == "bundled" and sim["window_m"] is None  # the bundled campus is built whole
    assert 0 < sim["start_in_process_s"] <= sim["start_s"] <= sim["process_s"]
    assert sim["peak_mb"] > 50 and sim["frame_mean"] > 20 and sim["far_frame_mean"] > 20
    assert row["within_targets"].keys() == {"sim"}
    assert r["machine"]["cpu"] and r["targets"] == {"start_s": 30.0, "peak_mb": 2048.0}
    path = write_result(r, str(tmp_path))
    assert path.name == "maps.json" and json.loads(path.read_text())["maps"][0]["map"] == "bundled"


@pytest.mark.parametrize(("kw", "words"), [({"parts": ("render",)}, "each must be one of sim, emulator, run"),
                                           ({"maps": ["nowhere.osm"]}, "--map nowhere.osm: no such file"),
                                           ({"steps": 0}, "--steps must be at least 1")])
def test_bench_maps_user_errors(kw, words):
    from stack.experiments.bench_maps import run_bench

    with pytest.raises(UserError, match=words):
        run_bench(**kw)


def test_default_maps_are_the_committed_ones_and_a_2km_campus():
    from stack.experiments.bench_maps import SYNTHETIC, default_maps

    found = default_maps()
    assert found[0] == "bundled" and found[-1] == SYNTHETIC
    assert any(m.endswith("tests/data/TUD_APB_indoor.osm") for m in found)
