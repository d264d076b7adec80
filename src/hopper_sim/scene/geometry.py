"""The Duke hopper as wall segments (docs/model.md#geometry): side walls, two inclined walls, a slide plate.

The outlet edges are corners (a particle can touch the lip itself); joints between walls are
not, so a particle in a concave joint touches each face once and no end point twice.
"""

from __future__ import annotations

import math

from ..engine.simulation import Walls
from .fill import inner_half_width  # noqa: F401 (the free width, beside the walls)


def hopper_walls(width, height, angle_deg, opening, plate=True):
    """Walls of the hopper with the outlet centred at (0, 0); returns (walls, ids)."""
    half_w, half_d = width / 2, opening / 2
    funnel_h = (half_w - half_d) * math.tan(math.radians(angle_deg))
    w = Walls()
    ids = {
        "left_incline": w.add("left_incline", (-half_d, 0.0), (-half_w, funnel_h), True, False),
        "right_incline": w.add("right_incline", (half_d, 0.0), (half_w, funnel_h), True, False),
        "left_side": w.add("left_side", (-half_w, funnel_h), (-half_w, height), False, True),
        "right_side": w.add("right_side", (half_w, funnel_h), (half_w, height), False, True),
    }
    if plate:
        ids["plate"] = w.add("plate", (-half_d, 0.0), (half_d, 0.0), False, False)
    return w, ids


def box_walls(width, height):
    """A closed-bottom box [0, width] x [0, height] (benchmark beds, stability cases)."""
    w = Walls()
    w.add("floor", (0.0, 0.0), (width, 0.0), False, False)
    w.add("left", (0.0, 0.0), (0.0, height), False, True)
    w.add("right", (width, 0.0), (width, height), False, True)
    return w
