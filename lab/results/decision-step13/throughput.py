"""Streaming policy steps per second of two checkpoints in the same run (1 thread, torch), alternating
rounds so that the machine's noise hits both: the inference cost of the larger input.

    python lab/results/decision-step13/throughput.py BASELINE_CK OTHER_CK [ROUNDS] [STEPS]

Prints each checkpoint's input size and median steps/s over the rounds, and OTHER / BASELINE.
"""

import sys
import time

import numpy as np

from controller import Policy


def rate(pol: Policy, frames: np.ndarray) -> float:
    """Steps per second over `frames` (112 x 112 camera frames, resized by the policy as in the stack)."""
    pol.reset()
    t0 = time.perf_counter()
    for i, f in enumerate(frames):
        pol.step(f, i % 4)
    return len(frames) / (time.perf_counter() - t0)


def main(base: str, other: str, rounds: int = 5, steps: int = 200) -> None:
    pols = [Policy.load(ck, runtime="torch", threads=1) for ck in (base, other)]
    frames = np.random.default_rng(0).integers(0, 256, (steps, 112, 112, 3), dtype=np.uint8)
    for p in pols:
        rate(p, frames[:20])  # warm-up
    rates: list[list[float]] = [[], []]
    for _ in range(rounds):
        for i, p in enumerate(pols):
            rates[i].append(rate(p, frames))
    med = [float(np.median(r)) for r in rates]
    for ck, p, m in zip((base, other), pols, med):
        print(f"{ck}: input {p.model_config.image_size}x{p.model_config.image_size}, {m:.0f} steps/s (median of {rounds})")
    print(f"ratio other / baseline: {med[1] / med[0]:.2f}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:5]))
