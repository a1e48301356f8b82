"""Training in two DDP ranks spawned from Python (controller.launch): the counters of one job, and a
SIGTERM to the caller that stops both ranks at one resume point."""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import pytest

from controller.dataset import DatasetConfig
from controller.launch import train_processes
from controller.train import TrainConfig

TINY = {"image_size": 32, "width": 0.125}
DS = DatasetConfig(seq_len=10, k1=10, k2=10, min_seq_len=5, val_fraction=0.34, sequences_per_epoch=24)


def _cfg(**kw) -> TrainConfig:
    return TrainConfig(epochs=1000, batch_size=4, threads=1, lr_rule="cosine", peak_lr=1e-3, dataset=DS, **kw)


@pytest.mark.timeout(600)
def test_two_ranks_share_one_batch_and_count_one_job(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "d", episodes=4, frames=60)
    res = train_processes(2, "decision", data, tmp_path / "run", _cfg(max_updates=3), "default", TINY,
                          progress=False)
    alone = train_processes(1, "decision", data, tmp_path / "one", _cfg(max_updates=3), "default", TINY,
                            progress=False)
    assert res.updates == alone.updates == 3 and res.stopped_by == "max_updates"
    assert res.frames == alone.frames > 0  # the same global batches of 4, split 2 + 2
    written = json.loads((tmp_path / "run" / "train_config.json").read_text())
    assert written["world_size"] == 2 and written["threads"] == 1


@pytest.mark.timeout(600)
def test_a_sigterm_to_the_caller_stops_both_ranks_and_the_run_resumes(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "d", episodes=4, frames=60)
    out = tmp_path / "run"
    cfg = _cfg(max_updates=10_000, save_every=2)
    state = out / "last" / "train_state.pt"

    def stop_when_saved() -> None:  # an operator's `kill` once the run has saved a resume point
        while not state.is_file():
            time.sleep(0.2)
        os.kill(os.getpid(), signal.SIGTERM)

    before = signal.getsignal(signal.SIGTERM)
    threading.Thread(target=stop_when_saved, daemon=True).start()
    first = train_processes(2, "decision", data, out, cfg, "default", TINY, progress=False)
    assert first.stopped_by == "signal" and 2 <= first.updates < 10_000
    assert signal.getsignal(signal.SIGTERM) == before  # the caller's handler is back
    more = first.updates + 2
    res = train_processes(2, "decision", data, out, _cfg(max_updates=10_000, save_every=2, stop_at_updates=more),
                          "default", TINY, resume=True, progress=False)
    assert res.stopped_by == "max_updates" and res.updates == more


def test_processes_must_be_at_least_one(tmp_path):
    with pytest.raises(ValueError, match="processes=0"):
        train_processes(0, "decision", tmp_path, tmp_path / "run")
