"""The camera's view on the approach to the COM1 elevator branch in the world of trial seed 21010 of
`campus_elevator` (a route from the west), built by the `campus` task itself with the map cropped 8 m
(the old default) and 60 m (the new one) around the route. Run from the repository root:
python lab/results/decision-fullworld/crop_views.py"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from sim.env import make_env
from sim.session import SimSession

SEED = 21010
XS = (-44.0, -41.5, -39.5)  # along the corridor (y = -21.3, facing east); the branch is at x = -37.5

fig, ax = plt.subplots(2, len(XS), figsize=(3 * len(XS), 6.4))
for i, margin in enumerate((8.0, 60.0)):
    params = {"destination": "elevator", "margin_m": margin}
    env = make_env("campus", scenario={"task": "campus", "params": params}, seed=SEED, render=False)
    env.reset(seed=SEED)
    for j, x in enumerate(XS):
        view = SimSession(env.session.world, None, start=(x, -21.3, 0.0, env.task.level), seed=0).render()
        ax[i, j].imshow(view)
        ax[i, j].set_title(f"crop {margin:g} m, {-37.5 - x:.1f} m before the branch", fontsize=9)
        ax[i, j].axis("off")
    env.close()
fig.suptitle(f"campus_elevator trial {SEED}: east along the COM1 corridor towards the elevator branch", fontsize=10)
fig.tight_layout()
fig.savefig("lab/results/decision-fullworld/figures/crop_views.png", dpi=90)
