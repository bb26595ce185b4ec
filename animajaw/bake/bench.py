"""Skin solvers against a 1e-9 N Newton reference at several sizes (``animajaw.skin.bench``), and
the baked skin beside Newton: its accuracy on held-out poses over the whole envelope and on
every frame of the default scene, and its speed on one core, with the ratios.

The bakes come from --bake (once per size and mode) or the cache (``animajaw bake --cache``);
a size or mode without one is skipped with a note. Held-out poses are a uniform Sobol set of
the mode's envelope drawn with a seed of their own (none is a training sample), each brought
to rest by walking from rest as the bake walks its samples; the scene is the default scene at
--scene-fps, each frame in the skin mode the renderer picks (chewing in its chewing part),
newton warm-started frame to frame as a movie's skin is. Benchmarks print figures; they
assert nothing.
"""

from __future__ import annotations

import os
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from animajaw.skin import bench as skin_bench
from animajaw.skin.modes import SkinMode

HELP = "time the skin solvers per frame (the baked skin too), checked against Newton"
DESCRIPTION = (skin_bench.DESCRIPTION + " With --solvers ...,baked (and a bake of the face: --bake "
               "or the cache's) the baked skin is also checked on held-out poses over the whole "
               "envelope and on every frame of the default scene, and timed on one core.")
HELD_OUT_SEED = 9_001
TARGET_MAX_M = skin_bench.BAKED_MAX_M
TARGET_MEAN_M = 5e-5


def add_arguments(parser) -> None:
    from animajaw.argtypes import integer, number
    from animajaw.checks import MAX_FPS, Range

    skin_bench.add_arguments(parser)
    parser.add_argument("--bake", action="append", default=[], type=Path, metavar="FILE",
                        help="a bake file (animajaw bake) for the baked solver; once per size and "
                        "mode (default: the cache's)")
    parser.add_argument("--held-out", type=integer(Range(0, 10_000)), default=60, metavar="N",
                        help="held-out poses per skin mode for the baked skin (default 60)")
    parser.add_argument("--scene-fps", type=number(Range(0.0, MAX_FPS, "fps")), default=30.0,
                        help="frames per second of the default scene for the baked skin (default "
                        "30; 0 skips it)")


def _bakes(sizes, files, params, face_spec=None) -> dict:
    """{requested nodes: {mode: path}} from the files given, else the cache."""
    from animajaw.bake.cache import find_bake
    from animajaw.skin.bake_io import read_record
    from animajaw.skin.mesh_io import choose_face
    from animajaw.skin.model import SkinModel

    given = defaultdict(dict)
    for f in files:
        rec = read_record(f)
        given[rec["nodes"]][rec["mode"]] = f
    out = {}
    for n in sizes:
        face = choose_face(face_spec, n, params)
        out[n] = {}
        for mode in SkinMode:
            path = given.get(face.n_nodes, {}).get(mode) or find_bake(SkinModel(face, mode))
            if path is not None:
                out[n][mode] = path
    return out


def run(args, say, progress=None) -> int:
    skin_bench.settle(args)
    sizes, solvers = list(args.sizes), list(args.solvers)
    args.params = skin_bench.skin_params(args)
    args.bakes = _bakes(sizes, args.bake, args.params, args.face) if "baked" in solvers else {}
    code = skin_bench.run(args, say, progress)
    if "baked" in solvers:
        for n in sizes:
            _baked_report(n, args, say)
    return code


def _one_core():
    """Pin this process to one CPU with one thread in each BLAS/OpenMP pool (a pool of two
    threads on one core spins: 15 ms a frame instead of 2, measured); restored by calling the
    returned function."""
    from threadpoolctl import threadpool_limits

    limits = threadpool_limits(1)
    if not hasattr(os, "sched_setaffinity"):
        return limits.restore_original_limits
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(before)})

    def restore():
        os.sched_setaffinity(0, before)
        limits.restore_original_limits()

    return restore


def _errors(a: np.ndarray, b: np.ndarray):
    d = np.linalg.norm(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), axis=1)
    return float(d.max()), float(d.mean())


def _verdict(worst: float, mean: float) -> str:
    ok = worst <= TARGET_MAX_M and mean <= TARGET_MEAN_M
    return (f"{'ok' if ok else 'OVER'} (targets: max {TARGET_MAX_M * 1e3:g} mm, mean "
            f"{TARGET_MEAN_M * 1e3:g} mm)")


def _baked_report(n_nodes: int, args, say) -> None:
    from animajaw.skin.mesh_io import choose_face
    from animajaw.skin.model import SkinModel
    from animajaw.skin.simulator import SkinSimulator

    bakes = args.bakes.get(n_nodes, {})
    face = choose_face(args.face, n_nodes, args.params)
    say(f"\n== baked skin beside newton, {face.n_nodes} nodes")
    if not bakes:
        say(f"  no bake of this face (make one: animajaw bake --nodes {n_nodes} --mode open --cache; "
            "the same with --mode chewing): skipped")
        return
    sims = {}
    for mode, path in bakes.items():
        model = SkinModel(face, mode)
        sim = SkinSimulator(model, "baked", bake=path, clock=time.perf_counter)
        rec = sim.baked.record
        say(f"  {mode:8s} bake {path}: {rec['samples']} samples, {sim.baked.n_patches} patches, "
            f"{sim.baked.n_modes} components, weights of degree {rec['degree']} ({rec['terms']} "
            f"terms), {os.path.getsize(path) / 1e6:.1f} MB")
        sims[mode] = sim
        _held_out(sim, args.held_out, say)
    _speed(sims, args, say)
    if args.scene_fps > 0:
        _scene(face, sims, args.scene_fps, say)


def _held_out(sim, count: int, say) -> None:
    from animajaw.kinematics.pose import JawPose
    from animajaw.skin.bake_samples import SampleSolver, envelope_poses, plan_from_rest, solve_plan

    if count <= 0:
        return
    model, baked = sim.model, sim.baked
    poses = envelope_poses(baked.envelope(), count, HELD_OUT_SEED, density="uniform")
    plan = plan_from_rest(poses)
    t0 = time.perf_counter()
    solved = solve_plan(SampleSolver(model), plan)
    solve_s = time.perf_counter() - t0
    worst, total, folds, extra_folds = 0.0, 0.0, 0, 0
    for i in range(1, len(plan)):
        pose = JawPose.from_array(plan.poses[i])
        ref = model.compose(model.kinematic_positions(pose), solved[i].x_free)[: model.n_skin]
        got = baked.skin(pose)
        w, m = _errors(got, ref)
        worst, total = max(worst, w), total + m
        f_ref, f_got = baked.folded(ref), baked.folded(got)
        folds += f_ref > 0
        extra_folds += f_got > 0 and f_ref == 0
    mean = total / count
    say(f"  {model.mode:8s} held-out poses ({count}, uniform over the envelope, none in the "
        f"training set; newton {solve_s:.0f} s): max {worst * 1e3:.3f} mm, mean {mean * 1e3:.4f} mm "
        f"{_verdict(worst, mean)}; folded: newton {folds} poses, baked where newton has none "
        f"{extra_folds}")


def _speed(sims: dict, args, say) -> None:
    from animajaw.kinematics.pose import JawPose
    from animajaw.skin.simulator import SkinSimulator

    restore = _one_core()
    try:
        for mode, sim in sims.items():
            poses = [JawPose.from_array(p) for p in
                     skin_bench_poses(sim.baked.envelope(), max(args.frames, 30))]
            for p in poses[:5]:
                sim.baked.skin(p)
            t_skin, t_display, t_fit = [], [], []
            for p in poses:
                t0 = time.perf_counter()
                skin = sim.baked.skin(p)
                t1 = time.perf_counter()
                sim.baked.folded(skin)
                t_display.append(time.perf_counter() - t0)
                t_skin.append(t1 - t0)
                t0 = time.perf_counter()
                sim.baked.fitted(p)
                t_fit.append(time.perf_counter() - t0)
            newton = SkinSimulator(sim.model, "newton", tol_n=args.tol, clock=time.perf_counter)
            t_newton = [newton.step(p).diagnostics.wall_s for p in poses[: min(len(poses), 10)]]
            med, med_n = float(np.median(t_skin)), float(np.median(t_newton))
            polish = sim.baked.polish
            parts = (f"the fit {np.median(t_fit) * 1e3:.3f} ms, the polish of "
                     f"{polish.nodes.size} nodes the rest; " if polish is not None else "no polish; ")
            say(f"  {mode:8s} speed on one core: baked {med * 1e3:.3f} ms a frame (median of "
                f"{len(poses)}, worst {max(t_skin) * 1e3:.3f}; {parts}with the fold count "
                f"{np.median(t_display) * 1e3:.3f}), newton {med_n * 1e3:.1f} ms: newton / baked "
                f"{med_n / med:.0f}x")
    finally:
        restore()


def skin_bench_poses(envelope, count: int) -> np.ndarray:
    """``count`` poses spread over ``envelope`` (uniform Sobol points), for timing."""
    from animajaw.skin.bake_samples import envelope_poses

    return envelope_poses(envelope, count, HELD_OUT_SEED + 1, density="uniform")


def _scene(face, sims: dict, fps: float, say) -> None:
    from animajaw.motions.registry import default_scene
    from animajaw.render.skinstream import mode_for
    from animajaw.skin.model import SkinModel
    from animajaw.skin.simulator import SkinSimulator

    if set(sims) != set(SkinMode):
        say("  default scene: needs the bakes of both skin modes: skipped")
        return
    traj = default_scene()
    t = np.arange(traj.t_s[0], traj.t_s[-1] + 1e-9, 1.0 / fps)
    parts = traj.meta.get("parts", [])

    def kind_at(ts):  # parts: (motion, start_s, end_s, kind)
        return next((p[3] for p in parts if p[1] - 1e-9 <= ts <= p[2] + 1e-9), "")

    newton = {m: SkinSimulator(SkinModel(face, m), "newton") for m in sims}
    worst, total, count, by, extra_folds = 0.0, 0.0, 0, defaultdict(int), 0
    t0 = time.perf_counter()
    for ts in t:
        pose = traj.pose_at(ts)
        mode = mode_for("auto", kind_at(ts), pose.hinge_rad)
        ref = newton[mode].step(pose)
        skin, folded, solver = sims[mode].skin_at(pose)
        by[f"{mode} {solver}"] += 1
        w, m = _errors(skin, ref.positions_m[: face.n_nodes])
        worst, total, count = max(worst, w), total + m, count + 1
        extra_folds += folded > 0 and ref.diagnostics.folded == 0
    mean = total / max(count, 1)
    made = ", ".join(f"{k} {v}" for k, v in sorted(by.items()))
    say(f"  default scene, every frame at {fps:g} fps ({count} frames: {made}; newton "
        f"{time.perf_counter() - t0:.0f} s): max {worst * 1e3:.3f} mm, mean {mean * 1e3:.4f} mm "
        f"{_verdict(worst, mean)}; baked folds where newton has none: {extra_folds} frames")
