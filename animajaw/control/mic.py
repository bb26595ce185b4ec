"""A live voice moving the jaw (``animajaw run --motion mic``).

:class:`LiveSpeech` is the motion the loop runs: what a trajectory gives the loop (``t_s``,
``duration_s``, ``meta``, ``pose_at``, ``blend_from``), its pose after the blend-in the latest
opening of a :class:`~animajaw.motions.speech_stream.StreamingEnvelope` fed block by block by an
:class:`~animajaw.hw.audio.AudioInput` (the input's thread calls :meth:`LiveSpeech.on_block`).
There is no future in a live voice: a pose asked for ahead (feed-forward) is the latest one.
The input starts with the loop (its ``on_start``) and stops when the run ends.

Latency from sound to command (:class:`MicLatency`, a tick collector): for each tick, the time
its command was sent (the tick's start) minus the time the newest sample in the opening it
commanded reached the input (the block's stamp, less the samples after the frame's end).
"""

from __future__ import annotations

import threading

import numpy as np

from animajaw.kinematics.geometry import JawGeometry
from animajaw.kinematics.pose import JawPose
from animajaw.motions.shapes import poses_from_opening
from animajaw.motions.speech_stream import StreamingEnvelope
from animajaw.motions.trajectory import Trajectory

MIC = "mic"
#: A live input's block, s (the envelope's hop: each block completes one frame).
BLOCK_S = 0.010
#: The live input's sample rate, Hz.
MIC_RATE_HZ = 16000.0


class LiveSpeech:
    """The jaw from a live voice for ``duration_s`` (see the module doc)."""

    def __init__(self, duration_s: float, envelope: StreamingEnvelope, geometry: JawGeometry = JawGeometry()):
        self.envelope = envelope
        self.geometry = geometry
        self.live_s = float(duration_s)
        self._blend: Trajectory | None = None
        self.blend_s = 0.0
        self._latest = (0.0, None)  # (opening mm, clock time of its newest sample)
        self._used: dict[float, float] = {}  # motion time asked -> the newest sample's time
        self._lock = threading.Lock()
        self.input = None

    # -- what the loop asks of a trajectory ----------------------------------------------------
    @property
    def t_s(self) -> np.ndarray:
        return np.array([0.0, self.blend_s + self.live_s])

    @property
    def duration_s(self) -> float:
        return self.blend_s + self.live_s

    @property
    def meta(self) -> dict:
        return {"motion": MIC, "blend_in_s": self.blend_s}

    def parts(self) -> tuple:
        """A live voice has no named parts."""
        return ()

    def blend_from(self, start: JawPose) -> "LiveSpeech":
        """Blend from ``start`` to the closed jaw first (as a trajectory does), then live."""
        rest = Trajectory.from_values([0.0], [self._pose_values(0.0)])
        self._blend = rest.blend_from(start)
        self.blend_s = float(self._blend.meta.get("blend_in_s", 0.0))
        return self

    def pose_at(self, t_s: float) -> JawPose:
        if self._blend is not None and t_s < self.blend_s:
            return self._blend.pose_at(t_s)
        mm, stamp = self._latest
        if stamp is not None:
            with self._lock:
                self._used.setdefault(round(t_s, 6), stamp)
        return JawPose.from_values(self._pose_values(mm))

    def _pose_values(self, opening_mm: float) -> list:
        return poses_from_opening(self.geometry, opening_mm * 1e-3)[0].tolist()

    # -- the input ----------------------------------------------------------------------------
    def on_block(self, block: np.ndarray, stamp_s: float) -> None:
        frames = self.envelope.feed(block)
        if frames:
            index, mm = frames[-1]
            self._latest = (mm, stamp_s - (len(block) - 1 - index) / self.envelope.rate)

    def start(self, audio_input) -> None:
        self.input = audio_input
        audio_input.start(self.on_block)

    def stop(self) -> None:
        if self.input is not None:
            self.input.stop()

    def stamp_for(self, t_s: float) -> float | None:
        """The newest sample's time in the opening asked for at motion time ``t_s``."""
        with self._lock:
            stamp = self._used.pop(round(t_s, 6), None)
            if len(self._used) > 1000:  # feed-forward asks at times no tick has
                for key in [k for k in self._used if k < t_s]:
                    del self._used[key]
        return stamp


class MicLatency:
    """Sound-to-command latency per tick (a :class:`~animajaw.control.loop.TickCollector`)."""

    def __init__(self, live: LiveSpeech):
        self.live = live
        self.latency_s: list[float] = []

    def add(self, record) -> None:
        if record.start_s is None or record.t_s < 0:
            return
        stamp = self.live.stamp_for(record.t_s + self.live.blend_s)
        if stamp is not None:
            self.latency_s.append(record.start_s - stamp)

    def result(self) -> dict | None:
        if not self.latency_s:
            return None
        ms = np.asarray(self.latency_s) * 1e3
        return {"median_ms": round(float(np.median(ms)), 3), "p95_ms": round(float(np.percentile(ms, 95)), 3),
                "max_ms": round(float(ms.max()), 3), "ticks": int(ms.size)}


def words(latency: dict | None) -> str:
    if not latency:
        return ""
    return (f"sound to command (live input): median {latency['median_ms']:.1f} ms, p95 "
            f"{latency['p95_ms']:.1f} ms, max {latency['max_ms']:.1f} ms over {latency['ticks']} ticks")


def mic_motion(params=()) -> LiveSpeech:
    """``--motion mic`` with its ``--param K=V`` pairs (the speech motion's envelope
    parameters and ``duration_s``, default 60). ParameterError (one line) for a bad pair."""
    from animajaw.checks import MAX_DURATION_S, Range
    from animajaw.motions.source import speech_params
    from animajaw.motions.speech import AUDIO_PARAMS

    ranges = {"duration_s": Range(0.0, MAX_DURATION_S, "s", lo_open=True),
              **{k: AUDIO_PARAMS[k] for k in ("max_mm", "max_speed_mm_s", "gate_open_db", "gate_close_db",
                                              "attack_s", "release_s")}}
    kw = speech_params(list(params), ranges, "live speech (mic)")
    duration = kw.pop("duration_s", DEFAULT_MIC_S)
    return LiveSpeech(duration, StreamingEnvelope(MIC_RATE_HZ, **kw))


#: How long ``--motion mic`` runs unless told (--param duration_s=S; Ctrl-C ends it sooner), s.
DEFAULT_MIC_S = 60.0


def open_mic():
    """The default input, not started (AudioUnavailable, one line, if there is none)."""
    from animajaw.hw import audio

    return audio.open_input(MIC_RATE_HZ, int(round(BLOCK_S * MIC_RATE_HZ)))
