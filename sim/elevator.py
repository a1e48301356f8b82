"""An elevator car: sliding doors and a cabin that rides between the levels it serves."""

from __future__ import annotations

from shapely.geometry import LineString

from sim.world import ElevatorDesc


class ElevatorCar:
    """The moving state of one elevator. `update(dt)` animates doors and cabin toward their targets.

    door: 0 closed .. 1 open. The cabin only moves with the doors closed; it opens nothing by itself
    (a task or `AutoElevator` decides when to open, close and ride).
    """

    def __init__(self, desc: ElevatorDesc, level: float, door_time_s: float = 1.5, speed_mps: float = 1.0) -> None:
        self.desc = desc
        self.level = float(level)  # the level the cabin is at (or left last)
        self.target_level = float(level)
        self.z_offset = 0.0  # metres above the floor of `level` while riding
        self.door = 0.0
        self.door_target = 0.0
        self.door_time_s = door_time_s
        self.speed_mps = speed_mps
        self.moving = False

    def open(self) -> None:
        self.door_target = 1.0

    def close(self) -> None:
        self.door_target = 0.0

    def go_to(self, level: float) -> None:
        """Ride to `level` (after the doors have closed)."""
        if level not in self.desc.levels:
            raise ValueError(f"elevator {self.desc.name} does not serve level {level}; serves {self.desc.levels}")
        self.target_level = float(level)
        self.close()

    @property
    def at_level(self) -> bool:
        return not self.moving and self.z_offset == 0.0

    def update(self, dt: float, level_z) -> bool:
        """Advance by dt; returns True when the cabin arrived at its target level during this update."""
        step = dt / self.door_time_s
        if self.door < self.door_target:
            self.door = min(self.door_target, self.door + step)
        elif self.door > self.door_target:
            self.door = max(self.door_target, self.door - step)
        if self.target_level != self.level and self.door == 0.0:
            self.moving = True
            z_target = level_z(self.target_level) - level_z(self.level)
            direction = 1.0 if z_target > self.z_offset else -1.0
            self.z_offset += direction * self.speed_mps * dt
            if (z_target - self.z_offset) * direction <= 0:
                self.level = self.target_level
                self.z_offset = 0.0
                self.moving = False
                return True
        return False

    def z(self, level_z) -> float:
        return level_z(self.level) + self.z_offset

    def panel_spans(self) -> list[tuple[float, float]]:
        """Cabin-local v ranges of the two panels (they slide into the front wall when opening)."""
        w = self.desc.door_width_m / 2
        f = self.door
        return [(f * w, w + f * w), (-w - f * w, -f * w)]

    def barriers(self) -> list[LineString]:
        """The parts of the doorway the panels block (world LineStrings), empty when fully open."""
        if self.door >= 1.0:
            return []
        w = self.desc.door_width_m / 2
        u = self.desc.door_line_u()
        out = []
        for v0, v1 in self.panel_spans():
            a, b = max(v0, -w - 0.05), min(v1, w + 0.05)
            if b > a:
                out.append(LineString([self.desc.to_world(u, a), self.desc.to_world(u, b)]))
        return out
