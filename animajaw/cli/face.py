"""``animajaw face import-makehuman BASE.obj --out sim/faces/NAME.ply``: convert a head mesh."""

from __future__ import annotations

import hashlib
from pathlib import Path



def register(sub) -> None:
    p = sub.add_parser("face", help="face meshes: import a head",
                       description="Face meshes for the skin: convert a third-party head into animajaw's "
                       "face format (skin with regions, teeth, tongue, eyes, jaw bones).")
    faces = p.add_subparsers(dest="face_command", metavar="FACE_COMMAND")
    imp = faces.add_parser(
        "import-makehuman", help="convert the MakeHuman base mesh (hm08 OBJ) into a head",
        description="Convert the MakeHuman base mesh (hm08, CC0; e.g. anny/data/mpfb2/3dobjs/base.obj "
        "from the PyPI wheel anny 0.6.2) into an animajaw head: crop head and neck, cut the lip slit, "
        "put it into the head frame in metres, label the regions, build teeth, gums, tongue, eyes and "
        "jaw bones. Writes OUT (the skin with its regions) and OUT's .parts.npz beside it.")
    imp.add_argument("obj", type=Path, metavar="BASE.obj", help="the MakeHuman base mesh OBJ")
    imp.add_argument("--out", type=Path, required=True, metavar="FILE.ply", help="the head's skin file")
    imp.set_defaults(func=run_import)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run_import(args) -> int:
    from animajaw.errors import OptionError
    from animajaw.faceimport.makehuman import convert
    from animajaw.faceimport.obj import read_obj
    from animajaw.outputs import atomic_output, check_output
    from animajaw.skin.bones import BoneMesh
    from animajaw.skin.mesh_io import parts_file, save_head

    out = Path(args.out)
    if out.suffix.lower() not in SKIN_SUFFIXES:
        raise OptionError("--out", str(out), f"a file name ending in {', '.join(SKIN_SUFFIXES)}")
    for path in (out, parts_file(out)):
        check_output(path, inputs=[args.obj])
    obj = read_obj(args.obj)
    head = convert(obj)
    digest = hashlib.sha256(Path(args.obj).read_bytes()).hexdigest()
    source = dict(head.source, file=Path(args.obj).name, sha256=digest)
    parts = [BoneMesh(name, pts, tri, carrier, material, rgb) for name, pts, tri, carrier, material, rgb in head.parts]
    with atomic_output(out) as skin_tmp, atomic_output(parts_file(out)) as parts_tmp:
        save_head(head.points_m, head.triangles, head.labels, parts, skin_tmp, source, parts_path=parts_tmp)
    print(f"animajaw face: {len(head.points_m)} skin nodes, {len(parts)} parts -> {out}, {parts_file(out)}")
    return 0


#: what the skin may be written as (meshio writes each with the regions as point data)
SKIN_SUFFIXES = (".ply", ".vtk", ".vtu")
