"""Which OSM ways a walking robot may use: `WalkProfile` and the named profiles in `WALK_PROFILES`.

The default profile (`spot`) keeps a legged robot off carriageways it would share with cars:

- paths (walkable unless closed to pedestrians): footway (separately mapped sidewalks and crossings
  are `highway=footway` + `footway=sidewalk|crossing`), pedestrian, path, corridor, steps (become
  `kind="stairs"` edges that `avoid_stairs` routes skip), elevator, platform, living_street (pedestrian
  priority by law), service and track (driveways, campus and parking lanes, farm tracks: slow or no
  traffic; on campus maps they are often the only link between buildings).
- foot-only: cycleway and bridleway only with `foot=yes|designated|permissive`.
- roads (carriageways): residential, unclassified, road, tertiary, secondary, primary, trunk and their
  links only with a sidewalk (`sidewalk=both|left|right|yes` or `sidewalk:both|left|right=yes`;
  `sidewalk=separate` means the sidewalk is its own footway, so the road is not walked) or with
  `foot=yes|designated|permissive`, or always when `allow_roads=True`.
- never: `foot=no|private|use_sidepath`, and `access=no|private` without foot access; motorways and
  any highway value in no list.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from core.config import ConfigError

PATHS: tuple[str, ...] = (
    "footway", "pedestrian", "path", "steps", "corridor", "elevator", "platform", "living_street", "service",
    "track",
)  # fmt: skip
FOOT_ONLY: tuple[str, ...] = ("cycleway", "bridleway")
MINOR_ROADS: tuple[str, ...] = ("residential", "unclassified", "road")
MAIN_ROADS: tuple[str, ...] = (
    "tertiary", "tertiary_link", "secondary", "secondary_link", "primary", "primary_link", "trunk", "trunk_link",
)  # fmt: skip
ROADS: tuple[str, ...] = MINOR_ROADS + MAIN_ROADS

FOOT_ALLOWED = ("yes", "designated", "permissive")
FOOT_BANNED = ("no", "private", "use_sidepath")
CLOSED_ACCESS = ("no", "private")
SIDEWALK_SIDES = ("both", "left", "right", "yes")


def has_sidewalk(tags: Mapping[str, str]) -> bool:
    """True when the way's tags say it has a sidewalk on it (not a separately mapped one)."""
    if tags.get("sidewalk") in SIDEWALK_SIDES:
        return True
    return any(tags.get(f"sidewalk:{side}") == "yes" for side in ("both", "left", "right"))


def foot_allowed(tags: Mapping[str, str]) -> bool:
    """True for `foot=yes|designated|permissive`."""
    return tags.get("foot") in FOOT_ALLOWED


@dataclass(frozen=True)
class WalkProfile:
    """The `highway` values a walking robot may use, and on which conditions (see the module doc).

    paths: walkable unless closed to pedestrians. foot_only: walkable with foot access tags only.
    roads: carriageways, walkable with a sidewalk or foot access tag, or with allow_roads.
    allow_roads: walk on carriageways without sidewalk or foot tags too (the user asked for it).
    """

    paths: tuple[str, ...] = PATHS
    foot_only: tuple[str, ...] = FOOT_ONLY
    roads: tuple[str, ...] = ROADS
    allow_roads: bool = False

    def __post_init__(self) -> None:
        seen: dict[str, str] = {}
        for name in ("paths", "foot_only", "roads"):
            value = getattr(self, name)
            if not isinstance(value, (tuple, list)) or not all(isinstance(v, str) and v for v in value):
                raise ConfigError(f"WalkProfile.{name} must be a tuple of highway values, got {value!r}")
            object.__setattr__(self, name, tuple(value))
            for hw in value:
                if hw in seen and seen[hw] != name:
                    raise ConfigError(f"WalkProfile: highway {hw!r} is in both {seen[hw]} and {name}")
                seen[hw] = name
        if not seen:
            raise ConfigError("WalkProfile must list at least one highway value in paths, foot_only or roads")
        if not isinstance(self.allow_roads, bool):
            raise ConfigError(f"WalkProfile.allow_roads must be a bool, got {self.allow_roads!r}")

    @property
    def highways(self) -> tuple[str, ...]:
        """Every highway value this profile may accept."""
        return self.paths + self.foot_only + self.roads

    def walkable(self, tags: Mapping[str, str]) -> bool:
        """Whether a way with these tags is walkable under this profile."""
        if tags.get("foot") in FOOT_BANNED:
            return False
        foot = foot_allowed(tags)
        if tags.get("access") in CLOSED_ACCESS and not foot:
            return False
        hw = tags.get("highway")
        if hw in self.paths:
            return True
        if hw in self.foot_only:
            return foot
        if hw in self.roads:
            return self.allow_roads or foot or has_sidewalk(tags)
        return False

    def excluded_road(self, tags: Mapping[str, str]) -> bool:
        """True for a carriageway or foot-only way left out only for lack of sidewalk or foot tags."""
        hw = tags.get("highway")
        if hw not in self.roads and hw not in self.foot_only:
            return False
        closed = tags.get("foot") in FOOT_BANNED or tags.get("access") in CLOSED_ACCESS
        return not closed and not self.walkable(tags)


WALK_PROFILES: dict[str, WalkProfile] = {
    "spot": WalkProfile(),
    "streets": WalkProfile(paths=PATHS + MINOR_ROADS, roads=MAIN_ROADS),
    "roads": WalkProfile(allow_roads=True),
}
"""Named profiles: `spot` (the default, above), `streets` (also residential/unclassified streets
without sidewalk tags; main roads still need one), `roads` (every carriageway, as `allow_roads`)."""


def get_walk_profile(name: str) -> WalkProfile:
    """The named profile; ValueError listing the valid names for an unknown one."""
    try:
        return WALK_PROFILES[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown walk profile {name!r}; valid: {', '.join(sorted(WALK_PROFILES))}") from None
