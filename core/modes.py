"""The four intentions (modes) shared by the planner, the controller and the simulator.

On the ground floor (`core`): it imports nothing of ours, so every layer may use it.
"""

from __future__ import annotations

from enum import IntEnum


class Mode(IntEnum):
    """An intention emitted by the planner and consumed by the controller.

    The integer value is the index of the mode's memory cell in the controller and
    its code on the wire; `label` is the name users see (`go-forward`, ...).
    """

    GO_FORWARD = 0
    TURN_LEFT = 1
    TURN_RIGHT = 2
    TAKE_ELEVATOR = 3

    @property
    def label(self) -> str:
        """The user-facing name, e.g. `turn-left`."""
        return self.name.lower().replace("_", "-")

    @classmethod
    def parse(cls, value: str | int | Mode) -> Mode:
        """A mode from its label (`turn-left`), enum name (`TURN_LEFT`) or integer code.

        Raises ValueError naming the valid labels when the value is unknown.
        """
        if isinstance(value, Mode):
            return value
        if isinstance(value, int) and not isinstance(value, bool):
            try:
                return cls(value)
            except ValueError:
                pass
        elif isinstance(value, str):
            key = value.strip().lower().replace("_", "-")
            for mode in cls:
                if mode.label == key:
                    return mode
        valid = ", ".join(f"{m.label} ({m.value})" for m in cls)
        raise ValueError(f"unknown mode {value!r}; valid modes: {valid}")


MODE_LABELS: tuple[str, ...] = tuple(m.label for m in Mode)
NUM_MODES: int = len(Mode)
