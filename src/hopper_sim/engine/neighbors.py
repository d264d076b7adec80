"""O(N) neighbour search: cell binning into a half Verlet list with a skin per particle.

Each particle i may move ``half_skin[i]`` from where the list was built before the list must be
rebuilt; the list holds every pair closer than r_i + r_j + half_skin[i] + half_skin[j], so no
contact can form that it misses. The half skin is the rest skin's half plus the distance the
particle covers at its speed of the build in ``horizon`` seconds (``half_skins``): a fast
particle near the outlet gets the room it needs to last that long, the slow bulk keeps short
rows. With no horizon every particle has half the skin, the classic single-skin list.

The list is padded rows: row i holds ``count[i]`` partners j > i, sorted, at ``i*cap ...``, and
every entry owns the history of its contact. A rebuild writes into the spare set of buffers of
the same shape (no allocation, no zero-fill: each new entry either inherits its contact's
history from the old sorted row by a merge or is set to zero) and the two sets swap. Rows are
built in parallel, each from the cell grid and its own old row only. A row longer than ``cap``
is detected after the pass; the caller doubles ``cap`` and builds again.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True)
def half_skins(vel, alive, skin, horizon, cap, out):
    """out[i] = skin / 2 + min(horizon |v_i|, cap) for the alive particles."""
    for k in range(alive.size):
        i = alive[k]
        speed = math.sqrt(vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1])
        room = horizon * speed
        out[i] = 0.5 * skin + (room if room < cap else cap)  # a NaN speed gets the cap


@njit(cache=True)
def _bin_particles(pos, reach, alive, cell):
    """Counting sort of alive particles into square cells, row by row: returns the grid, the
    cell of each particle, and the members with their coordinates and reaches (radius + half
    skin) in cell order (so that a row of three cells is one contiguous stretch of memory to
    scan)."""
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
    cell_of = np.empty(pos.shape[0], np.int64)
    counts = np.zeros(ncx * ncy + 1, np.int64)
    for k in range(n):
        i = alive[k]
        c = int((pos[i, 1] - ymin) / cell) * ncx + int((pos[i, 0] - xmin) / cell)
        cell_of[i] = c
        counts[c + 1] += 1
    for c in range(ncx * ncy):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    members = np.empty(n, np.int64)
    mxyr = np.empty((n, 3))
    for k in range(n):
        i = alive[k]
        q = fill[cell_of[i]]
        members[q] = i
        mxyr[q, 0], mxyr[q, 1], mxyr[q, 2] = pos[i, 0], pos[i, 1], reach[i]
        fill[cell_of[i]] += 1
    return ncx, ncy, counts, members, mxyr, cell_of


@njit(cache=True, parallel=True)
def _build_rows(pos, reach, alive, geom, old_count, old_j, old_xi, old_pl, count, nj, xi, pl):
    ncx, ncy, counts, members, mxyr, cell_of = geom
    n = reach.size
    cap = nj.size // n
    old_cap = old_j.size // n if old_j.size else 0
    has_history = pl.shape[0] > 0
    keep_pl = has_history and old_pl.shape[0] > 0
    for k in prange(alive.size):
        i = alive[k]
        xi_, yi_, ri = pos[i, 0], pos[i, 1], reach[i]
        cy, cx = cell_of[i] // ncx, cell_of[i] % ncx
        x_lo, x_hi = max(cx - 1, 0), min(cx + 1, ncx - 1)
        lo = i * cap
        m = 0
        for oy in range(max(cy - 1, 0), min(cy + 2, ncy)):
            # the three cells of a row are adjacent in the sorted members
            for q in range(counts[oy * ncx + x_lo], counts[oy * ncx + x_hi + 1]):
                dx = mxyr[q, 0] - xi_
                dy = mxyr[q, 1] - yi_
                cut = ri + mxyr[q, 2]
                j = members[q]
                # Whether a candidate is in reach is a coin toss the CPU cannot predict, so it
                # is no branch: every candidate is written to the next free slot and kept (m
                # advances) only if it counts. The only branch, a full row, is almost never
                # taken; m goes on counting so that the caller sees the overflow.
                if m < cap:
                    nj[lo + m] = j
                m += (dx * dx + dy * dy < cut * cut) & (j > i)
        count[i] = m
        if m > cap:
            continue  # the caller grows cap and builds again
        # Sorted rows let the history be carried by a merge (insertion sort: rows are short).
        for a in range(lo + 1, lo + m):
            v = nj[a]
            b = a - 1
            while b >= lo and nj[b] > v:
                nj[b + 1] = nj[b]
                b -= 1
            nj[b + 1] = v
        a = i * old_cap
        a_end = a + (old_count[i] if old_cap else 0)
        for e in range(lo, lo + m):
            j = nj[e]
            while a < a_end and old_j[a] < j:
                a += 1
            if a < a_end and old_j[a] == j:
                xi[e] = old_xi[a]
                if keep_pl:
                    for h in range(pl.shape[1]):
                        pl[e, h] = old_pl[a, h]
            else:
                xi[e] = 0.0
                if has_history:
                    for h in range(pl.shape[1]):
                        pl[e, h] = 0.0


@njit(cache=True)
def rebuild_lists(pos, vel, radius, alive, skin, horizon, cap, half_skin, reach, old_nb, new_nb,
                  walls, corners, active, old_wn, new_wn):
    """Both lists in one compiled call (one dispatch, no Python between the passes): each alive
    particle's half skin into ``half_skin`` (``half_skins``), the pair list into ``new_nb`` and
    the wall list into ``new_wn``, each carrying its history from the old. ``reach`` is scratch.
    Returns (longest pair row, -1 or a particle with more walls in reach than slots); a longest
    row beyond the buffers' cap means the pair list did not fit (the caller grows it and calls
    again)."""
    half_skins(vel, alive, skin, horizon, cap, half_skin)
    longest_reach = 0.0
    for k in range(alive.size):
        i = alive[k]
        reach[i] = radius[i] + half_skin[i]
        longest_reach = max(longest_reach, reach[i])
    geom = _bin_particles(pos, reach, alive, 2.0 * longest_reach)
    _build_rows(pos, reach, alive, geom, old_nb[0], old_nb[1], old_nb[2], old_nb[3],
                new_nb[0], new_nb[1], new_nb[2], new_nb[3])
    count = new_nb[0]
    longest = 0
    for k in range(alive.size):
        longest = max(longest, count[alive[k]])
    bad = build_wall_list(pos, radius, alive, half_skin, walls, corners, active, old_wn[0],
                          old_wn[1], old_wn[2], new_wn[0], new_wn[1], new_wn[2])
    return longest, bad


def empty_pair_list(n, cap, history):
    """Buffers for a padded half list of n rows of cap entries (count, j, xi, and ``history``
    further floats per contact: the plastic state, the rolling torque; none if 0)."""
    return (np.zeros(n, np.int64), np.zeros(n * cap, np.int64), np.zeros(n * cap),
            np.zeros((n * cap if history else 0, history)))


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


@njit(cache=True, parallel=True)
def build_wall_list(pos, radius, alive, half_skin, walls, corners, active, old_idx, old_xi, old_pl,
                    idx, xi, pl):
    """Per-particle slots of the active walls within reach (radius + a whole skin: room for a
    wall moved by hand between rebuilds too), written into (idx, xi, pl), each slot carrying its
    contact's history from the old slots. Returns -1, or a particle that had more walls within
    reach than there are slots."""
    slots = idx.shape[1]
    has_history = pl.shape[0] > 0
    keep_pl = has_history and old_pl.shape[0] > 0
    bad = np.full(1, -1, np.int64)  # any offender will do: written without a reduction
    # Each wall's line (unit normal, offset): a particle farther from the line than its reach
    # is farther from the segment too, so one multiply-add rules out most walls.
    nw = walls.shape[0]
    line = np.empty((nw, 3))
    for w in range(nw):
        ex, ey = walls[w, 2] - walls[w, 0], walls[w, 3] - walls[w, 1]
        el = math.sqrt(ex * ex + ey * ey)
        line[w, 0], line[w, 1] = -ey / el, ex / el
        line[w, 2] = line[w, 0] * walls[w, 0] + line[w, 1] * walls[w, 1]
    for k in prange(alive.size):
        i = alive[k]
        px, py, reach = pos[i, 0], pos[i, 1], radius[i] + 2.0 * half_skin[i]
        m = 0
        for w in range(nw):
            if not active[w] or abs(line[w, 0] * px + line[w, 1] * py - line[w, 2]) >= reach:
                continue
            d, qx, qy = segment_contact(px, py, walls[w], corners[w])
            if d < reach:
                if m == slots:
                    bad[0] = i
                    break
                idx[i, m] = w
                xi[i, m] = 0.0
                if has_history:
                    for h in range(pl.shape[2]):
                        pl[i, m, h] = 0.0
                for s in range(slots):
                    if old_idx[i, s] == w:
                        xi[i, m] = old_xi[i, s]
                        if keep_pl:
                            for h in range(pl.shape[2]):
                                pl[i, m, h] = old_pl[i, s, h]
                m += 1
        for s in range(m, slots):
            idx[i, s] = -1
    return bad[0]
