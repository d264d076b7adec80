"""The particles' order by place: a walk through a grid of cells, rows or a Hilbert curve.

As a flow mixes the particles, the fill's numbering (row by row) stops saying who is near whom:
a chunk of the force loop's fixed work split then holds particles all over the hopper, and its
contacts reach into every other chunk, so the threads that own the chunks read and write each
other's cache lines. Renumbering the particles by place every so often (as LAMMPS'
``atom_modify sort`` does, by its bins) puts neighbours in space next to each other in index
again. Two walks through the cells: rows from the bottom (what the fill's numbering is, and
LAMMPS' bin order), which cut a hopper taller than wide into horizontal bands, each chunk
meeting the next along one width; and the Hilbert curve, which never jumps (consecutive cells
share a side) and cuts a square region into compact patches. On the flowing thesis hopper with
four chunks the bands cross less (docs/performance.md#renumbering-by-place).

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


def row_keys(ix, iy):
    """The cells (ix, iy) in rows from the bottom, each row walked the other way from the last
    (a serpentine, so that the last cell of a row and the first of the next are neighbours)."""
    ix, iy = np.asarray(ix, np.int64), np.asarray(iy, np.int64)
    width = int(ix.max()) + 1 if ix.size else 1
    return iy * width + np.where(iy % 2 == 0, ix, width - 1 - ix)


ORDERS = {"rows": lambda ix, iy: row_keys(ix, iy),
          "hilbert": lambda ix, iy: hilbert_keys(ix, iy, int(max(int(ix.max()), int(iy.max()), 1)).bit_length())}


def locality_order(pos, alive, n, cell, curve="rows"):
    """The slots of an engine's particles in their new order: the alive ones along ``curve``
    (ORDERS) through cells of side ``cell`` over their bounding box, then the departed ones
    (everything not in ``alive``) as they stand. order[new] = old slot; a stable sort, so the
    particles of one cell keep their present order."""
    alive = np.asarray(alive, np.int64)
    departed = np.ones(n, bool)
    departed[alive] = False
    if alive.size == 0:
        return np.flatnonzero(departed)
    p = pos[alive]
    cells = np.floor((p - p.min(axis=0)) / cell).astype(np.int64)
    keys = ORDERS[curve](cells[:, 0], cells[:, 1])
    ranked = alive[np.argsort(keys, kind="stable")]
    return np.concatenate([ranked, np.flatnonzero(departed)])
