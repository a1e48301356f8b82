"""The DECISION memory cell (the paper's modified peephole ConvLSTM) and the multimodal memory layer.

The cell, exactly as the paper writes it (section III-B):

    x_t = d(x_t), h_{t-1} = d(h_{t-1})                      one channel mask per sequence (MC dropout)
    i_t = sigma(GN(W_xi*x_t + W_hi*h_{t-1} + W_ci*c_{t-1} + b_i))
    f_t = sigma(GN(W_xf*x_t + W_hf*h_{t-1} + W_cf*c_{t-1} + b_f))
    g_t = tanh(GN(W_xc*x_t + W_hc*h_{t-1} + b_c))
    g_t = d(g_t)                                             a new channel mask every step
    c_t = f_t * c_{t-1} + i_t * g_t
    o_t = sigma(GN(W_xo*x_t + W_ho*h_{t-1} + W_co*c_t + b_o))
    h_t = o_t * tanh(c_t)

where * is a convolution (kernel k, same padding) and GN a GroupNorm with G groups per gate.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn
from torch.nn import functional as F


def gn_groups_for(channels: int, groups: int) -> int:
    """The GroupNorm group count: `groups` (the paper's 32) reduced to divide `channels`."""
    return math.gcd(channels, groups)


def _channel_mask(batch: int, channels: int, p: float, ref: Tensor) -> Tensor:
    """A channel-wise inverted-dropout mask (B, C, 1, 1) with keep probability 1-p."""
    keep = torch.empty(batch, channels, 1, 1, dtype=ref.dtype, device=ref.device).bernoulli_(1.0 - p)
    return keep / (1.0 - p)


class MemoryCell(nn.Module):
    """One peephole ConvLSTM cell with GroupNorm after every gate convolution.

    Hidden channels equal input channels (the public code's choice). The dropout of x and h
    is applied by the owning `MemoryLayer` (one mask per sequence); this cell applies the
    per-step dropout of g_t with probability `g_dropout` when asked to.
    """

    def __init__(self, channels: int, kernel_size: int = 3, gn_groups: int = 32) -> None:
        super().__init__()
        c, k = channels, kernel_size
        self.channels = c
        self.groups = gn_groups_for(c, gn_groups)
        pad = k // 2
        # [i, f, g, o] from (x, h); the peepholes from c_{t-1} into (i, f) and from c_t into o.
        self.conv_xh = nn.Conv2d(2 * c, 4 * c, k, padding=pad, bias=True)
        self.conv_c_if = nn.Conv2d(c, 2 * c, k, padding=pad, bias=False)
        self.conv_c_o = nn.Conv2d(c, c, k, padding=pad, bias=False)
        # One GroupNorm per gate (i, f, g share a call with 3G groups; identical to three GNs).
        self.gn_ifg = nn.GroupNorm(3 * self.groups, 3 * c)
        self.gn_o = nn.GroupNorm(self.groups, c)

    def forward(self, x: Tensor, h: Tensor, c_prev: Tensor, g_dropout: float = 0.0) -> tuple[Tensor, Tensor]:
        """x, h, c_prev: (B, C, H, W), already dropped out -> (h_t, c_t), each (B, C, H, W)."""
        ch = self.channels
        pre = self.conv_xh(torch.cat([x, h], dim=1))
        ifg = pre[:, : 3 * ch] + F.pad(self.conv_c_if(c_prev), (0, 0, 0, 0, 0, ch))
        ifg = self.gn_ifg(ifg)
        i = torch.sigmoid(ifg[:, :ch])
        f = torch.sigmoid(ifg[:, ch : 2 * ch])
        g = torch.tanh(ifg[:, 2 * ch :])
        if g_dropout > 0.0:
            g = g * _channel_mask(g.shape[0], ch, g_dropout, g)
        c = f * c_prev + i * g
        o = torch.sigmoid(self.gn_o(pre[:, 3 * ch :] + self.conv_c_o(c)))
        return o * torch.tanh(c), c


class MemoryLayer(nn.Module):
    """A memory layer: one `MemoryCell` per mode (multimodal) or one shared cell.

    The state (h, c) is one per layer; the mode of each sample picks which cell updates it
    (c_t = g_{m_t}(o_t, c_{t-1}) in the paper). Mixed-mode batches are grouped by mode: each
    present mode runs its cell on its samples, results are scattered back.
    Dropout of x and h uses one channel mask per sequence, drawn at the first step after
    `begin_sequence()` (or when the batch size changes); it is active in training mode and,
    for MC-dropout sampling, when `mc_dropout` is set.
    """

    def __init__(self, channels: int, num_cells: int, kernel_size: int, gn_groups: int, dropout: float) -> None:
        super().__init__()
        self.cells = nn.ModuleList(MemoryCell(channels, kernel_size, gn_groups) for _ in range(num_cells))
        self.channels = channels
        self.dropout = dropout
        self.mc_dropout = False
        self._mask_x: Tensor | None = None
        self._mask_h: Tensor | None = None

    def begin_sequence(self) -> None:
        """Forget the per-sequence dropout masks (the next step draws new ones)."""
        self._mask_x = None
        self._mask_h = None

    def _dropout_active(self) -> bool:
        return self.dropout > 0.0 and (self.training or self.mc_dropout)

    def forward(self, x: Tensor, modes: Tensor | int, h: Tensor, c: Tensor) -> tuple[Tensor, Tensor]:
        """x, h, c: (B, C, H, W); modes: (B,) int64 or one int for the whole batch -> (h_t, c_t)."""
        p = self.dropout if self._dropout_active() else 0.0
        if p > 0.0:
            b = x.shape[0]
            if self._mask_x is None or self._mask_x.shape[0] != b or self._mask_x.dtype != x.dtype:
                self._mask_x = _channel_mask(b, self.channels, p, x)
                self._mask_h = _channel_mask(b, self.channels, p, x)
            x = x * self._mask_x
            h = h * self._mask_h
        if len(self.cells) == 1:
            return self.cells[0](x, h, c, p)
        if isinstance(modes, int):
            return self.cells[modes](x, h, c, p)
        present = sorted(set(modes.tolist()))
        if len(present) == 1:
            return self.cells[present[0]](x, h, c, p)
        h_out = torch.empty_like(h)
        c_out = torch.empty_like(c)
        for m in present:
            idx = (modes == m).nonzero().squeeze(1)
            hm, cm = self.cells[m](x.index_select(0, idx), h.index_select(0, idx), c.index_select(0, idx), p)
            h_out = h_out.index_copy(0, idx, hm)
            c_out = c_out.index_copy(0, idx, cm)
        return h_out, c_out
