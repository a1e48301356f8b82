"""How far the privileged expert keeps from what counts as a collision (no learner, no noise, headless).

For each variant (a set of `sim.expert.ExpertConfig` overrides), the expert drives N seeded trials of
the task (bundled scenario, `render=False`). The table reports SR and CR (`sim.metrics`, the paper's
definitions), collisions per trial (collision events, including those after a step was completed), and
the lateral separation robot centre to obstacle centre where the robot passes each obstacle:

- blindspot: at the path point nearest each basket along the corridor (as
  ../shared/probes/basket_separation.py); a collision below 0.58 m side by side (basket radius 0.13 +
  half the robot's width 0.25 + collision distance 0.20);
- pedestrian: the smallest |lateral| in the robot's frame while the standing adversary is level with the
  robot's front or beside it (u <= front + 5 cm; a block is completed when it is behind the front
  plane); a collision below 0.70 m side by side (radius 0.25 + 0.25 + 0.20);

its median, minimum and 5th percentile and their margins beyond the collision separation, and the
smallest footprint clearance to the passed obstacles (baskets; the adversary while it stands: walking,
it comes to 0.25 m of the frozen robot by the task's own rule) and to the walls (collision below 0.20
and 0.05 m).

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python lab/results/expert-margin/measure.py --task blindspot \\
        --variant basket_margin_m=0.12,basket_wall_margin_m=0.07 --variant default   # -> blindspot.md / .json here

`--legacy` runs an expert without the margin fields (the code before they existed, e.g. a
`git archive 8dcf1bc sim stack` tree on PYTHONPATH): its built-in margins, one row.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
COLLIDE_SEP = {"blindspot": 0.13 + 0.25 + 0.2, "pedestrian": 0.25 + 0.25 + 0.2}


def parse_variant(text: str) -> dict:
    """'default' -> {}; 'basket_margin_m=0.12,basket_wall_margin_m=0.07' -> the overrides."""
    if text == "default":
        return {}
    out = {}
    for part in text.split(","):
        key, sep, val = part.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"--variant {text!r}: expected KEY=VALUE[,KEY=VALUE] or 'default'")
        out[key.strip()] = float(val)
    return out


def run_trials(task: str, overrides: dict, seeds: list[int], label: str | None = None) -> dict:
    from sim.collect import run_episode
    from sim.env import make_env
    from sim.expert import ExpertConfig, make_expert
    from sim.metrics import completion_rate, success_rate

    cfg = ExpertConfig(**overrides)
    env = make_env(task, render=False)
    expert = make_expert(env, cfg)
    results, seps, per_trial = [], [], []
    try:
        for seed in seeds:
            log: list[tuple] = []
            orig_step = env.step

            def step(action, _orig=orig_step, _log=log):
                out = _orig(action)
                s = env.session
                cl = s.clearance()
                x, y, yaw, _ = s.pose()
                priv = env.task.privileged()
                _log.append((x, y, yaw, cl.obstacle_name, cl.obstacle_m, cl.wall_m, priv.get("adversary"),
                             priv.get("standing"), getattr(env.task, "moves", 0)))
                return out

            env.step = step
            try:
                _, res, _ = run_episode(env, expert, seed=seed, record=False)
            finally:
                del env.step
            results.append(res)
            trial_seps = _separations(task, env, log)
            seps += trial_seps
            passed = [r[4] for r in log if (r[3] or "").startswith("basket") or (r[3] == "adversary" and r[7])]
            per_trial.append({
                "seed": seed, "steps_done": res.steps_done, "n_steps": res.n_steps, "collisions": _collisions(res),
                "separations_m": [round(v, 4) for v in trial_seps],
                "min_passed_clearance_m": round(min(passed, default=math.inf), 4),
                "min_wall_clearance_m": round(min(r[5] for r in log), 4),
            })
    finally:
        env.close()
    s = np.array(seps)
    c = COLLIDE_SEP[task]
    margins = {k: getattr(cfg, k) for k in ("basket_margin_m", "basket_wall_margin_m", "pedestrian_margin_m")
               if hasattr(cfg, k)}
    return {
        "task": task,
        "variant": label or (", ".join(f"{k} = {v:g}" for k, v in overrides.items()) or "default"),
        "expert_margins": margins,
        "trials": len(results),
        "seeds": [seeds[0], seeds[-1]],
        "sr": success_rate(results),
        "cr": completion_rate(results),
        "collisions_per_trial": sum(_collisions(r) for r in results) / len(results),
        "passes": int(s.size),
        "collision_separation_m": c,
        "separation_median_m": float(np.median(s)),
        "separation_min_m": float(s.min()),
        "separation_p5_m": float(np.percentile(s, 5)),
        "min_passed_clearance_m": min(t["min_passed_clearance_m"] for t in per_trial),
        "min_wall_clearance_m": min(t["min_wall_clearance_m"] for t in per_trial),
        "per_trial": per_trial,
    }


def _collisions(res) -> int:
    return sum(1 for e in res.events if e.split(":", 2)[1] == "collision")


def _separations(task: str, env, log: list[tuple]) -> list[float]:
    """The lateral separation where the robot passes each obstacle (see the module docstring)."""
    if task == "blindspot":
        p = np.array([r[:2] for r in log])
        out = []
        for b in env.task.baskets:
            d = env.task.dirs[b.seg]
            rel = p - np.array([b.x, b.y])
            i = int(np.argmin(np.abs(rel @ d)))
            out.append(abs(float(rel[i] @ np.array([-d[1], d[0]]))))
        return out
    front = env.session.config.spot.length_m / 2
    best: dict[int, float] = {}
    for x, y, yaw, _, _, _, adv, standing, move in log:
        if not standing:
            continue
        dx, dy = adv[0] - x, adv[1] - y
        u = math.cos(yaw) * dx + math.sin(yaw) * dy
        lat = abs(-math.sin(yaw) * dx + math.cos(yaw) * dy)
        if -front - 0.25 <= u <= front + 0.05:
            best[move] = min(best.get(move, math.inf), lat)
    return list(best.values())


def table(rows: list[dict]) -> str:
    out = [
        "| task | expert | trials | SR % | CR % | collisions / trial | passes | separation median / 5th pct / min (m) "
        "| beyond the collision separation, median / 5th pct / min (m) | min clearance to the passed obstacles (m) "
        "| min wall clearance (m) |",
        "|" + "---|" * 11,
    ]
    for r in rows:
        c = r["collision_separation_m"]
        med, p5, mn = r["separation_median_m"], r["separation_p5_m"], r["separation_min_m"]
        out.append(
            f"| {r['task']} | {r['variant']} | {r['trials']} | {100 * r['sr']:.0f} | {100 * r['cr']:.0f}"
            f" | {r['collisions_per_trial']:.2f} | {r['passes']} | {med:.3f} / {p5:.3f} / {mn:.3f}"
            f" | {med - c:+.3f} / {p5 - c:+.3f} / {mn - c:+.3f} | {r['min_passed_clearance_m']:.3f}"
            f" | {r['min_wall_clearance_m']:.3f} |"
        )
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--task", choices=("blindspot", "pedestrian"), default="blindspot")
    ap.add_argument("--variant", type=parse_variant, action="append", metavar="KEY=V[,KEY=V]|default",
                    help="ExpertConfig overrides of one row (repeat; default: one row, the defaults)")
    ap.add_argument("--legacy", metavar="LABEL", default=None,
                    help="one row of an expert without the margin fields (its built-in values), labelled LABEL")
    ap.add_argument("--seed", type=int, default=10000, help="first seed (default 10000)")
    ap.add_argument("--trials", type=int, default=20, help="trials per row: seeds seed .. seed + trials - 1 (default 20)")
    ap.add_argument("--out", type=Path, default=None,
                    help="output path without suffix (default: TASK next to this script); writes .md and .json")
    a = ap.parse_args(argv)
    seeds = list(range(a.seed, a.seed + a.trials))
    variants = [({}, a.legacy)] if a.legacy else [(v, None) for v in (a.variant or [{}])]
    rows = []
    for overrides, label in variants:
        t0 = time.time()
        rows.append(run_trials(a.task, overrides, seeds, label))
        print(f"{a.task} {rows[-1]['variant']}: {time.time() - t0:.0f} s", flush=True)
    stem = a.out or HERE / a.task
    md = table(rows)
    root = str(HERE.parents[2]) + "/"  # the command as run from the repository root, on any machine
    args = [x.replace(root, "") for x in (sys.argv[1:] if argv is None else argv)]
    cmd = shlex.join(["lab/results/expert-margin/measure.py", *args])
    stem.with_suffix(".md").write_text(
        f"Expert (no learner, no noise), {a.task}, seeds {seeds[0]}-{seeds[-1]}: `{cmd}`\n\n" + md)
    stem.with_suffix(".json").write_text(json.dumps(rows, indent=1) + "\n")
    print(md)


if __name__ == "__main__":
    main()
