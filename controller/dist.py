"""The process-group facts of a training run: world 1 alone, gloo under `torchrun`."""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
from torch import nn


@dataclass
class Dist:
    """The process group facts (world 1 when not under torchrun)."""

    rank: int = 0
    world: int = 1
    owned: bool = False  # this object initialized the process group, so close() destroys it

    @classmethod
    def from_env(cls) -> Dist:
        """Initialize gloo when torchrun set WORLD_SIZE > 1."""
        world = int(os.environ.get("WORLD_SIZE", "1"))
        if world <= 1:
            return cls()
        import torch.distributed as dist

        owned = not dist.is_initialized()
        if owned:
            dist.init_process_group("gloo")
        return cls(dist.get_rank(), dist.get_world_size(), owned)

    def close(self) -> None:
        """Wait for every process, then destroy the group this object created (a rank that exits with
        its gloo group alive may abort at exit)."""
        if self.world > 1 and self.owned:
            import torch.distributed as dist

            if dist.is_initialized():
                dist.barrier()
                dist.destroy_process_group()

    def all_sum(self, values: list[float]) -> list[float]:
        """Sum floats over processes."""
        if self.world == 1:
            return values
        import torch.distributed as dist

        t = torch.tensor(values, dtype=torch.float64)
        dist.all_reduce(t)
        return t.tolist()

    def barrier(self) -> None:
        """Wait for every process (nothing when alone)."""
        if self.world > 1:
            import torch.distributed as dist

            dist.barrier()

    def check_in_sync(self, model: nn.Module) -> None:
        """Raise when the processes' weights differ (DDP keeps them identical)."""
        if self.world == 1:
            return
        import torch.distributed as dist

        with torch.no_grad():
            total = torch.stack([p.double().sum() for p in model.parameters()]).sum().view(1)
        gathered = [torch.zeros(1, dtype=torch.float64) for _ in range(self.world)]
        dist.all_gather(gathered, total)
        if any(abs(float(g) - float(total)) > 1e-9 * max(1.0, abs(float(total))) for g in gathered):
            raise RuntimeError(f"DDP processes diverged: weight sums {[float(g) for g in gathered]}")
