"""The memory cell against a literal transcription of the paper's equations (separate convolutions per gate)."""

from __future__ import annotations

import torch
from torch.nn import functional as F

from controller.cell import MemoryCell, MemoryLayer


def paper_cell(cell: MemoryCell, x, h, c_prev):
    """i, f, g, o exactly as written in the paper, from the cell's weights split per gate and input."""
    C, G = cell.channels, cell.groups
    w, b = cell.conv_xh.weight, cell.conv_xh.bias
    wc_if, wc_o = cell.conv_c_if.weight, cell.conv_c_o.weight
    gn_w, gn_b = cell.gn_ifg.weight, cell.gn_ifg.bias

    def conv(inp, weight):
        return F.conv2d(inp, weight, padding=weight.shape[-1] // 2)

    def gate(k):  # W_x* o x + W_h* o h + b_*
        rows = slice(k * C, (k + 1) * C)
        return conv(x, w[rows, :C]) + conv(h, w[rows, C:]) + b[rows].view(1, -1, 1, 1)

    def gn(z, k, weight, bias):
        return F.group_norm(z, G, weight[k * C : (k + 1) * C], bias[k * C : (k + 1) * C], eps=1e-5)

    i = torch.sigmoid(gn(gate(0) + conv(c_prev, wc_if[:C]), 0, gn_w, gn_b))
    f = torch.sigmoid(gn(gate(1) + conv(c_prev, wc_if[C:]), 1, gn_w, gn_b))
    g = torch.tanh(gn(gate(2), 2, gn_w, gn_b))
    c = f * c_prev + i * g
    o = torch.sigmoid(F.group_norm(gate(3) + conv(c, wc_o), G, cell.gn_o.weight, cell.gn_o.bias))
    return o * torch.tanh(c), c


def test_cell_matches_the_paper_equations():
    torch.manual_seed(0)
    cell = MemoryCell(64, 3, 32)
    with torch.no_grad():
        for p in cell.parameters():  # non-trivial GroupNorm affine parameters too
            p.add_(torch.randn_like(p) * 0.1)
    x, h, c = (torch.randn(2, 64, 6, 6) for _ in range(3))
    got = cell(x, h, c)
    want = paper_cell(cell, x, h, c)
    for a, b in zip(got, want):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)
    assert cell.groups == 32


def test_layer_dropout_masks_x_and_h_per_sequence_and_g_per_step():
    torch.manual_seed(1)
    layer = MemoryLayer(32, 1, 3, 32, dropout=0.5).train()
    x, h, c = (torch.randn(3, 32, 4, 4) for _ in range(3))
    layer.begin_sequence()
    _h1, c1 = layer(x, 0, h, c)
    mx, mh = layer._mask_x, layer._mask_h
    assert mx.shape == (3, 32, 1, 1) and not torch.equal(mx, mh)
    _h2, c2 = layer(x, 0, h, c)
    assert torch.equal(mx, layer._mask_x)  # same x/h masks at the next step of the sequence
    assert not torch.equal(c1, c2)  # but a new g mask
    layer.eval()
    h3, c3 = layer(x, 0, h, c)
    torch.testing.assert_close((h3, c3), layer.cells[0](x, h, c))  # no dropout in eval mode
