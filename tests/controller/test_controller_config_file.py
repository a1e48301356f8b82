"""Training config files: `base:` composition (a lineage step names only what it changes), errors
that name the file, and the shipped lineage loading to complete, valid configs."""

from __future__ import annotations

from pathlib import Path

import pytest

from controller.errors import ConfigError
from controller.train_config import load_config_file

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def test_a_base_lies_beneath_and_mappings_merge_key_by_key(tmp_path):
    (tmp_path / "a.yaml").write_text(
        "train:\n  epochs: 3\n  seed: 1\n  dataset: {seq_len: 40, task_weights: {campus: 2.0}}\nmodel: {width: 0.5}\n"
    )
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.yaml").write_text(
        "base: ../a.yaml\ntrain:\n  seed: 2\n  dataset: {task_weights: {blindspot: 4.0}}\n"
    )
    cfg, model = load_config_file(tmp_path / "sub" / "b.yaml")
    assert (cfg.epochs, cfg.seed, cfg.dataset.seq_len) == (3, 2, 40)
    assert cfg.dataset.task_weights == {"campus": 2.0, "blindspot": 4.0}
    assert model == {"width": 0.5}


def test_bad_bases_are_one_line_errors_naming_the_file(tmp_path):
    (tmp_path / "loop1.yaml").write_text("base: loop2.yaml\n")
    (tmp_path / "loop2.yaml").write_text("base: loop1.yaml\n")
    with pytest.raises(ConfigError, match="cycle"):
        load_config_file(tmp_path / "loop1.yaml")
    (tmp_path / "self.yaml").write_text("base: self.yaml\n")
    with pytest.raises(ConfigError, match="cycle"):
        load_config_file(tmp_path / "self.yaml")
    (tmp_path / "missing.yaml").write_text("base: nowhere.yaml\n")
    with pytest.raises(ConfigError, match=r"nowhere.yaml does not exist \(base of"):
        load_config_file(tmp_path / "missing.yaml")
    (tmp_path / "num.yaml").write_text("base: 3\n")
    with pytest.raises(ConfigError, match="base=3"):
        load_config_file(tmp_path / "num.yaml")
    (tmp_path / "badbase.yaml").write_text("train: {epochs: 0}\n")
    (tmp_path / "child.yaml").write_text("base: badbase.yaml\ntrain: {seed: 1}\n")
    with pytest.raises(ConfigError, match=r"child\.yaml: .*epochs"):
        load_config_file(tmp_path / "child.yaml")


@pytest.mark.parametrize("path", sorted((CONFIGS / "train").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_training_config_loads(path):
    cfg, _ = load_config_file(path)
    assert cfg.epochs >= 1


def test_the_shipped_lineage_composes_to_each_steps_settings():
    """Each step of the shipped checkpoint's lineage names what it changes over the step before."""
    step8, _ = load_config_file(CONFIGS / "train" / "decision-step8.yaml")
    assert (step8.epochs, step8.seed, step8.lr_milestones, step8.base_lr) == (2, 8, (0.5,), 1.28e-7)
    assert (step8.dataset.seq_len, step8.dataset.k2, step8.dataset.sequences_per_epoch) == (95, 25, 360)
    assert step8.dataset.task_weights == {"campus": 2.0, "blindspot": 6.0, "pedestrian": 4.0}
