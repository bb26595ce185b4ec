"""Rendering a track to files: MP4 (imageio-ffmpeg's bundled ffmpeg, H.264), GIF, PNG frames.

``--out`` decides the format: ``*.mp4|*.mkv|*.mov|*.avi`` a movie, ``*.gif`` an animated GIF, a
folder (an existing one, or a path without a suffix) ``frame_00000.png`` ... in it, a pattern
with ``%d``-style or ``{}`` placeholders one PNG per frame, and a plain ``*.png`` that very
file for a single frame (``--start`` = ``--end``), else one PNG per frame named
``<stem>_00000.png`` ... beside it.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from animajaw.errors import AnimajawError, DataFileError
from animajaw.kinematics.pose import JawPose
from animajaw.render.parallel import RenderPool, render_split, split_workers
from animajaw.render.scene import CAMERAS, FaceScene, FrameInfo
from animajaw.render.skinstream import DEFAULT_NODES, FaceModels, SkinStream
from animajaw.render.tracks import SOURCES, PoseTrack

log = logging.getLogger(__name__)
MOVIE_SUFFIXES = (".mp4", ".mkv", ".mov", ".avi")
LABELS = {"commanded": "commanded", "readback": "read-back"}
#: the stages of a frame timed by ``render_track`` (``RenderResult.extra["stages_s"]``): the skin
#: (solver or bake), writing it into the scene, drawing, reading the image back, and waiting for
#: the encoder's queue; "encoding" is the encoder thread's own time, overlapping the others
#: (for a movie: handing frames to ffmpeg, which encodes them in a process of its own)
#: x264's speed/size trade-off for movies (measured on the default scene's frames: 4.9 ms of
#: encoder CPU a frame and 164 kB against medium's 9.2 ms and 185 kB)
X264_PRESET = "veryfast"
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
    anti_aliasing: str = "msaa"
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


def output_kind(out) -> str:
    """"movie", "gif", "pattern" (PNG per frame) for an ``--out`` value."""
    path = Path(out)
    suffix = path.suffix.lower()
    if suffix in MOVIE_SUFFIXES:
        return "movie"
    if suffix == ".gif":
        return "gif"
    if suffix == ".png" or path.is_dir() or suffix == "":
        try:  # a pattern must give one distinct name per frame
            names = {png_name(out, 0), png_name(out, 1)}
        except (TypeError, ValueError, KeyError, IndexError):
            names = set()
        if len(names) != 2:
            raise DataFileError(path, "--out", str(out), "a PNG pattern with one number in it, "
                                "e.g. frame_%05d.png or frame_{:05d}.png, a plain .png or a folder")
        return "pattern"
    raise DataFileError(path, "--out", str(out), "a .mp4/.mkv/.mov/.avi movie, a .gif, a .png "
                        "(pattern) or a folder for PNG frames")


def png_name(out, i: int, single: bool = False) -> Path:
    """The file of PNG frame ``i`` for ``--out`` (see the module docstring); ``single``: the
    render has one frame only."""
    path = Path(out)
    text = str(out)
    if single and path.suffix.lower() == ".png" and "%" not in path.name and "{" not in path.name:
        return path
    if "%" in path.name:
        return Path(text % i)
    if "{" in path.name:
        return Path(text.format(i))
    if path.suffix.lower() == ".png":
        return path.with_name(f"{path.stem}_{i:05d}.png")
    return path / f"frame_{i:05d}.png"


class EncodeError(AnimajawError):
    """A frame could not be written (the encoder failed): one line naming the file and frame."""


class _Encoder:
    """Runs ``write(image)`` for every frame on a thread of its own, in order, through a queue
    of at most ``depth`` frames: the next frame is drawn while this one is encoded (imageio's
    pipe to ffmpeg, which encodes in its own process; PNG compression). A failure is kept and
    raised as an ``EncodeError`` by the next ``put`` or by ``finish``; after it the thread
    drops what it is given, so that ``put`` never waits on a thread that stopped writing."""

    def __init__(self, write, what: str, depth: int = 4):
        self._write = write
        self._what = what
        self._queue: queue.Queue = queue.Queue(maxsize=depth)
        self._error: BaseException | None = None
        self._failed_at = -1
        self.wait_s = 0.0  # the caller's time blocked on a full queue
        self.write_s = 0.0  # the thread's time writing
        self._thread = threading.Thread(target=self._run, name="animajaw-encoder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        k = 0
        while True:
            image = self._queue.get()
            if image is None:
                return
            if self._error is None:
                t0 = time.perf_counter()
                try:
                    self._write(image)
                except BaseException as exc:  # noqa: BLE001 - raised in the caller's thread
                    self._error, self._failed_at = exc, k
                self.write_s += time.perf_counter() - t0
            k += 1

    def _check(self) -> None:
        if self._error is not None:
            why = " ".join(str(self._error).split())[:300] or type(self._error).__name__
            raise EncodeError(f"writing {self._what} failed at frame {self._failed_at}: {why}") from self._error

    def put(self, image: np.ndarray) -> None:
        self._check()
        t0 = time.perf_counter()
        self._queue.put(image)
        self.wait_s += time.perf_counter() - t0

    def finish(self, check: bool = True) -> None:
        """Wait until every frame is written (``check``: raise the failure, if any)."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        if check:
            self._check()


class FrameWriter:
    """Appends (h, w, 3) uint8 frames to a movie, a GIF or PNG files; ``close()`` finishes it.

    Nothing appears at ``out`` until ``close()``: a movie or GIF is written under a temporary
    name beside it and renamed at the end, PNG frames are staged in a hidden folder and moved in
    together (:mod:`animajaw.outputs`); ``discard()`` (after a failure) removes what was written,
    so an earlier file of that name is left as it was. Frames are encoded on a thread of their
    own (``_Encoder``, ``threaded``): a failure surfaces as an ``EncodeError`` at a later
    ``append`` or at ``close``."""

    def __init__(self, out, fps: float, kind: str | None = None, single: bool = False, sound=None,
                 threaded: bool = True):
        import imageio.v2 as iio

        from animajaw.outputs import StagedFiles, TempOutput

        self.single = single
        self.sound = sound  # (samples, rate) muxed into a movie when it is finished
        self.out = Path(out)
        self.kind = kind or output_kind(out)
        self.files: list[Path] = []
        self.count = 0
        self._iio = iio
        self._writer = None
        self._encoder = None
        if self.kind == "pattern":
            self._staged = StagedFiles(png_name(self.out, 0, single).parent)
        else:
            self._temp = TempOutput(self.out)
            try:
                if self.kind == "movie":
                    # H.264 in yuv420p needs even sizes: frames are padded by a pixel when odd.
                    # x264's veryfast preset: half the encoder's CPU of its default (medium) and
                    # a smaller file on these frames (smooth shading, a still background)
                    self._writer = iio.get_writer(self._temp.tmp, format="FFMPEG", fps=fps, codec="libx264",
                                                  quality=7, pixelformat="yuv420p", macro_block_size=1,
                                                  ffmpeg_params=["-preset", X264_PRESET])
                else:
                    self._writer = iio.get_writer(self._temp.tmp, format="GIF", mode="I",
                                                  duration=1000.0 / fps, loop=0)
            except BaseException:
                self._temp.discard()
                raise
        if threaded:
            self._encoder = _Encoder(self._write, str(self.out))

    def _write(self, item) -> None:
        if self.kind == "pattern":
            name, image = item
            self._iio.imwrite(self._staged.path(name), image)
        else:
            self._writer.append_data(item)

    @property
    def stages_s(self) -> dict:
        """{"encoder wait": s, "encoding": s} so far (zeros unthreaded)."""
        e = self._encoder
        return {"encoder wait": e.wait_s if e else 0.0, "encoding": e.write_s if e else 0.0}

    def append(self, image: np.ndarray) -> None:
        if self.kind == "pattern":
            item = (png_name(self.out, self.count, self.single).name, image)
        else:
            if self.kind == "movie" and (image.shape[0] % 2 or image.shape[1] % 2):
                image = np.pad(image, ((0, image.shape[0] % 2), (0, image.shape[1] % 2), (0, 0)),
                               mode="edge")
            item = image
        if self._encoder is not None:
            self._encoder.put(item)
        else:
            self._write(item)
        self.count += 1

    def close(self) -> list[Path]:
        """Finish the file(s) and put them in place; the list of files written."""
        if self._encoder is not None:
            self._encoder.finish()
        if self.kind == "pattern":
            if not self._staged.done:
                self.files = self._staged.commit()
            return self.files
        if self._writer is not None:
            try:
                self._writer.close()
                if self.kind == "movie" and self.sound is not None:
                    from animajaw.render.sound import mux

                    mux(self._temp.tmp, *self.sound)
            except BaseException:
                self._writer = None
                self._temp.discard()
                raise
            self._writer = None
            self.files = [self._temp.commit()]
        return self.files

    def discard(self) -> None:
        """Give up: close the writer and remove what was written."""
        if self._encoder is not None:
            self._encoder.finish(check=False)
        if self.kind == "pattern":
            self._staged.discard()
            return
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception:  # noqa: BLE001 - a failed writer may not close cleanly
                pass
            self._writer = None
        self._temp.discard()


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
