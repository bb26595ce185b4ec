"""Display detection and the lazy pyvista import, set up for off-screen rendering.

Without a display VTK would first try X (and log "bad X server connection"), then EGL, then
OSMesa. We pick directly: ``vtkEGLRenderWindow`` when Mesa's libEGL is installed (llvmpipe on a
machine without a GPU), else ``vtkOSOpenGLRenderWindow`` (``libosmesa6``). An explicit
``VTK_DEFAULT_OPENGL_WINDOW`` in the environment always wins. ``ANIMAJAW_FORCE_DISPLAY=1``
makes ``has_display`` answer yes (e.g. a display VTK can reach that has no DISPLAY variable).
"""

from __future__ import annotations

import ctypes.util
import logging
import os
import sys

log = logging.getLogger(__name__)

EGL_WINDOW = "vtkEGLRenderWindow"
OSMESA_WINDOW = "vtkOSOpenGLRenderWindow"
#: the environment variable that sets how many threads Mesa's llvmpipe rasterises with
LLVMPIPE_THREADS_VAR = "LP_NUM_THREADS"


def has_display() -> bool:
    """True when a window can be opened: a DISPLAY / WAYLAND_DISPLAY on Linux (or forced with
    ANIMAJAW_FORCE_DISPLAY=1); always True on macOS and Windows."""
    if os.environ.get("ANIMAJAW_FORCE_DISPLAY", "") not in ("", "0"):
        return True
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def offscreen_window_class() -> str | None:
    """The VTK render window class for off-screen work on this machine (None: let VTK pick)."""
    if sys.platform != "linux":
        return None
    if ctypes.util.find_library("EGL"):
        return EGL_WINDOW
    if ctypes.util.find_library("OSMesa"):
        return OSMESA_WINDOW
    return None


def pyvista(off_screen: bool):
    """Import pyvista, configured for ``off_screen`` rendering when asked (or when there is no
    display, where a window is impossible anyway). Returns the module."""
    if off_screen or not has_display():
        off_screen = True
        if "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ:
            cls = offscreen_window_class()
            if cls:
                os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = cls
                log.debug("off-screen rendering with %s", cls)
    import pyvista as pv

    if off_screen:
        pv.OFF_SCREEN = True
    return pv
