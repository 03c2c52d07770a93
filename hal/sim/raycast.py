"""Ray-primitive intersections of the simulator's ray caster.

Each takes a ray origin ``o`` (3,) and directions ``d`` (..., 3) and returns the distance ``t``
along the ray to the first hit in front of the origin (``np.inf`` where the ray misses), plus
the outward unit normal at the hit. They work on any leading shape, so the renderer can hand
them just the pixels inside an object's image-space bounding box.
"""

from __future__ import annotations

import numba
import numpy as np


def intersect_sphere(
    o: np.ndarray, d: np.ndarray, centre: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    oc = np.asarray(o, dtype=np.float32) - np.asarray(centre, dtype=np.float32)
    b = d @ oc
    c = float(oc @ oc) - radius * radius
    disc = b * b - c
    hit = disc >= 0.0
    t = np.full(d.shape[:-1], np.inf, dtype=np.float32)
    root = np.sqrt(np.where(hit, disc, 0.0))
    t_near = -b - root
    t_far = -b + root
    t_hit = np.where(t_near > 1e-6, t_near, t_far)
    ok = hit & (t_hit > 1e-6)
    t[ok] = t_hit[ok]
    p = oc + np.where(ok, t, 0.0)[..., None] * d
    return t, p / radius


def intersect_cylinder(
    o: np.ndarray,
    d: np.ndarray,
    axis: int,
    centre: tuple[float, float],
    radius: float,
    extent: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray]:
    """Side surface of a finite cylinder parallel to world ``axis`` (0 = x, 1 = y, 2 = z).

    ``centre`` gives the two other coordinates of the axis (in increasing axis order),
    ``extent`` the cylinder's range along the axis.
    """
    a, b = [i for i in range(3) if i != axis]
    oa, ob = float(o[a]) - centre[0], float(o[b]) - centre[1]
    da, db = d[..., a], d[..., b]
    qa = da * da + db * db
    qb = oa * da + ob * db
    qc = oa * oa + ob * ob - radius * radius
    disc = qb * qb - qa * qc
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        t_near = (-qb - root) / qa
        t_far = (-qb + root) / qa
    t = np.full(d.shape[:-1], np.inf, dtype=np.float32)
    normal = np.zeros(d.shape, dtype=np.float32)
    for candidate in (t_far, t_near):  # nearer one written last, so it wins
        along = float(o[axis]) + candidate * d[..., axis]
        ok = (disc >= 0.0) & (qa > 1e-12) & (candidate > 1e-6) & (along >= extent[0])
        ok &= along <= extent[1]
        ok &= candidate < t
        t = np.where(ok, candidate, t)
    hit = np.isfinite(t)
    tt = np.where(hit, t, 0.0)
    normal[..., a] = (oa + tt * da) / radius
    normal[..., b] = (ob + tt * db) / radius
    return t, normal


@numba.njit(cache=True, boundscheck=False)
def _box_kernel(o, d, lo, hi, t_out, normal_out):  # pragma: no cover - compiled
    for k in range(d.shape[0]):
        t_enter, t_exit, face, sign = -np.inf, np.inf, 0, 0.0
        for axis in range(3):
            da = d[k, axis]
            if da == 0.0:
                if o[axis] < lo[axis] or o[axis] > hi[axis]:
                    t_enter, t_exit = np.inf, -np.inf
                continue
            t1 = (lo[axis] - o[axis]) / da
            t2 = (hi[axis] - o[axis]) / da
            near, far = min(t1, t2), max(t1, t2)
            if near > t_enter:
                t_enter, face, sign = near, axis, -1.0 if da > 0 else 1.0
            t_exit = min(t_exit, far)
        if t_enter <= t_exit and t_enter > 1e-6:
            t_out[k] = t_enter
            normal_out[k, face] = sign


def intersect_box(
    o: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box (slab method), seen from outside."""
    flat = np.ascontiguousarray(d, dtype=np.float32).reshape(-1, 3)
    t = np.full(flat.shape[0], np.inf, dtype=np.float32)
    normal = np.zeros(flat.shape, dtype=np.float32)
    _box_kernel(
        np.asarray(o, dtype=np.float32),
        flat,
        np.asarray(lo, dtype=np.float32),
        np.asarray(hi, dtype=np.float32),
        t,
        normal,
    )
    return t.reshape(d.shape[:-1]), normal.reshape(d.shape)
