"""Local clean-up of a triangle mesh before simulation: collapse edges that are much shorter than
their surroundings (MakeHuman's edge loops converge at the mouth's corners, leaving edges of
0.3-0.6 mm among 2-3 mm ones, and a spring-mass skin concentrates the strain of an opening
mouth on them).
"""

from __future__ import annotations

import numpy as np


def collapse_short_edges(points: np.ndarray, triangles: np.ndarray, min_len_m: float,
                         where: np.ndarray, fixed: np.ndarray, max_passes: int = 50):
    """Collapse, shortest first, the edges shorter than ``min_len_m`` whose ends are both
    ``where`` (n,) bool; ``fixed`` (n,) bool vertices keep their place (the other end moves onto
    them). A collapse is skipped when it would make the mesh non-manifold (the link condition),
    join two boundary vertices across the inside, or turn a triangle over.

    Returns (points, triangles, old-to-new vertex index (n,), -1 for removed vertices)."""
    pts = np.asarray(points, dtype=float).copy()
    tri = np.asarray(triangles, dtype=np.int64).copy()
    n = len(pts)
    alive_tri = np.ones(len(tri), dtype=bool)
    merged = np.arange(n)
    for _ in range(max_passes):
        changed = False
        t = tri[alive_tri]
        e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
        edges, count = np.unique(e, axis=0, return_counts=True)
        boundary_edge = {tuple(x) for x in edges[count == 1]}
        on_boundary = np.zeros(n, dtype=bool)
        on_boundary[edges[count == 1].ravel()] = True
        length = np.linalg.norm(pts[edges[:, 0]] - pts[edges[:, 1]], axis=1)
        cand = np.flatnonzero((length < min_len_m) & where[edges[:, 0]] & where[edges[:, 1]])
        touched = np.zeros(n, dtype=bool)
        vt = _vertex_triangles(tri, alive_tri, n)
        for k in cand[np.argsort(length[cand])]:
            a, b = (int(v) for v in edges[k])
            if touched[a] or touched[b] or (fixed[a] and fixed[b]):
                continue
            if fixed[a] or (on_boundary[a] and not on_boundary[b]):
                keep, drop = a, b
            else:
                keep, drop = b, a
            is_bedge = (min(a, b), max(a, b)) in boundary_edge
            if on_boundary[a] and on_boundary[b] and not is_bedge:
                continue  # would pinch the surface at a boundary
            ring_keep = _ring(tri, vt[keep])
            ring_drop = _ring(tri, vt[drop])
            shared = (ring_keep & ring_drop) - {a, b}
            if len(shared) != (1 if is_bedge else 2):
                continue  # the link condition
            target = pts[keep] if (fixed[keep] or on_boundary[keep] and not on_boundary[drop]) else 0.5 * (pts[a] + pts[b])
            if not _keeps_orientation(pts, tri, vt[keep] | vt[drop], keep, drop, target):
                continue
            for f in vt[drop]:
                if keep in tri[f]:
                    alive_tri[f] = False
                else:
                    tri[f][tri[f] == drop] = keep
            vt[keep] = {f for f in (vt[keep] | vt[drop]) if alive_tri[f]}
            vt[drop] = set()
            pts[keep] = target
            merged[merged == drop] = keep
            touched[[a, b]] = True
            touched[list(ring_keep | ring_drop)] = True
            changed = True
        if not changed:
            break
    tri = tri[alive_tri]
    used = np.unique(tri)
    new = np.full(n, -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    return pts[used], new[tri], new[merged]


def _vertex_triangles(tri: np.ndarray, alive: np.ndarray, n: int) -> list[set]:
    out = [set() for _ in range(n)]
    for f in np.flatnonzero(alive):
        for v in tri[f]:
            out[int(v)].add(int(f))
    return out


def _ring(tri: np.ndarray, faces: set) -> set:
    return {int(v) for f in faces for v in tri[f]}


def _keeps_orientation(pts, tri, faces, keep, drop, target) -> bool:
    """No triangle left by the collapse turns by more than 90 degrees."""
    for f in faces:
        t = tri[f]
        if keep in t and drop in t:
            continue
        before = pts[t]
        after = before.copy()
        after[(t == keep) | (t == drop)] = target
        n0 = np.cross(before[1] - before[0], before[2] - before[0])
        n1 = np.cross(after[1] - after[0], after[2] - after[0])
        if np.dot(n0, n1) <= 0.1 * np.linalg.norm(n0) * np.linalg.norm(n1):
            return False
    return True
