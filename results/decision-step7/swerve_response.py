"""Drive one seeded trial with a checkpoint and print, every 8 steps, the policy's command beside the
privileged expert's command in the same state (the expert does not drive).

    python results/decision-step7/swerve_response.py CHECKPOINT [TASK] [SEED]

Columns: t_s, x, y, yaw, policy velocity, policy yaw rate, expert velocity, expert yaw rate.
"""

import sys

import numpy as np

from controller import Policy
from sim import make_env
from sim.collect import run_episode
from sim.expert import make_expert
from stack.experiments.evaluate import _PolicyAgent


def main(ck: str, task: str = "blindspot", seed: int = 10000) -> None:
    agent = _PolicyAgent(Policy.load(ck, runtime="torch", threads=1))
    env = make_env(task, seed=seed)
    agent.reset()
    buf, res, _ = run_episode(env, make_expert(env), seed=seed, learner=lambda obs: agent.act(obs, env),
                              takeover=lambda *_: False)  # fmt: skip
    for ev in res.events:
        print(ev)
    print("baskets (x, y, r):", env.task.privileged().get("baskets"))
    a = buf.arrays()
    rows = np.column_stack([a["time"], a["poses"][:, :3], a["executed"], a["actions"]])
    for r in rows[::8]:
        print(" ".join(f"{v:6.2f}" for v in r))
    print(f"mean |yaw rate|: policy {np.abs(rows[:, 5]).mean():.3f}, expert {np.abs(rows[:, 7]).mean():.3f}")


if __name__ == "__main__":
    main(sys.argv[1], *(sys.argv[2:3]), *(int(s) for s in sys.argv[3:4]))
