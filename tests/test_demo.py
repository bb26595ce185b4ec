"""`animajaw demo`, the main job: the default scene on the virtual rig leaves its files behind."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from animajaw.control.telemetry import read_telemetry


@pytest.mark.slow
def test_demo_without_a_display_leaves_telemetry_plot_movie_and_contact_sheet(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = tmp_path / "demo"
    (out).mkdir()
    (out / "telemetry.jsonl").write_text("an earlier demo's telemetry\n")
    proc = subprocess.run([sys.executable, "-m", "animajaw", "demo", "--fast", "--out", str(out)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("telemetry.jsonl", "tracking.png", "contact-sheet.png"):
        assert (out / name).is_file() and str(out / name) in proc.stdout
    movie = out / "skin.mp4" if (out / "skin.mp4").exists() else out / "skin.gif"
    assert movie.is_file()
    # the earlier demo's file was kept, not overwritten
    kept = [p for p in out.glob("telemetry-*.jsonl")]
    assert len(kept) == 1 and kept[0].read_text() == "an earlier demo's telemetry\n"
    tel = read_telemetry(out / "telemetry.jsonl")
    assert tel.end.reason == "completed"
    assert [p[0] for p in tel.header.parts] == ["eat", "chew", "swallow"]
    hinge = tel.poses("rb_pose")[:, 0]
    assert np.degrees(hinge.max()) > 15.0  # the mouth opened to take the food
    frames = iio.imread(movie, index=None)
    assert len(frames) > 30 and frames[0].std() > 10  # a movie of something, not a blank
    sheet = iio.imread(out / "contact-sheet.png")
    assert sheet.shape[1] > 2 * sheet.shape[0] and sheet.std() > 10  # key frames side by side


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (apt-get install xvfb xauth)")
def test_demo_on_a_virtual_display_ends_with_its_run_and_leaves_the_pictures(tmp_path):
    """Under xvfb-run nobody can close the window: the demo ends when its run ends (the window
    closes itself) and still writes the movie and the contact sheet."""
    out = tmp_path / "demo"
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    proc = subprocess.run(["xvfb-run", "-a", sys.executable, "-m", "animajaw", "demo", "--fast",
                           "--motion", "surprise", "--out", str(out)],
                          capture_output=True, text=True, env=env, timeout=600, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "live window open" in proc.stderr  # a display existed: the window was shown
    for name in ("telemetry.jsonl", "tracking.png", "skin.mp4", "contact-sheet.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert len(iio.imread(out / "contact-sheet.png").shape) == 3


def test_calibrates_help_example_works_as_written(tmp_path, capsys):
    from animajaw.cli import main
    from animajaw.cli.calibrate import EXAMPLE
    from animajaw.kinematics.rigfile import load_rig

    assert main(["calibrate", "--help"]) == 0
    import re

    shown = re.sub(r"-\s+", "-", " ".join(capsys.readouterr().out.split()))  # argparse's wrapping undone
    assert EXAMPLE in shown  # shown as written
    argv = [a if a != "my-rig.toml" else str(tmp_path / "my-rig.toml") for a in EXAMPLE.split()]
    assert main(["calibrate", *argv]) == 0
    assert load_rig(tmp_path / "my-rig.toml").name == "hinge-xm430"


def test_demo_window_without_a_display_says_so_and_runs(tmp_path, monkeypatch, capsys):
    """--window where no display exists: no viewer process started and "live window open"
    claimed (it was, and the viewer died unseen); one line saying why, and the run goes on."""
    from animajaw.cli import main

    for name in ("DISPLAY", "WAYLAND_DISPLAY", "ANIMAJAW_FORCE_DISPLAY"):
        monkeypatch.delenv(name, raising=False)
    out = tmp_path / "demo"
    assert main(["demo", "--window", "--fast", "--no-pictures", "--motion", "surprise",
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "no display for --window" in err and "live window open" not in err, err
    assert read_telemetry(out / "telemetry.jsonl").end.reason == "completed"
