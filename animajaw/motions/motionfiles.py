"""Motion files: keyframe files and scenes (TOML), WAV audio, Rhubarb lip-sync tracks (TSV,
JSON). Every bad input raises :class:`animajaw.errors.DataFileError` naming the file, the key,
the value and what was expected: unknown keys (with the nearest valid name), numbers outside
their stated ranges, times beyond :data:`~animajaw.checks.MAX_DURATION_S`, audio too long or
cut short.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
from scipy.io import wavfile

from animajaw.checks import (DURATION_S, MAX_DURATION_S, RATE_HZ, Range, check_choice, check_keys,
                             did_you_mean, number)
from animajaw.errors import DataFileError, ParameterError
from animajaw.inputs import check_input, parse_json, read_text, read_toml
from animajaw.kinematics.geometry import JawGeometry
from animajaw.memory import require_memory
from animajaw.motions.audiosync import AudioTrack
from animajaw.motions.keyframes import EASINGS, Keyframe, from_keyframes
from animajaw.motions.registry import MOTIONS, sequence
from animajaw.motions.shapes import MotionName
from animajaw.motions.speech import MOUTH_SHAPE_OPENING_MM, MouthCue, speech_from_audio
from animajaw.motions.trajectory import DEFAULT_RATE_HZ, Trajectory

KEYFRAME_FILE_KEYS = ("name", "description", "kind", "keys")
KEY_KEYS = ("t_s", "hinge_deg", "opening_mm", "lateral_mm", "protrusion_mm", "throat_up_mm",
            "throat_forward_mm", "ease")
SCENE_KEYS = ("name", "description", "rate_hz", "steps")
STEP_KEYS = ("motion", "audio", "params")
#: Ranges of a key's values (lengths in mm, angles in degrees).
KEY_RANGES = {
    "t_s": DURATION_S,
    "hinge_deg": Range(-180.0, 180.0, "deg"),
    "opening_mm": Range(0.0, 50.0, "mm"),
    "lateral_mm": Range(-100.0, 100.0, "mm"),
    "protrusion_mm": Range(-100.0, 100.0, "mm"),
    "throat_up_mm": Range(-100.0, 100.0, "mm"),
    "throat_forward_mm": Range(-100.0, 100.0, "mm"),
}
WAV_RATE_HZ = Range(1000, 384_000, "Hz", integer=True)
#: float64 copies of the audio the speech analysis holds at once (samples, filtered, squared)
_AUDIO_COPIES = 5


def _table(path, key, value) -> dict:
    if not isinstance(value, dict):
        raise DataFileError(path, key, value, "a table")
    return value


# ---- keyframe files and scenes (TOML) ------------------------------------------------------
def load_keyframes(path, rate_hz: float = DEFAULT_RATE_HZ) -> Trajectory:
    """A keyframe file: ``[[keys]]`` tables with t_s, hinge_deg or opening_mm, lateral_mm,
    protrusion_mm, throat_up_mm, throat_forward_mm, ease (step | linear | smooth); optional
    ``kind`` at the top: the kind of motion it is (eat, chew, swallow), e.g. so that a chew
    is shown with the lips held as in chewing."""
    path = check_input(path, "keyframe file")
    doc = read_toml(path, "keyframe file")
    check_keys(path, doc, KEYFRAME_FILE_KEYS)
    kind = doc.get("kind")
    if kind is not None:
        check_choice(path, "kind", kind, (MotionName.EAT, MotionName.CHEW, MotionName.SWALLOW))
    keys_raw = doc.get("keys")
    if not isinstance(keys_raw, list) or not keys_raw:
        raise DataFileError(path, "keys", keys_raw, "a non-empty array of [[keys]] tables")
    g = JawGeometry()
    keys = []
    for i, k in enumerate(keys_raw):
        pre = f"keys[{i}]."
        k = _table(path, f"keys[{i}]", k)
        check_keys(path, k, KEY_KEYS, pre)
        if "t_s" not in k:
            raise DataFileError(path, pre + "t_s", None, f"a time in seconds, {DURATION_S.expected()}")
        v = {name: number(path, pre + name, k.get(name, 0.0), rng) for name, rng in KEY_RANGES.items()}
        if "hinge_deg" in k and "opening_mm" in k:
            raise DataFileError(path, pre + "opening_mm", k["opening_mm"], "hinge_deg OR opening_mm")
        hinge = (g.hinge_for_opening(v["opening_mm"] * 1e-3) if "opening_mm" in k
                 else math.radians(v["hinge_deg"]))
        ease_kind = check_choice(path, pre + "ease", k.get("ease", "smooth"), EASINGS)
        t = v["t_s"]
        if keys and t <= keys[-1].t_s:
            raise DataFileError(path, pre + "t_s", t, f"a time > {keys[-1].t_s} (increasing)")
        keys.append(Keyframe(t, hinge, v["lateral_mm"] * 1e-3, v["protrusion_mm"] * 1e-3,
                             (v["throat_up_mm"] * 1e-3, v["throat_forward_mm"] * 1e-3), ease_kind))
    name = doc.get("name", path.stem)
    if not isinstance(name, str):
        raise DataFileError(path, "name", name, "a string")
    try:
        return from_keyframes(keys, rate_hz, name, kind=None if kind is None else MotionName(kind))
    except ParameterError as exc:
        raise DataFileError(path, "keys", f"{len(keys)} keys", str(exc)) from None


def load_scene(path, rate_hz: float | None = None) -> Trajectory:
    """A scene file: ``[[steps]]`` each with ``motion`` (a registered name or a keyframe file
    in sim/motions) and optional ``params`` table; rate_hz at the top (default 200)."""
    path = check_input(path, "scene file")
    doc = read_toml(path, "scene file")
    check_keys(path, doc, SCENE_KEYS)
    rate = float(rate_hz or number(path, "rate_hz", doc.get("rate_hz", DEFAULT_RATE_HZ), RATE_HZ))
    steps = doc.get("steps")
    if not isinstance(steps, list) or not steps:
        raise DataFileError(path, "steps", steps, "a non-empty array of [[steps]] tables")
    parts, total = [], 0.0
    for i, step in enumerate(steps):
        step = _table(path, f"steps[{i}]", step)
        check_keys(path, step, STEP_KEYS, f"steps[{i}].")
        params = _table(path, f"steps[{i}].params", step.get("params", {}))
        if "audio" in step:
            parts.append(_speech_step(path, i, step, params, rate))
            total += parts[-1].duration_s
            continue
        name = step.get("motion")
        local = path.parent.parent / "motions" / f"{name}.toml" if isinstance(name, str) else None
        if local is None or not (local.is_file() or name in MOTIONS):
            raise DataFileError(path, f"steps[{i}].motion", name, "a motion name: one of "
                                f"{', '.join(MOTIONS)} or a keyframe file in "
                                f"{path.parent.parent / 'motions'}"
                                + (did_you_mean(name, MOTIONS) if isinstance(name, str) else ""))
        try:
            if local.is_file():
                part = load_keyframes(local, rate)
            else:
                part = MOTIONS[name].build(**{"rate_hz": rate, **params})
        except DataFileError:
            raise
        except (ValueError, TypeError) as exc:
            raise DataFileError(path, f"steps[{i}]", name, f"a valid motion ({exc})") from None
        total += part.duration_s
        if total > MAX_DURATION_S:
            raise DataFileError(path, f"steps[{i}]", name, f"steps lasting at most {MAX_DURATION_S:g} s "
                                f"in all (they reach {total:.6g} s)")
        parts.append(part)
    name = doc.get("name", path.stem)
    return sequence(parts, rate, name if isinstance(name, str) else path.stem)


# ---- audio and lip sync ---------------------------------------------------------------------
def with_audio(traj: Trajectory, wav, start_s: float = 0.0) -> Trajectory:
    """``traj`` with its voice: ``wav`` (resolved), its first sample due at motion time
    ``start_s``."""
    track = AudioTrack(str(Path(wav).resolve()), start_s)
    return dataclasses.replace(traj, meta={**traj.meta, "audio": track.to_json()})


def _speech_step(path, i: int, step: dict, params: dict, rate: float) -> Trajectory:
    """A scene's spoken step: ``audio`` a WAV in the scene's motions folder (or a path beside
    the scene), speech from it with ``params``, its voice kept."""
    key = f"steps[{i}].audio"
    name = step["audio"]
    if "motion" in step:
        raise DataFileError(path, f"steps[{i}]", "motion and audio", "one of motion or audio")
    if not isinstance(name, str) or not name.lower().endswith(".wav"):
        raise DataFileError(path, key, name, "a WAV file name")
    wav = next((c for c in (path.parent.parent / "motions" / name, path.parent / name) if c.is_file()), None)
    if wav is None:
        raise DataFileError(path, key, name, f"a WAV file in {path.parent.parent / 'motions'}")
    samples, fs = read_wav(wav)
    try:
        part = speech_from_audio(samples, fs, rate_hz=rate, **params)
    except (ValueError, TypeError) as exc:
        raise DataFileError(path, f"steps[{i}].params", params, f"speech parameters ({exc})") from None
    return with_audio(part, wav)


def read_wav(path) -> tuple[np.ndarray, float]:
    """(samples float in [-1, 1], (N,) or (N, channels); sample rate Hz). DataFileError for a
    file that is not a complete WAV, an unusual rate, or audio over an hour long."""
    path = check_input(path, "WAV file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", wavfile.WavFileWarning)  # a cut-short file
            rate, data = wavfile.read(path, mmap=True)
    except Exception as exc:  # noqa: BLE001 - scipy raises ValueError, struct.error, warnings...
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise DataFileError(path, "wav", reason[:80], "a complete, readable WAV file") from None
    if WAV_RATE_HZ.problem(rate):
        raise DataFileError(path, "sample_rate", rate, WAV_RATE_HZ.expected())
    if data.size == 0:
        raise DataFileError(path, "samples", 0, "at least one sample")
    duration = data.shape[0] / rate
    if duration > MAX_DURATION_S:
        raise DataFileError(path, "duration_s", round(duration, 3), f"at most {MAX_DURATION_S:g} s")
    require_memory(data.size * 8 * _AUDIO_COPIES, f"{path} ({data.size} samples)")
    if np.issubdtype(data.dtype, np.integer):
        info = np.iinfo(data.dtype)
        scale = max(abs(info.min), info.max)
        x = (np.asarray(data, dtype=float) - (0 if info.min < 0 else (info.max + 1) / 2)) / scale
    else:
        x = np.array(data, dtype=float)
    del data
    if not np.all(np.isfinite(x)):
        raise DataFileError(path, "samples", "NaN/inf", "finite samples")
    return x, float(rate)


def load_rhubarb(path) -> list[MouthCue]:
    """Rhubarb Lip Sync output: TSV lines ``time<TAB>shape`` (each cue lasts until the next;
    the last one 0.1 s), or JSON ``{"mouthCues": [{"start", "end", "value"}]}``."""
    path = check_input(path, "Rhubarb file")
    text = read_text(path, "Rhubarb file", 12.0)
    shapes = "".join(MOUTH_SHAPE_OPENING_MM)
    cues: list[MouthCue] = []
    if path.suffix.lower() == ".json":
        doc = parse_json(path, text)
        if not isinstance(doc, dict):
            raise DataFileError(path, "mouthCues", doc, "an object with a mouthCues list")
        check_keys(path, doc, ("metadata", "mouthCues"))
        raw = doc.get("mouthCues")
        if not isinstance(raw, list) or not raw:
            raise DataFileError(path, "mouthCues", raw, "a non-empty list of cues")
        for i, c in enumerate(raw):
            key = f"mouthCues[{i}]"
            if not isinstance(c, dict):
                raise DataFileError(path, key, c, "an object with start, end, value")
            check_keys(path, c, ("start", "end", "value"), key + ".")
            start = number(path, key + ".start", c.get("start"), DURATION_S)
            end = number(path, key + ".end", c.get("end"), DURATION_S)
            if c.get("value") not in MOUTH_SHAPE_OPENING_MM:
                raise DataFileError(path, key + ".value", c.get("value"), f"one of {shapes}")
            if end <= start or (cues and start < cues[-1].start_s):
                raise DataFileError(path, key + ".start", start, "increasing cues with end > start")
            cues.append(MouthCue(start, end, c["value"]))
        return cues
    rows = []
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) != 2:
            raise DataFileError(path, f"line {n}", line[:40], "'time<TAB>shape'")
        try:
            t = float(parts[0])
        except ValueError:
            raise DataFileError(path, f"line {n}.time", parts[0], "a number") from None
        if DURATION_S.problem(t) or (rows and t <= rows[-1][0]):
            raise DataFileError(path, f"line {n}.time", parts[0],
                                f"increasing times in seconds, {DURATION_S.expected()}")
        if parts[1] not in MOUTH_SHAPE_OPENING_MM:
            raise DataFileError(path, f"line {n}.shape", parts[1], f"one of {shapes}")
        rows.append((t, parts[1]))
    if not rows:
        raise DataFileError(path, "cues", 0, "at least one 'time shape' line")
    for (t, s), nxt in zip(rows, rows[1:] + [(rows[-1][0] + 0.1, "X")]):
        cues.append(MouthCue(t, nxt[0], s))
    return cues
