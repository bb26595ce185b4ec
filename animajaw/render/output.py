"""Rendering a track to files: the frames of a track drawn (``TrackRenderer``, or several
processes for the baked skin: ``render.parallel``) and written (``render.writer``: MP4, GIF or
PNG frames, chosen by ``--out``).
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from animajaw.errors import DataFileError
from animajaw.kinematics.pose import JawPose
from animajaw.render.parallel import RenderPool, render_split, split_workers
from animajaw.render.scene import CAMERAS, FaceScene, FrameInfo
from animajaw.render.skinstream import DEFAULT_NODES, FaceModels, SkinStream
from animajaw.render.tracks import SOURCES, PoseTrack
from animajaw.render.writer import FILE_AA, FrameWriter, output_kind

log = logging.getLogger(__name__)
LABELS = {"commanded": "commanded", "readback": "read-back"}
#: the stages of a frame timed by ``render_track`` (``RenderResult.extra["stages_s"]``): the skin
#: (solver or bake), writing it into the scene, drawing, reading the image back, and waiting for
#: the encoder's queue; "encoding" is the encoder thread's own time, overlapping the others
#: (for a movie: handing frames to ffmpeg, which encodes them in a process of its own)
STAGES = ("skin", "scene", "draw", "read-back", "encoder wait", "encoding")


@dataclass(frozen=True)
class RenderOptions:
    """source: readback, commanded or both; camera: a preset; size_px (width, height); fps;
    nodes: skin nodes of the default head; start_s/end_s: trajectory seconds (None: all);
    mode: skin mode auto/open/chewing; solver: newton (to rest), live (fixed budget) or baked
    (read off the bakes of the ``FaceModels``; fallback: the solver of the modes without one
    and of poses outside a bake's envelope, None to require a bake);
    anti_aliasing: msaa/fxaa/ssaa/none; workers: processes drawing the frames when they are
    independent (the baked skin's; ``render.parallel``; None: one per CPU, 1: this one only);
    error_mm_max: top of the distance colour scale."""

    source: str = "readback"
    camera: str = "three-quarter"
    size_px: tuple = (640, 480)
    fps: float = 30.0
    nodes: int = DEFAULT_NODES
    start_s: float | None = None
    end_s: float | None = None
    mode: str = "auto"
    solver: str = "newton"
    fallback: str | None = None
    anti_aliasing: str = FILE_AA
    workers: int | None = None
    skin_opacity: float = 1.0
    error_mm_max: float = 2.0
    show_bones: bool = True
    overlay: bool = True


@dataclass(frozen=True)
class RenderResult:
    """What was written: the file(s), the number of frames, wall seconds."""

    path: Path
    files: tuple
    frames: int
    wall_s: float
    extra: dict = field(default_factory=dict)


def check_options(track: PoseTrack, opt: RenderOptions) -> None:
    """DataFileError / ValueError for options that cannot work with ``track``."""
    if opt.source not in SOURCES:
        raise ValueError(f"--source {opt.source!r}: expected one of {SOURCES}")
    if opt.source in ("readback", "both") and not track.has_readback:
        raise DataFileError(track.path, "source", opt.source,
                            "commanded (a trajectory file has no read-back; use a telemetry file)")
    if opt.camera not in CAMERAS:
        raise ValueError(f"--camera {opt.camera!r}: expected one of {CAMERAS}")
    w, h = opt.size_px
    if w < 16 or h < 16:
        raise ValueError(f"--size {w}x{h}: expected at least 16x16 pixels")


class TrackRenderer:
    """Renders the frames of a (resampled) track in order; ``image(i)`` for frame i. The skin
    streams are warm-started frame to frame, so call it with increasing i."""

    def __init__(self, track: PoseTrack, opt: RenderOptions, models: FaceModels | None = None,
                 off_screen: bool = True):
        check_options(track, opt)
        self.track = track
        self.opt = opt
        self.models = models or FaceModels(opt.nodes)
        needed = ("commanded", "readback") if opt.source == "both" else (opt.source,)
        self.streams = {s: SkinStream(self.models, opt.mode, opt.solver, fallback=opt.fallback)
                        for s in needed}
        self.solvers: Counter = Counter()  # frames made by each solver
        self.stages_s: Counter = Counter()  # seconds spent in each of STAGES
        rest = next(iter(self.streams.values())).rest()
        self.scene = FaceScene(self.models.face, rest, "both" if opt.source == "both" else "single",
                               opt.size_px, opt.camera, off_screen=off_screen,
                               skin_opacity=opt.skin_opacity, error_mm_max=opt.error_mm_max,
                               show_bones=opt.show_bones, anti_aliasing=opt.anti_aliasing,
                               overlay=opt.overlay)

    def info(self, i: int, source: str, state=None) -> FrameInfo:
        tr = self.track
        return FrameInfo(float(tr.t_s[i]), LABELS[source], float(tr.loop_hz[i]), tr.faults[i],
                         skin_label(state))

    def states(self, i: int) -> dict:
        """{source: SkinState} of frame ``i`` for every source this render needs."""
        kind = self.track.kind_at(float(self.track.t_s[i]))
        states = {s: stream.step(self.track.pose(s, i), kind) for s, stream in self.streams.items()}
        self.solvers.update(st.solver for st in states.values())
        return states

    def show(self, i: int) -> None:
        """Put frame ``i`` into the scene (no render)."""
        t0 = time.perf_counter()
        states = self.states(i)
        t1 = time.perf_counter()
        self._update(i, states)
        self.stages_s["skin"] += t1 - t0
        self.stages_s["scene"] += time.perf_counter() - t1

    def _update(self, i: int, states: dict) -> None:
        if self.opt.source == "both":
            cmd, rb = states["commanded"], states["readback"]
            self.scene.update(cmd, self.info(i, "commanded", cmd), rb,
                              self.info(i, "readback", rb))
        else:
            state = states[self.opt.source]
            self.scene.update(state, self.info(i, self.opt.source, state))

    def image(self, i: int) -> np.ndarray:
        self.show(i)
        t0 = time.perf_counter()
        self.scene.render()
        t1 = time.perf_counter()
        image = self.scene.read()
        self.stages_s["draw"] += t1 - t0
        self.stages_s["read-back"] += time.perf_counter() - t1
        return image

    def close(self) -> None:
        self.scene.close()


def skin_label(state) -> str:
    """The overlay's note of how a skin state was made: its mode and its solver."""
    if state is None:
        return ""
    return ", ".join(v for v in (state.mode, state.solver) if v)


def render_track(track: PoseTrack, out, opt: RenderOptions, progress: bool = False,
                 models: FaceModels | None = None, clock=time.perf_counter,
                 pool: RenderPool | None = None) -> RenderResult:
    """Render ``track`` (resampled to ``opt.fps`` between ``opt.start_s`` and ``opt.end_s``)
    to ``out``. A movie of the baked skin is drawn by several processes (``render.parallel``:
    ``pool``'s, started ahead by the caller, else started here; ``opt.workers``). Raises
    DataFileError for an empty selection or a bad ``--out``."""
    frames = track.resample(opt.fps, opt.start_s, opt.end_s)
    if len(frames) == 0:
        raise DataFileError(track.path, "--start/--end", f"{opt.start_s}..{opt.end_s}",
                            f"a time range inside {track.t_s[0]:.2f}..{track.t_s[-1]:.2f} s")
    kind = output_kind(out)
    sound = None
    if kind == "movie":
        from animajaw.render.sound import movie_sound

        sound = movie_sound(track, track.frame_start_s(opt.start_s), len(frames), opt.fps)
    t0 = clock()
    processes = split_workers(opt, kind, len(frames), pool.processes if pool else opt.workers)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(frames), desc=f"render {opt.source}", unit="frame")
    try:
        if processes > 1:
            own = pool is None
            pool = RenderPool(processes) if own else pool
            try:
                files, solvers, stages = render_split(frames, out, opt, models or FaceModels(opt.nodes),
                                                      pool, sound, bar)
            finally:
                if own:
                    pool.close()
        else:
            files, solvers, stages = _render_here(frames, out, opt, models, kind, sound, bar)
    finally:
        if bar is not None:
            bar.close()
    return RenderResult(Path(out), tuple(files), len(frames), clock() - t0,
                        {"solvers": dict(solvers), "processes": processes,
                         "stages_s": {k: float(stages.get(k, 0.0)) for k in STAGES}})


def _render_here(frames, out, opt, models, kind, sound, bar):
    """``render_track`` in this process: (files, solvers, stages)."""
    renderer = TrackRenderer(frames, opt, models)
    try:
        writer = FrameWriter(out, opt.fps, kind, single=len(frames) == 1, sound=sound)
    except BaseException:
        renderer.close()
        raise
    try:
        for i in range(len(frames)):
            writer.append(renderer.image(i))
            if bar is not None:
                bar.update(1)
        files = writer.close()
    except BaseException:
        writer.discard()
        raise
    finally:
        renderer.close()
    return files, renderer.solvers, Counter({**renderer.stages_s, **writer.stages_s})


def stages_line(result: RenderResult) -> str:
    """The per-frame time of each stage of a render (``STAGES``), in ms, as one line."""
    stages = result.extra.get("stages_s", {})
    n = max(result.frames, 1)
    parts = [f"{k} {1e3 * stages.get(k, 0.0) / n:.1f}" for k in STAGES if k != "encoding"]
    return (f"ms a frame: {', '.join(parts)} (the encoder thread's writes "
            f"{1e3 * stages.get('encoding', 0.0) / n:.1f}, overlapped); "
            f"{result.frames / max(result.wall_s, 1e-9):.1f} frames/s overall")


def track_from_poses(t_s, commanded, readback=None) -> PoseTrack:
    """A track straight from pose arrays (N, 6) (or lists of JawPose), for rendering poses that
    were never written to a file."""

    def rows(poses):
        if poses is None:
            return None
        return np.array([p.as_array() if isinstance(p, JawPose) else np.asarray(p, float)
                         for p in poses], dtype=float).reshape(-1, 6)

    t = np.asarray(t_s, dtype=float).reshape(-1)
    n = len(t)
    return PoseTrack(t_s=t, commanded=rows(commanded), readback=rows(readback),
                     loop_hz=np.full(n, np.nan), fault_count=np.zeros(n, dtype=int),
                     faults=("",) * n, kind="poses")
