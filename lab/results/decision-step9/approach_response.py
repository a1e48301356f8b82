"""Closed loop on `elevator_branch`: a checkpoint drives seeded trials while the privileged expert is
asked, in the same states, what it would command (it does not drive). Over the approach (step a,
the door open, the robot in the hall) it prints how the policy's yaw rate follows the expert's:
the regression slope (1 = the expert's steering, 0 = none), their correlation and mean magnitudes,
and the robot's mean distance from the door's axis when it reaches the door (x < 2 m, 0.9 m before the door).

    python lab/results/decision-step9/approach_response.py CHECKPOINT [SEED0] [TRIALS]
"""

import sys

import numpy as np

from controller import Policy
from sim import make_env
from sim.collect import run_episode
from sim.expert import make_expert
from stack.experiments.evaluate import _PolicyAgent


def main(ck: str, seed0: int = 41000, trials: int = 10) -> None:
    agent = _PolicyAgent(Policy.load(ck, runtime="torch", threads=1))
    P, E, at_door = [], [], []
    for seed in range(seed0, seed0 + trials):
        env = make_env("elevator", scenario="elevator_branch", seed=seed)
        approach = []  # per step: is the robot approaching the open door

        def learner(obs, env=env, approach=approach):
            action = agent.act(obs, env)
            x, _, _, level = env.session.pose()
            p = env.task.privileged()
            approach.append(p.get("phase") == "enter" and p.get("door", 0.0) > 0.5 and x > 1.6 and level == 1.0)
            return action

        agent.reset()
        buf, _, _ = run_episode(env, make_expert(env), seed=seed, learner=learner, takeover=lambda *_: False)
        a = buf.arrays()
        keep = np.array(approach)
        P.extend(a["executed"][keep, 1])
        E.extend(a["actions"][keep, 1])
        near = np.nonzero(a["poses"][:, 0] < 2.0)[0]
        at_door.append(abs(a["poses"][near[0], 1]) if near.size else np.nan)
        env.close()
    P, E = np.array(P), np.array(E)
    print(
        f"{ck}: approach steps {P.size}, slope {np.polyfit(E, P, 1)[0]:.2f}, correlation "
        f"{np.corrcoef(E, P)[0, 1]:.2f}, mean |yaw rate| policy {np.abs(P).mean():.3f} expert {np.abs(E).mean():.3f}; "
        f"|y| at the door {np.nanmean(at_door):.2f} m ({int(np.isfinite(at_door).sum())} of {trials} reached it)"
    )


if __name__ == "__main__":
    main(sys.argv[1], *(int(s) for s in sys.argv[2:4]))
