"""A patch of the skin brought to rest on its own, every other node held where it is.

``SkinPatch(model, nodes)`` cuts out of a ``SkinModel`` the small problem of its free ``nodes``
(the kinematic ones among them stay kinematic): the nodes themselves, every point a spring of
theirs reaches, and the two rings round them that the bending term's stencil spans (its
gradient at a node reads the Laplacian's rows of the node's ring, and those rows the ring's
ring). The cut keeps the springs with an end among the nodes and the coupling (bending,
tissue) over the rings, renumbered; the points outside the nodes enter as fixed positions. Its forces on the
nodes, its Hessian there and the energy's changes as they move are the whole model's (the
energy's level is not: rows of the Laplacian beyond the first ring miss columns, and those
rows do not change as the nodes move). So a Newton solve of the patch costs what the patch
costs, not what the face does.

Used by the baked skin's polish (``baked.BakedSkin.bind``). Pure numerics.
"""

from __future__ import annotations

import numpy as np

from animajaw.kinematics.pose import JawPose
from animajaw.skin.energy import LayerCoupling, SpringSystem
from animajaw.skin.springs import SpringNetwork


class SkinPatch:
    """The patch of ``model``'s free ``nodes`` (see the module docstring). ``nodes`` (k,):
    the patch's free nodes (skin indices); ``points`` (m,): every skin node the patch reads,
    ``nodes`` first; ``free``: the local indices of ``nodes`` (0..k-1); ``system``: its
    springs and coupling; ``rest(pose, skin)``: the skin with ``nodes`` at rest."""

    def __init__(self, model, nodes, tol_n: float = 1e-5):
        from animajaw.skin.solver_newton import NewtonSolver

        self.model = model
        n = model.n_skin
        self.nodes = np.intersect1d(np.asarray(nodes, dtype=np.int64), model.free)
        net = model.network
        inside = np.zeros(n, dtype=bool)
        inside[self.nodes] = True
        on = lambda idx: (idx < n) & inside[np.minimum(idx, n - 1)]  # noqa: E731
        keep = on(net.a) | on(net.b)
        reach = np.zeros(n, dtype=bool)  # every skin node or anchor (by its node) a spring reaches
        reach[net.a[keep] % n] = True
        reach[net.b[keep] % n] = True
        coupling = model.system.coupling
        if coupling is not None:  # the Laplacian's two rings round the nodes
            lap = coupling.lap
            ring = inside.copy()
            for _ in range(2):
                ring = ring | (abs(lap).T @ ring.astype(float) > 0)
            reach |= ring
        reach[self.nodes] = False
        self.points = np.concatenate([self.nodes, np.flatnonzero(reach)])
        m = self.points.size
        local = np.full(n, -1, dtype=np.int64)
        local[self.points] = np.arange(m)

        def renumber(idx):  # skin i -> local(i); anchor n + i -> m + local(i)
            return np.where(idx < n, local[idx % n], m + local[idx % n])

        sub = SpringNetwork(renumber(net.a[keep]), renumber(net.b[keep]), net.rest_m[keep],
                            net.k_n_m[keep], net.kind[keep], m)
        self.free = np.arange(self.nodes.size)
        self.system = SpringSystem(sub, self.free)
        face = model.face
        self._rest = np.vstack([face.points_m[self.points], face.anchors_m[self.points]])
        if coupling is not None:
            lap_w = coupling.lap[self.points][:, self.points]
            e = np.asarray(face.edges)
            both = (local[e[:, 0]] >= 0) & (local[e[:, 1]] >= 0)
            pts, anchors = face.points_m[self.points], face.anchors_m[self.points]
            self.system.set_coupling(LayerCoupling(lap_w, coupling.area[self.points], pts - anchors,
                                                   anchors, local[e[both]], coupling.modulus,
                                                   coupling.tissue))
        self.newton = NewtonSolver(self, tol_n=tol_n, preconditioner="cholesky")
        self.last = None  # the SolveInfo of the last ``rest``

    def rest_positions(self) -> np.ndarray:
        """(2m, 3) the patch's points and their anchors at rest (what ``NewtonSolver`` reads)."""
        return self._rest.copy()

    def positions(self, pose: JawPose, skin: np.ndarray) -> np.ndarray:
        """(2m, 3) the patch's points where ``skin`` (n, 3) has them, and their anchors at
        ``pose`` (the coupling primed with their turn)."""
        model, pts = self.model, self.points
        anchors = model.anchor_positions(pose, pts)
        if self.system.coupling is not None:
            self.system.coupling.prime(anchors, model.anchor_rotations(pose, pts))
        return np.vstack([np.asarray(skin, dtype=float)[pts], anchors])

    def rest(self, pose: JawPose, skin: np.ndarray) -> np.ndarray:
        """``skin`` (n, 3) with the patch's nodes brought to rest from where it has them, every
        other node held (same dtype)."""
        x = self.positions(pose, skin)
        x_free, self.last = self.newton.solve(x, x[self.free])
        out = np.array(skin, copy=True)
        out[self.nodes] = x_free
        return out
