"""``animajaw render FILE --out OUT``: the face skin of a run or a trajectory, off-screen, to a
movie (MP4), a GIF or PNG frames.

FILE is a telemetry file of ``animajaw run``/``demo`` (JSON Lines: --source readback, commanded
or both side by side, the read-back skin coloured by its distance from the commanded skin) or a
trajectory file (CSV/JSON: commanded only). The skin is brought to rest at each frame.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from animajaw.checks import FPS, IMAGE_PX, MAX_DURATION_S, SKIN_NODES, Range
from animajaw.cli.args import integer, limits, number, plain, size
from animajaw.render.parallel import MAX_WORKERS, default_workers
from animajaw.render.writer import FILE_AA

#: --start/--end: trajectory seconds (a run's blend-in has negative times).
TIME_S = Range(-MAX_DURATION_S, MAX_DURATION_S, "s")
ERROR_MM = Range(0.0, 1000.0, "mm", lo_open=True)
RENDER_WORKERS = Range(1, 64, integer=True)
#: Bytes per pixel a render holds: the multisampled colour and depth buffers (8 samples of 4 + 4
#: bytes), the image read back and the movie writer's copy.
BYTES_PER_PIXEL = 8 * 8 + 3 * 4
parse_size = size(IMAGE_PX)


def add_view_arguments(p) -> None:
    from animajaw.render.scene import CAMERAS
    from animajaw.render.skinstream import DEFAULT_NODES, MODES

    p.add_argument("--source", choices=("readback", "commanded", "both"), default=None,
                   help="joint positions to draw (default: readback for telemetry, commanded "
                   "for a trajectory)")
    p.add_argument("--camera", choices=CAMERAS, default="three-quarter", help="camera preset")
    p.add_argument("--size", type=parse_size, default=None, metavar="WxH",
                   help=f"image size in pixels (default 640x480; 1280x480 for --source both; each "
                   f"side {limits(IMAGE_PX)})")
    p.add_argument("--nodes", type=integer(SKIN_NODES), default=None,
                   help=f"skin nodes of the default head (default {DEFAULT_NODES}; 20000 with "
                   f"--solver baked; {SKIN_NODES.expected()})")
    p.add_argument("--mode", choices=MODES, default="auto",
                   help="skin mode; auto: chewing (lips rigid) in chewing parts when known")
    p.add_argument("--xray", action="store_true", help="translucent skin: see teeth and bones")


def register(sub) -> None:
    p = sub.add_parser("render", help="render the face skin of a telemetry or trajectory file",
                       description=plain(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", metavar="TELEMETRY_OR_TRAJECTORY")
    p.add_argument("--out", required=True, help="output: .mp4, .gif, a folder or a .png pattern")
    add_view_arguments(p)
    p.add_argument("--fps", type=number(FPS), default=30.0,
                   help=f"frames per second (default 30, {limits(FPS)})")
    p.add_argument("--start", type=number(TIME_S), default=None, metavar="S", help="first second")
    p.add_argument("--end", type=number(TIME_S), default=None, metavar="S", help="last second")
    p.add_argument("--error-mm", type=number(ERROR_MM), default=2.0,
                   help="--source both: distance at the top of the colour scale (default 2 mm)")
    p.add_argument("--no-overlay", action="store_true", help="no text overlay")
    p.add_argument("--aa", choices=("msaa", "fxaa", "none"), default=FILE_AA,
                   help=f"anti-aliasing: fxaa (smoothed edges, a few ms a frame), msaa "
                   f"(multisampling: most of a frame's time on a CPU renderer) or none (default {FILE_AA})")
    p.add_argument("--solver", choices=("newton", "live", "baked"), default="newton",
                   help="skin solver: newton (to rest, default), live (fixed budget) or baked "
                   "(read off the face's bakes: --bake or the cache's)")
    p.add_argument("--bake", action="append", default=[], type=Path, metavar="FILE",
                   help="a bake file (animajaw bake) for --solver baked; once per skin mode")
    p.add_argument("--workers", type=integer(RENDER_WORKERS), default=None,
                   help="processes drawing the frames with --solver baked, whose frames are "
                   f"independent (default: one per CPU, up to {MAX_WORKERS}; {RENDER_WORKERS.expected()})")
    p.set_defaults(func=run)


def check_render_memory(nodes: int, size_px, source: str, what: str) -> None:
    """Refuse, with the estimate, a render that would not fit in memory: a skin stream per
    source and mode, and the picture's buffers."""
    from animajaw.memory import require_memory
    from animajaw.skin.limits import estimate_bytes
    from animajaw.skin.mesh_io import default_nodes

    streams = 2 if source == "both" else 1
    need = estimate_bytes(default_nodes(nodes), simulators=2 * streams) + size_px[0] * size_px[1] * BYTES_PER_PIXEL
    require_memory(need, what)


def baked_models(nodes: int | None, mode: str, files):
    """The default face (at ``nodes``, default ``BAKED_NODES``) with a bake for every skin mode
    ``mode`` uses, from ``files`` or the cache; BakeMissing (one line) for a mode without one."""
    from animajaw.bake.cache import BAKED_NODES
    from animajaw.render.skinstream import FaceModels, find_bakes
    from animajaw.skin.bake_record import BakeMissing

    nodes = BAKED_NODES if nodes is None else nodes
    models = FaceModels(nodes)
    missing = find_bakes(models, mode, files)
    if missing:
        raise BakeMissing(f"--solver baked: no bake of {models.face.source} in {', '.join(missing)} "
                          f"mode: make one with animajaw bake --nodes {nodes} --mode {missing[0]} "
                          "--cache, or give its file with --bake")
    return models


def run(args) -> int:
    from animajaw.outputs import check_output
    from animajaw.render.writer import output_kind, png_name

    kind = output_kind(args.out)
    if kind == "pattern":
        check_output(png_name(args.out, 0).parent, folder=True, inputs=[args.file])
    else:
        check_output(args.out, inputs=[args.file])
    workers = default_workers() if args.workers is None else args.workers
    if args.solver == "baked" and kind == "movie" and workers > 1:
        # started now, so that the render processes' start-up overlaps this one's
        from animajaw.render.parallel import RenderPool

        with RenderPool(workers) as pool:
            return _run(args, kind, pool)
    return _run(args, kind, None)


def _run(args, kind: str, pool) -> int:
    from animajaw.errors import DataFileError, OptionError
    from animajaw.render.output import RenderOptions, render_track, stages_line
    from animajaw.render.skinstream import DEFAULT_NODES
    from animajaw.render.tracks import check_poses, load_track

    track = load_track(args.file)
    source = args.source or ("readback" if track.has_readback else "commanded")
    if source in ("readback", "both") and not track.has_readback:
        raise DataFileError(args.file, "--source", source,
                            "commanded (a trajectory file has no read-back; render a telemetry file)")
    size = args.size or ((1280, 480) if source == "both" else (640, 480))
    frames = track.resample(args.fps, args.start, args.end)
    if len(frames) == 0:
        raise DataFileError(args.file, "--start/--end", f"{args.start}..{args.end}",
                            f"a time range inside {track.t_s[0]:.2f}..{track.t_s[-1]:.2f} s")
    check_poses(frames, source)
    if args.bake and args.solver != "baked":
        raise OptionError("--bake", str(args.bake[0]), "--solver baked as well")
    models = baked_models(args.nodes, args.mode, args.bake) if args.solver == "baked" else None
    nodes = models.face.n_nodes if models is not None else (args.nodes or DEFAULT_NODES)
    check_render_memory(nodes, size, source, f"--nodes {nodes} at --size {size[0]}x{size[1]}")
    opt = RenderOptions(source=source, camera=args.camera, size_px=size, fps=args.fps,
                        nodes=nodes, start_s=args.start, end_s=args.end, mode=args.mode,
                        skin_opacity=0.4 if args.xray else 1.0, error_mm_max=args.error_mm,
                        overlay=not args.no_overlay, solver=args.solver, anti_aliasing=args.aa,
                        workers=args.workers)
    result = render_track(track, args.out, opt, progress=True, models=models, pool=pool)
    where = result.files[0] if len(result.files) == 1 else f"{len(result.files)} PNG files from {result.files[0]}"
    made = ", ".join(f"{k} {v}" for k, v in sorted(result.extra.get("solvers", {}).items()))
    print(f"{where}: {result.frames} frames at {opt.fps:g} fps, {source}, "
          f"{opt.size_px[0]}x{opt.size_px[1]}, AA {opt.anti_aliasing}, {result.wall_s:.1f} s "
          f"({result.extra['processes']} drawing); skin by {made or opt.solver}")
    print(f"  {stages_line(result)}")
    return 0
