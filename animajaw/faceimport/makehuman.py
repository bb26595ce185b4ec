"""The MakeHuman base mesh (hm08) as an animajaw head: crop, lip slit, frame, regions, parts.

Input: the OBJ with its groups (``body``: a closed quad mesh of the whole figure with the mouth
shut; helpers ``helper-upper-teeth``, ``helper-lower-teeth``, ``helper-tongue``,
``helper-l-eye``/``helper-r-eye``; joint cubes ``joint-mouth`` (the head of the jaw bone, at the
condyles' height and depth) and ``joint-jaw``, ``joint-neck``, ``joint-l-eye``/``joint-r-eye``).

Steps (``convert``):
1. Units and frame: decimetres to metres; the origin on the condylar axis, midway between the
   condyles: height and depth of ``joint-mouth``, which MakeHuman puts at the temporomandibular
   joint in profile. The condyles' spread comes from the skull: each lies ``CONDYLE_DEPTH_M``
   inside the skin at that height and depth.
2. The lip slit. Behind the closed lips the body surface turns inward into the mouth (a pouch
   hanging from the lips' contact). The contact is the edge loop through the two facing midline
   vertices of the upper and lower lip that are closest in space while far apart on the mesh;
   the pouch is what lies on the far side of it. The skin ends at the contact
   (``inner_lip_rows`` = 0: kept rings of the pouch, the lips' inner side, folded over at the
   corners of a wide-open mouth); the pouch becomes the mouth's lining, split at the teeth's
   biting plane into a skull-fixed roof (palate, upper gum) and a jaw-carried floor.
3. The neck is cut along the horizontal edge loop nearest ``NECK_CUT_BELOW_CONDYLE_M`` below the
   condyles: the cut is the rim held by the torso.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from animajaw.errors import DataFileError
from animajaw.faceimport import topology as T
from animajaw.faceimport.labels import adams_apple, hold_still_skin, label_regions
from animajaw.faceimport.mouth import INNER_LIP_ROWS, close_slit, cut_slit
from animajaw.faceimport.obj import ObjMesh
from animajaw.faceimport.remesh import collapse_short_edges

DECIMETRE_M = 0.1
#: the condyles' centres lie this far inside the skin at their height and depth
CONDYLE_DEPTH_M = 0.025
NECK_CUT_BELOW_CONDYLE_M = 0.135
#: the jaw's angle lies this fraction of the way from the condyles down to the skin under the chin
GONION_HEIGHT = 0.72
#: the lower incisors' edges sit this far above the upper ones' (overbite) and behind (overjet)
OVERBITE_M = 0.002
OVERJET_M = 0.002
#: both rows of teeth sit this much lower than the helpers' biting line: the upper incisors then
#: show 2-3 mm below the upper lip of an open mouth, as in a relaxed adult's
BITE_DROP_M = 0.0015
#: the gum line lies this far from the helpers' biting line, towards the roots
GUM_LINE_M = 0.0085
#: Loop levels that smooth MakeHuman's low-poly tongue helper
TONGUE_LEVELS = 1
#: the jaw bones lie at least this deep under the skin at rest
BONE_CLEARANCE_M = 0.010
#: the mandible's outline for the regions (what skin rides with it): the bone fitted this deep
JAW_OUTLINE_DEPTH_M = 0.008
#: the teeth and gums lie at least this deep behind the lips at rest
TEETH_CLEARANCE_M = 0.0045
BODY, UPPER_TEETH, LOWER_TEETH, TONGUE = "body", "helper-upper-teeth", "helper-lower-teeth", "helper-tongue"
EYES = ("helper-l-eye", "helper-r-eye")
JAW_HEAD = "joint-mouth"


def head_frame(obj: ObjMesh, units_m: float = DECIMETRE_M) -> tuple[np.ndarray, np.ndarray]:
    """(vertices in metres in the head frame, origin in file units)."""
    jaw_head = obj.centre(JAW_HEAD)
    origin = np.array([0.0, jaw_head[1], jaw_head[2]])
    return (obj.vertices - origin) * units_m, origin


def cut_neck(points: np.ndarray, quads: np.ndarray, y_cut: float, path: str = "") -> np.ndarray:
    """The quads above the horizontal edge loop through the front-midline neck vertex nearest
    height ``y_cut`` (head frame, m)."""
    topo = T.QuadTopology(quads, len(points))
    used = np.unique(quads)
    scale = float(np.ptp(points[used], axis=0).max())
    mid = T.midline(points, used, 1e-6 * scale)
    near = mid[np.abs(points[mid, 1] - y_cut) < 0.02]
    if near.size == 0:
        raise DataFileError(path, "neck", f"height {y_cut:.3f} m", "a neck reaching that far below the condyles")
    front = near[points[near, 2] > points[near, 2].min() + 0.02]  # the front of the neck, not its back
    start = int(front[np.argmin(np.abs(points[front, 1] - y_cut))])
    lateral = [int(v) for v in topo.neighbours(start) if abs(points[v, 1] - points[start, 1]) < abs(points[v, 0])]
    loop = topo.edge_loop(start, lateral[0]) if lateral else None
    if loop is None:
        raise DataFileError(path, "neck", f"vertex {start}", "a closed horizontal edge loop round the neck")
    on_loop = np.zeros(len(points), dtype=bool)
    on_loop[loop] = True
    top = int(used[np.argmax(points[used, 1])])
    above = T.component_of(topo.adj, top, on_loop) | on_loop
    keep = np.all(above[quads], axis=1)
    return quads[keep]


def triangulate(quads: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Each quad split along its shorter diagonal (F, 3)."""
    q = quads
    d02 = np.linalg.norm(points[q[:, 0]] - points[q[:, 2]], axis=1)
    d13 = np.linalg.norm(points[q[:, 1]] - points[q[:, 3]], axis=1)
    use02 = d02 <= d13
    t = np.empty((2 * len(q), 3), dtype=np.int64)
    t[0::2] = np.where(use02[:, None], q[:, [0, 1, 2]], q[:, [0, 1, 3]])
    t[1::2] = np.where(use02[:, None], q[:, [0, 2, 3]], q[:, [1, 2, 3]])
    return t


def compact(points: np.ndarray, polys: np.ndarray, *index_arrays):
    """Drop unused points: (points, polys, remapped index arrays...) with indices renumbered."""
    used = np.unique(polys)
    new = np.full(len(points), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    return (points[used], new[polys], *(new[np.asarray(a)] for a in index_arrays))


@dataclass
class Landmarks:
    """Measured on the converted head (head frame, m)."""

    condyle_x_m: float
    mouth_corner_x_m: float
    slit_y_m: float
    chin_m: np.ndarray
    gonion_m: np.ndarray
    larynx_m: np.ndarray
    eyes: list = field(default_factory=list)  # [(centre (3,), radius), ...]
    mandible_outline: np.ndarray | None = None  # (k, 3): the jaw bone as the regions see it


def _skin_half_width(points: np.ndarray, y: float, z: float, band: float = 0.006) -> float:
    near = (np.abs(points[:, 1] - y) < band) & (np.abs(points[:, 2] - z) < 2.5 * band)
    return float(np.abs(points[near, 0]).max())


def measure(points: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> Landmarks:
    """Landmarks of the skin: condyle spread, mouth, chin, jaw angle, larynx."""
    half = _skin_half_width(points, 0.0, 0.0)
    slit = np.concatenate([upper, lower])
    mid = np.abs(points[:, 0]) < 1e-6
    front_mid = mid & (points[:, 2] > 0.03)
    below = points[slit, 1].min() - points[:, 1]
    under_lip = front_mid & (below > 0.018) & (below < 0.035)
    chin = points[under_lip][np.argmax(points[under_lip, 2])]  # the chin's most forward point
    # the larynx: 30 mm below where the skin under the chin meets the front of the neck
    col = mid & (points[:, 2] > -0.01) & (points[:, 2] < 0.03) & (points[:, 1] < chin[1] - 0.02)
    angle = points[col][np.argmax(points[col, 1])]  # where the skin under the chin meets the neck
    target = angle[1] - 0.030
    larynx = points[col][np.argmin(np.abs(points[col, 1] - target))]
    condyle_x = half - CONDYLE_DEPTH_M
    # the jaw's angle (bone): under the condyle, GONION_HEIGHT of the way down to the skin
    # under the chin
    gonion = np.array([0.93 * condyle_x, GONION_HEIGHT * angle[1], -0.004])
    return Landmarks(condyle_x, float(np.abs(points[slit, 0]).max()), float(points[slit, 1].mean()),
                     chin, gonion, larynx)


def _shortfall(points: np.ndarray, closed: tuple, samples: np.ndarray, clearance_m: float) -> float:
    """How far (m) ``points`` must move back (-z) to lie at least ``clearance_m`` inside the
    closed skin (``closed``: its points and triangles; ``samples``: points spread over it)."""
    from animajaw.skin.anatomy import signed_depth

    total = 0.0
    sample = points[::4]  # the parts are dense; a quarter of their points is plenty here
    for _ in range(3):
        p = sample - np.array([0.0, 0.0, total])
        short = clearance_m - signed_depth(p, *closed, samples, near_m=2 * clearance_m).min()
        if short <= 1e-5:
            break
        total += short
    return total


def build_parts(obj: ObjMesh, points_file: np.ndarray, lm: Landmarks, skin_pts: np.ndarray,
                skin_tri: np.ndarray):
    """The rigid parts: teeth and gums of both arches, the tongue, the eyes and the jaw bones.
    Returns [(name, points, triangles, carrier, material, rgb or None), ...]."""
    from animajaw.skin import anatomy as A
    from animajaw.skin.eyes import eyeball, fit_sphere
    from animajaw.skin.subdivide import loop_subdivide

    up_arch = A.fit_arch(points_file[np.unique(obj.group(UPPER_TEETH))], upper=True)
    low_arch = A.fit_arch(points_file[np.unique(obj.group(LOWER_TEETH))], upper=False)
    from animajaw.skin.face import closed_surface, vertex_normals_and_areas
    from animajaw.skin.subdivide import loop_subdivide as _split

    fine = _split(skin_pts, skin_tri, smooth=False)  # finer skin for the depth measure
    fine = _split(fine.points, fine.triangles, smooth=False)
    normals, _ = vertex_normals_and_areas(fine.points, fine.triangles)
    closed = closed_surface(skin_pts, skin_tri)
    parts = []
    tu, fu, _ = A.teeth_on_arch(up_arch, True, raise_m=BITE_DROP_M)
    tl, fl, _ = A.teeth_on_arch(low_arch, False, raise_m=OVERBITE_M - BITE_DROP_M, lingual_shift_m=OVERJET_M)
    gu = A.gum_ridge(up_arch, True, GUM_LINE_M - BITE_DROP_M, 0.008)
    gl = A.gum_ridge(low_arch, False, GUM_LINE_M - OVERBITE_M + BITE_DROP_M, 0.008)
    # each arch (teeth and gum together) moves back until it lies TEETH_CLEARANCE_M behind the lips
    for arch_parts, carrier, tag in (((tu, fu), gu), "skull", "upper"), (((tl, fl), gl), "jaw", "lower"):
        (teeth, teeth_tri), (gum, gum_tri) = arch_parts
        back = _shortfall(np.vstack([teeth, gum]), closed, fine.points, TEETH_CLEARANCE_M)
        shift = np.array([0.0, 0.0, -back])
        parts.append((f"{tag}_teeth", teeth + shift, teeth_tri, carrier, "tooth", None))
        parts.append((f"{tag}_gum", gum + shift, gum_tri, carrier, "gum", None))
    for name, (pts, tri) in (("maxilla", A.maxilla(up_arch, GUM_LINE_M)),
                             ("mandible", A.mandible(lm.condyle_x_m, low_arch, lm.gonion_m, lm.chin_m[1] - 0.010))):
        if name == "mandible":  # the outline the skin's regions are measured from
            lm.mandible_outline = A.fit_inside(pts, fine.points, normals, JAW_OUTLINE_DEPTH_M)
        pts = A.fit_inside(pts, fine.points, normals, BONE_CLEARANCE_M)
        parts.append((name, pts, tri, "skull" if name == "maxilla" else "jaw", "bone", None))
    tongue_q = obj.group(TONGUE)
    t_pts, t_quads = compact(points_file, tongue_q)
    tri = triangulate(t_quads, t_pts)
    for _ in range(TONGUE_LEVELS):
        sub = loop_subdivide(t_pts, tri)
        t_pts, tri = sub.points, sub.triangles
    parts.append(("tongue", t_pts, tri, "jaw", "tongue", None))
    for name in EYES:
        centre, radius = fit_sphere(points_file[np.unique(obj.group(name))])
        lm.eyes.append((centre, radius))
        pts, tris, rgb = eyeball(centre, radius, np.array([0.0, 0.0, 1.0]))
        parts.append((name.replace("helper-", "").replace("-", "_"), pts, tris, "skull", "eye", rgb))
    return parts


def relax(points: np.ndarray, triangles: np.ndarray, around: np.ndarray, radius_m: float,
          fixed: np.ndarray, iterations: int = 20, rate: float = 0.5) -> np.ndarray:
    """Even out the triangles within ``radius_m`` of the ``around`` points (k, 3) without
    changing the surface's shape: each vertex moves towards the mean of its neighbours within
    its tangent plane (a boundary vertex along its boundary), the move fading out with the
    distance; ``fixed`` (n,) bool vertices stay. MakeHuman's lips have slivers (edges a fifth
    the length of their neighbours' at the corners, thin triangles along the vermilion's
    border) on which an opening mouth concentrates its strain."""
    from scipy.spatial import cKDTree

    from animajaw.skin.face import vertex_normals_and_areas

    pts = points.copy()
    n = len(pts)
    edges = T.polygon_edges(triangles)
    adj = T.adjacency(n, edges)
    deg = np.maximum(np.asarray(adj.sum(axis=1)).ravel(), 1.0)
    b_edges = T.boundary_edges(triangles)
    badj = T.adjacency(n, b_edges)
    on_b = np.asarray(badj.sum(axis=1)).ravel() == 2
    d, _ = cKDTree(np.atleast_2d(around)).query(pts)
    weight = rate * np.clip(1.0 - d / radius_m, 0.0, 1.0) ** 2
    weight[fixed] = 0.0
    for _ in range(iterations):
        normals, _ = vertex_normals_and_areas(pts, triangles)
        move = (adj @ pts) / deg[:, None] - pts
        move -= np.sum(move * normals, axis=1, keepdims=True) * normals
        # boundary vertices: along the boundary only
        t = _boundary_tangent(pts, b_edges, n)
        bmove = (badj @ pts) / 2.0 - pts
        bmove = np.sum(bmove * t, axis=1, keepdims=True) * t
        move[on_b] = bmove[on_b]
        pts += weight[:, None] * move
    return pts


def _boundary_tangent(pts: np.ndarray, b_edges: np.ndarray, n: int) -> np.ndarray:
    """Unit tangent (n, 3) of each boundary vertex: the chord between its two boundary
    neighbours (zero elsewhere)."""
    first = np.full(n, -1)
    second = np.full(n, -1)
    for a, b in b_edges:
        for v, w in ((a, b), (b, a)):
            if first[v] < 0:
                first[v] = w
            else:
                second[v] = w
    t = np.zeros((n, 3))
    ok = (first >= 0) & (second >= 0)
    t[ok] = pts[second[ok]] - pts[first[ok]]
    norm = np.linalg.norm(t, axis=1, keepdims=True)
    return np.where(norm > 0, t / np.maximum(norm, 1e-300), 0.0)


@dataclass
class Head:
    """A converted head: the skin (points (n, 3) m, triangles (F, 3) wound outwards, region
    codes (n,)), its rigid parts, the landmarks and a note of where it came from."""

    points_m: np.ndarray
    triangles: np.ndarray
    labels: np.ndarray
    parts: list
    landmarks: Landmarks
    source: dict


def convert(obj: ObjMesh, units_m: float = DECIMETRE_M, inner_lip_rows: int = INNER_LIP_ROWS) -> Head:
    """The MakeHuman body of ``obj`` as an animajaw head (module docstring). DataFileError names
    the file and what it lacks when the OBJ is not of MakeHuman's structure."""
    for name in (BODY, UPPER_TEETH, LOWER_TEETH, TONGUE, JAW_HEAD, *EYES):
        obj.group(name)
    body = obj.group(BODY)
    if body.shape[1] != 4:
        raise DataFileError(obj.path, f"group {BODY}", f"{body.shape[1]}-gons", "quads (MakeHuman's base mesh)")
    pts_all, _ = head_frame(obj, units_m)
    used = np.unique(body)
    tongue = pts_all[np.unique(obj.group(TONGUE))].mean(axis=0)
    seed = int(used[np.argmin(np.linalg.norm(pts_all[used] - tongue, axis=1))])
    teeth = pts_all[np.unique(np.vstack([obj.group(UPPER_TEETH), obj.group(LOWER_TEETH)]))]
    cut = cut_slit(pts_all, body, teeth, seed, inner_lip_rows, obj.path)
    quads = cut_neck(pts_all, cut.skin_quads, -NECK_CUT_BELOW_CONDYLE_M, obj.path)
    pts, quads, upper, lower = compact(pts_all, quads, cut.upper, cut.lower)
    tri = triangulate(quads, pts)
    if _outward_volume(pts, tri) < 0:
        tri = tri[:, ::-1].copy()
    corners = np.array([upper[0], upper[-1]])
    fixed = np.zeros(len(pts), dtype=bool)
    fixed[corners] = True
    near = np.min(np.linalg.norm(pts[:, None, :] - pts[corners][None], axis=2), axis=1) < CORNER_RELAX_RADIUS_M
    pts, tri, remap = collapse_short_edges(pts, tri, CORNER_MIN_EDGE_M, near, fixed)
    upper, lower, corners = (_dedup(remap[a]) for a in (upper, lower, corners))
    fixed = np.zeros(len(pts), dtype=bool)
    fixed[corners] = True
    pts = relax(pts, tri, pts[np.concatenate([upper, lower])], CORNER_RELAX_RADIUS_M, fixed)
    pts = close_slit(pts, upper, lower)
    lm = measure(pts, upper, lower)
    parts = build_parts(obj, pts_all, lm, pts, tri)
    parts += lining_parts(pts_all, cut.pouch_quads, cut.contact, parts)
    pts = adams_apple(pts, tri, lm.larynx_m)
    adj = T.adjacency(len(pts), T.polygon_edges(tri))
    labels = label_regions(pts, adj, upper, lower, lm, lm.mandible_outline)
    labels = hold_still_skin(pts, tri, labels, adj)
    source = {"file": str(obj.path), "mesh": "MakeHuman base mesh hm08", "licence": "CC0 1.0",
              "units_m": units_m, "vertices_in": int(len(obj.vertices)), "skin_nodes": int(len(pts))}
    return Head(pts, tri, labels, parts, lm, source)


#: the mouth corners' triangles are evened out over this distance (``relax``), after their
#: edges shorter than CORNER_MIN_EDGE_M are collapsed (``remesh.collapse_short_edges``)
CORNER_RELAX_RADIUS_M = 0.012
CORNER_MIN_EDGE_M = 0.0012


def _dedup(index: np.ndarray) -> np.ndarray:
    """An ordered index array with consecutive repeats (merged vertices) removed."""
    keep = np.concatenate([[True], index[1:] != index[:-1]])
    return index[keep]


def _outward_volume(points: np.ndarray, triangles: np.ndarray) -> float:
    """Signed volume of the triangles' cone from the centroid (> 0: wound outwards)."""
    p = points[triangles] - points.mean(axis=0)
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


#: rings of the mouth's pouch nearest the lips left out of its lining (they lie against the lips)
LINING_TRIM_RINGS = 2


def lining_parts(points: np.ndarray, pouch_quads: np.ndarray, contact: np.ndarray, parts: list):
    """The mouth's inside from MakeHuman's pouch, less the rings nearest the lips and the
    vestibule in front of the teeth (it would hide them when the lips part): a roof (the palate,
    with the skull) above the teeth's biting plane and a floor (with the jaw) below it."""
    topo = T.QuadTopology(pouch_quads, len(points))
    hops = T.hop_distance(topo.adj, contact)
    keep = np.all(hops[pouch_quads] >= LINING_TRIM_RINGS, axis=1)
    upper = next(p for p in parts if p[0] == "upper_teeth")[1]
    lower = next(p for p in parts if p[0] == "lower_teeth")[1]
    teeth = np.vstack([upper, lower])
    centre = points[pouch_quads].mean(axis=1)
    near = np.abs(centre[:, None, 0] - teeth[None, :, 0]) < 0.003
    front = np.where(near, teeth[None, :, 2], -np.inf).max(axis=1)  # the arch's front at that x
    keep &= centre[:, 2] < front - 0.001
    quads = pouch_quads[keep]
    bite = 0.5 * (upper[:, 1].min() + lower[:, 1].max())
    out = []
    centre_y = points[quads].mean(axis=1)[:, 1]
    for name, sel, carrier in (("palate", centre_y >= bite, "skull"), ("mouth_floor", centre_y < bite, "jaw")):
        pts, q = compact(points, quads[sel])
        tri = triangulate(q, pts)
        out.append((name, pts, tri, carrier, "lining", None))
    return out
