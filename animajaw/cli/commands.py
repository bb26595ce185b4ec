"""``animajaw commands RIG TRAJECTORY --out FILE``: the goal ticks each control tick would send.

The trajectory is resampled to the control rate and every pose goes through the rig's safety
envelope (the one every command source uses), starting from rest with a blend-in. The CSV has
a column per servo (``id<N>_ticks``) and the interventions of each tick; a summary of the
interventions is printed and written beside it (``FILE.interventions.txt``).
RIG is a name in sim/rigs (listed below) or a path to a rig file.
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

from animajaw.checks import RATE_HZ
from animajaw.cli.args import limits, number, plain
from animajaw.control.loop import DEFAULT_RATE_HZ
from animajaw.kinematics.pose import JawPose
from animajaw.kinematics.rigfile import available_rigs, load_rig
from animajaw.kinematics.safety import SafetyEnvelope
from animajaw.motions.io import load_trajectory
from animajaw.outputs import atomic_output, check_output


def register(sub) -> None:
    parser = sub.add_parser("commands", help="per-servo goal ticks for a trajectory on a rig",
                            description=plain(__doc__),
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("rig", metavar="RIG", help=f"rig name ({', '.join(available_rigs())}) "
                        "or path")
    parser.add_argument("trajectory", metavar="TRAJECTORY", type=Path,
                        help="trajectory .csv or .json (from animajaw trajectory)")
    parser.add_argument("--out", required=True, type=Path, help="output CSV")
    parser.add_argument("--rate", type=number(RATE_HZ), default=DEFAULT_RATE_HZ, metavar="HZ",
                        help=f"control rate (default {DEFAULT_RATE_HZ:g} Hz, {limits(RATE_HZ)})")
    parser.add_argument("--no-blend", action="store_true",
                        help="do not blend in from rest to the first pose")
    parser.set_defaults(func=run)


class Summary:
    """Per (stage, channel, limit): ticks with an intervention and the largest change."""

    def __init__(self):
        self.stats: dict = defaultdict(lambda: [0, 0.0])

    def add(self, cmd) -> None:
        for i in cmd.interventions:
            s = self.stats[i.stage, i.channel, i.limit]
            s[0] += 1
            s[1] = max(s[1], abs(i.amount))

    def lines(self) -> list[str]:
        return [f"{stage} {channel} {limit}: {n} tick(s), largest change {big:.6g}"
                for (stage, channel, limit), (n, big) in sorted(self.stats.items())]


def run(args) -> int:
    rig = load_rig(args.rig)
    summary_path = args.out.with_name(args.out.name + ".interventions.txt")
    inputs = [Path(rig.path), args.trajectory]
    check_output(args.out, inputs=inputs)
    check_output(summary_path, inputs=inputs, key="--out (its .interventions.txt)")
    traj = load_trajectory(args.trajectory)
    if not args.no_blend:
        traj = traj.blend_from(JawPose(), rate_hz=args.rate)
    traj = traj.resample(args.rate)
    safety = SafetyEnvelope(rig, 1.0 / args.rate)
    ids = rig.servo_ids
    summary = Summary()
    with atomic_output(args.out) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s"] + [f"id{i}_ticks" for i in ids] + ["interventions"])
        for k, t in enumerate(traj.t_s):  # one tick at a time: memory stays that of the trajectory
            cmd = safety.step(traj.pose(k))
            summary.add(cmd)
            w.writerow([repr(float(t))] + [cmd.goal_ticks[i] for i in ids]
                       + [";".join(str(i) for i in cmd.interventions)])
    lines = summary.lines()
    header = (f"rig {rig.name}, {len(traj)} ticks at {args.rate:g} Hz, "
              f"servos {list(ids)}; interventions:")
    with atomic_output(summary_path) as tmp:
        tmp.write_text("\n".join([header] + (lines or ["none"])) + "\n")
    print(f"wrote {args.out} ({len(traj)} ticks) and {summary_path}")
    print(header)
    for line in lines or ["none"]:
        print("  " + line)
    return 0
