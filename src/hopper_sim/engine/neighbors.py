"""O(N) neighbour search: cell binning into a half Verlet list with a skin.

The list is CSR (``start[i]:start[i+1]`` holds the partners j > i, sorted), and every entry
owns the history of its contact. A rebuild merges the old and new sorted rows, so a contact's
history survives the rebuild exactly once (tests/test_neighbors.py proves it).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _bin_particles(pos, alive, cell):
    """Counting sort of alive particles into square cells; returns geometry and CSR cells."""
    n = alive.size
    xmin = ymin = np.inf
    xmax = ymax = -np.inf
    for k in range(n):
        i = alive[k]
        xmin = min(xmin, pos[i, 0]); xmax = max(xmax, pos[i, 0])
        ymin = min(ymin, pos[i, 1]); ymax = max(ymax, pos[i, 1])
    # A stray particle far away must not explode the grid: grow the cell instead.
    while (int((xmax - xmin) / cell) + 1) * (int((ymax - ymin) / cell) + 1) > 4 * n + 1024:
        cell *= 2.0
    ncx = int((xmax - xmin) / cell) + 1
    ncy = int((ymax - ymin) / cell) + 1
    cell_of = np.empty(n, np.int64)
    counts = np.zeros(ncx * ncy + 1, np.int64)
    for k in range(n):
        i = alive[k]
        cx = int((pos[i, 0] - xmin) / cell)
        cy = int((pos[i, 1] - ymin) / cell)
        c = cy * ncx + cx
        cell_of[k] = c
        counts[c + 1] += 1
    for c in range(ncx * ncy):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    members = np.empty(n, np.int64)
    for k in range(n):
        c = cell_of[k]
        members[fill[c]] = alive[k]
        fill[c] += 1
    return xmin, ymin, cell, ncx, ncy, counts, members


@njit(cache=True)
def _scan_pairs(pos, radius, alive, skin, cell_geom, start, out_j, fill_pass):
    xmin, ymin, cell, ncx, ncy, counts, members = cell_geom
    for k in range(alive.size):
        i = alive[k]
        cx = int((pos[i, 0] - xmin) / cell)
        cy = int((pos[i, 1] - ymin) / cell)
        m = start[i] if fill_pass else 0
        for oy in range(max(cy - 1, 0), min(cy + 2, ncy)):
            for ox in range(max(cx - 1, 0), min(cx + 2, ncx)):
                c = oy * ncx + ox
                for q in range(counts[c], counts[c + 1]):
                    j = members[q]
                    if j <= i:
                        continue
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    cut = radius[i] + radius[j] + skin
                    if dx * dx + dy * dy < cut * cut:
                        if fill_pass:
                            out_j[m] = j
                        m += 1
        if fill_pass:
            # Sorted rows let a rebuild carry history by a merge (insertion sort: rows are short).
            lo = start[i]
            for a in range(lo + 1, m):
                v = out_j[a]
                b = a - 1
                while b >= lo and out_j[b] > v:
                    out_j[b + 1] = out_j[b]
                    b -= 1
                out_j[b + 1] = v
        else:
            start[i + 1] = m


@njit(cache=True)
def build_pair_list(pos, radius, alive, skin, old_start, old_j, old_xi, old_pl, has_plastic):
    """New half list for the alive particles, carrying tangential (xi) and plastic history."""
    n = radius.size
    cell = 2.0 * radius.max() + skin
    geom = _bin_particles(pos, alive, cell)
    start = np.zeros(n + 1, np.int64)
    dummy = np.empty(0, np.int64)
    _scan_pairs(pos, radius, alive, skin, geom, start, dummy, False)
    for i in range(n):
        start[i + 1] += start[i]
    nj = np.empty(start[n], np.int64)
    _scan_pairs(pos, radius, alive, skin, geom, start, nj, True)
    xi = np.zeros(nj.size)
    pl = np.zeros((nj.size if has_plastic else 0, old_pl.shape[1]))
    keep_pl = has_plastic and old_pl.shape[0] > 0
    for i in range(n):
        a, a_end = old_start[i], old_start[i + 1]
        for e in range(start[i], start[i + 1]):
            j = nj[e]
            while a < a_end and old_j[a] < j:
                a += 1
            if a < a_end and old_j[a] == j:
                xi[e] = old_xi[a]
                if keep_pl:
                    for h in range(pl.shape[1]):
                        pl[e, h] = old_pl[a, h]
    return start, nj, xi, pl


@njit(cache=True, inline="always")
def segment_contact(px, py, seg, corner):
    """Closest point of a wall segment to (px, py): (distance, qx, qy), or distance inf where the
    closest point is an end that is not a corner (it belongs to the neighbouring segment)."""
    x0, y0, x1, y1 = seg[0], seg[1], seg[2], seg[3]
    ex, ey = x1 - x0, y1 - y0
    s = ((px - x0) * ex + (py - y0) * ey) / (ex * ex + ey * ey)
    if s <= 0.0:
        if not corner[0]:
            return np.inf, x0, y0
        s = 0.0
    elif s >= 1.0:
        if not corner[1]:
            return np.inf, x1, y1
        s = 1.0
    qx, qy = x0 + s * ex, y0 + s * ey
    return math.sqrt((px - qx) ** 2 + (py - qy) ** 2), qx, qy


@njit(cache=True)
def build_wall_list(pos, radius, alive, skin, walls, corners, active, old_idx, old_xi, old_pl,
                    has_plastic):
    """Per-particle slots of the active walls within reach, carrying each slot's history.

    Returns the new (idx, xi, pl) and -1 on success or the particle that had too many walls.
    """
    n, slots = old_idx.shape
    idx = -np.ones((n, slots), np.int64)
    xi = np.zeros((n, slots))
    pl = np.zeros((n if has_plastic else 0, slots, old_pl.shape[2]))
    for k in range(alive.size):
        i = alive[k]
        m = 0
        for w in range(walls.shape[0]):
            if not active[w]:
                continue
            d, qx, qy = segment_contact(pos[i, 0], pos[i, 1], walls[w], corners[w])
            if d < radius[i] + skin:
                if m == slots:
                    return idx, xi, pl, i
                idx[i, m] = w
                for s in range(slots):
                    if old_idx[i, s] == w:
                        xi[i, m] = old_xi[i, s]
                        if has_plastic and old_pl.shape[0] > 0:
                            for h in range(pl.shape[2]):
                                pl[i, m, h] = old_pl[i, s, h]
                m += 1
    return idx, xi, pl, -1
