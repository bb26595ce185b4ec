"""Importing third-party head meshes into animajaw's face format.

``makehuman`` converts the MakeHuman base mesh (hm08, CC0) into a head in the head frame with
its lip slit, regions, mouth cavity, teeth, tongue, eyes and jaw bones; ``obj`` reads Wavefront
OBJ files with their groups. The conversion itself (``makehuman.convert``) works on arrays; the
file reading and writing is at its edges (``obj.read_obj``, ``animajaw.skin.mesh_io.save_head``).
"""
