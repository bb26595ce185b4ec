"""Writing frames to files: MP4 (imageio-ffmpeg's bundled ffmpeg, H.264), GIF, PNG frames.

``--out`` decides the format: ``*.mp4|*.mkv|*.mov|*.avi`` a movie, ``*.gif`` an animated GIF, a
folder (an existing one, or a path without a suffix) ``frame_00000.png`` ... in it, a pattern
with ``%d``-style or ``{}`` placeholders one PNG per frame, and a plain ``*.png`` that very
file for a single frame (``--start`` = ``--end``), else one PNG per frame named
``<stem>_00000.png`` ... beside it.
"""

from __future__ import annotations

import queue
import threading
import time
from pathlib import Path

import numpy as np

from animajaw.errors import AnimajawError, DataFileError

MOVIE_SUFFIXES = (".mp4", ".mkv", ".mov", ".avi")
#: the smoothing of rendered files by default: FXAA looks all but the same as 4x multisampling
#: on these frames at a fraction of its cost on a CPU renderer (docs/design-notes.md)
FILE_AA = "fxaa"
#: x264's speed/size trade-off for movies: veryfast takes about half the encoder's CPU of its
#: default (medium), with files no larger on these frames (docs/design-notes.md)
X264_PRESET = "veryfast"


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
