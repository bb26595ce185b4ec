"""Per-node region labels of the skin and the smooth kinematic weights derived from them.

Labels are small integers (``REGION_CODES``); a user's mesh gives them as a point-data array or
a sidecar file with either the codes or the names. The jaw weight of a node's inner-layer
anchor (``harmonic_jaw_weights``) is 1 on the jaw's core (the lower face, carried rigidly by the
lower jaw) and 0 on the skull's, and between them the smoothest field that joins the two, so
that no anchor jumps from fixed to jaw-carried across an edge. The throat channel's weights
(``throat_weights``) spread the Adam's apple's motion round its patch. Why each choice: see
docs/design-notes.md, "The skin and the renderer".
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
#: held where it is by the skull or the torso and not simulated: skin the jaw does not reach
#: (scalp, ears, eyelids, nose, the back of the neck), so its shape stays as modelled
HELD = 6

REGION_CODES = {
    "upper_face": UPPER_FACE,
    "lower_face": LOWER_FACE,
    "upper_lip": UPPER_LIP,
    "lower_lip": LOWER_LIP,
    "throat": THROAT,
    "adams_apple": ADAMS_APPLE,
    "held": HELD,
}
REGION_NAMES = {code: name for name, code in REGION_CODES.items()}

#: Regions carried by the lower jaw (jaw weight 1 before blending).
JAW_REGIONS = (LOWER_FACE, LOWER_LIP)
#: Regions the jaw and the larynx move (all but the upper face and the held skin): where a
#: refinement spends its nodes first (``subdivide.refine(moving=True)``).
MOVING_REGIONS = (LOWER_FACE, UPPER_LIP, LOWER_LIP, THROAT, ADAMS_APPLE)


def edges_of(triangles: np.ndarray, return_counts: bool = False):
    """Unique undirected edges (E, 2) of an (F, 3) triangle array, smaller index first, in
    lexicographic order; with ``return_counts`` also how many triangles use each (E,)."""
    tri = np.asarray(triangles, dtype=np.int64)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    e.sort(axis=1)
    # one int64 key per edge: a 1-D unique is several times faster than np.unique(axis=0)
    span = int(e.max()) + 1 if e.size else 1
    keys, counts = np.unique(e[:, 0] * span + e[:, 1], return_counts=True)
    edges = np.column_stack([keys // span, keys % span])
    return (edges, counts) if return_counts else edges


def adjacency(n_nodes: int, edges: np.ndarray) -> sp.csr_matrix:
    """Symmetric 0/1 adjacency matrix (n, n) of the edge list."""
    ones = np.ones(len(edges))
    a = sp.coo_matrix((ones, (edges[:, 0], edges[:, 1])), shape=(n_nodes, n_nodes))
    return (a + a.T).tocsr()


def diffuse(values: np.ndarray, adj: sp.csr_matrix, radius_m: float, edge_m: float,
            fixed: np.ndarray | None = None, pull: tuple | None = None) -> np.ndarray:
    """Smooth ``values`` (n,) by Jacobi averaging over neighbours; ``fixed`` (n,) bool nodes
    keep their values; ``pull`` (share (n,), target (n,)): after each step a node moves that
    share of the way back to its target.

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
        if pull is not None:
            w += pull[0] * (pull[1] - w)
        if keep is not None:
            w[fixed] = keep
    return w


def lip_ties(points: np.ndarray, lip_pairs: np.ndarray, n_nodes: int, fraction: float) -> sp.csr_matrix:
    """Weighted links (n, n) across the mouth slit for blending, between facing upper and lower
    slit nodes: weight 1 at the corners, falling linearly to 0 at ``fraction`` of the mouth's
    half-width from each corner.

    With them the lips' weights meet at the corners, as the modiolus, where the lip muscles
    join, is shared by both lips, and the jump across the slit grows from nothing along it;
    without them it runs right up to the corner, a slit tip, where the skin's strain is
    singular (it grows as the mesh gets finer)."""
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


def throat_weights(
    points: np.ndarray, labels: np.ndarray, adj: sp.csr_matrix, radius_m: float, edge_m: float
):
    """Weights of the throat channel: (skin (n,), anchor (n,)) in [0, 1].

    One smooth field: the patch's indicator diffused over the blend radius and scaled to 1 at
    its peak (in the patch). The anchors use it everywhere; the kinematic patch nodes use it
    too, so they move with the anchors under them (a bump confined to the patch, or a rigid
    patch, stretches the skin at its rim).
    """
    patch = labels == ADAMS_APPLE
    if not patch.any():
        return np.zeros(len(labels)), np.zeros(len(labels))
    field = diffuse(patch.astype(float), adj, radius_m, edge_m)
    anchor = np.clip(field / field[patch].max(), 0.0, 1.0)
    skin = np.where(patch, anchor, 0.0)
    return skin, anchor


def lip_pull(points: np.ndarray, labels: np.ndarray, lip_pairs: np.ndarray, corner_fraction: float):
    """(share (n,) in [0, 1], target (n,)): how strongly each lip node is held to its lip's jaw
    weight (upper 0, lower 1): fully at the midline, fading to nothing ``corner_fraction`` of the
    mouth's half-width from the corners; 0 off the lips."""
    pairs = np.asarray(lip_pairs, dtype=np.int64)
    x = points[:, 0] - (points[pairs.ravel(), 0].mean() if pairs.size else 0.0)
    half = np.abs(x[pairs.ravel()]).max() if pairs.size else np.inf
    lips = np.isin(labels, (UPPER_LIP, LOWER_LIP))
    reach = max((1.0 - corner_fraction) * half, 1e-9)
    share = np.where(lips, np.clip(1.0 - np.abs(x) / reach, 0.0, 1.0) ** 2, 0.0)
    return share, (labels == LOWER_LIP).astype(float)


def harmonic_jaw_weights(points: np.ndarray, laplacian: sp.csr_matrix, labels: np.ndarray,
                         rim: np.ndarray, ties: sp.csr_matrix, lip_pairs: np.ndarray,
                         corner_fraction: float, band_in_m: float, band_out_m: float,
                         area_m2: np.ndarray | None = None, throat_decay_m: float = 0.0,
                         lip_values: tuple[float, float] | None = None,
                         lip_band_m: float = 0.0, rigid: list | None = None) -> np.ndarray:
    """Anchor jaw weights (n,) in [0, 1]: the harmonic field (``laplacian``, e.g. the cotangent
    Laplacian, plus the lip ``ties``) that is 1 on the jaw's core and 0 on the skull's, and
    pulled towards 1 on the lower lip and 0 on the upper lip.

    Jaw core: the lower face farther than ``band_in_m`` from any other region; skull core:
    the held skin, the rim of the neck and the upper face farther than ``band_out_m`` from the
    jaw regions. Between them (the cheeks, the edge of the jaw region, the throat) the weight is
    the smoothest field joining the two, which keeps the anchors' motion, and the skin's strain,
    as even as the constraints allow, and leaves the upper lip with the skull and the chin with
    the jaw (a blend diffused from the jaw regions spread into the one and fell short at the
    other). The lips are pulled to their targets by a penalty that is strongest at the midline
    and fades to nothing ``corner_fraction`` of the half-width from the corners, so the two lips'
    weights meet there through the ties and no step is left where a constraint ends. Over the
    throat the field is screened (``throat_decay_m`` > 0: it falls off over that distance from
    the jaw, as the soft floor under the chin hangs from the hyoid, not from the jaw; with the
    jaw's border on three sides of it the harmonic field alone stays near 1 under the whole
    chin and falls steeply at the neck).

    ``lip_values`` (upper, lower): the lips are held at these weights instead (the rigid lips
    of the chewing mode), and the jaw's core keeps ``lip_band_m`` away from them, so the skin
    between the lips and the chin shares out their difference. ``rigid``: groups of nodes (index
    arrays) that take one weight each (the modioli, which move as units)."""

    from scipy.spatial import cKDTree

    n = len(labels)
    jaw = np.isin(labels, JAW_REGIONS)
    non_jaw = ~jaw
    d_out = cKDTree(points[jaw]).query(points)[0] if jaw.any() else np.full(n, np.inf)
    d_in = cKDTree(points[non_jaw]).query(points)[0] if non_jaw.any() else np.full(n, np.inf)
    one = (labels == LOWER_FACE) & (d_in > band_in_m)
    zero = (labels == HELD) | ((labels == UPPER_FACE) & (d_out > band_out_m))
    zero |= np.asarray(rim, dtype=bool) & np.isin(labels, (THROAT, ADAMS_APPLE, UPPER_FACE))
    zero &= ~one
    w = np.where(one, 1.0, 0.0)
    if lip_values is not None:
        lips_all = np.isin(labels, (UPPER_LIP, LOWER_LIP))
        one &= cKDTree(points[lips_all]).query(points)[0] > lip_band_m
        w[~one] = 0.0
        for code, value in zip((UPPER_LIP, LOWER_LIP), lip_values):
            held_lip = labels == code
            w[held_lip] = value
            one &= ~held_lip
            zero |= held_lip
    free = np.flatnonzero(~(one | zero))
    if free.size == 0:
        return w
    lap = (laplacian + (sp.diags(np.asarray(ties.sum(axis=1)).ravel()) - ties)).tocsr()
    share, target = lip_pull(points, labels, lip_pairs, corner_fraction)
    pull = LIP_PULL * share if lip_values is None else np.zeros(n)
    known = np.flatnonzero(one | zero)
    if throat_decay_m > 0 and area_m2 is not None:
        throat = np.isin(labels, (THROAT, ADAMS_APPLE))
        pull = pull + np.where(throat, np.asarray(area_m2) / throat_decay_m ** 2, 0.0)
    a = (lap[free][:, free] + sp.diags(pull[free])).tocsr()
    b = pull[free] * target[free] - lap[free][:, known] @ w[known]
    # each rigid group is one unknown: w_free = P v (P maps a group's nodes to its first one)
    col = np.arange(free.size)
    where = np.full(n, -1)
    where[free] = col
    for group in rigid or ():
        idx = where[np.asarray(group)]
        idx = idx[idx >= 0]
        if idx.size > 1:
            col[idx] = idx[0]
    uniq, col = np.unique(col, return_inverse=True)
    prolong = sp.csr_matrix((np.ones(free.size), (np.arange(free.size), col)), shape=(free.size, uniq.size))
    v = spla.spsolve((prolong.T @ a @ prolong).tocsc(), prolong.T @ b)
    w[free] = prolong @ v
    return np.clip(w, 0.0, 1.0)


#: strength of the lips' pull to their weights (upper 0, lower 1) at the midline, against the
#: cotangent Laplacian's unit edge weights
LIP_PULL = 20.0
