"""`decision-nav bus ...` (the credentials file) and the login options every bus command shares.

    decision-nav bus credentials [--file F] [--force] [--no-guest]   # new file, mode 0600
    decision-nav bus add-user operator@station-2 [--file F]           # one more login
    decision-nav bus export operator@station-2 --out F [--file F]     # that login alone, for its machine
    decision-nav bus acl [--file F]                                   # the hub's zenoh access control

`run`, `goto`, `status`, `teleop`, `estop` and `replay` log in from the credentials file by default
(`--credentials`, `--user`); `--guest` logs in as the public guest (no file needed: status and
stopping only), `--no-bus-auth` runs the bus without any authentication.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from stack.runtime.credentials import (
    DEFAULT_USERS,
    ENV,
    add_user,
    create_credentials,
    export_user,
    guest_credentials,
    load_credentials,
)


def add_auth_args(p: argparse.ArgumentParser, *, server: bool = False) -> None:
    """The login options of a bus command (`server`: `decision-nav run`, the hub; no `--guest`)."""
    g = p.add_argument_group("bus authentication (docs/stack.md, Security)")
    g.add_argument("--credentials", metavar="FILE",
                   help=f"bus credentials file (default ${ENV}, else ~/.config/decision-nav/bus-credentials; "
                        "create it with `decision-nav bus credentials`)")
    g.add_argument("--user", metavar="NAME", help="log in as this user of the file (default: the command's role)")
    if not server:
        g.add_argument("--guest", action="store_true",
                       help="log in as the public guest (no credentials needed): status and e-stop only")
    g.add_argument("--no-bus-auth", action="store_true",
                   help="no logins, access control or signed commands (a trusted network only: anyone on the "
                        "bus may then command the robot)")


def auth_from_args(args: argparse.Namespace, role: str, *, serve: bool = False):
    """The `BusAuth` the options ask for (None with `--no-bus-auth`); `role` picks the default user."""
    from stack.runtime.busauth import BusAuth

    if getattr(args, "no_bus_auth", False):
        return None
    if getattr(args, "guest", False):
        return BusAuth(guest_credentials(), "guest")
    creds = load_credentials(getattr(args, "credentials", None))
    return BusAuth(creds, creds.choose(getattr(args, "user", None), role), serve=serve)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `decision-nav bus ...`."""
    p = sub.add_parser("bus", help="bus credentials (logins of the stack's processes and stations) and access control",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    s = p.add_subparsers(dest="bus_command", metavar="CMD")
    s.required = True
    c = s.add_parser("credentials", help="create the credentials file (random passwords, mode 0600)")
    c.add_argument("--force", action="store_true", help="replace an existing file (every machine needs the new one)")
    c.add_argument("--no-guest", action="store_true", help="no public guest login (then only logins may stop the robot)")
    c.set_defaults(func=_credentials)
    a = s.add_parser("add-user", help="add a login (ROLE or ROLE@MACHINE, e.g. operator@station-2)")
    a.add_argument("new_user", metavar="USER")
    a.set_defaults(func=_add_user)
    e = s.add_parser("export", help="write one login alone to a file (mode 0600) for the machine that uses it")
    e.add_argument("export_user", metavar="USER")
    e.add_argument("--out", required=True, metavar="FILE", help="the file to write (copy it to that machine)")
    e.add_argument("--force", action="store_true", help="replace an existing --out file")
    e.set_defaults(func=_export)
    acl = s.add_parser("acl", help="print the hub's zenoh access-control block for the file's users (JSON)")
    acl.set_defaults(func=_acl)
    for q in (c, a, e, acl):
        q.add_argument("--file", metavar="FILE", help=f"credentials file (default ${ENV}, else "
                                                      "~/.config/decision-nav/bus-credentials)")


def _credentials(args: argparse.Namespace) -> int:
    creds = create_credentials(args.file, DEFAULT_USERS, guest=not args.no_guest, force=args.force)
    print(f"wrote bus credentials for {', '.join(creds.names)} to {creds.path} (mode 0600)")
    return 0


def _add_user(args: argparse.Namespace) -> int:
    creds = add_user(args.file, args.new_user)
    print(f"added {args.new_user} to {creds.path}; `decision-nav bus export {args.new_user} --out FILE` writes its "
          "login for its machine; restart the stack so that its hub accepts it")
    return 0


def _export(args: argparse.Namespace) -> int:
    out = export_user(load_credentials(args.file), args.export_user, Path(args.out), force=args.force)
    print(f"wrote the login of {args.export_user} to {out} (mode 0600); copy it to that machine and pass "
          f"--credentials FILE (or set ${ENV})")
    return 0


def _acl(args: argparse.Namespace) -> int:
    from stack.runtime.busauth import bus_acl

    print(json.dumps({"access_control": bus_acl(load_credentials(args.file))}, indent=2))
    return 0
