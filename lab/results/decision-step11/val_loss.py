"""The validation loss of checkpoints under a training config (its split, its trainable_modes mask).

    python lab/results/decision-step11/val_loss.py CONFIG DATA CHECKPOINT [CHECKPOINT ...]

For step 11: configs/lab/train/decision-step11.yaml and runs/repro-small/data/all-step9 give the
take-elevator validation loss of step 8's best checkpoint and of step 11's epochs on one split.
"""

import sys
from pathlib import Path

import torch

from controller.dataset import load_split
from controller.registry import get_spec, model_config
from controller.train import Dist, _validate, load_config_file


def main(config: str, data: str, checkpoints: list[str]) -> None:
    torch.set_num_threads(1)
    cfg, overrides = load_config_file(config)
    mcfg = model_config("decision", "default", **overrides)
    _, val, _ = load_split(data, mcfg, cfg.dataset)
    for ck in checkpoints:
        model = get_spec("decision").cls(mcfg)
        model.load_state_dict(torch.load(Path(ck) / "model.pt", map_location="cpu", weights_only=True))
        print(f"{ck}: validation loss {_validate(model, val, cfg, Dist(), False):.4f}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3:])
