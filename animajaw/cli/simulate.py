"""``animajaw simulate TRAJECTORY``: run the two-layer skin through a trajectory, write a file.

The .npz holds every node's positions (skin and inner layer) at every frame, the per-frame
diagnostics and the spring network (see ``animajaw.skin.results_io``).
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

from animajaw.checks import FPS, SKIN_NODES, Range
from animajaw.cli.args import choice_of, integer, limits, number, plain
from animajaw.errors import DataFileError
from animajaw.skin.modes import SkinMode

#: Rest tolerances the solvers can meet (the bench's reference uses 1e-9 N); at most a million
#: frames.
TOL_N = Range(1e-9, 1.0, "N")
FRAMES = Range(1, 1_000_000, integer=True)
MOTIONS = ("chewing", "swallowing")


def register(sub) -> None:
    from animajaw.skin.limits import BEND_MODULUS, TISSUE_STIFFNESS
    from animajaw.skin.simulator import SOLVERS

    p = sub.add_parser("simulate", help="simulate the skin over a trajectory and write an .npz",
                       description=plain(__doc__))
    p.add_argument("trajectory", help="trajectory file (CSV/JSON), keyframe or scene file (TOML), "
                   "WAV or Rhubarb file, or a motion name: chewing, swallowing")
    p.add_argument("--solver", type=choice_of(SOLVERS, "a solver"), default="newton",
                   help="newton (default), " + ", ".join(SOLVERS[1:]) + " (baked: read off a bake, "
                   "--bake or the cache's for this face and mode; poses outside it by newton)")
    p.add_argument("--bake", type=Path, metavar="FILE",
                   help="the bake file (animajaw bake) for --solver baked")
    p.add_argument("--nodes", type=integer(SKIN_NODES), default=5000,
                   help=f"skin nodes of the default head (default 5000, {SKIN_NODES.expected()})")
    p.add_argument("--face", help="your face mesh (OBJ/PLY/STL/VTK) instead of the default head "
                   "(MakeHuman's), or 'procedural' for the procedural head at --nodes")
    p.add_argument("--regions", help="sidecar region file for --face (JSON or CSV)")
    p.add_argument("--mode", choices=("auto", *SkinMode), default="auto",
                   help="chewing: lips rigid (kinematic); auto: chewing for chewing motions")
    p.add_argument("--bend-modulus", type=number(BEND_MODULUS), default=None, metavar="N_M",
                   help="skin bending modulus D in N m (default: SkinParams', 7e-4, skin about 2 mm "
                   "thick; it keeps faces finer than 5,000 nodes from folding at wide opening); 0 "
                   f"for none; {limits(BEND_MODULUS)}")
    p.add_argument("--tissue-stiffness", type=number(TISSUE_STIFFNESS), default=None, metavar="N_M3",
                   help="the tissue's stiffness per area holding the skin over its inner layer, N/m^3 "
                   "(default: SkinParams', 1e6; it keeps faces finer than 15,000 nodes from slipping "
                   "through their inner layer); 0 for none, and with --bend-modulus 0 the paper's "
                   f"springs alone; {limits(TISSUE_STIFFNESS)}")
    p.add_argument("--tol", type=number(TOL_N), default=1e-5,
                   help=f"rest tolerance, max residual in N (default 1e-5, {TOL_N.expected()})")
    p.add_argument("--rate", type=number(FPS), default=30.0,
                   help=f"frames per second (default 30, {limits(FPS)})")
    p.add_argument("--frames", type=integer(FRAMES), help="only the first N frames")
    p.add_argument("--vtu-dir", help="also write a .vtu per frame and a .pvd index here")
    p.add_argument("--out", required=True, help="output .npz")
    p.set_defaults(func=run)


def _trajectory(spec: str, rate_hz: float):
    """A trajectory: from a file (anything a MOTION argument can be) or one of MOTIONS."""
    if Path(spec).exists():
        from animajaw.motions.source import load_motion

        return load_motion(spec)
    from animajaw.checks import did_you_mean
    from animajaw.motions.chewing import chew
    from animajaw.motions.eating import swallow

    makers = {"chewing": lambda: chew(cycles=2, rate_hz=rate_hz),
              "swallowing": lambda: swallow(rate_hz=rate_hz)}
    if spec not in makers:
        raise DataFileError(spec, "trajectory", spec, f"an existing file or one of {', '.join(makers)}"
                            + did_you_mean(spec, makers))
    return makers[spec]()


def _cached_bake(model):
    """The cache's bake of ``model``, or BakeMissing (one line)."""
    from animajaw.bake.cache import find_bake
    from animajaw.skin.bake_record import BakeMissing

    path = find_bake(model)
    if path is None:
        raise BakeMissing(f"--solver baked: no bake of {model.face.source} in {model.mode} mode in "
                          f"the cache: make one with animajaw bake --mode {model.mode} --cache "
                          "(and --nodes or --face as here), or give its file with --bake")
    return path


def run(args) -> int:
    import numpy as np
    from tqdm import tqdm

    from animajaw.memory import require_memory
    from animajaw.motions.source import motion_files
    from animajaw.outputs import check_output
    from animajaw.skin import limits as skin_limits
    from animajaw.skin.model import SkinModel
    from animajaw.skin.results_io import save_npz, save_vtu_series
    from animajaw.skin.simulator import SkinSimulator

    from animajaw.skin.mesh_io import PROCEDURAL

    procedural = args.face == PROCEDURAL
    inputs = [None if procedural else args.face, args.regions, args.bake]
    inputs += [args.trajectory] if Path(args.trajectory).exists() else []
    inputs += motion_files(args.trajectory) if Path(args.trajectory).exists() else []
    check_output(args.out, inputs=inputs)
    if Path(args.out).suffix != ".npz":
        from animajaw.errors import OptionError

        raise OptionError("--out", args.out, "a file name ending in .npz")
    if args.vtu_dir:
        check_output(args.vtu_dir, key="--vtu-dir", folder=True, inputs=inputs)
        if Path(args.vtu_dir).absolute() == Path(args.out).absolute():
            from animajaw.errors import OptionError

            raise OptionError("--vtu-dir", args.vtu_dir, "a folder other than --out")
    if args.regions and (not args.face or procedural):
        from animajaw.errors import OptionError

        raise OptionError("--regions", args.regions, "--face as well (the regions of your mesh)")
    if args.bake and args.solver != "baked":
        from animajaw.errors import OptionError

        raise OptionError("--bake", str(args.bake), "--solver baked as well")
    traj = _trajectory(args.trajectory, args.rate)
    # resample at the frame rate
    n_frames = int(np.floor(traj.duration_s * args.rate + 1e-9)) + 1
    if args.frames:
        n_frames = min(n_frames, args.frames)
    if not args.face or procedural:
        from animajaw.skin.mesh_io import default_nodes

        nodes = args.nodes if procedural else default_nodes(args.nodes)
        require_memory(skin_limits.estimate_bytes(nodes, frames_kept=n_frames),
                       f"--nodes {args.nodes} ({nodes} nodes) over {n_frames} frames")
    t = traj.t_s[0] + np.arange(n_frames) / args.rate
    rows = np.column_stack([np.interp(t, traj.t_s, c) for c in traj.values.T])  # = pose_at(t)
    bad = skin_limits.pose_problem(rows)
    if bad is not None:
        i, expected = bad
        raise DataFileError(args.trajectory, f"frame {i} (t = {t[i]:.4g} s)",
                            [round(float(v), 6) for v in rows[i]], expected)
    from animajaw.kinematics.pose import JawPose

    poses = [JawPose.from_array(r) for r in rows]
    mode = args.mode
    if mode == "auto":  # a chew (every part of it a chew, whatever its name) in the chewing mode
        from animajaw.motions.shapes import MotionName

        kinds = {part[3] for part in traj.parts()}
        mode = SkinMode.CHEWING if kinds == {MotionName.CHEW} else SkinMode.OPEN
    from animajaw.skin.params import SkinParams

    params = SkinParams.of(bend_modulus_n_m=args.bend_modulus,
                           tissue_stiffness_n_m3=args.tissue_stiffness)
    from animajaw.skin.mesh_io import choose_face

    face = choose_face(args.face, args.nodes, params, args.regions)
    if args.face and not procedural:  # a mesh file: its size is known once it is read
        require_memory(skin_limits.estimate_bytes(face.n_nodes, frames_kept=n_frames),
                       f"--face {args.face} ({face.n_nodes} nodes) over {n_frames} frames")
    model = SkinModel(face, mode)
    options = {}
    if args.solver == "baked":
        options["bake"] = args.bake or _cached_bake(model)
    sim = SkinSimulator(model, args.solver, tol_n=args.tol, clock=time.perf_counter, **options)
    frames = []
    for pose in tqdm(poses, desc=f"skin {args.solver}", unit="frame"):
        frames.append(sim.step(pose))
    from animajaw.outputs import StagedFiles, atomic_output

    staged = StagedFiles(args.vtu_dir, key="--vtu-dir") if args.vtu_dir else None
    try:  # the .npz and the .vtu series appear together or not at all
        if staged is not None:
            save_vtu_series(staged.stage, model, frames, t)
        with atomic_output(args.out) as tmp:
            save_npz(tmp, model, frames, t, args.solver, args.tol)
    except BaseException:
        if staged is not None:
            staged.discard()
        raise
    if staged is not None:
        staged.commit()
    out = Path(args.out)
    wall = np.array([f.diagnostics.wall_s for f in frames])
    res = np.array([f.diagnostics.residual_n for f in frames])
    solved = res[np.isfinite(res)]  # baked frames have none
    residual = f"{solved.max():.2e} N" if solved.size else "not computed (baked)"
    by = ", ".join(f"{k} {v}" for k, v in sorted(Counter(f.diagnostics.solver for f in frames).items()))
    print(f"{out}: {len(frames)} frames, {face.n_nodes} skin nodes ({model.n_free} free), "
          f"mode {mode}, solver {args.solver} (frames: {by}): median "
          f"{np.median(wall) * 1e3:.3f} ms/frame, max residual {residual}, max stretch "
          f"{max(f.diagnostics.max_stretch for f in frames):.3f}, max lip gap "
          f"{max(f.diagnostics.lip_gap_m for f in frames) * 1e3:.2f} mm")
    folded = [i for i, f in enumerate(frames) if f.diagnostics.folded]
    if folded:
        worst = max(frames, key=lambda f: f.diagnostics.folded)
        print(f"animajaw simulate: warning: the skin folded (triangles turned over) in {len(folded)} of "
              f"{len(frames)} frames, from frame {folded[0]} (t = {t[folded[0]]:.3f} s, hinge "
              f"{np.degrees(frames[folded[0]].pose.hinge_rad):.1f} deg), at most {worst.diagnostics.folded} "
              f"triangles; with --bend-modulus 0, faces above 5,000 nodes fold at wide opening "
              f"(see animajaw/skin/params.py)",
              file=sys.stderr)
    if args.vtu_dir:
        print(Path(args.vtu_dir) / "skin.pvd")
    return 0
