"""The face and its two-layer spring-mass skin (Güdükbay 1997, sections 1, 3 and 4).

Pure numerics (numpy/scipy): no file, clock or drawing library here, except the leaf modules
``mesh_io`` (reads/writes meshes with meshio), ``results_io`` (writes simulations) and
``bench`` (the ``animajaw bench skin`` target).

Typical use (the renderer and the controller)::

    from animajaw.skin import Face, SkinModel, SkinSimulator
    face = Face.default(5000)                   # the MakeHuman head; or mesh_io.load_face("my_skin.ply")
    model = SkinModel(face, mode="chewing")     # "open": lips solved; "chewing": lips rigid
    sim = SkinSimulator(model, solver="newton", clock=time.perf_counter)  # or "live", "rk4"...
    frame = sim.step(pose)                      # JawPose -> SkinFrame
    skin_xyz = frame.positions_m[: face.n_nodes]  # (n, 3) skin; [n:] the inner layer
    face.triangles                              # (F, 3) skin triangles for drawing
    model.bone_positions(pose)                  # {"mandible": (k, 3), ...}; face.bones
    frame.diagnostics                           # iterations, residual_n, kinetic_j, ...

Modules: ``headgen`` (procedural head), ``bones`` (rigid parts), ``anatomy`` (teeth, gums,
bones, eyes), ``subdivide`` (Loop refinement), ``regions``, ``face``, ``params``,
``springs`` (the network), ``energy`` (energy, forces, sparse Hessian), ``model`` (modes and
kinematics), ``solver_newton`` (fast static solver), ``solvers_explicit`` (the paper's
integrators), ``simulator``, ``factor`` (sparse Cholesky), ``mesh_io``, ``results_io``,
``bench``.
"""

from importlib import import_module

#: the package's names and the modules they live in, imported on first use (``import
#: animajaw.skin.modes`` then costs no scipy: the command line's start-up)
_EXPORTS = {"Face": "face", "SkinModel": "model", "SkinParams": "params",
            "SkinSimulator": "simulator", "SkinFrame": "simulator",
            "FrameDiagnostics": "simulator"}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f"animajaw.skin.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'animajaw.skin' has no attribute {name!r}")
