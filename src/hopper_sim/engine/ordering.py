"""The particles' order by place: a Hilbert curve through a grid of cells.

As a flow mixes the particles, the fill's numbering (row by row) stops saying who is near whom:
a chunk of the force loop's fixed work split then holds particles all over the hopper, and its
contacts reach into every other chunk, so the threads that own the chunks read and write each
other's cache lines. Renumbering the particles along a space-filling curve every so often (as
LAMMPS' ``atom_modify sort`` does, by its bins) puts neighbours in space next to each other in
index again. The Hilbert curve, unlike Morton's Z order, never jumps: consecutive cells share
a side, so each chunk of the order is one compact patch.

The order depends on the positions and the grid alone (never on the threads or the skin), and
ties (particles in one cell) keep their current order: a stable sort.
"""

from __future__ import annotations

import numpy as np


def hilbert_keys(ix, iy, bits):
    """The distance along the Hilbert curve of the 2^bits x 2^bits grid of the cells (ix, iy)
    (non-negative integers below 2^bits): the classic iteration over the bits, from the top,
    rotating each quadrant into the curve's frame (Hamilton's "Compact Hilbert indices", or
    Wikipedia's xy2d), on whole arrays."""
    x = np.asarray(ix, np.int64).copy()
    y = np.asarray(iy, np.int64).copy()
    d = np.zeros(x.shape, np.int64)
    s = np.int64(1) << max(bits - 1, 0)
    while s > 0:
        rx = (x & s) > 0
        ry = (y & s) > 0
        d += s * s * ((3 * rx) ^ ry)
        # rotate the quadrant: flip where rx and not ry, then swap x and y where not ry
        flip = rx & ~ry
        x = np.where(flip, s - 1 - x, x)
        y = np.where(flip, s - 1 - y, y)
        swap = ~ry
        x, y = np.where(swap, y, x), np.where(swap, x, y)
        s >>= 1
    return d


def locality_order(pos, alive, n, cell):
    """The slots of an engine's particles in their new order: the alive ones along the Hilbert
    curve through cells of side ``cell`` over their bounding box, then the departed ones
    (everything not in ``alive``) as they stand. order[new] = old slot; a stable sort, so the
    particles of one cell keep their present order."""
    alive = np.asarray(alive, np.int64)
    departed = np.ones(n, bool)
    departed[alive] = False
    if alive.size == 0:
        return np.flatnonzero(departed)
    p = pos[alive]
    low = p.min(axis=0)
    cells = np.floor((p - low) / cell).astype(np.int64)
    bits = int(max(int(cells.max()), 1)).bit_length()
    keys = hilbert_keys(cells[:, 0], cells[:, 1], bits)
    ranked = alive[np.argsort(keys, kind="stable")]
    return np.concatenate([ranked, np.flatnonzero(departed)])
