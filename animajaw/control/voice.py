"""A run's voice: the clip a speech motion was made from, played on the loop's clock.

:func:`prepare_voice` reads the clip the trajectory names (its meta's ``audio``), opens a sound
output (``open_output``: :func:`animajaw.hw.audio.open_output` unless a test hands in its own)
and gives what the session needs: the header's :class:`~animajaw.control.records.RunAudio`,
the :class:`~animajaw.control.voicesync.VoiceSync` the loop feeds, and ``start``, the loop's
``on_start``, which tells the output when the clip's first sample is due: the motion's time
zero on the loop's clock, plus where the voice starts in the motion, plus ``offset_ms``. Where
no output exists (or the run is in virtual time) ``note`` says so in one line and the run goes
on, measured against the voice as it was due.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from animajaw.control.records import RunAudio
from animajaw.control.voicesync import VoiceSync
from animajaw.motions.audiosync import audio_of
from animajaw.motions.motionfiles import read_wav

log = logging.getLogger(__name__)

PLAYED = "played"


@dataclass
class Voice:
    record: RunAudio
    sync: VoiceSync
    sink: object | None  # an animajaw.hw.audio.AudioSink, None when not played
    note: str = ""  # one line when the voice is not played: why
    start_s: float = 0.0  # motion time the clip's first sample is due
    started_at: float | None = None  # the loop clock's time it was due at (once started)

    def start(self, motion_zero_s: float) -> None:
        """The loop's ``on_start``: ``motion_zero_s`` is the loop clock's motion time zero."""
        self.started_at = motion_zero_s + self.start_s
        if self.sink is not None:
            self.sink.start_at(self.started_at)

    def close(self) -> None:
        if self.sink is not None:
            self.sink.close()


def prepare_voice(trajectory, *, offset_ms: float = 0.0, virtual_time: bool = False,
                  open_output=None) -> Voice | None:
    """The voice of ``trajectory`` ready to start (None: a silent motion). Raises
    DataFileError for a clip that cannot be read."""
    track = audio_of(trajectory.meta)
    if track is None:
        return None
    samples, rate = read_wav(track.file)
    start_s = track.start_s + offset_ms * 1e-3
    sink, note = None, ""
    if virtual_time:
        note = "the voice is not played in virtual time"
    else:
        if open_output is None:
            from animajaw.hw.audio import open_output
        from animajaw.hw.audio import AudioUnavailable

        try:
            sink = open_output(samples, rate)
        except AudioUnavailable as exc:
            note = f"{exc}: the run goes on without sound"
    record = RunAudio(track.file, round(start_s, 9), float(offset_ms), PLAYED if sink else note)
    return Voice(record, VoiceSync(samples, rate, start_s), sink, note, start_s)
