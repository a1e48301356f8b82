"""Updates/min of the recipe in 2 DDP ranks on the blindspot rung's episodes, with and without ema_decay.

    .venv/bin/python lab/results/ladder-blindspot-ema/throughput_ab.py DATA 0.0 0.999 [0.0 ...]

DATA: a merged blindspot dataset (the ladder's runs/ladder/blindspot/data/all-0). Each value is an
`ema_decay` (0.0: off); each run warm-starts from the shipped checkpoint and trains 60 updates of the
recipe (configs/train/recipe.yaml, go-forward only, as the rung); one JSON line per run. With
PYTHONPATH set to an older checkout (e.g. `git worktree add --detach OLD 9fd78f9`) and 0.0 only, it
times that code on the same data (run it from that checkout: the recipe path is relative).
"""

import dataclasses
import json
import shutil
import sys
import tempfile
from pathlib import Path

from controller.launch import train_processes
from controller.train_config import load_config_file

if __name__ == "__main__":
    data, decays = sys.argv[1], [float(v) for v in sys.argv[2:]]
    cfg, model = load_config_file("configs/train/recipe.yaml")
    ds = dataclasses.replace(cfg.dataset, mode_weights={"go-forward": 0.4})
    for ema in decays:
        out = Path(tempfile.mkdtemp(prefix="ema-ab-"))
        shutil.rmtree(out)
        c = dataclasses.replace(cfg, dataset=ds, init_from="controller/checkpoints/decision", max_updates=5000,
                                stop_at_updates=60, save_every=10**6, **({"ema_decay": ema} if ema else {}))
        train_processes(2, "decision", data, out, c, "default", model, progress=False)
        s = json.loads((out / "summary.json").read_text())
        print(json.dumps({"ema_decay": ema, "updates": s["updates"], "train_minutes": s["train_minutes"],
                          "frames_per_s": s["frames_per_s"], "updates_per_minute": s["updates_per_minute"]}))
        shutil.rmtree(out, ignore_errors=True)
