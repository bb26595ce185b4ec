"""What a bake was made from, and the refusal to use it with anything else.

A bake records its provenance (``PROVENANCE_KEYS``): the face's source and hash (everything
the skin's physics reads from the face, and its ``SkinParams``), nodes, skin mode, lower-lip
mode, skin parameters, the pose envelope it covers and the package version. ``check_provenance``
refuses, in one line naming what differs, to use it with anything else.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict

import numpy as np

from animajaw import __version__
from animajaw.errors import AnimajawError

#: The provenance keys compared when a bake is used, in the order the refusal names them.
PROVENANCE_KEYS = ("face", "nodes", "mode", "lower_lip", "params", "model", "envelope", "version",
                   "face_hash")
#: The revision of the skin's energy (``skin.energy``): raised whenever the physics changes in a
#: way no parameter shows, so the bakes of the old physics are refused and the cache's names
#: change. 2: the tissue term (``SkinParams.tissue_stiffness_n_m3``).
SKIN_MODEL = 2
#: Face arrays are hashed after rounding to this (m; weights are dimensionless): the hash
#: names the face, not the last bits of the arithmetic that generated it.
HASH_QUANTUM = 1e-8


class BakeMismatch(AnimajawError, ValueError):
    """A bake used with a face, mode, parameters, envelope or version it was not made for."""


class BakeMissing(AnimajawError, LookupError):
    """The baked solver was asked for where there is no bake."""


def face_hash(face) -> str:
    """Hex digest of everything the skin's physics reads from ``face`` (geometry, regions,
    rim, inner layer, kinematic weights, lip pairs, pivot), its ``SkinParams`` and the skin
    model's revision (``SKIN_MODEL``)."""
    h = hashlib.sha256()
    for name in ("points_m", "anchors_m", "jaw_weight", "throat_skin_weight",
                 "throat_anchor_weight", "mouth_centre_m", "pivot_m"):
        q = np.round(np.asarray(getattr(face, name), dtype=float) / HASH_QUANTUM).astype(np.int64)
        h.update(name.encode())
        h.update(np.ascontiguousarray(q).tobytes())
    for name in ("triangles", "labels", "rim", "lip_pairs"):
        h.update(name.encode())
        h.update(np.ascontiguousarray(np.asarray(getattr(face, name), dtype=np.int64)).tobytes())
    h.update(json.dumps(asdict(face.params), sort_keys=True).encode())
    h.update(f"skin model {SKIN_MODEL}".encode())
    return h.hexdigest()


def provenance(model, envelope_record: dict) -> dict:
    """What a bake of ``model`` (a ``SkinModel``) over an envelope (``bake_samples.
    envelope_record``) is made from: the keys of ``PROVENANCE_KEYS``."""
    face = model.face
    return {"face": face.source, "face_hash": face_hash(face), "nodes": face.n_nodes,
            "mode": str(model.mode), "lower_lip": str(model.lower_lip),
            "params": asdict(face.params), "model": SKIN_MODEL, "envelope": envelope_record,
            "version": __version__}


def expected_provenance(model, envelope=None) -> dict:
    """The provenance a bake must have to be used with ``model`` over ``envelope`` (default:
    the human envelope, ``kinematics.envelope.PHYSIOLOGICAL``, limited to the mode's range)."""
    from animajaw.kinematics.envelope import PHYSIOLOGICAL
    from animajaw.skin.bake_samples import envelope_for_mode, envelope_record

    env = envelope_for_mode(PHYSIOLOGICAL if envelope is None else envelope, model.mode)
    return provenance(model, envelope_record(env))


def _short(value) -> str:
    if isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value):
        return repr(value[:12])  # a hash
    text = json.dumps(value) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def provenance_differences(recorded: dict, wanted: dict) -> list[str]:
    """What differs between a bake's record and what it is used with, one phrase each."""
    out = []
    for key in PROVENANCE_KEYS:
        a, b = recorded.get(key), wanted.get(key)
        if a == b or (key == "face_hash" and recorded.get("params") != wanted.get("params")):
            continue  # (the hash covers the parameters: named once, as parameters)
        if isinstance(a, dict) and isinstance(b, dict):  # its first differing entry
            sub = next(k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k))
            out.append(f"{key} {sub} {_short(a.get(sub))} (bake) against {_short(b.get(sub))} (here)")
        else:
            out.append(f"{key} {_short(a)} (bake) against {_short(b)} (here)")
    return out


def check_provenance(recorded: dict, wanted: dict, where: str = "bake") -> None:
    """BakeMismatch (one line, naming the first difference) unless the records agree."""
    diff = provenance_differences(recorded, wanted)
    if diff:
        more = f" (and {len(diff) - 1} more)" if len(diff) > 1 else ""
        raise BakeMismatch(f"{where}: made for another skin: {diff[0]}{more}; make a bake for "
                           f"this one with animajaw bake")
