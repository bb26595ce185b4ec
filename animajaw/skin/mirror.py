"""The face's mirror symmetry across the midsagittal plane (x = 0), which the baked skin folds
its pose box by (see ``baked``): which node each node's mirror image lands on, whether a face
and everything the skin's physics reads from it are their own mirror images, and the mirror
image of a skin state. Pure numerics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: How far from its mirror image a node or anchor may be for the face to count as symmetric
#: (m): the MakeHuman head's lip midline has nodes 0.06 mm off x = 0, everything else is
#: symmetric to 1e-10 m.
MIRROR_TOL_M = 2.5e-4
#: The same for a weight (jaw or throat share, dimensionless): a weight off by this moves a
#: node by this fraction of its jaw's motion, 0.06 mm at the chin wide open (the MakeHuman
#: head's jaw weights are symmetric to 3.5e-4).
MIRROR_TOL_WEIGHT = 1e-3
#: ``JawPose.as_array`` index of the lateral shift tx, the one channel the mirror negates.
TX = 1
_FLIP_X = np.array([-1.0, 1.0, 1.0])


@dataclass(frozen=True)
class MirrorFold:
    """The face's mirror symmetry across x = 0: ``partner`` (n,) the node each node's mirror
    image lands on, ``offset_m`` (n, 3) float32 what the rest state's mirror image misses each
    node by (its nodes off the plane: mirroring a state adds it back, so the rest state
    mirrors onto itself exactly)."""

    partner: np.ndarray
    offset_m: np.ndarray

    def mirrored(self, skin: np.ndarray) -> np.ndarray:
        """The mirror image of skin positions (..., n, 3)."""
        return (skin * _FLIP_X.astype(skin.dtype))[..., self.partner, :] + self.offset_m


def mirror_partner(points_m, triangles, fields=(), tol: float = MIRROR_TOL_M,
                   tol_weight: float = MIRROR_TOL_WEIGHT):
    """(n,) each point's mirror partner across x = 0 when ``points_m`` (n, 3), the
    ``triangles`` and every array of ``fields`` (per point: (n, 3) positions, mirrored in x,
    within ``tol``; or (n,) values, within ``tol_weight``) are their own mirror images; None
    otherwise."""
    from scipy.spatial import cKDTree

    pts = np.asarray(points_m, dtype=float)
    dist, partner = cKDTree(pts).query(pts * _FLIP_X)
    if dist.max() > tol or not np.array_equal(partner[partner], np.arange(len(pts))):
        return None
    tri = np.sort(np.asarray(triangles, dtype=np.int64), axis=1)
    if tri.size:
        seen = {tuple(t) for t in tri}
        if not all(tuple(t) in seen for t in np.sort(partner[tri], axis=1)):
            return None
    for field in fields:
        f = np.asarray(field, dtype=float)
        image = f * _FLIP_X if f.ndim == 2 else f
        if np.abs(image[partner] - f).max(initial=0.0) > (tol if f.ndim == 2 else tol_weight):
            return None
    return partner


def face_mirror(face, envelope):
    """The ``mirror_partner`` map of ``face`` (a ``Face``) when the face and everything the
    skin's physics reads from it (inner layer, regions, rim, jaw and throat weights, the lip
    pairs) are their own mirror images and ``envelope`` (a ``PoseEnvelope``) is symmetric in
    the lateral shift; None otherwise."""
    if not envelope.mirror_symmetric or abs(float(face.pivot_m[0])) > MIRROR_TOL_M:
        return None
    partner = mirror_partner(face.points_m, face.triangles,
                             (face.anchors_m, face.jaw_weight, face.throat_skin_weight,
                              face.throat_anchor_weight, face.labels, face.rim))
    if partner is None:
        return None
    pairs = np.asarray(face.lip_pairs, dtype=np.int64).reshape(-1, 2)
    if {tuple(q) for q in partner[pairs]} != {tuple(q) for q in pairs}:
        return None
    return partner


def fold_for(partner, rest_skin_m) -> MirrorFold | None:
    """The ``MirrorFold`` of a partner map (None: no fold) about the rest state."""
    if partner is None:
        return None
    partner = np.asarray(partner, dtype=np.int64)
    rest = np.asarray(rest_skin_m, dtype=float)
    return MirrorFold(partner, (rest - (rest * _FLIP_X)[partner]).astype(np.float32))
