"""Audio and jaw in step: the numerics, without I/O.

- :func:`sync_envelope`: a voice's loudness over time, the speech motion's envelope (band,
  20 ms RMS, gate, gain, attack and release) without its look-ahead: what the ear hears when.
- :func:`lag_by_xcorr`: how far one signal trails another, by the peak of their normalised
  cross-correlation on a common grid (parabolic interpolation between grid points).
- :func:`audio_block`: which samples of a clip a sound output plays in a block whose first
  sample leaves the output at a given time (silence before the clip's start and after its end):
  what lets the audio start on the loop's clock, whatever the output's latency.

The voice-to-jaw offset of a run is ``lag_by_xcorr`` of the envelope (in motion time, where
the audio was played) and the read-back hinge: positive when the jaw leads the voice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from animajaw.motions.speech import speech_envelope

#: The grid both signals are put on to be compared, Hz (10 ms: the envelope's own frame rate;
#: the peak is interpolated between its points).
SYNC_RATE_HZ = 100.0
#: The largest offset looked for, s.
MAX_LAG_S = 0.4


@dataclass(frozen=True)
class Lag:
    """``lag_s``: how much later ``b`` follows ``a`` (negative: ``b`` leads); ``peak``: the
    normalised correlation at that lag (1: the same shape)."""

    lag_s: float
    peak: float


def sync_envelope(samples: np.ndarray, sample_rate_hz: float, rate_hz: float = SYNC_RATE_HZ,
                  **envelope_kw) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, level): the voice's envelope in the clip's own time, no look-ahead."""
    t, level, _gate = speech_envelope(samples, sample_rate_hz, rate_hz, lookahead_s=0.0, **envelope_kw)
    return t, level


def lag_by_xcorr(t_a, a, t_b, b, max_lag_s: float = MAX_LAG_S, rate_hz: float = SYNC_RATE_HZ) -> Lag | None:
    """The lag of ``b`` behind ``a`` (both sampled at their own times, s) maximising their
    normalised cross-correlation over the span they share, within ``max_lag_s``. None when they
    share too little (less than a second beyond the largest lag) or either is flat."""
    t_a, a, t_b, b = (np.asarray(x, dtype=float) for x in (t_a, a, t_b, b))
    lo, hi = max(t_a[0], t_b[0]), min(t_a[-1], t_b[-1])
    if hi - lo < 2 * max_lag_s + 1.0:
        return None
    grid = np.arange(lo, hi, 1.0 / rate_hz)
    x = np.interp(grid, t_a, a)
    y = np.interp(grid, t_b, b)
    x, y = x - x.mean(), y - y.mean()
    if not (np.any(x) and np.any(y)):
        return None
    m = int(round(max_lag_s * rate_hz))
    n = grid.size
    # correlation at lag L (b later by L samples): sum x[i] y[i + L] over the overlap, normalised
    # by the overlap's own energies so that long and short overlaps compare
    lags = np.arange(-m, m + 1)
    corr = np.empty(lags.size)
    for i, L in enumerate(lags):
        xs, ys = (x[:n - L], y[L:]) if L >= 0 else (x[-L:], y[:n + L])
        den = math.sqrt(float(np.dot(xs, xs)) * float(np.dot(ys, ys)))
        corr[i] = float(np.dot(xs, ys)) / den if den > 0 else 0.0
    j = int(np.argmax(corr))
    shift = 0.0
    if 0 < j < corr.size - 1:
        c0, c1, c2 = corr[j - 1], corr[j], corr[j + 1]
        den = c0 - 2 * c1 + c2
        if den < 0:
            shift = 0.5 * (c0 - c2) / den
    return Lag(float((lags[j] + shift) / rate_hz), float(corr[j]))


def audio_block(samples: np.ndarray, sample_rate_hz: float, start_s: float, block_s: float,
                frames: int) -> tuple[np.ndarray, bool]:
    """(block, done): ``frames`` samples of ``samples`` (1-D or (N, channels)) for an output
    block whose first sample sounds at ``block_s``, the clip's first sample being due at
    ``start_s`` (same clock); silence where the clip has not started or has ended. ``done``:
    the clip has been played to its end with this block."""
    x = np.asarray(samples)
    first = int(round((block_s - start_s) * sample_rate_hz))
    shape = (frames,) + x.shape[1:]
    out = np.zeros(shape, dtype=np.float32)
    a, b = max(first, 0), min(first + frames, x.shape[0])
    if b > a:
        out[a - first:b - first] = x[a:b]
    return out, first + frames >= x.shape[0]


def aligned_clip(samples: np.ndarray, sample_rate_hz: float, at_s: float, duration_s: float) -> np.ndarray:
    """A ``duration_s`` soundtrack holding ``samples`` with its first sample at ``at_s`` (cut
    where it starts before 0 or runs past the end; silence elsewhere): a movie's sound, its
    time 0 the first frame's."""
    x = np.asarray(samples, dtype=float)
    n = int(round(duration_s * sample_rate_hz))
    out = np.zeros((n,) + x.shape[1:])
    first = int(round(at_s * sample_rate_hz))
    a, b = max(first, 0), min(first + x.shape[0], n)
    if b > a:
        out[a:b] = x[a - first:b - first]
    return out


@dataclass(frozen=True)
class AudioTrack:
    """A motion's voice: the WAV ``file`` and the motion time its first sample is due,
    ``start_s``. Kept in a trajectory's meta as ``"audio"`` (:func:`audio_of`), so that a run,
    a saved trajectory and its movie all know what to play and when."""

    file: str
    start_s: float = 0.0

    def to_json(self) -> dict:
        return {"file": self.file, "start_s": self.start_s}

    @classmethod
    def from_json(cls, doc) -> "AudioTrack":
        """ValueError saying what was expected for anything but {file: text, start_s: finite
        number}."""
        if (not isinstance(doc, dict) or set(doc) - {"file", "start_s"} or not isinstance(doc.get("file"), str)
                or not doc["file"]):
            raise ValueError("an object {file: WAV path, start_s: seconds}")
        start = doc.get("start_s", 0.0)
        if isinstance(start, bool) or not isinstance(start, (int, float)) or not math.isfinite(start):
            raise ValueError("start_s: a finite number of seconds")
        return cls(doc["file"], float(start))

    def shifted(self, dt_s: float) -> "AudioTrack":
        return AudioTrack(self.file, self.start_s + dt_s)


def audio_of(meta: dict) -> AudioTrack | None:
    """The voice a trajectory's meta names (None: a silent motion)."""
    doc = meta.get("audio")
    return None if doc is None else AudioTrack.from_json(doc)
