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


def color_matrix(
    b: int, gen: torch.Generator, brightness: float, contrast: float, saturation: float, hue: float, grayscale_p: float
) -> tuple[Tensor, Tensor, Tensor]:
    """Per-sequence colour jitter as an affine map: (M (B, 3, 3), contrast c (B,), brightness f (B,)).

    x' = M (c f x + (1 - c) f mean_gray(x)): brightness f, contrast c and saturation drawn from
    [1-a, 1+a]; hue rotated by up to `hue` turns in YIQ space; grayscale with prob. `grayscale_p`.
    """

    def factor(a: float) -> Tensor:
        return 1.0 + (torch.rand(b, generator=gen) * 2 - 1) * a

    bri, con, sat = factor(brightness), factor(contrast), factor(saturation)
    gray_row = _GRAY.view(1, 1, 3).expand(b, 3, 3)  # every row = the luma weights
    eye = torch.eye(3).expand(b, 3, 3)
    m = sat.view(b, 1, 1) * eye + (1 - sat).view(b, 1, 1) * gray_row  # saturation
    if hue > 0:
        ang = (torch.rand(b, generator=gen) * 2 - 1) * hue * 2 * math.pi
        yiq = torch.tensor([[0.299, 0.587, 0.114], [0.596, -0.274, -0.322], [0.211, -0.523, 0.312]])
        rot = torch.zeros(b, 3, 3)
        rot[:, 0, 0] = 1
        rot[:, 1, 1], rot[:, 1, 2], rot[:, 2, 1], rot[:, 2, 2] = ang.cos(), -ang.sin(), ang.sin(), ang.cos()
        m = torch.linalg.inv(yiq) @ rot @ yiq @ m
    gray = torch.rand(b, generator=gen) < grayscale_p
    m = torch.where(gray.view(b, 1, 1), gray_row @ m, m)
    return m, con, bri


_MEAN_ROW = torch.tensor(IMAGENET_MEAN)
_STD_ROW = torch.tensor(IMAGENET_STD)
_LO = (0.0 - _MEAN_ROW) / _STD_ROW  # 0 and 1 in normalized units, per channel
_HI = (1.0 - _MEAN_ROW) / _STD_ROW


def prepare_batch(frames: Tensor, jitter: tuple[Tensor, Tensor, Tensor] | None = None) -> Tensor:
    """uint8 (B, T, H, W, 3) -> ImageNet-normalized float (B, T, 3, H, W), colour-jittered when given
    `color_matrix` output. Jitter, the [0, 1] clamp and normalization are one batched 3x3 matrix product
    plus offset and one clamp in normalized units (few passes: the loader must not bound training)."""
    b, t, h, w, _ = frames.shape
    x = frames.permute(0, 1, 4, 2, 3).reshape(b, t, 3, h * w).float()  # the permute copies uint8 only
    if jitter is None:
        m = torch.eye(3).expand(b, 3, 3)
        con = bri = torch.ones(b)
        mean = torch.zeros(b, t)
    else:
        m, con, bri = jitter
        mean = x.mean(dim=3) @ _GRAY / 255.0  # (B, T) mean gray (gray is linear)
    lin = (con * bri).view(b, 1, 1) * m / 255.0 / _STD_ROW.view(1, 3, 1)  # (B, 3, 3)
    off = ((1 - con) * bri).view(b, 1, 1) * mean.view(b, t, 1) * m.sum(-1).view(b, 1, 3)  # (B, T, 3)
    off = (off - _MEAN_ROW) / _STD_ROW
    y = torch.matmul(lin.unsqueeze(1), x).add_(off.unsqueeze(-1))
    if jitter is not None:
        y = torch.maximum(y, _LO.view(3, 1), out=y)
        y = torch.minimum(y, _HI.view(3, 1), out=y)
    return y.view(b, t, 3, h, w)
