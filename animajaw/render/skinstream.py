"""Skin at rest for a stream of poses: one ``SkinSimulator`` per skin mode, warm-started frame to
frame, so each source (commanded, read-back) keeps its own stream.

Mode "auto" follows the motion's parts when they are known: the paper's chewing mode (lips
rigid, mouth kept closed) inside a part that is a chew (its kind), as long as the jaw stays in
the range that mode is made for (``CHEWING_MAX_HINGE_RAD``: a sealed mouth cannot open wider), the
open mode (lips solved) elsewhere; without parts, the open mode throughout. Solver "newton" brings every frame to rest
(files); "live" spends a fixed budget per frame (the live window); "baked" reads it off the
face's bake for that mode (``FaceModels`` holds the bakes; poses outside a bake's envelope,
and modes without one when a ``fallback`` is given, go to the fallback solver). Each state
says which solver made it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animajaw.kinematics.pose import JawPose
from animajaw.skin.baked import BakedSkin, BakeMissing, baked_for
from animajaw.skin.face import Face
from animajaw.motions.shapes import MotionName
from animajaw.skin.model import CHEWING_MAX_HINGE_RAD, SkinModel
from animajaw.skin.modes import SkinMode
from animajaw.skin.simulator import SkinSimulator

MODES = ("auto", *SkinMode)  # "auto": by the motion's parts
DEFAULT_NODES = 3000


@dataclass(frozen=True)
class SkinState:
    """One rendered instant of one source: skin (n, 3) m, bones {name: (k, 3) m}, the pose, the
    skin mode used, how many skin triangles are turned over (0: connected) and the solver that
    made the skin."""

    pose: JawPose
    skin_m: np.ndarray
    bones_m: dict
    mode: str
    folded: int = 0
    solver: str = ""


class FaceModels:
    """The face, its skin models and their bakes, built once and shared by every stream of a
    render. ``bakes``: {mode: a ``BakedSkin`` or its file}, each checked against its model
    when first used (``baked.BakeMismatch`` for one made for another face, mode or version)."""

    def __init__(self, n_nodes: int = DEFAULT_NODES, face: Face | None = None, bakes=None):
        self.face = face if face is not None else Face.default(n_nodes)
        self._models: dict[str, SkinModel] = {}
        self._bakes = dict(bakes or {})
        self._sources = dict(self._bakes)  # as given: a file, or a BakedSkin

    def model(self, mode: str) -> SkinModel:
        if mode not in self._models:
            self._models[mode] = SkinModel(self.face, mode)
        return self._models[mode]

    def bake(self, mode: str):
        """The ``BakedSkin`` of ``mode``, or None when there is none."""
        bake = self._bakes.get(mode)
        if bake is None or isinstance(bake, BakedSkin):
            return bake
        self._bakes[mode] = baked_for(self.model(mode), bake)
        return self._bakes[mode]

    def add_bake(self, mode: str, bake) -> None:
        self._bakes[mode] = self._sources[mode] = bake

    def bake_modes(self) -> tuple:
        """The skin modes that have a bake."""
        return tuple(m for m, b in self._bakes.items() if b is not None)

    def bake_source(self, mode: str):
        """The bake of ``mode`` as it was given (its file, or a ``BakedSkin``): what another
        process needs to build the same models (``render.parallel``)."""
        return self._sources[mode]

    def has_bake(self, mode: str) -> bool:
        return self._bakes.get(mode) is not None


def modes_of(mode: str) -> tuple:
    """The skin modes a stream under setting ``mode`` can use."""
    return tuple(SkinMode) if mode == "auto" else (SkinMode(mode),)


def find_bakes(models: FaceModels, mode: str, files=()) -> list[str]:
    """Give ``models`` a bake for every skin mode that setting ``mode`` uses: the ``files``
    given (each for the mode its record names), else the one in the cache
    (``animajaw.bake.cache``). Returns the modes left without one."""
    from animajaw.bake.cache import find_bake
    from animajaw.skin.bake_io import read_record

    given = {read_record(f)["mode"]: f for f in files}
    missing = []
    for m in modes_of(mode):
        path = given.get(m) or find_bake(models.model(m))
        if path is None:
            missing.append(m)
        else:
            models.add_bake(m, path)
    return missing


def mode_for(mode: str, part: str, hinge_rad: float = 0.0) -> SkinMode:
    """The skin mode for a frame at ``hinge_rad`` in a motion part of kind ``part`` (a
    ``MotionName`` value, "" unknown) under setting ``mode``."""
    if mode not in MODES:
        raise ValueError(f"mode = {mode!r}: expected one of {MODES}")
    if mode != "auto":
        return SkinMode(mode)
    chewing = part == MotionName.CHEW and hinge_rad <= CHEWING_MAX_HINGE_RAD
    return SkinMode.CHEWING if chewing else SkinMode.OPEN


class SkinStream:
    """Steps the skin through the poses of one source. ``step(pose, part)`` -> SkinState."""

    def __init__(self, models: FaceModels, mode: str = "auto", solver: str = "newton",
                 live_budget: int = 20, tol_n: float = 1e-5, fallback: str | None = None):
        mode_for(mode, "")  # validate early
        self.models = models
        self.mode = mode
        self.solver = solver
        self.fallback = fallback
        self.live_budget = live_budget
        self.tol_n = tol_n
        self._sims: dict[str, SkinSimulator] = {}

    def _sim(self, mode: str) -> SkinSimulator:
        if mode not in self._sims:
            model = self.models.model(mode)
            options = dict(tol_n=self.tol_n, live_budget=self.live_budget)
            if self.solver != "baked":
                sim = SkinSimulator(model, self.solver, **options)
            elif self.models.has_bake(mode):
                sim = SkinSimulator(model, "baked", bake=self.models.bake(mode),
                                    fallback=self.fallback or "newton", **options)
            elif self.fallback:
                sim = SkinSimulator(model, self.fallback, **options)
            else:
                raise BakeMissing(f"no bake of {self.models.face.source} ({self.models.face.n_nodes} "
                                   f"nodes) in {mode} mode: make one with animajaw bake --mode {mode} "
                                   "--cache (or give its file with --bake)")
            self._sims[mode] = sim
        return self._sims[mode]

    def step(self, pose: JawPose, part: str = "") -> SkinState:
        mode = mode_for(self.mode, part, pose.hinge_rad)
        sim = self._sim(mode)
        skin, folded, solver = sim.skin_at(pose)
        return SkinState(pose, skin, sim.model.bone_positions(pose), mode, folded, solver)

    def rest(self) -> SkinState:
        """The settled rest state (no step taken)."""
        sim = self._sim(mode_for(self.mode, ""))
        n = sim.model.n_skin
        return SkinState(JawPose(), sim.rest_m[:n].copy(), sim.model.bone_positions(JawPose()),
                         sim.model.mode, 0, sim.solver_name)
