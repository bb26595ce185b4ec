"""A small OBJ of the MakeHuman base mesh's structure, for the importer's tests.

Decimetres, +y up, +z forward, like hm08. Group ``body`` is one closed quad mesh: a head and
neck lofted round the vertical axis (rows of a grid, capped at the top and the bottom), and on
its front a patch of rings round the mouth, as MakeHuman's: the rings close in on the lips'
contact (an edge loop whose upper and lower halves nearly touch), then go on inwards as a pouch
behind the lips, closed at its far end. Helpers: upper and lower teeth (curved plates along an
arch), the tongue, two eyes; joint cubes: the jaw's head and tail, the neck, the eyes.
"""

from __future__ import annotations

import numpy as np

ROWS, COLS = 34, 48  # the loft: rows bottom (neck) to top, columns round the head
HOLE_ROWS = (12, 17)  # grid rows replaced by the mouth patch (a hole of 5 x 8 faces)
HOLE_COLS = (20, 28)
MOUTH_RINGS = 6  # rings from the hole's edge in to the contact loop
POUCH_RINGS = 5


def _section(y: np.ndarray):
    """Half-width a and depth of the front b (dm) and the centre's z of the loft at height y."""
    # neck below y = 6.15, head above; widest at the cheeks and the skull
    neck = y < 6.2
    a = np.where(neck, 0.55, 0.62 + 0.12 * np.sin(np.clip((y - 6.2) / 2.0, 0, 1) * np.pi) - 0.06 * (y > 7.9))
    b = np.where(neck, 0.55, 0.95 - 0.12 * np.clip((y - 7.4) / 1.2, 0, 1))
    zc = np.where(neck, 0.05, 0.55)
    return a, b, zc


def _loft_point(row: float, col: float) -> np.ndarray:
    y = 5.2 + 3.2 * row / (ROWS - 1)
    phi = 2 * np.pi * col / COLS - np.pi  # 0 (the front, +z) at column COLS / 2
    a, b, zc = _section(np.asarray(y))
    back = np.cos(phi) < 0
    depth = np.where(back, 0.6 * b, b)
    return np.array([float(a) * np.sin(phi), y, float(zc + depth * np.cos(phi))])


def make_obj(path) -> None:
    """Write the synthetic head to ``path``."""
    verts: list = []
    groups: dict[str, list] = {}

    def v(p) -> int:
        verts.append(np.asarray(p, dtype=float))
        return len(verts)  # 1-based

    grid = {}
    r0, r1 = HOLE_ROWS
    c0, c1 = HOLE_COLS
    for r in range(ROWS):
        for c in range(COLS):
            if r0 < r < r1 and c0 < c < c1:
                continue  # inside the hole
            grid[r, c] = v(_loft_point(r, c))
    body = groups.setdefault("body", [])
    for r in range(ROWS - 1):
        for c in range(COLS):
            cn = (c + 1) % COLS
            if r0 <= r < r1 and c0 <= c < c1:
                continue
            body.append([grid[r, c], grid[r, cn], grid[r + 1, cn], grid[r + 1, c]])
    # the hole's boundary, counter-clockwise seen from the front
    ring = ([(r0, c) for c in range(c1, c0, -1)] + [(r, c0) for r in range(r0, r1)]
            + [(r1, c) for c in range(c0, c1)] + [(r, c1) for r in range(r1, r0, -1)])
    outer = np.array([verts[grid[k] - 1] for k in ring])
    n = len(ring)
    centre = np.array([0.0, 6.61, 1.55])
    ang = np.arctan2(outer[:, 1] - centre[1], outer[:, 0] - centre[0])
    contact = np.column_stack([0.245 * np.cos(ang), centre[1] + 0.008 * np.sin(ang),
                               centre[2] - 0.12 * np.cos(ang) ** 2])
    rings = [[grid[k] for k in ring]]
    for k in range(1, MOUTH_RINGS + 1):
        t = k / MOUTH_RINGS
        pts = (1 - t) * outer + t * contact
        pts[:, 2] += 0.05 * np.sin(np.pi * t)  # the lips bulge forward
        rings.append([v(p) for p in pts])
    for k in range(1, POUCH_RINGS + 1):  # the pouch behind the lips
        t = k / POUCH_RINGS
        pts = contact.copy()
        pts[:, 0] *= 1.0 - 0.3 * t
        pts[:, 1] = centre[1] + (0.008 + 0.25 * np.sin(0.5 * np.pi * t)) * np.sin(ang)
        pts[:, 2] = contact[:, 2] - 0.7 * t
        rings.append([v(p) for p in pts])
    for a, b in zip(rings[:-1], rings[1:]):
        for i in range(n):
            j = (i + 1) % n
            body.append([a[i], b[i], b[j], a[j]])
    # close the pouch's far ring with a grid patch on its rectangle (n = 2 (w + h))
    last = rings[-1]
    w, h = c1 - c0, r1 - r0
    patch = {}
    loop = ([(0, x) for x in range(w, 0, -1)] + [(y, 0) for y in range(0, h)]
            + [(h, x) for x in range(0, w)] + [(y, w) for y in range(h, 0, -1)])
    for idx, key in enumerate(loop):
        patch[key] = last[idx]
    far = np.array([verts[i - 1] for i in last])
    for y in range(1, h):
        for x in range(1, w):
            patch[y, x] = v(far.mean(axis=0) + np.array([0.2 * (x / w - 0.5), 0.3 * (y / h - 0.5), -0.02]))
    for y in range(h):
        for x in range(w):
            body.append([patch[y, x], patch[y, x + 1], patch[y + 1, x + 1], patch[y + 1, x]])
    # caps: the top and the bottom rows closed by fans of quads on a centre point
    for row, y_off, sign in ((ROWS - 1, 0.02, 1), (0, -0.02, -1)):
        ids = [grid[row, c] for c in range(COLS)]
        mid = np.mean([verts[i - 1] for i in ids], axis=0)
        hub = v(mid + np.array([0.0, y_off, 0.0]))
        for c in range(0, COLS, 2):
            a_, b_, c_ = ids[c], ids[(c + 1) % COLS], ids[(c + 2) % COLS]
            body.append([a_, b_, c_, hub] if sign > 0 else [hub, c_, b_, a_])

    def box(name, centre_, size):
        cx, cy, cz = centre_
        sx, sy, sz = size
        ids = [v((cx + dx * sx, cy + dy * sy, cz + dz * sz)) for dx in (-0.5, 0.5) for dy in (-0.5, 0.5) for dz in (-0.5, 0.5)]
        q = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        groups.setdefault(name, []).extend([[ids[i] for i in f] for f in q])

    def arch_plate(name, y_edge, y_root, z_front):
        s = np.linspace(-1.0, 1.0, 13)
        xs, zs = 0.31 * np.sin(1.1 * s), z_front - 0.5 * (1 - np.cos(1.1 * s))
        lab = [(x, y, z) for x, z in zip(xs, zs) for y in (y_edge, y_root)]
        ids = [v(p) for p in lab]
        lingual = [v((0.75 * x, 0.5 * (y_edge + y_root), z - 0.08)) for x, z in zip(xs, zs)]
        out = groups.setdefault(name, [])
        for i in range(12):
            out.append([ids[2 * i], ids[2 * i + 2], ids[2 * i + 3], ids[2 * i + 1]])
            out.append([ids[2 * i + 1], ids[2 * i + 3], lingual[i + 1], lingual[i]])
            out.append([lingual[i], lingual[i + 1], ids[2 * i + 2], ids[2 * i]])

    arch_plate("helper-upper-teeth", 6.60, 6.83, 1.50)
    arch_plate("helper-lower-teeth", 6.71, 6.45, 1.46)
    box("helper-tongue", (0.0, 6.52, 1.05), (0.4, 0.12, 0.6))
    for side in (1, -1):
        box(f"helper-{'l' if side > 0 else 'r'}-eye", (0.308 * side, 7.284, 1.20), (0.25, 0.25, 0.25))
        box(f"joint-{'l' if side > 0 else 'r'}-eye", (0.308 * side, 7.284, 1.245), (0.07, 0.07, 0.07))
    box("joint-mouth", (0.0, 6.885, 0.641), (0.074, 0.074, 0.074))
    box("joint-jaw", (0.0, 6.191, 1.425), (0.074, 0.074, 0.074))
    box("joint-neck", (0.0, 5.890, 0.068), (0.074, 0.074, 0.074))
    with open(path, "w") as fh:
        fh.write("# synthetic head of the MakeHuman base mesh's structure (animajaw tests)\n")
        for p in verts:
            fh.write(f"v {p[0]:.5f} {p[1]:.5f} {p[2]:.5f}\n")
        for name, faces in groups.items():
            fh.write(f"g {name}\n")
            for f in faces:
                fh.write("f " + " ".join(str(i) for i in f) + "\n")
