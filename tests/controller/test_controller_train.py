"""TBPTT gradient reach, the sequence dataset and sampler, training outputs, exact resume, dataset errors."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch

from controller import build_model
from controller.checkpoint import load_checkpoint
from controller.dataset import DatasetConfig, EpisodeFrames, FrameStore, build_sequences, load_split
from controller.errors import CheckpointError, ConfigError
from controller.sampler import assemble, epoch_batches, global_batch_lengths, run_report, run_warnings, sequence_weights
from controller.tbptt import tbptt_batch
from controller.train import TrainConfig, train
from core.errors import DatasetError
from core.modes import Mode

TINY = {"image_size": 32, "width": 0.125}
SMALL_DS = DatasetConfig(seq_len=10, k1=5, k2=10, min_seq_len=5, val_fraction=0.34)


@pytest.mark.parametrize("name", ["decision", "cnn-lstm", "mf-cnn"])
@pytest.mark.parametrize(("k1", "k2", "t"), [(5, 10, 14), (5, 10, 19), (3, 7, 11), (4, 4, 7)])
def test_tbptt_loss_at_t_reaches_t_minus_k2_plus_1_and_not_t_minus_k2(name, k1, k2, t):
    torch.manual_seed(0)
    model = build_model(name, "default", **TINY).eval()
    b, T = 2, t + 1
    frames = torch.randn(b, T, 1, 3, 32, 32, requires_grad=True)
    modes = torch.tensor([[0] * T, [1] * T])
    targets = torch.randn(b, T, 2)
    weights = torch.zeros(b, T)
    weights[:, t] = 1.0  # only the loss at step t
    steps = []
    tbptt_batch(model, frames, modes, targets, weights, k1, k2, lambda: steps.append(1))
    assert len(steps) == -(-T // k1)  # one backward + step per k1 predictions
    reach = frames.grad.abs().sum(dim=(0, 2, 3, 4, 5))
    depth = min(k2, model.config.frames) if name == "mf-cnn" else k2  # mf-cnn sees 5 frames only
    assert torch.all(reach[t - depth + 1 : t + 1] > 0), "gradient must reach k2-1 steps back"
    assert torch.all(reach[: t - depth + 1] == 0), "no gradient k2 or more steps back"


def test_tbptt_matches_full_backprop_when_k2_covers_the_sequence():
    torch.manual_seed(1)
    model = build_model("decision", "default", **TINY).eval()
    frames = torch.randn(2, 10, 1, 3, 32, 32)
    modes = torch.zeros(2, 10, dtype=torch.long)
    targets = torch.randn(2, 10, 2)
    weights = torch.zeros(2, 10)
    weights[:, 9] = 1
    tbptt_batch(model, frames, modes, targets, weights, 5, 10, lambda: None)
    g1 = [p.grad.clone() for p in model.parameters() if p.grad is not None]
    model.zero_grad()
    out, _, _ = model(frames, modes, model.init_state(2))
    ((out[:, 9] - targets[:, 9]).pow(2).mean(-1).sum() / 2).backward()
    g2 = [p.grad.clone() for p in model.parameters() if p.grad is not None]
    for a, b in zip(g1, g2):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)


def test_sequences_split_at_mode_changes_and_elevator_is_tripled(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "d", episodes=2, frames=80)  # runs of 20 frames = 10 at stride 2
    cfg = DatasetConfig(seq_len=6, k1=2, k2=4, min_seq_len=3, elevator_factor=2, val_fraction=0)
    train_store, val, _ = load_split(data, build_model("decision", **TINY).config, cfg)
    assert val is None
    seqs = train_store.sequences
    for i in range(len(seqs)):
        idx = seqs.idx[i, : seqs.length[i]]
        assert np.all(train_store.modes[idx] == seqs.mode[i])  # never across a mode change
        assert np.all(np.diff(idx) == cfg.stride)
        assert seqs.length[i] <= cfg.window(int(seqs.mode[i]))[0]
    assert set(seqs.length[seqs.mode == Mode.TAKE_ELEVATOR].tolist()) == {10}  # one window (L=12)
    fwd = seqs.idx[seqs.mode == Mode.GO_FORWARD]
    assert set(seqs.length[seqs.mode == Mode.GO_FORWARD].tolist()) == {6}
    assert len(fwd) == 2 * 2 * 2  # 2 episodes x 2 stride phases x 2 windows (the last aligned to the end)
    assert cfg.window(Mode.TAKE_ELEVATOR) == (12, 4, 8)


def test_episode_frames_gather_like_one_array_from_memory_mapped_caches(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "d", episodes=3, frames=40)
    cfg = DatasetConfig(seq_len=6, k1=2, k2=4, min_seq_len=3, val_fraction=0)
    store, _, _ = load_split(data, build_model("decision", **TINY).config, cfg)
    parts = store.frames._parts
    assert len(parts) == 3 and all(isinstance(a, np.memmap) for a in parts)  # shared through the page cache
    whole = np.concatenate(parts)
    assert store.frames.shape == whole.shape and len(store.frames) == len(whole)
    idx = np.array([[0, 39, 40, 41], [119, 80, 1, 79]])  # across episode boundaries, any order
    np.testing.assert_array_equal(store.frames[idx], whole[idx])
    with pytest.raises(IndexError, match="out of range"):
        store.frames[np.array([len(whole)])]
    with pytest.raises(DatasetError, match="uint8"):
        EpisodeFrames([np.zeros((2, 4, 4, 3), np.uint8), np.zeros((2, 4, 4, 3), np.float32)])


def test_a_valid_frame_cache_is_read_without_decoding_the_episode(make_dataset, tmp_path, monkeypatch):
    data = make_dataset(tmp_path / "d", episodes=2, frames=40)
    cfg = DatasetConfig(seq_len=6, k1=2, k2=4, min_seq_len=3, val_fraction=0)
    mcfg = build_model("decision", **TINY).config
    first, _, _ = load_split(data, mcfg, cfg)  # writes the caches
    npz = np.lib.npyio.NpzFile
    real = npz.__getitem__

    def guarded(self, key):
        if key == "frames":
            raise AssertionError("the episode's frames were decoded although its cache is valid")
        return real(self, key)

    monkeypatch.setattr(npz, "__getitem__", guarded)
    again, _, _ = load_split(data, mcfg, cfg)
    idx = np.arange(len(first.frames))
    np.testing.assert_array_equal(again.frames[idx], first.frames[idx])


def test_run_report_counts_turn_runs_cut_into_windows_and_warns(make_dataset, tmp_path):
    """A turn run longer than the window is cut, its later windows start from the zero state: reported
    per mode and warned about with the seq_len that would keep it whole."""
    data = make_dataset(tmp_path / "d", episodes=2, frames=80)  # runs of 20 frames = 10 at stride 2
    model_cfg = build_model("decision", **TINY).config
    short = DatasetConfig(seq_len=6, k1=2, k2=4, min_seq_len=3, elevator_factor=2, val_fraction=0)
    store, _, _ = load_split(data, model_cfg, short)
    rep = run_report(store.sequences, short)
    assert {k: rep["turn-left"][k] for k in ("runs", "median_steps", "p90_steps", "window_steps", "cut_share")} == {
        "runs": 2, "median_steps": 10.0, "p90_steps": 10.0, "window_steps": 6, "cut_share": 1.0}
    assert rep["take-elevator"]["window_steps"] == 12 and rep["take-elevator"]["cut_share"] == 0.0
    (left, right) = run_warnings(rep)
    assert "turn-left" in left and "(6 steps" in left and "seq_len >= 10" in left and "turn-right" in right
    assert rep["take-elevator"]["seq_len_for_p90"] == 5  # 10 steps at elevator_factor 2
    whole = DatasetConfig(**{**short.to_dict(), "seq_len": 10})
    store, _, _ = load_split(data, model_cfg, whole)
    rep = run_report(store.sequences, whole)
    assert rep["turn-right"]["cut_share"] == 0.0 and run_warnings(rep) == []


def test_elevator_windows_have_their_own_length_and_keep_tripled_chunks(make_dataset, tmp_path):
    """elevator_seq_len sets the take-elevator window alone (k1, k2 stay x elevator_factor); a cut
    elevator run is warned about with the elevator_seq_len that keeps it whole."""
    data = make_dataset(tmp_path / "d", episodes=2, frames=80)  # runs of 10 steps at stride 2
    model_cfg = build_model("decision", **TINY).config
    base = dict(seq_len=6, k1=2, k2=4, min_seq_len=3, elevator_factor=1, val_fraction=0)
    cut = DatasetConfig(**base, elevator_seq_len=4)
    assert cut.window(Mode.TAKE_ELEVATOR) == (4, 2, 4) and cut.window(Mode.GO_FORWARD) == (6, 2, 4)
    store, _, _ = load_split(data, model_cfg, cut)
    warned = [w for w in run_warnings(run_report(store.sequences, cut)) if "take-elevator" in w]
    assert len(warned) == 1 and "elevator_seq_len >= 10" in warned[0]
    whole = DatasetConfig(**base, elevator_seq_len=10)
    store, _, _ = load_split(data, model_cfg, whole)
    assert run_report(store.sequences, whole)["take-elevator"]["cut_share"] == 0.0
    with pytest.raises(ConfigError, match="elevator_seq_len"):
        DatasetConfig(elevator_seq_len=0)


def test_run_report_gives_the_context_before_a_turns_onset():
    """A 20-step turn-left run turning from step 12, windows of 8 (starts 0, 8, 12): the window at 8
    holds the onset 4 steps in; with windows of 20 the whole run is one, 12 steps of context."""
    modes = np.array([0] * 10 + [1] * 20 + [0] * 10)
    actions = np.zeros((40, 2), np.float32)
    actions[10 + 12 : 10 + 16, 1] = 0.5
    for seq_len, ctx, cut in ((8, 4.0, 1.0), (20, 12.0, 0.0)):
        cfg = DatasetConfig(stride=1, seq_len=seq_len, k1=2, k2=4, min_seq_len=3)
        rep = run_report(build_sequences(modes, actions, [(0, 40)], cfg), cfg)["turn-left"]
        assert (rep["turning_runs"], rep["onset_median_step"], rep["onset_context_median_steps"]) == (1, 12.0, ctx)
        assert rep["cut_share"] == cut
        assert "turning_runs" not in run_report(build_sequences(modes, actions, [(0, 40)], cfg), cfg)["go-forward"]


def test_ranks_pad_each_batch_to_its_global_length():
    """Under DDP every rank must run as many TBPTT iterations per batch as the others (a rank with
    shorter sequences would wait in a collective forever): each batch is padded to its longest
    sequence over all ranks."""
    cfg = DatasetConfig(stride=1, seq_len=12, k1=2, k2=4, min_seq_len=3, val_fraction=0, group_by_mode=False)
    rng = np.random.default_rng(0)
    lengths = rng.integers(3, 13, 40)  # one single-mode run per episode, 3 to 12 steps
    modes = np.concatenate([np.full(n, i % 3) for i, n in enumerate(lengths)])
    offsets = list(zip(np.cumsum(lengths) - lengths, lengths))
    seqs = build_sequences(modes, np.zeros((len(modes), 2), np.float32), offsets, cfg)
    frames = rng.integers(0, 255, (len(modes), 8, 8, 3), dtype=np.uint8)
    store = FrameStore(frames, np.zeros((len(modes), 2), np.float32), modes, seqs, [])
    assert len(set(seqs.length.tolist())) > 1  # sequences of several lengths
    pad = global_batch_lengths(seqs, cfg, 6, seed=0, epoch=0, world=2)
    ranks = [epoch_batches(seqs, cfg, 6, seed=0, epoch=0, rank=r, world=2) for r in range(2)]
    assert len(pad) == len(ranks[0]) == len(ranks[1])
    uneven = 0
    for i, p in enumerate(pad):
        lengths = [int(seqs.length[rb[i]].max()) for rb in ranks]
        assert p == max(lengths)
        uneven += lengths[0] != lengths[1]
        for rb in ranks:
            b = assemble(store, rb[i], cfg, (1.0, 1.0), None, augment=False, pad_to=p)
            assert b.frames.shape[1] == p and float(b.weights.sum()) == float(seqs.length[rb[i]].sum())
    assert uneven  # the case the padding exists for


def test_task_weights_weigh_a_tasks_sequences_inside_each_mode(synthetic_dataset):
    """task_weights multiplies the sampling weight of a task's sequences; the mode mix is unchanged."""
    man = synthetic_dataset / "manifest.jsonl"
    rows = [json.loads(line) for line in man.read_text().splitlines()]
    for i, row in enumerate(rows):
        row["task"] = "blindspot" if i % 2 else "corridor"
    man.write_text("".join(json.dumps(r) + "\n" for r in rows))
    base = dict(seq_len=6, min_seq_len=3, k1=2, k2=4, val_fraction=0, straight_keep_prob=1.0)
    model_cfg = build_model("decision", **TINY).config
    store, _, _ = load_split(synthetic_dataset, model_cfg, DatasetConfig(**base))
    seqs = store.sequences
    assert seqs.task_names == ("blindspot", "corridor") and len(seqs.task) == len(seqs)
    plain = sequence_weights(seqs, DatasetConfig(**base))
    heavy = sequence_weights(seqs, DatasetConfig(**base, task_weights={"blindspot": 3.0}))
    blind = seqs.task == 0
    for m in Mode:
        sel = seqs.mode == int(m)
        assert abs(heavy[sel].sum() - plain[sel].sum()) < 1e-9  # the mode mix stays
        if (sel & blind).any() and (sel & ~blind).any():
            ratio = heavy[sel & blind].mean() / heavy[sel & ~blind].mean()
            assert abs(ratio / (plain[sel & blind].mean() / plain[sel & ~blind].mean()) - 3.0) < 1e-9
    with pytest.raises(DatasetError, match=r"pedestrian.*blindspot"):
        load_split(synthetic_dataset, model_cfg, DatasetConfig(**base, task_weights={"pedestrian": 2.0}))
    with pytest.raises(ConfigError, match=r"task_weights\[blindspot\]"):
        DatasetConfig(task_weights={"blindspot": -1.0})


def test_resampling_reaches_the_target_mix_and_flip_swaps_turns(synthetic_dataset):
    cfg = DatasetConfig(
        seq_len=6,
        min_seq_len=3,
        k1=2,
        k2=4,
        val_fraction=0,
        group_by_mode=False,
        mode_weights={"go-forward": 0.7, "turn-left": 0.1, "turn-right": 0.1, "take-elevator": 0.1},
    )
    store, _, _ = load_split(synthetic_dataset, build_model("decision", **TINY).config, cfg)
    p = sequence_weights(store.sequences, cfg)
    assert abs(p[store.sequences.mode == 0].sum() - 0.7) < 1e-9
    batches = epoch_batches(store.sequences, cfg, 8, seed=0, epoch=0)
    again = epoch_batches(store.sequences, cfg, 8, seed=0, epoch=0)
    assert len(batches) == len(again) and all(np.array_equal(a, b) for a, b in zip(batches, again))
    for ids in batches:  # elevator never mixed with other modes
        el = store.sequences.mode[ids] == Mode.TAKE_ELEVATOR
        assert el.all() or not el.any()
    flip = DatasetConfig(**{**cfg.to_dict(), "flip_p": 1.0})
    left = np.flatnonzero(store.sequences.mode == Mode.TURN_LEFT)[:2]
    plain = assemble(store, left, cfg, (1.0, 1.0), torch.Generator().manual_seed(0), augment=False)
    flipped = assemble(store, left, flip, (1.0, 1.0), torch.Generator().manual_seed(0), augment=True)
    assert torch.all(flipped.modes[plain.weights > 0] == Mode.TURN_RIGHT)
    torch.testing.assert_close(flipped.targets[..., 1], -plain.targets[..., 1])
    assert plain.frames.shape[2:] == (1, 3, 32, 32)
    grouped = DatasetConfig(**{**cfg.to_dict(), "group_by_mode": True, "flip_p": 0.5})
    gen = torch.Generator().manual_seed(1)
    turns = np.flatnonzero(store.sequences.mode == Mode.TURN_LEFT)[:4]
    seen = set()
    for _ in range(8):  # flipped or not, a one-mode batch stays one mode
        b = assemble(store, turns, grouped, (1.0, 1.0), gen, augment=True)
        assert len(b.modes[b.weights > 0].unique()) == 1
        seen.add(int(b.modes[0, 0]))
    assert seen == {int(Mode.TURN_LEFT), int(Mode.TURN_RIGHT)}


def test_flip_leaves_the_elevator_unmirrored_unless_asked(synthetic_dataset):
    """The elevator expert always turns left in the cabin: a mirrored take-elevator sequence would teach
    the opposite turn on frames that look alike, so flip_p skips the modes outside flip_modes."""
    cfg = DatasetConfig(seq_len=6, min_seq_len=3, k1=2, k2=4, val_fraction=0, group_by_mode=False)
    store, _, _ = load_split(synthetic_dataset, build_model("decision", **TINY).config, cfg)
    el = np.flatnonzero(store.sequences.mode == Mode.TAKE_ELEVATOR)[:2]
    left = np.flatnonzero(store.sequences.mode == Mode.TURN_LEFT)[:2]
    assert len(el) == 2 and len(left) == 2
    plain = assemble(store, np.r_[el, left], cfg, (1.0, 1.0), None, augment=False)
    always = DatasetConfig(**{**cfg.to_dict(), "flip_p": 1.0, "brightness": 0.0, "contrast": 0.0,
                              "saturation": 0.0, "hue": 0.0, "grayscale_p": 0.0})
    b = assemble(store, np.r_[el, left], always, (1.0, 1.0), torch.Generator().manual_seed(0), augment=True)
    torch.testing.assert_close(b.targets[:2], plain.targets[:2])  # the elevator's turns keep their sign
    torch.testing.assert_close(b.frames[:2], plain.frames[:2])
    torch.testing.assert_close(b.targets[2:, :, 1], -plain.targets[2:, :, 1])  # the turns are mirrored
    assert torch.all(b.modes[2:][plain.weights[2:] > 0] == Mode.TURN_RIGHT)
    every = DatasetConfig(**{**always.to_dict(), "flip_modes": [m.label for m in Mode]})
    b = assemble(store, el, every, (1.0, 1.0), torch.Generator().manual_seed(0), augment=True)
    torch.testing.assert_close(b.targets[..., 1], -plain.targets[:2, :, 1])
    with pytest.raises(ConfigError, match="flip_modes"):
        DatasetConfig(flip_modes=["take-the-stairs"])


def test_train_writes_outputs_and_resumes_exactly(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=2, batch_size=8, threads=1, dataset=SMALL_DS)
    full = train("decision", data, tmp_path / "full", cfg, model_overrides=TINY, progress=False)
    assert full.val_loss is not None and np.isfinite(full.train_loss)
    rows = (tmp_path / "full" / "losses.csv").read_text().splitlines()
    assert rows[0].startswith("epoch,train_loss,val_loss") and len(rows) == 3
    assert (tmp_path / "full" / "losses.png").stat().st_size > 1000
    mix = json.loads((tmp_path / "full" / "data_mix.json").read_text())
    assert set(mix["modes"]) == {m.label for m in Mode}
    assert (tmp_path / "full" / "best" / "model.pt").stat().st_size < 20e6
    one = TrainConfig(**{**cfg.__dict__, "epochs": 1})
    train("decision", data, tmp_path / "part", one, model_overrides=TINY, progress=False)
    with pytest.raises(CheckpointError, match="--resume"):
        train("decision", data, tmp_path / "part", cfg, model_overrides=TINY, progress=False)
    train("decision", data, tmp_path / "part", cfg, model_overrides=TINY, resume=True, progress=False)
    a = torch.load(tmp_path / "full" / "last" / "model.pt", weights_only=True)
    b = torch.load(tmp_path / "part" / "last" / "model.pt", weights_only=True)
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert (tmp_path / "part" / "losses.csv").read_text().splitlines()[2].split(",")[:3] == rows[2].split(",")[:3]


def test_warm_start_begins_from_the_checkpoint_and_rejects_another_model(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=SMALL_DS)
    train("decision", data, tmp_path / "a", cfg, model_overrides=TINY, progress=False)
    src = tmp_path / "a" / "best"
    with pytest.raises(ConfigError, match="init_from"):
        TrainConfig(init_from=str(tmp_path / "nowhere"))
    warm = TrainConfig(**{**cfg.__dict__, "init_from": str(src), "base_lr": 1e-30})
    train("decision", data, tmp_path / "b", warm, model_overrides=TINY, progress=False)
    a = torch.load(src / "model.pt", weights_only=True)
    b = torch.load(tmp_path / "b" / "last" / "model.pt", weights_only=True)
    weights = [k for k in a if "running_" not in k and "num_batches" not in k]  # BatchNorm statistics move
    assert weights
    for k in weights:  # an LR of 1e-30 leaves the warm-started weights as they were
        assert torch.allclose(a[k].float(), b[k].float(), atol=1e-6), k
    with pytest.raises(CheckpointError, match="same model"):
        train("decision-l1", data, tmp_path / "c", warm, model_overrides=TINY, progress=False)
    with pytest.raises(CheckpointError, match="same model"):  # another width: the weights do not fit
        train("decision", data, tmp_path / "d", warm, model_overrides={**TINY, "width": 0.5}, progress=False)


def test_warm_start_across_input_sizes_keeps_the_weights(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=SMALL_DS)
    small = {**TINY, "image_size": 24}
    train("decision", data, tmp_path / "a", cfg, model_overrides=small, progress=False)
    src = tmp_path / "a" / "best"
    warm = TrainConfig(**{**cfg.__dict__, "init_from": str(src), "base_lr": 1e-30})
    train("decision", data, tmp_path / "b", warm, model_overrides={**TINY, "image_size": 32}, progress=False)
    a = torch.load(src / "model.pt", weights_only=True)
    b = torch.load(tmp_path / "b" / "last" / "model.pt", weights_only=True)
    assert load_checkpoint(tmp_path / "b" / "last")[0].config.image_size == 32
    for k in (k for k in a if "running_" not in k and "num_batches" not in k):
        assert torch.allclose(a[k].float(), b[k].float(), atol=1e-6), k


def test_dataset_errors_are_clear(make_dataset, tmp_path):
    cfg = SMALL_DS
    mcfg = build_model("decision", **TINY).config
    with pytest.raises(DatasetError, match="does not exist"):
        load_split(tmp_path / "nope", mcfg, cfg)
    empty = make_dataset(tmp_path / "empty", episodes=1)
    (empty / "manifest.jsonl").write_text("")
    with pytest.raises(DatasetError, match="empty"):
        load_split(empty, mcfg, cfg)
    no_el = make_dataset(tmp_path / "noel", episodes=2, modes=(0, 1, 2))
    with pytest.raises(DatasetError, match="take-elevator"):
        load_split(no_el, mcfg, cfg)
    ok = DatasetConfig(
        **{**cfg.to_dict(), "mode_weights": {"go-forward": 1, "turn-left": 1, "turn-right": 1, "take-elevator": 0}}
    )
    load_split(no_el, mcfg, ok)  # fine once the mode is not needed
    with pytest.raises(DatasetError, match="smaller than the model input"):
        load_split(no_el, mcfg.replace(image_size=64), ok)
    bad = make_dataset(tmp_path / "bad", episodes=1)
    meta = json.loads((bad / "dataset.json").read_text())
    meta["image_size"] = [48, 48]
    (bad / "dataset.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=r"dataset\.json says"):
        load_split(bad, mcfg, cfg)
    shutil.rmtree(bad / "episodes")
    with pytest.raises(DatasetError, match="does not exist"):
        load_split(bad, mcfg, cfg)


def test_batch_preparation_matches_plain_normalization_and_jitter_is_bounded():
    from controller.preprocess import _HI, _LO, color_matrix, normalize, prepare_batch, to_unit

    frames = torch.randint(0, 256, (3, 4, 8, 8, 3), dtype=torch.uint8)
    torch.testing.assert_close(prepare_batch(frames), normalize(to_unit(frames)), rtol=1e-5, atol=1e-5)
    gen = torch.Generator().manual_seed(0)
    same = prepare_batch(frames, color_matrix(3, gen, 0.0, 0.0, 0.0, 0.0, 0.0))
    torch.testing.assert_close(same, normalize(to_unit(frames)), rtol=1e-5, atol=1e-5)
    gray = prepare_batch(frames, color_matrix(3, gen, 0.4, 0.4, 0.4, 0.1, 1.0))
    assert torch.all(gray >= _LO.view(3, 1, 1) - 1e-6) and torch.all(gray <= _HI.view(3, 1, 1) + 1e-6)
    unit = gray * torch.tensor([0.229, 0.224, 0.225]).view(3, 1, 1) + torch.tensor([0.485, 0.456, 0.406]).view(3, 1, 1)
    torch.testing.assert_close(unit[..., 0, :, :], unit[..., 1, :, :], rtol=1e-4, atol=1e-4)  # grayscale
    jit = prepare_batch(frames, color_matrix(3, gen, 0.4, 0.4, 0.4, 0.1, 0.0))
    assert not torch.allclose(jit, normalize(to_unit(frames)), atol=1e-2)


def test_trainable_modes_moves_only_that_modes_cells(make_dataset, tmp_path):
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=SMALL_DS, base_lr=1e-5)
    train("decision", data, tmp_path / "a", cfg, model_overrides=TINY, progress=False)
    src = tmp_path / "a" / "best"
    part = TrainConfig(**{**cfg.__dict__, "init_from": str(src), "trainable_modes": ("take-elevator",)})
    train("decision", data, tmp_path / "b", part, model_overrides=TINY, progress=False)
    a = torch.load(src / "model.pt", weights_only=True)
    b = torch.load(tmp_path / "b" / "last" / "model.pt", weights_only=True)
    cell = f".cells.{int(Mode.TAKE_ELEVATOR)}."
    moved = {k for k in a if not torch.equal(a[k], b[k])}
    assert moved and all(cell in k for k in moved), sorted(moved)[:5]  # BatchNorm statistics stay too
    # the other modes compute what they computed: same outputs on a go-forward / turn-left sequence
    na, nb = build_model("decision", **TINY), build_model("decision", **TINY)
    na.load_state_dict(a)
    nb.load_state_dict(b)
    frames = torch.rand(1, 6, 1, 3, 32, 32)
    for mode in (Mode.GO_FORWARD, Mode.TURN_LEFT):
        modes = torch.full((1, 6), int(mode))
        outs = [n.eval()(frames, modes, n.init_state(1))[0] for n in (na, nb)]
        assert torch.equal(outs[0], outs[1])
    modes = torch.full((1, 6), int(Mode.TAKE_ELEVATOR))
    outs = [n.eval()(frames, modes, n.init_state(1))[0] for n in (na, nb)]
    assert not torch.equal(outs[0], outs[1])


def test_trainable_modes_errors_name_the_problem(make_dataset, tmp_path):
    with pytest.raises(ConfigError, match=r"trainable_modes.*fly"):
        TrainConfig(trainable_modes=("fly",))
    with pytest.raises(ConfigError, match="trainable_modes"):
        TrainConfig(trainable_modes=())
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=SMALL_DS, trainable_modes=("take-elevator",))
    with pytest.raises(ConfigError, match="no per-mode weights"):
        train("decision-shared-memory", data, tmp_path / "c", cfg, model_overrides={**TINY, "head_branched": False},
              progress=False)


def test_yaw_emphasis_weighs_steering_frames_up(make_dataset, tmp_path):
    with pytest.raises(ConfigError, match="yaw_emphasis"):
        TrainConfig(yaw_emphasis=-1.0)
    data = make_dataset(tmp_path / "data", episodes=3, frames=40, size=32)
    cfg = TrainConfig(epochs=1, batch_size=8, threads=1, dataset=SMALL_DS, base_lr=1e-5)
    plain = train("decision", data, tmp_path / "a", cfg, model_overrides=TINY, progress=False)
    steer = TrainConfig(**{**cfg.__dict__, "yaw_emphasis": 4.0})
    heavy = train("decision", data, tmp_path / "b", steer, model_overrides=TINY, progress=False)
    # the same batches, weighted otherwise: another training loss and other weights
    assert heavy.train_loss != plain.train_loss
    a = torch.load(tmp_path / "a" / "last" / "model.pt", weights_only=True)
    b = torch.load(tmp_path / "b" / "last" / "model.pt", weights_only=True)
    assert any(not torch.equal(a[k], b[k]) for k in a)


def test_hooks_follow_the_configs_knobs_and_leave_a_plain_run_as_it_is():
    from controller.sampler import Batch
    from controller.train_hooks import AuxHead, TrainModes, YawEmphasis, hooks_for

    model = build_model("decision", **TINY)
    modes = torch.tensor([[0, 0, 3], [3, 3, 3]])
    targets = torch.zeros(2, 3, 2)
    targets[..., 1] = 0.5
    b = Batch(torch.zeros(2, 3, 1, 3, 32, 32), modes, targets, torch.ones(2, 3), 5, 10)
    plain = hooks_for(TrainConfig())
    assert plain.knobs == [] and plain.aux_targets == () and plain.aux(b) is None
    assert plain.weights(b) is b.weights and plain.validates(3)
    params = plain.params(model)
    assert params == list(model.parameters()) and plain.param_groups(model, params) == [{"params": params, "lr_factor": 1.0}]
    with pytest.raises(ConfigError, match=r"no train\.aux_targets"):
        plain.model_config(model.config.replace(aux_outputs=1))
    both = hooks_for(TrainConfig(trainable_modes=("take-elevator",), yaw_emphasis=2.0, aux_targets=("a",), aux_weight=0.5))
    assert [type(k) for k in both.knobs] == [TrainModes, YawEmphasis, AuxHead]
    torch.testing.assert_close(both.weights(b), torch.tensor([[0.0, 0.0, 2.0], [2.0, 2.0, 2.0]]))
    assert not both.validates(int(Mode.GO_FORWARD)) and both.validates(int(Mode.TAKE_ELEVATOR))
    assert both.model_config(model.config).aux_outputs == 1 and both.aux(b) == (None, 0.5)
    head = build_model("decision", **TINY, aux_outputs=1)
    groups = hooks_for(TrainConfig(aux_targets=("a",), aux_weight=0.5, aux_lr_factor=3.0)).param_groups(
        head, list(head.parameters()))
    assert [g["lr_factor"] for g in groups] == [1.0, 3.0] and groups[1]["params"] == list(head.aux_head.parameters())
