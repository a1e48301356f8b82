"""The blindspot expert under basket_side "away" and "robot": SR, passes and crossings, clean and noisy.

    python lab/results/blindspot-robot-side/expert_sides.py [SEEDS]   (default 20; seeds 3000.., 3500..)

Per rule and noise rate: episodes that succeed, the lateral separation at each pass (robot centre to
basket centre where the robot passes it; a collision is below 0.58 m), and crossings: passes on the
other side of the basket from the one the robot was on 2.5 m before it (the robot drove across the
basket's front).
"""

from __future__ import annotations

import sys

import numpy as np

from sim.collect import run_episode
from sim.env import make_env
from sim.expert import ExpertConfig, make_expert


def drive(env, cfg, seed):
    log = []
    step = env.step

    def logged(action):
        out = step(action)
        x, y, _, _ = env.session.pose()
        log.append((x, y))
        return out

    env.step = logged
    try:
        _, res, _ = run_episode(env, make_expert(env, cfg), seed=seed, record=False)
    finally:
        env.step = step
    p = np.array(log)
    seps, crossings = [], 0
    for b in env.task.baskets:
        at = p[np.argmin(np.abs(p[:, 0] - b.x))]
        before = p[np.argmin(np.abs(p[:, 0] - (b.x - 2.5)))]
        seps.append(abs(at[1] - b.y))
        if (before[1] - b.y) * (at[1] - b.y) < 0 and abs(before[1] - b.y) > 0.02:
            crossings += 1
    return res.success, seps, crossings


def main(n: int) -> None:
    env = make_env("blindspot", render=False)
    for noise, seed0 in ((0.0, 3000), (0.3, 3500)):
        for side in ("away", "robot"):
            ok, seps, cross = 0, [], 0
            for i in range(n):
                cfg = ExpertConfig(basket_side=side, noise_rate_per_s=noise, seed=seed0 + i)
                s, sp, c = drive(env, cfg, seed0 + i)
                ok, seps, cross = ok + s, seps + sp, cross + c
            seps = np.array(seps)
            print(f"noise {noise:.1f} basket_side {side:5s}: {ok}/{n} succeed, {seps.size} passes, "
                  f"separation min {seps.min():.3f} median {np.median(seps):.3f} m, "
                  f"{(seps < 0.58).sum()} below 0.58 m, {cross} crossings")
    env.close()


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
