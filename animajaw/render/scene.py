"""The face scene: a pyvista plotter whose actors are built once and updated in place each frame.

Layout "single" shows one source; "both" shows the commanded skin (left) beside the read-back
skin (right), the read-back one coloured by each node's distance from the commanded skin (mm,
scalar bar), with linked cameras. Each view holds the skin (smooth-shaded with vertex normals
recomputed per frame), the upper and lower teeth and the jaw bones, and a text overlay.
``update`` only writes new coordinates (and normals, scalars, text) into the existing VTK
arrays: no actor is created after construction.

Camera presets look at the head (origin mid-condyles, +x subject's left, +y up, +z forward)
from a distance that frames the whole skin: "front" from +z, "profile" from the subject's right
(-x), "three-quarter" between. The rigid parts are drawn by their material (``PART_STYLE``):
teeth, gums, tongue, the mouth's lining, eyes with their irises, and the jaw bones, which show
only in x-ray (a translucent skin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animajaw.kinematics.pose import hinge_rotation
from animajaw.render import backend
from animajaw.render.meshes import VertexNormals, cells, inside_faces, vertex_normals
from animajaw.render.mouth import MouthInside
from animajaw.render.skinstream import SkinState

SKIN_RGB = (0.87, 0.66, 0.55)
LIP_RGB = (0.74, 0.42, 0.42)
TEETH_RGB = (0.95, 0.93, 0.85)
BONE_RGB = (0.86, 0.81, 0.70)
#: how each material of a rigid part is drawn: colour (None: the part's own per-point colours)
#: and VTK's lighting coefficients; "xray": drawn only when the skin is translucent (True) or
#: only when it is solid (False, the mouth's lining: it would hide the bones it covers)
PART_STYLE = {
    "tooth": dict(color=TEETH_RGB, ambient=0.25, diffuse=0.75, specular=0.45, specular_power=40.0),
    "gum": dict(color=(0.80, 0.45, 0.47), ambient=0.25, diffuse=0.75, specular=0.25, specular_power=20.0),
    "tongue": dict(color=(0.78, 0.40, 0.42), ambient=0.25, diffuse=0.75, specular=0.35, specular_power=25.0),
    "lining": dict(color=(0.52, 0.20, 0.22), ambient=0.30, diffuse=0.65, specular=0.15, specular_power=15.0,
                   xray=False),
    "eye": dict(color=None, ambient=0.25, diffuse=0.75, specular=0.7, specular_power=60.0),
    "bone": dict(color=BONE_RGB, ambient=0.2, diffuse=0.8, specular=0.3, specular_power=30.0, xray=True),
}
BACKGROUND_TOP = (0.36, 0.40, 0.47)
BACKGROUND_BOTTOM = (0.10, 0.11, 0.14)
ERROR_RGB = [SKIN_RGB, (0.95, 0.62, 0.25), (0.85, 0.10, 0.10)]
CAMERA_DIRECTIONS = {
    "front": (0.0, 0.0, 1.0),
    "profile": (-1.0, 0.0, 0.0),
    "three-quarter": (-0.62, 0.12, 0.78),
}
CAMERAS = tuple(CAMERA_DIRECTIONS)
VIEW_ANGLE_DEG = 30.0
#: the skin's bounding sphere fills this fraction of the view's height
FRAME_FILL = 0.9
ANTI_ALIASING = ("msaa", "fxaa", "ssaa", "none")


@dataclass(frozen=True)
class FrameInfo:
    """The overlay of one frame: trajectory time (s), label of the view's source, loop rate
    (Hz, NaN unknown), fault summary ("" none), skin mode, optional extra line."""

    t_s: float
    source: str
    loop_hz: float = float("nan")
    faults: str = ""
    mode: str = ""
    extra: str = ""


def overlay_text(info: FrameInfo, state: SkinState, max_error_mm: float | None = None) -> str:
    """The overlay's lines: time, pose (hinge deg, translation mm, throat mm), loop rate, faults,
    and a warning when the skin folded."""
    p = state.pose
    tx, ty, tz = (1e3 * v for v in p.translation_m)
    up, fwd = (1e3 * v for v in p.throat_m)
    lines = [
        f"{info.source}   t = {info.t_s:6.2f} s" + (f"   [{info.mode}]" if info.mode else ""),
        f"hinge {np.degrees(p.hinge_rad):5.1f} deg",
        f"jaw x {tx:+5.1f}  y {ty:+5.1f}  z {tz:+5.1f} mm",
        f"throat up {up:+5.1f}  fwd {fwd:+5.1f} mm",
    ]
    if np.isfinite(info.loop_hz):
        lines.append(f"loop {info.loop_hz:5.1f} Hz")
    if max_error_mm is not None:
        lines.append(f"max skin distance {max_error_mm:4.2f} mm")
    if info.faults:
        lines.append(info.faults)
    if state.folded:
        lines.append(f"skin folded: {state.folded} triangles turned over")
    if info.extra:
        lines.append(info.extra)
    return "\n".join(lines)


class _TextOverlay:
    """Upper-left text of a view: a plain vtkTextActor with a fixed font size (a corner
    annotation refits its font to the viewport at every render: several ms per frame)."""

    def __init__(self, plotter, pv):
        from vtkmodules.vtkRenderingCore import vtkTextActor

        self.actor = vtkTextActor()
        prop = self.actor.GetTextProperty()
        prop.SetFontSize(13)
        prop.SetColor(1.0, 1.0, 1.0)
        prop.SetShadow(True)
        prop.SetVerticalJustificationToTop()
        self.actor.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
        self.actor.GetPositionCoordinate().SetValue(0.012, 0.985)
        plotter.add_actor(self.actor, reset_camera=False, name=None)
        self._text = None

    def set(self, text: str) -> None:
        if text != self._text:  # re-rasterised only when it changes
            self.actor.SetInput(text)
            self._text = text

    def SetText(self, _corner: int, text: str) -> None:  # noqa: N802 (VTK-style alias)
        self.set(text)


def _add_lights(plotter, pv) -> None:
    """A key light above-left of the camera, a dimmer fill from the right and below, a weak
    headlight: fewer lights than VTK's light kit, the same modelling (per-fragment lighting
    on a CPU renderer costs per light)."""
    renderer = plotter.renderer  # this subplot only
    renderer.remove_all_lights()
    for position, intensity in (((-1.0, 1.2, 1.4), 0.75), ((1.2, -0.3, 1.0), 0.35),
                                ((0.0, 0.0, 1.0), 0.2)):
        renderer.add_light(pv.Light(position=position, focal_point=(0.0, 0.0, 0.0),
                                   light_type="camera light", intensity=intensity))


class _View:
    """One subplot's meshes: skin, bones, text."""

    def __init__(self, plotter, pv, face, rest: SkinState, coloured: bool, opacity: float,
                 error_mm_max: float, show_bones: bool):
        self.triangles = np.asarray(face.triangles, dtype=np.int64)
        out = rest.skin_m - rest.skin_m.mean(axis=0)
        # wind the triangles outwards whatever the mesh's winding: back faces are then the
        # inside of the skin, drawn dark (the mouth's interior, seen between the lips)
        if np.sum(vertex_normals(rest.skin_m, self.triangles) * out) < 0:
            self.triangles = self.triangles[:, ::-1].copy()
        self.normals = VertexNormals(self.triangles, len(rest.skin_m))
        self.skin = pv.PolyData(rest.skin_m.copy(), cells(self.triangles))
        self.skin.point_data["Normals"] = self.normals(rest.skin_m)
        self.skin.point_data.active_normals_name = "Normals"
        material = dict(smooth_shading=False, ambient=0.18, diffuse=0.82, specular=0.12,
                        specular_power=18.0, opacity=opacity, show_scalar_bar=False,
                        interpolation="gouraud")
        self.coloured = coloured
        if coloured:
            from matplotlib.colors import LinearSegmentedColormap

            self.skin.point_data["distance_mm"] = np.zeros(len(rest.skin_m))
            cmap = LinearSegmentedColormap.from_list("skin_error", ERROR_RGB)
            self.actor = plotter.add_mesh(self.skin, scalars="distance_mm", cmap=cmap,
                                          clim=(0.0, error_mm_max), **material)
            plotter.add_scalar_bar(title="mm from\ncommanded", n_labels=3, fmt="%.1f",
                                   vertical=True, position_x=0.86, position_y=0.12,
                                   width=0.06, height=0.55, title_font_size=12,
                                   label_font_size=11, color="white")
        else:
            self.skin.point_data["rgb"] = self._skin_colours(face)
            self.actor = plotter.add_mesh(self.skin, scalars="rgb", rgb=True, **material)
        self.mouth = MouthInside(plotter, pv, face, rest.skin_m, self.triangles,
                                 self.skin.point_data["Normals"])
        self.bones = {}
        self.part_actors = []  # (actor, shown in x-ray: True only then, False never, None always)
        self._normals = {}
        for part in face.bones:
            style = dict(PART_STYLE[part.material])
            xray = style.pop("xray", None)
            if xray and not show_bones:
                continue
            points = rest.bones_m[part.name]
            mesh = pv.PolyData(points.copy(), cells(part.triangles))
            mesh.point_data["Normals"] = vertex_normals(points, part.triangles)
            mesh.point_data.active_normals_name = "Normals"
            colour = style.pop("color")
            if colour is None:
                mesh.point_data["rgb"] = part.rgb
                actor = plotter.add_mesh(mesh, scalars="rgb", rgb=True, interpolation="gouraud",
                                         show_scalar_bar=False, **style)
            else:
                actor = plotter.add_mesh(mesh, color=colour, interpolation="gouraud", **style)
            # a closed part's inside never shows: not drawing it saves its rasterising (the
            # picture the same to a few pixels, measured)
            actor.prop.culling = inside_faces(points, part.triangles)
            self.part_actors.append((actor, xray))
            self.bones[part.name] = mesh
            if part.carrier == "jaw":  # the skull's parts never move: written once
                self._normals[part.name] = np.asarray(mesh.point_data["Normals"]).copy()
        self.text = _TextOverlay(plotter, pv)

    @staticmethod
    def _skin_colours(face) -> np.ndarray:
        """(n, 3) uint8: skin tone, the lips (their regions) redder; the border is blended over
        the one ring of triangles that crosses it."""
        from animajaw.skin import regions as R

        w = np.isin(face.labels, (R.UPPER_LIP, R.LOWER_LIP)).astype(float)[:, None]
        rgb = (1 - w) * np.array(SKIN_RGB) + w * np.array(LIP_RGB)
        return np.round(255 * rgb).astype(np.uint8)

    def set_opacity(self, opacity: float) -> None:
        """Skin opacity; below 1 ("x-ray") the jaw bones show and the mouth's dark lining and
        the lips' inner faces are hidden (they would hide the bones they cover)."""
        self.actor.prop.opacity = opacity
        solid = opacity >= 1.0
        # solid, the skin's back faces never show: wherever the inside can be seen (through
        # the mouth) the lining is in front of them; culling them saves a fifth of the skin's
        # drawing (measured: 1-3 pixels of a 640x480 frame change, where a back face peeked
        # through at a fold); translucent, both sides show
        self.actor.prop.culling = "back" if solid else "none"
        self.mouth.set_visible(solid)
        for actor, xray in self.part_actors:
            actor.SetVisibility(xray is None or xray != solid)

    def update(self, state: SkinState, text: str, distance_mm: np.ndarray | None = None) -> None:
        self.skin.points[:] = state.skin_m
        self.skin.point_data["Normals"][:] = self.normals(state.skin_m)
        if self.coloured and distance_mm is not None:
            self.skin.point_data["distance_mm"][:] = distance_mm
        # mark only the changed arrays: the triangles (index buffers) are not uploaded again
        self.skin.GetPoints().Modified()  # shared with the lips
        self.skin.GetPointData().GetNormals().Modified()
        self.mouth.update(state.skin_m, self.skin.point_data["Normals"])
        if self.coloured:
            self.skin.GetPointData().GetArray("distance_mm").Modified()
        turn = hinge_rotation(state.pose.hinge_rad)  # the jaw's parts' normals turn with it
        for name, rest_normals in self._normals.items():
            mesh = self.bones[name]
            mesh.points[:] = state.bones_m[name]
            mesh.GetPoints().Modified()
            mesh.point_data["Normals"][:] = rest_normals @ turn.T
            mesh.GetPointData().GetNormals().Modified()
        self.text.set(text)


class FaceScene:
    """A plotter showing ``face``. layout "single" or "both"; size (width, height) pixels;
    camera one of ``CAMERAS``; off_screen renders without a window. ``anti_aliasing``: "msaa"
    (best edges, slowest on a CPU renderer), "fxaa", "ssaa" or "none"."""

    def __init__(self, face, rest: SkinState, layout: str = "single", size=(640, 480),
                 camera: str = "three-quarter", off_screen: bool = True, skin_opacity: float = 1.0,
                 error_mm_max: float = 2.0, show_bones: bool = True, anti_aliasing: str = "fxaa",
                 title: str = "animajaw", overlay: bool = True):
        if layout not in ("single", "both"):
            raise ValueError(f"layout = {layout!r}: expected single or both")
        if anti_aliasing not in ANTI_ALIASING:
            raise ValueError(f"anti_aliasing = {anti_aliasing!r}: expected one of {ANTI_ALIASING}")
        pv = backend.pyvista(off_screen)
        self.pv = pv
        self.layout = layout
        self.overlay = overlay
        self.size = (int(size[0]), int(size[1]))
        shape = (1, 2) if layout == "both" else (1, 1)
        self.plotter = pv.Plotter(off_screen=off_screen, window_size=self.size, shape=shape,
                                  border=False, lighting="none", title=title)
        if anti_aliasing in ("none", "fxaa"):
            self.plotter.disable_anti_aliasing()
        if anti_aliasing == "fxaa":
            # set on VTK's renderers directly: pyvista substitutes SSAA (4x the drawing on a
            # CPU renderer) in EGL and OSMesa windows, where VTK 9.7's FXAA works (measured: the
            # head's outline smoothed like multisampling's for about a fifth of its cost)
            for renderer in self.plotter.renderers:
                renderer.SetUseFXAA(True)
        if anti_aliasing == "ssaa":
            self.plotter.enable_anti_aliasing("ssaa")
        self.anti_aliasing = anti_aliasing
        self.views = []
        for col in range(shape[1]):
            self.plotter.subplot(0, col)
            self.plotter.set_background(BACKGROUND_BOTTOM, top=BACKGROUND_TOP)
            _add_lights(self.plotter, pv)
            coloured = layout == "both" and col == 1
            self.views.append(_View(self.plotter, pv, face, rest, coloured, skin_opacity,
                                    error_mm_max, show_bones))
        self.set_opacity(skin_opacity)
        if layout == "both":
            self.plotter.link_views()
        self._frame_points = np.asarray(rest.skin_m)
        lo, hi = self._frame_points.min(axis=0), self._frame_points.max(axis=0)
        self.focus_m = 0.5 * (lo + hi)
        self.camera = camera
        self.set_camera(camera)
        self._shown = False

    def set_opacity(self, opacity: float) -> None:
        """Skin opacity of every view (1 solid; e.g. 0.4 shows the teeth and jaw bones).
        (No depth peeling: with EGL/llvmpipe it dropped the translucent skin altogether.)"""
        for view in self.views:
            view.set_opacity(opacity)
        self.opacity = opacity

    def set_camera(self, name: str) -> None:
        if name not in CAMERA_DIRECTIONS:
            raise ValueError(f"camera = {name!r}: expected one of {CAMERAS}")
        d = np.asarray(CAMERA_DIRECTIONS[name], dtype=float)
        d /= np.linalg.norm(d)
        aspect = self.size[0] / self.size[1] / len(self.views)
        distance = self._framing_distance(d, aspect)
        position = self.focus_m + distance * d
        for col in range(len(self.views)):
            self.plotter.subplot(0, col)
            self.plotter.camera_position = [tuple(position), tuple(self.focus_m), (0.0, 1.0, 0.0)]
            self.plotter.camera.view_angle = VIEW_ANGLE_DEG
            self.plotter.reset_camera_clipping_range()
        self.camera = name

    def _framing_distance(self, d: np.ndarray, aspect: float) -> float:
        """How far from the focus along ``d`` the camera must be for the whole skin to fill
        FRAME_FILL of the view: each point's offset across the view over its distance from the
        camera (perspective), against the view angle's half-height (and half-width)."""
        up = np.array([0.0, 1.0, 0.0])
        right = np.cross(up, d)
        right /= np.linalg.norm(right)
        up = np.cross(d, right)
        rel = self._frame_points - self.focus_m
        across = np.maximum(np.abs(rel @ up), np.abs(rel @ right) / aspect)
        along = rel @ d  # towards the camera
        half = FRAME_FILL * np.tan(np.deg2rad(0.5 * VIEW_ANGLE_DEG))
        # the point at (across, along) fits when distance - along >= across / half
        return float(np.max(along + across / half))

    def update(self, state: SkinState, info: FrameInfo, readback: SkinState | None = None,
               readback_info: FrameInfo | None = None) -> None:
        """Write a frame into the scene. "single": ``state`` is the source shown; "both":
        ``state`` is the commanded skin and ``readback`` the read-back skin (required)."""
        def text(i, s, err=None):
            return overlay_text(i, s, err) if self.overlay else ""

        if self.layout == "single":
            self.views[0].update(state, text(info, state))
            return
        if readback is None:
            raise ValueError("layout both needs the read-back state too")
        distance_mm = 1e3 * np.linalg.norm(readback.skin_m - state.skin_m, axis=1)
        self.views[0].update(state, text(info, state))
        self.views[1].update(readback, text(readback_info or info, readback,
                                            float(distance_mm.max())), distance_mm)

    def render(self) -> None:
        if not self._shown:
            self.plotter.show(auto_close=False, interactive=False)
            self._shown = True
        self.plotter.render()

    def image(self) -> np.ndarray:
        """(height, width, 3) uint8 of the current frame (renders it)."""
        self.render()
        return self.read()

    def read(self) -> np.ndarray:
        """(height, width, 3) uint8 of the frame last rendered (read back, not rendered again)."""
        return np.asarray(self.plotter.screenshot(return_img=True))[..., :3].copy()

    def close(self) -> None:
        self.plotter.close()
