"""Procedural default head: a lofted face-and-throat surface in the head frame, any resolution.

The surface is a grid over (row u, column phi). Each row is a horizontal-ish cross-section that
joins a point of the mid-sagittal profile (forehead, brow, nose base, mouth, chin, under the
chin, throat) to a side profile (in front of the ears, the jaw angle, the side of the neck);
phi runs from -100 to +100 degrees around the head. Facial features (nose, eye sockets and
lids, brow, cheekbones, lips, mouth corners, chin, Adam's apple) are smooth bumps displacing the
front of that loft. The mouth is an explicit slit: the mouth row's vertices between the corners
are duplicated, the upper copies belong to the upper lip's triangles and the lower copies to
the lower lip's, and they meet in single vertices at the two corners.

Dimensions follow an adult head (metres): condyles at x = +-50 mm on the origin, incisors about
95 mm from the hinge axis, mouth line at y = -40 mm, chin at y = -70 mm, Adam's apple at
y = -132 mm. Shapes only; no scan or third-party mesh is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from animajaw.skin import regions as R

# Profile keys, top to bottom: midline (y, z), side (y, z) at phi = +-90 deg, half-width a.
_KEYS = np.array(
    [
        # y_mid,  z_mid,  y_side, z_side,   a
        [0.110, 0.040, 0.110, -0.010, 0.062],  # top of the forehead
        [0.085, 0.072, 0.085, -0.012, 0.068],
        [0.050, 0.088, 0.050, -0.012, 0.071],  # brow
        [0.025, 0.086, 0.025, -0.012, 0.073],  # eyes
        [0.000, 0.090, 0.000, -0.012, 0.073],  # cheekbones
        [-0.022, 0.094, -0.022, -0.012, 0.071],  # nose base
        [-0.040, 0.096, -0.038, -0.012, 0.067],  # mouth line
        [-0.055, 0.093, -0.050, -0.012, 0.062],  # labiomental fold
        [-0.070, 0.094, -0.060, -0.012, 0.058],  # chin
        [-0.086, 0.082, -0.068, -0.010, 0.055],  # under the chin, front
        [-0.094, 0.062, -0.082, -0.008, 0.053],
        [-0.100, 0.044, -0.096, -0.006, 0.051],  # neck-chin angle
        [-0.135, 0.046, -0.128, -0.005, 0.050],  # Adam's apple height
        [-0.190, 0.044, -0.190, -0.005, 0.052],  # base of the neck
    ]
)
_MOUTH_KEY, _JAW_KEY, _NECK_KEY = 6, 9, 11
# The lower face (carried by the jaw) ends at the mandible's lower border, the jaw key; the soft
# floor under the chin belongs to the throat and takes a blended share of the jaw's motion. When
# it ended at the neck-chin angle instead, the chin swinging back at wide opening would crush
# the skin at that angle into folds.
_LOWER_FACE_END_KEY = _JAW_KEY
PHI_MAX_RAD = np.deg2rad(100.0)
MOUTH_HALF_WIDTH_M = 0.025
LIP_REST_GAP_M = 0.0005
LOWER_FACE_EXTENT_DEG = 75.0  # the lower face ends well before the held rim


@dataclass(frozen=True)
class HeadSurface:
    """The generated skin surface. points (n, 3) m; triangles (F, 3); labels (n,) region codes;
    boundary (n,) bool: outer rim nodes (top, sides, base of neck) held by skull or torso."""

    points: np.ndarray
    triangles: np.ndarray
    labels: np.ndarray
    boundary: np.ndarray


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _gauss(x, y, x0, y0, sx, sy):
    return np.exp(-0.5 * (((x - x0) / sx) ** 2 + ((y - y0) / sy) ** 2))


def _features(x, y):
    """Front displacement (m) of the facial features at base-surface coordinates (x, y)."""
    ax = np.abs(x)
    # nose: a ridge growing from the nasion to the tip, ending at the base (subnasale)
    down = _smoothstep((0.032 - y) / 0.042)
    cut = np.where(y > -0.010, 1.0, _smoothstep((y + 0.022) / 0.012))
    width = 0.0055 + 0.0065 * down
    d = 0.022 * down * cut * np.exp(-0.5 * (x / width) ** 2)
    d += 0.007 * _gauss(ax, y, 0.014, -0.016, 0.006, 0.005)  # alae
    d += -0.009 * _gauss(ax, y, 0.032, 0.028, 0.012, 0.010)  # eye sockets
    d += 0.0055 * _gauss(ax, y, 0.032, 0.026, 0.009, 0.006)  # closed lids
    d += 0.004 * _gauss(ax, y, 0.030, 0.047, 0.016, 0.006)  # brow ridge
    d += 0.006 * _gauss(ax, y, 0.050, 0.006, 0.014, 0.012)  # cheekbones
    d += -0.003 * _gauss(ax, y, 0.045, -0.035, 0.012, 0.012)  # cheek hollow
    d += 0.003 * _gauss(x, y, 0.0, -0.030, 0.020, 0.008)  # upper lip body
    d += 0.0045 * _gauss(x, y, 0.0, -0.0355, 0.016, 0.0035)  # upper vermilion
    d += -0.0012 * _gauss(x, y, 0.0, -0.028, 0.003, 0.004)  # philtrum
    d += 0.005 * _gauss(x, y, 0.0, -0.0455, 0.015, 0.0042)  # lower vermilion
    d += -0.003 * _gauss(ax, y, 0.026, -0.040, 0.004, 0.005)  # mouth corners
    d += -0.002 * _gauss(x, y, 0.0, -0.055, 0.015, 0.004)  # labiomental fold
    d += 0.007 * _gauss(x, y, 0.0, -0.072, 0.016, 0.010)  # chin
    d += 0.008 * _gauss(x, y, 0.0, -0.132, 0.008, 0.012)  # Adam's apple
    return d


def _profile():
    """Key parameter u_k (midline chord length, normalised) and interpolators of the keys."""
    seg = np.hypot(np.diff(_KEYS[:, 0]), np.diff(_KEYS[:, 1]))
    u = np.concatenate([[0.0], np.cumsum(seg)])
    length = u[-1]
    u /= length
    return u, PchipInterpolator(u, _KEYS, axis=0), length


def _grid_size(n_nodes: int, length_m: float):
    width_m = 2 * PHI_MAX_RAD * 0.068
    n_rows = max(12, int(round(np.sqrt(n_nodes * length_m / width_m))))
    n_cols = max(13, int(round(n_nodes / n_rows)))
    return n_rows, n_cols | 1  # odd: a centre column on the midline


def generate_head(n_nodes: int = 5000) -> HeadSurface:
    """The default head surface with about ``n_nodes`` skin nodes (ValueError below 300)."""
    if n_nodes < 300:
        raise ValueError(f"generate_head: n_nodes = {n_nodes}: expected at least 300")
    u_keys, keys_at, length = _profile()
    n_rows, n_cols = _grid_size(n_nodes, length)
    # rows evenly spaced above and below the mouth row, which lies exactly on the mouth key
    # (snapping the nearest row of one even spacing onto it left a row as close as 0.5 of the
    # spacing beside the slit, whose short edges carried the largest stretch of the face)
    u_mouth = u_keys[_MOUTH_KEY]
    r_mouth = int(round(u_mouth * (n_rows - 1)))
    u = np.concatenate([np.linspace(0.0, u_mouth, r_mouth + 1), np.linspace(u_mouth, 1.0, n_rows - r_mouth)[1:]])
    phi = np.linspace(-PHI_MAX_RAD, PHI_MAX_RAD, n_cols)
    phi = 0.5 * (phi - phi[::-1])  # exactly mirror-symmetric, so labels are too
    k = keys_at(u)  # (rows, 5)
    c = np.cos(phi)[None, :]
    front = np.clip(c, 0.0, 1.0)
    y = k[:, 2:3] + (k[:, 0:1] - k[:, 2:3]) * front
    depth = k[:, 1:2] - k[:, 3:4]
    z = k[:, 3:4] + depth * (c + 0.15 * c * (1.0 - c * c))
    x = k[:, 4:5] * np.sin(phi)[None, :] * np.ones_like(y)
    bump = _features(x, y) * front
    x = x + bump * np.sin(phi)[None, :]
    z = z + bump * c
    grid = np.stack([x, y, z], axis=-1)  # (rows, cols, 3)

    index = np.arange(n_rows * n_cols).reshape(n_rows, n_cols)
    points = grid.reshape(-1, 3).copy()
    half_angle = np.arcsin(MOUTH_HALF_WIDTH_M / k[r_mouth, 4])
    slit_cols = np.flatnonzero(np.abs(phi) < half_angle - 1e-9)
    if slit_cols.size < 3:
        raise ValueError(f"generate_head: n_nodes = {n_nodes}: too coarse for a mouth")
    # lower copies of the slit vertices; open the slit slightly so lips have a rest gap
    lower_index = index.copy()
    n_grid = points.shape[0]
    lower_index[r_mouth, slit_cols] = n_grid + np.arange(slit_cols.size)
    taper = 1.0 - (phi[slit_cols] / half_angle) ** 2
    upper_ids = index[r_mouth, slit_cols]
    lower_pts = points[upper_ids].copy()
    points[upper_ids, 1] += 0.5 * LIP_REST_GAP_M * taper
    lower_pts[:, 1] -= 0.5 * LIP_REST_GAP_M * taper
    points = np.vstack([points, lower_pts])

    triangles = _triangulate(index, lower_index, r_mouth, n_rows, n_cols)
    labels = _labels(points, grid, u, u_keys, phi, r_mouth, n_grid, half_angle)
    boundary = np.zeros(points.shape[0], dtype=bool)
    boundary[index[0]] = boundary[index[-1]] = True
    boundary[index[:, 0]] = boundary[index[:, -1]] = True
    return HeadSurface(points, triangles, labels, boundary)


def _triangulate(index, lower_index, r_mouth, n_rows, n_cols):
    """Two triangles per quad, mirror-symmetric diagonals (left half one way, right the other).

    Quads whose top edge lies on the mouth row use the upper copies; quads whose bottom edge
    lies on it use the lower copies, which is what opens the slit."""
    tris = []
    mid = (n_cols - 1) // 2
    for i in range(n_rows - 1):
        top = lower_index[i] if i == r_mouth else index[i]
        bot = index[i + 1]
        for j in range(n_cols - 1):
            a, b, cc, d = top[j], top[j + 1], bot[j], bot[j + 1]
            # outward normals point +z on the front: order (a, c, b) is counter-clockwise
            if j < mid:
                tris += [(a, cc, d), (a, d, b)]
            else:
                tris += [(a, cc, b), (b, cc, d)]
    return np.asarray(tris, dtype=np.int64)


def _labels(points, grid, u, u_keys, phi, r_mouth, n_grid, half_angle):
    n_rows, n_cols = grid.shape[:2]
    rows = np.repeat(np.arange(n_rows), n_cols)
    rows = np.concatenate([rows, np.full(points.shape[0] - n_grid, r_mouth)])
    cols_phi = np.concatenate([np.tile(phi, n_rows), np.zeros(points.shape[0] - n_grid)])
    cols_phi[n_grid:] = np.arctan2(points[n_grid:, 0], points[n_grid:, 2])
    is_lower_copy = np.arange(points.shape[0]) >= n_grid
    uu = u[rows]
    x, y = points[:, 0], points[:, 1]
    y_mouth = float(grid[r_mouth, n_cols // 2, 1])

    # the lower face's boundary: the mouth line between the corners, then a line rising
    # laterally from each corner to the jaw line (row of the jaw key) at LOWER_FACE_EXTENT_DEG
    a_phi = np.abs(cols_phi)
    ramp = np.clip((a_phi - half_angle) / (np.deg2rad(LOWER_FACE_EXTENT_DEG) - half_angle), 0.0, 1.0)
    u_top = u_keys[_MOUTH_KEY] + ramp * (u_keys[_JAW_KEY] - u_keys[_MOUTH_KEY])
    below_mouth = (uu > u_keys[_MOUTH_KEY]) | is_lower_copy
    lower = below_mouth & (uu >= u_top - 1e-12) & (uu < u_keys[_LOWER_FACE_END_KEY]) & (a_phi < np.deg2rad(LOWER_FACE_EXTENT_DEG))
    labels = np.full(points.shape[0], R.UPPER_FACE, dtype=np.int64)
    labels[lower] = R.LOWER_FACE
    labels[(uu >= u_keys[_LOWER_FACE_END_KEY]) | ((uu > u_keys[_JAW_KEY]) & ~lower)] = R.THROAT
    lip_e = (x / 0.029) ** 2 + ((y - y_mouth) / 0.011) ** 2 <= 1.0
    labels[lip_e & ~below_mouth & (uu >= u_keys[_MOUTH_KEY] - 0.08)] = R.UPPER_LIP
    labels[lip_e & below_mouth & (uu <= u_keys[_MOUTH_KEY] + 0.08)] = R.LOWER_LIP
    apple = (x / 0.013) ** 2 + ((y + 0.132) / 0.016) ** 2 <= 1.0
    labels[apple & (labels == R.THROAT) & (points[:, 2] > 0)] = R.ADAMS_APPLE
    return labels
