"""The eyes of an imported head: a sphere fitted to the eye's points and an eyeball drawn on it
(sclera, iris, pupil as per-point colours). Pure numerics."""

from __future__ import annotations

import numpy as np

from animajaw.skin.anatomy import _sphere_grid


def eyeball(centre: np.ndarray, radius: float, gaze: np.ndarray, iris_rgb=(70, 96, 120),
            n_u: int = 40, n_v: int = 26):
    """An eyeball with per-point colours (points, triangles, rgb (n, 3) uint8): white sclera, an
    iris of half-angle 26 degrees about ``gaze`` with a darker rim, and a black pupil of 8."""
    u, v, tris = _sphere_grid(n_u, n_v)
    d = np.column_stack([np.sin(v) * np.cos(u), np.cos(v), np.sin(v) * np.sin(u)])
    g = np.asarray(gaze, dtype=float)
    g /= np.linalg.norm(g)
    # the grid's pole on the gaze: rotate +y onto g
    axis = np.cross([0.0, 1.0, 0.0], g)
    s, c = np.linalg.norm(axis), float(np.dot([0.0, 1.0, 0.0], g))
    if s > 1e-9:
        k = axis / s
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rot = np.eye(3) + s * kx + (1 - c) * kx @ kx
        d = d @ rot.T
    angle = np.degrees(np.arccos(np.clip(d @ g, -1.0, 1.0)))
    # a cornea bulge over the iris
    r = radius * (1.0 + 0.06 * np.clip(1.0 - angle / 30.0, 0.0, 1.0) ** 2)
    rgb = np.tile(np.array([238, 234, 228], dtype=float), (len(d), 1))
    iris = np.asarray(iris_rgb, dtype=float)
    rgb[angle < 27.0] = 0.55 * iris
    rgb[angle < 25.0] = iris
    rgb[angle < 14.0] = 0.75 * iris
    rgb[angle < 8.0] = (12, 10, 10)
    return centre + r[:, None] * d, tris, np.clip(rgb, 0, 255).astype(np.uint8)


def fit_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares sphere (centre, radius) through ``points`` (k, 3)."""
    p = np.asarray(points, dtype=float)
    a = np.column_stack([2 * p, np.ones(len(p))])
    b = np.sum(p * p, axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    centre = sol[:3]
    return centre, float(np.sqrt(sol[3] + centre @ centre))
