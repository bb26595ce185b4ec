"""The speech envelope block by block, for a live voice: the same steps as
:func:`animajaw.motions.speech.speech_envelope`, each made causal.

1. band-pass to the speech band (the same 4th-order Butterworth, run forward with its state
   kept from block to block: no zero-phase filtering without the future);
2. RMS over the last 20 ms at every 10 ms hop (a frame ends at its newest sample);
3. noise gate with hysteresis relative to the loudest frame of the last ``memory_s`` seconds,
   and never opening below ``floor_dbfs`` (a silent room must not open it on its own noise);
4. automatic gain: the 95th percentile of the gated frames of the last ``memory_s`` seconds;
5. attack / release smoothing (one pole each way);
6. no look-ahead (there is no future to look into); opening = ``max_mm`` times the level, its
   speed limited at ``max_speed_mm_s``.

:meth:`StreamingEnvelope.feed` takes a block and returns the frames it completed as (index of
the frame's newest sample in the block, opening mm). Pure numerics: no clock, no device.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy import signal

from animajaw.motions.speech import (ATTACK_S, GATE_CLOSE_DB, GATE_OPEN_DB, RELEASE_S, SPEECH_BAND_HZ,
                                     SPEECH_RATE_HZ, WINDOW_S)

#: How far back the gate's and the gain's references look, s.
MEMORY_S = 10.0
#: The gate stays shut below this RMS, dB full scale.
FLOOR_DBFS = -60.0


class StreamingEnvelope:
    """The live speech envelope of audio at ``sample_rate_hz`` (see the module doc)."""

    def __init__(self, sample_rate_hz: float, *, max_mm: float = 15.0, rate_hz: float = SPEECH_RATE_HZ,
                 gate_open_db: float = GATE_OPEN_DB, gate_close_db: float = GATE_CLOSE_DB,
                 attack_s: float = ATTACK_S, release_s: float = RELEASE_S,
                 max_speed_mm_s: float = 120.0, memory_s: float = MEMORY_S, floor_dbfs: float = FLOOR_DBFS):
        if not sample_rate_hz > 2.2 * SPEECH_BAND_HZ[1]:
            raise ValueError(f"live speech: sample rate {sample_rate_hz} Hz too low for the speech band")
        self.rate = float(sample_rate_hz)
        self.max_mm, self.max_speed = float(max_mm), float(max_speed_mm_s)
        self.gate_open_db, self.gate_close_db = gate_open_db, gate_close_db
        self.floor = 10 ** (floor_dbfs / 20)
        self._sos = signal.butter(4, SPEECH_BAND_HZ, btype="bandpass", fs=self.rate, output="sos")
        self._zi = np.zeros((self._sos.shape[0], 2))
        self._hop = self.rate / rate_hz
        self._win = max(1, int(round(WINDOW_S * self.rate)))
        self._tail = np.zeros(self._win)  # the last window of filtered samples
        self._since = 0.0  # samples since the last frame ended
        n = int(round(memory_s * rate_hz))
        self._recent = deque(maxlen=n)  # recent frames' RMS (the gate's reference)
        self._gated = deque(maxlen=n)  # recent gated frames' RMS (the gain's reference)
        self._open = False
        dt = 1.0 / rate_hz
        self._k_att, self._k_rel = 1 - math.exp(-dt / attack_s), 1 - math.exp(-dt / release_s)
        self._level = 0.0
        self._step_mm = self.max_speed * dt
        self.opening_mm = 0.0

    def feed(self, block) -> list[tuple[int, float]]:
        """The frames ``block`` completes: (index of the frame's newest sample in the block,
        the jaw's opening in mm after it)."""
        x = np.asarray(block, dtype=float)
        if x.ndim == 2:
            x = x.mean(axis=1)
        y, self._zi = signal.sosfilt(self._sos, x, zi=self._zi)
        out = []
        done = 0  # samples of y already in the tail
        while self._since + (y.size - done) >= self._hop:
            take = int(math.ceil(self._hop - self._since))
            end = done + take
            self._push(y[done:end])
            self._since = self._since + take - self._hop
            done = end
            out.append((end - 1, self._frame()))
        self._push(y[done:])
        self._since += y.size - done
        return out

    def _push(self, part: np.ndarray) -> None:
        if part.size >= self._win:
            self._tail = part[-self._win:].copy()
        elif part.size:
            self._tail = np.concatenate([self._tail[part.size:], part])

    def _frame(self) -> float:
        rms = math.sqrt(float(np.dot(self._tail, self._tail)) / self._win)
        self._recent.append(rms)
        peak = max(self._recent)
        db = 20 * math.log10(max(rms, 1e-300) / peak) if peak > 0 else -math.inf
        self._open = rms >= self.floor and db > (self.gate_close_db if self._open else self.gate_open_db)
        if self._open:
            self._gated.append(rms)
            ref = float(np.percentile(self._gated, 95))
            level = min(rms / ref, 1.0) if ref > 0 else 0.0
        else:
            level = 0.0
        self._level += (self._k_att if level > self._level else self._k_rel) * (level - self._level)
        target = self.max_mm * self._level
        self.opening_mm += max(-self._step_mm, min(self._step_mm, target - self.opening_mm))
        return self.opening_mm
