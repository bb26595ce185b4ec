"""Files out of ``animajaw render`` and the demo: MP4 and GIF that decode with the right number of
frames, PNG frames, the contact sheet, one-line errors."""

from __future__ import annotations

import imageio.v2 as iio
import numpy as np
import pytest

from animajaw.cli import main
from animajaw.control.records import Header, ServoEntry, TickRecord
from animajaw.control.telemetry import TelemetryWriter
from animajaw.kinematics.pose import JawPose
from animajaw.render.demo import contact_sheet, demo_pictures
from animajaw.render.output import RenderOptions, render_track
from animajaw.render.writer import output_kind, png_name
from animajaw.render.skinstream import FaceModels
from animajaw.render.tracks import load_track

NODES = 800


@pytest.fixture(scope="module")
def models():
    return FaceModels(NODES)


def _telemetry(path, seconds=0.6, rate_hz=20.0):
    """A scene in miniature: open, chew (lateral), swallow (throat up)."""
    n = int(round(seconds * rate_hz))
    with TelemetryWriter(path, sync=False) as w:
        w.write(Header(rig="hinge-xm430", rate_hz=rate_hz,
                       servos=(ServoEntry(1, "xm430-w350", "jaw_hinge", "hinge"),)))
        for k in range(n):
            t = k / rate_hz
            phase = t / seconds
            cmd = [0.3 * np.sin(np.pi * min(1.0, 3 * phase)) ** 2 if phase < 1 / 3 else 0.05,
                   0.003 * np.sin(2 * np.pi * 3 * phase) if 1 / 3 <= phase < 2 / 3 else 0.0,
                   0.0, 0.0, 0.01 * np.sin(np.pi * (3 * phase - 2)) if phase >= 2 / 3 else 0.0,
                   0.004 * phase]  # the throat creeps forward: no two frames are the same
            pose = JawPose.from_values(cmd)
            w.write(TickRecord(k=k, t_s=t, start_s=t, cmd_ticks={1: 2048}, cmd_pose=pose, rb_pose=pose))
    return path


def _opt(**kw):
    base = dict(source="readback", size_px=(96, 80), fps=10.0, nodes=NODES, mode="open",
                anti_aliasing="none")
    base.update(kw)
    return RenderOptions(**base)


def test_mp4_and_gif_decode_with_the_right_frame_count(tmp_path, models):
    track = load_track(_telemetry(tmp_path / "t.jsonl"))
    expected = len(track.frame_indices(10.0))
    assert expected == 6
    for name in ("skin.mp4", "skin.gif"):
        result = render_track(track, tmp_path / name, _opt(), models=models)
        assert result.frames == expected
        frames = list(iio.mimread(tmp_path / name, memtest=False))
        # (a GIF would merge identical consecutive frames, adding up their durations; these
        # frames all differ)
        assert len(frames) == expected, name
        if name.endswith(".gif"):
            from PIL import Image

            with Image.open(tmp_path / name) as gif:
                total_ms = 0
                for i in range(gif.n_frames):
                    gif.seek(i)
                    total_ms += gif.info["duration"]
            assert total_ms == pytest.approx(1000.0 * expected / 10.0, abs=expected * 10)
        assert frames[0].shape[:2] == (80, 96)
        # decoded frames are pictures of the face, not blank
        assert np.asarray(frames[0], dtype=float)[..., :3].std() > 10.0


def test_png_frames_in_a_folder_or_a_pattern(tmp_path, models):
    track = load_track(_telemetry(tmp_path / "t.jsonl"))
    res = render_track(track, tmp_path / "frames", _opt(fps=5.0), models=models)
    assert [p.name for p in res.files] == [f"frame_{i:05d}.png" for i in range(3)]
    img = iio.imread(res.files[0])
    assert img.shape[:2] == (80, 96)
    res = render_track(track, tmp_path / "shot_%03d.png", _opt(fps=5.0, start_s=0.2, end_s=0.4),
                       models=models)
    assert [p.name for p in res.files] == ["shot_000.png", "shot_001.png"]
    res = render_track(track, tmp_path / "one.png", _opt(start_s=0.3, end_s=0.3), models=models)
    assert [p.name for p in res.files] == ["one.png"]
    assert output_kind("a.mp4") == "movie" and output_kind("a.gif") == "gif"
    assert png_name("out/x.png", 7).name == "x_00007.png"


def test_render_cli_writes_a_movie_and_names_bad_input(tmp_path, capsys):
    path = _telemetry(tmp_path / "t.jsonl")
    code = main(["render", str(path), "--out", str(tmp_path / "m.gif"), "--size", "64x48",
                 "--nodes", str(NODES), "--fps", "5", "--source", "both"])
    assert code == 0
    assert len(iio.mimread(tmp_path / "m.gif")) == 3
    out = capsys.readouterr().out
    assert "m.gif: 3 frames" in out
    # a trajectory file has no read-back: one line naming the file and the key
    from animajaw.motions.io import save_trajectory
    from animajaw.motions.trajectory import Trajectory

    csv = save_trajectory(Trajectory(np.array([0.0, 1.0]), np.zeros(2), np.zeros((2, 3)),
                                     np.zeros((2, 2))), tmp_path / "t.csv")
    code = main(["render", str(csv), "--source", "readback", "--out", str(tmp_path / "x.gif")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "t.csv" in err and "source" in err and len(err.splitlines()) == 1
    code = main(["render", str(tmp_path / "missing.jsonl"), "--out", str(tmp_path / "x.gif")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "missing.jsonl" in err
    code = main(["render", str(path), "--out", str(tmp_path / "x.webm")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "x.webm" in err and "--out" in err
    assert main(["render", str(path), "--out", str(tmp_path / "x.gif"), "--size", "big"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--size = 'big': expected WIDTHxHEIGHT" in err


def test_demo_pictures_leave_a_movie_and_a_labelled_contact_sheet(tmp_path):
    path = _telemetry(tmp_path / "telemetry.jsonl", seconds=0.9)
    files = demo_pictures(path, tmp_path, nodes=NODES, fps=10.0, size=(96, 80))
    assert files["movie"].name == "skin.mp4" and files["movie"].exists()
    assert len(list(iio.mimread(files["movie"], memtest=False))) == 9
    sheet = iio.imread(files["contact_sheet"])
    # three tiles side by side, each with a caption strip below
    assert sheet.shape[1] > 3 * 96 and sheet.shape[0] > 80
    tiles = contact_sheet([np.zeros((10, 20, 3), np.uint8)] * 4, ["a", "b", "c", "d"], columns=3)
    assert tiles.shape[1] == 3 * 20 + 4 * 6  # three columns and their gaps


def test_the_demo_falls_back_to_a_gif_when_ffmpeg_fails_at_the_last_frame(tmp_path, monkeypatch):
    """The movie's frames are encoded behind the drawing: a failure at the last one shows at
    close, and the demo still falls back to a GIF of every frame (as for one mid-way)."""
    from animajaw.render import writer

    real = writer.FrameWriter._write
    written = {"movie": 0}

    def fails_last(self, item):
        if self.kind == "movie":
            written["movie"] += 1
            if written["movie"] == 9:
                raise OSError("ffmpeg: broken pipe")
        real(self, item)

    monkeypatch.setattr(writer.FrameWriter, "_write", fails_last)
    path = _telemetry(tmp_path / "telemetry.jsonl", seconds=0.9)
    files = demo_pictures(path, tmp_path, nodes=NODES, fps=10.0, size=(96, 80))
    assert written["movie"] == 9
    assert files["movie"].name == "skin.gif" and not (tmp_path / "skin.mp4").exists()
    assert _gif_frames(files["movie"]) == 9


def _gif_frames(path) -> int:
    from PIL import Image

    with Image.open(path) as gif:
        return gif.n_frames


def test_the_encoder_thread_writes_every_frame_in_order_and_reports_a_failure():
    """Frames go through a bounded queue to a writer on its own thread: all of them, in order,
    even when the writer is slower than the frames come; a writer that fails makes the next
    put (or finish) raise one line naming the file and the frame, without waiting forever on a
    full queue."""
    import threading
    import time

    from animajaw.render.writer import EncodeError, _Encoder

    written = []

    def slow(image):
        time.sleep(0.002)
        written.append(int(image[0, 0, 0]))

    enc = _Encoder(slow, "movie.mp4", depth=2)
    for k in range(40):
        enc.put(np.full((2, 2, 3), k, dtype=np.uint8))
    enc.finish()
    assert written == list(range(40))
    assert enc.write_s > 0

    def fails_at_3(image):
        if image[0, 0, 0] == 3:
            raise OSError("[Errno 32] Broken pipe\n(ffmpeg exited)")

    enc = _Encoder(fails_at_3, "movie.mp4", depth=2)
    raised = []

    def feed():
        try:
            for k in range(200):
                enc.put(np.full((2, 2, 3), k, dtype=np.uint8))
            enc.finish()
        except EncodeError as exc:
            raised.append(str(exc))

    feeder = threading.Thread(target=feed, daemon=True)
    feeder.start()
    feeder.join(10.0)
    assert not feeder.is_alive(), "the caller hung on a failed encoder"
    assert len(raised) == 1 and len(raised[0].splitlines()) == 1
    assert "movie.mp4" in raised[0] and "frame 3" in raised[0] and "Broken pipe" in raised[0]
    enc.finish(check=False)  # after a failure: returns, does not hang


def test_a_movie_whose_encoder_fails_fails_in_one_line_and_leaves_no_file(tmp_path, models):
    """The movie writer refuses a frame mid-movie (here: one of another size): the render
    raises EncodeError (one line, the file and the frame named), and neither the movie nor its
    temporary file is left behind."""
    from animajaw.render.writer import EncodeError, FrameWriter

    out = tmp_path / "bad.mp4"
    writer = FrameWriter(out, 10.0)
    writer.append(np.zeros((48, 64, 3), dtype=np.uint8))
    with pytest.raises(EncodeError) as err:
        writer.append(np.zeros((32, 64, 3), dtype=np.uint8))  # frame 1: refused on the thread
        for _ in range(20):
            writer.append(np.zeros((48, 64, 3), dtype=np.uint8))
        writer.close()
    assert "bad.mp4" in str(err.value) and "frame 1" in str(err.value)
    assert len(str(err.value).splitlines()) == 1
    writer.discard()
    assert list(tmp_path.iterdir()) == []


def test_a_render_reports_the_time_of_each_stage(tmp_path, models):
    from animajaw.render.output import STAGES, stages_line

    track = load_track(_telemetry(tmp_path / "t.jsonl"))
    result = render_track(track, tmp_path / "s.mp4", _opt(), models=models)
    stages = result.extra["stages_s"]
    assert tuple(stages) == STAGES
    assert all(stages[k] > 0 for k in ("skin", "scene", "draw", "read-back", "encoding"))
    assert sum(v for k, v in stages.items() if k != "encoding") <= result.wall_s
    line = stages_line(result)
    assert "draw" in line and "frames/s" in line and "\n" not in line


def test_bench_render_movie_names_the_bake_it_lacks(tmp_path, monkeypatch, capsys):
    """bench render --movie renders the scene off the cache's bakes; with none it says which
    one to make and skips that size (exit 0: a benchmark prints, it does not fail)."""
    monkeypatch.setenv("ANIMAJAW_CACHE_DIR", str(tmp_path / "empty"))
    assert main(["bench", "render", "--movie", "--sizes", str(NODES), "--aa", "none"]) == 0
    out = capsys.readouterr().out
    assert "the default scene's movie" in out
    assert f"animajaw bake --nodes {NODES} --mode" in out and "skipped" in out
