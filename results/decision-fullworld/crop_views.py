"""The camera's view on the approach to the COM1 elevator branch in the `campus` task's world cropped
8 m (the old default) and 60 m (the new one) around a route from the west (trial seed 21010 of
`campus_elevator`). Run from the repository root: python results/decision-fullworld/crop_views.py"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from maps import load_map  # noqa: E402
from sim.mapworld import world_from_map  # noqa: E402
from sim.session import SimSession  # noqa: E402
from sim.world import Appearance, Lighting  # noqa: E402

ROUTE_BOX = (-56.5, -21.4, -37.5, -16.9)  # the route of seed 21010: x0, y0, x1, y1
POSES = [(-44.0, -21.3, 0.0, 1.0), (-41.5, -21.3, 0.0, 1.0), (-39.5, -21.3, 0.0, 1.0)]

m = load_map()
fig, ax = plt.subplots(2, len(POSES), figsize=(3 * len(POSES), 6.4))
for i, margin in enumerate((8.0, 60.0)):
    x0, y0, x1, y1 = ROUTE_BOX
    world = world_from_map(m, levels=(1.0,), bounds=(x0 - margin, y0 - margin, x1 + margin, y1 + margin),
                           lighting=Lighting.preset("day"), appearance=Appearance())
    for j, pose in enumerate(POSES):
        ax[i, j].imshow(SimSession(world, None, start=pose, seed=0).render())
        ax[i, j].set_title(f"crop {margin:g} m, {37.5 + pose[0]:+.1f} m to the branch", fontsize=9)
        ax[i, j].axis("off")
fig.suptitle("east along the COM1 corridor towards the elevator branch (turn-left)", fontsize=10)
fig.tight_layout()
fig.savefig("results/decision-fullworld/figures/crop_views.png", dpi=90)
