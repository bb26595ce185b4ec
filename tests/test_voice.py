"""With sound: a speech motion's voice played on the loop's clock at the motion's time zero (a
recording sink stands in for the sound output), --audio-offset-ms, the one line where no output
exists, and the voice-to-jaw offset measured by cross-correlation."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.io import wavfile

from animajaw.cli import main
from animajaw.control.records import Header, RunAudio
from animajaw.control.telemetry import read_telemetry
from animajaw.motions.audiosync import AudioTrack, audio_block, audio_of, lag_by_xcorr
from animajaw.motions.source import load_motion

RATE = 16000


def syllables(seed: int = 5, duration_s: float = 4.0) -> np.ndarray:
    """A voice-like clip: bursts of a few speech-band partials under raised-cosine syllable
    envelopes of random lengths and gaps."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration_s * RATE)) / RATE
    env = np.zeros_like(t)
    at = 0.3
    while at < duration_s - 0.5:
        length = rng.uniform(0.12, 0.3)
        idx = (t >= at) & (t < at + length)
        env[idx] = np.sin(np.pi * (t[idx] - at) / length) ** 2 * rng.uniform(0.5, 1.0)
        at += length + rng.uniform(0.08, 0.35)
    voice = sum(np.sin(2 * np.pi * f * t + p) for f, p in ((520, 0.0), (1040, 1.0), (1610, 2.0)))
    return 0.3 * env * voice


@pytest.fixture
def clip(tmp_path):
    path = tmp_path / "voice.wav"
    wavfile.write(path, RATE, (syllables() * 32767).astype(np.int16))
    return path


class RecordingSink:
    """The sound output the tests use: what was handed to it and when it was told to start."""

    def __init__(self, log):
        self.log = log

    def open(self, samples, sample_rate_hz):
        self.log.append(("open", np.asarray(samples).shape, sample_rate_hz))

    def start_at(self, clock_s):
        self.log.append(("start_at", clock_s))

    def close(self):
        self.log.append(("close",))


@pytest.fixture
def sink_log(monkeypatch):
    log = []

    def open_output(samples, rate):
        sink = RecordingSink(log)
        sink.open(samples, rate)
        return sink

    monkeypatch.setattr("animajaw.hw.audio.open_output", open_output)
    return log


def test_lag_by_xcorr_finds_a_known_lag_between_grid_points():
    t = np.arange(0, 6, 0.005)
    rng = np.random.default_rng(1)
    a = np.convolve(rng.normal(size=t.size), np.hanning(30), mode="same")
    b = np.interp(t - 0.0437, t, a)  # a, 43.7 ms later
    lag = lag_by_xcorr(t, a, t, b)
    assert lag.lag_s == pytest.approx(0.0437, abs=0.002)
    assert lag.peak > 0.95
    earlier = lag_by_xcorr(t, a, t, np.interp(t + 0.12, t, a))
    assert earlier.lag_s == pytest.approx(-0.12, abs=0.002)
    assert lag_by_xcorr(t, a, t, np.zeros_like(t)) is None  # flat: no lag
    assert lag_by_xcorr(t[:100], a[:100], t[:100], b[:100]) is None  # too short to say


def test_audio_block_places_the_clip_on_the_clock():
    x = np.arange(1, 101, dtype=float)  # 100 samples at 1 kHz, due at t = 2.0 s
    block, done = audio_block(x, 1000.0, 2.0, 1.995, 10)  # 5 ms early: 5 zeros, then 1..5
    assert block.tolist() == [0] * 5 + [1, 2, 3, 4, 5] and not done
    block, done = audio_block(x, 1000.0, 2.0, 2.095, 10)  # the last 5 samples, then silence
    assert block.tolist() == [96, 97, 98, 99, 100] + [0] * 5 and done
    block, _ = audio_block(np.column_stack([x, -x]), 1000.0, 2.0, 2.010, 3)
    assert block.tolist() == [[11, -11], [12, -12], [13, -13]]


def test_the_sounddevice_sink_fills_blocks_for_their_dac_time():
    pytest.importorskip("sounddevice", exc_type=OSError)  # the PortAudio library
    from animajaw.hw.audio import SoundDeviceSink

    sink = SoundDeviceSink()
    sink._samples, sink._rate, sink._offset = np.arange(1, 51, dtype=np.float32)[:, None], 1000.0, 10.0
    sink._stream = SimpleNamespace(latency=0.0)
    out = np.full((8, 1), 7.0, dtype=np.float32)
    sink._fill(out, 8, SimpleNamespace(outputBufferDacTime=4.997, currentTime=4.9), None)
    assert out[:, 0].tolist() == [0.0] * 8  # silence until told when the clip is due
    sink.start_at(15.0)  # stream time 5.0 is clock 15.0: sample 1 sounds at stream time 5.0
    sink._fill(out, 8, SimpleNamespace(outputBufferDacTime=4.997, currentTime=4.9), None)
    assert out[:, 0].tolist() == [0, 0, 0, 1, 2, 3, 4, 5]


def test_a_wav_motion_names_its_voice_and_a_scene_places_it(clip, tmp_path):
    traj = load_motion(str(clip))
    assert audio_of(traj.meta) == AudioTrack(str(clip.resolve()), 0.0)
    (tmp_path / "scenes").mkdir()
    scene = tmp_path / "scenes" / "s.toml"
    scene.write_text('[[steps]]\nmotion = "eat"\n\n[[steps]]\naudio = "../voice.wav"\n')
    spoken = load_motion(str(scene))
    (_, eat_start, eat_end, _), (name, start, _, _) = spoken.meta["parts"]
    assert name == "speech" and start > eat_end > eat_start
    # the voice starts where its step does (the speech motion's time 0 is the clip's)
    assert audio_of(spoken.meta) == AudioTrack(str(clip.resolve()), start)


def test_the_voice_starts_at_the_motions_time_zero_on_the_loop_clock(tmp_path, clip, sink_log, capsys):
    """Real time on the virtual rig: the sink is told to start at the loop clock's time of the
    motion's time zero (every tick's deadline minus its motion time) plus the offset."""
    out = tmp_path / "t.jsonl"
    # (real time, a long watchdog: a stall of the loaded machine is not what this tests)
    assert main(["run", "--rig", "hinge-xm430", "--motion", str(clip), "--virtual", "--watchdog-ms", "1000",
                 "--audio-offset-ms", "120", "--telemetry", str(out)]) == 0
    assert [e[0] for e in sink_log] == ["open", "start_at", "close"]
    assert sink_log[0][1:] == ((4 * RATE,), float(RATE))
    tel = read_telemetry(out)
    zero = [t.deadline_s - t.t_s for t in tel.ticks]
    assert max(zero) - min(zero) < 1e-6  # one clock time for motion time zero
    assert sink_log[1][1] == pytest.approx(zero[0] + 0.120, abs=1e-6)
    assert tel.header.audio == RunAudio(str(clip.resolve()), 0.12, 120.0, "played")
    assert "voice and jaw" in capsys.readouterr().out


def test_without_an_output_the_run_says_so_in_one_line_and_goes_on(tmp_path, clip, monkeypatch, capsys):
    from animajaw.hw.audio import AudioUnavailable

    def no_output(samples, rate):
        raise AudioUnavailable("no audio output device (Error querying device -1)")

    monkeypatch.setattr("animajaw.hw.audio.open_output", no_output)
    out = tmp_path / "t.jsonl"
    assert main(["run", "--rig", "hinge-xm430", "--motion", str(clip), "--virtual", "--virtual-time",
                 "--telemetry", str(out)]) == 0
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if "audio" in line or "voice" in line] == [
        "animajaw run: the voice is not played in virtual time"]
    assert main(["run", "--rig", "hinge-xm430", "--motion", str(clip), "--virtual", "--watchdog-ms", "1000",
                 "--telemetry", str(tmp_path / "u.jsonl")]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "audio" in line]
    assert lines == ["animajaw run: no audio output device (Error querying device -1): the run goes on "
                     "without sound"]
    assert read_telemetry(tmp_path / "u.jsonl").header.audio.output.startswith("no audio output device")


def test_the_measured_offset_moves_with_the_audio_offset(tmp_path, clip):
    """Virtual time, the voice as it was due: moving the voice 100 ms later makes the jaw lead
    it by 100 ms more (the measurement, not the setting, says so)."""
    leads = []
    for offset in (0, 100, -60):
        out = tmp_path / f"o{offset}.jsonl"
        assert main(["run", "--rig", "hinge-xm430", "--motion", str(clip), "--virtual", "--virtual-time",
                     "--audio-offset-ms", str(offset), "--telemetry", str(out)]) == 0
        voice = read_telemetry(out).end.stats["voice"]
        assert voice["peak"] > 0.7
        leads.append(voice["jaw_lead_ms"])
    assert leads[1] - leads[0] == pytest.approx(100, abs=4)
    assert leads[2] - leads[0] == pytest.approx(-60, abs=4)


def test_a_header_without_audio_still_reads_and_a_bad_one_is_refused():
    doc = Header(rig="r", rate_hz=100.0).to_json()
    assert "audio" not in doc and Header.from_json(doc).audio is None
    good = Header(rig="r", rate_hz=100.0, audio=RunAudio("v.wav", 0.5, 500.0, "played"))
    assert Header.from_json(json.loads(json.dumps(good.to_json()))) == good
    with pytest.raises(ValueError, match="audio"):
        Header.from_json({**doc, "audio": {"file": "v.wav", "start_s": "soon"}})
