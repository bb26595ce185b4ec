"""Skin solvers: time per frame over a chewing trajectory at 30 fps, same rest tolerance.

For each face size (default head, chewing mode: lips rigid) every solver runs the same frames
to the same rest tolerance (max residual force on a free node, ``--tol`` N). A reference run
with Newton at 1e-9 N gives a tightly converged rest state per frame; every solver's result is
checked against it (every node within 0.1 mm, or the line says FAIL). The explicit solvers (the
paper's method) run the first ``--explicit-frames`` frames and stop after ``--cap-s`` seconds
("did not reach rest"). Ratios are medians over the same frames, measured in this run.
Benchmarks print figures; they assert nothing.

The face is the default head (``--face procedural`` for the procedural one, or a mesh file);
a size picks its refinement level (the default head: 5,211 nodes for 5,000, 20,611 for 20,000,
60,964 for 50,000).
The defaults finish in well under a minute (5,000 nodes, 10 frames, newton, live and rk4,
explicit solvers capped at 10 s); ``--full`` runs the long sweep (5,000 and 20,000 nodes, 30
frames, every solver family, 60 s caps: several minutes). A progress bar on stderr shows which
size and solver is running.
"""

from __future__ import annotations

import time

import numpy as np

from animajaw.kinematics.pose import JawPose
from animajaw.skin.model import SkinModel
from animajaw.skin.simulator import SkinSimulator

HELP = "time the skin solvers per frame, checked against a tight reference"
DESCRIPTION = ("Times every skin solver on the same chewing frames (30 fps) to the same rest "
               "tolerance, checks each against a Newton reference at 1e-9 N (every node within "
               "0.1 mm), and prints times per frame and their ratios to Newton. The defaults finish "
               "in well under a minute; --full runs the long sweep (20,000 nodes, every solver "
               "family, 30 frames: several minutes). Benchmarks print figures; they assert nothing.")
AGREEMENT_M = 1e-4
#: The baked skin's largest node error against the full solver.
BAKED_MAX_M = 3e-4
#: The quick default and the long sweep of --full: sizes, frames, solvers, explicit frames, cap.
QUICK = dict(sizes=[5000], frames=10, solvers=["newton", "live", "rk4"], explicit_frames=3,
             cap_s=10.0)
FULL = dict(sizes=[5000, 20000], frames=30,
            solvers=["newton", "live", "rk4", "midpoint", "euler", "rk4-paper"], explicit_frames=6,
            cap_s=60.0)


def add_arguments(parser) -> None:
    from animajaw.checks import SKIN_NODES, Range
    from animajaw.argtypes import integer, name_list, number, number_list
    from animajaw.skin.limits import BEND_MODULUS, TISSUE_STIFFNESS
    from animajaw.skin.simulator import SOLVERS

    q, f = QUICK, FULL
    parser.add_argument("--full", action="store_true",
                        help=f"the long sweep: sizes {','.join(map(str, f['sizes']))}, {f['frames']} "
                        f"frames, solvers {','.join(f['solvers'])}, {f['cap_s']:g} s caps (several minutes)")
    parser.add_argument("--sizes", type=number_list(SKIN_NODES, most=6), default=None,
                        help=f"skin nodes, comma separated (default {','.join(map(str, q['sizes']))})")
    parser.add_argument("--frames", type=integer(Range(1, 300)), default=None,
                        help=f"chewing frames at 30 fps (default {q['frames']}, at most 300)")
    parser.add_argument("--explicit-frames", type=integer(Range(1, 300)), default=None,
                        help=f"frames for the explicit (paper) solvers (default {q['explicit_frames']})")
    parser.add_argument("--solvers", type=name_list(SOLVERS), default=None,
                        help=f"comma separated (default {','.join(q['solvers'])})")
    parser.add_argument("--tol", type=number(Range(1e-8, 1.0, "N")), default=1e-5,
                        help="rest tolerance, N (default 1e-5)")
    parser.add_argument("--cap-s", type=number(Range(0.0, 3600.0, "s", lo_open=True)), default=None,
                        help=f"time cap per explicit solver and size, seconds (default {q['cap_s']:g})")
    parser.add_argument("--live-budget", type=integer(Range(1, 1000)), default=20,
                        help="CG iterations per live frame (in one Newton step; default 20)")
    parser.add_argument("--face", default="default", metavar="FACE",
                        help="default (the MakeHuman head), procedural (any size from 300 nodes), "
                        "or a face mesh file (its own size; --sizes ignored)")
    parser.add_argument("--bend-modulus", type=number(BEND_MODULUS), default=None,
                        metavar="N_M", help="skin bending modulus, N m (default: SkinParams', 7e-4; "
                        "0: none)")
    parser.add_argument("--tissue-stiffness", type=number(TISSUE_STIFFNESS), default=None,
                        metavar="N_M3", help="the tissue's stiffness per area, N/m^3 (default: "
                        "SkinParams', 1e6; 0: none; with --bend-modulus 0 the paper's springs alone)")


def _ms(seconds: float) -> str:
    """Milliseconds, 9 wide: three decimals below 1 ms (the baked skin), one above."""
    ms = seconds * 1e3
    return f"{ms:9.3f}" if ms < 1.0 else f"{ms:9.1f}"


def _chewing_poses(n_frames: int) -> list[JawPose]:
    from animajaw.motions.chewing import chew

    cycles = max(1, int(np.ceil(n_frames / 30.0 * 1.4)) + 1)
    traj = chew(cycles=cycles, rate_hz=30.0)
    return [traj.pose(i) for i in range(1, min(n_frames, len(traj) - 1) + 1)]


def _run(sim, poses, cap_s=None):
    """Per-frame wall times, positions and diagnostics; stops at the cap."""
    t_start = time.perf_counter()
    deadline = None if cap_s is None else t_start + cap_s
    stop = (lambda: time.perf_counter() > deadline) if deadline else None
    out, cpu = [], []
    for pose in poses:
        c0 = time.process_time()
        frame = sim.step(pose, should_stop=stop)
        cpu.append(time.process_time() - c0)
        out.append(frame)
        if deadline and time.perf_counter() > deadline:
            break
    return out, np.array(cpu)


def _bench_size(n_nodes, solvers, args, poses, say, bar):
    t0 = time.perf_counter()
    from animajaw.skin.mesh_io import choose_face

    model = SkinModel(choose_face(args.face, n_nodes, args.params), "chewing")
    say(f"\n== {model.n_skin} skin nodes ({model.n_free} free), {len(model.network)} springs, "
          f"{len(poses)} chewing frames; setup {time.perf_counter() - t0:.2f} s")
    bar.set_description(f"{n_nodes} nodes: reference", refresh=True)
    reference = SkinSimulator(model, "newton", tol_n=1e-9)
    if reference.rest_through:  # the figures below are of a skin with no anatomical meaning
        say(f"  WARNING: {reference.rest_through} of the {model.n_skin} skin nodes "
            f"{SkinModel.THROUGH_LAYER}")
    ref, _ = _run(reference, poses)
    bar.update(1)
    ref_x = [f.positions_m for f in ref]
    rows = {}
    for name in solvers:
        bar.set_description(f"{n_nodes} nodes: {name}", refresh=True)
        explicit = name not in ("newton", "live", "baked")
        frames = poses[: args.explicit_frames] if explicit else poses
        options = {}
        if name == "baked":  # a bake of this face in chewing mode (args.bakes: {nodes: {mode: file}})
            options["bake"] = getattr(args, "bakes", {}).get(n_nodes, {}).get("chewing")
            if options["bake"] is None:
                bar.update(1)
                say(f"  {name:14s} no bake of this face in chewing mode: skipped")
                continue
        t_setup = time.perf_counter()
        sim = SkinSimulator(model, name, tol_n=args.tol, live_budget=args.live_budget,
                            clock=time.perf_counter, **options)
        setup = time.perf_counter() - t_setup
        got, cpu = _run(sim, frames, args.cap_s if explicit else None)
        wall = np.array([f.diagnostics.wall_s for f in got])
        dev = max(float(np.linalg.norm(f.positions_m - ref_x[i], axis=1).max()) for i, f in enumerate(got))
        done = len(got) == len(frames) and all(f.diagnostics.converged for f in got)
        rows[name] = (wall, dev, done, got, cpu)
        it = np.mean([f.diagnostics.iterations for f in got])
        inner = np.mean([f.diagnostics.inner for f in got])
        res = max((f.diagnostics.residual_n for f in got if np.isfinite(f.diagnostics.residual_n)),
                  default=float("nan"))
        status = "ok" if dev < AGREEMENT_M else "FAIL"
        if name == "baked":  # a fitted model: its own target
            status = f"{'ok' if dev <= BAKED_MAX_M else 'OVER'} (baked target {BAKED_MAX_M * 1e3:g} mm)"
        if name == "live":  # a fixed budget: it trails the moving jaw, settles when it stops
            at_rest = sum(f.diagnostics.converged for f in got)
            status = (f"fixed budget of {sim.live_newton} Newton steps, {args.live_budget} CG iterations: "
                      f"{at_rest}/{len(got)} frames at rest while chewing")
        elif not done:
            status = f"did not reach rest in {args.cap_s:g} s ({len(got)} frames tried)"
        bar.update(1)
        say(f"  {name:14s} frames {len(got):3d}  median {_ms(np.median(wall))} ms  worst "
              f"{_ms(wall.max())} ms  cpu median {np.median(cpu) * 1e3:8.1f} ms  iters {it:7.1f} inner {inner:8.1f}  max residual "
              f"{res:.1e} N  max |x - x_ref| {dev * 1e3:.4f} mm  {status}  (setup {setup:.2f} s)")
    if "newton" in rows:
        base = rows["newton"][0]
        base_cpu = rows["newton"][4]
        for name, (wall, _, done, got, cpu) in rows.items():
            if name == "newton":
                continue
            k = len(wall)
            ratio = np.median(wall) / np.median(base[:k])
            ratio_cpu = np.median(cpu) / np.median(base_cpu[:k])
            note = "" if done or name == "live" else " (lower bound: did not reach rest)"
            say(f"  ratio {name} / newton (medians over the same {k} frames): wall "
                  f"{ratio:.3g}x, cpu {ratio_cpu:.3g}x{note}")
        say(f"  newton cost per 1000 nodes: {np.median(base) * 1e3 / (model.n_skin / 1000):.2f} ms "
              f"wall, {np.median(base_cpu) * 1e3 / (model.n_skin / 1000):.2f} ms cpu")
    if "live" in rows:
        _live_settling(model, poses, args, say)
    return rows


def _live_settling(model, poses, args, say):
    sim = SkinSimulator(model, "live", tol_n=args.tol, live_budget=args.live_budget,
                        clock=time.perf_counter)
    for pose in poses[: min(len(poses), 8)]:
        sim.step(pose)
    hold = poses[min(len(poses), 8) - 1]
    for k in range(1, 31):
        d = sim.step(hold).diagnostics
        if d.residual_n < args.tol:
            say(f"  live: jaw stopped at frame {min(len(poses), 8)}; at rest ({d.residual_n:.1e} N) "
                  f"after {k} more frames of {sim.live_newton} Newton steps, {args.live_budget} CG iterations")
            return
    say(f"  live: not at rest 30 frames after the jaw stopped ({d.residual_n:.1e} N)")


class _NoProgress:
    def update(self, n=1):
        pass

    def set_description(self, text, refresh=True):
        pass

    def close(self):
        pass


def settle(args) -> None:
    """What was not given comes from --full or the quick default."""
    preset = FULL if args.full else QUICK
    for key, value in preset.items():
        if getattr(args, key) is None:
            setattr(args, key, value)


def skin_params(args):
    """The SkinParams of the options (``--bend-modulus``, ``--tissue-stiffness``; defaults where
    left out)."""
    from animajaw.skin.params import SkinParams

    return SkinParams.of(bend_modulus_n_m=args.bend_modulus, tissue_stiffness_n_m3=args.tissue_stiffness)


def run(args, say, progress=None) -> int:
    """Run the benchmark; ``say(line)`` prints the report (the CLI passes ``print``);
    ``progress(total)`` gives a progress bar (update, set_description, close), or None."""
    settle(args)
    sizes, solvers = list(args.sizes), list(args.solvers)
    args.params = skin_params(args)
    poses = _chewing_poses(args.frames)
    say(f"skin bench: rest tolerance max |f| < {args.tol:g} N on every free node, checked "
          f"against a 1e-9 N Newton reference (every node within {AGREEMENT_M * 1e3:g} mm); "
          f"chewing at 30 fps, max hinge {np.rad2deg(max(p.hinge_rad for p in poses)):.1f} deg"
          f", {args.params.terms()}")
    medians = {}
    bar = (progress or (lambda total: _NoProgress()))(len(sizes) * (len(solvers) + 1))
    try:
        for n in sizes:
            rows = _bench_size(n, solvers, args, poses, say, bar)
            if "newton" in rows:
                medians[n] = np.median(rows["newton"][4])
    finally:
        bar.close()
    if len(medians) > 1:
        ns = np.array(sorted(medians))
        ts = np.array([medians[n] for n in ns])
        slope = np.polyfit(np.log(ns), np.log(ts), 1)[0]
        say(f"\nnewton median cpu time ~ nodes^{slope:.2f} over {', '.join(map(str, ns))} nodes")
    return 0
