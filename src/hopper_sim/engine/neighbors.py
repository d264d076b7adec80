"""O(N) neighbour search: cell binning into a half Verlet list with a skin per particle.

Each particle i may move ``half_skin[i]`` from where the list was built before the list must be
rebuilt; the list holds every pair closer than r_i + r_j + half_skin[i] + half_skin[j], so no
contact can form that it misses. The half skin is the rest skin's half plus the distance the
particle covers at its speed of the build in ``horizon`` seconds (``half_skins``): a fast
particle near the outlet gets the room it needs to last that long, the slow bulk keeps short
rows. With no horizon every particle has half the skin, the classic single-skin list.

The list is compact rows (CSR): row i holds partners j > i, sorted, at ``start[i] ...
start[i + 1]``, and every entry owns the history of its contact and the pair's fixed geometry
(particle i's share of the centre distance r_i / (r_i + r_j), and sqrt R* with R* = r_j r_i /
(r_i + r_j)): worked out when the pair enters the list and carried after, they cost the force
loop neither the division nor the square root at every step (its slowest operations, which
share one unit: the static bed 4 % faster, elastic). Rows follow each other in
particle order with no padding, so the force loop streams through memory that holds only
entries (a padded row as wide as the longest one spread a flowing hopper's 2.5 entries per
particle over 16 slots, and the force pass slowed with it). A rebuild scans the cell grid into a
padded scratch row per particle (in parallel; the cells sized by the reach of all but the
farthest-reaching hundredth, whose longer pairs a serial pass adds), lays the rows out by a
prefix sum, and copies them into the spare set of buffers (in parallel), each new entry either
inheriting its contact's history from the old sorted row by a merge or set to zero: no
allocation, no zero-fill. The two sets then swap. A row longer than the scratch width, or more
entries than the spare set holds, is detected and returned; the caller grows that buffer and
builds again.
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
    cell of each particle, the members with their coordinates and reaches (radius + half skin)
    in cell order (so that a row of three cells is one contiguous stretch of memory to scan),
    and the cell's side (``cell``, or more where a stray particle would make the grid huge)."""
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
    return ncx, ncy, counts, members, mxyr, cell_of, cell


@njit(cache=True, parallel=True)
def _scan_rows(pos, reach, alive, geom, row_count, row_j):
    """Each alive particle's partners in reach into its padded scratch row (``row_j``, width
    ``row_j.size // n``), sorted; ``row_count[i]`` = their number, which may exceed the width
    (the row is then incomplete and the caller widens the scratch). Only the pairs whose
    reaches add up to a cell at most: the neighbouring cells hold all of those (the others are
    ``_add_far_pairs``')."""
    ncx, ncy, counts, members, mxyr, cell_of, cell = geom
    width = row_j.size // max(reach.size, 1)
    u_width = np.uint64(width)
    for k in prange(alive.size):
        i = alive[k]
        xi_, yi_, ri = pos[i, 0], pos[i, 1], reach[i]
        cy, cx = cell_of[i] // ncx, cell_of[i] % ncx
        x_lo, x_hi = max(cx - 1, 0), min(cx + 1, ncx - 1)
        # Unsigned indices, as in the force loop: numba then leaves out the negative-index
        # wraparound of every access (a quarter of the scan's time on the flowing hopper).
        lo = np.uint64(i * width)
        m = np.uint64(0)
        for oy in range(max(cy - 1, 0), min(cy + 2, ncy)):
            # the three cells of a row are adjacent in the sorted members
            for qs in range(counts[oy * ncx + x_lo], counts[oy * ncx + x_hi + 1]):
                q = np.uint64(qs)
                dx = mxyr[q, 0] - xi_
                dy = mxyr[q, 1] - yi_
                cut = ri + mxyr[q, 2]
                j = members[q]
                # Whether a candidate is in reach is a coin toss the CPU cannot predict, so it
                # is no branch: every candidate is written to the next free slot and kept (m
                # advances) only if it counts. The only branch, a full row, is almost never
                # taken; m goes on counting so that the caller sees the overflow.
                if m < u_width:
                    row_j[lo + m] = j
                m += np.uint64((dx * dx + dy * dy < cut * cut) & (j > i) & (cut <= cell))
        row_count[i] = m
        if m > u_width:
            continue
        # Sorted rows let the history be carried by a merge (insertion sort: rows are short).
        one = np.uint64(1)  # (a literal 1 is signed, and numba takes int64 with uint64 to a float)
        for a in range(lo + one, lo + m):
            v = row_j[a]
            b = a
            while b > lo and row_j[b - one] > v:
                row_j[b] = row_j[b - one]
                b -= one
            row_j[b] = v


@njit(cache=True)
def _add_far_pairs(pos, reach, alive, geom, longest_reach, row_count, row_j):
    """The pairs ``_scan_rows`` leaves out, those whose reaches add up to more than a cell, into
    the sorted scratch row of their lower index. Only a particle that reaches farther than half
    a cell has any: it searches as many cells around it as its reach and the longest one need.
    Serial, because the rows it adds to are other particles' (the cells are sized so that such
    particles are a hundredth of the alive ones at most, see ``bulk_reach``)."""
    ncx, ncy, counts, members, mxyr, cell_of, cell = geom
    width = row_j.size // max(reach.size, 1)
    half = 0.5 * cell
    for k in range(alive.size):
        b = alive[k]
        rb = reach[b]
        if rb <= half:
            continue
        xb, yb = pos[b, 0], pos[b, 1]
        span = int((rb + longest_reach) / cell) + 1
        cy, cx = cell_of[b] // ncx, cell_of[b] % ncx
        x_lo, x_hi = max(cx - span, 0), min(cx + span, ncx - 1)
        for oy in range(max(cy - span, 0), min(cy + span + 1, ncy)):
            for q in range(counts[oy * ncx + x_lo], counts[oy * ncx + x_hi + 1]):
                j = members[q]
                rj = mxyr[q, 2]
                cut = rb + rj
                if j == b or cut <= cell or (rj > half and j < b):
                    continue  # its own, the scan's, or the other far-reaching particle's pair
                # the same test as the scan's from the lower index (the sign of dx, dy and the
                # order of the sum do not change a bit of it)
                dx = mxyr[q, 0] - xb
                dy = mxyr[q, 1] - yb
                if dx * dx + dy * dy < cut * cut:
                    lo, hi = min(b, j), max(b, j)
                    m = row_count[lo]
                    row_count[lo] = m + 1  # past the width: the caller widens the scratch
                    if m < width:
                        e = lo * width + m
                        while e > lo * width and row_j[e - 1] > hi:
                            row_j[e] = row_j[e - 1]
                            e -= 1
                        row_j[e] = hi


# The cells are sized by the reach of all but the farthest-reaching hundredth of the particles.
BULK_SHARE = 0.99


@njit(cache=True)
def bulk_reach(reach, alive):
    """The reach that all alive particles but the farthest-reaching hundredth stay within. A few
    fast particles (falling below an outlet, their skins grown with their speed) then cost only
    their own wider search (``_add_far_pairs``) instead of widening every particle's cells: on
    the flowing thesis hopper the longest reach is 1.5 times the bulk's, and twice the cell
    side would mean 2.2 times the candidates."""
    n = alive.size
    if n == 0:
        return 0.0
    r = np.empty(n)
    for k in range(n):
        r[k] = reach[alive[k]]
    kth = min(n - 1, int(BULK_SHARE * n))
    return np.partition(r, kth)[kth]


@njit(cache=True, parallel=True)
def _fill_rows(alive, radius, row_count, row_j, old_start, old_j, old_xi, old_pl, old_geo, start,
               nj, xi, pl, geo):
    """The scratch rows into the compact list at ``start``, each entry carrying its contact's
    history and its pair's geometry (``geo``) from the old list's row by a merge (both rows are
    sorted); a new pair's geometry is worked out from the radii, the same arithmetic as before
    (so the same bits), its history set to zero."""
    width = row_j.size // max(row_count.size, 1)
    has_history = pl.shape[0] > 0
    keep_pl = has_history and old_pl.shape[0] > 0
    for k in prange(alive.size):
        i = alive[k]
        # (unsigned indices, as in ``_scan_rows``)
        src = np.uint64(i * width)
        lo = np.uint64(start[i])
        a, a_end = np.uint64(old_start[i]), np.uint64(old_start[i + 1])
        for e in range(lo, lo + np.uint64(row_count[i])):
            j = row_j[src + e - lo]
            nj[e] = j
            while a < a_end and old_j[a] < j:
                a += np.uint64(1)
            if a < a_end and old_j[a] == j:
                xi[e] = old_xi[a]
                geo[e, 0], geo[e, 1] = old_geo[a, 0], old_geo[a, 1]
                if keep_pl:
                    for h in range(pl.shape[1]):
                        pl[e, h] = old_pl[a, h]
            else:
                xi[e] = 0.0
                share = radius[i] / (radius[i] + radius[j])
                geo[e, 0], geo[e, 1] = share, math.sqrt(radius[j] * share)
                if has_history:
                    for h in range(pl.shape[1]):
                        pl[e, h] = 0.0


@njit(cache=True)
def rebuild_lists(pos, vel, radius, alive, skin, horizon, cap, half_skin, reach, rows, old_nb,
                  new_nb, walls, corners, active, old_wn, new_wn):
    """Both lists in one compiled call (one dispatch, no Python between the passes): each alive
    particle's half skin into ``half_skin`` (``half_skins``), the pair list into ``new_nb`` and
    the wall list into ``new_wn``, each carrying its history from the old. ``reach`` and
    ``rows`` (the padded scratch rows: counts, partners) are scratch.
    Returns (longest pair row, pair entries, -1 or a particle with more walls in reach than
    slots). The new lists are complete only if the longest row fits the scratch width and the
    entries fit ``new_nb``; else the caller grows what was short and calls again."""
    half_skins(vel, alive, skin, horizon, cap, half_skin)
    longest_reach = 0.0
    for k in range(alive.size):
        i = alive[k]
        reach[i] = radius[i] + half_skin[i]
        longest_reach = max(longest_reach, reach[i])
    geom = _bin_particles(pos, reach, alive, 2.0 * bulk_reach(reach, alive))
    row_count, row_j = rows
    row_count[:] = 0  # the departed particles' rows: empty
    _scan_rows(pos, reach, alive, geom, row_count, row_j)
    _add_far_pairs(pos, reach, alive, geom, longest_reach, row_count, row_j)
    start = new_nb[0]
    longest = 0
    start[0] = 0
    for i in range(row_count.size):
        longest = max(longest, row_count[i])
        start[i + 1] = start[i] + row_count[i]
    total = start[row_count.size]
    if longest > row_j.size // max(row_count.size, 1) or total > new_nb[1].size:
        return longest, total, -1
    _fill_rows(alive, radius, row_count, row_j, old_nb[0], old_nb[1], old_nb[2], old_nb[3],
               old_nb[4], start, new_nb[1], new_nb[2], new_nb[3], new_nb[4])
    bad = build_wall_list(pos, radius, alive, half_skin, walls, corners, active, old_wn[0],
                          old_wn[1], old_wn[2], new_wn[0], new_wn[1], new_wn[2])
    return longest, total, bad


def empty_pair_list(n, size, history):
    """Buffers for a compact half list of n rows with room for ``size`` entries: (start (n + 1),
    j, xi, ``history`` further floats per contact (the plastic state, the rolling torque; none
    if 0), and the pair's geometry: r_i / (r_i + r_j), sqrt R*). Row i is entries
    start[i] ... start[i + 1]; all rows start empty."""
    return (np.zeros(n + 1, np.int64), np.zeros(size, np.int64), np.zeros(size),
            np.zeros((size if history else 0, history)), np.zeros((size, 2)))


def empty_scratch_rows(n, width):
    """A rebuild's padded scratch rows: each particle's count and ``width`` partner slots."""
    return np.zeros(n, np.int64), np.zeros(n * width, np.int64)


@njit(cache=True, inline="always")
def segment_contact(px, py, x0, y0, x1, y1, corner0, corner1):
    """Closest point of the wall segment (x0, y0)-(x1, y1) to (px, py): (distance, qx, qy), or
    distance inf where the closest point is an end that is not a corner (``corner0``,
    ``corner1``: it belongs to the neighbouring segment). Scalars, not the wall's row: inlined
    into a loop, a helper that takes arrays makes numba count references at every call."""
    ex, ey = x1 - x0, y1 - y0
    s = ((px - x0) * ex + (py - y0) * ey) / (ex * ex + ey * ey)
    if s <= 0.0:
        if not corner0:
            return np.inf, x0, y0
        s = 0.0
    elif s >= 1.0:
        if not corner1:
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
        i_s = alive[k]
        i = np.uint64(i_s)  # (unsigned to index, as in ``_scan_rows``)
        px, py, reach = pos[i, 0], pos[i, 1], radius[i] + 2.0 * half_skin[i]
        m = 0
        for w in range(nw):
            if not active[w] or abs(line[w, 0] * px + line[w, 1] * py - line[w, 2]) >= reach:
                continue
            d, qx, qy = segment_contact(px, py, walls[w, 0], walls[w, 1], walls[w, 2], walls[w, 3],
                                        corners[w, 0], corners[w, 1])
            if d < reach:
                if m == slots:
                    bad[0] = i_s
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


@njit(cache=True)
def renumbered_pair_list(old_nb, new_slot, radius, roll_column, new_nb):
    """``old_nb``'s entries under the renumbering ``new_slot`` (particle old -> new index) into
    ``new_nb`` (large enough: as many entries), each with its contact's history, rows sorted
    again; ``radius`` is in the new numbering. A pair whose two particles swap order (the
    lower index is now the other one) keeps its tangential spring, which is the same seen from
    either particle (the tangent and the relative velocity both turn round), while its rolling
    torque (history column ``roll_column``, -1: none), the first particle's on the second,
    changes sign, and its geometry is worked out anew for the new first particle (the same
    arithmetic as a pair entering the list, so the same bits as a list built afresh)."""
    old_start, old_j, old_xi, old_pl = old_nb[0], old_nb[1], old_nb[2], old_nb[3]
    start, nj, xi, pl, geo = new_nb
    n = old_start.size - 1
    has_history = pl.shape[0] > 0
    start[:] = 0
    for i in range(n):
        for e in range(old_start[i], old_start[i + 1]):
            a, b = new_slot[i], new_slot[old_j[e]]
            start[min(a, b) + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    for i in range(n):
        for e in range(old_start[i], old_start[i + 1]):
            a, b = new_slot[i], new_slot[old_j[e]]
            lo, hi = min(a, b), max(a, b)
            q = fill[lo]
            fill[lo] += 1
            nj[q] = hi
            xi[q] = old_xi[e]
            if has_history:
                for h in range(pl.shape[1]):
                    pl[q, h] = old_pl[e, h]
                if a > b and roll_column >= 0:
                    pl[q, roll_column] = -pl[q, roll_column]
            share = radius[lo] / (radius[lo] + radius[hi])
            geo[q, 0], geo[q, 1] = share, math.sqrt(radius[hi] * share)
    # each row sorted by partner (insertion sort, carrying the entry: rows are short)
    for r in range(n):
        for q in range(start[r] + 1, start[r + 1]):
            p = q
            while p > start[r] and nj[p - 1] > nj[p]:
                nj[p - 1], nj[p] = nj[p], nj[p - 1]
                xi[p - 1], xi[p] = xi[p], xi[p - 1]
                geo[p - 1, 0], geo[p, 0] = geo[p, 0], geo[p - 1, 0]
                geo[p - 1, 1], geo[p, 1] = geo[p, 1], geo[p - 1, 1]
                if has_history:
                    for h in range(pl.shape[1]):
                        pl[p - 1, h], pl[p, h] = pl[p, h], pl[p - 1, h]
                p -= 1
