"""``animajaw simulate``: the written file lets anyone re-check the rest state by summing forces."""

from __future__ import annotations

import numpy as np
import pytest

from animajaw.cli import main


def _forces(data, x, frame=0):
    """Sum of the Hooke forces of every spring written in the file (eq. 3 and 4), per point,
    plus the bending and tissue terms' when the file has them (Laplacian, areas and targets)."""
    a, b = data["spring_a"], data["spring_b"]
    r, k = data["spring_rest_m"], data["spring_k_n_m"]
    d = x[a] - x[b]
    length = np.linalg.norm(d, axis=1)
    f = -(k * (length - r) / length)[:, None] * d
    out = np.zeros_like(x)
    np.add.at(out, a, f)
    np.add.at(out, b, -f)
    if float(data["bend_modulus_n_m"]) > 0 or float(data["tissue_stiffness_n_m3"]) > 0:
        import scipy.sparse as sp

        n = int(data["n_skin"])
        lap = sp.coo_matrix((data["bend_laplacian_val"], (data["bend_laplacian_row"], data["bend_laplacian_col"])),
                            shape=(n, n)).tocsr()
        d = x[:n] - x[n:]
        r = lap @ d - data["bend_target"][frame]
        area = data["bend_area_m2"]
        out[:n] -= float(data["bend_modulus_n_m"]) * (lap.T @ (r / area[:, None]))
        out[:n] -= float(data["tissue_stiffness_n_m3"]) * area[:, None] * (d - data["tissue_target"][frame])
    return out


@pytest.mark.parametrize("solver", ["newton", "rk4"])
def test_simulate_writes_a_rest_state_anyone_can_check(tmp_path, solver, capsys):
    out = tmp_path / "chew.npz"
    code = main(["simulate", "chewing", "--nodes", "700", "--frames", "5", "--solver", solver,
                 "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr()
    assert "5 frames" in printed.out and "folded" not in printed.err
    data = np.load(out)
    assert (data["diag_folded"] == 0).all()
    n = int(data["n_skin"])
    pos = data["positions_m"]
    assert pos.shape == (5, 2 * n, 3)
    assert data["kinematic"][n:].all() and not data["kinematic"][:n].all()
    free = ~data["kinematic"]
    tol = float(data["tol_n"])
    for i in range(5):
        f = _forces(data, pos[i], i)
        assert np.linalg.norm(f[free], axis=1).max() < tol
        assert data["diag_residual_n"][i] < tol
    # the jaw really moved the lower inner layer between the first and last frames
    moved = np.linalg.norm(pos[-1, n:] - pos[0, n:], axis=1)
    assert moved.max() > 1e-3
    assert data["bone_lower_teeth_points_m"].shape[0] == 5
    assert set(data["spring_kind_names"]) >= {"neighbour", "anchor", "neighbour_anchor"}


def test_simulate_with_bending_writes_what_the_check_needs(tmp_path, capsys):
    out = tmp_path / "bend.npz"
    code = main(["simulate", "chewing", "--nodes", "700", "--frames", "4", "--bend-modulus", "7e-4",
                 "--out", str(out)])
    assert code == 0
    data = np.load(out)
    pos, free, tol = data["positions_m"], ~data["kinematic"], float(data["tol_n"])
    assert float(data["bend_modulus_n_m"]) == 7e-4
    for i in range(4):
        assert np.linalg.norm(_forces(data, pos[i], i)[free], axis=1).max() < tol
    # the springs alone are not at rest there: the bending and the tissue forces are each part of
    # the balance
    assert float(data["tissue_stiffness_n_m3"]) > 0
    for term in ("bend_modulus_n_m", "tissue_stiffness_n_m3"):
        without = dict(data)
        without[term] = np.array(0.0)
        assert np.linalg.norm(_forces(without, pos[-1])[free], axis=1).max() > 10 * tol, term
    assert main(["simulate", "chewing", "--bend-modulus", "-1", "--out", str(tmp_path / "x.npz")]) == 2
    assert "--bend-modulus" in capsys.readouterr().err


def test_simulate_with_the_springs_alone_writes_no_other_term(tmp_path):
    """``--bend-modulus 0 --tissue-stiffness 0``: the paper's springs alone, and the file's
    springs balance every free node by themselves."""
    out = tmp_path / "springs.npz"
    assert main(["simulate", "chewing", "--nodes", "700", "--frames", "3", "--bend-modulus", "0",
                 "--tissue-stiffness", "0", "--out", str(out)]) == 0
    data = np.load(out)
    assert float(data["bend_modulus_n_m"]) == 0.0 and float(data["tissue_stiffness_n_m3"]) == 0.0
    assert "tissue_target" not in data.files
    free, tol = ~data["kinematic"], float(data["tol_n"])
    for i in range(3):
        assert np.linalg.norm(_forces(data, data["positions_m"][i], i)[free], axis=1).max() < tol


def test_simulate_rejects_an_unknown_trajectory(tmp_path, capsys):
    code = main(["simulate", "dancing", "--out", str(tmp_path / "x.npz")])
    assert code == 1
    err = capsys.readouterr().err
    assert "dancing" in err and err.count("\n") == 1


@pytest.mark.parametrize("bend, tissue", [("0", "0"), ("7e-4", None)])
def test_bench_skin_prints_every_solver_checked_against_the_reference(bend, tissue):
    """A small `animajaw bench skin` run: each solver's line has its figures, every solver agrees
    with the 1e-9 N reference within 0.1 mm ("ok"), and the ratios are printed (no timing
    assertions: the figures depend on the machine)."""
    import re
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "animajaw", "bench", "skin", "--face", "procedural",
                           "--sizes", "400", "--frames", "4",
                           "--solvers", "newton,live,rk4", "--explicit-frames", "1", "--cap-s", "20",
                           "--bend-modulus", bend] + (["--tissue-stiffness", tissue] if tissue else []),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    number = r"(\d+(?:\.\d+)?)"
    for solver in ("newton", "rk4"):
        m = re.search(rf"^  {solver}\s+frames\s+\d+\s+median\s+{number} ms\s+worst\s+{number} ms.*"
                      rf"max \|x - x_ref\| {number} mm\s+ok", out, re.M)
        assert m, (solver, out)
        assert float(m.group(3)) < 0.1
    assert re.search(r"^  live\s+frames.*fixed budget of 1 Newton steps, 20 CG iterations", out, re.M)
    assert re.search(rf"ratio rk4 / newton .* wall {number}x", out)
    assert re.search(r"live: jaw stopped at frame \d+; at rest", out)
    assert ("bending modulus" in out) == (bend != "0")
    assert ("no tissue term" in out) == (tissue == "0")


def test_simulate_runs_the_procedural_head_on_request(tmp_path, capsys):
    """``--face procedural`` is the procedural head at ``--nodes``; without --face the default
    (MakeHuman) head at the refinement level nearest --nodes."""
    from animajaw.cli import main

    out = tmp_path / "p.npz"
    assert main(["simulate", "chewing", "--face", "procedural", "--nodes", "900", "--frames", "2",
                 "--out", str(out)]) == 0
    with np.load(out) as z:
        n_procedural = z["positions_m"].shape[1] // 2
    assert abs(n_procedural - 900) < 100
    assert main(["simulate", "chewing", "--nodes", "5000", "--frames", "2", "--out", str(out)]) == 0
    from animajaw.skin.mesh_io import default_nodes

    with np.load(out) as z:
        assert z["positions_m"].shape[1] // 2 == default_nodes(5000) != n_procedural
