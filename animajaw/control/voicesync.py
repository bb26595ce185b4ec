"""Voice and jaw: how far the read-back jaw leads (or trails) the voice played with a run.

:class:`VoiceSync` is fed every tick record, as the tracking is, and keeps the read-back hinge
by motion time; at the end its result is the lag, by cross-correlation
(:func:`animajaw.motions.audiosync.lag_by_xcorr`), between the voice's envelope placed where it
was due (the header's ``audio.start_s``) and the hinge. ``jaw_lead_ms`` > 0: the jaw moves
before the sound it goes with (a speech motion looks ahead by design, 50 ms unless told).
The same definition for the run summary, the end record (``stats["voice"]``) and tests.
"""

from __future__ import annotations

import math
from array import array

import numpy as np

from animajaw.kinematics.pose import Channel
from animajaw.motions.audiosync import lag_by_xcorr, sync_envelope


class VoiceSync:
    """``samples`` at ``sample_rate_hz``: the clip; ``start_s``: the motion time its first
    sample was due."""

    def __init__(self, samples, sample_rate_hz: float, start_s: float):
        t, level = sync_envelope(samples, sample_rate_hz)
        self._t_env, self._env = t + start_s, level
        self._t, self._hinge = array("d"), array("d")

    def add(self, tick) -> None:
        rb = tick.rb_pose
        if rb is not None:
            self._t.append(tick.t_s)
            self._hinge.append(rb.values[Channel.HINGE.index])

    def result(self) -> dict | None:
        """{"jaw_lead_ms", "peak"}; None when the run and the voice overlap too little."""
        if len(self._t) < 2:
            return None
        lag = lag_by_xcorr(self._t_env, self._env, np.frombuffer(self._t), np.frombuffer(self._hinge))
        if lag is None:
            return None
        return {"jaw_lead_ms": round(-lag.lag_s * 1e3, 3), "peak": round(lag.peak, 4)}


def words(voice: dict | None) -> str:
    """The summary's words for ``stats["voice"]``."""
    if not voice or not math.isfinite(voice.get("jaw_lead_ms", math.nan)):
        return ""
    lead = voice["jaw_lead_ms"]
    how = "leads" if lead >= 0 else "trails"
    return (f"voice and jaw (cross-correlation of the voice's envelope with the read-back hinge): "
            f"the jaw {how} the voice by {abs(lead):.0f} ms (correlation {voice['peak']:.2f})")
