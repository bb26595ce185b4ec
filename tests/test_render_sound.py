"""Movies with sound: `animajaw render` of a trajectory or a run made from audio muxes that audio
into the MP4, aligned with the frames (probed by decoding the movie's audio stream back)."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from scipy import signal
from scipy.io import wavfile

from animajaw.cli import main
from animajaw.control.telemetry import read_telemetry

RATE = 16000


def _ffmpeg():
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def _clip(path, seed=2):
    """3 s: silence, then noise bursts in the speech band (a clip whose place is unambiguous)."""
    rng = np.random.default_rng(seed)
    x = np.zeros(3 * RATE)
    for at, length in ((0.8, 0.25), (1.4, 0.12), (1.9, 0.4)):
        a = int(at * RATE)
        x[a:a + int(length * RATE)] = rng.normal(0, 0.25, int(length * RATE))
    sos = signal.butter(4, (400, 2500), btype="bandpass", fs=RATE, output="sos")
    x = np.clip(signal.sosfilt(sos, x) * 2, -1, 1)
    wavfile.write(path, RATE, (x * 32767).astype(np.int16))
    return x


def _probe(movie):
    """(stream descriptions, decoded mono audio at RATE, movie duration s)."""
    info = subprocess.run([_ffmpeg(), "-hide_banner", "-i", str(movie)], capture_output=True, text=True).stderr
    streams = [line.strip() for line in info.splitlines() if "Stream #" in line]
    pcm = subprocess.run([_ffmpeg(), "-nostdin", "-loglevel", "error", "-i", str(movie), "-map", "0:a:0",
                          "-ac", "1", "-ar", str(RATE), "-f", "s16le", "-"], capture_output=True, check=True).stdout
    return streams, np.frombuffer(pcm, dtype=np.int16) / 32767.0


def _offset_s(decoded, clip, at_s):
    """Where ``clip`` sits in ``decoded`` relative to ``at_s`` (s), by cross-correlation."""
    n = len(decoded)
    expect = np.zeros(n)
    a = int(round(at_s * RATE))
    lo, hi = max(a, 0), min(a + len(clip), n)
    expect[lo:hi] = clip[lo - a:hi - a]
    corr = signal.correlate(decoded, expect, mode="full", method="fft")
    lags = np.arange(-n + 1, n)
    window = np.abs(lags) <= int(0.2 * RATE)
    return lags[window][np.argmax(corr[window])] / RATE


def _frames(streams):
    return next(s for s in streams if "Video:" in s)


def test_render_of_a_trajectory_from_audio_carries_the_audio_aligned(tmp_path):
    clip = _clip(tmp_path / "v.wav")
    traj = tmp_path / "speech.json"
    assert main(["trajectory", str(tmp_path / "v.wav"), "--out", str(traj)]) == 0
    movie = tmp_path / "m.mp4"
    assert main(["render", str(traj), "--out", str(movie), "--size", "96x72", "--nodes", "300",
                 "--fps", "25", "--start", "0.5", "--no-overlay"]) == 0
    streams, decoded = _probe(movie)
    assert any("Audio: aac" in s for s in streams) and any("Video: h264" in s for s in streams)
    # the movie starts at 0.5 s: the clip's first sample is due 0.5 s before the first frame
    assert abs(_offset_s(decoded, clip, -0.5)) <= 0.002
    # the sound lasts as long as the frames: (3.0 - 0.5) s at 25 fps is 63 frames (0.5..3.0)
    assert len(decoded) / RATE == pytest.approx(63 / 25, abs=0.07)


def test_render_of_a_run_with_its_voice_aligns_it_with_the_run_frames(tmp_path):
    clip = _clip(tmp_path / "v.wav", seed=4)
    tel = tmp_path / "t.jsonl"
    assert main(["run", "--rig", "hinge-xm430", "--motion", str(tmp_path / "v.wav"), "--virtual",
                 "--virtual-time", "--audio-offset-ms", "250", "--telemetry", str(tel)]) == 0
    first_t = read_telemetry(tel).ticks[0].t_s  # the blend-in: a negative motion time
    assert first_t < 0
    movie = tmp_path / "m.mp4"
    assert main(["render", str(tel), "--out", str(movie), "--size", "96x72", "--nodes", "300",
                 "--fps", "20", "--no-overlay"]) == 0
    streams, decoded = _probe(movie)
    assert any("Audio: aac" in s for s in streams)
    assert abs(_offset_s(decoded, clip, 0.25 - first_t)) <= 0.002


def test_a_trajectory_without_a_voice_makes_a_silent_movie(tmp_path):
    traj = tmp_path / "eat.json"
    assert main(["trajectory", "eat", "--out", str(traj)]) == 0
    movie = tmp_path / "m.mp4"
    assert main(["render", str(traj), "--out", str(movie), "--size", "96x72", "--nodes", "300",
                 "--fps", "10", "--no-overlay"]) == 0
    info = subprocess.run([_ffmpeg(), "-hide_banner", "-i", str(movie)], capture_output=True, text=True).stderr
    assert "Video: h264" in info and "Audio:" not in info
