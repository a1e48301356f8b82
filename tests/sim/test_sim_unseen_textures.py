"""The held-out texture family (`textures: unseen`) is disjoint from the training family."""

import colorsys

import numpy as np

from sim.tasks.base import random_appearance, unseen_appearance


def _sat(rgb):
    return colorsys.rgb_to_hsv(*rgb)[1]


def test_unseen_textures_never_come_from_the_random_family():
    rng = np.random.default_rng(0)
    for _ in range(200):
        seen, unseen = random_appearance(rng), unseen_appearance(rng)
        assert seen.wall.builtin == "flat" and unseen.wall.builtin in ("checker", "gradient")
        assert seen.floor.builtin in ("checker", "flat") and unseen.floor.builtin == "gradient"
        assert _sat(seen.wall.rgb1) <= 0.36 < 0.5 <= _sat(unseen.wall.rgb1)
