"""`--split`: each node group of `decision-nav run` in its own process
(`python -m stack.runtime.split --node NAME`).

The launcher (`stack.runtime.launch.run`) is the bus hub and the recorder; `stack.runtime.groups.GroupProcesses`
starts one process per group of `stack.runtime.runconfig.GROUPS` and restarts the ones that die, with backoff
(`RestartPolicy`); `stop_groups` stops them (the robot group first). This module is the child side (`run_group`,
`main`): it imports the launcher's `build` and `start_nodes`, and nothing imports it back.

A child's command line passes every value as `--opt=value` (`stack.runtime.groups.child_argv`), so that a value
starting with '-' (a negative pose, a start `x,y` west of the origin) is never read as an option. On an
authenticated bus the child gets the credentials file (`--credentials=PATH`) and logs in as its group's role
(`stack.runtime.runconfig.GROUP_ROLES`) as a zenoh client of the launcher; else `--no-bus-auth`. A child's
stderr goes through the launcher: its last line is the reason logged when it exits, once per reason
(not once per restart); while a group keeps failing its output is held back until it runs healthy.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys

from core.argtypes import NavArgumentParser, port
from core.errors import UserError
from stack.runtime.behaviors import BehaviorConfig
from stack.runtime.bus import Bus, BusConfig, free_endpoint
from stack.runtime.launch import build, close_nodes, sigint_event, start_nodes
from stack.runtime.runconfig import GROUP_ROLES, GROUPS, ROBOTS, RunConfig

log = logging.getLogger(__name__)


def run_group(cfg: RunConfig, group: str) -> int:
    """One node group in this process (the child side of `--split`), until SIGINT or until the launcher
    that started it is gone (a killed launcher leaves no orphans driving the robot)."""
    nodes = GROUPS[group]
    parent = os.getppid()
    with sigint_event() as stop, Bus.open(cfg.bus, cfg.name, group) as bus:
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


def parser() -> argparse.ArgumentParser:
    """The command line of a `--split` child process (what `child_argv` writes)."""
    p = NavArgumentParser(prog="python -m stack.runtime.split", description="one node group of a split stack")
    p.add_argument("--node", required=True, choices=sorted(GROUPS))
    p.add_argument("--robot", default="sim", choices=ROBOTS)
    p.add_argument("--name", default="spot")
    p.add_argument("--connect", required=True)
    p.add_argument("--map")
    p.add_argument("--start")
    p.add_argument("--hostname")
    p.add_argument("--spot-port", type=port)
    p.add_argument("--spot-ca")
    p.add_argument("--checkpoint")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rate-hz", type=float, default=15.0, help="the control rate: camera frames, controller steps")
    p.add_argument("--take-lease", action="store_true")
    p.add_argument("--reclaim-lease", action="store_true",
                   help="take the body lease from this program's crashed predecessor only (a restarted robot group)")
    p.add_argument("--init-pose", help="x,y,yaw,level the localizer, or the sim world's robot, starts from (a restart)")
    p.add_argument("--estop", help="start with the supervisor's e-stop latched, for this reason (a restart)")
    p.add_argument("--paused", action="store_true", help="start with the supervisor paused (a restart)")
    p.add_argument("--behaviors", help="the controller's behaviours as JSON (BehaviorConfig.to_dict)")
    p.add_argument("--components",
                   help="the components' configs as JSON (stack.runtime.config.ComponentConfigs.to_dict)")
    auth = p.add_mutually_exclusive_group()
    auth.add_argument("--credentials", help="bus credentials file: log in as the group's role (a client of --connect)")
    auth.add_argument("--no-bus-auth", action="store_true", help="unauthenticated bus (a listening peer)")
    return p


def child_bus(a: argparse.Namespace) -> BusConfig:
    """A child's session: a client of the launcher logged in as its group's role, or (`--no-bus-auth`, or
    neither option: an old command line) an unauthenticated peer that listens on a free loopback port."""
    if a.credentials:
        from stack.runtime.busauth import BusAuth
        from stack.runtime.credentials import CredentialsError, load_credentials

        creds, role = load_credentials(a.credentials), GROUP_ROLES[a.node]
        user = creds.user_for(role)
        if user is None:
            raise CredentialsError(f"bus credentials {creds.path} have no {role} login for the {a.node} group")
        return BusConfig(mode="client", connect=(a.connect,), auth=BusAuth(creds, user))
    return BusConfig(listen=(free_endpoint(),), connect=(a.connect,))


def _components(text: str | None):
    """The `--components` JSON as `stack.runtime.config.ComponentConfigs` (None: not given, the defaults)."""
    if text is None:
        return None
    from core.config import ConfigError, from_dict
    from stack.runtime.config import ComponentConfigs

    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise ConfigError(f"--components is not JSON: {err}") from None
    return from_dict(ComponentConfigs, data, "--components")


def main(argv: list[str] | None = None) -> int:
    """Entry of a `--split` child process."""
    a = parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format=f"%(levelname)s {a.node} %(name)s: %(message)s")
    try:
        bus = child_bus(a)
    except UserError as err:
        print(f"decision-nav ({a.node}): error: {err}", file=sys.stderr)
        return 2
    try:
        components = _components(a.components)
    except UserError as err:
        print(f"decision-nav ({a.node}): error: {err}", file=sys.stderr)
        return 2
    cfg = RunConfig(robot=a.robot, components=components, name=a.name, map_path=a.map, start=a.start, bus=bus, hostname=a.hostname,
                    spot_port=a.spot_port, spot_ca=a.spot_ca, checkpoint=a.checkpoint, seed=a.seed, rate_hz=a.rate_hz,
                    take_lease=a.take_lease, reclaim_lease=a.reclaim_lease, estop=a.estop, paused=a.paused,
                    init_pose=tuple(float(v) for v in a.init_pose.split(",")) if a.init_pose else None,
                    behaviors=BehaviorConfig.from_dict(json.loads(a.behaviors)) if a.behaviors else BehaviorConfig())
    from supervisor.errors import SupervisorError

    try:
        return run_group(cfg, a.node)
    except (UserError, SupervisorError) as err:  # one line: the launcher logs it as the reason
        print(f"decision-nav ({a.node}): error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
