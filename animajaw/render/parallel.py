"""A movie drawn by several processes at once, in segments joined at the end.

The baked skin makes each frame from its own pose alone (no state carried from frame to frame,
unlike the warm-started Newton and live solvers), so any process can draw any frame. On a CPU
renderer (Mesa's llvmpipe) much of a frame's cost is on the thread that draws it, and the
movie's encoder takes its share as well; one process leaves cores idle.

``render_split`` cuts the frames into segments of ``SEGMENT_FRAMES``. This process and
``workers - 1`` spawned ones (VTK and OpenGL state must not be forked) each build their own
``TrackRenderer`` and take the next segment off a shared counter until none is left, encoding
each into a movie of its own in a hidden folder beside the output; ffmpeg then joins the
segments in order without re-encoding, the sound goes in, and the movie replaces ``out`` in one
rename. Taking segments as they come keeps every process busy whatever its start-up time, and
memory stays one segment's encoder per process. Each llvmpipe gets ``LP_NUM_THREADS`` = 1
unless the caller set it: W single-threaded renderers share W cores better than W
multi-threaded ones.

A worker that fails sends its error back and the render stops with a ``RenderWorkerError``
naming it and the frame; one that dies without a word (killed) is noticed within ``POLL_S``.
Either way nothing is left at ``out`` (an earlier file there is kept) nor beside it.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import shutil
import subprocess
import tempfile
from collections import Counter
from pathlib import Path

from animajaw.errors import AnimajawError
from animajaw.render.backend import LLVMPIPE_THREADS_VAR
from animajaw.render.writer import EncodeError, FrameWriter

SEGMENT_FRAMES = 30
POLL_S = 1.0
#: the most render processes by default (each holds a face, its bakes and a scene)
MAX_WORKERS = 4


class RenderWorkerError(AnimajawError):
    """A render process failed or died: one line naming it and the frame it was drawing."""


def default_workers() -> int:
    """Render processes by default: one per CPU this process may use, at most ``MAX_WORKERS``."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, MAX_WORKERS))


def split_workers(opt, kind: str, n_frames: int, workers: int | None) -> int:
    """How many processes draw a render of ``n_frames`` to an output of ``kind`` with ``opt``
    (``RenderOptions``): ``workers`` (None: ``default_workers()``) for a movie of the baked
    skin, whose frames are independent, of at least two segments; else 1."""
    w = default_workers() if workers is None else int(workers)
    if kind != "movie" or opt.solver != "baked" or n_frames < 2 * SEGMENT_FRAMES:
        return 1
    return max(1, min(w, -(-n_frames // SEGMENT_FRAMES)))


def _draw_segments(renderer, frames_n: int, fps: float, parts: Path, counter, report,
                   at: list | None = None) -> Counter:
    """Take segments off ``counter`` and write each to ``parts``; ``report(i, solvers)`` after
    frame i, ``at[0]`` the frame being drawn. The stages' seconds of the writers."""
    stages: Counter = Counter()
    while True:
        with counter.get_lock():
            k = counter.value
            counter.value += 1
        lo = k * SEGMENT_FRAMES
        if lo >= frames_n:
            return stages
        writer = FrameWriter(part_path(parts, k), fps, "movie")
        try:
            for i in range(lo, min(frames_n, lo + SEGMENT_FRAMES)):
                if at is not None:
                    at[0] = i
                before = Counter(renderer.solvers)
                writer.append(renderer.image(i))
                report(i, renderer.solvers - before)
            writer.close()
        except BaseException:
            writer.discard()
            raise
        stages.update(writer.stages_s)


def part_path(parts: Path, k: int) -> Path:
    return parts / f"segment_{k:05d}.mp4"


def _worker(counter, status, jobs, wid: int) -> None:
    """A spawned process's share of renders: it imports the renderer, then takes jobs (track,
    opt, face, bakes, parts folder) off ``jobs`` until None. Its messages on ``status`` are
    ("frame", wid, i, solvers), ("done", wid, stages) or ("error", wid, i, text)."""
    from animajaw.render.output import TrackRenderer
    from animajaw.render.skinstream import FaceModels

    while True:
        job = jobs.get()
        if job is None:
            return
        track, opt, face, bakes, parts = job
        at = [-1]  # the frame being drawn (-1: none yet, setting up)

        def report(i, solvers):
            status.put(("frame", wid, i, dict(solvers)))

        try:
            with counter.get_lock():  # all taken already (a short render): no scene to build
                left = counter.value * SEGMENT_FRAMES < len(track)
            if not left:
                status.put(("done", wid, {}))
                continue
            renderer = TrackRenderer(track, opt, FaceModels(face=face, bakes=bakes))
            try:
                stages = _draw_segments(renderer, len(track), opt.fps, Path(parts), counter, report, at)
                stages.update(renderer.stages_s)
            finally:
                renderer.close()
            status.put(("done", wid, dict(stages)))
        except BaseException as exc:  # noqa: BLE001 - reported to the parent, which raises it
            text = " ".join(str(exc).split())[:300] or type(exc).__name__
            status.put(("error", wid, at[0], f"{type(exc).__name__}: {text}"))


class RenderPool:
    """``processes - 1`` spawned render processes, started ahead of the render that uses them
    (``render_split``) so that their start-up (imports, a scene of their own) overlaps the
    caller's; ``close()`` (or leaving a ``with`` block) stops them."""

    def __init__(self, processes: int):
        ctx = mp.get_context("spawn")
        self.processes = max(1, int(processes))
        self.counter = ctx.Value("i", 0)
        self.status = ctx.Queue()
        self.jobs = ctx.Queue()
        self.procs = []
        self.done: dict[int, dict] = {}
        set_threads = LLVMPIPE_THREADS_VAR not in os.environ
        if set_threads:
            os.environ[LLVMPIPE_THREADS_VAR] = "1"
        try:
            for wid in range(1, self.processes):
                p = ctx.Process(target=_worker, name=f"animajaw-render-{wid}", daemon=True,
                                args=(self.counter, self.status, self.jobs, wid))
                p.start()
                self.procs.append(p)
        except BaseException:
            self.close()
            raise
        finally:
            if set_threads:
                del os.environ[LLVMPIPE_THREADS_VAR]

    def __enter__(self) -> "RenderPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self, job: tuple) -> None:
        """Give every worker the same job; segments are counted from 0."""
        with self.counter.get_lock():
            self.counter.value = 0
        self.done = {}
        for _ in self.procs:
            self.jobs.put(job)

    def drain(self, on_frame, block: bool = False) -> None:
        """Handle the messages waiting (``block``: until every worker is done)."""
        while True:
            if block and len(self.done) == len(self.procs):
                return
            try:
                message = self.status.get(timeout=POLL_S) if block else self.status.get_nowait()
            except queue.Empty:
                if not block:
                    return
                for wid, p in enumerate(self.procs, start=1):
                    if wid not in self.done and not p.is_alive():
                        raise RenderWorkerError(f"render worker {wid} stopped (exit code "
                                                f"{p.exitcode}) before it had finished") from None
                continue
            kind, wid = message[0], message[1]
            if kind == "frame":
                on_frame(message[3])
            elif kind == "done":
                self.done[wid] = message[2]
            else:
                where = f"at frame {message[2]}" if message[2] >= 0 else "setting up"
                raise RenderWorkerError(f"render worker {wid} failed {where}: {message[3]}")

    def close(self) -> None:
        for p in self.procs:
            if p.is_alive():
                p.terminate()
        for p in self.procs:
            p.join(timeout=5)
        for q in (self.status, self.jobs):
            q.cancel_join_thread()
            q.close()
        self.procs = []


def join_movies(parts: list[Path], video: Path) -> None:
    """Write the movies ``parts`` (the same size, codec and rate) one after the other into
    ``video`` without re-encoding (ffmpeg's concat demuxer). EncodeError (one line) if ffmpeg
    fails."""
    import imageio_ffmpeg

    listing = video.with_name(video.name + ".parts.txt")
    try:
        listing.write_text("".join(f"file '{p.resolve()}'\n" for p in parts))
        cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-loglevel", "error", "-y", "-f", "concat",
               "-safe", "0", "-i", str(listing), "-c", "copy", "-f", "mp4", str(video)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            why = " ".join(done.stderr.split())[-200:] or f"exit status {done.returncode}"
            raise EncodeError(f"the movie's segments could not be joined by ffmpeg: {why}")
    finally:
        listing.unlink(missing_ok=True)


def render_split(track, out, opt, models, pool: RenderPool, sound=None, progress=None):
    """Draw ``track``'s frames (a resampled ``PoseTrack``) to the movie ``out`` here and on the
    processes of ``pool`` (module docstring). ``progress``: a tqdm-like bar, updated by one per
    frame. Returns (files, {solver: frames}, {stage: seconds} of this process and the
    workers)."""
    from animajaw.outputs import TempOutput
    from animajaw.render.output import TrackRenderer

    out = Path(out)
    target = TempOutput(out)  # claims the output's folder and checks it is writable
    parts = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.stem}-", suffix=".segments"))
    solvers: Counter = Counter()

    def on_frame(made):
        solvers.update(made)
        if progress is not None:
            progress.update(1)

    try:
        bakes = {m: models.bake_source(m) for m in models.bake_modes()}
        pool.start((track, opt, models.face, bakes, str(parts)))
        renderer = TrackRenderer(track, opt, models)
        try:
            def report(_i, made):
                on_frame(made)
                pool.drain(on_frame)

            stages = _draw_segments(renderer, len(track), opt.fps, parts, pool.counter, report)
            stages.update(renderer.stages_s)
        finally:
            renderer.close()
        pool.drain(on_frame, block=True)
        for worker_stages in pool.done.values():
            stages.update(worker_stages)
        n_parts = -(-len(track) // SEGMENT_FRAMES)
        join_movies([part_path(parts, k) for k in range(n_parts)], target.tmp)
        if sound is not None:
            from animajaw.render.sound import mux

            mux(target.tmp, *sound)
        return [target.commit()], solvers, stages
    except BaseException:
        target.discard()
        pool.close()  # a worker may still be drawing a segment of this render
        raise
    finally:
        shutil.rmtree(parts, ignore_errors=True)
