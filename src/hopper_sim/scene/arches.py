"""The arch that blocks the outlet at a jam: found from the contact network, measured, recorded.

An arch (To, Lai & Pak, PRL 86, 71 (2001); Physica A 315, 174 (2002)) is a chain of particles in
mutual contact whose end members touch the two sides of the outlet and which carries the load of
the particles above it. Here, as a definition that a test can check on hand-built arches:

- **the network**: the contacts that carry load, normal force F_n > ``min_force`` (0 N: any
  force), particle-particle and particle-wall;
- **the sides**: the walls that end at an outlet lip (the inclined walls, or the flat floor at
  0°): a contact with one of them counts as a foot if its point lies within ``reach`` of that
  lip (default: three of the largest diameters);
- **the arch**: the lower boundary of the network across the outlet, the edge of the void below
  the jam, traced from the left foot nearest its lip: at each member, of its load-bearing
  contacts, the one met first turning counter-clockwise from the direction it was reached from
  (for the first member: from its foot's contact point) is the next; the trace ends at a
  contact with the right side. Feet are tried nearest the lip first; a trace that meets a wall
  of the left side again, a member twice, or a dead end is abandoned. So the arch is the lowest
  chain of load-bearing contacts that spans the outlet, members ordered left to right.

What is measured (``Arch``):

- ``span``: the horizontal distance between the two end contacts (the feet's contact points
  with the walls), m; To & Lai's arch vector joins the end members' centres instead;
- ``bond_angles``: per member, the angle phi (degrees, 0-360) that it forms with its two
  neighbours in the arch, measured on the side of the void below it, counter-clockwise from the
  direction to the previous neighbour to the direction to the next (for an end member, its
  contact point with the wall stands in for the missing neighbour). This is the angle of
  Lozano, Lumay, Zuriguel, Hidalgo & Garcimartín, PRL 109, 068001 (2012) and Lozano et al.,
  PRE 91, 062203 (2015): 180° in a flat row, below 180° where the arch bulges upward, above
  180° at a "defect", a member that sits below the line of its neighbours; an arch's largest
  angle ``max_bond_angle`` decides how well it resists vibration (arches with phi_max > 180°
  break far more easily);
- ``load``: the vertical force the two sides exert on the feet through their normal forces,
  N: the weight the arch and what rests on it put on the walls (tangential forces left out).

Nothing here is from a library (no granular package finds arches); the trace is a face walk
of the planar contact graph, written out with numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MAX_MEMBERS = 200  # a trace longer than this is not an arch over an outlet


@dataclass(frozen=True)
class Arch:
    members: tuple            # particle indices, left to right
    left_contact: tuple       # (x, y) m: the left foot's contact point with the wall
    right_contact: tuple      # (x, y) m: the right foot's
    span: float               # m, horizontal, between the two end contacts
    bond_angles: tuple        # degrees, one per member (Lozano et al.'s phi)
    load: float               # N, vertical wall reaction on the feet

    @property
    def size(self):
        return len(self.members)

    @property
    def max_bond_angle(self):
        return max(self.bond_angles)


def _ccw(a, b):
    """The counter-clockwise angle from direction a to direction b, in [0, 2 pi)."""
    ang = math.atan2(b[1], b[0]) - math.atan2(a[1], a[0])
    return ang % (2 * math.pi)


def bond_angles(centres, left_contact, right_contact):
    """Lozano et al.'s angle phi at each member (degrees): counter-clockwise from the direction
    to the previous point to the direction to the next, the wall contacts at the ends."""
    pts = [np.asarray(left_contact, float)] + [np.asarray(c, float) for c in centres] + \
        [np.asarray(right_contact, float)]
    out = []
    for k in range(1, len(pts) - 1):
        c = pts[k]
        out.append(math.degrees(_ccw(pts[k - 1] - c, pts[k + 1] - c)))
    return tuple(out)


def find_arch(pos, radius, ci, cj, fn, cx, cy, side, lips, min_force=0.0, reach=None):
    """The arch over the outlet (``Arch``), or None where no chain spans it.

    ``pos`` (n, 2) centres, ``radius`` (n,); the contacts ``ci``, ``cj`` (``cj`` = -1 - w for
    a contact with wall w), their normal forces ``fn`` and points (``cx``, ``cy``);
    ``side``: {wall index: "left" or "right"} for the walls that end at an outlet lip; ``lips``:
    ((x, y) of the left lip, (x, y) of the right lip). See the module for the definition."""
    pos = np.asarray(pos, float)
    radius = np.asarray(radius, float)
    ci, cj = np.asarray(ci, np.int64), np.asarray(cj, np.int64)
    fn, cx, cy = (np.asarray(a, float) for a in (fn, cx, cy))
    lips = {"left": np.asarray(lips[0], float), "right": np.asarray(lips[1], float)}
    if reach is None:
        reach = 6.0 * float(np.max(radius)) if radius.size else 0.0
    # Each particle's load-bearing contacts: (target, point, normal force); a target >= 0 is a
    # particle, "left"/"right" a foot on that side, "wall" any other wall.
    links = {}
    for k in np.flatnonzero(fn > min_force):
        i, j = int(ci[k]), int(cj[k])
        if j >= 0:
            links.setdefault(i, []).append((j, pos[j], fn[k]))
            links.setdefault(j, []).append((i, pos[i], fn[k]))
            continue
        q = np.array([cx[k], cy[k]])
        s = side.get(-1 - j, "wall")
        if s != "wall" and np.hypot(*(q - lips[s])) > reach:
            s = "wall"  # far up the side: not a foot of an arch over the outlet
        links.setdefault(i, []).append((s, q, fn[k]))
    starts = sorted(((float(np.hypot(*(q - lips["left"]))), i, q, f)
                     for i, ls in links.items() for t, q, f in ls if t == "left"),
                    key=lambda s: (s[0], s[1]))
    for _, first, foot, foot_force in starts:
        arch = _trace(first, foot, foot_force, pos, links)
        if arch is not None:
            return arch
    return None


def _trace(first, foot, foot_force, pos, links):
    """The lower boundary from ``first`` (reached from its left foot at ``foot``) to a right
    foot, or None."""
    members = [first]
    back = foot - pos[first]          # the direction the current member was reached from
    while len(members) <= MAX_MEMBERS:
        c = members[-1]
        best, best_angle = None, math.inf
        for t, q, f in links.get(c, ()):
            d = q - pos[c]
            a = _ccw(back, d)
            if a < 1e-12:
                a = 2 * math.pi  # going back the way it came: only at a dead end
            if a < best_angle:
                best, best_angle = (t, q, f), a
        if best is None:
            return None
        t, q, f = best
        if t == "right":
            centres = pos[members]
            load = _vertical(foot, pos[first], foot_force) + _vertical(q, pos[c], f)
            return Arch(tuple(int(m) for m in members), tuple(float(v) for v in foot),
                        tuple(float(v) for v in q), float(q[0] - foot[0]),
                        bond_angles(centres, foot, q), load)
        if isinstance(t, str) or t in members:
            return None  # back to the left side, up another wall, or round in a loop
        members.append(int(t))
        back = pos[c] - pos[t]
    return None


def _vertical(point, centre, force):
    """The vertical component of a normal force ``force`` pushing from ``point`` on ``centre``."""
    d = np.asarray(centre, float) - np.asarray(point, float)
    n = math.hypot(*d)
    return float(force * d[1] / n) if n > 0 else 0.0


def outlet_sides(segments, present, opening):
    """{wall index: "left" / "right"} of the walls there that end at an outlet lip (-D/2, 0) or
    (D/2, 0), and the two lips."""
    seg = np.asarray(segments, float)
    lips = ((-opening / 2, 0.0), (opening / 2, 0.0))
    tol = 1e-9 + 1e-6 * opening
    side = {}
    for w, (x0, y0, x1, y1) in enumerate(seg):
        if present is not None and not present[w]:
            continue
        for name, (lx, ly) in zip(("left", "right"), lips):
            if min(math.hypot(x0 - lx, y0 - ly), math.hypot(x1 - lx, y1 - ly)) < tol:
                side[w] = name
    return side, lips


def arch_of_contacts(contacts, pos, radius, segments, present, opening, **kw):
    """``find_arch`` on ``engine.contacts.contact_forces``' dict and the walls of a run."""
    side, lips = outlet_sides(segments, present, opening)
    return find_arch(pos, radius, contacts["i"], contacts["j"], contacts["fn"], contacts["x"],
                     contacts["y"], side, lips, **kw)


# The census as a run records it: plain lists, one entry per census (RunRecord.arch_*) ----------
def record_census(rec, t, jam, kick, arch, pos, radius):
    """Append one census (``arch`` None: no spanning chain found, 0 members) to the record's
    arch_* lists: at jam ``jam`` (index), before release ``kick`` (index; -1: none follows)."""
    rec.arch_time.append(float(t))
    rec.arch_jam.append(int(jam))
    rec.arch_kick.append(int(kick))
    if arch is None:
        rec.arch_size.append(0)
        rec.arch_span.append(math.nan)
        rec.arch_max_bond_angle.append(math.nan)
        rec.arch_load.append(math.nan)
        return
    m = list(arch.members)
    rec.arch_size.append(len(m))
    rec.arch_span.append(arch.span)
    rec.arch_max_bond_angle.append(arch.max_bond_angle)
    rec.arch_load.append(arch.load)
    rec.arch_member.extend(m)
    rec.arch_x.extend(float(v) for v in pos[m, 0])
    rec.arch_y.extend(float(v) for v in pos[m, 1])
    rec.arch_radius.extend(float(v) for v in radius[m])
    rec.arch_bond_angle.extend(arch.bond_angles)


def members_of(sizes, flat):
    """The ragged per-census member lists from counts and the flat array."""
    offsets = np.concatenate([[0], np.cumsum(np.asarray(sizes, np.int64))])
    flat = np.asarray(flat)
    return [flat[offsets[k]:offsets[k + 1]] for k in range(len(sizes))]


def release_broke(arch_kick, arch_jam, arch_members, kick_released, n_kicks):
    """Per release: 1 if it broke the arch it faced, 0 if that arch held, -1 unknown.

    A release that set the flow going again broke its arch. One that freed nothing broke it if
    the next census of the same jam (before the next release, or when the run ended jammed)
    found another set of members; with no census after it, or no arch found before it, unknown."""
    out = np.full(n_kicks, -1, np.int8)
    census_of = {int(k): c for c, k in enumerate(arch_kick) if k >= 0}
    for k in range(n_kicks):
        c = census_of.get(k)
        if c is not None and len(arch_members[c]) == 0:
            continue  # no arch was found before it: nothing to break
        if k < len(kick_released) and kick_released[k]:
            out[k] = 1
            continue
        if c is None:
            continue
        later = [d for d in range(c + 1, len(arch_kick)) if arch_jam[d] == arch_jam[c]]
        if later:
            d = later[0]
            out[k] = int(set(np.asarray(arch_members[d]).tolist()) != set(np.asarray(arch_members[c]).tolist()))
    return out
