"""Where the demo's stack declares arrival, with the tracker's arrival widening capped or not.

    python results/demo-sweep/oracle_arrival.py [SEED ...] [--cap M]

Drives the demo route with the privileged oracle of the tests (tests/stack/apps/demo_oracle.py, as
tests/stack/apps/test_stack_demo.py does) and prints, per seed: whether the truth reached the goal, the
truth's distance to the goal when the stack declared arrival, and the localizer's position sigma
(sqrt of the x and y variances) at that moment and its largest value over the 5 s before, and
the fixes it accepted, gated and re-seeded an off-corridor cloud on in those 5 s.
`--cap` sets `TrackerConfig.arrive_sigma_max_m` (default: the tracker's 1 m; 1e9 is the uncapped
widening of before 2026-12-18). A probe for the README's note, not part of the product.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
from pathlib import Path

import planner
from localization import Localizer
from stack.apps.demo import DemoConfig, run_demo

ROOT = Path(__file__).resolve().parents[2]


def _oracle():
    spec = importlib.util.spec_from_file_location("demo_oracle", ROOT / "tests" / "stack" / "apps" / "demo_oracle.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.RouteOracle()


def probe(seed: int, cap: float | None) -> str:
    sigmas: list[tuple[float, float, dict]] = []  # (stamp, sigma, the localizer's counters then)
    estimate = Localizer.estimate

    def recording(self):
        e = estimate(self)
        sigmas.append((e.stamp, math.sqrt(max(e.cov[0, 0], 0.0) + max(e.cov[1, 1], 0.0)), dict(self.stats)))
        return e

    tracker_config = planner.TrackerConfig
    if cap is not None:
        planner.TrackerConfig = lambda **kw: tracker_config(**{"arrive_sigma_max_m": cap, **kw})
    Localizer.estimate = recording
    try:
        r = run_demo(DemoConfig(out=f"/tmp/oracle_arrival/seed-{seed}", timeout_s=150.0, seed=seed, record=False),
                     policy=_oracle())
    finally:
        Localizer.estimate, planner.TrackerConfig = estimate, tracker_config
    t_end = r.time_s
    window = [(s, c) for t, s, c in sigmas if t_end - 5.0 <= t <= t_end]
    counts = {k: window[-1][1][k] - window[0][1][k] for k in ("fix_accepted", "fix_gated", "fix_offmap_reseeds")}
    return (f"seed {seed}: reached {r.reached}, stopped by {r.stopped_by} at {t_end:.1f} s, truth {r.goal_error_m} m "
            f"from the goal, sigma then {window[-1][0]:.2f} m, at most {max(s for s, _ in window):.2f} m over "
            f"the 5 s before, in which the localizer counted {counts}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("seeds", type=int, nargs="*", default=[3])
    ap.add_argument("--cap", type=float, default=None, help="TrackerConfig.arrive_sigma_max_m (default: the tracker's)")
    args = ap.parse_args()
    for seed in args.seeds:
        print(probe(seed, args.cap), flush=True)


if __name__ == "__main__":
    main()
