"""Writing a simulation: every node's positions at every frame, the diagnostics and the spring
network, in one ``.npz`` (numpy) and optionally a ``.vtu`` series with a ``.pvd`` index
(pyvista/ParaView). The file-writing leaf of ``animajaw.skin``.

Arrays of the .npz (n skin nodes, F frames, m springs; points are skin nodes then anchors):
  positions_m (F, 2n, 3)  every point at every frame, metres
  t_s, hinge_rad (F,), translation_m (F, 3), throat_m (F, 2): the poses
  n_skin ()               n; anchor of skin node i is point n + i
  kinematic (2n,)         True where the point is moved kinematically (anchors always)
  triangles (T, 3)        skin surface; labels (n,) region codes; region_names (6,)
  spring_a, spring_b (m,) point indices of both ends; spring_rest_m, spring_k_n_m (m,)
  spring_kind (m,)        index into spring_kind_names
  diag_<name> (F,)        iterations, inner, residual_n, kinetic_j, energy_j, max_stretch,
                          lip_gap_m, wall_s, converged, folded (triangles turned over)
  bone_<name>_points_m (F, k, 3), bone_<name>_triangles (T, 3)
  solver, mode, tol_n, description (strings / scalars)
  bend_modulus_n_m ()     the bending modulus D; tissue_stiffness_n_m3 () the tissue's kt (both 0:
                          springs alone); when either is not, also
  bend_laplacian_row/_col/_val, bend_area_m2 (n,), bend_target (F, n, 3), tissue_target
                          (F, n, 3): the cotangent Laplacian L, the vertex areas A and, per
                          frame, t = A R lap(d_rest) and s = R d_rest
Re-check a frame: f = sum over springs of -k (|l| - r) l / |l| at a (and minus at b), with
l = x_a - x_b; then f_skin -= D L^T ((L d - t) / A) + kt A (d - s), d = skin - own anchor
(rows of skin nodes); the max over free points should be below tol_n.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np

from animajaw.skin import regions as R
from animajaw.skin.simulator import FrameDiagnostics
from animajaw.skin.springs import KIND_NAMES


def save_npz(path, model, frames, t_s, solver: str, tol_n: float) -> Path:
    """Write ``frames`` (list of SkinFrame) of ``model`` to ``path`` (.npz)."""
    path = Path(path)
    net = model.network
    n = model.n_skin
    kinematic = np.concatenate([model.kinematic, np.ones(n, dtype=bool)])
    poses = [fr.pose for fr in frames]
    arrays = {
        "positions_m": np.stack([fr.positions_m for fr in frames]),
        "t_s": np.asarray(t_s, dtype=float)[: len(frames)],
        "hinge_rad": np.array([p.hinge_rad for p in poses]),
        "translation_m": np.array([p.translation_m for p in poses]).reshape(-1, 3),
        "throat_m": np.array([p.throat_m for p in poses]).reshape(-1, 2),
        "n_skin": np.array(n), "kinematic": kinematic,
        "triangles": model.face.triangles, "labels": model.face.labels,
        "region_names": np.array([R.REGION_NAMES[i] for i in range(len(R.REGION_NAMES))]),
        "spring_a": net.a, "spring_b": net.b, "spring_rest_m": net.rest_m,
        "spring_k_n_m": net.k_n_m, "spring_kind": net.kind,
        "spring_kind_names": np.array(KIND_NAMES),
        "solver": np.array(solver), "mode": np.array(model.mode), "tol_n": np.array(tol_n),
        "description": np.array(__doc__),
    }
    bend = model.system.coupling
    arrays["bend_modulus_n_m"] = np.array(bend.modulus if bend is not None else 0.0)
    arrays["tissue_stiffness_n_m3"] = np.array(bend.tissue if bend is not None else 0.0)
    if bend is not None:
        lap = bend.lap.tocoo()
        targets = np.stack([_bend_target(model, fr) for fr in frames])  # (F, 2n, 3)
        n = model.n_skin
        arrays.update(bend_laplacian_row=lap.row, bend_laplacian_col=lap.col, bend_laplacian_val=lap.data,
                      bend_area_m2=bend.area, bend_target=targets[:, :n], tissue_target=targets[:, n:])
    for f in fields(FrameDiagnostics):
        arrays[f"diag_{f.name}"] = np.array([getattr(fr.diagnostics, f.name) for fr in frames])
    for bone in model.face.bones:
        arrays[f"bone_{bone.name}_points_m"] = np.stack(
            [model.bone_positions(p)[bone.name] for p in poses])
        arrays[f"bone_{bone.name}_triangles"] = bone.triangles
    np.savez_compressed(path, **arrays)
    return path


def _bend_target(model, frame) -> np.ndarray:
    """The bending and tissue targets (2n, 3) the solver used at ``frame``: the model primes them
    with the rotations its pose gives (``SkinModel.kinematic_positions``)."""
    anchors = model.kinematic_positions(frame.pose)[model.n_skin:]
    return model.system.coupling.targets(anchors)


def save_vtu_series(folder, model, frames, t_s) -> Path:
    """One .vtu of the skin per frame and a .pvd index (pyvista.read reads either)."""
    import meshio  # only when asked for

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    n = model.n_skin
    entries = []
    for i, fr in enumerate(frames):
        name = f"skin_{i:05d}.vtu"
        mesh = meshio.Mesh(fr.positions_m[:n], [("triangle", model.face.triangles)],
                           point_data={"regions": model.face.labels.astype(np.int32),
                                       "anchor_m": fr.positions_m[n:]})
        meshio.write(folder / name, mesh)
        entries.append(f'    <DataSet timestep="{float(t_s[i]):.6f}" file="{name}"/>')
    pvd = folder / "skin.pvd"
    pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                   "  <Collection>\n" + "\n".join(entries) + "\n  </Collection>\n</VTKFile>\n")
    return pvd
