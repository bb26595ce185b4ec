"""Per-node region labels of the skin and the smooth kinematic weights derived from them.

Labels are small integers (``REGION_CODES``); a user's mesh gives them as a point-data array or
a sidecar file with either the codes or the names. The jaw weight of a node's inner-layer
anchor is 1 in the lower face and lower lip (carried rigidly by the lower jaw), 0 elsewhere
(fixed to the skull or the torso), then blended by diffusion over the mesh so that the anchors
do not jump from fixed to jaw-carried across one edge (that gave 4x spring stretch and no
convergence in the measured pitfalls). Over the throat the blend is harmonic, from the jaw
regions above to the held base and sides of the neck (see ``jaw_weights``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

UPPER_FACE = 0
LOWER_FACE = 1
UPPER_LIP = 2
LOWER_LIP = 3
THROAT = 4
ADAMS_APPLE = 5

REGION_CODES = {
    "upper_face": UPPER_FACE,
    "lower_face": LOWER_FACE,
    "upper_lip": UPPER_LIP,
    "lower_lip": LOWER_LIP,
    "throat": THROAT,
    "adams_apple": ADAMS_APPLE,
}
REGION_NAMES = {code: name for name, code in REGION_CODES.items()}

#: Regions carried by the lower jaw (jaw weight 1 before blending).
JAW_REGIONS = (LOWER_FACE, LOWER_LIP)


def edges_of(triangles: np.ndarray) -> np.ndarray:
    """Unique undirected edges (E, 2) of an (F, 3) triangle array, smaller index first."""
    tri = np.asarray(triangles)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def adjacency(n_nodes: int, edges: np.ndarray) -> sp.csr_matrix:
    """Symmetric 0/1 adjacency matrix (n, n) of the edge list."""
    ones = np.ones(len(edges))
    a = sp.coo_matrix((ones, (edges[:, 0], edges[:, 1])), shape=(n_nodes, n_nodes))
    return (a + a.T).tocsr()


def diffuse(values: np.ndarray, adj: sp.csr_matrix, radius_m: float, edge_m: float,
            fixed: np.ndarray | None = None) -> np.ndarray:
    """Smooth ``values`` (n,) by Jacobi averaging over neighbours; ``fixed`` (n,) bool nodes
    keep their values.

    Diffusion spreads about edge_m * sqrt(iterations), so the iteration count is chosen from
    the physical ``radius_m`` and the typical edge length: the blend has the same width in
    metres at every resolution.
    """
    iterations = int(np.ceil((radius_m / max(edge_m, 1e-9)) ** 2))
    deg = np.asarray(adj.sum(axis=1)).ravel()
    deg[deg == 0] = 1.0
    w = np.asarray(values, dtype=float).copy()
    keep = None if fixed is None else w[fixed].copy()
    for _ in range(iterations):
        w = 0.5 * w + 0.5 * (adj @ w) / deg
        if keep is not None:
            w[fixed] = keep
    return w


def lip_ties(points: np.ndarray, lip_pairs: np.ndarray, n_nodes: int, fraction: float) -> sp.csr_matrix:
    """Weighted links (n, n) across the mouth slit for blending, between facing upper and lower
    slit nodes: weight 1 at the corners, falling linearly to 0 at ``fraction`` of the mouth's
    half-width from each corner.

    Without them the jaw weight jumps across the slit right up to the corner vertex (upper lip
    about 0.05, lower lip 0.8), so the anchors of the two lips a few millimetres from a corner
    part by most of the jaw's motion and the skin at the tip of the slit stretched the more the
    finer the mesh (3.7x at 10k nodes, measured; a slit tip is singular). With them the lips'
    weights meet at the corners, as the modiolus, where the lip muscles join, is shared by both
    lips, and the jump grows from nothing along the slit."""
    pairs = np.asarray(lip_pairs, dtype=np.int64)
    if pairs.size == 0 or fraction <= 0:
        return sp.csr_matrix((n_nodes, n_nodes))
    x = points[:, 0] - points[pairs.ravel(), 0].mean()
    half = np.abs(x[pairs.ravel()]).max()
    from_corner = half - 0.5 * (np.abs(x[pairs[:, 0]]) + np.abs(x[pairs[:, 1]]))
    w = np.clip(1.0 - from_corner / (fraction * half), 0.0, 1.0)
    keep = w > 0
    a, b, w = pairs[keep, 0], pairs[keep, 1], w[keep]
    t = sp.coo_matrix((np.concatenate([w, w]), (np.concatenate([a, b]), np.concatenate([b, a]))),
                      shape=(n_nodes, n_nodes))
    return t.tocsr()


def jaw_weights(labels: np.ndarray, adj: sp.csr_matrix, radius_m: float, edge_m: float,
                rim: np.ndarray | None = None, ties: sp.csr_matrix | None = None,
                smooth_m: float = 0.0):
    """Anchor jaw weights (n,) in [0, 1]: 1 in the jaw regions, blended across boundaries.

    The face blends by diffusion over ``radius_m``, among the face's nodes only when the throat
    has its own blend: diffused into the throat as well, the jaw weight fell to 0.72 at the chin
    and the mandible showed through the skin under it at wide opening (6.8 mm at 35 degrees,
    5k nodes; 0.76 and at most 0.1 mm out without, after the smoothing below, measured). The throat (throat and Adam's apple labels)
    takes the harmonic interpolation between the jaw regions above it and 0 on its held ``rim``
    (the base and sides of the neck, carried by the torso): the blend is spread over the whole
    neck, as evenly as the mesh allows, instead of over the blend radius below the chin.
    ``ties`` (see ``lip_ties``) join the lips across the slit for the face's blend. Last, the
    whole field is smoothed over ``smooth_m``: the face's blend ends flat at the throat and the
    throat's starts steep, and at 20k nodes the skin folded at that kink under the chin (from
    33.5 degrees with the full lateral shift, measured; 0.015 m: from 36; 0.03 m: none). When
    the jaw opens wide the chin swings back towards the neck; a short blend there crushed the
    skin at the neck-chin angle into folds (inverted triangles from 19 degrees at 5k nodes,
    measured).
    """
    w0 = np.isin(labels, JAW_REGIONS).astype(float)
    throat = np.isin(labels, (THROAT, ADAMS_APPLE))
    links = links_all = adj if ties is None else adj + ties
    if rim is not None and throat.any():  # the throat takes its own blend below
        keep = sp.diags((~throat).astype(float))
        links = (keep @ links @ keep).tocsr()
    w = np.clip(diffuse(w0, links, radius_m, edge_m), 0.0, 1.0)
    if rim is None or not throat.any():
        return w
    held = np.asarray(rim, dtype=bool) & throat
    w[held] = 0.0
    unknown = np.flatnonzero(throat & ~held)
    known = np.flatnonzero(~(throat & ~held))
    if unknown.size == 0 or not held.any():
        return w
    lap = (sp.diags(np.asarray(adj.sum(axis=1)).ravel()) - adj).tocsr()
    a = lap[unknown][:, unknown].tocsc()
    b = -(lap[unknown][:, known] @ w[known])
    w[unknown] = spla.spsolve(a, b)
    if smooth_m > 0:  # round off the kink where the face's blend meets the throat's
        w = diffuse(w, links_all, smooth_m, edge_m, fixed=held)
    return np.clip(w, 0.0, 1.0)


def throat_weights(
    points: np.ndarray, labels: np.ndarray, adj: sp.csr_matrix, radius_m: float, edge_m: float
):
    """Weights of the throat channel: (skin (n,), anchor (n,)) in [0, 1].

    One smooth field: the patch's indicator diffused over the blend radius and scaled to 1 at
    its peak (in the patch). The anchors use it everywhere; the kinematic patch nodes use it
    too, so they move with the anchors under them (a bump confined to the patch, or a rigid
    patch, stretched the skin at its rim 2.3-2.9x for a 12 mm rise: measured).
    """
    patch = labels == ADAMS_APPLE
    if not patch.any():
        return np.zeros(len(labels)), np.zeros(len(labels))
    field = diffuse(patch.astype(float), adj, radius_m, edge_m)
    anchor = np.clip(field / field[patch].max(), 0.0, 1.0)
    skin = np.where(patch, anchor, 0.0)
    return skin, anchor
