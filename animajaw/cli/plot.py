"""``animajaw plot``: commanded against read-back per joint, and the tracking error, as a PNG."""

from __future__ import annotations

from pathlib import Path

from animajaw.checks import Range
from animajaw.cli.args import plain, size
from animajaw.errors import OptionError

#: A plot's sides in pixels.
PLOT_PX = Range(100, 8000, "px", integer=True)


def register(sub) -> None:
    p = sub.add_parser("plot", help="plot a telemetry file: commanded vs read-back, tracking error",
                       description=plain(__doc__))
    p.add_argument("telemetry", metavar="TELEMETRY", help="telemetry file of a run (.jsonl)")
    p.add_argument("--out", required=True, metavar="FILE.png", help="PNG file to write")
    p.add_argument("--joints", nargs="+", metavar="NAME", help="joints to plot (names or servo IDs; default all)")
    p.add_argument("--size", type=size(PLOT_PX, "1200x540"), metavar="WxH", help="image size in pixels (default 1200 wide, "
                   "about 400 px per joint)")
    p.set_defaults(func=run)


def run(args) -> int:
    from animajaw.control.plot import plot_telemetry
    from animajaw.outputs import check_output

    check_output(args.out, inputs=[args.telemetry])
    if Path(args.out).suffix.lower() != ".png":  # matplotlib would write a PNG under any name
        raise OptionError("--out", args.out, "a file name ending in .png")
    s = plot_telemetry(args.telemetry, args.out, joints=args.joints, size_px=args.size)
    if s.truncated:
        print(f"note: {args.telemetry}: last line incomplete (run interrupted?); plotted the "
              f"{s.ticks} complete ticks")
    units = "raw ticks (rig not loaded)" if not s.rig_loaded else ", ".join(sorted(set(s.units)))
    print(f"wrote {s.path} ({s.size_px[0]}x{s.size_px[1]} px): {', '.join(s.joints)} in {units}; "
          f"{s.counts.words()}")
    return 0
