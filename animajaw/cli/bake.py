"""``animajaw bake [--face F] [--nodes N] [--mode open|chewing] [--samples K] [--scheduler
ADDRESS] --out FILE``: the skin's rest state over the whole pose envelope, baked into a model
that gives it in well under a millisecond a frame (the "baked" solver of simulate, render,
view and bench skin).

Every sample is brought to rest by the full Newton solver, each as a task on Dask
distributed: a LocalCluster of --workers processes on this machine by default, or the cluster
of --scheduler tcp://HOST:PORT (whose workers need animajaw installed). The solved samples are
written one by one beside FILE (FILE.samples/): a bake that is stopped or killed keeps them,
and the same command resumes it. --cache writes the bake where the demo, render, view and
simulate look for it (the user's cache directory) instead of --out.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from animajaw.checks import SKIN_NODES, Range
from animajaw.cli.args import integer, limits, plain
from animajaw.skin.modes import SkinMode

SAMPLES = Range(2, 100_000, integer=True)
WORKERS = Range(1, 256, integer=True)
SEED = Range(0, 2**31 - 1, integer=True)
#: A Dask scheduler's address: tcp:// (or tls://, ucx://, inproc://) and host:port.
ADDRESS = re.compile(r"^(tcp|tls|ucx|inproc)://[^\s/:]+(:\d{1,5})?/?$")


def register(sub) -> None:
    from animajaw.bake.cache import BAKED_NODES
    from animajaw.bake.engine import DEFAULT_SAMPLES

    p = sub.add_parser("bake", help="bake the skin's rest state over the pose envelope into a fast model",
                       description=plain(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--face", help="your face mesh (OBJ/PLY/STL/VTK) instead of the default head "
                   "(MakeHuman's), or 'procedural' for the procedural head at --nodes")
    p.add_argument("--regions", help="sidecar region file for --face (JSON or CSV)")
    p.add_argument("--nodes", type=integer(SKIN_NODES), default=BAKED_NODES,
                   help=f"skin nodes of the default head (default {BAKED_NODES}, the demo's; "
                   f"{SKIN_NODES.expected()})")
    p.add_argument("--mode", choices=tuple(SkinMode), default=SkinMode.OPEN,
                   help="skin mode (open: lips solved, to 37 degrees; chewing: lips rigid, to 18)")
    default = ", ".join(f"{n} {m}" for m, n in DEFAULT_SAMPLES.items())
    p.add_argument("--samples", type=integer(SAMPLES), default=None, metavar="K",
                   help=f"poses to solve, the rest pose included (default {default}; "
                   f"{limits(SAMPLES)})")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a LocalCluster here)")
    p.add_argument("--workers", type=integer(WORKERS), default=None,
                   help=f"LocalCluster worker processes (default: one per CPU; {limits(WORKERS)})")
    p.add_argument("--seed", type=integer(SEED), default=0, help="seed of the sample sequence")
    p.add_argument("--keep-samples", action="store_true",
                   help="keep FILE.samples/ after the bake (removed by default)")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--out", type=Path, metavar="FILE", help="the bake file to write (.npz)")
    where.add_argument("--cache", action="store_true",
                       help="write it into the cache, where demo, render, view and simulate find it")
    p.set_defaults(func=run)


def run(args) -> int:
    from animajaw.bake.cache import cached_path
    from animajaw.bake.engine import run_bake
    from animajaw.errors import OptionError
    from animajaw.outputs import check_output
    from animajaw.skin.model import SkinModel

    if args.scheduler is not None and not ADDRESS.match(args.scheduler):
        raise OptionError("--scheduler", args.scheduler, "a Dask scheduler's address, e.g. "
                          "tcp://10.0.0.5:8786")
    if args.scheduler and args.workers is not None:
        raise OptionError("--workers", args.workers, "no --scheduler as well (the cluster behind "
                          "a scheduler has its own workers)")
    from animajaw.skin.mesh_io import PROCEDURAL, choose_face

    mesh = args.face if args.face != PROCEDURAL else None
    if args.regions and not mesh:
        raise OptionError("--regions", args.regions, "--face as well (the regions of your mesh)")
    if args.out is not None and args.out.suffix != ".npz":
        raise OptionError("--out", str(args.out), "a file name ending in .npz")
    if mesh:
        from animajaw.inputs import check_input

        check_input(mesh, "face mesh")
    face = choose_face(args.face, args.nodes, regions_path=args.regions)
    out = cached_path(SkinModel(face, args.mode)) if args.cache else args.out
    check_output(out, key="--cache" if args.cache else "--out", inputs=[mesh, args.regions])
    result = run_bake(face, args.mode, out, samples=args.samples, scheduler=args.scheduler,
                      workers=args.workers, seed=args.seed, keep_samples=args.keep_samples)
    m = result.model
    rec = m.record
    nodes = "" if f"{face.n_nodes} nodes" in face.source else f", {face.n_nodes} nodes"
    print(f"{result.path}: {face.source}{nodes}, {args.mode} mode: {m.n_patches} "
          f"patches, {m.n_modes} components, weights of degree {rec['degree']} ({rec['terms']} "
          f"terms); fit to {result.samples - result.unconverged} samples: max "
          f"{rec['fit_max_error_m'] * 1e3:.3f} mm, mean {rec['fit_mean_error_m'] * 1e3:.4f} mm; "
          f"{result.path.stat().st_size / 1e6:.1f} MB")
    where = f"--scheduler {args.scheduler}" if args.scheduler else "LocalCluster"
    print(f"bake cost: {result.samples} samples ({result.resumed} from the store, {result.solved} "
          f"solved now) on {result.workers} workers ({where}): {result.wall_s:.1f} s wall, "
          f"{result.per_sample_s:.3f} s a sample; {result.task_s / max(result.solved, 1):.3f} s "
          f"of solving a sample in the workers, {result.solves / max(result.solved, 1):.1f} "
          f"Newton solves a sample; fit {result.fit_s:.1f} s")
    if rec["polish_nodes"]:
        print(f"polish: the {rec['polish_nodes']} nodes the fit misses by more than "
              f"{rec['polish_above_m'] * 1e3:g} mm (with a ring round them) are brought to rest "
              "each frame")
    elif rec["missed_nodes"]:
        print(f"animajaw bake: warning: the fit misses {rec['missed_nodes']} of {face.n_nodes} "
              f"nodes by more than {rec['polish_above_m'] * 1e3:g} mm, too many to polish; bake "
              f"more samples (--samples, {result.samples} now)", file=sys.stderr)
    if result.unconverged:
        print(f"animajaw bake: warning: {result.unconverged} samples did not reach the tolerance "
              "and were left out of the fit", file=sys.stderr)
    return 0
