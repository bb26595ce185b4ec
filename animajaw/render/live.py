"""The live window: the face moving with a run, in its own process.

``animajaw view TELEMETRY --follow`` tails the telemetry file that ``animajaw run``/``demo``
writes and draws the latest tick's pose each frame (frames are skipped, never queued: the
picture is as current as the file). Rendering in a separate process, at a lower priority, keeps
it from disturbing the control loop's timing; the loop never waits for the viewer. The skin uses
the "live" solver: a fixed work budget per frame, converging over a few frames once the jaw
stops. With a bake of the face for the skin mode (``animajaw bake``, kept in the cache) the
window shows the face at ``BAKED_NODES`` read off the bake instead (poses outside its envelope
go to the live solver); the overlay says which solver made the skin. Without ``--follow`` a
finished file is played back in real time.

Keys: ``s`` switch source (read-back <-> commanded), ``c`` next camera preset, ``x`` x-ray
(translucent skin), ``q`` quit.

``spawn_viewer(path, source)`` starts that viewer for run/demo (None when there is no display).
"""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from animajaw.kinematics.pose import JawPose
from animajaw.render import backend
from animajaw.render.follow import TelemetryFollower
from animajaw.render.scene import CAMERAS, FaceScene, FrameInfo
from animajaw.render.output import skin_label
from animajaw.render.skinstream import FaceModels, SkinStream, find_bakes
from animajaw.render.tracks import load_track

log = logging.getLogger(__name__)
LABELS = {"commanded": "commanded", "readback": "read-back"}
VIEWER_NODES = 1500
XRAY_OPACITY = 0.4
#: thread pools of BLAS, OpenMP and Mesa's llvmpipe, limited to one thread in the viewer
VIEWER_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                      backend.LLVMPIPE_THREADS_VAR)


def viewer_models(nodes: int | None, mode: str, solver: str = "auto", bake_files=()):
    """(FaceModels, solver) of the window. "auto": the default face at ``nodes`` (default
    ``BAKED_NODES``) read off its bakes when there is one (``bake_files``, else the cache) for
    every skin mode the window uses, else the face at ``nodes`` (default ``VIEWER_NODES``) with
    the live solver; "baked": the bakes or BakeMissing; "live": the live solver."""
    from animajaw.bake.cache import BAKED_NODES
    from animajaw.skin.baked import BakeMissing

    if solver not in ("auto", "baked", "live"):
        raise ValueError(f"solver = {solver!r}: expected auto, baked or live")
    if solver != "live":
        models = FaceModels(nodes or BAKED_NODES)
        missing = find_bakes(models, mode, bake_files)
        if not missing:
            return models, "baked"
        if solver == "baked":
            raise BakeMissing(f"no bake of {models.face.source} in {', '.join(missing)} mode: make "
                              f"one with animajaw bake --mode {missing[0]} --cache, or give --bake")
        log.info("viewer: no bake for %s mode (animajaw bake --cache): live solver at %d nodes",
                 ", ".join(missing), nodes or VIEWER_NODES)
    return FaceModels(nodes or VIEWER_NODES), "live"


def spawn_viewer(telemetry_path, source: str = "readback", force: bool = False,
                 extra_args=(), nice: int = 10) -> subprocess.Popen | None:
    """Start ``animajaw view TELEMETRY --follow --source SOURCE`` in a new process, or return
    None when there is no display (DISPLAY/WAYLAND_DISPLAY unset) and ``force`` is False. The
    viewer waits for the file to appear, so call this before the run starts writing. The caller
    owns the process (``terminate()`` it, or let the user close the window). The viewer runs
    at a lower priority (``nice``) with one thread per pool (BLAS, OpenMP, llvmpipe) unless
    the environment sets them: on a two-core machine the control loop keeps a core."""
    if source not in ("readback", "commanded", "both"):
        raise ValueError(f"source = {source!r}: expected readback, commanded or both")
    if not (force or backend.has_display()):
        return None
    cmd = [sys.executable, "-m", "animajaw", "view", str(telemetry_path), "--follow",
           "--source", source, *extra_args]
    env = dict(os.environ)
    for name in VIEWER_THREAD_VARS:  # one core for the viewer: the other stays the loop's
        env.setdefault(name, "1")
    if nice:
        # lowered from the start (every thread inherits it: BLAS starts its threads when numpy
        # is imported); without nice(1) the viewer lowers itself, later
        nice_exe = shutil.which("nice")
        cmd = [nice_exe, "-n", str(nice), *cmd] if nice_exe else [*cmd, "--nice", str(nice)]
    log.info("starting the viewer: %s", " ".join(cmd))
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, env=env)


class LiveViewer:
    """A window showing the poses of a followed or replayed telemetry/trajectory file."""

    def __init__(self, path, source: str = "readback", follow: bool = True,
                 nodes: int | None = None, size=(800, 600), camera: str = "three-quarter",
                 fps: float = 30.0, live_budget: int = 12, mode: str = "open",
                 off_screen: bool = False, close_at_end: bool = False, clock=time.monotonic,
                 sleep=time.sleep, solver: str = "auto", bakes=()):
        self.path = Path(path)
        self.follow = follow
        self.source = source
        self.fps = fps
        self.clock, self.sleep = clock, sleep
        self.close_at_end = close_at_end
        self.follower = TelemetryFollower(path) if follow else None
        self.track = None if follow else load_track(path)
        if self.track is not None and not self.track.has_readback and source != "commanded":
            self.source = "commanded"  # a trajectory has nothing else
        self.models, self.solver = viewer_models(nodes, mode, solver, bakes)
        self.streams = {s: SkinStream(self.models, mode, self.solver, live_budget, fallback="live")
                        for s in ("commanded", "readback")}
        rest = self.streams["commanded"].rest()
        self.layout = "both" if source == "both" else "single"
        self.scene = FaceScene(self.models.face, rest, self.layout, size, camera,
                               off_screen=off_screen, anti_aliasing="fxaa",
                               title=f"animajaw view {self.path.name}")
        self.opacity = 1.0
        self.running = True
        self.frames = 0
        self._t0 = None
        p = self.scene.plotter
        for key, action in (("s", self.switch_source), ("c", self.next_camera),
                            ("x", self.toggle_xray), ("q", self.quit)):
            p.clear_events_for_key(key)
            p.add_key_event(key, action)

    # key actions
    def switch_source(self) -> None:
        if self.layout == "both":
            return  # both sources are already on screen
        if self.track is not None and not self.track.has_readback:
            return
        self.source = "commanded" if self.source == "readback" else "readback"

    def next_camera(self) -> None:
        self.scene.set_camera(CAMERAS[(CAMERAS.index(self.scene.camera) + 1) % len(CAMERAS)])

    def toggle_xray(self) -> None:
        self.opacity = XRAY_OPACITY if self.opacity == 1.0 else 1.0
        self.scene.set_opacity(self.opacity)

    def quit(self) -> None:
        self.running = False

    def _current(self):
        """(t_s, {source: pose}, loop_hz, faults, note) of the instant to draw, or None."""
        if self.follower is not None:
            self.follower.poll()
            tick = self.follower.latest
            if tick is None:
                return None
            poses = {s: self.follower.pose(s) for s in ("commanded", "readback")}
            note = ""
            if self.follower.finished:
                end = self.follower.end
                note = f"run ended: {end.reason or '?'} (exit {end.exit_code})"
            return (tick.t_s, poses, self.follower.loop_hz(),
                    self.follower.fault_text(), note)
        tr = self.track
        if self._t0 is None:
            self._t0 = self.clock()
        t = tr.t_s[0] + (self.clock() - self._t0)
        idx = int(min(max(0, (tr.t_s <= t).sum() - 1), len(tr) - 1))
        poses = {"commanded": tr.pose("commanded", idx),
                 "readback": tr.pose("readback", idx) if tr.has_readback else None}
        note = "end of file" if t > tr.t_s[-1] else ""
        return float(tr.t_s[idx]), poses, float(tr.loop_hz[idx]), tr.faults[idx], note

    def draw(self) -> bool:
        """Draw the current instant; False when there is nothing yet."""
        now = self._current()
        if now is None:
            for view in self.scene.views:
                view.text.SetText(2, f"waiting for {self.path} ...")
            return False
        t_s, poses, loop_hz, faults, note = now
        wanted = ("commanded", "readback") if self.layout == "both" else (self.source,)
        states = {}
        for s in wanted:
            pose = poses.get(s) or poses.get("commanded") or JawPose()
            states[s] = self.streams[s].step(pose)

        def info(s):
            return FrameInfo(t_s, LABELS[s], loop_hz, faults, skin_label(states[s]), note)

        if self.layout == "both":
            self.scene.update(states["commanded"], info("commanded"), states["readback"],
                              info("readback"))
        else:
            self.scene.update(states[self.source], info(self.source))
        return True

    def closed(self) -> bool:
        p = self.scene.plotter
        return bool(getattr(p, "_closed", False)) or p.render_window is None

    def run(self, max_frames: int | None = None) -> int:
        """The window's loop until ``q``, the window is closed, or (close_at_end) the run ends."""
        p = self.scene.plotter
        p.show(interactive_update=True, auto_close=False)
        period = 1.0 / self.fps
        ended_at = None
        t_start = self.clock()
        while self.running and not self.closed():
            start = self.clock()
            self.draw()
            self.frames += 1
            p.update(stime=1, force_redraw=True)
            if max_frames is not None and self.frames >= max_frames:
                break
            finished = (self.follower.finished if self.follower is not None
                        else (self.clock() - (self._t0 or start)) > self.track.t_s[-1] - self.track.t_s[0])
            if finished and self.close_at_end:
                ended_at = ended_at or self.clock()
                if self.clock() - ended_at > 1.0:  # let the last pose settle on screen
                    break
            self.sleep(max(0.0, period - (self.clock() - start)))
        if not self.closed():
            self.scene.close()
        wall = self.clock() - t_start
        log.info("viewer: %d frames in %.1f s (%.1f fps)", self.frames, wall,
                 self.frames / wall if wall > 0 else float("nan"))
        return 0


def run_viewer(path, source: str, follow: bool, nice: int = 0, **options) -> int:
    """Entry point of ``animajaw view``; lowers its own priority by ``nice`` first."""
    if nice:
        try:
            os.nice(nice)
        except OSError:
            pass  # not allowed here: run at the normal priority
    viewer = LiveViewer(path, source, follow, **options)
    return viewer.run()
