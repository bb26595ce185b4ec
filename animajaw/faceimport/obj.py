"""A Wavefront OBJ reader that keeps the groups (``g``): MakeHuman's helpers and joints are groups.

meshio reads OBJ files but merges the groups into one cell block, which loses what the converter
needs (which polygons are the body, the teeth, the eyes); the format is simple enough to read
here. Polygons keep their vertex count (the MakeHuman base mesh is quads).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from animajaw.errors import DataFileError


@dataclass(frozen=True)
class ObjMesh:
    """vertices (n, 3) as written in the file; groups: {name: (F, k) int polygons, 0-based}."""

    path: str
    vertices: np.ndarray
    groups: dict

    def group(self, name: str) -> np.ndarray:
        """The polygons of group ``name``; DataFileError naming the groups there are."""
        if name not in self.groups:
            near = sorted(self.groups)[:12]
            raise DataFileError(self.path, "group", name, f"a group of the OBJ file (it has {near}...)")
        return self.groups[name]

    def centre(self, name: str) -> np.ndarray:
        """Mean of the vertices of group ``name`` (a joint cube's centre)."""
        return self.vertices[np.unique(self.group(name))].mean(axis=0)


def read_obj(path) -> ObjMesh:
    """Read ``path``: vertices and polygons per group (faces before any ``g`` go to "default").

    DataFileError (one line: file, line number, what was expected) for an unreadable file, a
    malformed vertex or face line, an index out of range, or polygons of mixed sizes in a group.
    """
    path = Path(path)
    if not path.is_file():
        raise DataFileError(path, "file", str(path), "an existing OBJ file")
    vertices: list[list[float]] = []
    faces: dict[str, list[list[int]]] = {}
    current = "default"
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(path, "file", type(exc).__name__, "a readable text OBJ file") from exc
    for number, line in enumerate(text.splitlines(), start=1):
        head, _, rest = line.partition(" ")
        if head == "v":
            parts = rest.split()
            try:
                vertices.append([float(p) for p in parts[:3]])
            except ValueError:
                raise DataFileError(path, f"line {number}", line.strip(), "v X Y Z (numbers)") from None
            if len(parts) < 3:
                raise DataFileError(path, f"line {number}", line.strip(), "v X Y Z (three numbers)")
        elif head == "g":
            current = rest.strip() or "default"
        elif head == "f":
            try:
                poly = [int(token.split("/")[0]) for token in rest.split()]
            except ValueError:
                raise DataFileError(path, f"line {number}", line.strip(), "f I J K ... (vertex indices)") from None
            if len(poly) < 3:
                raise DataFileError(path, f"line {number}", line.strip(), "a face of 3 or more vertices")
            n = len(vertices)
            poly = [i - 1 if i > 0 else n + i for i in poly]  # OBJ: 1-based, negative = relative
            faces.setdefault(current, []).append(poly)
    if not vertices:
        raise DataFileError(path, "vertices", 0, "an OBJ file with vertices (v lines)")
    verts = np.asarray(vertices, dtype=float)
    if not np.isfinite(verts).all():
        raise DataFileError(path, "vertices", "NaN or infinite", "finite coordinates")
    groups = {}
    for name, polys in faces.items():
        sizes = {len(p) for p in polys}
        if len(sizes) != 1:
            raise DataFileError(path, f"group {name}", sorted(sizes), "polygons of one size in a group")
        arr = np.asarray(polys, dtype=np.int64)
        if arr.min() < 0 or arr.max() >= len(verts):
            raise DataFileError(path, f"group {name}", "vertex index out of range",
                                f"indices 1..{len(verts)}")
        groups[name] = arr
    return ObjMesh(str(path), verts, groups)
