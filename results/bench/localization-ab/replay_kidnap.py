"""Replay one kidnap trial of `decision-nav bench localization` step by step and print the cloud.

    python results/bench/localization-ab/replay_kidnap.py TRIAL [SEED]

TRIAL is the `trial` of `kidnap_misses_5m` in the bench's JSON (the kidnap attempt index), SEED its
`--seed` (default 0): the same trace and localizer seed as the bench. After the teleport it prints,
every 2 s for 45 s and at each fix for 65 s: the truth (x, y, heading deg), the estimate and its error, and
the weight of the particles within 5 m of the truth whose heading is within 1 rad of the truth's
(`w_ok`) or reversed, more than 2.1 rad off (`w_flip`). The last line: the errors after each fix.
"""

import math
import sys

import numpy as np

from localization import Localizer, LocalizerConfig
from localization.evaluate import fixes_to_recover, kidnap_trace, run_trace
from localization.synth import TraceNoise
from maps import load_map


def main(trial: int, seed: int = 0) -> None:
    m, noise = load_map(), TraceNoise()
    rng = np.random.default_rng(seed + 1000)  # the bench's kidnap generator
    for _ in range(trial + 1):
        made = kidnap_trace(m, rng, noise, jump_m=30.0)
    if made is None:
        raise SystemExit(f"attempt {trial} of seed {seed} made no kidnap trace (the bench skips it)")
    trace, kt = made
    step = {float(t): i for i, t in enumerate(trace.t)}
    loc = Localizer(m, LocalizerConfig(), seed=seed + trial)

    def show(k: int, tag: str) -> None:
        x, y, h = trace.x[k], trace.y[k], trace.yaw[k]
        near = np.hypot(loc.px - x, loc.py - y) < 5.0
        dh = np.abs(np.angle(np.exp(1j * (loc.pyaw - h))))
        e = loc.estimate()
        print(
            f"{tag:<32} t={trace.t[k]:5.0f} truth=({x:6.1f},{y:6.1f},{math.degrees(h):4.0f}) "
            f"est=({e.x:6.1f},{e.y:6.1f},{math.degrees(e.yaw):4.0f}) err={math.hypot(e.x - x, e.y - y):5.1f} "
            f"w_ok={loc.w[near & (dh < 1)].sum():.3f} w_flip={loc.w[near & (dh > 2.1)].sum():.3f}"
        )

    predict, update_fix = loc.predict, loc.update_fix

    def traced_predict(dx, dy, dyaw, stamp):
        ok = predict(dx, dy, dyaw, stamp)
        k = step[stamp]
        if kt <= k < kt + 450 and (k - kt) % 20 == 0:
            show(k, "")
        return ok

    def traced_fix(x, y, sigma, stamp):
        ok = update_fix(x, y, sigma, stamp)
        k = step[stamp]
        if kt <= k < kt + 650:
            show(k, f"fix ({x:.1f}, {y:.1f}) {'accepted' if ok else 'gated'}")
        return ok

    loc.predict, loc.update_fix = traced_predict, traced_fix
    result = run_trace(loc, trace, m, eval_stride=1, score_edges=False)
    _, errors = fixes_to_recover(result, trace, kt, ok_m=5.0)
    print("errors after the fixes:", [round(e, 1) for e in errors[:6]])


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 0)
