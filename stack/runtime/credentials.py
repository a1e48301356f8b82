"""The bus credentials file: one `user:password` line per identity, readable by its owner only.

The file is zenoh's user/password dictionary as it is (`transport/auth/usrpwd/dictionary_file`:
one `user:password` a line, nothing else), so the stack's listening session hands it to zenoh
unchanged, and every other session logs in with one of its lines. A user's role is the part of
its name before `@`: `operator`, `operator@station-2` and `operator@lab` are all operators.

| role         | who                                                    |
|--------------|--------------------------------------------------------|
| `robot`      | the robot computer's processes (launcher, robot group, localization, planner, replay) |
| `controller` | the controller node (its own process with `--split`, or another machine) |
| `operator`   | an operator's station: `goto`, `teleop`, `estop --release` |
| `guest`      | anyone (public password `guest`): `status` and stopping, nothing else |

`create_credentials` writes a new file (mode 0600, random passwords, `os.O_EXCL`: never over an
existing file unless asked); `load_credentials` refuses a file that others may read or write.
Stdlib only.
"""

from __future__ import annotations

import os
import re
import secrets
import stat
from dataclasses import dataclass, field
from pathlib import Path

from core.errors import UserError

ROLES = ("robot", "controller", "operator", "guest")
GUEST = ("guest", "guest")
"""The public login: anyone may read the supervisor's state and status, and stop the robot."""
DEFAULT_USERS = ("robot", "controller", "operator")
ENV = "DECISION_NAV_CREDENTIALS"
_USER = re.compile(r"^[A-Za-z0-9_.-]{1,32}(@[A-Za-z0-9_.-]{1,64})?$")


class CredentialsError(UserError):
    """The bus credentials file is missing, unsafe or malformed (the message says how to fix it)."""


def default_path() -> Path:
    """`$DECISION_NAV_CREDENTIALS`, else `~/.config/decision-nav/bus-credentials`."""
    env = os.environ.get(ENV)
    return Path(env) if env else Path.home() / ".config" / "decision-nav" / "bus-credentials"


def role_of(user: str) -> str:
    """The role of a user name (the part before `@`)."""
    return user.split("@", 1)[0]


def check_user(user: str) -> str:
    """`user` if it is a usable name of a known role, else CredentialsError naming it."""
    if not isinstance(user, str) or not _USER.match(user):
        raise CredentialsError(f"bus user name must be ROLE or ROLE@NAME (letters, digits, '_.-'), got {user!r}")
    if role_of(user) not in ROLES:
        raise CredentialsError(f"bus user {user!r} has no known role (the part before '@' must be one of "
                               f"{', '.join(ROLES)})")
    return user


@dataclass(frozen=True)
class Credentials:
    """The users of one credentials file; passwords stay out of `repr`."""

    path: str
    users: tuple[tuple[str, str], ...] = field(repr=False)

    def __post_init__(self) -> None:
        seen = set()
        for user, password in self.users:
            check_user(user)
            if not password or any(c.isspace() for c in password):
                raise CredentialsError(f"bus credentials {self.path}: user {user!r} needs a password without spaces")
            if user in seen:
                raise CredentialsError(f"bus credentials {self.path}: user {user!r} is listed twice")
            seen.add(user)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(u for u, _ in self.users)

    def password(self, user: str) -> str | None:
        return dict(self.users).get(user)

    def user_for(self, role: str) -> str | None:
        """The first user of `role` in the file (None if it has none)."""
        return next((u for u in self.names if role_of(u) == role), None)

    def choose(self, user: str | None, role: str) -> str:
        """The user a session logs in as: `user` if given (it must be in the file), else the first of `role`,
        else the file's first user."""
        if user is not None:
            if self.password(user) is None:
                raise CredentialsError(f"bus user {user!r} is not in {self.path} (it has {', '.join(self.names)})")
            return user
        chosen = self.user_for(role) or (self.names[0] if self.names else None)
        if chosen is None:
            raise CredentialsError(f"bus credentials {self.path} list no user; create them with "
                                   "`decision-nav bus credentials --force`")
        return chosen


def guest_credentials() -> Credentials:
    """The public guest login alone (no file: `--guest`)."""
    return Credentials("<guest>", (GUEST,))


def parse(text: str, path: str = "<text>") -> Credentials:
    """Credentials from the text of a file: `user:password` lines (blank lines allowed), zenoh's format."""
    users = []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        user, sep, password = line.partition(":")
        if not sep:
            raise CredentialsError(f"bus credentials {path} line {n}: expected user:password")
        users.append((user.strip(), password.strip()))
    return Credentials(str(path), tuple(users))


def load_credentials(path: str | Path | None = None) -> Credentials:
    """The credentials at `path` (default `default_path()`); CredentialsError when the file is missing, not
    a regular file, not the caller's, or readable or writable by anyone else."""
    p = Path(path) if path is not None else default_path()
    try:
        st = p.stat()
    except FileNotFoundError:
        raise CredentialsError(f"no bus credentials at {p}: create them with `decision-nav bus credentials"
                               f"{'' if path is None else f' --file {p}'}` (or run without authentication: "
                               "--no-bus-auth)") from None
    except OSError as err:
        raise CredentialsError(f"bus credentials {p}: {err.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise CredentialsError(f"bus credentials {p}: not a regular file")
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise CredentialsError(f"bus credentials {p} belong to another user (uid {st.st_uid}); use your own file")
    if st.st_mode & 0o077:
        raise CredentialsError(f"bus credentials {p} are open to others (mode {stat.S_IMODE(st.st_mode):04o}); "
                               f"run: chmod 600 {p}")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise CredentialsError(f"bus credentials {p}: cannot be read ({err})") from None
    return parse(text, str(p))


def _write_new(path: Path, text: str, force: bool) -> None:
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    flags = os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if force else os.O_EXCL)
    try:
        fd = os.open(path, flags, 0o600)
    except FileExistsError:
        raise CredentialsError(f"bus credentials {path} exist already; keep them, add a user with --add, "
                               "or replace them with --force (every machine then needs the new ones)") from None
    except OSError as err:
        raise CredentialsError(f"bus credentials {path}: {err.strerror}") from None
    try:
        os.fchmod(fd, 0o600)  # an existing file replaced with --force keeps no wider mode
        os.write(fd, text.encode())
    finally:
        os.close(fd)


def _line(user: str, password: str) -> str:
    return f"{user}:{password}\n"


def create_credentials(path: str | Path | None = None, users: tuple[str, ...] = DEFAULT_USERS,
                       guest: bool = True, force: bool = False) -> Credentials:
    """A new credentials file (mode 0600) with a random password for each of `users` (and the public guest
    login unless `guest=False`); refuses to replace an existing file unless `force`."""
    p = Path(path) if path is not None else default_path()
    for u in users:
        check_user(u)
    pairs = [(u, secrets.token_urlsafe(24)) for u in users]
    if guest and GUEST[0] not in users:
        pairs.append(GUEST)
    _write_new(p, "".join(_line(u, pw) for u, pw in pairs), force)
    return load_credentials(p)


def add_user(path: str | Path | None, user: str) -> Credentials:
    """Append `user` with a random password to an existing file (checked as `load_credentials` does)."""
    creds = load_credentials(path)
    check_user(user)
    if creds.password(user) is not None:
        raise CredentialsError(f"bus user {user!r} is already in {creds.path}")
    with open(creds.path, "a", encoding="utf-8") as f:
        f.write(_line(user, secrets.token_urlsafe(24)))
    return load_credentials(creds.path)


def export_user(creds: Credentials, user: str, path: str | Path, force: bool = False) -> Path:
    """Write a file (mode 0600) holding `user`'s line alone: what another machine needs to log in as `user`."""
    password = creds.password(user)
    if password is None:
        raise CredentialsError(f"bus user {user!r} is not in {creds.path} (it has {', '.join(creds.names)})")
    p = Path(path)
    _write_new(p, _line(user, password), force)
    return p
