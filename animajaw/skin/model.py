"""The skin model for one motion mode: which nodes are free, and where the kinematic ones are.

Modes (the paper's section 4):
- "open": the lips are solved like the rest of the skin, with the lip-corner springs (mouth
  opening and closing, the paper's Fig. 3);
- "chewing": the lips are rigid bodies moved kinematically and not solved (Fig. 4).
  ``lower_lip`` chooses how: "sealed" (default) moves both lips together, closed, with
  ``CHEWING_LIP_SHARE`` of the jaw's motion (they turn by that share of the hinge angle about
  the hinge axis and move by that share of the translation), so the mouth stays closed while
  the chin drops and swings with the jaw and the strain is shared between the skin above the
  lips and the skin between them and the chin; "jaw" carries the lower lip fully with the jaw
  and leaves the upper lip with the skull (the mouth then opens with the teeth). The anchors'
  weights are the face's jaw field with the lips held at their share (``Face.jaw_field``).

The chewing mode is made for a chewing gape: it is tested up to ``CHEWING_MAX_HINGE_RAD`` = 18
degrees of hinge at every lateral shift and protrusion allowed there; a human chew gapes
15-20 mm (9-12 degrees) and ``animajaw.motions.chewing.chew`` at most 25 mm (15 degrees).
Wider openings belong to the open mode (``render.skinstream`` switches to it there).

In every mode the outer rim (the cut at the neck) and the held skin stay with their anchors'
blend of skull and jaw, and the Adam's-apple nodes move kinematically like their anchors: the
throat channel (up, forward) scaled by their throat weight (swallowing, Fig. 5) plus the blended
share of the jaw's motion of the tissue they sit in.

Blending: an anchor with jaw weight w follows w times the jaw's pose (it turns by w x the
hinge angle about the hinge axis and moves by w x the translation, ``blended_jaw_motion``),
which keeps it on the arc of its rotation; blending rest and jaw-carried positions instead cut
the chord and crushed the partly carried tissue under the chin at wide opening.
"""

from __future__ import annotations

import numpy as np

from animajaw.kinematics.pose import JawPose, apply_transform, lower_jaw_transform
from animajaw.skin import regions as R
from animajaw.skin.energy import SpringSystem
from animajaw.skin.face import Face
from animajaw.skin.modes import SkinMode
from animajaw.skin.springs import SpringNetwork, build_springs

MODES = tuple(SkinMode)
#: The widest hinge the chewing mode is made for (see the module docstring).
CHEWING_MAX_HINGE_RAD = float(np.deg2rad(18.0))
LOWER_LIP_MODES = ("sealed", "jaw")
#: Chewing mode, sealed lips: the share of the jaw's motion the two closed lips take together.
CHEWING_LIP_SHARE = 0.6


def blended_jaw_motion(pose: JawPose, pivot_m, points_m: np.ndarray, weight: np.ndarray):
    """Points (k, 3) carried by a fraction ``weight`` (k,) of the jaw's motion: each turns by
    weight x the hinge angle about the hinge axis and moves by weight x the translation.

    Blending the pose rather than the positions keeps a partly carried point on the arc of its
    rotation: a linear blend of the rest and jaw-carried positions cuts the chord of the arc,
    which shrinks the blended tissue (at wide opening it crushes the skin under the chin into
    folds)."""
    p = np.asarray(pivot_m, dtype=float)
    angle = weight * pose.hinge_rad
    c, s = np.cos(angle), np.sin(angle)
    d = points_m - p
    out = np.empty_like(d)
    out[:, 0] = d[:, 0]
    out[:, 1] = c * d[:, 1] - s * d[:, 2]  # hinge_rotation: a turn about +x
    out[:, 2] = s * d[:, 1] + c * d[:, 2]
    return out + p + weight[:, None] * np.asarray(pose.translation_m, dtype=float)


def _frozen(points: np.ndarray) -> np.ndarray:
    view = points.view()
    view.setflags(write=False)
    return view


class SkinModel:
    """A face, its springs, masses and the free/kinematic split for one mode.

    ``x_all`` arrays are (2n, 3): skin nodes then anchors (anchor of node i at n + i).
    """

    def __init__(self, face: Face, mode: str = "open", lower_lip: str = "sealed",
                 network: SpringNetwork | None = None):
        if mode not in MODES:
            raise ValueError(f"SkinModel: mode = {mode!r}: expected one of {MODES}")
        if lower_lip not in LOWER_LIP_MODES:
            raise ValueError(f"SkinModel: lower_lip = {lower_lip!r}: expected one of {LOWER_LIP_MODES}")
        self.face = face
        self.mode = SkinMode(mode)
        self.lower_lip = lower_lip
        self.network = network or build_springs(face)
        n = face.n_nodes
        lips = np.isin(face.labels, (R.UPPER_LIP, R.LOWER_LIP))
        kin = face.rim | face.modiolus | (face.labels == R.ADAMS_APPLE)
        if mode == "chewing":
            kin = kin | lips
        self.kinematic = kin  # (n,) over skin nodes; anchors are always kinematic
        self.free = np.flatnonzero(~kin)
        self.mass_kg = face.params.areal_density_kg_m2 * face.area_m2  # (n,)
        self.system = SpringSystem(self.network, self.free)
        if face.params.bend_modulus_n_m > 0 or face.params.tissue_stiffness_n_m3 > 0:
            from animajaw.skin.energy import LayerCoupling
            from animajaw.skin.face import cotangent_laplacian
            lap = cotangent_laplacian(face.points_m, face.triangles)
            self.system.set_coupling(LayerCoupling(
                lap, face.area_m2, face.points_m - face.anchors_m, face.anchors_m, face.edges,
                face.params.bend_modulus_n_m, face.params.tissue_stiffness_n_m3))
        self._rest_all = np.vstack([face.points_m, face.anchors_m])
        # the share of the jaw's pose each anchor follows, and in chewing mode each rigid lip
        self.lip_shares = None
        self.anchor_weight = face.jaw_weight
        if mode == "chewing":
            self.lip_shares = (CHEWING_LIP_SHARE, CHEWING_LIP_SHARE) if lower_lip == "sealed" else (0.0, 1.0)
            self.anchor_weight = face.jaw_field(self.lip_shares)
            self._lip_nodes = np.flatnonzero(lips)
            self._lip_weight = np.where(face.labels[lips] == R.UPPER_LIP, *self.lip_shares)
        self.n_skin = n

    @property
    def n_free(self) -> int:
        return int(self.free.size)

    def rest_positions(self) -> np.ndarray:
        """(2n, 3) skin and anchors at the rest pose."""
        return self._rest_all.copy()

    def anchor_positions(self, pose: JawPose, nodes=slice(None)) -> np.ndarray:
        """(k, 3) the anchors of skin ``nodes`` (default: all) at ``pose``: their share of the
        jaw's pose and of the throat channel."""
        f = self.face
        throat = np.array([0.0, pose.throat_m[0], pose.throat_m[1]])
        return (blended_jaw_motion(pose, f.pivot_m, f.anchors_m[nodes], self.anchor_weight[nodes])
                + f.throat_anchor_weight[nodes][:, None] * throat)

    def anchor_rotations(self, pose: JawPose, nodes=slice(None)) -> np.ndarray:
        """(k, 3, 3) the turn of the anchors of ``nodes`` at ``pose``: their share of the
        hinge, about x (what the coupling's ``prime`` takes)."""
        angle = np.asarray(self.anchor_weight[nodes] * pose.hinge_rad, dtype=float)
        c, s = np.cos(angle), np.sin(angle)
        rot = np.zeros((angle.size, 3, 3))
        rot[:, 0, 0] = 1.0
        rot[:, 1, 1] = rot[:, 2, 2] = c
        rot[:, 1, 2], rot[:, 2, 1] = -s, s
        return rot

    #: what a rest state with skin under its inner layer means, and what to do (the simulator's
    #: warning, the bake's refusal and the bench's flag say it after "k of the n nodes")
    THROUGH_LAYER = ("settle under their inner layer at rest, pushed through it by the skin's "
                     "pre-tension: the skin model does not hold this face at this resolution (use "
                     "fewer nodes, or keep the tissue term, SkinParams.tissue_stiffness_n_m3)")

    def through_inner_layer(self, skin_m: np.ndarray, pose: JawPose = JawPose()) -> np.ndarray:
        """Indices of the skin nodes of ``skin_m`` (n, 3) at ``pose`` lying at or under their
        own inner-layer anchor, along the anchor's outward offset turned with it. A spring to an
        anchor has a second rest length past the anchor, so a load that pushes the skin through
        its inner layer can leave it there: a state with no anatomical meaning (without the
        tissue term the default head at 60,964 nodes settles with 527 nodes under the chin
        pushed through by the pre-tension; docs/design-notes.md)."""
        f = self.face
        out = f.points_m - f.anchors_m
        out = out / np.linalg.norm(out, axis=1, keepdims=True)
        up = np.einsum("nij,nj->ni", self.anchor_rotations(pose), out)
        depth = np.einsum("ij,ij->i", np.asarray(skin_m) - self.anchor_positions(pose), up)
        return np.flatnonzero(depth <= 0.0)

    def kinematic_positions(self, pose: JawPose) -> np.ndarray:
        """(2n, 3): every kinematic point at ``pose``; free skin nodes hold their rest position
        moved like their own anchor (a good first guess for a solver)."""
        f = self.face
        n = self.n_skin
        throat = np.array([0.0, pose.throat_m[0], pose.throat_m[1]])
        w = self.anchor_weight
        lift = f.throat_anchor_weight[:, None] * throat
        anchors = self.anchor_positions(pose)
        # rim, modioli, Adam's apple (carried by the tissue under it: its anchors' jaw blend plus
        # the throat channel) and the free nodes' first guess: each node takes its anchor's
        # share of the jaw's pose itself (moved by its anchor's displacement instead, a modiolus
        # sheared: the anchors lie 6 mm deeper, where the turn carries them another way)
        skin = blended_jaw_motion(pose, f.pivot_m, f.points_m, w) + lift
        if self.mode == "chewing":  # the rigid lips: each a share of the jaw's pose
            lips = self._lip_nodes
            skin[lips] = blended_jaw_motion(pose, f.pivot_m, f.points_m[lips], self._lip_weight)
        out = np.empty((2 * n, 3))
        out[:n] = skin
        out[n:] = anchors
        coupling = self.system.coupling
        if coupling is not None:  # each anchor turns by its share of the hinge, about x
            coupling.prime(anchors, self.anchor_rotations(pose))
        return out

    def compose(self, x_kin: np.ndarray, x_free: np.ndarray) -> np.ndarray:
        """Full positions: kinematic points from ``x_kin`` (2n, 3), free nodes from ``x_free``."""
        out = x_kin.copy()
        out[self.free] = x_free
        return out

    def lip_gap_m(self, x_all: np.ndarray, reference: np.ndarray | None = None) -> float:
        """Widening of the mouth slit beyond its opening in ``reference`` (default: the face as
        generated): the largest increase, over the facing lip-node pairs, of their distance
        (m; 0 when closed as at rest)."""
        pairs = self.face.lip_pairs
        ref = self._rest_all if reference is None else reference
        rest = np.linalg.norm(ref[pairs[:, 0]] - ref[pairs[:, 1]], axis=1)
        now = np.linalg.norm(x_all[pairs[:, 0]] - x_all[pairs[:, 1]], axis=1)
        return float(max(0.0, np.max(now - rest)))

    def max_skin_stretch(self, x_all: np.ndarray) -> float:
        """Largest length / initial length over the skin-skin (neighbour) springs."""
        net = self.network
        sel = net.kind == 0
        a, b = net.a[sel], net.b[sel]
        d = x_all[a] - x_all[b]
        initial = np.linalg.norm(self._rest_all[a] - self._rest_all[b], axis=1)
        return float(np.max(np.linalg.norm(d, axis=1) / initial))

    def bone_positions(self, pose: JawPose) -> dict:
        """{name: (k, 3) points} of every rigid part at ``pose``: the jaw's moved, the skull's
        its own (read-only) rest points, which never move."""
        jaw = lower_jaw_transform(pose, self.face.pivot_m)
        return {b.name: apply_transform(jaw, b.points) if b.carrier == "jaw" else _frozen(b.points)
                for b in self.face.bones}


