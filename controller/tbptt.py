"""Exact truncated backpropagation through time, TBPTT(k1, k2) (Williams & Peng; the paper's k1=5, k2=10).

Every k1 steps the model has made k1 new predictions; their loss is backpropagated through
the last k2 steps, so the loss at step t reaches the inputs of steps t-k2+1..t and nothing
before (the public code detached its states in place and so trained TBPTT(k1, k1)).

Implementation: iteration j ends at e_j = min((j+1)*k1, T); it re-runs the window
[max(0, e_j - k2), e_j) from the detached state at its start and backpropagates the loss of
steps [e_{j-1}, e_j) in one backward call (one forward and one backward per iteration, so
DistributedDataParallel works unchanged). The forward also captures the state at the next
window's start. Per-sequence dropout masks are kept across windows; the per-step mask of g_t
is redrawn when a step is re-run.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor, nn

from controller.base import ControllerNet


def masked_mse(pred: Tensor, target: Tensor, weights: Tensor) -> tuple[Tensor, Tensor]:
    """pred (B, T, 2 + A), target (B, T, 2), weights (B, T) -> (sum of weighted squared errors of the
    2 command outputs averaged over them, sum of weights); auxiliary columns of `pred` are ignored."""
    err = (pred[..., : target.shape[-1]].float() - target).pow(2).mean(-1)
    return (err * weights).sum(), weights.sum()


def mixture_sse(pred: Tensor, target: Tensor, weights: Tensor, k: int, sigma: float) -> tuple[Tensor, Tensor]:
    """The loss of a mixture head with k components: pred (B, T, 2 + 2k + A) (command, k yaw rates,
    k logits, auxiliary columns), target (B, T, 2), weights (B, T) -> (weighted sum over frames of
    (velocity error^2 + steering loss) / 2, sum of weights). The steering loss is sigma^2 times the
    negative log-likelihood of the yaw-rate label under the mixture of Gaussians of std `sigma`
    (its normalising constant dropped), times 2: for k = 1 the squared error, as in `masked_mse`.
    """
    pred = pred.float()
    v = (pred[..., 0] - target[..., 0]).pow(2)
    mu, logits = pred[..., 2 : 2 + k], pred[..., 2 + k : 2 + 2 * k]
    logp = torch.log_softmax(logits, dim=-1) - (target[..., 1:2] - mu).pow(2) / (2 * sigma**2)
    steer = -2 * sigma**2 * torch.logsumexp(logp, dim=-1)
    return ((v + steer) / 2 * weights).sum(), weights.sum()


def command_sse(model: ControllerNet, pred: Tensor, target: Tensor, weights: Tensor) -> tuple[Tensor, Tensor]:
    """The command loss of `model`'s outputs: `masked_mse`, or `mixture_sse` for a mixture head."""
    cfg = model.config
    if cfg.steer_components == 1:
        return masked_mse(pred, target, weights)
    return mixture_sse(pred, target, weights, cfg.steer_components, cfg.steer_sigma)


def aux_start(model: ControllerNet) -> int:
    """The first auxiliary column of `model`'s training outputs (after the command and any mixture)."""
    k = model.config.steer_components
    return 2 if k == 1 else 2 + 2 * k


def aux_sse(pred: Tensor, labels: Tensor, weights: Tensor, start: int = 2) -> tuple[Tensor, Tensor]:
    """pred (B, T, start + A), labels (B, T, A) with NaN where unlabelled, weights (B, T) (0 on padding)
    -> (sum over labelled frames of the squared error averaged over that frame's labels, labelled frames)."""
    aux = pred[..., start:].float()
    ok = torch.isfinite(labels) & (weights > 0).unsqueeze(-1)
    sq = torch.where(ok, aux - torch.nan_to_num(labels), torch.zeros_like(aux)).pow(2)
    k = ok.sum(-1)
    frame = sq.sum(-1) / k.clamp(min=1)
    return frame.sum(), (k > 0).sum().float()


def tbptt_batch(
    net: nn.Module,
    frames: Tensor,
    modes: Tensor,
    targets: Tensor,
    weights: Tensor,
    k1: int,
    k2: int,
    step: Callable[[], None],
    bf16: bool = False,
    aux: tuple[Tensor, float] | None = None,
    aux_sums: list[float] | None = None,
) -> tuple[float, float]:
    """Train on one batch of sequences with exact TBPTT(k1, k2).

    net: the model or its DistributedDataParallel wrapper; frames (B, T, V, 3, H, W), modes (B, T),
    targets (B, T, 2), weights (B, T). `step()` is called after every backward (clip + optimizer
    step + zero_grad). aux: (labels (B, T, A) with NaN where unlabelled, weight) for a model with an
    auxiliary head: each labelled frame adds weight x its squared error (averaged over its labels)
    to the command loss's sum, both divided by the window's weight sum; `aux_sums` (a 2-list) then
    accumulates the auxiliary squared errors and labelled frames. Returns (sum of the commands'
    weighted loss, `command_sse`: squared errors or, for a mixture head, its loss; sum of weights).
    """
    model: ControllerNet = net.module if hasattr(net, "module") else net
    b, t = modes.shape
    model.begin_sequence()
    state = model.init_state(b, device=frames.device)
    ws = 0  # the start of the current window; `state` is the state there
    prev_e = 0
    total, count = 0.0, 0.0
    while prev_e < t:
        e = min(prev_e + k1, t)
        next_ws = max(0, min(e + k1, t) - k2)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            out, _, captured = net(frames[:, ws:e], modes[:, ws:e], state, capture=next_ws - ws)
        s, n = command_sse(model, out[:, prev_e - ws :], targets[:, prev_e:e], weights[:, prev_e:e])
        loss = s / n.clamp(min=1.0)
        if aux is not None:
            a_s, a_n = aux_sse(out[:, prev_e - ws :], aux[0][:, prev_e:e], weights[:, prev_e:e], aux_start(model))
            loss = loss + aux[1] * a_s / n.clamp(min=1.0)
            if aux_sums is not None:
                aux_sums[0] += float(a_s.detach())
                aux_sums[1] += float(a_n)
        if not loss.requires_grad:  # no trainable weight in this window's path (controller.partial): a zero
            # gradient still, so that DDP ranks stay in step
            loss = loss + sum((p * 0.0).sum() for p in net.parameters() if p.requires_grad)
        loss.backward()
        step()
        total += float(s.detach())
        count += float(n)
        state = [x.detach() for x in captured]
        ws, prev_e = next_ws, e
    return total, count


@torch.no_grad()
def sequence_loss(
    model: ControllerNet, frames: Tensor, modes: Tensor, targets: Tensor, weights: Tensor, bf16: bool = False
) -> tuple[float, float]:
    """Validation: the whole sequence from the zero state, no gradient -> (weighted `command_sse`, weight sum)."""
    model.begin_sequence()
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        out, _, _ = model(frames, modes, model.init_state(modes.shape[0], device=frames.device))
    s, n = command_sse(model, out, targets, weights)
    return float(s), float(n)
