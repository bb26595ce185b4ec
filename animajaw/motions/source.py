"""Turn a MOTION argument into a trajectory: a registered motion, a keyframe or scene file, a
WAV file (speech from audio), a Rhubarb lip-sync file, or a saved trajectory (CSV/JSON).

An I/O leaf of the motions package (it reads files); the pure generators live beside it.
"""

from __future__ import annotations

from pathlib import Path

from animajaw.checks import RATE_HZ, did_you_mean
from animajaw.errors import DataFileError, OptionError, ParameterError
from animajaw.inputs import parse_json, read_text
from animajaw.motions import io, motionfiles
from animajaw.motions.registry import MOTIONS
from animajaw.motions.shapes import MotionName
from animajaw.motions.speech import (AUDIO_PARAMS, CUE_PARAMS, SPEECH_RATE_HZ, speech_from_audio,
                                     speech_from_cues)
from animajaw.motions.trajectory import DEFAULT_RATE_HZ
from animajaw.resources import data_dir


def motion_files(motion: str) -> list[Path]:
    """The files a MOTION argument reads (for a command to keep its outputs off them)."""
    sim = data_dir("sim")
    if motion in MOTIONS and not Path(motion).exists():
        return [sim / "scenes" / "default.toml"] if motion == "scene" else []
    for candidate in (Path(motion), sim / "motions" / motion, sim / "motions" / f"{motion}.toml",
                      sim / "scenes" / f"{motion}.toml"):
        if candidate.is_file():
            return [candidate]
    return []


def load_motion(motion: str, params=(), rate_hz: float | None = None):
    """The trajectory for a MOTION argument (see the module doc). Raises DataFileError,
    ParameterError or OptionError (all one line)."""
    if rate_hz is not None and RATE_HZ.problem(rate_hz):
        raise OptionError("--rate", rate_hz, RATE_HZ.expected())
    sim = data_dir("sim")
    path = Path(motion)
    if motion in MOTIONS and not path.exists():
        m = MOTIONS[motion]
        kw = m.parse_params(list(params))
        if rate_hz and "rate_hz" in {p.name for p in m.params}:
            kw.setdefault("rate_hz", rate_hz)
        if motion == MotionName.SCENE:
            default = sim / "scenes" / "default.toml"
            if default.exists() and not params:
                return motionfiles.load_scene(default, rate_hz)
        return m.build(**kw)
    files = motion_files(motion)
    if not files:
        if path.is_dir():
            raise DataFileError(motion, "motion", motion, "a motion file, not a folder")
        shipped = sorted(p.stem for p in (sim / "motions").glob("*.toml"))
        raise DataFileError(motion, "motion", motion, f"a registered motion ({', '.join(MOTIONS)}), "
                            f"a file in sim/motions ({', '.join(shipped)}) or an existing file"
                            + did_you_mean(motion, list(MOTIONS) + shipped))
    path = files[0]
    suffix = path.suffix.lower()
    if suffix == ".wav":
        samples, fs = motionfiles.read_wav(path)
        return motionfiles.with_audio(speech_from_audio(samples, fs, rate_hz=rate_hz or SPEECH_RATE_HZ,
                                            **speech_params(params, AUDIO_PARAMS, "speech from audio")),
                          path)
    if suffix in (".tsv", ".txt") or (suffix == ".json" and _is_rhubarb_json(path)):
        kw = speech_params(params, CUE_PARAMS, "lip sync")
        traj = speech_from_cues(motionfiles.load_rhubarb(path), rate_hz=rate_hz or SPEECH_RATE_HZ, **kw)
        wav = _rhubarb_sound(path)
        return motionfiles.with_audio(traj, wav) if wav is not None else traj
    if params:
        raise OptionError("--param", params[0], f"no parameters: {path.name} takes none")
    if suffix == ".toml":
        if path.parent.name == "scenes" or "[[steps]]" in read_text(path, "TOML file", 12.0):
            return motionfiles.load_scene(path, rate_hz)
        return motionfiles.load_keyframes(path, rate_hz or DEFAULT_RATE_HZ)
    if suffix in (".csv", ".json"):
        traj = io.load_trajectory(path)
        return traj.resample(rate_hz) if rate_hz else traj
    raise DataFileError(path, "motion", path.name,
                        ".wav, .tsv/.json (Rhubarb), .toml (keyframes, scene) or .csv/.json (trajectory)")


def _rhubarb_sound(path: Path) -> Path | None:
    """The WAV a Rhubarb track was made from: its JSON metadata's soundFile (beside the track
    when relative), else a WAV of the track's name beside it; None if neither exists."""
    candidates = []
    if path.suffix.lower() == ".json":
        doc = parse_json(path, read_text(path, "Rhubarb file", 12.0))
        sound = (doc.get("metadata") or {}).get("soundFile") if isinstance(doc, dict) else None
        if isinstance(sound, str) and sound:
            candidates.append(path.parent / sound)
    candidates.append(path.with_suffix(".wav"))
    return next((c for c in candidates if c.is_file()), None)


def _is_rhubarb_json(path) -> bool:
    """A JSON motion file is a Rhubarb track unless it declares a format (a trajectory's)."""
    text = read_text(path, "JSON file", 12.0)
    return "mouthCues" in text or '"format"' not in text


def speech_params(pairs, ranges: dict, what: str) -> dict:
    """``["k=v", ...]`` -> {k: float}, each k one of ``ranges`` and its value in range."""
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or key not in ranges:
            raise ParameterError(f"{what}: --param {pair!r}: expected K=V with K one of "
                                 f"{', '.join(ranges)}" + ("" if key in ranges else did_you_mean(key, ranges)))
        if key in out:  # a second value would silently win
            raise ParameterError(f"{what}: --param {pair!r}: expected {key} given once")
        try:
            number = float(value)
        except ValueError:
            number = float("nan")
        if ranges[key].problem(number):
            raise ParameterError(f"{what}: --param {key} = {value!r}: expected {ranges[key].expected()}")
        out[key] = number
    return out
