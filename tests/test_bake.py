"""The bake: the baked skin against independent Newton solves of held-out poses, the same model
from one and from two Dask workers, resuming an interrupted bake, refusing a bake made for
anything else, and the baked solver in the simulator and the renderer's streams."""

from __future__ import annotations

import numpy as np
import pytest

from animajaw.bake.engine import run_bake
from animajaw.bake.store import SampleStore, store_for
from animajaw.kinematics.pose import JawPose
from animajaw.skin.bake_io import read_record
from animajaw.kinematics.envelope import PHYSIOLOGICAL
from animajaw.skin.bake_samples import (SampleSolver, envelope_for_mode, envelope_poses,
                                        plan_from_rest, plan_samples, solve_plan)
from animajaw.skin.bake_record import BakeMismatch, check_provenance, expected_provenance
from animajaw.skin.face import Face
from animajaw.skin.model import SkinModel
from animajaw.skin.params import SkinParams
from animajaw.skin.simulator import SkinSimulator

#: A small face whose chewing mode a quick bake fits well (at 700 and 900 nodes the coarse skin
#: under the chin changes by millimetres between nearby poses; measured).
NODES = 1500
MODE = "chewing"
#: The quick bake of the error-bound test, and the smaller ones of the engine's tests.
QUICK_SAMPLES = 200
SMALL_SAMPLES = 24
#: What the quick bake holds on held-out poses of this face (measured 0.372 / 0.0021 mm with
#: the mirror fold, 0.271 mm without: this face's rest state is smooth across tx = 0; the
#: product's targets, 0.3 mm and 0.05 mm, are for the full bakes at 5k and 20k nodes of the
#: default head and printed by animajaw bench skin).
QUICK_MAX_M = 4e-4
QUICK_MEAN_M = 5e-5


@pytest.fixture(scope="module")
def face():
    return Face.procedural(NODES)


@pytest.fixture(scope="module")
def model(face):
    return SkinModel(face, MODE)


@pytest.fixture(scope="module")
def quick_bake(face, tmp_path_factory):
    out = tmp_path_factory.mktemp("bake") / "quick.npz"
    return run_bake(face, MODE, out, samples=QUICK_SAMPLES, workers=2, progress=False)


@pytest.fixture(scope="module")
def small_bakes(face, tmp_path_factory):
    """The same small bake on a LocalCluster of one worker and on a cluster of two reached
    through its scheduler's address (what --scheduler does)."""
    from distributed import LocalCluster

    folder = tmp_path_factory.mktemp("small")
    out = {1: run_bake(face, MODE, folder / "w1.npz", samples=SMALL_SAMPLES, workers=1,
                       progress=False)}
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        out[2] = run_bake(face, MODE, folder / "w2.npz", samples=SMALL_SAMPLES,
                          scheduler=cluster.scheduler_address, progress=False)
    return out


@pytest.mark.parametrize("mode", ["open", "chewing"])
def test_every_sample_is_walked_straight_from_rest(mode):
    """Each sample's walk starts at rest (never at a neighbouring sample: where two rest states
    hold at one pose, which one a walk ends in depends on where it came from), the samples are
    distinct poses inside the mode's envelope, spread over its whole hinge range."""
    env = envelope_for_mode(PHYSIOLOGICAL, mode)
    count = 33
    plan = plan_samples(env, count, seed=3)
    assert len(plan) == count and np.array_equal(plan.poses[0], np.zeros(6))
    assert list(plan.parent) == [-1] + [0] * (count - 1) and plan.order[0] == 0
    assert sorted(plan.order) == list(range(count))
    for i in range(1, count):
        assert env.contains(JawPose.from_array(plan.poses[i]), tol=1e-9), plan.poses[i]
        assert plan.walk_length(i) == int(np.ceil(np.max(np.abs(plan.poses[i]) / plan.steps.scale())))
    gaps = np.abs(plan.poses[:, None, :] - plan.poses[None, :, :]).max(axis=2)
    assert gaps[~np.eye(count, dtype=bool)].min() > 1e-6
    hinges = plan.poses[1:, 0]
    assert hinges.max() - hinges.min() > 0.8 * (env.hinge_rad[1] - env.hinge_rad[0])
    with pytest.raises(ValueError, match="count = 0"):
        plan_samples(env, 0)


def test_a_sample_is_the_state_a_finer_walk_from_rest_reaches(model):
    """A sample's state is the rest state at its pose that opening straight to it reaches:
    walking the same line in steps half as large ends in the same state (to well under a
    micrometre), and it is not the rest state's (the pose does move the skin)."""
    from animajaw.skin.bake_samples import WalkSteps

    env = envelope_for_mode(PHYSIOLOGICAL, MODE)
    plan = plan_samples(env, 4, seed=5)
    solver = SampleSolver(model)
    solved = solve_plan(solver, plan)
    assert all(s.converged for s in solved)
    i = int(np.argmax([plan.walk_length(k) for k in range(len(plan))]))
    half = WalkSteps(*(v / 2 for v in plan.steps.as_dict().values()))
    finer = solver.walk(i, np.zeros(6), solved[0].x_free, plan.poses[i], half)
    assert finer.converged and finer.solves >= 2 * solved[i].solves - 1
    gap = np.linalg.norm((finer.x_free - solved[i].x_free).reshape(-1, 3), axis=1).max()
    assert gap < 1e-6, gap
    moved = np.linalg.norm((solved[i].x_free - solved[0].x_free).reshape(-1, 3), axis=1).max()
    assert moved > 1e-3


def test_quick_bake_is_within_its_bound_on_held_out_poses(quick_bake, model):
    """Poses drawn uniformly from the chewing envelope with a seed of their own (none is a
    training sample), each walked from rest and brought to rest by Newton in this process:
    the baked skin is within the bound at every node of every pose, and no triangle turns
    over where Newton's does not."""
    baked = quick_bake.model
    env = baked.envelope()
    poses = envelope_poses(env, 24, seed=4242, density="uniform")
    training = read_record(quick_bake.path)
    assert training["samples"] == QUICK_SAMPLES
    with np.load(quick_bake.path) as data:
        trained = data["sample_poses"]
    assert np.abs(trained[None, :, :] - poses[:, None, :]).max(axis=2).min() > 1e-6
    plan = plan_from_rest(poses)
    solved = solve_plan(SampleSolver(model), plan)
    worst, means = 0.0, []
    for i in range(1, len(plan)):
        pose = JawPose.from_array(plan.poses[i])
        assert solved[i].converged
        ref = model.compose(model.kinematic_positions(pose), solved[i].x_free)[: model.n_skin]
        got = baked.skin(pose)
        d = np.linalg.norm(got - ref, axis=1)
        worst = max(worst, float(d.max()))
        means.append(float(d.mean()))
        assert baked.folded(got) == 0 or baked.folded(ref) > 0
    assert worst <= QUICK_MAX_M, worst
    assert np.mean(means) <= QUICK_MEAN_M
    # and the model really moves: the poses open the jaw by centimetres at the chin
    moved = np.linalg.norm(baked.skin(JawPose.from_array(poses[0])) - baked.rest_skin_m, axis=1)
    assert moved.max() > 2e-3


def test_the_bake_records_what_it_was_made_from(quick_bake, face):
    rec = read_record(quick_bake.path)
    for key in ("face", "face_hash", "nodes", "mode", "lower_lip", "params", "envelope", "version"):
        assert key in rec
    assert rec["nodes"] == face.n_nodes and rec["mode"] == MODE
    assert rec["params"]["bend_modulus_n_m"] == SkinParams().bend_modulus_n_m
    assert rec["envelope"]["hinge_rad"][1] == pytest.approx(np.radians(18.0))
    assert quick_bake.samples == QUICK_SAMPLES and quick_bake.unconverged == 0
    assert not store_for(quick_bake.path).exists()  # the samples are removed after the fit


def test_two_workers_give_the_same_model_as_one(small_bakes):
    one, two = small_bakes[1].model, small_bakes[2].model
    assert small_bakes[1].workers == 1 and small_bakes[2].workers == 2
    for name in ("mean", "basis", "coef", "rest_skin_m"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
    pose = JawPose(0.2, (0.002, -0.004, 0.006), (0.004, 0.002))
    assert np.array_equal(one.skin(pose), two.skin(pose))


def test_an_interrupted_bake_keeps_its_samples_and_resumes(face, small_bakes, tmp_path):
    out = tmp_path / "resumed.npz"
    stop_after = 8

    class Killed(Exception):
        pass

    seen = []

    def kill(sample):
        seen.append(sample.index)
        if len(seen) == stop_after:
            raise Killed

    with pytest.raises(Killed):
        run_bake(face, MODE, out, samples=SMALL_SAMPLES, workers=2, progress=False, on_sample=kill)
    assert not out.exists()
    kept = SampleStore(store_for(out)).solved(SMALL_SAMPLES)
    assert set(kept) == set(seen)
    again = run_bake(face, MODE, out, samples=SMALL_SAMPLES, workers=2, progress=False)
    assert again.resumed == stop_after and again.solved == SMALL_SAMPLES - stop_after
    ref = small_bakes[1].model
    assert np.array_equal(again.model.basis, ref.basis)
    assert np.array_equal(again.model.coef, ref.coef)


def test_a_store_of_another_plan_is_refused_in_one_line(face, tmp_path):
    store = SampleStore(store_for(tmp_path / "b.npz"))
    prov = expected_provenance(SkinModel(face, MODE))
    store.open(dict(prov, samples=10))
    store.open(dict(prov, samples=10))  # the same plan: resumed
    with pytest.raises(BakeMismatch) as err:
        store.open(dict(prov, samples=11))
    text = str(err.value)
    assert "\n" not in text and "samples 10 (stored) against 11 (here)" in text, text


def test_a_bake_made_for_anything_else_is_refused_in_one_line(quick_bake, face):
    path = quick_bake.path
    other_params = Face.procedural(NODES, params=SkinParams(bend_modulus_n_m=5e-4))
    cases = {
        "mode 'chewing' (bake) against 'open'": SkinModel(face, "open"),
        "params bend_modulus_n_m 0.0007 (bake) against 0.0005": SkinModel(other_params, MODE),
        "face 'procedural head, 1500 nodes requested' (bake) against 'procedural head, 1400": SkinModel(
            Face.procedural(1400), MODE),
    }
    for phrase, other in cases.items():
        with pytest.raises(BakeMismatch) as err:
            SkinSimulator(other, "baked", bake=path)
        text = str(err.value)
        assert "\n" not in text and phrase in text and str(path) in text, text
    newer = dict(read_record(path), version="99.0")
    with pytest.raises(BakeMismatch, match=r"version '99.0' \(bake\) against"):
        check_provenance(newer, expected_provenance(SkinModel(face, MODE)))


def test_the_baked_solver_reads_the_bake_and_falls_back_outside_it(quick_bake, model):
    sim = SkinSimulator(model, "baked", bake=quick_bake.path)
    ref = SkinSimulator(model, "newton")
    inside = JawPose(0.15, (0.001, -0.004, 0.007), (0.003, 0.001))
    assert sim.in_bake(inside)
    frame = sim.step(inside)
    assert frame.diagnostics.solver == "baked" and frame.diagnostics.iterations == 0
    expect = ref.step(inside).positions_m
    assert np.linalg.norm(frame.positions_m - expect, axis=1).max() < QUICK_MAX_M
    # the anchors are the model's own kinematics, exactly
    n = model.n_skin
    assert np.array_equal(frame.positions_m[n:], model.kinematic_positions(inside)[n:])
    outside = JawPose(0.2)  # 11.5 degrees with no forward translation: off the condylar path
    assert not sim.in_bake(outside)
    far = sim.step(outside)
    assert far.diagnostics.solver == "newton" and far.diagnostics.converged
    walk = SkinSimulator(model, "newton")
    for f in np.linspace(0.0, 1.0, 6)[1:]:
        want = walk.step(JawPose(f * 0.2))
    assert np.linalg.norm(far.positions_m - want.positions_m, axis=1).max() < 1e-5
    skin, folded, solver = sim.skin_at(inside)
    assert solver == "baked" and folded == 0 and skin.shape == (n, 3)


def test_streams_say_which_solver_made_the_skin(quick_bake, face):
    from animajaw.render.output import skin_label
    from animajaw.render.skinstream import FaceModels, SkinStream
    from animajaw.skin.baked import BakeMissing

    models = FaceModels(face=face, bakes={MODE: quick_bake.path})
    stream = SkinStream(models, "auto", "baked", fallback="newton")
    chew = stream.step(JawPose(0.1, (0.0, -0.002, 0.004)), "chew")
    assert (chew.mode, chew.solver) == ("chewing", "baked")
    assert skin_label(chew) == "chewing, baked"
    other = stream.step(JawPose(0.1, (0.0, -0.002, 0.004)), "eat")  # open mode: no bake
    assert (other.mode, other.solver) == ("open", "newton")
    strict = SkinStream(models, "auto", "baked")
    with pytest.raises(BakeMissing, match="no bake of .* in open mode"):
        strict.step(JawPose(0.1), "eat")


def test_the_cache_finds_a_bake_of_its_face_and_mode(quick_bake, face, tmp_path, monkeypatch):
    from animajaw.bake.cache import CACHE_ENV, cached_path, find_bake

    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    model = SkinModel(face, MODE)
    assert find_bake(model) is None
    path = cached_path(model)
    path.parent.mkdir(parents=True)
    path.write_bytes(quick_bake.path.read_bytes())
    assert find_bake(model) == path
    assert find_bake(SkinModel(face, "open")) is None
    # a file under the open mode's name holding the chewing bake is not handed out
    wrong = cached_path(SkinModel(face, "open"))
    wrong.write_bytes(quick_bake.path.read_bytes())
    assert find_bake(SkinModel(face, "open")) is None


def test_a_killed_bake_command_resumes_where_it_stopped(tmp_path):
    """`animajaw bake` killed with SIGKILL mid-way keeps every sample it had stored; the same
    command then solves only the rest and writes the bake."""
    import subprocess
    import sys
    import time

    out = tmp_path / "k.npz"
    cmd = [sys.executable, "-m", "animajaw", "bake", "--face", "procedural", "--nodes", str(NODES), "--mode", MODE,
           "--samples", str(SMALL_SAMPLES), "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    store = store_for(out)
    deadline = time.monotonic() + 240
    try:
        while len(list(store.glob("s*.npz"))) < 5:
            assert proc.poll() is None and time.monotonic() < deadline, "the bake ended first"
            time.sleep(0.1)
    finally:
        proc.kill()
        proc.wait()
    kept = len(SampleStore(store).solved(SMALL_SAMPLES))
    assert 5 <= kept < SMALL_SAMPLES and not out.exists()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"({kept} from the store, {SMALL_SAMPLES - kept} solved now)" in done.stdout
    assert read_record(out)["samples"] == SMALL_SAMPLES and not store.exists()


def test_simulate_refuses_a_bake_of_another_face_in_one_line(quick_bake, tmp_path, capsys):
    from animajaw.cli import main

    code = main(["simulate", "chewing", "--face", "procedural", "--nodes", "1400", "--mode", MODE, "--frames", "2",
                 "--solver", "baked", "--bake", str(quick_bake.path), "--out", str(tmp_path / "s.npz")])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1, err
    assert "made for another skin: face 'procedural head, 1500 nodes requested' (bake)" in err
    assert not (tmp_path / "s.npz").exists()
    code = main(["simulate", "chewing", "--face", "procedural", "--nodes", str(NODES), "--mode", MODE, "--frames", "3",
                 "--solver", "baked", "--bake", str(quick_bake.path), "--out", str(tmp_path / "s.npz")])
    out = capsys.readouterr().out
    assert code == 0 and "solver baked (frames: baked 3)" in out
    data = np.load(tmp_path / "s.npz")
    assert list(data["diag_solver"]) == ["baked"] * 3 and str(data["solver"]) == "baked"


def test_the_demo_and_the_window_use_a_bake_when_the_cache_has_one(tmp_path, monkeypatch):
    """With a bake of the default face (here a small one at its coarsest level, standing in
    for BAKED_NODES) in the cache for every skin mode used, the demo's movie and the live
    window read the skin off it; without, they keep their own resolution and solver."""
    from animajaw.bake import cache
    from animajaw.render.demo import DEMO_NODES, demo_models
    from animajaw.render.live import VIEWER_NODES, viewer_models

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(cache, "BAKED_NODES", NODES)
    models, solver = viewer_models(None, MODE)
    assert (models.face.n_nodes, solver) == (Face.default(VIEWER_NODES).n_nodes, "live")
    models, solver = demo_models(MODE)
    assert (models.face.n_nodes, solver) == (Face.default(DEMO_NODES).n_nodes, "newton")
    coarse = Face.default(NODES)
    path = cache.cached_path(SkinModel(coarse, MODE))
    path.parent.mkdir(parents=True)
    run_bake(coarse, MODE, path, samples=SMALL_SAMPLES, workers=1, progress=False)
    models, solver = viewer_models(None, MODE)
    assert (models.face.n_nodes, solver) == (coarse.n_nodes, "baked")
    models, solver = demo_models(MODE)
    assert (models.face.n_nodes, solver) == (coarse.n_nodes, "baked")
    _, solver = demo_models("auto")  # the scene needs the open mode's bake too
    assert solver == "newton"


def test_bench_skin_prints_the_baked_skin_beside_newton(quick_bake, capsys):
    """`animajaw bench skin` with the baked solver: its row against the 1e-9 N reference, its
    error on held-out poses against Newton's with the targets, and its time on one core with the
    ratio to Newton's (figures, not asserted timings)."""
    import re

    from animajaw.cli import main

    code = main(["bench", "skin", "--face", "procedural", "--sizes", str(NODES), "--solvers", "newton,baked", "--frames", "3",
                 "--bake", str(quick_bake.path), "--held-out", "3", "--scene-fps", "0"])
    out = capsys.readouterr().out
    assert code == 0, out
    number = r"(\d+(?:\.\d+)?)"
    row = re.search(rf"^  baked\s+frames\s+3\s+median\s+{number} ms.*max \|x - x_ref\| {number} mm\s+ok",
                    out, re.M)
    assert row and float(row.group(2)) < QUICK_MAX_M * 1e3, out
    held = re.search(rf"chewing\s+held-out poses \(3, .*\): max {number} mm, mean {number} mm ok", out)
    assert held and float(held.group(1)) < QUICK_MAX_M * 1e3, out
    assert re.search(rf"chewing\s+speed on one core: baked {number} ms a frame .* newton / baked "
                     rf"{number}x", out), out
    assert "open mode" not in out or "no bake" in out
