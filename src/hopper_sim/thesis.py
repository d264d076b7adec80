"""The thesis' and the experiment's numbers (docs/model.md#thesis-numbers), read from the one file the package ships
(``data/thesis-values.yaml``), and the g every part of the code uses."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

import yaml

STANDARD_GRAVITY = 9.81  # m s-2, the thesis' g


@lru_cache(maxsize=1)
def thesis_values() -> dict:
    return yaml.safe_load(resources.files("hopper_sim").joinpath("data/thesis-values.yaml").read_text())


_APPARATUS = thesis_values()["apparatus"]
TOTAL_MASS_G = float(_APPARATUS["total_mass"])        # the fill, g
PARTICLES = int(_APPARATUS["particles"])              # beads in the fill
DIAMETERS_M = tuple(d / 100 for d in _APPARATUS["diameters"])  # the two modes, m
NUMBER_FRACTIONS = tuple(_APPARATUS["number_fractions"])
WIDTH_M = _APPARATUS["width"] / 100                   # the hopper's inner width, m
# The most numerous size: the pair every restitution target is met on.
SMALL_DIAMETER_M = DIAMETERS_M[max(range(len(DIAMETERS_M)),
                                   key=lambda k: _APPARATUS["number_fractions"][k])]
PARTICLE_MASS_G = TOTAL_MASS_G / PARTICLES
# Jam-count colour classes of the thesis' figures 4-8: (lowest, highest or None, colour).
JAM_CLASSES = tuple((lo, hi, colour) for colour, (lo, hi) in thesis_values()["jam_count_classes"].items())
