"""``animajaw demo``: the default scene (eat, chew, swallow) on the virtual rig, in real time.

Needs nothing but the install: the rig's servos are emulated in process and driven through the
real dynamixel-sdk, exactly as a physical rig would be. Where a display exists (a virtual one
under xvfb-run too) a window shows the face skin moving with the read-back joint positions
(--source to choose; keys: s source, c camera, q quit); it closes when the run ends unless
--keep-window is given. After the run the demo renders a movie and a contact sheet of key
frames (--no-pictures to skip them). Everything is left in ./animajaw-demo/ (or --out DIR):
telemetry, tracking plot, movie, contact sheet; the command says where.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from animajaw.control.demo import DEFAULT_MOTION, DEFAULT_RIG, demo_paths, keep_previous
from animajaw.checks import RATE_HZ
from animajaw.cli.args import limits, number, plain
from animajaw.control.loop import DEFAULT_RATE_HZ
from animajaw.control.session import DEFAULT_WATCHDOG_MS, StopPolicy
from animajaw.hw.sdk import DEFAULT_BAUD_BPS


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the default scene on the virtual rig (the main job)",
                       description=plain(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("animajaw-demo"), metavar="DIR",
                   help="folder for the telemetry, plot and pictures (default ./animajaw-demo)")
    p.add_argument("--rig", default=DEFAULT_RIG, help=f"rig (default {DEFAULT_RIG})")
    p.add_argument("--motion", default=DEFAULT_MOTION, help="motion (default: the default scene)")
    p.add_argument("--rate", type=number(RATE_HZ), default=DEFAULT_RATE_HZ, metavar="HZ",
                   help=f"control rate (default {DEFAULT_RATE_HZ:g}, {limits(RATE_HZ)})")
    p.add_argument("--faults", metavar="SPEC", help="inject faults, e.g. drop=0.02,corrupt=0.01")
    p.add_argument("--fast", action="store_true", help="virtual time: as fast as the machine allows")
    p.add_argument("--source", choices=("readback", "commanded", "both"), default="readback",
                   help="skin from the read-back or the commanded joint positions, or both side by "
                   "side (default readback)")
    p.add_argument("--window", action=argparse.BooleanOptionalAction, default=None,
                   help="show the live window (default: when a display exists)")
    p.add_argument("--keep-window", action="store_true",
                   help="keep the live window open after the run until it is closed (default: it "
                   "closes when the run ends)")
    p.add_argument("--pictures", action=argparse.BooleanOptionalAction, default=True,
                   help="render the movie and contact sheet after the run (default: yes, with or "
                   "without a window)")
    p.add_argument("--bake", action=argparse.BooleanOptionalAction, default=None,
                   help="the skin at 20,000 nodes read off the default face's bakes: --bake makes "
                   "any that are missing first (a progress bar; kept in the cache), --no-bake "
                   "uses none (default: the bakes there are)")
    p.set_defaults(func=run)


def run(args) -> int:
    from animajaw.cli import run as run_cmd
    from animajaw.control.plot import plot_telemetry
    from animajaw.outputs import check_output

    check_output(args.out, folder=True)
    paths = demo_paths(args.out)
    run_args = argparse.Namespace(
        rig=args.rig, motion=args.motion, param=[], port=None, virtual=True, baud=DEFAULT_BAUD_BPS,
        rate=args.rate, telemetry=str(paths["telemetry"]), overwrite=False, faults=args.faults,
        stop=StopPolicy.HOLD, configure=True, watchdog_ms=DEFAULT_WATCHDOG_MS, latency_ms=None,
        virtual_time=args.fast, feed_forward=True, audio_offset_ms=0.0)
    checked = run_cmd.check(run_args, telemetry=False)  # nothing is moved or written before this
    if args.bake:  # before the run: a bake made now must not share the CPU with it
        from animajaw.render.demo import demo_models

        print("demo: making the default face's bakes that are missing (once; kept in the cache)...",
              file=sys.stderr)
        demo_models(make=True, progress=True)
    args.out.mkdir(parents=True, exist_ok=True)
    kept = keep_previous(args.out)
    voice = run_cmd.voice_of(run_args, checked[1], "demo")
    setup, trajectory = run_cmd.start(run_args, checked)
    viewer = None
    if args.window is not False:
        viewer = _viewer(paths["telemetry"], args.source, keep=args.keep_window,
                         solver="live" if args.bake is False else "auto")
        if viewer is None and args.window:
            print("demo: no display for --window (DISPLAY is not set; try xvfb-run -a animajaw demo); "
                  "the pictures are made after the run", file=sys.stderr)
    print(f"demo: {trajectory.meta.get('motion', args.motion)} on the virtual {args.rig} rig, "
          f"{trajectory.duration_s:.1f} s at {args.rate:g} Hz" + (", live window open" if viewer else ""),
          file=sys.stderr)
    result = run_cmd.execute(setup, trajectory, voice=voice)
    code = run_cmd.report(setup, result)
    made = [paths["telemetry"]]
    plot_telemetry(paths["telemetry"], paths["tracking"])
    made.append(paths["tracking"])
    if args.pictures:
        from animajaw.render.demo import demo_pictures

        models, solver = _skin(args.bake)
        print(f"demo: rendering the skin movie and contact sheet ({models.face.n_nodes} nodes, "
              f"{solver})...", file=sys.stderr)
        pictures = demo_pictures(paths["telemetry"], args.out, source=args.source, progress=True,
                                 models=models, solver=solver)
        made += [pictures["movie"], pictures["contact_sheet"]]
        by = ", ".join(f"{k} {v}" for k, v in sorted(pictures["solvers"].items()))
        drew = f", drawn by {pictures['processes']} processes" if pictures["processes"] > 1 else ""
        print(f"demo: the movie's skin: {models.face.n_nodes} nodes, frames by {by}{drew}",
              file=sys.stderr)
    print("demo files: " + ", ".join(str(p) for p in made))
    if kept:
        print(f"(the previous demo's files were kept with their time stamps: {len(kept)} files)")
    run_cmd.finish_viewer(viewer, "demo", keep=args.keep_window)
    return code


def _skin(bake):
    """(FaceModels, solver) of the movie's skin (see ``render.demo.demo_models``)."""
    from animajaw.render.demo import DEMO_NODES, demo_models
    from animajaw.render.skinstream import FaceModels

    if bake is False:
        return FaceModels(DEMO_NODES), "newton"
    models, solver = demo_models()
    if solver != "baked":
        from animajaw.bake.cache import BAKED_NODES

        print(f"demo: no bakes of the default face: the skin at {models.face.n_nodes} nodes "
              "(animajaw demo --bake makes them, once, for the default face's level nearest "
              f"{BAKED_NODES:,} nodes)", file=sys.stderr)
    return models, solver


def _viewer(telemetry, source: str, keep: bool, solver: str = "auto"):
    """The live window's process, or None without a display."""
    from animajaw.render.live import spawn_viewer

    # the window closes when the run ends (nobody can close one under xvfb-run) unless kept
    return spawn_viewer(telemetry, source,
                        extra_args=["--solver", solver] + ([] if keep else ["--close-at-end"]))
