"""Image preprocessing shared by training and the runtime policy (so both see the same pixels).

Frames are resized as uint8 once (bilinear, antialiased, non-square frames are stretched
to the square model input), then scaled to [0, 1] and normalized with ImageNet statistics.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor
from torch.nn import functional as F

from controller.config import IMAGENET_MEAN, IMAGENET_STD


def resize_uint8(frames: np.ndarray, size: int, chunk: int = 512) -> np.ndarray:
    """(N, H, W, 3) uint8 -> (N, size, size, 3) uint8 (returned as is when already that size)."""
    if frames.shape[1] == size and frames.shape[2] == size:
        return np.ascontiguousarray(frames)
    out = np.empty((frames.shape[0], size, size, 3), np.uint8)
    for s in range(0, frames.shape[0], chunk):
        x = torch.from_numpy(np.ascontiguousarray(frames[s : s + chunk])).permute(0, 3, 1, 2).float()
        y = F.interpolate(x, size=(size, size), mode="bilinear", antialias=True, align_corners=False)
        out[s : s + chunk] = y.round_().clamp_(0, 255).to(torch.uint8).permute(0, 2, 3, 1).numpy()
    return out


_MEAN = torch.tensor(IMAGENET_MEAN).view(3, 1, 1)
_STD = torch.tensor(IMAGENET_STD).view(3, 1, 1)


def to_unit(frames: Tensor) -> Tensor:
    """uint8 (..., H, W, 3) -> float32 (..., 3, H, W) in [0, 1]."""
    return frames.movedim(-1, -3).float().div_(255.0)


def normalize(x: Tensor) -> Tensor:
    """float (..., 3, H, W) in [0, 1] -> ImageNet-normalized."""
    return (x - _MEAN.to(x.dtype)) / _STD.to(x.dtype)


_GRAY = torch.tensor([0.299, 0.587, 0.114])


def _gray(x: Tensor) -> Tensor:
    return (x * _GRAY.view(3, 1, 1)).sum(-3, keepdim=True)


def color_augment(
    x: Tensor,
    gen: torch.Generator,
    brightness: float,
    contrast: float,
    saturation: float,
    hue: float,
    grayscale_p: float,
) -> Tensor:
    """Strong colour jitter and random grayscale on (B, T, 3, H, W) in [0, 1], one draw per sequence.

    Brightness, contrast and saturation factors are drawn from [1-a, 1+a]; hue is rotated by up
    to `hue` turns in YIQ space; grayscale with probability `grayscale_p`.
    """
    b = x.shape[0]

    def factor(a: float) -> Tensor:
        return (1.0 + (torch.rand(b, generator=gen) * 2 - 1) * a).view(b, 1, 1, 1, 1)

    x = x * factor(brightness)
    mean = _gray(x).mean(dim=(-2, -1), keepdim=True)
    x = (x - mean) * factor(contrast) + mean
    g = _gray(x)
    x = g + (x - g) * factor(saturation)
    if hue > 0:
        ang = (torch.rand(b, generator=gen) * 2 - 1) * hue * 2 * math.pi
        cos, sin = torch.cos(ang), torch.sin(ang)
        yiq = torch.tensor([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]])
        rgb = torch.linalg.inv(yiq)
        rot = torch.zeros(b, 3, 3)
        rot[:, 0, 0] = 1
        rot[:, 1, 1], rot[:, 1, 2], rot[:, 2, 1], rot[:, 2, 2] = cos, -sin, sin, cos
        m = rgb @ rot @ yiq  # (B, 3, 3)
        x = torch.einsum("bij,btjhw->btihw", m, x)
    gray = torch.rand(b, generator=gen) < grayscale_p
    if gray.any():
        x = torch.where(gray.view(b, 1, 1, 1, 1), _gray(x).expand_as(x), x)
    return x.clamp_(0.0, 1.0)
