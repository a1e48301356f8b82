"""Drive one seeded trial with a checkpoint and print, every 8 steps, the policy's command beside the
privileged expert's command in the same state (the expert does not drive).

    python results/decision-step7/swerve_response.py CHECKPOINT [TASK] [SEED]

Columns: t_s, x, y, yaw, policy velocity, policy yaw rate, expert velocity, expert yaw rate.
"""

import sys

import numpy as np

from controller import Policy
from sim import make_env
from sim.expert import make_expert


def main(ck: str, task: str = "blindspot", seed: int = 10000) -> None:
    pol = Policy.load(ck, runtime="torch", threads=1)
    env = make_env(task, seed=seed)
    obs, _ = env.reset(seed=seed)
    expert = make_expert(env)
    expert.reset()
    pol.reset()
    every = max(1, round(15 / pol.step_hz))
    t, a, rows = 0, np.zeros(2), []
    while True:
        e = expert.act(env)
        if t % every == 0:
            c = pol.step(obs["rgb"], int(obs["mode"]))
            a = np.array([c.velocity, c.yaw_rate])
        x, y, yaw, _ = env.session.pose()
        rows.append((env.session.time_s, x, y, yaw, a[0], a[1], e[0], e[1]))
        obs, _, term, trunc, info = env.step(a)
        for ev in info["events"]:
            print(ev)
        t += 1
        if term or trunc:
            break
    print("baskets (x, y, r):", env.task.privileged().get("baskets"))
    for r in rows[::8]:
        print(" ".join(f"{v:6.2f}" for v in r))
    r = np.array(rows)
    print(f"mean |yaw rate|: policy {np.abs(r[:, 5]).mean():.3f}, expert {np.abs(r[:, 7]).mean():.3f}")


if __name__ == "__main__":
    main(sys.argv[1], *(sys.argv[2:3]), *(int(s) for s in sys.argv[3:4]))
