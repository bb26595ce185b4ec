"""A movie's sound: the voice of the run or trajectory it shows, muxed into the MP4 with
imageio-ffmpeg's ffmpeg binary, aligned with the frames.

The frames of a movie at ``fps`` from time ``t0`` show the track at ``t0 + i / fps``; the
voice's first sample is due at the track's ``audio.start_s``, so it sounds ``start_s - t0``
into the movie (:func:`animajaw.motions.audiosync.aligned_clip`, cut or padded to the frames'
length). The video stream is copied as it is; the sound is AAC (ffmpeg writes the encoder's
priming delay into the MP4's edit list, so players start it on time).
"""

from __future__ import annotations

import logging
import os
import subprocess
from pathlib import Path

import numpy as np

from animajaw.errors import AnimajawError
from animajaw.motions.audiosync import aligned_clip

log = logging.getLogger(__name__)


def movie_sound(track, t0_s: float, frames: int, fps: float):
    """(samples, rate) of the movie of ``frames`` frames from ``t0_s``; None without a voice.
    DataFileError for a clip that cannot be read."""
    if track.audio is None:
        return None
    from animajaw.motions.motionfiles import read_wav

    samples, rate = read_wav(track.audio.file)
    return aligned_clip(samples, rate, track.audio.start_s - t0_s, frames / fps), rate


def mux(video: Path, samples: np.ndarray, rate: float) -> None:
    """Replace ``video`` (an MP4 with one video stream) by the same video with ``samples`` as
    its sound. AnimajawError (one line) if ffmpeg fails."""
    import imageio_ffmpeg
    from scipy.io import wavfile

    video = Path(video)
    wav = video.with_name(video.name + ".sound.wav")
    both = video.with_name(video.name + ".sound.mp4")
    try:
        pcm = np.clip(np.round(np.asarray(samples) * 32767), -32768, 32767).astype(np.int16)
        wavfile.write(wav, int(round(rate)), pcm)
        cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-loglevel", "error", "-y", "-i", str(video),
               "-i", str(wav), "-map", "0:v:0", "-map", "1:a:0", "-c:v", "copy", "-c:a", "aac",
               "-b:a", "128k", "-f", "mp4", str(both)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            why = " ".join(done.stderr.split())[-200:] or f"exit status {done.returncode}"
            raise AnimajawError(f"the movie's sound could not be added by ffmpeg: {why}")
        os.replace(both, video)
    finally:
        for path in (wav, both):
            path.unlink(missing_ok=True)
