"""The benchmark command (a tiny run) and the full statistical sweep (slow)."""

from __future__ import annotations

import json

import pytest

from stack.cli import main


def test_bench_cli_json(campus_map, tmp_path, capsys):
    out = tmp_path / "loc.json"
    rc = main(["bench", "localization", "--json", "--routes", "1", "--kidnaps", "1", "--length", "80",
               "--particles", "200", "--out", str(out)])  # fmt: skip
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    assert json.loads(out.read_text()) == printed
    for key in ("update_ms", "p95_error_m", "edge_match", "level_ok", "odom_only_p95_m"):
        assert key in printed
    assert printed["update_ms"] > 0 and printed["particles"] == 200
    for radius in ("", "_3m", "_5m"):  # the filter's recovery rate and the ideal estimator's, per radius
        for who in ("recovered", "oracle"):
            rate = printed[f"kidnap_{who}_within_3_fixes{radius}"]
            assert rate is None or 0.0 <= rate <= 1.0
    for who in ("recovered", "oracle"):  # a wider radius never recovers fewer kidnaps
        rates = [printed[f"kidnap_{who}_within_3_fixes{radius}"] for radius in ("", "_3m", "_5m")]
        assert None in rates or rates == sorted(rates), rates
    assert isinstance(printed["kidnap_misses_5m"], list)


def test_bench_cli_rejects_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exc:  # argparse: a count below 1 (core.argtypes)
        main(["bench", "localization", "--routes", "0"])
    assert exc.value.code == 2
    assert "--routes" in capsys.readouterr().err
    assert main(["bench", "localization", "--set", "no_such_field=1"]) == 2
    err = capsys.readouterr().err
    assert "no_such_field" in err and "surprise_weight" in err  # the valid fields are listed
    assert main(["bench", "localization", "--set", "num_particles=many"]) == 2
    assert "'many' is not a valid int" in capsys.readouterr().err
    assert main(["bench", "localization", "--set", "surprise_weight=2"]) == 2  # the dataclass validates it
    assert "LocalizerConfig.surprise_weight must be in (0, 1], got 2.0" in capsys.readouterr().err


def test_config_overrides_change_only_the_named_fields():
    from localization.cli import config_with
    from localization.config import LocalizerConfig

    cfg = config_with(["surprise_weight=0.03", "num_particles=500"])
    assert (cfg.surprise_weight, cfg.num_particles) == (0.03, 500)
    assert cfg.inject_weight == LocalizerConfig().inject_weight
    assert config_with([]) == LocalizerConfig()
    import dataclasses  # config_with parses by the default's type: a bool or str field would need more

    assert {type(f.default) for f in dataclasses.fields(LocalizerConfig)} <= {int, float}


@pytest.mark.slow
def test_statistical_sweep_meets_the_targets(campus_map):
    from localization.bench import run_bench

    r = run_bench(campus_map, routes=12, kidnaps=30, seed=1)
    assert r["p95_error_m"] <= 2.0
    assert r["edge_match"] >= 0.95
    assert r["level_ok"]
    assert r["kidnap_recovered_within_5_fixes"] >= 0.85
    assert r["update_ms"] <= 1.0
