"""Synthetic photoelastic pictures: what the Duke experiment's camera sees between crossed circular
polarisers, each disk's brightness from the stress its contact forces put in it.

The stress of a disk under point loads (the classical superposition; e.g. Frocht, *Photoelasticity*
vol. 2 (1948); Daniels, Kollmer & Puckett, Rev. Sci. Instrum. 88, 051808 (2017), §IV): each
normal contact force F_k, pushing at the boundary point b_k towards the centre, adds Flamant's
radial stress of a point load on a half-plane,

    sigma_ij = -(2 F_k / (pi t)) (r . n_k) r_i r_j / |r|^4,   r = x - b_k, n_k the inward normal,

and, so that the disk's rim is free of traction, a uniform tension F_k / (2 pi R t) in every
direction. For two opposite forces P (diametral compression) the sum is Hertz's exact solution:
at the centre sigma_xx = 2P/(pi D t), sigma_yy = -6P/(pi D t), and along the loaded diameter
sigma_1 - sigma_2 = 8 P D / (pi t (D^2 - 4 y^2)). Tangential forces are left out (the fringes
are the normal forces'; PeGS, the experiment's own solver, fits both).

Through a circular polariscope (dark field) a disk of thickness t shows the isochromatic
intensity I = sin^2(pi N), N = t (sigma_1 - sigma_2) / f_sigma the fringe order and f_sigma the
material's fringe value (N/m; lambda / C with C the stress-optic coefficient). The photoelastic
literature's force gauge is G^2, the mean squared gradient of I over a disk (Howell, Behringer
& Veje, PRL 82, 5241 (1999)), which grows with the force on the disk. The fringe value of PSM-4
is not what makes the model's much softer forces visible; the default fringe value instead
gives the picture's strongest contacts (99th percentile) two fringes at a loaded disk's centre,
one scale for a whole movie, as the speed colours of ``figures.movie``; give ``fringe_value``
for a physical one.

Frames carry no contact forces: a movie takes each overlap's elastic Hertz force (sphere:
(4/3) E* sqrt(R*) alpha^(3/2); disk: the line contact, ``contact.laws.line_contact_force`` as
the step takes it), the quasi-static force of an elastic contact; for the plastic law it overstates contacts that yielded. Force snapshots (the stills)
carry the engine's own forces. Written with numpy by hand: no library renders photoelasticity.
"""

from __future__ import annotations

import math

import numpy as np

from ..contact.laws import line_contact_forces

DEFAULT_FRINGES = 2.0      # fringes at the centre of a disk loaded by the reference force
REFERENCE_PERCENTILE = 99  # the reference force: this percentile of the picture's contact forces


def disk_stress(px, py, centre, radius, thickness, points, forces):
    """(sigma_xx, sigma_yy, sigma_xy), Pa, at the points (px, py) of a disk of ``radius`` and
    ``thickness`` centred at ``centre`` under normal point forces ``forces`` (N, >= 0,
    compressive) at the boundary ``points`` (projected onto the rim)."""
    px, py = np.asarray(px, float), np.asarray(py, float)
    cx, cy = float(centre[0]), float(centre[1])
    sxx = np.zeros(np.broadcast(px, py).shape)
    syy, sxy = np.zeros_like(sxx), np.zeros_like(sxx)
    iso = 0.0
    for (qx, qy), f in zip(np.asarray(points, float).reshape(-1, 2), np.asarray(forces, float).ravel()):
        if not f > 0:
            continue
        ux, uy = qx - cx, qy - cy
        norm = math.hypot(ux, uy)
        if norm == 0:
            continue
        nx, ny = -ux / norm, -uy / norm                    # inward normal at the load point
        bx, by = cx - radius * nx, cy - radius * ny        # the load point on the rim
        rx, ry = px - bx, py - by
        r2 = np.maximum(rx * rx + ry * ry, (1e-6 * radius) ** 2)
        k = -(2 * f / (math.pi * thickness)) * (rx * nx + ry * ny) / (r2 * r2)
        sxx += k * rx * rx
        syy += k * ry * ry
        sxy += k * rx * ry
        iso += f / (2 * math.pi * radius * thickness)
    return sxx + iso, syy + iso, sxy


def principal_difference(sxx, syy, sxy):
    """sigma_1 - sigma_2 (>= 0) from the stress components."""
    return np.sqrt((sxx - syy) ** 2 + 4 * sxy ** 2)


def fringe_order(delta_sigma, thickness, fringe_value):
    """N = t (sigma_1 - sigma_2) / f_sigma."""
    return thickness * np.asarray(delta_sigma, float) / fringe_value


def intensity(delta_sigma, thickness, fringe_value):
    """The dark-field circular polariscope's isochromatic intensity sin^2(pi N), 0 to 1."""
    return np.sin(math.pi * fringe_order(delta_sigma, thickness, fringe_value)) ** 2


def fringe_value_for(force, diameter, fringes=DEFAULT_FRINGES):
    """The fringe value (N/m) that gives ``fringes`` fringes at the centre of a disk of
    ``diameter`` under diametral compression by ``force``: N(centre) = 8 F / (pi D f_sigma)."""
    return 8.0 * float(force) / (math.pi * float(diameter) * fringes)


def gradient_squared(image, mask=None):
    """G^2: the mean over ``mask`` (default: every pixel) of |grad I|^2, per pixel^2 (central
    differences, numpy.gradient); pixels next to the mask's edge are left out, as the rim is."""
    gy, gx = np.gradient(np.asarray(image, float))
    g2 = gx * gx + gy * gy
    if mask is None:
        return float(g2.mean())
    inner = mask.copy()
    inner[1:, :] &= mask[:-1, :]
    inner[:-1, :] &= mask[1:, :]
    inner[:, 1:] &= mask[:, :-1]
    inner[:, :-1] &= mask[:, 1:]
    return float(g2[inner].mean()) if inner.any() else 0.0


def disk_image(radius, thickness, points, forces, fringe_value, pixels=64):
    """One disk centred at (0, 0) on a ``pixels`` x ``pixels`` grid: (intensity, mask, x, y);
    NaN outside the disk."""
    h = np.linspace(-radius, radius, pixels)
    x, y = np.meshgrid(h, h[::-1])
    mask = x * x + y * y < radius * radius
    sxx, syy, sxy = disk_stress(x, y, (0.0, 0.0), radius, thickness, points, forces)
    img = np.where(mask, intensity(principal_difference(sxx, syy, sxy), thickness, fringe_value), np.nan)
    return img, mask, x, y


def loads_per_disk(n, ci, cj, fn, cx, cy):
    """For each of ``n`` particles, its contacts' (points, forces): both members of a pair
    carry the pair's force at the contact point; a wall contact loads its particle."""
    ci, cj = np.asarray(ci, np.int64), np.asarray(cj, np.int64)
    fn, cx, cy = (np.asarray(a, float) for a in (fn, cx, cy))
    who = np.concatenate([ci, cj[cj >= 0]])
    pts = np.concatenate([np.stack([cx, cy], 1), np.stack([cx[cj >= 0], cy[cj >= 0]], 1)])
    f = np.concatenate([fn, fn[cj >= 0]])
    order = np.argsort(who, kind="stable")
    who, pts, f = who[order], pts[order], f[order]
    bounds = np.searchsorted(who, np.arange(n + 1))
    return [(pts[bounds[k]:bounds[k + 1]], f[bounds[k]:bounds[k + 1]]) for k in range(n)]


def render(pos, radius, loads, thickness, fringe_value, extent, pixels_per_m):
    """The picture: (image, extent) with the intensity of every disk of centres ``pos`` and
    ``radius`` (NaN where no disk is), ``loads`` from ``loads_per_disk``; ``extent`` (x0, x1,
    y0, y1) m, the image's rows from the top (y1) down."""
    x0, x1, y0, y1 = extent
    w = max(1, int(round((x1 - x0) * pixels_per_m)))
    h = max(1, int(round((y1 - y0) * pixels_per_m)))
    img = np.full((h, w), np.nan)
    px = x0 + (np.arange(w) + 0.5) / pixels_per_m
    py = y1 - (np.arange(h) + 0.5) / pixels_per_m
    for k in np.flatnonzero(np.isfinite(np.asarray(pos)[:, 0])):
        cx, cy, r = float(pos[k, 0]), float(pos[k, 1]), float(radius[k])
        c0, c1 = np.searchsorted(px, [cx - r, cx + r])
        r0, r1 = np.searchsorted(-py, [-(cy + r), -(cy - r)])
        if c1 <= c0 or r1 <= r0:
            continue
        gx, gy = np.meshgrid(px[c0:c1], py[r0:r1])
        inside = (gx - cx) ** 2 + (gy - cy) ** 2 < r * r
        points, forces = loads[k]
        sxx, syy, sxy = disk_stress(gx, gy, (cx, cy), r, thickness, points, forces)
        val = intensity(principal_difference(sxx, syy, sxy), thickness, fringe_value)
        patch = img[r0:r1, c0:c1]
        patch[inside] = val[inside]
    return img, (x0, x1, y0, y1)


def hertz_forces(pos, radius, segments, youngs, poisson, wall_youngs=None, wall_poisson=0.0,
                 shape="sphere", thickness=0.0032):
    """Contacts of a frame from its overlaps, with each one's elastic Hertz force (module
    docstring): a dict like ``engine.contacts.contact_forces``' (i, j, fn, x, y; j = -1 - w)."""
    from scipy.spatial import cKDTree

    pos = np.asarray(pos, float)
    radius = np.asarray(radius, float)
    alive = np.flatnonzero(np.isfinite(pos[:, 0]))
    p, r = pos[alive], radius[alive]
    pairs = cKDTree(p).query_pairs(2 * float(r.max()), output_type="ndarray") if alive.size > 1 \
        else np.zeros((0, 2), np.int64)
    a, b = pairs[:, 0], pairs[:, 1]
    d = np.hypot(*(p[b] - p[a]).T)
    alpha = r[a] + r[b] - d
    touch = alpha > 0
    a, b, d, alpha = a[touch], b[touch], d[touch], alpha[touch]
    e_pp = youngs / (2 * (1 - poisson ** 2))
    e_pw = 1.0 / ((1 - poisson ** 2) / youngs + (0.0 if wall_youngs is None else (1 - wall_poisson ** 2) / wall_youngs))

    def law(e_star, r_star, r_sum, overlap):
        if shape == "disk":
            return line_contact_forces(overlap, e_star, thickness, r_sum)
        return 4.0 / 3.0 * e_star * np.sqrt(r_star) * overlap ** 1.5

    point = p[a] + (p[b] - p[a]) * ((r[a] - alpha / 2) / d)[:, None]  # mid-overlap
    out = {"i": [alive[a]], "j": [alive[b]],
           "fn": [law(e_pp, r[a] * r[b] / (r[a] + r[b]), r[a] + r[b], alpha)],
           "x": [point[:, 0]], "y": [point[:, 1]]}
    for w, (sx0, sy0, sx1, sy1) in enumerate(np.asarray(segments, float)):
        ux, uy = sx1 - sx0, sy1 - sy0
        s = np.clip(((p[:, 0] - sx0) * ux + (p[:, 1] - sy0) * uy) / (ux * ux + uy * uy), 0.0, 1.0)
        qx, qy = sx0 + s * ux, sy0 + s * uy
        dist = np.hypot(p[:, 0] - qx, p[:, 1] - qy)
        hit = np.flatnonzero(dist < r)
        out["i"].append(alive[hit])
        out["j"].append(np.full(hit.size, -1 - w))
        out["fn"].append(law(e_pw, r[hit], r[hit], r[hit] - dist[hit]))
        out["x"].append(qx[hit])
        out["y"].append(qy[hit])
    return {k: np.concatenate(v) for k, v in out.items()}


def scene_material(cfg):
    """(youngs, poisson, wall youngs, wall poisson, shape, thickness) of a resolved scene; the
    thickness is the experiment's sheet's for spheres too (the picture is of disks)."""
    walls = cfg.get("walls", {})
    part = cfg["particles"]
    return (cfg["material"]["youngs"], cfg["material"]["poisson"], walls.get("youngs"),
            walls.get("poisson", 0.0), part.get("shape", "sphere"), part.get("thickness", 0.0032))


def movie_fringe_value(ds, frames, radius, segments, material, sample=20):
    """The default fringe value of a movie: ``fringe_value_for`` the 99th percentile of the
    contact forces over up to ``sample`` of its ``frames`` (evenly spread), at the mean diameter."""
    from ..io.netcdf import positions

    pick = np.unique(np.linspace(0, len(frames) - 1, min(sample, len(frames))).round().astype(int))
    forces = [hertz_forces(positions(ds, frames[k]), radius, segments, *material)["fn"] for k in pick]
    forces = np.concatenate(forces) if forces else np.zeros(0)
    ref = float(np.percentile(forces, REFERENCE_PERCENTILE)) if forces.size else 1.0
    return fringe_value_for(ref if ref > 0 else 1.0, 2 * float(np.mean(radius)))
