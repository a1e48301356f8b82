"""The demo's elevator phase, per seed: where `take-elevator` begins and what follows.

    python results/demo-sweep/elevator_phase.py SEED [SEED ...] [--checkpoint DIR] [--timeout S]

Runs `decision-nav demo` (lockstep, no recording) on each seed and prints, in the frame of the
elevator the route takes (u: metres out of the cabin through its door, v: metres beside the door's
axis, heading: degrees off facing the door): the true pose when `take-elevator` begins, the first
wall contact after it, when the robot stood wholly in the cabin, whether the doors closed on it,
and how the run ended. A probe for the README's demo notes, not part of the product.
"""

from __future__ import annotations

import argparse
import math

import stack.apps.demo_drive as drive
from stack.apps.demo import DemoConfig, run_demo


def _local(desc, x: float, y: float, yaw: float) -> tuple[float, float, float]:
    dx, dy = x - desc.x, y - desc.y
    c, s = math.cos(desc.yaw), math.sin(desc.yaw)
    off = (yaw - (desc.yaw + math.pi) + math.pi) % (2 * math.pi) - math.pi
    return c * dx + s * dy, -s * dx + c * dy, math.degrees(off)


def probe(seed: int, checkpoint: str | None, timeout_s: float) -> dict:
    facts: dict = {"seed": seed}
    original = drive.Observer.observe

    def observe(self, t, state, frame, mode, pose, colliding, near):
        original(self, t, state, frame, mode, pose, colliding, near)
        s = self.su.session
        if mode != "take-elevator" or pose[3] != self.su.start_pose[3]:
            return
        name, car = min(s.cars.items(), key=lambda kv: math.hypot(kv[1].desc.x - pose[0], kv[1].desc.y - pose[1]))
        u, v, off = _local(car.desc, pose[0], pose[1], pose[2])
        facts.setdefault("start", f"t {t:.1f} s, u {u:.2f} m, v {v:+.2f} m, heading {off:+.0f} deg")
        if colliding and "first_contact" not in facts:
            facts["first_contact"] = f"t {t:.1f} s, u {u:.2f} m, v {v:+.2f} m, heading {off:+.0f} deg"
        if s.inside_cabin(name):
            facts.setdefault("inside_from_s", round(t, 1))
            facts["inside_until_s"] = round(t, 1)
            facts["doors_closed_on_it"] = facts.get("doors_closed_on_it", False) or car.door < 1.0

    drive.Observer.observe = observe
    try:
        cfg = DemoConfig(seed=seed, out=f"/tmp/elevator_phase/seed-{seed}", timeout_s=timeout_s, record=False,
                         checkpoint=checkpoint)
        r = run_demo(cfg)
    finally:
        drive.Observer.observe = original
    facts.update(reached=r.reached, rides=r.elevator_rides, stopped_by=r.stopped_by)
    return facts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("seeds", type=int, nargs="+")
    ap.add_argument("--checkpoint", default=None, help="controller checkpoint (default: the shipped one)")
    ap.add_argument("--timeout", type=float, default=120.0, help="simulated seconds per run")
    args = ap.parse_args()
    for seed in args.seeds:
        print(probe(seed, args.checkpoint, args.timeout), flush=True)


if __name__ == "__main__":
    main()
