"""`--split`: each node group of `decision-nav run` in its own process (`python -m stack.split --node NAME`).

The launcher (`stack.launch.run`) is the bus hub and the recorder; `spawn_groups` starts one process
per group of `stack.launch.GROUPS`, `stop_groups` stops them (the robot group first), and
`run_group` is the child side.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import signal
import subprocess
import sys

from stack.behaviors import BehaviorConfig
from stack.bus import Bus, BusConfig, free_endpoint
from stack.cli import NavArgumentParser
from stack.errors import UserError
from stack.launch import GROUPS, ROBOTS, RunConfig, _hub, _sigint_event, build, close_nodes, start_nodes

log = logging.getLogger(__name__)


def child_argv(cfg: RunConfig, group: str, hub: str, init_pose=None) -> list[str]:
    """The command line of one group's process (`init_pose`: where a restarted localizer starts)."""
    argv = [sys.executable, "-m", "stack.split", "--node", group, "--robot", cfg.robot, "--name", cfg.name,
            "--connect", hub, "--seed", str(cfg.seed)]
    for opt, value in (("--map", cfg.map_path), ("--start", cfg.start), ("--hostname", cfg.hostname),
                       ("--checkpoint", cfg.checkpoint), ("--spot-port", cfg.spot_port), ("--spot-ca", cfg.spot_ca)):
        if value:
            argv += [opt, str(value)]
    if init_pose is not None:
        argv += ["--init-pose", ",".join(f"{v:.6f}" for v in init_pose)]
    if cfg.behaviors != BehaviorConfig():
        argv += ["--behaviors", json.dumps(cfg.behaviors.to_dict())]
    return argv


def spawn_groups(cfg: RunConfig) -> dict[str, subprocess.Popen]:
    """One process per node group, connected to the launcher's endpoint."""
    return {g: subprocess.Popen(child_argv(cfg, g, _hub(cfg))) for g in GROUPS}


def stop_groups(procs: dict[str, subprocess.Popen]) -> None:
    """SIGINT to the robot group first (it stops the robot), then to the others; kill after 5 s."""
    for name in ("robot", *[g for g in procs if g != "robot"]):
        p = procs.get(name)
        if p is not None and p.poll() is None:
            p.send_signal(signal.SIGINT)
            if name == "robot":
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(5.0)
    for p in procs.values():
        try:
            p.wait(5.0)
        except subprocess.TimeoutExpired:
            p.kill()


def run_group(cfg: RunConfig, group: str) -> int:
    """One node group in this process (the child side of `--split`), until SIGINT or until the launcher
    that started it is gone (a killed launcher leaves no orphans driving the robot)."""
    nodes = GROUPS[group]
    parent = os.getppid()
    with _sigint_event() as stop, Bus.open(cfg.bus, cfg.name, group) as bus:
        comps = build(cfg, nodes)
        started = start_nodes(bus, comps, nodes, cfg)
        try:
            while not stop.is_set():
                if os.getppid() != parent:
                    log.warning("%s: the launcher is gone; shutting down", group)
                    break
                stop.wait(0.2)
        finally:
            close_nodes(started)
            comps.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry of a `--split` child process."""
    p = NavArgumentParser(prog="python -m stack.split", description="one node group of a split stack")
    p.add_argument("--node", required=True, choices=sorted(GROUPS))
    p.add_argument("--robot", default="sim", choices=ROBOTS)
    p.add_argument("--name", default="spot")
    p.add_argument("--connect", required=True)
    p.add_argument("--map")
    p.add_argument("--start")
    p.add_argument("--hostname")
    p.add_argument("--spot-port", type=int)
    p.add_argument("--spot-ca")
    p.add_argument("--checkpoint")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--init-pose", help="x,y,yaw,level the localizer starts from (a restarted localization)")
    p.add_argument("--behaviors", help="the controller's behaviours as JSON (BehaviorConfig.to_dict)")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format=f"%(levelname)s {a.node} %(name)s: %(message)s")
    bus = BusConfig(listen=(free_endpoint(),), connect=(a.connect,))
    cfg = RunConfig(robot=a.robot, name=a.name, map_path=a.map, start=a.start, bus=bus, hostname=a.hostname,
                    spot_port=a.spot_port, spot_ca=a.spot_ca, checkpoint=a.checkpoint, seed=a.seed,
                    init_pose=tuple(float(v) for v in a.init_pose.split(",")) if a.init_pose else None,
                    behaviors=BehaviorConfig.from_dict(json.loads(a.behaviors)) if a.behaviors else BehaviorConfig())
    try:
        return run_group(cfg, a.node)
    except UserError as err:
        print(f"decision-nav ({a.node}): error: {err}", file=sys.stderr)
        return 2




if __name__ == "__main__":
    sys.exit(main())
