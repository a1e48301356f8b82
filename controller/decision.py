"""DECISION: a CNN with multimodal memory layers #1-#3 after its three stages, and CNN-LSTM.

Per view (public code's layout, channels times `width`): conv7x7 s2 3->64, maxpool 3 s2,
stage 1 conv3x3 64->128 -> memory #1, stage 2 conv3x3 s2 128->192 -> memory #2,
stage 3 conv3x3 s2 192->256 -> memory #3, AdaptiveAvgPool(2) -> 1024, MLP head -> 2.
At 112x112 the memory layers see 28x28, 14x14 and 7x7 maps.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from controller.base import ControllerNet, Head, State, channels
from controller.cell import MemoryLayer
from controller.config import ModelConfig


def _conv_bn(cin: int, cout: int, k: int, stride: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, k, stride, k // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)
    )


class DecisionBackbone(nn.Module):
    """The three-stage CNN with optional memory layers; `stage_outputs` gives the per-stage widths."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        w = cfg.width
        c0, c1, c2, c3 = (channels(b, w) for b in (64, 128, 192, 256))
        self.widths = (c1, c2, c3)
        self.stem = nn.Sequential(_conv_bn(3, c0, 7, 2), nn.MaxPool2d(3, 2, 1))
        self.stages = nn.ModuleList([_conv_bn(c0, c1, 3, 1), _conv_bn(c1, c2, 3, 2), _conv_bn(c2, c3, 3, 2)])
        cells = cfg.num_modes if cfg.multimodal else 1
        self.memory = nn.ModuleDict(
            {
                str(i): MemoryLayer(self.widths[i - 1], cells, cfg.kernel_size, cfg.gn_groups, cfg.dropout)
                for i in cfg.memory_layers
            }
        )
        self.pool = nn.AdaptiveAvgPool2d(cfg.pool)
        self.features = c3 * cfg.pool * cfg.pool
        # the map sizes, probed with two blank frames: BatchNorm in training mode refuses one value per
        # channel, which one frame gives when a small input leaves 1 x 1 maps
        with torch.no_grad():
            sizes = []
            z = self.stem(torch.zeros(2, 3, cfg.image_size, cfg.image_size))
            for st in self.stages:
                z = st(z)
                sizes.append(tuple(z.shape[1:]))
        self.map_shapes = sizes  # (C, H, W) after each stage

    def memory_shapes(self) -> list[tuple[int, int, int]]:
        """(C, H, W) of the h and c maps of each present memory layer, in order."""
        return [self.map_shapes[int(k) - 1] for k in self.memory]

    def prefix(self, x: Tensor) -> tuple[Tensor, int]:
        """Stem + the stages up to the first memory layer on (N, 3, H, W) -> (map, index of its stage;
        3 when there is no memory layer). They have no state, so training runs them on all T frames at once."""
        x = self.stem(x)
        if not len(self.memory):
            for st in self.stages:
                x = st(x)
            return x, 3
        first = min(int(k) for k in self.memory)
        for i in range(first):
            x = self.stages[i](x)
        return x, first - 1

    def suffix(self, x: Tensor, start: int, modes: Tensor | int, state: State) -> tuple[Tensor, State]:
        """From stage `start` on (memory layer `start` first, if it exists) -> (pooled (N, F), new state)."""
        new: State = []
        keys = list(self.memory)
        for i in range(start, 3):
            if i > start:
                x = self.stages[i](x)
            key = str(i + 1)
            if key in self.memory:
                j = keys.index(key)
                h, c = self.memory[key](x, modes, state[2 * j], state[2 * j + 1])
                new += [h, c]
                x = h
        return self.pool(x).flatten(1), new


class DecisionNet(ControllerNet):
    """DECISION and its memory ablations. State: (h, c) of every present memory layer, views folded in B.

    With `aux_outputs` > 0 a linear head on the pooled features (the MLP head's input) predicts
    privileged labels in training (`forward` appends them after the command's columns); `step`, the
    run-time path, and the ONNX export do not compute it. With `steer_components` K > 1, `forward`
    gives the mixture's K yaw rates and K logits after the 2 command columns (training's loss), `step`
    the command alone.
    """

    SUPPORTS_AUX = True
    SUPPORTS_MIXTURE = True

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__(cfg)
        self.backbone = DecisionBackbone(cfg)
        branches = cfg.num_modes if cfg.head_branched else 1
        self.head = Head(self.backbone.features * cfg.views, cfg.head_hidden, cfg.head_dropout, branches,
                         cfg.steer_components)
        self.aux_head = nn.Linear(self.backbone.features * cfg.views, cfg.aux_outputs) if cfg.aux_outputs else None

    def state_shapes(self, batch: int) -> list[tuple[int, ...]]:
        shapes = []
        for s in self.backbone.memory_shapes():
            shapes += [(batch * self.config.views, *s)] * 2
        return shapes

    def _view_modes(self, modes: Tensor | int) -> Tensor | int:
        v = self.config.views
        if isinstance(modes, int) or v == 1:
            return modes
        return modes.repeat_interleave(v)

    def step(self, frames: Tensor, modes: Tensor | int, state: State) -> tuple[Tensor, State]:
        b = frames.shape[0]
        x, start = self.backbone.prefix(frames.flatten(0, 1))
        feat, state = self.backbone.suffix(x, start, self._view_modes(modes), state)
        return self.head(feat.reshape(b, -1), modes), state

    def forward(
        self, frames: Tensor, modes: Tensor, state: State, capture: int | None = None
    ) -> tuple[Tensor, State, State | None]:
        b, t = frames.shape[:2]
        # The stages before the first memory layer have no state: run them on all T at once.
        pre, start = self.backbone.prefix(frames.flatten(0, 2))
        pre = pre.view(b, t, self.config.views, *pre.shape[1:])
        outs = []
        captured = state if capture == 0 else None
        for k in range(t):
            x = pre[:, k].flatten(0, 1)
            feat, state = self.backbone.suffix(x, start, self._view_modes(modes[:, k]), state)
            feat = feat.reshape(b, -1)
            y = self.head.outputs(self.head.raw(feat, modes[:, k]))
            if self.aux_head is not None:
                y = torch.cat([y, self.aux_head(feat).to(y.dtype)], dim=1)
            outs.append(y)
            if capture is not None and k + 1 == capture:
                captured = state
        return torch.stack(outs, dim=1), state, captured


class CnnLstm(ControllerNet):
    """CNN-LSTM: the DECISION backbone without memory layers, a stacked LSTM on the pooled feature,
    then the mode-branched MLP. State: (h, c) of every LSTM layer, each (B, hidden)."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__(cfg)
        self.backbone = DecisionBackbone(cfg.replace(memory_layers=()))
        feats = self.backbone.features * cfg.views
        hid = cfg.lstm_hidden
        self.lstm = nn.ModuleList(nn.LSTMCell(feats if i == 0 else hid, hid) for i in range(cfg.lstm_layers))
        self.head = Head(
            hid if cfg.lstm_layers else feats,
            cfg.head_hidden,
            cfg.head_dropout,
            cfg.num_modes if cfg.head_branched else 1,
        )

    def state_shapes(self, batch: int) -> list[tuple[int, ...]]:
        return [(batch, self.config.lstm_hidden)] * (2 * self.config.lstm_layers)

    def _features(self, frames: Tensor) -> Tensor:
        """frames (N, V, 3, H, W) -> pooled features (N, V*F)."""
        n = frames.shape[0]
        x, start = self.backbone.prefix(frames.flatten(0, 1))
        feat, _ = self.backbone.suffix(x, start, 0, [])
        return feat.reshape(n, -1)

    def _recur(self, z: Tensor, state: State) -> tuple[Tensor, State]:
        new: State = []
        for i, cell in enumerate(self.lstm):
            h, c = cell(z, (state[2 * i], state[2 * i + 1]))
            new += [h, c]
            z = h
        return z, new

    def step(self, frames: Tensor, modes: Tensor | int, state: State) -> tuple[Tensor, State]:
        z, state = self._recur(self._features(frames), state)
        return self.head(z, modes), state

    def forward(
        self, frames: Tensor, modes: Tensor, state: State, capture: int | None = None
    ) -> tuple[Tensor, State, State | None]:
        b, t = frames.shape[:2]
        feats = self._features(frames.flatten(0, 1)).view(b, t, -1)
        outs = []
        captured = state if capture == 0 else None
        for k in range(t):
            z, state = self._recur(feats[:, k], state)
            outs.append(z)
            if capture is not None and k + 1 == capture:
                captured = state
        z = torch.stack(outs, dim=1)
        return self.head(z.flatten(0, 1), modes.flatten()).view(b, t, 2), state, captured
