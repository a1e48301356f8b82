"""ResNet-50 defined in the project (torchvision's layout and parameter names) and the CNN baselines.

`cnn`: ResNet-50 features of the current frame -> MLP branched by mode (reactive).
`mf-cnn`: the same backbone on the last `frames` frames, features concatenated; the state
is the buffer of the previous frames' features, so each step runs the backbone once.
No pretrained weights are downloaded; `load_torchvision_weights` loads a torchvision
ResNet-50 state_dict file when the user has one (width 1 only).
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import Tensor, nn

from controller.base import ControllerNet, Head, State, channels
from controller.config import ModelConfig
from controller.errors import CheckpointError
from controller.weights import load_weights


class Bottleneck(nn.Module):
    """The ResNet v1.5 bottleneck block (stride on the 3x3 conv)."""

    expansion = 4

    def __init__(self, cin: int, width: int, stride: int) -> None:
        super().__init__()
        cout = width * self.expansion
        self.conv1 = nn.Conv2d(cin, width, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.conv2 = nn.Conv2d(width, width, 3, stride, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(width)
        self.conv3 = nn.Conv2d(width, cout, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x: Tensor) -> Tensor:
        """x (N, C, H, W) -> (N, 4*width, H/stride, W/stride)."""
        idt = x if self.downsample is None else self.downsample(x)
        y = self.relu(self.bn1(self.conv1(x)))
        y = self.relu(self.bn2(self.conv2(y)))
        return self.relu(self.bn3(self.conv3(y)) + idt)


class ResNet50(nn.Module):
    """ResNet-50 feature extractor (no fc): (N, 3, H, W) -> (N, 2048*width) after global pooling."""

    def __init__(self, width: float = 1.0) -> None:
        super().__init__()
        base = channels(64, width)
        self.conv1 = nn.Conv2d(3, base, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(base)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        cin = base
        layers = []
        for i, (n, stride) in enumerate(zip((3, 4, 6, 3), (1, 2, 2, 2))):
            w = base * 2**i
            blocks = []
            for j in range(n):
                blocks.append(Bottleneck(cin, w, stride if j == 0 else 1))
                cin = w * Bottleneck.expansion
            layers.append(nn.Sequential(*blocks))
        self.layer1, self.layer2, self.layer3, self.layer4 = layers
        self.avgpool = nn.AdaptiveAvgPool2d(1)
        self.features = cin

    def forward(self, x: Tensor) -> Tensor:
        """(N, 3, H, W) -> (N, features)."""
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return self.avgpool(x).flatten(1)


def load_torchvision_weights(backbone: ResNet50, path: str | Path) -> None:
    """Load a torchvision `resnet50` state_dict file (its `fc.*` entries are ignored)."""
    state = load_weights(Path(path))
    state = {k: v for k, v in state.items() if not k.startswith("fc.")}
    missing, unexpected = backbone.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise CheckpointError(
            f"{path}: not a torchvision ResNet-50 state_dict for this width "
            f"(missing {missing[:3]}..., unexpected {unexpected[:3]}...)"
        )


class CnnNet(ControllerNet):
    """The CNN (frames=1) and MF-CNN (frames>1) baselines; state: previous features (B, frames-1, F)
    and a fill flag (B, 1) (the first frame of a sequence fills the whole buffer)."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__(cfg)
        self.backbone = ResNet50(cfg.width)
        self.feat = self.backbone.features * cfg.views
        self.head = Head(
            self.feat * cfg.frames, cfg.head_hidden, cfg.head_dropout, cfg.num_modes if cfg.head_branched else 1
        )

    def state_shapes(self, batch: int) -> list[tuple[int, ...]]:
        if self.config.frames == 1:
            return []
        return [(batch, self.config.frames - 1, self.feat), (batch, 1)]

    def _features(self, frames: Tensor) -> Tensor:
        n = frames.shape[0]
        return self.backbone(frames.flatten(0, 1)).reshape(n, -1)

    def _window(self, buf: Tensor, filled: Tensor, feat: Tensor) -> tuple[Tensor, State]:
        """buf (B, K-1, F), filled (B, 1), feat (B, F) -> (window (B, K*F), new state)."""
        fresh = feat.unsqueeze(1).expand_as(buf)
        buf = torch.where(filled.unsqueeze(-1) > 0.5, buf, fresh)
        win = torch.cat([buf, feat.unsqueeze(1)], dim=1)
        return win.flatten(1), [win[:, 1:], torch.ones_like(filled)]

    def step(self, frames: Tensor, modes: Tensor | int, state: State) -> tuple[Tensor, State]:
        feat = self._features(frames)
        if self.config.frames == 1:
            return self.head(feat, modes), state
        win, state = self._window(state[0], state[1], feat)
        return self.head(win, modes), state

    def forward(
        self, frames: Tensor, modes: Tensor, state: State, capture: int | None = None
    ) -> tuple[Tensor, State, State | None]:
        b, t = frames.shape[:2]
        feats = self._features(frames.flatten(0, 1)).view(b, t, -1)
        if self.config.frames == 1:
            out = self.head(feats.flatten(0, 1), modes.flatten()).view(b, t, 2)
            return out, state, ([] if capture is not None else None)
        wins = []
        captured = state if capture == 0 else None
        for k in range(t):
            win, state = self._window(state[0], state[1], feats[:, k])
            wins.append(win)
            if capture is not None and k + 1 == capture:
                captured = state
        win = torch.stack(wins, dim=1)
        return self.head(win.flatten(0, 1), modes.flatten()).view(b, t, 2), state, captured
