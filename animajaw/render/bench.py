"""Rendering speed: frames per second off-screen for the default face (skin, teeth, bones, text).

For each face size the scene is built once; each frame then writes new skin, normal and bone
coordinates into the existing VTK arrays (no new actors), updates the overlay text and renders.
"render" is frames per second with the image left on the GPU side (what a window shows);
"+ readback" also copies every frame back into a numpy image (what a movie needs). Skin
positions per frame are the skin model's kinematic placement for a chewing trajectory (every
node moves with its own anchor), computed before timing: this measures drawing only; the skin
solvers have ``animajaw bench skin``. ``--movie`` times the whole movie path instead: the
default scene rendered to an MP4 as ``animajaw render scene.json --solver baked`` does (skin off
the cache's bakes, scene updates, drawing, read-back, encoding on its own thread), with the
frames per second against the scene's own 30 and each stage's share. Benchmarks print figures;
they assert nothing.
"""

from __future__ import annotations

import os
import time

from animajaw.argtypes import integer, name_list, number_list, size
from animajaw.checks import SKIN_NODES, Range

HELP = "frames per second of the off-screen renderer for the default face"
DESCRIPTION = ("Times drawing alone: the default face (skin, teeth, bones, overlay text) at each "
               "size, its meshes updated in place every frame, off-screen; prints frames per second "
               "with the image left on the GPU side and with each frame read back (what a movie "
               "needs), for each anti-aliasing mode. Benchmarks print figures; they assert nothing.")
AA_MODES = ("none", "fxaa", "msaa", "ssaa")


def add_arguments(parser) -> None:
    parser.add_argument("--sizes", type=number_list(SKIN_NODES, most=6), default=[5000, 20000],
                        help="skin nodes, comma separated (default 5000,20000)")
    parser.add_argument("--size", type=size(), default=(640, 480), help="image WxH (default 640x480)")
    parser.add_argument("--frames", type=integer(Range(1, 10_000)), default=120,
                        help="timed frames per case (default 120)")
    parser.add_argument("--aa", type=name_list(AA_MODES), default=["none", "msaa"],
                        help="anti-aliasing modes to time, comma separated (fxaa, none, msaa, ssaa)")
    parser.add_argument("--layout", default="single", choices=("single", "both"),
                        help="one view, or commanded and read-back side by side")
    parser.add_argument("--movie", action="store_true",
                        help="time the movie path: the default scene to an MP4 at 30 fps with the "
                        "baked skin (the bakes that animajaw bake puts in the cache, one for each size "
                        "and skin mode), per anti-aliasing mode, with each stage's ms a frame")
    parser.add_argument("--workers", type=number_list(Range(1, 64, integer=True), most=4), default=None,
                        help="--movie: processes drawing the movie, comma separated, each timed "
                        "in turn with the ratio to the first (default 1 and one per CPU)")


def _poses(n: int):
    from animajaw.motions.chewing import chew

    traj = chew(cycles=2, rate_hz=30.0)
    return [traj.pose(i % len(traj)) for i in range(n)]


def _states(models, poses):
    from animajaw.render.skinstream import SkinState

    model = models.model("open")
    out = []
    for pose in poses:
        x = model.kinematic_positions(pose)
        out.append(SkinState(pose, x[: model.n_skin], model.bone_positions(pose), "open"))
    return out


def _time_case(face, states, size, aa, layout, frames, readback):
    from animajaw.render.scene import FaceScene, FrameInfo

    scene = FaceScene(face, states[0], layout, size, "three-quarter", off_screen=True,
                      anti_aliasing=aa)
    n_actors = scene.plotter.renderer.GetActors().GetNumberOfItems()
    scene.render()
    for st in states[:5]:  # warm-up: shader compilation, buffer allocation
        scene.update(st, FrameInfo(0.0, "bench"), st if layout == "both" else None)
        scene.image() if readback else scene.render()
    t0 = time.perf_counter()
    for i in range(frames):
        st = states[i % len(states)]
        scene.update(st, FrameInfo(i / 30.0, "bench", 100.0), st if layout == "both" else None)
        if readback:
            scene.image()
        else:
            scene.render()
    wall = time.perf_counter() - t0
    grew = scene.plotter.renderer.GetActors().GetNumberOfItems() - n_actors
    window = type(scene.plotter.ren_win).__name__
    scene.close()
    return frames / wall, grew, window


def run(args, say) -> int:
    """Run the benchmark; ``say(line)`` prints the report (the CLI passes ``print``)."""
    from animajaw.render.backend import pyvista
    from animajaw.render.skinstream import FaceModels

    pyvista(off_screen=True)
    w, h = args.size
    sizes = list(args.sizes)
    modes = list(args.aa)
    what = "the default scene's movie (MP4, 30 fps)" if args.movie else \
        f"layout {args.layout}, {args.frames} frames per case"
    say(f"animajaw bench render: {w}x{h} off-screen, {what}, VTK window {os.environ.get('VTK_DEFAULT_OPENGL_WINDOW', 'auto')}, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (shared: figures "
          "drop when other processes run)")
    if args.movie:
        return _movies(args, say, sizes, modes)
    for n in sizes:
        models = FaceModels(n)
        face = models.face
        states = _states(models, _poses(60))
        tris = len(face.triangles) + sum(len(b.triangles) for b in face.bones)
        for aa in modes:
            fps_render, grew, window = _time_case(face, states, (w, h), aa, args.layout,
                                                  args.frames, readback=False)
            fps_read, grew2, _ = _time_case(face, states, (w, h), aa, args.layout,
                                            args.frames, readback=True)
            say(f"  {face.n_nodes:6d} skin nodes ({tris} triangles), AA {aa:5s}: "
                  f"{fps_render:6.1f} fps render, {fps_read:6.1f} fps render + readback "
                  f"({window}; actors added during the run: {grew + grew2})")
    return 0


def _movies(args, say, sizes, modes) -> int:
    """``--movie``: the default scene rendered to a temporary MP4 for each size and mode."""
    import tempfile
    from pathlib import Path

    from animajaw.motions.source import load_motion
    from animajaw.render.output import RenderOptions, render_track, stages_line
    from animajaw.render.skinstream import FaceModels, find_bakes
    from animajaw.render.tracks import track_from_trajectory

    from animajaw.render.parallel import default_workers

    workers = args.workers or sorted({1, default_workers()})
    track = track_from_trajectory(load_motion("scene", [], None))
    seconds = float(track.t_s[-1] - track.t_s[0])
    for n in sizes:
        models = FaceModels(n)
        missing = find_bakes(models, "auto")
        if missing:
            say(f"  {models.face.n_nodes:6d} skin nodes: no bake in {', '.join(missing)} mode in the "
                f"cache (animajaw bake --nodes {n} --mode {missing[0]} --cache): skipped")
            continue
        for aa in modes:
            first = None
            for w in workers:
                opt = RenderOptions(source="commanded", size_px=tuple(args.size), fps=30.0,
                                    nodes=models.face.n_nodes, solver="baked", anti_aliasing=aa,
                                    workers=w)
                with tempfile.TemporaryDirectory(prefix="animajaw-bench-") as tmp:
                    result = render_track(track, Path(tmp) / "scene.mp4", opt, models=models)
                first = first or result.wall_s
                say(f"  {models.face.n_nodes:6d} skin nodes, AA {aa:5s}, {result.extra['processes']} "
                    f"drawing: the {seconds:.1f} s scene's {result.frames} frames in "
                    f"{result.wall_s:.1f} s ({seconds / result.wall_s:.2f}x real time, "
                    f"{result.wall_s / first:.2f} of the first's); {stages_line(result)}")
    return 0
