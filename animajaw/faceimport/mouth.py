"""The lip slit of MakeHuman's closed body mesh: cut along the lips' contact, then closed.

``cut_slit`` takes the mouth's pouch off the body along the edge loop where the lips touch
(``makehuman``'s module docstring, step 2); ``close_slit`` brings the slit's two halves together
as closed lips lie.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animajaw.errors import DataFileError
from animajaw.faceimport import topology as T

INNER_LIP_ROWS = 0


@dataclass
class SlitCut:
    """The skin's quads after the cut, the pouch's quads (the lining), and the slit's two halves
    (ordered corner to corner; both start and end at the shared corner vertices)."""

    skin_quads: np.ndarray
    pouch_quads: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    contact: np.ndarray


def cut_slit(points: np.ndarray, quads: np.ndarray, teeth_pts: np.ndarray, pouch_seed: int,
             inner_lip_rows: int = INNER_LIP_ROWS, path: str = "") -> SlitCut:
    """Cut the mouth pouch off the closed body mesh along the lips' contact (module docstring).

    points (n, 3) m; quads (F, 4); teeth_pts: the teeth helpers' vertices (where the mouth is);
    pouch_seed: a body vertex inside the mouth. DataFileError when the lips' contact cannot be
    found as a closed edge loop or the pouch does not come off in one piece."""
    topo = T.QuadTopology(quads, len(points))
    used = np.unique(quads)
    scale = float(np.ptp(points[used], axis=0).max())
    lo, hi = teeth_pts[:, 1].min(), teeth_pts[:, 1].max()
    front = teeth_pts[:, 2].max()
    mid = T.midline(points, used, 1e-6 * scale)
    lips = mid[(points[mid, 1] >= lo) & (points[mid, 1] <= hi) & (points[mid, 2] >= front - 0.005)]
    pairs = []
    for i in lips:
        for j in lips:
            if points[i, 1] > points[j, 1] and not topo.share_face(int(i), int(j)):
                pairs.append((float(np.linalg.norm(points[i] - points[j])), int(i), int(j)))
    loop = None
    for _, up_mid, low_mid in sorted(pairs):  # the closest facing pair whose edge loop joins them
        lateral = [int(v) for v in topo.neighbours(up_mid)
                   if abs(points[v, 1] - points[up_mid, 1]) < abs(points[v, 0])]
        candidate = topo.edge_loop(up_mid, lateral[0]) if lateral else None
        if candidate is not None and low_mid in candidate:
            loop = candidate
            break
    if loop is None:
        raise DataFileError(path, "mouth", f"{len(lips)} midline lip vertices",
                            "a closed edge loop where the upper and lower lip meet (the mouth's contact)")
    on_loop = np.zeros(len(points), dtype=bool)
    on_loop[loop] = True
    pouch = T.component_of(topo.adj, pouch_seed, on_loop)
    top = used[np.argmax(points[used, 1])]
    if pouch[top]:
        raise DataFileError(path, "mouth", "contact loop", "a loop that separates the mouth's inside from the head")
    # keep inner_lip_rows rings of the pouch with the skin
    ring = on_loop.copy()
    kept = on_loop.copy()
    for _ in range(inner_lip_rows):
        ring = ((topo.adj @ ring.astype(float)) > 0) & pouch & ~kept
        kept |= ring
    drop = pouch & ~kept
    bad = np.any(drop[quads], axis=1)
    skin_quads, pouch_quads = quads[~bad], quads[bad]
    loops = T.boundary_loops(skin_quads)
    if len(loops) != 1:
        raise DataFileError(path, "mouth", f"{len(loops)} boundary loops after the cut", "one slit")
    slit = loops[0]
    upper, lower = _halves(points, slit)
    return SlitCut(skin_quads, pouch_quads, upper, lower, loop)


def _halves(points: np.ndarray, loop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a closed slit loop at its two lateral extremes (the mouth's corners) into the upper
    and the lower half, each ordered from the -x corner to the +x corner, corners included."""
    x = points[loop, 0]
    a, b = int(np.argmin(x)), int(np.argmax(x))
    rolled = np.roll(loop, -a)
    k = (b - a) % len(loop)
    first, second = rolled[: k + 1], np.concatenate([rolled[k:], rolled[:1]])[::-1]
    if points[first, 1].mean() >= points[second, 1].mean():
        return first, second
    return second, first


#: the closed lips' slit: the upper lip's edge is brought SLIT_DEPTH_M in front of the lower
#: lip's and SLIT_GAP_M above it (MakeHuman's lips part by 0.7-1.5 mm along their contact, a
#: light seam on a closed mouth where the teeth showed through): as imported no line of sight from
#: the front passes between the closed lips (the pre-tensioned skin then settles with them up to
#: 1.5 mm apart: the renderer's lip faces cover that), and the slit still runs round its loop the
#: way the skin does (an upper edge below the lower one would turn the cap over the mouth inside
#: out)
SLIT_DEPTH_M = 0.0002
SLIT_GAP_M = 0.00002


def _nearest_on_polyline(p: np.ndarray, line: np.ndarray) -> np.ndarray:
    """The nearest point (k, 3) on the polyline ``line`` (m, 3) to each of ``p`` (k, 3)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.einsum("kmi,mi->km", p[:, None, :] - a[None], ab) / np.maximum(np.einsum("mi,mi->m", ab, ab), 1e-30)
    q = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    d = np.linalg.norm(q - p[:, None, :], axis=2)
    return q[np.arange(len(p)), np.argmin(d, axis=1)]


def close_slit(points: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """Close the slit's two halves (corner to corner, corners shared): each inner node of a
    half moves to the midway line between the halves, the upper half's ``SLIT_DEPTH_M`` in
    front of the lower half's and ``SLIT_GAP_M`` above it."""
    pts = points.copy()
    offset = {True: np.array([0.0, 0.5 * SLIT_GAP_M, 0.5 * SLIT_DEPTH_M]),
              False: np.array([0.0, -0.5 * SLIT_GAP_M, -0.5 * SLIT_DEPTH_M])}
    for _ in range(3):
        for this, other, is_upper in ((upper, lower, True), (lower, upper, False)):
            inner = this[1:-1]
            q = _nearest_on_polyline(pts[inner], pts[other] - offset[not is_upper])
            pts[inner] = 0.5 * (pts[inner] - offset[is_upper] + q) + offset[is_upper]
    return pts
