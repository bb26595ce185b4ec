"""The inside of the mouth as drawn behind the skin: a dark lining seen through an open mouth,
and the lips' inner faces, so that no gap between closed lips shows what lies behind them.

Both follow the skin each frame (``MouthInside.update``) and are hidden in x-ray, where they
would hide the bones they cover.
"""

from __future__ import annotations

import numpy as np

from animajaw.render.meshes import cells

MOUTH_RGB = (0.20, 0.06, 0.07)
LINING_RADIUS_M = 0.12  # around the mouth centre: what can be seen through an open mouth
LINING_DEPTH_M = 0.0005
#: the lips' inner faces, drawn back from the slit's edges: this deep (behind the edge, -z) and
#: reaching past the midway line to the other lip by LIP_FACE_REACH_M while the lips are less
#: than LIP_FACE_OPEN_M apart, so that a closed mouth shows lip, not the teeth, between them (the
#: pre-tensioned skin settles with its lips up to 1.5 mm apart); apart, they go straight back
LIP_FACE_DEPTH_M = 0.003
LIP_FACE_REACH_M = 0.0004
LIP_FACE_OPEN_M = 0.003
LIP_FACE_RGB = (0.55, 0.25, 0.26)


def _slit(triangles: np.ndarray, lip_pairs: np.ndarray, skin_m: np.ndarray):
    """The slit's boundary edges (E, 2), its nodes (k,) sorted, and each node's partner (k,):
    the nearest node facing it across the slit (the corners, shared by both sides, none:
    themselves)."""
    half = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    key, count = np.unique(np.sort(half, axis=1), axis=0, return_counts=True)
    edge = key[count == 1]
    lips = np.zeros(len(skin_m), dtype=bool)
    lips[np.asarray(lip_pairs).ravel()] = True
    edge = edge[lips[edge[:, 0]] & lips[edge[:, 1]]]
    nodes = np.unique(edge)
    partner = nodes.copy()
    for a, b in np.asarray(lip_pairs):
        for i, j in ((a, b), (b, a)):
            here = np.searchsorted(nodes, i)
            now = partner[here]
            if now == i or np.linalg.norm(skin_m[j] - skin_m[i]) < np.linalg.norm(skin_m[now] - skin_m[i]):
                partner[here] = j
    return edge, nodes, partner


class MouthInside:
    """The lining and the lips' inner faces of one view (pyvista meshes and their actors)."""

    def __init__(self, plotter, pv, face, skin_m: np.ndarray, triangles: np.ndarray, normals):
        # the lining: the skin's triangles near the mouth, offset inwards by LINING_DEPTH_M,
        # wound the other way and back-face culled, so they show only from inside the head
        # (through the open mouth); VTK's back-face property cannot do this (colour scalars
        # override it)
        centroid = skin_m[triangles].mean(axis=1)
        tri = triangles[np.linalg.norm(centroid - face.mouth_centre_m, axis=1) < LINING_RADIUS_M]
        self.lining_nodes = np.unique(tri)
        local = np.searchsorted(self.lining_nodes, tri)[:, ::-1]
        self.lining = pv.PolyData(self._lining_points(skin_m, normals), cells(local))
        self.lining_actor = plotter.add_mesh(self.lining, color=MOUTH_RGB, ambient=0.35,
                                             diffuse=0.5, specular=0.0)
        self.lining_actor.prop.culling = "back"
        # the lips' inner faces: a strip along each side of the slit, from its edge back into
        # the mouth (``_lip_face_points``), lip-coloured and lit from both sides
        edge, self.slit_nodes, self.slit_partner = _slit(triangles, face.lip_pairs, skin_m)
        k = len(self.slit_nodes)
        a, b = (np.searchsorted(self.slit_nodes, edge[:, c]) for c in (0, 1))
        self.lip_faces = pv.PolyData(self._lip_face_points(skin_m),
                                     cells(np.column_stack([a, b, b + k, a + k])))
        self.lip_faces_actor = plotter.add_mesh(self.lip_faces, color=LIP_FACE_RGB, ambient=0.3,
                                                diffuse=0.6, specular=0.05)

    def _lining_points(self, skin_m, normals) -> np.ndarray:
        idx = self.lining_nodes
        return skin_m[idx] - LINING_DEPTH_M * np.asarray(normals)[idx]

    def _lip_face_points(self, skin_m) -> np.ndarray:
        """(2k, 3): the slit's nodes, then each one's inner-face point: LIP_FACE_DEPTH_M back
        and, while the lips are nearly closed, half their distance plus LIP_FACE_REACH_M
        towards the node facing it (nothing once they are LIP_FACE_OPEN_M apart)."""
        edge = skin_m[self.slit_nodes]
        towards = skin_m[self.slit_partner] - edge
        apart = np.linalg.norm(towards, axis=1, keepdims=True)
        unit = towards / np.maximum(apart, 1e-12)
        reach = np.where(apart < LIP_FACE_OPEN_M, 0.5 * apart + LIP_FACE_REACH_M, 0.0)
        back = edge + reach * unit - np.array([0.0, 0.0, LIP_FACE_DEPTH_M])
        return np.vstack([edge, back])

    def update(self, skin_m: np.ndarray, normals) -> None:
        """Follow the skin (its points and vertex normals) of this frame."""
        self.lining.points[:] = self._lining_points(skin_m, normals)
        self.lining.GetPoints().Modified()
        self.lip_faces.points[:] = self._lip_face_points(skin_m)
        self.lip_faces.GetPoints().Modified()

    def set_visible(self, visible: bool) -> None:
        self.lining_actor.SetVisibility(visible)
        self.lip_faces_actor.SetVisibility(visible)
