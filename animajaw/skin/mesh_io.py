"""Loading a user's face mesh (OBJ, PLY, STL, VTK/VTU, anything meshio reads) with its regions.

This is the file-format leaf of ``animajaw.skin``: the only module there that reads files.

Regions come either from a point-data array of the mesh (``regions``, ``region`` or
``labels``: integer codes of ``regions.REGION_CODES``) or from a sidecar file:
- JSON: {"regions": [code or name per point]} or {"upper_lip": [point indices], ...};
- CSV/TXT: one code or name per line (optionally "index,region" with a header).

Every problem raises ``animajaw.errors.DataFileError`` with one line naming the file, the key,
the value and what was expected: non-manifold meshes, missing regions, a size that means the
wrong units (a face is 0.1-0.6 m across; 100x more means millimetres).
"""

from __future__ import annotations

import csv
import json
import warnings
from functools import lru_cache
from pathlib import Path

import meshio
import numpy as np

from animajaw.errors import DataFileError
from animajaw.skin import regions as R
from animajaw.skin.bones import BoneMesh
from animajaw.skin.face import Face, boundary_vertices
from animajaw.skin.params import SkinParams

REQUIRED_REGIONS = ("upper_face", "lower_face", "upper_lip", "lower_lip")
FACE_SIZE_M = (0.08, 0.8)  # plausible bounding-box diagonal of a face (and neck) in metres
_POINT_DATA_KEYS = ("regions", "region", "labels")


def read_surface(path) -> tuple[np.ndarray, np.ndarray, dict]:
    """(points (n, 3), triangles (F, 3), point_data) of a mesh file; quads are split in two."""
    path = Path(path)
    if not path.is_file():
        raise DataFileError(path, "file", str(path), "an existing mesh file")
    try:
        with warnings.catch_warnings():  # meshio's binary-STL size probe overflows harmlessly
            warnings.simplefilter("ignore", RuntimeWarning)
            mesh = meshio.read(path)
    except Exception as exc:  # meshio raises many types; one line with the reason
        raise DataFileError(path, "format", path.suffix, f"a mesh meshio can read ({exc})") from exc
    tris = []
    for block in mesh.cells:
        if block.type == "triangle":
            tris.append(block.data)
        elif block.type == "quad":
            q = block.data
            tris += [q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
    if not tris:
        types = sorted({b.type for b in mesh.cells})
        raise DataFileError(path, "cells", types, "triangles or quads (a surface mesh)")
    points = np.asarray(mesh.points, dtype=float)[:, :3]
    if points.shape[1] < 3:
        points = np.column_stack([points, np.zeros((len(points), 3 - points.shape[1]))])
    return points, np.concatenate(tris).astype(np.int64), dict(mesh.point_data)


def _merge_duplicates(points, triangles, point_data):
    """STL stores each triangle's corners separately: merge coincident points, numbered in
    order of first appearance (so a sidecar's indices follow the file's order)."""
    key = np.round(points / max(np.ptp(points), 1e-12), 9)
    uniq, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    if uniq.shape[0] == points.shape[0]:
        return points, triangles, point_data
    order = np.argsort(first)
    new_id = np.empty_like(order)
    new_id[order] = np.arange(order.size)
    keep = first[order]
    data = {k: np.asarray(v)[keep] for k, v in point_data.items()}
    return points[keep], new_id[inverse.reshape(-1)][triangles], data


def check_manifold(path, triangles: np.ndarray, n_points: int) -> None:
    """Raise DataFileError unless every edge is in one or two triangles and all points used."""
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    e.sort(axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    if np.any(count > 2):
        i = int(np.argmax(count))
        raise DataFileError(path, "triangles", f"edge {tuple(int(v) for v in uniq[i])} in "
                            f"{int(count[i])} triangles", "a manifold surface (each edge in 1 or 2 triangles)")
    degenerate = (triangles[:, 0] == triangles[:, 1]) | (triangles[:, 1] == triangles[:, 2]) | (
        triangles[:, 0] == triangles[:, 2])
    if np.any(degenerate):
        raise DataFileError(path, "triangles", f"triangle {int(np.argmax(degenerate))} repeats a "
                            "vertex", "three distinct vertices per triangle")
    used = np.zeros(n_points, dtype=bool)
    used[triangles.ravel()] = True
    if not used.all():
        raise DataFileError(path, "points", f"{int((~used).sum())} unused",
                            "every point in a triangle")


def check_units(path, points: np.ndarray) -> None:
    """A face is 0.08-0.8 m across; 1000x means millimetres, 100x centimetres."""
    diag = float(np.linalg.norm(np.ptp(points, axis=0)))
    lo, hi = FACE_SIZE_M
    if not lo <= diag <= hi:
        hint = ""
        for name, factor in (("millimetres", 1000.0), ("centimetres", 100.0), ("inches", 39.37)):
            if lo <= diag / factor <= hi:
                hint = f" (this looks like {name}: scale by {1 / factor:g})"
                break
        raise DataFileError(path, "size", f"{diag:.4g} across",
                            f"a face in metres, {lo}-{hi} m across{hint}")


def _codes(path, key, values) -> np.ndarray:
    from animajaw.checks import did_you_mean

    out = []
    for v in values:
        if isinstance(v, str) and not v.strip().lstrip("-").isdigit():
            name = v.strip().lower()
            if name not in R.REGION_CODES:
                raise DataFileError(path, key, v, f"a region name in {sorted(R.REGION_CODES)}"
                                    + did_you_mean(name, R.REGION_CODES))
            out.append(R.REGION_CODES[name])
        else:
            try:
                number = float(v)
            except (TypeError, ValueError):
                number = float("nan")
            if not np.isfinite(number) or number != int(number) or int(number) not in R.REGION_NAMES:
                raise DataFileError(path, key, v, f"a region code in {sorted(R.REGION_NAMES)} or a name")
            out.append(int(number))
    return np.asarray(out, dtype=np.int64)


def read_regions(path, n_points: int) -> np.ndarray:
    """Per-point region codes from a JSON or CSV/TXT sidecar file."""
    from animajaw.inputs import parse_json, read_text

    path = Path(path)
    if not path.is_file():
        raise DataFileError(path, "file", str(path), "an existing region file (JSON or CSV)")
    text = read_text(path, "region file (JSON or CSV)", 12.0)
    if path.suffix.lower() == ".json":
        doc = parse_json(path, text)
        if isinstance(doc, dict) and "regions" in doc:
            labels = _codes(path, "regions", doc["regions"])
        elif isinstance(doc, dict):
            labels = np.full(n_points, -1, dtype=np.int64)
            for name, idx in doc.items():
                code = _codes(path, "region name", [name])[0]
                try:
                    index = np.asarray(idx, dtype=np.int64).reshape(-1)
                except (TypeError, ValueError):
                    raise DataFileError(path, name, str(idx)[:40], "a list of point indices") from None
                if index.size and (index.min() < 0 or index.max() >= n_points):
                    raise DataFileError(path, name, int(index.max() if index.max() >= n_points else index.min()),
                                        f"point indices 0..{n_points - 1}")
                labels[index] = code
            if np.any(labels < 0):
                raise DataFileError(path, "regions", f"{int((labels < 0).sum())} points unlabelled",
                                    "every point in one region")
        else:
            raise DataFileError(path, "regions", type(doc).__name__, "an object")
    else:
        rows = [r for r in csv.reader(text.splitlines()) if r and r[0].strip()]
        if rows and not rows[0][-1].strip().lstrip("-").isdigit() and rows[0][-1].strip().lower() not in R.REGION_CODES:
            rows = rows[1:]  # header
        labels = _codes(path, "region", [r[-1] for r in rows])
    if labels.size != n_points:
        raise DataFileError(path, "regions", f"{labels.size} labels", f"one per point ({n_points})")
    return labels


#: the ``--face`` value that names the procedural head instead of a mesh file
PROCEDURAL = "procedural"


def choose_face(spec: str | None, n_nodes: int, params: SkinParams | None = None,
                regions_path=None) -> Face:
    """The face a command runs on: ``spec`` None (or "default") for the default head at
    ``n_nodes``, ``PROCEDURAL`` for the procedural head at ``n_nodes``, else a mesh file."""
    if spec is None or spec == "default":
        return Face.default(n_nodes, params=params)
    if spec == PROCEDURAL:
        return Face.procedural(n_nodes, params=params)
    return load_face(spec, regions_path, params=params)


def load_face(path, regions_path=None, params: SkinParams | None = None,
              n_nodes: int | None = None) -> Face:
    """A ``Face`` from a mesh file and its regions (point data or ``regions_path`` sidecar),
    with the rigid parts of a ``NAME.parts.npz`` beside it if there is one (a head written by
    ``save_head``); ``n_nodes`` refines the skin by Loop subdivision to the level whose node
    count is nearest it (None: as in the file)."""
    path = Path(path)
    points, tris, labels, parts, source = _read_face_arrays(path, regions_path)
    if n_nodes is not None:
        points, tris, labels = _refined(points, tris, labels, n_nodes)
    pivot = np.zeros(3)
    try:
        return Face.from_surface(points, tris, labels, params=params, source=str(path),
                                 bones=parts, pivot_m=pivot)
    except ValueError as exc:
        raise DataFileError(source, "regions", "mouth", str(exc)) from exc


def _refined(points, tris, labels, n_nodes: int):
    return _resolution(points, tris, labels, n_nodes)[1:]


def _resolution(points, tris, labels, n_nodes: int):
    """(nodes, points, triangles, labels) of the refinement whose node count is nearest
    ``n_nodes`` on a log scale, among the Loop levels and, between two of them, a level with the
    moving skin one level finer (``refine(moving=True)``): the first level at or above ``n_nodes``,
    the last below it and that one with its moving skin split, the only three that can be
    nearest."""
    from animajaw.skin.subdivide import level_counts, refine

    corners = _slit_corners(points, tris, labels)
    fixed = np.zeros(len(points), dtype=bool)
    fixed[corners] = True
    slit = boundary_vertices(tris, len(points)) & np.isin(labels, (R.UPPER_LIP, R.LOWER_LIP))
    counts = level_counts(len(points), len(R.edges_of(tris)), len(tris), n_nodes)
    below = max([0] + [lv for lv, v in enumerate(counts) if v <= n_nodes])
    options = [(below, False), (below, True)] + ([(below + 1, False)] if below + 1 < len(counts) else [])
    best, half = None, None
    for level, moving in options:
        if moving:  # its count is known only once made: kept, in case it is the one
            half = refine(points, tris, labels, level, fixed, pinned=slit, moving=True)[:3]
            count = len(half[0])
        else:
            count = counts[level]
        if best is None or abs(np.log(count / n_nodes)) < abs(np.log(best[0] / n_nodes)):
            best = (count, level, moving)
    count, level, moving = best
    if moving:
        return (count, *half)
    if level == 0:
        return count, points, tris, labels
    pts, tri, lab, _ = refine(points, tris, labels, level, fixed, pinned=slit)
    return len(pts), pts, tri, lab


def default_nodes(n_nodes: int) -> int:
    """The skin nodes ``default_face(n_nodes)`` has (its refinement's count): what a memory
    estimate should use."""
    return len(_default_refined(int(n_nodes))[0])


def _slit_corners(points, tris, labels) -> np.ndarray:
    """The slit's two corners: its boundary vertices where the upper and the lower lip meet
    (the lateral extremes of the lips' boundary vertices)."""
    on_b = boundary_vertices(tris, len(points))
    lips = np.flatnonzero(on_b & np.isin(labels, (R.UPPER_LIP, R.LOWER_LIP)))
    if lips.size == 0:
        return np.zeros(0, dtype=np.int64)
    x = points[lips, 0]
    return lips[[int(np.argmin(x)), int(np.argmax(x))]]


def _read_face_arrays(path: Path, regions_path=None):
    """(points, triangles, labels, parts, where the labels came from) of a face file."""
    points, tris, point_data = read_surface(path)
    points, tris, point_data = _merge_duplicates(points, tris, point_data)
    check_manifold(path, tris, len(points))
    check_units(path, points)
    if regions_path is not None:
        labels = read_regions(regions_path, len(points))
        source = Path(regions_path)
    else:
        key = next((k for k in _POINT_DATA_KEYS if k in point_data), None)
        if key is None:
            raise DataFileError(path, "point_data", sorted(point_data),
                                f"a region array named one of {_POINT_DATA_KEYS}, or a sidecar file")
        labels = _codes(path, key, np.asarray(point_data[key]).reshape(-1))
        source = path
    present = {R.REGION_NAMES[c] for c in np.unique(labels)}
    missing = [name for name in REQUIRED_REGIONS if name not in present]
    if missing:
        raise DataFileError(source, "regions", sorted(present), f"also {', '.join(missing)}")
    parts_path = parts_file(path)
    parts = read_parts(parts_path) if parts_path.is_file() else []
    return points, tris, labels, parts, source


def save_face(face: Face, path) -> Path:
    """Write the face's skin with its region codes as point data (any meshio format)."""
    path = Path(path)
    mesh = meshio.Mesh(face.points_m, [("triangle", face.triangles)],
                       point_data={"regions": face.labels.astype(np.int32)})
    meshio.write(path, mesh)
    return path


PARTS_FORMAT = 1
DEFAULT_HEAD = "makehuman.ply"


def parts_file(path) -> Path:
    """The rigid parts' file beside a face file: ``NAME.parts.npz`` for ``NAME.ply``."""
    path = Path(path)
    return path.with_name(path.stem + ".parts.npz")


def save_head(points_m, triangles, labels, parts, path, source: dict | None = None,
              parts_path=None) -> list[Path]:
    """Write a head: the skin with its region codes (``path``, any meshio format, e.g. PLY) and
    its rigid parts (``parts_path``, by default ``parts_file(path)``: each part's points,
    triangles, carrier, material and colours, and ``source`` as JSON). Returns the files
    written."""
    path = Path(path)
    mesh = meshio.Mesh(np.asarray(points_m, dtype=float), [("triangle", np.asarray(triangles, dtype=np.int32))],
                       point_data={"regions": np.asarray(labels).astype(np.int32)})
    meshio.write(path, mesh, binary=True) if path.suffix.lower() == ".ply" else meshio.write(path, mesh)
    arrays = {"format": np.array(PARTS_FORMAT), "names": np.array([p.name for p in parts]),
              "source": np.array(json.dumps(source or {}))}
    for i, p in enumerate(parts):
        arrays[f"points_{i}"] = np.asarray(p.points, dtype=np.float32)
        arrays[f"triangles_{i}"] = np.asarray(p.triangles, dtype=np.int32)
        arrays[f"carrier_{i}"] = np.array(p.carrier)
        arrays[f"material_{i}"] = np.array(p.material)
        if p.rgb is not None:
            arrays[f"rgb_{i}"] = np.asarray(p.rgb, dtype=np.uint8)
    out = parts_file(path) if parts_path is None else Path(parts_path)
    with open(out, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    return [path, out]


def read_parts(path) -> list[BoneMesh]:
    """The rigid parts written by ``save_head``; DataFileError (one line) when malformed."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            fmt = int(z["format"])
            if fmt != PARTS_FORMAT:
                raise DataFileError(path, "format", fmt, f"parts format {PARTS_FORMAT}")
            out = []
            for i, name in enumerate(z["names"]):
                rgb = z[f"rgb_{i}"] if f"rgb_{i}" in z.files else None
                out.append(BoneMesh(str(name), z[f"points_{i}"].astype(float),
                                    z[f"triangles_{i}"].astype(np.int64), str(z[f"carrier_{i}"]),
                                    str(z[f"material_{i}"]), rgb))
            return out
    except DataFileError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        raise DataFileError(path, "parts", type(exc).__name__, f"a head's parts file ({exc})") from exc


def read_source(path) -> dict:
    """The ``source`` note written with a head's parts ({} when there is none)."""
    p = parts_file(path)
    if not p.is_file():
        return {}
    with np.load(p, allow_pickle=False) as z:
        return json.loads(str(z["source"])) if "source" in z.files else {}


@lru_cache(maxsize=4)
def _default_arrays():
    from animajaw.resources import data_dir

    path = data_dir("sim") / "faces" / DEFAULT_HEAD
    return path, _read_face_arrays(path)


@lru_cache(maxsize=8)
def _default_refined(n_nodes: int):
    path, (points, tris, labels, parts, _) = _default_arrays()
    return _refined(points, tris, labels, n_nodes)


def default_face(n_nodes: int = 5000, params: SkinParams | None = None) -> Face:
    """The shipped default head (MakeHuman's, ``sim/faces/makehuman.ply`` with its parts),
    refined to the Loop level whose node count is nearest ``n_nodes``."""
    path, (_, _, _, parts, _) = _default_arrays()
    points, tris, labels = _default_refined(int(n_nodes))
    return Face.from_surface(points, tris, labels, params=params, bones=parts,
                             source=f"MakeHuman head ({path.name}), {len(points)} nodes")
