"""Mesh arithmetic for drawing: vertex normals of moving points, the side of a closed part
that never shows (for culling), and VTK's cell arrays."""

from __future__ import annotations

import numpy as np


def cells(polygons: np.ndarray) -> np.ndarray:
    """VTK's cell array of same-sized polygons (k, m): each row preceded by its size."""
    poly = np.asarray(polygons, dtype=np.int64)
    return np.hstack([np.full((len(poly), 1), poly.shape[1], dtype=np.int64), poly]).ravel()


def vertex_normals(points: np.ndarray, triangles: np.ndarray, sign: float = 1.0) -> np.ndarray:
    """(n, 3) unit vertex normals (area weighted) of ``points`` on ``triangles``."""
    return VertexNormals(triangles, len(points), sign)(points)


class VertexNormals:
    """Area-weighted unit vertex normals of one triangulation whose points move every frame:
    the node-by-triangle incidence is a sparse matrix built once, so a frame costs the
    triangles' cross products and one sparse product (1.6x faster than scattering with
    bincount at 15k nodes)."""

    def __init__(self, triangles: np.ndarray, n_points: int, sign: float = 1.0):
        from scipy.sparse import csr_matrix

        self.triangles = np.asarray(triangles, dtype=np.int64)
        self.sign = float(sign)
        t = len(self.triangles)
        self._corners = [np.ascontiguousarray(self.triangles[:, c]) for c in range(3)]
        self._incidence = csr_matrix((np.ones(3 * t), (self.triangles.ravel(), np.repeat(np.arange(t), 3))),
                                     shape=(int(n_points), t))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        a = p[self._corners[0]]
        e1 = p[self._corners[1]] - a
        e2 = p[self._corners[2]] - a
        tn = np.empty_like(e1)  # e1 x e2, by components (np.cross is slower)
        tn[:, 0] = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
        tn[:, 1] = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
        tn[:, 2] = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        out = np.asarray(self._incidence @ tn)
        length = np.sqrt(np.einsum("ij,ij->i", out, out))
        out *= (self.sign / np.maximum(length, 1e-300))[:, None]
        return out


def inside_faces(points: np.ndarray, triangles: np.ndarray) -> str:
    """The side of a rigid part's triangles that can never be seen from outside it, for VTK's
    culling: "back" when every piece (connected component) of the part is closed (each edge
    shared by two triangles) and wound outwards, "front" when every piece is closed and wound
    inwards, "none" otherwise (an open surface, or mixed windings: both sides may show)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    tri = np.asarray(triangles, dtype=np.int64)
    pts = np.asarray(points, dtype=float)
    half = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    _, count = np.unique(np.sort(half, axis=1), axis=0, return_counts=True)
    if len(tri) == 0 or np.any(count != 2):
        return "none"
    n = len(pts)
    links = coo_matrix((np.ones(len(half)), (half[:, 0], half[:, 1])), shape=(n, n))
    _, label = connected_components(links, directed=False)
    piece = label[tri[:, 0]]
    signs = set()
    for c in np.unique(piece):
        corners = pts[tri[piece == c]]
        rel = corners - corners.reshape(-1, 3).mean(axis=0)
        volume = np.einsum("ij,ij->", rel[:, 0], np.cross(rel[:, 1] - rel[:, 0], rel[:, 2] - rel[:, 0]))
        signs.add(bool(volume > 0))
    if len(signs) != 1:
        return "none"
    return "back" if signs.pop() else "front"
