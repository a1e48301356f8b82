"""What an elevator learner sees and does on its way to the door, beside the expert from the same start.

    python lab/results/elevator-entrance/frames.py CHECKPOINT [SEED ...] [--out DIR]
        (default seeds: 10007 10014 10016, which fail in every recent elevator run, and 10000 10001 10002)

Per seed, two drives of the same world (the rung's expert, configs/ladder.yaml's elevator `expert`):
- closed loop: the learner drives; at every policy step the expert's label for that state is taken too;
- open loop: the expert drives, and the learner is stepped on the expert's frames (its commands unused).
Prints, where the robot first crosses x = 2.6, 2.0 and 1.75 m toward the door (axis y = 0), its offset y,
heading off the door's (+ turns toward -y) and the learner's and the label's yaw rates (+ turns toward
-y: toward the axis from y > 0); and per drive over x in [1.75, 2.6]: the share of policy steps whose
learner yaw rate steers to the other side of the label's by more than 0.1 rad/s, and their mean
difference; over all seeds, the least-squares slope of the learner's yaw rate on the label's (1: it
follows the labels; 0: it ignores them) per drive. Draws DIR/frames.png: the learner's 64 x 64 input frames at the three crossings, closed
loop then open loop, a row per seed (the first six).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[3]
CROSSINGS = (2.6, 2.0, 1.75)
ENV_HZ = 15.0


def heading_off(yaw: float) -> float:
    return math.degrees(math.remainder(yaw - math.pi, 2 * math.pi))


def drive(policy, expert_cfg, seed: int, learner_drives: bool) -> dict:
    """One drive to x < 1.75 m (or the episode's end): crossings and the paired yaw rates."""
    from controller.preprocess import resize_uint8
    from sim import make_env, make_expert

    env = make_env("elevator", seed=seed)
    try:
        obs, info = env.reset(seed=seed)
        expert = make_expert(env, expert_cfg)
        expert.reset()
        policy.reset()
        every = max(1, round(ENV_HZ / float(policy.step_hz)))
        t, action, cmd_yaw = 0, np.zeros(2), 0.0
        crossings: dict[float, dict] = {}
        pairs = []  # (x, learner yaw, label yaw) at each policy step in the window
        while True:
            x, y, yaw, level = info["pose"][:4]
            label = np.asarray(expert.act(env), float)
            if t % every == 0:
                cmd = policy.step(obs["rgb"], int(obs["mode"]))
                cmd_yaw = float(cmd.yaw_rate)
                if learner_drives:
                    action = np.array([cmd.velocity, cmd.yaw_rate], float)
                if level == 1.0 and CROSSINGS[-1] <= x <= CROSSINGS[0]:
                    pairs.append((x, cmd_yaw, float(label[1])))
            if not learner_drives:
                action = label
            for cx in CROSSINGS:
                if cx not in crossings and level == 1.0 and x <= cx:
                    crossings[cx] = {"y": y, "hdg": heading_off(yaw), "learner": cmd_yaw, "label": float(label[1]),
                                     "door": float(env.task.privileged()["door"]), "t": float(info["time_s"]),
                                     "frame": resize_uint8(obs["rgb"][None], 64)[0]}
            if level == 1.0 and x < CROSSINGS[-1] - 0.05:
                break
            obs, _, term, trunc, info = env.step(action)
            t += 1
            if term or trunc:
                break
        events = [e for e in info.get("events", []) if "fail" in e]
        return {"crossings": crossings, "pairs": np.array(pairs).reshape(-1, 3), "events": events}
    finally:
        env.close()


def slope(learner: np.ndarray, label: np.ndarray) -> float:
    """The least-squares gain of the learner's yaw rate on the label's (through the origin)."""
    return float(learner @ label / max(1e-9, label @ label))


def summary(pairs: np.ndarray) -> str:
    if not len(pairs):
        return "no policy steps in the window"
    d = pairs[:, 1] - pairs[:, 2]
    other_side = np.mean((np.abs(d) > 0.1) & (np.sign(pairs[:, 1]) != np.sign(pairs[:, 2])))
    return f"{len(pairs)} steps, other side of the label {100 * other_side:.0f} %, mean learner - label {d.mean():+.2f} rad/s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("seeds", type=int, nargs="*", default=[10007, 10014, 10016, 10000, 10001, 10002])
    ap.add_argument("--out", type=Path, default=Path(__file__).parent)
    args = ap.parse_args()

    import torch

    from controller import Policy
    from sim.expert import expert_config

    torch.set_num_threads(1)
    rung = yaml.safe_load((ROOT / "configs" / "ladder.yaml").read_text())["rungs"]["elevator"]
    cfg = expert_config(rung.get("expert") or {})
    policy = Policy.load(args.checkpoint)
    print(f"{args.checkpoint}, expert {rung.get('expert')}")
    rows = []
    for seed in args.seeds:
        for name, learner in (("closed loop", True), ("open loop ", False)):
            r = drive(policy, cfg, seed, learner)
            cells = []
            for cx in CROSSINGS:
                c = r["crossings"].get(cx)
                cells.append(f"@{cx:.2f} -" if c is None else
                             f"@{cx:.2f} {c['t']:4.1f} s door {c['door']:.1f} y {c['y']:+.2f} hdg {c['hdg']:+3.0f} "
                             f"yaw {c['learner']:+.2f}/{c['label']:+.2f}")
            print(f"{seed} {name} " + " | ".join(cells))
            print(f"      {summary(r['pairs'])}{'; ' + ', '.join(r['events']) if r['events'] else ''}")
            rows.append((seed, name.strip(), r))
    for name in ("closed loop", "open loop"):
        p = np.concatenate([r["pairs"] for _, n, r in rows if n == name])
        print(f"{name}, {len(p)} policy steps in x in [1.75, 2.6]: learner yaw rate = {slope(p[:, 1], p[:, 2]):.2f} x the label's, "
              f"label |yaw| mean {np.abs(p[:, 2]).mean():.2f}, learner {np.abs(p[:, 1]).mean():.2f} rad/s")
    draw(rows[:12], args.out / "frames.png")


def draw(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seeds = sorted({s for s, _, _ in rows}, key=[s for s, _, _ in rows].index)
    fig, axes = plt.subplots(len(seeds), 6, figsize=(12, 2.2 * len(seeds)), squeeze=False)
    for i, seed in enumerate(seeds):
        for j, (_, name, r) in enumerate([row for row in rows if row[0] == seed]):
            for k, cx in enumerate(CROSSINGS):
                ax = axes[i, 3 * j + k]
                ax.axis("off")
                c = r["crossings"].get(cx)
                if c is None:
                    continue
                ax.imshow(c["frame"])
                ax.set_title(f"{seed} {name[:6]} x {cx}\ny {c['y']:+.2f} yaw {c['learner']:+.2f}/{c['label']:+.2f}",
                             fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
