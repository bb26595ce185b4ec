"""The face: skin surface, regions, inner layer (anchors), kinematic weights, bones.

``Face.default(n_nodes)`` is the shipped MakeHuman head (read by ``mesh_io``, refined to the
resolution asked for); ``Face.procedural(n_nodes)`` the procedural head of ``headgen``;
``Face.from_surface(...)`` wraps any triangle mesh with region labels (a user's sculpted skin,
see ``animajaw.skin.mesh_io``).

The inner layer is the skin offset inwards along the vertex normals by ``inner_depth_m``: one
anchor per skin node. It is split along the mouth: anchors of the upper face, upper lip and
held skin are fixed to the skull, those of the lower face and lower lip move rigidly with the
lower jaw, with the jaw weight blended between (``jaw_field``, ``regions.harmonic_jaw_weights``);
each corner of the mouth (``modiolus``) moves as one unit. The Adam's-apple patch and the
anchors around it move with the throat channel. ``bones`` are the rigid parts (jaw bones,
teeth, gums, tongue, eyes, the mouth's lining), each carried by the skull or the jaw.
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
    uniq, count = R.edges_of(triangles, return_counts=True)
    out = np.zeros(n_nodes, dtype=bool)
    out[uniq[count == 1].ravel()] = True
    return out


@dataclass(frozen=True)
class Face:
    """A face ready for simulation. Arrays are indexed by skin node (n nodes).

    points_m (n, 3): skin at rest; triangles (F, 3); labels (n,) region codes; rim (n,) bool:
    outer boundary and held nodes, kinematic (by skull, jaw or torso per their weights);
    modiolus (n,) bool: the mouth's corners, kinematic with their anchors (``modiolus``);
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
    modiolus: np.ndarray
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

    def jaw_field(self, lip_values: tuple[float, float] | None = None) -> np.ndarray:
        """The anchors' jaw weights with the lips held at ``lip_values`` (upper, lower), e.g.
        the chewing mode's rigid lips; None gives ``jaw_weight``."""
        if lip_values is None:
            return self.jaw_weight
        return jaw_field(self.points_m, self.triangles, self.labels, self.rim, self.lip_pairs,
                         self.area_m2, R.adjacency(self.n_nodes, self.edges), self.median_edge_m,
                         self.params, lip_values, self.modiolus)

    def region(self, name: str) -> np.ndarray:
        """Indices of the nodes of region ``name`` (see ``regions.REGION_CODES``)."""
        return np.flatnonzero(self.labels == R.REGION_CODES[name])

    @classmethod
    def default(cls, n_nodes: int = 5000, params: SkinParams | None = None) -> "Face":
        """The default head: MakeHuman's (``sim/faces/makehuman.ply``, see
        ``mesh_io.default_face``), refined by Loop subdivision to the level whose node count is
        nearest ``n_nodes``."""
        from animajaw.skin import mesh_io  # the skin's file leaf: reads the shipped head

        return mesh_io.default_face(n_nodes, params)

    @classmethod
    def procedural(cls, n_nodes: int = 5000, params: SkinParams | None = None) -> "Face":
        """The procedural head (``headgen``) with about ``n_nodes`` skin nodes."""
        head = generate_head(n_nodes)
        return cls.from_surface(
            head.points, head.triangles, head.labels, params=params, rim=head.boundary,
            bones=default_bones(), source=f"procedural head, {n_nodes} nodes requested",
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
        rim = np.asarray(rim, dtype=bool) | (lab == R.HELD)
        normals, area = vertex_normals_and_areas(pts, tri)
        edges = R.edges_of(tri)
        adj = R.adjacency(n, edges)
        edge_m = float(np.median(np.linalg.norm(pts[edges[:, 0]] - pts[edges[:, 1]], axis=1)))
        pairs = _lip_pairs(pts, lab, on_boundary)
        corners = modiolus(pts, lab, on_boundary, params.modiolus_radius_m)
        jaw_w = jaw_field(pts, tri, lab, rim, pairs, area, adj, edge_m, params, corners=corners)
        throat_s, throat_a = R.throat_weights(pts, lab, adj, params.jaw_blend_radius_m, edge_m)
        centre = pts[pairs.ravel()].mean(axis=0)
        return cls(
            points_m=pts, triangles=tri, labels=lab, rim=rim,
            anchors_m=pts - params.inner_depth_m * inner_normals(normals, adj, params.inner_smoothing_m, edge_m),
            normals=normals, area_m2=area, modiolus=corners,
            jaw_weight=jaw_w, throat_skin_weight=throat_s, throat_anchor_weight=throat_a,
            lip_pairs=pairs, mouth_centre_m=centre, pivot_m=np.asarray(pivot_m, dtype=float),
            edges=edges, params=params, bones=list(bones or []), source=source,
        )


def modiolus(points: np.ndarray, labels: np.ndarray, on_boundary: np.ndarray, radius_m: float) -> np.ndarray:
    """(n,) bool: the skin within ``radius_m`` of the mouth slit's two corners (its lateral
    extremes). At each corner the muscles of the lips and cheek meet in a firm knot, the
    modiolus; held with its anchors it gives the slit a blunt end of a fixed size. Left free,
    the slit's sharp tip takes the whole opening of the mouth on its last few triangles, the
    more so the finer the mesh."""
    lips = np.flatnonzero(on_boundary & np.isin(labels, (R.UPPER_LIP, R.LOWER_LIP)))
    if lips.size == 0 or radius_m <= 0:
        return np.zeros(len(points), dtype=bool)
    x = points[lips, 0]
    corners = points[lips[[int(np.argmin(x)), int(np.argmax(x))]]]
    d = np.min(np.linalg.norm(points[:, None, :] - corners[None, :, :], axis=2), axis=1)
    return d <= radius_m


def jaw_field(points, triangles, labels, rim, lip_pairs, area, adj, edge_m, params: SkinParams,
              lip_values: tuple[float, float] | None = None, corners: np.ndarray | None = None) -> np.ndarray:
    """The anchors' jaw weights (n,): ``regions.harmonic_jaw_weights`` (the lips pulled to 0
    and 1, or held at ``lip_values``), then smoothed over ``params.jaw_weight_smoothing_m``
    with the rim (and held lips) kept: the harmonic field has kinks where its constraints end,
    and the skin over such a kink folded at wide opening on finer faces. Each modiolus
    (``corners``, the two clusters) takes one weight: its tiny triangles would turn over under
    the differential rotation of even a slight gradient."""
    ties = R.lip_ties(points, lip_pairs, len(points), params.lip_tie_fraction)
    lap = cotangent_laplacian(points, triangles)
    groups = _clusters(points, corners)
    w = R.harmonic_jaw_weights(points, lap, labels, rim, ties, lip_pairs, params.lip_tie_fraction,
                               params.jaw_band_in_m, params.jaw_blend_radius_m, area,
                               params.throat_decay_m, lip_values, params.chewing_lip_band_m, groups)
    if params.jaw_weight_smoothing_m > 0:
        keep = np.asarray(rim, dtype=bool)
        if lip_values is not None:
            keep = keep | np.isin(labels, (R.UPPER_LIP, R.LOWER_LIP))
        if corners is not None:
            keep = keep | corners
        links = adj + ties if lip_values is None else adj
        pull = None if lip_values is not None else R.lip_pull(points, labels, lip_pairs, params.lip_tie_fraction)
        w = R.diffuse(w, links, params.jaw_weight_smoothing_m, edge_m, fixed=keep, pull=pull)
    return np.clip(w, 0.0, 1.0)


def _clusters(points: np.ndarray, mask: np.ndarray | None) -> list:
    """The nodes of ``mask`` split by side (x < 0, x >= 0): the two modioli."""
    if mask is None or not np.any(mask):
        return []
    idx = np.flatnonzero(mask)
    return [g for g in (idx[points[idx, 0] < 0], idx[points[idx, 0] >= 0]) if g.size]


def inner_normals(normals: np.ndarray, adj, radius_m: float, edge_m: float) -> np.ndarray:
    """Unit directions (n, 3) along which the inner layer is offset: the vertex normals
    smoothed over ``radius_m`` (unchanged for 0).

    An offset along the skin's own normals shrinks a triangle by (1 - d k1)(1 - d k2) for
    depth d and principal curvatures k1, k2: where the curvature radius nears d (chin, lips,
    nose) the inner layer's triangles shrink to slivers, and a sliver turns over under the small
    differential rotation of the jaw blend, taking the skin with it. Smoothed normals offset a
    smoother surface."""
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


def closed_surface(points: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The skin closed over its openings (the mouth slit, the cut at the neck): each boundary
    loop capped by a fan, wound like the triangles beside it, from a point level with the loop's
    front (+z) above its centroid: the cap over a mouth, whose slit curves back to its corners,
    then bulges forward as the lips do, and what lies behind the lips is inside. Inside and
    outside of the head are then defined everywhere (a signed distance to the skin needs it)."""
    tri = np.asarray(triangles, dtype=np.int64)
    half = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    key = np.sort(half, axis=1)
    _, inverse, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    directed = half[count[inverse.reshape(-1)] == 1]  # boundary edges as the triangles run them
    nxt = {int(a): int(b) for a, b in directed}
    pts = [np.asarray(points, dtype=float)]
    caps = []
    seen: set[int] = set()
    n = len(points)
    for start in nxt:
        if start in seen:
            continue
        loop = [start]
        seen.add(start)
        while nxt[loop[-1]] != start:
            loop.append(nxt[loop[-1]])
            seen.add(loop[-1])
        centre = n + len(caps)
        apex = points[loop].mean(axis=0)
        apex[2] = points[loop, 2].max()
        pts.append(apex[None, :])
        # the triangles run a boundary edge a -> b; the cap must run it b -> a
        caps.append(np.column_stack([np.roll(loop, -1), loop, np.full(len(loop), centre)]))
    if not caps:
        return np.asarray(points, dtype=float), tri
    return np.vstack(pts), np.vstack([tri, *caps])
