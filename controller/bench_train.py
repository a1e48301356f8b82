"""Training throughput of the default `decision` under several set-ups, measured side by side.

A set-up is (k1, k2, global batch, torch threads per process, processes): TBPTT(k1, k2) over
sequences of L steps; k1 = k2 = L is one forward and one backward per window (every prediction's
gradient reaches back to the window's start, at least as far as exact TBPTT(5, 10) past its
first 10 steps). Processes > 1 train with DistributedDataParallel (gloo on loopback), each on its
share of the batch. Frames/s and updates/s count the whole job (all processes).
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from controller.config import cpu_has_amx
from controller.launch import free_port
from controller.registry import build_model


@dataclass(frozen=True)
class Setup:
    """One training set-up: TBPTT(k1, k2), global batch, threads per process, processes."""

    k1: int
    k2: int
    batch: int = 36
    threads: int = 1
    world: int = 1

    @classmethod
    def parse(cls, text: str) -> Setup:
        """From "K1,K2[,BATCH[,THREADS[,PROCESSES]]]"; ValueError naming the problem."""
        parts = [int(x) for x in text.split(",")]
        if not 2 <= len(parts) <= 5:
            raise ValueError(f"{text!r}: expected K1,K2[,BATCH[,THREADS[,PROCESSES]]]")
        s = cls(*parts)
        if not 1 <= s.k1 <= s.k2:
            raise ValueError(f"{text!r}: need 1 <= K1 <= K2")
        if s.batch < s.world or s.threads < 1 or s.world < 1:
            raise ValueError(f"{text!r}: need BATCH >= PROCESSES >= 1 and THREADS >= 1")
        return s

    @property
    def label(self) -> str:
        return f"TBPTT({self.k1}, {self.k2}), batch {self.batch}, {self.threads} thread(s) x {self.world} process(es)"


def _worker(rank: int, setup: Setup, seq_len: int, batches: int, bf16: bool, port: int, out: str,
            overrides: dict[str, Any] | None) -> None:
    from torch import nn

    from controller.tbptt import tbptt_batch

    torch.set_num_threads(setup.threads)
    if setup.world > 1:
        import torch.distributed as dist

        os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
        dist.init_process_group("gloo", rank=rank, world_size=setup.world)
    torch.manual_seed(0)
    model = build_model("decision", "default", **(overrides or {})).train()
    net: nn.Module = nn.parallel.DistributedDataParallel(model, find_unused_parameters=True) if setup.world > 1 else model
    s = model.config.image_size
    opt = torch.optim.AdamW(model.parameters(), lr=3.6e-5, weight_decay=5e-4)
    updates = [0]

    def step() -> None:
        torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
        opt.step()
        opt.zero_grad(set_to_none=True)
        updates[0] += 1

    b = setup.batch // setup.world

    def batch(t: int) -> None:
        frames = torch.randn(b, t, 1, 3, s, s)
        modes = torch.full((b, t), 1, dtype=torch.long)
        targets = torch.randn(b, t, 2)
        tbptt_batch(net, frames, modes, targets, torch.ones(b, t), setup.k1, setup.k2, step, bf16)

    batch(min(seq_len, setup.k2))  # warm-up
    updates[0] = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(batches):
        batch(seq_len)
    secs, cpu = time.perf_counter() - t0, time.process_time() - c0
    Path(out, f"rank{rank}.txt").write_text(f"{secs} {cpu} {updates[0]}")
    if setup.world > 1:
        import torch.distributed as dist

        dist.destroy_process_group()


def bench_setup(setup: Setup, seq_len: int = 35, batches: int = 2, bf16: bool | None = None,
                overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The record of one set-up: frames/s and updates/s of the whole job, wall and CPU seconds."""
    use_bf16 = cpu_has_amx() if bf16 is None else bf16
    with tempfile.TemporaryDirectory() as d:
        args = (setup, seq_len, batches, use_bf16, free_port(), d, overrides)
        if setup.world == 1:
            _worker(0, *args)
        else:
            import torch.multiprocessing as mp

            mp.spawn(_worker, args=args, nprocs=setup.world, join=True)
        rows = [Path(d, f"rank{r}.txt").read_text().split() for r in range(setup.world)]
    secs = max(float(r[0]) for r in rows)
    cpu = sum(float(r[1]) for r in rows)
    upd = int(rows[0][2])
    frames = (setup.batch // setup.world) * setup.world * seq_len * batches
    return {
        "model": "decision",
        "config": "default",
        "setup": setup.label,
        "k1": setup.k1,
        "k2": setup.k2,
        "batch_size": setup.batch,
        "threads": setup.threads,
        "processes": setup.world,
        "seq_len": seq_len,
        "batches": batches,
        "bf16_autocast": use_bf16,
        "train_frames_per_s": round(frames / secs, 1),
        "updates": upd,
        "updates_per_s": round(upd / secs, 3),
        "wall_s": round(secs, 2),
        "cpu_s": round(cpu, 2),
    }
