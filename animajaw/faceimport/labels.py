"""The imported head's skin regions (``animajaw.skin.regions``' codes) and what comes with them:
the lips by rings from the slit, the lower face over the mandible, the throat, the Adam's apple
(its patch and the prominence added to the neck) and the skin held with the skull. Part of
:mod:`animajaw.faceimport.makehuman`'s conversion."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from animajaw.faceimport import topology as T

if TYPE_CHECKING:
    from animajaw.faceimport.makehuman import Landmarks

#: rings of each lip from the slit (the lips' contact, ring 0): where MakeHuman's lips mask
#: (mpfb_lips.jpg, read through the mesh's UVs) covers at least a third of a ring (the outer
#: ring of the upper lip is its border's ridge, which folded under the skin's pre-tension when
#: it was left to the face)
UPPER_LIP_RINGS = 6
LOWER_LIP_RINGS = 6


def lip_labels(adj, points: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """(n,) int: 1 upper lip, 2 lower lip, 0 elsewhere. A lip is the rings within
    ``UPPER_LIP_RINGS`` / ``LOWER_LIP_RINGS`` of the slit, between the corners; a node is on the
    upper lip when it lies above the slit's line at its x (the closed slit's two halves run
    together, so the line is one curve y(x)). Rings counted from each half, or distances along
    the surface, misled near the corners, where the rings of both lips converge."""
    n = len(points)
    slit = np.concatenate([upper, lower])
    hops = T.hop_distance(adj, slit)
    order = np.argsort(points[slit, 0])
    line_y = np.interp(points[:, 0], points[slit[order], 0], points[slit[order], 1])
    corner_x = np.abs(points[slit, 0]).max()
    between = np.abs(points[:, 0]) <= corner_x + 1e-9
    above = points[:, 1] >= line_y
    out = np.zeros(n, dtype=np.int64)
    out[between & above & (hops < UPPER_LIP_RINGS)] = 1
    out[between & ~above & (hops < LOWER_LIP_RINGS)] = 2
    out[upper] = 1
    out[lower] = 2  # the corners: with the lower lip
    return out


#: skin within this distance of the mandible (and below the mouth line) rides with the jaw
JAW_SKIN_DISTANCE_M = 0.022
#: ... and all skin within this distance of it, below the jaw line included
JAW_SKIN_COVER_M = 0.018
#: lateral to the mouth's corners, the lower face's upper border falls this many mm per mm
LOWER_FACE_BORDER_SLOPE = 0.8
#: the Adam's-apple patch: half-width and half-height of the ellipse about the larynx
LARYNX_HALF_SIZE_M = (0.011, 0.016)


def label_regions(points: np.ndarray, adj, upper: np.ndarray, lower: np.ndarray, lm: Landmarks,
                  mandible_pts: np.ndarray) -> np.ndarray:
    """Region codes (n,) of ``animajaw.skin.regions``: lips by rings from the slit; the lower
    face is the skin over the mandible below the mouth line; the throat what lies below the
    jaw's border in front of the neck's sides; the Adam's apple an ellipse about the larynx."""
    from scipy.spatial import cKDTree

    from animajaw.skin import regions as R

    n = len(points)
    labels = np.full(n, R.UPPER_FACE, dtype=np.int64)
    d, _ = cKDTree(mandible_pts).query(points)
    below_mouth = points[:, 1] < lm.slit_y_m
    # lateral to the corners the lower face's border falls away from the mouth line
    beside = np.maximum(np.abs(points[:, 0]) - lm.mouth_corner_x_m, 0.0)
    under_line = points[:, 1] < lm.slit_y_m - LOWER_FACE_BORDER_SLOPE * beside - 0.003 * (beside > 0)
    over_jaw = (d < JAW_SKIN_DISTANCE_M) & under_line & (points[:, 2] > lm.gonion_m[2] + 0.01)
    # under the jaw: below the jaw line, the mandible's lowest point at that depth (in profile)
    zs = np.linspace(mandible_pts[:, 2].min(), mandible_pts[:, 2].max(), 60)
    border = np.array([mandible_pts[np.abs(mandible_pts[:, 2] - z) < 0.004, 1].min() for z in zs])
    under_jaw = points[:, 1] < np.interp(points[:, 2], zs, border) + 0.002
    # the skin over the bone, on any side of it (below its border too), rides with it: a lower
    # border under a blended throat came out through the skin at wide opening
    on_bone = (d < JAW_SKIN_COVER_M) & under_line
    labels[(over_jaw & ~under_jaw) | on_bone] = R.LOWER_FACE
    neck_front = points[:, 2] > lm.gonion_m[2] - 0.015
    throat = below_mouth & neck_front & (labels != R.LOWER_FACE) & (points[:, 1] < lm.gonion_m[1] + 0.01)
    labels[throat] = R.THROAT
    hx, hy = LARYNX_HALF_SIZE_M
    rel = points - lm.larynx_m
    patch = ((rel[:, 0] / hx) ** 2 + (rel[:, 1] / hy) ** 2 < 1.0) & (points[:, 2] > lm.larynx_m[2] - 0.012)
    labels[patch] = R.ADAMS_APPLE
    lips = lip_labels(adj, points, upper, lower)
    labels[lips == 1] = R.UPPER_LIP
    labels[lips == 2] = R.LOWER_LIP
    return labels


#: the laryngeal prominence added to the neck (MakeHuman's base neck has none): height and
#: the Gaussian's half-widths across and along the neck
ADAMS_APPLE_HEIGHT_M = 0.003
ADAMS_APPLE_SIGMA_M = (0.006, 0.010)
#: skin whose anchors take less than this share of the jaw's or the throat's motion, and that
#: lies more than HELD_MARGIN_RINGS rings from skin that takes more, is held (not simulated)
HELD_BELOW = 0.004
HELD_MARGIN_RINGS = 2


def adams_apple(points: np.ndarray, triangles: np.ndarray, larynx: np.ndarray) -> np.ndarray:
    """The skin raised along its normals into a laryngeal prominence centred on ``larynx``."""
    from animajaw.skin.face import vertex_normals_and_areas

    normals, _ = vertex_normals_and_areas(points, triangles)
    sx, sy = ADAMS_APPLE_SIGMA_M
    rel = points - larynx
    bump = ADAMS_APPLE_HEIGHT_M * np.exp(-0.5 * ((rel[:, 0] / sx) ** 2 + (rel[:, 1] / sy) ** 2))
    bump[points[:, 2] < larynx[2] - 0.015] = 0.0  # the front of the neck only
    return points + bump[:, None] * normals


def hold_still_skin(points: np.ndarray, triangles: np.ndarray, labels: np.ndarray, adj) -> np.ndarray:
    """Relabel as held the skin the jaw and the throat do not move (scalp, ears, eyelids, nose,
    the back of the neck): its shape then stays as modelled instead of settling under the
    skin's pre-tension, and the solver spends nothing on it."""
    from animajaw.skin import regions as R
    from animajaw.skin.face import Face

    face = Face.from_surface(points, triangles, labels)
    moving = (face.jaw_weight > HELD_BELOW) | (face.throat_anchor_weight > HELD_BELOW)
    moving |= ~np.isin(labels, (R.UPPER_FACE, R.THROAT))
    far = T.hop_distance(adj, np.flatnonzero(moving)) > HELD_MARGIN_RINGS
    out = labels.copy()
    out[far] = R.HELD
    return out
