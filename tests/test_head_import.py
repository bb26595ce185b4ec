"""The MakeHuman head importer (``animajaw face import-makehuman``) on a small synthetic OBJ of the
base mesh's structure (tests/synthetic_makehuman.py), and the head shipped in sim/faces."""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest

from animajaw.cli import main
from animajaw.errors import DataFileError
from animajaw.faceimport.makehuman import DECIMETRE_M, convert
from animajaw.faceimport.obj import read_obj
from animajaw.resources import data_dir
from animajaw.skin import regions as R
from animajaw.skin.face import Face, boundary_vertices
from animajaw.skin.mesh_io import load_face, parts_file, read_source

sys.path.insert(0, str(Path(__file__).parent))
from synthetic_makehuman import make_obj  # noqa: E402


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp("mh") / "base.obj"
    make_obj(path)
    return path


@pytest.fixture(scope="module")
def imported(synthetic, tmp_path_factory):
    out = tmp_path_factory.mktemp("faces") / "synth.ply"
    assert main(["face", "import-makehuman", str(synthetic), "--out", str(out)]) == 0
    return out


def test_the_converter_writes_a_head_with_every_region_and_part(imported, synthetic):
    face = load_face(imported)
    present = {R.REGION_NAMES[c] for c in np.unique(face.labels)}
    assert present == set(R.REGION_CODES)
    parts = {p.name: p for p in face.bones}
    carriers = {name: p.carrier for name, p in parts.items()}
    assert carriers == {"upper_teeth": "skull", "upper_gum": "skull", "lower_teeth": "jaw", "lower_gum": "jaw",
                        "maxilla": "skull", "mandible": "jaw", "tongue": "jaw", "l_eye": "skull",
                        "r_eye": "skull", "palate": "skull", "mouth_floor": "jaw"}
    assert parts["l_eye"].rgb is not None and parts["l_eye"].rgb.shape == (len(parts["l_eye"].points), 3)
    src = read_source(imported)
    assert src["licence"] == "CC0 1.0" and src["sha256"] == hashlib.sha256(synthetic.read_bytes()).hexdigest()
    assert parts_file(imported).is_file()


def test_the_head_is_in_the_head_frame_in_metres(imported, synthetic):
    """The jaw bone's head (joint-mouth) is the origin's height and depth; decimetres became
    metres; the condyles' spread comes from the skull's width there."""
    obj = read_obj(synthetic)
    jaw_head = obj.centre("joint-mouth")
    face = load_face(imported)
    # the eye joint, moved into the head frame, is where the left eye part is centred
    eye = (obj.centre("joint-l-eye") - np.array([0.0, jaw_head[1], jaw_head[2]])) * DECIMETRE_M
    centre = next(p for p in face.bones if p.name == "l_eye").points.mean(axis=0)
    assert np.linalg.norm(centre - eye) < 0.01
    head = convert(obj)
    skull_half = np.abs(head.points_m[(np.abs(head.points_m[:, 1]) < 0.006) & (np.abs(head.points_m[:, 2]) < 0.015), 0]).max()
    assert head.landmarks.condyle_x_m == pytest.approx(skull_half - 0.025)
    assert 0.1 < np.ptp(face.points_m[:, 1]) < 0.4  # a head and neck in metres


def test_the_lips_are_cut_along_their_contact_and_the_pouch_comes_off(imported, synthetic):
    """One slit whose halves meet at the two corners, lying where the synthetic lips touch
    (1.6 mm apart at the midline, brought to 0.2 mm); the rest of the boundary is the cut at
    the neck; none of the pouch behind the lips is left in the skin."""
    face = load_face(imported)
    on_b = boundary_vertices(face.triangles, face.n_nodes)
    lips = on_b & np.isin(face.labels, (R.UPPER_LIP, R.LOWER_LIP))
    slit = face.points_m[lips]
    assert np.ptp(slit[:, 1]) < 0.15 * np.ptp(slit[:, 0])  # a slit: long and thin
    assert 0.04 < np.ptp(slit[:, 0]) < 0.06  # corner to corner
    neck = on_b & ~lips
    assert face.points_m[neck, 1].max() < -0.1  # the rest of the boundary is low on the neck
    # the pouch reached 7 cm behind the lips: nothing of it is left
    mouth = ((np.abs(face.points_m[:, 0]) < 0.015) & (np.abs(face.points_m[:, 1] - slit[:, 1].mean()) < 0.015)
             & (face.points_m[:, 2] > 0))  # the face's side of the head
    assert face.points_m[mouth, 2].min() > slit[:, 2].min() - 0.005
    pairs = face.lip_pairs
    assert np.all(face.labels[pairs[:, 0]] == R.UPPER_LIP) and np.all(face.labels[pairs[:, 1]] == R.LOWER_LIP)


def test_a_body_without_a_mouth_or_a_group_is_refused_in_one_line(synthetic, tmp_path):
    text = synthetic.read_text().splitlines()
    no_tongue = [line for line in text if not line.startswith("g helper-tongue")]
    bad = tmp_path / "no_tongue.obj"
    bad.write_text("\n".join(no_tongue) + "\n")
    with pytest.raises(DataFileError, match="helper-tongue"):
        convert(read_obj(bad))
    # a closed grid with no pouch: the lips do not meet along an edge loop
    flat = tmp_path / "flat.obj"
    lines = ["v 0 6.6 1.5", "v 0.1 6.6 1.5", "v 0.1 6.7 1.5", "v 0 6.7 1.5", "g body", "f 1 2 3 4"]
    flat.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFileError) as err:
        convert(read_obj(flat))
    assert "\n" not in str(err.value)


def test_import_refuses_to_write_over_its_input(synthetic, capsys):
    assert main(["face", "import-makehuman", str(synthetic), "--out", str(synthetic)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]


def test_the_shipped_head_notes_its_source_and_licence():
    path = data_dir("sim") / "faces" / "makehuman.ply"
    src = read_source(path)
    assert src["mesh"] == "MakeHuman base mesh hm08" and src["licence"] == "CC0 1.0"
    assert src["file"] == "base.obj" and len(src["sha256"]) == 64
    note = (data_dir("sim") / "faces" / "README.md").read_text()
    assert "CC0" in note and "anny" in note


def test_the_default_face_is_the_makehuman_head_at_every_resolution():
    """Its Loop levels (3,838, 15,278 and 60,964 nodes) are refinements of the same head: the
    coarse vertices keep their index and stay within a millimetre or so of where they were, and
    every region and part is there at each level and at the half levels between them (5k and
    20k nodes; tests/test_subdivide.py checks those against the level below)."""
    coarse, fine, finest = Face.default(3000), Face.default(15000), Face.default(50000)
    assert coarse.n_nodes < fine.n_nodes < finest.n_nodes
    assert abs(np.log(finest.n_nodes / 50000)) < abs(np.log(fine.n_nodes / 50000))
    n = coarse.n_nodes
    moved = np.linalg.norm(fine.points_m[:n] - coarse.points_m, axis=1)
    assert np.median(moved) < 5e-4 and np.percentile(moved, 99) < 3e-3 and moved.max() < 6e-3
    assert np.all(fine.labels[:n] == coarse.labels)
    half, half_fine = Face.default(5000), Face.default(20000)
    assert coarse.n_nodes < half.n_nodes < fine.n_nodes < half_fine.n_nodes < finest.n_nodes
    assert half_fine.n_nodes >= 20000
    for face in (coarse, half, fine, half_fine, finest):
        assert {R.REGION_NAMES[c] for c in np.unique(face.labels)} == set(R.REGION_CODES)
        assert {p.name for p in face.bones} >= {"upper_teeth", "lower_teeth", "tongue", "l_eye", "r_eye", "mandible"}
    assert "MakeHuman" in coarse.source


def test_the_procedural_head_is_still_there():
    face = Face.procedural(2000)
    assert abs(face.n_nodes - 2000) < 300 and "procedural" in face.source
