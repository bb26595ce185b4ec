"""``animajaw tune TELEMETRY --rig RIG``: fit each joint's response lead from a run's telemetry
and write it into the rig file ([joints.response] lead_ms; the old file kept as FILE.<time>.bak),
so that later runs command each joint ahead by it (feed-forward) and the read-back jaw is on
the wanted pose at the tick it is wanted. A shipped example rig is written to --out only.
"""

from __future__ import annotations

from animajaw.cli.args import plain


def register(sub) -> None:
    p = sub.add_parser("tune", help="fit each joint's response lead from a run's telemetry into the rig file",
                       description=plain(__doc__))
    p.add_argument("telemetry", metavar="TELEMETRY", help="telemetry of a run of this rig (animajaw run)")
    p.add_argument("--rig", required=True, help="the rig the run drove: a rig file (or a name in "
                   "sim/rigs, with --out)")
    p.add_argument("--joint", action="append", metavar="NAME", help="fit only this joint (repeatable)")
    p.add_argument("--out", metavar="FILE", help="write the tuned rig here instead of in place")
    p.set_defaults(func=run)


def check_joints(rig, names) -> None:
    """--joint names must be the rig's (one line naming the nearest)."""
    from animajaw.checks import did_you_mean
    from animajaw.errors import OptionError

    for name in names or ():
        if name not in rig.joint_names:
            raise OptionError("--joint", name, f"a joint of rig {rig.name}: {', '.join(rig.joint_names)}"
                              + did_you_mean(name, rig.joint_names))


def apply(rig, telemetry, joints, out, source: str) -> int:
    """Fit, print and write (tune's and calibrate --response's common end)."""
    from animajaw.control.response import ResponseError, fit_telemetry, write_response

    fits, skipped = fit_telemetry(telemetry, rig, joints)
    for fit in fits:
        print(fit.words())
    for name, why in skipped.items():
        print(f"{name}: not fitted: {why}")
    if not fits:
        raise ResponseError(f"{telemetry.path}: no joint of rig {rig.name} moved enough to fit its lead: "
                            "nothing written")
    outcome = write_response(rig, fits, source, out=out)
    backup = f" (old file kept as {outcome.backup_path})" if outcome.backup_path else ""
    print(f"wrote {outcome.path}{backup}")
    return 0


def run(args) -> int:
    from pathlib import Path

    from animajaw.control.calibrate import rig_target
    from animajaw.control.response import read_for_tune
    from animajaw.kinematics.rigfile import load_rig, rig_path
    from animajaw.outputs import check_output

    rig = load_rig(args.rig)
    check_joints(rig, args.joint)
    rig_target(rig, args.out, "tuned")
    if args.out:
        check_output(args.out, inputs=[Path(args.telemetry), Path(rig.path)])
    else:
        check_output(rig_path(args.rig), key="--rig", inputs=[Path(args.telemetry)])
    telemetry = read_for_tune(args.telemetry)
    return apply(rig, telemetry, args.joint, args.out, f"animajaw tune {Path(args.telemetry).name}")
