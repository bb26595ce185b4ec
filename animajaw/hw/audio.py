"""Sound output: the one module that imports sounddevice (PortAudio).

A run that speaks hands its clip to an :class:`AudioSink` before the loop starts (opening a
device takes a while) and, once the loop's clock is fixed, tells it when the clip's first
sample is due (:meth:`AudioSink.start_at`, in the loop's clock: ``time.monotonic`` for a real
run). :class:`SoundDeviceSink` plays it through PortAudio, each block filled by
:func:`animajaw.motions.audiosync.audio_block` for the time its first sample reaches the DAC, so
the output's own latency does not shift the voice. :func:`open_output` gives one, or raises
:class:`AudioUnavailable` (no PortAudio library, no output device) for the caller to say so in
one line and go on. Tests hand the run a recording sink of their own instead.

Sound input (``animajaw run --motion mic``): an :class:`AudioInput` hands each block it captures
to a callback with the loop clock's time its newest sample reached the ADC.
:class:`SoundDeviceInput` records the default input; :class:`SampleInput` streams samples
(a WAV) at their own pace on a thread, through the same callback: what the tests use, since no
machine here has a microphone. :func:`open_input` gives the former or raises AudioUnavailable.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Protocol

import numpy as np

from animajaw.errors import AnimajawError
from animajaw.motions.audiosync import audio_block

log = logging.getLogger(__name__)


class AudioUnavailable(AnimajawError):
    """No sound output here (no PortAudio library or no output device): one line saying why."""


class AudioSink(Protocol):
    """Where a run's clip is played."""

    def open(self, samples: np.ndarray, sample_rate_hz: float) -> None:
        """Get ready to play ``samples`` (float in [-1, 1], (N,) or (N, channels)); raises
        AudioUnavailable if it cannot."""

    def start_at(self, clock_s: float) -> None:
        """Play the clip so that its first sample sounds at ``clock_s`` (the loop's clock)."""

    def close(self) -> None:
        """Stop (if still playing) and release the output."""


class SoundDeviceSink:
    """The default output device through sounddevice, scheduled on ``time.monotonic``."""

    def __init__(self, device=None):
        self.device = device
        self._stream = None
        self._samples = None
        self._rate = 0.0
        self._start = None  # monotonic time the first sample is due
        self._offset = 0.0  # time.monotonic() - the stream's clock
        self._lock = threading.Lock()

    def open(self, samples: np.ndarray, sample_rate_hz: float) -> None:
        sd = _sounddevice()
        x = np.asarray(samples, dtype=np.float32)
        self._samples = x if x.ndim == 2 else x[:, None]
        self._rate = float(sample_rate_hz)
        try:
            self._stream = sd.OutputStream(samplerate=self._rate, channels=self._samples.shape[1],
                                           dtype="float32", device=self.device, callback=self._fill)
            self._stream.start()  # plays silence until start_at
            self._offset = time.monotonic() - self._stream.time
        except Exception as exc:  # noqa: BLE001 - PortAudioError, ValueError for a bad device
            self._stream = None
            raise AudioUnavailable(f"no audio output ({' '.join(str(exc).split())})") from None

    def start_at(self, clock_s: float) -> None:
        with self._lock:
            self._start = float(clock_s)

    def _fill(self, outdata, frames, time_info, status) -> None:
        with self._lock:
            start = self._start
        if start is None:
            outdata.fill(0)
            return
        dac = time_info.outputBufferDacTime or (time_info.currentTime + self._stream.latency)
        block_s = dac + self._offset
        block, done = audio_block(self._samples, self._rate, start, block_s, frames)
        outdata[:] = block
        if done:
            raise _sounddevice().CallbackStop

    def close(self) -> None:
        if self._stream is not None:
            try:
                if self._start is not None:  # let the clip finish (bounded by its length)
                    end = self._start + self._samples.shape[0] / self._rate
                    while self._stream.active and time.monotonic() < end + 0.5:
                        time.sleep(0.02)
                self._stream.stop()
                self._stream.close()
            except Exception as exc:  # noqa: BLE001 - the device may be gone; nothing to save
                log.info("closing the audio output: %s", exc)
            self._stream = None


class AudioInput(Protocol):
    """A live sound source: ``start(on_block)`` calls ``on_block(samples (N,), clock_s)`` for
    every block, ``clock_s`` the loop clock's time of its newest sample; ``stop()`` ends it."""

    sample_rate_hz: float

    def start(self, on_block) -> None: ...

    def stop(self) -> None: ...


class SoundDeviceInput:
    """The default input device through sounddevice, its blocks stamped on ``time.monotonic``
    (the stream's ADC time of the block's first sample, plus the block)."""

    def __init__(self, sample_rate_hz: float, block_frames: int):
        self.sample_rate_hz = float(sample_rate_hz)
        self.block_frames = int(block_frames)
        self._stream = None

    def start(self, on_block) -> None:
        sd = _sounddevice()
        rate = self.sample_rate_hz

        def callback(indata, frames, time_info, status):
            adc = time_info.inputBufferAdcTime or time_info.currentTime
            on_block(indata[:, 0].copy(), adc + offset + (frames - 1) / rate)

        try:
            self._stream = sd.InputStream(samplerate=rate, channels=1, dtype="float32",
                                          blocksize=self.block_frames, callback=callback)
            offset = time.monotonic() - self._stream.time
            self._stream.start()
        except Exception as exc:  # noqa: BLE001 - PortAudioError, ValueError for a bad device
            self._stream = None
            raise AudioUnavailable(f"no audio input ({' '.join(str(exc).split())})") from None

    def stop(self) -> None:
        if self._stream is not None:
            try:
                self._stream.stop()
                self._stream.close()
            except Exception as exc:  # noqa: BLE001 - the device may be gone
                log.info("closing the audio input: %s", exc)
            self._stream = None


class SampleInput:
    """``samples`` streamed as a live input: block ``i`` is handed over when its newest sample
    is due (``clock`` seconds from ``start``), stamped with that time. Silence after the end."""

    def __init__(self, samples: np.ndarray, sample_rate_hz: float, block_frames: int,
                 clock=time.monotonic):
        x = np.asarray(samples, dtype=np.float32)
        self._x = x.mean(axis=1) if x.ndim == 2 else x
        self.sample_rate_hz = float(sample_rate_hz)
        self.block_frames = int(block_frames)
        self._clock = clock
        self._stop = threading.Event()
        self._thread = None

    def start(self, on_block) -> None:
        t0 = self._clock()
        n, rate = self.block_frames, self.sample_rate_hz

        def feed():
            i = 0
            while not self._stop.is_set():
                due = t0 + ((i + 1) * n - 1) / rate
                wait = due - self._clock()
                if wait > 0 and self._stop.wait(wait):
                    return
                block = self._x[i * n:(i + 1) * n]
                if block.size < n:
                    block = np.concatenate([block, np.zeros(n - block.size, np.float32)])
                on_block(block, due)
                i += 1

        self._thread = threading.Thread(target=feed, name="animajaw-sample-input", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)


def open_input(sample_rate_hz: float, block_frames: int) -> AudioInput:
    """The default input device, not started; AudioUnavailable if there is none."""
    sd = _sounddevice()
    try:
        sd.query_devices(kind="input")
    except Exception as exc:  # noqa: BLE001 - PortAudioError: no default input device
        raise AudioUnavailable(f"no audio input device ({' '.join(str(exc).split())})") from None
    return SoundDeviceInput(sample_rate_hz, block_frames)


def _sounddevice():
    try:
        import sounddevice
    except OSError as exc:  # the module is there, the PortAudio library is not
        raise AudioUnavailable(f"no audio output (PortAudio: {exc})") from None
    return sounddevice


def open_output(samples: np.ndarray, sample_rate_hz: float) -> AudioSink:
    """A sink ready to play ``samples`` on the default output; AudioUnavailable if none."""
    sd = _sounddevice()
    try:
        sd.query_devices(kind="output")
    except Exception as exc:  # noqa: BLE001 - PortAudioError: no default output device
        raise AudioUnavailable(f"no audio output device ({' '.join(str(exc).split())})") from None
    sink = SoundDeviceSink()
    sink.open(samples, sample_rate_hz)
    return sink
