"""Forward + backward of the default `decision` on one window, one thread: four ways of running it.

    python lab/results/throughput-avx2/fwd_bwd.py [--rounds 2] [--reps 5] > lab/results/throughput-avx2/fwd_bwd.txt

Batch 4 x 35 steps of 64 x 64 frames (one DDP rank's share of the recipe's batch 8), random frames,
mode go-forward, training mode. Variants: the model's own time-major forward (`default`); the same
with oneDNN off (`mkldnn off`); model and state in channels-last (`channels_last`); and a
layer-major forward written here (`layer_major`: each memory layer runs over all 35 steps before the
next, so that the stage convolutions and the input half of each gate convolution run batched over
the window, only the recurrent half step by step; it matches the model's eval-mode outputs, which
the script checks, and differs in training only by BatchNorm statistics over the window). The
median of `reps` timed runs per variant and round, in seconds; the variants take turns, `rounds`
times, so that the machine's drift reaches all of them. The CPU model and flags head the output.
"""

from __future__ import annotations

import argparse
import time

import torch
from torch.nn import functional as F

from controller.config import ModelConfig, cpu_facts
from controller.registry import build_model


def cell_seq(cell, xs, h, c, p, mask_x, mask_h):
    # xs (T, B, C, H, W) after x-dropout; returns hs (T,B,C,H,W), (h, c)
    T, B = xs.shape[:2]
    ch = cell.channels
    w = cell.conv_xh.weight  # (4c, 2c, k, k)
    wx, wh = w[:, :ch], w[:, ch:]
    pad = cell.conv_xh.padding
    px = F.conv2d(xs.flatten(0, 1), wx, cell.conv_xh.bias, padding=pad).view(T, B, 4 * ch, *xs.shape[3:])
    hs = []
    for t in range(T):
        hh = h * mask_h if mask_h is not None else h
        pre = px[t] + F.conv2d(hh, wh, None, padding=pad)
        ifg = pre[:, : 3 * ch] + F.pad(cell.conv_c_if(c), (0, 0, 0, 0, 0, ch))
        ifg = cell.gn_ifg(ifg)
        i = torch.sigmoid(ifg[:, :ch])
        f = torch.sigmoid(ifg[:, ch : 2 * ch])
        g = torch.tanh(ifg[:, 2 * ch :])
        if p > 0:
            g = g * (torch.empty(B, ch, 1, 1).bernoulli_(1 - p) / (1 - p))
        c = f * c + i * g
        o = torch.sigmoid(cell.gn_o(pre[:, 3 * ch:] + cell.conv_c_o(c)))
        h = o * torch.tanh(c)
        hs.append(h)
    return torch.stack(hs), h, c

def forward_lm(net, frames, modes, state):
    bb = net.backbone
    b, t = frames.shape[:2]
    x, start = bb.prefix(frames.flatten(0, 2))  # (B*T, C, H, W) ordered b-major
    x = x.view(b, t, *x.shape[1:]).transpose(0, 1)  # (T, B, ...)
    m = int(modes[0, 0])
    new = []
    keys = list(bb.memory)
    for i in range(start, 3):
        if i > start:
            T_, B_ = x.shape[:2]
            x = bb.stages[i](x.flatten(0, 1)).view(T_, B_, *[s for s in bb.map_shapes[i]])
        key = str(i + 1)
        j = keys.index(key)
        layer = bb.memory[key]
        p = layer.dropout if layer.training else 0.0
        mx = mh = None
        if p > 0:
            mx = torch.empty(b, layer.channels, 1, 1).bernoulli_(1 - p) / (1 - p)
            mh = torch.empty(b, layer.channels, 1, 1).bernoulli_(1 - p) / (1 - p)
        xs = x * mx if mx is not None else x
        hs, h, c = cell_seq(layer.cells[m], xs, state[2*j], state[2*j+1], p, mx, mh)
        new += [h, c]
        x = hs
    feat = bb.pool(x.flatten(0, 1)).flatten(1)  # (T*B, F)
    y = net.head(feat, m).view(t, b, -1).transpose(0, 1)
    return y, new


def median_time(fn, reps: int) -> float:
    fn()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return sorted(ts)[reps // 2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--reps", type=int, default=5)
    a = ap.parse_args()
    torch.set_num_threads(1)
    b, t = 4, 35
    net = build_model("decision", ModelConfig())
    frames = torch.randn(b, t, 1, 3, 64, 64)
    modes = torch.zeros(b, t, dtype=torch.long)
    tgt = torch.randn(b, t, 2)
    net.eval()
    with torch.no_grad():
        ya, _, _ = net(frames, modes, net.init_state(b))
        yb, _ = forward_lm(net, frames, modes, net.init_state(b))
    print(f"layer-major against the model, eval mode: max |difference| {float((ya - yb).abs().max()):.2e}")
    net.train()

    def default(channels_last: bool = False):
        net.begin_sequence()
        st = net.init_state(b)
        if channels_last:
            st = [s.contiguous(memory_format=torch.channels_last) for s in st]
        out, _, _ = net(frames, modes, st)
        F.mse_loss(out[..., :2], tgt).backward()

    def layer_major():
        out, _ = forward_lm(net, frames, modes, net.init_state(b))
        F.mse_loss(out[..., :2], tgt).backward()

    def mkldnn_off():
        with torch.backends.mkldnn.flags(enabled=False):
            default()

    def channels_last():
        default(True)

    variants = {"default": default, "mkldnn off": mkldnn_off, "channels_last": channels_last,
                "layer_major": layer_major}
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(a.rounds):
        for k, fn in variants.items():
            if k == "channels_last":
                net.to(memory_format=torch.channels_last)  # outside the timing
            times[k].append(median_time(fn, a.reps))
            net.to(memory_format=torch.contiguous_format)
    print("cpu:", cpu_facts())
    for k, v in times.items():
        print(f"{k:14s} " + " ".join(f"{x:.3f}" for x in v) + f" s  ({b * t / min(v):.0f}-{b * t / max(v):.0f} frames/s)")


if __name__ == "__main__":
    main()
