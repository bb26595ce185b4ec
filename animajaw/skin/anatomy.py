"""Procedural anatomy under the skin: teeth along a dental arch, gums, jaw bones (the eyes:
:mod:`animajaw.skin.eyes`).

Pure numpy. Shapes are built in the head frame (metres) from a few landmarks that a head
importer measures (``animajaw.faceimport.makehuman``): the dental arches of the teeth helpers,
the condyles, the chin. Each builder returns ``(points (n, 3), triangles (F, 3))``.

Teeth: fourteen per arch (no third molars), each shaped by its type: incisors are thin blades
with a straight incisal edge, canines have one pointed cusp, premolars two cusps and molars
four, on crowns of the mean mesiodistal widths of adult teeth (``UPPER_WIDTHS_MM``,
``LOWER_WIDTHS_MM``), scaled to fill the arch. Bones are swept rounded sections along smooth
paths (``sweep``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

#: Mean crown widths (mesiodistal, mm) from the midline back: central and lateral incisor,
#: canine, first and second premolar, first and second molar.
UPPER_WIDTHS_MM = (8.6, 6.6, 7.6, 7.0, 6.6, 10.2, 9.2)
LOWER_WIDTHS_MM = (5.3, 5.9, 6.9, 7.0, 7.2, 11.2, 10.5)
TOOTH_KINDS = ("incisor", "incisor", "canine", "premolar", "premolar", "molar", "molar")
#: crown height (mm) per kind, upper / lower
CROWN_HEIGHT_MM = {"incisor": (10.5, 9.0), "canine": (10.0, 11.0), "premolar": (8.0, 8.0),
                   "molar": (7.0, 7.5)}
#: crown depth (labio-lingual, mm) per kind
CROWN_DEPTH_MM = {"incisor": 7.0, "canine": 8.0, "premolar": 9.0, "molar": 10.5}


@dataclass(frozen=True)
class Arch:
    """A dental arch: a smooth curve from the left end through the midline to the right end.

    ``point(s)``: (k, 3) on the arch's centre line at arc length s (m, 0 at the midline,
    negative to the subject's right); ``tangent(s)``, ``outward(s)`` (horizontal, labial/buccal)
    unit vectors; ``occlusal_y(s)``: height of the biting surface; half_length_m: arc length
    from the midline to each end."""

    spline: CubicSpline
    occlusal: CubicSpline
    half_length_m: float

    def point(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        xz = self.spline(s)
        return np.column_stack([xz[:, 0], self.occlusal(s), xz[:, 1]])

    def tangent(self, s) -> np.ndarray:
        d = self.spline(np.atleast_1d(np.asarray(s, dtype=float)), 1)
        t = np.column_stack([d[:, 0], np.zeros(len(d)), d[:, 1]])
        return t / np.linalg.norm(t, axis=1, keepdims=True)

    def outward(self, s) -> np.ndarray:
        t = self.tangent(s)
        return np.column_stack([-t[:, 2], np.zeros(len(t)), t[:, 0]])  # t x up, pointing out

    def occlusal_y(self, s) -> np.ndarray:
        return self.occlusal(np.atleast_1d(np.asarray(s, dtype=float)))


def fit_arch(points: np.ndarray, upper: bool) -> Arch:
    """The arch of a teeth helper (points (k, 3), a symmetric plate along the arch, m).

    In polar form about a centre behind the incisors: the plate's mean radius and the height of
    its biting edge (the points with none nearer the other arch within 12 degrees) as even
    polynomials of the angle, so the arch is smooth and symmetric."""
    p = np.asarray(points, dtype=float)
    z_front, z_back = p[:, 2].max(), p[:, 2].min()
    centre_z = z_back + 0.4 * (z_front - z_back)
    ang = np.arctan2(np.abs(p[:, 0]), p[:, 2] - centre_z)
    rad = np.hypot(p[:, 0], p[:, 2] - centre_z)
    basis = lambda a: np.column_stack([np.ones_like(a), a ** 2, a ** 4])  # noqa: E731
    c_r, *_ = np.linalg.lstsq(basis(ang), rad, rcond=None)
    # the biting edge: points with no lower point within the helper's column spacing
    key = (-1.0 if upper else 1.0) * p[:, 1]  # larger = nearer the other arch
    window = np.deg2rad(12.0)
    edge = np.array([not np.any((np.abs(ang - a) < window) & (key > key[i] + 1e-9))
                     for i, a in enumerate(ang)])
    mids, occ = ang[edge], p[edge, 1]
    c_y, *_ = np.linalg.lstsq(basis(np.asarray(mids)), np.asarray(occ), rcond=None)
    theta = np.linspace(-ang.max(), ang.max(), 401)
    r = basis(theta) @ c_r
    xz = np.column_stack([r * np.sin(theta), centre_z + r * np.cos(theta)])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xz, axis=0), axis=1))])
    s -= s[len(s) // 2]
    return Arch(CubicSpline(s, xz), CubicSpline(s, basis(theta) @ c_y), float(s[-1]))


def _sphere_grid(n_u: int, n_v: int):
    """Unit-sphere parameter grid: (u around, v pole to pole) and its triangles, poles shared."""
    u = np.linspace(0.0, 2 * np.pi, n_u, endpoint=False)
    v = np.linspace(0.0, np.pi, n_v + 1)[1:-1]
    uu, vv = np.meshgrid(u, v)
    tris = []
    for j in range(n_v - 2):
        for i in range(n_u):
            a, b = j * n_u + i, j * n_u + (i + 1) % n_u
            c, d = a + n_u, b + n_u
            tris += [(a, c, b), (b, c, d)]
    top, bottom = (n_v - 1) * n_u, (n_v - 1) * n_u + 1
    for i in range(n_u):
        tris.append((top, i, (i + 1) % n_u))
        k = (n_v - 2) * n_u
        tris.append((bottom, k + (i + 1) % n_u, k + i))
    u_all = np.concatenate([uu.ravel(), [0.0, 0.0]])
    v_all = np.concatenate([vv.ravel(), [0.0, np.pi]])  # the poles: top, bottom
    return u_all, v_all, np.asarray(tris, dtype=np.int64)


def tooth(kind: str, width: float, depth: float, height: float, neck: float,
          n_u: int = 16, n_rows: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """One tooth crown in its own frame (m): x mesiodistal, z labio-lingual (+ labial), y from
    the biting end (y = 0: the incisal edge or the cusp tips) to the neck (y = height + neck,
    inside the gum).

    The crown is a rounded box, widest near the biting end and narrowing to the neck, its end
    rounded over about a millimetre; incisors thin to a blade at the edge, the canine rises to
    one cusp, premolars to two (buccal and lingual) and molars to four."""
    u = np.linspace(0.0, 2 * np.pi, n_u, endpoint=False)
    t = np.linspace(0.0, 1.0, n_rows + 1)[1:]  # 0 the biting end (a pole) .. 1 the neck
    uu, tt = np.meshgrid(u, t)
    cu, su = np.cos(uu), np.sin(uu)
    e = 0.5  # superellipse exponent: a rounded box section
    sx = np.sign(su) * np.abs(su) ** e
    sz = np.sign(cu) * np.abs(cu) ** e
    total = height + neck
    y = tt * total
    round_len = min(0.0012, 0.3 * height) / total
    end = np.sqrt(1.0 - (1.0 - np.clip(tt / round_len, 0.0, 1.0)) ** 2)
    along = y / total
    w_scale = end * (1.0 - 0.30 * along ** 2)
    d_scale = end * (1.0 - 0.15 * along ** 2)
    if kind == "incisor":  # a blade: thin at the edge, fuller towards the neck
        w_scale = np.sqrt(end) * (1.0 - 0.30 * along ** 2)
        d_scale = d_scale * (0.22 + 0.78 * np.sqrt(np.clip(y / height, 0.0, 1.0)))
    elif kind == "canine":
        d_scale = d_scale * (0.45 + 0.55 * np.sqrt(np.clip(y / height, 0.0, 1.0)))
    px = 0.5 * width * sx * w_scale
    pz = 0.5 * depth * sz * d_scale
    xn, zn = sx, sz
    near_end = np.clip(1.0 - y / (0.4 * height), 0.0, 1.0)
    if kind == "canine":  # one cusp: the edge falls away from the middle
        drop = 0.25 * height * np.abs(xn) ** 1.3
    elif kind == "premolar":
        drop = 0.18 * height * (1.0 - np.exp(-((zn - 0.45) / 0.4) ** 2) - 0.8 * np.exp(-((zn + 0.45) / 0.4) ** 2)).clip(0, 1)
    elif kind == "molar":
        cusps = sum(np.exp(-(((xn - a) / 0.45) ** 2 + ((zn - b) / 0.45) ** 2))
                    for a in (-0.5, 0.5) for b in (-0.5, 0.5))
        drop = 0.16 * height * (1.0 - cusps).clip(0, 1)
    else:
        drop = np.zeros_like(px)
    y = y + drop * near_end
    pts = np.column_stack([px.ravel(), y.ravel(), pz.ravel()])
    pole = len(pts)
    pts = np.vstack([pts, [0.0, 0.0, 0.0], [0.0, total, 0.0]])
    tris = []
    for j in range(n_rows - 1):
        for i in range(n_u):
            a, b = j * n_u + i, j * n_u + (i + 1) % n_u
            tris += [(a, b, a + n_u), (b, b + n_u, a + n_u)]
    last = (n_rows - 1) * n_u
    for i in range(n_u):
        tris.append((pole, (i + 1) % n_u, i))
        tris.append((pole + 1, last + i, last + (i + 1) % n_u))
    return pts, np.asarray(tris, dtype=np.int64)


#: the front teeth reach further out of the gum than the arch's biting line (the helpers' arch
#: is flat): mm by kind, upper / lower. The upper incisors show 1-3 mm below the upper lip
#: of a relaxed open mouth.
EXTRUSION_MM = {"incisor": (3.4, 0.5), "canine": (1.8, 0.3), "premolar": (0.0, 0.0), "molar": (0.0, 0.0)}


def teeth_on_arch(arch: Arch, upper: bool, lingual_shift_m: float = 0.0, raise_m: float = 0.0):
    """The fourteen teeth of one arch placed along it from the midline: (points, triangles,
    tooth index per point). Widths are the mean adult widths, scaled to the arch by at most 5 %
    (a long arch keeps room behind the second molars). ``raise_m`` moves the biting ends towards
    the other arch, ``lingual_shift_m`` inwards (the lower incisors' overbite and overjet)."""
    widths = np.asarray(UPPER_WIDTHS_MM if upper else LOWER_WIDTHS_MM) * 1e-3
    scale = min(1.05, arch.half_length_m / widths.sum())
    widths = widths * scale
    pts, tris, which = [], [], []
    offset = k = 0
    for side in (-1.0, 1.0):
        start = 0.0
        for kind, w in zip(TOOTH_KINDS, widths):
            s = side * (start + 0.5 * w)
            start += w
            extra = EXTRUSION_MM[kind][0 if upper else 1] * 1e-3
            h = CROWN_HEIGHT_MM[kind][0 if upper else 1] * 1e-3 * scale + extra
            d = CROWN_DEPTH_MM[kind] * 1e-3 * scale
            local, tri = tooth(kind, 0.94 * w, d, h, 0.25 * h)
            centre = arch.point(s)[0]
            t, out = arch.tangent(s)[0], arch.outward(s)[0]
            towards_root = np.array([0.0, 1.0 if upper else -1.0, 0.0])
            lean = np.deg2rad(16.0 if kind == "incisor" else 6.0)  # front crowns lean forward
            axis = np.cos(lean) * towards_root - np.sin(lean) * out
            labial = out - np.dot(out, axis) * axis
            labial /= np.linalg.norm(labial)
            mesio = np.cross(axis, labial)
            end = centre + ((-1.0 if upper else 1.0) * (raise_m + extra)) * np.array([0.0, 1.0, 0.0]) - lingual_shift_m * out
            world = end + local[:, :1] * mesio + local[:, 1:2] * axis + local[:, 2:3] * labial
            if np.dot(np.cross(mesio, axis), labial) < 0:  # keep the triangles wound outwards
                tri = tri[:, ::-1]
            pts.append(world)
            tris.append(tri + offset)
            which.append(np.full(len(world), k))
            offset += len(world)
            k += 1
    return np.concatenate(pts), np.concatenate(tris), np.concatenate(which)


def sweep(path: np.ndarray, up: np.ndarray, half_width: np.ndarray, half_height: np.ndarray,
          n_around: int = 16, exponent: float = 0.6, cap: bool = True):
    """A tube swept along ``path`` (k, 3): at each point a superellipse section of half-width
    ``half_width`` (k,) across the path (horizontal, perpendicular to ``up``) and half-height
    ``half_height`` (k,) along ``up`` (k, 3); ends closed by fans when ``cap``."""
    path = np.asarray(path, dtype=float)
    k = len(path)
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    up = np.asarray(up, dtype=float)
    up = up - np.sum(up * tangent, axis=1, keepdims=True) * tangent
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    side = np.cross(tangent, up)
    a = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    ca, sa = np.cos(a), np.sin(a)
    cx = np.sign(ca) * np.abs(ca) ** exponent
    cy = np.sign(sa) * np.abs(sa) ** exponent
    ring = (path[:, None, :] + half_width[:, None, None] * cx[None, :, None] * side[:, None, :]
            + half_height[:, None, None] * cy[None, :, None] * up[:, None, :])
    pts = ring.reshape(-1, 3)
    tris = []
    for i in range(k - 1):
        for j in range(n_around):
            p, q = i * n_around + j, i * n_around + (j + 1) % n_around
            tris += [(p, q, q + n_around), (p, q + n_around, p + n_around)]
    if cap:
        first, last = len(pts), len(pts) + 1
        pts = np.vstack([pts, path[0], path[-1]])
        for j in range(n_around):
            tris.append((first, (j + 1) % n_around, j))
            base = (k - 1) * n_around
            tris.append((last, base + j, base + (j + 1) % n_around))
    return pts, np.asarray(tris, dtype=np.int64)


def smooth_path(control: np.ndarray, n: int) -> np.ndarray:
    """``n`` points along a C2 curve through the ``control`` points (k, 3), by chord length."""
    c = np.asarray(control, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    return CubicSpline(s, c)(np.linspace(0.0, s[-1], n))


def gum_ridge(arch: Arch, upper: bool, crown_height_m: float, depth_m: float,
              n: int = 60):
    """The gum along an arch: a soft ridge over the teeth's necks (points, triangles), from the
    gum line (``crown_height_m`` beyond the biting edge, towards the root) about 5 mm further."""
    s = np.linspace(-arch.half_length_m, arch.half_length_m, n)
    centre = arch.point(s)
    towards_root = 1.0 if upper else -1.0
    centre[:, 1] += towards_root * (crown_height_m + 0.0022)
    ups = np.tile([0.0, 1.0, 0.0], (n, 1))
    taper = np.clip((arch.half_length_m - np.abs(s)) / 0.006, 0.35, 1.0)
    return sweep(centre, ups, np.full(n, 0.5 * depth_m + 0.0013) * taper, np.full(n, 0.0035) * taper,
                 n_around=14, exponent=0.7)


def mandible(condyle_x_m: float, arch: Arch, gonion: np.ndarray, chin_y_m: float, n: int = 90):
    """The lower jaw bone: from each condyle (x = +-condyle_x_m on the hinge axis) down the ramus
    to the angle (``gonion`` (3,), its left side), along the body under the lower teeth to the
    symphysis, whose lower border is at ``chin_y_m``; (points, triangles)."""
    gl = np.asarray(gonion, dtype=float)
    s_back = 0.8 * arch.half_length_m
    s_body = np.linspace(-s_back, s_back, 9)
    body = arch.point(s_body)
    crest = arch.occlusal_y(s_body) - 0.011  # under the lower teeth's necks
    floor = chin_y_m + (gl[1] - chin_y_m) * (np.abs(s_body) / s_back) ** 1.5
    body[:, 1] = 0.5 * (crest + floor)
    body[:, :1] *= 1.0 + 0.12 * (np.abs(s_body) / s_back)[:, None]  # the body flares backwards
    body[:, 2] -= 0.003
    left = [np.array([-condyle_x_m, 0.0, 0.0]), np.array([-condyle_x_m * 0.98, -0.028, -0.004]),
            gl * np.array([-1.0, 1.0, 1.0])]
    right = [p * np.array([-1.0, 1.0, 1.0]) for p in left[::-1]]
    control = np.vstack(left + list(body) + right)
    path = smooth_path(control, n)
    # the section: ramus thin and deep (front-back), body thick and tall; blend by height
    height_t = np.clip(-path[:, 1] / abs(gl[1]), 0.0, 1.0)  # 0 at the condyle .. 1 at the angle
    along_ramus = np.abs(path[:, 0]) > 0.85 * condyle_x_m
    up = np.where(along_ramus[:, None], np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]))
    # smooth the twist from the ramus's forward-facing section to the body's upright one
    for _ in range(6):
        up[1:-1] = 0.25 * up[:-2] + 0.5 * up[1:-1] + 0.25 * up[2:]
    half_w = np.where(along_ramus, 0.0035 + 0.0010 * height_t, 0.0050)
    half_h = np.where(along_ramus, 0.006 + 0.008 * height_t, 0.5 * (np.interp(np.abs(path[:, 0]), [0, condyle_x_m], [0.026, 0.024])))
    for arr in (half_w, half_h):
        for _ in range(4):
            arr[1:-1] = 0.25 * arr[:-2] + 0.5 * arr[1:-1] + 0.25 * arr[2:]
    return sweep(path, up, half_w, half_h, n_around=18, exponent=0.55)


def maxilla(arch: Arch, crown_height_m: float, n: int = 60):
    """The upper jaw's alveolar bone over the upper teeth's roots (points, triangles)."""
    s = np.linspace(-0.92 * arch.half_length_m, 0.92 * arch.half_length_m, n)
    centre = arch.point(s)
    centre[:, 1] += crown_height_m + 0.009
    centre[:, 2] -= 0.002
    ups = np.tile([0.0, 1.0, 0.0], (n, 1))
    return sweep(centre, ups, np.full(n, 0.0045), np.full(n, 0.0075), n_around=16, exponent=0.6)


def fit_inside(points: np.ndarray, skin_points: np.ndarray, skin_normals: np.ndarray,
               clearance_m: float, iterations: int = 4) -> np.ndarray:
    """Move the ``points`` (k, 3) of a part inward wherever they lie closer to the skin than
    ``clearance_m`` (or outside it): each goes along the inward normal of its nearest skin node
    by the shortfall. The depth is measured along that node's unit outward normal
    ``skin_normals`` (n, 3), so ``skin_points`` should be fine enough for the part's size."""
    from scipy.spatial import cKDTree

    tree = cKDTree(skin_points)
    p = np.asarray(points, dtype=float).copy()
    for _ in range(iterations):
        _, i = tree.query(p)
        depth = -np.einsum("ij,ij->i", p - skin_points[i], skin_normals[i])  # > 0 inside
        short = np.clip(clearance_m - depth, 0.0, None)
        if not short.any():
            break
        p -= short[:, None] * skin_normals[i]
    return p


def winding_number(points: np.ndarray, surf_points: np.ndarray, surf_tris: np.ndarray,
                   chunk: int = 64) -> np.ndarray:
    """Generalised winding number (k,) of ``points`` about a closed, outward-wound triangle
    surface: about 1 inside, 0 outside (van Oosterom and Strackee's solid angle per triangle)."""
    out = np.empty(len(points))
    a0, b0, c0 = (surf_points[surf_tris[:, k]] for k in range(3))
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk, None, :]
        a, b, c = a0[None] - p, b0[None] - p, c0[None] - p
        la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
        det = np.einsum("kfi,kfi->kf", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("kfi,kfi->kf", a, b) * lc
               + np.einsum("kfi,kfi->kf", b, c) * la + np.einsum("kfi,kfi->kf", c, a) * lb)
        out[s:s + chunk] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


def signed_depth(points: np.ndarray, surf_points: np.ndarray, surf_tris: np.ndarray,
                 samples: np.ndarray, near_m: float = 0.01) -> np.ndarray:
    """Depth (k,) m of ``points`` under a closed surface: the distance to its nearest ``samples``
    (points spread finely over it), positive inside, negative outside by the winding number.
    Only points within ``near_m`` of the surface are tested for the side (the winding number is
    the cost); the others are taken to be inside, as a part built inside the head comes out
    through the skin only by passing near it first."""
    from scipy.spatial import cKDTree

    dist = cKDTree(samples).query(points)[0]
    near = dist < near_m
    inside = np.ones(len(points), dtype=bool)
    if near.any():
        inside[near] = winding_number(points[near], surf_points, surf_tris) > 0.5
    return np.where(inside, dist, -dist)
