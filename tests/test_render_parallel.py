"""A movie of the baked skin drawn by several processes in segments (``render.parallel``):
the same movie as one process draws, in order; a worker that dies stops the render and leaves
nothing behind."""

from __future__ import annotations

import numpy as np
import pytest

from animajaw.render.output import RenderOptions, render_track, track_from_poses
from animajaw.render.parallel import SEGMENT_FRAMES, RenderPool, RenderWorkerError, split_workers

MODE = "open"
FPS = 30.0
N_FRAMES = 2 * SEGMENT_FRAMES + 12  # three segments, the last one short


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """A small procedural face and a tiny bake of its open mode (its accuracy does not matter
    here: both renders read the same bake)."""
    from animajaw.bake.engine import run_bake
    from animajaw.render.skinstream import FaceModels
    from animajaw.skin.face import Face

    face = Face.procedural(600)
    out = tmp_path_factory.mktemp("bake") / "tiny.npz"
    run_bake(face, MODE, out, samples=24, workers=1, progress=False)
    return FaceModels(face=face, bakes={MODE: out})


def _track():
    """The jaw opening steadily from closed to 30 degrees (sliding down and forward, as it must
    to stay in the envelope): each segment's frames look unlike every other's."""
    t = np.arange(N_FRAMES) / FPS
    f = np.linspace(0.0, 1.0, N_FRAMES)
    poses = np.zeros((N_FRAMES, 6))
    poses[:, 0], poses[:, 2], poses[:, 3] = np.radians(30.0) * f, -0.006 * f, 0.008 * f
    return track_from_poses(t, poses)


def _opt(**kw):
    base = dict(source="commanded", size_px=(128, 96), fps=FPS, mode=MODE, solver="baked",
                camera="profile", anti_aliasing="none", overlay=False)
    base.update(kw)
    return RenderOptions(**base)


def _frames(path):
    import imageio.v2 as iio

    return np.stack([f[..., :3].astype(float) for f in iio.get_reader(path)])


def _block_diff(a, b, block: int = 8):
    """The largest mean difference over a block of pixels, per frame: what an encoder's loss
    spreads thin and a moved jaw concentrates."""
    d = np.abs(a - b).mean(axis=3)
    n, h, w = d.shape
    d = d[:, : h - h % block, : w - w % block].reshape(n, h // block, block, w // block, block)
    return d.mean(axis=(2, 4)).max(axis=(1, 2))


def test_split_movie_has_the_serial_movies_frames_in_order(models, tmp_path):
    serial = render_track(_track(), tmp_path / "one.mp4", _opt(workers=1), models=models)
    split = render_track(_track(), tmp_path / "two.mp4", _opt(workers=2), models=models)
    assert (serial.extra["processes"], split.extra["processes"]) == (1, 2)
    assert split.extra["solvers"] == {"baked": N_FRAMES}
    a, b = _frames(serial.path), _frames(split.path)
    assert a.shape == b.shape and len(a) == N_FRAMES
    same = _block_diff(a, b)  # the same picture, but for the encoder's loss
    assert same.max() < 12.0, same.max()
    # the frames are in order: each is nearer its own counterpart than the frames a segment
    # before and after it (the opening differs by 12 degrees there)
    k = SEGMENT_FRAMES
    before, after = _block_diff(a[k:], b[:-k]), _block_diff(a[:-k], b[k:])
    assert (before > 2 * same[k:]).all() and (after > 2 * same[:-k]).all()
    assert not list(tmp_path.glob(".*"))  # no segments or temporary files left


def test_a_dead_worker_stops_the_render_and_leaves_the_old_movie(models, tmp_path):
    out = tmp_path / "movie.mp4"
    out.write_bytes(b"earlier movie")
    with RenderPool(2) as pool:
        pool.procs[0].kill()
        pool.procs[0].join()
        with pytest.raises(RenderWorkerError, match=r"render worker 1 stopped \(exit code -9\)"):
            render_track(_track(), out, _opt(), models=models, pool=pool)
    assert out.read_bytes() == b"earlier movie"
    assert not list(tmp_path.glob(".*"))


def test_only_independent_frames_of_a_long_enough_movie_are_split():
    n = N_FRAMES
    assert split_workers(_opt(), "movie", n, 2) == 2
    assert split_workers(_opt(), "movie", n, 8) == 3  # no more processes than segments
    assert split_workers(_opt(solver="newton"), "movie", n, 2) == 1  # warm-started frames
    assert split_workers(_opt(solver="live"), "movie", n, 2) == 1
    assert split_workers(_opt(), "gif", n, 2) == 1
    assert split_workers(_opt(), "movie", 2 * SEGMENT_FRAMES - 1, 2) == 1
    assert split_workers(_opt(), "movie", n, 1) == 1


def test_the_demo_draws_a_baked_movie_in_segments_and_the_same_contact_sheet(models, tmp_path,
                                                                            monkeypatch):
    import imageio.v2 as iio

    from test_render_output import _telemetry  # a scene in miniature: open, chew, swallow

    from animajaw.render import demo

    path = _telemetry(tmp_path / "telemetry.jsonl", seconds=2.4, rate_hz=30.0)
    split = demo.demo_pictures(path, tmp_path / "split", fps=FPS, size=(96, 80), models=models,
                               solver="baked")
    monkeypatch.setattr(demo, "split_workers", lambda *args: 1)
    serial = demo.demo_pictures(path, tmp_path / "serial", fps=FPS, size=(96, 80), models=models,
                                solver="baked")
    assert (split["processes"], serial["processes"]) == (2, 1)
    n = len(_frames(serial["movie"]))  # the movie's frames, the sheet's not counted
    assert n >= 2 * SEGMENT_FRAMES and sum(serial["solvers"].values()) == n
    assert split["solvers"] == serial["solvers"] and len(_frames(split["movie"])) == n
    a = iio.imread(split["contact_sheet"]).astype(float)
    b = iio.imread(serial["contact_sheet"]).astype(float)
    assert a.shape == b.shape and np.abs(a - b).mean() < 0.5


def test_a_worker_that_fails_names_itself_and_the_failure(models, tmp_path):
    """A worker whose bake file went missing after this process read it cannot set up: it
    says so on the status queue, and the pool turns that into one line naming the worker."""
    import multiprocessing as mp
    import shutil

    from animajaw.render.parallel import _worker

    bake = tmp_path / "bake.npz"
    shutil.copy(models.bake_source(MODE), bake)
    bake_gone = {MODE: bake}
    bake.unlink()
    ctx = mp.get_context("spawn")
    counter, status, jobs = ctx.Value("i", 0), ctx.Queue(), ctx.Queue()
    jobs.put((_track(), _opt(), models.face, bake_gone, str(tmp_path)))
    jobs.put(None)
    _worker(counter, status, jobs, 1)  # here, in this process: it returns after the None
    kind, wid, at, text = status.get(timeout=5)
    assert (kind, wid, at) == ("error", 1, -1) and "bake.npz" in text
    with RenderPool(2) as pool:
        pool.status.put((kind, wid, at, text))
        with pytest.raises(RenderWorkerError, match=r"^render worker 1 failed setting up: \w+Error: .*bake\.npz"):
            pool.drain(lambda made: None, block=True)
        pool.status.put(("error", 1, 7, "ValueError: no"))
        with pytest.raises(RenderWorkerError, match=r"^render worker 1 failed at frame 7: ValueError: no$"):
            pool.drain(lambda made: None, block=True)


def test_a_split_movie_carries_its_voice_aligned_with_the_frames(models, tmp_path):
    """The segments are joined first and the sound put in after: it starts with the first
    frame and lasts as long as the frames."""
    from dataclasses import replace

    from test_render_sound import RATE, _clip, _offset_s, _probe

    from animajaw.motions.audiosync import AudioTrack

    clip = _clip(tmp_path / "v.wav")
    track = replace(_track(), audio=AudioTrack(str(tmp_path / "v.wav"), 0.0))
    result = render_track(track, tmp_path / "m.mp4", _opt(workers=2), models=models)
    assert result.extra["processes"] == 2
    streams, decoded = _probe(result.path)
    assert any("Audio: aac" in s for s in streams)
    assert abs(_offset_s(decoded, clip, 0.0)) <= 0.002
    assert len(decoded) / RATE == pytest.approx(N_FRAMES / FPS, abs=0.07)
