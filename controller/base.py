"""The interface every controller network implements, and the shared MLP head.

A network is stepped with one frame per sample and carries an explicit recurrent state:
a list of tensors (possibly empty) whose shapes `state_shapes(batch)` gives. That keeps
the state visible to training (TBPTT), to the runtime policy and to ONNX export.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from controller.config import ModelConfig
from controller.errors import ConfigError

State = list[Tensor]


def channels(base: int, width: float) -> int:
    """`base` channels scaled by `width`, rounded to a multiple of 8 (at least 8)."""
    return max(8, round(base * width / 8.0) * 8)


class ControllerNet(nn.Module):
    """Base class: `step` one frame per sample; `forward` a sequence (used by training)."""

    config: ModelConfig
    # whether the class has the auxiliary head of `ModelConfig.aux_outputs`
    SUPPORTS_AUX = False
    # whether the class has the mixture steering head of `ModelConfig.steer_components`
    SUPPORTS_MIXTURE = False

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.check_config(config)
        self.config = config

    @classmethod
    def check_config(cls, config: ModelConfig) -> None:
        """Raise ConfigError when the class cannot build `config` (an auxiliary head it lacks)."""
        if config.aux_outputs and not cls.SUPPORTS_AUX:
            raise ConfigError(
                f"aux_outputs={config.aux_outputs}: {cls.__name__} has no auxiliary head; "
                "use a decision model (decision, its ablations) or aux_outputs=0"
            )
        if config.steer_components > 1 and not cls.SUPPORTS_MIXTURE:
            raise ConfigError(
                f"steer_components={config.steer_components}: {cls.__name__} has no mixture steering head; "
                "use a decision model (decision, its ablations) or steer_components=1"
            )

    # --- state -------------------------------------------------------------------------------
    def state_shapes(self, batch: int) -> list[tuple[int, ...]]:
        """Shapes of the recurrent state tensors for a batch (empty for reactive models)."""
        return []

    def init_state(
        self, batch: int, device: torch.device | str | None = None, dtype: torch.dtype = torch.float32
    ) -> State:
        """The zero state at the start of a sequence."""
        return [torch.zeros(s, device=device, dtype=dtype) for s in self.state_shapes(batch)]

    def begin_sequence(self) -> None:
        """Start a new sequence: per-sequence dropout masks are redrawn at the next step."""
        for m in self.modules():
            if m is not self and hasattr(m, "begin_sequence"):
                m.begin_sequence()

    def set_mc_dropout(self, enabled: bool) -> None:
        """Keep dropout active in eval mode (MC-dropout sampling at run time)."""
        for m in self.modules():
            if hasattr(m, "mc_dropout"):
                m.mc_dropout = enabled

    # --- compute -----------------------------------------------------------------------------
    def step(self, frames: Tensor, modes: Tensor | int, state: State) -> tuple[Tensor, State]:
        """frames (B, V, 3, H, W) normalized float; modes (B,) int64 or one int -> (out (B, 2), state)."""
        raise NotImplementedError

    def forward(
        self, frames: Tensor, modes: Tensor, state: State, capture: int | None = None
    ) -> tuple[Tensor, State, State | None]:
        """frames (B, T, V, 3, H, W), modes (B, T) -> (out (B, T, 2 + M + aux_outputs), state after T,
        state after `capture`). Columns 0-1 are the command; with a mixture head (steer_components
        K > 1) the next M = 2K its yaw rates and logits; then the auxiliary head's outputs (models
        that have one).

        `capture` (0..T) asks for the state after that many steps as well (None: not wanted);
        TBPTT uses it to start the next window without another pass.
        """
        outs = []
        captured = state if capture == 0 else None
        for t in range(frames.shape[1]):
            y, state = self.step(frames[:, t], modes[:, t], state)
            outs.append(y)
            if capture is not None and t + 1 == capture:
                captured = state
        return torch.stack(outs, dim=1), state, captured


class Head(nn.Module):
    """MLP to (velocity, steering): Dropout -> Linear(F, hidden) -> LeakyReLU(0.2) -> Linear(hidden, 2).

    Branched: one such MLP per mode; every branch runs (they are tiny) and the mode picks
    the output, so mixed-mode batches and export need no control flow. With `components` K > 1
    the last layer gives (velocity, K yaw rates, K logits) (`raw`), and the command's yaw rate is
    the most probable component's (`command`).
    """

    def __init__(self, features: int, hidden: int, dropout: float, branches: int = 1, components: int = 1) -> None:
        super().__init__()
        self.branches = branches
        self.components = components
        self.width = 2 if components == 1 else 1 + 2 * components
        self.dropout = dropout
        self.mc_dropout = False
        self.fc1 = nn.Linear(features, hidden * branches)
        self.fc2 = nn.ModuleList(nn.Linear(hidden, self.width) for _ in range(branches))
        self.hidden = hidden

    def raw(self, x: Tensor, modes: Tensor | int) -> Tensor:
        """x (N, F); modes (N,) or int -> (N, 2), or (N, 1 + 2K) with a mixture."""
        x = F.dropout(x, self.dropout, training=self.training or self.mc_dropout)
        z = F.leaky_relu(self.fc1(x), 0.2)
        if self.branches == 1:
            return self.fc2[0](z)
        if isinstance(modes, int):
            return self.fc2[modes](z[:, modes * self.hidden : (modes + 1) * self.hidden])
        z = z.view(z.shape[0], self.branches, self.hidden)
        outs = torch.stack([fc(z[:, b]) for b, fc in enumerate(self.fc2)], dim=1)  # (N, M, width)
        idx = modes.long().view(-1, 1, 1).expand(-1, 1, self.width)
        return outs.gather(1, idx).squeeze(1)

    def command(self, raw: Tensor) -> Tensor:
        """raw (N, width) -> (N, 2): (velocity, the yaw rate of the component with the largest logit)."""
        if self.components == 1:
            return raw
        k = self.components
        pick = raw[:, 1 + k :].argmax(dim=1, keepdim=True)
        return torch.cat([raw[:, :1], raw[:, 1 : 1 + k].gather(1, pick)], dim=1)

    def outputs(self, raw: Tensor) -> Tensor:
        """raw (N, width) -> training's columns: the command (N, 2), then with a mixture its K yaw
        rates and K logits (N, 2 + 2K)."""
        if self.components == 1:
            return raw
        return torch.cat([self.command(raw), raw[:, 1:]], dim=1)

    def forward(self, x: Tensor, modes: Tensor | int) -> Tensor:
        """x (N, F); modes (N,) or int -> the command (N, 2)."""
        return self.command(self.raw(x, modes))
