"""Speech: a jaw track from audio samples, and from a lip-sync track (Rhubarb mouth shapes).

Audio (:func:`speech_from_audio`), following the practice for audio-driven jaws:
1. band-pass to the speech band (400-2500 Hz, 4th-order Butterworth, zero phase): below is
   plosive and microphone noise, above are sibilants made with the teeth nearly closed;
2. envelope: RMS over 20 ms windows at the output rate;
3. noise gate with hysteresis (opens above ``gate_open_db``, closes below ``gate_close_db``,
   relative to the loudest frame);
4. automatic gain: the 95th percentile of the gated frames maps to full opening;
5. attack / release smoothing (one pole each way);
6. look-ahead: the jaw leads the sound by ``lookahead_s`` (50 ms);
7. clamp to [0, max_mm] and rate limit; opening -> hinge with coupled translation.

Lip sync (:func:`speech_from_cues`): Rhubarb's shapes A-H and X become target openings, held
over each cue and joined by raised-cosine transitions.

Pure numerics: the samples come from :func:`animajaw.motions.motionfiles.read_wav`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from animajaw.checks import RATE_HZ, Range
from animajaw.kinematics.geometry import JawGeometry
from animajaw.motions.ops import rate_limit_matrix, sample_count
from animajaw.motions.shapes import poses_from_opening, require, trajectory
from animajaw.motions.trajectory import Trajectory

#: The speech motions' sample rate unless told: the envelope's frame rate (10 ms hops), Hz.
SPEECH_RATE_HZ = 100.0

#: Incisal opening (mm) for each Rhubarb mouth shape: A closed (M B P), B slightly open (most
#: consonants, EE), C open (EH, AE), D wide (AA), E slightly rounded (AO, ER), F puckered (UW,
#: OW, W), G upper teeth on the lip (F, V), H tongue up (L), X rest.
MOUTH_SHAPE_OPENING_MM = {"A": 0.0, "B": 3.0, "C": 8.0, "D": 14.0, "E": 6.0, "F": 4.0,
                          "G": 2.0, "H": 7.0, "X": 0.0}


#: The parameters a user may set (``--param K=V``) for speech from audio and from lip-sync
#: cues, with their ranges.
AUDIO_PARAMS = {
    "max_mm": Range(0.0, 25.0, "mm", lo_open=True),
    "max_speed_mm_s": Range(0.0, 1000.0, "mm/s", lo_open=True),
    "max_accel_mm_s2": Range(0.0, 1e5, "mm/s^2", lo_open=True),
    "lookahead_s": Range(0.0, 1.0, "s"),
    "gate_open_db": Range(-120.0, 0.0, "dB"),
    "gate_close_db": Range(-120.0, 0.0, "dB"),
    "attack_s": Range(0.0, 1.0, "s", lo_open=True),
    "release_s": Range(0.0, 1.0, "s", lo_open=True),
}
CUE_PARAMS = {
    "transition_s": Range(0.0, 1.0, "s", lo_open=True),
    "scale": Range(0.0, 3.0, lo_open=True),
}


@dataclass(frozen=True)
class MouthCue:
    """One lip-sync cue: shape (A-H, X) from start_s to end_s."""

    start_s: float
    end_s: float
    shape: str


#: The envelope's defaults, shared by the offline envelope and the live one
#: (:mod:`animajaw.motions.speech_stream`): the speech band, Hz; the gate's thresholds, dB below
#: the loudest frame; the smoothing's attack and release, s.
SPEECH_BAND_HZ = (400.0, 2500.0)
GATE_OPEN_DB, GATE_CLOSE_DB = -30.0, -36.0
ATTACK_S, RELEASE_S = 0.015, 0.06
#: The envelope's RMS window, s (its hop is the rate's period).
WINDOW_S = 0.020


def speech_envelope(samples: np.ndarray, sample_rate_hz: float, rate_hz: float = SPEECH_RATE_HZ,
                    band_hz: tuple[float, float] = SPEECH_BAND_HZ, gate_open_db: float = GATE_OPEN_DB,
                    gate_close_db: float = GATE_CLOSE_DB, attack_s: float = ATTACK_S,
                    release_s: float = RELEASE_S, lookahead_s: float = 0.05) -> tuple:
    """Steps 1-6: (t_s (M,), level (M,) in [0, 1], gate open (M,) bool).

    samples: (N,) or (N, channels) audio, any scale. Raises ValueError for a sample rate too
    low for the band or a silent / empty signal handled as all-closed.
    """
    x = np.asarray(samples, dtype=float)
    if x.ndim == 2:
        x = x.mean(axis=1)
    require(x.ndim == 1 and x.size > 0, "speech: samples must be a non-empty 1-D array")
    require(RATE_HZ.contains(rate_hz), f"speech: rate_hz = {rate_hz!r}: expected {RATE_HZ.expected()}")
    require(AUDIO_PARAMS["attack_s"].contains(attack_s) and AUDIO_PARAMS["release_s"].contains(release_s),
            f"speech: attack_s {attack_s!r}, release_s {release_s!r}: expected {AUDIO_PARAMS['attack_s'].expected()}")
    require(sample_rate_hz > 2.2 * band_hz[1],
            f"speech: sample rate {sample_rate_hz} Hz too low for a {band_hz[1]} Hz band edge")
    from scipy import signal  # here, not at import: the command line starts without it

    sos = signal.butter(4, band_hz, btype="bandpass", fs=sample_rate_hz, output="sos")
    y = signal.sosfiltfilt(sos, x) if x.size > 60 else signal.sosfilt(sos, x)
    hop = sample_rate_hz / rate_hz
    win = max(1, int(round(WINDOW_S * sample_rate_hz)))
    n_frames = int(math.floor(x.size / hop)) + 1
    centres = (np.arange(n_frames) * hop).astype(int)
    power = np.concatenate([[0.0], np.cumsum(y * y)])
    a = np.clip(centres - win // 2, 0, x.size)
    b = np.clip(centres + win // 2 + 1, 0, x.size)
    rms = np.sqrt((power[b] - power[a]) / np.maximum(b - a, 1))
    peak = rms.max()
    gate = np.zeros(n_frames, dtype=bool)
    if peak > 0:
        db = 20 * np.log10(np.maximum(rms, 1e-300) / peak)
        is_open = False
        for k in range(n_frames):
            is_open = db[k] > (gate_close_db if is_open else gate_open_db)
            gate[k] = is_open
    gain_ref = np.percentile(rms[gate], 95) if gate.any() else 1.0
    level = np.where(gate, np.clip(rms / gain_ref, 0.0, 1.0), 0.0)
    dt = 1.0 / rate_hz
    k_att, k_rel = 1 - math.exp(-dt / attack_s), 1 - math.exp(-dt / release_s)
    smooth = np.empty_like(level)
    state = 0.0
    for k, v in enumerate(level):
        state += (k_att if v > state else k_rel) * (v - state)
        smooth[k] = state
    shift = int(round(lookahead_s * rate_hz))
    if shift > 0:
        smooth = np.concatenate([smooth[shift:], np.zeros(shift)])
    return np.arange(n_frames) * dt, smooth, gate


def speech_from_audio(samples: np.ndarray, sample_rate_hz: float, max_mm: float = 15.0,
                      rate_hz: float = SPEECH_RATE_HZ,
                      max_speed_mm_s: float = 120.0, max_accel_mm_s2: float = 3000.0,
                      lookahead_s: float = 0.05, geometry: JawGeometry = JawGeometry(),
                      **envelope_kw) -> Trajectory:
    """A jaw track from audio: incisal opening ``max_mm`` times the envelope level (a few mm
    for quiet voiced frames, ``max_mm`` at the gain reference), closed in silence; rate limited
    at the incisors (``max_speed_mm_s``, ``max_accel_mm_s2``)."""
    require(0 < max_mm <= 25, f"speech: max_mm {max_mm} must be in (0, 25]")
    t, level, _gate = speech_envelope(samples, sample_rate_hz, rate_hz,
                                      lookahead_s=lookahead_s, **envelope_kw)
    opening_mm = np.clip(max_mm * level, 0.0, max_mm)
    # Rate limit the incisal opening itself, then map it to poses (hinge and coupled translation
    # stay consistent).
    channels = np.zeros((t.size, 6))
    channels[:, 0] = opening_mm
    limited = rate_limit_matrix(t, channels, max_speed_mm_s, max_accel_mm_s2)[:, 0]
    return trajectory(t, poses_from_opening(geometry, limited * 1e-3), "speech",
                      dict(max_mm=max_mm, rate_hz=rate_hz, lookahead_s=lookahead_s,
                           max_speed_mm_s=max_speed_mm_s, max_accel_mm_s2=max_accel_mm_s2))


def speech_from_cues(cues: list[MouthCue], rate_hz: float = SPEECH_RATE_HZ, transition_s: float = 0.08,
                     scale: float = 1.0, geometry: JawGeometry = JawGeometry()) -> Trajectory:
    """A jaw track from lip-sync cues: each shape's opening (``MOUTH_SHAPE_OPENING_MM`` times
    ``scale``) over its cue, joined by ``transition_s`` raised-cosine transitions centred on
    the cue boundaries. Raises ValueError for an unknown shape or cues out of order."""
    require(len(cues) > 0, "lip sync: no cues")
    require(CUE_PARAMS["transition_s"].contains(transition_s),
            f"lip sync: transition_s = {transition_s!r}: expected {CUE_PARAMS['transition_s'].expected()}")
    require(cues[0].start_s >= 0, f"lip sync: first cue at {cues[0].start_s} s: expected a time >= 0")
    for a, b in zip(cues, cues[1:]):
        require(b.start_s >= a.start_s, f"lip sync: cue at {b.start_s} s starts before {a.start_s} s")
    for c in cues:
        require(c.shape in MOUTH_SHAPE_OPENING_MM,
                f"lip sync: unknown mouth shape {c.shape!r} (expected A-H or X)")
        require(c.end_s > c.start_s, f"lip sync: cue {c} ends before it starts")
    end = max(c.end_s for c in cues) + transition_s
    sample_count(end, rate_hz, "lip sync")
    t = np.arange(int(math.ceil(end * rate_hz)) + 1) / rate_hz
    step = np.zeros_like(t)
    for c in cues:
        step[(t >= c.start_s) & (t < c.end_s)] = MOUTH_SHAPE_OPENING_MM[c.shape] * scale
    width = max(3, int(round(transition_s * rate_hz)) | 1)
    kernel = np.hanning(width + 2)[1:-1]
    kernel /= kernel.sum()
    smooth = np.convolve(np.pad(step, width, mode="edge"), kernel, mode="same")[width:-width]
    return trajectory(t, poses_from_opening(geometry, smooth * 1e-3), "lipsync",
                      dict(rate_hz=rate_hz, transition_s=transition_s, scale=scale),
                      cues=[(c.start_s, c.end_s, c.shape) for c in cues])
