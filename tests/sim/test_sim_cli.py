"""The sim CLI: registration contract and the expert command's JSON."""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import sim.cli


def test_register_returns_the_sim_subparsers():
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    sim_sub = sim.cli.register(sub)
    extra = sim_sub.add_parser("spot-emulator")
    extra.set_defaults(func=lambda a: 0)
    args = parser.parse_args(["sim", "spot-emulator"])
    assert args.func(args) == 0


def test_expert_json_and_user_errors():
    root = Path(__file__).parents[2]
    r = subprocess.run(
        [sys.executable, "-m", "stack.cli", "sim", "expert", "--task", "elevator", "--trials", "1", "--json"],
        capture_output=True,
        text=True,
        cwd=root,
        timeout=500,  # a hang guard (a loaded machine is slow), not a claim
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out == {"task": "elevator", "trials": 1, "sr": 1.0, "cr": 1.0}
    r = subprocess.run(
        [sys.executable, "-m", "stack.cli", "sim", "expert", "--task", "nope"],
        capture_output=True,
        text=True,
        cwd=root,
        timeout=500,
    )
    assert r.returncode == 2 and "valid tasks: pedestrian" in r.stderr


def test_task_help_lists_every_registered_task():
    from sim.tasks import task_names

    listed = {t.strip() for t in sim.cli.TASK_HELP.split(":", 1)[1].split(",")}
    assert listed == set(task_names())
