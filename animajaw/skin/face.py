"""The face: skin surface, regions, inner layer (anchors), kinematic weights, bones.

``Face.default(n_nodes)`` builds the procedural head; ``Face.from_surface(...)`` wraps any
triangle mesh with region labels (a user's sculpted skin, see ``animajaw.skin.mesh_io``).

The inner layer is the skin offset inwards along the vertex normals by ``inner_depth_m``: one
anchor per skin node. It is split along the mouth: anchors of the upper face, upper lip and
throat are fixed to the skull/torso, those of the lower face and lower lip move rigidly with
the lower jaw, with the jaw weight blended across the region boundaries (see
``animajaw.skin.regions``). The Adam's-apple patch and the anchors around it move with the
throat channel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from animajaw.skin import regions as R
from animajaw.skin.bones import BoneMesh, default_bones
from animajaw.skin.headgen import generate_head
from animajaw.skin.params import SkinParams


def triangle_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(F, 3) area-weighted (unnormalised, length = 2 x area) triangle normals."""
    p = points[triangles]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def cotangent_laplacian(points: np.ndarray, triangles: np.ndarray) -> sp.csr_matrix:
    """The cotangent Laplacian L (n, n) of the surface (L 1 = 0, positive semi-definite):
    weights 1/2 (cot alpha + cot beta) per edge, negative ones (obtuse triangles) clipped at 0."""
    n = len(points)
    p = points[triangles]
    rows, cols, vals = [], [], []
    for k in range(3):  # the angle at corner k weighs the opposite edge
        i, j = triangles[:, (k + 1) % 3], triangles[:, (k + 2) % 3]
        u, v = p[:, (k + 1) % 3] - p[:, k], p[:, (k + 2) % 3] - p[:, k]
        cot = np.einsum("ij,ij->i", u, v) / np.maximum(np.linalg.norm(np.cross(u, v), axis=1), 1e-18)
        rows.append(i)
        cols.append(j)
        vals.append(0.5 * np.maximum(cot, 0.0))
    off = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    off = (off + off.T).tocsr()
    return (sp.diags(np.asarray(off.sum(axis=1)).ravel()) - off).tocsr()


def vertex_normals_and_areas(points: np.ndarray, triangles: np.ndarray):
    """Unit vertex normals (n, 3) and vertex areas (n,) m^2 (a third of each incident triangle)."""
    n = len(points)
    tn = triangle_normals(points, triangles)
    tri_area = 0.5 * np.linalg.norm(tn, axis=1)
    normals = np.zeros((n, 3))
    area = np.zeros(n)
    for corner in range(3):
        np.add.at(normals, triangles[:, corner], tn)
        np.add.at(area, triangles[:, corner], tri_area / 3.0)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals / np.maximum(length, 1e-300), area


def boundary_vertices(triangles: np.ndarray, n_nodes: int) -> np.ndarray:
    """(n,) bool: vertices on an edge used by exactly one triangle."""
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    e.sort(axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    out = np.zeros(n_nodes, dtype=bool)
    out[uniq[count == 1].ravel()] = True
    return out


@dataclass(frozen=True)
class Face:
    """A face ready for simulation. Arrays are indexed by skin node (n nodes).

    points_m (n, 3): skin at rest; triangles (F, 3); labels (n,) region codes; rim (n,) bool:
    outer boundary nodes held kinematically (by skull, jaw or torso per their weights);
    anchors_m (n, 3): inner layer at rest; normals (n, 3); area_m2 (n,);
    jaw_weight (n,): 0 skull .. 1 lower jaw, for anchors and rim nodes;
    throat_skin_weight (n,), throat_anchor_weight (n,): share of the throat channel;
    lip_pairs (P, 2): (upper-lip node, lower-lip node) facing each other across the slit;
    mouth_centre_m (3,): centre of the mouth line (axis of the sealed-lip rotation);
    pivot_m (3,): hinge pivot for ``lower_jaw_transform``; bones: rigid meshes.
    """

    points_m: np.ndarray
    triangles: np.ndarray
    labels: np.ndarray
    rim: np.ndarray
    anchors_m: np.ndarray
    normals: np.ndarray
    area_m2: np.ndarray
    jaw_weight: np.ndarray
    throat_skin_weight: np.ndarray
    throat_anchor_weight: np.ndarray
    lip_pairs: np.ndarray
    mouth_centre_m: np.ndarray
    pivot_m: np.ndarray
    edges: np.ndarray
    params: SkinParams
    bones: list = field(default_factory=list)
    source: str = "default"

    @property
    def n_nodes(self) -> int:
        return int(self.points_m.shape[0])

    @property
    def median_edge_m(self) -> float:
        p = self.points_m
        return float(np.median(np.linalg.norm(p[self.edges[:, 0]] - p[self.edges[:, 1]], axis=1)))

    def region(self, name: str) -> np.ndarray:
        """Indices of the nodes of region ``name`` (see ``regions.REGION_CODES``)."""
        return np.flatnonzero(self.labels == R.REGION_CODES[name])

    @classmethod
    def default(cls, n_nodes: int = 5000, params: SkinParams | None = None) -> "Face":
        """The procedural default head with about ``n_nodes`` skin nodes."""
        head = generate_head(n_nodes)
        return cls.from_surface(
            head.points, head.triangles, head.labels, params=params, rim=head.boundary,
            bones=default_bones(), source=f"default head, {n_nodes} nodes requested",
        )

    @classmethod
    def from_surface(
        cls,
        points_m,
        triangles,
        labels,
        params: SkinParams | None = None,
        rim=None,
        bones: list[BoneMesh] | None = None,
        pivot_m=(0.0, 0.0, 0.0),
        source: str = "mesh",
    ) -> "Face":
        """Build a face from a triangle mesh with per-node region labels.

        rim: nodes held kinematically; by default the mesh boundary except the mouth slit
        (boundary nodes labelled upper or lower lip). Raises ValueError when the labels have
        no upper lip or no lower lip (the mouth) or the arrays disagree in length.
        """
        params = params or SkinParams()
        pts = np.ascontiguousarray(points_m, dtype=float)
        tri = np.ascontiguousarray(triangles, dtype=np.int64)
        lab = np.asarray(labels, dtype=np.int64).reshape(-1)
        n = len(pts)
        if lab.size != n:
            raise ValueError(f"Face: {lab.size} labels for {n} points: expected one per point")
        on_boundary = boundary_vertices(tri, n)
        lips = np.isin(lab, (R.UPPER_LIP, R.LOWER_LIP))
        if rim is None:
            rim = on_boundary & ~lips
        rim = np.asarray(rim, dtype=bool)
        normals, area = vertex_normals_and_areas(pts, tri)
        edges = R.edges_of(tri)
        adj = R.adjacency(n, edges)
        edge_m = float(np.median(np.linalg.norm(pts[edges[:, 0]] - pts[edges[:, 1]], axis=1)))
        pairs = _lip_pairs(pts, lab, on_boundary)
        ties = R.lip_ties(pts, pairs, n, params.lip_tie_fraction)
        jaw_w = R.jaw_weights(lab, adj, params.jaw_blend_radius_m, edge_m, rim, ties,
                              params.jaw_weight_smoothing_m)
        throat_s, throat_a = R.throat_weights(pts, lab, adj, params.jaw_blend_radius_m, edge_m)
        centre = pts[pairs.ravel()].mean(axis=0)
        return cls(
            points_m=pts, triangles=tri, labels=lab, rim=rim,
            anchors_m=pts - params.inner_depth_m * inner_normals(normals, adj, params.inner_smoothing_m, edge_m),
            normals=normals, area_m2=area,
            jaw_weight=jaw_w, throat_skin_weight=throat_s, throat_anchor_weight=throat_a,
            lip_pairs=pairs, mouth_centre_m=centre, pivot_m=np.asarray(pivot_m, dtype=float),
            edges=edges, params=params, bones=list(bones or []), source=source,
        )


def inner_normals(normals: np.ndarray, adj, radius_m: float, edge_m: float) -> np.ndarray:
    """Unit directions (n, 3) along which the inner layer is offset: the vertex normals
    smoothed over ``radius_m`` (unchanged for 0).

    An offset along the skin's own normals shrinks a triangle by (1 - d k1)(1 - d k2) for
    depth d and principal curvatures k1, k2: at the chin, lips and nose of the default head
    (curvature radii of 7-10 mm against d = 6 mm) the inner layer's triangles shrank to 1-4 % of
    the skin's (measured at 10k and 20k nodes), and such a sliver turns over under the small
    differential rotation of the jaw blend, taking the skin with it (folds at the chin from 30
    degrees of opening at 10k nodes). Smoothed normals offset a smoother surface."""
    if radius_m <= 0:
        return normals
    out = np.column_stack([R.diffuse(normals[:, k], adj, radius_m, edge_m) for k in range(3)])
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _lip_pairs(points: np.ndarray, labels: np.ndarray, on_boundary: np.ndarray) -> np.ndarray:
    """Pairs (upper, lower) of slit-edge nodes facing each other (nearest across the slit)."""
    upper = np.flatnonzero(on_boundary & (labels == R.UPPER_LIP))
    lower = np.flatnonzero(on_boundary & (labels == R.LOWER_LIP))
    if upper.size == 0 or lower.size == 0:
        raise ValueError(
            f"Face: mouth slit edges: {upper.size} upper-lip and {lower.size} lower-lip "
            "boundary nodes: expected both (an open mouth line between the lip regions)"
        )
    _, near_l = cKDTree(points[lower]).query(points[upper])
    _, near_u = cKDTree(points[upper]).query(points[lower])
    pairs = np.vstack([np.column_stack([upper, lower[near_l]]), np.column_stack([upper[near_u], lower])])
    return np.unique(pairs, axis=0)
