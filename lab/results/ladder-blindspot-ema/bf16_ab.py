"""Training frames/s of the recipe's set-up (TBPTT 35,35, batch 8, 1 thread, 2 DDP ranks) in fp32 and
under bf16 autocast, on synthetic batches (`controller.bench_train.bench_setup`), PAIRS times in turn
(fp32, bf16, fp32, bf16, ...: the machine's speed drifts, so each bf16 run is set against the fp32 run
just before it); one JSON line a run, then the median of the pairs' ratios.

    .venv/bin/python lab/results/ladder-blindspot-ema/bf16_ab.py [PAIRS [BATCHES]]   # default 4 pairs, 6 batches
"""

import json
import statistics
import sys

from controller.bench_train import Setup, bench_setup
from controller.config import cpu_facts

if __name__ == "__main__":  # the ranks are spawned: they import this file again
    pairs = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    batches = int(sys.argv[2]) if len(sys.argv) > 2 else 6
    facts = cpu_facts()
    ratios = []
    for _ in range(pairs):
        fps = {}
        for bf16 in (False, True):
            r = bench_setup(Setup.parse("35,35,8,1,2"), seq_len=35, batches=batches, bf16=bf16)
            fps[bf16] = r["train_frames_per_s"]
            print(json.dumps({"bf16_autocast": bf16, "train_frames_per_s": fps[bf16], "batches": batches}), flush=True)
        ratios.append(fps[True] / fps[False])
    print(json.dumps({"bf16_over_fp32_median": round(statistics.median(ratios), 3), "ratios": [round(x, 3) for x in ratios],
                      "cpu": facts["cpu"], "amx_bf16": facts["amx_bf16"],
                      "avx512_bf16": "avx512_bf16" in facts["cpu_flags"]}), flush=True)
