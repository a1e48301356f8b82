"""Train in N processes on this machine (DistributedDataParallel over gloo) without `torchrun`.

`train_processes(n, ...)` spawns n ranks of `controller.train.train` with the process-group environment
torchrun would set, and returns rank 0's TrainResult. SIGINT / SIGTERM sent to the caller are passed
on to every rank, so the run stops as one: each rank finishes its batch and rank 0 saves `last/`
(the same resume point as a run in one process; a signal before the ranks train raises
KeyboardInterrupt). The ranks leave the caller's process group, so a terminal's Ctrl-C reaches
them once, through the caller. With n = 1 it calls `train` in this process.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import signal
import socket
import tempfile
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (for the process group's rendezvous)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rank(rank: int, world: int, port: int, result: str, args: tuple, kwargs: dict[str, Any]) -> None:
    from controller.train import train

    os.setpgrp()  # a Ctrl-C reaches the caller alone, which passes it on once (twice would quit at once)
    os.environ.update(RANK=str(rank), LOCAL_RANK=str(rank), WORLD_SIZE=str(world),
                      MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    logging.basicConfig(level=logging.INFO if rank == 0 else logging.WARNING,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    res = train(*args, **{**kwargs, "progress": kwargs.get("progress", True) and rank == 0})
    if rank == 0:
        doc = {**dataclasses.asdict(res), "out": str(res.out)}
        tmp = Path(result + ".tmp")
        tmp.write_text(json.dumps(doc))
        os.replace(tmp, result)
    import torch.distributed as dist

    if dist.is_initialized():
        dist.destroy_process_group()


def train_processes(processes: int, *args: Any, **kwargs: Any):
    """`controller.train.train(*args, **kwargs)` in `processes` ranks; rank 0's TrainResult.

    The evaluator (if any) must be picklable; it runs on rank 0 while the others wait.
    """
    from controller.train import TrainResult, train

    if processes < 1:
        raise ValueError(f"processes={processes!r}: expected >= 1")
    if processes == 1:
        return train(*args, **kwargs)
    import torch.multiprocessing as mp
    from torch.multiprocessing.spawn import ProcessException

    with tempfile.TemporaryDirectory() as d:
        result = str(Path(d, "result.json"))
        ctx = mp.start_processes(_rank, args=(processes, free_port(), result, args, kwargs),
                                 nprocs=processes, join=False, start_method="spawn")

        stopped: list[int] = []

        def forward(signum: int, frame: object) -> None:
            log.warning("signal %d: stopping the %d training processes after their batch", signum, processes)
            stopped.append(signum)
            for p in ctx.processes:
                if p.is_alive():
                    os.kill(p.pid, signum)

        old = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            while not ctx.join():
                pass
        except ProcessException:
            if stopped:  # a rank stopped before its training loop could catch the signal: nothing to save
                raise KeyboardInterrupt from None
            raise
        finally:
            for s, h in old.items():
                signal.signal(s, h)
        doc = json.loads(Path(result).read_text())
    doc["out"] = Path(doc["out"])
    return TrainResult(**doc)
