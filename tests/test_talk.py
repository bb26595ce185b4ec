"""The talking scene: a voice clip made for the project (sim/motions/talk.wav, espeak-ng), the
speech motion made from it, a scene that speaks (sim/scenes/talk.toml), and `animajaw demo
--motion talk` whose movie has the voice, in place."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy import signal
from scipy.io import wavfile

from animajaw.cli import main
from animajaw.control.telemetry import read_telemetry
from animajaw.motions.audiosync import audio_of, lag_by_xcorr, sync_envelope
from animajaw.motions.source import load_motion
from animajaw.resources import data_dir

CLIP = data_dir("sim") / "motions" / "talk.wav"
#: The recipe docs/talk-voice.md gives.
SENTENCE = "Hello. I am animajaw. I eat, I chew, and now I can talk, right on time."


def test_the_talk_scene_speaks_its_clip_then_swallows():
    traj = load_motion("talk")
    track = audio_of(traj.meta)
    assert track is not None and track.file == str(CLIP.resolve()) and track.start_s == 0.0
    assert [p[0] for p in traj.meta["parts"]] == ["speech", "swallow"]
    rate, x = wavfile.read(CLIP)
    speech_end = traj.meta["parts"][0][2]
    assert speech_end == pytest.approx(len(x) / rate, abs=0.02)
    # the jaw opens with the voice: the commanded hinge follows the clip's envelope, ahead of it
    # by about the motion's 50 ms look-ahead (less the rate limits' lag)
    t_env, env = sync_envelope(x.astype(float) / 32768, rate)
    speaking = traj.t_s <= speech_end
    lag = lag_by_xcorr(t_env, env, traj.t_s[speaking], traj.hinge_rad[speaking])
    assert lag.peak > 0.8
    assert -0.07 < lag.lag_s < 0.0
    assert np.degrees(traj.hinge_rad[speaking].max()) > 5


@pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="needs espeak-ng (apt-get install espeak-ng)")
def test_the_clip_is_what_its_documented_recipe_makes(tmp_path):
    out = tmp_path / "talk.wav"
    subprocess.run(["espeak-ng", "-v", "en-us", "-s", "150", "-w", str(out), SENTENCE], check=True,
                   capture_output=True, timeout=60)
    rate, made = wavfile.read(out)
    rate0, shipped = wavfile.read(CLIP)
    assert rate == rate0
    if made.shape == shipped.shape and np.array_equal(made, shipped):
        return  # the same espeak-ng version: the same bytes
    # another version: the same sentence, about as long, the same rhythm
    assert len(made) / rate == pytest.approx(len(shipped) / rate, rel=0.1)
    ta, a = sync_envelope(shipped / 32768.0, rate)
    tb, b = sync_envelope(made / 32768.0, rate)
    assert lag_by_xcorr(ta, a, tb, b).peak > 0.7


@pytest.mark.slow
def test_demo_talk_runs_the_scene_and_its_movie_has_the_voice(tmp_path, monkeypatch, capsys):
    import imageio_ffmpeg

    monkeypatch.setattr("animajaw.render.demo.DEMO_NODES", 300)  # a small face: the sound is tested
    out = tmp_path / "demo"
    assert main(["demo", "--motion", "talk", "--fast", "--no-window", "--no-bake", "--out", str(out)]) == 0
    assert "voice and jaw" in capsys.readouterr().out
    tel = read_telemetry(out / "telemetry.jsonl")
    assert tel.header.audio.file == str(CLIP.resolve())
    movie = out / "skin.mp4"
    ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    info = subprocess.run([ffmpeg, "-hide_banner", "-i", str(movie)], capture_output=True, text=True).stderr
    assert "Audio: aac" in info and "Video: h264" in info
    pcm = subprocess.run([ffmpeg, "-nostdin", "-loglevel", "error", "-i", str(movie), "-map", "0:a:0",
                          "-ac", "1", "-ar", "22050", "-f", "s16le", "-"], capture_output=True, check=True).stdout
    decoded = np.frombuffer(pcm, dtype=np.int16) / 32767.0
    rate, x = wavfile.read(CLIP)
    # the movie starts at the first tick (the blend-in, a negative motion time): the voice is
    # due -t_s[0] into it
    at = int(round(-tel.ticks[0].t_s * rate))
    expect = np.zeros(len(decoded))
    expect[at:at + len(x)] = (x / 32768.0)[:max(0, len(decoded) - at)]
    corr = signal.correlate(decoded, expect, mode="full", method="fft")
    lags = np.arange(-len(decoded) + 1, len(decoded))
    near = np.abs(lags) < int(0.2 * rate)
    assert abs(lags[near][np.argmax(corr[near])]) / rate <= 0.002


@pytest.mark.parametrize("suffix", [".json", ".csv"])
def test_a_saved_speaking_trajectory_finds_its_voice_after_the_folder_moves(tmp_path, suffix):
    """A WAV in the trajectory's folder is named relative to it, so the folder moves whole; a
    WAV elsewhere keeps its absolute path."""
    from animajaw.motions.io import load_trajectory, save_trajectory

    show = tmp_path / "show"
    show.mkdir()
    shutil.copy(CLIP, show / "voice.wav")
    traj = load_motion("talk")
    traj.meta["audio"] = {**traj.meta["audio"], "file": str(show / "voice.wav")}
    save_trajectory(traj, show / f"talk{suffix}")
    text = (show / f"talk{suffix}").read_text()
    assert '"file": "voice.wav"' in text and str(tmp_path) not in text
    moved = tmp_path / "elsewhere" / "show"
    moved.parent.mkdir()
    shutil.move(show, moved)
    again = audio_of(load_trajectory(moved / f"talk{suffix}").meta)
    assert again.file == str(moved / "voice.wav") and again.start_s == traj.meta["audio"]["start_s"]
    # the shipped clip is elsewhere: named by its absolute path, found from anywhere
    save_trajectory(load_motion("talk"), moved / f"shipped{suffix}")
    assert f'"file": "{CLIP.resolve()}"' in (moved / f"shipped{suffix}").read_text()
    shipped = audio_of(load_trajectory(moved / f"shipped{suffix}").meta)
    assert shipped.file == str(CLIP.resolve())
