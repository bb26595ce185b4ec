"""What is drawn comes from the right place: telemetry ticks (commanded / read-back) resampled
sample-and-hold, read-back renders that differ from commanded ones exactly when the read-back
lags, and a render from a recorded telemetry file that reproduces the run frame for frame."""

from __future__ import annotations

import numpy as np
import pytest

from animajaw.control.records import End, FaultKind, Header, ServoEntry, TickFault, TickRecord
from animajaw.control.telemetry import TelemetryWriter
from animajaw.errors import DataFileError
from animajaw.kinematics.pose import JawPose
from animajaw.render.output import RenderOptions, TrackRenderer, track_from_poses
from animajaw.render.skinstream import FaceModels
from animajaw.motions.shapes import MotionName
from animajaw.render.tracks import key_frames, load_track, track_from_ticks, track_from_trajectory

NODES = 1200
SIZE = (200, 160)


@pytest.fixture(scope="module")
def models():
    return FaceModels(NODES)


def _tick(k, t_s, cmd, rb, start_s=None, faults=(), stale=()):
    return TickRecord(k=k, t_s=t_s, start_s=t_s if start_s is None else start_s,
                      cmd_pose=JawPose.from_values(cmd), rb_pose=None if rb is None else JawPose.from_values(rb),
                      cmd_ticks={1: 2048}, rb_ticks={1: None if 1 in stale else 2048},
                      faults=list(faults), stale=list(stale))


def _write(path, ticks, rate_hz=10.0):
    with TelemetryWriter(path, sync=False) as w:
        w.write(Header(rig="test", rate_hz=rate_hz, servos=(ServoEntry(1, "xm430-w350", "jaw_hinge", "hinge"),)))
        for t in ticks:
            w.write(t)
        w.write(End(9.0, "completed", "motion completed", 0))
    return path


def _hinge(h):
    return [h, 0.0, 0.0, 0.0, 0.0, 0.0]


def test_frames_hold_the_last_tick_at_or_before_each_frame_time():
    t = np.round(np.arange(0, 1.0, 0.01), 9)  # 100 Hz ticks
    ticks = [_tick(k, float(tk), _hinge(0.001 * k), _hinge(0.001 * k)) for k, tk in enumerate(t)]
    track = track_from_ticks(ticks)
    idx = track.frame_indices(30.0)
    frame_t = np.arange(len(idx)) / 30.0
    expected = [max(i for i in range(len(t)) if t[i] <= ft + 1e-12) for ft in frame_t]
    assert list(idx) == expected
    assert len(idx) == 30  # 0 .. 0.9667 s
    sub = track.frame_indices(10.0, start_s=0.25, end_s=0.55)
    assert list(t[sub]) == pytest.approx([0.25, 0.35, 0.45, 0.55])


def test_missing_readback_holds_the_last_good_one_and_rates_and_faults_are_summarised():
    ticks = [_tick(0, 0.00, _hinge(0.0), None, start_s=10.00),
             _tick(1, 0.01, _hinge(0.1), _hinge(0.05), start_s=10.01),
             _tick(2, 0.02, _hinge(0.2), None, start_s=10.02, stale=[1],
                   faults=[TickFault(1, FaultKind.STALE, "timeout")]),
             _tick(3, 0.03, _hinge(0.3), _hinge(0.25), start_s=10.03)]
    tr = track_from_ticks(ticks)
    # before any read-back the command is shown; a stale read holds the last read-back
    assert tr.readback[:, 0].tolist() == pytest.approx([0.0, 0.05, 0.05, 0.25])
    assert tr.loop_hz[3] == pytest.approx(100.0)
    assert tr.fault_count.tolist() == [0, 0, 1, 1]
    assert tr.faults[0] == "" and tr.faults[2] == "stale reads 1; stale now: servo 1"
    assert tr.faults[3] == "stale reads 1"


def test_key_frames_are_the_extremes_of_each_part():
    t = np.arange(0, 3.0, 0.1)
    rows = np.zeros((len(t), 6))
    rows[:, 0] = np.where(t < 1.0, np.sin(np.pi * t), 0.1)   # eat: peak at 0.5 s
    rows[:, 1] = np.where((t >= 1.0) & (t < 2.0), 0.004 * np.sin(2 * np.pi * (t - 1.0)), 0.0)
    rows[:, 4] = np.where(t >= 2.0, 0.01 * np.sin(np.pi * (t - 2.0)), 0.0)
    tr = track_from_poses(t, rows)
    names = dict(key_frames(tr))
    assert t[names["mouth open"]] == pytest.approx(0.5)
    assert t[names["mid-chew"]] == pytest.approx(1.3) or t[names["mid-chew"]] == pytest.approx(1.2)
    assert t[names["swallowing"]] == pytest.approx(2.5)


def test_a_trajectory_has_no_readback(tmp_path, models):
    from animajaw.motions.io import save_trajectory
    from animajaw.motions.trajectory import Trajectory

    traj = Trajectory(np.array([0.0, 0.5]), np.array([0.0, 0.2]), np.zeros((2, 3)), np.zeros((2, 2)))
    path = save_trajectory(traj, tmp_path / "t.csv")
    track = load_track(path)
    assert track.kind == "trajectory" and not track.has_readback
    assert track.commanded[:, 0].tolist() == [0.0, 0.2]
    with pytest.raises(DataFileError, match="t.csv.*readback"):
        TrackRenderer(track, RenderOptions(source="readback", nodes=NODES), models)


def _images(track, source, models):
    opt = RenderOptions(source=source, size_px=SIZE, fps=10.0, nodes=NODES,
                        mode="open", anti_aliasing="none", overlay=False, camera="front")
    frames = track.resample(10.0)
    r = TrackRenderer(frames, opt, models)
    out = [r.image(i).astype(int) for i in range(len(frames))]
    r.close()
    return out


def test_readback_differs_from_commanded_exactly_when_it_lags(tmp_path, models):
    # 10 Hz ticks: 0-0.3 s read-back == command; 0.4-0.7 s the read-back lags 0.2 s behind a
    # jaw opening; from 0.8 s both hold the same pose
    cmd = [0.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.35, 0.35, 0.35, 0.35]
    rb = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.35, 0.35, 0.35]
    ticks = [_tick(k, round(0.1 * k, 9), _hinge(c), _hinge(r)) for k, (c, r) in enumerate(zip(cmd, rb))]
    track = load_track(_write(tmp_path / "lag.jsonl", ticks))
    img_cmd = _images(track, "commanded", models)
    img_rb = _images(track, "readback", models)
    assert len(img_cmd) == len(cmd)
    for k in range(len(cmd)):
        diff = np.abs(img_cmd[k] - img_rb[k]).mean()
        if cmd[k] == rb[k] and k < 4:
            assert diff == 0.0, k  # same poses from the same start: the same picture
        elif cmd[k] == rb[k]:
            # equal again after the lag: the skins agree to the solver's tolerance (measured:
            # 4e-5 mm apart, the same pixels); allow a stray pixel
            assert diff < 0.05, (k, diff)
        else:
            assert diff > 0.5, (k, diff)

    # side by side, the read-back skin is coloured by its distance from the commanded skin
    opt = RenderOptions(source="both", size_px=(2 * SIZE[0], SIZE[1]), fps=10.0, nodes=NODES,
                        mode="open", anti_aliasing="none", overlay=False, camera="front")
    r = TrackRenderer(track.resample(10.0), opt, models)
    worst = []
    for k in range(len(cmd)):
        r.show(k)
        worst.append(float(np.max(r.scene.views[1].skin.point_data["distance_mm"])))
    r.close()
    for k in range(len(cmd)):
        if cmd[k] == rb[k]:
            assert worst[k] < 0.01, (k, worst[k])
        else:
            # 0.1 rad of hinge at the chin (~0.1 m from the hinge axis) is ~10 mm
            assert worst[k] > 3.0, (k, worst[k])


def test_a_render_from_the_telemetry_file_reproduces_the_run(tmp_path, models):
    from animajaw.control.runner import prepare, run_setup
    from animajaw.control.session import RunOptions
    from animajaw.kinematics.rigfile import load_rig
    from animajaw.motions.trajectory import Trajectory

    t = np.arange(0.0, 0.6, 0.01)
    hinge = 0.3 * np.sin(np.pi * t / 0.6) ** 2
    traj = Trajectory(t, hinge, np.zeros((len(t), 3)), np.zeros((len(t), 2)))
    rig = load_rig("hinge-xm430")
    path = tmp_path / "run.jsonl"
    setup = prepare(rig, virtual=True, virtual_time=True, telemetry_path=path,
                    sync_telemetry=False, options=RunOptions(rate_hz=50.0, configure=True))
    seen = []
    run_setup(setup, traj, on_tick=lambda rec: seen.append(
        (rec.t_s, np.array(rec.cmd_pose.values), np.array(rec.rb_pose.values))))
    assert len(seen) > 10
    direct = track_from_poses([s[0] for s in seen], [s[1] for s in seen], [s[2] for s in seen])
    recorded = load_track(path)
    for source in ("readback", "commanded"):
        opt = RenderOptions(source=source, size_px=SIZE, fps=10.0, nodes=NODES, mode="open",
                            anti_aliasing="none", overlay=False)
        a = TrackRenderer(recorded.resample(10.0), opt, models)
        b = TrackRenderer(direct.resample(10.0), opt, models)
        n = len(recorded.resample(10.0))
        assert n == len(direct.resample(10.0)) >= 5
        images = []
        for i in range(n):
            images.append(a.image(i))
            np.testing.assert_array_equal(images[-1], b.image(i))
        moved = sum(not np.array_equal(img, images[0]) for img in images[1:])
        a.close()
        b.close()
        assert moved >= 2  # the face moved during the run: the frames are not all the rest pose


def test_auto_mode_keeps_the_lips_rigid_only_while_chewing(tmp_path, models):
    from animajaw.motions.io import save_trajectory
    from animajaw.motions.trajectory import Trajectory

    t = np.array([0.0, 0.5, 1.0, 1.5])
    traj = Trajectory(t, np.array([0.0, 0.2, 0.1, 0.0]), np.zeros((4, 3)), np.zeros((4, 2)),
                      meta={"parts": [("eat", 0.0, 0.6, "eat"), ("my-chew", 0.9, 1.2, "chew")]})
    track = load_track(save_trajectory(traj, tmp_path / "t.json"))
    r = TrackRenderer(track, RenderOptions(source="commanded", size_px=SIZE, nodes=NODES,
                                           anti_aliasing="none"), models)
    modes = [r.states(i)["commanded"].mode for i in range(len(t))]
    r.close()
    assert modes == ["open", "open", "chewing", "open"]


def test_a_keyframe_file_declared_a_chew_is_a_chewing_part_of_its_scene(tmp_path):
    """The skin mode follows what a part is, not what it is called: a user's keyframes that
    declare ``kind = "chew"`` are a chewing part; the same keys without it, or a part merely
    named like a chew, are not."""
    from animajaw.motions.motionfiles import load_scene

    motions, scenes = tmp_path / "motions", tmp_path / "scenes"
    motions.mkdir(), scenes.mkdir()
    keys = "[[keys]]\nt_s = 0.0\nopening_mm = 0.0\n\n[[keys]]\nt_s = 0.5\nopening_mm = 12.0\n"
    (motions / "grind.toml").write_text('kind = "chew"\n' + keys)
    (motions / "chew-left.toml").write_text(keys)
    (scenes / "s.toml").write_text('[[steps]]\nmotion = "grind"\n\n[[steps]]\nmotion = "chew-left"\n')
    track = track_from_trajectory(load_scene(scenes / "s.toml", 50.0))
    assert [(p.name, p.kind) for p in track.parts] == [("grind", "chew"), ("chew-left", "")]
    assert track.kind_at(0.25) == MotionName.CHEW and track.kind_at(track.parts[1].start_s + 0.1) == ""
    (motions / "bad.toml").write_text('kind = "chewing"\n' + keys)
    (scenes / "b.toml").write_text('[[steps]]\nmotion = "bad"\n')
    with pytest.raises(DataFileError, match=r"bad.toml: kind = 'chewing': expected one of eat, chew, swallow \(did you mean 'chew'\?\)"):
        load_scene(scenes / "b.toml")


def test_auto_mode_leaves_the_chewing_mode_beyond_its_range():
    """A chewing part that opens wider than a sealed mouth can (a user's keyframes) is shown in
    the open mode there, and in the chewing mode again once back in range."""
    from animajaw.render.skinstream import mode_for
    from animajaw.skin.model import CHEWING_MAX_HINGE_RAD

    assert mode_for("auto", MotionName.CHEW, CHEWING_MAX_HINGE_RAD) == "chewing"
    assert mode_for("auto", MotionName.CHEW, CHEWING_MAX_HINGE_RAD + 1e-6) == "open"
    assert mode_for("auto", "eat", 0.0) == "open"
    assert mode_for("chewing", "eat", 0.5) == "chewing"  # an explicit mode is obeyed
    with pytest.raises(ValueError, match="expected one of"):
        mode_for("sealed", "chew")


def test_a_chew_is_shown_chewing_whatever_its_file_is_called(tmp_path):
    """``animajaw trajectory chew --out munch.csv``: one chewing part over the whole file, so
    ``render`` and ``view`` (auto mode) show it with the lips sealed; an eat in its own file
    is an open part; a run of the chew records the part in its telemetry header."""
    from animajaw.cli import main
    from animajaw.render.skinstream import mode_for

    for motion, name, expected in (("chew", "munch.csv", "chewing"), ("eat", "chew.csv", "open")):
        out = tmp_path / name
        assert main(["trajectory", motion, "--out", str(out)]) == 0
        track = load_track(out)
        assert [p.kind for p in track.parts] == [motion]
        mid = len(track.t_s) // 3
        assert mode_for("auto", track.kind_at(float(track.t_s[mid])), 0.1) == expected
    telemetry = tmp_path / "run.jsonl"
    assert main(["run", "--rig", "hinge-xm430", "--motion", "chew", "--virtual", "--virtual-time",
                 "--telemetry", str(telemetry), "--param", "cycles=1"]) == 0
    track = load_track(telemetry)
    assert [p.kind for p in track.parts] == ["chew"]
