"""A live voice: `animajaw run --motion mic` moves the jaw from an audio input block by block
(the speech motion's band, gate, gain, attack and release, made causal), its latency from sound
to command measured; tested by streaming a WAV through the same input callback, since no
machine here has a microphone."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from scipy.io import wavfile

from animajaw.cli import main
from animajaw.control.telemetry import read_telemetry
from animajaw.kinematics.geometry import JawGeometry
from animajaw.motions.shapes import poses_from_opening
from animajaw.motions.audiosync import lag_by_xcorr, sync_envelope
from animajaw.motions.speech_stream import StreamingEnvelope
from animajaw.resources import data_dir

RATE = 16000


@pytest.fixture(scope="module")
def voice():
    rate, x = wavfile.read(data_dir("sim") / "motions" / "talk.wav")
    assert rate == 22050
    return signal.resample_poly(x / 32768.0, 320, 441)  # to 16 kHz


def _stream(x, block):
    env = StreamingEnvelope(RATE)
    out = []
    for start in range(0, len(x), block):
        out += [(start + i, mm) for i, mm in env.feed(x[start:start + block])]
    return out


def test_the_frames_do_not_depend_on_the_block_size(voice):
    x = voice[: 2 * RATE]
    ref = _stream(x, 160)
    assert len(ref) == len(x) // 160
    assert [i for i, _ in ref] == [160 * (k + 1) - 1 for k in range(len(ref))]  # each at its hop's end
    for block in (37, 1000, len(x)):
        other = _stream(x, block)
        assert [i for i, _ in other] == [i for i, _ in ref]
        assert np.allclose([m for _, m in other], [m for _, m in ref], atol=1e-9)


def test_the_live_envelope_follows_the_offline_one(voice):
    frames = _stream(voice, 160)
    t_live = np.array([i for i, _ in frames]) / RATE
    live = np.array([m for _, m in frames])
    t_off, off = sync_envelope(voice, RATE)
    lag = lag_by_xcorr(t_off, off, t_live, live)
    assert lag.peak > 0.8
    assert 0.0 <= lag.lag_s < 0.04  # causal: a little behind the zero-phase envelope
    assert 8.0 < live.max() <= 15.0  # opens most of the way on the loudest syllables


def test_a_quiet_room_keeps_the_jaw_shut():
    rng = np.random.default_rng(0)
    hiss = rng.normal(0, 10 ** (-70 / 20), 3 * RATE)  # -70 dBFS: below the gate's floor
    assert max(m for _, m in _stream(hiss, 160)) == 0.0


@pytest.mark.slow
def test_run_motion_mic_streams_a_wav_and_measures_its_latency(tmp_path, voice, monkeypatch, capsys):
    from animajaw.hw.audio import SampleInput

    started = []

    class Recorded(SampleInput):
        def start(self, on_block):
            started.append(self._clock())
            super().start(on_block)

    monkeypatch.setattr("animajaw.hw.audio.open_input", lambda rate, block: Recorded(voice, rate, block))
    out = tmp_path / "mic.jsonl"
    # (a long watchdog: a stall of the loaded machine is not what this tests)
    assert main(["run", "--rig", "hinge-xm430", "--virtual", "--motion", "mic", "--param", "duration_s=4",
                 "--watchdog-ms", "1000", "--telemetry", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "sound to command (live input): median" in printed
    tel = read_telemetry(out)
    latency = tel.end.stats["mic_latency"]
    assert latency["ticks"] > 300
    # a live source is sampled at the tick (not computed ahead): within a block and a tick
    assert 0.0 < latency["median_ms"] < 15.0 and latency["median_ms"] <= latency["p95_ms"] <= latency["max_ms"]
    # independently: the wanted hinge (the live motion's pose, before the safety envelope's rate
    # limits) against the clip's envelope, both on the loop's clock (the clip's sample j reached
    # the input at start + j / rate), lags by that latency plus the live envelope's own lag
    # behind the offline one (the same clip streamed without a clock)
    live = [t for t in tel.ticks if t.t_s >= 0]
    t_cmd = np.array([t.start_s for t in live])
    hinge = np.array([t.want_pose.values[0] for t in live])
    t_env, env = sync_envelope(voice, RATE)
    frames = _stream(voice.astype(np.float32), 160)  # as the input hands it over
    own = lag_by_xcorr(t_env, env, np.array([i for i, _ in frames]) / RATE, np.array([m for _, m in frames]))
    lag = lag_by_xcorr(started[0] + t_env, env, t_cmd, hinge)
    assert lag.peak > 0.7
    assert lag.lag_s == pytest.approx(own.lag_s + latency["median_ms"] / 1e3, abs=0.02)
    # and tick by tick: the frame (of the clip streamed alone) whose opening each tick commanded,
    # found by its value, reached the input that long before the tick's start
    geometry = JawGeometry()
    by_hinge = {}
    for i, mm in frames:
        if mm > 0:
            by_hinge.setdefault(round(poses_from_opening(geometry, mm * 1e-3)[0][0], 12), []).append(i)
    found = []
    for t, h in zip(t_cmd, hinge):
        heard = [started[0] + i / RATE for i in by_hinge.get(round(h, 12), ())]
        heard = [c for c in heard if c <= t]
        if heard:
            found.append(t - max(heard))
    assert len(found) > 0.5 * latency["ticks"]
    assert np.median(found) * 1e3 == pytest.approx(latency["median_ms"], abs=1.0)
    assert np.degrees(hinge.max()) > 5


def test_mic_is_refused_in_virtual_time_and_without_an_input(tmp_path, capsys):
    assert main(["run", "--rig", "hinge-xm430", "--virtual", "--virtual-time", "--motion", "mic",
                 "--telemetry", str(tmp_path / "a.jsonl")]) == 2
    assert "real time with --motion mic" in capsys.readouterr().err
    assert main(["run", "--rig", "hinge-xm430", "--virtual", "--motion", "mic", "--param", "max_mm=99",
                 "--telemetry", str(tmp_path / "b.jsonl")]) == 2
    assert "max_mm" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
