"""Where the elevator expert crosses the doorway after a learner's drift, per door_axis_lookahead_m.

    python lab/results/ladder-elevator-axis/through_doorway.py [SEEDS]   (default 6: seeds 1000..)

Per setting: the robot's offset from the door's axis (cm) and heading off it (degrees) where its centre
crosses the doorway, having turned 3 steps at 0.3 rad/s on its way to the wait line and then driven the
expert's speed without its steering (the drive of tests/sim/test_sim_expert.py's `_through_the_doorway`,
which this script calls), the expert driving from the wait line on.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests" / "sim"))

from test_sim_expert import _through_the_doorway  # noqa: E402

from sim.expert import ExpertConfig  # noqa: E402


def main(n: int) -> None:
    seeds = range(1000, 1000 + n)
    for name, cfg in (("door_wait point (default)", ExpertConfig()),
                      ("door_wait doorway, the cabin's point (the rung)", ExpertConfig(door_wait="doorway")),
                      *((f"door_wait doorway, lookahead {la} m", ExpertConfig(door_wait="doorway", door_axis_lookahead_m=la))
                        for la in (0.7, 1.0, 1.5))):
        rows = _through_the_doorway(cfg, seeds)
        off = [100 * o for o, _ in rows]
        print(f"{name}: offset {min(off):.1f}-{max(off):.1f} cm, heading up to {max(h for _, h in rows):.1f} deg "
              f"({len(rows)} seeds)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 6)
