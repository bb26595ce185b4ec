"""Bake files: a ``BakedSkin`` in one ``.npz`` (numpy), the file-reading leaf of the bake.

Arrays: ``record`` (JSON text: the provenance and the bake's figures, see
``bake_record.PROVENANCE_KEYS``), ``order`` (n,), ``node_start`` and ``mode_start`` (P + 1,):
the patches, ``mean`` (3n,) and ``basis`` (the patches' components, flattened) float32,
``centre`` and ``half`` (6,) and ``exponents`` (T, 6) of the pose features, ``coef`` (T, K),
``rest_skin_m`` (n, 3), ``triangles`` (F, 3), ``sample_poses`` (N, 6): the poses the model was
fitted to, and for a model folded by the face's mirror symmetry ``mirror_partner`` (n,) and
``mirror_offset_m`` (n, 3) (see ``baked.BakedSkin`` and ``mirror.MirrorFold``; files without
them are unfolded models), and ``polish_nodes`` (k,) where the fit is polished.
Files are written whole to a temporary name and renamed (``outputs.atomic_output``): a crash
leaves the old file or none.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from animajaw.errors import DataFileError
from animajaw.outputs import atomic_output
from animajaw.skin.bake_record import check_provenance
from animajaw.skin.baked import BakedSkin, PoseFeatures
from animajaw.skin.mirror import MirrorFold

FORMAT = 1
ARRAYS = ("order", "node_start", "mode_start", "mean", "basis", "centre", "half", "exponents",
          "coef", "rest_skin_m", "triangles")


def save_bake(path, model: BakedSkin, sample_poses=None) -> Path:
    """Write ``model`` to ``path`` (atomically)."""
    path = Path(path)
    record = dict(model.record, format=FORMAT)
    arrays = {"record": np.array(json.dumps(record, sort_keys=True)), "order": model.order,
              "node_start": model.node_start, "mode_start": model.mode_start, "mean": model.mean,
              "basis": model.basis, "centre": model.features.centre,
              "half": model.features.half, "exponents": model.features.exponents,
              "coef": model.coef, "rest_skin_m": model.rest_skin_m,
              "triangles": model.triangles,
              "sample_poses": np.zeros((0, 6)) if sample_poses is None else np.asarray(sample_poses)}
    if model.fold is not None:
        arrays.update(mirror_partner=model.fold.partner, mirror_offset_m=model.fold.offset_m)
    if model.polish_nodes.size:
        arrays.update(polish_nodes=model.polish_nodes)
    with atomic_output(path) as tmp:
        np.savez(tmp, **arrays)
    return path


def read_record(path) -> dict:
    """The record (provenance and figures) of a bake file, without loading the model.
    DataFileError for a file that is not a bake."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            record = json.loads(str(data["record"]))
    except FileNotFoundError:
        raise DataFileError(path, "file", str(path), "an existing bake file (animajaw bake --out)")
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise DataFileError(path, "record", type(exc).__name__, "a bake file written by animajaw "
                            f"bake (.npz with a record): {exc}")
    if record.get("format") != FORMAT:
        raise DataFileError(path, "format", record.get("format"), f"{FORMAT}")
    return record


def load_bake(path, expect: dict | None = None) -> BakedSkin:
    """Read a bake file; with ``expect`` (a ``baked.provenance``) refuse one made for anything
    else (``BakeMismatch``, one line). DataFileError for a file that is not a bake."""
    path = Path(path)
    record = read_record(path)
    if expect is not None:
        check_provenance(record, expect, str(path))
    try:
        with np.load(path, allow_pickle=False) as data:
            a = {k: data[k] for k in ARRAYS}
            fold = (MirrorFold(data["mirror_partner"].astype(np.int64), data["mirror_offset_m"])
                    if "mirror_partner" in data.files else None)
            polish = data["polish_nodes"] if "polish_nodes" in data.files else ()
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise DataFileError(path, "arrays", type(exc).__name__, f"the arrays {ARRAYS}: {exc}")
    features = PoseFeatures(a["centre"], a["half"], a["exponents"])
    try:
        return BakedSkin(record, a["order"], a["node_start"], a["mode_start"], a["mean"],
                         a["basis"], features, a["coef"], a["rest_skin_m"], a["triangles"], fold,
                         polish)
    except ValueError as exc:  # arrays that do not fit together
        raise DataFileError(path, "arrays", str(exc), "arrays that fit together, as animajaw "
                            "bake writes them")
