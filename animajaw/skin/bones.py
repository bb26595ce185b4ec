"""Upper and lower jaw bones with their teeth, as triangle meshes in the head frame (metres).

Simple procedural shapes sized to the default head: the maxilla is a bar along the upper dental
arch, the mandible a bar along the lower arch continued up each ramus to its condyle at
x = +-50 mm on the hinge axis, and each tooth a small box on its arch. ``carrier`` says what
moves a mesh: "skull" (fixed) or "jaw" (``lower_jaw_transform``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INCISOR_Z_M = 0.084
OCCLUSAL_Y_M = -0.041
ARCH_HALF_WIDTH_M = 0.026
ARCH_DEPTH_M = 0.036
N_TEETH_PER_ARCH = 14


#: what a rigid part is made of: how the renderer draws it
MATERIALS = ("bone", "tooth", "gum", "tongue", "eye", "lining")


@dataclass(frozen=True)
class BoneMesh:
    """One rigid part under or beside the skin: name, points (n, 3) m, triangles (F, 3),
    carrier "skull" or "jaw" (what moves it), material (one of ``MATERIALS``) and optional
    per-point colours rgb (n, 3) uint8 (the eyes' irises)."""

    name: str
    points: np.ndarray
    triangles: np.ndarray
    carrier: str
    material: str = "bone"
    rgb: np.ndarray | None = None

    def __post_init__(self):
        if self.carrier not in ("skull", "jaw"):
            raise ValueError(f"BoneMesh {self.name}: carrier = {self.carrier!r}: expected skull or jaw")
        if self.material not in MATERIALS:
            raise ValueError(f"BoneMesh {self.name}: material = {self.material!r}: expected one of {MATERIALS}")


def _arch(n: int, y: float) -> np.ndarray:
    """n points along the U-shaped dental arch (parabola in x-z) at height y, left to right."""
    s = np.linspace(-1.0, 1.0, n)
    x = ARCH_HALF_WIDTH_M * s
    z = INCISOR_Z_M - ARCH_DEPTH_M * s**2
    return np.column_stack([x, np.full(n, y), z])


def _tube(path: np.ndarray, width_m: float, height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed box-section bar swept along ``path`` (k, 3); returns (points, triangles)."""
    k = len(path)
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    up = np.array([0.0, 1.0, 0.0])
    side = np.cross(tangent, up)
    bad = np.linalg.norm(side, axis=1) < 1e-6
    side[bad] = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    normal = np.cross(side, tangent)
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    pts = np.concatenate(
        [path + 0.5 * (a * width_m * side + b * height_m * normal) for a, b in corners], axis=0
    ).reshape(4, k, 3).transpose(1, 0, 2).reshape(-1, 3)
    tris = []
    for i in range(k - 1):
        for c in range(4):
            p, q = i * 4 + c, i * 4 + (c + 1) % 4
            tris += [(p, q, q + 4), (p, q + 4, p + 4)]
    tris += [(0, 2, 1), (0, 3, 2)]
    last = (k - 1) * 4
    tris += [(last, last + 1, last + 2), (last, last + 2, last + 3)]
    return pts, np.asarray(tris, dtype=np.int64)


def _teeth(y_top: float, y_bottom: float) -> tuple[np.ndarray, np.ndarray]:
    centres = _arch(N_TEETH_PER_ARCH, 0.5 * (y_top + y_bottom))
    pts, tris = [], []
    half_h = 0.5 * abs(y_top - y_bottom)
    for i, c in enumerate(centres):
        size = 0.0032 if abs(c[0]) < 0.012 else 0.0045
        offsets = np.array(
            [[sx * size, sy * half_h, sz * 0.0035] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        )
        base = len(pts) * 0 + i * 8
        pts.append(c + offsets)
        box = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
               (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
        tris += [(base + a, base + b, base + cc) for a, b, cc in box]
    return np.concatenate(pts), np.asarray(tris, dtype=np.int64)


def default_bones() -> list[BoneMesh]:
    """Maxilla, mandible, upper and lower teeth of the default head."""
    maxilla_pts, maxilla_tris = _tube(_arch(15, OCCLUSAL_Y_M + 0.016), 0.010, 0.012)
    # mandible: condyle -> ramus -> angle -> body along the lower arch -> other side
    ramus_l = np.array([[-0.050, 0.0, 0.0], [-0.049, -0.030, -0.004], [-0.046, -0.062, -0.002]])
    body = _arch(17, OCCLUSAL_Y_M - 0.020)
    body[:, 0] *= 1.35  # the mandible's body flares wider than the teeth
    ramus_r = ramus_l[::-1] * np.array([-1.0, 1.0, 1.0])
    mandible_pts, mandible_tris = _tube(np.vstack([ramus_l, body, ramus_r]), 0.008, 0.020)
    up_pts, up_tris = _teeth(OCCLUSAL_Y_M + 0.0095, OCCLUSAL_Y_M + 0.0003)
    lo_pts, lo_tris = _teeth(OCCLUSAL_Y_M - 0.0003, OCCLUSAL_Y_M - 0.0090)
    return [
        BoneMesh("maxilla", maxilla_pts, maxilla_tris, "skull"),
        BoneMesh("upper_teeth", up_pts, up_tris, "skull", "tooth"),
        BoneMesh("mandible", mandible_pts, mandible_tris, "jaw"),
        BoneMesh("lower_teeth", lo_pts, lo_tris, "jaw", "tooth"),
    ]
