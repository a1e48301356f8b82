"""How well a checkpoint's auxiliary head predicts its privileged labels on the validation episodes.

    python lab/results/decision-step17/aux_probe.py CHECKPOINT DATA [MAX_SEQUENCES]

CHECKPOINT: a run's best/ or last/ (trained with aux_targets; its run directory's train_config.json
and data_mix.json name the labels and their scales); DATA: the dataset it was trained on, labelled by
`decision-nav sim label`. The validation episodes (those training held out) are cut into the training
windows and run from the zero state, as the validation loss is; prints, per label, the labelled
frames, R^2 of the head's prediction (1 = perfect, 0 = no better than the labels' mean) and the RMS
error in the label's units.
"""

import json
import sys
from pathlib import Path

import numpy as np
import torch

from controller.checkpoint import load_checkpoint
from controller.dataset import attach_aux_labels, load_split
from controller.sampler import assemble
from controller.train import TrainConfig


def main(ck: str, data: str, max_sequences: int = 400) -> None:
    run = Path(ck).parent
    tc = json.loads((run / "train_config.json").read_text())
    cfg = TrainConfig.from_dict(tc["train"])
    names = cfg.aux_targets
    scale = np.array([json.loads((run / "data_mix.json").read_text())["aux"][n]["scale"] for n in names], np.float32)
    model, _ = load_checkpoint(ck)
    model.eval()
    torch.set_num_threads(1)
    _, val, _ = load_split(data, model.config, cfg.dataset)
    attach_aux_labels(val, Path(data), names, scale)  # in the training run's units
    labelled = np.flatnonzero([np.isfinite(val.aux[val.sequences.idx[i, : val.sequences.length[i]]]).any()
                               for i in range(len(val.sequences))])
    rng = np.random.default_rng(0)
    ids = rng.permutation(labelled)[:max_sequences]
    pred, true = [], []
    with torch.no_grad():
        for m in np.unique(val.sequences.mode[ids]):
            sel = ids[val.sequences.mode[ids] == m]
            for i in range(0, len(sel), 16):
                b = assemble(val, sel[i : i + 16], cfg.dataset, (cfg.limits.velocity_scale, cfg.limits.yaw_rate_scale),
                             None, augment=False)
                model.begin_sequence()
                out, _, _ = model(b.frames, b.modes, model.init_state(len(b.modes)))
                ok = b.weights > 0
                pred.append(out[..., 2:][ok].numpy())
                true.append(b.aux[ok].numpy())
    p, t = np.concatenate(pred), np.concatenate(true)
    print(f"{ck}: {len(ids)} validation sequences")
    print("label            frames    R^2   RMS (label units)")
    for j, n in enumerate(names):
        ok = np.isfinite(t[:, j])
        err = p[ok, j] - t[ok, j]
        r2 = 1 - np.mean(err**2) / np.var(t[ok, j])
        print(f"{n:16s} {ok.sum():7d} {r2:6.3f}   {np.sqrt(np.mean(err**2)) * scale[j]:.3f}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(x) for x in sys.argv[3:4]))
