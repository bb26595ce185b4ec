"""The bake: plan the samples, solve them as Dask tasks, keep each as it arrives, fit, write.

``run_bake(face, mode, out, ...)``:

1. the sample plan over the pose envelope (``skin.bake_samples.plan_samples``) and the
   bake's provenance (``skin.baked.provenance``);
2. the sample store beside ``out`` (``store``): samples solved by an earlier, interrupted run
   of the same bake are taken from it;
3. every other sample is one task on Dask distributed: a ``LocalCluster`` of ``workers``
   processes (one thread each) on this machine by default, or the cluster behind
   ``scheduler`` (``tcp://HOST:PORT``), through the same ``Client`` either way. A sample's
   task takes its parent's solved state (the sample it is walked from) as an argument, so
   Dask runs the walks in order and moves the states between workers; the face is scattered
   to the workers once. Each result is written to the store as it arrives (progress bar);
4. the fit (``skin.baked.fit_baked``) of every converged sample, folded by the face's mirror
   symmetry where it has one (``skin.mirror.face_mirror``), written to ``out`` with its
   record; the store is removed unless ``keep_samples``.

The tasks are pure, so a bake gives the same samples, hence the same model, on any number
of workers. A failed task fails its walk's descendants too; the bake then stops with an
error after keeping everything solved.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from animajaw.errors import AnimajawError
from animajaw.kinematics.envelope import PHYSIOLOGICAL, PoseEnvelope
from animajaw.kinematics.pose import JawPose
from animajaw.skin.bake_io import save_bake
from animajaw.skin.bake_samples import (SAMPLE_TOL_N, WALK_TOL_N, SolvedSample, WalkSteps,
                                        envelope_for_mode, envelope_record, plan_samples)
from animajaw.skin.bake_record import provenance
from animajaw.skin.baked import BakedSkin, fit_baked
from animajaw.skin.mirror import face_mirror
from animajaw.skin.model import SkinModel
from animajaw.skin.modes import SkinMode

from animajaw.bake.store import SampleStore, store_for

log = logging.getLogger(__name__)
#: Samples a bake solves by default, per skin mode (the rest pose included): 500 open samples of
#: the default head at 5,211 nodes hold the targets with a margin (largest held-out miss 0.047 mm;
#: 400 at 20,611 nodes 0.025 mm; 200 chewing at 5,211 0.018 mm, measured by ``animajaw bench
#: skin``).
DEFAULT_SAMPLES = {SkinMode.OPEN: 500, SkinMode.CHEWING: 200}
CONNECT_TIMEOUT_S = 10.0


class BakeError(AnimajawError, RuntimeError):
    """A bake could not finish (its solved samples are kept)."""


@dataclass(frozen=True)
class BakeResult:
    """What a bake did: the model and its file; samples planned, taken from the store,
    solved now; wall seconds of this run (solving, and fitting); workers; the sum of the
    tasks' own seconds; Newton solves; samples that did not converge (left out of the fit)."""

    model: BakedSkin
    path: Path
    samples: int
    resumed: int
    solved: int
    wall_s: float
    fit_s: float
    workers: int
    task_s: float
    solves: int
    unconverged: int

    @property
    def per_sample_s(self) -> float:
        """Wall seconds per sample solved in this run."""
        return self.wall_s / self.solved if self.solved else float("nan")


def plan_record(prov: dict, samples: int, seed: int, steps: WalkSteps) -> dict:
    """What a sample store belongs to: the provenance and the plan."""
    return dict(prov, samples=samples, seed=seed, steps=steps.as_dict(),
                walk_tol_n=WALK_TOL_N, sample_tol_n=SAMPLE_TOL_N)


def _client(scheduler: str | None, workers: int | None):
    """(client, cluster or None, worker count)."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise BakeError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc})")
        count = len(client.scheduler_info().get("workers", {}))
        return client, None, count
    count = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster, count


def _check_rest(model: SkinModel) -> None:
    """BakeError for a face whose rest state the skin model does not hold: skin pushed through
    its inner layer (``SkinModel.through_inner_layer``), which every sample would inherit."""
    from animajaw.skin.simulator import SkinSimulator

    through = SkinSimulator(model, "newton", warn_through=False).rest_through  # said below
    if through:
        raise BakeError(f"{model.face.source}, {model.mode} mode: {through} of its {model.n_skin} "
                        f"skin nodes {SkinModel.THROUGH_LAYER}; a bake would fit a skin with no "
                        "anatomical meaning")


def run_bake(face, mode: str, out, samples: int | None = None, scheduler: str | None = None,
             workers: int | None = None, seed: int = 0, steps: WalkSteps = WalkSteps(),
             envelope: PoseEnvelope = PHYSIOLOGICAL, progress: bool = True,
             keep_samples: bool = False, lower_lip: str = "sealed", on_sample=None,
             clock=time.perf_counter) -> BakeResult:
    """Bake ``face`` in skin ``mode`` to ``out`` (see the module docstring); ``samples``:
    ``DEFAULT_SAMPLES`` of the mode when None. ``on_sample``
    (optional) is called with each newly solved sample after it is stored."""
    out = Path(out)
    model = SkinModel(face, mode, lower_lip=lower_lip)
    _check_rest(model)
    samples = DEFAULT_SAMPLES[model.mode] if samples is None else samples
    env = envelope_for_mode(envelope, mode)
    prov = provenance(model, envelope_record(env))
    plan = plan_samples(env, samples, seed, steps)
    plan_rec = plan_record(prov, samples, seed, steps)
    store = SampleStore(store_for(out))
    store.check(plan_rec)
    done = store.solved(samples)
    resumed = len(done)
    todo = [int(i) for i in plan.order if int(i) not in done]
    t0 = clock()
    n_workers = 0
    if todo:
        log.info("bake: %d samples to solve (%d kept from an earlier run)", len(todo), resumed)
        client, cluster, n_workers = _client(scheduler, workers)  # before anything is written
        try:
            store.open(plan_rec)
            _solve(client, face, model, prov["face_hash"], plan, done, todo, store, progress,
                   on_sample)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    wall = clock() - t0
    t1 = clock()
    kept = [i for i in range(samples) if done[i].converged]
    unconverged = samples - len(kept)
    if unconverged:
        log.warning("bake: %d of %d samples did not reach %g N; left out of the fit",
                    unconverged, samples, SAMPLE_TOL_N)
    skins = np.stack([_skin(model, plan.poses[i], done[i].x_free) for i in kept])
    record = dict(plan_rec, unconverged=unconverged,
                  solves=int(sum(s.solves for s in done.values())),
                  task_s=float(sum(s.wall_s for s in done.values())))
    baked = fit_baked(record, plan.poses[kept], skins, _skin(model, plan.poses[0], done[0].x_free),
                      face.triangles, mirror=face_mirror(face, env))
    fit_s = clock() - t1
    baked.record.update(fit_s=fit_s)
    save_bake(out, baked, plan.poses[kept])
    if not keep_samples:
        store.remove()
    return BakeResult(baked, out, samples, resumed, len(todo), wall, fit_s, n_workers,
                      float(sum(done[i].wall_s for i in todo)),
                      int(sum(done[i].solves for i in todo)), unconverged)


def _skin(model: SkinModel, pose: np.ndarray, x_free: np.ndarray) -> np.ndarray:
    kin = model.kinematic_positions(JawPose.from_array(pose))
    return model.compose(kin, x_free)[: model.n_skin]


def _solve(client, face, model, face_key: str, plan, done: dict, todo: list,
           store: SampleStore, progress: bool, on_sample) -> None:
    """Solve the ``todo`` samples on Dask, storing each as it arrives."""
    from distributed import as_completed

    from animajaw.bake import worker

    bar = None
    try:
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(plan), initial=len(done), desc=f"bake {model.mode}",
                       unit="sample")
        face_f = client.scatter(face, broadcast=True)
        args = (face_f, face_key, model.mode, model.lower_lip, (WALK_TOL_N, SAMPLE_TOL_N))
        futures, stored = {}, {}
        for i in todo:
            p = int(plan.parent[i])
            if p < 0:
                futures[i] = client.submit(worker.solve_rest, *args, pure=False)
                continue
            if p not in futures and p not in stored:  # a parent kept from an earlier run
                stored[p] = client.scatter(done[p])
            start = futures.get(p, stored.get(p))
            futures[i] = client.submit(worker.solve_walk, *args, i, plan.poses[p], start,
                                       plan.poses[i], plan.steps, pure=False)
        failed = []
        for fut in as_completed(list(futures.values())):
            try:
                sample: SolvedSample = fut.result()
            except Exception as exc:  # a task's own error (Dask re-raises it here)
                failed.append(exc)
                continue
            finally:
                fut.release()
            store.write(sample)
            done[sample.index] = sample
            if on_sample is not None:
                on_sample(sample)
            if bar is not None:
                bar.update(1)
        futures.clear()
        stored.clear()
        if failed:
            raise BakeError(f"{len(failed)} sample(s) failed ({type(failed[0]).__name__}: "
                            f"{failed[0]}); the {len(done)} solved are kept in {store.folder}: "
                            "run the same bake again to resume")
    finally:
        if bar is not None:
            bar.close()
