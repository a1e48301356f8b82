"""Who may command the robot: the stack's access policy, and the refusals it counts (pure, no bus).

`AccessPolicy` maps each command source to the roles that may publish it (`cmd/controller`: the
controller; `cmd/teleop`: an operator), and each request to the roles that may make it (goals and
cancels: an operator or the robot computer itself; releasing the e-stop and resuming: an operator).
Stopping (`estop`, `pause`) is open to every sender, signed or not. A `Sender` of None means the bus
runs without authentication (`--no-bus-auth`): nothing is checked.

`Refusals` counts what was refused by kind (`cmd/controller from guest`), logs the first of each
kind and the repeats in a summary (`WarningCounter`), and gives the counters published in the
supervisor's state and the planner's `status` (`refused:<kind>`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from core.config import ConfigError
from core.errors import UserError
from stack.runtime.busauth import Sender
from stack.runtime.credentials import ROLES
from stack.runtime.warncount import WarningCounter

log = logging.getLogger(__name__)
STOPS = frozenset({"estop", "pause"})
REFUSED = "refused:"
_MAX_KINDS = 32


class AccessRefusedError(UserError):
    """A command or request from a sender its role does not allow (the message says who and what)."""


def _roles(name: str, value) -> tuple[str, ...]:
    if isinstance(value, str) or not all(r in ROLES for r in value):
        raise ConfigError(f"AccessPolicy.{name} = {value!r}: expected a tuple of roles among {', '.join(ROLES)}")
    return tuple(value)


@dataclass(frozen=True)
class AccessPolicy:
    """Roles allowed per command source and per request (`goal`, and the operator's supervisor actions)."""

    sources: tuple[tuple[str, tuple[str, ...]], ...] = (("controller", ("controller",)), ("teleop", ("operator",)))
    goal: tuple[str, ...] = ("operator", "robot")
    supervisor: tuple[str, ...] = ("operator",)
    """Roles that may `release` the e-stop and `resume` (stopping is open to all)."""
    _by_source: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by = {}
        for source, roles in self.sources:
            by[str(source)] = _roles(f"sources[{source!r}]", roles)
        object.__setattr__(self, "_by_source", by)
        object.__setattr__(self, "goal", _roles("goal", self.goal))
        object.__setattr__(self, "supervisor", _roles("supervisor", self.supervisor))

    @staticmethod
    def _why(what: str, roles: tuple[str, ...], sender: Sender) -> str | None:
        if sender.user is not None and sender.role in roles:
            return None
        need = " or ".join(f"the {r}" for r in roles) if roles else "nobody"
        return f"refused {what} {sender.describe()}: only {need} may"

    def command(self, source: str, sender: Sender | None) -> str | None:
        """None if `sender` may publish commands of `source`, else the refusal."""
        if sender is None:
            return None
        return self._why(f"a command on cmd/{source}", self._by_source.get(source, ()), sender)

    def goal_request(self, sender: Sender | None) -> str | None:
        return None if sender is None else self._why("a goal", self.goal, sender)

    def supervisor_action(self, action: str, sender: Sender | None) -> str | None:
        if sender is None or action in STOPS:
            return None
        what = "releasing the e-stop" if action == "release" else f"{action!r}"
        return self._why(what, self.supervisor, sender)


class Refusals(WarningCounter):
    """Refused commands and requests by kind (`<what> from <sender>`); `counters()` for the state."""

    def __init__(self, name: str, every_s: float = 10.0) -> None:
        super().__init__(log, f"{name}: refused", "command or request", every_s=every_s)

    def refuse(self, what: str, sender: Sender | None, why: str) -> None:
        kind = f"{what} from {sender.label if sender is not None else '?'}"[:80]
        if kind not in self.counts and len(self.counts) >= _MAX_KINDS:
            kind = "other"
        self.count(kind, why)

    def counters(self) -> dict[str, int]:
        return {f"{REFUSED}{k}": n for k, n in self.snapshot().items()}


def refused_counters(counters: dict) -> dict[str, int]:
    """The `refused:` entries of a state's counters, without the prefix."""
    return {k[len(REFUSED):]: int(v) for k, v in (counters or {}).items() if str(k).startswith(REFUSED)}


__all__ = ["AccessPolicy", "AccessRefusedError", "Refusals", "refused_counters"]
