"""The baked skin: the rest state as a function of the pose, fitted to full-solver samples.

``animajaw bake`` brings a few thousand poses spread over the envelope to rest with the Newton
solver (``bake_samples``) and fits this model to them. The skin is cut into patches (k-means
of the rest positions, about ``NODES_PER_PATCH`` nodes each), and on each patch p

    skin_p(pose) = mean_p + sum_k w_pk(pose) U_pk,    w(pose) = A phi(pose)

- U_pk: the principal components of the samples' positions of the patch's nodes (the
  kinematic ones too: one product gives the whole surface), as many as it takes to reproduce
  every sample within ``PROJECTION_TOL_M`` at every node (at most ``MAX_MODES``), float32.
  Patches, not the whole face: a patch far from the mouth moves nearly rigidly and needs a
  few components where the lips and the throat need dozens, so the model is several times
  smaller (and faster, a frame being one pass over it) than one set of components of the
  whole face at the same tolerance;
- phi: products of Chebyshev polynomials of the pose's six channels, each scaled to [-1, 1]
  over the samples, of total degree up to ``MAX_DEGREE`` (lower when the samples are too few
  to fix the terms: at least ``SAMPLES_PER_TERM`` samples a term); A, one matrix for every
  patch's weights, by least squares.

Mirror fold: on a face that is its own mirror image across the midsagittal plane (x = 0),
with an envelope whose lateral bounds are symmetric, the rest state at a pose with the jaw
shifted left is the mirror image of the one shifted right by as much (``mirror.MirrorFold``). The fit
then covers the half of the pose box with tx >= 0 only: every sample with tx < 0 is mirrored
into it (so the half has all the samples), and a pose with tx < 0 is evaluated at its mirror
and the result mirrored back. That is not only half the work: where the skin under the chin
buckles (the jaw wide open, the Adam's apple up and forward) it buckles to the side the jaw is
shifted to, about 3.5 mm either way, so across tx = 0 the rest state jumped, which no smooth
function of the pose follows (the unfolded fit missed there by 4 mm); on each half it is
smooth. (That was before the tissue term, ``SkinParams.tissue_stiffness_n_m3``, which stops the
buckle: the fold is kept, as it halves the domain the fit has to cover.)
Where the rest state is smooth across tx = 0 the fold gains little and can cost a little (a
quick bake of the procedural head at 1,500 nodes: 0.37 mm largest held-out miss folded, 0.27 mm
not, measured); on the MakeHuman head at 3,838 nodes it cut the open mode's largest miss on
held-out poses from 2.0 mm to 0.51 mm (``animajaw bench skin``).

The polish: where the fit still misses its own samples by more than ``POLISH_ABOVE_M`` (on the
MakeHuman head at 3,838 nodes: a few dozen nodes under the chin, where the buckled skin's
state bends too sharply with the pose for any smooth function of it), those nodes and a ring
round them (``BakedSkin.polish_nodes``) are brought to rest each frame by Newton with every
other node held where the model puts it (``patch.SkinPatch``, a solve that costs what the
patch does, from a start already on the right side of the buckle: there it took the largest
held-out miss from 0.51 mm to 0.013 mm). It needs the skin model (the springs); ``baked_for``
binds it. A fit that misses more than ``MAX_POLISH_SHARE`` of the skin gets no polish (too few
samples: more are the remedy; ``animajaw bake`` says so).

The anchors (the inner layer) are the skin model's own kinematics. ``bake_record`` has the
provenance each bake carries and the refusal to use it with anything else; ``bake_io`` reads
and writes the files. Pure numerics.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from animajaw.kinematics.pose import JawPose
from animajaw.skin.mirror import TX, MirrorFold, fold_for
from animajaw.skin.bake_record import (PROVENANCE_KEYS, BakeMismatch, BakeMissing,  # noqa: F401
                                       check_provenance, expected_provenance)

PROJECTION_TOL_M = 2e-5
MAX_MODES = 64
MAX_DEGREE = 5
SAMPLES_PER_TERM = 1.5
NODES_PER_PATCH = 300
MAX_PATCHES = 96
#: Nodes the fit misses a sample by more than this (m), with a ring round them, are polished:
#: half the product's 0.3 mm target (held-out poses were missed by 0.9-1.3x the samples'
#: largest miss in the bakes measured, so a fit within this needs no polish, and the polish
#: costs a few milliseconds a frame).
POLISH_ABOVE_M = 1.5e-4
#: At most this share of the skin is polished: a fit that misses more is too coarse (too few
#: samples) for a polish, which would then cost what Newton does (a 40-sample bake at 60,964
#: nodes missed 14,528 nodes: 6 s a frame), so it gets none and the bake says so.
MAX_POLISH_SHARE = 0.02
#: The polish's rest tolerance (N): the animation's (``SkinSimulator``'s default).
POLISH_TOL_N = 1e-5
class PoseFeatures:
    """phi(pose): products of Chebyshev polynomials T_e(z) of the six pose channels scaled to
    z in [-1, 1] by ``centre`` and ``half`` (6,), one term per exponent row (T, 6)."""

    def __init__(self, centre, half, exponents):
        self.centre = np.asarray(centre, dtype=float)
        self.half = np.asarray(half, dtype=float)
        self.exponents = np.asarray(exponents, dtype=np.int64)
        self.degree = int(self.exponents.max()) if self.exponents.size else 0
        # column c of a term reads T_e(z_c) at c * (degree + 1) + e of the flattened table
        self._flat = [np.ascontiguousarray(c * (self.degree + 1) + self.exponents[:, c])
                      for c in range(6)]

    @staticmethod
    def exponents_up_to(degree: int) -> np.ndarray:
        """Every exponent row of total degree <= ``degree`` (lowest degree first)."""
        rows = [e for e in itertools.product(range(degree + 1), repeat=6) if sum(e) <= degree]
        rows.sort(key=lambda e: (sum(e), tuple(-v for v in e)))
        return np.array(rows, dtype=np.int64).reshape(-1, 6)

    @staticmethod
    def terms(degree: int) -> int:
        return math.comb(degree + 6, 6)

    def __len__(self) -> int:
        return int(self.exponents.shape[0])

    def __call__(self, poses: np.ndarray) -> np.ndarray:
        """(T,) for one pose (6,), (N, T) for (N, 6)."""
        z = (np.asarray(poses, dtype=float) - self.centre) / self.half
        table = np.empty(z.shape + (self.degree + 1,))  # T_0..T_degree of each channel
        table[..., 0] = 1.0
        if self.degree >= 1:
            table[..., 1] = z
        for k in range(2, self.degree + 1):
            table[..., k] = 2.0 * z * table[..., k - 1] - table[..., k - 2]
        flat = table.reshape(z.shape[:-1] + (-1,))
        out = np.take(flat, self._flat[0], axis=-1)
        for c in range(1, 6):
            out *= np.take(flat, self._flat[c], axis=-1)
        return out


class BakedSkin:
    """The fitted model (see the module docstring). ``skin(pose)`` -> (n, 3) positions.

    record: the provenance and what the bake did (samples, patches, modes, degree, errors,
    cost); order (n,): the nodes patch by patch; node_start (P + 1,), mode_start (P + 1,):
    where each patch's nodes and weights begin; mean (3n,) in that order and basis (the
    patches' (K_p, 3 n_p) blocks, flattened one after the other) float32; features:
    ``PoseFeatures``; coef (T, sum K_p); rest_skin_m (n, 3): the solved rest state (sample 0);
    triangles (F, 3) of the skin, for counting folds; fold: the ``MirrorFold`` the fit covers
    half the pose box by, or None; polish_nodes: the nodes its polish brings to rest each
    frame (``patch.SkinPatch``) once ``bind`` gives it the skin model (until then ``skin`` is
    the fit alone)."""

    def __init__(self, record: dict, order, node_start, mode_start, mean, basis,
                 features: PoseFeatures, coef, rest_skin_m, triangles,
                 fold: MirrorFold | None = None, polish_nodes=()):
        self.record = dict(record)
        self.fold = fold
        self.polish_nodes = np.asarray(polish_nodes, dtype=np.int64).reshape(-1)
        self.polish = None  # the polish's ``patch.SkinPatch`` once bound
        self.order = np.asarray(order, dtype=np.int64)
        self.node_start = np.asarray(node_start, dtype=np.int64)
        self.mode_start = np.asarray(mode_start, dtype=np.int64)
        self.mean = np.ascontiguousarray(mean, dtype=np.float32)
        self.basis = np.ascontiguousarray(basis, dtype=np.float32).ravel()
        self.features = features
        self.coef = np.ascontiguousarray(coef, dtype=float)
        self._coef32 = self.coef.astype(np.float32)
        self.rest_skin_m = np.asarray(rest_skin_m, dtype=float)
        self.triangles = np.asarray(triangles, dtype=np.int64)
        n = self.order.size
        if fold is not None and (fold.partner.shape != (n,) or fold.offset_m.shape != (n, 3)):
            raise ValueError(f"BakedSkin: a mirror fold of {fold.partner.size} nodes for {n}")
        if self.polish_nodes.size and not (0 <= self.polish_nodes.min()
                                           and self.polish_nodes.max() < n):
            raise ValueError(f"BakedSkin: polish nodes outside its {n} nodes")
        self._inverse = np.argsort(self.order)
        # node i of a mirrored frame is the image of node partner[i]: one gather does both
        self._mirror_inverse = None if fold is None else self._inverse[fold.partner]
        self._blocks = []  # per patch: (output slice, weight slice, (K_p, 3 n_p) view)
        at = 0
        for p in range(len(self.node_start) - 1):
            a, b = 3 * self.node_start[p], 3 * self.node_start[p + 1]
            ka, kb = self.mode_start[p], self.mode_start[p + 1]
            size = (kb - ka) * (b - a)
            self._blocks.append((slice(a, b), slice(ka, kb),
                                 self.basis[at:at + size].reshape(kb - ka, b - a)))
            at += size
        if at != self.basis.size:
            raise ValueError(f"BakedSkin: basis of {self.basis.size} values, the patches need {at}")
        self._corners = [self.triangles[:, k] for k in range(3)]
        self._rest_normals = self._normals(self.rest_skin_m)

    @property
    def n_nodes(self) -> int:
        return int(self.order.size)

    @property
    def n_modes(self) -> int:
        """Principal components, over every patch."""
        return int(self.mode_start[-1])

    @property
    def n_patches(self) -> int:
        return len(self._blocks)

    @property
    def provenance(self) -> dict:
        return {k: self.record.get(k) for k in PROVENANCE_KEYS}

    def envelope(self):
        """The ``PoseEnvelope`` the bake's samples cover."""
        from animajaw.skin.bake_samples import envelope_from_record

        return envelope_from_record(self.record["envelope"])

    def weights(self, pose: np.ndarray) -> np.ndarray:
        """Every patch's component weights (sum K_p,) at ``pose`` (``JawPose.as_array``; on
        the fitted half of the box when the model is folded)."""
        return self.features(pose).astype(np.float32) @ self._coef32

    def bind(self, model) -> "BakedSkin":
        """Polish ``polish_nodes`` with ``model`` (the ``SkinModel`` the bake was made for)
        from now on; returns self."""
        if self.polish_nodes.size and (self.polish is None or self.polish.model is not model):
            from animajaw.skin.patch import SkinPatch

            self.polish = SkinPatch(model, self.polish_nodes, POLISH_TOL_N)
        return self

    def skin(self, pose: JawPose) -> np.ndarray:
        """(n, 3) float32 skin positions at ``pose`` (m): the fit, polished when bound."""
        out = self.fitted(pose)
        return out if self.polish is None else self.polish.rest(pose, out)

    def fitted(self, pose: JawPose) -> np.ndarray:
        """(n, 3) float32: the fit alone at ``pose``."""
        p = pose.as_array()
        mirror = self.fold is not None and p[TX] < 0.0
        if mirror:
            p = p.copy()
            p[TX] = -p[TX]
        w = self.weights(p)
        out = self.mean.copy()
        for rows, modes, block in self._blocks:
            out[rows] += w[modes] @ block
        if not mirror:
            return out.reshape(-1, 3)[self._inverse]
        out = out.reshape(-1, 3)[self._mirror_inverse]  # the patch order undone and mirrored
        out[:, 0] *= -1.0
        out += self.fold.offset_m
        return out

    def _normals(self, points: np.ndarray) -> np.ndarray:
        """(3, F) triangle normals (unnormalised), float32."""
        p = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
        a, b, c = (p[:, k] for k in self._corners)
        u, v = b - a, c - a
        return np.stack([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                         u[0] * v[1] - u[1] * v[0]])

    def folded(self, skin: np.ndarray) -> int:
        """Skin triangles turned over (normal more than 90 degrees from the rest state's)."""
        n, r = self._normals(skin), self._rest_normals
        return int(np.count_nonzero(n[0] * r[0] + n[1] * r[1] + n[2] * r[2] <= 0.0))


def polish_nodes(node_error_m: np.ndarray, triangles, above_m: float = POLISH_ABOVE_M):
    """The nodes whose fit error (n,) is above ``above_m``, with the ring of their neighbours
    over the ``triangles``' edges."""
    from animajaw.skin.regions import edges_of

    hit = np.asarray(node_error_m) > above_m
    if not hit.any():
        return np.zeros(0, dtype=np.int64)
    a, b = edges_of(triangles).T
    grown = hit.copy()
    grown[a[hit[b]]] = True
    grown[b[hit[a]]] = True
    return np.flatnonzero(grown)


def patches(points: np.ndarray, count: int) -> np.ndarray:
    """(n,) patch of each point: k-means of ``points`` into ``count`` patches (fixed seed, so
    the same points give the same patches), numbered 0.. without gaps."""
    from scipy.cluster.vq import kmeans2

    if count <= 1:
        return np.zeros(len(points), dtype=np.int64)
    _, label = kmeans2(np.asarray(points, dtype=float), count, seed=0, minit="++")
    _, label = np.unique(label, return_inverse=True)
    return label.astype(np.int64)


def principal_components(x: np.ndarray, tol_m: float = PROJECTION_TOL_M,
                         max_modes: int = MAX_MODES):
    """(mean (3m,), basis (K, 3m), projection error (m)) of samples ``x`` (N, m, 3): the fewest
    orthonormal components that reproduce every sample within ``tol_m`` at every node, at
    most ``max_modes``. Eigenvectors of the samples' Gram matrix."""
    n_samples = x.shape[0]
    centred = x.reshape(n_samples, -1)
    mean = centred.mean(axis=0)
    centred = centred - mean
    values, vectors = np.linalg.eigh(centred @ centred.T)
    keep = min(max_modes, n_samples - 1, int(np.count_nonzero(values > values[-1] * 1e-14)))
    values, vectors = values[::-1][:keep], vectors[:, ::-1][:, :keep]
    basis = (vectors.T @ centred) / np.sqrt(values)[:, None]
    residual = centred.reshape(n_samples, -1, 3)
    flat = residual.reshape(n_samples, -1)
    weights = centred @ basis.T
    err = float(np.sqrt(np.max(np.einsum("sni,sni->sn", residual, residual))))
    k = 0
    while err > tol_m and k < keep:
        flat -= np.outer(weights[:, k], basis[k])
        k += 1
        err = float(np.sqrt(np.max(np.einsum("sni,sni->sn", residual, residual))))
    return mean, basis[:k], err


def fit_baked(record: dict, poses: np.ndarray, skins: np.ndarray, rest_skin_m, triangles,
              max_modes: int = MAX_MODES, max_degree: int = MAX_DEGREE,
              tol_m: float = PROJECTION_TOL_M, nodes_per_patch: int = NODES_PER_PATCH,
              mirror=None) -> BakedSkin:
    """Fit the model to samples: ``poses`` (N, 6) (``JawPose.as_array``) and their rest
    states ``skins`` (N, n, 3). ``record`` (the provenance and the bake's figures) is kept
    in the model with the fit's own figures added. ``mirror``: the face's ``mirror_partner``
    map, to fold the samples into the half tx >= 0 (see the module docstring), or None."""
    fold = fold_for(mirror, rest_skin_m)
    model = _fit(record, poses, skins, fold, rest_skin_m, triangles, max_modes, max_degree,
                 tol_m, nodes_per_patch)
    dist = np.stack([np.linalg.norm(model.fitted(JawPose.from_array(p)) - s, axis=1)
                     for p, s in zip(np.asarray(poses, dtype=float), skins)])
    missed = polish_nodes(dist.max(axis=0), triangles)
    if missed.size <= MAX_POLISH_SHARE * dist.shape[1]:
        model.polish_nodes = missed
    model.record.update(mirror_fold=fold is not None, fit_max_error_m=float(dist.max()),
                        fit_mean_error_m=float(dist.mean()), polish_above_m=POLISH_ABOVE_M,
                        polish_nodes=int(model.polish_nodes.size), missed_nodes=int(missed.size))
    return model


def _fit(record, poses, skins, fold, rest_skin_m, triangles, max_modes, max_degree, tol_m,
         nodes_per_patch) -> BakedSkin:
    """One fit of the model (``fit_baked``), folded by ``fold`` (a ``MirrorFold``) or not."""
    poses = np.array(poses, dtype=float)
    skins = np.array(skins, dtype=float)
    if fold is not None:
        left = poses[:, TX] < 0.0
        poses[left, TX] = -poses[left, TX]
        skins[left] = fold.mirrored(skins[left])
    n_samples, n_nodes = skins.shape[:2]
    label = patches(rest_skin_m, min(MAX_PATCHES, max(1, round(n_nodes / nodes_per_patch))))
    order = np.argsort(label, kind="stable")
    node_start = np.searchsorted(label[order], np.arange(label.max() + 2))
    means, blocks, weights, mode_start, proj_err = [], [], [], [0], 0.0
    for p in range(len(node_start) - 1):
        nodes = order[node_start[p]:node_start[p + 1]]
        part = skins[:, nodes, :]
        mean, basis, err = principal_components(part, tol_m, max_modes)
        means.append(mean)
        blocks.append(basis.ravel())
        weights.append((part.reshape(n_samples, -1) - mean) @ basis.T)
        mode_start.append(mode_start[-1] + basis.shape[0])
        proj_err = max(proj_err, err)
    degree = max_degree
    while degree > 1 and PoseFeatures.terms(degree) * SAMPLES_PER_TERM > n_samples:
        degree -= 1
    lo, hi = poses.min(axis=0), poses.max(axis=0)
    half = np.where(hi - lo > 1e-12, 0.5 * (hi - lo), 1.0)
    features = PoseFeatures(0.5 * (lo + hi), half, PoseFeatures.exponents_up_to(degree))
    coef, *_ = np.linalg.lstsq(features(poses), np.hstack(weights), rcond=None)
    model = BakedSkin(record, order, node_start, mode_start, np.concatenate(means),
                      np.concatenate(blocks), features, coef, rest_skin_m, triangles, fold)
    model.record.update(patches=model.n_patches, modes=model.n_modes, degree=degree,
                        terms=len(features), projection_error_m=proj_err)
    return model


def baked_for(model, bake, envelope=None) -> BakedSkin:
    """``bake`` (a ``BakedSkin`` or the path of its file) checked against ``model`` and bound
    to it (its polish): BakeMismatch (one line) when it was made for anything else."""
    if bake is None:
        raise ValueError("solver 'baked' needs bake= (a file made by animajaw bake, or a BakedSkin)")
    expect = expected_provenance(model, envelope)
    if isinstance(bake, BakedSkin):
        check_provenance(bake.record, expect, str(bake.record.get("path", "bake")))
        return bake.bind(model)
    from animajaw.skin.bake_io import load_bake  # the file-reading leaf

    return load_bake(bake, expect).bind(model)
