"""File formats for trajectories (CSV, JSON). Every bad input raises
:class:`animajaw.errors.DataFileError` naming the file, the key, the value and what was
expected; keyframe files, scenes, WAV and Rhubarb tracks are read by
:mod:`animajaw.motions.motionfiles`.

Trajectory CSV: optional ``# meta: {json}`` first line, a header
``t_s,hinge_rad,tx_m,ty_m,tz_m,throat_up_m,throat_forward_m``, one row per sample with floats
written by ``repr`` (shortest round-trip form), so save -> load is exact.
Trajectory JSON: {"format": "animajaw-trajectory", "version": 1, "meta": {...}, "t_s": [...],
"hinge_rad": [...], "translation_m": [[x, y, z], ...], "throat_m": [[up, fwd], ...]}.

Checked on reading: times finite, from 0 to :data:`~animajaw.checks.MAX_DURATION_S` and
strictly increasing, at most :data:`~animajaw.checks.MAX_SAMPLES` samples; the hinge within
half a turn, translations and throat within 100 mm (:data:`POSE_RANGES`); the meta's keys
(:data:`META_KEYS`) and the JSON's keys and version.
"""

from __future__ import annotations

import array
import csv
import json
import math
from pathlib import Path

import numpy as np

from animajaw.checks import (DURATION_S, MAX_HINGE_RAD, MAX_SAMPLES, MAX_TRANSLATION_M, RATE_HZ,
                             Range, check_keys, check_version)
from animajaw.errors import DataFileError
from animajaw.inputs import PARSED_BYTES_PER_BYTE, check_input, parse_json, read_text
from animajaw.kinematics.pose import CHANNELS
from animajaw.motions.audiosync import AudioTrack
from animajaw.motions.trajectory import Trajectory
from animajaw.outputs import atomic_output

CSV_HEADER = ("t_s", *(c.column for c in CHANNELS))
JSON_FORMAT = "animajaw-trajectory"
JSON_VERSIONS = (1,)
JSON_KEYS = ("format", "version", "meta", "t_s", "hinge_rad", "translation_m", "throat_m")
#: What a trajectory's meta may hold (what the motions write): anything else is a typo.
META_KEYS = ("motion", "name", "kind", "description", "params", "parts", "rate_hz", "cycles",
             "excursion_scale", "phases", "keys", "cues", "blend_in_s", "audio")
_HINGE = Range(-MAX_HINGE_RAD, MAX_HINGE_RAD, "rad")
_SHIFT = Range(-MAX_TRANSLATION_M, MAX_TRANSLATION_M, "m")
#: The range of each column after t_s.
POSE_RANGES = dict(zip(CSV_HEADER[1:], (_HINGE,) + (_SHIFT,) * 5))


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


# ---- writing --------------------------------------------------------------------------------
def save_trajectory(traj: Trajectory, path, key: str = "--out") -> Path:
    """Write CSV or JSON by the file's extension (.csv / .json), whole or not at all."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".json"):
        raise DataFileError(path, "extension", path.suffix, ".csv or .json")
    meta = _audio_relative_to(path.parent, traj.meta)
    with atomic_output(path, key=key) as tmp:
        if suffix == ".csv":
            with open(tmp, "w", newline="") as fh:
                fh.write("# meta: " + json.dumps(_jsonable(meta)) + "\n")
                w = csv.writer(fh)
                w.writerow(CSV_HEADER)
                for row in traj.as_matrix():
                    w.writerow([repr(float(v)) for v in row])
        else:
            doc = {"format": JSON_FORMAT, "version": 1, "meta": _jsonable(meta),
                   "t_s": traj.t_s.tolist(), "hinge_rad": traj.hinge_rad.tolist(),
                   "translation_m": traj.translation_m.tolist(), "throat_m": traj.throat_m.tolist()}
            tmp.write_text(json.dumps(doc))
    return path


# ---- checks shared by both formats ----------------------------------------------------------
def check_times(path, key, t) -> None:
    """Finite, within 0..MAX_DURATION_S, strictly increasing."""
    bad = np.flatnonzero(~np.isfinite(t) | (t < 0) | (t > DURATION_S.hi))
    if bad.size:
        i = int(bad[0])
        raise DataFileError(path, f"{key}[{i}]", float(t[i]), f"a time in seconds, "
                            f"{DURATION_S.expected()}")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise DataFileError(path, f"{key}[{i}]", float(t[i]), f"a time > {float(t[i - 1])!r} "
                            "(strictly increasing)")


def check_values(path, key, column: str, values: np.ndarray) -> None:
    """Every value of a pose column finite and within :data:`POSE_RANGES`."""
    rng = POSE_RANGES[column]
    bad = np.flatnonzero(~np.isfinite(values) | (values < rng.lo) | (values > rng.hi))
    if bad.size:
        i = int(bad[0])
        raise DataFileError(path, f"{key}[{i}]", float(values[i]), rng.expected())


def check_meta(path, meta) -> dict:
    """The meta table: an object with known keys; rate_hz and blend_in_s numbers in range."""
    if not isinstance(meta, dict):
        raise DataFileError(path, "meta", meta, "an object")
    check_keys(path, meta, META_KEYS, "meta.")
    if "rate_hz" in meta and RATE_HZ.problem(meta["rate_hz"]):
        raise DataFileError(path, "meta.rate_hz", meta["rate_hz"], RATE_HZ.expected())
    if "blend_in_s" in meta and DURATION_S.problem(meta["blend_in_s"]):
        raise DataFileError(path, "meta.blend_in_s", meta["blend_in_s"], DURATION_S.expected())
    if "audio" in meta:
        try:
            AudioTrack.from_json(meta["audio"])
        except ValueError as exc:
            raise DataFileError(path, "meta.audio", meta["audio"], str(exc)) from None
    parts = meta.get("parts", [])
    if not isinstance(parts, list) or not all(
            isinstance(p, list) and len(p) in (3, 4) and isinstance(p[0], str)
            and all(DURATION_S.contains(v) for v in p[1:3]) for p in parts):
        raise DataFileError(path, "meta.parts", parts, "a list of [name, start_s, end_s(, kind)]")
    return meta


# ---- reading --------------------------------------------------------------------------------
def load_trajectory(path) -> Trajectory:
    """Read a trajectory CSV or JSON (by extension); a voice's WAV named relative to the file
    is found beside it (``meta.audio.file`` becomes that path). Raises DataFileError."""
    path = check_input(path, "trajectory file")
    if path.suffix.lower() == ".csv":
        traj = _load_csv(path)
    elif path.suffix.lower() == ".json":
        traj = _load_json(path)
    else:
        raise DataFileError(path, "extension", path.suffix, ".csv or .json")
    audio = traj.meta.get("audio")
    if audio is not None and not Path(audio["file"]).is_absolute():
        traj.meta["audio"] = {**audio, "file": str(path.parent / audio["file"])}
    return traj


def _audio_relative_to(folder: Path, meta: dict) -> dict:
    """``meta`` with its voice's WAV (``audio.file``) named relative to ``folder``, where the
    trajectory is written, when the WAV is in it or below it: the show's folder can then be
    moved or copied whole. A WAV elsewhere keeps its absolute path (the trajectory alone can
    then be moved)."""
    audio = (meta or {}).get("audio")
    if audio is None:
        return meta
    wav, here = Path(audio["file"]).resolve(), folder.resolve()
    if not wav.is_relative_to(here):
        return {**meta, "audio": {**audio, "file": str(wav)}}
    return {**meta, "audio": {**audio, "file": wav.relative_to(here).as_posix()}}


def _load_csv(path: Path) -> Trajectory:
    text = read_text(path, "trajectory CSV file", 2.0)
    lines = text.splitlines()
    meta = {}
    if lines and lines[0].startswith("# meta:"):
        meta = check_meta(path, parse_json(path, lines[0][len("# meta:"):], "meta"))
        lines = lines[1:]
    del text
    reader = csv.reader(lines)
    header = next(reader, None)
    if header is None or tuple(h.strip() for h in header) != CSV_HEADER:
        raise DataFileError(path, "header", header, ",".join(CSV_HEADER))
    values = array.array("d")
    n_rows = 0
    for n, row in enumerate(reader, start=1):
        if not row:
            continue
        if len(row) != len(CSV_HEADER):
            raise DataFileError(path, f"row {n}", row, f"{len(CSV_HEADER)} columns")
        n_rows += 1
        if n_rows > MAX_SAMPLES:
            raise DataFileError(path, "rows", f"more than {MAX_SAMPLES}", f"at most {MAX_SAMPLES} samples")
        for name, cell in zip(CSV_HEADER, row):
            try:
                v = float(cell)
            except ValueError:
                raise DataFileError(path, f"row {n}.{name}", cell, "a number") from None
            if not math.isfinite(v):
                raise DataFileError(path, f"row {n}.{name}", cell, "a finite number")
            values.append(v)
    if not n_rows:
        raise DataFileError(path, "rows", 0, "at least one sample")
    m = np.frombuffer(values, dtype=float).reshape(-1, len(CSV_HEADER))
    check_times(path, "t_s", m[:, 0])
    for k, name in enumerate(CSV_HEADER[1:], start=1):
        check_values(path, name, name, m[:, k])
    return Trajectory.from_values(m[:, 0].copy(), m[:, 1:], meta)


def _array(path, doc, key, shape_tail):
    if key not in doc:
        raise DataFileError(path, key, None, "present")
    try:
        a = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError):
        raise DataFileError(path, key, str(doc[key])[:40], "an array of numbers") from None
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        raise DataFileError(path, key, f"shape {a.shape}", f"shape (N{''.join(f', {s}' for s in shape_tail)})")
    if not np.all(np.isfinite(a)):
        raise DataFileError(path, key, "NaN/inf", "finite numbers")
    if len(a) > MAX_SAMPLES:
        raise DataFileError(path, key, f"{len(a)} samples", f"at most {MAX_SAMPLES}")
    return a


def _load_json(path: Path) -> Trajectory:
    doc = parse_json(path, read_text(path, "trajectory JSON file", PARSED_BYTES_PER_BYTE))
    if not isinstance(doc, dict) or doc.get("format") != JSON_FORMAT:
        raise DataFileError(path, "format", doc.get("format") if isinstance(doc, dict) else doc,
                            repr(JSON_FORMAT))
    check_keys(path, doc, JSON_KEYS)
    check_version(path, doc.get("version"), JSON_VERSIONS)
    meta = check_meta(path, doc.get("meta") or {})
    t = _array(path, doc, "t_s", ())
    h = _array(path, doc, "hinge_rad", ())
    tr = _array(path, doc, "translation_m", (3,))
    th = _array(path, doc, "throat_m", (2,))
    if not (len(t) == len(h) == len(tr) == len(th)) or len(t) == 0:
        raise DataFileError(path, "t_s", len(t), f"one time per sample (hinge {len(h)}, "
                            f"translation {len(tr)}, throat {len(th)}), at least one")
    check_times(path, "t_s", t)
    check_values(path, "hinge_rad", "hinge_rad", h)
    for k, name in enumerate(("tx_m", "ty_m", "tz_m")):
        check_values(path, f"translation_m[:, {k}]", name, tr[:, k])
    for k, name in enumerate(("throat_up_m", "throat_forward_m")):
        check_values(path, f"throat_m[:, {k}]", name, th[:, k])
    return Trajectory(t, h, tr, th, dict(meta))
