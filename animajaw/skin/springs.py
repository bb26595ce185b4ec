"""The spring network of the two-layer skin (the paper's Fig. 2 and section 4).

Points are indexed in one combined array: skin nodes 0..n-1, then their inner-layer anchors
n..2n-1 (anchor of skin node i is n + i). Every spring joins a skin node ``a`` to a point ``b``
(a skin node or an anchor) and obeys Hooke's law with a rest length (eq. 3).

Kinds:
- NEIGHBOUR: skin node to each mesh neighbour (keeps the skin smooth and connected);
- BEND: across each interior edge, the two vertices opposite it (the bending term that stops
  the grid-scale buckling; see ``params``);
- ANCHOR: skin node to its own anchor;
- NEIGHBOUR_ANCHOR: skin node to each neighbour's anchor (against shear and twist);
- LIP_CORNER: upper-lip to lower-lip slit nodes near the corners (keeps the lips together at
  the corners when the mouth opens, as in the paper's section 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from animajaw.skin import regions as R

NEIGHBOUR, BEND, ANCHOR, NEIGHBOUR_ANCHOR, LIP_CORNER = range(5)
KIND_NAMES = ("neighbour", "bend", "anchor", "neighbour_anchor", "lip_corner")


@dataclass(frozen=True)
class SpringNetwork:
    """m springs. a, b (m,) point indices; rest_m (m,); k_n_m (m,) stiffness; kind (m,)."""

    a: np.ndarray
    b: np.ndarray
    rest_m: np.ndarray
    k_n_m: np.ndarray
    kind: np.ndarray
    n_skin: int

    def __len__(self) -> int:
        return int(self.a.size)

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind == kind))


def flap_pairs(triangles: np.ndarray) -> np.ndarray:
    """(E_int, 2): for each interior edge, the two vertices opposite it."""
    tri = np.asarray(triangles)
    n_max = int(tri.max()) + 1
    pairs_e = [(0, 1, 2), (1, 2, 0), (2, 0, 1)]
    lo = np.concatenate([np.minimum(tri[:, i], tri[:, j]) for i, j, _ in pairs_e])
    hi = np.concatenate([np.maximum(tri[:, i], tri[:, j]) for i, j, _ in pairs_e])
    opp = np.concatenate([tri[:, k] for _, _, k in pairs_e])
    key = lo.astype(np.int64) * n_max + hi
    order = np.argsort(key, kind="stable")
    key, opp = key[order], opp[order]
    same = np.flatnonzero(key[1:] == key[:-1])
    return np.column_stack([opp[same], opp[same + 1]])


def build_springs(face) -> SpringNetwork:
    """All springs of ``face`` (an ``animajaw.skin.face.Face``) with its parameters."""
    p = face.params
    pts, n = face.points_m, face.n_nodes
    allp = np.vstack([pts, face.anchors_m])
    edges = face.edges
    deg = np.bincount(edges.ravel(), minlength=n).astype(float)
    parts = []

    def add(a, b, k, kind, rest_scale=1.0):  # rest_scale: a number or one per spring
        a = np.asarray(a, dtype=np.int64)
        b = np.asarray(b, dtype=np.int64)
        rest = rest_scale * np.linalg.norm(allp[a] - allp[b], axis=1)
        parts.append((a, b, rest, np.broadcast_to(np.asarray(k, float), a.shape).copy(),
                      np.full(a.size, kind)))

    add(edges[:, 0], edges[:, 1], p.skin_stiffness_n_m, NEIGHBOUR, pretension_ratios(face))
    flaps = flap_pairs(face.triangles)
    if p.bend_stiffness_n_m > 0 and flaps.size:
        add(flaps[:, 0], flaps[:, 1], p.bend_stiffness_n_m, BEND)
    idx = np.arange(n)
    add(idx, n + idx, p.anchor_stiffness_n_m3 * face.area_m2, ANCHOR)
    if p.neighbour_anchor_stiffness_n_m3 > 0:
        i, j = edges[:, 0], edges[:, 1]
        k_ij = p.neighbour_anchor_stiffness_n_m3 * face.area_m2[i] / deg[i]
        k_ji = p.neighbour_anchor_stiffness_n_m3 * face.area_m2[j] / deg[j]
        add(np.concatenate([i, j]), n + np.concatenate([j, i]), np.concatenate([k_ij, k_ji]),
            NEIGHBOUR_ANCHOR)
    corner = lip_corner_pairs(face)
    if p.lip_corner_stiffness_n_m > 0 and corner.size:
        add(corner[:, 0], corner[:, 1], p.lip_corner_stiffness_n_m, LIP_CORNER)
    a, b, rest, k, kind = (np.concatenate(col) for col in zip(*parts))
    for arr in (a, b, rest, k, kind):
        arr.setflags(write=False)
    return SpringNetwork(a, b, rest, k, kind, n)


def pretension_ratios(face) -> np.ndarray:
    """Rest length / initial length of each skin-skin spring (E,), in the order of ``face.edges``.

    ``params.pretension_ratio`` everywhere except around the mouth: the tension there would
    pull the free edges of the slit apart (the lips settled 3.5 mm apart at rest against the
    0.5 mm generated, measured at 5k nodes), so the lips carry none and it ramps up to the full
    pre-tension over ``params.lip_relief_m`` around them. The tension then builds up where
    anchors can hold it, and a closed mouth stays closed at rest.
    """
    p = face.params
    lips = np.isin(face.labels, (R.UPPER_LIP, R.LOWER_LIP)).astype(float)
    if p.lip_relief_m > 0 and lips.any():
        adj = R.adjacency(face.n_nodes, face.edges)
        relief = np.maximum(R.diffuse(lips, adj, p.lip_relief_m, face.median_edge_m), lips)
        relief = np.clip(relief / max(relief.max(), 1e-12), 0.0, 1.0)
    else:
        relief = np.zeros(face.n_nodes)
    edge_relief = np.maximum(relief[face.edges[:, 0]], relief[face.edges[:, 1]])
    return 1.0 - (1.0 - p.pretension_ratio) * (1.0 - edge_relief)


def lip_corner_pairs(face) -> np.ndarray:
    """Upper-lip slit nodes near a corner joined to the two nearest lower-lip slit nodes."""
    pairs = face.lip_pairs
    upper = np.unique(pairs[:, 0])
    lower = np.unique(pairs[:, 1])
    x = face.points_m[:, 0] - face.mouth_centre_m[0]
    half_width = np.abs(x[np.concatenate([upper, lower])]).max()
    near_corner = upper[np.abs(x[upper]) >= (1.0 - face.params.lip_corner_fraction) * half_width]
    if near_corner.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    k = min(2, lower.size)
    _, nearest = cKDTree(face.points_m[lower]).query(face.points_m[near_corner], k=k)
    nearest = np.asarray(nearest).reshape(near_corner.size, k)
    out = np.column_stack([np.repeat(near_corner, k), lower[nearest.ravel()]])
    keep = face.labels[out[:, 1]] == R.LOWER_LIP
    return np.unique(out[keep], axis=0)
